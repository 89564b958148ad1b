//! `bladec fmt FILE...` (placeholder until the formatter lands).

use std::path::PathBuf;

pub fn run(_files: &[PathBuf], _write: bool, _check: bool, _width: usize) -> u8 {
    eprintln!("error: fmt is not wired yet");
    2
}
