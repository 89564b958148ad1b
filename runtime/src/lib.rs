//! `bladec-runtime`: the library a robot executor links to run a BLADE
//! behavior library. Floor 4: it may depend on `bladec-planner`,
//! `bladec-demo`, `bladec-compiler` and `bladec-grammar`, never on the
//! simulator or the CLI.
//!
//! The facade is what a robot stack needs:
//! - the four traits it implements ([`Perception`], [`Policies`]/[`Policy`],
//!   [`Environment`], [`GeometryOracle`]) and their data ([`Observation`],
//!   [`AtomReading`], [`Action`], [`Atom`], [`Tensor`]);
//! - the [`Executor`]: whole episodes with [`Executor::run`], or step by
//!   step with [`Executor::start`] and [`Episode::step`], reporting to an
//!   [`Observer`]; [`RunReport`] and its [`Trace`] (a demo trace plus
//!   execution fields);
//! - [`Vocabulary`]: the domain and problem, names and atom texts;
//! - [`RuntimeError`], one enum naming the failing component.
//!
//! Modules for what sits beside the loop: [`behavior`] (ground behaviors
//! as atom literals, to predict effects), [`manifest`] and [`bindings`]
//! (`artifacts.toml`: predicates and behaviors bound to learned models;
//! TorchScript with the `torch` feature in `torch`), [`manifests`] (several
//! manifests used as one), [`diffusion`] (the
//! sampling loop of diffusion policies: noise schedule, DDIM, action chunks), [`geometry`] (posed
//! shapes, sweeps and blocking, the one geometry of bladec). Test doubles
//! (the symbolic environment with seeded faults) are in `testing`, behind
//! the `testing` feature.

pub mod behavior;
pub mod bindings;
pub mod diffusion;
mod error;
mod executor;
mod formula;
pub mod geometry;
mod interfaces;
pub mod manifest;
pub mod manifests;
mod observer;
mod planning;
#[cfg(feature = "testing")]
pub mod testing;
#[cfg(feature = "torch")]
pub mod torch;
mod trace;
mod vocab;

pub use behavior::AtomSet;
pub use error::{ComponentError, RuntimeError};
pub use executor::{BudgetKind, Budgets, Decision, Episode, Executor, ExecutorConfig, Parts, RunReport, Stop};
pub use interfaces::{Action, Atom, AtomReading, BehaviorCall, Environment, GeometryOracle, Observation, Perception, Policies, Policy, PolicyStep, Tensor};
pub use observer::{NoObserver, Observer};
pub use trace::{PlanRecord, Trace, TraceOutcome};
pub use vocab::Vocabulary;
