//! Successor generation and operator application on packed states. Each
//! operator is watched by one of its preconditions (the one fewest other
//! operators share), so a state only looks at operators whose watched fact
//! it contains.

use crate::state::{clear, has, set};
use crate::task::{OpId, Task};

pub struct Successors {
    by_fact: Vec<Vec<OpId>>,
    always: Vec<OpId>,
}

impl Successors {
    pub fn new(task: &Task) -> Self {
        let mut uses = vec![0usize; task.num_facts()];
        for op in &task.ops {
            for f in &op.pre {
                uses[f.index()] += 1;
            }
        }
        let mut by_fact = vec![Vec::new(); task.num_facts()];
        let mut always = Vec::new();
        for (i, op) in task.ops.iter().enumerate() {
            match op.pre.iter().min_by_key(|f| uses[f.index()]) {
                Some(f) => by_fact[f.index()].push(OpId(i as u32)),
                None => always.push(OpId(i as u32)),
            }
        }
        Successors { by_fact, always }
    }

    pub fn applicable(&self, task: &Task, state: &[u64], out: &mut Vec<OpId>) {
        out.clear();
        out.extend_from_slice(&self.always);
        for (w, &word) in state.iter().enumerate() {
            let mut bits = word;
            while bits != 0 {
                let f = w * 64 + bits.trailing_zeros() as usize;
                bits &= bits - 1;
                if let Some(ops) = self.by_fact.get(f) {
                    for &op in ops {
                        if task.ops[op.index()].pre.iter().all(|p| has(state, p.index())) {
                            out.push(op);
                        }
                    }
                }
            }
        }
    }
}

/// Writes the successor of `state` under `op` into `out`. Conditions are
/// evaluated in the old state; deletes are applied before adds; derived
/// facts are then recomputed.
pub fn apply(task: &Task, state: &[u64], op: OpId, out: &mut Vec<u64>) {
    let op = &task.ops[op.index()];
    out.clear();
    out.extend_from_slice(state);
    for f in &op.del {
        clear(out, f.index());
    }
    let fired: Vec<usize> = op.cond.iter().enumerate().filter(|(_, c)| c.condition.iter().all(|f| has(state, f.index()))).map(|(i, _)| i).collect();
    for &i in &fired {
        for f in &op.cond[i].del {
            clear(out, f.index());
        }
    }
    for f in &op.add {
        set(out, f.index());
    }
    for &i in &fired {
        for f in &op.cond[i].add {
            set(out, f.index());
        }
    }
    for &(f, c) in &op.complements {
        if has(out, f.index()) {
            clear(out, c.index());
        } else {
            set(out, c.index());
        }
    }
    task.axioms.close(out);
}

pub fn satisfies(state: &[u64], facts: &[crate::task::FactId]) -> bool {
    facts.iter().all(|f| has(state, f.index()))
}
