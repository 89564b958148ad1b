//! `bladec verify DOMAIN DEMOS... [--problem P] [--threshold T] [--format json]`:
//! abstract verification (Algorithm 1) of the demos, in parallel batches,
//! with findings in input order.
//!
//! Exit codes: 0 no behavior needs regenerating; 1 some behavior does, a
//! demo is malformed (with `--keep-going` too: the rates then cover only
//! the demos read), or the domain has errors; 2 an unreadable file.

use super::demos::{self, Bad, Batch, PrintBad};
use super::{EXIT_ERRORS, EXIT_OK};
use crate::{Format, Io};
use bladec_demo::report::VerifyReport;
use bladec_demo::verify::Options;
use bladec_demo::{parse_view, verify_view, BehaviorStat, DomainIndex, Finding, Reuse};
use rayon::prelude::*;
use std::path::PathBuf;

pub struct VerifyOptions {
    pub domain: PathBuf,
    pub demos: Vec<PathBuf>,
    pub problem: Option<PathBuf>,
    pub threshold: f64,
    pub format: Format,
    pub keep_going: bool,
    pub no_primitives: bool,
    /// Findings printed in human output (all are in JSON).
    pub max_findings: usize,
    pub progress: bool,
}

/// Shows, with ariadne, the precondition literal of a behavior to
/// regenerate that its first finding is about (found by predicate).
fn context(files: &crate::files::Files, ix: &DomainIndex, b: &BehaviorStat, f: &Finding, io: &mut Io) {
    use ariadne::{Config, IndexType, Label, Report, ReportKind};
    use bladec_compiler::ir::{Formula, FormulaKind};
    let Some(action) = ix.action(&b.name).map(|a| &ix.domain.actions[a.index()]) else { return };
    let Some(formula) = f.level.and_then(|l| action.precondition(l)) else { return };
    let pred = f.literal.trim_start_matches("(not ").trim_start_matches('(').split([' ', ')']).next().unwrap_or("");
    fn find(f: &Formula, pred: Option<bladec_compiler::ir::PredId>) -> Option<bladec_compiler::Span> {
        match &f.kind {
            FormulaKind::Atom { atom } if Some(atom.predicate) == pred => Some(atom.span),
            FormulaKind::And { args } | FormulaKind::Or { args } => args.iter().find_map(|a| find(a, pred)),
            FormulaKind::Not { arg } => find(arg, pred),
            FormulaKind::Imply { premise, conclusion } => find(premise, pred).or_else(|| find(conclusion, pred)),
            FormulaKind::Exists { body, .. } | FormulaKind::Forall { body, .. } => find(body, pred),
            _ => None,
        }
    }
    let span = find(formula, ix.predicate(pred)).unwrap_or(formula.span);
    let file = files.get(span.file);
    let range = (span.start as usize).min(file.text.len())..(span.end as usize).min(file.text.len());
    let by = match f.set_by_segment {
        Some(s) => format!(", set by segment {s}"),
        None if f.set_by == Some("init") => ", set by the demo's init".to_string(),
        None => String::new(),
    };
    let label = format!(
        "{} of {} occurrences fail; e.g. demo {} segment {} needs {}, which is false there{by}",
        b.erroneous, b.occurrences, f.demo, f.segment, f.literal
    );
    let report = Report::build(ReportKind::Warning, (file.path.clone(), range.clone()))
        .with_config(Config::default().with_color(false).with_index_type(IndexType::Byte))
        .with_message(format!("`{}` disagrees with the demos (error rate {:.3})", b.name, b.error_rate))
        .with_label(Label::new((file.path.clone(), range)).with_message(label))
        .with_help("regenerate this behavior's description, or fix the literal")
        .finish();
    let _ = writeln!(io.out);
    let _ = report.write(ariadne::sources(files.iter().map(|(_, f)| (f.path.clone(), f.text.clone()))), &mut *io.out);
}

pub fn run(o: &VerifyOptions, io: &mut Io) -> u8 {
    if !(0.0..=1.0).contains(&o.threshold) {
        let _ = writeln!(io.err, "error: --threshold must lie in 0..=1 (an error rate), not {}", o.threshold);
        return super::EXIT_USAGE;
    }
    let loaded = match demos::load(&o.domain, o.problem.as_deref(), io) {
        Ok(l) => l,
        Err(code) => return code,
    };
    let ix = DomainIndex::new(&loaded.domain, loaded.problem.as_ref());
    let files = match demos::collect(&o.demos, io) {
        Ok(f) => f,
        Err(code) => return code,
    };
    let opts = Options { primitives: !o.no_primitives };
    let mut report = VerifyReport::new(&ix, o.threshold);
    let progress = super::progress::Bar::new(o.progress, &files, "verifying");
    let result = demos::batches(&files, io, |batch: &Batch, io| {
        let items = batch.items();
        // One `Reuse` per worker: demos with the same objects share groundings.
        let results: Vec<_> =
            items.par_iter().map_init(Reuse::default, |reuse, it| parse_view(it.text).and_then(|d| verify_view(&ix, &d, &opts, reuse))).collect();
        for (item, r) in items.iter().zip(results) {
            match r {
                Ok(demo) => report.add(demo),
                Err(e) => {
                    let bad = Bad::new(item, e);
                    bad.print(io);
                    if !o.keep_going {
                        let _ = writeln!(io.err, "error: stopping at the first malformed demo; `--keep-going` reports and skips such demos");
                        return Err(EXIT_ERRORS);
                    }
                    report.skip(bad);
                }
            }
        }
        progress.advance(batch.len() as u64, batch.bytes());
        Ok(())
    });
    progress.finish();
    if let Err(code) = result {
        return code;
    }
    let behaviors = report.behaviors(&ix);
    let regenerate = behaviors.iter().any(|b| b.regenerate);
    let (findings, skipped, sources, demos) = (&report.findings, &report.skipped, report.objects, report.tally.demos);
    match o.format {
        Format::Json => {
            let _ = writeln!(io.out, "{}", serde_json::to_string_pretty(&report.to_json(&ix)).unwrap_or_default());
        }
        Format::Human => {
            let from: Vec<String> = [("from the demos", sources[0]), ("from the problem", sources[1]), ("inferred from arguments", sources[2])]
                .iter()
                .filter(|(_, n)| *n > 0)
                .map(|(w, n)| format!("{n} {w}"))
                .collect();
            let _ = writeln!(
                io.out,
                "Verified {} demo{} against {} (objects: {}; threshold {})",
                demos,
                if demos == 1 { "" } else { "s" },
                o.domain.display(),
                if from.is_empty() { "none".into() } else { from.join(", ") },
                o.threshold
            );
            let width = behaviors.iter().map(|b| b.name.len()).max().unwrap_or(8).max(8);
            let _ = writeln!(io.out, "{:<width$}  {:>11}  {:>9}  {:>10}  {:>6}", "behavior", "occurrences", "erroneous", "error rate", "blame");
            for b in &behaviors {
                let mut mark = String::new();
                if b.regenerate {
                    mark.push_str("  regenerate");
                }
                if b.culprit {
                    mark.push_str("  likely cause");
                }
                let _ = writeln!(io.out, "{:<width$}  {:>11}  {:>9}  {:>10.3}  {:>6.2}{mark}", b.name, b.occurrences, b.erroneous, b.error_rate, b.blame);
            }
            if !findings.is_empty() {
                let _ = writeln!(io.out, "\n{} finding{}:", findings.len(), if findings.len() == 1 { "" } else { "s" });
                for f in findings.iter().take(o.max_findings) {
                    let _ = writeln!(io.out, "  {} segment {} (frame {}): {}", f.demo, f.segment, f.frame, f.message);
                    // The top suspect, when it is not the segment itself.
                    if let Some(c) = f.culprits.first().filter(|c| c.segment != f.segment) {
                        let _ = writeln!(io.out, "    likely cause: segment {} ({}): {}", c.segment, c.behavior, c.why);
                    }
                }
                if findings.len() > o.max_findings {
                    let _ = writeln!(io.out, "  ... and {} more (`--format json` lists all, `--max-findings` shows more)", findings.len() - o.max_findings);
                }
            }
            for d in report.blame().demos.iter().filter(|d| d.outlier) {
                let _ = writeln!(
                    io.out,
                    "\nDemo {} looks corrupted (outlier score {:.2}): {} of its {} occurrences fail where no other demo's do; its findings are not blamed on behaviors.",
                    d.demo, d.score, d.unexplained, d.occurrences
                );
            }
            if !skipped.is_empty() {
                let _ = writeln!(io.out, "\nSkipped {} malformed demo{} (reported above)", skipped.len(), if skipped.len() == 1 { "" } else { "s" });
            }
            let regen: Vec<&str> = behaviors.iter().filter(|b| b.regenerate).map(|b| b.name.as_str()).collect();
            for b in behaviors.iter().filter(|b| b.regenerate) {
                if let Some(f) = findings.iter().find(|f| f.behavior == b.name && f.level.is_some()) {
                    context(&loaded.files, &ix, b, f, io);
                }
            }
            if demos == 0 && !skipped.is_empty() {
                let _ = writeln!(
                    io.out,
                    "\nNo demo could be verified: all {} were malformed (reported above), so nothing is known about the behaviors.",
                    skipped.len()
                );
            } else if regen.is_empty() && !skipped.is_empty() {
                let _ = writeln!(
                    io.out,
                    "\nNo behavior needs regenerating by the {} demo{} verified; {} malformed demo{} could not be (reported above).",
                    demos,
                    if demos == 1 { "" } else { "s" },
                    skipped.len(),
                    if skipped.len() == 1 { "" } else { "s" }
                );
            } else if regen.is_empty() {
                let _ = writeln!(io.out, "\nNo behavior needs regenerating.");
            } else {
                let _ = writeln!(
                    io.out,
                    "\nRegenerate {} behavior{} (error rate above {}): {}",
                    regen.len(),
                    if regen.len() == 1 { "" } else { "s" },
                    o.threshold,
                    regen.join(", ")
                );
            }
        }
    }
    // Skipped demos are input errors even with `--keep-going`: the rates
    // cover only what could be read.
    if regenerate || !skipped.is_empty() {
        EXIT_ERRORS
    } else {
        EXIT_OK
    }
}
