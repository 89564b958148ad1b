//! One task episode in the simulator through the runtime's executor, and
//! the evaluation over initial states x seeds (`bladec sim eval`).

use crate::controllers::ScriptedPolicies;
use crate::env::{CloudSensor, RecordedFrame, SimEnv, TruthPerception};
use crate::sampler::{init_atoms, realise};
use crate::scene::{PerturbAction, SceneSpec};
use crate::stall::Stalls;
use crate::truth::Grounding;
use crate::world::{v, World};
use bladec_planner::rng::SplitMix64;
use bladec_runtime::AtomSet;
use bladec_runtime::{
    BehaviorCall, Budgets, ComponentError, Decision, Environment, Executor, ExecutorConfig, Observer, Parts, Perception, Policies, Policy, RunReport,
    Vocabulary,
};
use serde::Serialize;
use std::collections::BTreeSet;
use std::sync::Arc;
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
    /// A behavior that kept finishing without its effects, and why
    /// ([`crate::stall`]); `None` when none did twice in a row.
    pub stall: Option<String>,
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

/// Calls the progress hook with `(behavior args)` as each behavior starts.
struct Progress<'a, 'h>(&'a mut (dyn FnMut(&str) + 'h));

impl Observer for Progress<'_, '_> {
    fn behavior_started(&mut self, call: &BehaviorCall, _frame: u32, vocab: &Vocabulary) {
        (self.0)(&call.text(vocab));
    }
}

/// A person's disturbances as the episode runs: a random one as a behavior
/// starts (after the first), with probability `perturb`; the scene's
/// scripted ones once their behavior has finished, so the executor's next
/// perception already sees them.
struct Person {
    rng: SplitMix64,
    perturb: f64,
    /// Scripted perturbations replace the random ones when the scene has any.
    scripted: bool,
    triggers: Vec<Trigger>,
    /// Armed by the running behavior, applied as it finishes.
    armed: Vec<PerturbAction>,
}

impl Person {
    fn behavior_started(&mut self, name: &str, index: usize, env: &mut SimEnv) {
        if !self.scripted && index > 0 && self.rng.chance(self.perturb) {
            env.disturb_next = true;
        }
        self.armed.clear();
        for t in self.triggers.iter_mut().filter(|t| !t.fired && t.after == name) {
            t.fired = true;
            if self.rng.chance(self.perturb) {
                self.armed.push(t.action.clone());
            }
        }
    }
}

/// The behaviors' policies: learned ones for the behaviors a manifest
/// binds, the scripted controllers for the rest.
struct Routed<'a> {
    scripted: ScriptedPolicies,
    learned: Option<(&'a mut dyn Policies, &'a BTreeSet<String>)>,
}

impl Policies for Routed<'_> {
    fn start(&mut self, call: &BehaviorCall, vocab: &Vocabulary) -> Result<Box<dyn Policy>, ComponentError> {
        match self.learned.as_mut() {
            Some((p, bound)) if bound.contains(&vocab.action_name(call.action)) => p.start(call, vocab),
            _ => self.scripted.start(call, vocab),
        }
    }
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

pub fn run_episode(scene: &SceneSpec, vocab: &Arc<Vocabulary>, ep: &EpisodeSpec, config: &ExecutorConfig) -> Result<SimEpisode, String> {
    run_episode_with(scene, vocab, ep, config, &mut |_| {})
}

/// [`run_episode`], calling `progress` with `(behavior args)` as each behavior starts.
pub fn run_episode_with(
    scene: &SceneSpec,
    vocab: &Arc<Vocabulary>,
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
    vocab: &Arc<Vocabulary>,
    task: &TaskSetup,
    ep: &EpisodeSpec,
    config: &ExecutorConfig,
    progress: &mut dyn FnMut(&str),
) -> Result<SimEpisode, String> {
    episode(scene, vocab, task, ep, config, progress, Learned::default(), false)
}

/// [`run_task_episode`] with learned parts: a perception in place of the
/// ground truth (classifiers bound by a manifest), for which the scene's
/// depth camera adds its segmented clouds to every observation the
/// executor perceives (atoms it passes through from the observation stay
/// ground truth; `ep.noise` applies to the ground-truth perception only),
/// and learned policies for some behaviors.
pub fn run_task_episode_with(
    scene: &SceneSpec,
    vocab: &Arc<Vocabulary>,
    task: &TaskSetup,
    ep: &EpisodeSpec,
    config: &ExecutorConfig,
    progress: &mut dyn FnMut(&str),
    learned: Learned<'_>,
) -> Result<SimEpisode, String> {
    let clouds = learned.perception.is_some();
    episode(scene, vocab, task, ep, config, progress, learned, clouds)
}

/// [`run_task_episode`] with the robot's perception given by the caller (a
/// learned classifier, a Python object) instead of the scene's noisy ground
/// truth; the observations it reads still carry the true atoms and the
/// features, and `ep.noise` then has no effect.
pub fn run_task_episode_perceiving(
    scene: &SceneSpec,
    vocab: &Arc<Vocabulary>,
    task: &TaskSetup,
    ep: &EpisodeSpec,
    config: &ExecutorConfig,
    progress: &mut dyn FnMut(&str),
    perception: Option<&mut dyn Perception>,
) -> Result<SimEpisode, String> {
    episode(scene, vocab, task, ep, config, progress, Learned { perception, policies: None }, false)
}

/// The episode loop; `clouds`: the depth camera adds its clouds to the
/// observations the executor perceives.
#[allow(clippy::too_many_arguments)]
fn episode(
    scene: &SceneSpec,
    vocab: &Arc<Vocabulary>,
    task: &TaskSetup,
    ep: &EpisodeSpec,
    config: &ExecutorConfig,
    progress: &mut dyn FnMut(&str),
    learned: Learned<'_>,
    clouds: bool,
) -> Result<SimEpisode, String> {
    let Learned { perception, policies: learned_policies } = learned;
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
    if clouds {
        let sensor = CloudSensor::new(scene, vocab, &grounding, ep.seed ^ ep.state.wrapping_mul(0x2545_F491_4F6C_DD1D))
            .ok_or_else(|| format!("scene `{}` has no depth camera, so learned perception has no point clouds (add `depth` to its camera)", scene.name))?;
        env.clouds = Some(sensor);
    }
    let perception: &mut dyn Perception = match perception {
        Some(p) => p,
        None => &mut truth_perception,
    };
    let mut policies = Routed { scripted: ScriptedPolicies::new(scene.clone(), grounding.body_of.clone(), grounding.rules.clone()), learned: learned_policies };
    env.disturb = Some(SplitMix64::new(ep.seed ^ ep.state.wrapping_mul(0x51_7CC1_B727_220A)));
    let triggers = scene
        .perturbations
        .iter()
        .filter(|p| p.tasks.contains(&task.name))
        .map(|p| Trigger { after: p.after.clone(), action: p.action.clone(), fired: false })
        .collect();
    let mut person = Person {
        rng: SplitMix64::new(ep.seed.wrapping_add(ep.state << 20) ^ 0x7065_7274),
        perturb: ep.perturb,
        scripted: !scene.perturbations.is_empty(),
        triggers,
        armed: Vec::new(),
    };
    let exec = Executor::new(vocab.clone(), config.clone());
    let t0 = Instant::now();
    let parts = Parts::new(perception, &mut policies).with_observer(Progress(progress));
    let mut episode = exec.start(parts, &format!("{}-state{}-seed{}", scene.name, ep.state, ep.seed));
    let mut obs = env.observe(vocab).map_err(|e| e.to_string())?;
    let mut started = 0;
    let mut stalls = Stalls::default();
    // Actions of the running behavior and of the episode, to know which
    // observation the executor perceives next (clouds are made for those only).
    let (mut taken, mut acted) = (0u64, 0u64);
    let budgets = &config.budgets;
    loop {
        match episode.step(obs).map_err(|e| e.to_string())? {
            Decision::Act(action) => {
                if episode.behaviors_started() > started {
                    let name = episode.current_behavior().map(|c| vocab.action_name(c.action)).unwrap_or_default();
                    person.behavior_started(&name, started, &mut env);
                    started = episode.behaviors_started();
                    taken = 0;
                }
                taken += 1;
                acted += 1;
                let finishing = episode.behavior_done().then(|| episode.current_behavior().cloned()).flatten();
                if finishing.is_some() {
                    env.pending.append(&mut person.armed);
                }
                if let Some(c) = env.clouds.as_mut() {
                    c.due = episode.behavior_done() || taken >= budgets.max_behavior_steps || acted >= budgets.max_steps;
                }
                obs = env.step(&action, vocab).map_err(|e| e.to_string())?;
                if let Some(call) = &finishing {
                    stalls.behavior_finished(call, &env, vocab);
                }
            }
            Decision::Observe => obs = env.observe(vocab).map_err(|e| e.to_string())?,
            Decision::Stop(_) => break,
        }
    }
    let report = episode.finish().map_err(|e| e.to_string())?;
    let physics_time = t0.elapsed();
    let mut report = report;
    report.trace.faults = std::mem::take(&mut env.log);
    let truth = env.truth(vocab);
    let success = vocab.goal_holds(&truth.atoms);
    let w = &env.world;
    let final_poses = (0..w.bodies.len())
        .map(|i| {
            let p = w.position(i);
            [p.x, p.y, p.z, w.yaw(i)]
        })
        .collect();
    Ok(SimEpisode {
        final_poses,
        stall: stalls.diagnosis(),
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
        .demo
        .segments
        .last()
        .map(|s| format!("last behavior ({} {}){}", s.behavior, s.args.join(" "), if s.finished != Some(false) { "" } else { " did not finish" }))
        .unwrap_or_else(|| "no behavior ran".into());
    // The executor stopped believing the goal held (it perceived it so) while
    // the scene's ground truth says otherwise: perception was wrong.
    if e.report.trace.outcome.stop == "goal" {
        return format!("the executor stopped at the goal as it perceived it, but the goal does not hold in the scene (perception was wrong); {last}");
    }
    match &e.stall {
        Some(why) => format!("{}: {}; {}; {why}", t.outcome.stop, t.outcome.detail, last),
        None => format!("{}: {}; {}", t.outcome.stop, t.outcome.detail, last),
    }
}
