//! `bladec-planner`: planning over the compiler's typed IR. Floor 3: it may
//! depend on `bladec-compiler` and `bladec-grammar`, never on the runtime
//! or the CLI. It does no IO.
//!
//! Pipeline: `ground` lowers a domain and problem to the flat [`Task`]
//! (`task`), `search` runs EHC / GBFS / A* over packed states (`state`,
//! `successors`) guided by `heuristic` (h_FF, h_add, h_max, blind) or
//! `lmcut`; `axioms` recomputes derived predicates in each state.
//! `validate` checks a plan against the *lifted* IR, independently of the
//! grounded tables, so planner bugs cannot hide behind shared code.
//! Invariant: the search's hot loop touches only the flat tables.

pub mod axioms;
pub mod ground;
pub mod heuristic;
pub mod lmcut;
pub mod postprocess;
pub mod rng;
pub mod search;
pub mod state;
pub mod successors;
pub mod task;
mod type_buckets;
pub mod validate;

pub use ground::{ground, GroundError, GroundOptions, Grounded};
pub use heuristic::{HeuristicCosts, HeuristicKind};
pub use search::{Algorithm, Limits, Stats, Status};
pub use task::{FactId, OpId, Task};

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
            limits: Limits { time: None, memory: None },
            eliminate_redundant: true,
        }
    }
}

#[derive(Debug)]
pub struct Outcome {
    pub status: Status,
    pub task: Task,
    pub ground_stats: ground::GroundStats,
    pub search_stats: Stats,
    pub ground_time: Duration,
    pub search_time: Duration,
    /// Steps that action elimination removed from the search's plan.
    pub eliminated: usize,
}

impl Outcome {
    /// The plan's operators, without synthetic goal operators.
    pub fn plan(&self) -> Option<Vec<OpId>> {
        match &self.status {
            Status::Solved(ops) => Some(ops.iter().copied().filter(|o| self.task.ops[o.index()].action.is_some()).collect()),
            _ => None,
        }
    }

    pub fn cost(&self) -> Option<u64> {
        self.plan().map(|p| p.iter().map(|o| self.task.ops[o.index()].cost as u64).sum())
    }
}

/// Grounds and solves a problem.
pub fn plan(domain: &Domain, problem: &Problem, config: &Config) -> Result<Outcome, GroundError> {
    let t0 = Instant::now();
    let grounded = ground(domain, problem, &config.ground)?;
    let ground_time = t0.elapsed();
    let t1 = Instant::now();
    if config.heuristic == HeuristicKind::LmCut {
        if let Some(why) = lmcut::unsupported(&grounded.task) {
            return Err(GroundError {
                message: format!("the lmcut heuristic is not admissible here: {why}"),
                span: None,
                help: Some("use `--heuristic max` for optimal plans on this task, or `--heuristic ff` for fast ones".to_string()),
            });
        }
    }
    let (status, search_stats) = if grounded.unsolvable {
        (Status::Unsolvable, Stats::default())
    } else {
        let mut limits = config.limits.clone();
        limits.time = limits.time.map(|t| t.saturating_sub(ground_time));
        search::search_with_costs(&grounded.task, config.algorithm, config.heuristic, config.heuristic_costs, limits)
    };
    let (status, eliminated) = match status {
        // A*'s plans are optimal: nothing to remove.
        Status::Solved(ops) if config.eliminate_redundant && config.algorithm != Algorithm::Astar => {
            let kept = postprocess::eliminate_redundant(&grounded.task, &ops);
            let eliminated = ops.len() - kept.len();
            (Status::Solved(kept), eliminated)
        }
        other => (other, 0),
    };
    Ok(Outcome { status, task: grounded.task, ground_stats: grounded.stats, search_stats, ground_time, search_time: t1.elapsed(), eliminated })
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
