//! `bladec propose` end to end against a scripted OpenAI-compatible server
//! on loopback (`bladec_propose::scripted`): the paper's CALVIN listing as
//! an LLM would answer it is repaired into a library that checks and
//! verifies clean against the shipped demos with their names stripped;
//! demos the simulator writes, names stripped, give back a library
//! equivalent to the shipped one.

use bladec_propose::equivalence::{compare, Comparison};
use bladec_propose::scripted::{Rule, Server};
use bladec_tests::{bladec, repo_root, scratch_dir};
use serde_json::Value;
use std::path::{Path, PathBuf};

/// The shipped CALVIN demos without `behavior` and `args`: what a
/// researcher has (annotations and primitives).
fn stripped_demos(dir: &Path) -> PathBuf {
    let out = dir.join("demos");
    std::fs::create_dir_all(&out).expect("scratch");
    let src = repo_root().join("domains/calvin/demos");
    for e in std::fs::read_dir(&src).expect("shipped demos").flatten() {
        // The paper's listing has the original 21 CALVIN behaviors; the
        // `*-find-*` demos exercise the two search behaviors this repository
        // added for tasks 4 and 5 (the block's location hidden).
        if e.file_name().to_string_lossy().contains("-find-") {
            continue;
        }
        let mut v: Value = serde_json::from_str(&std::fs::read_to_string(e.path()).expect("readable")).expect("JSON");
        for s in v["segments"].as_array_mut().expect("segments") {
            let s = s.as_object_mut().expect("segment");
            s.remove("behavior");
            s.remove("args");
        }
        std::fs::write(out.join(e.file_name()), v.to_string()).expect("write");
    }
    out
}

fn path(p: &Path) -> String {
    p.display().to_string()
}

/// The domain of a library file, checked clean of errors.
fn domain_of(file: &Path) -> bladec_compiler::ir::Domain {
    let text = std::fs::read_to_string(file).expect("library");
    let a = bladec_compiler::check(bladec_compiler::Input { file: bladec_compiler::FileId(1), text: &text }, &[]);
    assert_eq!(a.error_count(), 0, "{text}");
    a.domain.expect("lowers")
}

/// Runs `bladec propose SKELETON DEMOS` with CALVIN's environment
/// description against `server`; the library (`calvin.bpddl`), the
/// report (`report.json`, also returned) and the mapped demos
/// (`mapped.jsonl`) are in `dir`.
fn propose_with(dir: &Path, skeleton: &Path, demos: &Path, server: &Server, extra: &[&str]) -> (bladec_tests::Run, Value) {
    let (out, report, mapped) = (dir.join("calvin.bpddl"), dir.join("report.json"), dir.join("mapped.jsonl"));
    let skeleton = path(skeleton);
    let env = path(&repo_root().join("domains/calvin/prompts/environment.md"));
    let mut args = vec!["propose", &skeleton, demos.to_str().expect("utf-8"), "--environment", &env];
    let (url, out, report, mapped) = (server.base_url(), path(&out), path(&report), path(&mapped));
    args.extend(["--base-url", &url, "--model", "scripted", "-o", &out, "--report", &report, "--demos-out", &mapped]);
    args.extend(extra);
    let r = bladec(&args);
    let rep = std::fs::read_to_string(&report).ok().and_then(|t| serde_json::from_str(&t).ok()).unwrap_or(Value::Null);
    (r, rep)
}

/// [`propose_with`] on the shipped CALVIN skeleton.
fn propose_calvin(dir: &Path, demos: &Path, server: &Server, extra: &[&str]) -> (bladec_tests::Run, Value) {
    propose_with(dir, &repo_root().join("domains/calvin/skeleton.bpddl"), demos, server, extra)
}

#[test]
fn the_papers_calvin_listing_is_repaired_into_a_library_that_verifies_clean() {
    let dir = scratch_dir("propose-listing");
    let demos = stripped_demos(&dir);
    let rules = Rule::load_dir(&repo_root().join("tests/data/propose/calvin-listing")).expect("scripted answers");
    let server = Server::start(rules).expect("a loopback port");
    let (out, mapped) = (dir.join("calvin.bpddl"), dir.join("mapped.jsonl"));
    let skeleton = path(&repo_root().join("domains/calvin/skeleton.bpddl"));
    let env = path(&repo_root().join("domains/calvin/prompts/environment.md"));
    let (r, rep) = propose_calvin(&dir, &demos, &server, &[]);
    assert_eq!(r.code, 0, "{}\n{}", r.stdout, r.stderr);
    eprintln!("cost: {} rounds, totals {}", rep["rounds"].as_array().map_or(0, Vec::len), rep["totals"]);
    // The prompts as sent, for the first proposal and for the regeneration
    // with its findings, and the human summary.
    let rotate: Vec<Value> = server
        .seen()
        .into_iter()
        .filter(|s| s.body["messages"][1]["content"].as_str().is_some_and(|u| u.starts_with("**Current Task:** rotate_block_left_block_table")))
        .map(|s| s.body)
        .collect();
    let (first, regenerated) = (&rotate[0], rotate.last().expect("asked again"));
    insta::with_settings!({ snapshot_path => repo_root().join("tests/snapshots"), prepend_module_to_snapshot => false, omit_expression => true }, {
        insta::assert_snapshot!("propose-system-prompt", first["messages"][0]["content"].as_str().unwrap_or(""));
        insta::assert_snapshot!("propose-task-prompt", first["messages"][1]["content"].as_str().unwrap_or(""));
        insta::assert_snapshot!("propose-regenerate-prompt", regenerated["messages"][1]["content"].as_str().unwrap_or(""));
        insta::assert_snapshot!("propose-summary", r.stdout.replace(&path(&dir), "[DIR]"));
    });
    assert_eq!(rep["clean"], true);
    let rounds = rep["rounds"].as_array().expect("rounds");
    assert!(rounds.len() >= 2 && rounds.len() <= 4, "bounded, and verification asked for more: {}", rounds.len());
    // Round 0: every task asked; the syntax and format problems repaired
    // (ten `is-lifted`, the bodies with arguments left out, the answer
    // without a code block, the cut-off one); verification then blames the
    // rotation that deletes `is-on`.
    assert_eq!(rounds[0]["asked"].as_array().map(Vec::len), Some(21));
    assert!(rounds[0]["repairs"].as_u64() >= Some(11), "{}", rounds[0]["repairs"]);
    let regen: Vec<&str> = rounds[0]["regenerate"].as_array().expect("list").iter().filter_map(Value::as_str).collect();
    assert!(regen.contains(&"rotate_block_left"), "the culprit is asked again: {regen:?}");
    let culprit = rounds[0]["verification"].as_array().expect("stats").iter().find(|b| b["name"] == "rotate_block_left").expect("row");
    assert_eq!(culprit["culprit"], true, "{culprit}");
    let last = rounds.last().expect("a round");
    assert!(last["regenerate"].as_array().is_some_and(Vec::is_empty), "{last}");
    assert!(last["verification"].as_array().expect("stats").iter().all(|b| b["erroneous"] == 0), "{last}");
    assert_eq!(last["demos_verified"], 24);
    // Every request is accounted for, with the server's usage.
    let requests = rep["requests"].as_array().expect("requests");
    assert_eq!(rep["totals"]["requests"].as_u64(), Some(requests.len() as u64));
    assert_eq!(requests.len(), server.seen().len(), "one report entry per request the server saw");
    assert!(requests.iter().all(|q| q["usage"]["prompt_tokens"].as_u64() > Some(0) && q["cached"] == false));
    let asked = |task: &str| requests.iter().filter(|q| q["purpose"].as_str().is_some_and(|p| p.ends_with(task))).count();
    assert_eq!(asked("turn_off_led_led"), 2, "the answer without a code block was asked again");
    assert_eq!(asked("open_drawer_drawer"), 2, "the cut-off answer was asked again");
    // The library checks without errors, and its only warnings are the
    // skeleton's predicates no behavior uses; it verifies clean against
    // the demos mapped and re-segmented by the proposed bodies.
    let check = bladec(&["check", "--format", "json", &path(&out)]);
    let diags: Value = serde_json::from_str(&check.stdout).expect("JSON");
    let codes: Vec<&str> = diags["diagnostics"].as_array().expect("list").iter().filter_map(|d| d["code"].as_str()).collect();
    assert!(codes.iter().all(|c| *c == "W0002"), "{codes:?}");
    let text = std::fs::read_to_string(&out).expect("library");
    assert!(!text.contains("(is-lifted") && text.contains("(:action rotate_block_left"), "{text}");
    assert!(text.contains("(grasp ?slider ?table)") && text.contains("(not (rotated-right ?block))"), "{text}");
    let verify = bladec(&["verify", &path(&out), &path(&mapped)]);
    assert_eq!(verify.code, 0, "{}", verify.stdout);
    // The same run again from the cache alone, offline: the same library.
    let cache = dir.join("cache");
    let args = |out: &Path, extra: &[&str]| {
        let mut a: Vec<String> = ["propose", &skeleton, &path(&demos), "--environment", &env, "--base-url", &server.base_url(), "--model", "scripted", "-o"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        a.push(path(out));
        a.extend(["--cache".to_string(), path(&cache)]);
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    let first = dir.join("first.bpddl");
    let a = args(&first, &[]);
    assert_eq!(bladec(&a.iter().map(String::as_str).collect::<Vec<_>>()).code, 0);
    let seen = server.seen().len();
    let again = dir.join("again.bpddl");
    let a = args(&again, &["--offline", "--report", &path(&dir.join("again.json"))]);
    let r = bladec(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert_eq!(server.seen().len(), seen, "offline with a full cache calls nobody");
    assert_eq!(std::fs::read_to_string(&again).ok(), std::fs::read_to_string(&first).ok());
    let again: Value = serde_json::from_str(&std::fs::read_to_string(dir.join("again.json")).expect("report")).expect("JSON");
    assert!(again["requests"].as_array().expect("list").iter().all(|q| q["cached"] == true));
    // Offline with an empty cache fails, writing nothing.
    let none = dir.join("none.bpddl");
    let a: Vec<String> = args(&none, &["--offline"]).into_iter().map(|s| if s == path(&cache) { path(&dir.join("empty-cache")) } else { s }).collect();
    let r = bladec(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(r.code, 2);
    assert!(r.stderr.contains("--offline, and this request is not in the cache"), "{}", r.stderr);
    assert!(!none.exists());
}

#[test]
fn goal_translates_an_instruction_and_repairs_a_goal_that_does_not_check() {
    let dir = scratch_dir("goal");
    let task = "open the drawer and put the red block inside";
    let rules = vec![
        // A plausible first answer: a predicate the domain does not have.
        Rule::answer(&[task], "The goal:\n<code name=\"goal\">(and (is-open drawer) (inside red-block drawer))</code>"),
        Rule::answer(&[task, "undeclared predicate `inside`"], "Corrected:\n<code name=\"goal\">(and (is-open drawer) (is-in red-block drawer))</code>"),
    ];
    let server = Server::start(rules).expect("server");
    let out = dir.join("task.bpddl");
    let domain = path(&repo_root().join("domains/calvin/domain.bpddl"));
    let problem = path(&repo_root().join("domains/calvin/problems/task1.bpddl"));
    let r = bladec(&["goal", &domain, &problem, task, "--base-url", &server.base_url(), "--model", "scripted", "-o", &path(&out)]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(r.stderr.contains("2 requests"), "{}", r.stderr);
    let text = std::fs::read_to_string(&out).expect("written");
    assert!(text.contains("(is-in red-block drawer)") && !text.contains("inside"), "{text}");
    assert_eq!(bladec(&["check", &domain, &path(&out)]).code, 0);
    assert_eq!(server.seen().len(), 2);
    // A model that never gets it right: exit 1 and nothing written.
    let stubborn = Server::start(vec![Rule::answer(&[task], "<code name=\"goal\">(inside red-block drawer)</code>")]).expect("server");
    let none = dir.join("none.bpddl");
    let r = bladec(&["goal", &domain, &problem, task, "--base-url", &stubborn.base_url(), "--model", "scripted", "--repairs", "1", "-o", &path(&none)]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(r.stderr.contains("undeclared predicate `inside`"), "{}", r.stderr);
    assert!(!none.exists());
}

/// The simulator's demos (`bladec sim demos`, in `raw/` as it wrote them)
/// and a copy with `behavior` and `args` taken out of every segment (in
/// `sim/`), as a researcher annotating play data has them; the originals
/// are returned for comparison.
fn stripped_sim_demos(dir: &Path, n: u32, seed: u64) -> (PathBuf, PathBuf, Vec<Value>) {
    let (raw, out) = (dir.join("raw"), dir.join("sim"));
    let r = bladec(&["sim", "demos", "--n", &n.to_string(), "--seed", &seed.to_string(), "-o", &path(&raw)]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    std::fs::create_dir_all(&out).expect("scratch");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&raw).expect("written").flatten().map(|e| e.path()).collect();
    files.sort();
    let mut originals = Vec::new();
    for f in files {
        let name = f.file_name().expect("a file name");
        if f.extension().is_none_or(|x| x != "json") {
            // The per-frame files stay beside the demos, as the simulator wrote them.
            std::fs::copy(&f, out.join(name)).expect("copy");
            continue;
        }
        let mut v: Value = serde_json::from_str(&std::fs::read_to_string(&f).expect("readable")).expect("JSON");
        originals.push(v.clone());
        for s in v["segments"].as_array_mut().expect("segments") {
            let s = s.as_object_mut().expect("segment");
            s.remove("behavior");
            s.remove("args");
        }
        std::fs::write(out.join(name), v.to_string()).expect("write");
    }
    assert_eq!(originals.len(), n as usize);
    assert!(std::fs::read_dir(&out).expect("dir").flatten().any(|e| e.file_name().to_string_lossy().ends_with(".features.jsonl")));
    (out, raw, originals)
}

/// The second check. The answers in `tests/data/propose/calvin-sim/`
/// are what a capable model would write to these prompts: the paper's
/// step-by-step reasoning, then the mechanism, from the skeleton's
/// predicates and their comments (which say what `is-visible` and the
/// geometric `is-blocking` mean, so the drawer, the slider door and a
/// lifted block get their visibility and blocking effects) and from the
/// primitive sequences. Some are wrong the way models are wrong, and the
/// loop must repair each; on the tasks these twelve demos show:
/// - front end: the paper's undeclared `is-lifted` (place_in_slider),
///   invented types `block` and `table` (push_block_right), a body with
///   its arguments left out (rotate_block_right, as in the paper's
///   listing), an answer copied from the led's that keeps its name
///   (turn_on_lightbulb), an answer in prose without the code block
///   (turn_off_lightbulb), an answer cut off mid-effect (push_into_drawer);
/// - verification: a dropped delete, the stacked block left `lifted`
///   (stack_block: the next behavior's free-gripper precondition fails, so
///   stack_block must come out as the culprit, not the behaviors that
///   fail), and the effect copied into the precondition (turn_on_led
///   requires the led not off: its own precondition fails every time).
///
/// The other tasks' answers (with their own mistakes) are there for other
/// seeds. Seed 39 is chosen because its twelve demos (drawn over the CALVIN
/// tasks and their variations) show both verification mistakes in the same
/// demos, so one regeneration round repairs them; with other draws a
/// mistake can hide behind another one's failures for a round.
#[test]
fn simulator_demos_without_behavior_names_give_back_the_shipped_library() {
    let dir = scratch_dir("propose-sim");
    let (demos, raw, originals) = stripped_sim_demos(&dir, 12, 39);
    let rules = Rule::load_dir(&repo_root().join("tests/data/propose/calvin-sim")).expect("scripted answers");
    let server = Server::start(rules).expect("a loopback port");
    let (r, rep) = propose_calvin(&dir, &demos, &server, &[]);
    eprintln!("{}", r.stdout);
    assert_eq!(r.code, 0, "{}\n{}", r.stdout, r.stderr);
    assert_eq!(rep["clean"], true, "{}", r.stdout);
    let rounds = rep["rounds"].as_array().expect("rounds");
    assert_eq!(rounds.len(), 2, "one regeneration round repairs both semantic mistakes: {}", r.stdout);
    let regen: Vec<&str> = rounds[0]["regenerate"].as_array().expect("list").iter().filter_map(Value::as_str).collect();
    assert_eq!(regen, ["stack-block", "turn-on-led"], "{}", r.stdout);
    let stats = rounds[0]["verification"].as_array().expect("stats");
    let row = |name: &str| stats.iter().find(|b| b["name"] == name).unwrap_or_else(|| panic!("{name} in {stats:?}"));
    assert_eq!(row("stack-block")["culprit"], true, "the dropped delete is blamed on its behavior");
    assert!(row("stack-block")["erroneous"] == 0, "its own preconditions hold; the failures show in later behaviors");
    assert_eq!(row("turn-on-led")["error_rate"], 1.0);
    let culprits: Vec<&str> = stats.iter().filter(|b| b["culprit"] == true).filter_map(|b| b["name"].as_str()).collect();
    assert!(culprits.iter().all(|c| ["stack-block", "turn-on-led"].contains(c)), "no innocent behavior is blamed: {culprits:?}");
    // The regeneration prompt named stack-block as the cause.
    let regenerate = server.seen().into_iter().find(|s| {
        let user = s.body["messages"][1]["content"].as_str().unwrap_or("");
        user.contains("**Current Task:** stack_block") && user.contains("**Verification Findings:**")
    });
    let user = regenerate.expect("stack_block was asked again").body["messages"][1]["content"].as_str().unwrap_or("").to_string();
    assert!(user.contains("It is the likely cause of these failures of later behaviors"), "{user}");
    assert_eq!(rounds[0]["repairs"], 6, "the six front-end mistakes, one repair each");

    // The library is the shipped one up to renaming, for every behavior the
    // demos exercise, and nothing else.
    let shipped = domain_of(&repo_root().join("domains/calvin/domain.bpddl"));
    let proposed = domain_of(&dir.join("calvin.bpddl"));
    let c: Comparison = compare(&shipped, &proposed);
    let exercised: std::collections::BTreeSet<&str> =
        originals.iter().flat_map(|d| d["segments"].as_array().into_iter().flatten()).filter_map(|s| s["behavior"].as_str()).collect();
    assert!(exercised.len() >= 12, "{exercised:?}");
    assert!(c.extra.is_empty(), "behaviors the shipped library lacks: {:?}", c.extra);
    let matched = c.matched_names();
    for b in &exercised {
        assert!(matched.contains(b), "{b} has no equivalent: {:?}", c.missing);
    }
    assert_eq!(matched.len(), exercised.len(), "{c:?}");
    // The annotations were mapped to the calls the simulator ran.
    let name_of: std::collections::BTreeMap<&str, &str> = c.matched.iter().map(|m| (m.candidate.as_str(), m.reference.as_str())).collect();
    let mapped: Vec<Value> =
        std::fs::read_to_string(dir.join("mapped.jsonl")).expect("mapped").lines().map(|l| serde_json::from_str(l).expect("JSON")).collect();
    assert_eq!(mapped.len(), originals.len());
    for (m, o) in mapped.iter().zip(&originals) {
        assert_eq!(m["id"], o["id"]);
        for (ms, os) in m["segments"].as_array().expect("segments").iter().zip(o["segments"].as_array().expect("segments")) {
            assert_eq!(name_of.get(ms["behavior"].as_str().unwrap_or("")).copied(), os["behavior"].as_str(), "{ms} against {os}");
            assert_eq!(ms["args"], os["args"]);
        }
    }
    // And they verify clean against it.
    let verify = bladec(&["verify", &path(&dir.join("calvin.bpddl")), &path(&dir.join("mapped.jsonl"))]);
    assert_eq!(verify.code, 0, "{}", verify.stdout);
    // The skeleton's predicates these behaviors never use are reported.
    let unused: Vec<&str> = rep["unused_predicates"].as_array().expect("list").iter().filter_map(Value::as_str).collect();
    assert!(["is-red", "is-blue", "is-pink"].iter().all(|p| unused.contains(p)), "{unused:?}");
    assert!(r.stdout.contains("unused predicates (declared, used by no behavior; kept, `--prune-unused` drops them): "), "{}", r.stdout);
    let check = bladec(&["check", "--format", "json", &path(&dir.join("calvin.bpddl"))]);
    let diags: Value = serde_json::from_str(&check.stdout).expect("JSON");
    let warned: Vec<String> = diags["diagnostics"]
        .as_array()
        .expect("list")
        .iter()
        .map(|d| format!("{} {}", d["code"].as_str().unwrap_or(""), d["message"].as_str().unwrap_or("")))
        .collect();
    assert_eq!(warned.len(), unused.len(), "only the unused predicates warn: {warned:?}");
    assert!(warned.iter().all(|w| w.starts_with("W0002")), "{warned:?}");
    // Asked to, the run drops them: a library that checks without a
    // diagnostic, and demos (their init atoms over those predicates gone)
    // that still verify clean against it.
    let pruned = dir.join("pruned");
    std::fs::create_dir_all(&pruned).expect("scratch");
    let (r, rep) = propose_calvin(&pruned, &demos, &server, &["--prune-unused"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert_eq!(rep["pruned_predicates"], serde_json::json!(unused));
    assert_eq!(rep["unused_predicates"], serde_json::json!([]));
    assert!(r.stdout.contains("pruned predicates (used by no behavior): is-red, is-blue, is-pink"), "{}", r.stdout);
    let check = bladec(&["check", "--format", "json", &path(&pruned.join("calvin.bpddl"))]);
    let diags: Value = serde_json::from_str(&check.stdout).expect("JSON");
    assert_eq!(diags["diagnostics"].as_array().map(Vec::len), Some(0), "{}", check.stdout);
    let text = std::fs::read_to_string(pruned.join("calvin.bpddl")).expect("library");
    assert!(!text.contains("(is-red") && !text.contains("?x is red."), "the declaration and its comment go: {text}");
    let verify = bladec(&["verify", &path(&pruned.join("calvin.bpddl")), &path(&pruned.join("mapped.jsonl"))]);
    assert_eq!(verify.code, 0, "{}{}", verify.stdout, verify.stderr);
    assert_eq!(compare(&shipped, &domain_of(&pruned.join("calvin.bpddl"))).matched.len(), matched.len());

    // The simulator's output as it wrote it, names not stripped: the names
    // the skeleton lacks are let go (and listed), the labels carry the
    // run, and it ends with the same library.
    let unstripped = dir.join("unstripped");
    std::fs::create_dir_all(&unstripped).expect("scratch");
    let (r, rep) = propose_calvin(&unstripped, &raw, &server, &[]);
    assert_eq!(r.code, 0, "{}\n{}", r.stdout, r.stderr);
    assert_eq!(names(&rep["unknown_behaviors"]), exercised.iter().map(|b| b.to_string()).collect::<Vec<_>>());
    assert!(r.stdout.contains("behaviors the demos name and the skeleton lacks, proposed from their annotations: "), "{}", r.stdout);
    assert_eq!(rep["clean"], true, "{}", r.stdout);
    assert_eq!(std::fs::read_to_string(unstripped.join("calvin.bpddl")).ok(), std::fs::read_to_string(dir.join("calvin.bpddl")).ok());
}

/// The vocabulary proposed when the skeleton has none (the paper's
/// appendix on predicate generation). The answers in
/// `tests/data/propose/predicates/` follow the paper's account of what
/// its LLM did: specific predicates beside general ones (`on-table`,
/// `in-slider` beside `on`, `in`), dropped in the review as meaning the
/// same; one made-up type (`holding ?x - block`), which the front end
/// sends back; and in the grounding step an example with an argument
/// missing (`(on red-block)`), which the problem check sends back.
#[test]
fn a_skeleton_without_predicates_gets_a_vocabulary_first() {
    let dir = scratch_dir("propose-predicates");
    let demos = dir.join("demos");
    std::fs::create_dir_all(&demos).expect("scratch");
    // A shipped demo from its fourth segment on (lift, place in the slider,
    // open and close the drawer, lift), names stripped; its init is in the
    // shipped vocabulary, which the proposed one only partly shares.
    let mut d: Value = serde_json::from_str(&std::fs::read_to_string(repo_root().join("domains/calvin/demos/task5-002.json")).expect("demo")).expect("JSON");
    let segments: Vec<Value> = d["segments"].as_array().expect("segments")[3..]
        .iter()
        .map(|s| {
            let mut s = s.clone();
            let o = s.as_object_mut().expect("segment");
            o.remove("behavior");
            o.remove("args");
            s
        })
        .collect();
    d["segments"] = Value::Array(segments);
    std::fs::write(demos.join("d.json"), d.to_string()).expect("write");
    let rules = Rule::load_dir(&repo_root().join("tests/data/propose/predicates")).expect("scripted answers");
    let server = Server::start(rules).expect("server");
    let (out, mapped) = (dir.join("calvin.bpddl"), dir.join("mapped.jsonl"));
    let (r, rep) = propose_with(&dir, &repo_root().join("tests/data/propose/predicates/skeleton.bpddl"), &demos, &server, &[]);
    assert_eq!(r.code, 0, "{}\n{}", r.stdout, r.stderr);
    let names = |v: &Value| v.as_array().expect("list").iter().filter_map(Value::as_str).map(String::from).collect::<Vec<_>>();
    let p = &rep["predicates"];
    assert_eq!(names(&p["declared"]), ["is-table", "is-block", "is-drawer", "is-slider", "holding", "is-open", "is-closed", "on", "in"]);
    assert_eq!(names(&p["removed_in_review"]), ["on-table", "in-slider", "in-drawer"]);
    assert_eq!(p["repairs"], 2, "the made-up type, then the example without its second argument");
    assert!(p["review_failure"].is_null());
    // The init atoms over the shipped vocabulary's other names (is-on,
    // is-close, is-visible, the colours, ...) are left out, the kinds kept.
    assert_eq!(rep["init_atoms_dropped"], 14);
    let purposes: Vec<String> = rep["requests"].as_array().expect("requests").iter().filter_map(|q| q["purpose"].as_str().map(String::from)).collect();
    assert_eq!(&purposes[..4], ["predicates", "predicates", "predicates review", "predicates review"]);
    let first = &server.seen()[0].body["messages"][0]["content"];
    let first = first.as_str().expect("a prompt");
    assert!(first.contains("**Task**\nYou will help the robot to write PDDL definitions for the following actions:\n1. close drawer drawer\n"), "{first}");
    assert!(first.contains("- A drawer that can be opened."), "the environment description: {first}");
    // The behaviors are written over the proposed vocabulary, and the
    // library checks without a single diagnostic.
    assert_eq!(rep["clean"], true, "{}", r.stdout);
    let check = bladec(&["check", "--format", "json", &path(&out)]);
    let diags: Value = serde_json::from_str(&check.stdout).expect("JSON");
    assert_eq!(diags["diagnostics"].as_array().map(Vec::len), Some(0), "{}", check.stdout);
    let text = std::fs::read_to_string(&out).expect("library");
    assert!(text.contains("(holding ?x - item)") && text.contains(";; The gripper holds ?x.") && !text.contains("on-table"), "{text}");
    assert!(text.contains("(:action lift-block-table") || text.contains("(:mechanism lift-block-table"), "{text}");
    assert!(r.stdout.starts_with("predicates: 9 proposed (2 repairs); the review removed on-table, in-slider, in-drawer\n"), "{}", r.stdout);
    let verify = bladec(&["verify", &path(&out), &path(&mapped)]);
    assert_eq!(verify.code, 0, "{}", verify.stdout);
}

/// A shipped demo (task2-000: the led on, the slider door left, the
/// lightbulb on, the door right, the led off and on again, a block lifted
/// and put back) annotated in sentences, as people describe play data, with
/// no init (a researcher without a vocabulary has no symbolic state) and
/// the push at the lightbulb segmented without its object.
fn sentence_demo(dir: &Path) -> PathBuf {
    let out = dir.join("demos");
    std::fs::create_dir_all(&out).expect("scratch");
    let mut d: Value = serde_json::from_str(&std::fs::read_to_string(repo_root().join("domains/calvin/demos/task2-000.json")).expect("demo")).expect("JSON");
    let sentences = [
        "turn on the led",
        "move the sliding door to the left",
        "press the button that turns on the light",
        "slide the door to the right",
        "turn off the led",
        "switch on the led",
        "pick up the blue block from the table",
        "put the blue block back down on the table",
    ];
    d.as_object_mut().expect("demo").remove("init");
    for (s, text) in d["segments"].as_array_mut().expect("segments").iter_mut().zip(sentences) {
        let o = s.as_object_mut().expect("segment");
        o.remove("behavior");
        o.remove("args");
        o.insert("language".into(), Value::from(text));
    }
    d["segments"][2]["primitives"][1]["args"] = Value::Array(vec![]);
    std::fs::write(out.join("task2-000.json"), d.to_string()).expect("write");
    out
}

/// Sentence labels that differ only in wording are one task, and an
/// argument neither the body nor the label decides is asked of the model.
/// The words group what they can ("turn on the led" and "turn off the
/// led" stay apart by their opposites); the model is asked once about the
/// rest, and its first answer ("4 and 5") is not in the form asked for,
/// so it goes back. "press the button that turns on the light" names no
/// object, its push was segmented without one and the demo states no
/// facts: the model names the lightbulb, first under another behavior's
/// name (sent back), then right.
#[test]
fn sentences_that_name_one_task_are_grouped_and_open_arguments_asked() {
    let dir = scratch_dir("propose-sentences");
    let demos = sentence_demo(&dir);
    let rules = Rule::load_dir(&repo_root().join("tests/data/propose/sentences")).expect("scripted answers");
    let server = Server::start(rules).expect("server");
    let (r, rep) = propose_calvin(&dir, &demos, &server, &[]);
    assert_eq!(r.code, 0, "{}\n{}", r.stdout, r.stderr);
    assert_eq!(rep["clean"], true, "{}", r.stdout);
    // One grouping request (and its repair) about the five sentences the
    // words could not tell apart.
    let seen = server.seen();
    let grouping: Vec<_> = seen.iter().filter(|s| s.body.to_string().contains("**Grouping Annotations:**")).collect();
    assert_eq!(grouping.len(), 2, "asked once, repaired once");
    let prompt = grouping[0].body["messages"][0]["content"].as_str().expect("prompt").to_string();
    insta::with_settings!({ snapshot_path => repo_root().join("tests/snapshots"), prepend_module_to_snapshot => false, omit_expression => true }, {
        insta::assert_snapshot!("propose-same-task-prompt", prompt);
    });
    assert_eq!(rep["grouping"], "5 descriptions asked; merged \"switch on the led\" = \"turn on the led\"");
    let tasks = rep["tasks"].as_array().expect("tasks");
    assert_eq!(tasks.len(), 7, "eight sentences, two of them one task: {tasks:?}");
    let led = tasks.iter().find(|t| t["label"] == "turn_on_led").expect("the led task");
    assert_eq!(led["grouped_by"], "model");
    assert_eq!(led["labels"], serde_json::json!({"switch on the led": 1, "turn on the led": 1}));
    assert_eq!(led["occurrences"], 2);
    let off = tasks.iter().find(|t| t["label"] == "turn_off_led").expect("kept apart");
    assert_eq!(off["grouped_by"], "words");
    // The lightbulb's argument came from the model, after one repair.
    let light = tasks.iter().find(|t| t["label"] == "press_button_that_turns_on_light").expect("the light task");
    assert_eq!(light["mapped_by"], serde_json::json!({"model": 1}), "{light}");
    let maps: Vec<&Value> =
        rep["requests"].as_array().expect("requests").iter().filter(|q| q["purpose"].as_str().is_some_and(|p| p.starts_with("map "))).collect();
    assert_eq!(maps.len(), 2, "the wrong behavior name went back once: {maps:?}");
    assert!(tasks.iter().filter(|t| t["label"] != "press_button_that_turns_on_light").all(|t| t["mapped_by"].get("model").is_none()), "{tasks:?}");
    let mapped: Value = serde_json::from_str(std::fs::read_to_string(dir.join("mapped.jsonl")).expect("mapped").lines().next().expect("a demo")).expect("JSON");
    let calls: Vec<String> = mapped["segments"]
        .as_array()
        .expect("segments")
        .iter()
        .map(|s| format!("({} {})", s["behavior"].as_str().unwrap_or(""), names(&s["args"]).join(" ")))
        .collect();
    assert_eq!(
        calls,
        [
            "(turn-on-led led)",
            "(move-slider-left slider table)",
            "(turn-on-light lightbulb)",
            "(move-slider-right slider table)",
            "(turn-off-led led)",
            "(turn-on-led led)",
            "(lift-block-table blue-block table)",
            "(place-on-table blue-block table)"
        ]
    );
}

fn names(v: &Value) -> Vec<String> {
    v.as_array().into_iter().flatten().filter_map(Value::as_str).map(String::from).collect()
}

/// What a user who mistypes the server gets: a base URL that is not one is
/// refused before anything is read, with the likely fix; a server that is
/// not there is named as the likely cause once the retries are spent.
/// Nothing is written either way.
#[test]
fn a_wrong_base_url_or_a_server_that_is_not_there_is_a_clear_error() {
    let dir = scratch_dir("propose-base-url");
    let demos = stripped_demos(&dir);
    let out = dir.join("calvin.bpddl");
    let skeleton = path(&repo_root().join("domains/calvin/skeleton.bpddl"));
    let run = |url: &str| bladec(&["propose", &skeleton, &path(&demos), "--base-url", url, "--model", "m", "--retries", "0", "-o", &path(&out)]);
    let r = run("localhost:8000/v1");
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("did you mean http://localhost:8000/v1?"), "{}", r.stderr);
    let r = bladec(&["propose", &skeleton, &path(&demos), "--base-url", "http://127.0.0.1:8000/v1", "--model", "", "-o", &path(&out)]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("--model"), "{}", r.stderr);
    let r = run("http://127.0.0.1:8000/v1/chat/completions");
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("give its API root `http://127.0.0.1:8000/v1`"), "{}", r.stderr);
    // A port nobody listens on: bound, then let go.
    let port = std::net::TcpListener::bind("127.0.0.1:0").expect("a port").local_addr().expect("addr").port();
    let r = run(&format!("http://127.0.0.1:{port}/v1"));
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("no answer after 1 attempt;") && r.stderr.contains("check that the server is up"), "{}", r.stderr);
    assert!(!out.exists());
}

/// Bad input is reported where it is, before the model is asked: a
/// skeleton with an error as `bladec check` shows it (file, line, column,
/// the hint), a malformed demo with its file; exit 1, nothing written.
#[test]
fn a_skeleton_or_demo_with_errors_is_located_before_anything_is_asked() {
    let dir = scratch_dir("propose-bad-input");
    let demos = stripped_demos(&dir);
    let out = dir.join("calvin.bpddl");
    let server = Server::start(vec![]).expect("server");
    let bad = dir.join("skeleton.bpddl");
    std::fs::write(&bad, "(define (domain x)\n  (:types block)\n  (:predicates (on ?x - blok)))\n").expect("write");
    let run = |skeleton: &Path, demos: &Path| {
        bladec(&["propose", &path(skeleton), &path(demos), "--base-url", &server.base_url(), "--model", "m", "-o", &path(&out)])
    };
    let r = run(&bad, &demos);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(r.stderr.contains(&format!("{}:3:25", path(&bad))) && r.stderr.contains("did you mean `block`?"), "{}", r.stderr);
    let broken = dir.join("broken");
    std::fs::create_dir_all(&broken).expect("scratch");
    std::fs::write(broken.join("d.json"), "{\"id\": 3").expect("write");
    let r = run(&repo_root().join("domains/calvin/skeleton.bpddl"), &broken);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(r.stderr.contains(&format!("{}:", path(&broken.join("d.json")))), "{}", r.stderr);
    assert!(server.seen().is_empty() && !out.exists());
}
