//! Lifted formulas and effects grounded under one binding of their
//! variables, with static atoms, equality and numeric comparisons decided
//! by the initial state. The stages of [`super`] call these once per
//! reachable binding.

use super::formula::{and, or, G};
use super::GroundError;
use super::GroundOptions;
use crate::fxhash::{FxHashMap, FxHashSet};
use crate::task::AtomKey;
use bladec_compiler::ir::*;
use bladec_compiler::types::TypeTable;
use bladec_grammar::ast::{ArithOp, AssignOp, CompareOp};
use bladec_grammar::Span;

/// One literal effect collected from an effect tree, with its condition.
pub(crate) struct LitEffect {
    pub(crate) condition: G,
    pub(crate) atom: AtomKey,
    pub(crate) add: bool,
}

/// The body of a quantifier, grounded once per assignment of its variables.
type QuantifiedBody<'b> = dyn FnMut(&mut Vec<ObjectId>) -> Result<G, GroundError> + 'b;

pub(crate) struct Grounder<'a> {
    opts: &'a GroundOptions,
    /// Objects of each type (including subtypes).
    objects_of: Vec<Vec<ObjectId>>,
    pub(crate) fluent_pred: Vec<bool>,
    pub(crate) init: FxHashSet<AtomKey>,
    values: FxHashMap<(FuncId, Box<[ObjectId]>), f64>,
    total_cost: Option<FuncId>,
    pub(crate) uses_costs: bool,
}

pub(crate) fn unsupported(message: impl Into<String>, span: Span, help: &str) -> GroundError {
    GroundError { message: message.into(), span: Some(span), help: Some(help.to_string()) }
}

fn effect_preds(e: &Effect, out: &mut [bool]) {
    match &e.kind {
        EffectKind::And { args } => args.iter().for_each(|x| effect_preds(x, out)),
        EffectKind::Add { atom } | EffectKind::Delete { atom } => out[atom.predicate.index()] = true,
        EffectKind::Forall { body, .. } | EffectKind::When { body, .. } => effect_preds(body, out),
        EffectKind::Numeric { .. } | EffectKind::Invalid => {}
    }
}

/// Which predicates some behavior's effect changes (by `PredId`); the
/// others are static, decided by the initial state alone.
pub fn changed_predicates(domain: &Domain) -> Vec<bool> {
    let mut out = vec![false; domain.predicates.len()];
    for a in &domain.actions {
        effect_preds(&a.effect, &mut out);
    }
    out
}

/// Which predicates the grounder keeps as facts: those effects change and
/// the derived ones (recomputed in every state, never folded).
pub fn fluent_predicates(domain: &Domain) -> Vec<bool> {
    let mut out = changed_predicates(domain);
    for (f, p) in out.iter_mut().zip(&domain.predicates) {
        *f |= p.derived;
    }
    out
}

impl<'a> Grounder<'a> {
    pub(crate) fn new(domain: &'a Domain, problem: &'a Problem, opts: &'a GroundOptions) -> Self {
        let table = TypeTable::new(&domain.types);
        let objects_of = (0..domain.types.len())
            .map(|t| {
                problem
                    .objects
                    .iter()
                    .enumerate()
                    .filter(|(_, o)| o.types.iter().any(|&ot| table.is_subtype(ot, TypeId(t as u32))))
                    .map(|(i, _)| ObjectId(i as u32))
                    .collect()
            })
            .collect();
        let fluent_pred = fluent_predicates(domain);
        let init = problem.init.iter().map(AtomKey::from).collect();
        let values = problem.init_values.iter().map(|v| ((v.function, v.args.clone().into_boxed_slice()), v.value)).collect();
        let total_cost = bladec_compiler::costs::total_cost(domain);
        let uses_costs = match &problem.metric {
            Some(Metric { maximize: false, expr: NumExpr::Fluent { fluent }, .. }) => Some(fluent.function) == total_cost,
            _ => false,
        };
        Grounder { opts, objects_of, fluent_pred, init, values, total_cost, uses_costs }
    }

    pub(crate) fn candidates(&self, types: &[TypeId]) -> Vec<ObjectId> {
        if types.len() == 1 {
            return self.objects_of[types[0].index()].clone();
        }
        let mut out: Vec<ObjectId> = types.iter().flat_map(|t| self.objects_of[t.index()].iter().copied()).collect();
        out.sort();
        out.dedup();
        out
    }

    fn term(t: Term, binding: &[ObjectId]) -> ObjectId {
        match t {
            Term::Var(v) => binding[v.index()],
            Term::Object(o) => o,
        }
    }

    /// Expands `vars` over their objects, combining the instances of `body` with `combine`.
    fn quantify(
        &self,
        vars: &[VarId],
        var_defs: &[VarDef],
        binding: &mut Vec<ObjectId>,
        body: &mut QuantifiedBody,
        combine: fn(Vec<G>) -> G,
    ) -> Result<G, GroundError> {
        let Some((&first, rest)) = vars.split_first() else { return body(binding) };
        let mut parts = Vec::new();
        for o in self.candidates(&var_defs[first.index()].types) {
            binding[first.index()] = o;
            parts.push(self.quantify(rest, var_defs, binding, body, combine)?);
        }
        Ok(combine(parts))
    }

    pub(crate) fn formula(&self, f: &Formula, vars: &[VarDef], binding: &mut Vec<ObjectId>, positive: bool) -> Result<G, GroundError> {
        Ok(match &f.kind {
            FormulaKind::And { args } | FormulaKind::Or { args } => {
                let parts = args.iter().map(|x| self.formula(x, vars, binding, positive)).collect::<Result<Vec<_>, _>>()?;
                if matches!(f.kind, FormulaKind::And { .. }) == positive {
                    and(parts)
                } else {
                    or(parts)
                }
            }
            FormulaKind::Not { arg } => self.formula(arg, vars, binding, !positive)?,
            FormulaKind::Imply { premise, conclusion } => {
                let a = self.formula(premise, vars, binding, !positive)?;
                let b = self.formula(conclusion, vars, binding, positive)?;
                if positive {
                    or(vec![a, b])
                } else {
                    and(vec![a, b])
                }
            }
            FormulaKind::Exists { vars: qv, body } | FormulaKind::Forall { vars: qv, body } => {
                let existential = matches!(f.kind, FormulaKind::Exists { .. }) == positive;
                let mut inner = |b: &mut Vec<ObjectId>| self.formula(body, vars, b, positive);
                self.quantify(qv, vars, binding, &mut inner, if existential { or } else { and })?
            }
            FormulaKind::Atom { atom } => {
                let key = AtomKey::bind(atom, binding);
                if self.fluent_pred[atom.predicate.index()] {
                    G::Lit(key, positive)
                } else if self.init.contains(&key) == positive {
                    G::True
                } else {
                    G::False
                }
            }
            FormulaKind::Equal { left, right } => {
                if (Self::term(*left, binding) == Self::term(*right, binding)) == positive {
                    G::True
                } else {
                    G::False
                }
            }
            FormulaKind::Compare { cmp, left, right } => {
                let (l, r) = (self.number(left, binding)?, self.number(right, binding)?);
                let holds = match (l, r) {
                    (Some(l), Some(r)) => match cmp {
                        CompareOp::Eq => l == r,
                        CompareOp::Lt => l < r,
                        CompareOp::Le => l <= r,
                        CompareOp::Gt => l > r,
                        CompareOp::Ge => l >= r,
                    },
                    // An undefined value makes the comparison false.
                    _ => false,
                };
                if holds == positive {
                    G::True
                } else {
                    G::False
                }
            }
            FormulaKind::Invalid => G::False,
        })
    }

    /// Evaluates a numeric expression over the initial (static) values.
    fn number(&self, e: &NumExpr, binding: &[ObjectId]) -> Result<Option<f64>, GroundError> {
        Ok(match e {
            NumExpr::Number { value, .. } => Some(*value),
            NumExpr::Fluent { fluent } => {
                if Some(fluent.function) == self.total_cost {
                    return Err(unsupported(
                        "`total-cost` can only be increased, not read",
                        fluent.span,
                        "use `(increase (total-cost) N)` in effects and `(:metric minimize (total-cost))`",
                    ));
                }
                let key = (fluent.function, fluent.args.iter().map(|&t| Self::term(t, binding)).collect::<Box<[_]>>());
                self.values.get(&key).copied()
            }
            NumExpr::Binary { arith, left, right, .. } => match (self.number(left, binding)?, self.number(right, binding)?) {
                (Some(a), Some(b)) => Some(match arith {
                    ArithOp::Add => a + b,
                    ArithOp::Sub => a - b,
                    ArithOp::Mul => a * b,
                    ArithOp::Div => a / b,
                }),
                _ => None,
            },
            NumExpr::Neg { arg, .. } => self.number(arg, binding)?.map(|x| -x),
            NumExpr::Invalid { .. } => None,
        })
    }

    pub(crate) fn effects(
        &self,
        e: &Effect,
        vars: &[VarDef],
        binding: &mut Vec<ObjectId>,
        condition: &G,
        out: &mut Vec<LitEffect>,
        cost: &mut f64,
    ) -> Result<(), GroundError> {
        match &e.kind {
            EffectKind::And { args } => {
                for x in args {
                    self.effects(x, vars, binding, condition, out, cost)?;
                }
            }
            EffectKind::Add { atom } | EffectKind::Delete { atom } => {
                out.push(LitEffect { condition: condition.clone(), atom: AtomKey::bind(atom, binding), add: matches!(e.kind, EffectKind::Add { .. }) });
            }
            EffectKind::Forall { vars: qv, body } => {
                self.forall_effects(qv, body, vars, binding, condition, out, cost)?;
            }
            EffectKind::When { condition: c, body } => {
                let g = and(vec![condition.clone(), self.formula(c, vars, binding, true)?]);
                if g != G::False {
                    self.effects(body, vars, binding, &g, out, cost)?;
                }
            }
            EffectKind::Numeric { assign, fluent, value } => {
                if Some(fluent.function) != self.total_cost || *assign != AssignOp::Increase {
                    return Err(unsupported(
                        "the planner supports numeric effects only as action costs",
                        e.span,
                        "bladec plans with `(increase (total-cost) N)` and `(:metric minimize (total-cost))`; other numeric fluents are not supported yet",
                    ));
                }
                if *condition != G::True {
                    return Err(unsupported("conditional action costs are not supported", e.span, "move the `increase` out of the `when`/`forall`"));
                }
                match self.number(value, binding)? {
                    Some(v) => *cost += v,
                    None => {
                        return Err(unsupported(
                            "an action cost is undefined in the initial state",
                            e.span,
                            "give the cost function a value in `:init`, e.g. `(= (road-length a b) 5)`",
                        ))
                    }
                }
            }
            EffectKind::Invalid => {}
        }
        Ok(())
    }

    #[allow(clippy::too_many_arguments)]
    fn forall_effects(
        &self,
        qv: &[VarId],
        body: &Effect,
        vars: &[VarDef],
        binding: &mut Vec<ObjectId>,
        condition: &G,
        out: &mut Vec<LitEffect>,
        cost: &mut f64,
    ) -> Result<(), GroundError> {
        let Some((&first, rest)) = qv.split_first() else { return self.effects(body, vars, binding, condition, out, cost) };
        for o in self.candidates(&vars[first.index()].types) {
            binding[first.index()] = o;
            self.forall_effects(rest, body, vars, binding, condition, out, cost)?;
        }
        Ok(())
    }

    /// The precondition the search plans over.
    fn search_precondition<'f>(&self, a: &'f ActionDef) -> Vec<&'f Formula> {
        a.preconditions.iter().filter(|c| self.opts.all_levels || c.level == 1).map(|c| &c.formula).collect()
    }

    /// What must hold for a binding of `src`: a behavior's planned-over
    /// precondition, or a rule's body.
    pub(crate) fn condition<'f>(&self, domain: &'f Domain, src: Source) -> (Vec<&'f Formula>, &'f [VarDef]) {
        match src {
            Source::Action(a) => {
                let a = &domain.actions[a.index()];
                (self.search_precondition(a), &a.vars)
            }
            Source::Rule(r) => {
                let r = &domain.derived[r as usize];
                (vec![&r.formula], &r.vars)
            }
        }
    }

    /// The grounded condition of a binding, static parts decided.
    pub(crate) fn ground_condition(&self, domain: &Domain, src: Source, args: &[ObjectId]) -> Result<G, GroundError> {
        let (formulas, vars) = self.condition(domain, src);
        let mut full: Vec<ObjectId> = vec![ObjectId(0); vars.len()];
        full[..args.len()].copy_from_slice(args);
        Ok(and(formulas.into_iter().map(|f| self.formula(f, vars, &mut full, true)).collect::<Result<_, _>>()?))
    }
}

/// What a binding instantiates: a behavior, or a derived-predicate rule
/// (by index in `domain.derived`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) enum Source {
    Action(ActionId),
    Rule(u32),
}

pub(crate) fn source_params(domain: &Domain, src: Source) -> &[VarDef] {
    match src {
        Source::Action(a) => domain.actions[a.index()].params(),
        Source::Rule(r) => {
            let r = &domain.derived[r as usize];
            let arity = domain.predicates[r.predicate.index()].params.len().min(r.vars.len());
            &r.vars[..arity]
        }
    }
}
