//! Hostile input, by class (issue 17): generated inputs, never committed
//! giants. Each test states the property; the sizes here are small enough
//! for CI, and `bench/hostile.sh` runs the large cases with time and peak
//! memory in a table.

use bladec_tests::{bladec, scratch_dir};
use std::path::Path;

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).expect("writable");
    p.display().to_string()
}

const DOMAIN: &str = "domains/calvin/domain.bpddl";

// 1. Memory is bounded by design.

#[test]
fn frame_counts_that_cannot_be_real_are_refused_with_the_limit() {
    let dir = scratch_dir("hostile-frames");
    let demo = write(
        &dir,
        "big.json",
        r#"{"id":"big","frames":10000000,"objects":{"led":"item"},"segments":[{"behavior":"turn-on-led","args":["led"],"start":0,"end":9999999}]}"#,
    );
    for cmd in [vec!["verify", DOMAIN, &demo], vec!["annotate", DOMAIN, &demo, "--per-frame"]] {
        let r = bladec(&cmd);
        assert_eq!(r.code, 1, "{cmd:?}");
        assert!(r.stderr.contains("10000000 frames is more than any recording: the limit is 1000000"), "{cmd:?}: {}", r.stderr);
    }
}

// 2. No quadratic paths, and bounded excerpts.

#[test]
fn unclosed_parentheses_on_one_long_line_print_bounded_excerpts() {
    let dir = scratch_dir("hostile-parens");
    let f = write(&dir, "parens.pddl", &"(".repeat(100_000));
    let r = bladec(&["check", "--color", "never", &f]);
    assert_eq!(r.code, 1);
    assert!(r.stderr.lines().all(|l| l.chars().count() < 400), "an excerpt line is longer than 400 characters");
    assert!(r.stderr.len() < 400_000, "{} bytes of diagnostics for one line", r.stderr.len());
}

#[test]
fn a_label_far_from_its_diagnostic_is_a_note_not_every_line_between() {
    // ariadne would walk the 5,000 lines between the two definitions for
    // each such diagnostic; far labels are a located note instead.
    let dir = scratch_dir("hostile-far-label");
    let filler: String = (0..5_000).map(|i| format!("    (q{i} ?x)\n")).collect();
    let d = write(&dir, "d.pddl", &format!("(define (domain d)\n  (:predicates\n    (p ?x)\n{filler}    (p ?x)))\n"));
    let r = bladec(&["check", "--color", "never", &d]);
    assert!(r.stderr.contains("predicate `p` is defined twice"), "{}", r.stderr);
    assert!(r.stderr.contains(&format!("Note: first defined here: {d}:3:6")), "{}", r.stderr);
    let near = write(&dir, "near.pddl", "(define (domain d)\n  (:predicates\n    (p ?x)\n    (p ?x)))\n");
    let r = bladec(&["check", "--color", "never", &near]);
    assert!(r.stderr.contains("first defined here") && !r.stderr.contains("Note: first defined here"), "{}", r.stderr);
}

#[test]
fn a_million_objects_are_checked_for_duplicates_by_hash() {
    let dir = scratch_dir("hostile-objects");
    let d = write(&dir, "d.pddl", "(define (domain d) (:predicates (p ?x)) (:action a :parameters (?x) :precondition (p ?x) :effect (not (p ?x))))\n");
    let mut objects: String = (0..200_000).map(|i| format!("o{i} ")).collect();
    objects.push_str("o17");
    let p = write(&dir, "p.pddl", &format!("(define (problem p) (:domain d) (:objects {objects}) (:init (p o1)) (:goal (not (p o1))))"));
    let r = bladec(&["check", "--format", "json", &d, &p]);
    let v: serde_json::Value = serde_json::from_str(&r.stdout).expect("JSON");
    let diags = v["diagnostics"].as_array().expect("diagnostics");
    assert_eq!(diags.len(), 1, "{diags:?}");
    assert!(diags[0]["message"].as_str().is_some_and(|m| m.contains("object `o17` is declared twice")), "{diags:?}");
}

#[test]
fn positions_on_one_long_line_are_exact() {
    // 20,000 names with a non-ASCII character (each one an E0001) on one
    // line: columns count characters, and are found by binary search.
    let dir = scratch_dir("hostile-columns");
    let preds: String = (0..20_000).map(|i| format!("(pé{i}) ")).collect();
    let d = write(&dir, "d.pddl", &format!("(define (domain d) (:predicates {preds}))"));
    let r = bladec(&["check", "--format", "json", &d]);
    let v: serde_json::Value = serde_json::from_str(&r.stdout).expect("JSON");
    let bad: Vec<&serde_json::Value> = v["diagnostics"].as_array().expect("diagnostics").iter().filter(|d| d["code"] == "E0001").collect();
    assert_eq!(bad.len(), 20_000);
    let text = std::fs::read_to_string(&d).expect("readable");
    let at = text.rfind('é').expect("the last é");
    let last = bad.iter().max_by_key(|d| d["column"].as_u64()).expect("one");
    assert_eq!((last["line"].as_u64(), last["column"].as_u64()), (Some(1), Some(text[..at].chars().count() as u64 + 1)), "{last}");
    // The human rendering of all of them (one source cache, bounded excerpts).
    let human = bladec(&["check", "--color", "never", &d]);
    assert_eq!(human.stderr.matches("[E0001]").count(), 20_000);
}

// 3. Writes never destroy.

#[test]
fn writes_follow_links_keep_hard_links_and_respect_read_only_files() {
    let dir = scratch_dir("hostile-writes");
    let messy = "(define (domain d) (:predicates (p ?x)\n(q ?x)) (:action a :parameters (?x) :precondition (p ?x) :effect (q ?x)))";
    let real = write(&dir, "real.pddl", messy);
    let link = dir.join("link.pddl");
    #[cfg(unix)]
    {
        std::os::unix::fs::symlink(&real, &link).expect("symlink");
        assert_eq!(bladec(&["fmt", "--write", &link.display().to_string()]).code, 0);
        assert!(std::fs::symlink_metadata(&link).expect("meta").file_type().is_symlink(), "the link stays a link");
        assert_ne!(std::fs::read_to_string(&real).expect("read"), messy, "the target is formatted");
        let hard = dir.join("hard.pddl");
        std::fs::hard_link(&real, &hard).expect("hard link");
        std::fs::write(&real, messy).expect("write");
        assert_eq!(bladec(&["fmt", "--write", &real]).code, 0);
        assert_eq!(std::fs::read_to_string(&hard).expect("read"), std::fs::read_to_string(&real).expect("read"), "both links see the result");
        use std::os::unix::fs::PermissionsExt;
        std::fs::write(&real, messy).expect("write");
        std::fs::set_permissions(&real, std::fs::Permissions::from_mode(0o444)).expect("chmod");
        let r = bladec(&["fmt", "--write", &real]);
        assert_eq!(r.code, 2);
        assert!(r.stderr.contains("is read-only"), "{}", r.stderr);
        assert_eq!(std::fs::read_to_string(&real).expect("read"), messy);
    }
    // An output that is an input, by another spelling too.
    let demos = write(&dir, "x.jsonl", &std::fs::read_to_string("domains/calvin/demos/task1-000.json").expect("demo").replace('\n', " "));
    let before = std::fs::read_to_string(&demos).expect("read");
    let same = dir.join(".").join("x.jsonl").display().to_string();
    let r = bladec(&["annotate", DOMAIN, &demos, "-o", &same]);
    assert_eq!(r.code, 2);
    assert!(r.stderr.contains("is also an input"), "{}", r.stderr);
    assert_eq!(std::fs::read_to_string(&demos).expect("read"), before);
    let r = bladec(&["check", "--emit", "ir", "-o", &format!("{}/", dir.display()), DOMAIN]);
    assert_eq!(r.code, 2);
    assert!(r.stderr.contains("names a folder; give a file name"), "{}", r.stderr);
}

// 4. No panics on any flag value.

#[test]
fn numeric_flags_are_checked_with_a_message() {
    let p = "domains/calvin/problems/task1.bpddl";
    for (cmd, flag) in [("plan", "--time-limit"), ("plan", "--memory-limit"), ("eval", "--time-limit"), ("eval", "--fault-rate"), ("eval", "--episodes")] {
        for value in ["-1", "nan", "inf", "1e300", "0", "x", "18446744073709551616"] {
            let r = bladec(&[cmd, DOMAIN, p, flag, value]);
            if r.code != 2 {
                // The only valid ones: a fault rate of 0.
                assert!(flag == "--fault-rate" && value == "0", "{cmd} {flag} {value}: exit {}\n{}", r.code, r.stderr);
                continue;
            }
            assert!(r.stderr.contains(&format!("invalid value '{value}' for '{flag}")), "{cmd} {flag} {value}: {}", r.stderr);
        }
    }
    for (flag, value) in [("--boundary-noise", "4294967295"), ("--n", "0"), ("--min-behaviors", "0")] {
        let r = bladec(&["sim", "demos", "--out-dir", "/nonexistent/never-created", flag, value]);
        assert_eq!(r.code, 2, "{flag} {value}");
        assert!(r.stderr.contains(&format!("invalid value '{value}' for '{flag}")), "{flag} {value}: {}", r.stderr);
    }
}

// 5. No silent corruption.

#[test]
fn a_frame_index_past_the_demo_limit_is_refused_not_wrapped() {
    let dir = scratch_dir("hostile-wrap");
    let stream = write(&dir, "s.csv", "t,gripper_width,contact\n0,0.08,\n4294967295,0.0,\n");
    let r = bladec(&["segment", &stream]);
    assert_eq!(r.code, 1, "{}", r.stdout);
    assert!(r.stderr.contains("frame 4294967295 is past the last frame a demo may have"), "{}", r.stderr);
}

/// A cost domain: `go` costs `(w ?x)`, `twice` costs `(* 2 (w ?x))` (a
/// computed cost that only grounding and validation can see).
fn cost_domain(dir: &Path, action_cost: &str) -> String {
    let text = format!(
        "(define (domain c) (:requirements :strips :typing :action-costs) (:types t)
  (:predicates (p ?x - t) (q ?x - t))
  (:functions (total-cost) - number (w ?x - t) - number)
  (:action go :parameters (?x - t) :precondition (p ?x) :effect (and (q ?x) (increase (total-cost) {action_cost}))))\n"
    );
    write(dir, "c.pddl", &text)
}

fn cost_problem(dir: &Path, weights: &[&str]) -> String {
    let objects: Vec<String> = (0..weights.len()).map(|i| format!("o{i}")).collect();
    let init: String = objects.iter().zip(weights).map(|(o, w)| format!("(p {o}) (= (w {o}) {w}) ")).collect();
    let goal: String = objects.iter().map(|o| format!("(q {o}) ")).collect();
    let text =
        format!("(define (problem cp) (:domain c) (:objects {} - t) (:init {init}) (:goal (and {goal})) (:metric minimize (total-cost)))\n", objects.join(" "));
    write(dir, "cp.pddl", &text)
}

#[test]
fn check_plan_and_validate_share_one_range_of_action_costs() {
    let dir = scratch_dir("hostile-costs");
    // Out of range where it is written: `check` says so, and `plan` and
    // `validate` refuse the domain for the same reason.
    for (cost, weights, message) in [
        ("1.5", vec!["1"], "action cost 1.5 is not a whole number from 0 to 4294967295"),
        ("-1", vec!["1"], "action cost -1 is not a whole number from 0 to 4294967295"),
        ("9007199254740993", vec!["1"], "is not a whole number from 0 to 4294967295"),
        ("(w ?x)", vec!["4294967296"], "action cost 4294967296 is not a whole number from 0 to 4294967295"),
        ("(w ?x)", vec!["0.25"], "action cost 0.25 is not a whole number from 0 to 4294967295"),
    ] {
        let d = cost_domain(&dir, cost);
        let p = cost_problem(&dir, &weights);
        let plan = write(&dir, "plan.txt", "(go o0)\n");
        for cmd in [vec!["check", &d, &p], vec!["plan", &d, &p], vec!["validate", &d, &p, &plan]] {
            let r = bladec(&cmd);
            assert_eq!(r.code, 1, "{cost} {weights:?} {cmd:?}: {}", r.stdout);
            assert!(r.stderr.contains(message), "{cost} {weights:?} {cmd:?}: {}", r.stderr);
        }
    }
    // The largest cost is accepted everywhere, and totals are exact
    // integers (an f64 sum rounds once a total passes 2^53).
    let d = cost_domain(&dir, "(w ?x)");
    let p = cost_problem(&dir, &["4294967295", "4294967295", "4294967295"]);
    assert_eq!(bladec(&["check", &d, &p]).code, 0);
    let r = bladec(&["plan", &d, &p]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(r.stdout.contains("; cost = 12884901885"), "{}", r.stdout);
    let plan = write(&dir, "plan.txt", &r.stdout);
    let r = bladec(&["validate", "--format", "json", &d, &p, &plan]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let v: serde_json::Value = serde_json::from_str(&r.stdout).expect("JSON");
    assert_eq!(v["cost"].as_u64(), Some(12_884_901_885), "{v}");
    // A computed cost out of range is refused by grounding and by the
    // validator with the same message (`check` cannot see it).
    let d = cost_domain(&dir, "(* 2 (w ?x))");
    let p = cost_problem(&dir, &["4294967295"]);
    assert_eq!(bladec(&["check", &d, &p]).code, 0);
    let plan = write(&dir, "plan.txt", "(go o0)\n");
    for cmd in [vec!["plan", &d, &p], vec!["validate", &d, &p, &plan]] {
        let r = bladec(&cmd);
        assert_eq!(r.code, 1, "{cmd:?}: {}", r.stdout);
        // `validate` reports an invalid plan on stdout, `plan` an error on stderr.
        let said = format!("{}{}", r.stdout, r.stderr);
        assert!(said.contains("action cost 8589934590 is not a whole number from 0 to 4294967295"), "{cmd:?}: {said}");
    }
}

#[test]
fn total_cost_is_only_increased_and_never_read() {
    let dir = scratch_dir("hostile-cost-use");
    for (effect, precondition, message) in [
        ("(decrease (total-cost) 1)", "(p ?x)", "`total-cost` can only be increased"),
        ("(increase (total-cost) 1)", "(and (p ?x) (< (total-cost) 5))", "`total-cost` is read here"),
        ("(increase (total-cost) 1) (increase (total-cost) 4294967295)", "(p ?x)", "this action's costs add up to 4294967296"),
    ] {
        let d = write(
            &dir,
            "c.pddl",
            &format!(
                "(define (domain c) (:requirements :strips :typing :action-costs) (:types t) (:predicates (p ?x - t) (q ?x - t))
  (:functions (total-cost) - number)
  (:action go :parameters (?x - t) :precondition {precondition} :effect (and (q ?x) {effect})))\n"
            ),
        );
        let p = write(&dir, "p.pddl", "(define (problem p) (:domain c) (:objects o - t) (:init (p o)) (:goal (q o)) (:metric minimize (total-cost)))\n");
        for cmd in [vec!["check", &d, &p], vec!["plan", &d, &p]] {
            let r = bladec(&cmd);
            assert_eq!(r.code, 1, "{effect} {cmd:?}");
            assert!(r.stderr.contains(message), "{effect} {cmd:?}: {}", r.stderr);
        }
    }
}

#[test]
fn check_and_plan_agree_on_repeated_and_cyclic_types() {
    let dir = scratch_dir("hostile-types");
    let p = write(&dir, "p.pddl", "(define (problem p) (:domain d) (:objects o - t) (:init (p o)) (:goal (q o)))\n");
    for (types, ok) in [("t t", true), ("t - object t - object", true), ("t - t", false), ("t - u u - t", false)] {
        let d = write(
            &dir,
            "d.pddl",
            &format!(
                "(define (domain d) (:requirements :strips :typing) (:types {types}) (:predicates (p ?x - t) (q ?x - t))
  (:action a :parameters (?x - t) :precondition (p ?x) :effect (q ?x)))\n"
            ),
        );
        let (check, plan) = (bladec(&["check", &d, &p]), bladec(&["plan", &d, &p]));
        assert_eq!((check.code == 0, plan.code == 0), (ok, ok), "{types}: {}{}", check.stderr, plan.stderr);
        if !ok {
            assert!(check.stderr.contains("E0109") && plan.stderr.contains("E0109"), "{types}: {}{}", check.stderr, plan.stderr);
        }
    }
}

// 6. Hostile files.

#[cfg(unix)]
#[test]
fn only_regular_files_are_read() {
    let r = bladec(&["check", "/dev/zero"]);
    assert_eq!(r.code, 2);
    assert!(r.stderr.contains("it is a device, not a regular file"), "{}", r.stderr);
    let dir = scratch_dir("hostile-fifo");
    let fifo = dir.join("demos.jsonl");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status().expect("mkfifo runs");
    assert!(made.success());
    let fifo = fifo.display().to_string();
    for cmd in [vec!["check", fifo.as_str()], vec!["verify", DOMAIN, fifo.as_str()]] {
        let r = bladec(&cmd);
        assert_eq!(r.code, 2, "{cmd:?}");
        assert!(r.stderr.contains("a named pipe (FIFO), not a regular file"), "{cmd:?}: {}", r.stderr);
    }
}

// 8. Errors that say the truth.

#[test]
fn invalid_utf8_is_located_by_line_and_column() {
    let dir = scratch_dir("hostile-utf8");
    let p = dir.join("bad.pddl");
    std::fs::write(&p, b"(define (domain d)\n  (:predicates (p\xff)))\n").expect("writable");
    let r = bladec(&["check", &p.display().to_string()]);
    assert_eq!(r.code, 2);
    assert!(r.stderr.contains(&format!("not UTF-8 text: invalid byte at {}:2:18", p.display())), "{}", r.stderr);
}

#[test]
fn one_unclosed_list_at_the_end_is_one_error_not_a_cascade() {
    let dir = scratch_dir("hostile-oops");
    let text = std::fs::read_to_string(DOMAIN).expect("domain") + "(oops\n";
    let f = write(&dir, "d.bpddl", &text);
    let r = bladec(&["check", "--format", "json", &f]);
    let v: serde_json::Value = serde_json::from_str(&r.stdout).expect("JSON");
    let errors: Vec<&str> = v["diagnostics"].as_array().into_iter().flatten().filter(|d| d["severity"] == "error").filter_map(|d| d["code"].as_str()).collect();
    assert_eq!(errors, ["E0002", "E0005"], "{}", r.stdout);
}

#[test]
fn a_folder_of_simulator_demos_verifies_without_its_feature_files() {
    let dir = scratch_dir("hostile-simdemos");
    let d = dir.display().to_string();
    assert_eq!(bladec(&["sim", "demos", "--n", "1", "--seed", "2", "--out-dir", &d]).code, 0);
    assert!(std::fs::read_dir(&dir).expect("dir").flatten().any(|e| e.file_name().to_string_lossy().ends_with(".features.jsonl")));
    let r = bladec(&["verify", DOMAIN, &d]);
    assert_eq!(r.code, 0, "{}\n{}", r.stdout, r.stderr);
    let r = bladec(&["annotate", DOMAIN, &d, "-o", &dir.join("labels.jsonl").display().to_string()]);
    assert_eq!(r.code, 0, "{}", r.stderr);
}

#[test]
fn an_unknown_behavior_has_one_code_in_segment_and_verify() {
    let dir = scratch_dir("hostile-codes");
    let demo =
        write(&dir, "d.json", r#"{"id":"d","frames":5,"objects":{"led":"item"},"segments":[{"behavior":"turn-on-leds","args":["led"],"start":0,"end":4}]}"#);
    let verify = bladec(&["verify", DOMAIN, &demo]);
    let segment = bladec(&["segment", "tests/data/segment/drawer.proprio.csv", "--domain", DOMAIN, "--demo", &demo]);
    for r in [&verify, &segment] {
        assert_eq!(r.code, 1);
        assert!(r.stderr.contains("error[E0305]") && r.stderr.contains("did you mean `turn-on-led`?"), "{}", r.stderr);
    }
}
