//! Execution traces: a demo trace (`bladec_demo::DemoTrace`, the one
//! trace format; `bladec verify` and `bladec annotate` read traces as
//! demos) plus what only an execution has: `plans` (every plan made, when
//! and why), `faults` (what the environment injected) and `outcome`. Each
//! segment also carries the demo format's execution fields, `finished`
//! and `for_precondition`.
//!
//! Frames count from the episode's first observation (frame 0), whatever
//! frame counter the robot's observations carry.

use bladec_demo::DemoTrace;
use serde::{Deserialize, Serialize};

/// One episode as it ran.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Trace {
    /// The demo fields: id, frames, objects, the initial belief, segments.
    #[serde(flatten)]
    pub demo: DemoTrace,
    pub plans: Vec<PlanRecord>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub faults: Vec<String>,
    pub outcome: TraceOutcome,
}

/// One planner call.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlanRecord {
    /// Frame of the belief it planned from.
    pub frame: u32,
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

/// How the episode ended.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TraceOutcome {
    /// `goal`, `dead_end` or `budget`.
    pub stop: String,
    pub detail: String,
    pub replans: u32,
    pub steps: u64,
    pub behaviors: usize,
}
