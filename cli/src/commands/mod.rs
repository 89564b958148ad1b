//! One module per subcommand.

pub mod annotate;
pub mod artifacts;
pub mod check;
pub mod demos;
pub mod eval;
pub mod explain;
pub mod fmt;
pub mod graph;
pub mod label_parquet;
pub mod load;
pub mod plan;
pub mod progress;
pub mod score;
pub mod segment;
pub mod sim;
pub mod train;
pub mod validate;
pub mod verify;

use crate::{ColorChoice, Io};

pub const EXIT_OK: u8 = 0;
pub const EXIT_ERRORS: u8 = 1;
pub const EXIT_USAGE: u8 = 2;

/// Reads `path` into `files`; an unreadable file is reported as a usage/IO error.
pub fn read(files: &mut crate::files::Files, path: &std::path::Path, io: &mut Io) -> Result<bladec_grammar::FileId, u8> {
    files.read(path).map_err(|e| {
        let _ = writeln!(io.err, "error: {e}");
        EXIT_USAGE
    })
}

pub fn use_color(choice: ColorChoice, io: &Io) -> bool {
    match choice {
        ColorChoice::Always => true,
        ColorChoice::Never => false,
        ColorChoice::Auto => io.err_is_terminal && std::env::var_os("NO_COLOR").is_none(),
    }
}
