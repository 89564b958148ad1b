//! `report.json` of `bladec train classifiers`: how the run was set up
//! (seed, epochs, device, network, split) and, per predicate, its label
//! counts, whether it was trained (and why not), the held-out precision,
//! recall and F1 against ground truth, and the training time; then the
//! held-out scores summed over all, the unary and the binary predicates.
//! Everything but the times is a function of the inputs and the seed.

use crate::metrics::Scores;
use serde::Serialize;

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LabelCounts {
    /// Labelled frames of training demos (one per demo, frame and atom).
    pub positive: usize,
    pub negative: usize,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PredicateReport {
    pub name: String,
    pub arity: usize,
    pub labels: LabelCounts,
    pub trained: bool,
    /// Why a predicate was not trained, or what its model is.
    pub note: String,
    /// The model file, relative to the manifest.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
    /// Per argument, the kinds of objects it answers for (alternatives of tags).
    pub scope: Vec<Vec<Vec<String>>>,
    /// Held-out frames against ground truth (observable atoms in scope).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub test: Option<Scores>,
    /// The mean training loss of the last epoch.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub final_loss: Option<f64>,
    pub seconds: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DemoCounts {
    pub train: usize,
    pub test: usize,
    /// Traces in the folder without observations beside them (not used).
    pub without_observations: usize,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Network {
    pub kind: String,
    pub points_per_cloud: usize,
    pub hidden: usize,
    pub batch: usize,
    pub learning_rate: f64,
    pub examples_per_epoch: usize,
    pub class_weighting: String,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report {
    pub domain: String,
    pub labels: String,
    pub seed: u64,
    pub epochs: usize,
    pub device: String,
    pub network: Network,
    /// Share of demos held out, and how.
    pub held_out: f64,
    pub split: String,
    pub demos: DemoCounts,
    /// The ids of the held-out demos (`bladec score` on them gives `test`).
    pub held_out_demos: Vec<String>,
    pub predicates: Vec<PredicateReport>,
    pub overall: Scores,
    pub unary: Scores,
    pub binary: Scores,
    /// Milliseconds per perception of a held-out frame (all bound classifiers, batched).
    pub perception_ms: f64,
    pub seconds: f64,
}
