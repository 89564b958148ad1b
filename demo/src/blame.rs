//! Blame across demos: the culprit shares of every finding (see
//! [`culprit`](super::culprit)) summed per behavior, and a per-demo outlier
//! score, so that one corrupted demo is reported as a bad demo rather than
//! as broken behaviors.
//!
//! A demo's erroneous occurrence is *corroborated* when one of its
//! suspects is also blamed in other demos (at least half a finding's
//! worth), or occurs in no other demo (nothing to compare with); it is
//! *unexplained* when every suspect runs elsewhere without blame. A demo's
//! outlier score is its unexplained occurrences over its occurrences; it
//! is an outlier from [`OUTLIER_SCORE`] on (with at least one unexplained
//! occurrence). Blame is then summed over the demos that are not outliers,
//! and the behaviors with at least half the top blame are the culprits.

use super::verify::{BehaviorStat, DemoReport};
use serde::Serialize;

/// A demo is an outlier from this score on.
pub const OUTLIER_SCORE: f64 = 0.1;

/// Blame a suspect needs from other demos to corroborate a finding.
const CORROBORATED: f64 = 0.5;

/// One demo's place in the blame analysis.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DemoScore {
    pub demo: String,
    pub occurrences: u32,
    pub erroneous: u32,
    /// Erroneous occurrences no other demo corroborates.
    pub unexplained: u32,
    /// `unexplained / occurrences`.
    pub score: f64,
    pub outlier: bool,
}

/// What is kept of a demo with findings: the evidence the analysis needs
/// across demos (serialised in `bladec verify --format json` as
/// `blame_evidence`, so reports of disjoint shards merge exactly).
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct Entry {
    id: String,
    occurrences: u32,
    /// Per erroneous segment: its suspects' behaviors and summed shares.
    bad: Vec<Vec<(u32, f64)>>,
    /// Occurrences per behavior in this demo, for the suspects' behaviors.
    counts: Vec<(u32, u32)>,
}

/// The aggregation; [`Blame::add`] every verified demo, then [`Blame::finish`].
#[derive(Clone, Debug, Default)]
pub struct Blame {
    occurrences: Vec<u64>,
    /// Only demos with findings are kept, so memory follows the findings.
    entries: Vec<Entry>,
}

/// The result: per-demo scores (demos with findings, highest score first)
/// and blame per behavior (index = behavior).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BlameReport {
    pub demos: Vec<DemoScore>,
    pub blame: Vec<f64>,
    pub culprit: Vec<bool>,
}

impl BlameReport {
    /// Fills the `blame` and `culprit` columns of verification's table.
    pub fn annotate(&self, stats: &mut [BehaviorStat]) {
        for (i, s) in stats.iter_mut().enumerate() {
            s.blame = self.blame.get(i).copied().unwrap_or(0.0);
            s.culprit = self.culprit.get(i).copied().unwrap_or(false);
        }
    }

    /// The ids of the outlier demos.
    pub fn outliers(&self) -> impl Iterator<Item = &str> {
        self.demos.iter().filter(|d| d.outlier).map(|d| d.demo.as_str())
    }
}

fn bump<K: PartialEq + Copy, V: std::ops::AddAssign + Copy>(list: &mut Vec<(K, V)>, k: K, v: V) {
    match list.iter_mut().find(|(a, _)| *a == k) {
        Some((_, x)) => *x += v,
        None => list.push((k, v)),
    }
}

impl Blame {
    pub fn new(behaviors: usize) -> Self {
        Blame { occurrences: vec![0; behaviors], entries: Vec::new() }
    }

    /// The analysis of demos that others verified: occurrences per
    /// behavior over all of them, and the evidence of those with findings.
    pub fn from_evidence(occurrences: Vec<u64>, entries: Vec<Entry>) -> Self {
        Blame { occurrences, entries }
    }

    /// The evidence kept so far (demos with findings, in order).
    pub fn evidence(&self) -> &[Entry] {
        &self.entries
    }

    pub fn add(&mut self, report: &DemoReport) {
        for &(a, _) in &report.occurrences {
            if let Some(n) = self.occurrences.get_mut(a as usize) {
                *n += 1;
            }
        }
        if report.findings.is_empty() {
            return;
        }
        let mut bad: Vec<(u32, Vec<(u32, f64)>)> = Vec::new();
        for f in &report.findings {
            let at = match bad.iter().position(|(s, _)| *s == f.segment) {
                Some(i) => i,
                None => {
                    bad.push((f.segment, Vec::new()));
                    bad.len() - 1
                }
            };
            for s in &f.culprits {
                bump(&mut bad[at].1, s.action, s.share);
            }
        }
        let mut counts = Vec::new();
        for (_, suspects) in &bad {
            for &(a, _) in suspects {
                if !counts.iter().any(|&(b, _)| b == a) {
                    let n = report.occurrences.iter().filter(|&&(b, _)| b == a).count() as u32;
                    counts.push((a, n));
                }
            }
        }
        self.entries.push(Entry {
            id: report.id.clone(),
            occurrences: report.occurrences.len() as u32,
            bad: bad.into_iter().map(|(_, s)| s).collect(),
            counts,
        });
    }

    pub fn finish(&self) -> BlameReport {
        let n = self.occurrences.len();
        let blame_of = |e: &Entry| {
            let mut v: Vec<(u32, f64)> = Vec::new();
            for suspects in &e.bad {
                for &(a, s) in suspects {
                    bump(&mut v, a, s);
                }
            }
            v
        };
        let mut total = vec![0.0; n];
        let per: Vec<Vec<(u32, f64)>> = self.entries.iter().map(blame_of).collect();
        for v in &per {
            for &(a, s) in v {
                total[a as usize] += s;
            }
        }
        let mut demos = Vec::with_capacity(self.entries.len());
        let mut kept = vec![0.0; n];
        for (e, own) in self.entries.iter().zip(&per) {
            let own_of = |a: u32| own.iter().find(|(b, _)| *b == a).map_or(0.0, |x| x.1);
            let count_of = |a: u32| e.counts.iter().find(|(b, _)| *b == a).map_or(0, |x| x.1) as u64;
            let corroborated = |a: u32| {
                let elsewhere = self.occurrences[a as usize] - count_of(a);
                elsewhere == 0 || total[a as usize] - own_of(a) >= CORROBORATED
            };
            let unexplained = e.bad.iter().filter(|suspects| !suspects.iter().any(|&(a, _)| corroborated(a))).count() as u32;
            let score = if e.occurrences == 0 { 0.0 } else { unexplained as f64 / e.occurrences as f64 };
            let outlier = unexplained >= 1 && score >= OUTLIER_SCORE;
            if !outlier {
                for &(a, s) in own {
                    kept[a as usize] += s;
                }
            }
            demos.push(DemoScore { demo: e.id.clone(), occurrences: e.occurrences, erroneous: e.bad.len() as u32, unexplained, score, outlier });
        }
        demos.sort_by(|a, b| b.score.total_cmp(&a.score).then_with(|| a.demo.cmp(&b.demo)));
        let top = kept.iter().copied().fold(0.0, f64::max);
        let culprit = kept.iter().map(|&b| b > 0.0 && b >= top / 2.0).collect();
        BlameReport { demos, blame: kept, culprit }
    }
}
