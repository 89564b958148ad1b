//! Demo-verification findings in the editor: `bladec lsp` over JSON-RPC on
//! copies of the CALVIN domain with its demos, checked against what
//! `bladec verify` reports for the same files.

mod support;

use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::path::Path;
use support::{at, pos, uri, workspace, Client};

/// `bladec verify --format json DOMAIN DEMOS`, in-process: per behavior
/// that occurs or is blamed, (erroneous, occurrences, regenerate or likely
/// cause: what the editor warns about).
fn cli_verify(domain: &Path, demos: &Path) -> BTreeMap<String, (u64, u64, bool)> {
    let args: Vec<String> = ["bladec", "verify", "--format", "json", "--keep-going"]
        .iter()
        .map(|s| s.to_string())
        .chain([domain.display().to_string(), demos.display().to_string()])
        .collect();
    let (mut out, mut err) = (Vec::new(), Vec::new());
    bladec::run(args, &mut bladec::Io::new(&mut out, &mut err, false));
    let v: Value = serde_json::from_slice(&out).unwrap_or_else(|e| panic!("verify's JSON ({e}): {}", String::from_utf8_lossy(&err)));
    v["behaviors"]
        .as_array()
        .cloned()
        .unwrap_or_default()
        .iter()
        .filter(|b| b["occurrences"].as_u64() > Some(0) || b["culprit"] == true)
        .map(|b| {
            let warn = b["regenerate"] == true || b["culprit"] == true;
            (b["name"].as_str().unwrap_or("").to_string(), (b["erroneous"].as_u64().unwrap_or(0), b["occurrences"].as_u64().unwrap_or(0), warn))
        })
        .collect()
}

fn is_demo(d: &Value) -> bool {
    d["code"] == "W0100" || d["code"] == "W0101"
}

/// The same table read back from the editor's demo diagnostics
/// ("`name` ...: error rate R (E of O occurrences ...").
fn lsp_verify(diags: &[Value]) -> BTreeMap<String, (u64, u64, bool)> {
    diags
        .iter()
        .filter(|d| is_demo(d))
        .map(|d| {
            let m = d["message"].as_str().unwrap_or("");
            let name = m.split('`').nth(1).unwrap_or("").to_string();
            let counts = m.split(" (").nth(1).unwrap_or("");
            let mut words = counts.split(' ');
            let e = words.next().and_then(|w| w.parse().ok()).unwrap_or(u64::MAX);
            let o = words.nth(1).and_then(|w| w.parse().ok()).unwrap_or(u64::MAX);
            let regenerate = d["code"] == "W0100";
            let expected = if regenerate {
                2
            } else if e > 0 {
                3
            } else {
                4
            };
            assert_eq!(d["severity"], expected, "warning to regenerate, information for some errors, hint for none: {d}");
            (name, (e, o, regenerate))
        })
        .collect()
}

/// Waits until every message the server sent before answering a request
/// has arrived, and returns the log lines among them.
fn logs(c: &mut Client, u: &str) -> Vec<String> {
    c.ok("textDocument/documentSymbol", json!({"textDocument": {"uri": u}}));
    let (logs, rest): (Vec<Value>, Vec<Value>) = std::mem::take(&mut c.notifications).into_iter().partition(|m| m["method"] == "window/logMessage");
    c.notifications = rest;
    logs.iter().filter_map(|m| m["params"]["message"].as_str().map(str::to_string)).collect()
}

#[test]
fn findings_agree_with_verify_and_follow_edits() {
    let dir = workspace("demo-findings", "calvin");
    let domain = dir.join("domain.bpddl");
    let demos = dir.join("demos");
    let text = std::fs::read_to_string(&domain).expect("domain");
    let u = uri(&domain);
    let mut c = Client::start(&dir);
    let diags = c.open(&u, &text);
    let expected = cli_verify(&domain, &demos);
    assert!(expected.len() > 10, "{expected:?}");
    assert_eq!(lsp_verify(&diags), expected, "one diagnostic per behavior the demos exercise, with verify's numbers");
    let d = diags
        .iter()
        .find(|d| d["message"].as_str().is_some_and(|m| m.starts_with("`open-drawer` agrees with the demos: error rate 0.000")))
        .expect("open-drawer's finding");
    let p = pos(&text, "(:behavior open-drawer", 0, "(:behavior ".len());
    assert_eq!(
        (d["range"]["start"]["line"].as_u64(), d["range"]["start"]["character"].as_u64()),
        (Some(p.0 as u64), Some(p.1 as u64)),
        "on the behavior's name"
    );

    let h = c.ok("textDocument/hover", at(&u, p));
    assert!(
        h["contents"]["value"]
            .as_str()
            .is_some_and(|v| v.ends_with(&format!("demos: error rate 0.000 (0 of {} occurrences erroneous)", expected["open-drawer"].1))),
        "the hover of a behavior says how it fares: {h}"
    );

    // Require the drawer not closed: every demo that opens a closed drawer contradicts.
    let lit = pos(&text, "(is-close ?drawer)", 0, 0);
    let diags = c.change(&u, 2, lit, (lit.0, lit.1 + "(is-close ?drawer)".len() as u32), "(not (is-close ?drawer))");
    let edited = text.replacen("(is-close ?drawer)", "(not (is-close ?drawer))", 1);
    std::fs::write(&domain, &edited).expect("write the edited copy");
    let expected = cli_verify(&domain, &demos);
    assert!(expected["open-drawer"].2, "verify regenerates open-drawer: {expected:?}");
    assert_eq!(lsp_verify(&diags), expected, "the same numbers after the edit");
    let w = diags.iter().find(|d| d["code"] == "W0100").expect("a warning to regenerate");
    let m = w["message"].as_str().unwrap_or("");
    assert!(m.starts_with("`open-drawer` disagrees with the demos: error rate "), "{m}");
    assert!(m.contains("needs (not (is-close drawer)), but (is-close drawer) is true"), "the first contradicting literal: {m}");
    let related = w["relatedInformation"].as_array().cloned().unwrap_or_default();
    let in_demo =
        related.iter().find(|r| r["location"]["uri"].as_str().is_some_and(|x| x.contains("/demos/") && x.ends_with(".json"))).expect("a link to the demo");
    let rm = in_demo["message"].as_str().unwrap_or("");
    assert!(rm.contains("(not (is-close drawer)): expected false, found true"), "{rm}");
    // The link points at the segment of the demo that runs open-drawer.
    let file = in_demo["location"]["uri"].as_str().unwrap_or("").trim_start_matches("file://").to_string();
    let demo_text = std::fs::read_to_string(&file).expect("the linked demo");
    let line = in_demo["location"]["range"]["start"]["line"].as_u64().unwrap_or(0) as usize;
    assert!(demo_text.lines().nth(line).is_some_and(|l| l.contains("\"behavior\": \"open-drawer\"")), "line {line} of {file}");
    let in_domain = related.iter().find(|r| r["location"]["uri"] == u.as_str()).expect("a link to the literal");
    assert_eq!(in_domain["location"]["range"]["start"]["line"].as_u64(), Some(lit.0 as u64));

    // Undo: the warning goes, open-drawer agrees again.
    let diags = c.change(&u, 3, lit, (lit.0, lit.1 + "(not (is-close ?drawer))".len() as u32), "(is-close ?drawer)");
    assert!(diags.iter().all(|d| d["code"] != "W0100"), "{diags:?}");
    assert!(diags.iter().any(|d| d["message"].as_str().is_some_and(|m| m.starts_with("`open-drawer` agrees"))));

    // While the domain has errors it is not verified (as `bladec verify` refuses it).
    let typo = pos(&text, "(is-drawer ?drawer)", 0, 1);
    let diags = c.change(&u, 4, typo, typo, "x");
    assert!(diags.iter().any(|d| d["code"] == "E0101") && !diags.iter().any(is_demo), "{diags:?}");
    c.shutdown();
}

#[test]
fn bad_demos_and_settings_are_reported_and_demos_can_live_elsewhere() {
    let dir = workspace("demo-settings", "calvin");
    let domain = dir.join("domain.bpddl");
    let text = std::fs::read_to_string(&domain).expect("domain");
    let u = uri(&domain);
    // A demo that is not JSON, and one naming a behavior the domain lacks.
    std::fs::write(dir.join("demos").join("broken.json"), "{\"id\": \"broken\", \"frames\": ").expect("write");
    std::fs::write(dir.join("demos").join("alien.json"), r#"{"id":"alien","frames":2,"segments":[{"behavior":"fly-away","args":[],"start":0,"end":1}]}"#)
        .expect("write");
    let mut c = Client::start(&dir);
    let diags = c.open(&u, &text);
    assert_eq!(lsp_verify(&diags), cli_verify(&domain, &dir.join("demos")), "the other demos are verified as `verify --keep-going` does");
    let l = logs(&mut c, &u);
    assert_eq!(l.iter().filter(|m| m.contains("broken.json")).count(), 1, "{l:?}");
    assert!(l.iter().any(|m| m.contains("alien.json") && m.contains("no behavior `fly-away`")), "{l:?}");
    // An edit re-verifies, but the same problems are not logged again.
    let p = pos(&text, "(is-drawer ?drawer)", 0, 0);
    c.change(&u, 2, p, p, " ");
    assert!(logs(&mut c, &u).iter().all(|m| !m.contains("broken.json") && !m.contains("alien.json")));

    // A bladec.toml with mistakes: diagnostics on it; the domain keeps its demos/ folder.
    let toml = dir.join("bladec.toml");
    let tu = uri(&toml);
    std::fs::write(&toml, "demos = \"nowhere\"\nthreshold = 3\ncolour = \"red\"\n").expect("write");
    c.notify("workspace/didChangeWatchedFiles", json!({"changes": [{"uri": tu, "type": 1}]}));
    let t = c.diagnostics(&tu);
    let messages: Vec<&str> = t.iter().filter_map(|d| d["message"].as_str()).collect();
    assert_eq!(t.len(), 3, "{messages:?}");
    assert!(
        messages[0].contains("`nowhere` does not exist") && messages[1].contains("not 3") && messages[2].contains("unknown setting `colour`"),
        "{messages:?}"
    );
    assert_eq!((t[0]["range"]["start"]["line"].as_u64(), t[1]["range"]["start"]["line"].as_u64()), (Some(0), Some(1)));

    // Demos elsewhere, in one JSONL file, with a lower threshold.
    let other = dir.join("recorded");
    std::fs::create_dir_all(&other).expect("mkdir");
    let mut jsonl = String::new();
    for id in ["task1-000", "task2-001", "task5-003"] {
        let v: Value = serde_json::from_str(&std::fs::read_to_string(dir.join("demos").join(format!("{id}.json"))).expect("demo")).expect("json");
        jsonl.push_str(&format!("{v}\n"));
    }
    std::fs::write(other.join("more.jsonl"), &jsonl).expect("write");
    std::fs::write(&toml, "demos = \"recorded\"\nthreshold = 0.1\n").expect("write");
    c.notify("workspace/didChangeWatchedFiles", json!({"changes": [{"uri": tu, "type": 2}]}));
    assert!(c.diagnostics(&tu).is_empty(), "the fixed settings clear their diagnostics");
    let diags = c.diagnostics(&u);
    assert_eq!(lsp_verify(&diags), cli_verify(&domain, &other));
    assert!(diags.iter().filter(|d| is_demo(d)).all(|d| d["message"].as_str().is_some_and(|m| m.contains("threshold 0.1"))));

    // A contradiction found in the JSONL file links to the line of its record.
    let lit = pos(&text, "(is-close ?drawer)", 0, 0);
    let diags = c.change(&u, 3, lit, (lit.0, lit.1 + "(is-close ?drawer)".len() as u32), "(not (is-close ?drawer))");
    let w = diags.iter().find(|d| d["code"] == "W0100").expect("open-drawer to regenerate");
    let link = w["relatedInformation"]
        .as_array()
        .and_then(|r| r.iter().find(|r| r["location"]["uri"].as_str().is_some_and(|x| x.ends_with("more.jsonl"))))
        .cloned()
        .expect("a link into more.jsonl");
    assert!(link["message"].as_str().is_some_and(|m| m.starts_with("task1-000 (more.jsonl:1) segment 4")), "{link}");
    assert_eq!(link["location"]["range"]["start"]["line"].as_u64(), Some(0));
    // Deleting the settings clears what was shown on them.
    std::fs::write(&toml, "threshold = 7\n").expect("write");
    c.notify("workspace/didChangeWatchedFiles", json!({"changes": [{"uri": tu, "type": 2}]}));
    assert_eq!(c.diagnostics(&tu).len(), 1);
    std::fs::remove_file(&toml).expect("remove");
    c.notify("workspace/didChangeWatchedFiles", json!({"changes": [{"uri": tu, "type": 3}]}));
    assert!(c.diagnostics(&tu).is_empty());
    std::fs::write(&domain, text.replacen("(is-close ?drawer)", "(not (is-close ?drawer))", 1)).expect("save the editor's text");
    assert_eq!(lsp_verify(&c.diagnostics(&u)), cli_verify(&domain, &dir.join("demos")), "back to the demos/ folder");
    let h = c.ok("textDocument/hover", at(&u, (lit.0, lit.1 + "(not (is-".len() as u32)));
    assert!(h["contents"]["value"].as_str().is_some_and(|v| v.contains("is-close")), "other requests answer as before: {h}");
    c.shutdown();
}

#[test]
fn new_demos_are_read_on_save_and_the_client_is_asked_to_watch_them() {
    let dir = workspace("demo-save", "calvin");
    let domain = dir.join("domain.bpddl");
    let demos = dir.join("demos");
    let text = std::fs::read_to_string(&domain).expect("domain");
    let u = uri(&domain);
    let caps = json!({"workspace": {"didChangeWatchedFiles": {"dynamicRegistration": true}}});
    let mut c = Client::start_full(&dir, &[], caps);
    let before = lsp_verify(&c.open(&u, &text));
    let reg = c.notifications.iter().find(|m| m["method"] == "client/registerCapability").cloned().expect("the server asks the client to watch files");
    let globs = reg["params"]["registrations"][0]["registerOptions"]["watchers"].to_string();
    assert!(globs.contains("jsonl") && globs.contains("bladec.toml"), "{reg}");

    // A demo recorded meanwhile, whose drawer is not closed when it is opened.
    let recorded = std::fs::read_to_string(demos.join("task1-000.json")).expect("demo");
    assert!(recorded.contains("\"(is-close drawer)\""));
    let odd = recorded.replace("\"task1-000\"", "\"odd\"").replace("\"(is-close drawer)\"", "\"(not (is-close drawer))\"");
    std::fs::write(demos.join("z-odd.json"), odd).expect("write");
    let p = pos(&text, "(is-drawer ?drawer)", 0, 0);
    let unchanged = lsp_verify(&c.change(&u, 2, p, p, " "));
    assert_eq!(unchanged, before, "typing does not read the demo folder");
    c.notify("textDocument/didSave", json!({"textDocument": {"uri": u}}));
    let diags = c.diagnostics(&u);
    let after = lsp_verify(&diags);
    assert_eq!(after, cli_verify(&domain, &demos));
    assert_eq!(after["open-drawer"], (1, before["open-drawer"].1 + 1, false), "one more occurrence, erroneous, below the threshold");
    let d = diags.iter().find(|d| d["message"].as_str().is_some_and(|m| m.starts_with("`open-drawer`: error rate 0.125"))).expect("open-drawer's rate");
    assert_eq!(d["severity"], 3, "information below the threshold");
    assert!(d["message"].as_str().is_some_and(|m| m.contains("needs (is-close drawer), but (is-close drawer) is false, set by the demo's init")), "{d}");
    c.shutdown();
}

#[test]
fn a_behavior_that_breaks_others_is_shown_as_their_likely_cause() {
    // place-in-slider loses `(not (lifted ?block))`: it never fails a check
    // itself, but every later behavior that needs an empty gripper does.
    let dir = workspace("demo-culprits", "calvin");
    let domain = dir.join("domain.bpddl");
    let text = std::fs::read_to_string(&domain).expect("domain");
    let u = uri(&domain);
    let mut c = Client::start(&dir);
    c.open(&u, &text);
    let from = "(and (is-in ?block ?slider) (not (lifted ?block)))";
    let start = pos(&text, from, 0, 0);
    let diags = c.change(&u, 2, start, (start.0, start.1 + from.len() as u32), "(is-in ?block ?slider)");
    std::fs::write(&domain, text.replacen(from, "(is-in ?block ?slider)", 1)).expect("write the edited copy");
    assert_eq!(lsp_verify(&diags), cli_verify(&domain, &dir.join("demos")), "the editor warns where verify regenerates or blames");
    let w = diags.iter().find(|d| d["message"].as_str().is_some_and(|m| m.starts_with("`place-in-slider`"))).expect("place-in-slider's diagnostic");
    assert_eq!((w["code"].as_str(), w["severity"].as_u64()), (Some("W0100"), Some(2)), "{w}");
    let m = w["message"].as_str().unwrap_or("");
    assert!(m.contains("(0 of "), "it fails no check itself: {m}");
    assert!(m.contains("likely cause of findings in other behaviors") && m.contains("missing delete `(not (lifted "), "{m}");
    // The related links point at the placing segments in the demos.
    let related = w["relatedInformation"].as_array().cloned().unwrap_or_default();
    let link = related.iter().find(|r| r["message"].as_str().is_some_and(|x| x.contains("it shows at segment"))).expect("a link to a blamed segment");
    let file = link["location"]["uri"].as_str().unwrap_or("").trim_start_matches("file://").to_string();
    let line = link["location"]["range"]["start"]["line"].as_u64().unwrap_or(0) as usize;
    let demo_text = std::fs::read_to_string(&file).expect("the linked demo");
    assert!(demo_text.lines().nth(line).is_some_and(|l| l.contains("\"behavior\": \"place-in-slider\"")), "line {line} of {file}");
    // The innocent behaviors' own findings name the cause too.
    let innocent =
        diags.iter().find(|d| d["code"] == "W0100" && !d["message"].as_str().unwrap_or("").starts_with("`place-in-slider`")).expect("a flagged innocent");
    let links = innocent["relatedInformation"].as_array().cloned().unwrap_or_default();
    assert!(links.iter().any(|r| r["message"].as_str().is_some_and(|x| x.contains("likely cause: segment") && x.contains("(place-in-slider)"))), "{innocent}");
    c.shutdown();
}
