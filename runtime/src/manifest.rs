//! `artifacts.toml`: binds each predicate of a domain to where its value
//! comes from (a classifier artifact, the geometry oracle, or sensors that
//! report the atom directly) and each behavior to a policy artifact, with
//! input/output specs. Validated at load time against the domain and the
//! file system; every error names the manifest line and column.
//!
//! ```toml
//! version = 1
//!
//! # Observation fields the artifacts read. `{0}`, `{1}` in a name stand for
//! # the atom's (or behavior's) arguments, so one field spec covers one
//! # feature per object ("pose {0}" is "pose drawer" for (is-open drawer)).
//! [fields]
//! "state {0}" = { shape = [2] }
//!
//! [[predicate]]
//! name = "is-drawer-open"
//! source = "model"                 # "model" | "geometry" | "sensor"
//! model = "models/is_open.pt"      # relative to the manifest
//! inputs = ["state {0}"]           # concatenated, flattened, in order
//! input_shape = [2]                # must equal the inputs' total size
//! output_shape = [1]               # one probability
//! dtype = "f32"
//! threshold = 0.5
//!
//! [[behavior]]
//! name = "open-drawer"
//! model = "models/open_drawer.pt"
//! inputs = ["state {0}"]
//! input_shape = [2]
//! output_shape = [1]               # command values, then the done probability
//! command_size = 0                 # 0: a symbolic policy (acts as the behavior)
//! done_threshold = 0.5
//! ```
//!
//! A predicate no behavior changes (static) needs no entry: the problem
//! states it. A fluent predicate without an entry is read from the
//! observation's own atom readings, as `source = "sensor"` is (in the
//! simulator: ground truth), so a manifest may bind only the predicates
//! it has classifiers for.
//!
//! Optional keys: `domain = "domain.bpddl"` at the top (the domain the
//! artifacts were made for, relative to the manifest; tools that take only
//! a manifest read it), and per classifier `scope = [[["is-block"]],
//! [["is-drawer"], ["is-slider"]]]`: for each argument, the kinds of
//! objects it may be, each a list of static unary predicates the object
//! must all satisfy in the problem (`[]` for an argument: any object), so
//! the classifier answers only for the kinds of objects it was trained on
//! (other atoms of the predicate are unknown); `distinct = true`: only
//! atoms whose arguments are different objects.
//!
//! Every classifier takes a batch: input `[B, input_size]` to `B`
//! probabilities, one forward pass per predicate per perception.

use crate::planning::fluent_predicates;
use crate::vocab::Vocabulary;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};
use toml::Spanned;

/// An error in a manifest, at `line:column` (1-based) of `file`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ManifestError {
    pub file: PathBuf,
    pub line: usize,
    pub column: usize,
    pub message: String,
    pub help: Option<String>,
}

impl fmt::Display for ManifestError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}: {}", self.file.display(), self.line, self.column, self.message)?;
        if let Some(h) = &self.help {
            write!(f, "\n  help: {h}")?;
        }
        Ok(())
    }
}

impl std::error::Error for ManifestError {}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Source {
    Model,
    Geometry,
    Sensor,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FieldSpecRaw {
    shape: Vec<usize>,
    #[serde(default)]
    dtype: Option<Spanned<String>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PredicateRaw {
    name: Spanned<String>,
    source: Spanned<Source>,
    model: Option<Spanned<String>>,
    #[serde(default)]
    inputs: Vec<Spanned<String>>,
    input_shape: Option<Spanned<Vec<usize>>>,
    output_shape: Option<Spanned<Vec<usize>>>,
    dtype: Option<Spanned<String>>,
    threshold: Option<Spanned<f64>>,
    scope: Option<Spanned<Vec<Vec<Vec<String>>>>>,
    distinct: Option<Spanned<bool>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct BehaviorRaw {
    name: Spanned<String>,
    model: Spanned<String>,
    #[serde(default)]
    inputs: Vec<Spanned<String>>,
    input_shape: Spanned<Vec<usize>>,
    output_shape: Spanned<Vec<usize>>,
    dtype: Option<Spanned<String>>,
    #[serde(default)]
    command_size: usize,
    done_threshold: Option<Spanned<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ManifestRaw {
    version: Spanned<u32>,
    domain: Option<Spanned<String>>,
    #[serde(default)]
    fields: BTreeMap<Spanned<String>, FieldSpecRaw>,
    #[serde(default)]
    predicate: Vec<PredicateRaw>,
    #[serde(default)]
    behavior: Vec<BehaviorRaw>,
}

/// A classifier artifact for one predicate.
#[derive(Clone, Debug, PartialEq)]
pub struct Classifier {
    pub model: PathBuf,
    /// Field-name templates (`{0}` = first argument).
    pub inputs: Vec<String>,
    pub input_size: usize,
    pub threshold: f32,
    /// Per argument, the kinds of objects it answers for: alternatives,
    /// each of static unary predicates (lowercase) all to be satisfied.
    /// Empty (or an argument without kinds): any well-typed object.
    pub scope: Vec<Vec<Vec<String>>>,
    /// Only atoms whose arguments are pairwise different objects.
    pub distinct: bool,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Binding {
    Model(Classifier),
    Geometry,
    Sensor,
}

/// A policy artifact for one behavior.
#[derive(Clone, Debug, PartialEq)]
pub struct PolicyArtifact {
    pub model: PathBuf,
    pub inputs: Vec<String>,
    pub input_size: usize,
    pub command_size: usize,
    pub done_threshold: f32,
}

/// A validated manifest.
#[derive(Clone, Debug, PartialEq)]
pub struct Manifest {
    pub path: PathBuf,
    /// The domain file the manifest names (`domain = ...`), resolved.
    pub domain: Option<PathBuf>,
    /// Field-name template -> number of values.
    pub fields: BTreeMap<String, usize>,
    /// Lowercase predicate name -> binding.
    pub predicates: BTreeMap<String, Binding>,
    /// Lowercase behavior name -> policy.
    pub behaviors: BTreeMap<String, PolicyArtifact>,
}

/// Line and column (1-based, columns in characters: the grammar's one convention) of a byte offset.
pub fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let p = bladec_grammar::line_col(text, offset);
    (p.line as usize, p.column as usize)
}

struct Ctx<'a> {
    path: &'a Path,
    text: &'a str,
}

impl Ctx<'_> {
    fn err(&self, span: Range<usize>, message: impl Into<String>, help: Option<String>) -> ManifestError {
        let (line, column) = line_col(self.text, span.start);
        ManifestError { file: self.path.to_path_buf(), line, column, message: message.into(), help }
    }

    fn dtype(&self, d: &Option<Spanned<String>>) -> Result<(), ManifestError> {
        match d {
            Some(d) if d.get_ref() != "f32" => {
                Err(self.err(d.span(), format!("unsupported dtype `{}`", d.get_ref()), Some("artifacts exchange `f32` tensors".into())))
            }
            _ => Ok(()),
        }
    }

    fn model_file(&self, m: &Spanned<String>) -> Result<PathBuf, ManifestError> {
        self.file(m, "model")
    }

    /// `m` relative to the manifest's directory, which must be a file.
    fn file(&self, m: &Spanned<String>, what: &str) -> Result<PathBuf, ManifestError> {
        let base = self.path.parent().unwrap_or(Path::new("."));
        let p = base.join(m.get_ref());
        if !p.is_file() {
            return Err(self.err(
                m.span(),
                format!("{what} file `{}` does not exist", p.display()),
                Some("paths are relative to the manifest's directory".into()),
            ));
        }
        Ok(p)
    }

    /// A classifier's `scope`: one list per argument of static unary predicates.
    fn scope(
        &self,
        scope: &Option<Spanned<Vec<Vec<Vec<String>>>>>,
        name: &str,
        arity: usize,
        vocab: &Vocabulary,
    ) -> Result<Vec<Vec<Vec<String>>>, ManifestError> {
        let Some(scope) = scope else { return Ok(Vec::new()) };
        if scope.get_ref().len() != arity {
            return Err(self.err(
                scope.span(),
                format!("scope has {} argument list(s) but `{name}` takes {arity} argument(s)", scope.get_ref().len()),
                Some("give one list of kinds per argument (each a list of static unary predicates), `[]` for any object".into()),
            ));
        }
        let fluent = fluent_predicates(vocab);
        let mut out = Vec::new();
        for arg in scope.get_ref() {
            let mut kinds = Vec::new();
            for kind in arg {
                let mut list = Vec::new();
                for tag in kind {
                    let tag = tag.to_ascii_lowercase();
                    let ok = vocab.predicate(&tag).is_some_and(|p| !fluent[p.index()] && vocab.domain.predicates[p.index()].params.len() == 1);
                    if !ok {
                        return Err(self.err(
                            scope.span(),
                            format!("scope names `{tag}`, which is not a static unary predicate of the domain"),
                            Some("a scope restricts arguments by predicates no behavior changes, such as `is-block`".into()),
                        ));
                    }
                    list.push(tag);
                }
                kinds.push(list);
            }
            out.push(kinds);
        }
        Ok(out)
    }

    /// The inputs' total size, checked against `input_shape`.
    fn inputs(
        &self,
        inputs: &[Spanned<String>],
        fields: &BTreeMap<String, usize>,
        shape: &Spanned<Vec<usize>>,
        arity: usize,
    ) -> Result<(Vec<String>, usize), ManifestError> {
        let mut total = 0;
        for i in inputs {
            let Some(&n) = fields.get(i.get_ref()) else {
                let known: Vec<&String> = fields.keys().collect();
                return Err(self.err(
                    i.span(),
                    format!("input `{}` is not a declared field", i.get_ref()),
                    Some(format!("declare it under [fields]; declared: {known:?}")),
                ));
            };
            for k in placeholders(i.get_ref()) {
                if k >= arity {
                    return Err(self.err(i.span(), format!("input `{}` uses argument {{{k}}} but there are only {arity} argument(s)", i.get_ref()), None));
                }
            }
            total += n;
        }
        let declared: usize = shape.get_ref().iter().product();
        if declared != total {
            return Err(self.err(
                shape.span(),
                format!("input_shape {:?} has {declared} values but the inputs provide {total}", shape.get_ref()),
                Some("input_shape must equal the concatenated input fields".into()),
            ));
        }
        Ok((inputs.iter().map(|s| s.get_ref().clone()).collect(), total))
    }
}

/// The `{k}` placeholders of a field template.
fn placeholders(template: &str) -> Vec<usize> {
    let mut out = Vec::new();
    let mut rest = template;
    while let Some(i) = rest.find('{') {
        let after = &rest[i + 1..];
        if let Some(j) = after.find('}') {
            if let Ok(k) = after[..j].parse() {
                out.push(k);
            }
            rest = &after[j + 1..];
        } else {
            break;
        }
    }
    out
}

/// The field name of `template` for these argument names.
pub fn instantiate(template: &str, args: &[String]) -> String {
    let mut s = template.to_string();
    for (k, a) in args.iter().enumerate() {
        s = s.replace(&format!("{{{k}}}"), a);
    }
    s
}

/// Only the `domain` key, read before the domain is known.
#[derive(Debug, Deserialize)]
struct DomainKeyRaw {
    domain: Option<Spanned<String>>,
}

impl Manifest {
    /// The domain file a manifest names (`domain = ...`), without
    /// validating the rest: tools given only a manifest load that domain
    /// first. `Ok(None)` when the manifest names none.
    pub fn declared_domain(path: &Path) -> Result<Option<PathBuf>, ManifestError> {
        let text = std::fs::read_to_string(path).map_err(|e| ManifestError {
            file: path.to_path_buf(),
            line: 1,
            column: 1,
            message: format!("cannot read the manifest: {e}"),
            help: None,
        })?;
        let cx = Ctx { path, text: &text };
        let raw: DomainKeyRaw = toml::from_str(&text).map_err(|e| cx.err(e.span().unwrap_or(0..0), e.message().to_string(), None))?;
        raw.domain.as_ref().map(|d| cx.file(d, "domain")).transpose()
    }

    pub fn load(path: &Path, vocab: &Vocabulary) -> Result<Manifest, ManifestError> {
        let text = std::fs::read_to_string(path).map_err(|e| ManifestError {
            file: path.to_path_buf(),
            line: 1,
            column: 1,
            message: format!("cannot read the manifest: {e}"),
            help: None,
        })?;
        Manifest::parse(path, &text, vocab)
    }

    /// Parses and validates manifest `text` (read from `path`, which
    /// model paths are relative to).
    pub fn parse(path: &Path, text: &str, vocab: &Vocabulary) -> Result<Manifest, ManifestError> {
        let cx = Ctx { path, text };
        let raw: ManifestRaw = toml::from_str(text).map_err(|e| {
            let span = e.span().unwrap_or(0..0);
            cx.err(span, e.message().to_string(), None)
        })?;
        if *raw.version.get_ref() != 1 {
            return Err(cx.err(
                raw.version.span(),
                format!("unsupported manifest version {}", raw.version.get_ref()),
                Some("this runtime reads `version = 1`".into()),
            ));
        }
        let mut fields = BTreeMap::new();
        for (name, spec) in &raw.fields {
            cx.dtype(&spec.dtype)?;
            if spec.shape.is_empty() || spec.shape.contains(&0) {
                return Err(cx.err(name.span(), format!("field `{}` needs a non-empty shape without zeros", name.get_ref()), None));
            }
            fields.insert(name.get_ref().clone(), spec.shape.iter().product());
        }
        let mut predicates = BTreeMap::new();
        for p in &raw.predicate {
            let name = p.name.get_ref().to_ascii_lowercase();
            let Some(pid) = vocab.predicate(&name) else {
                return Err(cx.err(p.name.span(), format!("the domain has no predicate `{name}`"), None));
            };
            if predicates.contains_key(&name) {
                return Err(cx.err(p.name.span(), format!("predicate `{name}` is bound twice"), None));
            }
            let arity = vocab.domain.predicates[pid.index()].params.len();
            let binding = match p.source.get_ref() {
                Source::Geometry | Source::Sensor => {
                    if let Some(m) = &p.model {
                        return Err(cx.err(m.span(), format!("`model` is only for source = \"model\" (predicate `{name}`)"), None));
                    }
                    if *p.source.get_ref() == Source::Geometry {
                        Binding::Geometry
                    } else {
                        Binding::Sensor
                    }
                }
                Source::Model => {
                    let Some(m) = &p.model else {
                        return Err(cx.err(
                            p.source.span(),
                            format!("predicate `{name}` has source = \"model\" but no `model`"),
                            Some("add `model = \"path/to/classifier.pt\"`".into()),
                        ));
                    };
                    let model = cx.model_file(m)?;
                    cx.dtype(&p.dtype)?;
                    let Some(shape) = &p.input_shape else { return Err(cx.err(p.name.span(), format!("predicate `{name}` needs `input_shape`"), None)) };
                    let (inputs, input_size) = cx.inputs(&p.inputs, &fields, shape, arity)?;
                    if let Some(o) = &p.output_shape {
                        if o.get_ref().iter().product::<usize>() != 1 {
                            return Err(cx.err(
                                o.span(),
                                format!(
                                    "a classifier outputs one probability; output_shape {:?} has {} values",
                                    o.get_ref(),
                                    o.get_ref().iter().product::<usize>()
                                ),
                                Some("use output_shape = [1]".into()),
                            ));
                        }
                    }
                    let threshold = match &p.threshold {
                        Some(t) if !(0.0..=1.0).contains(t.get_ref()) => {
                            return Err(cx.err(t.span(), format!("threshold {} is not in [0, 1]", t.get_ref()), None))
                        }
                        Some(t) => *t.get_ref() as f32,
                        None => 0.5,
                    };
                    let scope = cx.scope(&p.scope, &name, arity, vocab)?;
                    let distinct = p.distinct.as_ref().is_some_and(|d| *d.get_ref());
                    Binding::Model(Classifier { model, inputs, input_size, threshold, scope, distinct })
                }
            };
            if (p.scope.is_some() || p.distinct.is_some()) && !matches!(binding, Binding::Model(_)) {
                return Err(cx.err(p.name.span(), format!("`scope` and `distinct` are only for source = \"model\" (predicate `{name}`)"), None));
            }
            predicates.insert(name, binding);
        }
        let mut behaviors = BTreeMap::new();
        for b in &raw.behavior {
            let name = b.name.get_ref().to_ascii_lowercase();
            let Some(aid) = vocab.domain.action_by_name(&name) else {
                return Err(cx.err(b.name.span(), format!("the domain has no behavior `{name}`"), None));
            };
            if behaviors.contains_key(&name) {
                return Err(cx.err(b.name.span(), format!("behavior `{name}` is bound twice"), None));
            }
            let model = cx.model_file(&b.model)?;
            cx.dtype(&b.dtype)?;
            let arity = vocab.domain.actions[aid.index()].arity as usize;
            let (inputs, input_size) = cx.inputs(&b.inputs, &fields, &b.input_shape, arity)?;
            let out: usize = b.output_shape.get_ref().iter().product();
            if out != b.command_size + 1 {
                return Err(cx.err(
                    b.output_shape.span(),
                    format!(
                        "output_shape {:?} has {out} values; a policy outputs command_size ({}) values and a done probability",
                        b.output_shape.get_ref(),
                        b.command_size
                    ),
                    Some(format!("use output_shape = [{}]", b.command_size + 1)),
                ));
            }
            let done_threshold = b.done_threshold.as_ref().map_or(0.5, |t| *t.get_ref() as f32);
            behaviors.insert(name, PolicyArtifact { model, inputs, input_size, command_size: b.command_size, done_threshold });
        }
        let domain = raw.domain.as_ref().map(|d| cx.file(d, "domain")).transpose()?;
        Ok(Manifest { path: path.to_path_buf(), domain, fields, predicates, behaviors })
    }
}
