//! Snapshot tests of rendered diagnostics, one case file per diagnostic
//! path under `tests/cases/diagnostics/`. Each file starts with a line
//! `; expect: CODE...` listing exactly the codes the check must produce
//! (a code repeated as often as it must occur); the rendered output is
//! compared with the snapshot in `tests/snapshots/`.
//!
//! Regenerate snapshots with `INSTA_UPDATE=always cargo test -p bladec-tests --test diagnostics`.

use bladec_tests::{bladec, repo_root};

fn expected_codes(text: &str) -> Vec<String> {
    let mut codes: Vec<String> = text
        .lines()
        .take_while(|l| l.starts_with(';'))
        .filter_map(|l| l.strip_prefix("; expect:"))
        .flat_map(|l| l.split_whitespace().map(str::to_string))
        .collect();
    codes.sort();
    codes
}

#[test]
fn diagnostic_cases() {
    let dir = repo_root().join("tests/cases/diagnostics");
    let mut cases: Vec<_> = std::fs::read_dir(&dir)
        .expect("case directory exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "bpddl"))
        .collect();
    cases.sort();
    assert!(cases.len() >= 40, "expected at least 40 diagnostic cases, found {}", cases.len());
    let mut failures = Vec::new();
    for path in &cases {
        let name = path.file_stem().and_then(|s| s.to_str()).unwrap_or("case").to_string();
        let rel = format!("tests/cases/diagnostics/{name}.bpddl");
        let text = std::fs::read_to_string(path).expect("readable case");
        let want = expected_codes(&text);
        assert!(!want.is_empty(), "{rel}: first line must be `; expect: CODE...`");
        let json = bladec(&["check", "--format", "json", &rel]);
        let doc: serde_json::Value = serde_json::from_str(&json.stdout).expect("json output");
        let mut got: Vec<String> = doc["diagnostics"].as_array().expect("array").iter().map(|d| d["code"].as_str().unwrap_or("").to_string()).collect();
        got.sort();
        if got != want {
            failures.push(format!("{rel}: expected codes {want:?}, got {got:?}"));
        }
        let has_error = want.iter().any(|c| c.starts_with('E'));
        if json.code != if has_error { 1 } else { 0 } {
            failures.push(format!("{rel}: exit code {} (errors expected: {has_error})", json.code));
        }
        let human = bladec(&["check", "--color", "never", &rel]);
        // Every case is compared, and all that differ are reported together
        // (insta prints each diff and stops at its first one otherwise).
        let compared = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            insta::with_settings!({ snapshot_path => repo_root().join("tests/snapshots"), prepend_module_to_snapshot => false, omit_expression => true }, {
                insta::assert_snapshot!(name.clone(), human.stderr);
            });
        }));
        if compared.is_err() {
            failures.push(format!("{rel}: the rendering differs from tests/snapshots/{name}.snap (diff above)"));
        }
    }
    assert!(failures.is_empty(), "{} failing case(s):\n{}", failures.len(), failures.join("\n"));
}
