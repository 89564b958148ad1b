//! The entry point: check a domain and the problems given with it, in
//! memory. The caller (CLI, LSP, tests) owns the text and does the IO.

use crate::ir::{Domain, Problem};
use crate::{costs, domain, lints, problem, stdlib};
use bladec_grammar::ast::Document;
use bladec_grammar::{parse, Code, Diagnostic, FileId, Span};

/// One source text handed to the checker.
#[derive(Clone, Copy, Debug)]
pub struct Input<'a> {
    pub file: FileId,
    pub text: &'a str,
}

#[derive(Debug, Default, PartialEq)]
pub struct Analysis {
    pub domain: Option<Domain>,
    pub problems: Vec<Problem>,
    /// Sorted by file, then position.
    pub diagnostics: Vec<Diagnostic>,
}

impl Analysis {
    pub fn error_count(&self) -> usize {
        self.diagnostics.iter().filter(|d| d.is_error()).count()
    }

    pub fn warning_count(&self) -> usize {
        self.diagnostics.len() - self.error_count()
    }
}

/// Checks `domain` (a file whose first definition is a domain; problems in
/// the same file are checked too) and every problem file against it.
pub fn check(domain_input: Input, problems: &[Input]) -> Analysis {
    let domain_parsed = parse(domain_input.file, domain_input.text);
    let problems_parsed: Vec<_> = problems.iter().map(|i| (i.file, parse(i.file, i.text))).collect();
    let problem_inputs: Vec<ParsedInput> =
        problems_parsed.iter().map(|(file, p)| ParsedInput { file: *file, documents: &p.documents, diagnostics: &p.diagnostics }).collect();
    check_parsed(ParsedInput { file: domain_input.file, documents: &domain_parsed.documents, diagnostics: &domain_parsed.diagnostics }, &problem_inputs)
}

/// One file already parsed: what [`check_parsed`] takes, so that a caller
/// that caches parses (the incremental database of the LSP) checks exactly
/// as `bladec check` does without parsing again.
#[derive(Clone, Copy, Debug)]
pub struct ParsedInput<'a> {
    pub file: FileId,
    pub documents: &'a [Document],
    /// The parser's diagnostics for this file (copied into the result).
    pub diagnostics: &'a [Diagnostic],
}

/// [`check`] on parsed files.
pub fn check_parsed(domain_input: ParsedInput, problems: &[ParsedInput]) -> Analysis {
    let mut diags = Vec::new();
    diags.extend_from_slice(domain_input.diagnostics);
    let mut domain_ast = None;
    let mut problem_asts = Vec::new();
    for doc in domain_input.documents {
        match doc {
            Document::Domain(d) if domain_ast.is_none() => domain_ast = Some(d),
            Document::Domain(d) => diags.push(
                Diagnostic::new(Code::Duplicate, d.name.span, format!("a second domain `{}` in the same file", d.name.text))
                    .label("only the first domain of a file is checked")
                    .help("put each domain in its own file"),
            ),
            Document::Problem(p) => problem_asts.push(p),
            Document::Primitives(_) => {}
        }
    }
    let Some(domain_ast) = domain_ast else {
        if !problem_asts.is_empty() {
            let span = problem_asts[0].name.span;
            diags.push(
                Diagnostic::new(Code::NoDefinition, span, "this file defines a problem, not a domain")
                    .label("a problem")
                    .help("pass the domain first: `bladec check DOMAIN PROBLEM...`"),
            );
        }
        return finish(None, vec![], diags);
    };
    let lowered = domain::lower(domain_ast, stdlib::builtin_ast(), &mut diags);
    let mut uses = lowered.pred_uses;
    let domain = lowered.domain;
    for input in problems {
        diags.extend_from_slice(input.diagnostics);
        let mut found = false;
        for doc in input.documents {
            match doc {
                Document::Problem(p) => {
                    found = true;
                    problem_asts.push(p);
                }
                Document::Domain(d) => diags.push(
                    Diagnostic::new(Code::Duplicate, d.name.span, format!("`{}` is a domain, given where a problem was expected", d.name.text))
                        .label("a domain")
                        .help("give exactly one domain, first: `bladec check DOMAIN PROBLEM...`"),
                ),
                Document::Primitives(_) => {}
            }
        }
        if !found && !diags.iter().any(|d| d.primary.span.file == input.file && d.is_error()) {
            diags.push(
                Diagnostic::new(Code::NoDefinition, Span::new(input.file, 0, 0), "this file contains no problem")
                    .label("expected `(define (problem NAME) ...)`"),
            );
        }
    }
    let problems: Vec<Problem> = problem_asts.iter().map(|p| problem::lower(p, &domain, &mut uses, &mut diags)).collect();
    lints::domain_lints(&domain, &mut diags);
    costs::check_costs(&domain, &problems, &mut diags);
    lints::unused_predicates(&domain, &uses, &mut diags);
    finish(Some(domain), problems, diags)
}

fn finish(domain: Option<Domain>, problems: Vec<Problem>, mut diagnostics: Vec<Diagnostic>) -> Analysis {
    diagnostics.sort_by_key(|d| (d.primary.span.file, d.primary.span.start, d.primary.span.end, d.code));
    diagnostics.dedup();
    Analysis { domain, problems, diagnostics }
}
