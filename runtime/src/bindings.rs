//! Perception and policies bound through a [`Manifest`]: classifier
//! artifacts decide atoms, policy artifacts drive behaviors. The model
//! format is behind [`ModelLoader`] (TorchScript with the `torch` feature,
//! see `torch`), so the binding logic is the same for every backend.

use crate::diffusion::{DiffusionRunner, DiffusionSpec};
use crate::manifest::{instantiate, Binding, Classifier, Manifest, PolicyArtifact};
use crate::planning::fluent_predicates;
use crate::Vocabulary;
use crate::{Action, AtomReading, BehaviorCall, ComponentError, Observation, Perception, Policies, Policy, PolicyStep, RuntimeError};
use bladec_planner::task::AtomKey;
use std::cell::RefCell;
use std::collections::{BTreeMap, VecDeque};
use std::path::Path;
use std::rc::Rc;

/// A loaded model: a flat `f32` input of `shape` to a flat output.
pub trait Model {
    fn forward(&mut self, input: &[f32], shape: &[usize]) -> Result<Vec<f32>, RuntimeError>;
}

/// Loads model files of one format.
pub trait ModelLoader {
    fn load(&mut self, path: &Path) -> Result<Box<dyn Model>, RuntimeError>;
}

/// Loads `path` and checks, with one forward pass on zeros, that the model
/// maps `input_size` values to `output_size` (the manifest's shapes); a
/// classifier (`batched`) must also map a batch of two inputs to two outputs.
fn load_checked(
    loader: &mut dyn ModelLoader,
    path: &Path,
    input_size: usize,
    output_size: usize,
    batched: bool,
    what: &str,
    manifest: &Manifest,
) -> Result<Box<dyn Model>, RuntimeError> {
    let mut m = loader.load(path)?;
    let y = m.forward(&vec![0.0; input_size], &[1, input_size]).map_err(|e| {
        RuntimeError::Artifact(format!("{}: {what}: {} does not accept input_shape [{input_size}]: {e}", manifest.path.display(), path.display()))
    })?;
    if y.len() != output_size {
        return Err(RuntimeError::Artifact(format!(
            "{}: {what}: {} outputs {} values, the manifest declares {output_size}",
            manifest.path.display(),
            path.display(),
            y.len()
        )));
    }
    if batched {
        let y = m.forward(&vec![0.0; 2 * input_size], &[2, input_size]).map_err(|e| {
            RuntimeError::Artifact(format!("{}: {what}: {} does not accept a batch [2, {input_size}]: {e}", manifest.path.display(), path.display()))
        })?;
        if y.len() != 2 * output_size {
            return Err(RuntimeError::Artifact(format!(
                "{}: {what}: {} maps a batch of 2 inputs to {} values; a classifier maps [B, {input_size}] to B probabilities",
                manifest.path.display(),
                path.display(),
                y.len()
            )));
        }
    }
    Ok(m)
}

/// The concatenated, flattened input fields for these arguments, appended
/// to `out`; `false` (and `out` unchanged) when the observation lacks one
/// of them (the atom is then unknown).
fn gather(obs: &Observation, templates: &[String], args: &[String], manifest: &Manifest, out: &mut Vec<f32>) -> Result<bool, RuntimeError> {
    let mark = out.len();
    for t in templates {
        let name = instantiate(t, args);
        let Some(tensor) = obs.features.get(&name) else {
            out.truncate(mark);
            return Ok(false);
        };
        let expected = manifest.fields.get(t).copied().unwrap_or(tensor.data.len());
        if tensor.data.len() != expected {
            return Err(RuntimeError::Artifact(format!(
                "observation field `{name}` has {} values; {} declares {expected} for `{t}`",
                tensor.data.len(),
                manifest.path.display()
            )));
        }
        out.extend_from_slice(&tensor.data);
    }
    Ok(true)
}

/// One classifier and the ground atoms it decides.
struct Group {
    classifier: Classifier,
    model: usize,
    /// Each atom with its argument names.
    atoms: Vec<(AtomKey, Vec<String>)>,
}

/// Classifier-based perception: per predicate, the atoms whose inputs the
/// observation has go through their classifier in one batch. Predicates
/// bound to `sensor`, and fluent predicates the manifest does not bind,
/// pass the observation's own atom readings through; `geometry` ones are
/// left to the executor's `GeometryOracle`.
pub struct ManifestPerception {
    manifest: Manifest,
    groups: Vec<Group>,
    models: Vec<Box<dyn Model>>,
    sensors: Vec<bool>,
}

impl std::fmt::Debug for ManifestPerception {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ManifestPerception").field("atoms", &self.groups.iter().map(|g| g.atoms.len()).sum::<usize>()).finish()
    }
}

/// Whether object `o` is of one of `kinds` (satisfies every static unary
/// predicate of one of them in the problem); no kinds: any object.
fn in_scope(vocab: &Vocabulary, o: bladec_compiler::ir::ObjectId, kinds: &[Vec<String>]) -> bool {
    let has = |t: &String| vocab.predicate(t).is_some_and(|p| vocab.problem.init.iter().any(|a| a.predicate == p && a.args.as_slice() == [o]));
    kinds.is_empty() || kinds.iter().any(|k| k.iter().all(has))
}

impl ManifestPerception {
    pub fn new(manifest: Manifest, vocab: &Vocabulary, loader: &mut dyn ModelLoader) -> Result<Self, RuntimeError> {
        let fluent = fluent_predicates(vocab);
        let mut models = Vec::new();
        let mut index: BTreeMap<std::path::PathBuf, usize> = BTreeMap::new();
        let mut groups = Vec::new();
        let mut sensors = fluent.clone();
        for (name, binding) in &manifest.predicates {
            let Some(p) = vocab.predicate(name) else { continue };
            match binding {
                Binding::Model(c) if fluent[p.index()] => {
                    sensors[p.index()] = false;
                    let i = match index.get(&c.model) {
                        Some(&i) => i,
                        None => {
                            models.push(load_checked(loader, &c.model, c.input_size, 1, true, &format!("predicate `{name}`"), &manifest)?);
                            index.insert(c.model.clone(), models.len() - 1);
                            models.len() - 1
                        }
                    };
                    let atoms = vocab
                        .atoms_of(p)
                        .into_iter()
                        .filter(|atom| c.scope.is_empty() || atom.args.iter().zip(&c.scope).all(|(&o, kinds)| in_scope(vocab, o, kinds)))
                        .filter(|atom| !c.distinct || atom.args.iter().enumerate().all(|(i, o)| !atom.args[..i].contains(o)))
                        .map(|atom| {
                            let args = atom.args.iter().map(|&o| vocab.object_name(o)).collect();
                            (atom, args)
                        })
                        .collect();
                    groups.push(Group { classifier: c.clone(), model: i, atoms });
                }
                Binding::Geometry => sensors[p.index()] = false,
                _ => {}
            }
        }
        Ok(ManifestPerception { manifest, groups, models, sensors })
    }
}

impl Perception for ManifestPerception {
    fn perceive(&mut self, observation: &Observation, vocab: &Vocabulary) -> Result<Vec<AtomReading>, ComponentError> {
        let mut out: Vec<AtomReading> = observation.atoms.iter().filter(|r| self.sensors[r.atom.predicate.index()]).cloned().collect();
        let mut input = Vec::new();
        for g in &self.groups {
            let c = &g.classifier;
            input.clear();
            let mut asked = Vec::new();
            for (atom, args) in &g.atoms {
                if gather(observation, &c.inputs, args, &self.manifest, &mut input)? {
                    asked.push(atom);
                }
            }
            if asked.is_empty() {
                continue;
            }
            let y = self.models[g.model].forward(&input, &[asked.len(), c.input_size])?;
            if y.len() != asked.len() {
                return Err(RuntimeError::Artifact(format!(
                    "classifier {} returned {} values for a batch of {} atoms; it must return one probability per input",
                    c.model.display(),
                    y.len(),
                    asked.len()
                ))
                .into());
            }
            for (atom, &p) in asked.into_iter().zip(&y) {
                if !p.is_finite() {
                    return Err(RuntimeError::Artifact(format!(
                        "classifier {} returned {p} for {}; a probability must be a number in [0, 1]",
                        c.model.display(),
                        vocab.atom_text(atom)
                    ))
                    .into());
                }
                let value = p >= c.threshold;
                out.push(AtomReading { atom: atom.clone(), value, confidence: if value { p } else { 1.0 - p } });
            }
        }
        Ok(out)
    }
}

/// How many recent observations policies keep for the next behavior's
/// history (the longest history a policy of the manifest sees, less the
/// current observation, and at least one).
fn history_kept(manifest: &Manifest) -> usize {
    manifest.behaviors.values().filter_map(|b| b.diffusion.as_ref()).map(|d| d.history.saturating_sub(1)).max().unwrap_or(0).max(1)
}

/// The observations policies were given most recently, newest last: where
/// a diffusion policy that starts takes its history from (the paper trains
/// its policies on history drawn from before the skill starts).
#[derive(Debug, Default)]
struct Recent {
    keep: usize,
    observations: VecDeque<Observation>,
}

impl Recent {
    fn record(&mut self, obs: &Observation) {
        // Features only: the atom readings are perception's, not a policy's.
        self.observations.push_back(Observation { frame: obs.frame, features: obs.features.clone(), atoms: Vec::new() });
        while self.observations.len() > self.keep {
            self.observations.pop_front();
        }
    }
}

/// Policies from the manifest's behavior artifacts. A behavior the manifest
/// does not bind goes to the fallback policies when there are any (the
/// simulator's scripted controllers), so learned and scripted behaviors mix
/// in one episode; every policy's observations feed the history the next
/// diffusion policy starts from.
pub struct ManifestPolicies {
    manifest: Manifest,
    models: BTreeMap<String, Rc<RefCell<Box<dyn Model>>>>,
    fallback: Option<Box<dyn Policies>>,
    seed: u64,
    started: u64,
    recent: Rc<RefCell<Recent>>,
}

impl std::fmt::Debug for ManifestPolicies {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ManifestPolicies").field("behaviors", &self.models.keys().collect::<Vec<_>>()).field("fallback", &self.fallback.is_some()).finish()
    }
}

impl ManifestPolicies {
    pub fn new(manifest: Manifest, loader: &mut dyn ModelLoader) -> Result<Self, RuntimeError> {
        let mut models = BTreeMap::new();
        for (name, a) in &manifest.behaviors {
            let m = load_checked(loader, &a.model, a.input_size, a.output_size(), false, &format!("behavior `{name}`"), &manifest)?;
            models.insert(name.clone(), Rc::new(RefCell::new(m)));
        }
        let recent = Rc::new(RefCell::new(Recent { keep: history_kept(&manifest), observations: VecDeque::new() }));
        Ok(ManifestPolicies { manifest, models, fallback: None, seed: 0, started: 0, recent })
    }

    /// Seeds the noise diffusion policies sample from (each behavior call
    /// gets its own stream, derived from this seed and the call's number).
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// Behaviors the manifest does not bind start from `fallback`.
    pub fn with_fallback(mut self, fallback: Box<dyn Policies>) -> Self {
        self.fallback = Some(fallback);
        self
    }

    /// Whether the manifest binds a policy to this behavior (lowercase name).
    pub fn binds(&self, behavior: &str) -> bool {
        self.models.contains_key(behavior)
    }
}

struct ArtifactPolicy {
    call: BehaviorCall,
    args: Vec<String>,
    spec: PolicyArtifact,
    manifest: Manifest,
    model: Rc<RefCell<Box<dyn Model>>>,
    recent: Rc<RefCell<Recent>>,
    /// A diffusion policy's sampler, made at its first step (from the
    /// history before it); `seed` seeds its noise.
    runner: Option<DiffusionRunner>,
    seed: u64,
}

impl ArtifactPolicy {
    fn inputs(&self, obs: &Observation) -> Result<Vec<f32>, RuntimeError> {
        let mut input = Vec::new();
        if gather(obs, &self.spec.inputs, &self.args, &self.manifest, &mut input)? {
            return Ok(input);
        }
        let missing: Vec<String> = self.spec.inputs.iter().map(|t| instantiate(t, &self.args)).filter(|n| !obs.features.contains_key(n)).collect();
        Err(RuntimeError::Artifact(format!("the observation lacks {} (inputs of the policy {})", missing.join(", "), self.spec.model.display())))
    }

    fn act_diffusion(&mut self, spec: DiffusionSpec, obs: &Observation) -> Result<PolicyStep, RuntimeError> {
        let input = self.inputs(obs)?;
        if self.runner.is_none() {
            let before = {
                let recent = self.recent.borrow();
                let skip = recent.observations.len().saturating_sub(spec.history.saturating_sub(1));
                let mut before = Vec::new();
                for o in recent.observations.iter().skip(skip) {
                    let mut v = Vec::new();
                    if gather(o, &self.spec.inputs, &self.args, &self.manifest, &mut v)? {
                        before.push(v);
                    }
                }
                before
            };
            self.runner = Some(DiffusionRunner::new(spec, self.seed, before));
        }
        let model = self.model.clone();
        let size = self.spec.input_size;
        let mut denoise = |x: &[f32]| model.borrow_mut().forward(x, &[1, size]);
        let runner = self.runner.as_mut().ok_or_else(|| RuntimeError::State("no diffusion sampler".into()))?;
        let step = runner.step(input, &mut denoise)?;
        Ok(PolicyStep { action: Action::Command(step.command), done: step.done >= self.spec.done_threshold })
    }
}

impl Policy for ArtifactPolicy {
    fn act(&mut self, observation: &Observation) -> Result<PolicyStep, ComponentError> {
        let step = match self.spec.diffusion.clone() {
            Some(spec) => self.act_diffusion(spec, observation)?,
            None => {
                let input = self.inputs(observation)?;
                let y = self.model.borrow_mut().forward(&input, &[1, self.spec.input_size])?;
                if y.len() != self.spec.command_size + 1 {
                    return Err(RuntimeError::Artifact(format!(
                        "policy {} returned {} values, expected {}",
                        self.spec.model.display(),
                        y.len(),
                        self.spec.command_size + 1
                    ))
                    .into());
                }
                let done = y[self.spec.command_size] >= self.spec.done_threshold;
                // A policy without command values acts at the symbolic level.
                let action =
                    if self.spec.command_size == 0 { Action::Behavior(self.call.clone()) } else { Action::Command(y[..self.spec.command_size].to_vec()) };
                PolicyStep { action, done }
            }
        };
        self.recent.borrow_mut().record(observation);
        Ok(step)
    }
}

/// A fallback policy whose observations are recorded for the history.
struct Recorded {
    inner: Box<dyn Policy>,
    recent: Rc<RefCell<Recent>>,
}

impl Policy for Recorded {
    fn act(&mut self, observation: &Observation) -> Result<PolicyStep, ComponentError> {
        let step = self.inner.act(observation)?;
        self.recent.borrow_mut().record(observation);
        Ok(step)
    }
}

impl Policies for ManifestPolicies {
    fn start(&mut self, call: &BehaviorCall, vocab: &Vocabulary) -> Result<Box<dyn Policy>, ComponentError> {
        let name = vocab.action_name(call.action);
        let (Some(spec), Some(model)) = (self.manifest.behaviors.get(&name), self.models.get(&name)) else {
            if let Some(fallback) = self.fallback.as_mut() {
                return Ok(Box::new(Recorded { inner: fallback.start(call, vocab)?, recent: self.recent.clone() }));
            }
            return Err(RuntimeError::Artifact(format!("behavior `{name}` has no policy artifact in {}", self.manifest.path.display())).into());
        };
        self.started += 1;
        let seed = self.seed ^ self.started.wrapping_mul(0x9E37_79B9_7F4A_7C15);
        Ok(Box::new(ArtifactPolicy {
            call: call.clone(),
            args: call.args.iter().map(|&o| vocab.object_name(o)).collect(),
            spec: spec.clone(),
            manifest: self.manifest.clone(),
            model: model.clone(),
            recent: self.recent.clone(),
            runner: None,
            seed,
        }))
    }
}
