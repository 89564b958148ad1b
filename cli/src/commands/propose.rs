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
use crate::args::{self, Format, OutFile, ReportArgs};
use crate::Io;
use bladec_propose::cache::{MemoryStore, Store};
use bladec_propose::prompt::Templates;
use bladec_propose::{Client, Config, Options, ProposeError};
use std::path::{Path, PathBuf};

/// How to reach the model (OpenAI-compatible chat completions); the key,
/// when the server needs one, comes from `BLADEC_LLM_API_KEY`.
#[derive(clap::Args)]
pub struct ModelArgs {
    /// E.g. http://127.0.0.1:8000/v1 (vLLM), http://127.0.0.1:8080/v1 (llama.cpp), http://127.0.0.1:11434/v1 (Ollama).
    #[arg(long, value_name = "URL", value_parser = bladec_propose::client::check_base_url)]
    pub base_url: String,
    /// The model's name as the server knows it (`GET {base-url}/models` lists them).
    #[arg(long, value_parser = clap::builder::NonEmptyStringValueParser::new())]
    pub model: String,
    /// Keep every exchange here, by a hash of the request (reruns are reproducible).
    #[arg(long, value_name = "DIR", value_parser = args::out_dir)]
    pub cache: Option<args::OutDir>,
    /// Fail instead of calling the model when the cache has no answer.
    #[arg(long)]
    pub offline: bool,
    /// Sampling temperature (0: the most likely answer).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true, value_parser = args::non_negative)]
    pub temperature: f64,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Completions per request (the first usable one is taken).
    #[arg(long, default_value_t = 1, allow_negative_numbers = true, value_parser = clap::value_parser!(u32).range(1..=16))]
    pub samples: u32,
    /// Seconds per request.
    #[arg(long, value_name = "SECONDS", default_value = "120", allow_negative_numbers = true, value_parser = args::seconds)]
    pub timeout: std::time::Duration,
    /// Retries on timeouts, 429 and 5xx (exponential backoff with jitter).
    #[arg(long, default_value_t = 4, allow_negative_numbers = true, value_parser = clap::value_parser!(u32).range(0..=100))]
    pub retries: u32,
    /// A folder of prompt templates replacing the shipped ones by name (system.md, task.md, ...).
    #[arg(long)]
    pub prompts: Option<PathBuf>,
}

/// `bladec propose`'s flags.
#[derive(clap::Args)]
pub struct ProposeArgs {
    /// A domain with types and predicates (behaviors it has are kept as given);
    /// without predicates, the model proposes the vocabulary first.
    pub skeleton: PathBuf,
    /// Demos whose segments carry `language` and `primitives` (files, JSONL, directories).
    #[arg(required = true)]
    pub demos: Vec<PathBuf>,
    /// Objects for demos that list none.
    #[arg(long)]
    pub problem: Option<PathBuf>,
    /// The environment description for the prompt (default: the demos' objects).
    #[arg(long)]
    pub environment: Option<PathBuf>,
    /// Write the library here (atomically, formatted).
    #[arg(long, short, value_name = "FILE", value_parser = args::out_file)]
    pub out: OutFile,
    /// Write the JSON report here: rounds, error rates, every request's tokens and latency.
    #[arg(long, value_name = "FILE", value_parser = args::out_file)]
    pub report: Option<OutFile>,
    /// Write the mapped, re-segmented demos here (JSONL).
    #[arg(long, value_name = "FILE", value_parser = args::out_file)]
    pub demos_out: Option<OutFile>,
    /// Regeneration rounds after the first proposal.
    #[arg(long, default_value_t = 3, allow_negative_numbers = true, value_parser = clap::value_parser!(u32).range(0..=100))]
    pub rounds: u32,
    /// Regenerate a behavior when its error rate exceeds this.
    #[arg(long, default_value_t = 0.2, allow_negative_numbers = true, value_parser = args::probability)]
    pub threshold: f64,
    /// Repairs per request for syntax, type and format problems.
    #[arg(long, default_value_t = 2, allow_negative_numbers = true, value_parser = clap::value_parser!(u32).range(0..=100))]
    pub repairs: u32,
    /// Skip the primitive-level checks in verification.
    #[arg(long)]
    pub no_primitives: bool,
    /// Drop the predicates no behavior uses from the library (default: keep and report them).
    #[arg(long)]
    pub prune_unused: bool,
    /// `json`: print the report on standard output instead of the summary.
    #[command(flatten)]
    pub format: ReportArgs,
    #[command(flatten)]
    pub model: ModelArgs,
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
pub fn store(m: &ModelArgs, io: &mut Io) -> Result<Box<dyn Store>, u8> {
    match m.cache.as_ref().map(args::OutDir::path) {
        Some(dir) => DirStore::new(dir).map(|s| Box::new(s) as Box<dyn Store>).map_err(|e| {
            let _ = writeln!(io.err, "error: cannot use the cache folder `{}`: {e}", dir.display());
            EXIT_USAGE
        }),
        None => Ok(Box::new(MemoryStore::default())),
    }
}

/// The client's configuration (clap has checked the numbers).
pub fn config(m: &ModelArgs) -> Config {
    let mut c = Config::new(&m.base_url, &m.model);
    c.offline = m.offline;
    c.temperature = m.temperature;
    c.seed = Some(m.seed);
    c.samples = m.samples;
    c.timeout = m.timeout;
    c.retries = m.retries;
    c
}

pub fn templates(m: &ModelArgs, io: &mut Io) -> Result<Templates, u8> {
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

pub fn run(o: &ProposeArgs, io: &mut Io) -> u8 {
    match run_inner(o, io) {
        Ok(code) | Err(code) => code,
    }
}

fn run_inner(o: &ProposeArgs, io: &mut Io) -> Result<u8, u8> {
    let files = super::demos::collect(&o.demos, io)?;
    let mut inputs: Vec<&Path> = vec![o.skeleton.as_path()];
    inputs.extend(o.problem.as_deref());
    inputs.extend(o.environment.as_deref());
    inputs.extend(files.iter().map(PathBuf::as_path));
    for out in [Some(&o.out), o.report.as_ref(), o.demos_out.as_ref()] {
        super::refuse_output_among_inputs(out, &inputs, io)?;
    }
    // The skeleton (and problem) checked first, its errors rendered at
    // their file, line and column as `bladec check` shows them.
    super::load::read_and_check(&o.skeleton, o.problem.as_deref(), io)?;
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
                    return Err(EXIT_ERRORS);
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
        // The exit-code table: bad input or a result that fails its check
        // is 1; the server, the prompts (files) are 2.
        match e {
            ProposeError::Skeleton(_) | ProposeError::Demo(_) | ProposeError::Predicates(_) => EXIT_ERRORS,
            ProposeError::Llm(_) | ProposeError::Prompt(_) => EXIT_USAGE,
        }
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
    match o.format.format {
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
    if !r.unknown_behaviors.is_empty() {
        let _ = writeln!(io.out, "behaviors the demos name and the skeleton lacks, proposed from their annotations: {}", r.unknown_behaviors.join(", "));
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
