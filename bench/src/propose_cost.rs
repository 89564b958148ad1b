//! What a `bladec propose` run on CALVIN costs: requests, rounds and
//! tokens, and the time bladec itself spends (the model's time taken out),
//! for the two scripted runs the tests check (`tests/tests/propose.rs`):
//! the paper's listing as published against the 24 shipped demos, and the
//! simulator's demos (`bladec sim demos --n 12 --seed 39`) against the
//! answers of `tests/data/propose/calvin-sim/`. The model is the scripted
//! OpenAI-compatible server on a loopback port; the demos are passed as
//! written, their behavior names (which the skeleton lacks) let go by
//! propose. Prints a Markdown table.
//!
//! usage: propose-cost [--repeat 3]
//!
//! Tokens are the scripted server's estimate (one per four bytes); a real
//! tokenizer gives other numbers. "bladec time" is the run's wall time
//! minus the time spent waiting for answers (the server answers at once,
//! so what is left is prompts, parsing, mapping, re-segmentation and
//! verification), the median of the repeats.

use bladec_propose::scripted::{Rule, Server};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::time::Instant;

struct Case {
    name: &'static str,
    answers: &'static str,
    /// `None`: the shipped demos; else `bladec sim demos` with these
    /// (n, seed).
    sim: Option<(u32, u64)>,
}

const CASES: &[Case] = &[
    Case { name: "the paper's listing (`calvin-listing/`), 24 shipped demos", answers: "tests/data/propose/calvin-listing", sim: None },
    Case { name: "simulator demos (`calvin-sim/`), `sim demos --n 12 --seed 39`", answers: "tests/data/propose/calvin-sim", sim: Some((12, 39)) },
];

fn bladec(args: &[&str]) -> Result<(u8, String), String> {
    let (mut out, mut err) = (Vec::new(), Vec::new());
    let argv = std::iter::once("bladec").chain(args.iter().copied()).map(String::from).collect::<Vec<_>>();
    let code = bladec::run(argv, &mut bladec::Io::new(&mut out, &mut err, false));
    let err = String::from_utf8_lossy(&err).into_owned();
    if code > 1 {
        return Err(format!("bladec {}: exit {code}: {err}", args.join(" ")));
    }
    Ok((code, err))
}

fn parse_repeat() -> Result<usize, String> {
    let mut repeat = 3;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--repeat" => {
                let v = args.next().ok_or("--repeat needs a value")?;
                repeat = v.parse().ok().filter(|n| *n > 0).ok_or(format!("--repeat: expected a count above 0, got `{v}`"))?;
            }
            other => return Err(format!("unknown argument `{other}` (usage: propose-cost [--repeat 3])")),
        }
    }
    Ok(repeat)
}

/// One run: its report and its wall time in milliseconds.
fn run_once(case: &Case, demos: &Path, dir: &Path) -> Result<(Value, f64), String> {
    let server = Server::start(Rule::load_dir(Path::new(case.answers))?).map_err(|e| format!("a loopback port: {e}"))?;
    let (out, report) = (dir.join("calvin.bpddl"), dir.join("report.json"));
    let url = server.base_url();
    let args = [
        "propose",
        "domains/calvin/skeleton.bpddl",
        demos.to_str().ok_or("a UTF-8 temp path")?,
        "--environment",
        "domains/calvin/prompts/environment.md",
        "--base-url",
        &url,
        "--model",
        "scripted",
        "-o",
        out.to_str().ok_or("a UTF-8 temp path")?,
        "--report",
        report.to_str().ok_or("a UTF-8 temp path")?,
    ];
    let started = Instant::now();
    let (code, err) = bladec(&args)?;
    let wall = started.elapsed().as_secs_f64() * 1000.0;
    let report: Value = serde_json::from_str(&std::fs::read_to_string(&report).map_err(|e| format!("the report: {e}"))?).map_err(|e| e.to_string())?;
    if code != 0 || report["clean"] != true {
        return Err(format!("{}: the run did not end clean (exit {code}): {err}", case.name));
    }
    Ok((report, wall))
}

fn main() {
    let repeat = match parse_repeat() {
        Ok(r) => r,
        Err(e) => {
            eprintln!("propose-cost: {e}");
            std::process::exit(2);
        }
    };
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    if let Err(e) = std::env::set_current_dir(&root) {
        eprintln!("propose-cost: cannot enter the repository root: {e}");
        std::process::exit(2);
    }
    let profile = if cfg!(debug_assertions) { "dev" } else { "release" };
    println!("| run | requests | rounds | repairs | prompt tokens | completion tokens | bladec time (ms, {profile}, median of {repeat}) |");
    println!("|---|---|---|---|---|---|---|");
    for case in CASES {
        match measure(case, repeat) {
            Ok(row) => println!("{row}"),
            Err(e) => {
                eprintln!("propose-cost: {e}");
                std::process::exit(1);
            }
        }
    }
}

fn measure(case: &Case, repeat: usize) -> Result<String, String> {
    let dir = std::env::temp_dir().join(format!("bladec-propose-cost-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).map_err(|e| format!("a temp folder: {e}"))?;
    let demos = match case.sim {
        None => PathBuf::from("domains/calvin/demos"),
        Some((n, seed)) => {
            let out = dir.join("sim");
            bladec(&["sim", "demos", "--n", &n.to_string(), "--seed", &seed.to_string(), "-o", out.to_str().ok_or("a UTF-8 temp path")?])?;
            out
        }
    };
    let mut times = Vec::new();
    let mut last = Value::Null;
    for _ in 0..repeat {
        let (report, wall) = run_once(case, &demos, &dir)?;
        times.push(wall - report["totals"]["latency_ms"].as_f64().unwrap_or(0.0));
        last = report;
    }
    let _ = std::fs::remove_dir_all(&dir);
    times.sort_by(f64::total_cmp);
    let t = &last["totals"];
    let rounds = last["rounds"].as_array().map_or(0, Vec::len);
    let repairs: u64 = last["rounds"].as_array().into_iter().flatten().filter_map(|r| r["repairs"].as_u64()).sum();
    Ok(format!(
        "| {} | {} | {rounds} | {repairs} | {} | {} | {:.0} |",
        case.name,
        t["requests"],
        t["prompt_tokens"],
        t["completion_tokens"],
        times[times.len() / 2]
    ))
}
