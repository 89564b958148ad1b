//! Landmarks are true landmarks: on small random tasks, every plan a brute
//! force finds (all plans up to a length bound, not only optimal ones)
//! makes each landmark true at some point, and each greedy-necessary
//! ordering holds (the earlier landmark is true right before the later one
//! first becomes true). And the landmark-count heuristic is 0 exactly at
//! goal states.

mod common;

use bladec_planner::heuristic::RelaxedCost;
use bladec_planner::landmarks::{LandmarkCount, LandmarkGraph, OrderingKind};
use bladec_planner::successors::{apply, satisfies, Successors};
use bladec_planner::{Budget, GroundOptions};
use common::{lits, load, Action};
use proptest::prelude::*;

fn pddl(props: usize, actions: &[Action], init: u8, goal: u8, goal_neg: u8) -> (String, String) {
    let mut d = String::from("(define (domain random)\n  (:requirements :strips :negative-preconditions)\n  (:predicates");
    for i in 0..props {
        d.push_str(&format!(" (p{i})"));
    }
    d.push(')');
    for (k, a) in actions.iter().enumerate() {
        d.push_str(&format!(
            "\n  (:action a{k} :parameters () :precondition (and{}{}) :effect (and{}{}))",
            lits(a.pre, props, false),
            lits(a.neg, props, true),
            lits(a.add, props, false),
            lits(a.del, props, true)
        ));
    }
    d.push_str(")\n");
    let p = format!(
        "(define (problem r) (:domain random) (:init{}) (:goal (and{}{})))",
        lits(init, props, false),
        lits(goal, props, false),
        lits(goal_neg & !goal, props, true)
    );
    (d, p)
}

/// Every path of at most `depth` steps from `state` that ends in a goal
/// state, as its sequence of states (first the initial state).
fn plans(task: &bladec_planner::Task, succ: &Successors, path: &mut Vec<Vec<u64>>, depth: usize, out: &mut Vec<Vec<Vec<u64>>>) {
    let state = path.last().cloned().unwrap_or_default();
    if satisfies(&state, &task.goal) {
        out.push(path.clone());
        return;
    }
    if depth == 0 || out.len() > 2000 {
        return;
    }
    let mut ops = Vec::new();
    succ.applicable(task, &state, &mut ops);
    let mut next = Vec::new();
    for op in ops {
        apply(task, &state, op, &mut next);
        // Simple paths only: a plan that revisits a state has a shorter one.
        if path.contains(&next) {
            continue;
        }
        path.push(next.clone());
        plans(task, succ, path, depth - 1, out);
        path.pop();
    }
}

fn case() -> impl Strategy<Value = (usize, Vec<Action>, u8, u8, u8)> {
    (3usize..=5, 2usize..=6).prop_flat_map(|(props, n)| {
        let mask = move || 0u8..(1u8 << props);
        let sparse = move || (mask(), mask()).prop_map(|(a, b)| a & b);
        let action = (sparse(), sparse(), mask(), mask()).prop_map(|(pre, neg, add, del)| Action { pre, neg: neg & !pre, add, del });
        (Just(props), prop::collection::vec(action, n), mask(), mask(), sparse())
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: std::env::var("PROPTEST_CASES").ok().and_then(|c| c.parse().ok()).unwrap_or(128), ..ProptestConfig::default() })]

    #[test]
    fn landmarks_hold_on_every_plan((props, actions, init, goal, goal_neg) in case()) {
        let (domain, problem) = pddl(props, &actions, init, goal, goal_neg);
        let (d, p) = load(&domain, &problem);
        let g = bladec_planner::ground(&d, &p, &GroundOptions::default()).expect("grounds");
        let task = g.task;
        let graph = LandmarkGraph::generate(&task, &Default::default(), &Budget::unlimited()).expect("no limits");
        let succ = Successors::new(&task);
        let mut found = Vec::new();
        plans(&task, &succ, &mut vec![task.initial_state()], 2 * props + 2, &mut found);
        if g.unsolvable || graph.unsolvable {
            prop_assert!(found.is_empty(), "a plan exists although the goal was proven unreachable\n{}\n{}", domain, problem);
        }
        for path in &found {
            for (l, lm) in graph.landmarks.iter().enumerate() {
                prop_assert!(path.iter().any(|s| graph.holds(l, s)), "landmark {:?} is missed by a plan\n{}\n{}", lm, domain, problem);
            }
            for o in graph.orderings.iter().filter(|o| o.kind == OrderingKind::GreedyNecessary) {
                if let Some(i) = path.iter().position(|s| graph.holds(o.after, s)) {
                    if i > 0 {
                        prop_assert!(graph.holds(o.before, &path[i - 1]), "ordering {:?} fails on a plan\n{}\n{}", o, domain, problem);
                    }
                }
            }
        }
        // The count is 0 on the last state of each plan (the goal), and
        // positive before any plan reaches the goal.
        let mut count = LandmarkCount::new(&task, graph, RelaxedCost::Unit);
        for path in &found {
            let mut reached = Vec::new();
            count.progress(None, &path[0], &mut reached);
            for (i, s) in path.iter().enumerate().skip(1) {
                let mut next = Vec::new();
                count.progress(Some(&reached), s, &mut next);
                reached = next;
                let h = count.evaluate(&task, &reached, s, None);
                prop_assert_eq!(h == 0, i == path.len() - 1);
            }
        }
    }
}

#[test]
fn logistics_has_disjunctive_and_ordered_landmarks() {
    // Packages move between cities by truck and plane; with two planes,
    // the landmarks must include a disjunction over the planes that could
    // carry a package, and greedy-necessary orderings.
    let (d, p) = common::ipc("logistics00", "p25");
    let g = bladec_planner::ground(&d, &p, &GroundOptions::default()).expect("grounds");
    let graph = LandmarkGraph::generate(&g.task, &Default::default(), &Budget::unlimited()).expect("no limits");
    assert!(graph.landmarks.len() > g.task.goal.len(), "more landmarks than goals");
    assert!(graph.landmarks.iter().any(|l| l.disjunctive));
    assert!(graph.orderings.iter().any(|o| o.kind == OrderingKind::GreedyNecessary));
    assert!(!graph.unsolvable);
}
