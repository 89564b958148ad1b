//! The bi-level executor (the paper's Section 4.3): perceive -> belief ->
//! plan over level-1 preconditions -> check the first behavior's level >= 2
//! preconditions in the now, recursively planning for a failed one (bounded
//! depth) -> run the chosen behavior's policy until done or its step budget
//! -> perceive -> continue the plan if the world is as predicted, else
//! replan.
//!
//! Belief: a set of true atoms, the most likely state. Perception readings
//! overwrite it; atoms not read keep the value predicted by the behavior's
//! effects, except atoms about an object reported *not visible*, which keep
//! their value from before the behavior: an optimistic effect about a
//! hidden object (a "find" behavior assuming where the kettle is) is
//! withdrawn when the observation does not confirm it, and the executor
//! replans from what it saw.
//!
//! Stops, each reported distinctly: the goal holds; a proven dead end (no
//! plan exists from the belief); a budget (replans, low-level steps, wall
//! time, subplan depth, or the planner's own limits). With `confirm_stops`, the goal and
//! dead ends are confirmed by a second perception first, so one wrong
//! reading does not end an episode.
//!
//! Two ways to drive it. [`Executor::run`] runs a whole episode against an
//! [`Environment`]. [`Executor::start`] returns an [`Episode`] that the
//! caller steps with each new observation ([`Episode::step`] answers with a
//! [`Decision`]: an action to apply, a request for a fresh observation, or
//! the stop), so a robot stack keeps its own control loop, clock and
//! threads; `run` is exactly that loop over an `Environment`.

use crate::behavior::{dnf_holds, set_atom, AtomSet, GroundBehavior, Lit};
use crate::error::RuntimeError;
use crate::interfaces::{Action, Atom, AtomReading, Environment, GeometryOracle, Observation, Perception, Policies, Policy};
use crate::observer::Observer;
use crate::planning::{Goal, PlanStatus, Planner};
use crate::trace::{PlanRecord, Trace, TraceOutcome};
use crate::vocab::Vocabulary;
use bladec_demo::{DemoTrace, Segment};
use bladec_grammar::ast::PredicateKind;
use bladec_planner::Config;
use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Limits that end every run.
#[derive(Clone, Debug, PartialEq)]
pub struct Budgets {
    /// Planner calls for the task goal after the first.
    pub max_replans: u32,
    /// Low-level environment steps in the whole episode.
    pub max_steps: u64,
    /// Low-level steps one behavior's policy may take.
    pub max_behavior_steps: u64,
    /// Wall time of the episode.
    pub time: Duration,
    /// Nesting of level >= 2 subplans.
    pub max_depth: u32,
}

impl Default for Budgets {
    fn default() -> Self {
        Budgets { max_replans: 20, max_steps: 200, max_behavior_steps: 100, time: Duration::from_secs(30), max_depth: 3 }
    }
}

#[derive(Clone, Debug)]
pub struct ExecutorConfig {
    pub budgets: Budgets,
    pub planner: Config,
    /// Readings less confident than this are treated as unknown.
    pub min_confidence: f32,
    pub confirm_stops: bool,
}

impl Default for ExecutorConfig {
    fn default() -> Self {
        let mut planner = Config::default();
        planner.limits.time = Some(Duration::from_secs(5));
        ExecutorConfig { budgets: Budgets::default(), planner, min_confidence: 0.6, confirm_stops: true }
    }
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub enum BudgetKind {
    Replans,
    Steps,
    Time,
    /// Level >= 2 subplans nested deeper than `max_depth`.
    Depth(String),
    /// The planner gave up or hit its limits.
    Planner(String),
    /// The caller finished the episode before it stopped by itself.
    Interrupted,
}

/// Why a run ended.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Stop {
    Goal,
    DeadEnd(String),
    Budget(BudgetKind),
}

impl Stop {
    /// `goal`, `dead_end` or `budget`.
    pub fn category(&self) -> &'static str {
        match self {
            Stop::Goal => "goal",
            Stop::DeadEnd(_) => "dead_end",
            Stop::Budget(_) => "budget",
        }
    }

    pub fn detail(&self) -> String {
        match self {
            Stop::Goal => "the goal holds".into(),
            Stop::DeadEnd(why) => why.clone(),
            Stop::Budget(BudgetKind::Replans) => "replan budget exhausted".into(),
            Stop::Budget(BudgetKind::Steps) => "step budget exhausted".into(),
            Stop::Budget(BudgetKind::Time) => "time budget exhausted".into(),
            Stop::Budget(BudgetKind::Depth(why)) => why.clone(),
            Stop::Budget(BudgetKind::Planner(why)) => format!("planner: {why}"),
            Stop::Budget(BudgetKind::Interrupted) => "the caller ended the episode".into(),
        }
    }
}

/// What an episode produced.
#[derive(Clone, Debug)]
pub struct RunReport {
    pub stop: Stop,
    pub replans: u32,
    pub steps: u64,
    /// The final belief: the atoms the executor holds true.
    pub belief: AtomSet,
    pub trace: Trace,
}

/// The components that decide, which a robot stack provides: perception,
/// policies, optionally a geometry oracle for level-2 predicates and an
/// observer. Owned or borrowed (`&mut x` works wherever `x` does).
pub struct Parts<'p> {
    perception: Box<dyn Perception + 'p>,
    policies: Box<dyn Policies + 'p>,
    geometry: Option<Box<dyn GeometryOracle + 'p>>,
    observer: Option<Box<dyn Observer + 'p>>,
}

impl<'p> Parts<'p> {
    pub fn new(perception: impl Perception + 'p, policies: impl Policies + 'p) -> Self {
        Parts { perception: Box::new(perception), policies: Box::new(policies), geometry: None, observer: None }
    }

    /// Geometric predicates (`(:geometric-predicates ...)`) are asked of
    /// `geometry` first; what it cannot decide goes to perception.
    pub fn with_geometry(mut self, geometry: impl GeometryOracle + 'p) -> Self {
        self.geometry = Some(Box::new(geometry));
        self
    }

    pub fn with_observer(mut self, observer: impl Observer + 'p) -> Self {
        self.observer = Some(Box::new(observer));
        self
    }
}

impl std::fmt::Debug for Parts<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Parts").field("geometry", &self.geometry.is_some()).field("observer", &self.observer.is_some()).finish()
    }
}

/// Runs behaviors until a stop. Cheap to clone: clones share the
/// vocabulary and the planner's cached grounding, which episodes of the
/// same problem re-use while it stays sound.
#[derive(Clone)]
pub struct Executor {
    vocab: Arc<Vocabulary>,
    config: ExecutorConfig,
    planner: Arc<Mutex<Planner>>,
    /// Every ground atom of a geometric predicate (asked of the oracle).
    geometric_atoms: Arc<[Atom]>,
    visibility: Arc<[bladec_compiler::ir::PredId]>,
}

impl std::fmt::Debug for Executor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Executor").field("config", &self.config).finish()
    }
}

/// What the caller does next, as [`Episode::step`] decides.
#[derive(Clone, Debug, PartialEq)]
pub enum Decision {
    /// Apply this action, then step with the observation that follows it.
    Act(Action),
    /// Do not act; step again with a fresh observation (the executor
    /// confirms a stop by perceiving twice).
    Observe,
    /// The episode is over; [`Episode::finish`] gives its report.
    Stop(Stop),
}

impl Executor {
    pub fn new(vocab: impl Into<Arc<Vocabulary>>, config: ExecutorConfig) -> Self {
        let vocab = vocab.into();
        let planner = Planner::new(&vocab, config.planner.clone());
        let visibility = vocab.visibility_predicates().into();
        let geometric_atoms = (0..vocab.domain.predicates.len() as u32)
            .map(bladec_compiler::ir::PredId)
            .filter(|&p| vocab.kind(p) == PredicateKind::Geometric)
            .flat_map(|p| vocab.atoms_of(p))
            .collect();
        Executor { vocab, config, planner: Arc::new(Mutex::new(planner)), geometric_atoms, visibility }
    }

    pub fn vocabulary(&self) -> &Arc<Vocabulary> {
        &self.vocab
    }

    pub fn config(&self) -> &ExecutorConfig {
        &self.config
    }

    /// Planner statistics over every episode so far: (groundings, re-used groundings).
    pub fn grounding_stats(&self) -> (usize, usize) {
        let p = self.planner.lock().unwrap_or_else(|e| e.into_inner());
        (p.groundings, p.reuses)
    }

    /// Starts an episode named `id`; nothing is perceived until the first
    /// [`Episode::step`], which takes the first observation.
    pub fn start<'p>(&self, parts: Parts<'p>, id: &str) -> Episode<'p> {
        let initial = self.vocab.initial_atoms();
        Episode {
            exec: self.clone(),
            parts,
            id: id.to_string(),
            phase: Phase::Initial,
            started: Instant::now(),
            belief: initial,
            obs: Observation::default(),
            init_frame: 0,
            init_atoms: Vec::new(),
            plan: VecDeque::new(),
            expected: None,
            reason: "initial plan".into(),
            planned: false,
            goal_confirmed: false,
            dead_end_confirmed: false,
            plans: Vec::new(),
            segments: Vec::new(),
            replans: 0,
            steps: 0,
        }
    }

    /// Runs one whole episode against `environment`: the step loop of
    /// [`Executor::start`], observing and acting through it.
    pub fn run(&self, environment: &mut dyn Environment, parts: Parts<'_>, id: &str) -> Result<RunReport, RuntimeError> {
        let vocab = self.vocab.clone();
        let mut episode = self.start(parts, id);
        let mut obs = environment.observe(&vocab).map_err(RuntimeError::Environment)?;
        loop {
            match episode.step(obs)? {
                Decision::Act(action) => obs = environment.step(&action, &vocab).map_err(RuntimeError::Environment)?,
                Decision::Observe => obs = environment.observe(&vocab).map_err(RuntimeError::Environment)?,
                Decision::Stop(_) => return episode.finish(),
            }
        }
    }
}

/// The behavior whose policy is running.
struct Running {
    behavior: GroundBehavior,
    /// The level >= 2 precondition it works towards, for a subplan step.
    via: Option<String>,
    policy: Box<dyn Policy>,
    start_frame: u64,
    /// Actions taken so far.
    taken: u64,
    /// The last action was the policy's final one.
    done: bool,
}

enum Phase {
    /// Waiting for the first observation.
    Initial,
    /// A policy runs; the next observation is what its last action led to.
    Acting(Running),
    /// A stop is being confirmed; the next observation is a fresh look.
    Confirming,
    Stopped(Stop),
}

/// One episode, stepped by the caller with each observation.
pub struct Episode<'p> {
    exec: Executor,
    parts: Parts<'p>,
    id: String,
    phase: Phase,
    started: Instant,
    belief: AtomSet,
    obs: Observation,
    init_frame: u64,
    init_atoms: Vec<String>,
    plan: VecDeque<GroundBehavior>,
    /// The belief the last behavior's effects predicted.
    expected: Option<AtomSet>,
    /// Why the next plan is made.
    reason: String,
    planned: bool,
    goal_confirmed: bool,
    dead_end_confirmed: bool,
    plans: Vec<PlanRecord>,
    segments: Vec<Segment>,
    replans: u32,
    steps: u64,
}

impl std::fmt::Debug for Episode<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Episode").field("id", &self.id).field("steps", &self.steps).field("replans", &self.replans).finish()
    }
}

enum Chosen {
    Behavior(GroundBehavior, Option<String>),
    Stop(Stop),
}

impl<'p> Episode<'p> {
    /// The atoms the executor currently holds true.
    pub fn belief(&self) -> &AtomSet {
        &self.belief
    }

    /// The behavior whose policy is running, if any.
    pub fn current_behavior(&self) -> Option<&crate::interfaces::BehaviorCall> {
        match &self.phase {
            Phase::Acting(r) => Some(&r.behavior.call),
            _ => None,
        }
    }

    /// How many behaviors' policies have started so far (the running one
    /// included).
    pub fn behaviors_started(&self) -> usize {
        self.segments.len() + matches!(self.phase, Phase::Acting(_)) as usize
    }

    /// Whether the action just decided is the running policy's last: its
    /// behavior ends with the observation that follows it.
    pub fn behavior_done(&self) -> bool {
        matches!(&self.phase, Phase::Acting(r) if r.done)
    }

    /// Whether the episode has stopped.
    pub fn is_stopped(&self) -> bool {
        matches!(self.phase, Phase::Stopped(_))
    }

    /// Takes the observation that follows the last decision (the first
    /// observation after [`Executor::start`]; after [`Decision::Act`], the
    /// one the action led to; after [`Decision::Observe`], a fresh one)
    /// and decides what happens next.
    pub fn step(&mut self, observation: Observation) -> Result<Decision, RuntimeError> {
        match std::mem::replace(&mut self.phase, Phase::Confirming) {
            Phase::Initial => {
                let initial = self.belief.clone();
                self.belief = self.update(&observation, &initial, initial.clone())?;
                self.init_frame = observation.frame;
                self.obs = observation;
                self.init_atoms = self.belief.iter().map(|a| self.exec.vocab.atom_text(a)).collect();
                self.decide()
            }
            Phase::Acting(mut running) => {
                self.obs = observation;
                self.steps += 1;
                running.taken += 1;
                self.advance(running)
            }
            Phase::Confirming => {
                let prior = self.belief.clone();
                self.belief = self.update(&observation, &prior, prior.clone())?;
                self.obs = observation;
                self.decide()
            }
            Phase::Stopped(stop) => {
                self.phase = Phase::Stopped(stop);
                Err(RuntimeError::State(format!("episode `{}` has stopped; start a new one", self.id)))
            }
        }
    }

    /// The episode's report. Before the episode stopped by itself, it ends
    /// as [`BudgetKind::Interrupted`].
    pub fn finish(mut self) -> Result<RunReport, RuntimeError> {
        let stop = match std::mem::replace(&mut self.phase, Phase::Initial) {
            Phase::Stopped(stop) => stop,
            Phase::Acting(running) => {
                let segment = self.segment(&running, false)?;
                self.segments.push(segment);
                Stop::Budget(BudgetKind::Interrupted)
            }
            Phase::Initial | Phase::Confirming => Stop::Budget(BudgetKind::Interrupted),
        };
        let vocab = &self.exec.vocab;
        let objects: BTreeMap<String, String> = vocab
            .problem
            .objects
            .iter()
            .enumerate()
            .map(|(i, o)| {
                let ty =
                    o.types.first().map(|t| vocab.domain.name_of(vocab.domain.types[t.index()].name).to_ascii_lowercase()).unwrap_or_else(|| "object".into());
                (vocab.object_name(bladec_compiler::ir::ObjectId(i as u32)), ty)
            })
            .collect();
        let frames = self.frame(self.obs.frame)?.saturating_add(1);
        let behaviors = self.segments.len();
        let demo = DemoTrace { id: self.id.clone(), frames, objects: Some(objects), init: self.init_atoms, segments: self.segments, primitives: Vec::new() };
        let outcome = TraceOutcome { stop: stop.category().into(), detail: stop.detail(), replans: self.replans, steps: self.steps, behaviors };
        let trace = Trace { demo, plans: self.plans, faults: Vec::new(), outcome };
        Ok(RunReport { stop, replans: self.replans, steps: self.steps, belief: self.belief, trace })
    }

    /// `frame` counted from the episode's first observation, as traces count.
    fn frame(&self, frame: u64) -> Result<u32, RuntimeError> {
        u32::try_from(frame.saturating_sub(self.init_frame))
            .map_err(|_| RuntimeError::Invalid(format!("episode `{}` ran past 2^32 frames, more than a trace can count", self.id)))
    }

    fn stop(&mut self, stop: Stop) -> Result<Decision, RuntimeError> {
        if let Some(o) = self.parts.observer.as_mut() {
            o.stopped(&stop);
        }
        self.phase = Phase::Stopped(stop.clone());
        Ok(Decision::Stop(stop))
    }

    fn observe_again(&mut self) -> Result<Decision, RuntimeError> {
        self.phase = Phase::Confirming;
        Ok(Decision::Observe)
    }

    fn goal_holds(&self) -> bool {
        self.exec.vocab.goal_holds(&self.belief)
    }

    fn readings(&mut self, obs: &Observation) -> Result<Vec<AtomReading>, RuntimeError> {
        let vocab = &self.exec.vocab;
        let mut readings = self.parts.perception.perceive(obs, vocab).map_err(RuntimeError::Perception)?;
        if let Some(g) = self.parts.geometry.as_deref_mut() {
            for atom in self.exec.geometric_atoms.iter() {
                if let Some(value) = g.evaluate(atom, obs, vocab) {
                    readings.retain(|r| &r.atom != atom);
                    readings.push(AtomReading { atom: atom.clone(), value, confidence: 1.0 });
                }
            }
        }
        readings.retain(|r| r.confidence >= self.exec.config.min_confidence);
        Ok(readings)
    }

    /// The belief after observing `obs`, given the belief before acting and
    /// the one the acted behavior predicts.
    fn update(&mut self, obs: &Observation, prior: &AtomSet, mut predicted: AtomSet) -> Result<AtomSet, RuntimeError> {
        let readings = self.readings(obs)?;
        let visibility = &self.exec.visibility;
        let observed: BTreeSet<&Atom> = readings.iter().map(|r| &r.atom).collect();
        let hidden: BTreeSet<_> = readings.iter().filter(|r| !r.value && visibility.contains(&r.atom.predicate)).map(|r| r.atom.args[0]).collect();
        if !hidden.is_empty() {
            let changed: Vec<Atom> = predicted.symmetric_difference(prior).cloned().collect();
            for a in changed {
                if !observed.contains(&a) && !visibility.contains(&a.predicate) && a.args.iter().any(|o| hidden.contains(o)) {
                    let before = prior.contains(&a);
                    set_atom(&mut predicted, a, before);
                }
            }
        }
        for r in &readings {
            set_atom(&mut predicted, r.atom.clone(), r.value);
        }
        Ok(predicted)
    }

    fn plan(&mut self, goal: &Goal) -> Result<crate::planning::PlanResult, RuntimeError> {
        let mut planner = self.exec.planner.lock().unwrap_or_else(|e| e.into_inner());
        planner.plan(&self.exec.vocab, &self.belief, goal).map_err(|e| RuntimeError::Grounding(e.message))
    }

    fn record(&mut self, depth: u32, goal: String, reason: String, status: &PlanStatus, reused: bool) -> Result<(), RuntimeError> {
        let vocab = &self.exec.vocab;
        let (plan, status) = match status {
            PlanStatus::Solved(p) => (p.iter().map(|b| b.call.text(vocab)).collect(), "solved".to_string()),
            PlanStatus::Unsolvable => (vec![], "unsolvable".to_string()),
            PlanStatus::GaveUp(why) => (vec![], format!("gave up: {why}")),
        };
        let record =
            PlanRecord { frame: self.frame(self.obs.frame)?, before_segment: self.segments.len(), depth, goal, reason, plan, status, reused_grounding: reused };
        if let Some(o) = self.parts.observer.as_mut() {
            o.planned(&record);
        }
        self.plans.push(record);
        Ok(())
    }

    fn dnf_text(&self, dnf: &[Vec<Lit>]) -> String {
        let vocab = &self.exec.vocab;
        let conj = |c: &Vec<Lit>| {
            let parts: Vec<String> = c.iter().map(|(a, p)| vocab.literal_text(a, *p)).collect();
            if parts.len() == 1 {
                parts[0].clone()
            } else {
                format!("(and {})", parts.join(" "))
            }
        };
        match dnf.len() {
            0 => "(or)".into(),
            1 => conj(&dnf[0]),
            _ => format!("(or {})", dnf.iter().map(conj).collect::<Vec<_>>().join(" ")),
        }
    }

    /// The behavior to run now for `b`: `b` itself when its level >= 2
    /// preconditions hold, else the first behavior of a plan for the failed
    /// one, checked the same way (bounded depth).
    fn resolve(&mut self, b: GroundBehavior, depth: u32, via: Option<String>) -> Result<Chosen, RuntimeError> {
        let failed = b.higher.iter().find(|(_, dnf)| !dnf_holds(dnf, &self.belief)).cloned();
        let Some((level, dnf)) = failed else { return Ok(Chosen::Behavior(b, via)) };
        let text = self.dnf_text(&dnf);
        let name = b.call.text(&self.exec.vocab);
        // The literals that fail, in the disjunct closest to holding.
        let failing = dnf
            .iter()
            .map(|c| c.iter().filter(|l| !crate::behavior::holds(l, &self.belief)).cloned().collect::<Vec<Lit>>())
            .min_by_key(|f| f.len())
            .unwrap_or_default();
        let failing_text = self.dnf_text(&[failing]);
        if depth >= self.exec.config.budgets.max_depth {
            return Ok(Chosen::Stop(Stop::Budget(BudgetKind::Depth(format!(
                "level-{level} precondition {text} of {name} still fails at subplan depth {depth}"
            )))));
        }
        let r = self.plan(&Goal::Literals(dnf.clone()))?;
        self.record(
            depth + 1,
            text.clone(),
            format!("level-{level} precondition of {name} fails in the current state: {failing_text}"),
            &r.status,
            r.reused_grounding,
        )?;
        match r.status {
            PlanStatus::Solved(p) => match p.into_iter().next() {
                Some(first) => self.resolve(first, depth + 1, Some(failing_text)),
                None => Ok(Chosen::Stop(Stop::DeadEnd(format!("level-{level} precondition {text} of {name}: empty subplan")))),
            },
            PlanStatus::Unsolvable => Ok(Chosen::Stop(Stop::DeadEnd(format!("no plan achieves the level-{level} precondition {text} of {name}")))),
            PlanStatus::GaveUp(why) => Ok(Chosen::Stop(Stop::Budget(BudgetKind::Planner(why)))),
        }
    }

    fn diff_text(&self, predicted: &AtomSet, observed: &AtomSet) -> String {
        let vocab = &self.exec.vocab;
        let mut parts: Vec<String> = observed.difference(predicted).map(|a| format!("+{}", vocab.atom_text(a))).collect();
        parts.extend(predicted.difference(observed).map(|a| format!("-{}", vocab.atom_text(a))));
        let n = parts.len();
        parts.truncate(6);
        let more = if n > 6 { format!(" and {} more", n - 6) } else { String::new() };
        format!("observation differs from the prediction: {}{more}", parts.join(" "))
    }

    /// From a perceived belief: stop, confirm, (re)plan, and start the next
    /// behavior's policy.
    fn decide(&mut self) -> Result<Decision, RuntimeError> {
        let b = self.exec.config.budgets.clone();
        loop {
            if self.started.elapsed() > b.time {
                return self.stop(Stop::Budget(BudgetKind::Time));
            }
            if self.goal_holds() {
                if !self.exec.config.confirm_stops || self.goal_confirmed {
                    return self.stop(Stop::Goal);
                }
                self.goal_confirmed = true;
                return self.observe_again();
            }
            self.goal_confirmed = false;
            if self.plan.is_empty() || self.expected.as_ref() != Some(&self.belief) {
                if self.planned {
                    if self.replans >= b.max_replans {
                        return self.stop(Stop::Budget(BudgetKind::Replans));
                    }
                    self.replans += 1;
                }
                self.planned = true;
                if self.reason.is_empty() {
                    self.reason = "the plan ran out but the goal does not hold".into();
                }
                let r = self.plan(&Goal::Problem)?;
                let reason = std::mem::take(&mut self.reason);
                self.record(0, "the problem's goal".into(), reason, &r.status, r.reused_grounding)?;
                match r.status {
                    PlanStatus::Solved(p) if !p.is_empty() => {
                        self.plan = p.into();
                        self.dead_end_confirmed = false;
                    }
                    PlanStatus::Solved(_) => return self.stop(Stop::DeadEnd("the planner finds the goal reached but the goal formula does not hold".into())),
                    PlanStatus::Unsolvable => {
                        if self.exec.config.confirm_stops && !self.dead_end_confirmed {
                            self.dead_end_confirmed = true;
                            self.reason = "re-perception before declaring a dead end".into();
                            self.plan.clear();
                            return self.observe_again();
                        }
                        return self.stop(Stop::DeadEnd("no plan reaches the goal from the current belief".into()));
                    }
                    PlanStatus::GaveUp(why) => return self.stop(Stop::Budget(BudgetKind::Planner(why))),
                }
            }
            let Some(top) = self.plan.front().cloned() else { continue };
            let (chosen, via) = match self.resolve(top, 0, None)? {
                Chosen::Behavior(c, via) => (c, via),
                Chosen::Stop(s) => return self.stop(s),
            };
            if via.is_none() {
                self.plan.pop_front();
            } else {
                self.plan.clear();
            }
            let vocab = self.exec.vocab.clone();
            let policy = self.parts.policies.start(&chosen.call, &vocab).map_err(|e| RuntimeError::policy(&chosen.call.text(&vocab), e))?;
            let frame = self.frame(self.obs.frame)?;
            if let Some(o) = self.parts.observer.as_mut() {
                o.behavior_started(&chosen.call, frame, &vocab);
            }
            let running = Running { behavior: chosen, via, policy, start_frame: self.obs.frame, taken: 0, done: false };
            return self.advance(running);
        }
    }

    /// The running policy's next action, or the end of its behavior (done,
    /// or out of its own or the episode's budget).
    fn advance(&mut self, mut running: Running) -> Result<Decision, RuntimeError> {
        let b = &self.exec.config.budgets;
        let out_of = if running.done || running.taken >= b.max_behavior_steps {
            None
        } else if self.steps >= b.max_steps {
            Some(Stop::Budget(BudgetKind::Steps))
        } else if self.started.elapsed() > b.time {
            Some(Stop::Budget(BudgetKind::Time))
        } else {
            let step = running.policy.act(&self.obs).map_err(|e| RuntimeError::policy(&running.behavior.call.text(&self.exec.vocab), e))?;
            running.done = step.done;
            self.phase = Phase::Acting(running);
            return Ok(Decision::Act(step.action));
        };
        self.end_behavior(running, out_of)
    }

    fn segment(&self, running: &Running, finished: bool) -> Result<Segment, RuntimeError> {
        let vocab = &self.exec.vocab;
        let call = &running.behavior.call;
        Ok(Segment {
            behavior: vocab.action_name(call.action),
            args: call.args.iter().map(|&o| vocab.object_name(o)).collect(),
            start: self.frame(running.start_frame)?,
            end: self.frame(self.obs.frame)?,
            finished: Some(finished),
            for_precondition: running.via.clone(),
            ..Segment::default()
        })
    }

    fn end_behavior(&mut self, running: Running, out_of: Option<Stop>) -> Result<Decision, RuntimeError> {
        let finished = running.done;
        let prior = self.belief.clone();
        let mut predicted = prior.clone();
        running.behavior.apply(&mut predicted);
        let obs = std::mem::take(&mut self.obs);
        let observed = self.update(&obs, &prior, predicted.clone());
        self.obs = obs;
        let observed = observed?;
        let segment = self.segment(&running, finished)?;
        if let Some(o) = self.parts.observer.as_mut() {
            o.behavior_ended(&segment);
        }
        self.segments.push(segment);
        if let Some(s) = out_of {
            self.belief = observed;
            return self.stop(s);
        }
        let text = running.behavior.call.text(&self.exec.vocab);
        if !finished {
            self.reason = format!("{text} did not finish within {} steps", self.exec.config.budgets.max_behavior_steps);
            self.plan.clear();
        } else if running.via.is_some() {
            self.reason = format!("a level-2 subplan step ({text}) ran; back to the task goal");
        } else if observed != predicted {
            self.reason = self.diff_text(&predicted, &observed);
        }
        self.expected = Some(predicted);
        self.belief = observed;
        self.decide()
    }
}
