//! Generating landmarks by back-chaining, in the manner of RHW (Richter,
//! Helmert and Westphal 2008) on the STRIPS tables:
//!
//! 1. Every goal fact is a landmark.
//! 2. For a landmark L not true initially, a relaxed exploration from the
//!    initial state that never applies an operator adding L gives the
//!    *first achievers* of L: its achievers whose preconditions are
//!    reachable before L. The plan's first achiever of L is one of them,
//!    so a fact in the precondition of every first achiever is a landmark,
//!    ordered greedy-necessarily before L (it holds right before L first
//!    does).
//! 3. Where the first achievers need different facts of one predicate
//!    (unload from truck 1 or truck 2 needs `(in p t1)` or `(in p t2)`),
//!    that small set is a *disjunctive* landmark, ordered the same way.
//! 4. Reasonable orderings between goals: when every achiever of goal A
//!    deletes goal B, A should be achieved before B (otherwise B must be
//!    achieved again).
//!
//! Conditional effects count through their conditions (a relaxed operator
//! per effect), derived predicates through their rules.

use crate::limits::{Budget, LimitHit, Phase};
use crate::relaxed::{Relaxation, AXIOM};
use crate::state::has;
use crate::task::{FactId, OpId, Task};
use std::collections::{BTreeMap, HashMap, VecDeque};

/// A landmark: one fact, or a disjunction of facts (one of which every
/// plan makes true at some point).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Landmark {
    /// Sorted; one fact unless `disjunctive`.
    pub facts: Vec<FactId>,
    pub disjunctive: bool,
    /// A fact of the goal (it must also hold at the end).
    pub goal: bool,
    /// True in the initial state.
    pub initial: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum OrderingKind {
    /// `before` holds in the state right before `after` first does.
    GreedyNecessary,
    /// `after` had better not be achieved before `before` (it would be
    /// destroyed again).
    Reasonable,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Ordering {
    pub before: usize,
    pub after: usize,
    pub kind: OrderingKind,
}

/// Which landmarks to look for.
#[derive(Clone, Copy, Debug)]
pub struct LandmarkOptions {
    pub disjunctive: bool,
    /// The largest disjunctive landmark kept (larger ones say little).
    pub max_disjunction: usize,
    pub reasonable: bool,
}

impl Default for LandmarkOptions {
    fn default() -> Self {
        LandmarkOptions { disjunctive: true, max_disjunction: 4, reasonable: true }
    }
}

#[derive(Clone, Debug, Default)]
pub struct LandmarkGraph {
    pub landmarks: Vec<Landmark>,
    pub orderings: Vec<Ordering>,
    /// Some landmark has no first achiever: the goal is unreachable.
    pub unsolvable: bool,
}

impl LandmarkGraph {
    /// The landmarks of `task` (empty when it has no goal facts).
    pub fn generate(task: &Task, options: &LandmarkOptions, budget: &Budget) -> Result<LandmarkGraph, LimitHit> {
        budget.enter(Phase::Landmarks);
        let rx = Relaxation::new(task);
        Generator::new(task, &rx, options).run(budget)
    }

    /// Whether landmark `l` holds in `state`.
    #[inline]
    pub fn holds(&self, l: usize, state: &[u64]) -> bool {
        self.landmarks[l].facts.iter().any(|f| has(state, f.index()))
    }
}

struct Generator<'t> {
    task: &'t Task,
    rx: &'t Relaxation,
    options: &'t LandmarkOptions,
    /// True from the start of every exploration: the initial state and the
    /// complements of derived facts (the axioms decide them; the
    /// relaxation treats them as free).
    initial: Vec<bool>,
    graph: LandmarkGraph,
    simple: HashMap<FactId, usize>,
    disjunctive: HashMap<Vec<FactId>, usize>,
    ordered: std::collections::HashSet<Ordering>,
    // Scratch for the explorations.
    waiting: Vec<u32>,
    reached: Vec<bool>,
    queue: Vec<FactId>,
}

impl<'t> Generator<'t> {
    fn new(task: &'t Task, rx: &'t Relaxation, options: &'t LandmarkOptions) -> Self {
        let n = task.num_facts();
        let state = task.initial_state();
        let mut initial: Vec<bool> = (0..n).map(|f| has(&state, f)).collect();
        for f in task.axioms.derived_complements() {
            initial[f.index()] = true;
        }
        Generator {
            task,
            rx,
            options,
            initial,
            graph: LandmarkGraph::default(),
            simple: HashMap::new(),
            disjunctive: HashMap::new(),
            ordered: Default::default(),
            waiting: vec![0; rx.ops.len()],
            reached: vec![false; n],
            queue: Vec::new(),
        }
    }

    fn add(&mut self, facts: Vec<FactId>, goal: bool) -> (usize, bool) {
        let existing = if facts.len() == 1 { self.simple.get(&facts[0]) } else { self.disjunctive.get(&facts) };
        if let Some(&id) = existing {
            self.graph.landmarks[id].goal |= goal;
            return (id, false);
        }
        let id = self.graph.landmarks.len();
        let initial = facts.iter().any(|f| self.initial[f.index()]);
        if facts.len() == 1 {
            self.simple.insert(facts[0], id);
        } else {
            self.disjunctive.insert(facts.clone(), id);
        }
        self.graph.landmarks.push(Landmark { disjunctive: facts.len() > 1, facts, goal, initial });
        (id, true)
    }

    fn order(&mut self, before: usize, after: usize, kind: OrderingKind) {
        let o = Ordering { before, after, kind };
        if before != after && self.ordered.insert(o) {
            self.graph.orderings.push(o);
        }
    }

    /// Marks what a relaxed exploration from the initial state reaches
    /// without applying any relaxed operator that adds a fact of `avoid`.
    fn explore_without(&mut self, avoid: &[FactId], budget: &Budget) -> Result<(), LimitHit> {
        let rx = self.rx;
        let excluded = |r: usize| rx.eff(r).iter().any(|f| avoid.contains(f));
        for (r, op) in rx.ops.iter().enumerate() {
            self.waiting[r] = op.pre_len;
        }
        self.reached.fill(false);
        self.queue.clear();
        for f in 0..self.initial.len() {
            if self.initial[f] {
                self.reached[f] = true;
                self.queue.push(FactId(f as u32));
            }
        }
        for &r in &rx.no_pre {
            if !excluded(r as usize) {
                for &e in rx.eff(r as usize) {
                    if !self.reached[e.index()] {
                        self.reached[e.index()] = true;
                        self.queue.push(e);
                    }
                }
            }
        }
        while let Some(f) = self.queue.pop() {
            budget.tick()?;
            for &r in rx.pre_of.of(f.index()) {
                let r = r as usize;
                self.waiting[r] -= 1;
                if self.waiting[r] == 0 && !excluded(r) {
                    for &e in rx.eff(r) {
                        if !self.reached[e.index()] {
                            self.reached[e.index()] = true;
                            self.queue.push(e);
                        }
                    }
                }
            }
        }
        Ok(())
    }

    fn run(mut self, budget: &Budget) -> Result<LandmarkGraph, LimitHit> {
        let mut todo: VecDeque<usize> = VecDeque::new();
        for &g in &self.task.goal {
            let (id, new) = self.add(vec![g], true);
            if new {
                todo.push_back(id);
            }
        }
        while let Some(id) = todo.pop_front() {
            budget.tick()?;
            if self.graph.landmarks[id].initial {
                continue;
            }
            let facts = self.graph.landmarks[id].facts.clone();
            self.explore_without(&facts, budget)?;
            let rx = self.rx;
            let mut first: Vec<usize> = Vec::new();
            for f in &facts {
                for &r in rx.achievers.of(f.index()) {
                    if rx.pre(r as usize).iter().all(|p| self.reached[p.index()]) {
                        first.push(r as usize);
                    }
                }
            }
            first.sort_unstable();
            first.dedup();
            if first.is_empty() {
                self.graph.unsolvable = true;
                continue;
            }
            // Shared preconditions: in every first achiever's precondition.
            let mut shared: Vec<FactId> = rx.pre(first[0]).to_vec();
            for &r in &first[1..] {
                let pre = rx.pre(r);
                shared.retain(|f| pre.contains(f));
            }
            shared.retain(|f| !facts.contains(f));
            for &p in &shared {
                let (pid, new) = self.add(vec![p], false);
                self.order(pid, id, OrderingKind::GreedyNecessary);
                if new {
                    todo.push_back(pid);
                }
            }
            if self.options.disjunctive && first.len() > 1 {
                for d in self.disjunctions(&first, &shared) {
                    let (did, new) = self.add(d, false);
                    self.order(did, id, OrderingKind::GreedyNecessary);
                    if new {
                        todo.push_back(did);
                    }
                }
            }
        }
        // A disjunction that contains a fact landmark says nothing more.
        let covered: Vec<bool> = self.graph.landmarks.iter().map(|l| l.disjunctive && l.facts.iter().any(|f| self.simple.contains_key(f))).collect();
        if self.options.reasonable {
            self.reasonable_goal_orderings();
        }
        Ok(remove(self.graph, &covered))
    }

    /// Candidate disjunctive landmarks: per predicate (and sign), the
    /// preconditions of that predicate the first achievers need, when
    /// every one of them needs one.
    fn disjunctions(&self, first: &[usize], shared: &[FactId]) -> Vec<Vec<FactId>> {
        let key = |f: FactId| self.task.facts[f.index()].atom.as_ref().map(|a| (a.predicate, self.task.facts[f.index()].negated));
        let mut groups: BTreeMap<(bladec_compiler::ir::PredId, bool), (Vec<FactId>, usize)> = BTreeMap::new();
        for &r in first {
            let mut seen_here: Vec<(bladec_compiler::ir::PredId, bool)> = Vec::new();
            for &p in self.rx.pre(r) {
                if shared.contains(&p) {
                    continue;
                }
                let Some(k) = key(p) else { continue };
                let entry = groups.entry(k).or_insert_with(|| (Vec::new(), 0));
                entry.0.push(p);
                if !seen_here.contains(&k) {
                    seen_here.push(k);
                    entry.1 += 1;
                }
            }
        }
        let mut out = Vec::new();
        for (_, (mut facts, count)) in groups {
            if count != first.len() {
                continue;
            }
            facts.sort_unstable();
            facts.dedup();
            let useful = facts.len() >= 2 && facts.len() <= self.options.max_disjunction && !facts.iter().any(|f| self.initial[f.index()]);
            if useful {
                out.push(facts);
            }
        }
        out
    }

    /// Goal A before goal B when every operator that adds A deletes B.
    fn reasonable_goal_orderings(&mut self) {
        let goals: Vec<usize> = (0..self.graph.landmarks.len()).filter(|&l| self.graph.landmarks[l].goal && !self.graph.landmarks[l].disjunctive).collect();
        for &a in &goals {
            let fa = self.graph.landmarks[a].facts[0];
            let achievers: Vec<OpId> = self.rx.achievers.of(fa.index()).iter().map(|&r| self.rx.ops[r as usize].op).filter(|&o| o != AXIOM).collect();
            if achievers.is_empty() {
                continue;
            }
            for &b in &goals {
                let fb = self.graph.landmarks[b].facts[0];
                if a != b && achievers.iter().all(|o| deletes(self.task, *o, fb)) {
                    self.order(a, b, OrderingKind::Reasonable);
                }
            }
        }
    }
}

fn deletes(task: &Task, op: OpId, f: FactId) -> bool {
    let o = &task.ops[op.index()];
    o.del.contains(&f)
}

/// The graph without the landmarks marked in `drop`, ids renumbered.
fn remove(graph: LandmarkGraph, drop: &[bool]) -> LandmarkGraph {
    let mut new_id = vec![usize::MAX; graph.landmarks.len()];
    let mut landmarks = Vec::new();
    for (i, l) in graph.landmarks.into_iter().enumerate() {
        if !drop[i] {
            new_id[i] = landmarks.len();
            landmarks.push(l);
        }
    }
    let orderings = graph
        .orderings
        .into_iter()
        .filter(|o| new_id[o.before] != usize::MAX && new_id[o.after] != usize::MAX)
        .map(|o| Ordering { before: new_id[o.before], after: new_id[o.after], kind: o.kind })
        .collect();
    LandmarkGraph { landmarks, orderings, unsolvable: graph.unsolvable }
}
