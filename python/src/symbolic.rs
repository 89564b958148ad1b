//! `bladec.SymbolicEnvironment`: the runtime's ground-truth symbolic world
//! (behaviors apply their effects when their preconditions hold in the
//! truth; seeded faults) as a Python object, so a notebook or a test can
//! step an episode against the same world `Executor.run` uses. Made by
//! `Executor.symbolic_environment`, it shares the executor's atom table.

use crate::atoms::AtomNames;
use crate::parts::{action_from_py, Observation};
use bladec_runtime::testing::SymbolicEnv;
use bladec_runtime::Environment;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::sync::MutexExt;
use std::sync::{Arc, Mutex, MutexGuard};

/// The symbolic world: `observe()` and `step(action)` return
/// `bladec.Observation`s; `truth` lists the atoms true in it, `goal_holds`
/// says whether the problem's goal does, `log` what the faults did.
#[pyclass(module = "bladec", frozen)]
pub struct SymbolicEnvironment {
    env: Mutex<SymbolicEnv>,
    names: Arc<AtomNames>,
}

impl SymbolicEnvironment {
    pub fn new(env: SymbolicEnv, names: Arc<AtomNames>) -> Self {
        SymbolicEnvironment { env: Mutex::new(env), names }
    }

    fn env(&self, py: Python<'_>) -> MutexGuard<'_, SymbolicEnv> {
        self.env.lock_py_attached(py).unwrap_or_else(|e| e.into_inner())
    }
}

#[pymethods]
impl SymbolicEnvironment {
    /// What the robot senses now, without acting.
    fn observe(&self, py: Python<'_>) -> PyResult<Observation> {
        let obs = self.env(py).observe(&self.names.vocab).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        Ok(Observation::new(py, &obs, &self.names))
    }

    /// Executes a behavior call `"(name arg ...)"` (a decision's `action`)
    /// and returns what the robot senses after it.
    fn step(&self, py: Python<'_>, action: &Bound<'_, PyAny>) -> PyResult<Observation> {
        let action = action_from_py(action, &self.names.vocab)?;
        let obs = self.env(py).step(&action, &self.names.vocab).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        Ok(Observation::new(py, &obs, &self.names))
    }

    #[getter]
    fn truth(&self, py: Python<'_>) -> Vec<String> {
        self.env(py).truth().iter().map(|a| self.names.vocab.atom_text(a)).collect()
    }

    #[getter]
    fn goal_holds(&self, py: Python<'_>) -> bool {
        self.names.vocab.goal_holds(self.env(py).truth())
    }

    /// What the environment did beyond the behaviors' plain effects
    /// (faults, perturbations), as the trace's `faults` records it.
    #[getter]
    fn log(&self, py: Python<'_>) -> Vec<String> {
        self.env(py).log.clone()
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<SymbolicEnvironment>()
}
