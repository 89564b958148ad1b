//! The four interfaces a robot stack implements to run behaviors through
//! the executor. They are deliberately small and object-safe
//! (`Box<dyn Perception>` etc.), synchronous, and speak in the runtime's
//! own data types, so a stack can wrap cameras, learned models or a
//! simulator behind them without depending on anything else here.
//!
//! Data flow of one executor step:
//! `Environment::observe` -> [`Observation`] -> `Perception::perceive` (+
//! `GeometryOracle::evaluate` for geometric predicates) -> atom readings ->
//! belief -> plan -> `Policies::start` gives a `Policy` for the chosen
//! behavior -> `Policy::act` -> [`Action`] -> `Environment::step` -> ...

use crate::error::{ComponentError, RuntimeError};
use crate::vocab::Vocabulary;
use bladec_compiler::ir::{ActionId, ObjectId};
/// A ground atom: a predicate and its argument objects, by id (the
/// [`Vocabulary`] names them and parses them from text). The planner's own
/// type, re-exported so that a robot stack needs no other crate.
pub use bladec_planner::task::AtomKey as Atom;
use serde::Serialize;
use std::collections::BTreeMap;

/// A dense `f32` array with its shape (row-major).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Tensor {
    pub shape: Vec<usize>,
    pub data: Vec<f32>,
}

impl Tensor {
    pub fn new(shape: Vec<usize>, data: Vec<f32>) -> Result<Self, RuntimeError> {
        let n: usize = shape.iter().product();
        if n != data.len() {
            return Err(RuntimeError::Invalid(format!("tensor of shape {shape:?} needs {n} values, got {}", data.len())));
        }
        Ok(Tensor { shape, data })
    }

    pub fn vector(data: Vec<f32>) -> Self {
        Tensor { shape: vec![data.len()], data }
    }
}

/// What the robot senses at one frame: named feature tensors (images,
/// object poses, joint states, proprioception) and, from sensors that
/// report symbols directly (a simulator's ground truth, the symbolic test
/// environment, markers), atom readings.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Observation {
    /// Frame index, counting every low-level step of the episode.
    pub frame: u64,
    pub features: BTreeMap<String, Tensor>,
    pub atoms: Vec<AtomReading>,
}

/// The perceived value of one ground atom.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AtomReading {
    pub atom: Atom,
    pub value: bool,
    /// In `[0, 1]`: how sure the source is (a classifier's probability of
    /// the reported value; 1 for ground truth).
    pub confidence: f32,
}

/// A behavior with its arguments, as the planner chose it.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize)]
pub struct BehaviorCall {
    pub action: ActionId,
    pub args: Vec<ObjectId>,
}

impl BehaviorCall {
    /// `(name arg ...)`.
    pub fn text(&self, vocab: &Vocabulary) -> String {
        let mut s = format!("({}", vocab.action_name(self.action));
        for &a in &self.args {
            s.push(' ');
            s.push_str(&vocab.object_name(a));
        }
        s.push(')');
        s
    }
}

/// A low-level action a policy emits.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum Action {
    /// A command vector for the robot (e.g. gripper pose delta + width).
    Command(Vec<f32>),
    /// "Execute this behavior as one step": for environments that act at
    /// the symbolic level, such as the symbolic test environment.
    Behavior(BehaviorCall),
}

/// One output of a policy.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PolicyStep {
    pub action: Action,
    /// The policy considers its behavior complete after this action.
    pub done: bool,
}

/// Turns observations into atom values. Atoms it does not return are
/// *unknown* this frame: the executor then keeps its belief about them
/// (the most-likely-state assumption), so a classifier may answer only
/// for what it can see.
pub trait Perception {
    fn perceive(&mut self, observation: &Observation, vocab: &Vocabulary) -> Result<Vec<AtomReading>, ComponentError>;
}

/// Evaluates geometric predicates (`(:geometric-predicates ...)`, e.g.
/// `is-blocked`) on the current scene. Returns `None` for atoms it cannot
/// decide; the executor then falls back to `Perception`.
pub trait GeometryOracle {
    fn evaluate(&mut self, atom: &Atom, observation: &Observation, vocab: &Vocabulary) -> Option<bool>;
}

/// The controller of one behavior instance: observation in, action out,
/// until it reports `done` (or the executor's per-behavior step budget ends).
pub trait Policy {
    fn act(&mut self, observation: &Observation) -> Result<PolicyStep, ComponentError>;
}

/// Where policies come from: one per behavior call (a learned artifact per
/// behavior, scripted controllers, or the symbolic one-step policy).
pub trait Policies {
    fn start(&mut self, call: &BehaviorCall, vocab: &Vocabulary) -> Result<Box<dyn Policy>, ComponentError>;
}

/// The world: applies low-level actions and returns what is sensed next.
pub trait Environment {
    /// The current observation, without acting.
    fn observe(&mut self, vocab: &Vocabulary) -> Result<Observation, ComponentError>;
    /// Applies `action` and returns the next observation.
    fn step(&mut self, action: &Action, vocab: &Vocabulary) -> Result<Observation, ComponentError>;
}

// Borrowed components work wherever owned ones do, so a caller can keep
// its perception or policies and inspect them after an episode.
impl<T: Perception + ?Sized> Perception for &mut T {
    fn perceive(&mut self, observation: &Observation, vocab: &Vocabulary) -> Result<Vec<AtomReading>, ComponentError> {
        (**self).perceive(observation, vocab)
    }
}

impl<T: GeometryOracle + ?Sized> GeometryOracle for &mut T {
    fn evaluate(&mut self, atom: &Atom, observation: &Observation, vocab: &Vocabulary) -> Option<bool> {
        (**self).evaluate(atom, observation, vocab)
    }
}

impl<T: Policies + ?Sized> Policies for &mut T {
    fn start(&mut self, call: &BehaviorCall, vocab: &Vocabulary) -> Result<Box<dyn Policy>, ComponentError> {
        (**self).start(call, vocab)
    }
}

impl<T: Environment + ?Sized> Environment for &mut T {
    fn observe(&mut self, vocab: &Vocabulary) -> Result<Observation, ComponentError> {
        (**self).observe(vocab)
    }

    fn step(&mut self, action: &Action, vocab: &Vocabulary) -> Result<Observation, ComponentError> {
        (**self).step(action, vocab)
    }
}
