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

pub mod anytime;
pub mod axioms;
mod fxhash;
pub mod ground;
pub mod heuristic;
pub mod landmarks;
pub mod limits;
pub mod lmcut;
pub mod postprocess;
mod relaxed;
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
    /// After the first plan, keep looking for cheaper ones until the time
    /// limit (`anytime`); every better plan is reported as it is found.
    pub anytime: bool,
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
            anytime: false,
        }
    }
}

/// A plan better than every one before it, as the anytime mode reports it.
#[derive(Clone, Debug)]
pub struct Improvement {
    pub plan: Vec<OpId>,
    pub cost: u64,
    /// Seconds since solving began.
    pub seconds: f64,
    /// The search that found it.
    pub by: &'static str,
}

/// What solving a grounded task gave.
#[derive(Debug, Default)]
pub struct Solution {
    pub status: Status,
    pub stats: Stats,
    /// Steps that action elimination removed from the search's plan.
    pub eliminated: usize,
    pub time: Duration,
    /// The search (or portfolio component) that found the plan.
    pub found_by: Option<&'static str>,
    /// Every plan reported, in order (one unless `anytime`), without the plans.
    pub improvements: Vec<(u64, f64, &'static str)>,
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
    plan_observed(domain, problem, config, budget, &mut |_, _| {})
}

/// [`plan_within`], calling `on_plan` with the task and each plan as it is
/// found (in anytime mode, each better one).
pub fn plan_observed(
    domain: &Domain,
    problem: &Problem,
    config: &Config,
    budget: &Budget,
    on_plan: &mut dyn FnMut(&Task, &Improvement),
) -> Result<Outcome, GroundError> {
    let t0 = Instant::now();
    let grounded = match ground_within(domain, problem, &config.ground, budget) {
        Ok(g) => g,
        Err(GroundFailure::Invalid(e)) => return Err(e),
        Err(GroundFailure::Limit(hit)) => {
            let solution = Solution { status: Status::Limit(hit), ..Solution::default() };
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
        Solution { status: Status::Unsolvable, ..Solution::default() }
    } else {
        solve_observed(&grounded.task, config, budget, on_plan)
    };
    Ok(Outcome { task: grounded.task, ground_stats: grounded.stats, ground_time, solution })
}

/// Solves a grounded task with `config`'s search, heuristic and
/// post-processing, within `budget`: what [`plan`] does after grounding,
/// for callers that derive tasks themselves ([`Grounding`]).
pub fn solve(task: &Task, config: &Config, budget: &Budget) -> Solution {
    solve_observed(task, config, budget, &mut |_, _| {})
}

/// [`solve`], calling `on_plan` with each plan as it is found.
pub fn solve_observed(task: &Task, config: &Config, budget: &Budget, on_plan: &mut dyn FnMut(&Task, &Improvement)) -> Solution {
    let t = Instant::now();
    let (status, stats) = search::search_with_costs(task, config.algorithm, config.heuristic, config.heuristic_costs, budget);
    let found_by = stats.solved_by.or(matches!(status, Status::Solved(_)).then(|| config.algorithm.name()));
    let mut solution = Solution { stats, found_by, ..Solution::default() };
    let Status::Solved(ops) = status else {
        solution.status = status;
        solution.time = t.elapsed();
        return solution;
    };
    // Optimal plans have nothing to remove.
    let plan = if config.eliminate_redundant && !config.algorithm.optimal() {
        let kept = postprocess::eliminate_redundant(task, &ops, budget);
        solution.eliminated = ops.len() - kept.len();
        kept
    } else {
        ops
    };
    let by = found_by.unwrap_or("search");
    let cost = anytime::plan_cost(task, &plan);
    let seconds = t.elapsed().as_secs_f64();
    solution.improvements.push((cost, seconds, by));
    on_plan(task, &Improvement { plan: plan.clone(), cost, seconds, by });
    let plan = if config.anytime && !config.algorithm.optimal() {
        let mut improvements = Vec::new();
        let (best, more) = anytime::improve(task, plan, budget, &mut |p, cost| {
            let seconds = t.elapsed().as_secs_f64();
            improvements.push((cost, seconds, "anytime"));
            on_plan(task, &Improvement { plan: p.to_vec(), cost, seconds, by: "anytime" });
        });
        solution.stats.absorb(&more);
        if !improvements.is_empty() {
            solution.found_by = Some("anytime");
        }
        solution.improvements.extend(improvements);
        best
    } else {
        plan
    };
    solution.status = Status::Solved(plan);
    solution.time = t.elapsed();
    solution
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
