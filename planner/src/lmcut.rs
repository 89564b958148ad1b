//! The LM-cut heuristic (Helmert and Domshlak, 2009): admissible, and far
//! more informed than h_max, so A* with it is the planner's optimal
//! configuration. Each round computes h_max under the costs left, walks the
//! justification graph (each operator hangs off its most expensive
//! precondition), cuts it where it enters the zone that reaches the goal at
//! zero cost, adds the cheapest cut cost to h and takes it off every cut
//! operator; it ends when the goal's h_max is 0.
//!
//! Admissible for STRIPS with negative conditions (compiled to complement
//! facts) and action costs; conditional effects and derived predicates
//! break its cost partitioning, so [`LmCut::new`] refuses them.

use crate::heuristic::{CostQueue, RelaxedCost};
use crate::state::has;
use crate::task::Task;

const INF: u64 = u64::MAX;

struct Op {
    pre: (u32, u32),
    eff: (u32, u32),
    cost: u64,
}

pub(crate) struct LmCut {
    ops: Vec<Op>,
    eff_data: Vec<u32>,
    /// Operators by precondition fact and by effect fact (CSR).
    pre_of: (Vec<u32>, Vec<u32>),
    eff_of: (Vec<u32>, Vec<u32>),
    facts: usize,
    /// The artificial goal fact (reached by an operator needing the goal)
    /// and start fact (the precondition of operators that have none).
    goal: u32,
    start: u32,
    // Scratch, reused across evaluations.
    left: Vec<u64>,
    hmax: Vec<u64>,
    waiting: Vec<u32>,
    pcf: Vec<u32>,
    queue: CostQueue,
    goal_zone: Vec<bool>,
    reached: Vec<bool>,
    stack: Vec<u32>,
}

/// Why LM-cut would not be admissible on `task`, if it would not.
pub fn unsupported(task: &Task) -> Option<String> {
    if task.ops.iter().any(|o| !o.cond.is_empty()) {
        Some("the task has conditional effects after grounding".into())
    } else if !task.axioms.is_empty() {
        Some("the task has derived predicates".into())
    } else {
        None
    }
}

fn csr(n: usize, lists: impl Iterator<Item = (u32, u32)> + Clone) -> (Vec<u32>, Vec<u32>) {
    let mut start = vec![0u32; n + 1];
    for (f, _) in lists.clone() {
        start[f as usize + 1] += 1;
    }
    for f in 0..n {
        start[f + 1] += start[f];
    }
    let mut fill = start.clone();
    let mut data = vec![0u32; start[n] as usize];
    for (f, op) in lists {
        data[fill[f as usize] as usize] = op;
        fill[f as usize] += 1;
    }
    (start, data)
}

fn slice(index: &(Vec<u32>, Vec<u32>), f: u32) -> &[u32] {
    &index.1[index.0[f as usize] as usize..index.0[f as usize + 1] as usize]
}

impl LmCut {
    /// `Err` says why LM-cut would not be admissible on this task.
    pub fn new(task: &Task, costs: RelaxedCost) -> Result<LmCut, String> {
        if let Some(why) = unsupported(task) {
            return Err(why);
        }
        let facts = task.num_facts();
        let (goal, start) = (facts as u32, facts as u32 + 1);
        let (mut ops, mut pre_data, mut eff_data) = (Vec::new(), Vec::new(), Vec::new());
        let mut push = |pre: &mut dyn Iterator<Item = u32>, eff: &mut dyn Iterator<Item = u32>, cost: u64| {
            let p0 = pre_data.len() as u32;
            pre_data.extend(pre);
            if pre_data.len() as u32 == p0 {
                pre_data.push(start);
            }
            let e0 = eff_data.len() as u32;
            eff_data.extend(eff);
            ops.push(Op { pre: (p0, pre_data.len() as u32), eff: (e0, eff_data.len() as u32), cost });
        };
        for op in task.ops.iter().filter(|o| !o.add.is_empty()) {
            push(&mut op.pre.iter().map(|f| f.0), &mut op.add.iter().map(|f| f.0), costs.of(op.cost));
        }
        push(&mut task.goal.iter().map(|f| f.0), &mut std::iter::once(goal), 0);
        let n = facts + 2;
        let pre_of = csr(n, ops.iter().enumerate().flat_map(|(i, o)| pre_data[o.pre.0 as usize..o.pre.1 as usize].iter().map(move |&f| (f, i as u32))));
        let eff_of = csr(n, ops.iter().enumerate().flat_map(|(i, o)| eff_data[o.eff.0 as usize..o.eff.1 as usize].iter().map(move |&f| (f, i as u32))));
        let m = ops.len();
        Ok(LmCut {
            ops,
            eff_data,
            pre_of,
            eff_of,
            facts,
            goal,
            start,
            left: vec![0; m],
            hmax: vec![INF; n],
            waiting: vec![0; m],
            pcf: vec![0; m],
            queue: CostQueue::default(),
            goal_zone: vec![false; n],
            reached: vec![false; n],
            stack: Vec::new(),
        })
    }

    fn state_facts<'s>(&self, state: &'s [u64]) -> impl Iterator<Item = u32> + 's {
        let facts = self.facts;
        (0..facts).filter(move |&f| has(state, f)).map(|f| f as u32)
    }

    /// h_max of every fact under the costs left, and each operator's most
    /// expensive precondition (its precondition choice).
    fn compute_hmax(&mut self, state: &[u64]) {
        self.hmax.fill(INF);
        self.queue.clear();
        for (i, op) in self.ops.iter().enumerate() {
            self.waiting[i] = op.pre.1 - op.pre.0;
        }
        let initial: Vec<u32> = self.state_facts(state).chain(std::iter::once(self.start)).collect();
        for f in initial {
            self.hmax[f as usize] = 0;
            self.queue.push(0, f);
        }
        while let Some((c, f)) = self.queue.pop() {
            if c > self.hmax[f as usize] {
                continue;
            }
            for &o in slice(&self.pre_of, f) {
                let o = o as usize;
                self.waiting[o] -= 1;
                if self.waiting[o] > 0 {
                    continue;
                }
                // The last precondition reached is the most expensive one.
                self.pcf[o] = f;
                let total = c.saturating_add(self.left[o]);
                let op = &self.ops[o];
                for &e in &self.eff_data[op.eff.0 as usize..op.eff.1 as usize] {
                    if total < self.hmax[e as usize] {
                        self.hmax[e as usize] = total;
                        self.queue.push(total, e);
                    }
                }
            }
        }
    }

    /// The heuristic value of `state`; `None` when the goal is relaxed-unreachable.
    pub fn evaluate(&mut self, state: &[u64]) -> Option<u64> {
        for (l, op) in self.left.iter_mut().zip(&self.ops) {
            *l = op.cost;
        }
        let mut h: u64 = 0;
        loop {
            self.compute_hmax(state);
            match self.hmax[self.goal as usize] {
                INF => return None,
                0 => return Some(h),
                _ => {}
            }
            // The goal zone: facts that reach the goal through zero-cost operators.
            self.goal_zone.fill(false);
            self.goal_zone[self.goal as usize] = true;
            self.stack.clear();
            self.stack.push(self.goal);
            while let Some(e) = self.stack.pop() {
                for &o in slice(&self.eff_of, e) {
                    let p = self.pcf[o as usize];
                    if self.left[o as usize] == 0 && self.waiting[o as usize] == 0 && !self.goal_zone[p as usize] {
                        self.goal_zone[p as usize] = true;
                        self.stack.push(p);
                    }
                }
            }
            // What the state reaches in the justification graph without
            // entering the goal zone; the cut leaves it into the zone.
            self.reached.fill(false);
            self.stack.clear();
            let initial: Vec<u32> = self.state_facts(state).chain(std::iter::once(self.start)).collect();
            for f in initial {
                if !self.goal_zone[f as usize] {
                    self.reached[f as usize] = true;
                    self.stack.push(f);
                }
            }
            let mut cut: Vec<u32> = Vec::new();
            while let Some(f) = self.stack.pop() {
                for &o in slice(&self.pre_of, f) {
                    if self.waiting[o as usize] != 0 || self.pcf[o as usize] != f {
                        continue;
                    }
                    let op = &self.ops[o as usize];
                    let mut into_zone = false;
                    for &e in &self.eff_data[op.eff.0 as usize..op.eff.1 as usize] {
                        if self.goal_zone[e as usize] {
                            into_zone = true;
                        } else if !self.reached[e as usize] {
                            self.reached[e as usize] = true;
                            self.stack.push(e);
                        }
                    }
                    if into_zone {
                        cut.push(o);
                    }
                }
            }
            cut.sort_unstable();
            cut.dedup();
            let m = cut.iter().map(|&o| self.left[o as usize]).min().unwrap_or(0);
            if m == 0 {
                // Cannot happen for a cut of a goal zone that excludes the
                // state; stop rather than loop if it ever does.
                return Some(h);
            }
            h = h.saturating_add(m);
            for &o in &cut {
                self.left[o as usize] -= m;
            }
        }
    }
}
