//! Rendering diagnostics: ariadne for people, JSON for tools. This is the
//! only place that turns byte spans into lines and columns for the CLI.
//!
//! [`Human`] builds ariadne's source cache once per run (lazily, per file)
//! rather than once per diagnostic, so thousands of warnings cost what one
//! does. A label on a line longer than [`MAX_EXCERPT`] characters is shown
//! in a bounded window around it instead of the whole line.

use crate::files::Files;
use ariadne::{Cache, Color, Config, IndexType, Label, Report, ReportKind, Source};
use bladec_grammar::{Diagnostic, Severity, Span};
use serde::Serialize;

/// Lines longer than this (in bytes) are excerpted around the label.
pub const MAX_EXCERPT: usize = 240;

/// Secondary labels further than this many lines from the primary one are
/// shown as a note with their location (see [`Human::write`]).
pub const MAX_LABEL_DISTANCE: u32 = 50;

type AriadneSpan = (u32, std::ops::Range<usize>);

/// The sources of one run's files for ariadne, built on first use.
struct FileSources<'f> {
    files: &'f Files,
    sources: Vec<Option<Source<&'f str>>>,
}

impl<'f> Cache<u32> for FileSources<'f> {
    type Storage = &'f str;

    fn fetch(&mut self, id: &u32) -> Result<&Source<&'f str>, impl std::fmt::Debug> {
        let i = *id as usize;
        if i >= self.sources.len() {
            return Err(format!("no file {i}"));
        }
        let files = self.files;
        Ok(self.sources[i].get_or_insert_with(|| Source::from(files.get(bladec_grammar::FileId(i as u32)).text.as_str())))
    }

    fn display<'a>(&self, id: &'a u32) -> Option<impl std::fmt::Display + 'a> {
        let i = *id as usize;
        (i < self.sources.len()).then(|| self.files.get(bladec_grammar::FileId(i as u32)).path.clone())
    }
}

/// Renders diagnostics for people, with source context.
pub struct Human<'f> {
    files: &'f Files,
    cache: FileSources<'f>,
    color: bool,
}

impl<'f> Human<'f> {
    pub fn new(files: &'f Files, color: bool) -> Self {
        let n = files.iter().count();
        Human { files, cache: FileSources { files, sources: (0..n).map(|_| None).collect() }, color }
    }

    fn aspan(&self, span: Span) -> AriadneSpan {
        let f = self.files.get(span.file);
        let end = (span.end as usize).min(f.text.len());
        let start = (span.start as usize).min(end);
        (span.file.0, start..end)
    }

    /// The byte range of the line holding `span`'s start (a binary search
    /// in the file's line table, so overlong lines cost nothing extra).
    fn line_range(&self, span: Span) -> std::ops::Range<usize> {
        let f = self.files.get(span.file);
        let line = f.lines.line_col(&f.text, span.start).line as usize - 1;
        let start = f.lines.line_start(line).map_or(0, |s| s as usize);
        let end = f.lines.line_start(line + 1).map_or(f.text.len(), |s| s as usize - 1);
        start..end.max(start)
    }

    /// Writes one diagnostic the way rustc does, with source context.
    pub fn write(&mut self, d: &Diagnostic, out: &mut dyn std::io::Write) -> std::io::Result<()> {
        let spans = std::iter::once(d.primary.span).chain(d.labels.iter().map(|l| l.span));
        if spans.into_iter().any(|s| self.line_range(s).len() > MAX_EXCERPT) {
            return self.write_excerpted(d, out);
        }
        let (kind, main_color) = match d.severity {
            Severity::Error => (ReportKind::Error, Color::Red),
            Severity::Warning => (ReportKind::Warning, Color::Yellow),
        };
        let mut report = Report::build(kind, self.aspan(d.primary.span))
            .with_config(Config::default().with_color(self.color).with_index_type(IndexType::Byte))
            .with_code(d.code)
            .with_message(&d.message);
        // Labels go in source order: ariadne starts a new source block (headed
        // by the primary location) whenever a label lies above the previous one.
        let mut labels: Vec<(Span, &str, Color)> = vec![(d.primary.span, d.primary.message.as_str(), main_color)];
        // ariadne walks every line between a file's first and last label, so
        // a label far from the primary one (a duplicate's first definition
        // thousands of lines up) would make each diagnostic cost the lines
        // between: such labels become a note with their location instead.
        let line_of = |span: Span| {
            let f = self.files.get(span.file);
            f.lines.line_col(&f.text, span.start).line.abs_diff(f.lines.line_col(&f.text, d.primary.span.start).line)
        };
        let (near, far): (Vec<_>, Vec<_>) = d.labels.iter().partition(|l| l.span.file != d.primary.span.file || line_of(l.span) <= MAX_LABEL_DISTANCE);
        labels.extend(near.iter().map(|l| (l.span, l.message.as_str(), Color::Blue)));
        labels.sort_by_key(|(span, _, _)| (span.file != d.primary.span.file, span.file, span.start));
        for (span, message, color) in labels {
            let label = Label::new(self.aspan(span)).with_color(color);
            report = report.with_label(if message.is_empty() { label } else { label.with_message(message) });
        }
        for l in far {
            let f = self.files.get(l.span.file);
            let at = f.lines.line_col(&f.text, l.span.start);
            report = report.with_note(format!("{}: {}:{}:{}", if l.message.is_empty() { "see" } else { &l.message }, f.path, at.line, at.column));
        }
        if let Some(h) = &d.help {
            report = report.with_help(h);
        }
        report.finish().write(&mut self.cache, out)
    }

    /// A diagnostic on an overlong line: location, and a window of the
    /// line around each label (never the whole line).
    fn write_excerpted(&self, d: &Diagnostic, out: &mut dyn std::io::Write) -> std::io::Result<()> {
        let kind = match d.severity {
            Severity::Error => "Error",
            Severity::Warning => "Warning",
        };
        let (red, blue, reset) = if self.color { ("\x1b[31m", "\x1b[34m", "\x1b[0m") } else { ("", "", "") };
        writeln!(out, "{red}[{}] {kind}{reset}: {}", d.code, d.message)?;
        let mut labels: Vec<(Span, &str)> = vec![(d.primary.span, d.primary.message.as_str())];
        labels.extend(d.labels.iter().map(|l| (l.span, l.message.as_str())));
        for (i, (span, message)) in labels.into_iter().enumerate() {
            let f = self.files.get(span.file);
            let at = (span.start as usize).min(f.text.len());
            let pos = f.lines.line_col(&f.text, at as u32);
            writeln!(out, "   {}─[ {}:{}:{} ]", if i == 0 { "╭" } else { "├" }, f.path, pos.line, pos.column)?;
            let lines = self.line_range(span);
            let (line_start, line_end) = (lines.start, lines.end);
            // A window of about MAX_EXCERPT / 2 bytes on each side, on character boundaries.
            let mut from = at.saturating_sub(MAX_EXCERPT / 2).max(line_start);
            while !f.text.is_char_boundary(from) {
                from += 1;
            }
            let mut to = (at + MAX_EXCERPT / 2).min(line_end);
            while !f.text.is_char_boundary(to) {
                to -= 1;
            }
            let window = &f.text[from..to];
            let lead = if from > line_start { "…" } else { "" };
            let tail = if to < line_end { "…" } else { "" };
            writeln!(out, "{:>5} │ {lead}{window}{tail}", pos.line)?;
            let caret_col = f.text[from..at].chars().count() + lead.chars().count();
            let width = f.text[at..(span.end as usize).clamp(at, to)].chars().count().max(1);
            let note = if message.is_empty() { String::new() } else { format!(" {message}") };
            writeln!(out, "      │ {}{blue}{}{reset}{note}", " ".repeat(caret_col), "^".repeat(width))?;
        }
        if let Some(h) = &d.help {
            writeln!(out, "      │ Help: {h}")?;
        }
        writeln!(out, "──────╯")
    }
}

/// Writes one diagnostic (for a single diagnostic; several should share a [`Human`]).
pub fn human(files: &Files, d: &Diagnostic, color: bool, out: &mut dyn std::io::Write) -> std::io::Result<()> {
    Human::new(files, color).write(d, out)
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
