//! The JSON report of a propose run: per round, what was asked, accepted
//! and regenerated with the error rates of verification; every request
//! with its tokens, latency and whether the cache answered; totals.

use crate::client::Exchange;
use crate::predicates::PredicatesEntry;
use bladec_demo::blame::DemoScore;
use bladec_demo::BehaviorStat;
use serde::Serialize;

#[derive(Clone, Debug, Default, Serialize)]
pub struct Report {
    pub model: String,
    pub base_url: String,
    pub threshold: f64,
    pub max_rounds: u32,
    /// The library verified clean (no behavior over the threshold, no
    /// likely culprit) against the demos that are not outliers.
    pub clean: bool,
    pub tasks: Vec<TaskEntry>,
    pub rounds: Vec<Round>,
    pub requests: Vec<Exchange>,
    pub totals: Totals,
    /// Behaviors that demo segments named and the skeleton lacks: those
    /// segments were proposed from as annotations (their `language`, else
    /// the call read as a label), their names and arguments let go.
    pub unknown_behaviors: Vec<String>,
    /// Segments that could not be mapped to a behavior call, and why; their
    /// demos are left out of verification.
    pub unmapped: Vec<String>,
    /// What the model was asked about annotations that name one task in
    /// different words, when it was asked.
    pub grouping: Option<String>,
    /// The proposed vocabulary, when the skeleton declared no predicates.
    pub predicates: Option<PredicatesEntry>,
    /// Demo `init` atoms over predicates the vocabulary lacks, left out.
    pub init_atoms_dropped: usize,
    /// Predicates the library declares and no behavior (or problem) uses;
    /// they stay in the library (W0002) unless `prune_unused`.
    pub unused_predicates: Vec<String>,
    /// Those predicates, when `prune_unused` dropped them.
    pub pruned_predicates: Vec<String>,
}

/// One annotation task and the behavior it got.
#[derive(Clone, Debug, Default, Serialize)]
pub struct TaskEntry {
    pub label: String,
    /// The annotations grouped into it, with their counts.
    pub labels: std::collections::BTreeMap<String, usize>,
    /// `words` (the labels' normalised words agree) or `model` (merged on
    /// the model's answer).
    pub grouped_by: String,
    /// The behavior's name, when one was accepted.
    pub behavior: Option<String>,
    pub occurrences: usize,
    /// How its occurrences' arguments were found: by body, label or model.
    pub mapped_by: std::collections::BTreeMap<String, usize>,
    /// Why no behavior was accepted, if none was.
    pub failure: Option<String>,
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct Round {
    pub round: u32,
    /// Tasks whose behavior was asked for in this round.
    pub asked: Vec<String>,
    /// Behaviors that passed the front end in this round.
    pub accepted: Vec<String>,
    /// Repairs sent back for syntax, type or format problems.
    pub repairs: u32,
    /// Verification after the round, per behavior.
    pub verification: Vec<BehaviorStat>,
    pub outliers: Vec<DemoScore>,
    /// Behaviors flagged for the next round (over the threshold, or likely culprits).
    pub regenerate: Vec<String>,
    pub demos_verified: u64,
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct Totals {
    pub requests: usize,
    pub cached: usize,
    pub prompt_tokens: u64,
    pub completion_tokens: u64,
    /// Requests whose server sent no `usage` (not counted in the tokens).
    pub without_usage: usize,
    pub latency_ms: u64,
}

impl Report {
    pub fn add(&mut self, ex: &Exchange) {
        self.requests.push(ex.clone());
        let t = &mut self.totals;
        t.requests += 1;
        t.cached += ex.cached as usize;
        t.latency_ms += ex.latency_ms;
        match ex.usage {
            Some(u) => {
                t.prompt_tokens += u.prompt_tokens;
                t.completion_tokens += u.completion_tokens;
            }
            None => t.without_usage += 1,
        }
    }
}
