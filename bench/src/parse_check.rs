//! Front-end throughput over a benchmark tree (default: the IPC set):
//! lex+parse alone, parse+resolve+check (domain with all its problems), and
//! fmt. Prints one Markdown table; every figure is the median of `--runs`
//! timed passes over all files, after one warm-up pass.
//!
//! With `--pairs` it instead prints one TSV row per (domain, problem) pair,
//! `bladec<TAB>domain<TAB>problem<TAB>seconds`, for comparing with the peers
//! of `parse_peers.py` pair by pair (each pair parsed and checked afresh).
//!
//! usage: parse-check [BENCH_DIR] [--runs N] [--pairs]

use bladec_compiler::fmt::{format_source, FormatOptions};
use bladec_compiler::{check, FileId, Input};
use std::path::PathBuf;
use std::time::Instant;

struct Suite {
    name: String,
    domain: String,
    problem_names: Vec<String>,
    problems: Vec<String>,
}

fn load(dir: &PathBuf) -> Vec<Suite> {
    let mut dirs: Vec<PathBuf> =
        std::fs::read_dir(dir).into_iter().flatten().filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.join("domain.pddl").exists()).collect();
    dirs.sort();
    dirs.into_iter()
        .map(|d| {
            let mut ps: Vec<PathBuf> = std::fs::read_dir(&d)
                .into_iter()
                .flatten()
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "pddl") && !p.ends_with("domain.pddl"))
                .collect();
            ps.sort();
            Suite {
                name: d.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
                domain: std::fs::read_to_string(d.join("domain.pddl")).unwrap_or_default(),
                problem_names: ps.iter().map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()).collect(),
                problems: ps.iter().map(|p| std::fs::read_to_string(p).unwrap_or_default()).collect(),
            }
        })
        .collect()
}

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(|a, b| a.total_cmp(b));
    xs[xs.len() / 2]
}

fn time(runs: usize, mut f: impl FnMut()) -> f64 {
    f();
    median(
        (0..runs)
            .map(|_| {
                let t = Instant::now();
                f();
                t.elapsed().as_secs_f64()
            })
            .collect(),
    )
}

fn main() {
    let mut args = std::env::args().skip(1);
    let mut dir = PathBuf::from("../shared/benchmarks/ipc");
    let mut runs = 10;
    let mut per_pair = false;
    while let Some(a) = args.next() {
        match a.as_str() {
            "--runs" => runs = args.next().and_then(|n| n.parse().ok()).unwrap_or(runs),
            "--pairs" => per_pair = true,
            _ => dir = PathBuf::from(a),
        }
    }
    let suites = load(&dir);
    if suites.is_empty() {
        eprintln!("no domains found under {}", dir.display());
        std::process::exit(2);
    }
    if per_pair {
        for s in &suites {
            for (name, p) in s.problem_names.iter().zip(&s.problems) {
                let t = time(runs, || {
                    std::hint::black_box(check(Input { file: FileId(1), text: &s.domain }, &[Input { file: FileId(2), text: p }]));
                });
                println!("bladec\t{}\t{name}\t{t:.6}", s.name);
            }
        }
        return;
    }
    let bytes: usize = suites.iter().map(|s| s.domain.len() + s.problems.iter().map(String::len).sum::<usize>()).sum();
    let files: usize = suites.iter().map(|s| 1 + s.problems.len()).sum();
    let mut errors = 0;
    let lex = time(runs, || {
        for s in &suites {
            for t in std::iter::once(&s.domain).chain(&s.problems) {
                std::hint::black_box(bladec_grammar::lexer::lex(FileId(1), t));
            }
        }
    });
    let cst = time(runs, || {
        for s in &suites {
            for t in std::iter::once(&s.domain).chain(&s.problems) {
                std::hint::black_box(bladec_grammar::parse_cst(FileId(1), t));
            }
        }
    });
    let parse = time(runs, || {
        for s in &suites {
            for t in std::iter::once(&s.domain).chain(&s.problems) {
                std::hint::black_box(bladec_grammar::parse(FileId(1), t));
            }
        }
    });
    let full = time(runs, || {
        errors = 0;
        for s in &suites {
            let problems: Vec<Input> = s.problems.iter().enumerate().map(|(i, t)| Input { file: FileId(i as u32 + 2), text: t }).collect();
            let a = check(Input { file: FileId(1), text: &s.domain }, &problems);
            errors += a.error_count();
            std::hint::black_box(a);
        }
    });
    let fmt = time(runs, || {
        for s in &suites {
            for t in std::iter::once(&s.domain).chain(&s.problems) {
                std::hint::black_box(format_source(t, &FormatOptions::default()).ok());
            }
        }
    });
    let mb = bytes as f64 / 1e6;
    println!("| stage | time for all {files} files ({mb:.2} MB) | throughput |");
    println!("|---|---:|---:|");
    for (stage, t) in [("lex", lex), ("lex + parse (CST)", cst), ("lex + parse (AST)", parse), ("parse + resolve + check (IR)", full), ("fmt", fmt)] {
        println!("| {stage} | {:.1} ms | {:.1} MB/s |", t * 1e3, mb / t);
    }
    let largest = suites.iter().flat_map(|s| s.problems.iter().map(move |p| (s.name.as_str(), p.len()))).max_by_key(|x| x.1);
    if let Some((name, len)) = largest {
        println!("\nlargest problem: {name}, {:.0} KB; check errors over the set: {errors}", len as f64 / 1e3);
    }
}
