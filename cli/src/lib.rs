//! `bladec` (library part of the CLI crate): the top layer. It parses
//! flags, reads and writes files, renders diagnostics and sets exit codes;
//! all analysis lives in the crates below (grammar, compiler). It may depend
//! on every other bladec crate. The binary (`main.rs`) only wires real
//! stdout/stderr to [`run`], so tests drive the whole CLI in-process.
//!
//! Exit codes: 0 success, 1 the input has errors (or warnings with
//! `--deny-warnings`), 2 usage or IO error.

pub mod atomic;
mod commands;
pub mod files;
pub mod render;

use clap::{Parser, Subcommand, ValueEnum};
use std::ffi::OsString;
use std::io::Write;
use std::path::PathBuf;

#[derive(Parser)]
#[command(name = "bladec", version, about = "Toolchain for BLADE behavior libraries (.bpddl, a superset of PDDL)")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    Human,
    Json,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ColorChoice {
    Auto,
    Always,
    Never,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Emit {
    /// The typed IR as JSON, on standard output.
    Ir,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SearchArg {
    /// Enforced hill-climbing, then greedy best-first search (FF).
    Ff,
    /// Enforced hill-climbing only (incomplete).
    Ehc,
    /// Greedy best-first search with preferred operators.
    Gbfs,
    /// A* (optimal with --heuristic max or blind).
    Astar,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum HeuristicCostsArg {
    /// Unit costs for the greedy searches (as FF), action costs for A*.
    Auto,
    /// The domain's action costs.
    Action,
    /// Every action costs 1.
    Unit,
    /// Every action costs its cost plus 1 (LAMA's `plusone`).
    PlusOne,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum HeuristicArg {
    Ff,
    Add,
    Max,
    Blind,
    /// LM-cut: admissible and tight, for optimal A* (STRIPS tasks).
    Lmcut,
}

#[derive(Subcommand)]
enum Command {
    /// Parse, resolve and type-check a domain and its problems, or validate an artifacts.toml.
    Check {
        /// The domain file (.bpddl or .pddl), or an artifact manifest (.toml).
        domain: PathBuf,
        /// Problem files, each checked against the domain.
        problems: Vec<PathBuf>,
        /// How to print diagnostics.
        #[arg(long, value_enum, default_value = "human")]
        format: Format,
        /// Also write a compiled artifact to standard output.
        #[arg(long, value_enum)]
        emit: Option<Emit>,
        /// Write the emitted artifact to this file (atomically) instead of standard output.
        #[arg(long, short, requires = "emit")]
        out: Option<PathBuf>,
        /// Treat warnings as errors (exit code 1).
        #[arg(long)]
        deny_warnings: bool,
        #[arg(long, value_enum, default_value = "auto")]
        color: ColorChoice,
        /// For a manifest: the domain to check it against (default: its `domain` key).
        #[arg(long = "domain", value_name = "DOMAIN")]
        manifest_domain: Option<PathBuf>,
    },
    /// Pretty-print files in the canonical layout (comments are kept).
    Fmt {
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Rewrite the files in place (atomically) instead of printing.
        #[arg(long, short, conflicts_with = "check")]
        write: bool,
        /// Exit with 1 if any file is not formatted; print nothing else.
        #[arg(long)]
        check: bool,
        /// Line width to fit lists into.
        #[arg(long, default_value_t = 80)]
        width: usize,
    },
    /// Find a plan (FF: enforced hill-climbing, then greedy best-first search).
    ///
    /// Exit codes: 0 plan found, 1 input errors, 2 usage/IO, 3 proven unsolvable,
    /// 4 time limit, 5 memory limit, 6 an incomplete search gave up.
    Plan {
        domain: PathBuf,
        problem: PathBuf,
        #[arg(long, value_enum, default_value = "ff")]
        search: SearchArg,
        #[arg(long, value_enum, default_value = "ff")]
        heuristic: HeuristicArg,
        /// Which action costs the heuristic counts (plan costs are always the domain's).
        #[arg(long, value_enum, default_value = "auto")]
        heuristic_costs: HeuristicCostsArg,
        /// Seconds (grounding included).
        #[arg(long)]
        time_limit: Option<f64>,
        /// MiB for the search's state tables.
        #[arg(long)]
        memory_limit: Option<u64>,
        /// Write the plan here (atomically) instead of standard output.
        #[arg(long, short)]
        out: Option<PathBuf>,
        #[arg(long, value_enum, default_value = "human")]
        format: Format,
        /// Plan over every precondition level, not just level 1.
        #[arg(long)]
        all_levels: bool,
        /// Print each step's causal links and its level-2 checks.
        #[arg(long)]
        explain: bool,
        /// Keep the search's plan as found (no action elimination).
        #[arg(long)]
        keep_redundant: bool,
    },
    /// Show the grounded task: counts, or everything with --verbose.
    Ground {
        domain: PathBuf,
        problem: PathBuf,
        #[arg(long, short)]
        verbose: bool,
        #[arg(long)]
        all_levels: bool,
    },
    /// Draw the behavior dependency graph (A -> B when an effect of A can satisfy a precondition of B).
    Graph {
        domain: PathBuf,
        #[arg(long, value_enum, default_value = "dot")]
        format: commands::graph::GraphFormat,
        /// Write here (atomically) instead of standard output.
        #[arg(long, short)]
        out: Option<PathBuf>,
    },
    /// Check a plan against the domain and problem, step by step (independent of the planner).
    Validate {
        domain: PathBuf,
        problem: PathBuf,
        /// A plan in IPC format: one `(action arg ...)` per line; `;` comments.
        plan: PathBuf,
        #[arg(long, value_enum, default_value = "human")]
        format: Format,
        /// Also require the preconditions of level 2 and up at each step.
        #[arg(long)]
        all_levels: bool,
    },
    /// Run episodes through the runtime's executor (symbolic environment, seeded faults).
    Eval(commands::eval::EvalArgs),
    /// Abstract verification of demonstrations (the paper's Algorithm 1).
    ///
    /// Exit codes: 0 no behavior needs regenerating, 1 some behavior does (or
    /// a demo is malformed, without --keep-going), 2 usage or IO.
    Verify {
        domain: PathBuf,
        /// Demo files (.json), JSONL files (one demo per line), or directories of them.
        #[arg(required = true)]
        demos: Vec<PathBuf>,
        /// Take the objects of demos that list none from this problem.
        #[arg(long)]
        problem: Option<PathBuf>,
        /// Regenerate a behavior when its error rate exceeds this.
        #[arg(long, default_value_t = 0.2)]
        threshold: f64,
        #[arg(long, value_enum, default_value = "human")]
        format: Format,
        /// Report malformed demos and skip them instead of stopping.
        #[arg(long)]
        keep_going: bool,
        /// Skip the primitive-level checks (bodies, gripper automaton).
        #[arg(long)]
        no_primitives: bool,
        /// Findings shown in human output.
        #[arg(long, default_value_t = 50)]
        max_findings: usize,
        /// Never draw a progress bar.
        #[arg(long)]
        no_progress: bool,
    },
    /// Label atoms on frames from the behaviors (the paper's Algorithm 2).
    Annotate {
        domain: PathBuf,
        #[arg(required = true)]
        demos: Vec<PathBuf>,
        /// Write here (atomically); the format follows the extension (.jsonl, .csv, .parquet).
        #[arg(long, short)]
        out: Option<PathBuf>,
        #[arg(long, value_enum)]
        format: Option<commands::annotate::LabelFormat>,
        /// One row per atom and frame instead of frame ranges.
        #[arg(long)]
        per_frame: bool,
        /// The ablation baseline: labels only on each segment's first and last frame.
        #[arg(long)]
        first_last_only: bool,
        #[arg(long)]
        problem: Option<PathBuf>,
        #[arg(long)]
        keep_going: bool,
        #[arg(long)]
        no_progress: bool,
    },
    /// Segment a proprioception stream into contact primitives, or re-segment a demo by body.
    Segment {
        /// Rows `t,gripper_width,contact[,support]` as CSV (with a header) or JSONL.
        stream: Option<PathBuf>,
        /// With --demo: move each segment onto the primitives matching its behavior's body.
        #[arg(long)]
        domain: Option<PathBuf>,
        #[arg(long)]
        demo: Option<PathBuf>,
        #[arg(long, short)]
        out: Option<PathBuf>,
        /// The id of the demo written for a stream (default: the file's stem).
        #[arg(long)]
        id: Option<String>,
        /// Fully open width (default: the stream's largest).
        #[arg(long)]
        open_width: Option<f64>,
        /// Fully closed width (default: 0).
        #[arg(long)]
        closed_width: Option<f64>,
        /// How near open/closed a width must be (default: 5% of the range).
        #[arg(long)]
        tolerance: Option<f64>,
        /// Stable gripper states shorter than this many rows are noise.
        #[arg(long, default_value_t = 1)]
        min_rows: usize,
        /// Score the segmentation against this demo's primitives (its top-level
        /// `primitives`, else its segments'): name and argument agreement, boundary error.
        #[arg(long, conflicts_with_all = ["domain", "demo"])]
        reference: Option<PathBuf>,
        /// Output format of the agreement report (with --reference).
        #[arg(long, value_enum, default_value = "human")]
        format: Format,
    },
    /// Run the language server on standard input and output (for editors).
    Lsp {
        /// Accepted for clients that pass it; stdio is the only transport.
        #[arg(long)]
        stdio: bool,
    },
    /// Learn from demonstrations: state classifiers from annotate's labels (needs `--features torch`).
    #[command(subcommand)]
    Train(commands::train::TrainCommand),
    /// Score an artifacts.toml's classifiers against demos' ground truth (needs `--features torch`).
    Score(commands::score::ScoreArgs),
    /// Run one task episode in the physics simulator (a line per behavior, the trace written).
    Run(commands::sim::RunArgs),
    /// The physics simulator: evaluation over initial states x seeds, demos.
    #[command(subcommand)]
    Sim(commands::sim::SimCommand),
    /// Explain a diagnostic code, or list all codes.
    Explain {
        /// A code such as E0101.
        code: Option<String>,
    },
}

/// Where a run writes: standard output and error, and whether error is a
/// terminal (for `--color auto`).
pub struct Io<'a> {
    pub out: &'a mut dyn Write,
    pub err: &'a mut dyn Write,
    pub err_is_terminal: bool,
}

/// Runs the CLI on `args` (including the program name); returns the exit code.
pub fn run(args: impl IntoIterator<Item = impl Into<OsString> + Clone>, io: &mut Io) -> u8 {
    let cli = match Cli::try_parse_from(commands::sim::route_eval_env_sim(args.into_iter().map(Into::into).collect())) {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { commands::EXIT_USAGE } else { commands::EXIT_OK };
            let text = if io.err_is_terminal { e.render().ansi().to_string() } else { e.render().to_string() };
            let _ = if e.use_stderr() { write!(io.err, "{text}") } else { write!(io.out, "{text}") };
            return code;
        }
    };
    match cli.command {
        Command::Check { domain, problems, format, emit: None, manifest_domain, .. }
            if domain.extension().is_some_and(|x| x == "toml") && problems.is_empty() =>
        {
            commands::artifacts::check(&domain, manifest_domain.as_deref(), format, io)
        }
        Command::Check { domain, problems, format, emit, out, deny_warnings, color, manifest_domain: _ } => {
            commands::check::run(&commands::check::Options { domain, problems, format, emit, out, deny_warnings, color }, io)
        }
        Command::Train(cmd) => commands::train::run(&cmd, io),
        Command::Score(args) => commands::score::run(&args, io),
        Command::Fmt { files, write, check, width } => commands::fmt::run(&files, write, check, width, io),
        Command::Plan { domain, problem, search, heuristic, heuristic_costs, time_limit, memory_limit, out, format, all_levels, explain, keep_redundant } => {
            let algorithm = match search {
                SearchArg::Ff => bladec_planner::Algorithm::Ff,
                SearchArg::Ehc => bladec_planner::Algorithm::Ehc,
                SearchArg::Gbfs => bladec_planner::Algorithm::Gbfs,
                SearchArg::Astar => bladec_planner::Algorithm::Astar,
            };
            let heuristic = match heuristic {
                HeuristicArg::Ff => bladec_planner::HeuristicKind::Ff,
                HeuristicArg::Add => bladec_planner::HeuristicKind::Add,
                HeuristicArg::Max => bladec_planner::HeuristicKind::Max,
                HeuristicArg::Blind => bladec_planner::HeuristicKind::Blind,
                HeuristicArg::Lmcut => bladec_planner::HeuristicKind::LmCut,
            };
            let heuristic_costs = match heuristic_costs {
                HeuristicCostsArg::Auto => bladec_planner::HeuristicCosts::Auto,
                HeuristicCostsArg::Action => bladec_planner::HeuristicCosts::Action,
                HeuristicCostsArg::Unit => bladec_planner::HeuristicCosts::Unit,
                HeuristicCostsArg::PlusOne => bladec_planner::HeuristicCosts::PlusOne,
            };
            let opts = commands::plan::PlanOptions {
                domain,
                problem,
                algorithm,
                heuristic,
                heuristic_costs,
                time_limit,
                memory_limit_mb: memory_limit,
                out,
                format,
                all_levels,
                explain,
                keep_redundant,
            };
            commands::plan::run(&opts, io)
        }
        Command::Graph { domain, format, out } => commands::graph::run(&domain, format, out.as_ref(), io),
        Command::Ground { domain, problem, verbose, all_levels } => commands::plan::ground_cmd(&domain, &problem, verbose, all_levels, io),
        Command::Validate { domain, problem, plan, format, all_levels } => commands::validate::run(&domain, &problem, &plan, format, all_levels, io),
        Command::Eval(args) => commands::eval::run(&args, io),
        Command::Run(args) => commands::sim::run(&args, io),
        Command::Sim(cmd) => commands::sim::sim(&cmd, io),
        Command::Explain { code } => commands::explain::run(code.as_deref(), io),
        Command::Verify { domain, demos, problem, threshold, format, keep_going, no_primitives, max_findings, no_progress } => {
            let progress = !no_progress && io.err_is_terminal;
            commands::verify::run(
                &commands::verify::VerifyOptions { domain, demos, problem, threshold, format, keep_going, no_primitives, max_findings, progress },
                io,
            )
        }
        Command::Annotate { domain, demos, out, format, per_frame, first_last_only, problem, keep_going, no_progress } => {
            let progress = !no_progress && io.err_is_terminal;
            commands::annotate::run(
                &commands::annotate::AnnotateOptions { domain, demos, problem, out, format, per_frame, first_last_only, keep_going, progress },
                io,
            )
        }
        Command::Segment { stream, domain, demo, out, id, open_width, closed_width, tolerance, min_rows, reference, format } => {
            let thresholds = bladec_demo::segment::Thresholds { open_width, closed_width, tolerance, min_rows };
            commands::segment::run(&commands::segment::SegmentOptions { stream, domain, demo, out, id, thresholds, reference, format }, io)
        }
        Command::Lsp { stdio: _ } => match bladec_lsp::run_stdio(io.out) {
            Ok(()) => commands::EXIT_OK,
            Err(e) => {
                let _ = writeln!(io.err, "error: the language server stopped: {e}");
                commands::EXIT_USAGE
            }
        },
    }
}
