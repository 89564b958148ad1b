//! Perception and policies bound through a [`Manifest`]: classifier
//! artifacts decide atoms, policy artifacts drive behaviors. The model
//! format is behind [`ModelLoader`] (TorchScript with the `torch` feature,
//! see `torch`), so the binding logic is the same for every backend.

use crate::manifest::{instantiate, Binding, Classifier, Manifest, PolicyArtifact};
use crate::planning::fluent_predicates;
use crate::Vocabulary;
use crate::{Action, AtomReading, BehaviorCall, ComponentError, Observation, Perception, Policies, Policy, PolicyStep, RuntimeError};
use bladec_planner::task::AtomKey;
use std::collections::BTreeMap;
use std::path::Path;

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

/// Policies from the manifest's behavior artifacts.
pub struct ManifestPolicies {
    manifest: Manifest,
    models: BTreeMap<String, std::rc::Rc<std::cell::RefCell<Box<dyn Model>>>>,
}

impl std::fmt::Debug for ManifestPolicies {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ManifestPolicies").field("behaviors", &self.models.keys().collect::<Vec<_>>()).finish()
    }
}

impl ManifestPolicies {
    pub fn new(manifest: Manifest, loader: &mut dyn ModelLoader) -> Result<Self, RuntimeError> {
        let mut models = BTreeMap::new();
        for (name, a) in &manifest.behaviors {
            let m = load_checked(loader, &a.model, a.input_size, a.command_size + 1, false, &format!("behavior `{name}`"), &manifest)?;
            models.insert(name.clone(), std::rc::Rc::new(std::cell::RefCell::new(m)));
        }
        Ok(ManifestPolicies { manifest, models })
    }
}

struct ArtifactPolicy {
    call: BehaviorCall,
    args: Vec<String>,
    spec: PolicyArtifact,
    manifest: Manifest,
    model: std::rc::Rc<std::cell::RefCell<Box<dyn Model>>>,
}

impl Policy for ArtifactPolicy {
    fn act(&mut self, observation: &Observation) -> Result<PolicyStep, ComponentError> {
        let mut input = Vec::new();
        if !gather(observation, &self.spec.inputs, &self.args, &self.manifest, &mut input)? {
            return Err(RuntimeError::Artifact(format!("the observation lacks an input of the policy {}", self.spec.model.display())).into());
        }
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
        let action = if self.spec.command_size == 0 { Action::Behavior(self.call.clone()) } else { Action::Command(y[..self.spec.command_size].to_vec()) };
        Ok(PolicyStep { action, done })
    }
}

impl Policies for ManifestPolicies {
    fn start(&mut self, call: &BehaviorCall, vocab: &Vocabulary) -> Result<Box<dyn Policy>, ComponentError> {
        let name = vocab.action_name(call.action);
        let (Some(spec), Some(model)) = (self.manifest.behaviors.get(&name), self.models.get(&name)) else {
            return Err(RuntimeError::Artifact(format!("behavior `{name}` has no policy artifact in {}", self.manifest.path.display())).into());
        };
        Ok(Box::new(ArtifactPolicy {
            call: call.clone(),
            args: call.args.iter().map(|&o| vocab.object_name(o)).collect(),
            spec: spec.clone(),
            manifest: self.manifest.clone(),
            model: model.clone(),
        }))
    }
}
