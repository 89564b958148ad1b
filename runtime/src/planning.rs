//! Level-1 planning from the executor's belief, re-using one grounding
//! across replans.
//!
//! The planner owns the task transformations ([`bladec_planner::Grounding`]):
//! a grounding stays sound for a new belief whose fluent atoms are all its
//! facts and whose static atoms are the ones it was grounded with, and it
//! derives the task for a new initial state or a new goal. Only when it is
//! not sound (e.g. perception reports an atom the first grounding proved
//! unreachable) is the belief grounded afresh, and that grounding becomes
//! the cache. Every plan goes through [`bladec_planner::solve`] with the
//! executor's planner [`Config`], so its search, heuristic costs, action
//! elimination and limits all apply.

use crate::behavior::{AtomSet, GroundBehavior, Lit};
use crate::vocab::Vocabulary;
use bladec_compiler::ir::Problem;
use bladec_planner::{solve, Budget, Config, GroundError, GroundFailure, Grounding, LimitKind, Status, Task};

/// What to plan for.
#[derive(Clone, Debug)]
pub enum Goal {
    /// The problem's goal.
    Problem,
    /// A disjunction of conjunctions of ground literals (a failed level >= 2
    /// precondition).
    Literals(Vec<Vec<Lit>>),
}

#[derive(Clone, Debug, PartialEq)]
pub enum PlanStatus {
    Solved(Vec<GroundBehavior>),
    /// Proven: no plan exists from this belief.
    Unsolvable,
    /// The search gave up or hit its time or memory limit.
    GaveUp(String),
}

#[derive(Clone, Debug, PartialEq)]
pub struct PlanResult {
    pub status: PlanStatus,
    /// Whether the cached grounding was re-used.
    pub reused_grounding: bool,
}

/// Plans from beliefs; keeps the last grounding.
pub struct Planner {
    config: Config,
    cache: Option<Grounding>,
    pub groundings: usize,
    pub reuses: usize,
}

impl std::fmt::Debug for Planner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Planner").field("groundings", &self.groundings).field("reuses", &self.reuses).finish()
    }
}

/// Which predicates some behavior changes (the others are static).
pub fn fluent_predicates(vocab: &Vocabulary) -> Vec<bool> {
    bladec_planner::ground::changed_predicates(&vocab.domain)
}

/// The problem with `atoms` as its initial state.
pub fn problem_with_init(vocab: &Vocabulary, atoms: &AtomSet) -> Problem {
    let mut p = vocab.problem.clone();
    p.init = atoms.iter().map(|a| a.to_ground_atom()).collect();
    p
}

fn limit_text(kind: LimitKind, phase: bladec_planner::Phase) -> String {
    match kind {
        LimitKind::Time => format!("the planner's time limit (during {phase})"),
        LimitKind::Memory => format!("the planner's memory limit (during {phase})"),
    }
}

impl Planner {
    pub fn new(_vocab: &Vocabulary, config: Config) -> Self {
        Planner { config, cache: None, groundings: 0, reuses: 0 }
    }

    /// Plans from `belief` for `goal`.
    pub fn plan(&mut self, vocab: &Vocabulary, belief: &AtomSet, goal: &Goal) -> Result<PlanResult, GroundError> {
        // One budget for grounding and search together.
        let budget = Budget::new(&self.config.limits);
        let reused = self.cache.as_ref().is_some_and(|c| c.sound_for(belief));
        if reused {
            self.reuses += 1;
        } else {
            self.cache = None;
            let problem = problem_with_init(vocab, belief);
            match Grounding::new(&vocab.domain, &problem, &self.config.ground, &budget) {
                Ok(g) => self.cache = Some(g),
                Err(GroundFailure::Invalid(e)) => return Err(e),
                Err(GroundFailure::Limit(hit)) => {
                    return Ok(PlanResult { status: PlanStatus::GaveUp(limit_text(hit.kind, hit.phase)), reused_grounding: false });
                }
            }
            self.groundings += 1;
        }
        let Some(grounding) = self.cache.as_ref() else {
            return Ok(PlanResult { status: PlanStatus::GaveUp("no grounding".into()), reused_grounding: false });
        };
        let task = match goal {
            Goal::Problem if grounding.unsolvable() => None,
            Goal::Problem => Some(grounding.with_init(belief)),
            Goal::Literals(dnf) => grounding.with_goal(belief, dnf),
        };
        let status = match task {
            None => PlanStatus::Unsolvable,
            Some(task) => self.run(&task, &budget),
        };
        Ok(PlanResult { status, reused_grounding: reused })
    }

    fn run(&self, task: &Task, budget: &Budget) -> PlanStatus {
        let solution = solve(task, &self.config, budget);
        match solution.status {
            Status::Solved(ops) => PlanStatus::Solved(ops.into_iter().filter_map(|o| GroundBehavior::from_task(task, o)).collect()),
            Status::Unsolvable => PlanStatus::Unsolvable,
            Status::Failed => PlanStatus::GaveUp("the search gave up".into()),
            Status::Limit(hit) => PlanStatus::GaveUp(limit_text(hit.kind, hit.phase)),
        }
    }
}
