//! The grounded task: flat, integer-indexed tables that the search reads.
//! Nothing here refers back to the lifted IR except for printing (the
//! action and object ids of each operator).

use crate::axioms::Axioms;
use bladec_compiler::ir::{ActionId, ObjectId, PredId};
use serde::Serialize;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(transparent)]
pub struct FactId(pub u32);

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(transparent)]
pub struct OpId(pub u32);

impl FactId {
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

impl OpId {
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// A ground atom of the lifted task.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub struct AtomKey {
    pub predicate: PredId,
    pub args: Box<[ObjectId]>,
}

/// A proposition of the search: a fluent ground atom, or the complement of
/// one (introduced to compile negative preconditions away).
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Fact {
    pub atom: Option<AtomKey>,
    /// True for `(not atom)`; `atom` is `None` only for the synthetic goal fact.
    pub negated: bool,
}

/// An effect that fires when all of `condition` holds before the operator.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct CondEffect {
    pub condition: Vec<FactId>,
    pub add: Vec<FactId>,
    pub del: Vec<FactId>,
}

/// A ground literal of a precondition level the search does not plan over.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct GroundLiteral {
    pub atom: AtomKey,
    pub positive: bool,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Operator {
    /// `None` for the synthetic operators that reach a disjunctive goal.
    pub action: Option<ActionId>,
    pub args: Vec<ObjectId>,
    pub pre: Vec<FactId>,
    pub add: Vec<FactId>,
    pub del: Vec<FactId>,
    pub cond: Vec<CondEffect>,
    pub cost: u32,
    /// (fact, complement) pairs this operator may change. Applying it sets
    /// each complement to the negation of its fact afterwards, which keeps
    /// them consistent even when adds and deletes are conditional.
    pub complements: Vec<(FactId, FactId)>,
    /// Preconditions of levels >= 2 (not planned over unless flattened),
    /// each a disjunction of conjunctions of ground literals.
    pub higher_levels: Vec<(u32, Vec<Vec<GroundLiteral>>)>,
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct Task {
    pub facts: Vec<Fact>,
    pub ops: Vec<Operator>,
    pub init: Vec<FactId>,
    pub goal: Vec<FactId>,
    /// Whether costs come from `(:metric minimize (total-cost))`.
    pub uses_costs: bool,
    /// Ground derived-predicate rules; empty for tasks without `:derived`.
    pub axioms: Axioms,
}

impl Task {
    pub fn num_facts(&self) -> usize {
        self.facts.len()
    }

    /// The packed initial state: `init`, then the derived facts it implies.
    pub fn initial_state(&self) -> Vec<u64> {
        let mut s = vec![0u64; self.num_facts().div_ceil(64).max(1)];
        for f in &self.init {
            crate::state::set(&mut s, f.index());
        }
        self.axioms.close(&mut s);
        s
    }
}
