//! The delete relaxation of a task as flat tables: one relaxed operator per
//! operator (its precondition and unconditional adds), one per conditional
//! effect (its condition added to the operator's precondition), and one
//! free operator per derived-predicate rule. The relaxation heuristics and
//! the landmark generator both read it.

use crate::task::{FactId, OpId, Task};

/// The `op` of a relaxed derived-predicate rule: free, and not an action
/// a relaxed plan could contain.
pub(crate) const AXIOM: OpId = OpId(u32::MAX);

/// One relaxed operator: slices of `pre_data` and `eff_data`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct RelaxedOp {
    pub(crate) op: OpId,
    /// The task operator's cost (0 for rules).
    pub(crate) cost: u32,
    pub(crate) pre_start: u32,
    pub(crate) pre_len: u32,
    pub(crate) eff_start: u32,
    pub(crate) eff_len: u32,
}

/// A fact-indexed list of relaxed operators, as one flat array (fact f:
/// `data[start[f]..start[f + 1]]`).
#[derive(Clone, Debug, Default)]
pub(crate) struct Csr {
    start: Vec<u32>,
    data: Vec<u32>,
}

impl Csr {
    fn build(n: usize, pairs: impl Iterator<Item = (FactId, u32)> + Clone) -> Csr {
        let mut start = vec![0u32; n + 1];
        for (f, _) in pairs.clone() {
            start[f.index() + 1] += 1;
        }
        for f in 0..n {
            start[f + 1] += start[f];
        }
        let mut fill = start.clone();
        let mut data = vec![0u32; start[n] as usize];
        for (f, r) in pairs {
            data[fill[f.index()] as usize] = r;
            fill[f.index()] += 1;
        }
        Csr { start, data }
    }

    #[inline]
    pub(crate) fn of(&self, f: usize) -> &[u32] {
        &self.data[self.start[f] as usize..self.start[f + 1] as usize]
    }
}

#[derive(Clone, Debug)]
pub(crate) struct Relaxation {
    pub(crate) ops: Vec<RelaxedOp>,
    pub(crate) pre_data: Vec<FactId>,
    pub(crate) eff_data: Vec<FactId>,
    /// Relaxed operators with each fact in their precondition.
    pub(crate) pre_of: Csr,
    /// Relaxed operators that add each fact.
    pub(crate) achievers: Csr,
    /// Relaxed operators without preconditions.
    pub(crate) no_pre: Vec<u32>,
}

impl Relaxation {
    pub(crate) fn new(task: &Task) -> Relaxation {
        let mut ops = Vec::new();
        let (mut pre_data, mut eff_data) = (Vec::new(), Vec::new());
        for (i, op) in task.ops.iter().enumerate() {
            let mut add = |pre: &[FactId], effects: &[FactId]| {
                if effects.is_empty() {
                    return;
                }
                ops.push(RelaxedOp {
                    op: OpId(i as u32),
                    cost: op.cost,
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
                pre.sort_unstable();
                pre.dedup();
                add(&pre, &c.add);
            }
        }
        for ax in task.axioms.rules() {
            ops.push(RelaxedOp {
                op: AXIOM,
                cost: 0,
                pre_start: pre_data.len() as u32,
                pre_len: ax.body.len() as u32,
                eff_start: eff_data.len() as u32,
                eff_len: 1,
            });
            pre_data.extend_from_slice(&ax.body);
            eff_data.push(ax.head);
        }
        let n = task.num_facts();
        let pre_of = Csr::build(
            n,
            ops.iter().enumerate().flat_map(|(r, o)| pre_data[o.pre_start as usize..(o.pre_start + o.pre_len) as usize].iter().map(move |&f| (f, r as u32))),
        );
        let achievers = Csr::build(
            n,
            ops.iter().enumerate().flat_map(|(r, o)| eff_data[o.eff_start as usize..(o.eff_start + o.eff_len) as usize].iter().map(move |&f| (f, r as u32))),
        );
        let no_pre = ops.iter().enumerate().filter(|(_, o)| o.pre_len == 0).map(|(r, _)| r as u32).collect();
        Relaxation { ops, pre_data, eff_data, pre_of, achievers, no_pre }
    }

    #[inline]
    pub(crate) fn pre(&self, r: usize) -> &[FactId] {
        let o = &self.ops[r];
        &self.pre_data[o.pre_start as usize..(o.pre_start + o.pre_len) as usize]
    }

    #[inline]
    pub(crate) fn eff(&self, r: usize) -> &[FactId] {
        let o = &self.ops[r];
        &self.eff_data[o.eff_start as usize..(o.eff_start + o.eff_len) as usize]
    }
}
