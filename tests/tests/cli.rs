//! The command line as a user meets it: exit codes, JSON output, emitted
//! IR, atomic writes, `fmt` and `explain`.

use bladec_tests::{bladec, scratch_dir};

const CLEAN: &str = "(define (domain d)\n  (:predicates (p ?x) (q ?x))\n  (:action a\n    :parameters (?x)\n    :precondition (p ?x)\n    :effect (q ?x)))\n";

fn write(dir: &std::path::Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).expect("writable");
    p.display().to_string()
}

#[test]
fn exit_codes_distinguish_clean_errors_and_usage() {
    let dir = scratch_dir("exit");
    let clean = write(&dir, "clean.pddl", CLEAN);
    let bad = write(&dir, "bad.pddl", &CLEAN.replace(":effect (q ?x)", ":effect (r ?x)"));
    let warn = write(&dir, "warn.pddl", &CLEAN.replace("(p ?x) (q ?x)", "(p ?x) (q ?x) (unused)"));
    assert_eq!(bladec(&["check", &clean]).code, 0);
    assert_eq!(bladec(&["check", &bad]).code, 1);
    assert_eq!(bladec(&["check", &warn]).code, 0);
    assert_eq!(bladec(&["check", "--deny-warnings", &warn]).code, 1);
    let missing = bladec(&["check", &dir.join("nope.pddl").display().to_string()]);
    assert_eq!(missing.code, 2);
    assert!(missing.stderr.contains("no such file"), "{}", missing.stderr);
    assert_eq!(bladec(&["check"]).code, 2);
    assert_eq!(bladec(&["frobnicate"]).code, 2);
    assert_eq!(bladec(&["--help"]).code, 0);
}

#[test]
fn json_diagnostics_have_one_based_positions_and_all_fields() {
    let dir = scratch_dir("json");
    let bad = write(&dir, "bad.pddl", &CLEAN.replace(":effect (q ?x)", ":effect (qq ?x)"));
    let run = bladec(&["check", "--format", "json", &bad]);
    assert_eq!(run.code, 1);
    let doc: serde_json::Value = serde_json::from_str(&run.stdout).expect("valid json");
    let diags = doc["diagnostics"].as_array().expect("array");
    assert_eq!(diags.len(), 2, "E0101 for `qq`, W0002 for the now unused `q`: {diags:?}");
    let d = diags.iter().find(|d| d["code"] == "E0101").expect("E0101 reported");
    for field in ["file", "line", "column", "end_line", "end_column", "severity", "code", "message", "help"] {
        assert!(d.get(field).is_some(), "missing {field}: {d}");
    }
    assert_eq!(d["code"], "E0101");
    assert_eq!(d["severity"], "error");
    // `:effect (qq ?x)` is on line 6; `qq` starts at column 14.
    assert_eq!((d["line"].as_u64(), d["column"].as_u64()), (Some(6), Some(14)));
    assert_eq!((d["end_line"].as_u64(), d["end_column"].as_u64()), (Some(6), Some(16)));
    assert_eq!(d["help"], "did you mean `q`?");
    assert!(d["file"].as_str().is_some_and(|f| f.ends_with("bad.pddl")));
}

#[test]
fn emitted_ir_is_complete_and_deserializes() {
    let run = bladec(&["check", "--emit", "ir", "domains/calvin/domain.bpddl", "domains/calvin/problems/task1.bpddl"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let doc: serde_json::Value = serde_json::from_str(&run.stdout).expect("json");
    let domain: bladec_compiler::ir::Domain = serde_json::from_value(doc["domain"].clone()).expect("IR deserializes");
    assert_eq!(domain.name_of(domain.name), "calvin");
    assert_eq!(domain.actions.len(), 23);
    let open = domain.action_by_name("move-slider-left").expect("behavior exists");
    let open = &domain.actions[open.index()];
    assert!(open.precondition(2).is_some(), "level-2 precondition is kept separately");
    assert!(open.body.as_ref().is_some_and(|b| b.shape.is_some()));
    let problems: Vec<bladec_compiler::ir::Problem> = serde_json::from_value(doc["problems"].clone()).expect("problems deserialize");
    assert_eq!(problems.len(), 1);
    assert!(problems[0].object_by_name("red-block").is_some());
}

#[test]
fn ir_out_is_written_atomically_and_only_for_clean_input() {
    let dir = scratch_dir("out");
    let out = dir.join("ir.json");
    let out_s = out.display().to_string();
    let clean = write(&dir, "clean.pddl", CLEAN);
    assert_eq!(bladec(&["check", "--emit", "ir", "--out", &out_s, &clean]).code, 0);
    let first = std::fs::read_to_string(&out).expect("written");
    assert!(first.contains("\"actions\""));
    let bad = write(&dir, "bad.pddl", &CLEAN.replace(":precondition (p ?x)", ":precondition (p ?y)"));
    assert_eq!(bladec(&["check", "--emit", "ir", "--out", &out_s, &bad]).code, 1);
    assert_eq!(std::fs::read_to_string(&out).expect("still there"), first, "a failed run must not touch the output");
    let leftovers: Vec<_> = std::fs::read_dir(&dir).expect("dir").filter_map(|e| e.ok()).filter(|e| e.file_name().to_string_lossy().contains(".tmp")).collect();
    assert!(leftovers.is_empty());
}

#[test]
fn fmt_check_write_and_refusal() {
    let dir = scratch_dir("fmt");
    let messy = write(&dir, "messy.pddl", "(define (domain d) (:predicates (p ?x)\n(q ?x)) (:action a :parameters (?x) :precondition (p ?x) :effect (q ?x)))");
    assert_eq!(bladec(&["fmt", "--check", &messy]).code, 1);
    let printed = bladec(&["fmt", &messy]);
    assert_eq!(printed.code, 0);
    assert_eq!(bladec(&["fmt", "--write", &messy]).code, 0);
    assert_eq!(std::fs::read_to_string(&messy).expect("file"), printed.stdout);
    assert_eq!(bladec(&["fmt", "--check", &messy]).code, 0);
    let broken_text = "(define (domain d)\n  (:predicates (p ?x)\n";
    let broken = write(&dir, "broken.pddl", broken_text);
    let run = bladec(&["fmt", "--write", &broken]);
    assert_eq!(run.code, 1);
    assert!(run.stderr.contains("E0002"), "{}", run.stderr);
    assert_eq!(std::fs::read_to_string(&broken).expect("file"), broken_text, "a file with syntax errors is never rewritten");
}

#[test]
fn explain_lists_and_explains_codes() {
    let all = bladec(&["explain"]);
    assert_eq!(all.code, 0);
    assert!(all.stdout.lines().count() >= 40);
    let one = bladec(&["explain", "e0111"]);
    assert!(one.stdout.starts_with("E0111 (error): a geometric predicate in a level-1 precondition"), "{}", one.stdout);
    assert_eq!(bladec(&["explain", "E9999"]).code, 2);
}

#[test]
fn graph_shows_the_behavior_dependencies_the_paper_names() {
    let run = bladec(&["graph", "domains/calvin/domain.bpddl"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let dot = &run.stdout;
    assert!(dot.starts_with("digraph \"calvin\""));
    let node = |name: &str| -> String {
        let line = dot.lines().find(|l| l.contains(&format!("label=\"{name}\\n"))).unwrap_or_else(|| panic!("no node {name}"));
        line.trim().split(' ').next().unwrap_or("").to_string()
    };
    let edge = |from: &str, to: &str| -> Option<String> {
        let (f, t) = (node(from), node(to));
        dot.lines().find(|l| l.trim().starts_with(&format!("{f} -> {t} "))).map(str::to_string)
    };
    // Lift before place; open the drawer before placing inside it.
    assert!(edge("lift-block-table", "place-in-drawer").is_some_and(|e| e.contains("\"lifted\"")));
    assert!(edge("open-drawer", "place-in-drawer").is_some_and(|e| e.contains("is-open")));
    // Moving a block off the slider's path only serves a level-2 condition: dashed.
    assert!(edge("lift-block-table", "move-slider-left").is_some_and(|e| e.contains("not is-blocking") && e.contains("dashed")));
    // Placing frees the gripper, which opening the drawer needs.
    assert!(edge("place-in-drawer", "open-drawer").is_some_and(|e| e.contains("not lifted")));
    assert!(edge("turn-on-led", "place-in-drawer").is_none(), "the LED has nothing to do with the drawer");
}
