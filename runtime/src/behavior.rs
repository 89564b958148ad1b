//! Ground behaviors lifted out of the planner's tables into plain atom
//! literals, so the executor can predict their effects on its belief and
//! the symbolic environment can apply them to its ground truth, both over
//! sets of true atoms instead of packed planner states.

use crate::interfaces::BehaviorCall;
use bladec_planner::task::{AtomKey, FactId, GroundLiteral, OpId, Task};
use std::collections::BTreeSet;

/// A set of true ground atoms; every other atom is false.
pub type AtomSet = BTreeSet<AtomKey>;

/// A ground literal: the atom and whether it must be true.
pub type Lit = (AtomKey, bool);

#[derive(Clone, Debug, PartialEq)]
pub struct CondEffectLits {
    pub condition: Vec<Lit>,
    pub add: Vec<AtomKey>,
    pub del: Vec<AtomKey>,
}

/// One ground behavior (one disjunct of its level-1 precondition).
#[derive(Clone, Debug, PartialEq)]
pub struct GroundBehavior {
    pub call: BehaviorCall,
    pub pre: Vec<Lit>,
    pub add: Vec<AtomKey>,
    pub del: Vec<AtomKey>,
    pub cond: Vec<CondEffectLits>,
    /// Preconditions of levels >= 2, each a disjunction of conjunctions.
    pub higher: Vec<(u32, Vec<Vec<Lit>>)>,
}

fn fact_lit(task: &Task, f: FactId) -> Option<Lit> {
    let fact = &task.facts[f.index()];
    fact.atom.as_ref().map(|a| (a.clone(), !fact.negated))
}

/// Only the non-complement facts: complements are derived from them.
fn atoms_of(task: &Task, facts: &[FactId]) -> Vec<AtomKey> {
    facts.iter().filter_map(|&f| fact_lit(task, f)).filter(|(_, p)| *p).map(|(a, _)| a).collect()
}

pub fn holds(lit: &Lit, atoms: &AtomSet) -> bool {
    atoms.contains(&lit.0) == lit.1
}

pub fn all_hold(lits: &[Lit], atoms: &AtomSet) -> bool {
    lits.iter().all(|l| holds(l, atoms))
}

/// A disjunction of conjunctions.
pub fn dnf_holds(dnf: &[Vec<Lit>], atoms: &AtomSet) -> bool {
    dnf.iter().any(|c| all_hold(c, atoms))
}

pub fn from_ground_literals(dnf: &[Vec<GroundLiteral>]) -> Vec<Vec<Lit>> {
    dnf.iter().map(|c| c.iter().map(|l| (l.atom.clone(), l.positive)).collect()).collect()
}

impl GroundBehavior {
    /// `None` for the planner's synthetic goal operators.
    pub fn from_task(task: &Task, op: OpId) -> Option<Self> {
        let o = &task.ops[op.index()];
        let action = o.action?;
        Some(GroundBehavior {
            call: BehaviorCall { action, args: o.args.clone() },
            pre: o.pre.iter().filter_map(|&f| fact_lit(task, f)).collect(),
            add: atoms_of(task, &o.add),
            del: atoms_of(task, &o.del),
            cond: o
                .cond
                .iter()
                .map(|c| CondEffectLits {
                    condition: c.condition.iter().filter_map(|&f| fact_lit(task, f)).collect(),
                    add: atoms_of(task, &c.add),
                    del: atoms_of(task, &c.del),
                })
                .collect(),
            higher: o.higher_levels.iter().map(|(l, dnf)| (*l, from_ground_literals(dnf))).collect(),
        })
    }

    /// The literals this behavior makes true (`true`) or false (`false`)
    /// from `atoms`; conditions are read in `atoms`, deletes lose to adds.
    pub fn effects_in(&self, atoms: &AtomSet) -> Vec<Lit> {
        let fired: Vec<&CondEffectLits> = self.cond.iter().filter(|c| all_hold(&c.condition, atoms)).collect();
        let mut out: Vec<Lit> = Vec::new();
        for a in self.del.iter().chain(fired.iter().flat_map(|c| c.del.iter())) {
            out.push((a.clone(), false));
        }
        for a in self.add.iter().chain(fired.iter().flat_map(|c| c.add.iter())) {
            out.retain(|(x, _)| x != a);
            out.push((a.clone(), true));
        }
        out
    }

    /// Applies the effects to `atoms` (the planner's semantics).
    pub fn apply(&self, atoms: &mut AtomSet) {
        for (a, value) in self.effects_in(atoms) {
            set_atom(atoms, a, value);
        }
    }
}

pub fn set_atom(atoms: &mut AtomSet, a: AtomKey, value: bool) {
    if value {
        atoms.insert(a);
    } else {
        atoms.remove(&a);
    }
}
