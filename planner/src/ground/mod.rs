//! Lowering ("grounding") the lifted IR into the flat [`Task`], as named,
//! timed stages (the shape of Fast Downward's translator):
//!
//! 1. `analysis`: the strata of derived predicates, the objects of each
//!    type, and which predicates are static (no effect changes them: their
//!    atoms are decided by the initial state and folded away).
//! 2. `reachability`: relaxed reachability instantiates only the bindings
//!    a delete-relaxed exploration from the initial state reaches
//!    ([`reach`]).
//! 3. `goal`: the reached fluent atoms become facts and the goal is
//!    grounded over them. A goal that is not even relaxed-reachable proves
//!    the task unsolvable, and grounding stops here, before instantiating
//!    anything (unless [`GroundOptions::keep_unsolvable`] asks for the
//!    operators anyway).
//! 4. `instantiation`: preconditions and effect conditions are grounded to
//!    NNF (quantifiers expanded, `imply` rewritten), settled, and turned into
//!    DNF: one operator per disjunct ([`instantiate`]).
//! 5. `negation`: negative literals are compiled away with complement
//!    facts ([`Task::add_complements`]).
//! 6. `tables`: the axioms by stratum, the initial state, and the goal (a
//!    disjunctive goal gets synthetic goal operators: [`Task::set_goal`]).
//!
//! The output depends only on the input: maps are keyed by a fixed hash
//! and every list is built in input order, so the same task grounds to the
//! same tables, byte for byte (a test checks it).

mod formula;
mod instantiate;
mod lifted;
mod reach;

pub use instantiate::MAX_ACTION_COST;
pub use lifted::{changed_predicates, fluent_predicates};

use crate::fxhash::FxHashMap;
use crate::limits::{Budget, LimitHit, Phase};
use crate::task::{Fact, FactId, Operator, Task};
use bladec_compiler::ir::{Domain, ObjectId, Problem};
use bladec_grammar::Span;
use instantiate::{FactTable, Lits};
use lifted::{unsupported, Grounder};
use serde::Serialize;
use std::time::{Duration, Instant};

#[derive(Clone, Debug, Default)]
pub struct GroundOptions {
    /// Plan over every precondition level, not just level 1.
    pub all_levels: bool,
    /// Instantiate the operators even when the goal is proven unreachable
    /// (for callers that re-target the task to other goals).
    pub keep_unsolvable: bool,
}

/// Why a task could not be grounded.
#[derive(Clone, Debug, PartialEq)]
pub struct GroundError {
    pub message: String,
    pub span: Option<Span>,
    pub help: Option<String>,
}

/// Grounding did not finish: the input is not supported, or a limit hit.
#[derive(Clone, Debug, PartialEq)]
pub enum GroundFailure {
    Invalid(GroundError),
    Limit(LimitHit),
}

impl From<GroundError> for GroundFailure {
    fn from(e: GroundError) -> Self {
        GroundFailure::Invalid(e)
    }
}

impl From<LimitHit> for GroundFailure {
    fn from(h: LimitHit) -> Self {
        GroundFailure::Limit(h)
    }
}

/// How long one named stage took.
#[derive(Clone, Debug, Serialize)]
pub struct StageTime {
    pub stage: &'static str,
    pub seconds: f64,
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct GroundStats {
    pub bindings: usize,
    pub reachable_atoms: usize,
    pub static_atoms: usize,
    /// The stages that ran, in order, with their times.
    pub stages: Vec<StageTime>,
}

impl GroundStats {
    pub fn total_time(&self) -> Duration {
        Duration::from_secs_f64(self.stages.iter().map(|s| s.seconds).sum())
    }
}

#[derive(Debug)]
pub struct Grounded {
    pub task: Task,
    pub stats: GroundStats,
    /// The goal is not even relaxed-reachable: proven unsolvable. The task
    /// then has no operators (unless `keep_unsolvable`) and a goal fact
    /// nothing reaches.
    pub unsolvable: bool,
}

/// Runs stages and records their times.
#[derive(Default)]
struct Stages(Vec<StageTime>);

impl Stages {
    fn time<T>(&mut self, stage: &'static str, run: impl FnOnce() -> Result<T, GroundFailure>) -> Result<T, GroundFailure> {
        let t = Instant::now();
        let out = run();
        self.0.push(StageTime { stage, seconds: t.elapsed().as_secs_f64() });
        out
    }
}

/// Grounds without limits; see [`ground_within`].
pub fn ground(domain: &Domain, problem: &Problem, opts: &GroundOptions) -> Result<Grounded, GroundError> {
    match ground_within(domain, problem, opts, &Budget::unlimited()) {
        Ok(g) => Ok(g),
        Err(GroundFailure::Invalid(e)) => Err(e),
        Err(GroundFailure::Limit(hit)) => Err(GroundError { message: hit.to_string(), span: None, help: None }),
    }
}

/// Grounds `problem` under `budget`, which every stage checks.
pub fn ground_within(domain: &Domain, problem: &Problem, opts: &GroundOptions, budget: &Budget) -> Result<Grounded, GroundFailure> {
    budget.enter(Phase::Grounding);
    let mut stages = Stages::default();
    let (strata, g) = stages.time("analysis", || {
        let strata = bladec_compiler::strata::strata(domain).map_err(|p| {
            let span = domain.derived.iter().find(|r| r.predicate == p).map_or_else(Span::default, |r| r.span);
            unsupported(
                format!("derived predicate `{}` depends on its own negation", domain.name_of(domain.predicates[p.index()].name)),
                span,
                "PDDL requires derived predicates to be stratified: no rule may read, under `not`, a predicate that depends on the rule's own head",
            )
        })?;
        Ok((strata, Grounder::new(domain, problem, opts)))
    })?;
    let reached = stages.time("reachability", || reach::relaxed_reachability(&g, domain, problem, budget))?;
    let (mut task, facts, goal) = stages.time("goal", || {
        let mut task = Task { uses_costs: g.uses_costs, ..Task::default() };
        let mut fact_of = FxHashMap::default();
        for key in reached.store.atoms.iter().filter(|k| g.fluent_pred[k.predicate.index()]) {
            fact_of.insert(key.clone(), FactId(task.facts.len() as u32));
            task.facts.push(Fact { atom: Some(key.clone()), negated: false, complement: None });
        }
        let facts = FactTable { fact_of };
        let mut binding: Vec<ObjectId> = vec![ObjectId(0); problem.goal_vars.len()];
        let goal = g.formula(&problem.goal, &problem.goal_vars, &mut binding, true)?.settle(&facts.known());
        let goal: Vec<Lits> = instantiate::disjuncts(&goal, problem.goal.span)?.into_iter().map(|c| facts.lits(c)).collect();
        Ok((task, facts, goal))
    })?;
    let mut stats = GroundStats {
        bindings: reached.bindings.len(),
        reachable_atoms: reached.store.atoms.len(),
        static_atoms: reached.store.atoms.len() - task.facts.len(),
        stages: vec![],
    };
    if goal.is_empty() && !opts.keep_unsolvable {
        task.set_init(|a| g.init.contains(a));
        task.set_goal(vec![]);
        stats.stages = stages.0;
        return Ok(Grounded { task, stats, unsolvable: true });
    }
    let (raw, raw_axioms) = stages.time("instantiation", || instantiate::instantiate(&g, domain, opts, &strata, &facts, &reached.bindings, budget))?;
    let complement = stages.time("negation", || {
        let mut negs: Vec<FactId> = raw
            .iter()
            .flat_map(|r| r.pre.iter().chain(r.cond.iter().flat_map(|c| c.0.iter())))
            .chain(raw_axioms.iter().flat_map(|a| a.2.iter()))
            .chain(goal.iter().flatten())
            .filter(|(_, p)| !p)
            .map(|&(f, _)| f)
            .collect();
        negs.sort_unstable();
        negs.dedup();
        let comps = task.add_complements(&negs);
        let complement: FxHashMap<FactId, FactId> = negs.into_iter().zip(comps).collect();
        let positive = |lits: &Lits| -> Vec<FactId> { lits.iter().map(|&(f, p)| if p { f } else { complement[&f] }).collect() };
        for r in raw {
            budget.tick()?;
            let cond =
                r.cond.iter().map(|(c, add, del)| crate::task::CondEffect { condition: sorted(positive(c)), add: add.clone(), del: del.clone() }).collect();
            task.ops.push(Operator {
                action: Some(r.action),
                args: r.args.into_vec(),
                pre: sorted(positive(&r.pre)),
                add: r.add,
                del: r.del,
                cond,
                cost: r.cost,
                complements: vec![],
                higher_levels: r.higher,
            });
        }
        task.mirror_complements(&complement);
        Ok(complement)
    })?;
    stages.time("tables", || {
        let positive = |lits: &Lits| -> Vec<FactId> { sorted(lits.iter().map(|&(f, p)| if p { f } else { complement[&f] }).collect()) };
        let is_derived = |f: &Fact| f.atom.as_ref().is_some_and(|a| domain.predicates[a.predicate.index()].derived);
        let derived: Vec<(usize, FactId, Option<FactId>)> = task
            .facts
            .iter()
            .enumerate()
            .filter(|(_, f)| !f.negated && is_derived(f))
            .map(|(i, f)| (f.atom.as_ref().map_or(0, |a| strata[a.predicate.index()]), FactId(i as u32), f.complement))
            .collect();
        let axioms = raw_axioms.iter().map(|(s, head, body)| (*s, crate::axioms::Axiom { head: *head, body: positive(body) })).collect();
        task.axioms = crate::axioms::Axioms::new(axioms, derived, task.facts.len());
        task.set_init(|a| g.init.contains(a));
        task.set_goal(goal.iter().map(positive).collect());
        Ok(())
    })?;
    stats.stages = stages.0;
    let unsolvable = goal.is_empty();
    Ok(Grounded { task, stats, unsolvable })
}

fn sorted(mut v: Vec<FactId>) -> Vec<FactId> {
    v.sort_unstable();
    v.dedup();
    v
}
