//! The landmark-count heuristic (LAMA; Richter and Westphal 2010): a
//! state's value is the number (or the cheapest achiever cost) of the
//! landmarks still *needed* on the path to it: those never reached, and
//! those reached but false again while they are goals or must still hold
//! before a greedy-necessary successor that is not reached yet. Which
//! landmarks were reached depends on the path, so each search node keeps a
//! bitset ([`Reached`]) progressed from its parent's. A landmark reasonably
//! ordered after one not yet reached does not count as reached.
//!
//! Preferred operators: applicable operators that achieve a needed
//! landmark that is false now.

use super::graph::{LandmarkGraph, OrderingKind};
use crate::heuristic::RelaxedCost;
use crate::relaxed::{Relaxation, AXIOM};
use crate::state::has;
use crate::task::{OpId, Task};

/// The landmarks reached on the path to a state, one bit each.
pub type Reached = [u64];

pub struct LandmarkCount {
    graph: LandmarkGraph,
    words: usize,
    gn_children: Vec<Vec<u32>>,
    reasonable_parents: Vec<Vec<u32>>,
    /// Per landmark, the relaxed operators that add one of its facts.
    achievers: Vec<Vec<u32>>,
    /// Per landmark, what counting it costs.
    cost: Vec<u64>,
    rx: Relaxation,
    holds: Vec<bool>,
}

impl LandmarkCount {
    pub fn new(task: &Task, graph: LandmarkGraph, costs: RelaxedCost) -> LandmarkCount {
        let n = graph.landmarks.len();
        let rx = Relaxation::new(task);
        let mut gn_children = vec![Vec::new(); n];
        let mut reasonable_parents = vec![Vec::new(); n];
        for o in &graph.orderings {
            match o.kind {
                OrderingKind::GreedyNecessary => gn_children[o.before].push(o.after as u32),
                OrderingKind::Reasonable => reasonable_parents[o.after].push(o.before as u32),
            }
        }
        let achievers: Vec<Vec<u32>> = graph
            .landmarks
            .iter()
            .map(|l| {
                let mut a: Vec<u32> = l.facts.iter().flat_map(|f| rx.achievers.of(f.index()).iter().copied()).collect();
                a.sort_unstable();
                a.dedup();
                a
            })
            .collect();
        let cost = achievers
            .iter()
            .map(|a| match costs {
                RelaxedCost::Unit => 1,
                _ => a.iter().map(|&r| if rx.ops[r as usize].op == AXIOM { 0 } else { costs.of(rx.ops[r as usize].cost) }).min().unwrap_or(1),
            })
            .collect();
        LandmarkCount { words: n.div_ceil(64).max(1), gn_children, reasonable_parents, achievers, cost, rx, holds: vec![false; n], graph }
    }

    pub fn graph(&self) -> &LandmarkGraph {
        &self.graph
    }

    pub fn num_landmarks(&self) -> usize {
        self.graph.landmarks.len()
    }

    /// Words per [`Reached`] set.
    pub fn words(&self) -> usize {
        self.words
    }

    fn compute_holds(&mut self, state: &[u64]) {
        for (l, h) in self.holds.iter_mut().enumerate() {
            *h = self.graph.landmarks[l].facts.iter().any(|f| has(state, f.index()));
        }
    }

    /// The reached set of a state whose path reached `parent` before it
    /// (`None` for the initial state).
    pub fn progress(&mut self, parent: Option<&Reached>, state: &[u64], out: &mut Vec<u64>) {
        self.compute_holds(state);
        out.clear();
        match parent {
            Some(p) => out.extend_from_slice(p),
            None => out.resize(self.words, 0),
        }
        let was = |l: usize, set: &[u64]| set[l / 64] & (1 << (l % 64)) != 0;
        for l in 0..self.holds.len() {
            if !self.holds[l] || was(l, out) {
                continue;
            }
            let parents_ok = self.reasonable_parents[l].iter().all(|&p| parent.is_some_and(|set| was(p as usize, set)) || self.holds[p as usize]);
            if parents_ok {
                out[l / 64] |= 1 << (l % 64);
            }
        }
    }

    /// Where two paths reach one state, only what both reached counts.
    pub fn merge(into: &mut [u64], other: &Reached) {
        for (a, b) in into.iter_mut().zip(other) {
            *a &= *b;
        }
    }

    /// The heuristic value of `state` with `reached`; fills `preferred`
    /// (if given) with applicable operators achieving a needed landmark.
    /// Call [`LandmarkCount::progress`] for `state` first.
    pub fn evaluate(&mut self, task: &Task, reached: &Reached, state: &[u64], preferred: Option<&mut Vec<OpId>>) -> u64 {
        let was = |l: usize| reached[l / 64] & (1 << (l % 64)) != 0;
        let mut h = 0u64;
        let mut want = preferred;
        if let Some(p) = want.as_deref_mut() {
            p.clear();
        }
        for l in 0..self.holds.len() {
            let needed = !was(l) || (!self.holds[l] && (self.graph.landmarks[l].goal || self.gn_children[l].iter().any(|&c| !was(c as usize))));
            if !needed {
                continue;
            }
            h = h.saturating_add(self.cost[l]);
            if self.holds[l] {
                continue;
            }
            if let Some(p) = want.as_deref_mut() {
                for &r in &self.achievers[l] {
                    let rop = &self.rx.ops[r as usize];
                    if rop.op != AXIOM && self.rx.pre(r as usize).iter().all(|f| has(state, f.index())) && !p.contains(&rop.op) {
                        p.push(rop.op);
                    }
                }
            }
        }
        // A goal state needs nothing; anywhere else some goal is needed.
        if h == 0 && !task.goal.iter().all(|g| has(state, g.index())) {
            h = 1;
        }
        h
    }
}
