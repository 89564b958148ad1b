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

/// Asks `q` until `check` accepts an answer or the repairs run out. Of a
/// request's completions (`--samples`) the first that passes is taken;
/// when none does, the first goes back with its problems. `record` sees
/// every exchange.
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
        // A completion list the client accepted is never empty; should one
        // be, the empty answer is what is checked and sent back.
        let answers = if ex.answers.is_empty() { vec![String::new()] } else { ex.answers };
        let mut problems = Vec::new();
        for (k, a) in answers.iter().enumerate() {
            match check(a) {
                Ok(v) => return Ok(Answered { value: Ok(v), repairs }),
                Err(p) if k == 0 => problems = p,
                Err(_) => {}
            }
        }
        let answer = answers.into_iter().next().unwrap_or_default();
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cache::MemoryStore;
    use crate::client::Config;
    use crate::scripted::{Rule, Server};

    fn question(repairs: u32) -> Question<'static> {
        Question {
            purpose: "test".into(),
            messages: vec![Message::user("**Current Task:** open_drawer")],
            label: "open_drawer",
            what: "behavior",
            block: "mechanism",
            repairs,
        }
    }

    /// Accepts answers that say `good`.
    fn check(a: &str) -> Result<String, Vec<String>> {
        if a.contains("good") {
            Ok(a.to_string())
        } else {
            Err(vec![format!("- `{a}` is not good")])
        }
    }

    #[test]
    fn the_first_sample_that_passes_is_taken_and_else_the_first_goes_back() {
        let rules = vec![
            Rule::answer(&["open_drawer"], "").samples(&["bad one", "bad two", "good three"]),
            Rule::answer(&["close_drawer"], "").samples(&["bad one", "bad two"]),
            Rule::answer(&["close_drawer", "`bad one` is not good"], "good again"),
        ];
        let server = Server::start(rules).expect("server");
        let store = MemoryStore::default();
        let mut config = Config::new(&server.base_url(), "scripted");
        config.samples = 3;
        let mut client = Client::new(config, &store);
        let t = Templates::default();
        let mut seen = 0;
        let a = ask(&mut client, &t, question(1), &mut |_| seen += 1, check).expect("answered");
        assert_eq!((a.value, a.repairs, seen), (Ok("good three".to_string()), 0, 1));
        let mut q = question(1);
        q.messages = vec![Message::user("**Current Task:** close_drawer")];
        let a = ask(&mut client, &t, q, &mut |_| seen += 1, check).expect("answered");
        assert_eq!((a.value, a.repairs, seen), (Ok("good again".to_string()), 1, 3));
        let repair = &server.seen()[2].body["messages"];
        assert_eq!(repair[1]["content"], "bad one", "the first sample is the one sent back");
    }
}
