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
//!
//! [[behavior]]                     # a diffusion policy (see `diffusion.rs`)
//! name = "close-drawer"
//! model = "policies/close-drawer.pt"   # the denoiser
//! kind = "diffusion"               # default "direct"
//! inputs = ["state {0}"]           # one observation
//! history = 2                      # observations the denoiser sees
//! chunk = 16                       # actions per sampled chunk
//! execute = 8                      # actions run before sampling again
//! train_steps = 100                # the schedule's timesteps
//! sampling_steps = 10              # DDIM steps per chunk
//! schedule = "cosine"
//! prediction = "sample"            # the clean chunk; default "epsilon" (the noise)
//! command_size = 5
//! action_scale = [0.012, 0.012, 0.012, 0.06, 0.04]   # command = offset + scale * a
//! action_offset = [0.0, 0.0, 0.0, 0.0, 0.04]
//! input_shape = [85]               # history x 2 + chunk x command_size + 1 (timestep)
//! output_shape = [16, 6]           # per step: noise of each action value, done probability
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

use crate::diffusion::{DiffusionSpec, Prediction, ScheduleKind};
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
    /// `"direct"` (default) or `"diffusion"`.
    kind: Option<Spanned<String>>,
    #[serde(default)]
    inputs: Vec<Spanned<String>>,
    input_shape: Spanned<Vec<usize>>,
    output_shape: Spanned<Vec<usize>>,
    dtype: Option<Spanned<String>>,
    #[serde(default)]
    command_size: usize,
    done_threshold: Option<Spanned<f64>>,
    // The keys of a `kind = "diffusion"` policy (see `diffusion.rs`).
    history: Option<Spanned<usize>>,
    chunk: Option<Spanned<usize>>,
    execute: Option<Spanned<usize>>,
    train_steps: Option<Spanned<usize>>,
    sampling_steps: Option<Spanned<usize>>,
    schedule: Option<Spanned<String>>,
    prediction: Option<Spanned<String>>,
    action_scale: Option<Spanned<Vec<f64>>>,
    action_offset: Option<Spanned<Vec<f64>>>,
}

impl BehaviorRaw {
    /// The first diffusion key given, for an error on a direct policy.
    fn first_span(&self) -> Option<(&'static str, Range<usize>)> {
        let ints = [
            ("history", &self.history),
            ("chunk", &self.chunk),
            ("execute", &self.execute),
            ("train_steps", &self.train_steps),
            ("sampling_steps", &self.sampling_steps),
        ];
        ints.into_iter()
            .find_map(|(k, v)| v.as_ref().map(|v| (k, v.span())))
            .or_else(|| self.schedule.as_ref().map(|v| ("schedule", v.span())))
            .or_else(|| self.prediction.as_ref().map(|v| ("prediction", v.span())))
            .or_else(|| self.action_scale.as_ref().map(|v| ("action_scale", v.span())))
            .or_else(|| self.action_offset.as_ref().map(|v| ("action_offset", v.span())))
    }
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
    /// The fields of one observation (a diffusion policy sees `history` of them).
    pub inputs: Vec<String>,
    /// The model's input size: one observation for a direct policy; the
    /// history, the noisy chunk and the timestep for a diffusion policy.
    pub input_size: usize,
    pub command_size: usize,
    pub done_threshold: f32,
    /// Set for `kind = "diffusion"`: the model is a denoiser the runtime
    /// samples action chunks with.
    pub diffusion: Option<DiffusionSpec>,
}

impl PolicyArtifact {
    /// Values of one observation (the concatenated input fields).
    pub fn observation_size(&self, fields: &BTreeMap<String, usize>) -> usize {
        self.inputs.iter().map(|i| fields.get(i).copied().unwrap_or(0)).sum()
    }

    /// The model's output size.
    pub fn output_size(&self) -> usize {
        self.diffusion.as_ref().map_or(self.command_size + 1, |d| d.output_size())
    }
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
    /// Where each field, predicate and behavior entry was written, so a
    /// merge of several manifests (`manifests::merge`) can name both
    /// places of an entry bound twice.
    pub origins: BTreeMap<Entry, Location>,
}

/// One named entry of a manifest.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Entry {
    Field(String),
    Predicate(String),
    Behavior(String),
}

impl fmt::Display for Entry {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Entry::Field(n) => write!(f, "field `{n}`"),
            Entry::Predicate(n) => write!(f, "predicate `{n}`"),
            Entry::Behavior(n) => write!(f, "behavior `{n}`"),
        }
    }
}

/// A place in a manifest file (line and column 1-based).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Location {
    pub file: PathBuf,
    pub line: usize,
    pub column: usize,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}", self.file.display(), self.line, self.column)
    }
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
    fn at(&self, span: Range<usize>) -> Location {
        let (line, column) = line_col(self.text, span.start);
        Location { file: self.path.to_path_buf(), line, column }
    }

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
        let (names, total) = self.input_fields(inputs, fields, arity)?;
        let declared: usize = shape.get_ref().iter().product();
        if declared != total {
            return Err(self.err(
                shape.span(),
                format!("input_shape {:?} has {declared} values but the inputs provide {total}", shape.get_ref()),
                Some("input_shape must equal the concatenated input fields".into()),
            ));
        }
        Ok((names, total))
    }

    /// The input fields, each declared and with arguments in range, and their total size.
    fn input_fields(&self, inputs: &[Spanned<String>], fields: &BTreeMap<String, usize>, arity: usize) -> Result<(Vec<String>, usize), ManifestError> {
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
        Ok((inputs.iter().map(|s| s.get_ref().clone()).collect(), total))
    }

    /// A diffusion policy's keys, checked against each other, its inputs and its shapes.
    fn diffusion(&self, b: &BehaviorRaw, obs_size: usize, name: &str) -> Result<DiffusionSpec, ManifestError> {
        let d = b;
        let whole = b.name.span();
        let required = |v: &Option<Spanned<usize>>, key: &str| -> Result<(usize, Range<usize>), ManifestError> {
            let Some(v) = v else {
                return Err(self.err(whole.clone(), format!("diffusion policy `{name}` needs `{key}`"), Some(DIFFUSION_KEYS.into())));
            };
            if *v.get_ref() == 0 {
                return Err(self.err(v.span(), format!("`{key}` must be at least 1"), None));
            }
            Ok((*v.get_ref(), v.span()))
        };
        let (history, _) = required(&d.history, "history")?;
        let (chunk, _) = required(&d.chunk, "chunk")?;
        let (train_steps, _) = required(&d.train_steps, "train_steps")?;
        let execute = match &d.execute {
            Some(e) if *e.get_ref() == 0 || *e.get_ref() > chunk => {
                return Err(self.err(e.span(), format!("`execute` is {} but must be between 1 and chunk ({chunk})", e.get_ref()), None))
            }
            Some(e) => *e.get_ref(),
            None => chunk.div_ceil(2),
        };
        let sampling_steps = match &d.sampling_steps {
            Some(k) if *k.get_ref() == 0 || *k.get_ref() > train_steps => {
                return Err(self.err(
                    k.span(),
                    format!("`sampling_steps` is {} but must be between 1 and train_steps ({train_steps})", k.get_ref()),
                    Some("DDIM samples in a subset of the training timesteps".into()),
                ))
            }
            Some(k) => *k.get_ref(),
            None => train_steps.min(10),
        };
        let schedule = match &d.schedule {
            Some(s) => ScheduleKind::parse(s.get_ref())
                .ok_or_else(|| self.err(s.span(), format!("unknown noise schedule `{}`", s.get_ref()), Some("the runtime knows `cosine`".into())))?,
            None => ScheduleKind::Cosine,
        };
        let prediction = match &d.prediction {
            Some(p) => Prediction::parse(p.get_ref()).ok_or_else(|| {
                self.err(
                    p.span(),
                    format!("unknown denoiser prediction `{}`", p.get_ref()),
                    Some("`epsilon` (the noise, the default) or `sample` (the clean chunk)".into()),
                )
            })?,
            None => Prediction::Epsilon,
        };
        if b.command_size == 0 {
            return Err(self.err(whole, format!("diffusion policy `{name}` needs `command_size` (the values of one action)"), None));
        }
        let vector = |v: &Option<Spanned<Vec<f64>>>, key: &str, positive: bool| -> Result<Vec<f32>, ManifestError> {
            let Some(v) = v else {
                return Err(self.err(b.name.span(), format!("diffusion policy `{name}` needs `{key}`"), Some(DIFFUSION_KEYS.into())));
            };
            if v.get_ref().len() != b.command_size {
                return Err(self.err(v.span(), format!("`{key}` has {} values but command_size is {}", v.get_ref().len(), b.command_size), None));
            }
            if let Some(x) = v.get_ref().iter().find(|x| !x.is_finite() || (positive && **x <= 0.0)) {
                let want = if positive { "positive" } else { "finite" };
                return Err(self.err(v.span(), format!("`{key}` holds {x}; every value must be {want}"), None));
            }
            Ok(v.get_ref().iter().map(|&x| x as f32).collect())
        };
        let spec = DiffusionSpec {
            history,
            chunk,
            execute,
            train_steps,
            sampling_steps,
            schedule,
            prediction,
            action_scale: vector(&d.action_scale, "action_scale", true)?,
            action_offset: vector(&d.action_offset, "action_offset", false)?,
        };
        let want_in = spec.input_size(obs_size);
        let declared: usize = b.input_shape.get_ref().iter().product();
        if declared != want_in {
            return Err(self.err(
                b.input_shape.span(),
                format!(
                    "input_shape {:?} has {declared} values; a diffusion denoiser takes history ({history}) x the inputs ({obs_size}) + chunk ({chunk}) x command_size ({}) + 1 timestep = {want_in}",
                    b.input_shape.get_ref(),
                    b.command_size
                ),
                Some(format!("use input_shape = [{want_in}]")),
            ));
        }
        let out: usize = b.output_shape.get_ref().iter().product();
        if out != spec.output_size() {
            return Err(self.err(
                b.output_shape.span(),
                format!(
                    "output_shape {:?} has {out} values; a diffusion denoiser outputs, per chunk step, command_size ({}) noise values and a done probability",
                    b.output_shape.get_ref(),
                    b.command_size
                ),
                Some(format!("use output_shape = [{chunk}, {}]", b.command_size + 1)),
            ));
        }
        Ok(spec)
    }
}

/// What a diffusion policy's entry holds, for error hints.
const DIFFUSION_KEYS: &str = "a diffusion policy declares history, chunk, train_steps, command_size, action_scale and action_offset \
(execute, sampling_steps, schedule and prediction have defaults)";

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
        let mut origins = BTreeMap::new();
        let mut fields = BTreeMap::new();
        for (name, spec) in &raw.fields {
            cx.dtype(&spec.dtype)?;
            if spec.shape.is_empty() || spec.shape.contains(&0) {
                return Err(cx.err(name.span(), format!("field `{}` needs a non-empty shape without zeros", name.get_ref()), None));
            }
            fields.insert(name.get_ref().clone(), spec.shape.iter().product());
            origins.insert(Entry::Field(name.get_ref().clone()), cx.at(name.span()));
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
            origins.insert(Entry::Predicate(name.clone()), cx.at(p.name.span()));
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
            origins.insert(Entry::Behavior(name.clone()), cx.at(b.name.span()));
            let model = cx.model_file(&b.model)?;
            cx.dtype(&b.dtype)?;
            let arity = vocab.domain.actions[aid.index()].arity as usize;
            let done_threshold = b.done_threshold.as_ref().map_or(0.5, |t| *t.get_ref() as f32);
            let diffusion = match b.kind.as_ref().map(|k| (k.get_ref().as_str(), k.span())) {
                Some(("diffusion", _)) => true,
                None | Some(("direct", _)) => false,
                Some((other, span)) => {
                    return Err(cx.err(
                        span,
                        format!("unknown policy kind `{other}`"),
                        Some("a policy is `direct` (observation in, action out) or `diffusion`".into()),
                    ))
                }
            };
            if diffusion {
                let (inputs, obs_size) = cx.input_fields(&b.inputs, &fields, arity)?;
                let spec = cx.diffusion(b, obs_size, &name)?;
                let input_size = spec.input_size(obs_size);
                behaviors.insert(name, PolicyArtifact { model, inputs, input_size, command_size: b.command_size, done_threshold, diffusion: Some(spec) });
                continue;
            }
            if let Some((key, span)) = b.first_span() {
                return Err(cx.err(span, format!("`{key}` is only for kind = \"diffusion\" (behavior `{name}`)"), None));
            }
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
            behaviors.insert(name, PolicyArtifact { model, inputs, input_size, command_size: b.command_size, done_threshold, diffusion: None });
        }
        let domain = raw.domain.as_ref().map(|d| cx.file(d, "domain")).transpose()?;
        Ok(Manifest { path: path.to_path_buf(), domain, fields, predicates, behaviors, origins })
    }
}
