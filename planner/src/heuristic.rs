//! Delete-relaxation heuristics over relaxed operators (one per operator,
//! and one per conditional effect with its condition added to the
//! operator's precondition): h_max, h_add, and h_FF as the cost of the relaxed plan
//! extracted along h_add's best supporters, with FF's helpful actions (the
//! relaxed plan's operators applicable in the state). All scratch memory
//! is allocated once per task, not per evaluation.

use crate::relaxed::{Relaxation, AXIOM};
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
    /// LM-cut (admissible, much tighter than h_max): STRIPS tasks only.
    LmCut,
}

/// Which operator costs the heuristic counts. Greedy search only follows
/// h, and an h built on action costs sends it astray where costs vary
/// widely (elevators: fast and slow lifts); FF and LAMA's first iteration
/// count every operator as one. A* needs the real costs to be optimal.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum HeuristicCosts {
    /// Unit costs for EHC and greedy best-first search, action costs for A*.
    #[default]
    Auto,
    /// The task's action costs.
    Action,
    /// Every operator costs 1.
    Unit,
    /// Every operator costs its action cost plus 1 (LAMA's `plusone`):
    /// plan length and cost both count, and zero-cost actions are not free.
    PlusOne,
}

/// The cost the relaxation gives one operator, once the search has settled
/// what [`HeuristicCosts::Auto`] means.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RelaxedCost {
    Action,
    Unit,
    PlusOne,
}

impl RelaxedCost {
    pub(crate) fn of(self, cost: u32) -> u64 {
        match self {
            RelaxedCost::Action => cost as u64,
            RelaxedCost::Unit => 1,
            RelaxedCost::PlusOne => cost as u64 + 1,
        }
    }
}

const UNREACHED: u64 = u64::MAX;
const NONE: u32 = u32::MAX;

pub struct Heuristic {
    kind: HeuristicKind,
    rx: Relaxation,
    /// Each relaxed operator's cost under the chosen [`RelaxedCost`].
    op_cost: Vec<u64>,
    goal: Vec<FactId>,
    /// Reached in every exploration: complements of derived facts.
    free: Vec<FactId>,
    is_goal: Vec<bool>,
    min_cost: u64,
    // Scratch, reused across evaluations.
    cost: Vec<u64>,
    supporter: Vec<u32>,
    /// Per relaxed operator: (preconditions not yet reached, accumulated cost),
    /// side by side so that one cache line serves both.
    progress: Vec<(u32, u64)>,
    /// What `progress` is reset to before each exploration (one memcpy).
    progress_init: Vec<(u32, u64)>,
    queue: CostQueue,
    op_marked: Vec<bool>,
    fact_marked: Vec<bool>,
    marked_ops: Vec<OpId>,
    stack: Vec<FactId>,
    /// Set for [`HeuristicKind::LmCut`] on tasks it supports; on others
    /// (see `lmcut::unsupported`) the admissible h_max stands in.
    lmcut: Option<crate::lmcut::LmCut>,
}

/// A monotone priority queue of facts by cost: buckets for small costs
/// (the common case, O(1) per operation), a heap beyond them.
#[derive(Default)]
pub(crate) struct CostQueue {
    buckets: Vec<Vec<u32>>,
    current: usize,
    in_buckets: usize,
    overflow: BinaryHeap<Reverse<(u64, u32)>>,
}

const MAX_BUCKETS: u64 = 1 << 16;

impl CostQueue {
    pub(crate) fn clear(&mut self) {
        let from = self.current.min(self.buckets.len());
        for b in &mut self.buckets[from..] {
            b.clear();
        }
        self.current = 0;
        self.in_buckets = 0;
        self.overflow.clear();
    }

    pub(crate) fn push(&mut self, cost: u64, f: u32) {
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

    pub(crate) fn pop(&mut self) -> Option<(u64, u32)> {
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
    /// `costs`: what each operator counts (see [`HeuristicCosts`]).
    pub fn new(task: &Task, kind: HeuristicKind, costs: RelaxedCost) -> Self {
        let rx = Relaxation::new(task);
        let op_cost = rx.ops.iter().map(|r| if r.op == AXIOM { 0 } else { costs.of(r.cost) }).collect();
        let n = task.num_facts();
        let min_cost = task.ops.iter().map(|o| costs.of(o.cost)).min().unwrap_or(0);
        let progress_init: Vec<(u32, u64)> = rx.ops.iter().map(|r| (r.pre_len, 0)).collect();
        let mut is_goal = vec![false; n];
        for g in &task.goal {
            is_goal[g.index()] = true;
        }
        Heuristic {
            kind,
            op_cost,
            goal: task.goal.clone(),
            free: task.axioms.derived_complements().collect(),
            is_goal,
            min_cost,
            cost: vec![UNREACHED; n],
            supporter: vec![NONE; n],
            progress: progress_init.clone(),
            progress_init,
            queue: CostQueue::default(),
            op_marked: vec![false; task.ops.len()],
            fact_marked: vec![false; n],
            marked_ops: Vec::new(),
            stack: Vec::new(),
            lmcut: if kind == HeuristicKind::LmCut { crate::lmcut::LmCut::new(task, costs).ok() } else { None },
            rx,
        }
    }

    /// The size of one relaxed exploration (relaxed operators and their
    /// precondition entries): what an evaluation costs at most.
    pub fn size(&self) -> usize {
        self.rx.ops.len() + self.rx.pre_data.len()
    }

    pub fn kind(&self) -> HeuristicKind {
        self.kind
    }

    /// Relaxed exploration: costs of every fact from `state` (Dijkstra-like),
    /// accumulating precondition costs by max (`MAX`) or by sum. This is the
    /// planner's hot loop, so it works on disjoint field borrows and flat
    /// slices, and the max/add choice is made at compile time.
    fn explore<const MAX: bool>(&mut self, state: &[u64]) {
        let Heuristic { rx, op_cost, is_goal, cost, supporter, progress, progress_init, queue, goal, free, .. } = self;
        cost.fill(UNREACHED);
        supporter.fill(NONE);
        queue.clear();
        progress.copy_from_slice(progress_init);
        // Plain slices keep base pointers and lengths in registers in the loop.
        let (cost, supporter, progress) = (&mut cost[..], &mut supporter[..], &mut progress[..]);
        let (relaxed, eff_data, op_cost, is_goal) = (&rx.ops[..], &rx.eff_data[..], &op_cost[..], &is_goal[..]);
        #[inline(always)]
        fn reach(cost: &mut [u64], supporter: &mut [u32], queue: &mut CostQueue, f: u32, c: u64, by: u32) {
            let slot = &mut cost[f as usize];
            if c < *slot {
                *slot = c;
                supporter[f as usize] = by;
                queue.push(c, f);
            }
        }
        let facts = is_goal.len();
        for (w, &word) in state.iter().enumerate() {
            let mut bits = word;
            while bits != 0 {
                let f = w * 64 + bits.trailing_zeros() as usize;
                bits &= bits - 1;
                if f < facts {
                    reach(cost, supporter, queue, f as u32, 0, NONE);
                }
            }
        }
        for f in free.iter() {
            reach(cost, supporter, queue, f.0, 0, NONE);
        }
        for &r in rx.no_pre.iter() {
            let rop = &relaxed[r as usize];
            for e in &eff_data[rop.eff_start as usize..(rop.eff_start + rop.eff_len) as usize] {
                reach(cost, supporter, queue, e.0, op_cost[r as usize], r);
            }
        }
        // Once every goal has its final cost, nothing later can matter.
        let mut goals_left = goal.len();
        while let Some((c, f)) = queue.pop() {
            if c > cost[f as usize] {
                continue;
            }
            if is_goal[f as usize] {
                goals_left -= 1;
                if goals_left == 0 {
                    break;
                }
            }
            for &r in rx.pre_of.of(f as usize) {
                let p = &mut progress[r as usize];
                p.1 = if MAX { p.1.max(c) } else { p.1.saturating_add(c) };
                p.0 -= 1;
                if p.0 == 0 {
                    let rop = &relaxed[r as usize];
                    let total = p.1.saturating_add(op_cost[r as usize]);
                    for e in &eff_data[rop.eff_start as usize..(rop.eff_start + rop.eff_len) as usize] {
                        reach(cost, supporter, queue, e.0, total, r);
                    }
                }
            }
        }
    }

    /// The operators of the relaxed plan of the last h_FF evaluation that
    /// was not at a goal (empty otherwise).
    pub fn relaxed_plan(&self) -> &[OpId] {
        &self.marked_ops
    }

    pub fn evaluate(&mut self, task: &Task, state: &[u64]) -> Evaluation {
        self.marked_ops.clear();
        let at_goal = self.goal.iter().all(|g| has(state, g.index()));
        match self.kind {
            HeuristicKind::Blind => return Evaluation { h: Some(if at_goal { 0 } else { self.min_cost }), preferred: vec![] },
            _ if at_goal => return Evaluation { h: Some(0), preferred: vec![] },
            _ => {}
        }
        if self.kind == HeuristicKind::LmCut {
            if let Some(lmcut) = &mut self.lmcut {
                return Evaluation { h: lmcut.evaluate(state), preferred: vec![] };
            }
        }
        if matches!(self.kind, HeuristicKind::Max | HeuristicKind::LmCut) {
            self.explore::<true>(state);
        } else {
            self.explore::<false>(state);
        }
        let mut h: u64 = 0;
        for g in &self.goal {
            let c = self.cost[g.index()];
            if c == UNREACHED {
                return Evaluation { h: None, preferred: vec![] };
            }
            h = if matches!(self.kind, HeuristicKind::Max | HeuristicKind::LmCut) { h.max(c) } else { h.saturating_add(c) };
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
            let rop = &self.rx.ops[u as usize];
            let (op, cost, start, len) = (rop.op, self.op_cost[u as usize], rop.pre_start as usize, rop.pre_len as usize);
            if op != AXIOM && !self.op_marked[op.index()] {
                self.op_marked[op.index()] = true;
                self.marked_ops.push(op);
                plan_cost = plan_cost.saturating_add(cost);
            }
            self.stack.extend_from_slice(&self.rx.pre_data[start..start + len]);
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
        // Not at the goal, so work remains even if the relaxed plan is free
        // (zero-cost operators, or a goal reached through a free complement).
        let h = plan_cost.max(1);
        Evaluation { h: Some(h), preferred }
    }
}
