//! Files learning writes, each through a temporary sibling renamed into
//! place, so a crash mid-way leaves the previous file or the new one,
//! never half of either. (The CLI's own outputs go through its
//! `atomic.rs`; this crate sits below the CLI and writes model files and
//! the domain copy itself.)

use crate::error::LearnError;
use std::path::{Path, PathBuf};

/// The temporary sibling `path` is written through.
pub fn staging(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    path.with_file_name(format!(".{name}.bladec-{}.tmp", std::process::id()))
}

/// Moves a finished temporary file onto `path` (and removes it on failure).
pub fn commit(tmp: &Path, path: &Path) -> Result<(), LearnError> {
    std::fs::rename(tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(tmp);
        LearnError::at(path, None, format!("cannot write: {e}"))
    })
}

/// Writes `bytes` to `path` atomically.
pub fn write(path: &Path, bytes: &[u8]) -> Result<(), LearnError> {
    let tmp = staging(path);
    std::fs::write(&tmp, bytes).map_err(|e| LearnError::at(path, None, format!("cannot write: {e}")))?;
    commit(&tmp, path)
}
