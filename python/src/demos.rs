//! The demo side: `verify` (Algorithm 1; the dict of `bladec verify
//! --format json`, built by the same code), `merge_verify_reports` (shards
//! summed), `annotate` (Algorithm 2; label columns as Arrow buffers that
//! `bladec.annotate` wraps in a `pyarrow.Table` without converting them)
//! and `segment` (proprioception to contact primitives). Demos come from
//! files and directories (`bladec_demo::corpus`, the CLI's reader) or from
//! texts in memory (a Ray batch); they are worked in parallel with the GIL
//! released.

use crate::convert::{from_py, serialize_py, to_py};
use crate::ir::{Domain, Problem};
use crate::DemoError;
use bladec_demo::corpus::{self, BatchError, Item, BATCH};
use bladec_demo::proprio::{parse_csv, parse_jsonl};
use bladec_demo::report::{merge_json, BadDemo, VerifyReport};
use bladec_demo::segment::{segment as segment_rows, Thresholds};
use bladec_demo::verify::Options;
use bladec_demo::{annotate_view, parse_view, verify_view, Annotation, Conflict, DomainIndex, Mode, Reuse};
use pyo3::exceptions::{PyOSError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList, PyString};
use rayon::prelude::*;
use std::collections::HashMap;
use std::path::PathBuf;

/// Where the demos come from.
enum Corpus {
    Files(Vec<PathBuf>),
    /// Texts in memory, each from `sources[i]` (or the one source) at
    /// `lines[i]` (`None`: a whole `.json` file).
    Texts {
        sources: Vec<String>,
        lines: Vec<Option<u32>>,
        texts: Vec<String>,
    },
}

/// Why a walk over the demos stopped.
enum Stop {
    Bad(Box<BadDemo>),
    Read(String),
}

impl Stop {
    fn into_py(self, py: Python<'_>) -> PyErr {
        match self {
            Stop::Read(why) => PyOSError::new_err(why.trim_start_matches("error: ").to_string()),
            Stop::Bad(bad) => demo_error(py, &bad),
        }
    }
}

/// A `DemoError` whose message locates the demo; `.code`, `.file`,
/// `.line`, `.field` and `.hint` carry the parts.
fn demo_error(py: Python<'_>, bad: &BadDemo) -> PyErr {
    let at = match bad.error.line {
        Some(l) => format!("{}:{l}", bad.file),
        None => bad.file.clone(),
    };
    let mut message = format!("{at}: error[{}]: {}", bad.error.code, bad.error);
    if let Some(h) = &bad.error.hint {
        message.push_str(&format!("\n  help: {h}"));
    }
    let err = DemoError::new_err(message);
    let attach = || -> PyResult<()> {
        let v = err.value(py);
        v.setattr("code", bad.error.code.as_str())?;
        v.setattr("file", &bad.file)?;
        v.setattr("line", bad.error.line)?;
        v.setattr("field", &bad.error.field)?;
        v.setattr("hint", bad.error.hint.clone())
    };
    match attach() {
        Ok(()) => err,
        Err(e) => e,
    }
}

/// Paths given as one `str`/`PathLike` or a list of them.
pub(crate) fn paths(demos: &Bound<'_, PyAny>) -> PyResult<Vec<PathBuf>> {
    if let Ok(p) = demos.extract::<PathBuf>() {
        return Ok(vec![p]);
    }
    let mut out = Vec::new();
    let items = demos.try_iter().map_err(|_| PyTypeError::new_err("demos must be a path or a list of paths (files or directories)"))?;
    for item in items {
        let item = item?;
        out.push(
            item.extract::<PathBuf>().map_err(|_| PyTypeError::new_err(format!("not a path: {}", item.repr().map(|r| r.to_string()).unwrap_or_default())))?,
        );
    }
    Ok(out)
}

/// Texts with where each came from: `source` (one `str`, or one per
/// text) and `lines` (one per text, `None` for a whole `.json` file;
/// default 1, 2, ... as the lines of one JSONL file).
fn in_memory(texts: &Bound<'_, PyAny>, source: &Bound<'_, PyAny>, lines: Option<Vec<Option<u32>>>) -> PyResult<Corpus> {
    let texts = self::texts(texts)?;
    let sources: Vec<String> = match source.extract::<String>() {
        Ok(s) => vec![s],
        Err(_) => source.extract().map_err(|_| PyTypeError::new_err("source must be a str or a list of str, one per text"))?,
    };
    if sources.len() != 1 && sources.len() != texts.len() {
        return Err(PyValueError::new_err(format!("{} sources for {} texts: give one source, or one per text", sources.len(), texts.len())));
    }
    let lines = lines.unwrap_or_else(|| (1..=texts.len() as u32).map(Some).collect());
    if lines.len() != texts.len() {
        return Err(PyValueError::new_err(format!("{} lines for {} texts: give one per text", lines.len(), texts.len())));
    }
    Ok(Corpus::Texts { sources, lines, texts })
}

fn texts(texts: &Bound<'_, PyAny>) -> PyResult<Vec<String>> {
    if texts.cast::<PyString>().is_ok() {
        return Err(PyTypeError::new_err("texts must be a list of demo JSON texts, not one str"));
    }
    let mut out = Vec::new();
    for (i, t) in texts.try_iter().map_err(|_| PyTypeError::new_err("texts must be a list of demo JSON texts"))?.enumerate() {
        let t = t?;
        out.push(t.extract::<String>().map_err(|_| PyTypeError::new_err(format!("texts[{i}] is not a str")))?);
    }
    Ok(out)
}

/// Calls `f` on the demos in batches, in input order.
fn walk(corpus: &Corpus, mut f: impl FnMut(&[Item<'_>]) -> Result<(), Stop>) -> Result<(), Stop> {
    match corpus {
        Corpus::Files(paths) => {
            let found = corpus::collect(paths).map_err(Stop::Read)?;
            match corpus::batches(&found.files, |batch| f(&batch.items())) {
                Ok(()) => Ok(()),
                Err(BatchError::Read(why)) => Err(Stop::Read(why)),
                Err(BatchError::Stopped(stop)) => Err(stop),
            }
        }
        Corpus::Texts { sources, lines, texts } => {
            for (c, chunk) in texts.chunks(BATCH).enumerate() {
                let items: Vec<Item<'_>> = chunk
                    .iter()
                    .enumerate()
                    .map(|(i, t)| {
                        let k = c * BATCH + i;
                        Item { file: &sources[if sources.len() == 1 { 0 } else { k }], line: lines[k], text: t }
                    })
                    .collect();
                f(&items)?;
            }
            Ok(())
        }
    }
}

/// The IR a demo is read against: the problem's (its objects name the
/// demo's) when one is given.
fn index<'a>(domain: &'a Domain, problem: Option<&'a Problem>) -> PyResult<DomainIndex<'a>> {
    Ok(match problem {
        Some(p) => {
            if !std::sync::Arc::ptr_eq(&p.domain.data, &domain.data) {
                return Err(PyValueError::new_err("the problem was loaded against another domain"));
            }
            DomainIndex::new(&p.data.domain, Some(&p.data.problem))
        }
        None => DomainIndex::new(&domain.data.domain, None),
    })
}

fn check_threshold(threshold: f64) -> PyResult<()> {
    if (0.0..=1.0).contains(&threshold) {
        Ok(())
    } else {
        Err(PyValueError::new_err(format!("threshold must lie in 0..=1 (an error rate), not {threshold}")))
    }
}

fn run_verify(
    py: Python<'_>,
    domain: &Domain,
    problem: Option<&Problem>,
    corpus: Corpus,
    threshold: f64,
    keep_going: bool,
    primitives: bool,
) -> PyResult<Py<PyAny>> {
    check_threshold(threshold)?;
    let ix = index(domain, problem)?;
    let opts = Options { primitives };
    let result = py.detach(|| {
        let mut report = VerifyReport::new(&ix, threshold);
        walk(&corpus, |items| {
            let results: Vec<_> =
                items.par_iter().map_init(Reuse::default, |reuse, it| parse_view(it.text).and_then(|d| verify_view(&ix, &d, &opts, reuse))).collect();
            for (item, r) in items.iter().zip(results) {
                match r {
                    Ok(demo) => report.add(demo),
                    Err(e) if keep_going => report.skip(BadDemo::new(item, e)),
                    Err(e) => return Err(Stop::Bad(Box::new(BadDemo::new(item, e)))),
                }
            }
            Ok(())
        })
        .map(|()| report.to_json(&ix))
    });
    match result {
        Ok(doc) => Ok(to_py(py, &doc)?.unbind()),
        Err(stop) => Err(stop.into_py(py)),
    }
}

/// Algorithm 1 (abstract verification) over demo files and directories
/// (`.json` files, `.jsonl` files of one demo per line): the dict of
/// `bladec verify --format json`, built by the same code: `threshold`,
/// `demos`, `behaviors` (name, occurrences, erroneous, error_rate,
/// regenerate), `findings`, `skipped`, `objects`. A behavior is to be
/// regenerated when its error rate exceeds `threshold`. `problem` supplies
/// objects for demos that list none. A malformed demo raises `DemoError`
/// unless `keep_going=True` (then it is listed in `skipped`);
/// `primitives=False` skips the body and gripper checks.
#[pyfunction]
#[pyo3(signature = (domain, demos, *, problem = None, threshold = 0.2, keep_going = false, primitives = true))]
fn verify(
    py: Python<'_>,
    domain: &Domain,
    demos: &Bound<'_, PyAny>,
    problem: Option<&Problem>,
    threshold: f64,
    keep_going: bool,
    primitives: bool,
) -> PyResult<Py<PyAny>> {
    run_verify(py, domain, problem, Corpus::Files(paths(demos)?), threshold, keep_going, primitives)
}

/// `verify` on demo JSON texts in memory; `source` (a str, or one per
/// text) and `lines` (one per text, `None` for a whole `.json` file;
/// default 1, 2, ...) locate them in errors and in `skipped`.
#[pyfunction]
#[pyo3(signature = (domain, texts, *, problem = None, threshold = 0.2, keep_going = false, primitives = true, source = None, lines = None))]
#[allow(clippy::too_many_arguments)]
fn verify_texts(
    py: Python<'_>,
    domain: &Domain,
    texts: &Bound<'_, PyAny>,
    problem: Option<&Problem>,
    threshold: f64,
    keep_going: bool,
    primitives: bool,
    source: Option<Bound<'_, PyAny>>,
    lines: Option<Vec<Option<u32>>>,
) -> PyResult<Py<PyAny>> {
    let source = source.unwrap_or_else(|| PyString::new(py, "<texts>").into_any());
    let corpus = in_memory(texts, &source, lines)?;
    run_verify(py, domain, problem, corpus, threshold, keep_going, primitives)
}

/// Sums verification reports of disjoint sets of demos into one.
#[pyfunction]
fn merge_verify_reports(py: Python<'_>, reports: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
    let mut parts = Vec::new();
    for r in reports.try_iter()? {
        parts.push(from_py(&r?)?);
    }
    let merged = py.detach(|| merge_json(&parts)).map_err(PyValueError::new_err)?;
    Ok(to_py(py, &merged)?.unbind())
}

/// Label rows as columns: string columns dictionary-encoded (demo and atom
/// names each stored once).
#[derive(Default)]
struct Columns {
    demo: Vec<i32>,
    atom: Vec<i32>,
    value: Vec<bool>,
    start: Vec<i64>,
    end: Vec<i64>,
    demo_names: Strings,
    atom_names: Strings,
    atom_ids: HashMap<String, i32>,
    conflicts: Vec<(u32, Conflict)>,
    skipped: Vec<BadDemo>,
}

/// Arrow's string layout: int32 offsets into one UTF-8 buffer.
#[derive(Default)]
struct Strings {
    offsets: Vec<i32>,
    data: String,
}

impl Strings {
    fn push(&mut self, s: &str) -> Result<i32, Stop> {
        if self.offsets.is_empty() {
            self.offsets.push(0);
        }
        self.data.push_str(s);
        let end = i32::try_from(self.data.len()).map_err(|_| Stop::Read("more than 2 GiB of names in one table: annotate fewer demos at a time".into()))?;
        self.offsets.push(end);
        Ok(self.offsets.len() as i32 - 2)
    }
}

impl Columns {
    fn add(&mut self, id: &str, ann: Annotation, per_frame: bool) -> Result<(), Stop> {
        let demo = self.demo_names.push(id)?;
        let mut ids = Vec::with_capacity(ann.labels.len());
        for l in &ann.labels {
            let id = match self.atom_ids.get(l.atom.as_str()) {
                Some(&i) => i,
                None => {
                    let i = self.atom_names.push(&l.atom)?;
                    self.atom_ids.insert(l.atom.clone(), i);
                    i
                }
            };
            ids.push(id);
        }
        let mut row = |atom: i32, value: bool, start: u32, end: u32| {
            self.demo.push(demo);
            self.atom.push(atom);
            self.value.push(value);
            self.start.push(i64::from(start));
            self.end.push(i64::from(end));
        };
        if per_frame {
            // The CLI's order: by frame, then atom, within the demo.
            let mut frames: Vec<(u32, &str, bool, i32)> =
                ann.labels.iter().zip(&ids).flat_map(|(l, &id)| (l.start..=l.end).map(move |f| (f, l.atom.as_str(), l.value, id))).collect();
            frames.sort_unstable();
            for (f, _, value, id) in frames {
                row(id, value, f, f);
            }
        } else {
            for (l, &id) in ann.labels.iter().zip(&ids) {
                row(id, l.value, l.start, l.end);
            }
        }
        self.conflicts.extend(ann.conflicts.into_iter().map(|c| (demo as u32, c)));
        Ok(())
    }
}

fn bytes_of<'py, T: Copy, const N: usize>(py: Python<'py>, values: &[T], le: impl Fn(T) -> [u8; N]) -> PyResult<Bound<'py, PyBytes>> {
    PyBytes::new_with(py, values.len() * N, |buf| {
        for (chunk, &v) in buf.chunks_exact_mut(N).zip(values) {
            chunk.copy_from_slice(&le(v));
        }
        Ok(())
    })
}

/// Arrow's validity/boolean layout: one bit per value, least significant first.
fn bits<'py>(py: Python<'py>, values: &[bool]) -> PyResult<Bound<'py, PyBytes>> {
    PyBytes::new_with(py, values.len().div_ceil(8), |buf| {
        for (i, &v) in values.iter().enumerate() {
            if v {
                buf[i / 8] |= 1 << (i % 8);
            }
        }
        Ok(())
    })
}

fn strings<'py>(py: Python<'py>, s: &Strings) -> PyResult<(Bound<'py, PyBytes>, Bound<'py, PyBytes>, usize)> {
    let offsets: &[i32] = if s.offsets.is_empty() { &[0] } else { &s.offsets };
    Ok((bytes_of(py, offsets, i32::to_le_bytes)?, PyBytes::new(py, s.data.as_bytes()), offsets.len() - 1))
}

#[allow(clippy::too_many_arguments)]
fn run_annotate(
    py: Python<'_>,
    domain: &Domain,
    problem: Option<&Problem>,
    corpus: Corpus,
    per_frame: bool,
    first_last_only: bool,
    keep_going: bool,
) -> PyResult<Py<PyAny>> {
    let ix = index(domain, problem)?;
    let mode = if first_last_only { Mode::FirstLastOnly } else { Mode::Propagate };
    let result = py.detach(|| {
        let mut cols = Columns::default();
        walk(&corpus, |items| {
            let results: Vec<_> = items
                .par_iter()
                .map_init(Reuse::default, |reuse, it| parse_view(it.text).and_then(|d| Ok((d.id.to_string(), annotate_view(&ix, &d, mode, reuse)?))))
                .collect();
            for (item, r) in items.iter().zip(results) {
                match r {
                    Ok((id, ann)) => cols.add(&id, ann, per_frame)?,
                    Err(e) if keep_going => cols.skipped.push(BadDemo::new(item, e)),
                    Err(e) => return Err(Stop::Bad(Box::new(BadDemo::new(item, e)))),
                }
            }
            Ok(())
        })
        .map(|()| cols)
    });
    let cols = result.map_err(|stop| stop.into_py(py))?;
    let out = PyDict::new(py);
    out.set_item("rows", cols.demo.len())?;
    let (offsets, data, n) = strings(py, &cols.demo_names)?;
    out.set_item("demo_names", (offsets, data, n))?;
    let (offsets, data, n) = strings(py, &cols.atom_names)?;
    out.set_item("atom_names", (offsets, data, n))?;
    out.set_item("demo", bytes_of(py, &cols.demo, i32::to_le_bytes)?)?;
    out.set_item("atom", bytes_of(py, &cols.atom, i32::to_le_bytes)?)?;
    out.set_item("value", bits(py, &cols.value)?)?;
    out.set_item("start", bytes_of(py, &cols.start, i64::to_le_bytes)?)?;
    out.set_item("end", bytes_of(py, &cols.end, i64::to_le_bytes)?)?;
    let conflicts = PyList::empty(py);
    let names = |i: u32| {
        let (a, b) = (cols.demo_names.offsets[i as usize] as usize, cols.demo_names.offsets[i as usize + 1] as usize);
        &cols.demo_names.data[a..b]
    };
    for (demo, c) in &cols.conflicts {
        let d = serialize_py(py, c)?;
        d.set_item("demo", names(*demo))?;
        conflicts.append(d)?;
    }
    out.set_item("conflicts", conflicts)?;
    out.set_item("skipped", serialize_py(py, &cols.skipped)?)?;
    Ok(out.into_any().unbind())
}

/// Algorithm 2 over demo files: label columns for `bladec.annotate`.
#[pyfunction]
#[pyo3(signature = (domain, demos, *, problem = None, per_frame = false, first_last_only = false, keep_going = false))]
fn annotate_columns(
    py: Python<'_>,
    domain: &Domain,
    demos: &Bound<'_, PyAny>,
    problem: Option<&Problem>,
    per_frame: bool,
    first_last_only: bool,
    keep_going: bool,
) -> PyResult<Py<PyAny>> {
    run_annotate(py, domain, problem, Corpus::Files(paths(demos)?), per_frame, first_last_only, keep_going)
}

/// `annotate_columns` on demo JSON texts (located as `verify_texts` does).
#[pyfunction]
#[pyo3(signature = (domain, texts, *, problem = None, per_frame = false, first_last_only = false, keep_going = false, source = None, lines = None))]
#[allow(clippy::too_many_arguments)]
fn annotate_texts_columns(
    py: Python<'_>,
    domain: &Domain,
    texts: &Bound<'_, PyAny>,
    problem: Option<&Problem>,
    per_frame: bool,
    first_last_only: bool,
    keep_going: bool,
    source: Option<Bound<'_, PyAny>>,
    lines: Option<Vec<Option<u32>>>,
) -> PyResult<Py<PyAny>> {
    let source = source.unwrap_or_else(|| PyString::new(py, "<texts>").into_any());
    let corpus = in_memory(texts, &source, lines)?;
    run_annotate(py, domain, problem, corpus, per_frame, first_last_only, keep_going)
}

/// Contact primitives of a proprioception stream (a CSV or JSONL file, or
/// its text with `text=`): a list of `{"name", "args", "start", "end"}`.
#[pyfunction]
#[pyo3(signature = (stream = None, *, text = None, format = None, open_width = None, closed_width = None, tolerance = None, min_rows = 1))]
#[allow(clippy::too_many_arguments)]
fn segment(
    py: Python<'_>,
    stream: Option<PathBuf>,
    text: Option<String>,
    format: Option<&str>,
    open_width: Option<f64>,
    closed_width: Option<f64>,
    tolerance: Option<f64>,
    min_rows: usize,
) -> PyResult<Py<PyAny>> {
    let (name, text, jsonl) = match (&stream, text) {
        (Some(p), None) => {
            let jsonl = p.extension().is_some_and(|x| x == "jsonl" || x == "json");
            (p.display().to_string(), crate::sources::read_text(p)?, jsonl)
        }
        (None, Some(t)) => ("<text>".to_string(), t, false),
        _ => return Err(PyTypeError::new_err("give a stream path, or its text with `text=`, not both")),
    };
    let jsonl = match format {
        None => jsonl,
        Some("csv") => false,
        Some("jsonl") => true,
        Some(other) => return Err(PyValueError::new_err(format!("unknown stream format {other:?}: expected \"csv\" or \"jsonl\""))),
    };
    let th = Thresholds { open_width, closed_width, tolerance, min_rows };
    let result = py.detach(|| {
        let rows = if jsonl { parse_jsonl(&text) } else { parse_csv(&text) }?;
        segment_rows(&rows, &th)
    });
    match result {
        Ok(prims) => Ok(serialize_py(py, &prims)?.unbind()),
        Err(e) => Err(demo_error(py, &BadDemo::new(&Item { file: &name, line: None, text: "" }, e))),
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(verify, m)?)?;
    m.add_function(wrap_pyfunction!(verify_texts, m)?)?;
    m.add_function(wrap_pyfunction!(merge_verify_reports, m)?)?;
    m.add_function(wrap_pyfunction!(annotate_columns, m)?)?;
    m.add_function(wrap_pyfunction!(annotate_texts_columns, m)?)?;
    m.add_function(wrap_pyfunction!(segment, m)?)?;
    Ok(())
}
