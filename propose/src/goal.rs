//! `bladec goal`: the paper's translation of an instruction into a goal
//! formula. The model sees the domain's predicates, the problem's objects
//! and initial state, and the instruction; its `<code name="goal">` block
//! replaces the problem's `(:goal ...)`, and the problem is checked
//! against the domain: a goal that does not check goes back to the model
//! with the diagnostics, a bounded number of times.

use crate::answer::code_block;
use crate::client::{Client, Exchange, LlmError, Message};
use crate::dialog::{self, DialogError, Question};
use crate::library::section_range;
use crate::prompt::Templates;
use bladec_compiler::fmt::{format_source, FormatOptions};
use bladec_compiler::{check, FileId, Input, Severity};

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
    let mut exchanges = Vec::new();
    let q =
        Question { purpose: format!("goal {instruction}"), messages: vec![Message::user(prompt)], label: instruction, what: "goal", block: "goal", repairs };
    let answered = dialog::ask(client, templates, q, &mut |ex| exchanges.push(ex.clone()), |answer| {
        let goal = code_block(answer, "goal").map_err(|m| vec![format!("- {}", m.message("goal"))])?;
        let section = format!("(:goal {goal})");
        let text = match section_range(problem, ":goal") {
            Some(r) => format!("{}{section}{}", &problem[..r.start], &problem[r.end..]),
            None => match problem.rfind(')') {
                Some(end) => format!("{}\n  {section}\n{}", &problem[..end], &problem[end..]),
                None => return Err(vec!["- the problem has no closing parenthesis".into()]),
            },
        };
        let at = section_range(&text, ":goal").unwrap_or(0..text.len());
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
            Ok((format_source(&text, &FormatOptions::default()).unwrap_or(text), goal.to_string()))
        } else {
            Err(own)
        }
    })
    .map_err(|e| match e {
        DialogError::Llm(e) => GoalError::Llm(e),
        DialogError::Prompt(m) => GoalError::Prompt(m),
    })?;
    match answered.value {
        Ok((problem, goal)) => Ok(Translated { problem, goal, exchanges }),
        Err(p) => Err(GoalError::Unrepaired(p)),
    }
}
