//! `bladec fmt FILE...` (placeholder until the formatter lands).

use crate::Io;
use std::path::PathBuf;

pub fn run(_files: &[PathBuf], _write: bool, _check: bool, _width: usize, io: &mut Io) -> u8 {
    let _ = writeln!(io.err, "error: fmt is not wired yet");
    2
}
