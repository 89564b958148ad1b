//! A Python object as the runtime's `Observer`: any of `planned(record)`,
//! `behavior_started(call, frame)`, `behavior_ended(segment)` and
//! `stopped(stop, detail)`; methods it lacks are skipped. The observer
//! interface has no error path (an observer cannot stop the executor), so
//! the first exception is kept and raised by the call that was running
//! (`run`, `step` or `finish`) once it returns.

use crate::convert::serialize_py;
use crate::parts::{call, ErrorSlot};
use bladec_demo::Segment;
use bladec_runtime::{BehaviorCall, Observer, PlanRecord, Stop, Vocabulary};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::PyTuple;

/// The observer methods, in the order of [`PyObserver::has`].
const METHODS: [&str; 4] = ["planned", "behavior_started", "behavior_ended", "stopped"];

pub struct PyObserver {
    obj: Py<PyAny>,
    /// Which of [`METHODS`] the object has, looked up once.
    has: [bool; 4],
    slot: ErrorSlot,
}

impl PyObserver {
    /// The observer `obj`; an object with none of the methods is a
    /// `TypeError` (most likely the wrong object was passed).
    pub fn new(obj: &Bound<'_, PyAny>, slot: ErrorSlot) -> PyResult<Self> {
        let mut has = [false; 4];
        for (h, m) in has.iter_mut().zip(METHODS) {
            *h = obj.hasattr(m)?;
        }
        if !has.contains(&true) {
            let ty = obj.get_type().name().map(|n| n.to_string()).unwrap_or_default();
            return Err(PyTypeError::new_err(format!("the observer ({ty}) has none of the methods {}", METHODS.join(", "))));
        }
        Ok(PyObserver { obj: obj.clone().unbind(), has, slot })
    }

    /// Calls method `i` unless the object lacks it or an earlier call failed.
    fn notify(&self, i: usize, args: impl for<'py> FnOnce(Python<'py>) -> PyResult<Bound<'py, PyTuple>>) {
        if !self.has[i] || self.slot.is_set() {
            return;
        }
        let what = format!("observer.{}", METHODS[i]);
        // The error is in the slot; the caller raises it.
        let _ = call(&self.slot, &what, |py| {
            let args = args(py)?;
            self.obj.bind(py).call_method1(METHODS[i], args).map(drop)
        });
    }
}

impl Observer for PyObserver {
    fn planned(&mut self, record: &PlanRecord) {
        self.notify(0, |py| PyTuple::new(py, [serialize_py(py, record)?]));
    }

    fn behavior_started(&mut self, c: &BehaviorCall, frame: u32, vocab: &Vocabulary) {
        let text = c.text(vocab);
        self.notify(1, |py| (text.as_str(), frame).into_pyobject(py));
    }

    fn behavior_ended(&mut self, segment: &Segment) {
        self.notify(2, |py| PyTuple::new(py, [serialize_py(py, segment)?]));
    }

    fn stopped(&mut self, stop: &Stop) {
        let (category, detail) = (stop.category(), stop.detail());
        self.notify(3, |py| (category, detail.as_str()).into_pyobject(py));
    }
}
