//! Execution traces in the demo-trace JSON format (`bladec verify` and
//! `bladec annotate` read them):
//! `{"id", "frames", "objects", "init", "segments": [{"behavior", "args",
//! "start", "end", "primitives"?}]}`, plus runtime fields that demo readers
//! ignore: `plans` (every plan made, when and why), `faults` (what the
//! environment injected) and `outcome`.
//!
//! These are the runtime's own serde structs rather than the compiler's
//! demo types because a trace's segments carry execution fields
//! (`finished`, `for_precondition`) and its frame counter is the
//! executor's; every demo field is spelled as the demo format spells it,
//! and `tests/tests/eval.rs` runs `bladec verify` on written traces.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Trace {
    pub id: String,
    pub frames: u64,
    pub objects: BTreeMap<String, String>,
    pub init: Vec<String>,
    pub segments: Vec<Segment>,
    pub plans: Vec<PlanRecord>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub faults: Vec<String>,
    pub outcome: TraceOutcome,
}

/// One executed behavior, covering frames `start..=end`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Segment {
    pub behavior: String,
    pub args: Vec<String>,
    pub start: u64,
    pub end: u64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub language: Option<String>,
    /// Whether the behavior's policy reported done (false: step budget).
    pub finished: bool,
    /// Set when a level >= 2 subplan chose this behavior: the precondition
    /// it works towards.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub for_precondition: Option<String>,
}

/// One planner call.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlanRecord {
    /// Frame of the belief it planned from.
    pub frame: u64,
    /// Index of the next segment when it planned.
    pub before_segment: usize,
    /// 0 for the task goal; `d` for a level >= 2 subplan at depth `d`.
    pub depth: u32,
    pub goal: String,
    pub reason: String,
    /// `(name arg ...)` per step; empty when no plan was found.
    pub plan: Vec<String>,
    pub status: String,
    pub reused_grounding: bool,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TraceOutcome {
    /// `goal`, `dead_end` or `budget`.
    pub stop: String,
    pub detail: String,
    pub replans: u32,
    pub steps: u64,
    pub behaviors: usize,
}
