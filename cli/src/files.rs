//! The files of one CLI run: paths and texts by `FileId`. File 0 is the
//! built-in stdlib, so diagnostics may point into it. Every input is read
//! through [`read_text`]: only regular files (a FIFO would block, a device
//! such as `/dev/zero` never ends), at most [`MAX_INPUT_BYTES`] whatever
//! the file system reports, and invalid UTF-8 located by line and column.

use bladec_compiler::stdlib::{STDLIB_FILE, STDLIB_PATH, STDLIB_TEXT};
use bladec_grammar::{FileId, LineIndex};
use std::io::Read;
use std::path::Path;

/// The largest source file read, 512 MiB: spans are 32-bit byte offsets,
/// and a domain or problem this large is a mistake rather than a task.
pub const MAX_INPUT_BYTES: u64 = 512 << 20;

pub struct SourceFile {
    pub path: String,
    pub text: String,
    pub lines: LineIndex,
}

pub struct Files {
    files: Vec<SourceFile>,
}

pub use bladec_demo::corpus::{open_regular, ReadError, ReadFailure};

/// Reads at most `cap` bytes of a regular file; more is an error.
pub fn read_bytes(path: &Path, cap: u64) -> Result<Vec<u8>, ReadError> {
    let err = |failure| ReadError { path: path.to_owned(), failure };
    let file = open_regular(path).map_err(err)?;
    let mut bytes = Vec::new();
    // One byte past the cap tells a file of exactly `cap` bytes from a larger one.
    file.take(cap + 1).read_to_end(&mut bytes).map_err(|e| err(ReadFailure::Io(e)))?;
    if bytes.len() as u64 > cap {
        return Err(err(ReadFailure::TooLarge(cap)));
    }
    Ok(bytes)
}

/// Where the first invalid UTF-8 byte is: 1-based line and column (in characters).
pub fn utf8_error_position(bytes: &[u8], e: &std::str::Utf8Error) -> (usize, usize) {
    let valid = &bytes[..e.valid_up_to()];
    let line_start = valid.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    let line = valid.iter().filter(|&&b| b == b'\n').count() + 1;
    // The prefix is valid UTF-8 by definition of `valid_up_to`.
    let column = std::str::from_utf8(&valid[line_start..]).map_or(0, |s| s.chars().count()) + 1;
    (line, column)
}

/// Reads a regular file of at most [`MAX_INPUT_BYTES`] as UTF-8 text.
pub fn read_text(path: &Path) -> Result<String, ReadError> {
    let bytes = read_bytes(path, MAX_INPUT_BYTES)?;
    String::from_utf8(bytes).map_err(|e| {
        let (line, column) = utf8_error_position(e.as_bytes(), &e.utf8_error());
        ReadError { path: path.to_owned(), failure: ReadFailure::NotUtf8 { line, column } }
    })
}

impl Default for Files {
    fn default() -> Self {
        Self::new()
    }
}

impl Files {
    pub fn new() -> Self {
        let stdlib = SourceFile { path: STDLIB_PATH.to_string(), text: STDLIB_TEXT.to_string(), lines: LineIndex::new(STDLIB_TEXT) };
        debug_assert_eq!(STDLIB_FILE, FileId(0));
        Files { files: vec![stdlib] }
    }

    pub fn add(&mut self, path: String, text: String) -> FileId {
        let lines = LineIndex::new(&text);
        self.files.push(SourceFile { path, text, lines });
        FileId(self.files.len() as u32 - 1)
    }

    pub fn read(&mut self, path: &Path) -> Result<FileId, ReadError> {
        let text = read_text(path)?;
        Ok(self.add(path.display().to_string(), text))
    }

    pub fn get(&self, id: FileId) -> &SourceFile {
        &self.files[id.0 as usize]
    }

    pub fn iter(&self) -> impl Iterator<Item = (FileId, &SourceFile)> {
        self.files.iter().enumerate().map(|(i, f)| (FileId(i as u32), f))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn invalid_utf8_is_located_by_line_and_column() {
        let bytes = b"(define\n  (d\xc3\xa9 \xff)".to_vec();
        let e = std::str::from_utf8(&bytes).expect_err("invalid");
        assert_eq!(utf8_error_position(&bytes, &e), (2, 7));
    }

    #[cfg(unix)]
    #[test]
    fn only_regular_files_are_read() {
        let e = read_text(Path::new("/dev/zero")).expect_err("a device is refused");
        assert!(e.to_string().contains("a device, not a regular file"), "{e}");
        let e = read_text(&std::env::temp_dir()).expect_err("a folder is refused");
        assert!(e.to_string().contains("a directory"), "{e}");
    }

    #[test]
    fn the_read_cap_does_not_trust_the_reported_size() {
        let p = std::env::temp_dir().join(format!("bladec-cap-{}.txt", std::process::id()));
        std::fs::write(&p, "0123456789").expect("temp is writable");
        assert!(read_bytes(&p, 10).is_ok());
        assert!(matches!(read_bytes(&p, 9), Err(ReadError { failure: ReadFailure::TooLarge(9), .. })));
        let _ = std::fs::remove_file(&p);
    }
}
