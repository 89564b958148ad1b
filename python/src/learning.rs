//! Classifier learning from Python, on the code `bladec train classifiers`
//! and `bladec score` run (`bladec-learn`), so a model trained in PyTorch
//! sees the numbers the runtime feeds it and is bound and scored the same
//! way:
//!
//! - `classifier_examples`: every labelled perceived frame of every
//!   predicate, as the learner's input rows (`classifier::push_input`, the
//!   layout of docs/learn.md) with targets, where each came from, and the
//!   predicate's scope;
//! - `split_demos`: the learner's seeded held-out split by demo id;
//! - `write_artifacts`: an `artifacts.toml` binding TorchScript files
//!   (the learner's manifest writer), validated as `bladec check` does
//!   before it is written, atomically;
//! - `check_artifacts`: `bladec check artifacts.toml`;
//! - `score_artifacts`: `bladec score` with the models run by a Python
//!   loader (a PyTorch module instead of libtorch's TorchScript), through
//!   the runtime's `ManifestPerception`.

use crate::demos::paths;
use crate::ir::Domain;
use crate::parts::{call, ErrorSlot};
use bladec_learn::artifacts::{manifest, BoundClassifier};
use bladec_learn::classifier::{examples, push_input};
use bladec_learn::dataset::Dataset;
use bladec_learn::labels::{read_labels, LabelRow};
use bladec_learn::LearnError;
use bladec_runtime::bindings::{Model, ModelLoader};
use bladec_runtime::manifest::{Binding, Manifest, ManifestError};
use bladec_runtime::RuntimeError;
use pyo3::exceptions::{PyOSError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyByteArray, PyDict, PyList, PyTuple};
use std::path::{Path, PathBuf};

pyo3::create_exception!(
    bladec,
    ArtifactsError,
    pyo3::exceptions::PyValueError,
    "An artifacts.toml is invalid; `.file`, `.line`, `.column` and `.help` locate it."
);

/// A learning error as a `ValueError` with the learner's message (file,
/// line and hint included).
fn learn_error(e: LearnError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

fn manifest_error(py: Python<'_>, e: &ManifestError) -> PyErr {
    let err = ArtifactsError::new_err(e.to_string());
    let attach = || -> PyResult<()> {
        let v = err.value(py);
        v.setattr("file", e.file.display().to_string())?;
        v.setattr("line", e.line)?;
        v.setattr("column", e.column)?;
        v.setattr("message", &e.message)?;
        v.setattr("help", e.help.clone())
    };
    match attach() {
        Ok(()) => err,
        Err(a) => a,
    }
}

/// The domain's source text, as it was loaded.
fn domain_text(domain: &Domain) -> &str {
    &domain.data.sources.get(domain.data.file).text
}

/// Label rows from a label file (`bladec annotate -o` JSONL, CSV or
/// Parquet) or from columns `demo`, `atom`, `value`, `start`, `end` (a
/// dict of equal-length lists: `bladec.annotate`'s table, column by column).
fn label_rows(labels: &Bound<'_, PyAny>) -> PyResult<Vec<LabelRow>> {
    if let Ok(path) = labels.extract::<PathBuf>() {
        return read_labels(&path).map_err(learn_error);
    }
    let cols =
        labels.cast::<PyDict>().map_err(|_| PyTypeError::new_err("labels must be a label file's path or a dict of columns demo, atom, value, start, end"))?;
    let col =
        |name: &str| -> PyResult<Bound<'_, PyAny>> { cols.get_item(name)?.ok_or_else(|| PyValueError::new_err(format!("the labels have no column `{name}`"))) };
    let bad = |name: &str, e: PyErr| PyTypeError::new_err(format!("label column `{name}`: {e}"));
    let demo: Vec<String> = col("demo")?.extract().map_err(|e| bad("demo", e))?;
    let atom: Vec<String> = col("atom")?.extract().map_err(|e| bad("atom", e))?;
    let value: Vec<bool> = col("value")?.extract().map_err(|e| bad("value", e))?;
    let start: Vec<u32> = col("start")?.extract().map_err(|e| bad("start", e))?;
    let end: Vec<u32> = col("end")?.extract().map_err(|e| bad("end", e))?;
    let n = demo.len();
    if [atom.len(), value.len(), start.len(), end.len()].iter().any(|&l| l != n) {
        return Err(PyValueError::new_err("the label columns differ in length"));
    }
    Ok((0..n).map(|i| LabelRow { demo: demo[i].clone(), atom: atom[i].clone(), value: value[i], start: start[i], end: end[i] }).collect())
}

fn read_dataset(py: Python<'_>, demos: &Bound<'_, PyAny>) -> PyResult<Dataset> {
    let dirs = paths(demos)?;
    py.detach(|| Dataset::read_all(&dirs)).map_err(learn_error)
}

/// f32 values as a `bytearray` in native byte order (`torch.frombuffer`
/// reads it without a copy, and it is writable, as torch wants).
fn floats<'py>(py: Python<'py>, values: &[f32]) -> Bound<'py, PyByteArray> {
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_ne_bytes()).collect();
    PyByteArray::new(py, &bytes)
}

/// The classifier examples of every fluent predicate with labels in the
/// demos `demo_ids` (all when `None`): per predicate a dict with `arity`,
/// `width` (values per row), `count`, `inputs` (`count x width` f32),
/// `targets` (`count` f32, 1 for true), `demo` and `frame` (where each
/// row is from), `positives`, `negatives`, `scope` and `distinct`.
#[pyfunction]
#[pyo3(signature = (domain, demos, labels, demo_ids=None))]
fn classifier_examples<'py>(
    py: Python<'py>,
    domain: &Domain,
    demos: &Bound<'py, PyAny>,
    labels: &Bound<'py, PyAny>,
    demo_ids: Option<Vec<String>>,
) -> PyResult<Bound<'py, PyDict>> {
    let sig = bladec_learn::domain::signature(domain_text(domain)).map_err(learn_error)?;
    let rows = label_rows(labels)?;
    let data = read_dataset(py, demos)?;
    let by_id = data.by_id();
    let train: Vec<usize> = match &demo_ids {
        None => (0..data.demos.len()).collect(),
        Some(ids) => ids
            .iter()
            .map(|id| by_id.get(id.as_str()).copied().ok_or_else(|| PyValueError::new_err(format!("no demo `{id}` with clouds among the demos given"))))
            .collect::<PyResult<_>>()?,
    };
    let per = examples(&data, &rows, &train, &sig).map_err(learn_error)?;
    let out = PyDict::new(py);
    for (name, p) in per {
        let width = 2 * p.arity * data.demos.first().map(|d| d.points).unwrap_or(0) * bladec_demo::observations::FEATURE_CHANNELS;
        let mut inputs = Vec::with_capacity(p.examples.len() * width);
        let mut targets = Vec::with_capacity(p.examples.len());
        let (mut demo, mut frame) = (Vec::new(), Vec::new());
        for e in &p.examples {
            let d = &data.demos[e.demo];
            let before = inputs.len();
            push_input(d, e.frame, &e.args, &mut inputs).map_err(learn_error)?;
            if inputs.len() - before != width {
                return Err(PyValueError::new_err(format!("demo {}: its clouds have {} points, the first demo's {}", d.id, d.points, data.demos[0].points)));
            }
            targets.push(if e.label { 1.0 } else { 0.0 });
            demo.push(d.id.as_str());
            frame.push(d.frames[e.frame]);
        }
        let item = PyDict::new(py);
        item.set_item("arity", p.arity)?;
        item.set_item("width", width)?;
        item.set_item("count", targets.len())?;
        item.set_item("inputs", floats(py, &inputs))?;
        item.set_item("targets", floats(py, &targets))?;
        item.set_item("demo", PyList::new(py, demo)?)?;
        item.set_item("frame", PyList::new(py, frame)?)?;
        item.set_item("positives", p.positives)?;
        item.set_item("negatives", p.negatives)?;
        item.set_item("scope", p.scope)?;
        item.set_item("distinct", p.distinct)?;
        out.set_item(name, item)?;
    }
    Ok(out)
}

/// `(train, held_out)` demo ids: the split of `bladec train --seed S
/// --held-out F`.
#[pyfunction]
#[pyo3(signature = (ids, seed=0, held_out=0.2))]
fn split_demos(ids: Vec<String>, seed: u64, held_out: f64) -> PyResult<(Vec<String>, Vec<String>)> {
    if !(0.0..1.0).contains(&held_out) {
        return Err(PyValueError::new_err(format!("held_out must lie in [0, 1), not {held_out}")));
    }
    let refs: Vec<&str> = ids.iter().map(String::as_str).collect();
    let (train, test) = bladec_learn::split::by_id(&refs, seed, held_out);
    Ok((train.iter().map(|&i| ids[i].clone()).collect(), test.iter().map(|&i| ids[i].clone()).collect()))
}

/// The `bladec check` summary of a valid manifest.
fn summary<'py>(py: Python<'py>, m: &Manifest) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let of = |f: fn(&Binding) -> bool| m.predicates.iter().filter(|(_, b)| f(b)).map(|(p, _)| p.clone()).collect::<Vec<_>>();
    d.set_item("classifiers", of(|b| matches!(b, Binding::Model(_))))?;
    d.set_item("sensor", of(|b| matches!(b, Binding::Sensor)))?;
    d.set_item("geometry", of(|b| matches!(b, Binding::Geometry)))?;
    d.set_item("policies", m.behaviors.keys().cloned().collect::<Vec<_>>())?;
    Ok(d)
}

fn vocabulary(domain: &Domain) -> PyResult<bladec_runtime::Vocabulary> {
    bladec_learn::domain::vocabulary(domain_text(domain)).map_err(learn_error)
}

/// `bladec check artifacts.toml --domain D`: the bindings by kind, or
/// `ArtifactsError` at the offending line and column.
#[pyfunction]
fn check_artifacts<'py>(py: Python<'py>, path: PathBuf, domain: &Domain) -> PyResult<Bound<'py, PyDict>> {
    let vocab = vocabulary(domain)?;
    let m = Manifest::load(&path, &vocab).map_err(|e| manifest_error(py, &e))?;
    summary(py, &m)
}

/// One classifier to bind: `(predicate, model, threshold, scope, distinct)`.
type Binds = Vec<(String, String, f32, Vec<Vec<Vec<String>>>, bool)>;

/// Writes `path` (an `artifacts.toml`) binding each classifier of
/// `classifiers` and `domain.bpddl` beside it (the domain the manifest
/// names; an existing different file there is an error, never replaced).
/// The manifest is validated as `bladec check` does before it is written
/// (an invalid one leaves any older manifest as it was); each file is
/// written atomically.
#[pyfunction]
#[pyo3(signature = (path, domain, classifiers, points=32, header="written by bladec.torch.write_artifacts"))]
fn write_artifacts<'py>(py: Python<'py>, path: PathBuf, domain: &Domain, classifiers: Binds, points: usize, header: &str) -> PyResult<Bound<'py, PyDict>> {
    let sig = bladec_learn::domain::signature(domain_text(domain)).map_err(learn_error)?;
    let mut bound = Vec::new();
    for (predicate, model, threshold, scope, distinct) in classifiers {
        let name = predicate.to_ascii_lowercase();
        let &(arity, _) = sig.get(&name).ok_or_else(|| PyValueError::new_err(format!("the domain has no predicate `{predicate}`")))?;
        // No scope: any object at every argument.
        let scope = if scope.is_empty() { vec![Vec::new(); arity] } else { scope };
        if scope.len() != arity {
            return Err(PyValueError::new_err(format!("the scope of `{name}` has {} argument(s); `{name}` takes {arity}", scope.len())));
        }
        bound.push(BoundClassifier { predicate: name, arity, model, threshold, scope, distinct });
    }
    let text = manifest(header, "domain.bpddl", points, &bound);
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let domain_copy = dir.join("domain.bpddl");
    let src = domain_text(domain);
    match std::fs::read_to_string(&domain_copy) {
        Ok(existing) if existing != src => {
            return Err(PyValueError::new_err(format!(
                "{} exists and is another domain; the manifest names the domain beside it: write the artifacts into another folder",
                domain_copy.display()
            )))
        }
        _ => {}
    }
    let vocab = vocabulary(domain)?;
    // The manifest's check reads the domain file it names: it goes first.
    if std::fs::read_to_string(&domain_copy).ok().as_deref() != Some(src) {
        bladec_learn::files::write(&domain_copy, src.as_bytes()).map_err(|e| PyOSError::new_err(e.to_string()))?;
    }
    let m = Manifest::parse(&path, &text, &vocab).map_err(|e| manifest_error(py, &e))?;
    bladec_learn::files::write(&path, text.as_bytes()).map_err(|e| PyOSError::new_err(e.to_string()))?;
    summary(py, &m)
}

/// A model whose forward pass is a Python callable `forward(inputs,
/// shape)`: `inputs` a `bytearray` of f32, `shape` `(batch, width)`; it
/// returns the batch's probabilities as a sequence of floats.
struct PyModel {
    forward: Py<PyAny>,
    path: PathBuf,
    slot: ErrorSlot,
}

impl Model for PyModel {
    fn forward(&mut self, input: &[f32], shape: &[usize]) -> Result<Vec<f32>, RuntimeError> {
        let what = format!("the model of {}", self.path.display());
        call(&self.slot, &what, |py| {
            let y = self.forward.bind(py).call1((floats(py, input), PyTuple::new(py, shape)?))?;
            y.extract::<Vec<f32>>().map_err(|_| PyTypeError::new_err(format!("forward must return a sequence of floats, not {}", crate::parts::type_name(&y))))
        })
        .map_err(|e| RuntimeError::Artifact(e.to_string()))
    }
}

/// Loads each model file by calling `load(path)`, which returns its
/// forward callable.
struct PyLoader {
    load: Py<PyAny>,
    slot: ErrorSlot,
}

impl ModelLoader for PyLoader {
    fn load(&mut self, path: &Path) -> Result<Box<dyn Model>, RuntimeError> {
        let forward = call(&self.slot, "load(path)", |py| Ok(self.load.bind(py).call1((path.display().to_string(),))?.unbind()))
            .map_err(|e| RuntimeError::Artifact(e.to_string()))?;
        Ok(Box::new(PyModel { forward, path: path.to_path_buf(), slot: self.slot.clone() }))
    }
}

/// `bladec score --format json` of the manifest at `path` on `demos`,
/// with each bound model file loaded by `load(path) -> forward`. An
/// exception in `load` or `forward` is raised as it was.
#[pyfunction]
fn score_artifacts<'py>(py: Python<'py>, path: PathBuf, domain: &Domain, demos: &Bound<'py, PyAny>, load: Py<PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let text = std::fs::read_to_string(&path).map_err(|e| PyOSError::new_err(format!("{}: cannot read the manifest: {e}", path.display())))?;
    let data = read_dataset(py, demos)?;
    let slot = ErrorSlot::default();
    let mut loader = PyLoader { load, slot: slot.clone() };
    let all: Vec<_> = data.demos.iter().collect();
    let tally = bladec_learn::score::score(&path, &text, domain_text(domain), &all, &mut loader, &mut bladec_learn::progress::Silent);
    if let Some((_, e)) = slot.take() {
        return Err(e);
    }
    let tally = tally.map_err(learn_error)?;
    crate::convert::serialize_py(py, &tally.table())
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("ArtifactsError", m.py().get_type::<ArtifactsError>())?;
    m.add_function(wrap_pyfunction!(classifier_examples, m)?)?;
    m.add_function(wrap_pyfunction!(split_demos, m)?)?;
    m.add_function(wrap_pyfunction!(check_artifacts, m)?)?;
    m.add_function(wrap_pyfunction!(write_artifacts, m)?)?;
    m.add_function(wrap_pyfunction!(score_artifacts, m)?)?;
    Ok(())
}
