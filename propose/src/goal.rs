//! `bladec goal`: the paper's translation of an instruction into a goal
//! formula. The model sees the domain's predicates, the problem's objects
//! and initial state, and the instruction; its `<code name="goal">` block
//! replaces the problem's `(:goal ...)`, and the problem is checked
//! against the domain: a goal that does not check goes back to the model
//! with the diagnostics, a bounded number of times.

use crate::answer::code_block;
use crate::client::{Client, Exchange, LlmError, Message};
use crate::prompt::Templates;
use bladec_compiler::fmt::{format_source, FormatOptions};
use bladec_compiler::{check, FileId, Input, Severity};
use std::ops::Range;

pub struct Translated {
    /// The problem with the new goal, formatted.
    pub problem: String,
    pub goal: String,
    pub exchanges: Vec<Exchange>,
}

#[derive(Debug)]
pub enum GoalError {
    /// The domain or the problem has errors before any goal is written.
    Input(Vec<String>),
    Llm(LlmError),
    Prompt(String),
    /// The repairs ran out; the last problems.
    Unrepaired(Vec<String>),
}

impl std::fmt::Display for GoalError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            GoalError::Input(d) => write!(f, "the domain and problem must check first:\n{}", d.join("\n")),
            GoalError::Llm(e) => write!(f, "{e}"),
            GoalError::Prompt(m) => write!(f, "{m}"),
            GoalError::Unrepaired(p) => write!(f, "the model's goal still does not check after the repairs:\n{}", p.join("\n")),
        }
    }
}

/// The byte range of the `(:goal ...)` section of a problem, parentheses
/// matched outside comments.
fn goal_range(text: &str) -> Option<Range<usize>> {
    let bytes = text.as_bytes();
    let (mut i, mut depth, mut start) = (0, 0i32, None);
    while i < bytes.len() {
        match bytes[i] {
            b';' => {
                while i < bytes.len() && bytes[i] != b'\n' {
                    i += 1;
                }
                continue;
            }
            b'(' => {
                if start.is_none() && text[i + 1..].trim_start().to_ascii_lowercase().starts_with(":goal") {
                    start = Some(i);
                    depth = 0;
                }
                depth += 1;
            }
            b')' => {
                depth -= 1;
                if let Some(s) = start {
                    if depth == 0 {
                        return Some(s..i + 1);
                    }
                }
            }
            _ => {}
        }
        i += 1;
    }
    None
}

/// Translates `instruction` into the goal of `problem` (over `domain`).
pub fn translate(domain: &str, problem: &str, instruction: &str, templates: &Templates, client: &mut Client, repairs: u32) -> Result<Translated, GoalError> {
    let first = check(Input { file: FileId(1), text: domain }, &[Input { file: FileId(2), text: problem }]);
    if first.error_count() > 0 {
        return Err(GoalError::Input(first.diagnostics.iter().filter(|d| d.is_error()).map(|d| format!("[{}] {}", d.code.as_str(), d.message)).collect()));
    }
    let (Some(d), Some(p)) = (first.domain.as_ref(), first.problems.first()) else { return Err(GoalError::Input(vec!["no domain or no problem".into()])) };
    let objects: Vec<String> = p.objects.iter().map(|o| p.symbols.resolve(o.name).to_string()).collect();
    let init: Vec<String> = p
        .init
        .iter()
        .map(|a| {
            let args: Vec<&str> = a.args.iter().map(|o| p.symbols.resolve(p.objects[o.index()].name)).collect();
            format!("- ({}{})", d.name_of(d.predicates[a.predicate.index()].name), args.iter().map(|x| format!(" {x}")).collect::<String>())
        })
        .collect();
    let prompt = templates
        .render(
            "goal",
            &[("predicates", &crate::session::predicates_text(d)), ("objects", &objects.join(", ")), ("init", &init.join("\n")), ("instruction", instruction)],
        )
        .map_err(GoalError::Prompt)?;
    let mut messages = vec![Message::user(prompt)];
    let mut exchanges = Vec::new();
    let mut last = Vec::new();
    for attempt in 0..=repairs {
        let ex = client.complete(&format!("goal {instruction}"), &messages).map_err(GoalError::Llm)?;
        let answer = ex.answers.first().cloned().unwrap_or_default();
        exchanges.push(ex);
        let problems = match code_block(&answer, "goal") {
            Err(m) => vec![format!("- {}", m.to_string().replace("mechanism", "goal"))],
            Ok(goal) => {
                let section = format!("(:goal {goal})");
                let text = match goal_range(problem) {
                    Some(r) => format!("{}{section}{}", &problem[..r.start], &problem[r.end..]),
                    None => match problem.rfind(')') {
                        Some(end) => format!("{}\n  {section}\n{}", &problem[..end], &problem[end..]),
                        None => return Err(GoalError::Input(vec!["the problem has no closing parenthesis".into()])),
                    },
                };
                let at = goal_range(&text).unwrap_or(0..text.len());
                let a = check(Input { file: FileId(1), text: domain }, &[Input { file: FileId(2), text: &text }]);
                let own: Vec<String> = a
                    .diagnostics
                    .iter()
                    .filter(|x| x.primary.span.file == FileId(2) && (x.severity == Severity::Error || at.contains(&(x.primary.span.start as usize))))
                    .map(|x| {
                        format!(
                            "- {}[{}]: {}{}",
                            if x.is_error() { "error" } else { "warning" },
                            x.code.as_str(),
                            x.message,
                            x.help.as_ref().map(|h| format!("; help: {h}")).unwrap_or_default()
                        )
                    })
                    .collect();
                if own.is_empty() {
                    let formatted = format_source(&text, &FormatOptions::default()).unwrap_or(text);
                    return Ok(Translated { problem: formatted, goal: goal.to_string(), exchanges });
                }
                own
            }
        };
        last = problems.clone();
        if attempt < repairs {
            let repair = templates.render("repair", &[("label", instruction), ("problems", &problems.join("\n"))]).map_err(GoalError::Prompt)?;
            messages.push(Message::assistant(answer));
            messages.push(Message::user(repair.replace("lifted description", "goal").replace("<code name=\"mechanism\">", "<code name=\"goal\">")));
        }
    }
    Err(GoalError::Unrepaired(last))
}
