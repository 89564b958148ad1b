//! `bladec check DOMAIN [PROBLEM ...]`.

use super::{use_color, EXIT_ERRORS, EXIT_OK, EXIT_USAGE};
use crate::files::Files;
use crate::{render, ColorChoice, Emit, Format, Io};
use bladec_compiler::{check, Input};
use bladec_grammar::Severity;
use std::path::PathBuf;

pub struct Options {
    pub domain: PathBuf,
    pub problems: Vec<PathBuf>,
    pub format: Format,
    pub emit: Option<Emit>,
    pub out: Option<PathBuf>,
    pub deny_warnings: bool,
    pub color: ColorChoice,
}

pub fn run(opts: &Options, io: &mut Io) -> u8 {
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
            let color = use_color(opts.color, io);
            let err = &mut *io.err;
            for d in &analysis.diagnostics {
                let _ = render::human(&files, d, color, err);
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
            Some(path) => {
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
