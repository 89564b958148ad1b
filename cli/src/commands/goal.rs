//! `bladec goal DOMAIN PROBLEM "instruction" --base-url URL --model NAME
//! [-o OUT]`: the instruction translated into the problem's goal by the
//! model, checked against the domain (`bladec_propose::goal`), and the
//! problem written (atomically) or printed.
//!
//! Exit codes: 0 written; 1 the model's goal never checked; 2 usage, IO
//! or model errors.

use super::propose::{config, store, templates, ModelArgs};
use super::{EXIT_ERRORS, EXIT_OK, EXIT_USAGE};
use crate::args::{self, OutFile};
use crate::Io;
use bladec_propose::goal::{translate, GoalError};
use bladec_propose::Client;
use std::path::PathBuf;

/// `bladec goal`'s flags.
#[derive(clap::Args)]
pub struct GoalArgs {
    pub domain: PathBuf,
    pub problem: PathBuf,
    pub instruction: String,
    /// Write the problem here (atomically; it may be the problem itself); default standard output.
    #[arg(long, short, value_name = "FILE", value_parser = args::out_file)]
    pub out: Option<OutFile>,
    /// Repairs for goals that do not check.
    #[arg(long, default_value_t = 2, allow_negative_numbers = true, value_parser = clap::value_parser!(u32).range(0..=100))]
    pub repairs: u32,
    #[command(flatten)]
    pub model: ModelArgs,
}

pub fn run(o: &GoalArgs, io: &mut Io) -> u8 {
    let read = |p: &PathBuf, io: &mut Io| {
        std::fs::read_to_string(p).map_err(|e| {
            let _ = writeln!(io.err, "error: cannot read `{}`: {e}", p.display());
            EXIT_USAGE
        })
    };
    // Checked first, their errors rendered at file, line and column.
    if let Err(code) = super::load::read_and_check(&o.domain, Some(&o.problem), io) {
        return code;
    }
    let (domain, problem) = match (read(&o.domain, io), read(&o.problem, io)) {
        (Ok(d), Ok(p)) => (d, p),
        (Err(c), _) | (_, Err(c)) => return c,
    };
    let config = config(&o.model);
    let (store, templates) = match (store(&o.model, io), templates(&o.model, io)) {
        (Ok(s), Ok(t)) => (s, t),
        (Err(c), _) | (_, Err(c)) => return c,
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
                Some(OutFile(path)) => match crate::atomic::write(path, t.problem.as_bytes()) {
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
