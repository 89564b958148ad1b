//! Time and memory limits that hold in every phase of planning.
//!
//! A [`Budget`] is created once per run (from the moment the caller says
//! the run started, so that parsing counts too) and handed to grounding,
//! landmark computation, heuristic set-up, search and post-processing.
//! Each of them calls [`Budget::tick`] in its loops; a tick is a counter
//! increment, and every few ticks the clock is read, and every few
//! milliseconds the process's peak resident memory. A limit, once hit,
//! stays hit, and says in which phase it was hit, so the caller can name
//! the phase that stopped the run.

use serde::Serialize;
use std::cell::Cell;
use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// What a run may use. `memory` is the process's peak resident set size
/// (Linux `VmHWM`) in bytes, so it counts everything the process holds,
/// not only the planner's tables; in a long-lived process it is the peak
/// since the process started.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Limits {
    pub time: Option<Duration>,
    pub memory: Option<usize>,
}

/// The phases a limit can stop, in the order a run goes through them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Phase {
    /// Parsing and checking the input (the caller's phase, before grounding).
    Input,
    Grounding,
    Landmarks,
    HeuristicSetup,
    Search,
    PostProcessing,
}

impl Phase {
    const ALL: [Phase; 6] = [Phase::Input, Phase::Grounding, Phase::Landmarks, Phase::HeuristicSetup, Phase::Search, Phase::PostProcessing];

    /// How a message names the phase ("... while grounding").
    pub fn name(self) -> &'static str {
        match self {
            Phase::Input => "reading the input",
            Phase::Grounding => "grounding",
            Phase::Landmarks => "landmark computation",
            Phase::HeuristicSetup => "heuristic set-up",
            Phase::Search => "search",
            Phase::PostProcessing => "plan post-processing",
        }
    }

    fn from_index(i: u8) -> Phase {
        Phase::ALL.get(i as usize).copied().unwrap_or(Phase::Input)
    }
}

impl std::fmt::Display for Phase {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum LimitKind {
    Time,
    Memory,
}

/// Which limit stopped a run, and in which phase.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct LimitHit {
    pub kind: LimitKind,
    pub phase: Phase,
}

impl std::fmt::Display for LimitHit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let what = match self.kind {
            LimitKind::Time => "time limit",
            LimitKind::Memory => "memory limit",
        };
        write!(f, "{what} reached during {}", self.phase)
    }
}

/// Ticks between two readings of the clock: cheap enough for the inner
/// loops of grounding, fine-grained enough that one evaluation-heavy tick
/// cannot carry a run far past its deadline.
const TICKS_PER_CLOCK: u32 = 16;

/// Time between two readings of `/proc/self/status` (each costs tens of
/// microseconds).
const MEMORY_EVERY: Duration = Duration::from_millis(2);

/// The limits of one run, checked cooperatively by every phase.
#[derive(Debug)]
pub struct Budget {
    start: Instant,
    deadline: Option<Instant>,
    memory: Option<usize>,
    ticks: Cell<u32>,
    next_memory_check: Cell<Instant>,
    hit: Cell<Option<LimitHit>>,
    /// The current phase, readable from other threads (a watchdog).
    phase: Arc<AtomicU8>,
}

impl Budget {
    /// A budget whose time counts from now.
    pub fn new(limits: &Limits) -> Budget {
        Budget::since(limits, Instant::now())
    }

    /// A budget whose time counts from `start` (e.g. when the process began
    /// reading its input).
    pub fn since(limits: &Limits, start: Instant) -> Budget {
        Budget {
            start,
            deadline: limits.time.and_then(|t| start.checked_add(t)),
            memory: limits.memory,
            ticks: Cell::new(0),
            next_memory_check: Cell::new(start),
            hit: Cell::new(None),
            phase: Arc::new(AtomicU8::new(0)),
        }
    }

    pub fn unlimited() -> Budget {
        Budget::new(&Limits::default())
    }

    /// A budget that ends at `until` or at this budget's deadline, whichever
    /// comes first, with the same memory limit: one slice of a portfolio.
    /// A time limit hit in the slice is the slice's own.
    pub fn slice(&self, until: Instant) -> Budget {
        let deadline = Some(self.deadline.map_or(until, |d| d.min(until)));
        Budget {
            start: self.start,
            deadline,
            memory: self.memory,
            ticks: Cell::new(0),
            next_memory_check: Cell::new(self.next_memory_check.get()),
            hit: Cell::new(self.hit.get()),
            phase: Arc::clone(&self.phase),
        }
    }

    /// Says which phase the run is in (for messages and a watchdog).
    pub fn enter(&self, phase: Phase) {
        self.phase.store(phase as u8, Ordering::Relaxed);
    }

    pub fn phase(&self) -> Phase {
        Phase::from_index(self.phase.load(Ordering::Relaxed))
    }

    /// A handle on the current phase that another thread can read.
    pub fn phase_watch(&self) -> PhaseWatch {
        PhaseWatch(Arc::clone(&self.phase))
    }

    /// This budget, reporting its phase to `watch` (made before the budget,
    /// e.g. by the thread that will watch it).
    pub fn watched_by(mut self, watch: &PhaseWatch) -> Budget {
        self.phase = Arc::clone(&watch.0);
        self.phase.store(Phase::Input as u8, Ordering::Relaxed);
        self
    }

    pub fn start(&self) -> Instant {
        self.start
    }

    pub fn deadline(&self) -> Option<Instant> {
        self.deadline
    }

    pub fn memory_limit(&self) -> Option<usize> {
        self.memory
    }

    /// Time left before the deadline (`None`: no time limit).
    pub fn remaining(&self) -> Option<Duration> {
        self.deadline.map(|d| d.saturating_duration_since(Instant::now()))
    }

    /// The limit hit so far, if any.
    pub fn hit(&self) -> Option<LimitHit> {
        self.hit.get()
    }

    /// Counts one unit of work; every few calls, checks the limits.
    #[inline]
    pub fn tick(&self) -> Result<(), LimitHit> {
        let t = self.ticks.get().wrapping_add(1);
        self.ticks.set(t);
        if !t.is_multiple_of(TICKS_PER_CLOCK) {
            return match self.hit.get() {
                Some(h) => Err(h),
                None => Ok(()),
            };
        }
        self.check()
    }

    /// Checks both limits now.
    pub fn check(&self) -> Result<(), LimitHit> {
        if let Some(h) = self.hit.get() {
            return Err(h);
        }
        if self.deadline.is_none() && self.memory.is_none() {
            return Ok(());
        }
        let now = Instant::now();
        if self.deadline.is_some_and(|d| now >= d) {
            return Err(self.stop(LimitKind::Time));
        }
        if let Some(limit) = self.memory {
            if now >= self.next_memory_check.get() {
                self.next_memory_check.set(now + MEMORY_EVERY);
                if peak_rss_bytes().is_some_and(|peak| peak > limit) {
                    return Err(self.stop(LimitKind::Memory));
                }
            }
        }
        Ok(())
    }

    fn stop(&self, kind: LimitKind) -> LimitHit {
        let hit = LimitHit { kind, phase: self.phase() };
        self.hit.set(Some(hit));
        hit
    }
}

/// The phase of a running [`Budget`], from another thread.
#[derive(Clone, Debug)]
pub struct PhaseWatch(Arc<AtomicU8>);

impl Default for PhaseWatch {
    fn default() -> Self {
        PhaseWatch(Arc::new(AtomicU8::new(Phase::Input as u8)))
    }
}

impl PhaseWatch {
    pub fn phase(&self) -> Phase {
        Phase::from_index(self.0.load(Ordering::Relaxed))
    }
}

/// The process's peak resident set size in bytes (`VmHWM` of
/// `/proc/self/status`), where the system reports it.
pub fn peak_rss_bytes() -> Option<usize> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: usize = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_expired_deadline_stops_in_the_current_phase_and_stays_stopped() {
        let b = Budget::since(&Limits { time: Some(Duration::ZERO), memory: None }, Instant::now());
        b.enter(Phase::Landmarks);
        let hit = b.check().expect_err("the deadline has passed");
        assert_eq!(hit, LimitHit { kind: LimitKind::Time, phase: Phase::Landmarks });
        b.enter(Phase::Search);
        // The first hit is the one reported, on every later call.
        assert_eq!(b.tick(), Err(hit));
        assert_eq!(hit.to_string(), "time limit reached during landmark computation");
    }

    #[test]
    #[cfg(target_os = "linux")]
    fn a_memory_limit_below_the_current_peak_stops() {
        assert!(peak_rss_bytes().is_some_and(|b| b > 0));
        let b = Budget::new(&Limits { time: None, memory: Some(1) });
        b.enter(Phase::HeuristicSetup);
        assert_eq!(b.check(), Err(LimitHit { kind: LimitKind::Memory, phase: Phase::HeuristicSetup }));
    }

    #[test]
    fn no_limits_never_stop_and_slices_end_early() {
        let b = Budget::unlimited();
        for _ in 0..1000 {
            assert!(b.tick().is_ok());
        }
        let s = b.slice(Instant::now());
        assert_eq!(s.check().map_err(|h| h.kind), Err(LimitKind::Time));
        assert!(b.check().is_ok(), "a slice's time limit is its own");
    }
}
