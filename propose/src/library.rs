//! The library being written: the user's skeleton (types, predicates, and
//! any behaviors it already has, kept as given) plus one proposed behavior
//! per task. It is checked as one domain by the front end, and each
//! diagnostic inside a proposed behavior is handed back to that
//! behavior's task, located relative to the behavior's own text.

use bladec_compiler::{check, Analysis, FileId, Input, Severity};
use bladec_grammar::LineIndex;
use std::collections::BTreeMap;
use std::ops::Range;

/// A proposed behavior: its name and its text as the model wrote it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Proposal {
    pub name: String,
    pub text: String,
}

pub struct Library<'a> {
    pub skeleton: &'a str,
    pub problem: Option<&'a str>,
    /// By task label, in label order.
    pub behaviors: BTreeMap<String, Proposal>,
}

/// The library's text and where each task's behavior lies in it.
pub struct Assembled {
    pub text: String,
    pub ranges: Vec<(String, Range<usize>)>,
}

/// Where the skeleton's domain closes: its last `)` outside comments.
fn closing_paren(text: &str) -> Option<usize> {
    let mut last = None;
    let mut offset = 0;
    for line in text.split_inclusive('\n') {
        let code = line.split(';').next().unwrap_or("");
        if let Some(i) = code.rfind(')') {
            last = Some(offset + i);
        }
        offset += line.len();
    }
    last
}

impl<'a> Library<'a> {
    /// The text with `candidate` (task, proposal) in place of that task's
    /// behavior, or added.
    pub fn assemble(&self, candidate: Option<(&str, &Proposal)>) -> Result<Assembled, String> {
        let close = closing_paren(self.skeleton).ok_or("the skeleton has no closing parenthesis: it is not a domain")?;
        let mut text = self.skeleton[..close].trim_end().to_string();
        let mut ranges = Vec::new();
        let mut all: BTreeMap<&str, &Proposal> = self.behaviors.iter().map(|(k, v)| (k.as_str(), v)).collect();
        if let Some((task, p)) = candidate {
            all.insert(task, p);
        }
        for (task, p) in all {
            text.push_str("\n\n  ;; ");
            text.push_str(task);
            text.push('\n');
            let start = text.len();
            text.push_str(p.text.trim());
            ranges.push((task.to_string(), start..text.len()));
        }
        text.push_str(")\n");
        text.push_str(self.skeleton[close + 1..].trim_start_matches(['\n', '\r']));
        Ok(Assembled { text, ranges })
    }

    pub fn check(&self, text: &str) -> Analysis {
        let problems: Vec<Input> = self.problem.iter().map(|p| Input { file: FileId(2), text: p }).collect();
        check(Input { file: FileId(1), text }, &problems)
    }

    /// The problems of task `task`'s behavior in `assembled`, as lines for
    /// the model (line and column within the behavior's own text). Errors
    /// and warnings both count: a behavior is accepted only clean.
    pub fn problems_of(&self, assembled: &Assembled, analysis: &Analysis, task: &str) -> Vec<String> {
        let Some((_, range)) = assembled.ranges.iter().find(|(t, _)| t == task) else { return Vec::new() };
        let own = &assembled.text[range.clone()];
        let lines = LineIndex::new(own);
        analysis
            .diagnostics
            .iter()
            .filter(|d| d.primary.span.file == FileId(1) && range.contains(&(d.primary.span.start as usize)))
            .map(|d| {
                let at = lines.line_col(own, d.primary.span.start - range.start as u32);
                let kind = if d.severity == Severity::Error { "error" } else { "warning" };
                let mut s = format!("- line {}, column {}: {kind}[{}]: {}", at.line, at.column, d.code.as_str(), d.message);
                if !d.primary.message.is_empty() {
                    s.push_str(&format!(" ({})", d.primary.message));
                }
                if let Some(h) = &d.help {
                    s.push_str(&format!("; help: {h}"));
                }
                s
            })
            .collect()
    }
}
