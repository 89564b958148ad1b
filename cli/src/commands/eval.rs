//! `bladec eval --env symbolic DOMAIN PROBLEM`: episodes through the
//! runtime's executor in the symbolic environment, with seeded faults.
//! Human output is a one-screen summary; `--format json` prints exactly
//! `{"episodes", "successes", "success_rate", "mean_replans", "mean_steps",
//! "outcomes": {"goal", "budget", "dead_end"}}`.

use super::load::domain_and_problem;
use super::{EXIT_OK, EXIT_USAGE};
use crate::{Format, Io};
use bladec_runtime::testing::{evaluate, EvalConfig};
use bladec_runtime::testing::{FaultKind, Faults};
use bladec_runtime::AtomSet;
use bladec_runtime::{Budgets, ExecutorConfig, Vocabulary};
use clap::{Args, ValueEnum};
use std::path::PathBuf;
use std::time::Duration;

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum EnvArg {
    /// Ground-truth atoms changed by the behaviors' effects.
    Symbolic,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FaultArg {
    None,
    /// With probability p a behavior has no effect.
    Fail,
    /// With probability p, after a behavior, another applicable behavior happens (a person).
    Perturb,
    /// With probability p per perception, one atom is reported wrongly.
    Flip,
}

#[derive(Args)]
pub struct EvalArgs {
    /// `--env sim` runs `bladec sim eval` instead (a scene's tasks in the
    /// simulator; DOMAIN and PROBLEM are then not given).
    #[arg(long, value_enum, default_value = "symbolic")]
    pub env: EnvArg,
    pub domain: PathBuf,
    pub problem: PathBuf,
    #[arg(long, default_value_t = 20)]
    pub episodes: usize,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[arg(long, value_enum, default_value = "none")]
    pub fault: FaultArg,
    /// Probability of the fault (see --fault), in [0, 1].
    #[arg(long, default_value_t = 0.1)]
    pub fault_rate: f64,
    /// A problem file whose `:init` is the true initial state (default: the
    /// problem's own `:init`, which is also the robot's initial belief).
    #[arg(long)]
    pub truth: Option<PathBuf>,
    /// A scripted change of the truth, repeatable: `BEHAVIOR[#N]: -(atom) +(atom) ...`
    /// applies the edits after the N-th run (default 1) of BEHAVIOR, e.g.
    /// `--event "open-drawer: -(is-drawer-open drawer) -(is-visible teabag)"`.
    #[arg(long = "event")]
    pub events: Vec<String>,
    /// Replans allowed after the first plan.
    #[arg(long, default_value_t = 20)]
    pub max_replans: u32,
    /// Low-level environment steps per episode.
    #[arg(long, default_value_t = 200)]
    pub max_steps: u64,
    /// Low-level steps one behavior may take.
    #[arg(long, default_value_t = 100)]
    pub max_behavior_steps: u64,
    /// Nesting of level >= 2 subplans.
    #[arg(long, default_value_t = 3)]
    pub max_depth: u32,
    /// Wall-clock seconds per episode.
    #[arg(long, default_value_t = 30.0)]
    pub time_limit: f64,
    /// Write each episode's execution trace (demo-trace JSON) into this directory.
    #[arg(long)]
    pub traces: Option<PathBuf>,
    #[arg(long, value_enum, default_value = "human")]
    pub format: Format,
}

/// The true initial state from `--truth`, by name in the problem's world.
fn truth(args: &EvalArgs, vocab: &Vocabulary, io: &mut Io) -> Result<Option<AtomSet>, u8> {
    let Some(path) = &args.truth else { return Ok(None) };
    let loaded = domain_and_problem(&args.domain, path, io)?;
    let tv = Vocabulary::new(loaded.domain, loaded.problem);
    match vocab.atoms_of_problem(&tv) {
        Ok(t) => Ok(Some(t)),
        Err(e) => {
            let _ = writeln!(io.err, "error: {}: {e}", path.display());
            let _ = writeln!(io.err, "help: the --truth problem must declare the same objects as {}", args.problem.display());
            Err(EXIT_USAGE)
        }
    }
}

pub fn run(args: &EvalArgs, io: &mut Io) -> u8 {
    if !(0.0..=1.0).contains(&args.fault_rate) {
        let _ = writeln!(io.err, "error: --fault-rate must be in [0, 1], got {}", args.fault_rate);
        return EXIT_USAGE;
    }
    if !(args.time_limit.is_finite() && args.time_limit > 0.0) {
        let _ = writeln!(io.err, "error: --time-limit must be a positive number of seconds, got {}", args.time_limit);
        return EXIT_USAGE;
    }
    let loaded = match domain_and_problem(&args.domain, &args.problem, io) {
        Ok(l) => l,
        Err(code) => return code,
    };
    let vocab = std::sync::Arc::new(Vocabulary::new(loaded.domain, loaded.problem));
    let truth = match truth(args, &vocab, io) {
        Ok(t) => t,
        Err(code) => return code,
    };
    let mut events = Vec::new();
    for e in &args.events {
        match bladec_runtime::testing::ScriptedEvent::parse(e, &vocab) {
            Ok(ev) => events.push(ev),
            Err(msg) => {
                let _ = writeln!(io.err, "error: --event {msg}");
                return EXIT_USAGE;
            }
        }
    }
    let kind = match args.fault {
        FaultArg::None => FaultKind::None,
        FaultArg::Fail => FaultKind::Fail,
        FaultArg::Perturb => FaultKind::Perturb,
        FaultArg::Flip => FaultKind::Flip,
    };
    let mut executor = ExecutorConfig {
        budgets: Budgets {
            max_replans: args.max_replans,
            max_steps: args.max_steps,
            max_behavior_steps: args.max_behavior_steps,
            time: Duration::from_secs_f64(args.time_limit),
            max_depth: args.max_depth,
        },
        ..ExecutorConfig::default()
    };
    executor.planner.limits.time = Some(Duration::from_secs_f64(args.time_limit));
    let config = EvalConfig {
        episodes: args.episodes,
        seed: args.seed,
        faults: Faults { kind, rate: if kind == FaultKind::None { 0.0 } else { args.fault_rate } },
        executor,
        truth,
        events,
    };
    if let Some(dir) = &args.traces {
        if let Err(e) = std::fs::create_dir_all(dir) {
            let _ = writeln!(io.err, "error: cannot create {}: {e}", dir.display());
            return EXIT_USAGE;
        }
    }
    let mut write_error = None;
    let summary = evaluate(&vocab, &config, |i, e| {
        let Some(dir) = &args.traces else { return };
        let path = dir.join(format!("episode-{i:04}.json"));
        let text = match serde_json::to_string_pretty(&e.report.trace) {
            Ok(t) => t + "\n",
            Err(err) => {
                write_error.get_or_insert(format!("cannot serialise the trace: {err}"));
                return;
            }
        };
        if let Err(err) = crate::atomic::write(&path, text.as_bytes()) {
            write_error.get_or_insert(format!("cannot write {}: {err}", path.display()));
        }
    });
    let summary = match summary {
        Ok(s) => s,
        Err(e) => {
            let _ = writeln!(io.err, "error: {e}");
            return EXIT_USAGE;
        }
    };
    if let Some(e) = write_error {
        let _ = writeln!(io.err, "error: {e}");
        return EXIT_USAGE;
    }
    match args.format {
        Format::Json => {
            let _ = writeln!(io.out, "{}", serde_json::to_string(&summary).unwrap_or_default());
        }
        Format::Human => {
            let o = &summary.outcomes;
            let _ = writeln!(io.out, "{} episodes, fault {} (rate {}), seed {}", summary.episodes, kind.name(), config.faults.rate, args.seed);
            let _ = writeln!(io.out, "success: {}/{} ({:.1}%)", summary.successes, summary.episodes, summary.success_rate * 100.0);
            let _ = writeln!(io.out, "stops: goal {}, budget {}, dead end {}", o.goal, o.budget, o.dead_end);
            let _ = writeln!(io.out, "mean replans {:.2}, mean steps {:.2}", summary.mean_replans, summary.mean_steps);
        }
    }
    EXIT_OK
}
