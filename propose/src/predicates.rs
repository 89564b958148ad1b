//! The predicate vocabulary, proposed when the skeleton declares none
//! (paper, appendix on predicate generation): first the model is given
//! the primitives, the environment and the tasks, and declares predicates
//! (`predicates.md`, listing `lst:prompt-predicate`); then, in the same
//! conversation, it grounds each predicate on the scene's objects and
//! removes those that mean the same as another (`predicates-review.md`),
//! which catches missing arguments.
//!
//! Both answers go through the front end: the `<code name="predicates">`
//! block must hold only predicate sections, and is checked inside the
//! skeleton; the review's `<code name="examples">` atoms are checked as
//! the `:init` of a problem over the scene's objects, and every predicate
//! needs one. Problems go back to the model, a bounded number of times.
//! A review that never passes keeps the first, checked, vocabulary.

use crate::answer::{code_block, top_forms};
use crate::client::{Client, Exchange, Message};
use crate::dialog::{self, Answered, DialogError, Question};
use crate::library::{located, Library};
use crate::prompt::Templates;
use bladec_compiler::ir::Domain;
use bladec_compiler::{check, FileId, Input, Severity};
use bladec_grammar::Code;
use serde::Serialize;

/// What the step gave, for the report.
#[derive(Clone, Debug, Default, Serialize)]
pub struct PredicatesEntry {
    /// The final vocabulary's predicates.
    pub declared: Vec<String>,
    /// Declared first, removed in the review.
    pub removed_in_review: Vec<String>,
    pub repairs: u32,
    /// Why the review's answer was not used, if it was not.
    pub review_failure: Option<String>,
}

/// The step's inputs.
pub struct Vocabulary<'a> {
    /// The skeleton, checked.
    pub skeleton: &'a Domain,
    pub environment: &'a str,
    /// The annotation labels, in order.
    pub labels: &'a [String],
    /// The scene's objects (name, type).
    pub objects: &'a [(String, String)],
}

/// The section keywords a predicates block may hold.
const SECTIONS: &[&str] = &[":predicates", ":visibility-predicates", ":geometric-predicates"];

/// Labels listed in the prompt.
const MAX_LABELS: usize = 100;

/// Reads and checks a `<code name="predicates">` block inside the
/// skeleton: its text, or the problems.
fn checked_block<'t>(lib: &Library, answer: &'t str) -> Result<(&'t str, Vec<String>), Vec<String>> {
    let block = code_block(answer, "predicates").map_err(|m| vec![format!("- {}", m.message("predicates"))])?;
    let (forms, stray) = top_forms(block);
    let mut problems: Vec<String> = stray.iter().map(|s| format!("- the block holds text outside the sections: `{}`", short(s))).collect();
    for f in &forms {
        let head = f.trim_start_matches('(').split(|c: char| c.is_whitespace() || c == '(' || c == ')').next().unwrap_or("");
        if !SECTIONS.iter().any(|s| s.eq_ignore_ascii_case(head)) {
            problems
                .push(format!("- the block may hold only (:predicates ...) sections (and :visibility-predicates, :geometric-predicates), not `{}`", short(f)));
        }
    }
    if forms.is_empty() {
        problems.push("- the block holds no (:predicates ...) section".into());
    }
    if !problems.is_empty() {
        return Err(problems);
    }
    let assembled = lib.assemble(Some(block), None).map_err(|e| vec![e])?;
    let analysis = lib.check(&assembled.text);
    let range = assembled.predicates.clone().unwrap_or(0..0);
    // Nothing uses a predicate before there are behaviors: W0002 is expected.
    let mut problems = located(&assembled.text, &range, &analysis, FileId(1), |c| c != Code::UnusedPredicate);
    // Errors elsewhere are the block's too (the skeleton checked clean).
    problems.extend(
        analysis
            .diagnostics
            .iter()
            .filter(|d| d.severity == Severity::Error && !(d.primary.span.file == FileId(1) && range.contains(&(d.primary.span.start as usize))))
            .map(|d| format!("- error[{}]: {}", d.code.as_str(), d.message)),
    );
    let names: Vec<String> = analysis.domain.as_ref().map(|d| d.predicates.iter().map(|p| d.name_of(p.name).to_string()).collect()).unwrap_or_default();
    if problems.is_empty() && names.is_empty() {
        problems.push("- the section declares no predicates".into());
    }
    if problems.is_empty() {
        Ok((block, names))
    } else {
        Err(problems)
    }
}

fn short(s: &str) -> String {
    let one: String = s.split_whitespace().collect::<Vec<_>>().join(" ");
    if one.chars().count() > 60 {
        format!("{}...", one.chars().take(60).collect::<String>())
    } else {
        one
    }
}

/// The review's example atoms checked as a problem's `:init` over the
/// scene's objects against the library with `block` as its predicates.
fn checked_examples(lib: &Library, block: &str, names: &[String], v: &Vocabulary, answer: &str) -> Vec<String> {
    let examples = match code_block(answer, "examples") {
        Ok(e) => e,
        Err(crate::answer::Malformed::Unbalanced { .. }) => return vec!["- the examples' parentheses do not balance: write one atom per line".into()],
        Err(m) => return vec![format!("- {}", m.message("examples"))],
    };
    let Ok(assembled) = lib.assemble(Some(block), None) else { return vec!["- the skeleton cannot be assembled".into()] };
    let d = v.skeleton;
    let known = |t: &str| d.types.iter().any(|x| d.name_of(x.name).eq_ignore_ascii_case(t));
    let objects: Vec<String> = v.objects.iter().map(|(n, t)| if known(t) { format!("{n} - {t}") } else { n.clone() }).collect();
    let head = format!("(define (problem predicate-examples) (:domain {})\n  (:objects {})\n  (:init\n", d.name_of(d.name), objects.join(" "));
    let text = format!("{head}{examples}\n  )\n  (:goal (and)))\n");
    let analysis = check(Input { file: FileId(1), text: &assembled.text }, &[Input { file: FileId(2), text: &text }]);
    let range = head.len()..head.len() + examples.len();
    let mut problems: Vec<String> = located(&text, &range, &analysis, FileId(2), |c| c != Code::UnusedPredicate)
        .into_iter()
        .map(|p| p.replacen("- line", "- in the examples, line", 1))
        .collect();
    let used: Vec<String> = examples.split(|c: char| c == '(' || c.is_whitespace() || c == ')').map(|w| w.to_ascii_lowercase()).collect();
    for n in names {
        if !used.iter().any(|w| w.eq_ignore_ascii_case(n)) {
            problems.push(format!("- `{n}` has no example atom: ground every predicate on the objects"));
        }
    }
    problems
}

/// Proposes the vocabulary: the predicate sections' text, and the report
/// entry; `Err` with the problems when the first request's repairs ran out.
pub fn propose(
    lib: &Library,
    templates: &Templates,
    client: &mut Client,
    repairs: u32,
    record: &mut dyn FnMut(&Exchange),
    v: &Vocabulary,
) -> Result<Result<(String, PredicatesEntry), Vec<String>>, DialogError> {
    let d = v.skeleton;
    let types: Vec<&str> = d.types.iter().map(|t| d.name_of(t.name)).collect();
    let labels: Vec<String> = v.labels.iter().take(MAX_LABELS).enumerate().map(|(i, l)| format!("{}. {l}", i + 1)).collect();
    let primitives = templates.render("primitives", &[]).map_err(DialogError::Prompt)?;
    let prompt = templates
        .render(
            "predicates",
            &[
                ("primitives", &primitives),
                ("environment", v.environment),
                ("tasks", &labels.join("\n")),
                ("types", &if types.is_empty() { "object".to_string() } else { types.join(", ") }),
                ("type", types.first().copied().unwrap_or("object")),
            ],
        )
        .map_err(DialogError::Prompt)?;
    let mut messages = vec![Message::user(prompt)];
    let mut accepted = String::new();
    let q = Question { purpose: "predicates".into(), messages: messages.clone(), label: "the predicates", what: "predicates", block: "predicates", repairs };
    let first: Answered<(String, Vec<String>)> = dialog::ask(client, templates, q, record, |answer| {
        let (block, names) = checked_block(lib, answer)?;
        accepted = answer.to_string();
        Ok((block.to_string(), names))
    })?;
    let (block, names) = match first.value {
        Ok(v) => v,
        Err(p) => return Ok(Err(p)),
    };
    let mut entry = PredicatesEntry { declared: names.clone(), repairs: first.repairs, ..PredicatesEntry::default() };
    // The review continues the conversation from the accepted answer.
    messages.push(Message::assistant(accepted));
    let objects: Vec<String> = v.objects.iter().map(|(n, _)| n.clone()).collect();
    messages.push(Message::user(templates.render("predicates-review", &[("objects", &objects.join(", "))]).map_err(DialogError::Prompt)?));
    let q = Question { purpose: "predicates review".into(), messages, label: "the predicates", what: "examples and predicates", block: "predicates", repairs };
    let review = dialog::ask(client, templates, q, record, |answer| {
        let (final_block, final_names) = checked_block(lib, answer)?;
        let problems = checked_examples(lib, final_block, &final_names, v, answer);
        if problems.is_empty() {
            Ok((final_block.to_string(), final_names))
        } else {
            Err(problems)
        }
    })?;
    entry.repairs += review.repairs;
    match review.value {
        Ok((final_block, final_names)) => {
            entry.removed_in_review = names.iter().filter(|n| !final_names.contains(n)).cloned().collect();
            entry.declared = final_names;
            Ok(Ok((final_block, entry)))
        }
        Err(p) => {
            entry.review_failure = Some(p.join("; "));
            Ok(Ok((block, entry)))
        }
    }
}
