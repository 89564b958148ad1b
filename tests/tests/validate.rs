//! `bladec validate`: plans for IPC problems, the shipped BLADE domains
//! (the plans written in the problems' header comments), a tiny ADL domain
//! (tests/data/plans/lamps) for conditional effects, forall, add-after-
//! delete, derived predicates and numeric fluents, and one invalid plan per
//! kind of failure with its exact message.

use bladec_tests::{bladec, ipc_dir, scratch_dir, Run};
use std::path::PathBuf;

fn ipc(domain: &str, problem: &str) -> (String, String) {
    let dir = ipc_dir().join(domain);
    assert!(dir.exists(), "IPC benchmarks not found at {}", ipc_dir().display());
    (dir.join("domain.pddl").display().to_string(), dir.join(format!("{problem}.pddl")).display().to_string())
}

const LAMPS: (&str, &str) = ("tests/data/plans/lamps/domain.pddl", "tests/data/plans/lamps/p1.pddl");

/// Writes `plan` to a scratch file and validates it.
fn validate_text(domain: &str, problem: &str, plan: &str, extra: &[&str]) -> Run {
    let dir = scratch_dir("validate");
    let path: PathBuf = dir.join("plan.txt");
    std::fs::write(&path, plan).expect("scratch is writable");
    let path = path.display().to_string();
    let mut args = vec!["validate", domain, problem, &path];
    args.extend_from_slice(extra);
    bladec(&args)
}

fn assert_valid(run: &Run, first_line: &str) {
    assert_eq!(run.code, 0, "stdout:\n{}\nstderr:\n{}", run.stdout, run.stderr);
    assert_eq!(run.stdout.lines().next(), Some(first_line), "stdout:\n{}", run.stdout);
}

fn assert_invalid(run: &Run, expected: &str) {
    assert_eq!(run.code, 1, "stdout:\n{}\nstderr:\n{}", run.stdout, run.stderr);
    assert_eq!(run.stdout.lines().next(), Some(expected), "stdout:\n{}", run.stdout);
}

fn json(run: &Run) -> serde_json::Value {
    serde_json::from_str(&run.stdout).unwrap_or_else(|e| panic!("not JSON ({e}):\n{}", run.stdout))
}

// ---------------------------------------------------------------------------
// Valid plans
// ---------------------------------------------------------------------------

#[test]
fn gripper_p01_hand_plan_is_valid() {
    let (d, p) = ipc("gripper", "p01");
    assert_valid(&bladec(&["validate", &d, &p, "tests/data/plans/ipc/gripper-p01.plan"]), "Plan valid: 11 steps, cost 11");
}

#[test]
fn blocks_p01_hand_plan_is_valid() {
    // The problem spells its objects in uppercase; the plan in lowercase.
    let (d, p) = ipc("blocks", "p01");
    assert_valid(&bladec(&["validate", &d, &p, "tests/data/plans/ipc/blocks-p01.plan"]), "Plan valid: 6 steps, cost 6");
}

#[test]
fn elevators_p01_sums_action_costs() {
    let (d, p) = ipc("elevators-sat08-strips", "p01");
    let run = bladec(&["validate", &d, &p, "tests/data/plans/ipc/elevators-p01.plan"]);
    assert_valid(&run, "Plan valid: 18 steps, cost 56");
    let run = bladec(&["validate", &d, &p, "tests/data/plans/ipc/elevators-p01.plan", "--format", "json"]);
    let v = json(&run);
    assert_eq!(v["valid"], true);
    assert_eq!(v["steps"], 18);
    assert_eq!(v["cost"], 56.0);
    assert_eq!(v["failure"], serde_json::Value::Null);
}

#[test]
fn planner_output_prefixes_and_suffixes_are_tolerated() {
    let (d, p) = ipc("blocks", "p01");
    let plan = "0: (PICK-UP B) [1]\n1: (stack b a) [1]\n2: (pick-up c)\n3: (stack c b)\n4: (pick-up d) (stack d c)\n; cost = 6 (unit cost)\n";
    assert_valid(&validate_text(&d, &p, plan, &[]), "Plan valid: 6 steps, cost 6");
}

#[test]
fn conditional_effects_and_forall_read_the_state_before_the_action() {
    // toggle flips a (on -> off) and b (off -> on) with two foralls of
    // `when`s; were the second evaluated after the first, a would be on
    // again. renew deletes and adds (fresh b): the add wins. The goal uses
    // the derived (lit kitchen) and (dark hall) = (not (lit hall)).
    let run = bladec(&["validate", LAMPS.0, LAMPS.1, "tests/data/plans/lamps/valid.plan"]);
    assert_valid(&run, "Plan valid: 2 steps, cost 2");
}

#[test]
fn add_after_delete_keeps_the_atom() {
    // renew a (a is on) deletes and re-adds (fresh a); after toggle turns a
    // off, renew a still holds because (fresh a) survived.
    let run = validate_text(LAMPS.0, LAMPS.1, "(renew a)\n(toggle s1)\n(renew a)\n(renew b)\n", &[]);
    assert_valid(&run, "Plan valid: 4 steps, cost 4");
}

#[test]
fn derived_predicates_are_recomputed_after_each_step() {
    // After toggle, b is on, so kitchen is lit and no longer dark (dark is
    // the negation of a derived predicate: evaluated in a later stratum).
    let run = validate_text(LAMPS.0, LAMPS.1, "(toggle s1)\n(boost b kitchen)\n", &[]);
    assert_invalid(&run, "Plan invalid: step 2 (line 2) (boost b kitchen): precondition `(dark kitchen)` is false (derived: its rule does not hold)");
    // Before it, kitchen is dark and boost lights b. Toggling twice turns a
    // off and on again, so hall is lit (not dark) at the end; kitchen is lit.
    let run = validate_text(LAMPS.0, LAMPS.1, "(boost b kitchen)\n(toggle s1)\n(toggle s1)\n(renew b)\n", &[]);
    assert_invalid(&run, "Plan invalid: after 4 steps: goal not reached: 2 literals are false: `(not (on a))` (added by step 3 (toggle s1)); `(dark hall)` (derived: its rule does not hold)");
}

// ---------------------------------------------------------------------------
// Shipped BLADE domains: the plans of the problems' header comments
// ---------------------------------------------------------------------------

fn shipped(domain: &str, task: &str, plan: &str) -> Run {
    let d = format!("domains/{domain}/domain.bpddl");
    let p = format!("domains/{domain}/problems/{task}.bpddl");
    let plan = format!("tests/data/plans/{domain}/{plan}.plan");
    bladec(&["validate", &d, &p, &plan])
}

#[test]
fn calvin_header_plans_are_valid() {
    for (task, steps) in [("task1", 2), ("task2", 4), ("task3", 3), ("task4", 3), ("task5", 3), ("task6", 3)] {
        let run = shipped("calvin", task, task);
        assert_eq!(run.stdout, format!("Plan valid: {steps} steps, cost {steps}\n"), "calvin {task}: {}", run.stderr);
        assert_eq!(run.code, 0);
    }
}

#[test]
fn boil_water_header_plans_are_valid() {
    for (task, steps) in [("task1", 6), ("task2", 9), ("task3", 9)] {
        let run = shipped("boil-water", task, task);
        assert_eq!(run.stdout, format!("Plan valid: {steps} steps, cost {steps}\n"), "boil-water {task}: {}", run.stderr);
    }
}

#[test]
fn make_tea_header_plans_are_valid() {
    for (task, steps) in [("task4", 5), ("task5", 5), ("task6", 6), ("task7", 6)] {
        let run = shipped("make-tea", task, task);
        assert_eq!(run.stdout, format!("Plan valid: {steps} steps, cost {steps}\n"), "make-tea {task}: {}", run.stderr);
    }
}

#[test]
fn level1_plans_with_unmet_level2_conditions_are_valid_with_a_note() {
    let cases = [
        ("calvin", "task6", "note: step 1 (line 2) (move-slider-left slider table): level-2 precondition `(not (is-blocking pink-block slider))` is false (true in the initial state and no earlier step deletes it); the runtime checks it before the step (`--all-levels` requires it)"),
        ("boil-water", "task3", "note: step 6 (line 7) (place-kettle-on kettle stove): level-2 precondition `(not (is-blocked stove))` is false (true in the initial state and no earlier step deletes it); the runtime checks it before the step (`--all-levels` requires it)"),
        ("make-tea", "task6", "note: step 1 (line 2) (open-left-cabinet-door left-door left-cabinet): level-2 precondition `(not (is-left-cabinet-door-blocked teapot))` is false (true in the initial state and no earlier step deletes it); the runtime checks it before the step (`--all-levels` requires it)"),
    ];
    for (domain, task, note) in cases {
        let run = shipped(domain, task, &format!("{task}-level1"));
        assert_eq!(run.code, 0, "{domain} {task}: {}", run.stdout);
        assert_eq!(run.stdout.lines().nth(1), Some(note), "{domain} {task}:\n{}", run.stdout);
    }
}

#[test]
fn all_levels_makes_level2_conditions_failures() {
    let run = bladec(&[
        "validate",
        "domains/calvin/domain.bpddl",
        "domains/calvin/problems/task6.bpddl",
        "tests/data/plans/calvin/task6-level1.plan",
        "--all-levels",
    ]);
    assert_invalid(&run, "Plan invalid: step 1 (line 2) (move-slider-left slider table): level-2 precondition `(not (is-blocking pink-block slider))` is false (true in the initial state and no earlier step deletes it)");
    // The plan as executed clears the door first: valid with --all-levels too.
    let run = bladec(&["validate", "domains/calvin/domain.bpddl", "domains/calvin/problems/task6.bpddl", "tests/data/plans/calvin/task6.plan", "--all-levels"]);
    assert_valid(&run, "Plan valid: 3 steps, cost 3");
}

#[test]
fn level2_notes_in_json() {
    let run = bladec(&[
        "validate",
        "domains/calvin/domain.bpddl",
        "domains/calvin/problems/task6.bpddl",
        "tests/data/plans/calvin/task6-level1.plan",
        "--format",
        "json",
    ]);
    assert_eq!(run.code, 0);
    let v = json(&run);
    assert_eq!(v["valid"], true);
    let notes = v["level2_unmet"].as_array().expect("an array");
    assert_eq!(notes.len(), 1);
    assert_eq!(notes[0]["step"], 1);
    assert_eq!(notes[0]["line"], 2);
    assert_eq!(notes[0]["level"], 2);
    assert_eq!(notes[0]["action"], "(move-slider-left slider table)");
    assert_eq!(notes[0]["unsatisfied"], serde_json::json!(["(not (is-blocking pink-block slider))"]));
}

// ---------------------------------------------------------------------------
// Invalid plans: one per kind of failure
// ---------------------------------------------------------------------------

#[test]
fn unknown_action_with_suggestion() {
    let run = validate_text(LAMPS.0, LAMPS.1, "(toggel s1)\n", &[]);
    assert_invalid(&run, "Plan invalid: step 1 (line 1) (toggel s1): unknown action `toggel`; did you mean `toggle`?");
}

#[test]
fn wrong_arity() {
    let run = validate_text(LAMPS.0, LAMPS.1, "(toggle s1 s2)\n", &[]);
    assert_invalid(&run, "Plan invalid: step 1 (line 1) (toggle s1 s2): `toggle` takes 1 argument, found 2");
}

#[test]
fn unknown_object_with_suggestion() {
    let run = validate_text(LAMPS.0, LAMPS.1, "(toggle s1)\n(boost b kitchn)\n", &[]);
    assert_invalid(&run, "Plan invalid: step 2 (line 2) (boost b kitchn): argument 2: unknown object `kitchn`; did you mean `kitchen`?");
}

#[test]
fn argument_of_a_supertype_in_a_subtype_slot() {
    let run = validate_text(LAMPS.0, LAMPS.1, "(unplug a)\n", &[]);
    assert_invalid(&run, "Plan invalid: step 1 (line 1) (unplug a): argument 1 (`?l`): `a` is of type `lamp`, not `bulb`");
    // A room constant of the domain is no lamp either.
    let run = validate_text(LAMPS.0, LAMPS.1, "(renew hall)\n", &[]);
    assert_invalid(&run, "Plan invalid: step 1 (line 1) (renew hall): argument 1 (`?l`): `hall` is of type `room`, not `lamp`");
}

#[test]
fn precondition_deleted_by_an_earlier_step() {
    let (d, p) = ipc("blocks", "p01");
    let run = validate_text(&d, &p, "(pick-up b)\n(stack b a)\n(pick-up a)\n", &[]);
    assert_invalid(&run, "Plan invalid: step 3 (line 3) (pick-up a): precondition `(clear a)` is false (deleted by step 2 (stack b a))");
}

#[test]
fn precondition_never_true() {
    let (d, p) = ipc("gripper", "p01");
    let run = validate_text(&d, &p, "; robby starts in rooma\n\n(move roomb rooma)\n", &[]);
    assert_invalid(
        &run,
        "Plan invalid: step 1 (line 3) (move roomb rooma): precondition `(at-robby roomb)` is false (false in the initial state and no earlier step adds it)",
    );
}

#[test]
fn negated_existential_names_the_witness() {
    let run = validate_text(
        "domains/calvin/domain.bpddl",
        "domains/calvin/problems/task1.bpddl",
        "(lift-block-table red-block table)\n(lift-block-table blue-block table)\n",
        &[],
    );
    assert_invalid(&run, "Plan invalid: step 2 (line 2) (lift-block-table blue-block table): precondition `(not (lifted red-block))` is false (added by step 1 (lift-block-table red-block table))");
    let v = json(&validate_text(
        "domains/calvin/domain.bpddl",
        "domains/calvin/problems/task1.bpddl",
        "(lift-block-table red-block table)\n(lift-block-table blue-block table)\n",
        &["--format", "json"],
    ));
    assert_eq!(v["valid"], false);
    assert_eq!(v["steps"], 2);
    assert_eq!(v["steps_executed"], 1);
    let f = &v["failure"];
    assert_eq!(f["kind"], "precondition");
    assert_eq!(f["step"], 2);
    assert_eq!(f["line"], 2);
    assert_eq!(f["level"], 1);
    assert_eq!(f["action"], "(lift-block-table blue-block table)");
    assert_eq!(f["unsatisfied"], serde_json::json!(["(not (lifted red-block))"]));
    assert_eq!(f["message"], "precondition `(not (lifted red-block))` is false (added by step 1 (lift-block-table red-block table))");
}

#[test]
fn several_false_literals_are_all_named() {
    let (d, p) = ipc("blocks", "p01");
    let run = validate_text(&d, &p, "(pick-up b)\n(pick-up c)\n", &[]);
    assert_invalid(&run, "Plan invalid: step 2 (line 2) (pick-up c): precondition `(handempty)` is false (deleted by step 1 (pick-up b))");
    let run = validate_text(&d, &p, "(pick-up b)\n(stack b a)\n(unstack a b)\n", &[]);
    assert_invalid(&run, "Plan invalid: step 3 (line 3) (unstack a b): 2 precondition literals are false: `(on a b)` (false in the initial state and no earlier step adds it); `(clear a)` (deleted by step 2 (stack b a))");
}

#[test]
fn disjunction_says_no_alternative_holds() {
    let run = validate_text(LAMPS.0, LAMPS.1, "(toggle s1)\n(renew a)\n", &[]);
    assert_invalid(&run, "Plan invalid: step 2 (line 2) (renew a): precondition `(or (fresh a) (on a))` is false (none of the alternatives holds: `(fresh a)` false in the initial state and no earlier step adds it; `(on a)` deleted by step 1 (toggle s1))");
}

#[test]
fn implication_says_why_the_conclusion_is_required() {
    let run = validate_text(LAMPS.0, LAMPS.1, "(toggle s2)\n(unplug c)\n", &[]);
    assert_invalid(&run, "Plan invalid: step 2 (line 2) (unplug c): precondition `(fresh c)` is false (false in the initial state and no earlier step adds it; required because `(on c)` holds)");
}

#[test]
fn numeric_preconditions_show_values() {
    // b starts with charge 3; boost spends 2.
    let run = validate_text(LAMPS.0, LAMPS.1, "(boost b kitchen)\n(toggle s1)\n(boost b kitchen)\n", &[]);
    assert_invalid(&run, "Plan invalid: step 3 (line 3) (boost b kitchen): precondition `(>= (charge b) 2)` is false ((charge b) = 1)");
}

#[test]
fn undefined_fluent_makes_a_comparison_false() {
    let run = validate_text(LAMPS.0, LAMPS.1, "(boost c kitchen)\n", &[]);
    assert_invalid(&run, "Plan invalid: step 1 (line 1) (boost c kitchen): precondition `(>= (charge c) 2)` is false ((charge c) is undefined)");
    assert!(run.stdout.contains("warning: `(charge c)` is undefined where a comparison reads it (the comparison is false)"), "{}", run.stdout);
}

#[test]
fn goal_not_reached() {
    let (d, p) = ipc("gripper", "p01");
    let run = validate_text(&d, &p, "(pick ball1 rooma left)\n(move rooma roomb)\n(drop ball1 roomb left)\n", &[]);
    assert_invalid(&run, "Plan invalid: after 3 steps: goal not reached: 3 literals are false: `(at ball4 roomb)` (false in the initial state and no step adds it); `(at ball3 roomb)` (false in the initial state and no step adds it); `(at ball2 roomb)` (false in the initial state and no step adds it)");
    let v = json(&validate_text(&d, &p, "", &["--format", "json"]));
    assert_eq!(v["failure"]["kind"], "goal_not_reached");
    assert_eq!(v["failure"]["step"], serde_json::Value::Null);
    assert_eq!(v["failure"]["unsatisfied"].as_array().map(Vec::len), Some(4));
    assert_eq!(v["cost"], 0.0);
}

#[test]
fn costs_of_a_failing_plan_count_the_executed_steps() {
    let (d, p) = ipc("elevators-sat08-strips", "p01");
    let v = json(&validate_text(&d, &p, "(move-down-slow slow0-0 n4 n0)\n(move-up-fast fast0 n8 n6)\n", &["--format", "json"]));
    assert_eq!(v["failure"]["kind"], "precondition");
    assert_eq!(v["failure"]["message"], "precondition `(above n8 n6)` is false (false in the initial state and no earlier step adds it)");
    assert_eq!(v["cost"], 9.0);
}

// ---------------------------------------------------------------------------
// Usage and input errors
// ---------------------------------------------------------------------------

#[test]
fn plan_syntax_error_names_file_line_and_column() {
    let dir = scratch_dir("validate-syntax");
    let path = dir.join("bad.plan");
    std::fs::write(&path, "(toggle s1)\n  (renew b\n").expect("writable");
    let path = path.display().to_string();
    let run = bladec(&["validate", LAMPS.0, LAMPS.1, &path]);
    assert_eq!(run.code, 2);
    assert_eq!(run.stderr, format!("error: {path}:2:3: this `(` is not closed on its line\n"));
    assert_eq!(run.stdout, "");
}

#[test]
fn unreadable_plan_is_a_usage_error() {
    let run = bladec(&["validate", LAMPS.0, LAMPS.1, "tests/data/plans/no-such.plan"]);
    assert_eq!(run.code, 2);
    assert_eq!(run.stderr, "error: cannot read `tests/data/plans/no-such.plan`: no such file\n");
}

#[test]
fn domain_with_errors_exits_1() {
    let dir = scratch_dir("validate-bad-domain");
    let domain = dir.join("domain.pddl");
    std::fs::write(&domain, "(define (domain d) (:predicates (p)) (:action a :parameters () :precondition (q) :effect (p)))").expect("writable");
    let run = bladec(&["validate", &domain.display().to_string(), LAMPS.1, "tests/data/plans/lamps/valid.plan"]);
    assert_eq!(run.code, 1, "{}", run.stderr);
    assert!(run.stderr.contains("error: the domain or problem has errors"), "{}", run.stderr);
    assert_eq!(run.stdout, "");
}
