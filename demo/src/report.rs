//! Verification of a whole corpus summed into one report, and that report
//! as the JSON document of `bladec verify --format json`. The CLI and the
//! Python package both build the document here, so they agree field for
//! field; [`merge_json`] sums documents of disjoint shards (one per
//! worker of a cluster) into the document of all their demos.

use super::blame::{Blame, BlameReport, Entry};
use super::corpus::Item;
use super::format::DemoError;
use super::verify::{BehaviorStat, DemoReport, Finding, Tally};
use super::world::{DomainIndex, ObjectSource};
use serde::Serialize;
use serde_json::{json, Map, Value};

/// A demo that failed to read or fit the domain, located: `error.line` is
/// the line in the file.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BadDemo {
    pub file: String,
    #[serde(flatten)]
    pub error: DemoError,
}

impl BadDemo {
    pub fn new(item: &Item<'_>, error: DemoError) -> Self {
        let line = match (item.line, error.line) {
            (Some(l), Some(inner)) => Some(l + inner - 1),
            (Some(l), None) => Some(l),
            (None, inner) => inner,
        };
        BadDemo { file: item.file.to_string(), error: DemoError { line, ..error } }
    }
}

/// Algorithm 1 over many demos: the per-behavior tally, every finding in
/// input order, the demos skipped, and where each demo's objects came from.
#[derive(Clone, Debug)]
pub struct VerifyReport {
    pub threshold: f64,
    pub tally: Tally,
    pub findings: Vec<Finding>,
    pub skipped: Vec<BadDemo>,
    /// Demos whose objects came from the demo, the problem, or were inferred.
    pub objects: [u64; 3],
    /// Culprits and outlier demos across the corpus.
    pub blame: Blame,
}

impl VerifyReport {
    pub fn new(ix: &DomainIndex, threshold: f64) -> Self {
        VerifyReport {
            threshold,
            tally: Tally::new(ix),
            findings: Vec::new(),
            skipped: Vec::new(),
            objects: [0; 3],
            blame: Blame::new(ix.domain.actions.len()),
        }
    }

    /// Counts one verified demo and keeps its findings.
    pub fn add(&mut self, report: DemoReport) {
        self.tally.add(&report);
        self.blame.add(&report);
        self.objects[match report.objects {
            ObjectSource::Demo => 0,
            ObjectSource::Problem => 1,
            ObjectSource::Inferred => 2,
        }] += 1;
        self.findings.extend(report.findings);
    }

    pub fn skip(&mut self, bad: BadDemo) {
        self.skipped.push(bad);
    }

    /// Every behavior of the domain with its error rate and blame.
    pub fn behaviors(&self, ix: &DomainIndex) -> Vec<BehaviorStat> {
        let mut stats = self.tally.behaviors(ix, self.threshold);
        self.blame().annotate(&mut stats);
        stats
    }

    /// The blame analysis of the demos so far.
    pub fn blame(&self) -> BlameReport {
        self.blame.finish()
    }

    /// The `bladec verify --format json` document.
    pub fn to_json(&self, ix: &DomainIndex) -> Value {
        json!({
            "threshold": self.threshold,
            "demos": self.tally.demos,
            "behaviors": self.behaviors(ix),
            "findings": self.findings,
            "demo_scores": self.blame().demos,
            "blame_evidence": self.blame.evidence(),
            "skipped": self.skipped,
            "objects": {"demo": self.objects[0], "problem": self.objects[1], "inferred": self.objects[2]},
        })
    }
}

/// Sums verification documents of disjoint sets of demos (made by
/// [`VerifyReport::to_json`] for the same domain and threshold) into the
/// document of all of them: counts added, findings and skipped demos
/// concatenated in the order given, error rates recomputed from the sums
/// (so they equal those of one run over every demo, exactly).
pub fn merge_json(parts: &[Value]) -> Result<Value, String> {
    let Some(first) = parts.first() else { return Err("no verification reports to merge".to_string()) };
    let threshold = first.get("threshold").and_then(Value::as_f64).ok_or("report 0 has no numeric `threshold`")?;
    let mut names: Vec<String> = Vec::new();
    let mut counts: Vec<(u64, u64)> = Vec::new();
    let (mut demos, mut findings, mut skipped, mut evidence) = (0u64, Vec::new(), Vec::new(), Vec::<Entry>::new());
    let mut objects = [0u64; 3];
    for (i, part) in parts.iter().enumerate() {
        let field = |name: &str| part.get(name).ok_or_else(|| format!("report {i} has no `{name}`: not a verification report"));
        if field("threshold")?.as_f64() != Some(threshold) {
            return Err(format!("report {i} was made with threshold {}, report 0 with {threshold}", field("threshold")?));
        }
        demos += field("demos")?.as_u64().ok_or_else(|| format!("report {i}: `demos` is not a count"))?;
        let behaviors = field("behaviors")?.as_array().ok_or_else(|| format!("report {i}: `behaviors` is not a list"))?;
        if i == 0 {
            names = behaviors.iter().map(|b| b.get("name").and_then(Value::as_str).unwrap_or_default().to_string()).collect();
            counts = vec![(0, 0); names.len()];
        }
        let same = behaviors.len() == names.len() && behaviors.iter().zip(&names).all(|(b, n)| b.get("name").and_then(Value::as_str) == Some(n));
        if !same {
            return Err(format!("report {i} lists other behaviors than report 0: were they verified against the same domain?"));
        }
        for (b, c) in behaviors.iter().zip(counts.iter_mut()) {
            let count = |k: &str| b.get(k).and_then(Value::as_u64).ok_or_else(|| format!("report {i}: a behavior's `{k}` is not a count"));
            c.0 += count("occurrences")?;
            c.1 += count("erroneous")?;
        }
        findings.extend(field("findings")?.as_array().ok_or_else(|| format!("report {i}: `findings` is not a list"))?.iter().cloned());
        skipped.extend(field("skipped")?.as_array().ok_or_else(|| format!("report {i}: `skipped` is not a list"))?.iter().cloned());
        let entries = field("blame_evidence")?.clone();
        evidence.extend(serde_json::from_value::<Vec<Entry>>(entries).map_err(|e| format!("report {i}: `blame_evidence`: {e}"))?);
        let from = field("objects")?;
        for (k, o) in ["demo", "problem", "inferred"].iter().zip(objects.iter_mut()) {
            *o += from.get(*k).and_then(Value::as_u64).ok_or_else(|| format!("report {i}: `objects.{k}` is not a count"))?;
        }
    }
    // Blame is recomputed over every shard's evidence, so culprits and
    // outliers are those of one run over all the demos.
    let evidence_json = json!(evidence);
    let blame = Blame::from_evidence(counts.iter().map(|c| c.0).collect(), evidence).finish();
    let mut behaviors: Vec<BehaviorStat> = names.into_iter().zip(counts).map(|(name, (occ, err))| BehaviorStat::new(name, occ, err, threshold)).collect();
    blame.annotate(&mut behaviors);
    let mut doc = Map::new();
    doc.insert("threshold".into(), json!(threshold));
    doc.insert("demos".into(), json!(demos));
    doc.insert("behaviors".into(), json!(behaviors));
    doc.insert("findings".into(), Value::Array(findings));
    doc.insert("demo_scores".into(), json!(blame.demos));
    doc.insert("blame_evidence".into(), evidence_json);
    doc.insert("skipped".into(), Value::Array(skipped));
    doc.insert("objects".into(), json!({"demo": objects[0], "problem": objects[1], "inferred": objects[2]}));
    Ok(Value::Object(doc))
}
