//! `bladec-planner`: planning over the compiler's typed IR. Floor 3: it may
//! depend on `bladec-compiler` and `bladec-grammar`, never on the runtime
//! or the CLI. It does no IO and no printing.
//!
//! Pipeline: `ground` lowers a domain and problem to the flat [`Task`]
//! (`task`) in named, timed stages; `transform` derives tasks for new
//! initial states and goals from one grounding; `search` runs EHC / GBFS /
//! A* over packed states (`state`, `successors`) guided by `heuristic`
//! (h_FF, h_add, h_max, blind) or `lmcut`; `axioms` recomputes derived
//! predicates in each state; `postprocess` removes redundant steps;
//! `limits` holds the time and memory budget every phase checks.
//! `validate` checks a plan against the *lifted* IR, independently of the
//! grounded tables, so planner bugs cannot hide behind shared code.
//! Invariant: the search's hot loop touches only the flat tables.

pub mod axioms;
mod fxhash;
pub mod ground;
pub mod heuristic;
pub mod limits;
pub mod lmcut;
pub mod postprocess;
pub mod rng;
pub mod search;
pub mod state;
pub mod successors;
pub mod task;
pub mod transform;
mod type_buckets;
pub mod validate;

pub use ground::{ground, ground_within, GroundError, GroundFailure, GroundOptions, GroundStats, Grounded};
pub use heuristic::{HeuristicCosts, HeuristicKind};
pub use limits::{Budget, LimitHit, LimitKind, Limits, Phase};
pub use search::{Algorithm, Stats, Status};
pub use task::{AtomKey, FactId, OpId, Task};
pub use transform::Grounding;

use bladec_compiler::ir::{Domain, Problem};
use std::time::{Duration, Instant};

#[derive(Clone, Debug)]
pub struct Config {
    pub algorithm: Algorithm,
    pub heuristic: HeuristicKind,
    pub heuristic_costs: HeuristicCosts,
    pub ground: GroundOptions,
    pub limits: Limits,
    /// Drop redundant steps from plans of the non-optimal searches
    /// (`postprocess::eliminate_redundant`).
    pub eliminate_redundant: bool,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            algorithm: Algorithm::Ff,
            heuristic: HeuristicKind::Ff,
            heuristic_costs: HeuristicCosts::Auto,
            ground: GroundOptions::default(),
            limits: Limits::default(),
            eliminate_redundant: true,
        }
    }
}

/// What solving a grounded task gave.
#[derive(Debug)]
pub struct Solution {
    pub status: Status,
    pub stats: Stats,
    /// Steps that action elimination removed from the search's plan.
    pub eliminated: usize,
    pub time: Duration,
}

impl Solution {
    /// The plan's operators, without synthetic goal operators.
    pub fn plan(&self, task: &Task) -> Option<Vec<OpId>> {
        match &self.status {
            Status::Solved(ops) => Some(ops.iter().copied().filter(|o| task.ops[o.index()].action.is_some()).collect()),
            _ => None,
        }
    }

    pub fn cost(&self, task: &Task) -> Option<u64> {
        self.plan(task).map(|p| p.iter().map(|o| task.ops[o.index()].cost as u64).sum())
    }
}

#[derive(Debug)]
pub struct Outcome {
    pub task: Task,
    pub ground_stats: GroundStats,
    pub ground_time: Duration,
    pub solution: Solution,
}

impl Outcome {
    pub fn status(&self) -> &Status {
        &self.solution.status
    }

    /// The plan's operators, without synthetic goal operators.
    pub fn plan(&self) -> Option<Vec<OpId>> {
        self.solution.plan(&self.task)
    }

    pub fn cost(&self) -> Option<u64> {
        self.solution.cost(&self.task)
    }
}

/// Grounds and solves a problem within `config.limits`, counted from now.
pub fn plan(domain: &Domain, problem: &Problem, config: &Config) -> Result<Outcome, GroundError> {
    plan_within(domain, problem, config, &Budget::new(&config.limits))
}

/// Grounds and solves a problem within `budget`. A limit hit while
/// grounding is an [`Outcome`] (with an empty task), not an error.
pub fn plan_within(domain: &Domain, problem: &Problem, config: &Config, budget: &Budget) -> Result<Outcome, GroundError> {
    let t0 = Instant::now();
    let grounded = match ground_within(domain, problem, &config.ground, budget) {
        Ok(g) => g,
        Err(GroundFailure::Invalid(e)) => return Err(e),
        Err(GroundFailure::Limit(hit)) => {
            let solution = Solution { status: Status::Limit(hit), stats: Stats::default(), eliminated: 0, time: Duration::ZERO };
            return Ok(Outcome { task: Task::default(), ground_stats: GroundStats::default(), ground_time: t0.elapsed(), solution });
        }
    };
    let ground_time = t0.elapsed();
    if config.heuristic == HeuristicKind::LmCut {
        if let Some(why) = lmcut::unsupported(&grounded.task) {
            return Err(GroundError {
                message: format!("the lmcut heuristic is not admissible here: {why}"),
                span: None,
                help: Some("use `--heuristic max` for optimal plans on this task, or `--heuristic ff` for fast ones".to_string()),
            });
        }
    }
    let solution = if grounded.unsolvable {
        Solution { status: Status::Unsolvable, stats: Stats::default(), eliminated: 0, time: Duration::ZERO }
    } else {
        solve(&grounded.task, config, budget)
    };
    Ok(Outcome { task: grounded.task, ground_stats: grounded.stats, ground_time, solution })
}

/// Solves a grounded task with `config`'s search, heuristic and
/// post-processing, within `budget`: what [`plan`] does after grounding,
/// for callers that derive tasks themselves ([`Grounding`]).
pub fn solve(task: &Task, config: &Config, budget: &Budget) -> Solution {
    let t = Instant::now();
    let (status, stats) = search::search_with_costs(task, config.algorithm, config.heuristic, config.heuristic_costs, budget);
    let (status, eliminated) = match status {
        // A*'s plans are optimal: nothing to remove.
        Status::Solved(ops) if config.eliminate_redundant && config.algorithm != Algorithm::Astar => {
            let kept = postprocess::eliminate_redundant(task, &ops, budget);
            let eliminated = ops.len() - kept.len();
            (Status::Solved(kept), eliminated)
        }
        other => (other, 0),
    };
    Solution { status, stats, eliminated, time: t.elapsed() }
}

/// `(name arg ...)` of an operator, with the problem's spelling of names.
pub fn op_text(domain: &Domain, problem: &Problem, task: &Task, op: OpId) -> String {
    let o = &task.ops[op.index()];
    let Some(a) = o.action else { return "(reach-goal)".to_string() };
    let mut s = format!("({}", domain.name_of(domain.actions[a.index()].name));
    for arg in &o.args {
        s.push(' ');
        s.push_str(problem.symbols.resolve(problem.objects[arg.index()].name));
    }
    s.push(')');
    s
}
