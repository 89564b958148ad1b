//! `Domain` and `Problem`: a checked domain (or problem) with its typed IR
//! as Python objects (`Type`, `Predicate`, `Parameter`, `Behavior`,
//! `Object`). A load with errors raises `CheckError`; warnings stay on
//! `.diagnostics`. Formulas, effects and bodies are given as their source
//! text, which is what the IR's spans point at.

use crate::convert::serialize_py;
use crate::sources::{check_error, read_text, Diagnostic, Sources};
use bladec_compiler::ir;
use bladec_compiler::{check, Input};
use bladec_grammar::{Diagnostic as Diag, FileId};
use pyo3::prelude::*;
use std::path::PathBuf;
use std::sync::Arc;

/// A checked domain and the files it came from.
#[derive(Debug)]
pub struct DomainData {
    pub sources: Sources,
    pub file: FileId,
    pub domain: ir::Domain,
    pub diagnostics: Vec<Diag>,
}

/// A checked problem with the domain it was checked against.
#[derive(Debug)]
pub struct ProblemData {
    pub sources: Sources,
    /// The domain as checked together with this problem (its ids are the
    /// problem's).
    pub domain: ir::Domain,
    pub problem: ir::Problem,
    pub diagnostics: Vec<Diag>,
}

/// A BPDDL domain, parsed, resolved and type-checked.
#[pyclass(module = "bladec", frozen)]
#[derive(Clone, Debug)]
pub struct Domain {
    pub data: Arc<DomainData>,
}

/// A problem checked against a domain.
#[pyclass(module = "bladec", frozen)]
#[derive(Clone, Debug)]
pub struct Problem {
    pub data: Arc<ProblemData>,
    pub domain: Domain,
}

fn check_domain(py: Python<'_>, path: String, text: String) -> PyResult<Domain> {
    let mut sources = Sources::new();
    let file = sources.add(path.clone(), text);
    let analysis = py.detach(|| check(Input { file, text: &sources.get(file).text }, &[]));
    if analysis.error_count() > 0 {
        return Err(check_error(py, &sources, &analysis.diagnostics, &format!("the domain `{path}`")));
    }
    let Some(domain) = analysis.domain else {
        return Err(check_error(py, &sources, &analysis.diagnostics, &format!("`{path}` (it defines no domain)")));
    };
    Ok(Domain { data: Arc::new(DomainData { sources, file, domain, diagnostics: analysis.diagnostics }) })
}

fn check_problem(py: Python<'_>, domain: &Domain, path: String, text: String) -> PyResult<Problem> {
    let mut sources = domain.data.sources.clone();
    let file = sources.add(path.clone(), text);
    let d = domain.data.file;
    let analysis = py.detach(|| check(Input { file: d, text: &sources.get(d).text }, &[Input { file, text: &sources.get(file).text }]));
    if analysis.error_count() > 0 {
        return Err(check_error(py, &sources, &analysis.diagnostics, &format!("the problem `{path}`")));
    }
    let (Some(ird), Some(problem)) = (analysis.domain, analysis.problems.into_iter().next()) else {
        return Err(check_error(py, &sources, &analysis.diagnostics, &format!("`{path}` (it defines no problem)")));
    };
    let diagnostics = analysis.diagnostics.into_iter().filter(|x| x.primary.span.file == file).collect();
    Ok(Problem { data: Arc::new(ProblemData { sources, domain: ird, problem, diagnostics }), domain: domain.clone() })
}

fn type_names(d: &ir::Domain, types: &[ir::TypeId]) -> Vec<String> {
    types.iter().map(|t| d.name_of(d.types[t.index()].name).to_string()).collect()
}

/// A type and its direct supertypes.
#[pyclass(module = "bladec", frozen, get_all)]
#[derive(Clone, Debug)]
pub struct Type {
    pub name: String,
    pub parents: Vec<String>,
}

/// A parameter: its name (`?b`) and its types (a union; `["object"]` when untyped).
#[pyclass(module = "bladec", frozen, get_all)]
#[derive(Clone, Debug)]
pub struct Parameter {
    pub name: String,
    pub types: Vec<String>,
}

/// A predicate with its kind: `ordinary` (planned over, grounded by a
/// classifier), `geometric` (evaluated from the scene in the now) or
/// `visibility`.
#[pyclass(module = "bladec", frozen, get_all)]
#[derive(Clone, Debug)]
pub struct Predicate {
    pub name: String,
    pub parameters: Vec<Parameter>,
    pub kind: String,
    pub derived: bool,
    pub doc: Option<String>,
}

/// A constant of the domain or an object of a problem.
#[pyclass(module = "bladec", frozen, get_all)]
#[derive(Clone, Debug)]
pub struct Object {
    pub name: String,
    pub types: Vec<String>,
}

/// A behavior (`:action`, `:behavior` or `:mechanism`): parameters,
/// preconditions by level, effect and `:body`, as source text.
#[pyclass(module = "bladec", frozen, get_all)]
#[derive(Clone, Debug)]
pub struct Behavior {
    pub name: String,
    pub keyword: String,
    pub parameters: Vec<Parameter>,
    /// Level -> the precondition formula's text (level 1 is planned over).
    pub preconditions: std::collections::BTreeMap<u32, String>,
    pub effect: String,
    /// The body's primitive steps, `(grasp ?b ?t)` each; `None` without a `:body`.
    pub body: Option<Vec<String>>,
    /// The legal body shape it matched (`A`-`D`).
    pub shape: Option<String>,
    pub doc: Option<String>,
}

#[pymethods]
impl Type {
    fn __repr__(&self) -> String {
        format!("Type({:?}, parents={:?})", self.name, self.parents)
    }
}

#[pymethods]
impl Parameter {
    fn __repr__(&self) -> String {
        format!("Parameter({:?}, types={:?})", self.name, self.types)
    }
}

#[pymethods]
impl Predicate {
    fn __repr__(&self) -> String {
        let params: Vec<&str> = self.parameters.iter().map(|p| p.name.as_str()).collect();
        format!("Predicate(({} {}), kind={:?})", self.name, params.join(" "), self.kind)
    }
}

#[pymethods]
impl Object {
    fn __repr__(&self) -> String {
        format!("Object({:?}, types={:?})", self.name, self.types)
    }
}

#[pymethods]
impl Behavior {
    fn __repr__(&self) -> String {
        let params: Vec<&str> = self.parameters.iter().map(|p| p.name.as_str()).collect();
        format!("Behavior(({} {}))", self.name, params.join(" "))
    }
}

fn predicate(d: &ir::Domain, p: &ir::PredicateDef) -> Predicate {
    Predicate {
        name: d.name_of(p.name).to_string(),
        parameters: p.params.iter().map(|x| Parameter { name: d.name_of(x.name).to_string(), types: type_names(d, &x.types) }).collect(),
        kind: format!("{:?}", p.kind).to_lowercase(),
        derived: p.derived,
        doc: p.doc.clone(),
    }
}

fn behavior(sources: &Sources, d: &ir::Domain, a: &ir::ActionDef) -> Behavior {
    Behavior {
        name: d.name_of(a.name).to_string(),
        keyword: format!("{:?}", a.keyword).to_lowercase(),
        parameters: a.params().iter().map(|v| Parameter { name: d.name_of(v.name).to_string(), types: type_names(d, &v.types) }).collect(),
        preconditions: a.preconditions.iter().map(|c| (c.level, sources.slice(c.formula.span).to_string())).collect(),
        effect: sources.slice(a.effect.span).to_string(),
        body: a.body.as_ref().map(|b| b.steps.iter().map(|s| sources.slice(s.span).to_string()).collect()),
        shape: a.body.as_ref().and_then(|b| b.shape.clone()),
        doc: a.doc.clone(),
    }
}

fn objects(symbols: &bladec_compiler::intern::Interner, d: &ir::Domain, objs: &[ir::ObjectDef]) -> Vec<Object> {
    objs.iter().map(|o| Object { name: symbols.resolve(o.name).to_string(), types: type_names(d, &o.types) }).collect()
}

fn diagnostics(sources: &Sources, diags: &[Diag]) -> Vec<Diagnostic> {
    diags.iter().map(|x| sources.diagnostic(x)).collect()
}

#[pymethods]
impl Domain {
    /// Reads and checks a domain file; raises `CheckError` (with
    /// `.diagnostics`) when it has errors, `OSError` when it cannot be read.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Domain> {
        let text = read_text(&path)?;
        check_domain(py, path.display().to_string(), text)
    }

    /// Checks a domain given as text; `path` names it in diagnostics.
    #[staticmethod]
    #[pyo3(signature = (text, path = "<string>"))]
    fn parse(py: Python<'_>, text: String, path: &str) -> PyResult<Domain> {
        check_domain(py, path.to_string(), text)
    }

    #[getter]
    fn name(&self) -> String {
        let d = &self.data.domain;
        d.name_of(d.name).to_string()
    }

    /// The file it was read from (`<string>` for `parse`).
    #[getter]
    fn path(&self) -> String {
        self.data.sources.get(self.data.file).path.clone()
    }

    #[getter]
    fn text(&self) -> String {
        self.data.sources.get(self.data.file).text.clone()
    }

    #[getter]
    fn requirements(&self) -> Vec<String> {
        self.data.domain.requirements.clone()
    }

    #[getter]
    fn types(&self) -> Vec<Type> {
        let d = &self.data.domain;
        d.types.iter().map(|t| Type { name: d.name_of(t.name).to_string(), parents: type_names(d, &t.parents) }).collect()
    }

    #[getter]
    fn predicates(&self) -> Vec<Predicate> {
        let d = &self.data.domain;
        d.predicates.iter().map(|p| predicate(d, p)).collect()
    }

    #[getter]
    fn behaviors(&self) -> Vec<Behavior> {
        let d = &self.data.domain;
        d.actions.iter().map(|a| behavior(&self.data.sources, d, a)).collect()
    }

    #[getter]
    fn constants(&self) -> Vec<Object> {
        let d = &self.data.domain;
        objects(&d.symbols, d, &d.constants)
    }

    /// The warnings of the check (a domain with errors does not load).
    #[getter]
    fn diagnostics(&self) -> Vec<Diagnostic> {
        diagnostics(&self.data.sources, &self.data.diagnostics)
    }

    /// The behavior named `name`, or `None`.
    fn behavior(&self, name: &str) -> Option<Behavior> {
        let d = &self.data.domain;
        d.action_by_name(name).map(|a| behavior(&self.data.sources, d, &d.actions[a.index()]))
    }

    /// The predicate named `name`, or `None`.
    fn predicate(&self, name: &str) -> Option<Predicate> {
        let d = &self.data.domain;
        d.predicate_by_name(name).map(|p| predicate(d, &d.predicates[p.index()]))
    }

    /// The typed IR as the dict `bladec check --emit ir` writes for it.
    fn to_json<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        serialize_py(py, &self.data.domain)
    }

    fn __repr__(&self) -> String {
        format!("Domain({:?}, {} behaviors, {} predicates)", self.name(), self.data.domain.actions.len(), self.data.domain.predicates.len())
    }
}

#[pymethods]
impl Problem {
    /// Reads a problem file and checks it against `domain`.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf, domain: &Domain) -> PyResult<Problem> {
        let text = read_text(&path)?;
        check_problem(py, domain, path.display().to_string(), text)
    }

    /// Checks a problem given as text against `domain`.
    #[staticmethod]
    #[pyo3(signature = (text, domain, path = "<string>"))]
    fn parse(py: Python<'_>, text: String, domain: &Domain, path: &str) -> PyResult<Problem> {
        check_problem(py, domain, path.to_string(), text)
    }

    #[getter]
    fn name(&self) -> String {
        let p = &self.data.problem;
        p.symbols.resolve(p.name).to_string()
    }

    #[getter]
    fn domain(&self) -> Domain {
        self.domain.clone()
    }

    /// The domain's constants first, then the problem's objects.
    #[getter]
    fn objects(&self) -> Vec<Object> {
        let p = &self.data.problem;
        objects(&p.symbols, &self.data.domain, &p.objects)
    }

    /// The initial state's atoms, `(is-open drawer)` each.
    #[getter]
    fn init(&self) -> Vec<String> {
        self.data.problem.init.iter().map(|a| self.data.sources.slice(a.span).to_string()).collect()
    }

    /// The goal formula's text.
    #[getter]
    fn goal(&self) -> String {
        self.data.sources.slice(self.data.problem.goal.span).to_string()
    }

    /// The problem's warnings.
    #[getter]
    fn diagnostics(&self) -> Vec<Diagnostic> {
        diagnostics(&self.data.sources, &self.data.diagnostics)
    }

    /// The problem's typed IR as a dict.
    fn to_json<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        serialize_py(py, &self.data.problem)
    }

    fn __repr__(&self) -> String {
        format!("Problem({:?}, {} objects, {} init atoms)", self.name(), self.data.problem.objects.len(), self.data.problem.init.len())
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Domain>()?;
    m.add_class::<Problem>()?;
    m.add_class::<Type>()?;
    m.add_class::<Parameter>()?;
    m.add_class::<Predicate>()?;
    m.add_class::<Object>()?;
    m.add_class::<Behavior>()?;
    Ok(())
}
