//! `bladec score --artifacts A.toml DEMOS... [--format json]`: the bound
//! classifiers against the demos' ground truth, frame by frame through the
//! runtime's batched perception (`bladec_learn::score`). JSON:
//! `{"predicates": [{"name", "tp", "fp", "fn", "tn", "precision", "recall",
//! "f1"}], "overall": {...}, "unary": {...}, "binary": {...}}`.
//!
//! Exit codes: 0 scored; 1 a bad manifest or demo; 2 usage or IO.

#[cfg_attr(not(feature = "torch"), allow(unused_imports))]
use super::{EXIT_ERRORS, EXIT_USAGE};
use crate::args::ReportArgs;
use crate::Io;
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct ScoreArgs {
    /// The manifest (`bladec train classifiers -o DIR` writes DIR/artifacts.toml).
    #[arg(long)]
    pub artifacts: PathBuf,
    /// Demo folders or trace files (ID.json) with observations beside them.
    #[arg(required = true)]
    pub demos: Vec<PathBuf>,
    /// The domain (default: the manifest's `domain`).
    #[arg(long)]
    pub domain: Option<PathBuf>,
    #[command(flatten)]
    pub report: ReportArgs,
}

#[cfg(not(feature = "torch"))]
pub fn run(_a: &ScoreArgs, io: &mut Io) -> u8 {
    let _ = writeln!(io.err, "error: `bladec score` runs the TorchScript classifiers with libtorch");
    let _ = writeln!(io.err, "help: {}", bladec_learn::NEEDS_TORCH);
    EXIT_USAGE
}

#[cfg(feature = "torch")]
pub fn run(a: &ScoreArgs, io: &mut Io) -> u8 {
    use bladec_runtime::manifest::Manifest;
    let domain = match (&a.domain, Manifest::declared_domain(&a.artifacts)) {
        (Some(d), _) => d.clone(),
        (None, Ok(Some(d))) => d,
        (None, Ok(None)) => {
            let _ = writeln!(io.err, "error: {} names no domain; give it with --domain", a.artifacts.display());
            return EXIT_USAGE;
        }
        (None, Err(e)) => {
            let _ = writeln!(io.err, "error: {e}");
            return EXIT_ERRORS;
        }
    };
    let (domain_src, manifest) = match (std::fs::read_to_string(&domain), std::fs::read_to_string(&a.artifacts)) {
        (Ok(d), Ok(m)) => (d, m),
        (Err(e), _) => {
            let _ = writeln!(io.err, "error: cannot read the domain {}: {e}", domain.display());
            return EXIT_USAGE;
        }
        (_, Err(e)) => {
            let _ = writeln!(io.err, "error: cannot read {}: {e}", a.artifacts.display());
            return EXIT_USAGE;
        }
    };
    let data = match bladec_learn::dataset::Dataset::read_all(&a.demos) {
        Ok(d) => d,
        Err(e) => {
            let _ = writeln!(io.err, "error: {e}");
            return EXIT_ERRORS;
        }
    };
    let demos: Vec<&bladec_learn::dataset::DemoData> = data.demos.iter().collect();
    let terminal = io.err_is_terminal;
    let tally = {
        let mut progress = super::progress::Stages::new(&mut *io.err, terminal);
        bladec_learn::score::score(&a.artifacts, &manifest, &domain_src, &demos, &mut bladec_runtime::torch::TorchLoader, &mut progress)
    };
    let tally = match tally {
        Ok(t) => t,
        Err(e) => {
            let _ = writeln!(io.err, "error: {e}");
            return EXIT_ERRORS;
        }
    };
    let table = tally.table();
    match a.report.format {
        crate::Format::Json => {
            let _ = writeln!(io.out, "{}", serde_json::to_string(&table).unwrap_or_default());
        }
        crate::Format::Human => {
            let frames: usize = data.demos.iter().map(|d| d.frames.len()).sum();
            let _ = writeln!(io.out, "{} demos, {frames} perceived frames, ground truth where observable", data.demos.len());
            let _ = writeln!(io.out, "{:<22} {:>8} {:>8} {:>8} {:>8} {:>7} {:>7} {:>7}", "predicate", "tp", "fp", "fn", "tn", "prec", "recall", "F1");
            let rows = table.predicates.iter().map(|p| (p.name.as_str(), &p.scores));
            for (name, s) in rows.chain([("overall", &table.overall), ("unary (states)", &table.unary), ("binary (relations)", &table.binary)]) {
                let _ = writeln!(io.out, "{name:<22} {:>8} {:>8} {:>8} {:>8} {:>7.3} {:>7.3} {:>7.3}", s.tp, s.fp, s.fn_, s.tn, s.precision, s.recall, s.f1);
            }
            if tally.perceptions > 0 {
                let _ = writeln!(io.out, "{:.2} ms per perception", tally.perceive_time.as_secs_f64() * 1e3 / tally.perceptions as f64);
            }
        }
    }
    super::EXIT_OK
}
