//! One module per subcommand.

pub mod annotate;
pub mod artifacts;
pub mod check;
pub mod demos;
pub mod eval;
pub mod explain;
pub mod fmt;
pub mod goal;
pub mod graph;
pub mod label_parquet;
pub mod load;
pub mod plan;
pub mod progress;
pub mod propose;
pub mod score;
pub mod segment;
pub mod sim;
pub mod train;
pub mod validate;
pub mod verify;
pub mod watchdog;

use crate::Io;

pub use crate::exit::{FAILED as EXIT_ERRORS, OK as EXIT_OK, USAGE as EXIT_USAGE};

/// Reads `path` into `files`; an unreadable file is reported as a usage/IO error.
pub fn read(files: &mut crate::files::Files, path: &std::path::Path, io: &mut Io) -> Result<bladec_grammar::FileId, u8> {
    files.read(path).map_err(|e| {
        let _ = writeln!(io.err, "error: {e}");
        EXIT_USAGE
    })
}

/// Refuses an output file that is one of the inputs (writing it would
/// destroy what is being read): a usage error.
pub fn refuse_output_among_inputs(out: Option<&crate::args::OutFile>, inputs: &[&std::path::Path], io: &mut Io) -> Result<(), u8> {
    let Some(out) = out else { return Ok(()) };
    crate::args::output_is_not_an_input(out.path(), inputs).map_err(|e| {
        let _ = writeln!(io.err, "error: {e}");
        EXIT_USAGE
    })
}
