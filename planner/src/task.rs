//! The grounded task: flat, integer-indexed tables that the search reads.
//! Nothing here refers back to the lifted IR except for printing (the
//! action and object ids of each operator) and [`AtomKey`], the one
//! conversion between the IR's atoms and ground atoms.
//!
//! The task's own transformations live here too, so that the grounder and
//! every caller that re-targets a grounded task (a new initial state, a
//! new goal) share one implementation: [`Task::set_init`],
//! [`Task::set_goal`], [`Task::add_complements`], and
//! [`Task::check_consistency`], which debug builds run after each of them.

use crate::axioms::Axioms;
use crate::fxhash::FxHashMap;
use bladec_compiler::ir::{ActionId, Atom, GroundAtom, ObjectId, PredId, Term};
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

impl AtomKey {
    pub fn new(predicate: PredId, args: impl Into<Box<[ObjectId]>>) -> AtomKey {
        AtomKey { predicate, args: args.into() }
    }

    /// A lifted atom with its variables bound (`binding[v]` for `?v`).
    pub fn bind(atom: &Atom, binding: &[ObjectId]) -> AtomKey {
        let arg = |t: &Term| match *t {
            Term::Var(v) => binding[v.index()],
            Term::Object(o) => o,
        };
        AtomKey { predicate: atom.predicate, args: atom.args.iter().map(arg).collect() }
    }

    /// The atom as the IR writes an initial-state atom (without a span).
    pub fn to_ground_atom(&self) -> GroundAtom {
        GroundAtom { predicate: self.predicate, args: self.args.to_vec(), span: Default::default() }
    }
}

impl From<&GroundAtom> for AtomKey {
    fn from(a: &GroundAtom) -> AtomKey {
        AtomKey { predicate: a.predicate, args: a.args.as_slice().into() }
    }
}

/// A proposition of the search: a fluent ground atom, or the complement of
/// one (introduced to compile negative preconditions away).
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Fact {
    /// `None` only for the synthetic goal fact.
    pub atom: Option<AtomKey>,
    /// True for `(not atom)`.
    pub negated: bool,
    /// The fact of the same atom with the other sign, where there is one.
    pub complement: Option<FactId>,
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

fn sort_dedup(v: &mut Vec<FactId>) {
    v.sort_unstable();
    v.dedup();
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

    /// The positive fact of every atom that is one, by atom.
    pub fn fact_index(&self) -> FxHashMap<AtomKey, FactId> {
        let mut out = FxHashMap::default();
        for (i, f) in self.facts.iter().enumerate() {
            if let (Some(a), false) = (&f.atom, f.negated) {
                out.insert(a.clone(), FactId(i as u32));
            }
        }
        out
    }

    /// Whether fact `f` is derived (recomputed by the axioms in each state).
    fn derived_flags(&self) -> Vec<bool> {
        let mut out = vec![false; self.facts.len()];
        for (f, c) in self.axioms.derived_facts() {
            out[f.index()] = true;
            if let Some(c) = c {
                out[c.index()] = true;
            }
        }
        out
    }

    /// Sets the initial state to the atoms for which `holds` says true:
    /// each basic fact whose atom holds, each complement whose atom does
    /// not. Derived facts are left to the axioms ([`Task::initial_state`]).
    pub fn set_init(&mut self, holds: impl Fn(&AtomKey) -> bool) {
        let derived = self.derived_flags();
        self.init = self
            .facts
            .iter()
            .enumerate()
            .filter(|&(i, f)| !derived[i] && f.atom.as_ref().is_some_and(|a| holds(a) != f.negated))
            .map(|(i, _)| FactId(i as u32))
            .collect();
        self.debug_check();
    }

    /// Makes `disjuncts` (each a conjunction of facts) the goal. One
    /// disjunct is the goal itself; several get zero-cost synthetic
    /// operators that reach a goal fact; none gives a goal fact nothing
    /// reaches (the task is then proven unsolvable). Synthetic operators of
    /// an earlier goal are removed first, and its goal fact is re-used.
    pub fn set_goal(&mut self, mut disjuncts: Vec<Vec<FactId>>) {
        self.ops.retain(|o| o.action.is_some());
        for d in &mut disjuncts {
            sort_dedup(d);
        }
        disjuncts.sort();
        disjuncts.dedup();
        if disjuncts.len() == 1 {
            self.goal = disjuncts.pop().unwrap_or_default();
        } else {
            let gf = match self.facts.iter().position(|f| f.atom.is_none()) {
                Some(i) => FactId(i as u32),
                None => {
                    self.facts.push(Fact { atom: None, negated: false, complement: None });
                    FactId(self.facts.len() as u32 - 1)
                }
            };
            for d in disjuncts {
                self.ops.push(Operator {
                    action: None,
                    args: vec![],
                    pre: d,
                    add: vec![gf],
                    del: vec![],
                    cond: vec![],
                    cost: 0,
                    complements: vec![],
                    higher_levels: vec![],
                });
            }
            self.goal = vec![gf];
        }
        self.debug_check();
    }

    /// Gives each of `facts` (positive facts) a complement fact, unless it
    /// has one, and returns the complements in order. Every operator that
    /// deletes a fact then adds its complement and vice versa (so that the
    /// delete relaxation sees how to reach a negative condition), and lists
    /// the pair so that application keeps the two consistent. The initial
    /// state gets the new complements of atoms it does not hold.
    pub fn add_complements(&mut self, facts: &[FactId]) -> Vec<FactId> {
        let mut out = Vec::with_capacity(facts.len());
        let mut new: FxHashMap<FactId, FactId> = FxHashMap::default();
        for &f in facts {
            if let Some(c) = self.facts[f.index()].complement {
                out.push(c);
                continue;
            }
            let c = FactId(self.facts.len() as u32);
            let atom = self.facts[f.index()].atom.clone();
            self.facts.push(Fact { atom, negated: true, complement: Some(f) });
            self.facts[f.index()].complement = Some(c);
            new.insert(f, c);
            out.push(c);
        }
        if new.is_empty() {
            return out;
        }
        self.mirror_complements(&new);
        let in_init: Vec<bool> = {
            let mut v = vec![false; self.facts.len()];
            for f in &self.init {
                v[f.index()] = true;
            }
            v
        };
        let derived = self.derived_flags();
        let mut added: Vec<FactId> = new.iter().filter(|(f, _)| !in_init[f.index()] && !derived[f.index()]).map(|(_, &c)| c).collect();
        added.sort_unstable();
        self.init.extend(added);
        self.init.sort_unstable();
        out
    }

    /// Makes every operator that deletes a fact of `pairs` (fact ->
    /// complement) add its complement and vice versa, and list the pair.
    pub(crate) fn mirror_complements(&mut self, pairs: &FxHashMap<FactId, FactId>) {
        for op in &mut self.ops {
            mirror(&mut op.add, &mut op.del, &mut op.complements, pairs);
            for c in &mut op.cond {
                mirror(&mut c.add, &mut c.del, &mut op.complements, pairs);
            }
            op.complements.sort_unstable();
            op.complements.dedup();
        }
    }

    /// Checks the invariants the search relies on: ids in range, complement
    /// pairs symmetric and listed by every operator that changes them,
    /// exactly one fact of each basic pair in the initial state. Debug builds
    /// run it after every transformation.
    pub fn check_consistency(&self) -> Result<(), String> {
        let n = self.facts.len();
        let in_range = |fs: &[FactId], what: &str| match fs.iter().find(|f| f.index() >= n) {
            Some(f) => Err(format!("{what} refers to fact {} of {n}", f.0)),
            None => Ok(()),
        };
        in_range(&self.init, "the initial state")?;
        in_range(&self.goal, "the goal")?;
        for (i, f) in self.facts.iter().enumerate() {
            if let Some(c) = f.complement {
                let other = self.facts.get(c.index()).ok_or_else(|| format!("fact {i}'s complement {} is out of range", c.0))?;
                if other.complement != Some(FactId(i as u32)) || other.negated == f.negated || other.atom != f.atom {
                    return Err(format!("facts {i} and {} are not each other's complement", c.0));
                }
            }
        }
        for (i, op) in self.ops.iter().enumerate() {
            in_range(&op.pre, &format!("operator {i}'s precondition"))?;
            in_range(&op.add, &format!("operator {i}'s add list"))?;
            in_range(&op.del, &format!("operator {i}'s delete list"))?;
            let touched = op.add.iter().chain(&op.del).chain(op.cond.iter().flat_map(|c| c.add.iter().chain(&c.del)));
            for &f in touched {
                let fact = &self.facts[f.index()];
                if let Some(c) = fact.complement {
                    let pair = if fact.negated { (c, f) } else { (f, c) };
                    if !op.complements.contains(&pair) {
                        return Err(format!("operator {i} changes fact {} but does not keep its complement {} consistent", f.0, c.0));
                    }
                }
            }
        }
        let derived = self.derived_flags();
        let mut in_init = vec![false; n];
        for f in &self.init {
            in_init[f.index()] = true;
        }
        for (i, f) in self.facts.iter().enumerate() {
            if let (Some(c), false, false) = (f.complement, f.negated, derived[i]) {
                if in_init[i] == in_init[c.index()] {
                    return Err(format!("the initial state holds {} of fact {i} and its complement {}", if in_init[i] { "both" } else { "neither" }, c.0));
                }
            }
        }
        Ok(())
    }

    #[inline]
    pub(crate) fn debug_check(&self) {
        #[cfg(debug_assertions)]
        if let Err(e) = self.check_consistency() {
            panic!("inconsistent task: {e}");
        }
    }
}

/// Adds the mirrored effects of `new` (fact -> its new complement) to one
/// add/delete list pair.
fn mirror(add: &mut Vec<FactId>, del: &mut Vec<FactId>, pairs: &mut Vec<(FactId, FactId)>, new: &FxHashMap<FactId, FactId>) {
    let (mut more_add, mut more_del) = (Vec::new(), Vec::new());
    for f in del.iter() {
        if let Some(&c) = new.get(f) {
            more_add.push(c);
            pairs.push((*f, c));
        }
    }
    for f in add.iter() {
        if let Some(&c) = new.get(f) {
            more_del.push(c);
            pairs.push((*f, c));
        }
    }
    if more_add.is_empty() && more_del.is_empty() {
        return;
    }
    add.extend(more_add);
    del.extend(more_del);
    sort_dedup(add);
    sort_dedup(del);
    // PDDL applies deletes before adds: what is added stays true.
    del.retain(|f| add.binary_search(f).is_err());
}
