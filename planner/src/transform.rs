//! Re-using one grounding for many initial states and goals: what an
//! executor needs when it replans from a new belief, or plans for a failed
//! higher-level precondition instead of the problem's goal.
//!
//! Grounding prunes by relaxed reachability from the initial state, so a
//! ground task stays *sound* for a new initial state whose fluent atoms are
//! all facts of the task and whose static atoms are exactly the ones it was
//! grounded with: everything reachable from there was reachable before
//! ([`Grounding::sound_for`]). The new tasks come from the task's own
//! transformations ([`Task::set_init`], [`Task::set_goal`],
//! [`Task::add_complements`]), which debug builds check for consistency.

use crate::fxhash::{FxHashMap, FxHashSet};
use crate::ground::{fluent_predicates, ground_within, GroundFailure, GroundOptions, GroundStats};
use crate::limits::Budget;
use crate::task::{AtomKey, FactId, Task};
use bladec_compiler::ir::{Domain, Problem};
use std::collections::BTreeSet;

/// A ground literal of a goal: (atom, must be true).
pub type Literal = (AtomKey, bool);

/// A grounded task with everything needed to derive tasks for other
/// initial states and goals from it.
#[derive(Debug)]
pub struct Grounding {
    task: Task,
    fact_of: FxHashMap<AtomKey, FactId>,
    /// By predicate: kept as facts (changed by effects, or derived).
    fluent: Vec<bool>,
    derived: Vec<bool>,
    /// The static atoms of the initial state it was grounded with.
    static_init: FxHashSet<AtomKey>,
    unsolvable: bool,
    stats: GroundStats,
}

impl Grounding {
    /// Grounds `problem` in full: operators are instantiated even when its
    /// own goal is unreachable, since other goals may not be.
    pub fn new(domain: &Domain, problem: &Problem, opts: &GroundOptions, budget: &Budget) -> Result<Grounding, GroundFailure> {
        let opts = GroundOptions { keep_unsolvable: true, ..opts.clone() };
        let g = ground_within(domain, problem, &opts, budget)?;
        let fluent = fluent_predicates(domain);
        let derived = domain.predicates.iter().map(|p| p.derived).collect();
        let static_init = problem.init.iter().filter(|a| !fluent[a.predicate.index()]).map(AtomKey::from).collect();
        Ok(Grounding { fact_of: g.task.fact_index(), task: g.task, fluent, derived, static_init, unsolvable: g.unsolvable, stats: g.stats })
    }

    /// The task as grounded (the problem's own initial state and goal).
    pub fn task(&self) -> &Task {
        &self.task
    }

    pub fn stats(&self) -> &GroundStats {
        &self.stats
    }

    /// The problem's own goal is not even relaxed-reachable.
    pub fn unsolvable(&self) -> bool {
        self.unsolvable
    }

    /// Whether tasks for the initial state `atoms` may be derived from this
    /// grounding without losing plans. Derived atoms are ignored: the
    /// axioms compute them.
    pub fn sound_for(&self, atoms: &BTreeSet<AtomKey>) -> bool {
        let mut statics = 0;
        for a in atoms {
            let p = a.predicate.index();
            if self.derived[p] {
                continue;
            }
            if self.fluent[p] {
                if !self.fact_of.contains_key(a) {
                    return false;
                }
            } else if self.static_init.contains(a) {
                statics += 1;
            } else {
                return false;
            }
        }
        statics == self.static_init.len()
    }

    /// The task from the initial state `atoms`, for the problem's goal.
    /// Call only when [`Grounding::sound_for`] holds.
    pub fn with_init(&self, atoms: &BTreeSet<AtomKey>) -> Task {
        let mut task = self.task.clone();
        task.set_init(|a| atoms.contains(a));
        task
    }

    /// The task from the initial state `atoms` for the goal `dnf` (a
    /// disjunction of conjunctions of literals). Literals over atoms that
    /// are not facts are decided now: static ones by `atoms`, unreachable
    /// fluent ones are false. `None` when no disjunct can ever hold.
    pub fn with_goal(&self, atoms: &BTreeSet<AtomKey>, dnf: &[Vec<Literal>]) -> Option<Task> {
        let mut disjuncts: Vec<Vec<(FactId, bool)>> = Vec::new();
        'disjunct: for conj in dnf {
            let mut lits = Vec::new();
            for (atom, positive) in conj {
                match self.fact_of.get(atom) {
                    Some(&f) => lits.push((f, *positive)),
                    None => {
                        let value = !self.fluent[atom.predicate.index()] && atoms.contains(atom);
                        if value != *positive {
                            continue 'disjunct;
                        }
                    }
                }
            }
            disjuncts.push(lits);
        }
        if disjuncts.is_empty() {
            return None;
        }
        let mut task = self.task.clone();
        let mut negs: Vec<FactId> = disjuncts.iter().flatten().filter(|(_, p)| !p).map(|&(f, _)| f).collect();
        negs.sort_unstable();
        negs.dedup();
        let comps: FxHashMap<FactId, FactId> = negs.iter().copied().zip(task.add_complements(&negs)).collect();
        task.set_goal(disjuncts.iter().map(|d| d.iter().map(|&(f, p)| if p { f } else { comps[&f] }).collect()).collect());
        task.set_init(|a| atoms.contains(a));
        Some(task)
    }
}
