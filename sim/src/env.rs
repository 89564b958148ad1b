//! The simulator as the runtime's `Environment`: low-level commands in,
//! observations out. Each observation carries the features a learned stack
//! would see (gripper proprioception, object poses, joint and switch
//! states) and the ground-truth atom readings the scene's rules compute.

use crate::camera::{object_clouds, segmentation, DepthRig};
use crate::scene::SceneSpec;
use crate::truth::{aabb_array, truth, Grounding, Truth};
use crate::world::World;
use bladec_demo::observations::{cloud_feature, ObjectCloud, CLOUD_FIELD, FEATURE_CHANNELS, START_CLOUD_FIELD};
use bladec_planner::rng::SplitMix64;
use bladec_runtime::{Action, AtomReading, ComponentError, Environment, Observation, Perception, Tensor, Vocabulary};
use serde::Serialize;
use std::collections::BTreeMap;

/// One recorded frame: the gripper `[x, y, z, yaw, width]` and each
/// body's `[x, y, z, yaw]`, in scene body order.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RecordedFrame {
    pub frame: u64,
    pub gripper: [f32; 5],
    pub bodies: Vec<[f32; 4]>,
}

pub struct SimEnv {
    pub world: World,
    pub grounding: Grounding,
    pub frame: u64,
    /// Frame-by-frame log, when recording.
    pub recording: Option<Vec<RecordedFrame>>,
    /// The generator of random disturbances, when a person may disturb.
    pub disturb: Option<SplitMix64>,
    /// Set to have the next step first disturb the scene.
    pub disturb_next: bool,
    /// What was done to the scene, by frame.
    pub log: Vec<String>,
    /// Scripted perturbations to apply before the next step.
    pub pending: Vec<crate::scene::PerturbAction>,
    pending_rng: SplitMix64,
    /// The depth camera, for learned perception: its clouds are added to
    /// the observations the executor perceives.
    pub clouds: Option<CloudSensor>,
}

/// The scene's depth cameras as a sensor: each object's segmented cloud
/// (`cloud/OBJECT`, `[points, FEATURE_CHANNELS]`) and its cloud at the
/// episode's first observation (`cloud-start/OBJECT`). Ray casting costs
/// far more than a control step, so clouds are made only for the
/// observations perception reads: every `observe`, and the `step` after
/// `due` is set (the episode loop sets it when the action it passes on is
/// a behavior's last).
#[derive(Clone, Debug)]
pub struct CloudSensor {
    rig: DepthRig,
    objects: Vec<(String, Vec<usize>)>,
    points: usize,
    rng: SplitMix64,
    start: Option<Vec<ObjectCloud>>,
    /// Render clouds for the next step's observation.
    pub due: bool,
}

impl CloudSensor {
    /// `None` when the scene has no depth camera.
    pub fn new(scene: &SceneSpec, vocab: &Vocabulary, grounding: &Grounding, seed: u64) -> Option<CloudSensor> {
        Some(CloudSensor {
            rig: DepthRig::new(scene)?,
            objects: segmentation(scene, vocab, grounding),
            points: scene.cloud_points,
            rng: SplitMix64::new(seed ^ 0x636C_6F75_6473),
            start: None,
            due: false,
        })
    }

    pub fn points(&self) -> usize {
        self.points
    }

    /// Every object's cloud now, in problem object order.
    pub fn clouds(&mut self, world: &World) -> Vec<ObjectCloud> {
        let pixels = self.rig.render(world, &mut self.rng);
        object_clouds(&pixels, &self.objects, self.points, &mut self.rng)
    }

    /// Adds the current and the first clouds to `obs`.
    fn add(&mut self, world: &World, obs: &mut Observation) -> Result<(), ComponentError> {
        let now = self.clouds(world);
        let start = self.start.get_or_insert_with(|| now.clone()).clone();
        let n = self.points;
        for (prefix, clouds) in [(CLOUD_FIELD, now), (START_CLOUD_FIELD, start)] {
            for c in clouds {
                let data = cloud_feature(&c, n)?;
                obs.features.insert(format!("{prefix}{}", c.object), Tensor::new(vec![n, FEATURE_CHANNELS], data)?);
            }
        }
        Ok(())
    }
}

impl std::fmt::Debug for SimEnv {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SimEnv").field("world", &self.world).field("frame", &self.frame).finish()
    }
}

impl SimEnv {
    pub fn new(world: World, grounding: Grounding) -> SimEnv {
        SimEnv {
            world,
            grounding,
            frame: 0,
            recording: None,
            disturb: None,
            disturb_next: false,
            log: Vec::new(),
            pending: Default::default(),
            pending_rng: SplitMix64::new(0x7065_6e64),
            clouds: None,
        }
    }

    pub fn truth(&self, vocab: &Vocabulary) -> Truth {
        truth(&self.world, vocab, &self.grounding)
    }

    fn record(&mut self) {
        let w = &self.world;
        let Some(rec) = self.recording.as_mut() else { return };
        let g = &w.gripper;
        let bodies = (0..w.bodies.len())
            .map(|i| {
                let p = w.position(i);
                [p.x, p.y, p.z, w.yaw(i)]
            })
            .collect();
        rec.push(RecordedFrame { frame: self.frame, gripper: [g.position.x, g.position.y, g.position.z, g.yaw, g.width], bodies });
    }

    /// The observation of the current state.
    pub fn observation(&self, vocab: &Vocabulary) -> Observation {
        let w = &self.world;
        let mut features = BTreeMap::new();
        let g = &w.gripper;
        features.insert(
            "gripper".to_string(),
            Tensor::vector(vec![g.position.x, g.position.y, g.position.z, g.yaw, g.width, if g.held.is_some() { 1.0 } else { 0.0 }]),
        );
        for (i, b) in w.spec.bodies.iter().enumerate() {
            let p = w.position(i);
            features.insert(format!("pose/{}", b.name), Tensor::vector(vec![p.x, p.y, p.z, w.yaw(i)]));
            let (r, ry) = w.reference[i];
            features.insert(format!("start/{}", b.name), Tensor::vector(vec![r.x, r.y, r.z, ry]));
            if let Some(a) = w.aabb(i) {
                features.insert(format!("aabb/{}", b.name), Tensor::vector(aabb_array(&a).to_vec()));
            }
            if let Some(q) = w.joint(i) {
                features.insert(format!("joint/{}", b.name), Tensor::vector(vec![q]));
            }
            // An object whose moving part is another body (a slider and its
            // door) reports that joint under its own name too, so a learned
            // policy finds its arguments' state by their names.
            if let Some(q) = b.articulation.as_ref().and_then(|a| w.spec.body_index(a)).and_then(|part| w.joint(part)) {
                features.insert(format!("joint/{}", b.name), Tensor::vector(vec![q]));
            }
            if let Some(s) = w.switches[i] {
                features.insert(format!("switch/{}", b.name), Tensor::vector(vec![if s { 1.0 } else { 0.0 }]));
            }
        }
        let atoms = self.truth(vocab).readings(&self.grounding);
        Observation { frame: self.frame, features, atoms }
    }
}

impl Environment for SimEnv {
    fn observe(&mut self, vocab: &Vocabulary) -> Result<Observation, ComponentError> {
        if self.recording.as_ref().is_some_and(|r| r.is_empty()) {
            self.record();
        }
        let mut obs = self.observation(vocab);
        if let Some(c) = self.clouds.as_mut() {
            c.add(&self.world, &mut obs)?;
        }
        Ok(obs)
    }

    fn step(&mut self, action: &Action, vocab: &Vocabulary) -> Result<Observation, ComponentError> {
        for a in std::mem::take(&mut self.pending) {
            let what = crate::perturb::apply(&mut self.world, &a, &mut self.pending_rng);
            self.log.push(match what {
                Some(w) => format!("frame {}: a person {w}", self.frame),
                None => format!("frame {}: a person could not carry out {a:?}", self.frame),
            });
        }
        if std::mem::take(&mut self.disturb_next) {
            if let Some(rng) = self.disturb.as_mut() {
                if let Some(what) = crate::perturb::disturb(&mut self.world, rng) {
                    self.log.push(format!("frame {}: a person {what}", self.frame));
                }
            }
        }
        match action {
            Action::Command(c) => self.world.command(c),
            Action::Behavior(b) => {
                return Err(ComponentError::from(format!(
                    "the simulator acts through low-level commands [dx, dy, dz, dyaw, width], not symbolic behaviors such as {}",
                    b.text(vocab)
                )))
            }
        }
        self.frame += 1;
        self.record();
        let mut obs = self.observation(vocab);
        if let Some(c) = self.clouds.as_mut() {
            if std::mem::take(&mut c.due) {
                c.add(&self.world, &mut obs)?;
            }
        }
        Ok(obs)
    }
}

/// Ground-truth perception: the observation's atom readings, each flipped
/// with probability `noise` (the perception-noise experiment). Static
/// atoms (type tags) are never flipped: noise models a state classifier.
#[derive(Clone, Debug)]
pub struct TruthPerception {
    pub noise: f64,
    pub rng: SplitMix64,
    /// Per `PredId`: whether the predicate is a fluent that noise may flip.
    pub fluent: Vec<bool>,
}

impl TruthPerception {
    pub fn new(grounding: &Grounding, noise: f64, seed: u64) -> Self {
        let fluent = grounding.rules.iter().map(|r| !r.is_static()).collect();
        TruthPerception { noise, rng: SplitMix64::new(seed ^ 0x006E_6F69_7365), fluent }
    }
}

impl Perception for TruthPerception {
    fn perceive(&mut self, observation: &Observation, _vocab: &Vocabulary) -> Result<Vec<AtomReading>, ComponentError> {
        let mut out = observation.atoms.clone();
        if self.noise > 0.0 {
            for r in &mut out {
                if self.fluent[r.atom.predicate.index()] && self.rng.chance(self.noise) {
                    r.value = !r.value;
                }
            }
        }
        Ok(out)
    }
}
