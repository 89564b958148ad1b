//! One task episode in the simulator through the runtime's executor, and
//! the evaluation over initial states x seeds (`bladec sim eval`).

use crate::controllers::ScriptedPolicies;
use crate::env::{CloudSensor, RecordedFrame, SimEnv, TruthPerception};
use crate::sampler::{init_atoms, realise};
use crate::scene::{PerturbAction, SceneSpec};
use crate::truth::Grounding;
use crate::world::{v, World};
use bladec_runtime::behavior::AtomSet;
use bladec_runtime::rng::SplitMix64;
use bladec_runtime::{BehaviorCall, Budgets, Executor, ExecutorConfig, Parts, Perception, Policies, Policy, RunReport, RuntimeError, Vocabulary};
use serde::Serialize;
use std::cell::RefCell;
use std::collections::BTreeSet;
use std::rc::Rc;
use std::time::{Duration, Instant};

/// What varies between episodes.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeSpec {
    /// Which initial state (object poses) to sample.
    pub state: u64,
    /// Seed of the gripper's start pose and of perception noise.
    pub seed: u64,
    /// Probability that a perceived fluent atom is flipped.
    pub noise: f64,
    /// Probability that, as a behavior starts, a person disturbs the scene
    /// (closes an open joint or moves a free object elsewhere on its support).
    pub perturb: f64,
    pub record: bool,
}

#[derive(Debug)]
pub struct SimEpisode {
    pub report: RunReport,
    /// The goal holds in the true final state.
    pub success: bool,
    pub physics_steps: u64,
    pub physics_time: Duration,
    pub recording: Option<Vec<RecordedFrame>>,
    /// Body names, in recording order.
    pub bodies: Vec<String>,
    /// Every body's final `[x, y, z, yaw]`, in scene order.
    pub final_poses: Vec<[f32; 4]>,
}

/// Budgets sized for low-level control (a behavior is hundreds of steps).
pub fn sim_executor_config() -> ExecutorConfig {
    let mut c = ExecutorConfig {
        budgets: Budgets { max_replans: 20, max_steps: 8000, max_behavior_steps: 900, time: Duration::from_secs(120), max_depth: 3 },
        ..ExecutorConfig::default()
    };
    c.planner.limits.time = Some(Duration::from_secs(10));
    c
}

/// What a task adds to an episode beyond its problem: the true initial
/// state when it differs from the robot's belief (`truth/taskN.bpddl`),
/// and its name, which selects the scene's scripted perturbations.
#[derive(Clone, Debug, Default)]
pub struct TaskSetup {
    pub name: String,
    /// Realised instead of the problem's `:init` when present.
    pub truth: Option<AtomSet>,
}

/// A scripted perturbation still to come in this episode.
struct Trigger {
    after: String,
    action: PerturbAction,
    fired: bool,
}

/// Wraps a behavior's policy: when it finishes, the perturbations its
/// behavior triggers are queued for the environment's next step, so the
/// executor's next perception already sees them.
struct Triggered {
    inner: Box<dyn Policy>,
    actions: Vec<PerturbAction>,
    pending: Rc<RefCell<Vec<PerturbAction>>>,
}

impl Policy for Triggered {
    fn act(&mut self, obs: &bladec_runtime::Observation) -> Result<bladec_runtime::PolicyStep, RuntimeError> {
        let step = self.inner.act(obs)?;
        if step.done {
            self.pending.borrow_mut().append(&mut self.actions);
        }
        Ok(step)
    }
}

/// Wraps a behavior's policy: the step it reports done, or its last within
/// the step budget, asks the depth camera for the next observation (the
/// one the executor perceives after the behavior).
struct Perceived {
    inner: Box<dyn Policy>,
    due: Rc<std::cell::Cell<bool>>,
    left: u64,
}

impl Policy for Perceived {
    fn act(&mut self, obs: &bladec_runtime::Observation) -> Result<bladec_runtime::PolicyStep, RuntimeError> {
        let step = self.inner.act(obs)?;
        self.left = self.left.saturating_sub(1);
        if step.done || self.left == 0 {
            self.due.set(true);
        }
        Ok(step)
    }
}

/// Announces each behavior as its policy starts (progress lines).
struct Announce<'a, 'h> {
    inner: &'a mut ScriptedPolicies,
    /// Learned policies for the behaviors named beside them (the others stay scripted).
    learned: Option<(&'a mut dyn Policies, &'a BTreeSet<String>)>,
    hook: &'a mut (dyn FnMut(&str) + 'h),
    /// Set for the environment to disturb the scene at its next step.
    disturb: std::rc::Rc<std::cell::Cell<bool>>,
    rng: SplitMix64,
    perturb: f64,
    started: usize,
    /// Scripted perturbations replace the random ones when the scene has any.
    scripted: bool,
    triggers: Vec<Trigger>,
    pending: Rc<RefCell<Vec<PerturbAction>>>,
    /// The depth camera's request flag and the per-behavior step budget,
    /// when perception needs clouds.
    clouds: Option<(Rc<std::cell::Cell<bool>>, u64)>,
}

impl Announce<'_, '_> {
    fn perceived(&self, inner: Box<dyn Policy>) -> Box<dyn Policy> {
        match &self.clouds {
            Some((due, budget)) => Box::new(Perceived { inner, due: due.clone(), left: *budget }),
            None => inner,
        }
    }
}

impl Policies for Announce<'_, '_> {
    fn start(&mut self, call: &BehaviorCall, vocab: &Vocabulary) -> Result<Box<dyn Policy>, RuntimeError> {
        (self.hook)(&call.text(vocab));
        if !self.scripted && self.started > 0 && self.rng.chance(self.perturb) {
            self.disturb.set(true);
        }
        self.started += 1;
        let inner = match self.learned.as_mut() {
            Some((p, bound)) if bound.contains(&vocab.action_name(call.action)) => p.start(call, vocab)?,
            _ => self.inner.start(call, vocab)?,
        };
        let name = vocab.action_name(call.action);
        let mut actions = Vec::new();
        for t in self.triggers.iter_mut().filter(|t| !t.fired && t.after == name) {
            t.fired = true;
            if self.rng.chance(self.perturb) {
                actions.push(t.action.clone());
            }
        }
        if actions.is_empty() {
            return Ok(self.perceived(inner));
        }
        Ok(self.perceived(Box::new(Triggered { inner, actions, pending: self.pending.clone() })))
    }
}

pub fn run_episode(scene: &SceneSpec, vocab: &Vocabulary, ep: &EpisodeSpec, config: &ExecutorConfig) -> Result<SimEpisode, String> {
    run_episode_with(scene, vocab, ep, config, &mut |_| {})
}

/// [`run_episode`], calling `progress` with `(behavior args)` as each behavior starts.
pub fn run_episode_with(
    scene: &SceneSpec,
    vocab: &Vocabulary,
    ep: &EpisodeSpec,
    config: &ExecutorConfig,
    progress: &mut dyn FnMut(&str),
) -> Result<SimEpisode, String> {
    run_task_episode(scene, vocab, &TaskSetup::default(), ep, config, progress)
}

/// One episode of a task: its true initial state realised (the problem's
/// `:init` unless the task gives another), the scene's perturbations for
/// the task armed when `ep.perturb > 0`.
pub fn run_task_episode(
    scene: &SceneSpec,
    vocab: &Vocabulary,
    task: &TaskSetup,
    ep: &EpisodeSpec,
    config: &ExecutorConfig,
    progress: &mut dyn FnMut(&str),
) -> Result<SimEpisode, String> {
    run_task_episode_with(scene, vocab, task, ep, config, progress, Learned::default())
}

/// Learned parts of an episode's stack (`--artifacts`); what is not given
/// stays ground truth (perception) or scripted (policies).
#[derive(Default)]
pub struct Learned<'a> {
    /// Replaces the ground-truth perception; the depth camera is then on.
    pub perception: Option<&'a mut dyn Perception>,
    /// Policies for the behaviors of the set, by name.
    pub policies: Option<(&'a mut dyn Policies, &'a BTreeSet<String>)>,
}

/// [`run_task_episode`] with learned parts: a perception in place of the
/// ground truth (classifiers bound by a manifest), for which the scene's
/// depth camera adds its segmented clouds to every observation the
/// executor perceives (atoms it passes through from the observation stay
/// ground truth; `ep.noise` applies to the ground-truth perception only),
/// and learned policies for some behaviors.
pub fn run_task_episode_with(
    scene: &SceneSpec,
    vocab: &Vocabulary,
    task: &TaskSetup,
    ep: &EpisodeSpec,
    config: &ExecutorConfig,
    progress: &mut dyn FnMut(&str),
    learned: Learned<'_>,
) -> Result<SimEpisode, String> {
    let Learned { perception: learned, policies: learned_policies } = learned;
    let grounding = Grounding::new(scene, vocab)?;
    let mut world = World::new(scene.clone());
    let init = task.truth.clone().unwrap_or_else(|| init_atoms(vocab));
    realise(&mut world, vocab, &grounding, &init, ep.state)?;
    let mut rng = SplitMix64::new(ep.seed.wrapping_add(0xA5A5));
    let home = v(scene.gripper.home);
    let jitter = |r: &mut SplitMix64| (r.next_f64() as f32 - 0.5) * 0.04;
    let start = home + rapier3d::prelude::Vector::new(jitter(&mut rng), jitter(&mut rng), jitter(&mut rng) * 0.5);
    world.gripper.position = start;
    if let Some(b) = world.physics.bodies.get_mut(world.gripper.handle) {
        b.set_translation(start, true);
    }
    let steps0 = world.physics_steps;
    let mut env = SimEnv::new(world, grounding.clone());
    if ep.record {
        env.recording = Some(Vec::new());
    }
    let mut truth_perception = TruthPerception::new(&grounding, ep.noise, ep.seed ^ ep.state.wrapping_mul(0x9E37_79B9_7F4A_7C15));
    let clouds = if learned.is_some() {
        let sensor = CloudSensor::new(scene, vocab, &grounding, ep.seed ^ ep.state.wrapping_mul(0x2545_F491_4F6C_DD1D))
            .ok_or_else(|| format!("scene `{}` has no depth camera, so learned perception has no point clouds (add `depth` to its camera)", scene.name))?;
        let due = sensor.due.clone();
        env.clouds = Some(sensor);
        Some((due, config.budgets.max_behavior_steps))
    } else {
        None
    };
    let perception: &mut dyn Perception = match learned {
        Some(p) => p,
        None => &mut truth_perception,
    };
    let mut policies = ScriptedPolicies::new(scene.clone(), grounding.body_of.clone(), grounding.rules.clone());
    let disturb = std::rc::Rc::new(std::cell::Cell::new(false));
    env.disturb = Some((disturb.clone(), SplitMix64::new(ep.seed ^ ep.state.wrapping_mul(0x51_7CC1_B727_220A))));
    let triggers = scene
        .perturbations
        .iter()
        .filter(|p| p.tasks.contains(&task.name))
        .map(|p| Trigger { after: p.after.clone(), action: p.action.clone(), fired: false })
        .collect();
    let pending = env.pending.clone();
    let mut announce = Announce {
        inner: &mut policies,
        learned: match learned_policies {
            Some((p, bound)) => Some((p as &mut dyn Policies, bound)),
            None => None,
        },
        hook: progress,
        disturb,
        rng: SplitMix64::new(ep.seed.wrapping_add(ep.state << 20) ^ 0x7065_7274),
        perturb: ep.perturb,
        started: 0,
        scripted: !scene.perturbations.is_empty(),
        triggers,
        pending,
        clouds,
    };
    let mut exec = Executor::new(vocab, config.clone());
    let t0 = Instant::now();
    let report = exec
        .run(Parts { environment: &mut env, perception, policies: &mut announce, geometry: None }, &format!("{}-state{}-seed{}", scene.name, ep.state, ep.seed))
        .map_err(|e| e.message)?;
    let physics_time = t0.elapsed();
    let mut report = report;
    report.trace.faults = std::mem::take(&mut env.log);
    let truth = env.truth(vocab);
    let success = bladec_runtime::formula::eval(&vocab.problem.goal, &vocab.problem.goal_vars, vocab, &truth.atoms).unwrap_or(false);
    let w = &env.world;
    let final_poses = (0..w.bodies.len())
        .map(|i| {
            let p = w.position(i);
            [p.x, p.y, p.z, w.yaw(i)]
        })
        .collect();
    Ok(SimEpisode {
        final_poses,
        report,
        success,
        physics_steps: env.world.physics_steps - steps0,
        physics_time,
        recording: env.recording.take(),
        bodies: scene.bodies.iter().map(|b| b.name.clone()).collect(),
    })
}

/// One task's row of the evaluation (`--format json` fields).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TaskResult {
    pub task: String,
    pub category: String,
    pub episodes: usize,
    pub successes: usize,
    pub success_rate: f64,
    pub mean_replans: f64,
    pub mean_steps: f64,
    /// Why each failed episode failed (`state`, `seed`: the stop and the last behavior).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub failures: Vec<String>,
}

/// The category line of a problem file (`;; Task category: Abstract Goal`).
pub fn category_of(problem_text: &str) -> String {
    problem_text
        .lines()
        .find_map(|l| l.trim_start_matches(';').trim().strip_prefix("Task category:").map(|c| c.trim().to_string()))
        .unwrap_or_else(|| "Uncategorised".into())
}

/// Explains a failed episode: how it stopped and the last behavior run.
pub fn explain_failure(e: &SimEpisode) -> String {
    let t = &e.report.trace;
    let last = t
        .segments
        .last()
        .map(|s| format!("last behavior ({} {}){}", s.behavior, s.args.join(" "), if s.finished { "" } else { " did not finish" }))
        .unwrap_or_else(|| "no behavior ran".into());
    format!("{}: {}; {}", t.outcome.stop, t.outcome.detail, last)
}
