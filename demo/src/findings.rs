//! Algorithm 1 over a folder of demos, summarised per behavior for an
//! editor: what `bladec verify` prints (occurrences, erroneous occurrences,
//! error rate, regenerate) plus the first findings of each behavior, each
//! with the demo file and line it came from and the precondition literal it
//! is about. The numbers come from the same [`verify_demo_with`] and
//! [`Tally`] as the CLI's, so both agree.

use super::blame::{Blame, DemoScore};
use super::format::{parse_demo, DemoError, DemoTrace};
use super::verify::{verify_demo_with, BehaviorStat, Finding, Options, Tally};
use super::world::{DomainIndex, Reuse};
use bladec_compiler::ir::{ActionId, Domain, Formula, FormulaKind};
use bladec_grammar::Span;

/// Findings kept per behavior (the editor shows the first ones; the CLI
/// lists them all).
pub const EXAMPLES: usize = 3;

/// Where a demo came from: the index of its file in the caller's list and,
/// for a JSONL file, the 1-based line of its record.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Place {
    pub file: u32,
    pub line: Option<u32>,
}

/// The demos of one file: a `.jsonl` file holds one per non-blank line,
/// any other file one. Error lines are lines of the file.
pub fn parse_file_demos(text: &str, jsonl: bool) -> Vec<(Option<u32>, Result<DemoTrace, DemoError>)> {
    let locate = |record: Option<u32>, r: Result<DemoTrace, DemoError>| {
        r.map_err(|e| {
            let line = match (record, e.line) {
                (Some(l), Some(inner)) => Some(l + inner - 1),
                (Some(l), None) => Some(l),
                (None, inner) => inner,
            };
            DemoError { line, ..e }
        })
    };
    if !jsonl {
        return vec![(None, locate(None, parse_demo(text)))];
    }
    text.split('\n')
        .enumerate()
        .map(|(i, l)| (i as u32 + 1, l.trim_end_matches('\r')))
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(n, l)| (Some(n), locate(Some(n), parse_demo(l))))
        .collect()
}

/// One finding of a behavior, located.
#[derive(Clone, Debug, PartialEq)]
pub struct Example {
    pub place: Place,
    pub finding: Finding,
    /// The precondition literal (or condition) of the behavior it is
    /// about, when the finding is about a precondition.
    pub literal: Option<Span>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct BehaviorSummary {
    pub action: ActionId,
    pub stat: BehaviorStat,
    /// The first [`EXAMPLES`] findings about this behavior, in demo order.
    pub examples: Vec<Example>,
    /// The first [`EXAMPLES`] findings of other segments whose top suspect
    /// is an occurrence of this behavior (see [`crate::culprit`]).
    pub blamed: Vec<Example>,
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct Summary {
    pub threshold: f64,
    /// Demos verified (skipped ones not counted, as `bladec verify --keep-going`).
    pub demos: u64,
    /// Every behavior of the domain, in declaration order.
    pub behaviors: Vec<BehaviorSummary>,
    /// Demos that could not be verified against this domain (an unknown
    /// behavior or object, segments out of order, ...), first error each.
    pub skipped: Vec<(Place, DemoError)>,
    /// The demos whose findings no other demo corroborates, with where
    /// they are ([`crate::blame`]).
    pub outliers: Vec<(Place, DemoScore)>,
}

/// Verifies `demos` against `domain` and summarises per behavior;
/// `regenerate` is set above `threshold`, as in `bladec verify`.
pub fn summarize<'a>(domain: &Domain, demos: impl IntoIterator<Item = (Place, &'a DemoTrace)>, opts: &Options, threshold: f64) -> Summary {
    let ix = DomainIndex::new(domain, None);
    let mut tally = Tally::new(&ix);
    let mut blame = Blame::new(domain.actions.len());
    let mut reuse = Reuse::default();
    let mut examples: Vec<Vec<Example>> = vec![Vec::new(); domain.actions.len()];
    let mut blamed: Vec<Vec<Example>> = vec![Vec::new(); domain.actions.len()];
    let mut places = Vec::new();
    let mut skipped = Vec::new();
    for (place, demo) in demos {
        match verify_demo_with(&ix, demo, opts, &mut reuse) {
            Ok(report) => {
                tally.add(&report);
                blame.add(&report);
                places.push((report.id.clone(), place));
                for f in report.findings {
                    if let Some(top) = f.culprits.first().filter(|c| c.segment != f.segment) {
                        let list = &mut blamed[top.action as usize];
                        if list.len() < EXAMPLES {
                            list.push(Example { place, finding: f.clone(), literal: None });
                        }
                    }
                    let Some(&(action, _)) = report.occurrences.get(f.segment as usize) else { continue };
                    let list = &mut examples[action as usize];
                    if list.len() < EXAMPLES {
                        let literal = literal_span(domain, ActionId(action), &f);
                        list.push(Example { place, finding: f, literal });
                    }
                }
            }
            Err(e) => skipped.push((place, e)),
        }
    }
    let report = blame.finish();
    let mut stats = tally.behaviors(&ix, threshold);
    report.annotate(&mut stats);
    let behaviors = stats
        .into_iter()
        .zip(examples)
        .zip(blamed)
        .enumerate()
        .map(|(i, ((stat, examples), blamed))| BehaviorSummary { action: ActionId(i as u32), stat, examples, blamed })
        .collect();
    let outliers = report.demos.into_iter().filter(|d| d.outlier).filter_map(|d| places.iter().find(|(id, _)| *id == d.demo).map(|&(_, p)| (p, d))).collect();
    Summary { threshold, demos: tally.demos, behaviors, skipped, outliers }
}

/// The span of the precondition literal a finding is about: the atom of its
/// predicate (with its polarity, when one matches) at the finding's level,
/// else that level's whole formula.
fn literal_span(domain: &Domain, action: ActionId, f: &Finding) -> Option<Span> {
    let formula = domain.actions.get(action.index())?.precondition(f.level?)?;
    let negative = f.literal.starts_with("(not ");
    let name = f.literal.trim_start_matches("(not ").trim_start_matches('(').split([' ', ')']).next().unwrap_or("");
    let pred = domain.predicates.iter().position(|p| domain.name_of(p.name).eq_ignore_ascii_case(name));
    let found = pred.and_then(|p| {
        let mut atoms = Vec::new();
        atoms_of(formula, false, p, &mut atoms);
        atoms.iter().find(|(_, neg)| *neg == negative).or(atoms.first()).map(|(s, _)| *s)
    });
    Some(found.unwrap_or(formula.span))
}

/// The atoms of predicate `pred` in `f`, with whether each sits under a `not`.
fn atoms_of(f: &Formula, negated: bool, pred: usize, out: &mut Vec<(Span, bool)>) {
    match &f.kind {
        FormulaKind::Atom { atom } if atom.predicate.index() == pred => out.push((atom.span, negated)),
        FormulaKind::Not { arg } => atoms_of(arg, !negated, pred, out),
        FormulaKind::And { args } | FormulaKind::Or { args } => args.iter().for_each(|a| atoms_of(a, negated, pred, out)),
        FormulaKind::Imply { premise, conclusion } => {
            atoms_of(premise, !negated, pred, out);
            atoms_of(conclusion, negated, pred, out);
        }
        FormulaKind::Exists { body, .. } | FormulaKind::Forall { body, .. } => atoms_of(body, negated, pred, out),
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bladec_compiler::{check, Input};
    use bladec_grammar::FileId;

    const DOMAIN: &str = "(define (domain d) (:requirements :strips :negative-preconditions)\n (:predicates (open ?x) (closed ?x))\n (:action open-it :parameters (?x) :precondition (and (closed ?x) (not (open ?x))) :effect (and (open ?x) (not (closed ?x))))\n (:action close-it :parameters (?x) :precondition (open ?x) :effect (and (closed ?x) (not (open ?x)))))\n";

    fn demo(id: &str, init: &str, segments: &[&str]) -> String {
        let segs: Vec<String> =
            segments.iter().enumerate().map(|(i, b)| format!(r#"{{"behavior":"{b}","args":["door"],"start":{},"end":{}}}"#, i * 2, i * 2 + 1)).collect();
        format!(r#"{{"id":"{id}","frames":{},"init":[{init}],"segments":[{}]}}"#, segments.len() * 2, segs.join(","))
    }

    fn domain() -> Domain {
        let a = check(Input { file: FileId(1), text: DOMAIN }, &[]);
        assert_eq!(a.error_count(), 0, "{:?}", a.diagnostics);
        a.domain.expect("a domain")
    }

    #[test]
    fn counts_as_verify_and_locates_the_literal() {
        let d = domain();
        let good = demo("good", r#""(closed door)","(not (open door))""#, &["open-it", "close-it"]);
        // Opening an open door: `(closed door)` is false, set by the init.
        let bad = demo("bad", r#""(open door)","(not (closed door))""#, &["open-it"]);
        let jsonl = format!("{good}\n\n{bad}\n");
        let parsed = parse_file_demos(&jsonl, true);
        assert_eq!(parsed.iter().map(|(l, _)| *l).collect::<Vec<_>>(), vec![Some(1), Some(3)]);
        let demos: Vec<(Place, DemoTrace)> = parsed.into_iter().map(|(line, r)| (Place { file: 0, line }, r.expect("valid demo"))).collect();
        let s = summarize(&d, demos.iter().map(|(p, t)| (*p, t)), &Options::default(), 0.2);
        assert_eq!(s.demos, 2);
        let open = &s.behaviors[0];
        assert_eq!((open.stat.occurrences, open.stat.erroneous, open.stat.regenerate), (2, 1, true));
        assert_eq!(open.examples.len(), 2, "both literals of the one bad occurrence");
        let first = &open.examples[0];
        assert_eq!(first.place, Place { file: 0, line: Some(3) });
        assert_eq!(first.finding.literal, "(closed door)");
        let span = first.literal.expect("the literal's span");
        assert_eq!(&DOMAIN[span.range()], "(closed ?x)");
        let second = open.examples[1].literal.expect("span");
        assert_eq!(&DOMAIN[second.range()], "(open ?x)", "the negated atom of `(not (open ?x))`");
        let close = &s.behaviors[1];
        assert_eq!((close.stat.occurrences, close.stat.erroneous, close.stat.regenerate), (1, 0, false));
    }

    #[test]
    fn bad_demos_are_located_and_skipped() {
        let d = domain();
        let parsed = parse_file_demos("{\"id\":\"x\",\"frames\":2,\n\"segments\":[{\"behavior\":1}]}", false);
        let e = parsed[0].1.as_ref().expect_err("a number is no behavior name");
        assert_eq!((e.field.as_str(), e.line), ("segments[0].behavior", Some(2)));
        let parsed = parse_file_demos("{}\n{\"id\":\"a\",", true);
        assert_eq!(parsed[1].1.as_ref().expect_err("cut short").line, Some(2));
        let unknown = parse_demo(&demo("u", "", &["fly"])).expect("well-formed");
        let s = summarize(&d, [(Place { file: 4, line: None }, &unknown)], &Options::default(), 0.2);
        assert_eq!(s.demos, 0);
        assert_eq!(s.skipped.len(), 1);
        assert!(s.skipped[0].1.message.contains("no behavior `fly`"), "{:?}", s.skipped);
    }
}
