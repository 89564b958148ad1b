//! Rendering diagnostics: ariadne for people, JSON for tools. This is the
//! only place that turns byte spans into lines and columns for the CLI.

use crate::files::Files;
use ariadne::{Color, Config, IndexType, Label, Report, ReportKind};
use bladec_grammar::{Diagnostic, Severity, Span};
use serde::Serialize;

type AriadneSpan = (String, std::ops::Range<usize>);

fn aspan(files: &Files, span: Span) -> AriadneSpan {
    let f = files.get(span.file);
    let end = (span.end as usize).min(f.text.len());
    let start = (span.start as usize).min(end);
    (f.path.clone(), start..end)
}

/// Writes one diagnostic the way rustc does, with source context.
pub fn human(files: &Files, d: &Diagnostic, color: bool, out: &mut dyn std::io::Write) -> std::io::Result<()> {
    let (kind, main_color) = match d.severity {
        Severity::Error => (ReportKind::Error, Color::Red),
        Severity::Warning => (ReportKind::Warning, Color::Yellow),
    };
    let mut report = Report::build(kind, aspan(files, d.primary.span))
        .with_config(Config::default().with_color(color).with_index_type(IndexType::Byte))
        .with_code(d.code)
        .with_message(&d.message);
    // Labels go in source order: ariadne starts a new source block (headed
    // by the primary location) whenever a label lies above the previous one.
    let mut labels: Vec<(Span, &str, Color)> = vec![(d.primary.span, d.primary.message.as_str(), main_color)];
    labels.extend(d.labels.iter().map(|l| (l.span, l.message.as_str(), Color::Blue)));
    labels.sort_by_key(|(span, _, _)| (span.file != d.primary.span.file, span.file, span.start));
    for (span, message, color) in labels {
        let label = Label::new(aspan(files, span)).with_color(color);
        report = report.with_label(if message.is_empty() { label } else { label.with_message(message) });
    }
    if let Some(h) = &d.help {
        report = report.with_help(h);
    }
    let cache = ariadne::sources(files.iter().map(|(_, f)| (f.path.clone(), f.text.clone())));
    report.finish().write(cache, out)
}

/// The `--format json` document.
#[derive(Serialize)]
pub struct JsonReport {
    pub diagnostics: Vec<JsonDiagnostic>,
}

#[derive(Serialize)]
pub struct JsonLabel {
    pub file: String,
    pub line: u32,
    pub column: u32,
    pub end_line: u32,
    pub end_column: u32,
    pub message: String,
}

#[derive(Serialize)]
pub struct JsonSuggestion {
    pub replacement: String,
    #[serde(flatten)]
    pub at: JsonLabel,
}

#[derive(Serialize)]
pub struct JsonDiagnostic {
    pub file: String,
    pub line: u32,
    pub column: u32,
    pub end_line: u32,
    pub end_column: u32,
    pub severity: Severity,
    pub code: String,
    pub message: String,
    pub help: Option<String>,
    pub labels: Vec<JsonLabel>,
    pub suggestion: Option<JsonSuggestion>,
}

fn position(files: &Files, span: Span, message: &str) -> JsonLabel {
    let f = files.get(span.file);
    let start = f.lines.line_col(&f.text, span.start);
    let end = f.lines.line_col(&f.text, span.end);
    JsonLabel { file: f.path.clone(), line: start.line, column: start.column, end_line: end.line, end_column: end.column, message: message.to_string() }
}

pub fn json(files: &Files, d: &Diagnostic) -> JsonDiagnostic {
    let p = position(files, d.primary.span, "");
    JsonDiagnostic {
        file: p.file,
        line: p.line,
        column: p.column,
        end_line: p.end_line,
        end_column: p.end_column,
        severity: d.severity,
        code: d.code.to_string(),
        message: d.message.clone(),
        help: d.help.clone(),
        labels: d.labels.iter().map(|l| position(files, l.span, &l.message)).collect(),
        suggestion: d.suggestion.as_ref().map(|s| JsonSuggestion { replacement: s.replacement.clone(), at: position(files, s.span, "") }),
    }
}
