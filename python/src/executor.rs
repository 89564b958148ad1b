//! `bladec.Executor`: the runtime's bi-level executor (plan, check level 2
//! in the now, act, replan) run from Python, with any of its parts written
//! in Python (`parts`). The loop runs in Rust with the GIL released; each
//! call into a Python part takes it for that call only. Parts left out are
//! the runtime's own: the ground-truth symbolic environment (with seeded
//! faults), the one-step symbolic policies, and perception that trusts the
//! observation's readings.

use crate::convert::serialize_py;
use crate::ir::{Domain, Problem};
use crate::parts::{require, ErrorSlot, PyEnvironment, PyGeometry, PyPerception, PyPolicies};
use crate::ExecutorError;
use bladec_runtime::behavior::AtomSet;
use bladec_runtime::symbolic::{FaultKind, Faults, ReadingsPerception, SymbolicEnv, SymbolicPolicies};
use bladec_runtime::{Budgets, Environment, ExecutorConfig, Parts, Perception, Policies, RunReport as Report, RuntimeError, Vocabulary};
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
    if let Some(cause) = slot.take() {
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

/// Runs episodes of a problem through the executor with Python parts.
#[pyclass(module = "bladec", frozen)]
#[derive(Debug)]
pub struct Executor {
    vocab: Arc<Vocabulary>,
    perception: Option<Py<PyAny>>,
    policies: Option<Py<PyAny>>,
    environment: Option<Py<PyAny>>,
    geometry: Option<Py<PyAny>>,
    config: ExecutorConfig,
    truth: Option<AtomSet>,
    faults: Faults,
}

#[pymethods]
impl Executor {
    #[new]
    #[pyo3(signature = (domain, problem, *, perception = None, policies = None, environment = None, geometry = None,
        max_replans = 20, max_steps = 200, max_behavior_steps = 100, time_limit = 30.0, max_depth = 3,
        min_confidence = 0.6, confirm_stops = true, planner_time_limit = 5.0, truth = None, fault = "none", fault_rate = 0.0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        domain: &Domain,
        problem: &Problem,
        perception: Option<Bound<'_, PyAny>>,
        policies: Option<Bound<'_, PyAny>>,
        environment: Option<Bound<'_, PyAny>>,
        geometry: Option<Bound<'_, PyAny>>,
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
        let kind = FaultKind::parse(fault).ok_or_else(|| PyValueError::new_err(format!("unknown fault {fault:?}: expected none, fail, perturb or flip")))?;
        if !(0.0..=1.0).contains(&fault_rate) {
            return Err(PyValueError::new_err(format!("fault_rate must be a probability, not {fault_rate}")));
        }
        if environment.is_some() && (truth.is_some() || kind != FaultKind::None) {
            return Err(PyValueError::new_err("truth and fault configure the built-in symbolic environment: leave them out with a Python environment"));
        }
        let vocab = Arc::new(Vocabulary::new(problem.data.domain.clone(), problem.data.problem.clone()));
        let truth = match truth {
            Some(t) => {
                let tv = Vocabulary::new(t.data.domain.clone(), t.data.problem.clone());
                Some(bladec_runtime::eval::truth_from(&vocab, &tv).map_err(PyValueError::new_err)?)
            }
            None => None,
        };
        Ok(Executor {
            vocab,
            perception: perception.map(Bound::unbind),
            policies: policies.map(Bound::unbind),
            environment: environment.map(Bound::unbind),
            geometry: geometry.map(Bound::unbind),
            config: config(max_replans, max_steps, max_behavior_steps, time_limit, max_depth, min_confidence, confirm_stops, planner_time_limit)?,
            truth,
            faults: Faults { kind, rate: fault_rate },
        })
    }

    /// Runs one episode to a stop (goal, dead end or budget); `seed` seeds
    /// the symbolic environment's faults. Raises `ExecutorError` (caused by
    /// the part's own exception when a Python part failed).
    #[pyo3(signature = (id = "episode", *, seed = 0))]
    fn run(&self, py: Python<'_>, id: &str, seed: u64) -> PyResult<RunReport> {
        let slot = ErrorSlot::default();
        let vocab = &self.vocab;
        let outcome = py.detach(|| -> Result<(Report, Option<bool>), RuntimeError> {
            let attach = |o: &Option<Py<PyAny>>| o.as_ref().map(|o| Python::attach(|py| o.clone_ref(py)));
            let mut symbolic = match &self.environment {
                Some(_) => None,
                None => {
                    let truth = self.truth.clone().unwrap_or_else(|| {
                        vocab
                            .problem
                            .init
                            .iter()
                            .map(|a| bladec_planner::task::AtomKey { predicate: a.predicate, args: a.args.clone().into_boxed_slice() })
                            .collect()
                    });
                    Some(SymbolicEnv::new(vocab, truth, self.faults, seed)?)
                }
            };
            let mut py_env = attach(&self.environment).map(|o| PyEnvironment::new(o, vocab.clone(), slot.clone()));
            let mut py_perception = attach(&self.perception).map(|o| PyPerception::new(o, vocab.clone(), slot.clone()));
            let mut py_policies = attach(&self.policies).map(|o| PyPolicies::new(o, vocab.clone(), slot.clone()));
            let mut py_geometry = attach(&self.geometry).map(|o| PyGeometry::new(o, vocab.clone(), slot.clone()));
            let (mut readings, mut one_step) = (ReadingsPerception, SymbolicPolicies);
            let environment: &mut dyn Environment = match (&mut py_env, &mut symbolic) {
                (Some(e), _) => e,
                (None, Some(s)) => s,
                (None, None) => return Err(RuntimeError::new("no environment")),
            };
            let perception: &mut dyn Perception = match &mut py_perception {
                Some(p) => p,
                None => &mut readings,
            };
            let policies: &mut dyn Policies = match &mut py_policies {
                Some(p) => p,
                None => &mut one_step,
            };
            let geometry = py_geometry.as_mut().map(|g| g as &mut dyn bladec_runtime::GeometryOracle);
            let mut exec = bladec_runtime::Executor::new(vocab, self.config.clone());
            let mut report = exec.run(Parts { environment, perception, policies, geometry }, id)?;
            let success = symbolic.as_ref().map(|s| {
                report.stop == bladec_runtime::Stop::Goal
                    && bladec_runtime::formula::eval(&vocab.problem.goal, &vocab.problem.goal_vars, vocab, s.truth()).unwrap_or(false)
            });
            if let Some(s) = &symbolic {
                report.trace.faults = s.log.clone();
            }
            Ok((report, success))
        });
        match outcome {
            Ok((report, success)) => match slot.take() {
                // A geometry oracle's failure does not stop the executor (its
                // interface has no error path); it is raised all the same.
                Some(e) => {
                    let err = ExecutorError::new_err(format!("a Python part failed during the episode: {}", e.value(py)));
                    err.set_cause(py, Some(e));
                    Err(err)
                }
                None => RunReport::new(py, &report, vocab, success, 0),
            },
            Err(e) => Err(run_error(py, e.message, &slot)),
        }
    }

    fn __repr__(&self) -> String {
        let python: Vec<&str> =
            [("perception", &self.perception), ("policies", &self.policies), ("environment", &self.environment), ("geometry", &self.geometry)]
                .iter()
                .filter(|(_, o)| o.is_some())
                .map(|(n, _)| *n)
                .collect();
        format!(
            "Executor(problem={:?}, python parts: {})",
            self.vocab.problem.symbols.resolve(self.vocab.problem.name),
            if python.is_empty() { "none".into() } else { python.join(", ") }
        )
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Executor>()?;
    m.add_class::<RunReport>()?;
    crate::parts::register(m)
}
