//! The one error type of learning: what went wrong, where (a file, and a
//! line when there is one), and a hint.

use std::fmt;
use std::path::{Path, PathBuf};

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LearnError {
    pub file: Option<PathBuf>,
    pub line: Option<usize>,
    pub message: String,
    pub help: Option<String>,
}

impl LearnError {
    pub fn new(message: impl Into<String>) -> Self {
        LearnError { file: None, line: None, message: message.into(), help: None }
    }

    pub fn at(file: &Path, line: Option<usize>, message: impl Into<String>) -> Self {
        LearnError { file: Some(file.to_path_buf()), line, message: message.into(), help: None }
    }

    pub fn help(mut self, help: impl Into<String>) -> Self {
        self.help = Some(help.into());
        self
    }
}

impl fmt::Display for LearnError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (&self.file, self.line) {
            (Some(p), Some(l)) => write!(f, "{}:{l}: ", p.display())?,
            (Some(p), None) => write!(f, "{}: ", p.display())?,
            _ => {}
        }
        f.write_str(&self.message)?;
        if let Some(h) = &self.help {
            write!(f, "\n  help: {h}")?;
        }
        Ok(())
    }
}

impl std::error::Error for LearnError {}

impl From<bladec_runtime::RuntimeError> for LearnError {
    fn from(e: bladec_runtime::RuntimeError) -> Self {
        LearnError::new(e.message())
    }
}

impl From<bladec_runtime::manifest::ManifestError> for LearnError {
    fn from(e: bladec_runtime::manifest::ManifestError) -> Self {
        LearnError { file: Some(e.file), line: Some(e.line), message: format!("column {}: {}", e.column, e.message), help: e.help }
    }
}
