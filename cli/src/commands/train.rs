//! `bladec train classifiers DOMAIN --labels LABELS --demos DIR -o OUTDIR
//! [--seed S] [--epochs E]`: one state classifier per predicate from
//! Algorithm 2's labels and the demos' point clouds (feature `torch`).
//! Writes `OUTDIR/models/*.pt` and `OUTDIR/domain.bpddl` as it goes, then
//! `OUTDIR/report.json`, then `OUTDIR/artifacts.toml` last, each atomically:
//! a run that stops early leaves no manifest of its own.
//!
//! Exit codes: 0 trained; 1 bad inputs (labels, demos, domain); 2 usage or IO.

#[cfg_attr(not(feature = "torch"), allow(unused_imports))]
use super::{EXIT_ERRORS, EXIT_OK, EXIT_USAGE};
use crate::args::{self, OutDir, ReportArgs};
use crate::Io;
use clap::{Args, Subcommand, ValueEnum};
use std::path::PathBuf;

#[derive(Subcommand)]
pub enum TrainCommand {
    /// One point-cloud classifier per predicate, from annotate's labels.
    Classifiers(ClassifierArgs),
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum DeviceArg {
    /// CUDA when libtorch sees a GPU, else the CPU.
    Auto,
    Cpu,
}

#[derive(Args)]
pub struct ClassifierArgs {
    /// The behavior library the labels come from.
    pub domain: PathBuf,
    /// `bladec annotate` output (.jsonl, .csv or .parquet).
    #[arg(long)]
    pub labels: PathBuf,
    /// The demos with observations (`bladec sim demos -o DIR`).
    #[arg(long)]
    pub demos: PathBuf,
    /// Output folder (created if missing): artifacts.toml, report.json, models/, domain.bpddl.
    #[arg(short = 'o', long = "out-dir", value_name = "DIR", value_parser = args::out_dir)]
    pub out: OutDir,
    /// Seeds the held-out split, the initial weights and the batch order.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u32).range(1..=10_000))]
    pub epochs: u32,
    /// Share of demos held out for the report's scores.
    #[arg(long, default_value_t = 0.2, allow_negative_numbers = true, value_parser = args::probability)]
    pub held_out: f64,
    /// Examples drawn per epoch and predicate (at most).
    #[arg(long, default_value_t = 4096, value_parser = clap::value_parser!(u32).range(1..))]
    pub examples_per_epoch: u32,
    #[arg(long, value_enum, default_value = "auto")]
    pub device: DeviceArg,
    /// `json` prints the report on standard output.
    #[command(flatten)]
    pub report: ReportArgs,
}

pub fn run(cmd: &TrainCommand, io: &mut Io) -> u8 {
    match cmd {
        TrainCommand::Classifiers(a) => classifiers(a, io),
    }
}

#[cfg(not(feature = "torch"))]
fn classifiers(_a: &ClassifierArgs, io: &mut Io) -> u8 {
    let _ = writeln!(io.err, "error: `bladec train` trains with libtorch");
    let _ = writeln!(io.err, "help: {}", bladec_learn::NEEDS_TORCH);
    EXIT_USAGE
}

#[cfg(feature = "torch")]
fn classifiers(a: &ClassifierArgs, io: &mut Io) -> u8 {
    use bladec_learn::classifier::train::{train_classifiers, Inputs, TrainOptions};
    use bladec_learn::device::DeviceChoice;
    if a.held_out >= 1.0 {
        let _ = writeln!(io.err, "error: --held-out must be below 1 (some demos are trained on), got {}", a.held_out);
        return EXIT_USAGE;
    }
    if let Err(e) = std::fs::create_dir_all(a.out.path()) {
        let _ = writeln!(io.err, "error: cannot create {}: {e}", a.out.path().display());
        return EXIT_USAGE;
    }
    let opts = TrainOptions {
        seed: a.seed,
        epochs: a.epochs as usize,
        held_out: a.held_out,
        examples_per_epoch: a.examples_per_epoch as usize,
        device: if a.device == DeviceArg::Cpu { DeviceChoice::Cpu } else { DeviceChoice::Auto },
        ..TrainOptions::default()
    };
    let inputs = Inputs { domain: &a.domain, labels: &a.labels, demos: &a.demos, out: a.out.path() };
    let terminal = io.err_is_terminal;
    let trained = {
        let mut progress = super::progress::Stages::new(&mut *io.err, terminal);
        train_classifiers(&inputs, &opts, &mut progress)
    };
    let trained = match trained {
        Ok(t) => t,
        Err(e) => {
            let _ = writeln!(io.err, "error: {e}");
            return EXIT_ERRORS;
        }
    };
    let report = serde_json::to_string_pretty(&trained.report).unwrap_or_default() + "\n";
    for (name, text) in [("report.json", report.as_str()), ("artifacts.toml", trained.manifest.as_str())] {
        let path = a.out.path().join(name);
        if let Err(e) = crate::atomic::write(&path, text.as_bytes()) {
            let _ = writeln!(io.err, "error: cannot write {}: {e}", path.display());
            return EXIT_USAGE;
        }
    }
    match a.report.format {
        crate::Format::Json => {
            let _ = write!(io.out, "{report}");
        }
        crate::Format::Human => print_report(&trained.report, a.out.path(), io),
    }
    EXIT_OK
}

#[cfg(feature = "torch")]
fn print_report(r: &bladec_learn::report::Report, out: &std::path::Path, io: &mut Io) {
    let _ = writeln!(
        io.out,
        "{} training demos, {} held out (seed {}), {} epochs on {}; held-out frames against ground truth:",
        r.demos.train, r.demos.test, r.seed, r.epochs, r.device
    );
    let _ =
        writeln!(io.out, "{:<22} {:>8} {:>8} {:>9} {:>7} {:>7} {:>7} {:>8}", "predicate", "labels+", "labels-", "trained", "prec", "recall", "F1", "seconds");
    for p in &r.predicates {
        let (pr, rc, f1) = p.test.map_or(("-".to_string(), "-".to_string(), "-".to_string()), |s| {
            (format!("{:.3}", s.precision), format!("{:.3}", s.recall), format!("{:.3}", s.f1))
        });
        let _ = writeln!(
            io.out,
            "{:<22} {:>8} {:>8} {:>9} {pr:>7} {rc:>7} {f1:>7} {:>8.1}",
            p.name,
            p.labels.positive,
            p.labels.negative,
            if p.trained { "yes" } else { "no" },
            p.seconds
        );
    }
    for (name, s) in [("overall", &r.overall), ("unary (states)", &r.unary), ("binary (relations)", &r.binary)] {
        let _ = writeln!(io.out, "{name:<22} {:>36} {:.3} {:.3} {:.3}", "", s.precision, s.recall, s.f1);
    }
    for p in r.predicates.iter().filter(|p| !p.trained) {
        let _ = writeln!(io.out, "not trained: {}: {}", p.name, p.note);
    }
    let _ = writeln!(io.out, "{:.2} ms per perception; {:.1} s in all", r.perception_ms, r.seconds);
    let _ = writeln!(io.out, "wrote {}/artifacts.toml, report.json and models/", out.display());
}
