//! One question to the model with bounded repairs: ask, check the answer,
//! and while it has problems send them back (the `repair` template) in
//! the same conversation, up to a number of times. Every step of bladec
//! that asks the model (behaviors, predicates, task grouping, argument
//! mapping, goals) goes through here, so each gets the same repair
//! dialogue and the same accounting of requests.

use crate::client::{Client, Exchange, LlmError, Message};
use crate::prompt::Templates;

/// What the answer is and how to ask again.
pub struct Question<'a> {
    /// For the report: `propose lift_block_table`, `predicates`, ...
    pub purpose: String,
    pub messages: Vec<Message>,
    /// The repair prompt's `{{label}}`, `{{what}}` and `{{block}}`.
    pub label: &'a str,
    pub what: &'a str,
    pub block: &'a str,
    pub repairs: u32,
}

/// The outcome: the checked value, or the last problems once the repairs
/// ran out; the repairs sent either way.
pub struct Answered<T> {
    pub value: Result<T, Vec<String>>,
    pub repairs: u32,
}

#[derive(Debug)]
pub enum DialogError {
    Llm(LlmError),
    Prompt(String),
}

impl From<LlmError> for DialogError {
    fn from(e: LlmError) -> Self {
        DialogError::Llm(e)
    }
}

/// Asks `q` until `check` accepts an answer (its first completion) or the
/// repairs run out. `record` sees every exchange.
pub fn ask<T>(
    client: &mut Client,
    templates: &Templates,
    q: Question,
    record: &mut dyn FnMut(&Exchange),
    mut check: impl FnMut(&str) -> Result<T, Vec<String>>,
) -> Result<Answered<T>, DialogError> {
    let mut messages = q.messages;
    let mut repairs = 0;
    loop {
        let ex = client.complete(&q.purpose, &messages)?;
        record(&ex);
        let answer = ex.answers.first().cloned().unwrap_or_default();
        let problems = match check(&answer) {
            Ok(v) => return Ok(Answered { value: Ok(v), repairs }),
            Err(p) => p,
        };
        if repairs == q.repairs {
            return Ok(Answered { value: Err(problems), repairs });
        }
        repairs += 1;
        let repair = templates
            .render("repair", &[("label", q.label), ("what", q.what), ("block", q.block), ("problems", &problems.join("\n"))])
            .map_err(DialogError::Prompt)?;
        messages.push(Message::assistant(answer));
        messages.push(Message::user(repair));
    }
}
