//! The files of one CLI run: paths and texts by `FileId`. File 0 is the
//! built-in stdlib, so diagnostics may point into it.

use bladec_compiler::stdlib::{STDLIB_FILE, STDLIB_PATH, STDLIB_TEXT};
use bladec_grammar::{FileId, LineIndex};
use std::path::{Path, PathBuf};

pub struct SourceFile {
    pub path: String,
    pub text: String,
    pub lines: LineIndex,
}

pub struct Files {
    files: Vec<SourceFile>,
}

/// A file that could not be read: an IO error, reported with exit code 2.
#[derive(Debug)]
pub struct ReadError {
    pub path: PathBuf,
    pub error: std::io::Error,
}

impl std::fmt::Display for ReadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let why = match self.error.kind() {
            std::io::ErrorKind::NotFound => "no such file".to_string(),
            std::io::ErrorKind::PermissionDenied => "permission denied".to_string(),
            std::io::ErrorKind::IsADirectory => "it is a directory".to_string(),
            std::io::ErrorKind::InvalidData => format!("not UTF-8 text ({})", self.error),
            _ => self.error.to_string(),
        };
        write!(f, "cannot read `{}`: {why}", self.path.display())
    }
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
        let bytes = std::fs::read(path).map_err(|error| ReadError { path: path.to_owned(), error })?;
        let text = String::from_utf8(bytes)
            .map_err(|e| ReadError { path: path.to_owned(), error: std::io::Error::new(std::io::ErrorKind::InvalidData, e.utf8_error()) })?;
        Ok(self.add(path.display().to_string(), text))
    }

    pub fn get(&self, id: FileId) -> &SourceFile {
        &self.files[id.0 as usize]
    }

    pub fn iter(&self) -> impl Iterator<Item = (FileId, &SourceFile)> {
        self.files.iter().enumerate().map(|(i, f)| (FileId(i as u32), f))
    }
}
