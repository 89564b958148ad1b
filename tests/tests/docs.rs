//! The docs match the binary: every `bladec` command line in a `sh` block
//! of README.md or docs/*.md is run (in-process, from the repository root)
//! and must neither fail to parse nor end in a usage or IO error (exit 2);
//! every flag a `text` synopsis names must exist on its command.
//!
//! Outputs go to a temporary folder: the value of every output flag
//! (`-o`, `--out`, `--out-dir`, `--record`, `--plot`) is moved there, and
//! a later command that reads a path an earlier one wrote reads the moved
//! one. Runs that the docs show at full size are scaled down to test size
//! (fewer demos, episodes, states and seeds); their flags stay the docs'.
//! Failures are collected and reported together.

use bladec_tests::{bladec, repo_root, scratch_dir};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A fenced block: its language and its lines, with `\` continuations joined.
struct Block {
    file: String,
    lang: String,
    lines: Vec<(usize, String)>,
}

fn blocks(file: &Path) -> Vec<Block> {
    let text = std::fs::read_to_string(file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    let name = file.strip_prefix(repo_root()).unwrap_or(file).display().to_string();
    let mut out = Vec::new();
    let mut current: Option<Block> = None;
    let mut pending = String::new();
    for (i, line) in text.lines().enumerate() {
        let trimmed = line.trim_start();
        if let Some(rest) = trimmed.strip_prefix("```") {
            match current.take() {
                Some(b) => out.push(b),
                None => current = Some(Block { file: name.clone(), lang: rest.trim().to_string(), lines: Vec::new() }),
            }
            continue;
        }
        if let Some(b) = current.as_mut() {
            match line.strip_suffix('\\') {
                Some(head) => pending.push_str(head),
                None => {
                    pending.push_str(line);
                    b.lines.push((i + 1, std::mem::take(&mut pending)));
                }
            }
        }
    }
    out
}

fn doc_files() -> Vec<PathBuf> {
    let root = repo_root();
    let mut files = vec![root.join("README.md")];
    let mut docs: Vec<PathBuf> = std::fs::read_dir(root.join("docs"))
        .expect("docs/ exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .collect();
    docs.sort();
    files.extend(docs);
    files
}

/// Shell words of one command (quotes, `#` comments; no expansions but `*`).
fn words(cmd: &str) -> Vec<String> {
    let (mut out, mut word, mut quote, mut any) = (Vec::new(), String::new(), None::<char>, false);
    for c in cmd.chars() {
        match (quote, c) {
            (Some(q), c) if c == q => quote = None,
            (Some(_), c) => word.push(c),
            (None, '"' | '\'') => {
                quote = Some(c);
                any = true;
            }
            (None, '#') if !any && word.is_empty() => break,
            (None, c) if c.is_whitespace() => {
                if any || !word.is_empty() {
                    out.push(std::mem::take(&mut word));
                }
                any = false;
            }
            (None, c) => word.push(c),
        }
    }
    if any || !word.is_empty() {
        out.push(word);
    }
    out
}

/// The bladec arguments of a shell command: `bladec ARGS` or
/// `cargo run [...] -p bladec -- ARGS`; `None` for anything else.
fn bladec_args(words: &[String]) -> Option<Vec<String>> {
    match words.first().map(String::as_str) {
        Some("bladec") => Some(words[1..].to_vec()),
        Some("cargo") if words.get(1).is_some_and(|w| w == "run") => {
            let dash = words.iter().position(|w| w == "--")?;
            let package = words[..dash].windows(2).find(|w| w[0] == "-p" || w[0] == "--package").map(|w| w[1].as_str());
            (package == Some("bladec")).then(|| words[dash + 1..].to_vec())
        }
        _ => None,
    }
}

/// Expands a `*` in the last component of a repository path.
fn glob(word: &str) -> Vec<String> {
    let Some((dir, pattern)) = word.rsplit_once('/').filter(|(_, p)| p.contains('*')) else { return vec![word.to_string()] };
    let (pre, post) = pattern.split_once('*').unwrap_or((pattern, ""));
    let mut found: Vec<String> = std::fs::read_dir(repo_root().join(dir))
        .into_iter()
        .flatten()
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.starts_with(pre) && n.ends_with(post))
        .map(|n| format!("{dir}/{n}"))
        .collect();
    found.sort();
    found
}

const OUTPUT_FLAGS: &[&str] = &["-o", "--out", "--out-dir", "--record", "--plot"];

/// Flags whose values are scaled down to test size, with the largest value kept.
const SCALED: &[(&str, u64)] = &[("--n", 2), ("--episodes", 5), ("--states", 1), ("--seeds", 1)];

/// Rewrites one command line for the test: outputs moved under `tmp`
/// (remembered in `moved`), inputs an earlier command wrote read from
/// there, globs expanded, sizes scaled down.
fn prepare(args: &[String], tmp: &Path, moved: &mut BTreeMap<String, String>) -> Vec<String> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < args.len() {
        let a = &args[i];
        if OUTPUT_FLAGS.contains(&a.as_str()) && i + 1 < args.len() {
            let original = args[i + 1].trim_end_matches('/').to_string();
            let target = tmp.join(original.trim_start_matches('/').replace('/', "_")).display().to_string();
            moved.insert(original, target.clone());
            out.push(a.clone());
            out.push(target);
            i += 2;
            continue;
        }
        if let Some(&(_, max)) = SCALED.iter().find(|(f, _)| f == a) {
            if let Some(n) = args.get(i + 1).and_then(|v| v.parse::<u64>().ok()) {
                out.push(a.clone());
                out.push(n.min(max).to_string());
                i += 2;
                continue;
            }
        }
        // A path under an earlier output is read from where it was written.
        let from_output = moved.iter().find_map(|(orig, target)| {
            let rest = a.strip_prefix(orig.as_str())?;
            // The very path, or one under it (a bare word such as `demos` is a subcommand).
            let path_like = orig.contains(['/', '.']);
            ((rest.is_empty() && path_like) || rest.starts_with('/')).then(|| format!("{target}{rest}"))
        });
        match from_output {
            Some(p) => out.push(p),
            None => out.extend(glob(a)),
        }
        i += 1;
    }
    // The simulator's evaluations at test size: one state and seed, one noise level for a plot.
    let sim_eval = out.starts_with(&["sim".to_string(), "eval".to_string()])
        || (out.first().is_some_and(|c| c == "eval") && out.windows(2).any(|w| w[0] == "--env" && w[1] == "sim"));
    if sim_eval {
        for (flag, value) in [("--states", "1"), ("--seeds", "1")] {
            if !out.iter().any(|a| a == flag) {
                out.extend([flag.to_string(), value.to_string()]);
            }
        }
        if out.iter().any(|a| a == "--plot") && !out.iter().any(|a| a == "--noise-levels") {
            out.extend(["--noise-levels".to_string(), "0,0.1".to_string()]);
        }
        if !out.iter().any(|a| a == "--tasks") {
            out.extend(["--tasks".to_string(), "1".to_string()]);
        }
    }
    out
}

#[test]
fn every_command_line_in_the_docs_runs() {
    let mut failures = Vec::new();
    let mut ran = 0;
    for file in doc_files() {
        let tmp = scratch_dir("docs");
        let mut moved = BTreeMap::new();
        for block in blocks(&file).into_iter().filter(|b| matches!(b.lang.as_str(), "sh" | "bash" | "console" | "shell")) {
            for (line, text) in &block.lines {
                for part in text.split("&&") {
                    let Some(args) = bladec_args(&words(part)) else { continue };
                    // The language server waits for a client on standard input.
                    if args.first().is_some_and(|a| a == "lsp") {
                        continue;
                    }
                    let args = prepare(&args, &tmp, &mut moved);
                    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
                    let run = bladec(&refs);
                    ran += 1;
                    if run.code == 2 {
                        failures.push(format!("{}:{line}: `bladec {}` exited 2:\n{}", block.file, args.join(" "), run.stderr));
                    }
                }
            }
        }
    }
    assert!(ran >= 20, "only {ran} command lines found in the docs");
    assert!(failures.is_empty(), "{} documented command line(s) no longer run:\n\n{}", failures.len(), failures.join("\n"));
}

#[test]
fn every_flag_of_every_synopsis_exists() {
    let mut failures = Vec::new();
    let mut checked = 0;
    for file in doc_files() {
        for block in blocks(&file).into_iter().filter(|b| matches!(b.lang.as_str(), "text" | "")) {
            // An indented line continues the synopsis above it.
            let mut lines: Vec<(usize, String)> = Vec::new();
            for (line, text) in &block.lines {
                match lines.last_mut() {
                    Some(last) if text.starts_with(char::is_whitespace) && text.trim_start().starts_with(['[', '-']) => {
                        last.1 = format!("{} {}", last.1.split(" #").next().unwrap_or(""), text.trim());
                    }
                    _ => lines.push((*line, text.clone())),
                }
            }
            for (line, text) in &lines {
                let ws = words(text.trim_start());
                let Some(args) = bladec_args(&ws) else { continue };
                // The (sub)command: the longest prefix of words that names one.
                let mut path: Vec<&str> = Vec::new();
                for w in &args {
                    let mut longer = path.clone();
                    longer.push(w);
                    if w.starts_with('-') || bladec::flags_of(&longer).is_none() {
                        break;
                    }
                    path = longer;
                }
                let Some(flags) = bladec::flags_of(&path) else { continue };
                if path.is_empty() {
                    failures.push(format!("{}:{line}: `{text}` names no bladec command", block.file));
                    continue;
                }
                checked += 1;
                for w in &args {
                    let flag = w.trim_start_matches('[').split(['=', ']', '|']).next().unwrap_or("");
                    let Some(long) = flag.strip_prefix("--") else { continue };
                    if !long.is_empty() && !flags.iter().any(|f| f == long) && long != "help" {
                        failures.push(format!("{}:{line}: `bladec {}` has no flag `--{long}`", block.file, path.join(" ")));
                    }
                }
            }
        }
    }
    assert!(checked >= 20, "only {checked} synopsis lines found");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn the_words_of_a_command_line() {
    assert_eq!(words(r#"bladec eval --event "open-drawer: -(a b)" x  # comment"#), ["bladec", "eval", "--event", "open-drawer: -(a b)", "x"]);
    assert_eq!(bladec_args(&words("cargo run --release -p bladec -- check d.bpddl")), Some(vec!["check".to_string(), "d.bpddl".to_string()]));
    assert_eq!(bladec_args(&words("cargo run -p bladec-bench --bin gen-demos -- --domain d")), None);
    let mut moved = BTreeMap::new();
    let tmp = Path::new("/tmp/x");
    let a = prepare(&words("sim demos --n 1000 --out-dir demos/"), tmp, &mut moved);
    assert_eq!(a, ["sim", "demos", "--n", "2", "--out-dir", "/tmp/x/demos"]);
    let b = prepare(&words("segment demos/a.csv --reference demos/a.json"), tmp, &mut moved);
    assert_eq!(b, ["segment", "/tmp/x/demos/a.csv", "--reference", "/tmp/x/demos/a.json"]);
}
