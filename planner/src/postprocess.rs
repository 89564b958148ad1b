//! Plan post-processing: action elimination (Nakhost and Müller, 2010).
//! Greedy search plans often carry detours: an action whose removal, with
//! every later action that then no longer applies, still reaches the goal
//! was redundant. Removing such sets never makes a plan invalid or
//! costlier, and costs one simulation per step and pass. On a long plan
//! that is quadratic, so it stops (with the valid plan it has so far) when
//! the budget runs out.

use crate::limits::{Budget, Phase};
use crate::successors::{apply, satisfies};
use crate::task::{OpId, Task};

/// Whether `plan` without the steps marked in `skip` (and without every
/// later step that no longer applies, which it then marks) reaches the goal.
fn reaches_goal_without(task: &Task, plan: &[OpId], skip: &mut [bool], state: &mut Vec<u64>, next: &mut Vec<u64>) -> bool {
    *state = task.initial_state();
    for (i, &op) in plan.iter().enumerate() {
        if skip[i] {
            continue;
        }
        if !satisfies(state, &task.ops[op.index()].pre) {
            skip[i] = true;
            continue;
        }
        apply(task, state, op, next);
        std::mem::swap(state, next);
    }
    satisfies(state, &task.goal)
}

/// `plan` with redundant steps removed, repeated until no single step can
/// go or `budget` runs out; a plan that does not reach the goal is
/// returned unchanged.
pub fn eliminate_redundant(task: &Task, plan: &[OpId], budget: &Budget) -> Vec<OpId> {
    budget.enter(Phase::PostProcessing);
    let (mut state, mut next) = (Vec::new(), Vec::new());
    let mut plan = plan.to_vec();
    if !reaches_goal_without(task, &plan, &mut vec![false; plan.len()], &mut state, &mut next) {
        return plan;
    }
    loop {
        let mut changed = false;
        let mut i = 0;
        while i < plan.len() {
            if budget.check().is_err() {
                return plan;
            }
            let mut skip = vec![false; plan.len()];
            skip[i] = true;
            if reaches_goal_without(task, &plan, &mut skip, &mut state, &mut next) {
                plan = plan.iter().zip(&skip).filter(|(_, s)| !**s).map(|(o, _)| *o).collect();
                changed = true;
            } else {
                i += 1;
            }
        }
        if !changed {
            return plan;
        }
    }
}
