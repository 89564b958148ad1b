//! The one error of policy learning: what went wrong, in which file and
//! where in it when known, and a hint.

use std::fmt;
use std::path::{Path, PathBuf};

#[derive(Clone, Debug, PartialEq)]
pub struct PolicyError {
    pub file: Option<PathBuf>,
    /// 1-based line in `file` (a JSONL record, a CSV row).
    pub line: Option<usize>,
    pub message: String,
    pub hint: Option<String>,
}

impl PolicyError {
    pub fn new(message: impl Into<String>) -> Self {
        PolicyError { file: None, line: None, message: message.into(), hint: None }
    }

    pub fn at(file: &Path, line: Option<usize>, message: impl Into<String>) -> Self {
        PolicyError { file: Some(file.to_path_buf()), line, message: message.into(), hint: None }
    }

    pub fn hint(mut self, hint: impl Into<String>) -> Self {
        self.hint = Some(hint.into());
        self
    }
}

impl fmt::Display for PolicyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (&self.file, self.line) {
            (Some(p), Some(l)) => write!(f, "{}:{l}: ", p.display())?,
            (Some(p), None) => write!(f, "{}: ", p.display())?,
            _ => {}
        }
        f.write_str(&self.message)?;
        if let Some(h) = &self.hint {
            write!(f, "\n  help: {h}")?;
        }
        Ok(())
    }
}

impl std::error::Error for PolicyError {}
