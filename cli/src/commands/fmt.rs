//! `bladec fmt FILE...`: print, rewrite (`--write`, atomically) or verify
//! (`--check`) the canonical layout. Files with syntax errors are never
//! rewritten; their diagnostics are shown instead.

use super::{EXIT_ERRORS, EXIT_OK, EXIT_USAGE};
use crate::files::Files;
use crate::{render, Io};
use bladec_compiler::fmt::{format_file, FormatError, FormatOptions};
use std::path::PathBuf;

pub fn run(paths: &[PathBuf], write: bool, check: bool, width: usize, io: &mut Io) -> u8 {
    let opts = FormatOptions { width, ..FormatOptions::default() };
    let mut files = Files::new();
    let mut status = EXIT_OK;
    for path in paths {
        let id = match super::read(&mut files, path, io) {
            Ok(id) => id,
            Err(code) => return code,
        };
        let text = &files.get(id).text;
        match format_file(id, text, &opts) {
            Ok(formatted) => {
                if check {
                    if &formatted != text {
                        let _ = writeln!(io.err, "{} is not formatted", path.display());
                        status = EXIT_ERRORS;
                    }
                } else if write {
                    if &formatted != text {
                        // Replaced only if the file still holds what was formatted (an editor may have saved meanwhile).
                        let written = crate::atomic::AtomicFile::replacing(path, text.as_bytes()).and_then(|mut f| {
                            std::io::Write::write_all(&mut f, formatted.as_bytes())?;
                            f.commit()
                        });
                        if let Err(e) = written {
                            let _ = writeln!(io.err, "error: cannot write `{}`: {e}", path.display());
                            return EXIT_USAGE;
                        }
                    }
                } else {
                    let _ = write!(io.out, "{formatted}");
                }
            }
            Err(FormatError::Syntax(diags)) => {
                status = EXIT_ERRORS;
                let mut human = render::Human::new(&files, io.color());
                for d in &diags {
                    let _ = human.write(d, io.err);
                }
                let _ = writeln!(io.err, "error: `{}` has syntax errors and was not formatted", path.display());
            }
        }
    }
    status
}
