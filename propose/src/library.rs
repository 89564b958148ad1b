//! The library being written: the user's skeleton (types, predicates, and
//! any behaviors it already has, kept as given), the proposed predicate
//! sections when the skeleton declares none, and one proposed behavior
//! per task. It is checked as one domain by the front end, and each
//! diagnostic inside a proposed part is handed back to the request that
//! wrote it, located relative to that part's own text.

use crate::answer::code_bytes;
use bladec_compiler::{check, Analysis, FileId, Input, Severity};
use bladec_grammar::{Code, LineIndex};
use std::collections::BTreeMap;
use std::ops::Range;

/// A proposed behavior: its name and its text as the model wrote it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Proposal {
    pub name: String,
    pub text: String,
}

pub struct Library<'a> {
    /// The skeleton, an empty `(:predicates)` section taken out.
    skeleton: String,
    pub problem: Option<&'a str>,
    /// Proposed predicate sections (`(:predicates ...)` and the like).
    pub predicates: Option<String>,
    /// By task label, in label order.
    pub behaviors: BTreeMap<String, Proposal>,
}

/// The library's text and where each proposed part lies in it.
pub struct Assembled {
    pub text: String,
    pub ranges: Vec<(String, Range<usize>)>,
    pub predicates: Option<Range<usize>>,
}

/// Where the skeleton's domain closes: its last `)` outside comments.
fn closing_paren(text: &str) -> Option<usize> {
    code_bytes(text).filter(|&(_, b)| b == b')').map(|(i, _)| i).last()
}

/// The byte range of the first `(KEYWORD ...)` form of `text` (at any
/// depth), parentheses matched outside comments; `keyword` such as
/// `:goal` or `:predicates`, matched without case.
pub fn section_range(text: &str, keyword: &str) -> Option<Range<usize>> {
    let (mut depth, mut start) = (0i32, None);
    for (i, b) in code_bytes(text) {
        match b {
            b'(' => {
                if start.is_none() {
                    let word = text[i + 1..].trim_start().split(|c: char| c.is_whitespace() || c == '(' || c == ')').next().unwrap_or("");
                    if word.eq_ignore_ascii_case(keyword) {
                        start = Some(i);
                        depth = 0;
                    }
                }
                depth += 1;
            }
            b')' => {
                depth -= 1;
                if let Some(s) = start.filter(|_| depth == 0) {
                    return Some(s..i + 1);
                }
            }
            _ => {}
        }
    }
    None
}

/// `text` without comments and whitespace, for "is this empty" tests.
fn code_only(text: &str) -> String {
    text.lines().map(|l| l.split(';').next().unwrap_or("")).collect::<String>().split_whitespace().collect()
}

impl<'a> Library<'a> {
    pub fn new(skeleton: &str, problem: Option<&'a str>) -> Self {
        // An empty `(:predicates)` would clash with proposed ones.
        let skeleton = match section_range(skeleton, ":predicates") {
            Some(r) if code_only(&skeleton[r.clone()]).eq_ignore_ascii_case("(:predicates)") => format!("{}{}", &skeleton[..r.start], &skeleton[r.end..]),
            _ => skeleton.to_string(),
        };
        Library { skeleton, problem, predicates: None, behaviors: BTreeMap::new() }
    }

    /// The text with `predicates` (else the accepted ones) and
    /// `candidate` (task, proposal) in place of that task's behavior, or
    /// added.
    pub fn assemble(&self, predicates: Option<&str>, candidate: Option<(&str, &Proposal)>) -> Result<Assembled, String> {
        let close = closing_paren(&self.skeleton).ok_or("the skeleton has no closing parenthesis: it is not a domain")?;
        let mut text = self.skeleton[..close].trim_end().to_string();
        let mut ranges = Vec::new();
        let mut at = None;
        if let Some(p) = predicates.or(self.predicates.as_deref()) {
            text.push_str("\n\n");
            let start = text.len();
            text.push_str(p.trim());
            at = Some(start..text.len());
        }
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
        Ok(Assembled { text, ranges, predicates: at })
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
        located(&assembled.text, range, analysis, FileId(1), |_| true)
    }
}

/// The diagnostics of `analysis` inside `range` of `file`'s text, as
/// lines for the model, positions relative to the range; `keep` filters.
pub fn located(text: &str, range: &Range<usize>, analysis: &Analysis, file: FileId, keep: impl Fn(Code) -> bool) -> Vec<String> {
    let own = &text[range.clone()];
    let lines = LineIndex::new(own);
    analysis
        .diagnostics
        .iter()
        .filter(|d| d.primary.span.file == file && range.contains(&(d.primary.span.start as usize)) && keep(d.code))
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

/// The predicates the library declares and nothing uses (W0002), with
/// their declarations' byte ranges in the domain text.
pub fn unused_predicates(analysis: &Analysis) -> Vec<(String, Range<usize>)> {
    let Some(d) = analysis.domain.as_ref() else { return Vec::new() };
    analysis
        .diagnostics
        .iter()
        .filter(|x| x.code == Code::UnusedPredicate && x.primary.span.file == FileId(1))
        .filter_map(|x| {
            let span = x.primary.span;
            let p = d.predicates.iter().find(|p| p.span == span)?;
            Some((d.name_of(p.name).to_string(), span.start as usize..span.end as usize))
        })
        .collect()
}

/// `text` without the declarations at `ranges`; a line left blank goes,
/// with the doc comment (the `;` lines) directly above it.
pub fn remove_declarations(text: &str, ranges: &[Range<usize>]) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut offset = 0;
    for line in text.split_inclusive('\n') {
        let span = offset..offset + line.len();
        offset += line.len();
        let mut cuts: Vec<&Range<usize>> = ranges.iter().filter(|r| r.start < span.end && r.end > span.start).collect();
        cuts.sort_by_key(|r| r.start);
        let mut kept = String::new();
        let mut at = span.start;
        for r in &cuts {
            let (from, to) = (r.start.max(span.start), r.end.min(span.end));
            if from > at {
                kept.push_str(&text[at..from]);
            }
            at = at.max(to);
        }
        kept.push_str(&text[at..span.end]);
        if !cuts.is_empty() && kept.trim().is_empty() {
            while out.last().is_some_and(|l| l.trim_start().starts_with(';')) {
                out.pop();
            }
            continue;
        }
        out.push(kept);
    }
    out.concat()
}

#[cfg(test)]
mod tests {
    use super::*;

    const SKELETON: &str = "(define (domain d)\n  (:requirements :strips :typing)\n  (:types item)\n  (:predicates))\n";

    #[test]
    fn an_empty_predicates_section_makes_room_for_proposed_ones() {
        let mut lib = Library::new(SKELETON, None);
        assert!(!lib.skeleton.contains(":predicates"), "{}", lib.skeleton);
        lib.predicates = Some("(:predicates\n  ;; ?x is open.\n  (open ?x - item))".into());
        let a = lib.assemble(None, None).expect("assembles");
        let analysis = lib.check(&a.text);
        assert_eq!(analysis.error_count(), 0, "{}", a.text);
        let r = a.predicates.expect("placed");
        assert!(a.text[r].starts_with("(:predicates"));
        assert_eq!(section_range("(a (:goal (x (y))) (b))", ":goal"), Some(3..18));
        assert_eq!(section_range("; (:goal\n(:goals x)", ":goal"), None);
    }

    #[test]
    fn unused_predicates_are_found_and_removed_with_their_comments() {
        let text = "(define (domain d)\n  (:requirements :strips)\n  (:predicates\n    ;; used\n    (p)\n    ;; never used\n    ;; at all\n    (q)\n    (r) (s))\n  (:action a :parameters () :precondition (p) :effect (not (p))))\n";
        let lib = Library::new(text, None);
        let analysis = lib.check(text);
        let unused = unused_predicates(&analysis);
        assert_eq!(unused.iter().map(|u| u.0.as_str()).collect::<Vec<_>>(), ["q", "r", "s"]);
        let pruned = remove_declarations(text, &unused.iter().map(|u| u.1.clone()).collect::<Vec<_>>());
        assert!(pruned.contains(";; used\n    (p)\n     )\n") && !pruned.contains("never used") && !pruned.contains("(q)"), "{pruned}");
        let again = lib.check(&pruned);
        assert_eq!(again.diagnostics.len(), 0, "{pruned}");
    }
}
