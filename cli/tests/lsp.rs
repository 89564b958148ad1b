//! End-to-end tests of `bladec lsp`: the built binary, driven over stdio
//! with JSON-RPC, on copies of the shipped domains.

mod support;

use serde_json::{json, Value};
use std::path::Path;
use support::{at, pos, uri, workspace, Client};

/// `bladec check --format json` on the given files, in-process.
fn cli_diagnostics(files: &[&Path]) -> Vec<Value> {
    let mut args = vec!["bladec".to_string(), "check".to_string(), "--format".to_string(), "json".to_string()];
    args.extend(files.iter().map(|p| p.display().to_string()));
    let (mut out, mut err) = (Vec::new(), Vec::new());
    bladec::run(args, &mut bladec::Io::new(&mut out, &mut err, false));
    let v: Value = serde_json::from_slice(&out).expect("the JSON report");
    v["diagnostics"].as_array().cloned().unwrap_or_default()
}

/// code, message, 1-based line and column, as the CLI reports them.
fn summary_lsp(d: &Value) -> (String, String, u64, u64) {
    (
        d["code"].as_str().unwrap_or("").to_string(),
        d["message"].as_str().unwrap_or("").to_string(),
        d["range"]["start"]["line"].as_u64().unwrap_or(0) + 1,
        d["range"]["start"]["character"].as_u64().unwrap_or(0) + 1,
    )
}

fn summary_cli(d: &Value) -> (String, String, u64, u64) {
    (
        d["code"].as_str().unwrap_or("").to_string(),
        d["message"].as_str().unwrap_or("").to_string(),
        d["line"].as_u64().unwrap_or(0),
        d["column"].as_u64().unwrap_or(0),
    )
}

/// The problem files of a scene folder: `problems/` and, where a task's
/// true initial state differs from the robot's belief, `truth/` (problems
/// over the same domain, which the server indexes too).
fn problems(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut v: Vec<_> = std::fs::read_dir(dir.join("problems")).expect("problems folder").flatten().map(|e| e.path()).collect();
    v.extend(std::fs::read_dir(dir.join("truth")).into_iter().flatten().flatten().map(|e| e.path()));
    v.sort();
    v
}

#[test]
fn diagnostics_agree_with_the_cli_through_incremental_edits() {
    let dir = workspace("diagnostics", "calvin");
    let domain = dir.join("domain.bpddl");
    let mut text = std::fs::read_to_string(&domain).expect("domain");
    let u = uri(&domain);
    let mut c = Client::start(&dir);
    let initial = c.open(&u, &text);
    assert!(initial.iter().all(|d| d["severity"] != 1), "the shipped domain has no errors: {initial:?}");

    // Misspell one use of `lifted` with a one-character incremental insert.
    let p = pos(&text, "(lifted ?block)", 0, "(lifte".len());
    let diags = c.change(&u, 2, p, p, "x");
    let (line, col) = p;
    let line_text = text.lines().nth(line as usize).expect("line").to_string();
    let mut new_line = line_text.clone();
    new_line.insert(col as usize, 'x');
    text = text.replacen(&line_text, &new_line, 1);
    std::fs::write(&domain, &text).expect("write the edited copy");
    let mut files: Vec<&Path> = vec![&domain];
    let probs = problems(&dir);
    files.extend(probs.iter().map(|p| p.as_path()));
    let cli: Vec<_> = cli_diagnostics(&files).iter().filter(|d| d["file"].as_str().is_some_and(|f| f.ends_with("domain.bpddl"))).map(summary_cli).collect();
    let ours: Vec<_> = diags.iter().map(summary_lsp).collect();
    assert!(ours.iter().any(|d| d.0 == "E0101" && d.1 == "undeclared predicate `liftexd`"), "{ours:?}");
    assert_eq!(ours, cli, "the editor shows what `bladec check` prints");
    let e = diags.iter().find(|d| d["code"] == "E0101").expect("E0101");
    assert_eq!(e["source"], "bladec");
    assert_eq!(e["range"]["end"]["character"].as_u64(), Some(col as u64 + 2), "the range covers `liftexd`");

    // Undo the typo: deleting the inserted character clears the error.
    let diags = c.change(&u, 3, p, (p.0, p.1 + 1), "");
    assert!(diags.iter().all(|d| d["code"] != "E0101"), "{diags:?}");

    // Several changes in one notification apply in order: insert a line
    // with a typo above, then fix the typo on the line that moved down.
    let top = (line, 0);
    let changes = json!([
        {"range": {"start": {"line": top.0, "character": 0}, "end": {"line": top.0, "character": 0}}, "text": "      (is-blokc ?block)\n"},
        {"range": {"start": {"line": top.0 + 1, "character": col - 6}, "end": {"line": top.0 + 1, "character": col + 1}}, "text": "(is-red"}
    ]);
    c.notify("textDocument/didChange", json!({"textDocument": {"uri": u, "version": 4}, "contentChanges": changes}));
    let diags = c.diagnostics(&u);
    let errors: Vec<_> = diags.iter().filter(|d| d["severity"] == 1).map(summary_lsp).collect();
    assert_eq!(errors.len(), 1, "{errors:?}");
    assert_eq!(errors[0].1, "undeclared predicate `is-blokc`");
    assert_eq!(errors[0].2, line as u64 + 1, "on the inserted line");
    let h = c.ok("textDocument/hover", at(&u, (line + 1, col - 4)));
    assert!(h["contents"]["value"].as_str().unwrap_or("").contains("(is-red ?x - item)"), "the second change replaced `(lifted` with `(is-red`: {h}");
    c.shutdown();
}

#[test]
fn problems_link_to_their_domain_on_disk() {
    let dir = workspace("link", "calvin");
    let task = dir.join("problems").join("task1.bpddl");
    let text = std::fs::read_to_string(&task).expect("task1");
    let u = uri(&task);
    let mut c = Client::start(&dir);
    assert!(c.open(&u, &text).is_empty(), "task1 checks cleanly against the domain on disk");
    // An undeclared object in the goal is only found with the domain linked.
    let p = pos(&text, "(is-led led)", 0, 0);
    let diags = c.change(&u, 2, p, p, "(is-led lampp) ");
    let codes: Vec<&str> = diags.iter().filter_map(|d| d["code"].as_str()).collect();
    assert!(codes.contains(&"E0103"), "{diags:?}");

    // A problem naming a domain that is nowhere gets a note, not silence.
    let lonely = dir.join("lonely.pddl");
    let diags = c.open(&uri(&lonely), "(define (problem p) (:domain nowhere) (:objects a) (:init) (:goal (and)))");
    assert_eq!(diags.len(), 1, "{diags:?}");
    assert!(diags[0]["message"].as_str().unwrap_or("").contains("no domain `nowhere`"), "{diags:?}");
    c.shutdown();
}

#[test]
fn a_domain_edit_updates_its_open_problems() {
    let dir = workspace("cascade", "calvin");
    let domain = dir.join("domain.bpddl");
    let task = dir.join("problems").join("task1.bpddl");
    let dtext = std::fs::read_to_string(&domain).expect("domain");
    let ttext = std::fs::read_to_string(&task).expect("task");
    let (du, tu) = (uri(&domain), uri(&task));
    let mut c = Client::start(&dir);
    c.open(&du, &dtext);
    assert!(c.open(&tu, &ttext).is_empty());
    // Renaming the declaration of `is-led` by hand breaks the problem's uses.
    let p = pos(&dtext, "(is-led ?x - item)", 0, 1);
    c.change(&du, 2, p, (p.0, p.1 + "is-led".len() as u32), "is-diode");
    let diags = c.diagnostics(&tu);
    assert!(diags.iter().any(|d| d["message"] == "undeclared predicate `is-led`"), "{diags:?}");
    // And back: the problem is clean again.
    c.change(&du, 3, p, (p.0, p.1 + "is-diode".len() as u32), "is-led");
    assert!(c.diagnostics(&tu).is_empty());
    c.shutdown();
}

#[test]
fn closing_a_document_falls_back_to_the_disk() {
    let dir = workspace("close", "calvin");
    let domain = dir.join("domain.bpddl");
    let task = dir.join("problems").join("task1.bpddl");
    let dtext = std::fs::read_to_string(&domain).expect("domain");
    let ttext = std::fs::read_to_string(&task).expect("task");
    let (du, tu) = (uri(&domain), uri(&task));
    let mut c = Client::start(&dir);
    c.open(&du, &dtext);
    c.open(&tu, &ttext);
    let p = pos(&dtext, "(is-led ?x - item)", 0, 1);
    c.change(&du, 2, p, (p.0, p.1 + "is-led".len() as u32), "is-diode");
    assert!(!c.diagnostics(&tu).is_empty(), "the unsaved edit breaks the problem");
    // Closing the domain without saving: the problem is checked against the disk again.
    c.notify("textDocument/didClose", json!({"textDocument": {"uri": du}}));
    assert!(c.diagnostics(&du).is_empty(), "a closed document's diagnostics are cleared");
    assert!(c.diagnostics(&tu).is_empty(), "the problem is clean against the domain on disk");
    // A document that exists only in the editor leaves the workspace when closed.
    let scratch = uri(&dir.join("scratch.bpddl"));
    let copy = dtext.replace("(domain calvin)", "(domain calvin-copy)");
    c.open(&scratch, &copy);
    c.notify("textDocument/didClose", json!({"textDocument": {"uri": scratch}}));
    assert!(c.diagnostics(&scratch).is_empty());
    let r = c.request("textDocument/hover", at(&scratch, (0, 0)));
    assert!(r.get("error").is_some(), "no longer known: {r}");
    c.shutdown();
}

#[test]
fn hover_shows_signatures_kinds_docs_levels_bodies_and_types() {
    let dir = workspace("hover", "calvin");
    let domain = dir.join("domain.bpddl");
    let text = std::fs::read_to_string(&domain).expect("domain");
    let u = uri(&domain);
    let mut c = Client::start(&dir);
    c.open(&u, &text);
    let hover = |c: &mut Client, needle: &str, nth: usize, delta: usize| -> String {
        let r = c.ok("textDocument/hover", at(&u, pos(&text, needle, nth, delta)));
        r["contents"]["value"].as_str().unwrap_or("").to_string()
    };
    let h = hover(&mut c, "(is-on ?block ?table)", 0, 2);
    assert!(h.contains("(is-on ?x - item ?y - item)"), "{h}");
    assert!(h.contains("?x is on top of ?y"), "the doc comment: {h}");
    assert!(h.contains("ordinary predicate"), "{h}");
    let h = hover(&mut c, "(is-blocking ?block ?s)", 0, 2);
    assert!(h.contains("geometric predicate"), "{h}");
    let h = hover(&mut c, "lift-block-table", 0, 3);
    assert!(h.contains(":parameters (?block - item ?table - item)"), "{h}");
    assert!(h.contains("precondition levels: 1"), "{h}");
    assert!(h.contains("(then (grasp ?block ?table) (move ?block))"), "the body: {h}");
    let h = hover(&mut c, "?block - item", 0, 2);
    assert!(h.contains("?block - item"), "{h}");
    let h = hover(&mut c, "(grasp ?block ?table)", 0, 2);
    assert!(h.contains("contact primitive"), "{h}");
    let h = hover(&mut c, "- item", 1, 3);
    assert!(h.contains("item < object"), "{h}");
    // Off any name: an empty answer, not an error.
    let r = c.request("textDocument/hover", at(&u, (0, 0)));
    assert!(r.get("error").is_none() && r["result"].is_null(), "{r}");
    c.shutdown();
}

#[test]
fn definition_and_references_cross_files() {
    let dir = workspace("refs", "calvin");
    let domain = dir.join("domain.bpddl");
    let task = dir.join("problems").join("task1.bpddl");
    let dtext = std::fs::read_to_string(&domain).expect("domain");
    let ttext = std::fs::read_to_string(&task).expect("task");
    let (du, tu) = (uri(&domain), uri(&task));
    let mut c = Client::start(&dir);
    c.open(&du, &dtext);
    c.open(&tu, &ttext);
    // From a use in the problem to the declaration in the domain.
    let r = c.ok("textDocument/definition", at(&tu, pos(&ttext, "(is-lightbulb lightbulb)", 0, 3)));
    let loc = &r[0];
    assert_eq!(loc["uri"], du.as_str());
    assert_eq!(loc["range"]["start"]["line"].as_u64(), Some(pos(&dtext, "(is-lightbulb ?x - item)", 0, 1).0 as u64));
    // A variable goes to its binder.
    let r = c.ok("textDocument/definition", at(&du, pos(&dtext, "(is-on ?block ?table)", 0, 8)));
    assert_eq!(r[0]["range"]["start"]["line"].as_u64(), Some(pos(&dtext, ":parameters (?block - item ?table", 0, 0).0 as u64));
    // An object goes to its declaration in :objects.
    let r = c.ok("textDocument/definition", at(&tu, pos(&ttext, "(is-led led)", 0, 9)));
    assert_eq!(r[0]["range"]["start"]["line"].as_u64(), Some(pos(&ttext, "table drawer slider", 0, 0).0 as u64));

    // References of a predicate: declaration, domain uses and every problem's uses.
    let decl = pos(&dtext, "(is-lightbulb ?x - item)", 0, 2);
    let refs = c.ok(
        "textDocument/references",
        json!({"textDocument": {"uri": du}, "position": {"line": decl.0, "character": decl.1}, "context": {"includeDeclaration": true}}),
    );
    let refs = refs.as_array().cloned().unwrap_or_default();
    let in_domain = dtext.matches("(is-lightbulb ").count();
    let mut in_problems = 0;
    for p in problems(&dir) {
        in_problems += std::fs::read_to_string(&p).expect("problem").matches("(is-lightbulb ").count();
    }
    assert_eq!(refs.len(), in_domain + in_problems, "{refs:?}");
    assert!(refs.iter().any(|r| r["uri"] == tu.as_str()));
    let without = c.ok(
        "textDocument/references",
        json!({"textDocument": {"uri": du}, "position": {"line": decl.0, "character": decl.1}, "context": {"includeDeclaration": false}}),
    );
    assert_eq!(without.as_array().map(|a| a.len()), Some(refs.len() - 1));
    c.shutdown();
}

#[test]
fn rename_edits_every_file_and_refuses_invalid_names() {
    let dir = workspace("rename", "calvin");
    let domain = dir.join("domain.bpddl");
    let dtext = std::fs::read_to_string(&domain).expect("domain");
    let du = uri(&domain);
    let mut c = Client::start(&dir);
    c.open(&du, &dtext);
    let p = pos(&dtext, "(is-led ?x - item)", 0, 2);
    let prep = c.ok("textDocument/prepareRename", at(&du, p));
    assert_eq!(prep["start"]["character"].as_u64(), Some(p.1 as u64 - 1));
    let mut params = at(&du, p);
    params["newName"] = json!("is-diode");
    let edit = c.ok("textDocument/rename", params.clone());
    let changes = edit["changes"].as_object().cloned().unwrap_or_default();
    let n: usize = changes.values().map(|v| v.as_array().map_or(0, |a| a.len())).sum();
    let mut expected = dtext.matches("(is-led ").count();
    for p in problems(&dir) {
        expected += std::fs::read_to_string(&p).expect("problem").matches("(is-led ").count();
    }
    assert_eq!(n, expected);
    assert!(changes.len() > 1, "the problems are edited too: {:?}", changes.keys());
    assert!(changes.values().flat_map(|v| v.as_array().cloned().unwrap_or_default()).all(|e| e["newText"] == "is-diode"));

    for bad in ["two words", "?x", "9", "and", "a(b"] {
        params["newName"] = json!(bad);
        let r = c.request("textDocument/rename", params.clone());
        assert!(r.get("error").is_some(), "`{bad}` must be refused: {r}");
    }
    // Another predicate's name is taken.
    params["newName"] = json!("is-table");
    let r = c.request("textDocument/rename", params.clone());
    assert!(r["error"]["message"].as_str().unwrap_or("").contains("already exists"), "{r}");
    // Variables must stay variables.
    let v = pos(&dtext, "(is-on ?block ?table)", 0, 8);
    let mut vp = at(&du, v);
    vp["newName"] = json!("?b");
    let edit = c.ok("textDocument/rename", vp.clone());
    assert!(edit["changes"][&du].as_array().is_some_and(|a| a.len() >= 3));
    vp["newName"] = json!("b");
    assert!(c.request("textDocument/rename", vp.clone()).get("error").is_some());
    // Two variables of one behavior must not merge.
    vp["newName"] = json!("?table");
    let r = c.request("textDocument/rename", vp);
    assert!(r["error"]["message"].as_str().unwrap_or("").contains("already bound"), "{r}");
    // Primitives belong to the stdlib.
    let g = pos(&dtext, "(grasp ", 0, 2);
    assert!(c.request("textDocument/prepareRename", at(&du, g)).get("error").is_some());
    c.shutdown();
}

fn labels(items: &Value) -> Vec<String> {
    items.as_array().cloned().unwrap_or_default().iter().filter_map(|i| i["label"].as_str().map(str::to_string)).collect()
}

#[test]
fn completion_in_context() {
    let dir = workspace("complete", "calvin");
    let domain = dir.join("domain.bpddl");
    let dtext = std::fs::read_to_string(&domain).expect("domain");
    let du = uri(&domain);
    let mut c = Client::start(&dir);
    c.open(&du, &dtext);
    // Inside a precondition, after `(`: predicates (with argument placeholders) and connectives.
    let p = pos(&dtext, "(is-on ?block ?table)", 0, 1);
    let items = c.ok("textDocument/completion", at(&du, p));
    let l = labels(&items);
    assert!(l.contains(&"is-on".to_string()) && l.contains(&"not".to_string()) && !l.contains(&"grasp".to_string()), "{l:?}");
    let on = items.as_array().and_then(|a| a.iter().find(|i| i["label"] == "is-on")).cloned().unwrap_or_default();
    assert_eq!(on["textEdit"]["newText"], "is-on ${1:?x} ${2:?y}", "{on}");
    // Inside :body: primitives.
    let p = pos(&dtext, "(grasp ?block ?table)", 0, 1);
    let l = labels(&c.ok("textDocument/completion", at(&du, p)));
    assert!(l.contains(&"grasp".to_string()) && l.contains(&"move".to_string()) && !l.contains(&"is-on".to_string()), "{l:?}");
    // After `-`: types.
    let p = pos(&dtext, "?block - item", 0, "?block - ".len());
    let l = labels(&c.ok("textDocument/completion", at(&du, p)));
    assert!(l.contains(&"item".to_string()) && l.contains(&"object".to_string()), "{l:?}");
    // Arguments of an atom in a behavior: its variables.
    let p = pos(&dtext, "(is-on ?block ?table)", 0, "(is-on ".len());
    let l = labels(&c.ok("textDocument/completion", at(&du, p)));
    assert!(l.contains(&"?block".to_string()) && l.contains(&"?table".to_string()), "{l:?}");
    // A keyword in a behavior.
    let p = pos(&dtext, ":parameters (?block - item ?table", 0, 3);
    let l = labels(&c.ok("textDocument/completion", at(&du, p)));
    assert!(l.contains(&":precondition".to_string()) && l.contains(&":body".to_string()), "{l:?}");

    // In a problem's :init, objects come as arguments.
    let task = dir.join("problems").join("task1.bpddl");
    let ttext = std::fs::read_to_string(&task).expect("task");
    let tu = uri(&task);
    c.open(&tu, &ttext);
    let p = pos(&ttext, "(is-led led)", 0, "(is-led ".len());
    let l = labels(&c.ok("textDocument/completion", at(&tu, p)));
    assert!(l.contains(&"led".to_string()) && l.contains(&"red-block".to_string()), "{l:?}");
    let p = pos(&ttext, "(is-led led)", 0, 1);
    let l = labels(&c.ok("textDocument/completion", at(&tu, p)));
    assert!(l.contains(&"is-led".to_string()), "{l:?}");
    // The domain a problem names: the workspace's domains.
    let p = pos(&ttext, "(:domain calvin)", 0, "(:domain ".len());
    let l = labels(&c.ok("textDocument/completion", at(&tu, p)));
    assert_eq!(l, vec!["calvin".to_string()]);
    c.shutdown();
}

#[test]
fn formatting_is_bladec_fmt() {
    let dir = workspace("format", "boil-water");
    let path = dir.join("messy.bpddl");
    let messy = "(define (domain messy)   (:predicates (p ?x)\n\n\n (q))\n(:action a :parameters (?x) :precondition (p ?x) :effect (q)))\n";
    std::fs::write(&path, messy).expect("write");
    let u = uri(&path);
    let mut c = Client::start(&dir);
    c.open(&u, messy);
    let edits = c.ok("textDocument/formatting", json!({"textDocument": {"uri": u}, "options": {"tabSize": 2, "insertSpaces": true}}));
    let (mut out, mut err) = (Vec::new(), Vec::new());
    bladec::run(["bladec", "fmt", &path.display().to_string()], &mut bladec::Io::new(&mut out, &mut err, false));
    let expected = String::from_utf8(out).expect("utf8");
    assert_eq!(edits[0]["newText"].as_str(), Some(expected.as_str()));
    assert_ne!(expected, messy);
    // A file with syntax errors is never rewritten.
    c.change(&u, 2, (0, 0), (0, 0), ")");
    let edits = c.ok("textDocument/formatting", json!({"textDocument": {"uri": u}, "options": {"tabSize": 2, "insertSpaces": true}}));
    assert_eq!(edits, json!([]));
    c.shutdown();
}

#[test]
fn code_actions_fix_near_misses_and_declare_predicates() {
    let dir = workspace("actions", "calvin");
    let domain = dir.join("domain.bpddl");
    let text = std::fs::read_to_string(&domain).expect("domain");
    let u = uri(&domain);
    let mut c = Client::start(&dir);
    c.open(&u, &text);
    let p = pos(&text, "(is-on ?block ?table)", 0, 1);
    c.change(&u, 2, p, (p.0, p.1 + "is-on".len() as u32), "is-onn");
    let range = json!({"start": {"line": p.0, "character": p.1}, "end": {"line": p.0, "character": p.1 + 6}});
    let acts = c.ok("textDocument/codeAction", json!({"textDocument": {"uri": u}, "range": range, "context": {"diagnostics": []}}));
    let fix = acts.as_array().and_then(|a| a.iter().find(|x| x["title"].as_str().is_some_and(|t| t.contains("replace")))).cloned().expect("a replace fix");
    assert_eq!(fix["edit"]["changes"][&u][0]["newText"], "is-on");
    assert_eq!(fix["diagnostics"][0]["code"], "E0101");

    let diags = c.change(&u, 3, p, (p.0, p.1 + 6), "gripper-free-of");
    assert!(diags.iter().any(|d| d["message"] == "undeclared predicate `gripper-free-of`"), "{diags:?}");
    let range = json!({"start": {"line": p.0, "character": p.1}, "end": {"line": p.0, "character": p.1 + 3}});
    let acts = c.ok("textDocument/codeAction", json!({"textDocument": {"uri": u}, "range": range, "context": {"diagnostics": []}}));
    let decl = acts.as_array().and_then(|a| a.iter().find(|x| x["title"].as_str().is_some_and(|t| t.starts_with("declare")))).cloned().expect("a declare fix");
    let e = &decl["edit"]["changes"][&u][0];
    assert_eq!(e["newText"].as_str().map(str::trim), Some("(gripper-free-of ?x1 - item ?x2 - item)"), "{decl}");
    // Applying it makes the error go away.
    let at_line = e["range"]["start"]["line"].as_u64().unwrap_or(0) as u32;
    let at_col = e["range"]["start"]["character"].as_u64().unwrap_or(0) as u32;
    let diags = c.change(&u, 4, (at_line, at_col), (at_line, at_col), e["newText"].as_str().unwrap_or(""));
    assert!(diags.iter().all(|d| d["code"] != "E0101"), "{diags:?}");
    c.shutdown();
}

/// The first code action whose title starts with `prefix`, for the whole line `line`.
fn action(c: &mut Client, u: &str, line: u32, prefix: &str) -> Value {
    let range = json!({"start": {"line": line, "character": 0}, "end": {"line": line, "character": 200}});
    let acts = c.ok("textDocument/codeAction", json!({"textDocument": {"uri": u}, "range": range, "context": {"diagnostics": []}}));
    acts.as_array()
        .and_then(|a| a.iter().find(|x| x["title"].as_str().is_some_and(|t| t.starts_with(prefix))))
        .cloned()
        .unwrap_or_else(|| panic!("no `{prefix}` action: {acts}"))
}

#[test]
fn declaring_a_predicate_works_without_a_predicates_section_and_from_a_problem() {
    let dir = workspace("declare", "boil-water");
    let dpath = dir.join("tiny.pddl");
    let dtext = "(define (domain tiny)\n  (:requirements :strips)\n  (:action a :parameters (?x) :precondition (p ?x) :effect (and)))\n";
    let ppath = dir.join("tiny-problem.pddl");
    let ptext = "(define (problem t) (:domain tiny)\n  (:objects o)\n  (:init (q o o))\n  (:goal (and)))\n";
    std::fs::write(&dpath, dtext).expect("write");
    let (du, pu) = (uri(&dpath), uri(&ppath));
    let mut c = Client::start(&dir);
    c.open(&du, dtext);
    let a = action(&mut c, &du, 2, "declare");
    assert_eq!(a["title"], "declare predicate `(p ?x1)`");
    let e = a["edit"]["changes"][&du][0].clone();
    assert_eq!(e["newText"], "\n  (:predicates (p ?x1))");
    let (l, ch) = (e["range"]["start"]["line"].as_u64().unwrap_or(0) as u32, e["range"]["start"]["character"].as_u64().unwrap_or(0) as u32);
    let diags = c.change(&du, 2, (l, ch), (l, ch), e["newText"].as_str().unwrap_or(""));
    assert!(diags.iter().all(|d| d["code"] != "E0101"), "{diags:?}");

    // From the problem: the edit goes to the domain's file.
    let diags = c.open(&pu, ptext);
    assert!(diags.iter().any(|d| d["message"] == "undeclared predicate `q`"), "{diags:?}");
    let a = action(&mut c, &pu, 2, "declare");
    assert_eq!(a["title"], "declare predicate `(q ?x1 ?x2)`");
    let e = &a["edit"]["changes"][&du][0];
    assert_eq!(e["newText"], "\n    (q ?x1 ?x2)", "indented inside the section");
    c.shutdown();
}

#[test]
fn outline_and_semantic_tokens() {
    let dir = workspace("outline", "calvin");
    let domain = dir.join("domain.bpddl");
    let text = std::fs::read_to_string(&domain).expect("domain");
    let u = uri(&domain);
    let mut c = Client::start(&dir);
    c.open(&u, &text);
    let syms = c.ok("textDocument/documentSymbol", json!({"textDocument": {"uri": u}}));
    assert_eq!(syms[0]["name"], "calvin");
    let kids = labels(&json!(syms[0]["children"].as_array().cloned().unwrap_or_default().iter().map(|k| json!({"label": k["name"]})).collect::<Vec<_>>()));
    assert!(kids.contains(&"lift-block-table".to_string()) && kids.contains(&"is-on".to_string()) && kids.contains(&"item".to_string()), "{kids:?}");
    let toks = c.ok("textDocument/semanticTokens/full", json!({"textDocument": {"uri": u}}));
    let data: Vec<u64> = toks["data"].as_array().cloned().unwrap_or_default().iter().filter_map(|v| v.as_u64()).collect();
    assert_eq!(data.len() % 5, 0);
    // Decode and find the token at the first `lift-block-table`: a behavior (method) declaration.
    let want = pos(&text, "lift-block-table", 0, 0);
    let (mut line, mut col) = (0u64, 0u64);
    let mut found = None;
    for t in data.chunks(5) {
        if t[0] > 0 {
            line += t[0];
            col = t[1];
        } else {
            col += t[1];
        }
        if (line, col) == (want.0 as u64, want.1 as u64) {
            found = Some((t[2], t[3], t[4]));
        }
    }
    assert_eq!(found, Some(("lift-block-table".len() as u64, 3, 1)), "method, declaration");
    c.shutdown();
}

/// Every request a client may send on a document, answered.
fn ask_everything(c: &mut Client, u: &str, text: &str) {
    let n = text.len();
    let probes = [0, n / 3, n / 2, n.saturating_sub(1), n];
    for &off in &probes {
        let off = (0..=off).rev().find(|&o| text.is_char_boundary(o)).unwrap_or(0);
        let before = &text[..off];
        let p = (before.matches('\n').count() as u32, before.rsplit('\n').next().unwrap_or("").encode_utf16().count() as u32);
        for m in ["textDocument/hover", "textDocument/definition", "textDocument/completion", "textDocument/prepareRename"] {
            let r = c.request(m, at(u, p));
            assert!(r.get("result").is_some() || r.get("error").is_some(), "{m}: {r}");
        }
        let mut rp = at(u, p);
        rp["newName"] = json!("fresh-name");
        rp["context"] = json!({"includeDeclaration": true});
        for m in ["textDocument/rename", "textDocument/references"] {
            let r = c.request(m, rp.clone());
            assert!(r.get("result").is_some() || r.get("error").is_some(), "{m}: {r}");
        }
    }
    let doc = json!({"textDocument": {"uri": u}});
    for m in ["textDocument/documentSymbol", "textDocument/semanticTokens/full"] {
        c.ok(m, doc.clone());
    }
    c.ok("textDocument/formatting", json!({"textDocument": {"uri": u}, "options": {"tabSize": 2, "insertSpaces": true}}));
    let all = json!({"start": {"line": 0, "character": 0}, "end": {"line": 100000, "character": 0}});
    c.ok("textDocument/codeAction", json!({"textDocument": {"uri": u}, "range": all, "context": {"diagnostics": []}}));
}

#[test]
fn broken_documents_still_get_answers() {
    let dir = workspace("broken", "calvin");
    let domain = dir.join("domain.bpddl");
    let full = std::fs::read_to_string(&domain).expect("domain");
    let u = uri(&dir.join("scratch.bpddl"));
    let mut c = Client::start(&dir);
    c.open(&u, "");
    ask_everything(&mut c, &u, "");
    // Half-typed text: the shipped domain cut at many points, plus garbage.
    let mut version = 2;
    let cuts: Vec<usize> = (1..12).map(|k| full.len() * k / 12).collect();
    let mut current = String::new();
    for cut in cuts {
        let cut = (0..=cut).rev().find(|&o| full.is_char_boundary(o)).unwrap_or(0);
        let text = format!("{}  (?? :: ) é\t\"unterminated", &full[..cut]);
        // Replace the whole previous text with one ranged edit.
        let end_line = current.matches('\n').count() as u32;
        let end_col = current.rsplit('\n').next().unwrap_or("").encode_utf16().count() as u32;
        let diags = c.change(&u, version, (0, 0), (end_line, end_col), &text);
        assert!(diags.iter().any(|d| d["severity"] == 1), "a cut document has errors");
        current = text;
        version += 1;
        ask_everything(&mut c, &u, &current);
    }
    // Edits with ranges beyond the end are clamped, not fatal.
    c.change(&u, version, (9999, 5), (10000, 0), ")");
    let r = c.ok("textDocument/documentSymbol", json!({"textDocument": {"uri": u}}));
    assert!(r.is_array());
    // Requests on unknown documents and unknown methods get errors.
    let r = c.request("textDocument/hover", at("file:///nowhere.bpddl", (0, 0)));
    assert!(r.get("error").is_some());
    let r = c.request("bladec/unknown", json!({}));
    assert_eq!(r["error"]["code"], -32601);
    c.shutdown();
}

#[test]
fn a_panic_in_one_request_is_caught() {
    let dir = workspace("panic", "calvin");
    let domain = dir.join("domain.bpddl");
    let text = std::fs::read_to_string(&domain).expect("domain");
    let u = uri(&domain);
    let mut c = Client::start_with(&dir, &[("BLADEC_LSP_ALLOW_CRASH", "1")]);
    c.open(&u, &text);
    let r = c.request("bladec/crash", json!({}));
    assert!(r["error"]["message"].as_str().unwrap_or("").contains("internal error in `bladec/crash`"), "{r}");
    assert!(c.notifications.iter().any(|n| n["method"] == "window/logMessage" && n["params"]["type"] == 1), "the panic is logged");
    // The session goes on.
    let h = c.ok("textDocument/hover", at(&u, pos(&text, "(is-on ?block ?table)", 0, 2)));
    assert!(h["contents"]["value"].as_str().unwrap_or("").contains("is-on"));
    c.shutdown();
}

#[test]
fn requests_before_initialize_are_refused_and_exit_ends_the_process() {
    use std::io::Write;
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_bladec"))
        .arg("lsp")
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .expect("spawn");
    let mut stdin = child.stdin.take().expect("stdin");
    for body in [r#"{"jsonrpc":"2.0","id":1,"method":"textDocument/hover","params":{}}"#, r#"{"jsonrpc":"2.0","method":"exit"}"#] {
        write!(stdin, "Content-Length: {}\r\n\r\n{}", body.len(), body).expect("write");
    }
    drop(stdin);
    let out = child.wait_with_output().expect("wait");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("-32002"), "ServerNotInitialized: {text}");
    assert_eq!(out.status.code(), Some(1), "`exit` without `shutdown` exits 1, as the protocol says");
}
