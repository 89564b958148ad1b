//! Level-1 planning from the executor's belief, re-using one grounding
//! across replans.
//!
//! Grounding prunes by relaxed reachability from the initial state, so a
//! ground task stays *sound* for a new initial state whose true fluent atoms
//! are all facts of the task and whose static atoms are the ones it was
//! grounded with: everything reachable from there was reachable before.
//! Only then is the cached task re-used (new initial state, possibly a new
//! goal); otherwise, e.g. after perception reports an atom the first
//! grounding proved unreachable, the belief is grounded afresh and that
//! grounding becomes the cache.

use crate::behavior::{AtomSet, GroundBehavior, Lit};
use crate::vocab::Vocabulary;
use bladec_compiler::ir::{Effect, EffectKind};
use bladec_planner::search::search;
use bladec_planner::task::{AtomKey, Fact, FactId, OpId, Operator, Task};
use bladec_planner::{ground, Config, GroundError, Status};
use std::collections::{BTreeSet, HashMap};

/// What to plan for.
#[derive(Clone, Debug)]
pub enum Goal {
    /// The problem's goal.
    Problem,
    /// A disjunction of conjunctions of ground literals (a failed level >= 2
    /// precondition).
    Literals(Vec<Vec<Lit>>),
}

#[derive(Clone, Debug, PartialEq)]
pub enum PlanStatus {
    Solved(Vec<GroundBehavior>),
    /// Proven: no plan exists from this belief.
    Unsolvable,
    /// The search gave up or hit its time or memory limit.
    GaveUp(String),
}

#[derive(Clone, Debug, PartialEq)]
pub struct PlanResult {
    pub status: PlanStatus,
    /// Whether the cached grounding was re-used.
    pub reused_grounding: bool,
}

struct Cached {
    task: Task,
    fact_of: HashMap<AtomKey, FactId>,
    complement_of: HashMap<FactId, FactId>,
    static_init: AtomSet,
    unsolvable: bool,
}

/// Plans from beliefs; keeps the last grounding.
pub struct Planner {
    config: Config,
    fluent: Vec<bool>,
    cache: Option<Cached>,
    pub groundings: usize,
    pub reuses: usize,
}

impl std::fmt::Debug for Planner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Planner").field("groundings", &self.groundings).field("reuses", &self.reuses).finish()
    }
}

fn effect_preds(e: &Effect, out: &mut Vec<bool>) {
    match &e.kind {
        EffectKind::And { args } => args.iter().for_each(|x| effect_preds(x, out)),
        EffectKind::Add { atom } | EffectKind::Delete { atom } => out[atom.predicate.index()] = true,
        EffectKind::Forall { body, .. } | EffectKind::When { body, .. } => effect_preds(body, out),
        EffectKind::Numeric { .. } | EffectKind::Invalid => {}
    }
}

/// Which predicates some behavior changes (the others are static).
pub fn fluent_predicates(vocab: &Vocabulary) -> Vec<bool> {
    let mut out = vec![false; vocab.domain.predicates.len()];
    for a in &vocab.domain.actions {
        effect_preds(&a.effect, &mut out);
    }
    out
}

impl Planner {
    pub fn new(vocab: &Vocabulary, config: Config) -> Self {
        Planner { config, fluent: fluent_predicates(vocab), cache: None, groundings: 0, reuses: 0 }
    }

    fn reusable(&self, belief: &AtomSet) -> bool {
        let Some(c) = &self.cache else { return false };
        let mut statics = belief.iter().filter(|a| !self.fluent[a.predicate.index()]);
        if !belief.iter().filter(|a| self.fluent[a.predicate.index()]).all(|a| c.fact_of.contains_key(a)) {
            return false;
        }
        statics.clone().count() == c.static_init.len() && statics.all(|a| c.static_init.contains(a))
    }

    fn reground(&mut self, vocab: &Vocabulary, belief: &AtomSet) -> Result<(), GroundError> {
        let problem = vocab.problem_with_init(belief);
        let g = ground(&vocab.domain, &problem, &self.config.ground)?;
        let mut fact_of = HashMap::new();
        let mut positive_of = HashMap::new();
        for (i, f) in g.task.facts.iter().enumerate() {
            if let (Some(a), false) = (&f.atom, f.negated) {
                fact_of.insert(a.clone(), FactId(i as u32));
            }
        }
        for (i, f) in g.task.facts.iter().enumerate() {
            if let (Some(a), true) = (&f.atom, f.negated) {
                if let Some(&p) = fact_of.get(a) {
                    positive_of.insert(p, FactId(i as u32));
                }
            }
        }
        let static_init = belief.iter().filter(|a| !self.fluent[a.predicate.index()]).cloned().collect();
        self.groundings += 1;
        self.cache = Some(Cached { task: g.task, fact_of, complement_of: positive_of, static_init, unsolvable: g.unsolvable });
        Ok(())
    }

    /// Plans from `belief` for `goal`.
    pub fn plan(&mut self, vocab: &Vocabulary, belief: &AtomSet, goal: &Goal) -> Result<PlanResult, GroundError> {
        let reused = self.reusable(belief);
        if reused {
            self.reuses += 1;
        } else {
            self.reground(vocab, belief)?;
        }
        let Some(c) = self.cache.as_mut() else { return Ok(PlanResult { status: PlanStatus::GaveUp("no grounding".into()), reused_grounding: false }) };
        let init = init_facts(c, belief);
        let status = match goal {
            Goal::Problem => {
                if c.unsolvable {
                    PlanStatus::Unsolvable
                } else {
                    c.task.init = init;
                    run(&c.task, &self.config)
                }
            }
            Goal::Literals(dnf) => match retarget(c, belief, dnf, &self.fluent) {
                None => PlanStatus::Unsolvable,
                Some(mut task) => {
                    task.init = init_facts_for(&task, belief);
                    run(&task, &self.config)
                }
            },
        };
        Ok(PlanResult { status, reused_grounding: reused })
    }
}

fn init_facts(c: &Cached, belief: &AtomSet) -> Vec<FactId> {
    let mut init: Vec<FactId> = Vec::new();
    for (a, &f) in &c.fact_of {
        let t = belief.contains(a);
        if t {
            init.push(f);
        } else if let Some(&comp) = c.complement_of.get(&f) {
            init.push(comp);
        }
    }
    init.sort();
    init
}

/// The initial state of a retargeted task (which may hold extra complements).
fn init_facts_for(task: &Task, belief: &AtomSet) -> Vec<FactId> {
    task.facts.iter().enumerate().filter(|(_, f)| f.atom.as_ref().is_some_and(|a| belief.contains(a) != f.negated)).map(|(i, _)| FactId(i as u32)).collect()
}

fn run(task: &Task, config: &Config) -> PlanStatus {
    let (status, _) = search(task, config.algorithm, config.heuristic, config.limits.clone());
    match status {
        Status::Solved(ops) => PlanStatus::Solved(ops.into_iter().filter_map(|o: OpId| GroundBehavior::from_task(task, o)).collect()),
        Status::Unsolvable => PlanStatus::Unsolvable,
        Status::Failed => PlanStatus::GaveUp("the search gave up".into()),
        Status::TimeLimit => PlanStatus::GaveUp("the planner's time limit".into()),
        Status::MemoryLimit => PlanStatus::GaveUp("the planner's memory limit".into()),
    }
}

/// A copy of the cached task whose goal is `dnf`. Literals over atoms that
/// are not facts are decided now: static ones by the belief, unreachable
/// fluent ones stay false. Negative literals get complement facts where the
/// grounding made none (the operators that touch the atom keep them
/// consistent). `None` when no disjunct can ever hold.
fn retarget(c: &Cached, belief: &AtomSet, dnf: &[Vec<Lit>], fluent: &[bool]) -> Option<Task> {
    let mut task = c.task.clone();
    let mut complement = c.complement_of.clone();
    let mut disjuncts: Vec<Vec<FactId>> = Vec::new();
    'disjunct: for conj in dnf {
        let mut facts = BTreeSet::new();
        for (atom, positive) in conj {
            match c.fact_of.get(atom) {
                Some(&f) if *positive => {
                    facts.insert(f);
                }
                Some(&f) => {
                    let comp = *complement.entry(f).or_insert_with(|| add_complement(&mut task, f));
                    facts.insert(comp);
                }
                None => {
                    // Not a fact: static, or a fluent atom never reachable (false forever).
                    let value = if fluent[atom.predicate.index()] { false } else { belief.contains(atom) };
                    if value != *positive {
                        continue 'disjunct;
                    }
                }
            }
        }
        disjuncts.push(facts.into_iter().collect());
    }
    match disjuncts.len() {
        0 => None,
        1 => {
            task.goal = disjuncts.pop().unwrap_or_default();
            Some(task)
        }
        _ => {
            let gf = FactId(task.facts.len() as u32);
            task.facts.push(Fact { atom: None, negated: false });
            for d in disjuncts {
                task.ops.push(Operator {
                    action: None,
                    args: vec![],
                    pre: d,
                    add: vec![gf],
                    del: vec![],
                    cond: vec![],
                    cost: 0,
                    complements: vec![],
                    higher_levels: vec![],
                });
            }
            task.goal = vec![gf];
            Some(task)
        }
    }
}

fn add_complement(task: &mut Task, f: FactId) -> FactId {
    let comp = FactId(task.facts.len() as u32);
    let atom = task.facts[f.index()].atom.clone();
    task.facts.push(Fact { atom, negated: true });
    // Mirror the grounder: deleting the fact adds its complement and vice
    // versa (so the relaxed heuristic sees how to reach it), and the
    // complement pair is re-synchronised after each application.
    for op in &mut task.ops {
        let mut touches = false;
        if op.del.contains(&f) {
            op.add.push(comp);
            touches = true;
        }
        if op.add.contains(&f) {
            op.del.push(comp);
            touches = true;
        }
        for c in &mut op.cond {
            if c.del.contains(&f) {
                c.add.push(comp);
                touches = true;
            }
            if c.add.contains(&f) {
                c.del.push(comp);
                touches = true;
            }
        }
        if touches {
            op.complements.push((f, comp));
        }
    }
    comp
}

#[cfg(test)]
mod tests {
    use super::*;

    fn world(domain: &str, task: &str) -> Vocabulary {
        let d = std::fs::read_to_string(format!("../domains/{domain}/domain.bpddl")).expect("domain file");
        let p = std::fs::read_to_string(format!("../domains/{domain}/problems/{task}.bpddl")).expect("problem file");
        Vocabulary::load(&d, &p).expect("shipped files check")
    }

    #[test]
    fn an_unreachable_atom_forces_a_fresh_grounding_that_still_plans_right() {
        let v = world("make-tea", "task6");
        let mut planner = Planner::new(&v, Config::default());
        let belief = v.initial_atoms();
        let first = planner.plan(&v, &belief, &Goal::Problem).expect("grounds");
        assert!(!first.reused_grounding);
        let mut odd = belief.clone();
        odd.insert(v.parse_atom("(is-placed-inside stove drawer)").expect("atom"));
        let second = planner.plan(&v, &odd, &Goal::Problem).expect("grounds");
        assert!(!second.reused_grounding);
        assert_eq!(planner.groundings, 2);
        let third = planner.plan(&v, &belief, &Goal::Problem).expect("grounds");
        assert!(third.reused_grounding, "the original belief fits the newer grounding");
        let (PlanStatus::Solved(a), PlanStatus::Solved(b)) = (&first.status, &third.status) else { panic!("both solve") };
        assert_eq!(a.len(), b.len());
    }
}
