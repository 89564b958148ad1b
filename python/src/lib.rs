//! `bladec._native`, the Python extension of bladec (pyo3, abi3 for
//! CPython 3.9+): the library's values as Python objects and its
//! algorithms as functions. Floor 6, an edge like the CLI: it may depend on
//! every library crate (grammar, compiler, demo, planner, runtime, sim,
//! learn), and nothing depends on it. The Python package `bladec` (`python/bladec`)
//! wraps it: pyarrow tables, the Ray and PyTorch helpers, docstrings.
//!
//! Modules: `convert` (JSON values to and from Python), `sources` (the
//! files of a load and diagnostics as Python objects), `ir` (`Domain`,
//! `Problem` and their parts), `planning` (`plan`, `validate`), `demos`
//! (`verify`, `annotate`, `segment`), `sim` (simulator episodes and
//! demos), `atoms` (atom texts made once per vocabulary), `parts` (Python
//! objects as the runtime's four interfaces), `observer` (a Python object
//! as its observer), `executor` (the runtime's executor driving them, a
//! whole episode at a time), `episode` (one episode stepped from Python),
//! `symbolic` (the symbolic test world as a Python object) and `learning`
//! (classifier examples, manifests and scoring on `bladec-learn`, for
//! `bladec.torch`).
//! Every call that works for long releases the GIL; every error is a
//! Python exception.

mod atoms;
mod convert;
mod demos;
mod episode;
mod executor;
mod ir;
mod learning;
mod observer;
mod parts;
mod planning;
mod sim;
mod sources;
mod symbolic;

use pyo3::prelude::*;

pyo3::create_exception!(bladec, CheckError, pyo3::exceptions::PyValueError, "A domain or problem has errors; `.diagnostics` lists them.");
pyo3::create_exception!(bladec, DemoError, pyo3::exceptions::PyValueError, "A demo is malformed or does not fit the domain (codes E0300-E0349).");
pyo3::create_exception!(bladec, PlanError, pyo3::exceptions::PyRuntimeError, "No plan was found; `.status` says why.");
pyo3::create_exception!(bladec, ExecutorError, pyo3::exceptions::PyRuntimeError, "The executor could not run an episode.");

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("CheckError", py.get_type::<CheckError>())?;
    m.add("DemoError", py.get_type::<DemoError>())?;
    m.add("PlanError", py.get_type::<PlanError>())?;
    m.add("ExecutorError", py.get_type::<ExecutorError>())?;
    sources::register(m)?;
    ir::register(m)?;
    planning::register(m)?;
    demos::register(m)?;
    sim::register(m)?;
    executor::register(m)?;
    learning::register(m)?;
    Ok(())
}
