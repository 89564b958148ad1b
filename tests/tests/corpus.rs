//! The real inputs: every IPC benchmark domain and problem must check
//! without errors, every shipped BLADE domain and problem without even a
//! warning, the paper's CALVIN listing must get exactly a reviewer's
//! findings, and `bladec fmt` must preserve the IR of all of them.

use bladec_compiler::fmt::{format_source, FormatOptions};
use bladec_tests::{bladec, ipc_suites, ir_without_spans, repo_root, shipped_domains};
use std::path::Path;

fn args<'a>(domain: &'a Path, problems: &'a [std::path::PathBuf]) -> Vec<String> {
    std::iter::once(domain).chain(problems.iter().map(|p| p.as_path())).map(|p| p.display().to_string()).collect()
}

#[test]
fn every_ipc_domain_and_problem_checks_without_errors() {
    let suites = ipc_suites();
    assert!(suites.len() >= 12, "IPC benchmarks not found at {}", bladec_tests::ipc_dir().display());
    for (domain, problems) in &suites {
        assert!(!problems.is_empty(), "{} has no problems", domain.display());
        let files = args(domain, problems);
        let mut argv = vec!["check", "--color", "never"];
        argv.extend(files.iter().map(String::as_str));
        let run = bladec(&argv);
        assert_eq!(run.code, 0, "{}:\n{}", domain.display(), run.stderr);
    }
}

#[test]
fn shipped_domains_check_clean_even_with_deny_warnings() {
    let shipped = shipped_domains();
    let names: Vec<String> =
        shipped.iter().map(|(d, p)| format!("{}:{}", d.parent().and_then(|x| x.file_name()).and_then(|x| x.to_str()).unwrap_or(""), p.len())).collect();
    assert_eq!(names, ["boil-water:3", "calvin:13", "make-tea:4"]);
    for (domain, problems) in &shipped {
        let files = args(domain, problems);
        let mut argv = vec!["check", "--color", "never", "--deny-warnings"];
        argv.extend(files.iter().map(String::as_str));
        let run = bladec(&argv);
        assert_eq!(run.code, 0, "{}:\n{}", domain.display(), run.stderr);
        assert!(run.stderr.starts_with("ok: "), "{}", run.stderr);
    }
}

#[test]
fn calvin_listing_as_published_gets_a_reviewers_findings() {
    let rel = "tests/data/calvin-listing.bpddl";
    let run = bladec(&["check", "--format", "json", rel]);
    assert_eq!(run.code, 1);
    let doc: serde_json::Value = serde_json::from_str(&run.stdout).expect("json");
    let diags = doc["diagnostics"].as_array().expect("array");
    let count = |code: &str| diags.iter().filter(|d| d["code"] == code).count();
    // `is-lifted` is used ten times but only `lifted` is declared.
    assert_eq!(count("E0101"), 10);
    for d in diags.iter().filter(|d| d["code"] == "E0101") {
        assert_eq!(d["message"], "undeclared predicate `is-lifted`");
        assert_eq!(d["suggestion"]["replacement"], "lifted");
    }
    // rotate_block_left and move_slider_left/right leave grasp/place arguments out.
    assert_eq!(count("W0003"), 6);
    // The colour predicates of the prompt are for goals; no behavior uses them.
    assert_eq!(count("W0002"), 3);
    assert_eq!(diags.len(), 19, "nothing else is flagged: {diags:#?}");
    let human = bladec(&["check", "--color", "never", rel]);
    insta::with_settings!({ snapshot_path => repo_root().join("tests/snapshots"), prepend_module_to_snapshot => false, omit_expression => true }, {
        insta::assert_snapshot!("calvin-listing", human.stderr);
    });
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).expect("readable")
}

fn assert_fmt_preserves_ir(domain: &Path, problems: &[std::path::PathBuf]) {
    let opts = FormatOptions::default();
    let d = read(domain);
    let ps: Vec<String> = problems.iter().map(|p| read(p)).collect();
    let fd = format_source(&d, &opts).expect("formats");
    let fps: Vec<String> = ps.iter().map(|p| format_source(p, &opts).expect("formats")).collect();
    assert_eq!(format_source(&fd, &opts).expect("formats"), fd, "fmt is not idempotent on {}", domain.display());
    let (before, errors) = ir_without_spans(&d, &ps.iter().map(String::as_str).collect::<Vec<_>>());
    let (after, _) = ir_without_spans(&fd, &fps.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(errors, 0, "{}", domain.display());
    assert!(before == after, "fmt changed the IR of {}", domain.display());
}

#[test]
fn fmt_preserves_the_ir_of_every_ipc_and_shipped_file() {
    for (domain, problems) in ipc_suites().iter().chain(shipped_domains().iter()) {
        assert_fmt_preserves_ir(domain, problems);
    }
}

#[test]
fn shipped_files_are_formatted() {
    for (domain, problems) in shipped_domains() {
        let files = args(&domain, &problems);
        let mut argv = vec!["fmt", "--check"];
        argv.extend(files.iter().map(String::as_str));
        let run = bladec(&argv);
        assert_eq!(run.code, 0, "run `bladec fmt --write` on them:\n{}", run.stderr);
    }
    let stdlib = repo_root().join("stdlib/contact.bpddl");
    assert_eq!(bladec(&["fmt", "--check", &stdlib.display().to_string()]).code, 0);
}
