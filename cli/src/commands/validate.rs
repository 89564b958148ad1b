//! `bladec validate DOMAIN PROBLEM PLAN` (being written).

use crate::{Format, Io};
use std::path::Path;

pub fn run(_domain: &Path, _problem: &Path, _plan: &Path, _format: Format, _all_levels: bool, io: &mut Io) -> u8 {
    let _ = writeln!(io.err, "error: validate is not implemented yet");
    super::EXIT_USAGE
}
