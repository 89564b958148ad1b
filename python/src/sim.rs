//! The simulator from Python: one task episode through the executor in the
//! rapier3d tabletop (optionally with a Python perception in place of the
//! scene's ground truth), and play-like demos. The Python wrapper
//! (`bladec.sim`) finds a scene's domain, task problems and true states;
//! here they arrive loaded.

use crate::atoms::AtomNames;
use crate::convert::{serialize_py, to_py};
use crate::executor::{run_error, truth_of, RunReport};
use crate::ir::Problem;
use crate::parts::{require, ErrorSlot, PyPerception};
use bladec_runtime::Vocabulary;
use bladec_sim::episode::{run_task_episode_perceiving, sim_executor_config, TaskSetup};
use bladec_sim::{EpisodeSpec, SceneSpec};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use std::sync::Arc;

fn scene(path: &std::path::Path) -> PyResult<SceneSpec> {
    SceneSpec::load(path).map_err(|e| PyValueError::new_err(e.to_string()))
}

fn probability(what: &str, p: f64) -> PyResult<()> {
    if (0.0..=1.0).contains(&p) {
        Ok(())
    } else {
        Err(PyValueError::new_err(format!("{what} must be a probability in [0, 1], not {p}")))
    }
}

/// One episode of `problem` in the scene; the report's `success` says
/// whether the goal holds in the simulator's true final state.
#[pyfunction]
#[pyo3(signature = (scene_path, problem, *, truth = None, task = "", seed = 0, state = 0, noise = 0.0, perturb = 0.0, perception = None))]
#[allow(clippy::too_many_arguments)]
fn sim_episode(
    py: Python<'_>,
    scene_path: PathBuf,
    problem: &Problem,
    truth: Option<&Problem>,
    task: &str,
    seed: u64,
    state: u64,
    noise: f64,
    perturb: f64,
    perception: Option<Bound<'_, PyAny>>,
) -> PyResult<RunReport> {
    probability("noise", noise)?;
    probability("perturb", perturb)?;
    if let Some(p) = &perception {
        require(p, "perception", &["perceive"])?;
    }
    let spec = scene(&scene_path)?;
    let vocab = Arc::new(Vocabulary::new(problem.data.domain.clone(), problem.data.problem.clone()));
    let truth = truth_of(&vocab, truth)?;
    let names = AtomNames::new(py, vocab.clone());
    let setup = TaskSetup { name: task.to_string(), truth };
    let ep = EpisodeSpec { state, seed, noise, perturb, record: false };
    let slot = ErrorSlot::default();
    let perception = perception.map(Bound::unbind);
    let result = py.detach(|| {
        let mut py_perception = perception.map(|o| PyPerception::new(o, names.clone(), slot.clone()));
        let p = py_perception.as_mut().map(|p| p as &mut dyn bladec_runtime::Perception);
        run_task_episode_perceiving(&spec, &vocab, &setup, &ep, &sim_executor_config(), &mut |_| {}, p)
    });
    match result {
        Ok(e) => RunReport::new(py, &e.report, &vocab, Some(e.success), e.physics_steps),
        Err(message) => Err(run_error(py, message, &slot)),
    }
}

/// Demo `index` of the play-like stream seeded by `seed`, from the tasks'
/// initial states: `{"id", "trace" (dict), "trace_json" (the file `bladec
/// sim demos` writes), "proprio_csv", "features_jsonl" (the texts of its
/// other two files) and "features" (one dict per frame)}`.
#[pyfunction]
#[pyo3(signature = (scene_path, problems, *, seed = 0, index = 0, min_behaviors = 3, max_behaviors = 6, boundary_noise = 6, perceive_every = 5))]
#[allow(clippy::too_many_arguments)]
fn sim_demo(
    py: Python<'_>,
    scene_path: PathBuf,
    problems: Vec<PyRef<'_, Problem>>,
    seed: u64,
    index: u64,
    min_behaviors: usize,
    max_behaviors: usize,
    boundary_noise: u64,
    perceive_every: u32,
) -> PyResult<Py<PyAny>> {
    if min_behaviors == 0 || min_behaviors > max_behaviors {
        return Err(PyValueError::new_err(format!("need 1 <= min_behaviors <= max_behaviors, got {min_behaviors} and {max_behaviors}")));
    }
    if problems.is_empty() {
        return Err(PyValueError::new_err("demos start from the tasks' initial states: give at least one problem"));
    }
    let spec = scene(&scene_path)?;
    let vocabs: Vec<Vocabulary> = problems.iter().map(|p| Vocabulary::new(p.data.domain.clone(), p.data.problem.clone())).collect();
    let opts = bladec_sim::demos::DemoOptions { min_behaviors, max_behaviors, boundary_noise, perceive_every, ..Default::default() };
    let demo =
        py.detach(|| bladec_sim::demos::generate(&spec, &vocabs, seed, index, &opts)).map_err(|m| PyValueError::new_err(format!("demo {index}: {m}")))?;
    let out = PyDict::new(py);
    out.set_item("id", &demo.trace.id)?;
    out.set_item("trace", serialize_py(py, &demo.trace)?)?;
    out.set_item("trace_json", serde_json::to_string_pretty(&demo.trace).unwrap_or_default() + "\n")?;
    out.set_item("proprio_csv", demo.proprio_csv())?;
    let mut jsonl = String::new();
    for f in &demo.features {
        jsonl.push_str(&f.to_string());
        jsonl.push('\n');
    }
    out.set_item("features_jsonl", jsonl)?;
    out.set_item("features", to_py(py, &serde_json::Value::Array(demo.features))?)?;
    // What the scene's depth camera perceived, as `bladec sim demos` writes
    // it (none without perception or a camera).
    let perceived = PyDict::new(py);
    if !demo.clouds.is_empty() {
        use bladec_demo::observations::{encode_clouds, encode_frames, encode_truth};
        for (suffix, bytes) in
            [("frames.parquet", encode_frames(&demo.frames)), ("clouds.parquet", encode_clouds(&demo.clouds)), ("truth.parquet", encode_truth(&demo.truth))]
        {
            let bytes = bytes.map_err(|e| PyValueError::new_err(format!("demo {index}: cannot encode its {suffix}: {e}")))?;
            perceived.set_item(suffix, pyo3::types::PyBytes::new(py, &bytes))?;
        }
    }
    out.set_item("perceived", perceived)?;
    Ok(out.into_any().unbind())
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(sim_episode, m)?)?;
    m.add_function(wrap_pyfunction!(sim_demo, m)?)?;
    Ok(())
}
