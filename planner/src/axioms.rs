//! Derived predicates (PDDL axioms) in the flat task. A state stores the
//! derived facts next to the basic ones, so successor generation, the goal
//! test and duplicate detection need nothing special; after every change to
//! the basic facts, [`Axioms::close`] recomputes the derived ones, stratum
//! by stratum: a rule that reads a derived predicate under negation is
//! evaluated only once that predicate's stratum is final, which is what
//! gives negation-as-failure its meaning (PDDL 2.2's stratified semantics).

use crate::state::{clear, has, set};
use crate::task::FactId;
use serde::Serialize;

/// One ground rule: `head` holds when every fact of `body` holds.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Axiom {
    pub head: FactId,
    pub body: Vec<FactId>,
}

/// The ground rules of a task, ordered by stratum.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Axioms {
    rules: Vec<Axiom>,
    /// Stratum `s` owns `rules[bounds[s]..bounds[s + 1]]`.
    bounds: Vec<usize>,
    /// Derived facts per stratum, each with its complement fact if some
    /// formula reads it negated: `(fact, complement)`.
    derived: Vec<Vec<(FactId, Option<FactId>)>>,
    /// Rules with each fact in their body (CSR over `rules`).
    users_start: Vec<u32>,
    users: Vec<u32>,
}

impl Axioms {
    /// `rules` with the stratum of each, and the derived facts with their
    /// stratum and complement. Facts index `0..num_facts`.
    pub fn new(mut rules: Vec<(usize, Axiom)>, derived: Vec<(usize, FactId, Option<FactId>)>, num_facts: usize) -> Axioms {
        rules.sort_by_key(|(s, a)| (*s, a.head));
        let strata = rules.iter().map(|(s, _)| s + 1).chain(derived.iter().map(|(s, _, _)| s + 1)).max().unwrap_or(0);
        let mut bounds = vec![0; strata + 1];
        for (s, _) in &rules {
            bounds[s + 1] += 1;
        }
        for s in 0..strata {
            bounds[s + 1] += bounds[s];
        }
        let mut by_stratum = vec![Vec::new(); strata];
        for (s, f, c) in derived {
            by_stratum[s].push((f, c));
        }
        let rules: Vec<Axiom> = rules.into_iter().map(|(_, a)| a).collect();
        let mut users_start = vec![0u32; num_facts + 1];
        for r in &rules {
            for f in &r.body {
                users_start[f.index() + 1] += 1;
            }
        }
        for f in 0..num_facts {
            users_start[f + 1] += users_start[f];
        }
        let mut fill = users_start.clone();
        let mut users = vec![0u32; users_start[num_facts] as usize];
        for (i, r) in rules.iter().enumerate() {
            for f in &r.body {
                users[fill[f.index()] as usize] = i as u32;
                fill[f.index()] += 1;
            }
        }
        Axioms { rules, bounds, derived: by_stratum, users_start, users }
    }

    pub fn is_empty(&self) -> bool {
        self.derived.is_empty()
    }

    pub fn rules(&self) -> &[Axiom] {
        &self.rules
    }

    /// Every derived fact with its complement, if some formula reads it negated.
    pub fn derived_facts(&self) -> impl Iterator<Item = (FactId, Option<FactId>)> + '_ {
        self.derived.iter().flatten().copied()
    }

    /// Complements of derived facts. The delete relaxation cannot tell when
    /// a derived atom becomes false, so heuristics take these as free.
    pub fn derived_complements(&self) -> impl Iterator<Item = FactId> + '_ {
        self.derived.iter().flatten().filter_map(|&(_, c)| c)
    }

    /// Recomputes every derived fact (and complement) of `state` from its
    /// basic facts: per stratum, a counting fixpoint (each rule waits for
    /// its unmet body facts, as unit propagation does).
    pub fn close(&self, state: &mut [u64]) {
        if self.is_empty() {
            return;
        }
        for &(f, c) in self.derived.iter().flatten() {
            clear(state, f.index());
            if let Some(c) = c {
                clear(state, c.index());
            }
        }
        let mut waiting = vec![0u32; self.rules.len()];
        let mut queue: Vec<FactId> = Vec::new();
        for s in 0..self.derived.len() {
            let (lo, hi) = (self.bounds[s], self.bounds[s + 1]);
            for (i, rule) in self.rules[lo..hi].iter().enumerate() {
                let unmet = rule.body.iter().filter(|f| !has(state, f.index())).count() as u32;
                waiting[lo + i] = unmet;
                if unmet == 0 {
                    queue.push(rule.head);
                }
            }
            while let Some(f) = queue.pop() {
                if has(state, f.index()) {
                    continue;
                }
                set(state, f.index());
                let users = &self.users[self.users_start[f.index()] as usize..self.users_start[f.index() + 1] as usize];
                for &r in users {
                    let r = r as usize;
                    if (lo..hi).contains(&r) {
                        waiting[r] -= 1;
                        if waiting[r] == 0 {
                            queue.push(self.rules[r].head);
                        }
                    }
                }
            }
            for &(f, c) in &self.derived[s] {
                if let Some(c) = c {
                    if !has(state, f.index()) {
                        set(state, c.index());
                    }
                }
            }
        }
    }
}
