//! Reading a demo corpus from disk: directories expanded into their `.json`
//! and `.jsonl` files (only regular files are read: a FIFO would block, a
//! device never end), and the files walked in fixed-size batches of one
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
            let mut found: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).filter(|f| f.is_file() && crate::is_demo_file_name(f)).collect();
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
        // Only regular files: a FIFO would block and a device never end.
        let file = match open_regular(path) {
            Ok(f) => f,
            Err(ReadFailure::Io(e)) => fail!(cannot(path, e, None)),
            Err(failure) => fail!(format!("error: {}", ReadError { path: path.to_path_buf(), failure })),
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

/// Why a file could not be read (reported with exit code 2).
#[derive(Debug)]
pub enum ReadFailure {
    Io(std::io::Error),
    /// Not a regular file: what it is instead.
    NotRegular(&'static str),
    TooLarge(u64),
    /// Invalid UTF-8 at this 1-based line and column (characters).
    NotUtf8 {
        line: usize,
        column: usize,
    },
}

/// A file that could not be read: an IO error, reported with exit code 2.
#[derive(Debug)]
pub struct ReadError {
    pub path: PathBuf,
    pub failure: ReadFailure,
}

impl std::fmt::Display for ReadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let p = self.path.display();
        match &self.failure {
            ReadFailure::Io(e) => {
                let why = match e.kind() {
                    std::io::ErrorKind::NotFound => "no such file".to_string(),
                    std::io::ErrorKind::PermissionDenied => "permission denied".to_string(),
                    std::io::ErrorKind::IsADirectory => "it is a directory".to_string(),
                    _ => e.to_string(),
                };
                write!(f, "cannot read `{p}`: {why}")
            }
            ReadFailure::NotRegular(what) => write!(f, "cannot read `{p}`: it is {what}, not a regular file (bladec reads only regular files)"),
            ReadFailure::TooLarge(cap) => write!(f, "cannot read `{p}`: it is larger than {} MiB, the most bladec reads from one file", cap >> 20),
            ReadFailure::NotUtf8 { line, column } => write!(f, "cannot read `{p}`: not UTF-8 text: invalid byte at {p}:{line}:{column}"),
        }
    }
}

/// What a path that is not a regular file is, for the message.
fn kind_of(meta: &std::fs::Metadata) -> Option<&'static str> {
    let t = meta.file_type();
    if t.is_file() {
        return None;
    }
    if t.is_dir() {
        return Some("a directory");
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return Some("a named pipe (FIFO)");
        }
        if t.is_char_device() || t.is_block_device() {
            return Some("a device");
        }
        if t.is_socket() {
            return Some("a socket");
        }
    }
    Some("not a plain file")
}

/// Opens `path` for reading if it is a regular file (links followed).
pub fn open_regular(path: &Path) -> Result<std::fs::File, ReadFailure> {
    let meta = std::fs::metadata(path).map_err(ReadFailure::Io)?;
    if let Some(what) = kind_of(&meta) {
        return Err(ReadFailure::NotRegular(what));
    }
    let file = std::fs::File::open(path).map_err(ReadFailure::Io)?;
    // The path may have been swapped between the two calls: check what was opened.
    let meta = file.metadata().map_err(ReadFailure::Io)?;
    if let Some(what) = kind_of(&meta) {
        return Err(ReadFailure::NotRegular(what));
    }
    Ok(file)
}
