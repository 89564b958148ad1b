//! What `verify`, `annotate` and `segment` share: loading the domain (and
//! an optional problem for objects), walking demo files, directories and
//! JSONL in fixed-size batches (so memory stays flat however many demos a
//! JSONL file holds), reporting bad demos with file, line and field, and an
//! atomic streaming writer.

use super::EXIT_USAGE;
use crate::files::Files;
use crate::Io;
use bladec_compiler::ir::{Domain, Problem};
use bladec_demo::DemoError;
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
        let _ = writeln!(io.err, "error[{}]: {at}: {}", self.error.code, self.error);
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
            let mut found: Vec<PathBuf> = entries
                .filter_map(|e| e.ok().map(|e| e.path()))
                // One rule for the CLI and the editor: `.json`/`.jsonl`, not the simulator's `*.features.jsonl`.
                .filter(|f| f.is_file() && bladec_demo::is_demo_file_name(f))
                .collect();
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
/// A reader thread fills the next batch while `f` works on this one, so
/// reading and splitting lines overlaps the work on the demos.
pub fn batches(files: &[PathBuf], io: &mut Io, mut f: impl FnMut(&Batch, &mut Io) -> Result<(), u8>) -> Result<(), u8> {
    use std::sync::mpsc::{channel, sync_channel};
    let names: Vec<String> = files.iter().map(|p| p.display().to_string()).collect();
    std::thread::scope(|scope| {
        let (full, filled) = sync_channel::<Result<Batch, String>>(1);
        let (give_back, spare) = channel::<Batch>();
        for _ in 0..2 {
            // Room for a typical batch up front: growing the buffer by
            // doubling costs fresh, zeroed pages each time.
            let _ = give_back.send(Batch { files: names.clone(), buf: String::with_capacity(16 << 20), spans: Vec::with_capacity(BATCH) });
        }
        scope.spawn(move || read_all(files, &full, &spare));
        for message in filled {
            match message {
                Ok(batch) => {
                    f(&batch, io)?;
                    let _ = give_back.send(batch);
                }
                Err(why) => {
                    let _ = writeln!(io.err, "{why}");
                    return Err(EXIT_USAGE);
                }
            }
        }
        Ok(())
    })
}

/// The reader thread: fills spare batches and sends them on, in order; an
/// unreadable file ends the reading with its message.
fn read_all(files: &[PathBuf], full: &std::sync::mpsc::SyncSender<Result<Batch, String>>, spare: &std::sync::mpsc::Receiver<Batch>) {
    let Ok(mut batch) = spare.recv() else { return };
    for (fi, path) in files.iter().enumerate() {
        let cannot = |e: std::io::Error, line: Option<usize>| {
            let at = line.map(|l| format!(" at line {l}")).unwrap_or_default();
            let why = if e.kind() == std::io::ErrorKind::InvalidData { "not UTF-8 text".to_string() } else { e.to_string() };
            format!("error: cannot read `{}`{at}: {why}", path.display())
        };
        macro_rules! fail {
            ($e:expr) => {{
                let _ = full.send(Err($e));
                return;
            }};
        }
        // Hands on a full batch and takes the next spare one.
        macro_rules! ship {
            () => {{
                if full.send(Ok(batch)).is_err() {
                    return;
                }
                batch = match spare.recv() {
                    Ok(b) => b,
                    Err(_) => return,
                };
                batch.clear();
            }};
        }
        // Only regular files: a FIFO would block and a device never end.
        let file = match crate::files::open_regular(path) {
            Ok(f) => f,
            Err(crate::files::ReadFailure::Io(e)) => fail!(cannot(e, None)),
            Err(other) => fail!(crate::files::ReadError { path: path.clone(), failure: other }.to_string().replacen("cannot", "error: cannot", 1)),
        };
        let mut reader = BufReader::with_capacity(1 << 20, file);
        if path.extension().is_some_and(|x| x == "jsonl") {
            let mut line = 0usize;
            loop {
                line += 1;
                let start = batch.buf.len();
                let n = match reader.read_line(&mut batch.buf) {
                    Ok(n) => n,
                    Err(e) => fail!(cannot(e, Some(line))),
                };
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
                    ship!();
                }
            }
        } else {
            let start = batch.buf.len();
            if let Err(e) = std::io::Read::read_to_string(&mut reader, &mut batch.buf) {
                fail!(cannot(e, None));
            }
            batch.spans.push((fi, None, start, batch.buf.len()));
            if batch.full() {
                ship!();
            }
        }
    }
    if batch.len() > 0 {
        let _ = full.send(Ok(batch));
    }
}
