//! Instantiation: every reachable binding becomes operators (one per
//! disjunct of its grounded precondition) or axioms (one per disjunct of a
//! rule's body), over the fact table that reachability produced. Fluent
//! atoms that were never reached are false forever and settle here.
//! Literals stay signed ([`Lits`]) until negation is compiled away.

use super::formula::{dnf, Conj, G};
use super::lifted::{unsupported, Grounder, Source};
use super::reach::Binding;
use super::{GroundFailure, GroundOptions};
use crate::fxhash::FxHashMap;
use crate::limits::Budget;
use crate::task::{AtomKey, FactId, GroundLiteral};
use bladec_compiler::costs;
use bladec_compiler::ir::*;
use bladec_grammar::Span;

/// Signed facts: (fact, positive).
pub(crate) type Lits = Vec<(FactId, bool)>;

/// An operator before negation is compiled away.
pub(crate) struct RawOp {
    pub(crate) action: ActionId,
    pub(crate) args: Box<[ObjectId]>,
    pub(crate) pre: Lits,
    pub(crate) add: Vec<FactId>,
    pub(crate) del: Vec<FactId>,
    pub(crate) cond: Vec<(Lits, Vec<FactId>, Vec<FactId>)>,
    pub(crate) cost: u32,
    pub(crate) higher: Vec<(u32, Vec<Vec<GroundLiteral>>)>,
}

/// One disjunct of a rule's body: (stratum, head, body).
pub(crate) type RawAxiom = (usize, FactId, Lits);

/// The fluent atoms that reachability reached, as facts.
pub(crate) struct FactTable {
    pub(crate) fact_of: FxHashMap<AtomKey, FactId>,
}

impl FactTable {
    /// What is known about an atom before search: a fluent atom that is
    /// not a fact was never reached, so it is false in every state.
    pub(crate) fn known(&self) -> impl Fn(&AtomKey) -> Option<bool> + '_ {
        |k| (!self.fact_of.contains_key(k)).then_some(false)
    }

    pub(crate) fn lits(&self, conj: Conj) -> Lits {
        conj.into_iter().filter_map(|(k, p)| self.fact_of.get(&k).map(|&f| (f, p))).collect()
    }
}

fn too_complex(span: Span) -> GroundFailure {
    GroundFailure::Invalid(unsupported(
        "a precondition has too many alternatives after grounding",
        span,
        "split the behavior into simpler ones; its disjunctions multiply out to more than 4096 cases",
    ))
}

/// The DNF of a settled condition, or the located error when it is too large.
pub(crate) fn disjuncts(g: &G, span: Span) -> Result<Vec<Conj>, GroundFailure> {
    dnf(g).map_err(|_| too_complex(span))
}

/// The largest cost of one action: the compiler's range, which `check` and
/// `validate` apply too; a plan's cost is summed in `u64`, so no plan the
/// search can hold in memory overflows it.
pub use bladec_compiler::costs::MAX_ACTION_COST;

/// An action's summed `increase` values as an integer cost.
fn integer_cost(cost: f64, span: Span) -> Result<u32, GroundFailure> {
    costs::action_cost(cost).ok_or_else(|| GroundFailure::Invalid(unsupported(costs::out_of_range_message(cost), span, costs::COST_RANGE_HELP)))
}

/// Operators and axioms of every reachable binding.
pub(crate) fn instantiate(
    g: &Grounder,
    domain: &Domain,
    opts: &GroundOptions,
    strata: &[usize],
    facts: &FactTable,
    bindings: &[Binding],
    budget: &Budget,
) -> Result<(Vec<RawOp>, Vec<RawAxiom>), GroundFailure> {
    let known = facts.known();
    let mut raw: Vec<RawOp> = Vec::new();
    let mut raw_axioms: Vec<RawAxiom> = Vec::new();
    for (src, args) in bindings {
        budget.tick()?;
        let pre = g.ground_condition(domain, *src, args)?.settle(&known);
        if pre == G::False {
            continue;
        }
        let ai = match *src {
            Source::Action(ai) => ai,
            Source::Rule(r) => {
                let rule = &domain.derived[r as usize];
                let Some(&head) = facts.fact_of.get(&AtomKey::new(rule.predicate, args.clone())) else { continue };
                for conj in disjuncts(&pre, rule.span)? {
                    raw_axioms.push((strata[rule.predicate.index()], head, facts.lits(conj)));
                }
                continue;
            }
        };
        let action = &domain.actions[ai.index()];
        let mut full: Vec<ObjectId> = vec![ObjectId(0); action.vars.len()];
        full[..args.len()].copy_from_slice(args);
        let pre_disjuncts = disjuncts(&pre, action.span)?;
        let mut lits = Vec::new();
        let mut cost = 0.0;
        g.effects(&action.effect, &action.vars, &mut full, &G::True, &mut lits, &mut cost)?;
        let cost = if g.uses_costs { integer_cost(cost, action.span)? } else { 1 };
        let (mut add, mut del, mut cond) = (Vec::new(), Vec::new(), Vec::new());
        for l in lits {
            let Some(&f) = facts.fact_of.get(&l.atom) else { continue };
            match l.condition.settle(&known) {
                G::False => {}
                G::True if l.add => add.push(f),
                G::True => del.push(f),
                c => {
                    for conj in disjuncts(&c, action.span)? {
                        let (a, d) = if l.add { (vec![f], vec![]) } else { (vec![], vec![f]) };
                        cond.push((facts.lits(conj), a, d));
                    }
                }
            }
        }
        add.sort_unstable();
        add.dedup();
        del.sort_unstable();
        del.dedup();
        // PDDL applies deletes before adds: an atom both added and deleted stays true.
        del.retain(|f| add.binary_search(f).is_err());
        let mut higher = Vec::new();
        if !opts.all_levels {
            for c in action.preconditions.iter().filter(|c| c.level >= 2) {
                let gf = g.formula(&c.formula, &action.vars, &mut full, true)?;
                let d = disjuncts(&gf, action.span)?;
                higher.push((c.level, d.into_iter().map(|conj| conj.into_iter().map(|(atom, positive)| GroundLiteral { atom, positive }).collect()).collect()));
            }
        }
        for conj in pre_disjuncts {
            raw.push(RawOp {
                action: ai,
                args: args.clone(),
                pre: facts.lits(conj),
                add: add.clone(),
                del: del.clone(),
                cond: cond.clone(),
                cost,
                higher: higher.clone(),
            });
        }
    }
    Ok((raw, raw_axioms))
}
