//! `plan` and `validate`: the planner on a checked problem (the GIL is
//! released while it grounds and searches) and the independent validator
//! on a plan given as step texts.

use crate::convert::serialize_py;
use crate::ir::{Domain, Problem};
use crate::PlanError;
use bladec_planner::validate::{parse_plan, validate as validate_plan, Options, Report};
use bladec_planner::{op_text, Algorithm, Config, GroundOptions, HeuristicCosts, HeuristicKind, LimitHit, LimitKind, Limits, Status};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyString;
use std::time::Duration;

fn same_domain(domain: &Domain, problem: &Problem) -> PyResult<()> {
    if std::sync::Arc::ptr_eq(&domain.data, &problem.domain.data) {
        Ok(())
    } else {
        Err(PyValueError::new_err("the problem was loaded against another domain: load it with `Problem.load(path, domain)` for this one"))
    }
}

fn algorithm(search: &str) -> PyResult<Algorithm> {
    Algorithm::from_name(search).ok_or_else(|| {
        let names: Vec<String> = Algorithm::ALL.iter().map(|a| format!("{:?}", a.name())).collect();
        PyValueError::new_err(format!("unknown search {search:?}: expected one of {}", names.join(", ")))
    })
}

fn heuristic(name: &str) -> PyResult<HeuristicKind> {
    Ok(match name {
        "ff" => HeuristicKind::Ff,
        "add" => HeuristicKind::Add,
        "max" => HeuristicKind::Max,
        "blind" => HeuristicKind::Blind,
        "lmcut" => HeuristicKind::LmCut,
        other => return Err(PyValueError::new_err(format!("unknown heuristic {other:?}: expected \"ff\", \"add\", \"max\", \"blind\" or \"lmcut\""))),
    })
}

fn seconds(what: &str, s: Option<f64>) -> PyResult<Option<Duration>> {
    match s {
        None => Ok(None),
        Some(x) if x.is_finite() && x > 0.0 => Ok(Some(Duration::from_secs_f64(x))),
        Some(x) => Err(PyValueError::new_err(format!("{what} must be a positive number of seconds, not {x}"))),
    }
}

/// Plans `problem` and returns the plan as a list of step texts, such as
/// `["(move-slider-left slider table)"]` (the lines `bladec plan` prints).
///
/// `search` is any name `bladec plan --search` takes: "portfolio" (the
/// default, as on the command line: lama and bfws interleaved), "ff"
/// (enforced hill-climbing, then greedy best-first search), "ehc", "gbfs",
/// "astar", "lama", "iw1", "iw2" or "bfws"; `heuristic` is "ff", "add", "max", "blind" or
/// "lmcut" (optimal with A*). By default only level-1 preconditions are
/// planned over (level 2 is checked in the now at run time);
/// `all_levels=True` plans over every level. Greedy plans go through action
/// elimination unless `keep_redundant=True`. Limits: `time_limit` in
/// seconds, `memory_limit_mb`. The GIL is released while it grounds and
/// searches. Without a plan it raises `PlanError`, whose `.status` is
/// "unsolvable", "time_limit", "memory_limit", "failed" or "error".
#[pyfunction]
#[pyo3(signature = (domain, problem, *, search = "portfolio", heuristic = "ff", time_limit = None, memory_limit_mb = None, all_levels = false, keep_redundant = false))]
#[allow(clippy::too_many_arguments)]
fn plan(
    py: Python<'_>,
    domain: &Domain,
    problem: &Problem,
    search: &str,
    heuristic: &str,
    time_limit: Option<f64>,
    memory_limit_mb: Option<u64>,
    all_levels: bool,
    keep_redundant: bool,
) -> PyResult<Vec<String>> {
    same_domain(domain, problem)?;
    let config = Config {
        algorithm: algorithm(search)?,
        heuristic: self::heuristic(heuristic)?,
        heuristic_costs: HeuristicCosts::Auto,
        ground: GroundOptions { all_levels, ..GroundOptions::default() },
        limits: Limits { time: seconds("time_limit", time_limit)?, memory: memory_limit_mb.map(|m| (m as usize) << 20) },
        eliminate_redundant: !keep_redundant,
        ..Config::default()
    };
    let data = &problem.data;
    let outcome = py.detach(|| bladec_planner::plan(&data.domain, &data.problem, &config));
    let outcome = outcome.map_err(|e| {
        let mut message = format!("cannot plan: {}", e.message);
        if let Some(h) = &e.help {
            message.push_str(&format!("\n  help: {h}"));
        }
        plan_error(py, message, "error")
    })?;
    let (status, why) = match outcome.status() {
        Status::Solved(_) => {
            let steps = outcome.plan().unwrap_or_default();
            return Ok(steps.into_iter().map(|op| op_text(&data.domain, &data.problem, &outcome.task, op)).collect());
        }
        Status::Unsolvable => ("unsolvable", "the problem is unsolvable: no plan exists".to_string()),
        Status::Failed => ("failed", format!("{search} is incomplete and gave up; the default `search=\"portfolio\"` or `search=\"ff\"` are complete")),
        Status::Limit(hit @ LimitHit { kind: LimitKind::Time, .. }) => {
            ("time_limit", format!("no plan found within the time limit of {} s ({hit})", time_limit.unwrap_or_default()))
        }
        Status::Limit(hit @ LimitHit { kind: LimitKind::Memory, .. }) => {
            ("memory_limit", format!("no plan found within the memory limit ({hit}; this proves nothing about solvability)"))
        }
    };
    Err(plan_error(py, why, status))
}

fn plan_error(py: Python<'_>, message: String, status: &str) -> PyErr {
    let err = PlanError::new_err(message);
    match err.value(py).setattr("status", status) {
        Ok(()) => err,
        Err(e) => e,
    }
}

/// The validator's verdict on a plan.
#[pyclass(module = "bladec", frozen, get_all)]
#[derive(Debug)]
pub struct Validation {
    pub valid: bool,
    pub steps_executed: usize,
    /// Exact: the validator totals costs as integers.
    pub cost: u64,
    /// Why the plan fails (a dict with `kind`, `step`, ...), or `None`.
    pub failure: Option<Py<PyAny>>,
    /// The failure's message, or `None`.
    pub message: Option<String>,
    /// Level >= 2 conditions a step does not meet (checked in the now at run time).
    pub level2_unmet: Py<PyAny>,
    pub warnings: Vec<String>,
    pub final_state: Vec<String>,
    report: Py<PyAny>,
}

#[pymethods]
impl Validation {
    /// The report as the dict `bladec validate --format json` prints.
    fn to_dict(&self, py: Python<'_>) -> Py<PyAny> {
        self.report.clone_ref(py)
    }

    fn __bool__(&self) -> bool {
        self.valid
    }

    fn __repr__(&self) -> String {
        match &self.message {
            None => format!("Validation(valid={}, steps_executed={})", py_bool(self.valid), self.steps_executed),
            Some(m) => format!("Validation(valid={}, steps_executed={}, message={m:?})", py_bool(self.valid), self.steps_executed),
        }
    }
}

fn py_bool(b: bool) -> &'static str {
    if b {
        "True"
    } else {
        "False"
    }
}

/// Checks a plan against the problem with the validator, which shares no
/// code with the planner below the IR. `steps` is a list of
/// `(name arg ...)` texts or one plan text in IPC syntax. Returns a
/// `Validation` (`.valid`, `.failure`, `.message`, `.steps_executed`,
/// `.level2_unmet`, ...; `to_dict()` is `bladec validate --format json`).
#[pyfunction]
#[pyo3(signature = (domain, problem, steps, *, all_levels = false))]
fn validate(py: Python<'_>, domain: &Domain, problem: &Problem, steps: &Bound<'_, PyAny>, all_levels: bool) -> PyResult<Validation> {
    same_domain(domain, problem)?;
    let text = if let Ok(s) = steps.cast::<PyString>() {
        s.to_cow()?.to_string()
    } else {
        let mut lines = Vec::new();
        for item in steps.try_iter().map_err(|_| PyTypeError::new_err("steps must be a list of step texts or a plan text"))? {
            let item = item?;
            let s: String = item.extract().map_err(|_| {
                PyTypeError::new_err(format!(
                    "a plan step must be a str like \"(open-drawer drawer)\", not {}",
                    item.repr().map(|r| r.to_string()).unwrap_or_default()
                ))
            })?;
            lines.push(s);
        }
        lines.join("\n")
    };
    let parsed = parse_plan(&text).map_err(|e| PyValueError::new_err(format!("plan line {}, column {}: {}", e.line, e.column, e.message)))?;
    let data = &problem.data;
    let report: Report = py.detach(|| validate_plan(&data.domain, &data.problem, &parsed, &Options { all_levels }));
    let failure = match &report.failure {
        Some(f) => Some(serialize_py(py, f)?.unbind()),
        None => None,
    };
    Ok(Validation {
        valid: report.valid,
        steps_executed: report.steps_executed,
        cost: report.cost,
        failure,
        message: report.failure.as_ref().map(|f| f.message()),
        level2_unmet: serialize_py(py, &report.level2_unmet)?.unbind(),
        warnings: report.warnings.clone(),
        final_state: report.final_state.clone(),
        report: serialize_py(py, &report)?.unbind(),
    })
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(plan, m)?)?;
    m.add_function(wrap_pyfunction!(validate, m)?)?;
    m.add_class::<Validation>()?;
    Ok(())
}
