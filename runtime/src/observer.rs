//! What an executor reports while it runs: every plan it makes, every
//! behavior it starts and ends, and why it stopped. A robot stack hooks
//! logging, progress displays or scripted disturbances here instead of
//! wrapping its own components; every method has an empty default.

use crate::executor::Stop;
use crate::interfaces::BehaviorCall;
use crate::trace::PlanRecord;
use crate::vocab::Vocabulary;
use bladec_demo::Segment;

/// Receives the executor's events, in the order they happen.
pub trait Observer {
    /// A planner call finished (for the task goal or a level >= 2 subplan).
    fn planned(&mut self, _record: &PlanRecord) {}
    /// The policy of `call` was started at `frame` (frames count from the
    /// episode's first observation); its first action comes next.
    fn behavior_started(&mut self, _call: &BehaviorCall, _frame: u32, _vocab: &Vocabulary) {}
    /// A behavior's policy ended (done, or out of its step budget) and the
    /// observation after it was perceived; `segment` is what the trace
    /// records for it.
    fn behavior_ended(&mut self, _segment: &Segment) {}
    /// The episode stopped.
    fn stopped(&mut self, _stop: &Stop) {}
}

impl<T: Observer + ?Sized> Observer for &mut T {
    fn planned(&mut self, record: &PlanRecord) {
        (**self).planned(record)
    }

    fn behavior_started(&mut self, call: &BehaviorCall, frame: u32, vocab: &Vocabulary) {
        (**self).behavior_started(call, frame, vocab)
    }

    fn behavior_ended(&mut self, segment: &Segment) {
        (**self).behavior_ended(segment)
    }

    fn stopped(&mut self, stop: &Stop) {
        (**self).stopped(stop)
    }
}

/// Ignores everything.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoObserver;

impl Observer for NoObserver {}
