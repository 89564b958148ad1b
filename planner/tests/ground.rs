//! Grounding as named stages: the stages run in order and are timed, an
//! unreachable goal stops grounding before instantiation, and the same task
//! grounds to byte-identical tables every time.

mod common;

use bladec_planner::{ground, GroundOptions};
use common::{ipc, load};

const STAGES: [&str; 6] = ["analysis", "reachability", "goal", "instantiation", "negation", "tables"];

#[test]
fn grounding_is_deterministic() {
    // Several domains with types, negative preconditions, action costs
    // and conditional effects; hash maps are seeded per instance, so two
    // groundings in one process would differ if any order leaked from one.
    for (domain, problem) in
        [("blocks", "p07"), ("elevators-sat08-strips", "p05"), ("floortile-sat11-strips", "p01"), ("ged-sat14-strips", "p01"), ("parking-sat11-strips", "p01")]
    {
        let (d, p) = ipc(domain, problem);
        let first = ground(&d, &p, &GroundOptions::default()).expect("grounds");
        let second = ground(&d, &p, &GroundOptions::default()).expect("grounds");
        let (a, b) = (serde_json::to_string(&first.task).expect("serializes"), serde_json::to_string(&second.task).expect("serializes"));
        assert!(a == b, "{domain} {problem}: two groundings differ");
        assert!(first.task.ops.len() > 10, "{domain} {problem} grounds to a real task");
    }
}

#[test]
fn stages_run_in_order_and_are_timed() {
    let (d, p) = ipc("logistics00", "p01");
    let g = ground(&d, &p, &GroundOptions::default()).expect("grounds");
    let names: Vec<&str> = g.stats.stages.iter().map(|s| s.stage).collect();
    assert_eq!(names, STAGES);
    assert!(g.stats.stages.iter().all(|s| s.seconds >= 0.0));
    assert!(!g.unsolvable);
}

const KEYS: &str = "(define (domain keys)
  (:requirements :strips :typing :negative-preconditions)
  (:types room key)
  (:predicates (at ?r - room) (door ?a ?b - room) (has ?k - key) (in ?k - key ?r - room) (opens ?k - key ?r - room))
  (:action move :parameters (?a ?b - room ?k - key)
    :precondition (and (at ?a) (door ?a ?b) (has ?k) (opens ?k ?b))
    :effect (and (at ?b) (not (at ?a))))
  (:action take :parameters (?k - key ?r - room)
    :precondition (and (at ?r) (in ?k ?r) (not (has ?k)))
    :effect (and (has ?k) (not (in ?k ?r)))))";

#[test]
fn an_unreachable_goal_stops_before_instantiation() {
    // No key opens room c: reaching it is not even relaxed-reachable.
    let problem = "(define (problem p) (:domain keys) (:objects a b c - room k1 - key)
      (:init (at a) (in k1 a) (door a b) (door b c) (opens k1 b))
      (:goal (at c)))";
    let (d, p) = load(KEYS, problem);
    let g = ground(&d, &p, &GroundOptions::default()).expect("grounds");
    assert!(g.unsolvable);
    let names: Vec<&str> = g.stats.stages.iter().map(|s| s.stage).collect();
    assert_eq!(names, STAGES[..3], "nothing is instantiated once the goal is proven unreachable");
    assert!(g.task.ops.is_empty());
    g.task.check_consistency().expect("a consistent task");
    assert_eq!(common::optimal_cost(&g.task), None, "the task it returns is unsolvable too");
    // Asked to keep them, it instantiates the operators anyway.
    let kept = ground(&d, &p, &GroundOptions { keep_unsolvable: true, ..GroundOptions::default() }).expect("grounds");
    assert!(kept.unsolvable && !kept.task.ops.is_empty());
    assert_eq!(common::optimal_cost(&kept.task), None);
    // With a key for c, the same task solves: take, move, move.
    let solvable = problem.replace("(opens k1 b))", "(opens k1 b) (opens k1 c))");
    let (d, p) = load(KEYS, &solvable);
    let g = ground(&d, &p, &GroundOptions::default()).expect("grounds");
    assert!(!g.unsolvable);
    assert_eq!(common::optimal_cost(&g.task), Some(3));
}

#[test]
fn every_ipc_task_grounds_consistently() {
    // The task invariants (complement pairs, initial state) hold on the
    // first problem of every shipped IPC domain.
    let mut seen = 0;
    let mut dirs: Vec<_> = std::fs::read_dir(common::ipc_dir()).expect("the IPC benchmarks").filter_map(|e| e.ok().map(|e| e.path())).collect();
    dirs.sort();
    for dir in dirs.iter().filter(|d| d.join("domain.pddl").exists()) {
        let name = dir.file_name().and_then(|n| n.to_str()).expect("a name").to_string();
        let first = common::ipc_problems(&name).into_iter().next().expect("a problem");
        let (d, p) = ipc(&name, &first);
        let g = ground(&d, &p, &GroundOptions::default()).unwrap_or_else(|e| panic!("{name}: {}", e.message));
        g.task.check_consistency().unwrap_or_else(|e| panic!("{name}: {e}"));
        seen += 1;
    }
    assert!(seen >= 12, "only {seen} IPC domains found");
}
