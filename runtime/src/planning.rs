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
            let problem = vocab.problem_with_init(belief);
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

#[cfg(test)]
mod tests {
    use super::*;

    fn world(domain: &str, task: &str) -> Vocabulary {
        let d = std::fs::read_to_string(format!("../domains/{domain}/domain.bpddl")).expect("domain file");
        let p = std::fs::read_to_string(format!("../domains/{domain}/problems/{task}.bpddl")).expect("problem file");
        Vocabulary::load(&d, &p).expect("shipped files check")
    }

    #[test]
    fn an_unreachable_atom_forces_a_fresh_grounding_that_still_plans_right() {
        let v = world("make-tea", "task6");
        let mut planner = Planner::new(&v, Config::default());
        let belief = v.initial_atoms();
        let first = planner.plan(&v, &belief, &Goal::Problem).expect("grounds");
        assert!(!first.reused_grounding);
        let mut odd = belief.clone();
        odd.insert(v.parse_atom("(is-placed-inside stove drawer)").expect("atom"));
        let second = planner.plan(&v, &odd, &Goal::Problem).expect("grounds");
        assert!(!second.reused_grounding);
        assert_eq!(planner.groundings, 2);
        let third = planner.plan(&v, &belief, &Goal::Problem).expect("grounds");
        assert!(third.reused_grounding, "the original belief fits the newer grounding");
        let (PlanStatus::Solved(a), PlanStatus::Solved(b)) = (&first.status, &third.status) else { panic!("both solve") };
        assert_eq!(a.len(), b.len());
    }

    const ROADS: &str = "(define (domain roads)
      (:requirements :strips :typing :action-costs)
      (:types loc)
      (:predicates (at ?l - loc) (road ?a ?b - loc))
      (:functions (total-cost) - number (len ?a ?b - loc) - number)
      (:action drive
        :parameters (?a ?b - loc)
        :precondition (and (at ?a) (road ?a ?b))
        :effect (and (at ?b) (not (at ?a)) (increase (total-cost) (len ?a ?b)))))";

    /// s -> a -> g costs 1 + 100 in two steps; s -> b -> c -> g costs 3 in three.
    const ROADS_PROBLEM: &str = "(define (problem roads-2) (:domain roads)
      (:objects s a b c g - loc)
      (:init (at s) (= (total-cost) 0)
        (road s a) (= (len s a) 1) (road a g) (= (len a g) 100)
        (road s b) (= (len s b) 1) (road b c) (= (len b c) 1) (road c g) (= (len c g) 1))
      (:goal (at g))
      (:metric minimize (total-cost)))";

    fn plan_texts(v: &Vocabulary, config: Config) -> Vec<String> {
        let mut planner = Planner::new(v, config);
        let r = planner.plan(v, &v.initial_atoms(), &Goal::Problem).expect("grounds");
        let PlanStatus::Solved(steps) = r.status else { panic!("no plan: {:?}", r.status) };
        steps
            .iter()
            .map(|b| format!("({} {})", v.action_name(b.call.action), b.call.args.iter().map(|&o| v.object_name(o)).collect::<Vec<_>>().join(" ")))
            .collect()
    }

    /// The executor's planner `Config` is the planner's: its heuristic
    /// cost counting chooses the plan (the runtime once ignored it).
    #[test]
    fn heuristic_costs_of_the_config_choose_the_plan() {
        let v = Vocabulary::load(ROADS, ROADS_PROBLEM).expect("checks");
        let greedy = Config { algorithm: bladec_planner::Algorithm::Gbfs, ..Config::default() };
        // Counting steps (the greedy default) heads for a; counting costs for b.
        assert_eq!(plan_texts(&v, greedy.clone()), ["(drive s a)", "(drive a g)"]);
        let by_cost = Config { heuristic_costs: bladec_planner::HeuristicCosts::Action, ..greedy };
        assert_eq!(plan_texts(&v, by_cost), ["(drive s b)", "(drive b c)", "(drive c g)"]);
    }

    /// ... and its action elimination applies (the runtime once ignored it too).
    #[test]
    fn action_elimination_of_the_config_applies() {
        // Blocksworld p01 of the IPC set: FF's plan there has detours.
        let dir = std::env::var_os("BLADEC_IPC_DIR").map(std::path::PathBuf::from).unwrap_or_else(|| "../../shared/benchmarks/ipc".into()).join("blocks");
        let read = |f: &str| std::fs::read_to_string(dir.join(f)).unwrap_or_else(|e| panic!("{}/{f}: {e} (set BLADEC_IPC_DIR)", dir.display()));
        let v = Vocabulary::load(&read("domain.pddl"), &read("p01.pddl")).expect("checks");
        let kept = plan_texts(&v, Config { eliminate_redundant: false, ..Config::default() });
        let pruned = plan_texts(&v, Config::default());
        assert!(pruned.len() < kept.len(), "elimination removes steps: {} vs {}", pruned.len(), kept.len());
        // What is left is a subsequence of the search's plan.
        let mut rest = kept.iter();
        assert!(pruned.iter().all(|s| rest.any(|k| k == s)), "{pruned:?} is not a subsequence of {kept:?}");
    }
}
