//! The files of one load (the built-in stdlib first, so diagnostics may
//! point into it) and diagnostics as Python objects with their code,
//! severity, message, and spans turned into file, line and column.

use crate::CheckError;
use bladec_compiler::stdlib::{STDLIB_FILE, STDLIB_PATH, STDLIB_TEXT};
use bladec_grammar::{Diagnostic as Diag, FileId, LineIndex, Severity, Span};
use pyo3::exceptions::PyOSError;
use pyo3::prelude::*;
use pyo3::types::PyList;
use std::path::Path;

#[derive(Clone, Debug)]
pub struct SourceFile {
    pub path: String,
    pub text: String,
    lines: LineIndex,
}

/// Paths and texts by `FileId`.
#[derive(Clone, Debug)]
pub struct Sources {
    files: Vec<SourceFile>,
}

impl Default for Sources {
    fn default() -> Self {
        Self::new()
    }
}

impl Sources {
    pub fn new() -> Self {
        debug_assert_eq!(STDLIB_FILE, FileId(0));
        Sources { files: vec![SourceFile { path: STDLIB_PATH.to_string(), text: STDLIB_TEXT.to_string(), lines: LineIndex::new(STDLIB_TEXT) }] }
    }

    pub fn add(&mut self, path: String, text: String) -> FileId {
        let lines = LineIndex::new(&text);
        self.files.push(SourceFile { path, text, lines });
        FileId(self.files.len() as u32 - 1)
    }

    pub fn get(&self, id: FileId) -> &SourceFile {
        &self.files[id.0 as usize]
    }

    /// The text a span covers (empty when it lies outside its file).
    pub fn slice(&self, span: Span) -> &str {
        let f = self.get(span.file);
        f.text.get(span.start as usize..span.end as usize).unwrap_or("")
    }

    fn position(&self, span: Span) -> (String, u32, u32, u32, u32) {
        let f = self.get(span.file);
        let a = f.lines.line_col(&f.text, span.start);
        let b = f.lines.line_col(&f.text, span.end);
        (f.path.clone(), a.line, a.column, b.line, b.column)
    }

    pub fn diagnostic(&self, d: &Diag) -> Diagnostic {
        let (file, line, column, end_line, end_column) = self.position(d.primary.span);
        let label = |span: Span, message: &str| {
            let (file, line, column, end_line, end_column) = self.position(span);
            Label { file, line, column, end_line, end_column, message: message.to_string() }
        };
        Diagnostic {
            code: d.code.to_string(),
            severity: match d.severity {
                Severity::Error => "error",
                Severity::Warning => "warning",
            }
            .to_string(),
            message: d.message.clone(),
            file,
            line,
            column,
            end_line,
            end_column,
            label: d.primary.message.clone(),
            help: d.help.clone(),
            labels: d.labels.iter().map(|l| label(l.span, &l.message)).collect(),
            suggestion: d.suggestion.as_ref().map(|s| (s.replacement.clone(), label(s.span, ""))),
        }
    }
}

/// Reads a UTF-8 text file; the error is an `OSError` naming it.
pub fn read_text(path: &Path) -> PyResult<String> {
    std::fs::read_to_string(path).map_err(|e| {
        let why = match e.kind() {
            std::io::ErrorKind::NotFound => "no such file".to_string(),
            std::io::ErrorKind::InvalidData => "not UTF-8 text".to_string(),
            _ => e.to_string(),
        };
        PyOSError::new_err(format!("cannot read `{}`: {why}", path.display()))
    })
}

/// A secondary location of a diagnostic.
#[pyclass(module = "bladec", frozen, get_all)]
#[derive(Clone, Debug)]
pub struct Label {
    pub file: String,
    pub line: u32,
    pub column: u32,
    pub end_line: u32,
    pub end_column: u32,
    pub message: String,
}

#[pymethods]
impl Label {
    fn __repr__(&self) -> String {
        format!("Label({}:{}:{}, {:?})", self.file, self.line, self.column, self.message)
    }
}

/// One diagnostic of `bladec check`: a stable code (`bladec explain CODE`),
/// severity, message, and where (1-based lines and columns).
#[pyclass(module = "bladec", frozen, get_all)]
#[derive(Clone, Debug)]
pub struct Diagnostic {
    pub code: String,
    /// `error` or `warning`.
    pub severity: String,
    pub message: String,
    pub file: String,
    pub line: u32,
    pub column: u32,
    pub end_line: u32,
    pub end_column: u32,
    /// What is wrong right at the primary location.
    pub label: String,
    pub help: Option<String>,
    pub labels: Vec<Label>,
    /// A machine-applicable fix: (replacement, where).
    pub suggestion: Option<(String, Label)>,
}

#[pymethods]
impl Diagnostic {
    /// `FILE:LINE:COLUMN: error[E0101]: message` (and the help, if any).
    fn __str__(&self) -> String {
        self.line_text()
    }

    fn __repr__(&self) -> String {
        format!("Diagnostic({} at {}:{}:{}: {:?})", self.code, self.file, self.line, self.column, self.message)
    }
}

impl Diagnostic {
    pub fn line_text(&self) -> String {
        let mut s = format!("{}:{}:{}: {}[{}]: {}", self.file, self.line, self.column, self.severity, self.code, self.message);
        if !self.label.is_empty() {
            s.push_str(&format!(" ({})", self.label));
        }
        if let Some(h) = &self.help {
            s.push_str(&format!("\n  help: {h}"));
        }
        s
    }
}

/// A `CheckError` for these diagnostics: the message lists the errors, one
/// per line; `.diagnostics` holds every diagnostic (warnings too).
pub fn check_error(py: Python<'_>, sources: &Sources, diags: &[Diag], what: &str) -> PyErr {
    let all: Vec<Diagnostic> = diags.iter().map(|d| sources.diagnostic(d)).collect();
    let errors: Vec<&Diagnostic> = all.iter().filter(|d| d.severity == "error").collect();
    let mut message = format!("{what} has {} error{}:", errors.len(), if errors.len() == 1 { "" } else { "s" });
    for d in errors.iter().take(10) {
        message.push('\n');
        message.push_str(&d.line_text());
    }
    if errors.len() > 10 {
        message.push_str(&format!("\n... and {} more (see `.diagnostics`)", errors.len() - 10));
    }
    let err = CheckError::new_err(message);
    let attach = || -> PyResult<()> {
        let list = PyList::empty(py);
        for d in all {
            list.append(Bound::new(py, d)?)?;
        }
        err.value(py).setattr("diagnostics", list)
    };
    match attach() {
        Ok(()) => err,
        Err(e) => e,
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Diagnostic>()?;
    m.add_class::<Label>()?;
    Ok(())
}
