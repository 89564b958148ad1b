//! The `bladec` binary: real standard streams wired to [`bladec::run`].

use std::io::IsTerminal;
use std::process::ExitCode;

fn main() -> ExitCode {
    let stdout = std::io::stdout();
    let stderr = std::io::stderr();
    let err_is_terminal = stderr.is_terminal();
    let mut out = stdout.lock();
    let mut err = stderr.lock();
    let code = bladec::run(std::env::args_os(), &mut bladec::Io { out: &mut out, err: &mut err, err_is_terminal });
    ExitCode::from(code)
}
