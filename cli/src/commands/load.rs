//! Reading and checking a domain and one problem, for the commands that
//! need their IR (`plan`, `validate`, `ground`). Errors are rendered and
//! turned into the exit code; warnings are left to `bladec check`.

use super::{EXIT_ERRORS, EXIT_USAGE};
use crate::files::Files;
use crate::{render, Io};
use bladec_compiler::ir::{Domain, Problem};
use bladec_compiler::{check, Input};
use std::path::Path;

pub struct Loaded {
    pub files: Files,
    pub domain: Domain,
    pub problem: Problem,
}

pub fn domain_and_problem(domain: &Path, problem: &Path, io: &mut Io) -> Result<Loaded, u8> {
    let mut files = Files::new();
    let mut ids = Vec::new();
    for path in [domain, problem] {
        ids.push(super::read(&mut files, path, io)?);
    }
    let analysis = check(Input { file: ids[0], text: &files.get(ids[0]).text }, &[Input { file: ids[1], text: &files.get(ids[1]).text }]);
    if analysis.error_count() > 0 {
        for d in analysis.diagnostics.iter().filter(|d| d.is_error()) {
            let _ = render::human(&files, d, io.err_is_terminal, io.err);
        }
        let _ = writeln!(io.err, "error: the domain or problem has errors (see `bladec check`)");
        return Err(EXIT_ERRORS);
    }
    let (Some(domain), Some(problem)) = (analysis.domain, analysis.problems.into_iter().next()) else {
        let _ = writeln!(io.err, "error: expected a domain and a problem");
        return Err(EXIT_USAGE);
    };
    Ok(Loaded { files, domain, problem })
}
