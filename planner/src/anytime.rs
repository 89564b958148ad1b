//! The anytime mode after a first plan, as LAMA's later iterations:
//! restarting weighted A* (lazy, h_FF and landmark count counting cost + 1,
//! preferred operators) with weights 5, 3, 2, 1 and then 1 again, each run
//! pruning every node whose cost reaches the best plan's so far, until the
//! budget runs out or a run at weight 1 finds nothing better. Every plan is
//! shortened by action elimination before it is compared, and every better
//! one is reported as it is found.

use crate::heuristic::RelaxedCost;
use crate::limits::Budget;
use crate::postprocess::eliminate_redundant;
use crate::search::lazy::{Lazy, LazyOptions};
use crate::search::{Stats, Status};
use crate::task::{OpId, Task};

/// The weights of the restarts; the last one repeats.
pub const WEIGHTS: [u64; 4] = [5, 3, 2, 1];

/// The cost of `plan` (synthetic goal operators cost 0).
pub fn plan_cost(task: &Task, plan: &[OpId]) -> u64 {
    plan.iter().map(|o| task.ops[o.index()].cost as u64).sum()
}

/// Improves on `first` (a valid plan) until the budget runs out; calls
/// `better` with each plan cheaper than all before it. Returns the best
/// plan and the work done.
pub fn improve(task: &Task, first: Vec<OpId>, budget: &Budget, better: &mut dyn FnMut(&[OpId], u64)) -> (Vec<OpId>, Stats) {
    let mut best_cost = plan_cost(task, &first);
    let mut best = first;
    let mut stats = Stats::default();
    if best_cost == 0 || budget.check().is_err() {
        return (best, stats);
    }
    let costs = if task.uses_costs { RelaxedCost::PlusOne } else { RelaxedCost::Unit };
    let options = LazyOptions { landmarks: true, landmark_preferred: false, costs, weight: Some(WEIGHTS[0]), boost: 1000, bound: Some(best_cost) };
    let Ok(mut lazy) = Lazy::new(task, options, budget) else { return (best, stats) };
    for i in 0.. {
        let w = WEIGHTS[i.min(WEIGHTS.len() - 1)];
        lazy.options.weight = Some(w);
        lazy.options.bound = Some(best_cost);
        let (status, s) = lazy.run(budget);
        stats.absorb(&s);
        match status {
            Status::Solved(plan) => {
                let plan = eliminate_redundant(task, &plan, budget);
                let cost = plan_cost(task, &plan);
                if cost < best_cost {
                    best_cost = cost;
                    best = plan;
                    better(&best, best_cost);
                    if best_cost == 0 {
                        break;
                    }
                } else if w == 1 {
                    break;
                }
            }
            // Nothing cheaper within the bound at weight 1: stop; at a
            // larger weight, a smaller one may still find something.
            Status::Unsolvable | Status::Failed if w == 1 => break,
            Status::Unsolvable | Status::Failed => {}
            Status::Limit(_) => break,
        }
        if budget.check().is_err() {
            break;
        }
    }
    (best, stats)
}
