//! Compiler diagnostics as LSP diagnostics: the same code and message as
//! `bladec check` prints; the label under the primary span, the secondary
//! labels and the help go into `relatedInformation`.

use crate::world::{Idx, World};
use bladec_compiler::db;
use bladec_grammar::Severity;
use lsp_types::{Diagnostic, DiagnosticRelatedInformation, DiagnosticSeverity, Location, NumberOrString};

pub const SOURCE: &str = "bladec";

pub fn convert(world: &World, i: Idx, d: &bladec_grammar::Diagnostic) -> Diagnostic {
    let (text, lines) = (world.text(i), world.lines(i));
    let range = lines.range(text, d.primary.span.start, d.primary.span.end);
    let here = Location { uri: world.files[i].uri.clone(), range };
    let mut related = Vec::new();
    if !d.primary.message.is_empty() {
        related.push(DiagnosticRelatedInformation { location: here.clone(), message: d.primary.message.clone() });
    }
    for l in &d.labels {
        if let Some(location) = world.location(l.span) {
            related.push(DiagnosticRelatedInformation { location, message: l.message.clone() });
        }
    }
    if let Some(h) = &d.help {
        related.push(DiagnosticRelatedInformation { location: here, message: format!("help: {h}") });
    }
    Diagnostic {
        range,
        severity: Some(match d.severity {
            Severity::Error => DiagnosticSeverity::ERROR,
            Severity::Warning => DiagnosticSeverity::WARNING,
        }),
        code: Some(NumberOrString::String(d.code.to_string())),
        source: Some(SOURCE.to_string()),
        message: d.message.clone(),
        related_information: (!related.is_empty()).then_some(related),
        ..Diagnostic::default()
    }
}

/// What the editor shows for file `i`.
pub fn for_file(world: &World, i: Idx) -> Vec<Diagnostic> {
    let mut out: Vec<Diagnostic> = world.diagnostics(i).iter().map(|d| convert(world, i, d)).collect();
    // A problem whose domain is nowhere to be found is checked for syntax
    // only; say so, or the silence reads as "no errors".
    let header = db::header(&world.db, world.files[i].source);
    if header.domain.is_none() && world.domain_file(i).is_none() {
        if let Some(Some(name)) = header.problem_domains.first() {
            let parsed = world.documents(i);
            let span = parsed.documents.iter().find_map(|d| match d {
                bladec_grammar::ast::Document::Problem(p) => p.domain.as_ref().map(|n| n.span),
                _ => None,
            });
            if let Some(span) = span {
                out.push(Diagnostic {
                    range: world.lines(i).range(world.text(i), span.start, span.end),
                    severity: Some(DiagnosticSeverity::INFORMATION),
                    source: Some(SOURCE.to_string()),
                    message: format!("no domain `{name}` among the open documents and workspace files; only the syntax of this problem is checked"),
                    ..Diagnostic::default()
                });
            }
        }
    }
    out
}
