//! Reading a demo corpus from disk: directories expanded into their `.json`
//! and `.jsonl` files, and the files walked in fixed-size batches of one
//! reused text buffer (memory flat in the number of demos), a reader
//! thread filling the next batch while the caller works on this one. The
//! only IO of this crate; it never prints: what goes wrong comes back as a
//! message for the caller (the CLI, the Python package) to show.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};

/// Demos handed to the caller per batch.
pub const BATCH: usize = 4096;

/// One demo's text and where it came from.
#[derive(Clone, Copy, Debug)]
pub struct Item<'a> {
    pub file: &'a str,
    /// The 1-based line of a JSONL record; `None` for a whole `.json` file.
    pub line: Option<u32>,
    pub text: &'a str,
}

/// Up to [`BATCH`] demos in one reused text buffer, so that reading a
/// large JSONL file allocates nothing per line.
#[derive(Debug, Default)]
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

    pub fn is_empty(&self) -> bool {
        self.spans.is_empty()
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

/// The demo files named by some paths.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Collected {
    /// Files in the order given, each directory's sorted.
    pub files: Vec<PathBuf>,
    /// Directories that held no demo file (worth a warning).
    pub empty_dirs: Vec<PathBuf>,
}

/// Expands directories into their `.json` and `.jsonl` files (sorted);
/// files are taken as given. Fails on an unreadable directory.
pub fn collect(paths: &[PathBuf]) -> Result<Collected, String> {
    let mut out = Collected::default();
    for p in paths {
        if p.is_dir() {
            let entries = std::fs::read_dir(p).map_err(|e| format!("error: cannot read directory `{}`: {e}", p.display()))?;
            let mut found: Vec<PathBuf> = entries
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.is_file() && f.extension().is_some_and(|x| x == "json" || x == "jsonl"))
                .collect();
            found.sort();
            if found.is_empty() {
                out.empty_dirs.push(p.clone());
            }
            out.files.extend(found);
        } else {
            out.files.push(p.clone());
        }
    }
    Ok(out)
}

/// Why [`batches`] ended early.
#[derive(Debug, PartialEq, Eq)]
pub enum BatchError<E> {
    /// A file could not be read: the message names it (and the line).
    Read(String),
    /// The caller's function stopped the walk.
    Stopped(E),
}

/// Calls `f` on batches of at most [`BATCH`] demos, in file and line order.
/// A reader thread fills the next batch while `f` works on this one, so
/// reading and splitting lines overlaps the work on the demos.
pub fn batches<E>(files: &[PathBuf], mut f: impl FnMut(&Batch) -> Result<(), E>) -> Result<(), BatchError<E>> {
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
                    f(&batch).map_err(BatchError::Stopped)?;
                    let _ = give_back.send(batch);
                }
                Err(why) => return Err(BatchError::Read(why)),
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
        let file = match std::fs::File::open(path) {
            Ok(f) => f,
            Err(e) => fail!(cannot(path, e, None)),
        };
        let mut reader = BufReader::with_capacity(1 << 20, file);
        if path.extension().is_some_and(|x| x == "jsonl") {
            let mut line = 0usize;
            loop {
                line += 1;
                let start = batch.buf.len();
                let n = match reader.read_line(&mut batch.buf) {
                    Ok(n) => n,
                    Err(e) => fail!(cannot(path, e, Some(line))),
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
                fail!(cannot(path, e, None));
            }
            batch.spans.push((fi, None, start, batch.buf.len()));
            if batch.full() {
                ship!();
            }
        }
    }
    if !batch.is_empty() {
        let _ = full.send(Ok(batch));
    }
}

fn cannot(path: &Path, e: std::io::Error, line: Option<usize>) -> String {
    let at = line.map(|l| format!(" at line {l}")).unwrap_or_default();
    let why = if e.kind() == std::io::ErrorKind::InvalidData { "not UTF-8 text".to_string() } else { e.to_string() };
    format!("error: cannot read `{}`{at}: {why}", path.display())
}
