//! Tasks derived from one grounding for a new initial state or goal
//! (`Grounding::with_init`, `with_goal`) plan exactly like a fresh
//! grounding of the same problem: on random tasks, optimal costs agree
//! with grounding afresh from a reachable state, for random goals with
//! negative literals and disjunctions.

mod common;

use bladec_planner::state::has;
use bladec_planner::successors::{apply, Successors};
use bladec_planner::{AtomKey, Budget, GroundOptions, Grounding};
use common::{lits, load, optimal_cost, Action};
use proptest::prelude::*;
use std::collections::BTreeSet;

#[derive(Clone, Debug)]
struct Case {
    props: usize,
    actions: Vec<Action>,
    /// A static predicate read by the first action (true or false in init).
    static_holds: bool,
    init: u8,
    walk: Vec<usize>,
    /// Disjuncts of (positive mask, negative mask).
    goal: Vec<(u8, u8)>,
}

impl Case {
    fn domain(&self) -> String {
        let n = self.props;
        let mut d =
            String::from("(define (domain random)\n  (:requirements :strips :negative-preconditions :disjunctive-preconditions)\n  (:predicates (ready)");
        for i in 0..n {
            d.push_str(&format!(" (p{i})"));
        }
        d.push(')');
        for (k, a) in self.actions.iter().enumerate() {
            let statics = if k == 0 { " (ready)" } else { "" };
            d.push_str(&format!(
                "\n  (:action a{k} :parameters () :precondition (and{statics}{}{}) :effect (and{}{}))",
                lits(a.pre, n, false),
                lits(a.neg, n, true),
                lits(a.add, n, false),
                lits(a.del, n, true)
            ));
        }
        d.push_str(")\n");
        d
    }

    fn problem(&self, init: &str, goal: &str) -> String {
        format!("(define (problem r) (:domain random) (:init {}{init}) (:goal {goal}))", if self.static_holds { "(ready)" } else { "" })
    }

    fn goal_text(&self) -> String {
        let conj: Vec<String> =
            self.goal.iter().map(|&(pos, neg)| format!("(and{}{})", lits(pos, self.props, false), lits(neg & !pos, self.props, true))).collect();
        format!("(or {})", conj.join(" "))
    }
}

fn case() -> impl Strategy<Value = Case> {
    (3usize..=5, 2usize..=6).prop_flat_map(|(props, n)| {
        let mask = move || 0u8..(1u8 << props);
        let sparse = move || (mask(), mask()).prop_map(|(a, b)| a & b);
        let action = (sparse(), sparse(), mask(), mask()).prop_map(|(pre, neg, add, del)| Action { pre, neg: neg & !pre, add, del });
        (prop::collection::vec(action, n), any::<bool>(), mask(), prop::collection::vec(0usize..64, 0..6), prop::collection::vec((sparse(), sparse()), 1..=2))
            .prop_map(move |(actions, static_holds, init, walk, goal)| Case { props, actions, static_holds, init, walk, goal })
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: std::env::var("PROPTEST_CASES").ok().and_then(|c| c.parse().ok()).unwrap_or(96), ..ProptestConfig::default() })]

    #[test]
    fn derived_tasks_plan_like_fresh_groundings(case in case()) {
        let domain = case.domain();
        let (d, p) = load(&domain, &case.problem(&lits(case.init, case.props, false), &case.goal_text()));
        let grounding = Grounding::new(&d, &p, &GroundOptions::default(), &Budget::unlimited()).expect("grounds");
        // A state reached by a random walk: its atoms are facts, so the grounding is sound for it.
        let task = grounding.task();
        let succ = Successors::new(task);
        let mut state = task.initial_state();
        let mut ops = Vec::new();
        let mut next = Vec::new();
        for &pick in &case.walk {
            succ.applicable(task, &state, &mut ops);
            if ops.is_empty() {
                break;
            }
            apply(task, &state, ops[pick % ops.len()], &mut next);
            std::mem::swap(&mut state, &mut next);
        }
        // Static atoms stay as they were; fluent ones are the state's.
        let fluent = bladec_planner::ground::fluent_predicates(&d);
        let mut atoms: BTreeSet<AtomKey> = p.init.iter().filter(|a| !fluent[a.predicate.index()]).map(AtomKey::from).collect();
        for (i, f) in task.facts.iter().enumerate() {
            if let (Some(a), false) = (&f.atom, f.negated) {
                if has(&state, i) {
                    atoms.insert(a.clone());
                }
            }
        }
        prop_assert!(grounding.sound_for(&atoms));
        let init_text: String = atoms.iter().map(|a| format!(" ({})", d.name_of(d.predicates[a.predicate.index()].name))).filter(|t| t != " (ready)").collect();

        // The problem's goal from the new state.
        let derived = grounding.with_init(&atoms);
        derived.check_consistency().map_err(TestCaseError::fail)?;
        let (fd, fp) = load(&domain, &case.problem(&init_text, &case.goal_text()));
        let fresh = bladec_planner::ground(&fd, &fp, &GroundOptions::default()).expect("grounds");
        let fresh_cost = if fresh.unsolvable { None } else { optimal_cost(&fresh.task) };
        let derived_cost = if grounding.unsolvable() { None } else { optimal_cost(&derived) };
        prop_assert_eq!(derived_cost, fresh_cost, "with_init\n{}\ninit:{}", domain, init_text);

        // Another goal (the reversed disjunct list, with signs flipped on the first).
        let other: Vec<(u8, u8)> = case.goal.iter().rev().enumerate().map(|(k, &(pos, neg))| if k == 0 { (neg, pos) } else { (pos, neg) }).collect();
        let other_case = Case { goal: other.clone(), ..case.clone() };
        let pred = |i: usize| d.predicates.iter().position(|q| d.name_of(q.name) == format!("p{i}")).map(|x| bladec_compiler::ir::PredId(x as u32));
        let dnf: Vec<Vec<(AtomKey, bool)>> = other
            .iter()
            .map(|&(pos, neg)| {
                let mut c = Vec::new();
                for i in 0..case.props {
                    let Some(pid) = pred(i) else { continue };
                    if pos & (1 << i) != 0 {
                        c.push((AtomKey::new(pid, vec![]), true));
                    } else if neg & (1 << i) != 0 {
                        c.push((AtomKey::new(pid, vec![]), false));
                    }
                }
                c
            })
            .collect();
        let (fd, fp) = load(&domain, &other_case.problem(&init_text, &other_case.goal_text()));
        let fresh = bladec_planner::ground(&fd, &fp, &GroundOptions::default()).expect("grounds");
        let fresh_cost = if fresh.unsolvable { None } else { optimal_cost(&fresh.task) };
        match grounding.with_goal(&atoms, &dnf) {
            None => prop_assert_eq!(fresh_cost, None, "with_goal gave up on a solvable goal\n{}", domain),
            Some(t) => {
                t.check_consistency().map_err(TestCaseError::fail)?;
                prop_assert_eq!(optimal_cost(&t), fresh_cost, "with_goal\n{}\ninit:{}\ngoal: {}", domain, init_text, other_case.goal_text());
            }
        }
    }
}

#[test]
fn a_belief_with_an_unreached_atom_or_other_statics_is_not_sound() {
    let domain = "(define (domain d) (:requirements :strips)
      (:predicates (link ?a ?b) (at ?a))
      (:action go :parameters (?a ?b) :precondition (and (at ?a) (link ?a ?b)) :effect (and (at ?b) (not (at ?a)))))";
    let problem = "(define (problem p) (:domain d) (:objects x y z) (:init (at x) (link x y)) (:goal (at y)))";
    let (d, p) = load(domain, problem);
    let g = Grounding::new(&d, &p, &GroundOptions::default(), &Budget::unlimited()).expect("grounds");
    let init: BTreeSet<AtomKey> = p.init.iter().map(AtomKey::from).collect();
    assert!(g.sound_for(&init));
    let pred = |name: &str| bladec_compiler::ir::PredId(d.predicates.iter().position(|q| d.name_of(q.name) == name).expect("predicate") as u32);
    let obj = |name: &str| p.object_by_name(name).expect("object");
    // (at z) was never reachable: a grounding from (at x) has no fact for it.
    let mut odd = init.clone();
    odd.insert(AtomKey::new(pred("at"), vec![obj("z")]));
    assert!(!g.sound_for(&odd));
    // A static atom more (or fewer) changes what is reachable.
    let mut more = init.clone();
    more.insert(AtomKey::new(pred("link"), vec![obj("y"), obj("z")]));
    assert!(!g.sound_for(&more));
    let fewer: BTreeSet<AtomKey> = init.iter().filter(|a| a.predicate != pred("link")).cloned().collect();
    assert!(!g.sound_for(&fewer));
    // From (at y) the goal (at y) holds at once.
    let there: BTreeSet<AtomKey> = [AtomKey::new(pred("at"), vec![obj("y")]), AtomKey::new(pred("link"), vec![obj("x"), obj("y")])].into_iter().collect();
    assert!(g.sound_for(&there));
    assert_eq!(optimal_cost(&g.with_init(&there)), Some(0));
    // A goal over an unreachable atom is decided at once.
    assert!(g.with_goal(&init, &[vec![(AtomKey::new(pred("at"), vec![obj("z")]), true)]]).is_none());
    let t = g.with_goal(&init, &[vec![(AtomKey::new(pred("at"), vec![obj("x")]), false)]]).expect("reachable");
    assert_eq!(optimal_cost(&t), Some(1));
}
