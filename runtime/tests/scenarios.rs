//! The paper's execution scenarios on the shipped domains, run through the
//! executor in the symbolic environment.

use bladec_runtime::testing::{run_episode, Episode, EvalConfig};
use bladec_runtime::testing::{FaultKind, Faults, ScriptedEvent};
use bladec_runtime::AtomSet;
use bladec_runtime::{ExecutorConfig, Stop, Vocabulary};

fn world(domain: &str, task: &str) -> Vocabulary {
    let d = std::fs::read_to_string(format!("../domains/{domain}/domain.bpddl")).expect("domain file");
    let p = std::fs::read_to_string(format!("../domains/{domain}/problems/{task}.bpddl")).expect("problem file");
    bladec_runtime::Vocabulary::load(&d, &p).expect("shipped files check")
}

fn atoms(v: &Vocabulary, texts: &[&str]) -> Vec<bladec_planner::task::AtomKey> {
    texts.iter().map(|t| v.parse_atom(t).expect("atom")).collect()
}

fn init(v: &Vocabulary) -> AtomSet {
    v.initial_atoms()
}

fn config() -> EvalConfig {
    EvalConfig { episodes: 1, seed: 1, faults: Faults::NONE, executor: ExecutorConfig::default(), truth: None, events: vec![] }
}

fn run(v: &Vocabulary, c: &EvalConfig) -> Episode {
    run_episode(&std::sync::Arc::new(v.clone()), c, 0).expect("episode runs")
}

fn behaviors(e: &Episode) -> Vec<String> {
    e.report.trace.demo.segments.iter().map(|s| format!("({} {})", s.behavior, s.args.join(" "))).collect()
}

/// Drops atoms of `pred` from the problem's initial state.
fn without(v: &mut Vocabulary, pred: &str) {
    let p = v.predicate(pred).expect("predicate");
    v.problem.init.retain(|a| a.predicate != p);
}

#[test]
fn blocked_cabinet_door_is_cleared_only_because_the_level_2_check_fails() {
    let v = world("make-tea", "task6");
    let e = run(&v, &config());
    assert!(e.success, "{:#?}", e.report.trace);
    let b = behaviors(&e);
    assert_eq!(b[0], "(move-teapot-away teapot table)", "{b:?}");
    let seg = &e.report.trace.demo.segments[0];
    let pre = seg.for_precondition.as_deref();
    assert!(pre == Some("(not (is-left-cabinet-door-blocked teapot))") || pre == Some("(not (is-right-cabinet-door-blocked teapot))"), "{seg:?}");
    // The level-1 plan never contains the move: it comes from a depth-1 subplan.
    let first = &e.report.trace.plans[0];
    assert_eq!(first.depth, 0);
    assert!(!first.plan.iter().any(|s| s.starts_with("(move-teapot-away")), "{first:?}");
    let sub = &e.report.trace.plans[1];
    assert_eq!(sub.depth, 1);
    assert!(
        sub.reason.contains("level-2 precondition of (open-left-cabinet-door left-door left-cabinet)")
            || sub.reason.contains("level-2 precondition of (open-right-cabinet-door"),
        "{sub:?}"
    );
    assert_eq!(b.len(), 6, "{b:?}");

    let mut clear = world("make-tea", "task6");
    without(&mut clear, "is-left-cabinet-door-blocked");
    without(&mut clear, "is-right-cabinet-door-blocked");
    let e = run(&clear, &config());
    assert!(e.success);
    let b = behaviors(&e);
    assert!(!b.iter().any(|s| s.starts_with("(move-teapot-away")), "{b:?}");
    assert!(e.report.trace.plans.iter().all(|p| p.depth == 0));
    assert_eq!(b.len(), 5, "{b:?}");
}

#[test]
fn blocked_stove_gets_a_level_2_subplan() {
    let v = world("boil-water", "task3");
    let e = run(&v, &config());
    assert!(e.success, "{:#?}", e.report.trace);
    let b = behaviors(&e);
    assert!(b.contains(&"(move-pot pot stove table)".to_string()), "{b:?}");
    let mv = e.report.trace.demo.segments.iter().find(|s| s.behavior == "move-pot").expect("move-pot ran");
    assert_eq!(mv.for_precondition.as_deref(), Some("(not (is-blocked stove))"));
    // The domain lets either behavior put the kettle on the stove last.
    let last = b.last().map(String::as_str);
    assert!(last == Some("(place-kettle-on kettle stove)") || last == Some("(move-pot kettle table stove)"), "{b:?}");
    assert!(b.len() <= 9, "{b:?}");

    let v = world("boil-water", "task1");
    let e = run(&v, &config());
    assert!(e.success);
    assert!(!behaviors(&e).iter().any(|s| s.starts_with("(move-pot")));
    assert_eq!(e.report.replans, 0);
}

#[test]
fn hidden_kettle_is_searched_for_until_seen() {
    let mut wrong_first = 0;
    for side in ["left", "right"] {
        let v = world("make-tea", "task7");
        let mut truth = init(&v);
        truth.extend(atoms(&v, &[&format!("(is-placed-inside kettle {side}-cabinet)")]));
        let e = run(&v, &EvalConfig { truth: Some(truth), ..config() });
        assert!(e.success, "{side}: {:#?}", e.report.trace);
        let b = behaviors(&e);
        let finds: Vec<&String> = b.iter().filter(|s| s.starts_with("(find-object-in-")).collect();
        assert!(finds.last().is_some_and(|f| f.starts_with(&format!("(find-object-in-{side}-cabinet"))), "{side}: {b:?}");
        assert!(b.contains(&format!("(pick-kettle-from-{side}-cabinet kettle {side}-cabinet {side}-door)")), "{b:?}");
        if finds.len() == 2 {
            wrong_first += 1;
            // The failed guess is withdrawn and the executor replans from what it saw.
            assert!(e.report.replans >= 1);
            let replan = &e.report.trace.plans[1];
            assert!(replan.reason.contains("-(is-visible kettle)"), "{replan:?}");
            assert!(replan.plan[0].starts_with("(find-object-in-"), "{replan:?}");
        } else {
            assert_eq!(finds.len(), 1, "{b:?}");
            assert_eq!(e.report.replans, 0);
        }
    }
    assert_eq!(wrong_first, 1, "one of the two cabinets is the planner's first guess");
}

#[test]
fn kettle_moved_back_to_the_table_by_a_person() {
    let v = world("boil-water", "task2");
    let after = v.domain.action_by_name("turn-faucet-head-towards-sink").expect("behavior");
    let events =
        vec![ScriptedEvent { after, occurrence: 1, del: atoms(&v, &["(is-placed-in kettle sink)"]), add: atoms(&v, &["(is-placed-on kettle table)"]) }];
    let e = run(&v, &EvalConfig { events, ..config() });
    assert!(e.success, "{:#?}", e.report.trace);
    assert!(e.faults.iter().any(|f| f.contains("event after (turn-faucet-head-towards-sink")));
    let replan = e.report.trace.plans.iter().find(|p| p.reason.contains("+(is-placed-on kettle table)")).expect("a replan caused by the move");
    assert_eq!(replan.before_segment, 1);
    let b = behaviors(&e);
    // The kettle goes back into the sink to be filled.
    assert!(b.iter().skip(1).any(|s| s == "(place-kettle-in-sink kettle sink faucet-head)"), "{b:?}");
    assert_eq!(b.last().map(String::as_str), Some("(place-kettle-on kettle stove)"));
}

#[test]
fn drawer_closed_again_after_opening() {
    let v = world("make-tea", "task5");
    let after = v.domain.action_by_name("open-drawer").expect("behavior");
    let events = vec![ScriptedEvent { after, occurrence: 1, del: atoms(&v, &["(is-drawer-open drawer)", "(is-visible teabag)"]), add: vec![] }];
    let e = run(&v, &EvalConfig { events, ..config() });
    assert!(e.success, "{:#?}", e.report.trace);
    let b = behaviors(&e);
    assert_eq!(b.iter().filter(|s| *s == "(open-drawer drawer)").count(), 2, "{b:?}");
    assert_eq!(b.len(), 6, "{b:?}");
    assert_eq!(e.report.replans, 1);
}

#[test]
fn stops_are_distinct() {
    // Dead end: the kettle is nowhere, and the world does not let it appear.
    let v = world("make-tea", "task7");
    let e = run(&v, &config());
    assert_ne!(e.report.stop, Stop::Goal);
    assert!(!e.success);

    // Every behavior fails: the replan budget ends the run.
    let v = world("boil-water", "task1");
    let mut c = EvalConfig { faults: Faults { kind: FaultKind::Fail, rate: 1.0 }, ..config() };
    c.executor.budgets.max_replans = 4;
    let e = run(&v, &c);
    assert_eq!(e.report.stop, Stop::Budget(bladec_runtime::BudgetKind::Replans));
    assert_eq!(e.report.replans, 4);

    c.executor.budgets.max_replans = 100;
    c.executor.budgets.max_steps = 7;
    let e = run(&v, &c);
    assert_eq!(e.report.stop, Stop::Budget(bladec_runtime::BudgetKind::Steps));
    assert_eq!(e.report.steps, 7);

    let mut c = config();
    c.executor.budgets.time = std::time::Duration::from_nanos(1);
    let e = run(&world("boil-water", "task1"), &c);
    assert_eq!(e.report.stop, Stop::Budget(bladec_runtime::BudgetKind::Time));
    assert_eq!(e.report.stop.category(), "budget");

    // A goal no behavior reaches: proven dead end.
    let mut v = world("boil-water", "task1");
    without(&mut v, "is-placed-in");
    without(&mut v, "is-placed-on");
    let e = run(&v, &config());
    assert!(matches!(e.report.stop, Stop::DeadEnd(_)), "{:?}", e.report.stop);
    assert_eq!(e.report.stop.category(), "dead_end");

    // Level-2 subplans deeper than allowed: a budget, not a dead end.
    let v = world("boil-water", "task3");
    let mut c = config();
    c.executor.budgets.max_depth = 0;
    let e = run(&v, &c);
    assert!(matches!(e.report.stop, Stop::Budget(bladec_runtime::BudgetKind::Depth(_))), "{:?}", e.report.stop);
    assert_eq!(e.report.trace.demo.segments.len(), 5, "stops right before the blocked placement");
}

#[test]
fn trace_is_a_demo_trace() {
    let v = world("boil-water", "task3");
    let e = run(&v, &config());
    let json = serde_json::to_value(&e.report.trace).expect("serialises");
    for key in ["id", "frames", "objects", "init", "segments", "plans", "outcome"] {
        assert!(json.get(key).is_some(), "{key}");
    }
    let segs = json["segments"].as_array().expect("segments");
    assert_eq!(segs.len(), e.report.trace.outcome.behaviors);
    assert!(segs.len() >= 7);
    for (i, s) in segs.iter().enumerate() {
        assert_eq!(s["start"].as_u64(), Some(i as u64));
        assert_eq!(s["end"].as_u64(), Some(i as u64 + 1));
    }
    assert_eq!(json["frames"].as_u64(), Some(segs.len() as u64 + 1));
    assert_eq!(json["objects"]["kettle"], "container");
    assert!(json["init"].as_array().expect("init").iter().any(|a| a == "(is-placed-in kettle sink)"));
}

#[test]
fn replans_reuse_the_grounding_while_it_stays_sound() {
    use bladec_runtime::testing::{ReadingsPerception, SymbolicEnv, SymbolicPolicies};
    use bladec_runtime::{Executor, Parts};
    let v = world("boil-water", "task3");
    let mut env = SymbolicEnv::new(&v, init(&v), Faults::NONE, 0).expect("world");
    let exec = Executor::new(v, ExecutorConfig::default());
    let r = exec.run(&mut env, Parts::new(ReadingsPerception, SymbolicPolicies), "t3").expect("runs");
    assert_eq!(r.stop, Stop::Goal);
    let (groundings, reuses) = exec.grounding_stats();
    assert_eq!(groundings, 1, "one grounding for the whole episode");
    assert_eq!(reuses, r.trace.plans.len() - 1);
    assert!(r.trace.plans[1..].iter().all(|p| p.reused_grounding));
}

/// Says the teapot blocks both cabinet doors until the first behavior has run.
struct TeapotInTheWay {
    asked: usize,
}

impl bladec_runtime::GeometryOracle for TeapotInTheWay {
    fn evaluate(&mut self, atom: &bladec_planner::task::AtomKey, obs: &bladec_runtime::Observation, vocab: &Vocabulary) -> Option<bool> {
        self.asked += 1;
        let text = vocab.atom_text(atom);
        if !text.ends_with(" teapot)") {
            return Some(false);
        }
        Some(obs.frame == 0)
    }
}

#[test]
fn the_geometry_oracle_decides_geometric_predicates() {
    use bladec_runtime::testing::{ReadingsPerception, SymbolicEnv, SymbolicPolicies};
    use bladec_runtime::{Executor, Parts};
    // The symbolic readings say nothing blocks the doors; the oracle says
    // the teapot does at first, so the executor clears it first.
    let mut v = world("make-tea", "task6");
    without(&mut v, "is-left-cabinet-door-blocked");
    without(&mut v, "is-right-cabinet-door-blocked");
    let mut env = SymbolicEnv::new(&v, init(&v), Faults::NONE, 0).expect("world");
    let mut oracle = TeapotInTheWay { asked: 0 };
    let exec = Executor::new(v, ExecutorConfig::default());
    let r = exec.run(&mut env, Parts::new(&mut ReadingsPerception, &mut SymbolicPolicies).with_geometry(&mut oracle), "oracle").expect("runs");
    assert_eq!(r.stop, Stop::Goal, "{:#?}", r.trace);
    assert_eq!(r.trace.demo.segments[0].behavior, "move-teapot-away");
    assert!(r.trace.demo.segments[0].for_precondition.is_some());
    assert!(oracle.asked > 0);
}
