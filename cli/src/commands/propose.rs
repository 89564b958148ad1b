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
use crate::args::{Format, OutFile};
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
    pub timeout: Duration,
    pub retries: u32,
    pub prompts: Option<PathBuf>,
}

pub struct ProposeOptions {
    pub skeleton: PathBuf,
    pub demos: Vec<PathBuf>,
    pub problem: Option<PathBuf>,
    pub environment: Option<PathBuf>,
    pub out: OutFile,
    pub report: Option<OutFile>,
    pub demos_out: Option<OutFile>,
    pub rounds: u32,
    pub threshold: f64,
    pub repairs: u32,
    pub no_primitives: bool,
    pub prune_unused: bool,
    pub format: Format,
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

/// The client's configuration (clap has checked the numbers).
pub fn config(m: &ModelOptions) -> Config {
    let mut c = Config::new(&m.base_url, &m.model);
    c.offline = m.offline;
    c.temperature = m.temperature;
    c.seed = m.seed;
    c.samples = m.samples;
    c.timeout = m.timeout;
    c.retries = m.retries;
    c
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
    let files = super::demos::collect(&o.demos, io)?;
    let mut inputs: Vec<&Path> = vec![o.skeleton.as_path()];
    inputs.extend(o.problem.as_deref());
    inputs.extend(o.environment.as_deref());
    inputs.extend(files.iter().map(PathBuf::as_path));
    for out in [Some(&o.out), o.report.as_ref(), o.demos_out.as_ref()] {
        super::refuse_output_among_inputs(out, &inputs, io)?;
    }
    let skeleton = read(&o.skeleton, "skeleton", io)?;
    let problem = o.problem.as_deref().map(|p| read(p, "problem", io)).transpose()?;
    let environment = o.environment.as_deref().map(|p| read(p, "environment description", io)).transpose()?;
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
    let config = config(&o.model);
    let templates = templates(&o.model, io)?;
    let mut client = Client::new(config, store.as_ref());
    let opts =
        Options { rounds: o.rounds, threshold: o.threshold, repairs: o.repairs, primitives: !o.no_primitives, environment, prune_unused: o.prune_unused };
    let outcome = bladec_propose::propose(&skeleton, problem.as_deref(), &demos, &opts, &templates, &mut client).map_err(|e| {
        let _ = writeln!(io.err, "error: {e}");
        EXIT_USAGE
    })?;
    write(o.out.path(), &outcome.domain, io)?;
    let r = &outcome.report;
    let json = serde_json::to_string_pretty(r).unwrap_or_default();
    if let Some(path) = &o.report {
        write(path.path(), &json, io)?;
    }
    if let Some(path) = &o.demos_out {
        let lines: Vec<String> = outcome.demos.iter().map(|d| serde_json::to_string(d).unwrap_or_default()).collect();
        write(path.path(), &(lines.join("\n") + "\n"), io)?;
    }
    match o.format {
        Format::Human => summary(r, o.out.path(), io),
        Format::Json => {
            let _ = writeln!(io.out, "{json}");
        }
    }
    Ok(if r.clean { EXIT_OK } else { EXIT_ERRORS })
}

/// The human summary: the vocabulary, the grouping, one line per round,
/// what is left unused or unmapped, and the cost.
fn summary(r: &bladec_propose::report::Report, out: &Path, io: &mut Io) {
    if let Some(p) = &r.predicates {
        let _ = writeln!(
            io.out,
            "predicates: {} proposed ({} repairs){}{}",
            p.declared.len(),
            p.repairs,
            if p.removed_in_review.is_empty() { String::new() } else { format!("; the review removed {}", p.removed_in_review.join(", ")) },
            p.review_failure.as_ref().map(|f| format!("; the review's answer was not used: {f}")).unwrap_or_default()
        );
    }
    if r.init_atoms_dropped > 0 {
        let _ = writeln!(io.out, "{} demo init atoms over predicates the vocabulary lacks were left out", r.init_atoms_dropped);
    }
    if let Some(g) = &r.grouping {
        let _ = writeln!(io.out, "annotation groups: {g}");
    }
    for round in &r.rounds {
        let list = |v: Vec<String>| if v.is_empty() { "none".to_string() } else { v.join(", ") };
        let over: Vec<String> = round.verification.iter().filter(|b| b.erroneous > 0).map(|b| format!("{} {:.3}", b.name, b.error_rate)).collect();
        let culprits: Vec<String> = round.verification.iter().filter(|b| b.culprit).map(|b| b.name.clone()).collect();
        let outliers: Vec<String> = round.outliers.iter().map(|d| d.demo.clone()).collect();
        let _ = writeln!(
            io.out,
            "round {}: asked {}, accepted {} ({} repairs); {} demos verified; errors: {}; likely causes: {}{}; regenerate: {}",
            round.round,
            round.asked.len(),
            round.accepted.len(),
            round.repairs,
            round.demos_verified,
            list(over),
            list(culprits),
            if outliers.is_empty() { String::new() } else { format!("; outlier demos (left out): {}", outliers.join(", ")) },
            list(round.regenerate.clone())
        );
    }
    for t in r.tasks.iter().filter(|t| t.failure.is_some()) {
        let _ = writeln!(io.err, "warning: the task \"{}\" got no behavior: {}", t.label, t.failure.as_deref().unwrap_or(""));
    }
    for u in &r.unmapped {
        let _ = writeln!(io.err, "warning: not mapped: {u}");
    }
    if !r.unused_predicates.is_empty() {
        let _ = writeln!(io.out, "unused predicates (declared, used by no behavior; kept, `--prune-unused` drops them): {}", r.unused_predicates.join(", "));
    }
    if !r.pruned_predicates.is_empty() {
        let _ = writeln!(io.out, "pruned predicates (used by no behavior): {}", r.pruned_predicates.join(", "));
    }
    let t = &r.totals;
    let _ = writeln!(
        io.out,
        "{} requests ({} from the cache), {} prompt and {} completion tokens; wrote {}{}",
        t.requests,
        t.cached,
        t.prompt_tokens,
        t.completion_tokens,
        out.display(),
        if r.clean { "; it verifies clean" } else { "; it does not verify clean yet" }
    );
}
