//! `bladec lsp` against bad frames and protocol mistakes: every one is
//! answered (or logged) and the session goes on; a change that cannot be
//! applied marks the document; `exit` without `shutdown` exits 1; a
//! request on a one-line document of over a megabyte is answered (5 MB
//! in under a second, release build: `bench/hostile.sh`).

mod support;

use serde_json::{json, Value};
use support::{uri, workspace, Client};

fn frame(body: &str) -> Vec<u8> {
    format!("Content-Length: {}\r\n\r\n{body}", body.len()).into_bytes()
}

/// The next message that is not a notification (an answer).
fn answer(c: &mut Client) -> Value {
    loop {
        let m = c.next_message();
        if m.get("method").is_none() {
            return m;
        }
    }
}

#[test]
fn bad_frames_are_answered_and_the_session_goes_on() {
    let ws = workspace("protocol-frames", "calvin");
    let mut c = Client::start(&ws);
    let cases: Vec<(Vec<u8>, i64, &str)> = vec![
        (b"Content-Length: 100000000000\r\n\r\n".to_vec(), -32600, "above the limit"),
        (frame("{oops"), -32700, "not valid JSON"),
        ([b"Content-Length: 3\r\n\r\n".as_slice(), b"\xff\xfe\xfd"].concat(), -32700, "not UTF-8"),
        (b"Content-Type: application/json\r\n\r\n".to_vec(), -32700, "without a Content-Length"),
        (frame(r#"{"jsonrpc": "2.0", "id": 41, "result": 1, "error": 2, "method": 3}"#), -32600, "not a JSON-RPC"),
    ];
    for (bytes, code, says) in cases {
        c.send_raw(&bytes);
        let a = answer(&mut c);
        assert_eq!(a["error"]["code"], code, "{a}");
        assert!(a["error"]["message"].as_str().is_some_and(|m| m.contains(says)), "{a}");
    }
    // Headers ended by a bare LF are read too.
    let body = json!({"jsonrpc": "2.0", "id": 900, "method": "workspace/symbol", "params": {"query": "open-drawer"}}).to_string();
    c.send_raw(format!("Content-Length: {}\n\n{body}", body.len()).as_bytes());
    let a = answer(&mut c);
    assert_eq!(a["id"], 900, "{a}");
    assert!(a["result"].as_array().is_some_and(|r| !r.is_empty()), "{a}");
    // A second `initialize` is an invalid request.
    let again = c.request("initialize", json!({"processId": null, "capabilities": {}}));
    assert_eq!(again["error"]["code"], -32600, "{again}");
    assert_eq!(c.ok("shutdown", Value::Null), Value::Null);
    assert_eq!(c.exit_code(), Some(0));
}

#[test]
fn a_change_that_cannot_be_applied_marks_the_document() {
    let ws = workspace("protocol-change", "calvin");
    let mut c = Client::start(&ws);
    let doc = uri(&ws.join("scratch.bpddl"));
    let text = "(define (domain d)\n  (:predicates (p ?x) (q ?x))\n  (:action a :parameters (?x) :precondition (p ?x) :effect (q ?x)))\n";
    let before = c.open(&doc, text);
    let diags = c.change(&doc, 2, (40, 0), (41, 3), "(q)");
    assert!(diags.first().is_some_and(|d| d["message"].as_str().is_some_and(|m| m.contains("may differ from the editor's"))), "{diags:?}");
    // The whole text resynchronises.
    c.notify("textDocument/didChange", json!({"textDocument": {"uri": doc, "version": 3}, "contentChanges": [{"text": text}]}));
    assert_eq!(c.diagnostics(&doc), before);
    assert_eq!(c.exit_code(), Some(1), "`exit` without `shutdown` exits 1");
}

#[test]
fn a_request_on_a_megabyte_line_is_answered() {
    let ws = workspace("protocol-long-line", "calvin");
    let mut c = Client::start(&ws);
    let domain = uri(&ws.join("long-domain.bpddl"));
    c.open(&domain, "(define (domain long) (:predicates (p ?x)) (:action a :parameters (?x) :precondition (p ?x) :effect (not (p ?x))))\n");
    let doc = uri(&ws.join("long.bpddl"));
    let n = 100_000;
    let objects: String = (0..n).map(|i| format!("o{i} ")).collect();
    let init: String = (0..n).map(|i| format!("(p o{i}) ")).collect();
    let text = format!("(define (problem long) (:domain long) (:objects {objects}) (:init {init}) (:goal (not (p o0))))");
    assert!(text.len() > 1_000_000 && !text.contains('\n'), "{}", text.len());
    c.open(&doc, &text);
    let tokens = c.ok("textDocument/semanticTokens/full", json!({"textDocument": {"uri": doc}}));
    assert!(tokens["data"].as_array().is_some_and(|d| d.len() > 5 * n), "every object is a token");
    let end = text.encode_utf16().count() as u32;
    let hover = c.request("textDocument/hover", json!({"textDocument": {"uri": doc}, "position": {"line": 0, "character": end - 30}}));
    assert!(hover.get("error").is_none(), "{hover}");
    assert_eq!(c.ok("shutdown", Value::Null), Value::Null);
    assert_eq!(c.exit_code(), Some(0));
}
