//! `bladec.Episode`: one executor episode stepped from Python, for a robot
//! stack that owns its control loop. `step(observation)` takes what the
//! robot senses after the last decision and answers with the next one
//! (`Decision`: act with an action, observe again, or stop); `finish()`
//! ends the episode and gives its report. Each step runs in Rust with the
//! GIL released (planning can take a while), on the episode's own thread
//! (`Worker`); the Python parts take the GIL for their calls there.

use crate::atoms::AtomNames;
use crate::executor::{part_failed, run_error, PartObjects, RunReport};
use crate::parts::{action_to_py, observation_from_py, ErrorSlot};
use crate::ExecutorError;
use bladec_runtime::{AtomSet, BehaviorCall, Decision as RDecision, Observation, RunReport as Report, RuntimeError};
use pyo3::prelude::*;
use pyo3::sync::MutexExt;
use std::sync::mpsc::{channel, Receiver, Sender};
use std::sync::{Arc, Mutex, MutexGuard};

/// What the episode's thread is asked to do.
enum Request {
    Step(Observation),
    Belief,
    Finish,
}

/// The running behavior after a step.
#[derive(Default)]
struct Status {
    behavior: Option<BehaviorCall>,
    behavior_done: bool,
    started: usize,
    stopped: bool,
}

enum Reply {
    Decided(Result<RDecision, RuntimeError>, Status),
    Belief(AtomSet),
    Finished(Box<Result<Report, RuntimeError>>),
}

/// The thread that owns a runtime episode. The runtime holds an episode's
/// parts as trait objects without a `Send` bound, so an episode cannot
/// leave the thread that made it, and a call that releases the GIL
/// (`Python::detach`) may only touch `Send` data: the episode therefore
/// lives on a thread of its own, made from the parts' Python objects
/// (which are `Send`), and each call hands it a request and waits, with
/// the GIL released, for the reply. The Python parts run on that thread,
/// taking the GIL for each call.
struct Worker {
    requests: Sender<Request>,
    replies: Receiver<Reply>,
}

impl Worker {
    fn spawn(exec: bladec_runtime::Executor, objects: PartObjects, names: Arc<AtomNames>, slot: ErrorSlot, id: String) -> PyResult<Self> {
        let (requests, inbox) = channel::<Request>();
        let (outbox, replies) = channel::<Reply>();
        std::thread::Builder::new()
            .name(format!("bladec episode {id}"))
            .spawn(move || {
                let mut episode = Some(exec.start(objects.build(&names, &slot), &id));
                // Ends when the Python episode is dropped (its sender with it).
                while let Ok(request) = inbox.recv() {
                    let Some(ep) = episode.as_mut() else { break };
                    let reply = match request {
                        Request::Step(obs) => {
                            let decided = ep.step(obs);
                            let status = Status {
                                behavior: ep.current_behavior().cloned(),
                                behavior_done: ep.behavior_done(),
                                started: ep.behaviors_started(),
                                stopped: ep.is_stopped(),
                            };
                            Reply::Decided(decided, status)
                        }
                        Request::Belief => Reply::Belief(ep.belief().clone()),
                        Request::Finish => {
                            Reply::Finished(Box::new(episode.take().map(|e| e.finish()).unwrap_or_else(|| Err(RuntimeError::State("finished".into())))))
                        }
                    };
                    if outbox.send(reply).is_err() {
                        break;
                    }
                }
            })
            .map_err(|e| ExecutorError::new_err(format!("cannot start the episode's thread: {e}")))?;
        Ok(Worker { requests, replies })
    }

    /// Sends `request` and waits for the reply with the GIL released.
    fn ask(&mut self, py: Python<'_>, request: Request) -> PyResult<Reply> {
        self.requests.send(request).map_err(|_| ExecutorError::new_err("the episode's thread has ended"))?;
        let replies = &mut self.replies;
        py.detach(move || replies.recv()).map_err(|_| ExecutorError::new_err("the episode's thread has ended"))
    }
}

/// What the caller does next: `kind` is `"act"` (apply `action`: a behavior
/// call's text `"(name arg ...)"` for a symbolic environment, or a command
/// as a list of floats, then step with the observation that follows),
/// `"observe"` (do not act; step again with a fresh observation) or
/// `"stop"` (the episode is over: `stop` is `goal`, `dead_end` or
/// `budget`, `detail` says why; call `finish()`). `behavior` is the running
/// behavior's call and `behavior_done` whether this action is its policy's
/// last.
#[pyclass(module = "bladec", frozen, get_all)]
#[derive(Debug)]
pub struct Decision {
    pub kind: &'static str,
    pub action: Option<Py<PyAny>>,
    pub behavior: Option<String>,
    pub behavior_done: bool,
    pub stop: Option<&'static str>,
    pub detail: Option<String>,
}

#[pymethods]
impl Decision {
    fn __repr__(&self, py: Python<'_>) -> String {
        match (self.kind, &self.action) {
            ("act", Some(a)) => format!("Decision(act {}, behavior={:?}, done={})", a.bind(py), self.behavior.as_deref().unwrap_or(""), self.behavior_done),
            ("stop", _) => format!("Decision(stop {}: {})", self.stop.unwrap_or(""), self.detail.as_deref().unwrap_or("")),
            _ => "Decision(observe)".to_string(),
        }
    }
}

/// The episode's thread and what is known of it here.
struct State {
    /// `None` once finished.
    worker: Option<Worker>,
    status: Status,
    /// Why a step failed: a failed episode takes no more steps (`finish`
    /// still reports what ran).
    failed: Option<String>,
}

/// One episode, stepped by the caller. Make one with `Executor.start`.
#[pyclass(module = "bladec", frozen)]
pub struct Episode {
    state: Mutex<State>,
    names: Arc<AtomNames>,
    slot: ErrorSlot,
    id: String,
}

impl Episode {
    pub fn start(exec: bladec_runtime::Executor, objects: PartObjects, names: Arc<AtomNames>, slot: ErrorSlot, id: &str) -> PyResult<Self> {
        let worker = Worker::spawn(exec, objects, names.clone(), slot.clone(), id.to_string())?;
        Ok(Episode { state: Mutex::new(State { worker: Some(worker), status: Status::default(), failed: None }), names, slot, id: id.to_string() })
    }

    fn state(&self, py: Python<'_>) -> MutexGuard<'_, State> {
        self.state.lock_py_attached(py).unwrap_or_else(|e| e.into_inner())
    }

    fn finished(&self) -> PyErr {
        ExecutorError::new_err(format!("episode `{}` is finished", self.id))
    }

    /// Reads what the last step left, unless the episode is finished.
    fn status<T>(&self, py: Python<'_>, f: impl FnOnce(&Status) -> T) -> PyResult<T> {
        let state = self.state(py);
        match state.worker {
            Some(_) => Ok(f(&state.status)),
            None => Err(self.finished()),
        }
    }
}

#[pymethods]
impl Episode {
    /// Takes the observation that follows the last decision (the first
    /// observation after `start`; after "act", what the action led to;
    /// after "observe", a fresh one): a `bladec.Observation` or a dict
    /// `{"frame", "atoms", "features"}`. Returns the next `Decision`.
    /// A malformed observation raises `TypeError`/`ValueError` and leaves
    /// the episode as it was; a Python part that fails during the step
    /// raises `ExecutorError` (caused by the part's exception) and ends
    /// the episode's stepping.
    fn step(&self, py: Python<'_>, observation: &Bound<'_, PyAny>) -> PyResult<Decision> {
        let obs = observation_from_py(observation, &self.names)?;
        let mut state = self.state(py);
        if let Some(why) = &state.failed {
            return Err(ExecutorError::new_err(format!("episode `{}` failed at an earlier step ({why}); finish() gives its report", self.id)));
        }
        let worker = state.worker.as_mut().ok_or_else(|| self.finished())?;
        let Reply::Decided(decided, status) = worker.ask(py, Request::Step(obs))? else {
            return Err(ExecutorError::new_err("the episode's thread answered out of turn"));
        };
        state.status = status;
        let decision = match decided {
            Ok(d) => d,
            Err(e) => {
                let message = e.to_string();
                state.failed = Some(message.clone());
                return Err(run_error(py, message, &self.slot));
            }
        };
        if let Some(e) = self.slot.take() {
            let err = part_failed(py, e);
            state.failed = Some(err.value(py).to_string());
            return Err(err);
        }
        let vocab = &self.names.vocab;
        let behavior = state.status.behavior.as_ref().map(|c| c.text(vocab));
        let done = state.status.behavior_done;
        Ok(match decision {
            RDecision::Act(action) => {
                Decision { kind: "act", action: Some(action_to_py(py, &action, vocab)?.unbind()), behavior, behavior_done: done, stop: None, detail: None }
            }
            RDecision::Observe => Decision { kind: "observe", action: None, behavior, behavior_done: false, stop: None, detail: None },
            RDecision::Stop(stop) => {
                Decision { kind: "stop", action: None, behavior: None, behavior_done: false, stop: Some(stop.category()), detail: Some(stop.detail()) }
            }
        })
    }

    /// Ends the episode and returns its `RunReport` (its `success` is
    /// `None`: the episode does not see the world's truth). Before the
    /// episode stopped by itself it ends as a budget stop, "the caller
    /// ended the episode", the running behavior recorded as unfinished.
    fn finish(&self, py: Python<'_>) -> PyResult<RunReport> {
        let mut state = self.state(py);
        let mut worker = state.worker.take().ok_or_else(|| ExecutorError::new_err(format!("episode `{}` is already finished", self.id)))?;
        drop(state);
        let Reply::Finished(report) = worker.ask(py, Request::Finish)? else {
            return Err(ExecutorError::new_err("the episode's thread answered out of turn"));
        };
        let report = (*report).map_err(|e| run_error(py, e.to_string(), &self.slot))?;
        if let Some(e) = self.slot.take() {
            return Err(part_failed(py, e));
        }
        RunReport::new(py, &report, &self.names.vocab, None, 0)
    }

    /// The atoms the executor holds true now.
    #[getter]
    fn belief(&self, py: Python<'_>) -> PyResult<Vec<String>> {
        let mut state = self.state(py);
        let worker = state.worker.as_mut().ok_or_else(|| self.finished())?;
        match worker.ask(py, Request::Belief)? {
            Reply::Belief(atoms) => Ok(atoms.iter().map(|a| self.names.vocab.atom_text(a)).collect()),
            _ => Err(ExecutorError::new_err("the episode's thread answered out of turn")),
        }
    }

    /// The running behavior's call, or `None`.
    #[getter]
    fn current_behavior(&self, py: Python<'_>) -> PyResult<Option<String>> {
        self.status(py, |s| s.behavior.as_ref().map(|c| c.text(&self.names.vocab)))
    }

    /// How many behaviors' policies have started (the running one included).
    #[getter]
    fn behaviors_started(&self, py: Python<'_>) -> PyResult<usize> {
        self.status(py, |s| s.started)
    }

    /// Whether the episode has stopped by itself.
    #[getter]
    fn stopped(&self, py: Python<'_>) -> PyResult<bool> {
        self.status(py, |s| s.stopped)
    }

    #[getter]
    fn id(&self) -> &str {
        &self.id
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let state = self.state(py);
        let status = match (&state.worker, &state.failed) {
            (None, _) => "finished".to_string(),
            (Some(_), Some(_)) => "failed".to_string(),
            (Some(_), None) if state.status.stopped => "stopped".to_string(),
            (Some(_), None) => format!("{} behaviors started", state.status.started),
        };
        format!("Episode({:?}, {status})", self.id)
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Episode>()?;
    m.add_class::<Decision>()?;
    Ok(())
}
