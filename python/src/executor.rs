//! `bladec.Executor`: the runtime's bi-level executor (plan, check level 2
//! in the now, act, replan) run from Python, with any of its parts written
//! in Python (`parts`, `observer`): a whole episode with `run`, or step by
//! step with `start` (`episode`). The loop runs in Rust with the GIL
//! released; each call into a Python part takes it for that call only.
//! Parts left out are the executor's defaults: the ground-truth symbolic
//! environment (with seeded faults, `symbolic`), one-step symbolic
//! policies, and perception that trusts the observation's readings.

use crate::atoms::AtomNames;
use crate::convert::serialize_py;
use crate::episode::Episode;
use crate::ir::{Domain, Problem};
use crate::observer::PyObserver;
use crate::parts::{require, ErrorSlot, PyEnvironment, PyGeometry, PyPerception, PyPolicies};
use crate::symbolic::SymbolicEnvironment;
use crate::ExecutorError;
use bladec_runtime::testing::{FaultKind, Faults, ReadingsPerception, SymbolicEnv, SymbolicPolicies};
use bladec_runtime::{
    AtomReading, AtomSet, BehaviorCall, Budgets, ComponentError, Environment, ExecutorConfig, Observation, Parts, Perception, Policies, Policy,
    RunReport as Report, Stop, Vocabulary,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use std::sync::Arc;
use std::time::Duration;

/// How one episode ended, with its trace.
#[pyclass(module = "bladec", frozen, get_all)]
#[derive(Debug)]
pub struct RunReport {
    /// `goal`, `dead_end` or `budget`.
    pub stop: String,
    /// Why, in words (`the goal holds`, `step budget exhausted`, ...).
    pub detail: String,
    pub replans: u32,
    pub steps: u64,
    /// The executor's final belief: the atoms it takes to be true.
    pub belief: Vec<String>,
    /// The execution trace (demo-trace format plus `plans` and `outcome`).
    pub trace: Py<PyAny>,
    /// Whether the goal holds in the environment's true final state, where
    /// the environment knows it (symbolic, simulator); `None` otherwise.
    pub success: Option<bool>,
    /// Physics steps the simulator ran (0 outside it).
    pub physics_steps: u64,
}

#[pymethods]
impl RunReport {
    fn __repr__(&self) -> String {
        format!("RunReport(stop={:?}, detail={:?}, replans={}, steps={}, success={:?})", self.stop, self.detail, self.replans, self.steps, self.success)
    }
}

impl RunReport {
    pub fn new(py: Python<'_>, report: &Report, vocab: &Vocabulary, success: Option<bool>, physics_steps: u64) -> PyResult<Self> {
        Ok(RunReport {
            stop: report.stop.category().to_string(),
            detail: report.stop.detail(),
            replans: report.replans,
            steps: report.steps,
            belief: report.belief.iter().map(|a| vocab.atom_text(a)).collect(),
            trace: serialize_py(py, &report.trace)?.unbind(),
            success,
            physics_steps,
        })
    }
}

/// The error of a failed run: the kept Python error of a part (as the
/// cause of an `ExecutorError` saying which part), else the runtime's.
pub fn run_error(py: Python<'_>, message: String, slot: &ErrorSlot) -> PyErr {
    let err = ExecutorError::new_err(message);
    if let Some((_, cause)) = slot.take() {
        err.set_cause(py, Some(cause));
    }
    err
}

/// The executor's budgets and settings from keyword arguments.
#[allow(clippy::too_many_arguments)]
pub fn config(
    max_replans: u32,
    max_steps: u64,
    max_behavior_steps: u64,
    time_limit: f64,
    max_depth: u32,
    min_confidence: f32,
    confirm_stops: bool,
    planner_time_limit: f64,
) -> PyResult<ExecutorConfig> {
    let secs = |what: &str, s: f64| {
        if s.is_finite() && s > 0.0 {
            Ok(Duration::from_secs_f64(s))
        } else {
            Err(PyValueError::new_err(format!("{what} must be a positive number of seconds, not {s}")))
        }
    };
    if !(0.0..=1.0).contains(&min_confidence) {
        return Err(PyValueError::new_err(format!("min_confidence must lie in [0, 1], not {min_confidence}")));
    }
    let mut c = ExecutorConfig {
        budgets: Budgets { max_replans, max_steps, max_behavior_steps, time: secs("time_limit", time_limit)?, max_depth },
        min_confidence,
        confirm_stops,
        ..ExecutorConfig::default()
    };
    c.planner.limits.time = Some(secs("planner_time_limit", planner_time_limit)?);
    Ok(c)
}

/// Perception: a Python object's, or the observation's own readings.
enum PerceptionPart {
    Python(PyPerception),
    Readings(ReadingsPerception),
}

impl Perception for PerceptionPart {
    fn perceive(&mut self, observation: &Observation, vocab: &Vocabulary) -> Result<Vec<AtomReading>, ComponentError> {
        match self {
            PerceptionPart::Python(p) => p.perceive(observation, vocab),
            PerceptionPart::Readings(p) => p.perceive(observation, vocab),
        }
    }
}

/// Policies: a Python object's, or each behavior as one symbolic action.
enum PoliciesPart {
    Python(PyPolicies),
    OneStep(SymbolicPolicies),
}

impl Policies for PoliciesPart {
    fn start(&mut self, call: &BehaviorCall, vocab: &Vocabulary) -> Result<Box<dyn Policy>, ComponentError> {
        match self {
            PoliciesPart::Python(p) => p.start(call, vocab),
            PoliciesPart::OneStep(p) => p.start(call, vocab),
        }
    }
}

/// The Python objects of one episode's parts (`Send`, unlike the
/// runtime's `Parts`: built into those on the thread that runs the
/// episode).
pub struct PartObjects {
    perception: Option<Py<PyAny>>,
    policies: Option<Py<PyAny>>,
    geometry: Option<Py<PyAny>>,
    observer: Option<PyObserver>,
}

impl PartObjects {
    /// The runtime's parts.
    pub fn build(self, names: &Arc<AtomNames>, slot: &ErrorSlot) -> Parts<'static> {
        let perception = match self.perception {
            Some(o) => PerceptionPart::Python(PyPerception::new(o, names.clone(), slot.clone())),
            None => PerceptionPart::Readings(ReadingsPerception),
        };
        let policies = match self.policies {
            Some(o) => PoliciesPart::Python(PyPolicies::new(o, names.clone(), slot.clone())),
            None => PoliciesPart::OneStep(SymbolicPolicies),
        };
        let mut parts = Parts::new(perception, policies);
        if let Some(o) = self.geometry {
            parts = parts.with_geometry(PyGeometry::new(o, names.clone(), slot.clone()));
        }
        if let Some(o) = self.observer {
            parts = parts.with_observer(o);
        }
        parts
    }
}

/// The built-in environment's settings: the true initial state and faults.
#[derive(Clone, Debug)]
pub struct WorldSettings {
    pub truth: Option<AtomSet>,
    pub faults: Faults,
}

impl WorldSettings {
    pub fn world(&self, vocab: &Vocabulary, seed: u64) -> Result<SymbolicEnv, bladec_runtime::RuntimeError> {
        SymbolicEnv::new(vocab, self.truth.clone().unwrap_or_else(|| vocab.initial_atoms()), self.faults, seed)
    }
}

/// Runs episodes of a problem through the executor with Python parts.
#[pyclass(module = "bladec", frozen)]
#[derive(Debug)]
pub struct Executor {
    exec: bladec_runtime::Executor,
    names: Arc<AtomNames>,
    perception: Option<Py<PyAny>>,
    policies: Option<Py<PyAny>>,
    environment: Option<Py<PyAny>>,
    geometry: Option<Py<PyAny>>,
    observer: Option<Py<PyAny>>,
    world: WorldSettings,
}

impl Executor {
    fn objects(&self, py: Python<'_>, observer: Option<&Bound<'_, PyAny>>, slot: &ErrorSlot) -> PyResult<PartObjects> {
        let clone = |o: &Option<Py<PyAny>>| o.as_ref().map(|o| o.clone_ref(py));
        let observer = match observer.map(|o| o.clone().unbind()).or_else(|| clone(&self.observer)) {
            Some(o) => Some(PyObserver::new(o.bind(py), slot.clone())?),
            None => None,
        };
        Ok(PartObjects { perception: clone(&self.perception), policies: clone(&self.policies), geometry: clone(&self.geometry), observer })
    }
}

/// The true state of another problem over the same objects, in `vocab`'s ids.
pub fn truth_of(vocab: &Vocabulary, truth: Option<&Problem>) -> PyResult<Option<AtomSet>> {
    truth
        .map(|t| {
            let tv = Vocabulary::new(t.data.domain.clone(), t.data.problem.clone());
            vocab.atoms_of_problem(&tv).map_err(|e| PyValueError::new_err(e.to_string()))
        })
        .transpose()
}

#[pymethods]
impl Executor {
    #[new]
    #[pyo3(signature = (domain, problem, *, perception = None, policies = None, environment = None, geometry = None, observer = None,
        max_replans = 20, max_steps = 200, max_behavior_steps = 100, time_limit = 30.0, max_depth = 3,
        min_confidence = 0.6, confirm_stops = true, planner_time_limit = 5.0, truth = None, fault = "none", fault_rate = 0.0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        domain: &Domain,
        problem: &Problem,
        perception: Option<Bound<'_, PyAny>>,
        policies: Option<Bound<'_, PyAny>>,
        environment: Option<Bound<'_, PyAny>>,
        geometry: Option<Bound<'_, PyAny>>,
        observer: Option<Bound<'_, PyAny>>,
        max_replans: u32,
        max_steps: u64,
        max_behavior_steps: u64,
        time_limit: f64,
        max_depth: u32,
        min_confidence: f32,
        confirm_stops: bool,
        planner_time_limit: f64,
        truth: Option<&Problem>,
        fault: &str,
        fault_rate: f64,
    ) -> PyResult<Self> {
        if !Arc::ptr_eq(&domain.data, &problem.domain.data) {
            return Err(PyValueError::new_err("the problem was loaded against another domain"));
        }
        for (obj, role, methods) in [
            (&perception, "perception", &["perceive"][..]),
            (&policies, "policies", &["start"][..]),
            (&environment, "environment", &["observe", "step"][..]),
            (&geometry, "geometry oracle", &["evaluate"][..]),
        ] {
            if let Some(o) = obj {
                require(o, role, methods)?;
            }
        }
        if let Some(o) = &observer {
            PyObserver::new(o, ErrorSlot::default())?;
        }
        let kind = FaultKind::parse(fault).ok_or_else(|| PyValueError::new_err(format!("unknown fault {fault:?}: expected none, fail, perturb or flip")))?;
        if !(0.0..=1.0).contains(&fault_rate) {
            return Err(PyValueError::new_err(format!("fault_rate must be a probability, not {fault_rate}")));
        }
        if environment.is_some() && (truth.is_some() || kind != FaultKind::None) {
            return Err(PyValueError::new_err("truth and fault configure the built-in symbolic environment: leave them out with a Python environment"));
        }
        let vocab = Arc::new(Vocabulary::new(problem.data.domain.clone(), problem.data.problem.clone()));
        let truth = truth_of(&vocab, truth)?;
        let config = config(max_replans, max_steps, max_behavior_steps, time_limit, max_depth, min_confidence, confirm_stops, planner_time_limit)?;
        Ok(Executor {
            exec: bladec_runtime::Executor::new(vocab.clone(), config),
            names: AtomNames::new(py, vocab),
            perception: perception.map(Bound::unbind),
            policies: policies.map(Bound::unbind),
            environment: environment.map(Bound::unbind),
            geometry: geometry.map(Bound::unbind),
            observer: observer.map(Bound::unbind),
            world: WorldSettings { truth, faults: Faults { kind, rate: fault_rate } },
        })
    }

    /// Runs one episode to a stop (goal, dead end or budget) in the
    /// Python environment, or else the built-in symbolic one, whose faults
    /// `seed` seeds. `observer` replaces the executor's for this episode.
    /// Raises `ExecutorError` (caused by the part's own exception when a
    /// Python part failed).
    #[pyo3(signature = (id = "episode", *, seed = 0, observer = None))]
    fn run(&self, py: Python<'_>, id: &str, seed: u64, observer: Option<Bound<'_, PyAny>>) -> PyResult<RunReport> {
        let slot = ErrorSlot::default();
        let objects = self.objects(py, observer.as_ref(), &slot)?;
        let environment = self.environment.as_ref().map(|o| o.clone_ref(py));
        let (names, exec) = (&self.names, &self.exec);
        let vocab = exec.vocabulary();
        let outcome = py.detach(|| -> Result<(Report, Option<bool>), bladec_runtime::RuntimeError> {
            let parts = objects.build(names, &slot);
            match environment {
                Some(o) => {
                    let mut env = PyEnvironment::new(o, names.clone(), slot.clone());
                    Ok((exec.run(&mut env, parts, id)?, None))
                }
                None => {
                    let mut env = self.world.world(vocab, seed)?;
                    let mut report = exec.run(&mut env, parts, id)?;
                    report.trace.faults = env.log.clone();
                    let success = report.stop == Stop::Goal && vocab.goal_holds(env.truth());
                    Ok((report, Some(success)))
                }
            }
        });
        match outcome {
            Ok((report, success)) => match slot.take() {
                // A geometry oracle's or an observer's failure does not stop
                // the executor (their interfaces have no error path); it is
                // raised all the same.
                Some(e) => Err(part_failed(py, e)),
                None => RunReport::new(py, &report, vocab, success, 0),
            },
            Err(e) => Err(run_error(py, e.to_string(), &slot)),
        }
    }

    /// Starts an episode to step through from Python: `step(observation)`
    /// decides, `finish()` reports. `observer` replaces the executor's for
    /// this episode. A Python `environment` given to the executor is not
    /// used here: the caller observes and acts.
    #[pyo3(signature = (id = "episode", *, observer = None))]
    fn start(&self, py: Python<'_>, id: &str, observer: Option<Bound<'_, PyAny>>) -> PyResult<Episode> {
        let slot = ErrorSlot::default();
        let objects = self.objects(py, observer.as_ref(), &slot)?;
        Episode::start(self.exec.clone(), objects, self.names.clone(), slot, id)
    }

    /// The built-in symbolic environment that `run` uses without a Python
    /// one (the executor's `truth` and `fault`, seeded by `seed`), to step
    /// an episode against.
    #[pyo3(signature = (*, seed = 0))]
    fn symbolic_environment(&self, seed: u64) -> PyResult<SymbolicEnvironment> {
        let env = self.world.world(self.exec.vocabulary(), seed).map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(SymbolicEnvironment::new(env, self.names.clone()))
    }

    /// For `bench/python.sh`: the mean seconds of `n` perceptions of the
    /// symbolic world's first observation through the path an episode
    /// takes (the observation wrapped, the GIL taken, the answer read back
    /// into readings), by `perception` or, when it is `None`, by the
    /// runtime's pass-through; the GIL is released between calls, as in
    /// an episode. With `every_atom` the observation reads every
    /// well-typed ground atom of every predicate (true where the world's
    /// truth has it), the most a perception could be handed.
    #[pyo3(signature = (perception = None, n = 1000, every_atom = false))]
    fn _time_perception(&self, py: Python<'_>, perception: Option<Bound<'_, PyAny>>, n: u32, every_atom: bool) -> PyResult<f64> {
        if let Some(p) = &perception {
            require(p, "perception", &["perceive"])?;
        }
        let vocab = self.exec.vocabulary();
        let obs = self.world.world(vocab, 0).and_then(|mut w| w.observe(vocab).map_err(bladec_runtime::RuntimeError::Environment));
        let mut obs = obs.map_err(|e| PyValueError::new_err(e.to_string()))?;
        if every_atom {
            let truth = self.world.truth.clone().unwrap_or_else(|| vocab.initial_atoms());
            obs.atoms = (0..vocab.domain.predicates.len() as u32)
                .flat_map(|p| vocab.atoms_of(bladec_compiler::ir::PredId(p)))
                .map(|atom| AtomReading { value: truth.contains(&atom), atom, confidence: 1.0 })
                .collect();
        }
        let slot = ErrorSlot::default();
        let perception = perception.map(Bound::unbind);
        let names = &self.names;
        let elapsed = py.detach(|| -> Result<Duration, ComponentError> {
            let mut part = match perception {
                Some(o) => PerceptionPart::Python(PyPerception::new(o, names.clone(), slot.clone())),
                None => PerceptionPart::Readings(ReadingsPerception),
            };
            part.perceive(&obs, vocab)?;
            let t = std::time::Instant::now();
            for _ in 0..n {
                std::hint::black_box(part.perceive(&obs, vocab)?);
            }
            Ok(t.elapsed())
        });
        match elapsed {
            Ok(t) => Ok(t.as_secs_f64() / f64::from(n.max(1))),
            Err(e) => Err(run_error(py, e.to_string(), &slot)),
        }
    }

    fn __repr__(&self) -> String {
        let python: Vec<&str> = [
            ("perception", &self.perception),
            ("policies", &self.policies),
            ("environment", &self.environment),
            ("geometry", &self.geometry),
            ("observer", &self.observer),
        ]
        .iter()
        .filter(|(_, o)| o.is_some())
        .map(|(n, _)| *n)
        .collect();
        let vocab = self.exec.vocabulary();
        format!(
            "Executor(problem={:?}, python parts: {})",
            vocab.problem.symbols.resolve(vocab.problem.name),
            if python.is_empty() { "none".into() } else { python.join(", ") }
        )
    }
}

/// A Python part's failure that did not stop the episode (a geometry
/// oracle's, an observer's): `what` says which call raised what.
pub fn part_failed(py: Python<'_>, (what, e): (String, PyErr)) -> PyErr {
    let err = ExecutorError::new_err(format!("a Python part failed during the episode: {what}"));
    err.set_cause(py, Some(e));
    err
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Executor>()?;
    m.add_class::<RunReport>()?;
    crate::episode::register(m)?;
    crate::symbolic::register(m)?;
    crate::parts::register(m)
}
