//! `bladec goal DOMAIN PROBLEM "instruction" --base-url URL --model NAME
//! [-o OUT]`: the instruction translated into the problem's goal by the
//! model, checked against the domain (`bladec_propose::goal`), and the
//! problem written (atomically) or printed.
//!
//! Exit codes: 0 written; 1 the model's goal never checked; 2 usage, IO
//! or model errors.

use super::propose::{config, store, templates, ModelOptions};
use super::{EXIT_ERRORS, EXIT_OK, EXIT_USAGE};
use crate::Io;
use bladec_propose::goal::{translate, GoalError};
use bladec_propose::Client;
use std::path::PathBuf;

pub struct GoalOptions {
    pub domain: PathBuf,
    pub problem: PathBuf,
    pub instruction: String,
    pub out: Option<PathBuf>,
    pub repairs: u32,
    pub model: ModelOptions,
}

pub fn run(o: &GoalOptions, io: &mut Io) -> u8 {
    let read = |p: &PathBuf, io: &mut Io| {
        std::fs::read_to_string(p).map_err(|e| {
            let _ = writeln!(io.err, "error: cannot read `{}`: {e}", p.display());
            EXIT_USAGE
        })
    };
    let (domain, problem) = match (read(&o.domain, io), read(&o.problem, io)) {
        (Ok(d), Ok(p)) => (d, p),
        (Err(c), _) | (_, Err(c)) => return c,
    };
    let (store, config, templates) = match (store(&o.model, io), config(&o.model, io), templates(&o.model, io)) {
        (Ok(s), Ok(c), Ok(t)) => (s, c, t),
        (Err(c), _, _) | (_, Err(c), _) | (_, _, Err(c)) => return c,
    };
    let mut client = Client::new(config, store.as_ref());
    match translate(&domain, &problem, &o.instruction, &templates, &mut client, o.repairs) {
        Ok(t) => {
            let tokens: u64 = t.exchanges.iter().filter_map(|e| e.usage).map(|u| u.prompt_tokens + u.completion_tokens).sum();
            let _ = writeln!(
                io.err,
                "goal: {} ({} request{}, {tokens} tokens)",
                t.goal.split_whitespace().collect::<Vec<_>>().join(" "),
                t.exchanges.len(),
                if t.exchanges.len() == 1 { "" } else { "s" }
            );
            match &o.out {
                Some(path) => match crate::atomic::write(path, t.problem.as_bytes()) {
                    Ok(()) => EXIT_OK,
                    Err(e) => {
                        let _ = writeln!(io.err, "error: cannot write `{}`: {e}", path.display());
                        EXIT_USAGE
                    }
                },
                None => {
                    let _ = write!(io.out, "{}", t.problem);
                    EXIT_OK
                }
            }
        }
        Err(e) => {
            let _ = writeln!(io.err, "error: {e}");
            if matches!(e, GoalError::Unrepaired(_)) {
                EXIT_ERRORS
            } else {
                EXIT_USAGE
            }
        }
    }
}
