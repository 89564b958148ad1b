//! Python objects as the runtime's four interfaces, by duck typing: an
//! object with `perceive(observation)` is a `Perception`, with
//! `start(call)` returning an object with `act(observation)` a `Policies`,
//! with `observe()` and `step(action)` an `Environment`, with
//! `evaluate(atom, observation)` a `GeometryOracle`. Each call takes the
//! GIL for that call only (the executor runs with it released); a Python
//! exception or a wrong return value is kept as the `PyErr` and reported to
//! the executor as a `RuntimeError`, which ends the run, and the caller
//! raises the kept error after it.

use crate::atoms::{AtomNames, Table};
use bladec_runtime::{
    Action, Atom, AtomReading, BehaviorCall, ComponentError, Environment, GeometryOracle, Observation as Obs, Perception, Policies, Policy, PolicyStep,
    Tensor as RTensor, Vocabulary,
};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyBytes, PyDict, PyList, PyString, PyTuple};
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};

/// The first Python error of a run, shared by its parts: what failed
/// (`perception.perceive(observation) raised ...`) and the exception.
#[derive(Clone, Debug, Default)]
pub struct ErrorSlot(Arc<Mutex<Option<(String, PyErr)>>>);

impl ErrorSlot {
    /// Keeps `e` (unless an earlier error is kept) and words it for the
    /// executor, which adds the component it came from.
    fn fail(&self, what: &str, e: PyErr) -> ComponentError {
        let message = Python::attach(|py| format!("{what} raised {}", e.value(py)));
        if let Ok(mut slot) = self.0.lock() {
            if slot.is_none() {
                *slot = Some((message.clone(), e));
            }
        }
        message.into()
    }

    /// Whether an error is kept.
    pub fn is_set(&self) -> bool {
        self.0.lock().map(|s| s.is_some()).unwrap_or(true)
    }

    pub fn take(&self) -> Option<(String, PyErr)> {
        self.0.lock().ok().and_then(|mut s| s.take())
    }
}

/// Calls into Python with the GIL held for the call alone; signals
/// (Ctrl-C) are checked first, so an episode can be interrupted.
pub fn call<T>(slot: &ErrorSlot, what: &str, f: impl for<'py> FnOnce(Python<'py>) -> PyResult<T>) -> Result<T, ComponentError> {
    Python::attach(|py| py.check_signals().and_then(|()| f(py))).map_err(|e| slot.fail(what, e))
}

pub fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "?".into())
}

/// A feature tensor: `shape`, flat `data` (row-major `float32` values) and
/// `tobytes()` (the raw little-endian buffer, for `numpy.frombuffer` or
/// `torch.frombuffer`).
#[pyclass(module = "bladec", frozen)]
#[derive(Clone, Debug)]
pub struct Tensor {
    inner: RTensor,
}

#[pymethods]
impl Tensor {
    #[getter]
    fn shape<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        PyTuple::new(py, &self.inner.shape)
    }

    #[getter]
    fn data(&self) -> Vec<f32> {
        self.inner.data.clone()
    }

    fn tobytes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let d = &self.inner.data;
        PyBytes::new_with(py, d.len() * 4, |buf| {
            for (c, v) in buf.chunks_exact_mut(4).zip(d) {
                c.copy_from_slice(&v.to_le_bytes());
            }
            Ok(())
        })
    }

    fn __len__(&self) -> usize {
        self.inner.data.len()
    }

    fn __repr__(&self) -> String {
        format!("Tensor(shape={:?})", self.inner.shape)
    }
}

/// What the robot senses at one frame: `frame`, `features` (name ->
/// `Tensor`), and `atoms` (atom text -> value) from sensors that report
/// symbols (a simulator's ground truth, the symbolic environment).
/// `readings` has the same as `(atom, value, confidence)` tuples. The
/// atoms are held as ids of the vocabulary's atom table (`atoms`), so
/// their texts are made once per run, not once per read.
#[pyclass(module = "bladec", frozen)]
#[derive(Debug)]
pub struct Observation {
    frame: u64,
    features: BTreeMap<String, RTensor>,
    /// (atom id, value, confidence).
    atoms: Vec<(u32, bool, f32)>,
    names: Arc<AtomNames>,
}

impl Observation {
    pub fn new(py: Python<'_>, observation: &Obs, names: &Arc<AtomNames>) -> Self {
        let mut table = names.lock(py);
        let atoms = observation.atoms.iter().map(|r| (table.id(py, &names.vocab, &r.atom), r.value, r.confidence)).collect();
        Observation { frame: observation.frame, features: observation.features.clone(), atoms, names: names.clone() }
    }

    /// The runtime's observation.
    pub fn to_runtime(&self, py: Python<'_>) -> Obs {
        let table = self.names.lock(py);
        let atoms = self.atoms.iter().map(|&(id, value, confidence)| table.reading(id, value, confidence)).collect();
        Obs { frame: self.frame, features: self.features.clone(), atoms }
    }
}

#[pymethods]
impl Observation {
    #[getter]
    fn frame(&self) -> u64 {
        self.frame
    }

    #[getter]
    fn features(&self) -> BTreeMap<String, Tensor> {
        self.features.iter().map(|(k, t)| (k.clone(), Tensor { inner: t.clone() })).collect()
    }

    /// One feature, or `None`.
    fn feature(&self, name: &str) -> Option<Tensor> {
        self.features.get(name).map(|t| Tensor { inner: t.clone() })
    }

    #[getter]
    fn atoms<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let table = self.names.lock(py);
        for &(id, value, _) in &self.atoms {
            d.set_item(table.text(py, id), PyBool::new(py, value))?;
        }
        Ok(d)
    }

    #[getter]
    fn readings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let l = PyList::empty(py);
        let table = self.names.lock(py);
        for &(id, value, confidence) in &self.atoms {
            l.append((table.text(py, id), value, confidence))?;
        }
        Ok(l)
    }

    fn __repr__(&self) -> String {
        format!("Observation(frame={}, {} features, {} atoms)", self.frame, self.features.len(), self.atoms.len())
    }
}

const READINGS: &str = "a dict {atom: bool} or {atom: (bool, confidence)}, or a list of (atom, bool[, confidence]) tuples";

fn reading(table: &mut Table, vocab: &Vocabulary, atom: &Bound<'_, PyAny>, value: &Bound<'_, PyAny>) -> PyResult<AtomReading> {
    let text =
        atom.cast::<PyString>().map_err(|_| PyTypeError::new_err(format!("an atom must be a str like \"(is-open drawer)\", not {}", type_name(atom))))?;
    let id = table.read(atom.py(), vocab, text)?;
    let (v, confidence) = if let Ok(b) = value.cast::<PyBool>() {
        (b.is_true(), 1.0)
    } else if let Ok(t) = value.cast::<PyTuple>() {
        let (b, c): (bool, f32) = t.extract().map_err(|_| {
            PyTypeError::new_err(format!("the reading of {} must be (bool, confidence), got {}", text, t.repr().map(|r| r.to_string()).unwrap_or_default()))
        })?;
        (b, c)
    } else {
        return Err(PyTypeError::new_err(format!("the value of {text} must be a bool or (bool, confidence), not {}", type_name(value))));
    };
    if !(0.0..=1.0).contains(&confidence) {
        return Err(PyValueError::new_err(format!("the confidence of {text} must lie in [0, 1], not {confidence}")));
    }
    Ok(table.reading(id, v, confidence))
}

/// Atom readings from a perception's answer (or an observation's `atoms`).
fn readings(obj: &Bound<'_, PyAny>, names: &AtomNames) -> PyResult<Vec<AtomReading>> {
    let py = obj.py();
    let mut table = names.lock(py);
    let vocab = &names.vocab;
    let mut out = Vec::new();
    if let Ok(d) = obj.cast::<PyDict>() {
        out.reserve(d.len());
        for (k, v) in d.iter() {
            out.push(reading(&mut table, vocab, &k, &v)?);
        }
        return Ok(out);
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        for item in obj.try_iter()? {
            let item = item?;
            let t = item.cast::<PyTuple>().map_err(|_| PyTypeError::new_err(format!("expected {READINGS}; an item is a {}", type_name(&item))))?;
            match t.len() {
                2 => out.push(reading(&mut table, vocab, &t.get_item(0)?, &t.get_item(1)?)?),
                3 => {
                    let pair = PyTuple::new(py, [t.get_item(1)?, t.get_item(2)?])?;
                    out.push(reading(&mut table, vocab, &t.get_item(0)?, pair.as_any())?);
                }
                n => return Err(PyTypeError::new_err(format!("expected {READINGS}; a tuple has {n} items"))),
            }
        }
        return Ok(out);
    }
    Err(PyTypeError::new_err(format!("expected {READINGS}, got {}", type_name(obj))))
}

/// A Python perception: `perceive(observation) -> readings`.
pub struct PyPerception {
    obj: Py<PyAny>,
    names: Arc<AtomNames>,
    slot: ErrorSlot,
}

impl PyPerception {
    pub fn new(obj: Py<PyAny>, names: Arc<AtomNames>, slot: ErrorSlot) -> Self {
        PyPerception { obj, names, slot }
    }
}

impl Perception for PyPerception {
    fn perceive(&mut self, observation: &Obs, _vocab: &Vocabulary) -> Result<Vec<AtomReading>, ComponentError> {
        let (obj, names) = (&self.obj, &self.names);
        call(&self.slot, "perception.perceive(observation)", |py| {
            let o = Bound::new(py, Observation::new(py, observation, names))?;
            let answer = obj.bind(py).call_method1(intern!(py, "perceive"), (o,))?;
            readings(&answer, names).map_err(|e| {
                let why = e.value(py).to_string();
                if e.is_instance_of::<PyValueError>(py) {
                    PyValueError::new_err(format!("perceive returned {why}"))
                } else {
                    PyTypeError::new_err(format!("perceive returned the wrong type: {why}"))
                }
            })
        })
    }
}

/// A Python geometry oracle: `evaluate(atom, observation) -> bool | None`.
pub struct PyGeometry {
    obj: Py<PyAny>,
    names: Arc<AtomNames>,
    slot: ErrorSlot,
}

impl PyGeometry {
    pub fn new(obj: Py<PyAny>, names: Arc<AtomNames>, slot: ErrorSlot) -> Self {
        PyGeometry { obj, names, slot }
    }
}

impl GeometryOracle for PyGeometry {
    fn evaluate(&mut self, atom: &Atom, observation: &Obs, vocab: &Vocabulary) -> Option<bool> {
        // The trait has no error path: a failure is kept and undecided here,
        // and the executor's caller raises it after the call.
        let (obj, names) = (&self.obj, &self.names);
        call(&self.slot, "geometry.evaluate(atom, observation)", |py| {
            let text = {
                let mut table = names.lock(py);
                let id = table.id(py, vocab, atom);
                table.text(py, id)
            };
            let o = Bound::new(py, Observation::new(py, observation, names))?;
            let answer = obj.bind(py).call_method1(intern!(py, "evaluate"), (&text, o))?;
            if answer.is_none() {
                return Ok(None);
            }
            answer
                .cast::<PyBool>()
                .map(|b| Some(b.is_true()))
                .map_err(|_| PyTypeError::new_err(format!("evaluate({text}) must return a bool or None, not {}", type_name(&answer))))
        })
        .ok()
        .flatten()
    }
}

/// An action for Python: a behavior call's text, or the command as a list of floats.
pub fn action_to_py<'py>(py: Python<'py>, action: &Action, vocab: &Vocabulary) -> PyResult<Bound<'py, PyAny>> {
    Ok(match action {
        Action::Behavior(c) => PyString::new(py, &c.text(vocab)).into_any(),
        Action::Command(v) => PyList::new(py, v)?.into_any(),
    })
}

/// A behavior call from its text `(name arg ...)`.
pub fn call_from_text(text: &str, vocab: &Vocabulary) -> PyResult<BehaviorCall> {
    let t = text.trim();
    let inner = t
        .strip_prefix('(')
        .and_then(|x| x.strip_suffix(')'))
        .ok_or_else(|| PyValueError::new_err(format!("`{t}` is not a behavior call: expected `(name arg ...)`")))?;
    let mut words = inner.split_whitespace();
    let name = words.next().ok_or_else(|| PyValueError::new_err(format!("`{t}` names no behavior")))?;
    let action = vocab.domain.action_by_name(name).ok_or_else(|| PyValueError::new_err(format!("unknown behavior `{name}` in `{t}`")))?;
    let args = words.map(|w| vocab.object(w).ok_or_else(|| PyValueError::new_err(format!("unknown object `{w}` in `{t}`")))).collect::<PyResult<Vec<_>>>()?;
    let arity = vocab.domain.actions[action.index()].arity as usize;
    if args.len() != arity {
        return Err(PyValueError::new_err(format!("`{name}` takes {arity} argument(s), `{t}` gives {}", args.len())));
    }
    Ok(BehaviorCall { action, args })
}

/// A Python action: `"(name arg ...)"` for a behavior executed as one
/// step, or a sequence of floats for a robot command.
pub fn action_from_py(obj: &Bound<'_, PyAny>, vocab: &Vocabulary) -> PyResult<Action> {
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(Action::Behavior(call_from_text(&s.to_cow()?, vocab)?));
    }
    let v: Vec<f32> = obj
        .extract()
        .map_err(|_| PyTypeError::new_err(format!("an action must be a str \"(behavior arg ...)\" or a list of floats, not {}", type_name(obj))))?;
    Ok(Action::Command(v))
}

/// Python policies: `start(call) -> policy`, the policy's `act(observation) -> (action, done)`.
pub struct PyPolicies {
    obj: Py<PyAny>,
    names: Arc<AtomNames>,
    slot: ErrorSlot,
}

impl PyPolicies {
    pub fn new(obj: Py<PyAny>, names: Arc<AtomNames>, slot: ErrorSlot) -> Self {
        PyPolicies { obj, names, slot }
    }
}

struct PyPolicy {
    obj: Py<PyAny>,
    names: Arc<AtomNames>,
    slot: ErrorSlot,
}

impl Policies for PyPolicies {
    fn start(&mut self, c: &BehaviorCall, vocab: &Vocabulary) -> Result<Box<dyn Policy>, ComponentError> {
        let text = c.text(vocab);
        let obj = call(&self.slot, "policies.start(call)", |py| {
            let policy = self.obj.bind(py).call_method1(intern!(py, "start"), (text.as_str(),))?;
            require(&policy, "policy", &["act"])?;
            Ok(policy.unbind())
        })?;
        Ok(Box::new(PyPolicy { obj, names: self.names.clone(), slot: self.slot.clone() }))
    }
}

impl Policy for PyPolicy {
    fn act(&mut self, observation: &Obs) -> Result<PolicyStep, ComponentError> {
        let (obj, names) = (&self.obj, &self.names);
        call(&self.slot, "policy.act(observation)", |py| {
            let o = Bound::new(py, Observation::new(py, observation, names))?;
            let answer = obj.bind(py).call_method1(intern!(py, "act"), (o,))?;
            let t = answer.cast::<PyTuple>().map_err(|_| PyTypeError::new_err(format!("act must return (action, done), not {}", type_name(&answer))))?;
            if t.len() != 2 {
                return Err(PyTypeError::new_err(format!("act must return (action, done), not a tuple of {}", t.len())));
            }
            let action = action_from_py(&t.get_item(0)?, &names.vocab)?;
            let done = t.get_item(1)?.cast::<PyBool>().map_err(|_| PyTypeError::new_err("act's `done` must be a bool"))?.is_true();
            Ok(PolicyStep { action, done })
        })
    }
}

/// A Python environment: `observe() -> observation`, `step(action) -> observation`.
pub struct PyEnvironment {
    obj: Py<PyAny>,
    names: Arc<AtomNames>,
    slot: ErrorSlot,
}

impl PyEnvironment {
    pub fn new(obj: Py<PyAny>, names: Arc<AtomNames>, slot: ErrorSlot) -> Self {
        PyEnvironment { obj, names, slot }
    }
}

const OBSERVATION: &str = "a bladec.Observation or a dict {\"frame\": int, \"atoms\": {atom: bool}, \"features\": {name: [float] or (shape, [float])}}";

/// An observation from Python: a `bladec.Observation` as it is, or a dict.
pub fn observation_from_py(obj: &Bound<'_, PyAny>, names: &AtomNames) -> PyResult<Obs> {
    let py = obj.py();
    if let Ok(o) = obj.cast::<Observation>() {
        let o = o.get();
        if !Arc::ptr_eq(&o.names.vocab, &names.vocab) {
            // Another executor's observation: its atom ids are not ours.
            let theirs = o.to_runtime(py);
            let mut atoms = Vec::with_capacity(theirs.atoms.len());
            for r in &theirs.atoms {
                let text = o.names.vocab.atom_text(&r.atom);
                let atom = names.vocab.parse_atom(&text).map_err(|e| PyValueError::new_err(format!("the observation is of another problem: {e}")))?;
                atoms.push(AtomReading { atom, ..r.clone() });
            }
            return Ok(Obs { atoms, ..theirs });
        }
        return Ok(o.to_runtime(py));
    }
    let d = obj.cast::<PyDict>().map_err(|_| PyTypeError::new_err(format!("expected {OBSERVATION}, got {}", type_name(obj))))?;
    let frame: u64 = match d.get_item("frame")? {
        Some(f) => f.extract().map_err(|_| PyTypeError::new_err("the observation's `frame` must be a non-negative int"))?,
        None => return Err(PyTypeError::new_err(format!("the observation has no `frame`: expected {OBSERVATION}"))),
    };
    let atoms = match d.get_item("atoms")? {
        Some(a) => readings(&a, names)?,
        None => Vec::new(),
    };
    let mut features = BTreeMap::new();
    if let Some(f) = d.get_item("features")? {
        let f = f.cast::<PyDict>().map_err(|_| PyTypeError::new_err("the observation's `features` must be a dict"))?;
        for (k, v) in f.iter() {
            let name: String = k.extract().map_err(|_| PyTypeError::new_err("feature names must be str"))?;
            let tensor = if let Ok(t) = v.cast::<Tensor>() {
                t.get().inner.clone()
            } else if let Ok((shape, data)) = v.extract::<(Vec<usize>, Vec<f32>)>() {
                RTensor::new(shape, data).map_err(|e| PyValueError::new_err(format!("feature `{name}`: {e}")))?
            } else {
                let data: Vec<f32> = v.extract().map_err(|_| PyTypeError::new_err(format!("feature `{name}` must be a list of floats or (shape, data)")))?;
                RTensor::vector(data)
            };
            features.insert(name, tensor);
        }
    }
    Ok(Obs { frame, features, atoms })
}

impl Environment for PyEnvironment {
    fn observe(&mut self, _vocab: &Vocabulary) -> Result<Obs, ComponentError> {
        let (obj, names) = (&self.obj, &self.names);
        call(&self.slot, "environment.observe()", |py| {
            let answer = obj.bind(py).call_method0(intern!(py, "observe"))?;
            observation_from_py(&answer, names)
        })
    }

    fn step(&mut self, action: &Action, vocab: &Vocabulary) -> Result<Obs, ComponentError> {
        let (obj, names) = (&self.obj, &self.names);
        call(&self.slot, "environment.step(action)", |py| {
            let a = action_to_py(py, action, vocab)?;
            let answer = obj.bind(py).call_method1(intern!(py, "step"), (a,))?;
            observation_from_py(&answer, names)
        })
    }
}

/// Checks up front that `obj` has the methods of its role, so a missing
/// method is a `TypeError` at construction, not mid-episode.
pub fn require(obj: &Bound<'_, PyAny>, role: &str, methods: &[&str]) -> PyResult<()> {
    for m in methods {
        if !obj.hasattr(*m)? {
            return Err(PyTypeError::new_err(format!("the {role} ({}) has no `{m}` method; a {role} needs {}", type_name(obj), methods.join(", "))));
        }
    }
    Ok(())
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Observation>()?;
    m.add_class::<Tensor>()?;
    Ok(())
}
