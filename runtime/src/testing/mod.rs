//! Test doubles a robot stack does not need (feature `testing`): the
//! ground-truth symbolic environment with seeded faults and scripted
//! events, its pass-through perception and one-step policies, and episode
//! evaluation over them (`bladec eval --env symbolic`, the fault suite, and
//! the runtime's own scenario tests run on these).

pub mod eval;
pub mod symbolic;

pub use eval::{episode_seed, evaluate, evaluate_observed, run_episode, run_episode_observed, Episode, EvalConfig, OutcomeCounts, Summary};
pub use symbolic::{FaultKind, Faults, ReadingsPerception, ScriptedEvent, SymbolicEnv, SymbolicPolicies};
