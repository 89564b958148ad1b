//! Habits that keep the code base readable, checked over every tracked
//! Rust file: each opens with a `//!` comment saying what it is for; no
//! test asserts on wall-clock time (timings belong to the bench scripts,
//! where the machine's load is reported); no test returns early, passing,
//! when the data it needs is missing (it must fail and say what is missing).
//!
//! A line may opt out of the last two rules with a `tidy: allow` comment
//! that says why.

use bladec_tests::repo_root;
use std::path::{Path, PathBuf};

/// The Rust files of the repository (not `target/`), sorted.
fn rust_files() -> Vec<PathBuf> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        let mut entries: Vec<PathBuf> = std::fs::read_dir(dir).into_iter().flatten().filter_map(|e| e.ok().map(|e| e.path())).collect();
        entries.sort();
        for p in entries {
            let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
            if p.is_dir() {
                if !matches!(name, "target" | "node_modules" | ".git") && !name.starts_with('.') {
                    walk(&p, out);
                }
            } else if name.ends_with(".rs") {
                out.push(p);
            }
        }
    }
    let mut out = Vec::new();
    walk(&repo_root(), &mut out);
    out
}

fn rel(p: &Path) -> String {
    p.strip_prefix(repo_root()).unwrap_or(p).display().to_string()
}

/// Whether the line is test code: in a file under a `tests/` folder, or
/// after a `#[cfg(test)]` in the file.
fn test_lines(path: &Path, text: &str) -> Vec<(usize, String, bool)> {
    let in_tests_dir = path.components().any(|c| c.as_os_str() == "tests");
    let mut in_test = in_tests_dir;
    text.lines()
        .enumerate()
        .map(|(i, l)| {
            if l.trim_start().starts_with("#[cfg(test)]") {
                in_test = true;
            }
            (i + 1, l.to_string(), in_test)
        })
        .collect()
}

#[test]
fn every_source_file_opens_with_a_doc_comment() {
    let files = rust_files();
    assert!(files.len() > 100, "found only {} Rust files", files.len());
    let missing: Vec<String> =
        files.iter().filter(|p| !std::fs::read_to_string(p).unwrap_or_default().trim_start().starts_with("//!")).map(|p| rel(p)).collect();
    assert!(missing.is_empty(), "these files do not open with a `//!` comment saying what they are for:\n{}", missing.join("\n"));
}

#[test]
fn no_test_asserts_on_wall_clock_time() {
    let mut found = Vec::new();
    for p in rust_files() {
        let text = std::fs::read_to_string(&p).unwrap_or_default();
        for (n, line, in_test) in test_lines(&p, &text) {
            let assertion = line.contains("assert");
            let timing = line.contains("elapsed()") || line.contains(".as_secs") || line.contains(".as_millis");
            if in_test && assertion && timing && !line.contains("tidy: allow") {
                found.push(format!("{}:{n}: {}", rel(&p), line.trim()));
            }
        }
    }
    assert!(found.is_empty(), "tests must not assert on wall-clock time (measure in bench/ instead):\n{}", found.join("\n"));
}

#[test]
fn no_test_passes_silently_when_its_data_is_missing() {
    // An early return (or a skip message) within a few lines of a lookup
    // of files or fixtures: the shape of "if the data is not there, pass".
    let lookups = ["exists()", "read_dir", "ipc_suites()", "ipc_dir()", "is_empty()", "var_os(", "is_file()", "is_dir()"];
    let mut found = Vec::new();
    for p in rust_files() {
        if rel(&p) == "tests/tests/tidy.rs" {
            continue;
        }
        let text = std::fs::read_to_string(&p).unwrap_or_default();
        let lines = test_lines(&p, &text);
        for (k, (n, line, in_test)) in lines.iter().enumerate() {
            let t = line.trim();
            let returns = t == "return;" || t.ends_with("else { return };") || t.ends_with("else { return }") || t.contains("skipping");
            if !in_test || !returns || line.contains("tidy: allow") {
                continue;
            }
            let near = &lines[k.saturating_sub(3)..=k];
            if near.iter().any(|(_, l, _)| lookups.iter().any(|w| l.contains(w))) {
                found.push(format!("{}:{n}: {t}", rel(&p)));
            }
        }
    }
    assert!(found.is_empty(), "tests that pass when their data is missing (fail and say what is missing instead):\n{}", found.join("\n"));
}
