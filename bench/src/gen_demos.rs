//! Generates demonstration traces: random feasible behavior sequences from
//! the initial states of a domain's problems, applying effects with the
//! planner's grounded successor function (closed world), preferring
//! behaviors not yet used so that the set covers every behavior the
//! problems can reach. Each segment's primitives are its behavior's
//! `:body`, ground, `FRAMES` frames per primitive. The demos carry the
//! problem's objects and its initial state, so `bladec verify` can check
//! them against the domain. Deterministic for a given seed.
//!
//! usage: gen-demos --domain D --problems P... --out DIR|FILE.jsonl
//!        [--count N] [--segments K] [--seed S] [--frames F]
//!
//! `domains/calvin/demos/` is made by
//! `gen-demos --domain domains/calvin/domain.bpddl --problems domains/calvin/problems/*.bpddl --out domains/calvin/demos --count 24 --segments 8`.

use bladec_compiler::ir::{Domain, Problem, Term};
use bladec_compiler::{check, FileId, Input};
use bladec_demo::{DemoTrace, PrimitiveCall, Segment};
use bladec_planner::successors::{apply, Successors};
use bladec_planner::task::AtomKey;
use bladec_planner::{ground, GroundOptions, Task};
use std::collections::{BTreeMap, HashMap};
use std::io::Write;
use std::path::PathBuf;

struct Args {
    domain: PathBuf,
    problems: Vec<PathBuf>,
    out: PathBuf,
    count: usize,
    segments: usize,
    seed: u64,
    frames: u32,
}

fn parse_args() -> Result<Args, String> {
    let mut a = Args { domain: PathBuf::new(), problems: vec![], out: PathBuf::new(), count: 24, segments: 8, seed: 1, frames: 5 };
    let mut it = std::env::args().skip(1).peekable();
    let num = |v: Option<String>, f: &str| v.ok_or(format!("{f} needs a value"))?.parse::<u64>().map_err(|e| format!("{f}: {e}"));
    while let Some(arg) = it.next() {
        match arg.as_str() {
            "--domain" => a.domain = it.next().ok_or("--domain needs a file")?.into(),
            "--problems" => {
                while let Some(p) = it.next_if(|s| !s.starts_with("--")) {
                    a.problems.push(p.into());
                }
            }
            "--out" => a.out = it.next().ok_or("--out needs a path")?.into(),
            "--count" => a.count = num(it.next(), "--count")? as usize,
            "--segments" => a.segments = num(it.next(), "--segments")? as usize,
            "--seed" => a.seed = num(it.next(), "--seed")?,
            "--frames" => a.frames = num(it.next(), "--frames")?.max(1) as u32,
            other => return Err(format!("unknown argument `{other}`")),
        }
    }
    if a.domain.as_os_str().is_empty() || a.problems.is_empty() || a.out.as_os_str().is_empty() {
        return Err("usage: gen-demos --domain D --problems P... --out DIR|FILE.jsonl [--count N] [--segments K] [--seed S] [--frames F]".into());
    }
    Ok(a)
}

/// splitmix64: small, fast, and the same everywhere.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

struct Prepared {
    name: String,
    problem: Problem,
    task: Task,
    succ: Successors,
    /// Positive atom -> fact, for the level-2 checks.
    facts: HashMap<AtomKey, usize>,
}

fn has(state: &[u64], f: usize) -> bool {
    state.get(f / 64).is_some_and(|w| w & (1 << (f % 64)) != 0)
}

fn main() {
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("gen-demos: {e}");
            std::process::exit(2);
        }
    };
    if let Err(e) = run(&args) {
        eprintln!("gen-demos: {e}");
        std::process::exit(1);
    }
}

fn run(args: &Args) -> Result<(), String> {
    let read = |p: &PathBuf| std::fs::read_to_string(p).map_err(|e| format!("cannot read {}: {e}", p.display()));
    let domain_text = read(&args.domain)?;
    let mut prepared = Vec::new();
    let mut domain: Option<Domain> = None;
    for p in &args.problems {
        let text = read(p)?;
        let a = check(Input { file: FileId(1), text: &domain_text }, &[Input { file: FileId(2), text: &text }]);
        if a.error_count() > 0 {
            return Err(format!("{} or the domain has errors (see `bladec check`)", p.display()));
        }
        let (Some(d), Some(problem)) = (a.domain, a.problems.into_iter().next()) else { return Err("no domain or problem".into()) };
        let g = ground(&d, &problem, &GroundOptions::default()).map_err(|e| e.message)?;
        let facts = g.task.facts.iter().enumerate().filter(|(_, f)| !f.negated).filter_map(|(i, f)| f.atom.clone().map(|a| (a, i))).collect();
        let name = p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        prepared.push(Prepared { name, problem, succ: Successors::new(&g.task), task: g.task, facts });
        domain = Some(d);
    }
    let domain = domain.ok_or("no problems")?;
    let mut rng = Rng(args.seed);
    let mut used = vec![false; domain.actions.len()];
    let jsonl = args.out.extension().is_some_and(|x| x == "jsonl");
    let mut sink: Box<dyn Write> = if jsonl {
        Box::new(std::io::BufWriter::with_capacity(1 << 20, std::fs::File::create(&args.out).map_err(|e| e.to_string())?))
    } else {
        std::fs::create_dir_all(&args.out).map_err(|e| e.to_string())?;
        Box::new(std::io::sink())
    };
    let mut counters = vec![0usize; prepared.len()];
    for i in 0..args.count {
        let k = i % prepared.len();
        let demo = one_demo(&domain, &prepared[k], counters[k], args, &mut rng, &mut used);
        counters[k] += 1;
        if jsonl {
            serde_json::to_writer(&mut sink, &demo).map_err(|e| e.to_string())?;
            sink.write_all(b"\n").map_err(|e| e.to_string())?;
        } else {
            let mut text = serde_json::to_string_pretty(&demo).map_err(|e| e.to_string())?;
            text.push('\n');
            std::fs::write(args.out.join(format!("{}.json", demo.id)), text).map_err(|e| e.to_string())?;
        }
    }
    sink.flush().map_err(|e| e.to_string())?;
    let missing: Vec<&str> = domain.actions.iter().zip(&used).filter(|(_, u)| !**u).map(|(a, _)| domain.name_of(a.name)).collect();
    if !missing.is_empty() {
        eprintln!("gen-demos: behaviors never used: {}", missing.join(", "));
    }
    Ok(())
}

fn one_demo(domain: &Domain, p: &Prepared, n: usize, args: &Args, rng: &mut Rng, used: &mut [bool]) -> DemoTrace {
    let task = &p.task;
    let obj = |o: bladec_compiler::ir::ObjectId| p.problem.symbols.resolve(p.problem.objects[o.index()].name).to_ascii_lowercase();
    let words = task.num_facts().div_ceil(64).max(1);
    let mut state = vec![0u64; words];
    for f in &task.init {
        state[f.index() / 64] |= 1 << (f.index() % 64);
    }
    let mut next = Vec::new();
    let mut ops = Vec::new();
    let mut segments = Vec::new();
    let mut frame = 0u32;
    for _ in 0..args.segments {
        p.succ.applicable(task, &state, &mut ops);
        // Real behaviors whose level-2 preconditions also hold (the robot
        // checks those in the now).
        ops.retain(|&op| {
            let o = &task.ops[op.index()];
            o.action.is_some()
                && o.higher_levels
                    .iter()
                    .all(|(_, dnf)| dnf.iter().any(|conj| conj.iter().all(|l| p.facts.get(&l.atom).is_some_and(|&f| has(&state, f)) == l.positive)))
        });
        if ops.is_empty() {
            break;
        }
        let fresh: Vec<_> = ops.iter().copied().filter(|op| task.ops[op.index()].action.is_some_and(|a| !used[a.index()])).collect();
        let pool = if fresh.is_empty() { &ops } else { &fresh };
        let op = pool[rng.below(pool.len())];
        let o = &task.ops[op.index()];
        let Some(a) = o.action else { break };
        used[a.index()] = true;
        let action = &domain.actions[a.index()];
        let names: Vec<String> = o.args.iter().map(|&x| obj(x)).collect();
        let start = frame;
        let mut prims = Vec::new();
        for step in action.body.iter().flat_map(|b| &b.steps) {
            let pargs = step
                .args
                .iter()
                .filter_map(|t| match *t {
                    Term::Var(v) => names.get(v.index()).cloned(),
                    Term::Object(c) => domain.constants.get(c.index()).map(|c| domain.name_of(c.name).to_ascii_lowercase()),
                })
                .collect();
            let pname = domain.name_of(domain.primitives.primitives[step.primitive.index()].name).to_string();
            prims.push(PrimitiveCall { name: pname, args: pargs, start: frame, end: frame + args.frames - 1 });
            frame += args.frames;
        }
        if prims.is_empty() {
            frame += args.frames;
        }
        let bname = domain.name_of(action.name).to_ascii_lowercase();
        let language = format!("{} {}", bname.replace('-', " "), names.join(" "));
        segments.push(Segment { behavior: bname, args: names, start, end: frame - 1, language: Some(language), primitives: Some(prims), ..Segment::default() });
        apply(task, &state, op, &mut next);
        std::mem::swap(&mut state, &mut next);
    }
    let pb = &p.problem;
    let objects: BTreeMap<String, String> = pb
        .objects
        .iter()
        .map(|o| {
            (
                pb.symbols.resolve(o.name).to_ascii_lowercase(),
                o.types.first().map_or("object".into(), |t| domain.name_of(domain.types[t.index()].name).to_ascii_lowercase()),
            )
        })
        .collect();
    let init = pb
        .init
        .iter()
        .map(|g| {
            let mut s = format!("({}", domain.name_of(domain.predicates[g.predicate.index()].name).to_ascii_lowercase());
            for &o in &g.args {
                s.push(' ');
                s.push_str(&obj(o));
            }
            s.push(')');
            s
        })
        .collect();
    DemoTrace { id: format!("{}-{n:03}", p.name), frames: frame.max(1), objects: Some(objects), init, segments, primitives: vec![] }
}
