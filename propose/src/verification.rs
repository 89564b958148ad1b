//! One round's check of the library against the mapped demos: each demo
//! re-segmented by the proposed bodies over its primitive stream, then
//! verified (Algorithm 1, body and gripper checks); culprits summed into
//! blame and demos scored as outliers; the error rates over the demos that
//! are not outliers; and, for a behavior asked again, the text of its
//! findings: its own failing occurrences, and the failures of other
//! behaviors it is the likely cause of.

use bladec_demo::blame::{Blame, DemoScore};
use bladec_demo::resegment::resegment;
use bladec_demo::verify::{verify_demo, DemoReport, Options as VerifyOptions};
use bladec_demo::{BehaviorStat, DemoTrace, DomainIndex, Finding, PrimitiveCall, Tally};
use std::collections::BTreeSet;

/// Findings shown per behavior in a regeneration prompt.
const MAX_FINDINGS: usize = 6;

/// What the check found.
pub struct Checked {
    /// The demos verified, re-segmented.
    pub demos: Vec<DemoTrace>,
    reports: Vec<DemoReport>,
    /// Per behavior: occurrences, error rate, blame, culprit.
    pub stats: Vec<BehaviorStat>,
    pub outliers: Vec<DemoScore>,
    /// Demos counted in the error rates.
    pub demos_verified: u64,
    /// Demos verification could not read, and why.
    pub failed: Vec<String>,
}

impl Checked {
    /// The findings of the demos that are not outliers.
    pub fn findings(&self) -> Vec<&Finding> {
        let outliers: BTreeSet<&str> = self.outliers.iter().map(|d| d.demo.as_str()).collect();
        self.reports.iter().filter(|r| !outliers.contains(r.id.as_str())).flat_map(|r| &r.findings).collect()
    }
}

/// Re-segments and verifies `demos` (their segments mapped to calls).
pub fn check(ix: &DomainIndex, demos: impl Iterator<Item = DemoTrace>, primitives: bool, threshold: f64) -> Checked {
    let mut reports: Vec<DemoReport> = Vec::new();
    let mut verified: Vec<DemoTrace> = Vec::new();
    let mut failed = Vec::new();
    let vopts = VerifyOptions { primitives };
    for d in demos {
        let has_stream = !d.primitives.is_empty() || d.segments.iter().all(|s| s.primitives.is_some());
        let stream: Vec<PrimitiveCall> =
            if d.primitives.is_empty() { d.segments.iter().flat_map(|s| s.primitives.clone().unwrap_or_default()).collect() } else { Vec::new() };
        let d = if has_stream { resegment(ix, &d, &stream).map(|r| r.demo).unwrap_or(d) } else { d };
        match verify_demo(ix, &d, &vopts) {
            Ok(r) => {
                reports.push(r);
                verified.push(d);
            }
            Err(e) => failed.push(format!("demo {}: {e}", d.id)),
        }
    }
    let mut blame = Blame::new(ix.domain.actions.len());
    reports.iter().for_each(|r| blame.add(r));
    let blamed = blame.finish();
    let outliers: BTreeSet<&str> = blamed.outliers().collect();
    let mut tally = Tally::new(ix);
    reports.iter().filter(|r| !outliers.contains(r.id.as_str())).for_each(|r| tally.add(r));
    let mut stats = tally.behaviors(ix, threshold);
    blamed.annotate(&mut stats);
    let outliers = blamed.demos.into_iter().filter(|d| d.outlier).collect();
    Checked { demos: verified, reports, stats, outliers, demos_verified: tally.demos, failed }
}

/// The regeneration prompt's findings for the behavior `name`.
pub fn findings_text(name: &str, findings: &[&Finding]) -> String {
    let mut own = Vec::new();
    let mut caused = Vec::new();
    for f in findings {
        if f.behavior.eq_ignore_ascii_case(name) && own.len() < MAX_FINDINGS {
            own.push(format!("- in demo {} segment {}: {}", f.demo, f.segment, f.message));
        }
        if let Some(top) = f.culprits.first().filter(|c| c.behavior.eq_ignore_ascii_case(name) && c.segment != f.segment) {
            if caused.len() < MAX_FINDINGS {
                caused.push(format!("- in demo {} segment {} ({}): {}; it shows at segment {}: {}", f.demo, top.segment, name, top.why, f.segment, f.message));
            }
        }
    }
    let mut s = String::new();
    if !own.is_empty() {
        s.push_str("Its preconditions fail in these occurrences:\n");
        s.push_str(&own.join("\n"));
        s.push('\n');
    }
    if !caused.is_empty() {
        s.push_str("It is the likely cause of these failures of later behaviors:\n");
        s.push_str(&caused.join("\n"));
        s.push('\n');
    }
    s
}
