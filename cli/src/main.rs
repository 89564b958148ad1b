//! The `bladec` binary: real standard streams wired to [`bladec::run`].

use std::io::IsTerminal;

// Demo verification and annotation allocate many small strings and
// vectors per demo; mimalloc makes that markedly cheaper than glibc's
// allocator, across threads too (see README, Performance).
#[global_allocator]
static ALLOC: mimalloc::MiMalloc = mimalloc::MiMalloc;
use std::process::ExitCode;

fn main() -> ExitCode {
    let stdout = std::io::stdout();
    let stderr = std::io::stderr();
    let err_is_terminal = stderr.is_terminal();
    let mut out = stdout.lock();
    let mut err = stderr.lock();
    let code = bladec::run(std::env::args_os(), &mut bladec::Io::new(&mut out, &mut err, err_is_terminal));
    ExitCode::from(code)
}
