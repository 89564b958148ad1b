//! `bladec propose` end to end against a scripted OpenAI-compatible server
//! on loopback (`bladec_propose::scripted`): the paper's CALVIN listing as
//! an LLM would answer it is repaired into a library that checks and
//! verifies clean against the shipped demos with their names stripped.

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

#[test]
fn the_papers_calvin_listing_is_repaired_into_a_library_that_verifies_clean() {
    let dir = scratch_dir("propose-listing");
    let demos = stripped_demos(&dir);
    let rules = Rule::load_dir(&repo_root().join("tests/data/propose/calvin-listing")).expect("scripted answers");
    let server = Server::start(rules).expect("a loopback port");
    let (out, report, mapped) = (dir.join("calvin.bpddl"), dir.join("report.json"), dir.join("mapped.jsonl"));
    let skeleton = path(&repo_root().join("domains/calvin/skeleton.bpddl"));
    let env = path(&repo_root().join("domains/calvin/prompts/environment.md"));
    let r = bladec(&[
        "propose",
        &skeleton,
        &path(&demos),
        "--environment",
        &env,
        "--base-url",
        &server.base_url(),
        "--model",
        "scripted",
        "-o",
        &path(&out),
        "--report",
        &path(&report),
        "--demos-out",
        &path(&mapped),
    ]);
    assert_eq!(r.code, 0, "{}\n{}", r.stdout, r.stderr);
    let rep: Value = serde_json::from_str(&std::fs::read_to_string(&report).expect("report")).expect("JSON");
    eprintln!("cost: {} rounds, totals {}", rep["rounds"].as_array().map_or(0, Vec::len), rep["totals"]);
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
