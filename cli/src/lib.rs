//! `bladec` (library part of the CLI crate): the top layer. It parses
//! flags, reads and writes files, renders diagnostics and sets exit codes;
//! all analysis lives in the crates below (grammar, compiler). It may depend
//! on every other bladec crate. The binary (`main.rs`) only wires real
//! stdout/stderr to [`run`], so tests drive the whole CLI in-process.
//!
//! One grammar for every command (`args.rs`): `--format human|json` for
//! reports, `-o/--out FILE` and `--out-dir DIR` for outputs, a global
//! `--color`, numeric flags checked by clap; one exit-code table
//! (`exit.rs`); nothing written into the working directory unless a flag
//! names it.

pub mod args;
pub mod atomic;
mod commands;
pub mod exit;
pub mod files;
pub mod render;
pub mod scenes;

pub use args::{ColorChoice, Format};
use args::{OutFile, ReportArgs};
use clap::{CommandFactory, FromArgMatches, Parser, Subcommand, ValueEnum};
use std::ffi::OsString;
use std::io::Write;
use std::path::PathBuf;

#[derive(Parser)]
#[command(name = "bladec", version, about = "Toolchain for BLADE behavior libraries (.bpddl, a superset of PDDL)", after_help = exit::help_text())]
struct Cli {
    /// Colour diagnostics and messages on standard error: `auto` when it is a terminal and `NO_COLOR` is unset.
    #[arg(long, value_enum, default_value = "auto", global = true)]
    color: ColorChoice,
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Emit {
    /// The typed IR as JSON, on standard output.
    Ir,
}

/// `--search`: the planner's algorithms, named and described by the
/// planner itself ([`bladec_planner::Algorithm::ALL`]), so a new search
/// needs no second list here.
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct SearchArg(pub bladec_planner::Algorithm);

impl ValueEnum for SearchArg {
    fn value_variants<'a>() -> &'a [Self] {
        const ALL: [SearchArg; bladec_planner::Algorithm::ALL.len()] = {
            let mut all = [SearchArg(bladec_planner::Algorithm::Portfolio); bladec_planner::Algorithm::ALL.len()];
            let mut i = 0;
            while i < all.len() {
                all[i] = SearchArg(bladec_planner::Algorithm::ALL[i]);
                i += 1;
            }
            all
        };
        &ALL
    }

    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        Some(clap::builder::PossibleValue::new(self.0.name()).help(self.0.summary()))
    }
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
        #[command(flatten)]
        report: ReportArgs,
        /// Also write a compiled artifact (to standard output, or to `--out`).
        #[arg(long, value_enum)]
        emit: Option<Emit>,
        /// Write the emitted artifact to this file (atomically) instead of standard output.
        #[arg(long, short, requires = "emit", value_name = "FILE", value_parser = args::out_file)]
        out: Option<OutFile>,
        /// Treat warnings as errors (exit code 1).
        #[arg(long)]
        deny_warnings: bool,
        /// For a manifest: the domain to check it against (default: its `domain` key).
        #[arg(long = "domain", value_name = "DOMAIN")]
        manifest_domain: Option<PathBuf>,
    },
    /// Pretty-print files in the canonical layout (comments are kept).
    Fmt {
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Rewrite the files in place (atomically; a file edited meanwhile is left alone).
        #[arg(long, short, conflicts_with = "check")]
        write: bool,
        /// Exit with 1 if any file is not formatted; print nothing else.
        #[arg(long)]
        check: bool,
        /// Line width to fit lists into.
        #[arg(long, default_value_t = 80, allow_negative_numbers = true, value_parser = clap::value_parser!(u32).range(1..=100_000))]
        width: u32,
    },
    /// Find a plan (FF: enforced hill-climbing, then greedy best-first search).
    Plan {
        domain: PathBuf,
        problem: PathBuf,
        #[arg(long, value_enum, default_value = "portfolio")]
        search: SearchArg,
        #[arg(long, value_enum, default_value = "ff")]
        heuristic: HeuristicArg,
        /// Which action costs the heuristic counts (plan costs are always the domain's).
        #[arg(long, value_enum, default_value = "auto")]
        heuristic_costs: HeuristicCostsArg,
        /// Seconds for the whole run (reading the input, grounding, search); more than 0, at most a year.
        #[arg(long, value_name = "SECONDS", allow_negative_numbers = true, value_parser = commands::plan::parse_time_limit)]
        time_limit: Option<f64>,
        /// MiB of peak resident memory for the whole process, checked in every phase.
        #[arg(long, value_name = "MIB", allow_negative_numbers = true, value_parser = commands::plan::parse_memory_limit)]
        memory_limit: Option<u64>,
        /// Write the plan here (atomically) instead of standard output.
        #[arg(long, short, value_name = "FILE", value_parser = args::out_file)]
        out: Option<OutFile>,
        #[command(flatten)]
        report: ReportArgs,
        /// Plan over every precondition level, not just level 1.
        #[arg(long)]
        all_levels: bool,
        /// Print each step's causal links and its level-2 checks.
        #[arg(long)]
        explain: bool,
        /// Keep the search's plan as found (no action elimination).
        #[arg(long)]
        keep_redundant: bool,
        /// After the first plan, search for cheaper ones until the time limit
        /// (restarting weighted A*), printing each better plan as it is found.
        #[arg(long)]
        anytime: bool,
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
        /// What to write: DOT text, or SVG (needs Graphviz); default: from the `--out` extension, else DOT.
        #[arg(long, value_enum)]
        out_format: Option<commands::graph::GraphFormat>,
        /// Write here (atomically) instead of standard output.
        #[arg(long, short, value_name = "FILE", value_parser = args::out_file)]
        out: Option<OutFile>,
    },
    /// Check a plan against the domain and problem, step by step (independent of the planner).
    Validate {
        domain: PathBuf,
        problem: PathBuf,
        /// A plan in IPC format: one `(action arg ...)` per line; `;` comments.
        plan: PathBuf,
        #[command(flatten)]
        report: ReportArgs,
        /// Also require the preconditions of level 2 and up at each step.
        #[arg(long)]
        all_levels: bool,
    },
    /// Run episodes through the runtime's executor: the symbolic environment with seeded faults, or the simulator (`--env sim`).
    Eval(commands::eval::EvalArgs),
    /// Abstract verification of demonstrations (the paper's Algorithm 1).
    Verify {
        domain: PathBuf,
        /// Demo files (.json), JSONL files (one demo per line), or directories of them.
        #[arg(required = true)]
        demos: Vec<PathBuf>,
        /// Take the objects of demos that list none from this problem.
        #[arg(long)]
        problem: Option<PathBuf>,
        /// Regenerate a behavior when its error rate exceeds this (0 to 1).
        #[arg(long, default_value_t = 0.2, allow_negative_numbers = true, value_parser = args::probability)]
        threshold: f64,
        #[command(flatten)]
        report: ReportArgs,
        /// Report malformed demos and skip them instead of stopping (still exit 1).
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
    /// Write behaviors from language: an LLM proposes one per annotation task,
    /// verified against the demos and regenerated from the findings.
    ///
    /// Exit codes: 0 the library verifies clean, 1 written but not clean, 2 usage, IO or model errors.
    Propose(commands::propose::ProposeArgs),
    /// Translate an instruction into a goal formula, checked against the domain, written into the problem.
    Goal(commands::goal::GoalArgs),
    /// Label atoms on frames from the behaviors (the paper's Algorithm 2).
    Annotate {
        domain: PathBuf,
        #[arg(required = true)]
        demos: Vec<PathBuf>,
        /// Write here (atomically) instead of standard output.
        #[arg(long, short, value_name = "FILE", value_parser = args::out_file)]
        out: Option<OutFile>,
        /// The label format; default: from the `--out` extension (.jsonl, .csv, .parquet), else JSONL.
        #[arg(long, value_enum)]
        out_format: Option<commands::annotate::LabelFormat>,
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
        /// Write the segmented demo here (atomically) instead of standard output.
        #[arg(long, short, value_name = "FILE", value_parser = args::out_file)]
        out: Option<OutFile>,
        /// The id of the demo written for a stream (default: the file's stem).
        #[arg(long)]
        id: Option<String>,
        /// Fully open width (default: the stream's largest).
        #[arg(long, allow_negative_numbers = true, value_parser = args::non_negative)]
        open_width: Option<f64>,
        /// Fully closed width (default: 0).
        #[arg(long, allow_negative_numbers = true, value_parser = args::non_negative)]
        closed_width: Option<f64>,
        /// How near open/closed a width must be (default: 5% of the range).
        #[arg(long, allow_negative_numbers = true, value_parser = args::positive)]
        tolerance: Option<f64>,
        /// Stable gripper states shorter than this many rows are noise.
        #[arg(long, default_value_t = 1, allow_negative_numbers = true, value_parser = clap::value_parser!(u32).range(1..))]
        min_rows: u32,
        /// Score the segmentation against this demo's primitives (its top-level
        /// `primitives`, else its segments'): name and argument agreement, boundary error.
        #[arg(long, conflicts_with_all = ["domain", "demo"])]
        reference: Option<PathBuf>,
        /// How to print the agreement report (with --reference).
        #[command(flatten)]
        report: ReportArgs,
    },
    /// Run the language server on standard input and output (for editors).
    Lsp {
        /// Accepted for clients that pass it; stdio is the only transport.
        #[arg(long)]
        stdio: bool,
    },
    /// Learn from demonstrations: state classifiers from annotate's labels, behavior policies from the segments (needs `--features torch`).
    #[command(subcommand)]
    Train(commands::train::TrainCommand),
    /// Score an artifacts.toml's classifiers against demos' ground truth (needs `--features torch`).
    Score(commands::score::ScoreArgs),
    /// Run one task episode in the physics simulator (a line per behavior; the trace with --out).
    Run(commands::sim::RunArgs),
    /// The physics simulator: evaluation over initial states x seeds, demos.
    #[command(subcommand)]
    Sim(commands::sim::SimCommand),
    /// Explain a diagnostic code, or list all codes.
    Explain {
        /// A code such as E0101.
        #[arg(conflicts_with = "list")]
        code: Option<String>,
        /// List every code with its title (the same as no code).
        #[arg(long)]
        list: bool,
    },
}

/// Where a run writes: standard output and error, whether error is a
/// terminal, and (decided from `--color` once the flags are parsed)
/// whether to colour it.
pub struct Io<'a> {
    pub out: &'a mut dyn Write,
    pub err: &'a mut dyn Write,
    pub err_is_terminal: bool,
    color: bool,
}

impl<'a> Io<'a> {
    pub fn new(out: &'a mut dyn Write, err: &'a mut dyn Write, err_is_terminal: bool) -> Self {
        Io { out, err, err_is_terminal, color: false }
    }

    /// Whether standard error is coloured (`--color`, `NO_COLOR`).
    pub fn color(&self) -> bool {
        self.color
    }
}

/// The `--color` of `args`, read before the rest is validated, so a usage
/// error is coloured (or not) as asked too.
fn color_before_parsing(args: &[OsString]) -> ColorChoice {
    let mut choice = ColorChoice::Auto;
    let mut it = args.iter().map(|a| a.to_string_lossy());
    while let Some(a) = it.next() {
        let value = match a.strip_prefix("--color") {
            Some("") => it.next().map(|v| v.into_owned()),
            Some(v) => v.strip_prefix('=').map(str::to_string),
            None => None,
        };
        if let Some(v) = value.and_then(|v| ColorChoice::from_str(&v, false).ok()) {
            choice = v;
        }
        if a == "--" {
            break;
        }
    }
    choice
}

/// Parses `args` into the CLI, with the checks clap cannot express (which
/// flags belong to which `eval --env`).
fn parse(args: &[OsString]) -> Result<Cli, clap::Error> {
    let mut cmd = Cli::command();
    let matches = cmd.try_get_matches_from_mut(args)?;
    if let Some(("eval", m)) = matches.subcommand() {
        if let Err((kind, msg)) = commands::eval::check_env_flags(m) {
            let eval = cmd.find_subcommand_mut("eval").expect("eval is a subcommand");
            return Err(eval.error(kind, msg));
        }
    }
    Cli::from_arg_matches(&matches).map_err(|e| e.format(&mut cmd))
}

/// Whether `args` parse as a command line, without running it (for the
/// test that every command line the docs show still parses).
pub fn parses(args: impl IntoIterator<Item = impl Into<OsString>>) -> Result<(), String> {
    let args: Vec<OsString> = args.into_iter().map(Into::into).collect();
    parse(&args).map(|_| ()).map_err(|e| e.render().to_string())
}

/// The flags of the (sub)command named by `path` (such as `["sim", "eval"]`),
/// long names without dashes; `None` if there is no such command.
pub fn flags_of(path: &[&str]) -> Option<Vec<String>> {
    let mut cmd = Cli::command();
    cmd.build();
    let mut at = &cmd;
    for name in path {
        at = at.get_subcommands().find(|c| c.get_name() == *name)?;
    }
    Some(at.get_arguments().filter_map(|a| a.get_long().map(str::to_string)).collect())
}

/// Runs the CLI on `args` (including the program name); returns the exit code.
pub fn run(args: impl IntoIterator<Item = impl Into<OsString> + Clone>, io: &mut Io) -> u8 {
    let args: Vec<OsString> = args.into_iter().map(Into::into).collect();
    let cli = match parse(&args) {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { exit::USAGE } else { exit::OK };
            let color = color_before_parsing(&args).enabled(io.err_is_terminal && e.use_stderr());
            let text = if color { e.render().ansi().to_string() } else { e.render().to_string() };
            let _ = if e.use_stderr() { write!(io.err, "{text}") } else { write!(io.out, "{text}") };
            return code;
        }
    };
    io.color = cli.color.enabled(io.err_is_terminal);
    match cli.command {
        Command::Check { domain, problems, report, emit: None, manifest_domain, .. }
            if domain.extension().is_some_and(|x| x == "toml") && problems.is_empty() =>
        {
            commands::artifacts::check(&domain, manifest_domain.as_deref(), report.format, io)
        }
        Command::Check { domain, problems, report, emit, out, deny_warnings, manifest_domain: _ } => {
            commands::check::run(&commands::check::Options { domain, problems, format: report.format, emit, out, deny_warnings }, io)
        }
        Command::Train(cmd) => commands::train::run(&cmd, io),
        Command::Score(args) => commands::score::run(&args, io),
        Command::Fmt { files, write, check, width } => commands::fmt::run(&files, write, check, width as usize, io),
        Command::Plan {
            domain,
            problem,
            search,
            heuristic,
            heuristic_costs,
            time_limit,
            memory_limit,
            out,
            report,
            all_levels,
            explain,
            keep_redundant,
            anytime,
        } => {
            let algorithm = search.0;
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
                format: report.format,
                all_levels,
                explain,
                keep_redundant,
                anytime,
            };
            commands::plan::run(&opts, io)
        }
        Command::Graph { domain, out_format, out } => commands::graph::run(&domain, out_format, out.as_ref(), io),
        Command::Ground { domain, problem, verbose, all_levels } => commands::plan::ground_cmd(&domain, &problem, verbose, all_levels, io),
        Command::Validate { domain, problem, plan, report, all_levels } => commands::validate::run(&domain, &problem, &plan, report.format, all_levels, io),
        Command::Eval(args) => commands::eval::run(&args, io),
        Command::Run(args) => commands::sim::run(&args, io),
        Command::Sim(cmd) => commands::sim::sim(&cmd, io),
        Command::Explain { code, list: _ } => commands::explain::run(code.as_deref(), io),
        Command::Verify { domain, demos, problem, threshold, report, keep_going, no_primitives, max_findings, no_progress } => {
            let progress = !no_progress && io.err_is_terminal;
            commands::verify::run(
                &commands::verify::VerifyOptions {
                    domain,
                    demos,
                    problem,
                    threshold,
                    format: report.format,
                    keep_going,
                    no_primitives,
                    max_findings,
                    progress,
                },
                io,
            )
        }
        Command::Propose(args) => commands::propose::run(&args, io),
        Command::Goal(args) => commands::goal::run(&args, io),
        Command::Annotate { domain, demos, out, out_format, per_frame, first_last_only, problem, keep_going, no_progress } => {
            let progress = !no_progress && io.err_is_terminal;
            commands::annotate::run(
                &commands::annotate::AnnotateOptions { domain, demos, problem, out, format: out_format, per_frame, first_last_only, keep_going, progress },
                io,
            )
        }
        Command::Segment { stream, domain, demo, out, id, open_width, closed_width, tolerance, min_rows, reference, report } => {
            let thresholds = bladec_demo::segment::Thresholds { open_width, closed_width, tolerance, min_rows: min_rows as usize };
            commands::segment::run(&commands::segment::SegmentOptions { stream, domain, demo, out, id, thresholds, reference, format: report.format }, io)
        }
        Command::Lsp { stdio: _ } => match bladec_lsp::run_stdio(io.out) {
            // 0 after `shutdown` and `exit`, 1 otherwise, as the protocol says.
            Ok(ending) => ending.exit_code(),
            Err(e) => {
                let _ = writeln!(io.err, "error: the language server stopped: {e}");
                exit::USAGE
            }
        },
    }
}
