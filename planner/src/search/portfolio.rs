//! The default search: a portfolio that interleaves two complementary
//! searches on one thread in equal slices of work (not of time: the same
//! input gives the same plan on every run and machine), each resuming
//! where it stopped, until one finds a plan (and says which) or proves the
//! task unsolvable:
//!
//! 1. `lama`: lazy greedy best-first search with h_FF and the landmark
//!    count (LAMA's first iteration), strong where landmarks and relaxed
//!    plans guide well (logistics-like transport, elevators, parking);
//! 2. `bfws`: best-first width search, strong where goals are many and
//!    independent and heuristics plateau (visitall, driverlog, freecell).
//!
//! Interleaving costs about half the time on a problem one of them solves
//! alone, and nothing on the many that the first slice settles. The
//! choice and the slice come from the benchmark (README, "The planner").

use super::lazy::{Lazy, LazyOptions, LazySearch};
use super::width::Bfws;
use super::{Stats, Status};
use crate::heuristic::RelaxedCost;
use crate::limits::Budget;
use crate::task::Task;
/// One turn of a component, in units of [`Stats::work`]: about 10 to 50
/// ms on this project's machines.
pub const SLICE: u64 = 20_000_000;

enum Component<'t> {
    Lama(Box<LazySearch<'t>>),
    Bfws(Box<Bfws<'t>>),
}

impl Component<'_> {
    fn name(&self) -> &'static str {
        match self {
            Component::Lama(_) => "lama",
            Component::Bfws(_) => "bfws",
        }
    }

    fn step(&mut self, budget: &Budget) -> Option<Status> {
        match self {
            Component::Lama(s) => s.step(budget, SLICE),
            Component::Bfws(s) => s.step(budget, SLICE),
        }
    }

    fn stats(&self) -> Stats {
        match self {
            Component::Lama(s) => s.stats(),
            Component::Bfws(s) => s.stats(),
        }
    }
}

/// Runs the portfolio; the stats sum the components' and name the one that
/// found the plan.
pub fn run(task: &Task, costs: RelaxedCost, budget: &Budget) -> (Status, Stats) {
    let lama = match Lazy::new(task, LazyOptions::lama_first(costs), budget) {
        Ok(l) => LazySearch::new(l),
        Err(hit) => return (Status::Limit(hit), Stats::default()),
    };
    let mut components = vec![Component::Lama(Box::new(lama)), Component::Bfws(Box::new(Bfws::new(task, costs, budget)))];
    let total = |cs: &[Component]| {
        let mut s = Stats::default();
        for c in cs {
            s.absorb(&c.stats());
        }
        s
    };
    let mut turn = 0;
    while !components.is_empty() {
        turn %= components.len();
        match components[turn].step(budget) {
            None => turn += 1,
            Some(Status::Solved(plan)) => {
                let mut stats = total(&components);
                stats.solved_by = Some(components[turn].name());
                return (Status::Solved(plan), stats);
            }
            // Both are complete: exhausting the space proves it.
            Some(Status::Unsolvable) => return (Status::Unsolvable, total(&components)),
            Some(Status::Failed) => {
                components.remove(turn);
            }
            Some(Status::Limit(hit)) => return (Status::Limit(hit), total(&components)),
        }
    }
    (Status::Failed, Stats::default())
}
