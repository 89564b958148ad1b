//! `bladec check DOMAIN [PROBLEM ...]`.

use super::{EXIT_ERRORS, EXIT_OK, EXIT_USAGE};
use crate::args::OutFile;
use crate::files::Files;
use crate::{render, Emit, Format, Io};
use bladec_compiler::{check, Input};
use bladec_grammar::Severity;
use std::path::PathBuf;

pub struct Options {
    pub domain: PathBuf,
    pub problems: Vec<PathBuf>,
    pub format: Format,
    pub emit: Option<Emit>,
    pub out: Option<OutFile>,
    pub deny_warnings: bool,
}

pub fn run(opts: &Options, io: &mut Io) -> u8 {
    let inputs: Vec<&std::path::Path> = std::iter::once(&opts.domain).chain(&opts.problems).map(PathBuf::as_path).collect();
    if let Err(code) = super::refuse_output_among_inputs(opts.out.as_ref(), &inputs, io) {
        return code;
    }
    let mut files = Files::new();
    let mut ids = Vec::new();
    for path in std::iter::once(&opts.domain).chain(&opts.problems) {
        match super::read(&mut files, path, io) {
            Ok(id) => ids.push(id),
            Err(code) => return code,
        }
    }
    let inputs: Vec<Input> = ids.iter().map(|&id| Input { file: id, text: &files.get(id).text }).collect();
    let mut analysis = check(inputs[0], &inputs[1..]);
    if opts.deny_warnings {
        for d in &mut analysis.diagnostics {
            d.severity = Severity::Error;
        }
    }
    let errors = analysis.error_count();
    let warnings = analysis.warning_count();
    match opts.format {
        Format::Json => {
            let doc = render::JsonReport { diagnostics: analysis.diagnostics.iter().map(|d| render::json(&files, d)).collect() };
            let _ = writeln!(io.out, "{}", serde_json::to_string_pretty(&doc).unwrap_or_default());
        }
        Format::Human => {
            let mut human = render::Human::new(&files, io.color());
            let err = &mut *io.err;
            for d in &analysis.diagnostics {
                let _ = human.write(d, err);
            }
            let summary = match (errors, warnings) {
                (0, 0) => None,
                (e, w) => Some(format!("{} error{}, {} warning{}", e, if e == 1 { "" } else { "s" }, w, if w == 1 { "" } else { "s" })),
            };
            if let Some(domain) = &analysis.domain {
                let name = domain.name_of(domain.name);
                let plural = |n: usize, word: &str| format!("{n} {word}{}", if n == 1 { "" } else { "s" });
                let what = format!(
                    "domain `{name}`: {}, {}, {}; {}",
                    plural(domain.actions.len(), "behavior"),
                    plural(domain.predicates.len(), "predicate"),
                    plural(domain.types.len() - 1, "type"),
                    plural(analysis.problems.len(), "problem"),
                );
                let _ = match summary {
                    Some(s) if errors > 0 => writeln!(err, "error: {s} ({what})"),
                    Some(s) => writeln!(err, "checked {what}; {s}"),
                    None => writeln!(err, "ok: {what}"),
                };
            } else if let Some(s) = summary {
                let _ = writeln!(err, "error: {s}");
            }
        }
    }
    if let Some(Emit::Ir) = opts.emit {
        if errors > 0 {
            let _ = writeln!(io.err, "error: the IR is not written because the input has errors");
            return EXIT_ERRORS;
        }
        #[derive(serde::Serialize)]
        struct IrDocument<'a> {
            domain: &'a Option<bladec_compiler::ir::Domain>,
            problems: &'a [bladec_compiler::ir::Problem],
        }
        let doc = IrDocument { domain: &analysis.domain, problems: &analysis.problems };
        let text = match serde_json::to_string_pretty(&doc) {
            Ok(t) => t + "\n",
            Err(e) => {
                let _ = writeln!(io.err, "error: cannot serialize the IR: {e}");
                return EXIT_USAGE;
            }
        };
        match &opts.out {
            Some(out) => {
                let path = out.path();
                if let Err(e) = crate::atomic::write(path, text.as_bytes()) {
                    let _ = writeln!(io.err, "error: cannot write `{}`: {e}", path.display());
                    return EXIT_USAGE;
                }
            }
            None => {
                let _ = write!(io.out, "{text}");
            }
        }
    }
    if errors > 0 {
        EXIT_ERRORS
    } else {
        EXIT_OK
    }
}
