//! Episodes through the executor in the symbolic environment, summarised
//! (`bladec eval --env symbolic` and the fault-injection bench use this).

use super::symbolic::{Faults, ReadingsPerception, ScriptedEvent, SymbolicEnv, SymbolicPolicies};
use crate::{AtomSet, Executor, ExecutorConfig, NoObserver, Observer, Parts, RunReport, RuntimeError, Stop, Vocabulary};
use bladec_planner::rng::SplitMix64;
use serde::Serialize;
use std::sync::Arc;

#[derive(Clone, Debug)]
pub struct EvalConfig {
    pub episodes: usize,
    pub seed: u64,
    pub faults: Faults,
    pub executor: ExecutorConfig,
    /// The true initial state; the problem's `:init` (the robot's initial
    /// belief) when `None`.
    pub truth: Option<AtomSet>,
    pub events: Vec<ScriptedEvent>,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct OutcomeCounts {
    pub goal: usize,
    pub budget: usize,
    pub dead_end: usize,
}

/// The `--format json` of `bladec eval --env symbolic`, field for field.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    pub episodes: usize,
    pub successes: usize,
    pub success_rate: f64,
    pub mean_replans: f64,
    pub mean_steps: f64,
    pub outcomes: OutcomeCounts,
}

/// One episode's result: the executor's report, whether the goal truly
/// holds at the end, and the environment's fault log.
#[derive(Clone, Debug)]
pub struct Episode {
    pub report: RunReport,
    pub success: bool,
    pub faults: Vec<String>,
}

/// The seed of episode `i`: decorrelated from neighbouring base seeds.
pub fn episode_seed(seed: u64, i: usize) -> u64 {
    let mut r = SplitMix64::new(seed ^ (i as u64).wrapping_mul(0xD1B5_4A32_D192_ED03));
    r.next_u64()
}

pub fn run_episode(vocab: &Arc<Vocabulary>, config: &EvalConfig, i: usize) -> Result<Episode, RuntimeError> {
    run_episode_observed(vocab, config, i, &mut NoObserver)
}

/// [`run_episode`], reporting to `observer`.
pub fn run_episode_observed(vocab: &Arc<Vocabulary>, config: &EvalConfig, i: usize, observer: &mut dyn Observer) -> Result<Episode, RuntimeError> {
    let truth = config.truth.clone().unwrap_or_else(|| vocab.initial_atoms());
    let mut env = SymbolicEnv::new(vocab, truth, config.faults, episode_seed(config.seed, i))?.with_events(config.events.clone(), vocab)?;
    let exec = Executor::new(vocab.clone(), config.executor.clone());
    let parts = Parts::new(ReadingsPerception, SymbolicPolicies).with_observer(observer);
    let mut report = exec.run(&mut env, parts, &format!("episode-{i}"))?;
    let success = report.stop == Stop::Goal && vocab.goal_holds(env.truth());
    report.trace.faults = env.log.clone();
    Ok(Episode { report, success, faults: env.log })
}

/// Runs `config.episodes` episodes, calling `each` on every one (to write traces).
pub fn evaluate(vocab: &Arc<Vocabulary>, config: &EvalConfig, each: impl FnMut(usize, &Episode)) -> Result<Summary, RuntimeError> {
    evaluate_observed(vocab, config, &mut NoObserver, each)
}

/// [`evaluate`], every episode reporting to the one `observer`.
pub fn evaluate_observed(
    vocab: &Arc<Vocabulary>,
    config: &EvalConfig,
    observer: &mut dyn Observer,
    mut each: impl FnMut(usize, &Episode),
) -> Result<Summary, RuntimeError> {
    let mut outcomes = OutcomeCounts::default();
    let (mut successes, mut replans, mut steps) = (0usize, 0u64, 0u64);
    for i in 0..config.episodes {
        let e = run_episode_observed(vocab, config, i, observer)?;
        match e.report.stop.category() {
            "goal" => outcomes.goal += 1,
            "dead_end" => outcomes.dead_end += 1,
            _ => outcomes.budget += 1,
        }
        successes += e.success as usize;
        replans += e.report.replans as u64;
        steps += e.report.steps;
        each(i, &e);
    }
    let n = config.episodes.max(1) as f64;
    Ok(Summary {
        episodes: config.episodes,
        successes,
        success_rate: successes as f64 / n,
        mean_replans: replans as f64 / n,
        mean_steps: steps as f64 / n,
        outcomes,
    })
}
