//! A hard deadline for a command: its body runs on a worker thread whose
//! output streams back, chunk by chunk, to the command's standard output
//! and error, while this thread waits at most until the deadline plus a
//! grace period. The planner stops itself at its deadline (every phase
//! checks its budget); the watchdog is the guarantee behind that, for any
//! stretch of code that does not check, so that a run never outlives its
//! time limit by more than a second and never ends without saying why.

use crate::Io;
use std::io::Write;
use std::sync::mpsc::{channel, RecvTimeoutError, Sender};
use std::time::{Duration, Instant};

/// How long after the deadline the body may still take to stop and print.
pub const GRACE: Duration = Duration::from_millis(600);

/// The worker's stack: the grounder recurses over formulas (nested at most
/// 256 deep after parsing) and the default 2 MiB of a spawned thread is
/// less than the main thread has.
const STACK: usize = 64 << 20;

enum Chunk {
    Out(Vec<u8>),
    Err(Vec<u8>),
    Done(u8),
}

/// A writer that sends what it is given to the waiting thread.
struct Stream {
    to: Sender<Chunk>,
    err: bool,
}

impl Write for Stream {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let chunk = if self.err { Chunk::Err(buf.to_vec()) } else { Chunk::Out(buf.to_vec()) };
        // A closed channel means the waiting thread has given up: drop it.
        let _ = self.to.send(chunk);
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// Runs `body` on a worker thread with an `Io` that streams to `io`.
/// Returns its exit code, or, if it has not finished by `deadline` +
/// [`GRACE`], what `overrun` says (it gets `io` and whether the body had
/// written to standard output) while the worker is abandoned (the process
/// ends when the binary's `main` returns).
pub fn run(io: &mut Io, deadline: Instant, body: impl FnOnce(&mut Io) -> u8 + Send + 'static, overrun: impl FnOnce(&mut Io, bool) -> u8) -> u8 {
    let (tx, rx) = channel();
    let (err_is_terminal, color) = (io.err_is_terminal, io.color());
    let worker = std::thread::Builder::new().name("bladec-plan".into()).stack_size(STACK).spawn(move || {
        let (mut out, mut err) = (Stream { to: tx.clone(), err: false }, Stream { to: tx.clone(), err: true });
        let code = body(&mut Io { out: &mut out, err: &mut err, err_is_terminal, color });
        let _ = tx.send(Chunk::Done(code));
    });
    if let Err(e) = worker {
        let _ = writeln!(io.err, "error: cannot start the planner's thread: {e}");
        return super::EXIT_USAGE;
    }
    let mut wrote_out = false;
    let until = deadline + GRACE;
    loop {
        match rx.recv_timeout(until.saturating_duration_since(Instant::now())) {
            Ok(Chunk::Out(b)) => {
                wrote_out |= !b.is_empty();
                let _ = io.out.write_all(&b);
                let _ = io.out.flush();
            }
            Ok(Chunk::Err(b)) => {
                let _ = io.err.write_all(&b);
            }
            Ok(Chunk::Done(code)) => return code,
            Err(RecvTimeoutError::Timeout) => return overrun(io, wrote_out),
            Err(RecvTimeoutError::Disconnected) => {
                let _ = writeln!(io.err, "error: internal error: the planner stopped without a result (a bug; please report it)");
                return 101;
            }
        }
    }
}
