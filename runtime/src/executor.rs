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

use crate::behavior::{dnf_holds, set_atom, AtomSet, GroundBehavior, Lit};
use crate::formula;
use crate::interfaces::{AtomReading, Environment, GeometryOracle, Observation, Perception, Policies, RuntimeError};
use crate::planning::{Goal, PlanStatus, Planner};
use crate::trace::{PlanRecord, Segment, Trace, TraceOutcome};
use crate::vocab::Vocabulary;
use bladec_grammar::ast::PredicateKind;
use bladec_planner::task::AtomKey;
use bladec_planner::Config;
use std::collections::{BTreeMap, BTreeSet, VecDeque};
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
        }
    }
}

#[derive(Clone, Debug)]
pub struct RunReport {
    pub stop: Stop,
    pub replans: u32,
    pub steps: u64,
    pub belief: AtomSet,
    pub trace: Trace,
}

/// The parts a robot stack provides.
pub struct Parts<'p> {
    pub environment: &'p mut dyn Environment,
    pub perception: &'p mut dyn Perception,
    pub policies: &'p mut dyn Policies,
    pub geometry: Option<&'p mut dyn GeometryOracle>,
}

impl std::fmt::Debug for Parts<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Parts").field("geometry", &self.geometry.is_some()).finish()
    }
}

/// Runs behaviors until a stop.
pub struct Executor<'v> {
    vocab: &'v Vocabulary,
    config: ExecutorConfig,
    planner: Planner,
    geometric_atoms: Vec<AtomKey>,
    visibility: Vec<bladec_compiler::ir::PredId>,
}

impl std::fmt::Debug for Executor<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Executor").field("config", &self.config).field("planner", &self.planner).finish()
    }
}

struct Run<'p> {
    parts: Parts<'p>,
    start: Instant,
    belief: AtomSet,
    obs: Observation,
    plans: Vec<PlanRecord>,
    segments: Vec<Segment>,
    replans: u32,
    steps: u64,
}

enum Chosen {
    Behavior(GroundBehavior, Option<String>),
    Stop(Stop),
}

impl<'v> Executor<'v> {
    pub fn new(vocab: &'v Vocabulary, config: ExecutorConfig) -> Self {
        let planner = Planner::new(vocab, config.planner.clone());
        let visibility = vocab.visibility_predicates();
        Executor { vocab, config, planner, geometric_atoms: Vec::new(), visibility }
    }

    /// Planner statistics: (groundings, re-used groundings).
    pub fn grounding_stats(&self) -> (usize, usize) {
        (self.planner.groundings, self.planner.reuses)
    }

    fn goal_holds(&self, belief: &AtomSet) -> bool {
        formula::eval(&self.vocab.problem.goal, &self.vocab.problem.goal_vars, self.vocab, belief).unwrap_or(false)
    }

    fn readings(&mut self, run: &mut Run, obs: &Observation) -> Result<Vec<AtomReading>, RuntimeError> {
        let mut readings = run.parts.perception.perceive(obs, self.vocab)?;
        if let Some(g) = run.parts.geometry.as_deref_mut() {
            if self.geometric_atoms.is_empty() {
                self.geometric_atoms = (0..self.vocab.domain.predicates.len() as u32)
                    .map(bladec_compiler::ir::PredId)
                    .filter(|&p| self.vocab.kind(p) == PredicateKind::Geometric)
                    .flat_map(|p| self.vocab.atoms_of(p))
                    .collect();
            }
            for atom in &self.geometric_atoms {
                if let Some(value) = g.evaluate(atom, obs, self.vocab) {
                    readings.retain(|r| &r.atom != atom);
                    readings.push(AtomReading { atom: atom.clone(), value, confidence: 1.0 });
                }
            }
        }
        readings.retain(|r| r.confidence >= self.config.min_confidence);
        Ok(readings)
    }

    /// The belief after observing `obs`, given the belief before acting and
    /// the one the acted behavior predicts.
    fn update(&mut self, run: &mut Run, obs: &Observation, prior: &AtomSet, mut predicted: AtomSet) -> Result<AtomSet, RuntimeError> {
        let readings = self.readings(run, obs)?;
        let observed: BTreeSet<&AtomKey> = readings.iter().map(|r| &r.atom).collect();
        let hidden: BTreeSet<_> = readings.iter().filter(|r| !r.value && self.visibility.contains(&r.atom.predicate)).map(|r| r.atom.args[0]).collect();
        if !hidden.is_empty() {
            let changed: Vec<AtomKey> = predicted.symmetric_difference(prior).cloned().collect();
            for a in changed {
                if !observed.contains(&a) && !self.visibility.contains(&a.predicate) && a.args.iter().any(|o| hidden.contains(o)) {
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

    fn record(&self, run: &mut Run, depth: u32, goal: String, reason: String, status: &PlanStatus, reused: bool) {
        let (plan, status) = match status {
            PlanStatus::Solved(p) => (p.iter().map(|b| b.call.text(self.vocab)).collect(), "solved".to_string()),
            PlanStatus::Unsolvable => (vec![], "unsolvable".to_string()),
            PlanStatus::GaveUp(why) => (vec![], format!("gave up: {why}")),
        };
        run.plans.push(PlanRecord { frame: run.obs.frame, before_segment: run.segments.len(), depth, goal, reason, plan, status, reused_grounding: reused });
    }

    fn dnf_text(&self, dnf: &[Vec<Lit>]) -> String {
        let conj = |c: &Vec<Lit>| {
            let parts: Vec<String> = c.iter().map(|(a, p)| self.vocab.literal_text(a, *p)).collect();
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
    fn resolve(&mut self, run: &mut Run, b: GroundBehavior, depth: u32, via: Option<String>) -> Result<Chosen, RuntimeError> {
        let failed = b.higher.iter().find(|(_, dnf)| !dnf_holds(dnf, &run.belief)).cloned();
        let Some((level, dnf)) = failed else { return Ok(Chosen::Behavior(b, via)) };
        let text = self.dnf_text(&dnf);
        let name = b.call.text(self.vocab);
        // The literals that fail, in the disjunct closest to holding.
        let failing = dnf
            .iter()
            .map(|c| c.iter().filter(|l| !crate::behavior::holds(l, &run.belief)).cloned().collect::<Vec<Lit>>())
            .min_by_key(|f| f.len())
            .unwrap_or_default();
        let failing_text = self.dnf_text(&[failing]);
        if depth >= self.config.budgets.max_depth {
            return Ok(Chosen::Stop(Stop::Budget(BudgetKind::Depth(format!(
                "level-{level} precondition {text} of {name} still fails at subplan depth {depth}"
            )))));
        }
        let r = self
            .planner
            .plan(self.vocab, &run.belief, &Goal::Literals(dnf.clone()))
            .map_err(|e| RuntimeError::new(format!("grounding failed: {}", e.message)))?;
        self.record(
            run,
            depth + 1,
            text.clone(),
            format!("level-{level} precondition of {name} fails in the current state: {failing_text}"),
            &r.status,
            r.reused_grounding,
        );
        match r.status {
            PlanStatus::Solved(p) => match p.into_iter().next() {
                Some(first) => self.resolve(run, first, depth + 1, Some(failing_text)),
                None => Ok(Chosen::Stop(Stop::DeadEnd(format!("level-{level} precondition {text} of {name}: empty subplan")))),
            },
            PlanStatus::Unsolvable => Ok(Chosen::Stop(Stop::DeadEnd(format!("no plan achieves the level-{level} precondition {text} of {name}")))),
            PlanStatus::GaveUp(why) => Ok(Chosen::Stop(Stop::Budget(BudgetKind::Planner(why)))),
        }
    }

    fn diff_text(&self, predicted: &AtomSet, observed: &AtomSet) -> String {
        let mut parts: Vec<String> = observed.difference(predicted).map(|a| format!("+{}", self.vocab.atom_text(a))).collect();
        parts.extend(predicted.difference(observed).map(|a| format!("-{}", self.vocab.atom_text(a))));
        let n = parts.len();
        parts.truncate(6);
        let more = if n > 6 { format!(" and {} more", n - 6) } else { String::new() };
        format!("observation differs from the prediction: {}{more}", parts.join(" "))
    }

    /// Runs one episode.
    pub fn run(&mut self, parts: Parts<'_>, id: &str) -> Result<RunReport, RuntimeError> {
        let initial: AtomSet = self.vocab.problem.init.iter().map(AtomKey::from).collect();
        let mut run = Run {
            parts,
            start: Instant::now(),
            belief: initial.clone(),
            obs: Observation::default(),
            plans: Vec::new(),
            segments: Vec::new(),
            replans: 0,
            steps: 0,
        };
        let obs = run.parts.environment.observe(self.vocab)?;
        run.belief = self.update(&mut run, &obs, &initial, initial.clone())?;
        run.obs = obs;
        let init_frame = run.obs.frame;
        let init_atoms: Vec<String> = run.belief.iter().map(|a| self.vocab.atom_text(a)).collect();
        let stop = self.run_loop(&mut run)?;
        let objects: BTreeMap<String, String> = self
            .vocab
            .problem
            .objects
            .iter()
            .enumerate()
            .map(|(i, o)| {
                let ty = o
                    .types
                    .first()
                    .map(|t| self.vocab.domain.name_of(self.vocab.domain.types[t.index()].name).to_ascii_lowercase())
                    .unwrap_or_else(|| "object".into());
                (self.vocab.object_name(bladec_compiler::ir::ObjectId(i as u32)), ty)
            })
            .collect();
        let behaviors = run.segments.len();
        let trace = Trace {
            id: id.to_string(),
            frames: run.obs.frame.saturating_sub(init_frame) + 1,
            objects,
            init: init_atoms,
            segments: std::mem::take(&mut run.segments),
            plans: std::mem::take(&mut run.plans),
            faults: Vec::new(),
            outcome: TraceOutcome { stop: stop.category().into(), detail: stop.detail(), replans: run.replans, steps: run.steps, behaviors },
        };
        Ok(RunReport { stop, replans: run.replans, steps: run.steps, belief: run.belief, trace })
    }

    fn reperceive(&mut self, run: &mut Run) -> Result<(), RuntimeError> {
        let obs = run.parts.environment.observe(self.vocab)?;
        let prior = run.belief.clone();
        run.belief = self.update(run, &obs, &prior, prior.clone())?;
        run.obs = obs;
        Ok(())
    }

    fn run_loop(&mut self, run: &mut Run) -> Result<Stop, RuntimeError> {
        let b = self.config.budgets.clone();
        let mut plan: VecDeque<GroundBehavior> = VecDeque::new();
        let mut expected: Option<AtomSet> = None;
        let mut reason = "initial plan".to_string();
        let mut planned = false;
        let mut goal_confirmed = false;
        let mut dead_end_confirmed = false;
        loop {
            if run.start.elapsed() > b.time {
                return Ok(Stop::Budget(BudgetKind::Time));
            }
            if self.goal_holds(&run.belief) {
                if !self.config.confirm_stops || goal_confirmed {
                    return Ok(Stop::Goal);
                }
                goal_confirmed = true;
                self.reperceive(run)?;
                continue;
            }
            goal_confirmed = false;
            if plan.is_empty() || expected.as_ref() != Some(&run.belief) {
                if planned {
                    if run.replans >= b.max_replans {
                        return Ok(Stop::Budget(BudgetKind::Replans));
                    }
                    run.replans += 1;
                }
                planned = true;
                if reason.is_empty() {
                    reason = "the plan ran out but the goal does not hold".into();
                }
                let r =
                    self.planner.plan(self.vocab, &run.belief, &Goal::Problem).map_err(|e| RuntimeError::new(format!("grounding failed: {}", e.message)))?;
                self.record(run, 0, "the problem's goal".into(), std::mem::take(&mut reason), &r.status, r.reused_grounding);
                match r.status {
                    PlanStatus::Solved(p) if !p.is_empty() => {
                        plan = p.into();
                        dead_end_confirmed = false;
                    }
                    PlanStatus::Solved(_) => return Ok(Stop::DeadEnd("the planner finds the goal reached but the goal formula does not hold".into())),
                    PlanStatus::Unsolvable => {
                        if self.config.confirm_stops && !dead_end_confirmed {
                            dead_end_confirmed = true;
                            self.reperceive(run)?;
                            reason = "re-perception before declaring a dead end".into();
                            plan.clear();
                            continue;
                        }
                        return Ok(Stop::DeadEnd("no plan reaches the goal from the current belief".into()));
                    }
                    PlanStatus::GaveUp(why) => return Ok(Stop::Budget(BudgetKind::Planner(why))),
                }
            }
            let Some(top) = plan.front().cloned() else { continue };
            let (chosen, via) = match self.resolve(run, top, 0, None)? {
                Chosen::Behavior(c, via) => (c, via),
                Chosen::Stop(s) => return Ok(s),
            };
            if via.is_none() {
                plan.pop_front();
            } else {
                plan.clear();
            }
            // Execute the chosen behavior.
            let start_frame = run.obs.frame;
            let mut policy = run.parts.policies.start(&chosen.call, self.vocab)?;
            let mut finished = false;
            let mut n = 0u64;
            let mut out_of: Option<Stop> = None;
            while n < b.max_behavior_steps {
                if run.steps >= b.max_steps {
                    out_of = Some(Stop::Budget(BudgetKind::Steps));
                    break;
                }
                if run.start.elapsed() > b.time {
                    out_of = Some(Stop::Budget(BudgetKind::Time));
                    break;
                }
                let step = policy.act(&run.obs)?;
                run.obs = run.parts.environment.step(&step.action, self.vocab)?;
                run.steps += 1;
                n += 1;
                if step.done {
                    finished = true;
                    break;
                }
            }
            let prior = run.belief.clone();
            let mut predicted = prior.clone();
            chosen.apply(&mut predicted);
            let obs = run.obs.clone();
            let observed = self.update(run, &obs, &prior, predicted.clone())?;
            run.segments.push(Segment {
                behavior: self.vocab.action_name(chosen.call.action),
                args: chosen.call.args.iter().map(|&o| self.vocab.object_name(o)).collect(),
                start: start_frame,
                end: run.obs.frame,
                language: None,
                finished,
                for_precondition: via.clone(),
            });
            if let Some(s) = out_of {
                run.belief = observed;
                return Ok(s);
            }
            if !finished {
                reason = format!("{} did not finish within {} steps", chosen.call.text(self.vocab), b.max_behavior_steps);
                plan.clear();
            } else if via.is_some() {
                reason = format!("a level-2 subplan step ({}) ran; back to the task goal", chosen.call.text(self.vocab));
            } else if observed != predicted {
                reason = self.diff_text(&predicted, &observed);
            }
            expected = Some(predicted);
            run.belief = observed;
        }
    }
}
