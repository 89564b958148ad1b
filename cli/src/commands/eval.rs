//! `bladec eval --env symbolic DOMAIN PROBLEM`: episodes through the
//! runtime's executor in the symbolic environment, with seeded faults;
//! `bladec eval --env sim` is `bladec sim eval` (the flags of the other
//! environment are refused, not ignored). Both exit 1 below `--min-success`.
//! Human output is a one-screen summary; `--format json` prints exactly
//! `{"episodes", "successes", "success_rate", "mean_replans", "mean_steps",
//! "outcomes": {"goal", "budget", "dead_end"}}`.

use super::load::domain_and_problem;
use super::{EXIT_ERRORS, EXIT_OK, EXIT_USAGE};
use crate::args::{self, OutDir, ReportArgs};
use crate::{Format, Io};
use bladec_runtime::testing::{evaluate_observed, EvalConfig};
use bladec_runtime::testing::{FaultKind, Faults};
use bladec_runtime::AtomSet;
use bladec_runtime::{Budgets, ExecutorConfig, Observer, Vocabulary};
use clap::{Args, ValueEnum};
use std::path::{Path, PathBuf};
use std::time::Duration;

#[derive(Clone, Copy, PartialEq, Eq, Debug, ValueEnum)]
pub enum EnvArg {
    /// Ground-truth atoms changed by the behaviors' effects (DOMAIN PROBLEM, seeded faults).
    Symbolic,
    /// The physics simulator: a scene's tasks over initial states x seeds (as `bladec sim eval`).
    Sim,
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

/// What every evaluation prints and how it exits.
#[derive(Args)]
pub struct OutcomeArgs {
    #[command(flatten)]
    pub report: ReportArgs,
    /// Exit 1 when a task's success rate is below this (0 to 1; the default 1 asks every episode to succeed).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true, value_parser = args::probability, value_name = "RATE")]
    pub min_success: f64,
}

impl OutcomeArgs {
    /// The exit code for these success rates.
    pub fn exit_code(&self, rates: impl IntoIterator<Item = f64>) -> u8 {
        if rates.into_iter().any(|r| r < self.min_success) {
            EXIT_ERRORS
        } else {
            EXIT_OK
        }
    }
}

#[derive(Args)]
pub struct EvalArgs {
    /// Where the episodes run.
    #[arg(long, value_enum, default_value = "symbolic")]
    pub env: EnvArg,
    /// The domain (needed with `--env symbolic`).
    pub domain: Option<PathBuf>,
    /// The problem: the task and the robot's initial belief (needed with `--env symbolic`).
    pub problem: Option<PathBuf>,
    #[command(flatten)]
    pub symbolic: SymbolicArgs,
    #[command(flatten)]
    pub sim: super::sim::SimEvalOptions,
    #[command(flatten)]
    pub outcome: OutcomeArgs,
}

#[derive(Args)]
#[command(next_help_heading = "Symbolic environment (--env symbolic)")]
pub struct SymbolicArgs {
    #[arg(long, default_value_t = 20, allow_negative_numbers = true, value_parser = clap::value_parser!(u64).range(1..=10_000_000))]
    pub episodes: u64,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[arg(long, value_enum, default_value = "none")]
    pub fault: FaultArg,
    /// Probability of the fault (see --fault), in [0, 1].
    #[arg(long, default_value_t = 0.1, allow_negative_numbers = true, value_parser = args::probability)]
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
    /// Wall-clock seconds per episode (a number above 0).
    #[arg(long, default_value = "30", allow_negative_numbers = true, value_parser = args::seconds, value_name = "SECONDS")]
    pub time_limit: Duration,
    /// Write each episode's execution trace (demo-trace JSON, `episode-NNNN.json`) into this folder.
    #[arg(long, value_name = "DIR", value_parser = args::out_dir)]
    pub out_dir: Option<OutDir>,
}

/// The flags given on the command line that `--env` does not use: an
/// error, so that `--env sim --fault flip` does not silently ignore the
/// fault. Also requires DOMAIN and PROBLEM with `--env symbolic` (clap's
/// `required_if_eq` does not see a default value).
pub fn check_env_flags(m: &clap::ArgMatches) -> Result<(), (clap::error::ErrorKind, String)> {
    use clap::error::ErrorKind;
    use clap::parser::ValueSource;
    let env = m.get_one::<EnvArg>("env").copied().unwrap_or(EnvArg::Symbolic);
    let on_command_line = |id: &str| m.try_get_raw(id).is_ok() && m.value_source(id) == Some(ValueSource::CommandLine);
    let given = |cmd: clap::Command| -> Vec<String> {
        cmd.get_arguments()
            .filter(|a| on_command_line(a.get_id().as_str()))
            .map(|a| a.get_long().map_or_else(|| a.get_id().as_str().to_uppercase(), |l| format!("--{l}")))
            .collect()
    };
    let (unused, other) = match env {
        EnvArg::Symbolic => {
            let missing: Vec<&str> = ["DOMAIN", "PROBLEM"].into_iter().filter(|p| !on_command_line(&p.to_lowercase())).collect();
            if !missing.is_empty() {
                return Err((
                    ErrorKind::MissingRequiredArgument,
                    format!("`--env symbolic` needs {} (or `--env sim` for the simulator)", missing.join(" and ")),
                ));
            }
            (given(super::sim::SimEvalOptions::augment_args(clap::Command::new("sim"))), "sim")
        }
        EnvArg::Sim => {
            let mut u: Vec<String> = ["domain", "problem"].into_iter().filter(|p| on_command_line(p)).map(str::to_uppercase).collect();
            u.extend(given(SymbolicArgs::augment_args(clap::Command::new("symbolic"))));
            (u, "symbolic")
        }
    };
    if unused.is_empty() {
        return Ok(());
    }
    let what = if env == EnvArg::Sim { "the simulator runs its scene's tasks (`--scene`)" } else { "the symbolic environment runs DOMAIN PROBLEM" };
    let verb = if unused.len() == 1 { "applies" } else { "apply" };
    Err((ErrorKind::ArgumentConflict, format!("{} only {verb} with `--env {other}`; {what}", unused.join(", "))))
}

/// The true initial state from `--truth`, by name in the problem's world.
fn truth(domain: &Path, problem: &Path, args: &SymbolicArgs, vocab: &Vocabulary, io: &mut Io) -> Result<Option<AtomSet>, u8> {
    let Some(path) = &args.truth else { return Ok(None) };
    let loaded = domain_and_problem(domain, path, io)?;
    let tv = Vocabulary::new(loaded.domain, loaded.problem);
    match vocab.atoms_of_problem(&tv) {
        Ok(t) => Ok(Some(t)),
        Err(e) => {
            let _ = writeln!(io.err, "error: {}: {e}", path.display());
            let _ = writeln!(io.err, "help: the --truth problem must declare the same objects as {}", problem.display());
            Err(EXIT_USAGE)
        }
    }
}

pub fn run(a: &EvalArgs, io: &mut Io) -> u8 {
    match (a.env, &a.domain, &a.problem) {
        (EnvArg::Sim, _, _) => super::sim::eval(&a.sim, &a.outcome, io),
        (EnvArg::Symbolic, Some(domain), Some(problem)) => symbolic(domain, problem, &a.symbolic, &a.outcome, io),
        // `check_env_flags` refuses this when the flags are parsed.
        (EnvArg::Symbolic, _, _) => {
            let _ = writeln!(io.err, "error: `--env symbolic` needs DOMAIN and PROBLEM");
            EXIT_USAGE
        }
    }
}

fn symbolic(domain: &Path, problem: &Path, args: &SymbolicArgs, outcome: &OutcomeArgs, io: &mut Io) -> u8 {
    let loaded = match domain_and_problem(domain, problem, io) {
        Ok(l) => l,
        Err(code) => return code,
    };
    let vocab = std::sync::Arc::new(Vocabulary::new(loaded.domain, loaded.problem));
    let truth = match truth(domain, problem, args, &vocab, io) {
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
            time: args.time_limit,
            max_depth: args.max_depth,
        },
        ..ExecutorConfig::default()
    };
    executor.planner.limits.time = Some(args.time_limit);
    let config = EvalConfig {
        // At most 10^7 (clap checks), which every usize holds.
        episodes: usize::try_from(args.episodes).unwrap_or(usize::MAX),
        seed: args.seed,
        faults: Faults { kind, rate: if kind == FaultKind::None { 0.0 } else { args.fault_rate } },
        executor,
        truth,
        events,
    };
    let traces = args.out_dir.as_ref().map(OutDir::path);
    if let Some(dir) = traces {
        if let Err(e) = std::fs::create_dir_all(dir) {
            let _ = writeln!(io.err, "error: cannot create {}: {e}", dir.display());
            return EXIT_USAGE;
        }
    }
    let mut write_error = None;
    let mut behaviors = BehaviorCounts::default();
    let summary = evaluate_observed(&vocab, &config, &mut behaviors, |i, e| {
        let Some(dir) = traces else { return };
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
    match outcome.report.format {
        Format::Json => {
            let _ = writeln!(io.out, "{}", serde_json::to_string(&summary).unwrap_or_default());
        }
        Format::Human => {
            let o = &summary.outcomes;
            let _ = writeln!(io.out, "{} episodes, fault {} (rate {}), seed {}", summary.episodes, kind.name(), config.faults.rate, args.seed);
            let _ = writeln!(io.out, "success: {}/{} ({:.1}%)", summary.successes, summary.episodes, summary.success_rate * 100.0);
            let _ = writeln!(io.out, "stops: goal {}, budget {}, dead end {}", o.goal, o.budget, o.dead_end);
            let _ = writeln!(io.out, "mean replans {:.2}, mean steps {:.2}", summary.mean_replans, summary.mean_steps);
            behaviors.write(io);
        }
    }
    outcome.exit_code([summary.success_rate])
}

/// How often each behavior ran over all episodes, and how often its
/// policy ran out of steps (from the executor's observer).
#[derive(Default)]
struct BehaviorCounts {
    /// Behavior name -> (runs, unfinished).
    runs: std::collections::BTreeMap<String, (usize, usize)>,
}

impl Observer for BehaviorCounts {
    fn behavior_ended(&mut self, segment: &bladec_demo::Segment) {
        let e = self.runs.entry(segment.behavior.clone()).or_default();
        e.0 += 1;
        e.1 += usize::from(segment.finished == Some(false));
    }
}

impl BehaviorCounts {
    fn write(&self, io: &mut Io) {
        let total: usize = self.runs.values().map(|r| r.0).sum();
        let mut top: Vec<(&String, &(usize, usize))> = self.runs.iter().collect();
        top.sort_by(|a, b| b.1 .0.cmp(&a.1 .0).then(a.0.cmp(b.0)));
        let list: Vec<String> = top.iter().take(5).map(|(n, (r, u))| if *u > 0 { format!("{n} {r} ({u} unfinished)") } else { format!("{n} {r}") }).collect();
        let _ = writeln!(io.out, "behaviors run: {total} ({}{})", list.join(", "), if top.len() > 5 { ", ..." } else { "" });
    }
}
