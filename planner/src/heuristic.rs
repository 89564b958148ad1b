//! Delete-relaxation heuristics over relaxed operators (one per operator,
//! and one per conditional effect with its condition added to the
//! operator's precondition): h_max, h_add, and h_FF as the cost of the relaxed plan
//! extracted along h_add's best supporters, with FF's helpful actions (the
//! relaxed plan's operators applicable in the state). All scratch memory
//! is allocated once per task, not per evaluation.

use crate::state::has;
use crate::task::{FactId, OpId, Task};
use std::cmp::Reverse;
use std::collections::BinaryHeap;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HeuristicKind {
    /// FF: relaxed plan cost (inadmissible), with helpful actions.
    Ff,
    /// Sum of goal costs (inadmissible).
    Add,
    /// Max of goal costs (admissible).
    Max,
    /// 0 at goals, else the cheapest operator cost (admissible).
    Blind,
}

const UNREACHED: u64 = u64::MAX;
const NONE: u32 = u32::MAX;

/// A relaxed operator: an operator's precondition (plus a conditional
/// effect's condition) and every fact it adds. Sharing one counter per
/// precondition set, not per added fact, is what keeps evaluation cheap.
struct Relaxed {
    op: OpId,
    cost: u64,
    pre_start: u32,
    pre_len: u32,
    eff_start: u32,
    eff_len: u32,
}

pub struct Heuristic {
    kind: HeuristicKind,
    relaxed: Vec<Relaxed>,
    pre_data: Vec<FactId>,
    eff_data: Vec<FactId>,
    /// Relaxed operators with each fact in their precondition.
    pre_of: Vec<Vec<u32>>,
    no_pre: Vec<u32>,
    goal: Vec<FactId>,
    is_goal: Vec<bool>,
    min_cost: u64,
    // Scratch, reused across evaluations.
    cost: Vec<u64>,
    supporter: Vec<u32>,
    /// Per relaxed operator: (preconditions not yet reached, accumulated cost),
    /// side by side so that one cache line serves both.
    progress: Vec<(u32, u64)>,
    queue: CostQueue,
    op_marked: Vec<bool>,
    fact_marked: Vec<bool>,
    marked_ops: Vec<OpId>,
    stack: Vec<FactId>,
}

/// A monotone priority queue of facts by cost: buckets for small costs
/// (the common case, O(1) per operation), a heap beyond them.
#[derive(Default)]
struct CostQueue {
    buckets: Vec<Vec<u32>>,
    current: usize,
    in_buckets: usize,
    overflow: BinaryHeap<Reverse<(u64, u32)>>,
}

const MAX_BUCKETS: u64 = 1 << 16;

impl CostQueue {
    fn clear(&mut self) {
        let from = self.current.min(self.buckets.len());
        for b in &mut self.buckets[from..] {
            b.clear();
        }
        self.current = 0;
        self.in_buckets = 0;
        self.overflow.clear();
    }

    fn push(&mut self, cost: u64, f: u32) {
        if cost < MAX_BUCKETS {
            let c = cost as usize;
            if c >= self.buckets.len() {
                self.buckets.resize_with(c + 1, Vec::new);
            }
            // Costs never drop below the one being expanded (Dijkstra order).
            self.current = self.current.min(c);
            self.buckets[c].push(f);
            self.in_buckets += 1;
        } else {
            self.overflow.push(Reverse((cost, f)));
        }
    }

    fn pop(&mut self) -> Option<(u64, u32)> {
        while self.in_buckets > 0 {
            if let Some(f) = self.buckets[self.current].pop() {
                self.in_buckets -= 1;
                return Some((self.current as u64, f));
            }
            self.current += 1;
        }
        self.overflow.pop().map(|Reverse(x)| x)
    }
}

/// The heuristic value (`None`: dead end) and, for h_FF, helpful actions.
#[derive(Debug, Default)]
pub struct Evaluation {
    pub h: Option<u64>,
    pub preferred: Vec<OpId>,
}

impl Heuristic {
    pub fn new(task: &Task, kind: HeuristicKind) -> Self {
        let mut relaxed = Vec::new();
        let (mut pre_data, mut eff_data) = (Vec::new(), Vec::new());
        for (i, op) in task.ops.iter().enumerate() {
            let mut add = |pre: &[FactId], effects: &[FactId]| {
                if effects.is_empty() {
                    return;
                }
                relaxed.push(Relaxed {
                    op: OpId(i as u32),
                    cost: op.cost as u64,
                    pre_start: pre_data.len() as u32,
                    pre_len: pre.len() as u32,
                    eff_start: eff_data.len() as u32,
                    eff_len: effects.len() as u32,
                });
                pre_data.extend_from_slice(pre);
                eff_data.extend_from_slice(effects);
            };
            add(&op.pre, &op.add);
            for c in &op.cond {
                let mut pre = op.pre.clone();
                pre.extend_from_slice(&c.condition);
                pre.sort();
                pre.dedup();
                add(&pre, &c.add);
            }
        }
        let n = task.num_facts();
        let mut pre_of = vec![Vec::new(); n];
        let mut no_pre = Vec::new();
        for (r, rop) in relaxed.iter().enumerate() {
            if rop.pre_len == 0 {
                no_pre.push(r as u32);
            }
            for f in &pre_data[rop.pre_start as usize..(rop.pre_start + rop.pre_len) as usize] {
                pre_of[f.index()].push(r as u32);
            }
        }
        let min_cost = task.ops.iter().map(|o| o.cost as u64).min().unwrap_or(0);
        let nr = relaxed.len();
        Heuristic {
            kind,
            relaxed,
            pre_data,
            eff_data,
            pre_of,
            no_pre,
            goal: task.goal.clone(),
            is_goal: (0..n).map(|f| task.goal.contains(&FactId(f as u32))).collect(),
            min_cost,
            cost: vec![UNREACHED; n],
            supporter: vec![NONE; n],
            progress: vec![(0, 0); nr],
            queue: CostQueue::default(),
            op_marked: vec![false; task.ops.len()],
            fact_marked: vec![false; n],
            marked_ops: Vec::new(),
            stack: Vec::new(),
        }
    }

    pub fn kind(&self) -> HeuristicKind {
        self.kind
    }

    fn enqueue(&mut self, f: FactId, cost: u64, by: u32) {
        if cost < self.cost[f.index()] {
            self.cost[f.index()] = cost;
            self.supporter[f.index()] = by;
            self.queue.push(cost, f.0);
        }
    }

    fn fire(&mut self, r: usize, total: u64) {
        let (start, len) = (self.relaxed[r].eff_start as usize, self.relaxed[r].eff_len as usize);
        for k in start..start + len {
            let e = self.eff_data[k];
            self.enqueue(e, total, r as u32);
        }
    }

    /// Relaxed exploration: costs of every fact from `state` (Dijkstra-like).
    fn explore(&mut self, state: &[u64], max: bool) {
        self.cost.fill(UNREACHED);
        self.supporter.fill(NONE);
        self.queue.clear();
        for (p, rop) in self.progress.iter_mut().zip(&self.relaxed) {
            *p = (rop.pre_len, 0);
        }
        for (w, &word) in state.iter().enumerate() {
            let mut bits = word;
            while bits != 0 {
                let f = w * 64 + bits.trailing_zeros() as usize;
                bits &= bits - 1;
                if f < self.cost.len() {
                    self.enqueue(FactId(f as u32), 0, NONE);
                }
            }
        }
        for i in 0..self.no_pre.len() {
            let r = self.no_pre[i] as usize;
            let c = self.relaxed[r].cost;
            self.fire(r, c);
        }
        // Once every goal has its final cost, nothing later can matter.
        let mut goals_left = self.goal.len();
        while let Some((c, f)) = self.queue.pop() {
            if c > self.cost[f as usize] {
                continue;
            }
            if self.is_goal[f as usize] {
                goals_left -= 1;
                if goals_left == 0 {
                    break;
                }
            }
            for k in 0..self.pre_of[f as usize].len() {
                let r = self.pre_of[f as usize][k] as usize;
                let p = &mut self.progress[r];
                p.1 = if max { p.1.max(c) } else { p.1.saturating_add(c) };
                p.0 -= 1;
                if p.0 == 0 {
                    let total = p.1.saturating_add(self.relaxed[r].cost);
                    self.fire(r, total);
                }
            }
        }
    }

    pub fn evaluate(&mut self, task: &Task, state: &[u64]) -> Evaluation {
        let at_goal = self.goal.iter().all(|g| has(state, g.index()));
        match self.kind {
            HeuristicKind::Blind => return Evaluation { h: Some(if at_goal { 0 } else { self.min_cost }), preferred: vec![] },
            _ if at_goal => return Evaluation { h: Some(0), preferred: vec![] },
            _ => {}
        }
        self.explore(state, self.kind == HeuristicKind::Max);
        let mut h: u64 = 0;
        for g in &self.goal {
            let c = self.cost[g.index()];
            if c == UNREACHED {
                return Evaluation { h: None, preferred: vec![] };
            }
            h = if self.kind == HeuristicKind::Max { h.max(c) } else { h.saturating_add(c) };
        }
        if self.kind != HeuristicKind::Ff {
            return Evaluation { h: Some(h), preferred: vec![] };
        }
        // Relaxed plan extraction along best supporters.
        self.marked_ops.clear();
        self.stack.clear();
        self.stack.extend_from_slice(&self.goal);
        let mut plan_cost: u64 = 0;
        while let Some(f) = self.stack.pop() {
            if self.fact_marked[f.index()] {
                continue;
            }
            self.fact_marked[f.index()] = true;
            let u = self.supporter[f.index()];
            if u == NONE {
                continue;
            }
            let rop = &self.relaxed[u as usize];
            let (op, cost, start, len) = (rop.op, rop.cost, rop.pre_start as usize, rop.pre_len as usize);
            if !self.op_marked[op.index()] {
                self.op_marked[op.index()] = true;
                self.marked_ops.push(op);
                plan_cost = plan_cost.saturating_add(cost);
            }
            self.stack.extend_from_slice(&self.pre_data[start..start + len]);
        }
        // Preferred operators (FF's helpful actions as Fast Downward defines
        // them): the relaxed plan's operators that are applicable now.
        let mut preferred = Vec::new();
        for &op in &self.marked_ops {
            self.op_marked[op.index()] = false;
            if task.ops[op.index()].pre.iter().all(|p| has(state, p.index())) {
                preferred.push(op);
            }
        }
        self.fact_marked.fill(false);
        // A relaxed plan of zero-cost operators still means work remains.
        let h = if self.marked_ops.is_empty() { 0 } else { plan_cost.max(1) };
        Evaluation { h: Some(h), preferred }
    }
}
