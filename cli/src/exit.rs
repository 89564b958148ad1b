//! The one exit-code table of every `bladec` command. Commands return these
//! values and nothing else; `bladec --help` prints [`TABLE`], and
//! `docs/cli.md` shows the same table (a test compares the two).

/// Success: the input is clean, the plan was found, every episode succeeded.
pub const OK: u8 = 0;
/// The input has errors or the result fails its check.
pub const FAILED: u8 = 1;
/// A usage or IO error: a bad flag value, an unreadable or unwritable file.
pub const USAGE: u8 = 2;
/// `plan`: the problem is proven unsolvable.
pub const UNSOLVABLE: u8 = 3;
/// `plan`: the time limit was reached.
pub const TIME_LIMIT: u8 = 4;
/// `plan`: the memory limit was reached.
pub const MEMORY_LIMIT: u8 = 5;
/// `plan`: an incomplete search (`--search ehc`) gave up.
pub const GAVE_UP: u8 = 6;
/// Stopped by SIGINT (128 + 2, the shell's convention); nothing half-written is left.
pub const INTERRUPTED: u8 = 130;
/// Stopped by SIGTERM (128 + 15).
pub const TERMINATED: u8 = 143;

/// Every exit code with what it means, in the order `--help` and
/// `docs/cli.md` list them.
pub const TABLE: &[(u8, &str)] = &[
    (OK, "success: the input is clean, a plan was found, every episode succeeded (`eval`, `sim eval`: the success rate is at least `--min-success`)"),
    (
        FAILED,
        "the input has errors or the result fails its check: error diagnostics (warnings too with `--deny-warnings`), `fmt --check` on an unformatted file, an invalid plan, a behavior to regenerate, a malformed demo, a failed episode (`run`), a success rate below `--min-success` (`eval`, `sim eval`; default 1: every episode must succeed)",
    ),
    (USAGE, "usage or IO error: an unknown flag or a bad flag value, a file that cannot be read or written, an output that is one of the inputs"),
    (UNSOLVABLE, "`plan`: the problem is proven unsolvable"),
    (TIME_LIMIT, "`plan`: the time limit was reached (nothing is proven)"),
    (MEMORY_LIMIT, "`plan`: the memory limit was reached (nothing is proven)"),
    (GAVE_UP, "`plan`: an incomplete search (`--search ehc`) gave up"),
    (INTERRUPTED, "stopped by SIGINT (Ctrl-C); outputs being written are removed, earlier files are untouched"),
    (TERMINATED, "stopped by SIGTERM; as for SIGINT"),
];

/// The table as `bladec --help` shows it.
pub fn help_text() -> String {
    let mut s = String::from("Exit codes (every command):\n");
    for (code, meaning) in TABLE {
        s.push_str(&format!("  {code:>3}  {meaning}\n"));
    }
    s
}
