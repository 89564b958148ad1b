//! What `verify`, `annotate` and `segment` share: loading the domain (and
//! an optional problem for objects), walking demo files, directories and
//! JSONL in fixed-size batches (`bladec_demo::corpus`; memory stays flat
//! however many demos a JSONL file holds), and printing bad demos with
//! file, line and field.

use super::EXIT_USAGE;
use crate::files::Files;
use crate::Io;
use bladec_compiler::ir::{Domain, Problem};
use bladec_demo::corpus::BatchError;
pub use bladec_demo::corpus::{Batch, Item};
pub use bladec_demo::report::BadDemo as Bad;
use std::path::{Path, PathBuf};

pub struct Loaded {
    /// The domain's text, for source context in messages.
    pub files: Files,
    pub domain: Domain,
    pub problem: Option<Problem>,
}

/// Reads and checks the domain (and the problem, if any); errors are
/// rendered and become the exit code.
pub fn load(domain: &Path, problem: Option<&Path>, io: &mut Io) -> Result<Loaded, u8> {
    let (files, d, p) = super::load::read_and_check(domain, problem, io)?;
    let Some(d) = d else {
        let _ = writeln!(io.err, "error: `{}` defines no domain", domain.display());
        return Err(EXIT_USAGE);
    };
    if problem.is_some() && p.is_none() {
        let _ = writeln!(io.err, "error: the problem file defines no problem");
        return Err(EXIT_USAGE);
    }
    Ok(Loaded { files, domain: d, problem: p })
}

/// Printing a bad demo on standard error, rustc-style.
pub trait PrintBad {
    fn print(&self, io: &mut Io);
}

impl PrintBad for Bad {
    fn print(&self, io: &mut Io) {
        let at = match self.error.line {
            Some(l) => format!("{}:{l}", self.file),
            None => self.file.clone(),
        };
        let _ = writeln!(io.err, "error[{}]: {at}: {}", self.error.code, self.error);
        if let Some(h) = &self.error.hint {
            let _ = writeln!(io.err, "  = help: {h}");
        }
    }
}

/// Expands directories into their `.json` and `.jsonl` files (sorted),
/// warning about directories without any; files are taken as given.
pub fn collect(paths: &[PathBuf], io: &mut Io) -> Result<Vec<PathBuf>, u8> {
    let found = bladec_demo::corpus::collect(paths).map_err(|why| {
        let _ = writeln!(io.err, "{why}");
        EXIT_USAGE
    })?;
    for p in &found.empty_dirs {
        let _ = writeln!(io.err, "warning: `{}` holds no .json or .jsonl demo files", p.display());
    }
    Ok(found.files)
}

/// Calls `f` on batches of demos in file and line order
/// (`bladec_demo::corpus::batches`); an unreadable file is a usage/IO error.
pub fn batches(files: &[PathBuf], io: &mut Io, mut f: impl FnMut(&Batch, &mut Io) -> Result<(), u8>) -> Result<(), u8> {
    let walked = bladec_demo::corpus::batches(files, |batch| f(batch, io));
    match walked {
        Ok(()) => Ok(()),
        Err(BatchError::Stopped(code)) => Err(code),
        Err(BatchError::Read(why)) => {
            let _ = writeln!(io.err, "{why}");
            Err(EXIT_USAGE)
        }
    }
}
