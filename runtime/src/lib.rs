//! `bladec-runtime`: the library a robot executor links to run a BLADE
//! behavior library. Floor 4: it may depend on `bladec-planner`,
//! `bladec-compiler` and `bladec-grammar`, never on the CLI.
//!
//! - [`interfaces`]: the traits a robot stack implements (`Perception`,
//!   `Policy`/`Policies`, `Environment`, `GeometryOracle`).
//! - [`executor`]: the bi-level plan / execute / replan loop with budgets,
//!   distinct stop reasons and an execution trace ([`trace`]).
//! - [`planning`]: level-1 planning from a belief, re-using the grounding.
//! - [`symbolic`]: a ground-truth symbolic environment with seeded faults;
//!   [`eval`] runs and summarises episodes in it.
//! - [`manifest`]: `artifacts.toml`, binding predicates and behaviors to
//!   learned artifacts (TorchScript with the `torch` feature).
//! - [`geometry`]: posed shapes, swept regions, containment, and a
//!   `GeometryOracle` over them.

pub mod behavior;
pub mod bindings;
pub mod eval;
pub mod executor;
pub mod formula;
pub mod geometry;
pub mod interfaces;
pub mod manifest;
pub mod planning;
pub mod rng;
pub mod symbolic;
#[cfg(feature = "torch")]
pub mod torch;
pub mod trace;
pub mod vocab;

pub use executor::{Budgets, Executor, ExecutorConfig, Parts, RunReport, Stop};
pub use interfaces::{
    Action, AtomReading, BehaviorCall, Environment, GeometryOracle, Observation, Perception, Policies, Policy, PolicyStep, RuntimeError, Tensor,
};
pub use vocab::Vocabulary;
