//! The `bladec` binary: real standard streams wired to [`bladec::run`],
//! and SIGINT/SIGTERM turned into a clean stop (temporaries of outputs
//! being written removed, exit 130 or 143; see `bladec::exit`).

use std::io::IsTerminal;

// Demo verification and annotation allocate many small strings and
// vectors per demo; mimalloc makes that markedly cheaper than glibc's
// allocator, across threads too (see README, Performance).
#[global_allocator]
static ALLOC: mimalloc::MiMalloc = mimalloc::MiMalloc;
use std::process::ExitCode;

/// On SIGINT or SIGTERM: remove what is half-written, exit 128 + signal.
/// The handler runs on its own thread (signal-hook's self-pipe), where
/// removing files and exiting are safe.
fn stop_cleanly_on_signals() {
    #[cfg(unix)]
    {
        use signal_hook::consts::{SIGINT, SIGTERM};
        let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) else { return };
        std::thread::spawn(move || {
            if let Some(sig) = signals.forever().next() {
                bladec::atomic::remove_temporaries();
                std::process::exit(if sig == SIGINT { i32::from(bladec::exit::INTERRUPTED) } else { i32::from(bladec::exit::TERMINATED) });
            }
        });
    }
}

fn main() -> ExitCode {
    stop_cleanly_on_signals();
    let stdout = std::io::stdout();
    let stderr = std::io::stderr();
    let err_is_terminal = stderr.is_terminal();
    let mut out = stdout.lock();
    // Standard error is unbuffered; ariadne writes a diagnostic in many
    // small pieces, which made rendering thousands of them a syscall storm.
    // A line at a time keeps messages prompt and interleaved as before.
    let mut err = std::io::LineWriter::new(stderr.lock());
    let code = bladec::run(std::env::args_os(), &mut bladec::Io::new(&mut out, &mut err, err_is_terminal));
    ExitCode::from(code)
}
