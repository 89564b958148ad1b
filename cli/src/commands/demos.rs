//! What `verify`, `annotate` and `segment` share: loading the domain (and
//! an optional problem for objects), walking demo files, directories and
//! JSONL in fixed-size batches (so memory stays flat however many demos a
//! JSONL file holds), reporting bad demos with file, line and field, and an
//! atomic streaming writer.

use super::EXIT_USAGE;
use crate::files::Files;
use crate::Io;
use bladec_compiler::demo::DemoError;
use bladec_compiler::ir::{Domain, Problem};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};

/// Demos handled per parallel batch.
pub const BATCH: usize = 4096;

pub struct Loaded {
    /// The domain's text, for source context in messages.
    pub files: Files,
    pub domain: Domain,
    pub problem: Option<Problem>,
}

/// Reads and checks the domain (and the problem, if any); errors are
/// rendered and become the exit code.
pub fn load(domain: &Path, problem: Option<&Path>, io: &mut Io) -> Result<Loaded, u8> {
    let (files, d, p) = super::load::read_and_check(domain, problem, io)?;
    let Some(d) = d else {
        let _ = writeln!(io.err, "error: `{}` defines no domain", domain.display());
        return Err(EXIT_USAGE);
    };
    if problem.is_some() && p.is_none() {
        let _ = writeln!(io.err, "error: the problem file defines no problem");
        return Err(EXIT_USAGE);
    }
    Ok(Loaded { files, domain: d, problem: p })
}

/// One demo's text and where it came from.
#[derive(Clone, Copy)]
pub struct Item<'a> {
    pub file: &'a str,
    /// The 1-based line of a JSONL record; `None` for a whole `.json` file.
    pub line: Option<u32>,
    pub text: &'a str,
}

/// Up to [`BATCH`] demos in one reused text buffer, so that reading a
/// large JSONL file allocates nothing per line.
#[derive(Default)]
pub struct Batch {
    files: Vec<String>,
    buf: String,
    /// (file, line, start, end) into `buf`.
    spans: Vec<(usize, Option<u32>, usize, usize)>,
}

impl Batch {
    pub fn items(&self) -> Vec<Item<'_>> {
        self.spans.iter().map(|&(f, line, a, b)| Item { file: &self.files[f], line, text: &self.buf[a..b] }).collect()
    }

    pub fn len(&self) -> usize {
        self.spans.len()
    }

    pub fn bytes(&self) -> u64 {
        self.buf.len() as u64
    }

    fn full(&self) -> bool {
        self.spans.len() >= BATCH || self.buf.len() >= 64 << 20
    }

    fn clear(&mut self) {
        self.buf.clear();
        self.spans.clear();
    }
}

/// A demo that failed, located: `error.line` is the line in the file.
#[derive(serde::Serialize)]
pub struct Bad {
    pub file: String,
    #[serde(flatten)]
    pub error: DemoError,
}

impl Bad {
    pub fn new(item: &Item<'_>, error: DemoError) -> Self {
        let line = match (item.line, error.line) {
            (Some(l), Some(inner)) => Some(l + inner - 1),
            (Some(l), None) => Some(l),
            (None, inner) => inner,
        };
        Bad { file: item.file.to_string(), error: DemoError { line, ..error } }
    }

    pub fn print(&self, io: &mut Io) {
        let at = match self.error.line {
            Some(l) => format!("{}:{l}", self.file),
            None => self.file.clone(),
        };
        let _ = writeln!(io.err, "error: {at}: {}", self.error);
        if let Some(h) = &self.error.hint {
            let _ = writeln!(io.err, "  = help: {h}");
        }
    }
}

/// Expands directories into their `.json` and `.jsonl` files (sorted);
/// files are taken as given.
pub fn collect(paths: &[PathBuf], io: &mut Io) -> Result<Vec<PathBuf>, u8> {
    let mut out = Vec::new();
    for p in paths {
        if p.is_dir() {
            let entries = std::fs::read_dir(p).map_err(|e| {
                let _ = writeln!(io.err, "error: cannot read directory `{}`: {e}", p.display());
                EXIT_USAGE
            })?;
            let mut found: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).filter(|f| f.is_file() && f.extension().is_some_and(|x| x == "json" || x == "jsonl")).collect();
            found.sort();
            if found.is_empty() {
                let _ = writeln!(io.err, "warning: `{}` holds no .json or .jsonl demo files", p.display());
            }
            out.extend(found);
        } else {
            out.push(p.clone());
        }
    }
    Ok(out)
}

/// Calls `f` on batches of at most [`BATCH`] demos, in file and line order.
pub fn batches(files: &[PathBuf], io: &mut Io, mut f: impl FnMut(&Batch, &mut Io) -> Result<(), u8>) -> Result<(), u8> {
    // Room for a typical batch up front: growing the buffer by doubling
    // costs fresh, zeroed pages each time.
    let mut batch = Batch { buf: String::with_capacity(16 << 20), ..Batch::default() };
    for path in files {
        let name = path.display().to_string();
        let cannot = |e: std::io::Error, line: Option<usize>, io: &mut Io| {
            let at = line.map(|l| format!(" at line {l}")).unwrap_or_default();
            let why = if e.kind() == std::io::ErrorKind::InvalidData { "not UTF-8 text".to_string() } else { e.to_string() };
            let _ = writeln!(io.err, "error: cannot read `{name}`{at}: {why}");
            EXIT_USAGE
        };
        let file = std::fs::File::open(path).map_err(|e| cannot(e, None, io))?;
        batch.files.push(name.clone());
        let fi = batch.files.len() - 1;
        let mut reader = BufReader::with_capacity(1 << 20, file);
        if path.extension().is_some_and(|x| x == "jsonl") {
            let mut line = 0usize;
            loop {
                line += 1;
                let start = batch.buf.len();
                let n = reader.read_line(&mut batch.buf).map_err(|e| cannot(e, Some(line), io))?;
                if n == 0 {
                    break;
                }
                let text = batch.buf[start..].trim_end_matches(['\n', '\r']);
                if text.trim().is_empty() {
                    batch.buf.truncate(start);
                    continue;
                }
                let end = start + text.len();
                batch.spans.push((fi, Some(line as u32), start, end));
                if batch.full() {
                    f(&batch, io)?;
                    batch.clear();
                }
            }
        } else {
            let start = batch.buf.len();
            std::io::Read::read_to_string(&mut reader, &mut batch.buf).map_err(|e| cannot(e, None, io))?;
            batch.spans.push((fi, None, start, batch.buf.len()));
            if batch.full() {
                f(&batch, io)?;
                batch.clear();
            }
        }
    }
    if batch.len() > 0 {
        f(&batch, io)?;
    }
    Ok(())
}
