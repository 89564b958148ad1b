//! `bladec propose SKELETON DEMOS... --base-url URL --model NAME -o OUT`:
//! behaviors from language (the loop is `bladec_propose::session`). Reads
//! the skeleton, the demos (unmapped segments: `language` and
//! `primitives`), optional problem, environment text and prompt folder;
//! writes the library (formatted) and the JSON report atomically. The
//! cache store on files lives here, written through `atomic.rs`.
//!
//! Exit codes: 0 the library verifies clean; 1 it was written but some
//! behavior still disagrees, a task got no behavior or a segment no call;
//! 2 usage, IO or model errors (nothing is written).

use super::{EXIT_ERRORS, EXIT_OK, EXIT_USAGE};
use crate::Io;
use bladec_propose::cache::{MemoryStore, Store};
use bladec_propose::prompt::Templates;
use bladec_propose::{Client, Config, Options};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The model flags `propose` and `goal` share.
pub struct ModelOptions {
    pub base_url: String,
    pub model: String,
    pub cache: Option<PathBuf>,
    pub offline: bool,
    pub temperature: f64,
    pub seed: Option<u64>,
    pub samples: u32,
    pub timeout: f64,
    pub retries: u32,
    pub prompts: Option<PathBuf>,
}

pub struct ProposeOptions {
    pub skeleton: PathBuf,
    pub demos: Vec<PathBuf>,
    pub problem: Option<PathBuf>,
    pub environment: Option<PathBuf>,
    pub out: PathBuf,
    pub report: Option<PathBuf>,
    pub demos_out: Option<PathBuf>,
    pub rounds: u32,
    pub threshold: f64,
    pub repairs: u32,
    pub no_primitives: bool,
    pub model: ModelOptions,
}

/// Cached exchanges as files `DIR/KEY.json`, written atomically.
pub struct DirStore {
    dir: PathBuf,
}

impl DirStore {
    pub fn new(dir: &Path) -> std::io::Result<Self> {
        std::fs::create_dir_all(dir)?;
        Ok(DirStore { dir: dir.to_owned() })
    }
}

impl Store for DirStore {
    fn get(&self, key: &str) -> Option<String> {
        std::fs::read_to_string(self.dir.join(format!("{key}.json"))).ok()
    }

    fn put(&self, key: &str, value: &str) -> std::io::Result<()> {
        crate::atomic::write(&self.dir.join(format!("{key}.json")), value.as_bytes())
    }
}

/// The store and the client for `m`, or a usage error.
pub fn store(m: &ModelOptions, io: &mut Io) -> Result<Box<dyn Store>, u8> {
    match &m.cache {
        Some(dir) => DirStore::new(dir).map(|s| Box::new(s) as Box<dyn Store>).map_err(|e| {
            let _ = writeln!(io.err, "error: cannot use the cache folder `{}`: {e}", dir.display());
            EXIT_USAGE
        }),
        None => Ok(Box::new(MemoryStore::default())),
    }
}

pub fn config(m: &ModelOptions, io: &mut Io) -> Result<Config, u8> {
    if !(m.timeout.is_finite() && m.timeout > 0.0) {
        let _ = writeln!(io.err, "error: --timeout must be a positive number of seconds, not {}", m.timeout);
        return Err(EXIT_USAGE);
    }
    if m.samples == 0 {
        let _ = writeln!(io.err, "error: --samples must be at least 1");
        return Err(EXIT_USAGE);
    }
    let mut c = Config::new(&m.base_url, &m.model);
    c.offline = m.offline;
    c.temperature = m.temperature;
    c.seed = m.seed;
    c.samples = m.samples;
    c.timeout = Duration::from_secs_f64(m.timeout);
    c.retries = m.retries;
    Ok(c)
}

pub fn templates(m: &ModelOptions, io: &mut Io) -> Result<Templates, u8> {
    match &m.prompts {
        Some(dir) => Templates::with_dir(dir).map_err(|e| {
            let _ = writeln!(io.err, "error: {e}");
            EXIT_USAGE
        }),
        None => Ok(Templates::default()),
    }
}

fn read(path: &Path, what: &str, io: &mut Io) -> Result<String, u8> {
    std::fs::read_to_string(path).map_err(|e| {
        let _ = writeln!(io.err, "error: cannot read the {what} `{}`: {e}", path.display());
        EXIT_USAGE
    })
}

fn write(path: &Path, text: &str, io: &mut Io) -> Result<(), u8> {
    crate::atomic::write(path, text.as_bytes()).map_err(|e| {
        let _ = writeln!(io.err, "error: cannot write `{}`: {e}", path.display());
        EXIT_USAGE
    })
}

pub fn run(o: &ProposeOptions, io: &mut Io) -> u8 {
    match run_inner(o, io) {
        Ok(code) | Err(code) => code,
    }
}

fn run_inner(o: &ProposeOptions, io: &mut Io) -> Result<u8, u8> {
    if !(0.0..=1.0).contains(&o.threshold) {
        let _ = writeln!(io.err, "error: --threshold must lie in 0..=1 (an error rate), not {}", o.threshold);
        return Err(EXIT_USAGE);
    }
    let skeleton = read(&o.skeleton, "skeleton", io)?;
    let problem = o.problem.as_deref().map(|p| read(p, "problem", io)).transpose()?;
    let environment = o.environment.as_deref().map(|p| read(p, "environment description", io)).transpose()?;
    let files = super::demos::collect(&o.demos, io)?;
    let mut demos = Vec::new();
    for f in &files {
        let text = read(f, "demo file", io)?;
        let jsonl = f.extension().is_some_and(|x| x == "jsonl");
        for (line, r) in bladec_demo::findings::parse_file_demos(&text, jsonl) {
            match r {
                Ok(d) => demos.push(d),
                Err(e) => {
                    let at = line.map_or_else(|| f.display().to_string(), |l| format!("{}:{l}", f.display()));
                    let _ = writeln!(io.err, "error[{}]: {at}: {e}", e.code);
                    if let Some(h) = &e.hint {
                        let _ = writeln!(io.err, "  = help: {h}");
                    }
                    return Err(EXIT_USAGE);
                }
            }
        }
    }
    if demos.is_empty() {
        let _ = writeln!(io.err, "error: no demos found in the given paths");
        return Err(EXIT_USAGE);
    }
    let store = store(&o.model, io)?;
    let config = config(&o.model, io)?;
    let templates = templates(&o.model, io)?;
    let mut client = Client::new(config, store.as_ref());
    let opts = Options { rounds: o.rounds, threshold: o.threshold, repairs: o.repairs, primitives: !o.no_primitives, environment };
    let outcome = bladec_propose::propose(&skeleton, problem.as_deref(), &demos, &opts, &templates, &mut client).map_err(|e| {
        let _ = writeln!(io.err, "error: {e}");
        EXIT_USAGE
    })?;
    write(&o.out, &outcome.domain, io)?;
    let r = &outcome.report;
    if let Some(path) = &o.report {
        write(path, &serde_json::to_string_pretty(r).unwrap_or_default(), io)?;
    }
    if let Some(path) = &o.demos_out {
        let lines: Vec<String> = outcome.demos.iter().map(|d| serde_json::to_string(d).unwrap_or_default()).collect();
        write(path, &(lines.join("\n") + "\n"), io)?;
    }
    for round in &r.rounds {
        let over: Vec<String> = round.verification.iter().filter(|b| b.erroneous > 0).map(|b| format!("{} {:.3}", b.name, b.error_rate)).collect();
        let _ = writeln!(
            io.out,
            "round {}: asked {}, accepted {} ({} repairs); {} demos verified; errors: {}; regenerate: {}",
            round.round,
            round.asked.len(),
            round.accepted.len(),
            round.repairs,
            round.demos_verified,
            if over.is_empty() { "none".into() } else { over.join(", ") },
            if round.regenerate.is_empty() { "none".into() } else { round.regenerate.join(", ") }
        );
    }
    for t in r.tasks.iter().filter(|t| t.failure.is_some()) {
        let _ = writeln!(io.err, "warning: the task \"{}\" got no behavior: {}", t.label, t.failure.as_deref().unwrap_or(""));
    }
    for u in &r.unmapped {
        let _ = writeln!(io.err, "warning: not mapped: {u}");
    }
    let t = &r.totals;
    let _ = writeln!(
        io.out,
        "{} requests ({} from the cache), {} prompt and {} completion tokens; wrote {}{}",
        t.requests,
        t.cached,
        t.prompt_tokens,
        t.completion_tokens,
        o.out.display(),
        if r.clean { "; it verifies clean" } else { "; it does not verify clean yet" }
    );
    Ok(if r.clean { EXIT_OK } else { EXIT_ERRORS })
}
