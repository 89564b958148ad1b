//! Language-server latency: the time from a `didChange` of one line to the
//! `publishDiagnostics` that answers it, on a generated domain of about
//! 5,000 lines, through the real `bladec lsp` over stdio (JSON-RPC framing
//! and serialization included). Each edit toggles one predicate use between
//! a typo and the right name, so every answer carries new diagnostics.
//! Prints a Markdown table: open, then median/p90/p99/max per edit, and the
//! server's resident memory (VmRSS, peak VmHWM from /proc).
//!
//! With `--domain FILE` it opens that domain instead (in place, so the
//! `demos/` folder beside it is verified on every edit) and each edit
//! toggles a comment at the end of a precondition line: the domain stays
//! valid, so every answer re-runs the demo verification.
//!
//! usage: lsp-bench [PATH/TO/bladec] [--lines N] [--edits N] [--domain FILE]

use bladec_compiler::db;
use bladec_compiler::FileId;
use salsa::Setter;
use serde_json::{json, Value};
use std::io::{BufRead, BufReader, Write};
use std::process::{Command, Stdio};
use std::sync::mpsc::channel;
use std::time::{Duration, Instant};

/// A domain of about `lines` lines: documented predicates and behaviors
/// with parameters, a two-level precondition, effects and a body.
fn generate(lines: usize) -> String {
    let preds = 120;
    let mut s = String::from(";; Generated for the language-server benchmark.\n(define (domain generated)\n  (:requirements :strips :typing :negative-preconditions :blade)\n  (:types block table - object)\n  (:predicates\n");
    for p in 0..preds {
        s.push_str(&format!("    ;; Predicate number {p} of the generated domain.\n    (p{p} ?x - block ?y - table)\n"));
    }
    s.push_str("  )\n  (:geometric-predicates (near ?x - block ?y - table))\n");
    let mut a = 0;
    while s.lines().count() + 16 < lines {
        let (p, q, r) = (a % preds, (a * 7 + 3) % preds, (a * 13 + 5) % preds);
        s.push_str(&format!(
            "\n  ;; Behavior {a}: moves a block when p{p} holds.\n  (:behavior b{a}\n    :parameters (?b - block ?t - table)\n    :precondition (and\n      (p{p} ?b ?t)\n      (not (p{q} ?b ?t))\n      (p{r} ?b ?t))\n    :precondition-level 2 (near ?b ?t)\n    :effect (and\n      (p{q} ?b ?t)\n      (not (p{p} ?b ?t)))\n    :body (then (grasp ?b ?t) (move ?b)))\n"
        ));
        a += 1;
    }
    s.push_str(")\n");
    s
}

fn read_message(r: &mut impl BufRead) -> Option<Value> {
    let mut len = None;
    loop {
        let mut line = String::new();
        if r.read_line(&mut line).ok()? == 0 {
            return None;
        }
        let line = line.trim_end();
        if line.is_empty() {
            break;
        }
        if let Some(v) = line.strip_prefix("Content-Length:") {
            len = v.trim().parse::<usize>().ok();
        }
    }
    let mut body = vec![0; len?];
    r.read_exact(&mut body).ok()?;
    serde_json::from_slice(&body).ok()
}

fn send(w: &mut impl Write, v: &Value) {
    let body = v.to_string();
    let _ = write!(w, "Content-Length: {}\r\n\r\n{}", body.len(), body);
    let _ = w.flush();
}

fn kib(status: &str, field: &str) -> Option<u64> {
    status.lines().find(|l| l.starts_with(field))?.split_whitespace().nth(1)?.parse().ok()
}

fn percentile(sorted: &[Duration], p: f64) -> Duration {
    let i = ((sorted.len() as f64 - 1.0) * p).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

fn ms(d: Duration) -> String {
    format!("{:.2} ms", d.as_secs_f64() * 1e3)
}

fn main() {
    let mut args = std::env::args().skip(1);
    let mut bladec = "target/release/bladec".to_string();
    let (mut lines, mut edits) = (5000usize, 300usize);
    let mut given: Option<std::path::PathBuf> = None;
    while let Some(a) = args.next() {
        match a.as_str() {
            "--domain" => given = args.next().map(std::path::PathBuf::from),
            "--lines" => lines = args.next().and_then(|v| v.parse().ok()).unwrap_or(lines),
            "--edits" => edits = args.next().and_then(|v| v.parse().ok()).unwrap_or(edits),
            other => bladec = other.to_string(),
        }
    }
    let (dir, path, text) = match &given {
        Some(p) => {
            let Ok(path) = std::fs::canonicalize(p) else {
                eprintln!("error: no domain file {}", p.display());
                std::process::exit(2);
            };
            let Ok(text) = std::fs::read_to_string(&path) else {
                eprintln!("error: cannot read {}", path.display());
                std::process::exit(2);
            };
            (path.parent().map(|d| d.to_path_buf()).unwrap_or_default(), path, text)
        }
        None => {
            let dir = std::env::temp_dir().join(format!("bladec-lsp-bench-{}", std::process::id()));
            let _ = std::fs::create_dir_all(&dir);
            let text = generate(lines);
            let path = dir.join("domain.bpddl");
            if let Err(e) = std::fs::write(&path, &text) {
                eprintln!("error: cannot write {}: {e}", path.display());
                std::process::exit(2);
            }
            (dir, path, text)
        }
    };
    let uri = format!("file://{}", path.display());
    let mut child = match Command::new(&bladec).arg("lsp").stdin(Stdio::piped()).stdout(Stdio::piped()).stderr(Stdio::null()).spawn() {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: cannot run `{bladec} lsp`: {e} (build it: cargo build --release -p bladec)");
            std::process::exit(2);
        }
    };
    let (Some(mut stdin), Some(stdout)) = (child.stdin.take(), child.stdout.take()) else {
        eprintln!("error: no pipes to the server");
        std::process::exit(2);
    };
    let (tx, rx) = channel();
    std::thread::spawn(move || {
        let mut r = BufReader::new(stdout);
        while let Some(m) = read_message(&mut r) {
            if tx.send((Instant::now(), m)).is_err() {
                break;
            }
        }
    });
    let wait_diags = |rx: &std::sync::mpsc::Receiver<(Instant, Value)>| -> Option<(Instant, usize)> {
        loop {
            let (at, m) = rx.recv_timeout(Duration::from_secs(60)).ok()?;
            if m["method"] == "textDocument/publishDiagnostics" && m["params"]["uri"] == uri.as_str() {
                return Some((at, m["params"]["diagnostics"].as_array().map_or(0, |a| a.len())));
            }
        }
    };
    let root = format!("file://{}", dir.display());
    send(&mut stdin, &json!({"jsonrpc": "2.0", "id": 1, "method": "initialize", "params": {"capabilities": {}, "rootUri": root}}));
    send(&mut stdin, &json!({"jsonrpc": "2.0", "method": "initialized", "params": {}}));
    let t0 = Instant::now();
    send(
        &mut stdin,
        &json!({"jsonrpc": "2.0", "method": "textDocument/didOpen", "params": {"textDocument": {"uri": uri, "languageId": "bpddl", "version": 1, "text": text}}}),
    );
    let Some((opened, _)) = wait_diags(&rx) else {
        eprintln!("error: no diagnostics after didOpen");
        std::process::exit(1);
    };
    let open_time = opened - t0;
    // The edited line: the first `(pN ?b ?t)` of the middle behavior, or
    // for a given domain the first precondition line from the middle on.
    let all: Vec<&str> = text.lines().collect();
    let mid = all.len() / 2;
    let line = match given {
        Some(_) => (mid..all.len()).chain(0..mid).find(|&i| all[i].contains(":precondition")).unwrap_or(mid),
        None => (mid..all.len()).find(|&i| all[i].trim_start().starts_with("(p") && all[i].contains("?b ?t)")).unwrap_or(mid),
    };
    let original = all[line].to_string();
    let typo = if given.is_some() { format!("{original} ; edited") } else { original.replacen("(p", "(q", 1) };
    let width = original.encode_utf16().count();
    let mut times = Vec::with_capacity(edits);
    let mut counts = (0, 0);
    for k in 0..edits {
        let new = if k % 2 == 0 { &typo } else { &original };
        let change = json!({"range": {"start": {"line": line, "character": 0}, "end": {"line": line, "character": width}}, "text": new});
        let start = Instant::now();
        send(
            &mut stdin,
            &json!({"jsonrpc": "2.0", "method": "textDocument/didChange", "params": {"textDocument": {"uri": uri, "version": k + 2}, "contentChanges": [change]}}),
        );
        let Some((at, n)) = wait_diags(&rx) else {
            eprintln!("error: no diagnostics after edit {k}");
            std::process::exit(1);
        };
        if k % 2 == 0 {
            counts.0 = n;
        } else {
            counts.1 = n;
        }
        times.push(at - start);
    }
    let status = std::fs::read_to_string(format!("/proc/{}/status", child.id())).unwrap_or_default();
    send(&mut stdin, &json!({"jsonrpc": "2.0", "id": 2, "method": "shutdown"}));
    send(&mut stdin, &json!({"jsonrpc": "2.0", "method": "exit"}));
    let _ = child.wait();
    if given.is_none() {
        let _ = std::fs::remove_dir_all(&dir);
    }
    if given.is_some() {
        println!("{}: {} diagnostics after each edit", path.display(), counts.0);
    } else if counts.0 <= counts.1 {
        eprintln!("error: the typo did not add a diagnostic ({} vs {})", counts.0, counts.1);
        std::process::exit(1);
    }
    times.sort();
    let median = percentile(&times, 0.5);
    println!(
        "{} domain: {} lines, {} KiB; {} edits of line {}",
        if given.is_some() { "the" } else { "generated" },
        all.len(),
        text.len() / 1024,
        edits,
        line + 1
    );
    println!();
    println!("| measure | value |");
    println!("|---|---:|");
    println!("| didOpen -> publishDiagnostics (cold) | {} |", ms(open_time));
    println!("| didChange -> publishDiagnostics, median | {} |", ms(median));
    println!("| p90 | {} |", ms(percentile(&times, 0.9)));
    println!("| p99 | {} |", ms(percentile(&times, 0.99)));
    println!("| max | {} |", ms(times[times.len() - 1]));
    if let (Some(rss), Some(hwm)) = (kib(&status, "VmRSS:"), kib(&status, "VmHWM:")) {
        println!("| server memory, resident (peak) | {:.1} MiB ({:.1} MiB) |", rss as f64 / 1024.0, hwm as f64 / 1024.0);
    }
    // Where an edit's time goes: the same edits on the database in-process.
    let edited = text.replacen(&original, &typo, 1);
    let (mut parse_t, mut check_t, mut verify_t) = (Vec::new(), Vec::new(), Vec::new());
    let mut db = db::Database::default();
    let file = db::SourceFile::new(&db, FileId(1), "domain.bpddl".into(), text.clone());
    let ws = db::Workspace::new(&db, vec![file]);
    let _ = db::file_diagnostics(&db, ws, file);
    // The demos beside the domain, as the server finds them.
    let mut demo_paths: Vec<std::path::PathBuf> = std::fs::read_dir(dir.join("demos"))
        .map(|r| r.flatten().map(|e| e.path()).filter(|p| p.extension().is_some_and(|x| x == "json" || x == "jsonl")).collect())
        .unwrap_or_default();
    demo_paths.sort();
    let demo_files: Vec<bladec_demo::db::DemoFile> =
        demo_paths.iter().filter_map(|p| Some(bladec_demo::db::DemoFile::new(&db, p.display().to_string(), std::fs::read_to_string(p).ok()?))).collect();
    let demos = (!demo_files.is_empty()).then(|| bladec_demo::db::DemoSet::new(&db, demo_files, 0.2, true));
    if let Some(set) = demos {
        let _ = bladec_demo::db::demo_findings(&db, ws, file, set);
    }
    for k in 0..edits.min(100) {
        file.set_text(&mut db).to(if k % 2 == 0 { edited.clone() } else { text.clone() });
        let t = Instant::now();
        let _ = db::parse_file(&db, file);
        parse_t.push(t.elapsed());
        let t = Instant::now();
        let _ = db::file_diagnostics(&db, ws, file);
        check_t.push(t.elapsed());
        if let Some(set) = demos {
            let t = Instant::now();
            let _ = bladec_demo::db::demo_findings(&db, ws, file, set);
            verify_t.push(t.elapsed());
        }
    }
    parse_t.sort();
    check_t.sort();
    println!("| of which parse (in-process median) | {} |", ms(percentile(&parse_t, 0.5)));
    println!("| of which resolve + check (in-process median) | {} |", ms(percentile(&check_t, 0.5)));
    if !verify_t.is_empty() {
        verify_t.sort();
        println!("| of which demo verification, {} demo files (in-process median) | {} |", demo_paths.len(), ms(percentile(&verify_t, 0.5)));
    }
}
