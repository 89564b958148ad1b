//! `bladec lsp` beyond one document: definitions of the built-in contact
//! primitives (a real file the editor can open) and `workspace/symbol`
//! over open and on-disk files.

mod support;

use serde_json::{json, Value};
use std::path::Path;
use support::{at, pos, uri, workspace, Client};

const STDLIB: &str = include_str!("../../stdlib/contact.bpddl");

fn path_of(u: &Value) -> String {
    u.as_str().unwrap_or("").trim_start_matches("file://").to_string()
}

fn line_of(file: &str, range: &Value) -> String {
    let text = std::fs::read_to_string(file).unwrap_or_else(|e| panic!("{file}: {e}"));
    text.lines().nth(range["start"]["line"].as_u64().unwrap_or(0) as usize).unwrap_or("").to_string()
}

#[test]
fn primitives_in_a_body_go_to_the_stdlib_and_hover() {
    let dir = workspace("stdlib-def", "calvin");
    let domain = dir.join("domain.bpddl");
    let text = std::fs::read_to_string(&domain).expect("domain");
    let u = uri(&domain);
    let mut c = Client::start(&dir);
    c.open(&u, &text);
    let p = pos(&text, ":body (then (grasp ?block", 0, ":body (then (gr".len());
    let defs = c.ok("textDocument/definition", at(&u, p));
    let defs = defs.as_array().cloned().unwrap_or_default();
    assert_eq!(defs.len(), 1, "{defs:?}");
    let file = path_of(&defs[0]["uri"]);
    assert_eq!(std::fs::read_to_string(&file).expect("the file exists"), STDLIB, "{file} holds the embedded library");
    assert!(line_of(&file, &defs[0]["range"]).contains("(:primitive grasp "), "{defs:?}");
    assert_eq!(
        defs[0]["range"]["end"]["character"].as_u64().unwrap_or(0) - defs[0]["range"]["start"]["character"].as_u64().unwrap_or(0),
        5,
        "the range is the name"
    );
    let h = c.ok("textDocument/hover", at(&u, p));
    let v = h["contents"]["value"].as_str().unwrap_or("");
    assert!(v.contains("(grasp ?x ?y)") && v.contains("gripper: open -> holding") && v.contains("Grasp ?x, which rests on or in ?y."), "{v}");
    c.shutdown();

    // A workspace holding the library itself (the bladec repository) opens that file.
    std::fs::create_dir_all(dir.join("lib")).expect("mkdir");
    let own = dir.join("lib").join("contact.bpddl");
    std::fs::write(&own, STDLIB).expect("write");
    let mut c = Client::start(&dir);
    c.open(&u, &text);
    let p = pos(&text, "(push ?", 0, 2);
    let defs = c.ok("textDocument/definition", at(&u, p));
    assert_eq!(defs[0]["uri"], uri(&own).as_str(), "{defs}");
    assert!(line_of(&path_of(&defs[0]["uri"]), &defs[0]["range"]).contains("(:primitive push "));
    c.shutdown();
}

fn names(result: &Value) -> Vec<(String, u64, String, String)> {
    result
        .as_array()
        .cloned()
        .unwrap_or_default()
        .iter()
        .map(|s| {
            let file = path_of(&s["location"]["uri"]);
            let name = Path::new(&file).file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            (s["name"].as_str().unwrap_or("").to_string(), s["kind"].as_u64().unwrap_or(0), name, s["containerName"].as_str().unwrap_or("").to_string())
        })
        .collect()
}

#[test]
fn workspace_symbols_cover_open_and_on_disk_files() {
    let dir = workspace("wsymbols", "calvin");
    let domain = dir.join("domain.bpddl");
    let text = std::fs::read_to_string(&domain).expect("domain");
    let mut c = Client::start(&dir);
    // Nothing is open: the files on disk answer.
    let found = names(&c.ok("workspace/symbol", json!({"query": "open-dr"})));
    assert_eq!(found, vec![("open-drawer".to_string(), 6, "domain.bpddl".to_string(), "calvin".to_string())], "behaviors are methods, in their domain");
    // Fuzzy, and across the problem files: each task declares its objects.
    let found = names(&c.ok("workspace/symbol", json!({"query": "pnkblk"})));
    let tasks: Vec<&(String, u64, String, String)> = found.iter().filter(|f| f.0 == "pink-block").collect();
    // The task files: `problems/` and, for the tasks that hide a block, `truth/`.
    let task_files = ["problems", "truth"].iter().flat_map(|d| std::fs::read_dir(dir.join(d)).into_iter().flatten().flatten()).count();
    assert_eq!(tasks.len(), task_files, "one object per task file: {found:?}");
    assert!(tasks.iter().all(|t| t.1 == 19 && t.2.starts_with("task") && t.3.starts_with("calvin-task-")), "{tasks:?}");
    // Prefix matches come first.
    let found = names(&c.ok("workspace/symbol", json!({"query": "is-open"})));
    assert_eq!(found.first().map(|f| f.0.as_str()), Some("is-open"), "{found:?}");
    // An unsaved edit and an editor-only document are searched too.
    let u = uri(&domain);
    c.open(&u, &text);
    let p = pos(&text, "(:behavior open-drawer", 0, "(:behavior ".len());
    c.change(&u, 2, p, (p.0, p.1 + "open-drawer".len() as u32), "pull-drawer");
    let scratch = uri(&dir.join("scratch.bpddl"));
    c.open(&scratch, "(define (domain scratch) (:predicates (pulled ?x)) (:action pull-rope :parameters (?x) :effect (pulled ?x)))");
    let found: Vec<String> = names(&c.ok("workspace/symbol", json!({"query": "pull"}))).into_iter().map(|f| f.0).collect();
    // Prefix matches in file and declaration order, then scattered ones (p-u-l-l).
    assert_eq!(found, vec!["pull-drawer", "pulled", "pull-rope", "push-block-left"], "{found:?}");
    assert!(names(&c.ok("workspace/symbol", json!({"query": "open-drawer"}))).is_empty());
    c.notify("textDocument/didClose", json!({"textDocument": {"uri": scratch}}));
    let found: Vec<String> = names(&c.ok("workspace/symbol", json!({"query": "pull"}))).into_iter().map(|f| f.0).collect();
    assert_eq!(found, vec!["pull-drawer", "push-block-left"], "a closed editor-only document is gone");
    c.shutdown();
}
