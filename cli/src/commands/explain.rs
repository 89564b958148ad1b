//! `bladec explain [CODE]` and `bladec explain --list`: one code's title
//! and where its rules are documented, or every code.

use super::{EXIT_OK, EXIT_USAGE};
use crate::Io;
use bladec_grammar::Code;

pub fn run(code: Option<&str>, io: &mut Io) -> u8 {
    match code {
        None => {
            for c in Code::ALL {
                let _ = writeln!(io.out, "{}  {}", c.as_str(), c.title());
            }
            EXIT_OK
        }
        Some(s) => match Code::parse(s) {
            Some(c) => {
                let sev = match c.default_severity() {
                    bladec_grammar::Severity::Error => "error",
                    bladec_grammar::Severity::Warning => "warning",
                };
                let _ = writeln!(io.out, "{} ({sev}): {}", c.as_str(), c.title());
                // Demo-file codes are about the formats of docs/demos.md.
                let doc = if c.as_str().starts_with("E03") { "docs/demos.md" } else { "docs/language.md" };
                let _ = writeln!(io.out, "See {doc} for the rules behind it.");
                EXIT_OK
            }
            None => {
                let _ = writeln!(io.err, "error: unknown diagnostic code `{s}`; `bladec explain` lists them all");
                EXIT_USAGE
            }
        },
    }
}
