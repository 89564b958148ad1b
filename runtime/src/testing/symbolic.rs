//! The symbolic test environment: a ground-truth set of atoms that
//! behaviors change by their effects, with injectable, seeded faults, so
//! the executor can be tested without physics.
//!
//! Physical semantics of hidden objects (an object is *tracked* when a
//! behavior's precondition mentions one of its visibility atoms, or an
//! initial state makes one true; it is *hidden* when such an atom is false
//! in the truth):
//! - a behavior's precondition literals about hidden objects are not
//!   checked (they describe the robot's knowledge, not the world: "find
//!   the kettle" needs the robot not to know where it is);
//! - effects never add atoms about hidden objects (no teleporting): an
//!   optimistic "the kettle is in the left cabinet" is not made true;
//! - a visibility atom of a hidden object is added only when every other
//!   atom the same behavior adds about that object already holds (the
//!   guess was right) — so opening the right door reveals the kettle only
//!   if it is in the right cabinet.
//!
//! Observations report every atom of the world except those about hidden
//! objects (their visibility atoms are always reported).
//!
//! Faults ([`FaultKind`]), each with probability `rate`: `Fail`, a
//! behavior has no effect; `Perturb`, after a behavior another behavior
//! applicable in the truth happens (a person acting); `Flip`, one reported
//! atom of an observation is inverted. [`ScriptedEvent`]s change the truth
//! after the n-th run of a named behavior (the paper's perturbations).

use crate::behavior::{all_hold, set_atom, AtomSet, GroundBehavior, Lit};
use crate::vocab::Vocabulary;
use crate::{Action, AtomReading, BehaviorCall, ComponentError, Environment, Observation, Perception, Policies, Policy, PolicyStep, RuntimeError, Tensor};
use bladec_compiler::ir::{ActionId, ObjectId, PredId};
use bladec_planner::rng::SplitMix64;
use bladec_planner::task::AtomKey;
use bladec_planner::{ground, GroundOptions};
use std::collections::{BTreeMap, BTreeSet, HashMap};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FaultKind {
    None,
    Fail,
    Perturb,
    Flip,
}

impl FaultKind {
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "none" => FaultKind::None,
            "fail" => FaultKind::Fail,
            "perturb" => FaultKind::Perturb,
            "flip" => FaultKind::Flip,
            _ => return None,
        })
    }

    pub fn name(self) -> &'static str {
        match self {
            FaultKind::None => "none",
            FaultKind::Fail => "fail",
            FaultKind::Perturb => "perturb",
            FaultKind::Flip => "flip",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Faults {
    pub kind: FaultKind,
    pub rate: f64,
}

impl Faults {
    pub const NONE: Faults = Faults { kind: FaultKind::None, rate: 0.0 };
}

/// After the `occurrence`-th run (1-based) of behavior `after`, the truth
/// changes: `del` atoms become false, then `add` atoms true.
#[derive(Clone, Debug, PartialEq)]
pub struct ScriptedEvent {
    pub after: ActionId,
    pub occurrence: usize,
    pub add: Vec<AtomKey>,
    pub del: Vec<AtomKey>,
}

impl ScriptedEvent {
    /// Parses `BEHAVIOR[#N]: -(atom) +(atom) ...` (N defaults to 1), e.g.
    /// `open-drawer: -(is-drawer-open drawer) -(is-visible teabag)`.
    pub fn parse(text: &str, vocab: &Vocabulary) -> Result<Self, String> {
        let (head, edits) = text.split_once(':').ok_or_else(|| format!("`{text}`: expected `BEHAVIOR[#N]: -(atom) +(atom) ...`"))?;
        let (name, occurrence) = match head.trim().split_once('#') {
            Some((n, k)) => (
                n.trim(),
                k.trim().parse::<usize>().ok().filter(|&k| k > 0).ok_or_else(|| format!("`{head}`: the occurrence after `#` must be a positive number"))?,
            ),
            None => (head.trim(), 1),
        };
        let after = vocab.domain.action_by_name(name).ok_or_else(|| {
            let names = vocab.domain.actions.iter().map(|a| vocab.domain.name_of(a.name));
            format!("`{name}` is not a behavior of the domain{}", crate::vocab::did_you_mean(name, names))
        })?;
        let (mut add, mut del) = (Vec::new(), Vec::new());
        let mut rest = edits.trim();
        while !rest.is_empty() {
            let sign = rest.chars().next().unwrap_or(' ');
            if sign != '+' && sign != '-' {
                return Err(format!("`{rest}`: each edit starts with `+` (becomes true) or `-` (becomes false)"));
            }
            let body = &rest[1..];
            let end = body.find(')').ok_or_else(|| format!("`{rest}`: unclosed atom"))?;
            let atom = vocab.parse_atom(&body[..=end])?;
            if sign == '+' {
                add.push(atom)
            } else {
                del.push(atom)
            }
            rest = body[end + 1..].trim_start();
        }
        if add.is_empty() && del.is_empty() {
            return Err(format!("`{text}`: no edits"));
        }
        Ok(ScriptedEvent { after, occurrence, add, del })
    }
}

pub struct SymbolicEnv {
    truth: AtomSet,
    behaviors: HashMap<BehaviorCall, Vec<GroundBehavior>>,
    calls: Vec<BehaviorCall>,
    world_atoms: BTreeSet<AtomKey>,
    /// (visibility predicate, object) pairs whose value matters.
    tracked: BTreeSet<(PredId, ObjectId)>,
    faults: Faults,
    rng: SplitMix64,
    events: Vec<ScriptedEvent>,
    runs: HashMap<ActionId, usize>,
    frame: u64,
    features: bool,
    /// What the environment did beyond the plain effects (faults, events).
    pub log: Vec<String>,
}

impl std::fmt::Debug for SymbolicEnv {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SymbolicEnv").field("frame", &self.frame).field("faults", &self.faults).finish()
    }
}

impl SymbolicEnv {
    /// A world whose true initial state is `truth`. Behaviors are grounded
    /// from the truth together with the problem's initial state, so every
    /// behavior the executor can plan from its belief exists here.
    pub fn new(vocab: &Vocabulary, truth: AtomSet, faults: Faults, seed: u64) -> Result<Self, RuntimeError> {
        let mut union = truth.clone();
        union.extend(vocab.initial_atoms());
        let g = ground(&vocab.domain, &vocab.problem_with_init(&union), &GroundOptions::default())
            .map_err(|e| RuntimeError::Grounding(format!("cannot ground the world: {}", e.message)))?;
        let mut behaviors: HashMap<BehaviorCall, Vec<GroundBehavior>> = HashMap::new();
        for i in 0..g.task.ops.len() {
            if let Some(b) = GroundBehavior::from_task(&g.task, bladec_planner::OpId(i as u32)) {
                behaviors.entry(b.call.clone()).or_default().push(b);
            }
        }
        let mut calls: Vec<BehaviorCall> = behaviors.keys().cloned().collect();
        calls.sort_by(|a, b| (a.action, &a.args).cmp(&(b.action, &b.args)));
        let mut world_atoms: BTreeSet<AtomKey> = g.task.facts.iter().filter(|f| !f.negated).filter_map(|f| f.atom.clone()).collect();
        world_atoms.extend(union.iter().cloned());
        // Visibility matters for an object when a behavior asks about it
        // (or the initial states state it); other objects are always seen.
        let vis = vocab.visibility_predicates();
        let mut tracked = BTreeSet::new();
        let mut track = |a: &AtomKey| {
            if vis.contains(&a.predicate) {
                tracked.insert((a.predicate, a.args[0]));
            }
        };
        for b in behaviors.values().flatten() {
            b.pre.iter().for_each(|(a, _)| track(a));
            b.higher.iter().flat_map(|(_, d)| d.iter().flatten()).for_each(|(a, _)| track(a));
        }
        union.iter().for_each(&mut track);
        Ok(SymbolicEnv {
            truth,
            behaviors,
            calls,
            world_atoms,
            tracked,
            faults,
            rng: SplitMix64::new(seed),
            events: Vec::new(),
            runs: HashMap::new(),
            frame: 0,
            features: false,
            log: Vec::new(),
        })
    }

    /// Scripts `events`. An edit of an atom that no behavior reads or
    /// changes and that no initial state holds is refused: nothing would
    /// ever observe it, so the event would silently do nothing.
    pub fn with_events(mut self, events: Vec<ScriptedEvent>, vocab: &Vocabulary) -> Result<Self, RuntimeError> {
        for e in &events {
            if let Some(a) = e.add.iter().chain(&e.del).find(|a| !self.world_atoms.contains(*a)) {
                return Err(RuntimeError::Invalid(format!(
                    "the event after `{}` edits {}, which no behavior's precondition or effect, goal or initial state mentions: the edit could never be observed",
                    vocab.action_name(e.after),
                    vocab.atom_text(a)
                )));
            }
        }
        self.events = events;
        Ok(self)
    }

    /// Also report features a learned perception can read: per world atom
    /// a field `truth PRED ARG...` of shape `[2]` (value, observable; an
    /// unobservable atom reads `[0.5, 0]`), and `frame` (`[frame index]`).
    pub fn with_features(mut self) -> Self {
        self.features = true;
        self
    }

    pub fn atom_order(&self) -> Vec<AtomKey> {
        self.world_atoms.iter().cloned().collect()
    }

    pub fn truth(&self) -> &AtomSet {
        &self.truth
    }

    fn hidden(&self) -> BTreeSet<ObjectId> {
        self.tracked.iter().filter(|(p, o)| !self.truth.contains(&AtomKey::new(*p, vec![*o]))).map(|&(_, o)| o).collect()
    }

    fn is_visibility(&self, a: &AtomKey) -> bool {
        a.args.len() == 1 && self.tracked.contains(&(a.predicate, a.args[0]))
    }

    fn about_hidden(&self, a: &AtomKey, hidden: &BTreeSet<ObjectId>) -> bool {
        a.args.iter().any(|o| hidden.contains(o))
    }

    /// Holds physically: literals about hidden objects are not checked.
    fn physically_holds(&self, lits: &[Lit], hidden: &BTreeSet<ObjectId>) -> bool {
        lits.iter().all(|(a, p)| self.about_hidden(a, hidden) || self.truth.contains(a) == *p)
    }

    fn applicable(&self, b: &GroundBehavior, hidden: &BTreeSet<ObjectId>) -> bool {
        self.physically_holds(&b.pre, hidden) && b.higher.iter().all(|(_, dnf)| dnf.iter().any(|c| self.physically_holds(c, hidden)))
    }

    fn apply(&mut self, b: &GroundBehavior) {
        let hidden = self.hidden();
        let effects = b.effects_in(&self.truth);
        let mut next = self.truth.clone();
        for (a, value) in &effects {
            if self.is_visibility(a) && *value && hidden.contains(&a.args[0]) {
                let o = a.args[0];
                let claims_hold =
                    effects.iter().filter(|(x, v)| *v && x != a && !self.is_visibility(x) && x.args.contains(&o)).all(|(x, _)| self.truth.contains(x));
                if claims_hold {
                    next.insert(a.clone());
                }
            } else if *value && self.about_hidden(a, &hidden) && !self.is_visibility(a) {
                // No teleporting hidden objects.
            } else {
                set_atom(&mut next, a.clone(), *value);
            }
        }
        self.truth = next;
    }

    fn run_behavior(&mut self, call: &BehaviorCall, vocab: &Vocabulary) {
        let text = call.text(vocab);
        if self.faults.kind == FaultKind::Fail && self.rng.chance(self.faults.rate) {
            self.log.push(format!("frame {}: fault fail: {text} had no effect", self.frame));
            return;
        }
        let hidden = self.hidden();
        let Some(options) = self.behaviors.get(call) else {
            self.log.push(format!("frame {}: {text} cannot happen in this world: no effect", self.frame));
            return;
        };
        match options.iter().find(|b| self.applicable(b, &hidden)).cloned() {
            Some(b) => self.apply(&b),
            None => self.log.push(format!("frame {}: {text} failed: its preconditions do not hold in the world", self.frame)),
        }
        let n = self.runs.entry(call.action).or_default();
        *n += 1;
        let n = *n;
        let due: Vec<ScriptedEvent> = self.events.iter().filter(|e| e.after == call.action && e.occurrence == n).cloned().collect();
        for e in due {
            for a in &e.del {
                self.truth.remove(a);
            }
            for a in &e.add {
                self.truth.insert(a.clone());
            }
            let mut parts: Vec<String> = e.del.iter().map(|a| format!("-{}", vocab.atom_text(a))).collect();
            parts.extend(e.add.iter().map(|a| format!("+{}", vocab.atom_text(a))));
            self.log.push(format!("frame {}: event after {text}: {}", self.frame, parts.join(" ")));
        }
    }

    fn perturb(&mut self, last: &BehaviorCall, vocab: &Vocabulary) {
        if self.faults.kind != FaultKind::Perturb || !self.rng.chance(self.faults.rate) {
            return;
        }
        let hidden = self.hidden();
        let candidates: Vec<GroundBehavior> = self
            .calls
            .iter()
            .filter(|c| *c != last)
            .filter_map(|c| self.behaviors[c].iter().find(|b| all_hold(&b.pre, &self.truth) && self.applicable(b, &hidden)).cloned())
            .collect();
        if candidates.is_empty() {
            return;
        }
        let b = candidates[self.rng.below(candidates.len())].clone();
        self.apply(&b);
        self.log.push(format!("frame {}: fault perturb: {} happened", self.frame, b.call.text(vocab)));
    }

    fn observation(&mut self, vocab: &Vocabulary) -> Observation {
        let hidden = self.hidden();
        let mut atoms: Vec<AtomReading> = self
            .world_atoms
            .iter()
            .filter(|a| self.is_visibility(a) || !self.about_hidden(a, &hidden))
            .map(|a| AtomReading { atom: a.clone(), value: self.truth.contains(a), confidence: 1.0 })
            .collect();
        if self.faults.kind == FaultKind::Flip && !atoms.is_empty() && self.rng.chance(self.faults.rate) {
            let i = self.rng.below(atoms.len());
            atoms[i].value = !atoms[i].value;
            self.log.push(format!("frame {}: fault flip: {} reported {}", self.frame, vocab.atom_text(&atoms[i].atom), atoms[i].value));
        }
        let mut features = BTreeMap::new();
        if self.features {
            for a in &self.world_atoms {
                let observable = self.is_visibility(a) || !self.about_hidden(a, &hidden);
                let value = if !observable {
                    0.5
                } else if self.truth.contains(a) {
                    1.0
                } else {
                    0.0
                };
                let text = vocab.atom_text(a);
                let name = format!("truth {}", &text[1..text.len() - 1]);
                features.insert(name, Tensor::vector(vec![value, if observable { 1.0 } else { 0.0 }]));
            }
            features.insert("frame".to_string(), Tensor::vector(vec![self.frame as f32]));
        }
        Observation { frame: self.frame, features, atoms }
    }
}

impl Environment for SymbolicEnv {
    fn observe(&mut self, vocab: &Vocabulary) -> Result<Observation, ComponentError> {
        Ok(self.observation(vocab))
    }

    fn step(&mut self, action: &Action, vocab: &Vocabulary) -> Result<Observation, ComponentError> {
        let Action::Behavior(call) = action else {
            return Err("the symbolic environment executes behaviors (Action::Behavior), not low-level commands".into());
        };
        self.frame += 1;
        self.run_behavior(call, vocab);
        self.perturb(call, vocab);
        Ok(self.observation(vocab))
    }
}

/// Perception that trusts the observation's atom readings (ground-truth
/// sensors, the symbolic environment).
#[derive(Clone, Debug, Default)]
pub struct ReadingsPerception;

impl Perception for ReadingsPerception {
    fn perceive(&mut self, observation: &Observation, _vocab: &Vocabulary) -> Result<Vec<AtomReading>, ComponentError> {
        Ok(observation.atoms.clone())
    }
}

/// Policies that execute each behavior as one symbolic action.
#[derive(Clone, Debug, Default)]
pub struct SymbolicPolicies;

struct OneStep(BehaviorCall);

impl Policy for OneStep {
    fn act(&mut self, _observation: &Observation) -> Result<PolicyStep, ComponentError> {
        Ok(PolicyStep { action: Action::Behavior(self.0.clone()), done: true })
    }
}

impl Policies for SymbolicPolicies {
    fn start(&mut self, call: &BehaviorCall, _vocab: &Vocabulary) -> Result<Box<dyn Policy>, ComponentError> {
        Ok(Box::new(OneStep(call.clone())))
    }
}
