//! The executor's planner plans through `bladec_planner::solve` with its
//! whole `Config`: the heuristic's cost counting and action elimination
//! (which the runtime once ignored) change its plans as they change
//! `bladec plan`'s.

use bladec_planner::{Algorithm, Config, HeuristicCosts};
use bladec_runtime::behavior::AtomSet;
use bladec_runtime::planning::{Goal, PlanStatus, Planner};
use bladec_runtime::Vocabulary;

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

fn init(v: &Vocabulary) -> AtomSet {
    v.problem.init.iter().map(bladec_planner::AtomKey::from).collect()
}

fn plan(v: &Vocabulary, config: Config) -> Vec<String> {
    let mut planner = Planner::new(v, config);
    let r = planner.plan(v, &init(v), &Goal::Problem).expect("grounds");
    let PlanStatus::Solved(steps) = r.status else { panic!("no plan: {:?}", r.status) };
    steps
        .iter()
        .map(|b| format!("({} {})", v.action_name(b.call.action), b.call.args.iter().map(|&o| v.object_name(o)).collect::<Vec<_>>().join(" ")))
        .collect()
}

#[test]
fn heuristic_costs_of_the_config_choose_the_plan() {
    let v = bladec_runtime::vocab::load(ROADS, ROADS_PROBLEM).expect("checks");
    let greedy = Config { algorithm: Algorithm::Gbfs, ..Config::default() };
    // Counting steps (the greedy default) heads for a; counting costs for b.
    assert_eq!(plan(&v, greedy.clone()), ["(drive s a)", "(drive a g)"]);
    let by_cost = Config { heuristic_costs: HeuristicCosts::Action, ..greedy };
    assert_eq!(plan(&v, by_cost), ["(drive s b)", "(drive b c)", "(drive c g)"]);
}

#[test]
fn action_elimination_of_the_config_applies() {
    // Blocksworld p01 of the IPC set: FF's plan there has detours.
    let dir = std::env::var_os("BLADEC_IPC_DIR").map(std::path::PathBuf::from).unwrap_or_else(|| "../../shared/benchmarks/ipc".into()).join("blocks");
    let read = |f: &str| std::fs::read_to_string(dir.join(f)).unwrap_or_else(|e| panic!("{}/{f}: {e} (set BLADEC_IPC_DIR)", dir.display()));
    let v = bladec_runtime::vocab::load(&read("domain.pddl"), &read("p01.pddl")).expect("checks");
    let kept = plan(&v, Config { eliminate_redundant: false, ..Config::default() });
    let pruned = plan(&v, Config::default());
    assert!(pruned.len() < kept.len(), "elimination removes steps: {} vs {}", pruned.len(), kept.len());
    // What is left is a subsequence of the search's plan.
    let mut rest = kept.iter();
    assert!(pruned.iter().all(|s| rest.any(|k| k == s)), "{pruned:?} is not a subsequence of {kept:?}");
}
