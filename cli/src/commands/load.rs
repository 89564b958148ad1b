//! Reading and checking a domain and one problem, for the commands that
//! need their IR (`plan`, `validate`, `ground`). Errors are rendered and
//! turned into the exit code; warnings are left to `bladec check`.

use super::{EXIT_ERRORS, EXIT_USAGE};
use crate::files::Files;
use crate::{render, Io};
use bladec_compiler::ir::{Domain, Problem};
use bladec_compiler::{check, Input};
use bladec_grammar::FileId;
use std::path::Path;

pub struct Loaded {
    pub files: Files,
    pub domain: Domain,
    pub problem: Problem,
}

pub fn domain_and_problem(domain: &Path, problem: &Path, io: &mut Io) -> Result<Loaded, u8> {
    let (files, domain, problem) = read_and_check(domain, Some(problem), io)?;
    let (Some(domain), Some(problem)) = (domain, problem) else {
        let _ = writeln!(io.err, "error: expected a domain and a problem");
        return Err(EXIT_USAGE);
    };
    Ok(Loaded { files, domain, problem })
}

/// Reads a domain and an optional problem and checks them; errors are
/// rendered and become the exit code. What the files define is left to the
/// caller to require.
pub fn read_and_check(domain: &Path, problem: Option<&Path>, io: &mut Io) -> Result<(Files, Option<Domain>, Option<Problem>), u8> {
    let mut files = Files::new();
    let d = super::read(&mut files, domain, io)?;
    let p = match problem {
        Some(p) => Some(super::read(&mut files, p, io)?),
        None => None,
    };
    check_files(files, d, p, io)
}

/// [`domain_and_problem`] for texts already in memory (a shipped scene's
/// files): `(name shown in messages, text)`.
pub fn texts_and_check(domain: (String, String), problem: (String, String), io: &mut Io) -> Result<Loaded, u8> {
    let mut files = Files::new();
    let d = files.add(domain.0, domain.1);
    let p = files.add(problem.0, problem.1);
    let (files, domain, problem) = check_files(files, d, Some(p), io)?;
    let (Some(domain), Some(problem)) = (domain, problem) else {
        let _ = writeln!(io.err, "error: expected a domain and a problem");
        return Err(EXIT_USAGE);
    };
    Ok(Loaded { files, domain, problem })
}

fn check_files(files: Files, d: FileId, p: Option<FileId>, io: &mut Io) -> Result<(Files, Option<Domain>, Option<Problem>), u8> {
    let inputs: Vec<Input> = p.iter().map(|&id| Input { file: id, text: &files.get(id).text }).collect();
    let analysis = check(Input { file: d, text: &files.get(d).text }, &inputs);
    if analysis.error_count() > 0 {
        let mut human = render::Human::new(&files, io.color());
        for diag in analysis.diagnostics.iter().filter(|d| d.is_error()) {
            let _ = human.write(diag, io.err);
        }
        let _ = writeln!(io.err, "error: the domain or problem has errors (see `bladec check`)");
        return Err(EXIT_ERRORS);
    }
    let problem = analysis.problems.into_iter().next();
    Ok((files, analysis.domain, problem))
}
