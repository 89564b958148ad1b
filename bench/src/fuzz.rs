//! A mutation fuzzer for the readers of the CLI and the language server's
//! framing (cargo-fuzz needs a nightly toolchain; this runs on stable).
//! Seeds are the repository's own inputs: domains, problems, plans,
//! demos, proprioception streams, scenes, an artifact manifest, a
//! `bladec.toml`, and LSP sessions. Each case mutates one seed (byte
//! flips, insertions of tokens that have broken parsers before, deletions,
//! duplications, splices), writes it to a scratch folder and runs the
//! in-process CLI command that reads it (or the reader itself) under
//! `catch_unwind`. A panic, an exit code outside the documented table, or
//! a case slower than `--slow` seconds is saved under `--out` for a
//! regression test.
//!
//! `cargo run -p bladec-bench --bin fuzz -- --seconds 600 --seed 1 --out /tmp/fuzz`

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The workspace's one seeded generator, so a run is replayed by its seed.
use bladec_planner::rng::SplitMix64 as Rng;

/// Fragments that have broken readers before: numbers at type limits,
/// parentheses, quotes, a BOM, invalid UTF-8, huge counts.
const TOKENS: &[&[u8]] = &[
    b"(",
    b")",
    b"((((((((",
    b"))))",
    b"\"",
    b"{",
    b"}",
    b"[",
    b"]",
    b",",
    b":",
    b"\xef\xbb\xbf",
    b"\xff\xfe",
    b"\xc3",
    b"\r\n",
    b"\n",
    b"\t",
    b" ",
    b"4294967295",
    b"4294967296",
    b"18446744073709551616",
    b"-1",
    b"-0",
    b"1e308",
    b"1e-400",
    b"NaN",
    b"inf",
    b"0",
    b"?x",
    b"- object",
    b"(either a b)",
    b"(not ",
    b"(and ",
    b"(forall (?x) ",
    b"(exists (?y - t) ",
    b"(= ?x ?y)",
    b"(increase (total-cost) 1)",
    b":precondition-level 2 ",
    b":body (then (grasp ?x) (place ?x))",
    b";",
    b"null",
    b"true",
    b"\"frames\": 10000000",
    b"\"start\": 4294967295",
    b"Content-Length: ",
    b"Content-Length: 100000000000\r\n\r\n",
    b"\r\n\r\n",
];

fn mutate(rng: &mut Rng, seed: &[u8], other: &[u8]) -> Vec<u8> {
    let mut v = seed.to_vec();
    for _ in 0..1 + rng.below(8) {
        let at = rng.below(v.len() + 1);
        match rng.below(7) {
            0 if !v.is_empty() => {
                let i = rng.below(v.len());
                v[i] ^= 1 << rng.below(8);
            }
            1 => {
                let t = TOKENS[rng.below(TOKENS.len())];
                v.splice(at..at, t.iter().copied());
            }
            2 if !v.is_empty() => {
                let end = (at + 1 + rng.below(64)).min(v.len());
                v.drain(at.min(end)..end);
            }
            3 if !v.is_empty() => {
                let a = rng.below(v.len());
                let b = (a + 1 + rng.below(256)).min(v.len());
                let chunk: Vec<u8> = v[a..b].to_vec();
                let many = rng.below(20) == 0;
                let reps = 1 + rng.below(if many { 2000 } else { 4 });
                for _ in 0..reps {
                    v.splice(at..at, chunk.iter().copied());
                }
            }
            4 if !other.is_empty() => {
                let a = rng.below(other.len());
                let b = (a + 1 + rng.below(512)).min(other.len());
                v.splice(at..at, other[a..b].iter().copied());
            }
            5 => v.insert(at, rng.below(256) as u8),
            _ => v.truncate(at),
        }
    }
    v
}

/// What a seed is, and so which command reads it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Domain,
    Problem,
    Plan,
    Demo,
    Stream,
    Scene,
    Manifest,
    Config,
    Lsp,
}

struct Seed {
    kind: Kind,
    name: &'static str,
    bytes: Vec<u8>,
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn seeds() -> Vec<Seed> {
    let r = repo();
    let read = |p: &str| std::fs::read(r.join(p)).unwrap_or_else(|e| panic!("seed {p}: {e}"));
    let mut s = vec![
        Seed { kind: Kind::Domain, name: "domain.bpddl", bytes: read("domains/calvin/domain.bpddl") },
        Seed { kind: Kind::Domain, name: "domain.bpddl", bytes: read("domains/make-tea/domain.bpddl") },
        Seed { kind: Kind::Domain, name: "domain.bpddl", bytes: read("tests/data/calvin-listing.bpddl") },
        Seed { kind: Kind::Problem, name: "task.bpddl", bytes: read("domains/calvin/problems/task6.bpddl") },
        Seed { kind: Kind::Problem, name: "task.bpddl", bytes: read("domains/make-tea/problems/task7.bpddl") },
        Seed { kind: Kind::Plan, name: "task.plan", bytes: read("tests/data/plans/calvin/task6.plan") },
        Seed { kind: Kind::Demo, name: "demo.json", bytes: read("domains/calvin/demos/task4-001.json") },
        Seed {
            kind: Kind::Demo,
            name: "demos.jsonl",
            bytes: read("domains/calvin/demos/task2-000.json").iter().map(|&b| if b == b'\n' { b' ' } else { b }).collect(),
        },
        Seed { kind: Kind::Stream, name: "stream.proprio.csv", bytes: read("tests/data/segment/drawer.proprio.csv") },
        Seed { kind: Kind::Scene, name: "scene.toml", bytes: read("domains/calvin/scene.toml") },
        Seed { kind: Kind::Scene, name: "scene.toml", bytes: read("domains/make-tea/scene.toml") },
        Seed { kind: Kind::Scene, name: "scene.toml", bytes: read("tests/data/sim-dishwasher/scene.toml") },
        Seed { kind: Kind::Manifest, name: "artifacts.toml", bytes: read("runtime/tests/data/make-tea/artifacts.toml") },
        Seed { kind: Kind::Config, name: "bladec.toml", bytes: b"demos = \"recordings\"\nthreshold = 0.2\nprimitives = true\n".to_vec() },
    ];
    s.push(Seed { kind: Kind::Lsp, name: "session", bytes: lsp_session(&String::from_utf8_lossy(&read("domains/calvin/domain.bpddl"))) });
    s
}

fn frame(body: &serde_json::Value) -> Vec<u8> {
    let b = body.to_string();
    format!("Content-Length: {}\r\n\r\n{b}", b.len()).into_bytes()
}

/// An editing session: initialize, open, edit, ask, shut down.
fn lsp_session(domain: &str) -> Vec<u8> {
    use serde_json::json;
    let uri = "file:///fuzz/domain.bpddl";
    let mut out = Vec::new();
    for m in [
        json!({"jsonrpc": "2.0", "id": 1, "method": "initialize", "params": {"processId": null, "capabilities": {}}}),
        json!({"jsonrpc": "2.0", "method": "initialized", "params": {}}),
        json!({"jsonrpc": "2.0", "method": "textDocument/didOpen", "params": {"textDocument": {"uri": uri, "languageId": "bpddl", "version": 1, "text": domain}}}),
        json!({"jsonrpc": "2.0", "method": "textDocument/didChange", "params": {"textDocument": {"uri": uri, "version": 2}, "contentChanges": [{"range": {"start": {"line": 3, "character": 2}, "end": {"line": 3, "character": 9}}, "text": "(lifted"}]}}),
        json!({"jsonrpc": "2.0", "id": 2, "method": "textDocument/hover", "params": {"textDocument": {"uri": uri}, "position": {"line": 10, "character": 8}}}),
        json!({"jsonrpc": "2.0", "id": 3, "method": "textDocument/semanticTokens/full", "params": {"textDocument": {"uri": uri}}}),
        json!({"jsonrpc": "2.0", "id": 4, "method": "textDocument/completion", "params": {"textDocument": {"uri": uri}, "position": {"line": 20, "character": 5}}}),
        json!({"jsonrpc": "2.0", "id": 5, "method": "shutdown"}),
        json!({"jsonrpc": "2.0", "method": "exit"}),
    ] {
        out.extend(frame(&m));
    }
    out
}

/// Runs `bladec ARGS` in-process; the exit code.
fn cli(args: &[&str]) -> u8 {
    let (mut out, mut err) = (std::io::sink(), std::io::sink());
    let argv: Vec<String> = std::iter::once("bladec").chain(args.iter().copied()).map(String::from).collect();
    bladec::run(argv, &mut bladec::Io::new(&mut out, &mut err, false))
}

/// Runs one case; `Err` says what went wrong.
fn run_case(kind: Kind, dir: &Path, name: &str, bytes: &[u8]) -> Result<(), String> {
    let path = dir.join(name);
    std::fs::write(&path, bytes).map_err(|e| format!("cannot write the case: {e}"))?;
    let p = path.display().to_string();
    let calvin = repo().join("domains/calvin");
    let d = calvin.join("domain.bpddl").display().to_string();
    let t6 = calvin.join("problems/task6.bpddl").display().to_string();
    let out = dir.join("out").display().to_string();
    let codes: Vec<u8> = match kind {
        Kind::Domain => vec![
            cli(&["check", &p]),
            cli(&["fmt", &p]),
            cli(&["plan", &p, &t6, "--time-limit", "2", "--memory-limit", "500"]),
            cli(&["verify", &p, &calvin.join("demos").display().to_string(), "--keep-going"]),
        ],
        Kind::Problem => vec![cli(&["check", &d, &p]), cli(&["plan", &d, &p, "--time-limit", "2", "--memory-limit", "500", "-o", &out])],
        Kind::Plan => vec![cli(&["validate", &d, &t6, &p])],
        Kind::Demo => vec![
            cli(&["verify", &d, &p, "--keep-going"]),
            cli(&["annotate", &d, &p, "--keep-going", "--per-frame", "-o", &format!("{out}.csv")]),
            cli(&["segment", &repo().join("tests/data/segment/drawer.proprio.csv").display().to_string(), "--reference", &p]),
            cli(&["segment", "--domain", &d, "--demo", &p, "-o", &out]),
        ],
        Kind::Stream => vec![
            cli(&["segment", &p, "-o", &out]),
            cli(&["segment", &p, "--reference", &repo().join("tests/data/segment/drawer.reference.json").display().to_string()]),
        ],
        Kind::Scene => {
            // Parsed, then matched against a domain of its own (the worked
            // example's), as `bladec run --scene` does.
            let text = String::from_utf8_lossy(bytes);
            if let Ok(scene) = bladec_sim::SceneSpec::parse(&text, &path) {
                let vocab = bladec_runtime::Vocabulary::load(
                    include_str!("../../tests/data/sim-dishwasher/domain.bpddl"),
                    include_str!("../../tests/data/sim-dishwasher/problems/task1.bpddl"),
                )
                .map_err(|e| e.to_string())?;
                let _ = bladec_sim::truth::Grounding::new(&scene, &vocab);
            }
            vec![]
        }
        Kind::Manifest => {
            let text = String::from_utf8_lossy(bytes);
            let loaded = bladec_runtime::Vocabulary::new(
                bladec_compiler::check(
                    bladec_compiler::Input { file: bladec_compiler::FileId(1), text: include_str!("../../domains/make-tea/domain.bpddl") },
                    &[],
                )
                .domain
                .ok_or("the make-tea domain checks")?,
                bladec_compiler::check(
                    bladec_compiler::Input { file: bladec_compiler::FileId(1), text: include_str!("../../domains/make-tea/domain.bpddl") },
                    &[bladec_compiler::Input { file: bladec_compiler::FileId(2), text: include_str!("../../domains/make-tea/problems/task6.bpddl") }],
                )
                .problems
                .into_iter()
                .next()
                .ok_or("the make-tea task checks")?,
            );
            let _ = bladec_runtime::manifest::Manifest::parse(&path, &text, &loaded);
            vec![]
        }
        Kind::Config => {
            let _ = bladec_lsp::parse_config(&path, &String::from_utf8_lossy(bytes));
            vec![]
        }
        Kind::Lsp => {
            let mut input = std::io::BufReader::new(bytes);
            let mut sink = Vec::new();
            let _ = bladec_lsp::serve(&mut input, &mut sink);
            vec![]
        }
    };
    match codes.iter().find(|c| !bladec::exit::TABLE.iter().any(|(k, _)| k == *c)) {
        Some(c) => Err(format!("exit code {c} is not in the exit-code table")),
        None => Ok(()),
    }
}

fn main() {
    let mut seconds = 60.0;
    let mut seed = 1u64;
    let mut out = std::env::temp_dir().join("bladec-fuzz");
    let mut slow = 10.0;
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let v = it.next().cloned().unwrap_or_default();
        match a.as_str() {
            "--seconds" => seconds = v.parse().unwrap_or(seconds),
            "--seed" => seed = v.parse().unwrap_or(seed),
            "--out" => out = PathBuf::from(v),
            "--slow" => slow = v.parse().unwrap_or(slow),
            _ => {
                eprintln!("usage: fuzz [--seconds S] [--seed N] [--out DIR] [--slow S]");
                std::process::exit(2);
            }
        }
    }
    // Panics are expected to be caught and saved; keep their messages short.
    std::panic::set_hook(Box::new(|info| eprintln!("panic: {info}")));
    let seeds = seeds();
    let scratch = out.join("scratch");
    let crashers = out.join("crashers");
    for d in [&scratch, &crashers] {
        std::fs::create_dir_all(d).expect("the output folder is writable");
    }
    let mut rng = Rng::new(seed);
    let start = Instant::now();
    let (mut cases, mut found) = (0u64, 0u64);
    let mut per_kind: std::collections::BTreeMap<String, u64> = Default::default();
    while start.elapsed() < Duration::from_secs_f64(seconds) {
        let s = &seeds[rng.below(seeds.len())];
        let other = &seeds[rng.below(seeds.len())].bytes;
        let bytes = mutate(&mut rng, &s.bytes, other);
        let t = Instant::now();
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| run_case(s.kind, &scratch, s.name, &bytes)));
        let took = t.elapsed().as_secs_f64();
        cases += 1;
        *per_kind.entry(format!("{:?}", s.kind)).or_default() += 1;
        let problem = match result {
            Err(_) => Some("panic".to_string()),
            Ok(Err(e)) => Some(e),
            Ok(Ok(())) if took > slow => Some(format!("slow: {took:.1} s")),
            Ok(Ok(())) => None,
        };
        if let Some(why) = problem {
            found += 1;
            let file = crashers.join(format!("{found:03}-{:?}-{}", s.kind, s.name));
            let _ = std::fs::write(&file, &bytes);
            println!("{}: {why} ({} bytes)", file.display(), bytes.len());
        }
        if cases % 500 == 0 {
            print!("\r{cases} cases, {found} found, {:.0} s", start.elapsed().as_secs_f64());
            let _ = std::io::stdout().flush();
        }
    }
    println!("\nfuzz: seed {seed}, {cases} cases in {:.0} s, {found} found; by input: {per_kind:?}", start.elapsed().as_secs_f64());
    if found > 0 {
        std::process::exit(1);
    }
}
