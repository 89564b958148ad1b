//! Lowering ("grounding") the lifted IR into the flat [`Task`].
//!
//! Stages, in order:
//! 1. Static analysis: predicates no effect changes are *static*; their
//!    atoms are decided by the initial state and folded away.
//! 2. Relaxed reachability, semi-naive: a behavior's parameters are bound
//!    by joining the positive atoms of its precondition's top-level
//!    conjunction against the facts reached so far, one pivot atom from the
//!    newest facts per join, so every binding is found once. Parameters no
//!    atom binds range over their type. Only reachable bindings are ever
//!    instantiated: never the cartesian product of all objects.
//! 3. Instantiation: preconditions and effect conditions are grounded to
//!    NNF (quantifiers expanded over the objects of their types, `imply`
//!    rewritten), simplified with static and reachability knowledge, and
//!    turned into DNF: one operator per disjunct.
//! 4. Negative literals are compiled away with complement facts, and a
//!    disjunctive goal gets a synthetic goal fact.

use crate::task::{AtomKey, CondEffect, Fact, FactId, GroundLiteral, Operator, Task};
use bladec_compiler::ir::*;
use bladec_compiler::types::TypeTable;
use bladec_grammar::ast::{ArithOp, AssignOp, CompareOp};
use bladec_grammar::Span;
use std::collections::{HashMap, HashSet};

#[derive(Clone, Debug, Default)]
pub struct GroundOptions {
    /// Plan over every precondition level, not just level 1.
    pub all_levels: bool,
}

/// Why a task could not be grounded.
#[derive(Clone, Debug, PartialEq)]
pub struct GroundError {
    pub message: String,
    pub span: Option<Span>,
    pub help: Option<String>,
}

#[derive(Clone, Debug, Default)]
pub struct GroundStats {
    pub bindings: usize,
    pub reachable_atoms: usize,
    pub static_atoms: usize,
}

#[derive(Debug)]
pub struct Grounded {
    pub task: Task,
    pub stats: GroundStats,
    /// The goal is not even relaxed-reachable: proven unsolvable.
    pub unsolvable: bool,
}

/// A ground formula in negation normal form.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
enum G {
    True,
    False,
    Lit(AtomKey, bool),
    And(Vec<G>),
    Or(Vec<G>),
}

fn and(parts: Vec<G>) -> G {
    let mut out = Vec::with_capacity(parts.len());
    for p in parts {
        match p {
            G::True => {}
            G::False => return G::False,
            G::And(xs) => out.extend(xs),
            other => out.push(other),
        }
    }
    match out.len() {
        0 => G::True,
        1 => out.pop().unwrap_or(G::True),
        _ => G::And(out),
    }
}

fn or(parts: Vec<G>) -> G {
    let mut out = Vec::with_capacity(parts.len());
    for p in parts {
        match p {
            G::False => {}
            G::True => return G::True,
            G::Or(xs) => out.extend(xs),
            other => out.push(other),
        }
    }
    match out.len() {
        0 => G::False,
        1 => out.pop().unwrap_or(G::False),
        _ => G::Or(out),
    }
}

/// DNF disjuncts beyond this are refused rather than exploding memory.
const MAX_DISJUNCTS: usize = 4096;

/// Disjunctive normal form: a list of conjunctions of literals. `[]` is
/// false, `[[]]` is true. Contradictory conjunctions are dropped.
fn dnf(g: &G) -> Result<Vec<Vec<(AtomKey, bool)>>, ()> {
    Ok(match g {
        G::True => vec![vec![]],
        G::False => vec![],
        G::Lit(a, p) => vec![vec![(a.clone(), *p)]],
        G::Or(xs) => {
            let mut out = Vec::new();
            for x in xs {
                out.extend(dnf(x)?);
                if out.len() > MAX_DISJUNCTS {
                    return Err(());
                }
            }
            out
        }
        G::And(xs) => {
            let mut acc: Vec<Vec<(AtomKey, bool)>> = vec![vec![]];
            for x in xs {
                let d = dnf(x)?;
                let mut next = Vec::with_capacity(acc.len() * d.len());
                for a in &acc {
                    for b in &d {
                        let mut c = a.clone();
                        let mut contradictory = false;
                        for lit in b {
                            if c.iter().any(|(k, p)| k == &lit.0 && *p != lit.1) {
                                contradictory = true;
                                break;
                            }
                            if !c.contains(lit) {
                                c.push(lit.clone());
                            }
                        }
                        if !contradictory {
                            next.push(c);
                        }
                    }
                }
                if next.len() > MAX_DISJUNCTS {
                    return Err(());
                }
                acc = next;
            }
            acc
        }
    })
}

/// One literal effect collected from an effect tree, with its condition.
struct LitEffect {
    condition: G,
    atom: AtomKey,
    add: bool,
}

/// The body of a quantifier, grounded once per assignment of its variables.
type QuantifiedBody<'b> = dyn FnMut(&mut Vec<ObjectId>) -> Result<G, GroundError> + 'b;

struct Grounder<'a> {
    opts: &'a GroundOptions,
    /// Objects of each type (including subtypes).
    objects_of: Vec<Vec<ObjectId>>,
    fluent_pred: Vec<bool>,
    init: HashSet<AtomKey>,
    values: HashMap<(FuncId, Box<[ObjectId]>), f64>,
    total_cost: Option<FuncId>,
    uses_costs: bool,
}

fn unsupported(message: impl Into<String>, span: Span, help: &str) -> GroundError {
    GroundError { message: message.into(), span: Some(span), help: Some(help.to_string()) }
}

fn effect_preds(e: &Effect, out: &mut Vec<bool>) {
    match &e.kind {
        EffectKind::And { args } => args.iter().for_each(|x| effect_preds(x, out)),
        EffectKind::Add { atom } | EffectKind::Delete { atom } => out[atom.predicate.index()] = true,
        EffectKind::Forall { body, .. } | EffectKind::When { body, .. } => effect_preds(body, out),
        EffectKind::Numeric { .. } | EffectKind::Invalid => {}
    }
}

impl<'a> Grounder<'a> {
    fn new(domain: &'a Domain, problem: &'a Problem, opts: &'a GroundOptions) -> Self {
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
        let mut fluent_pred = vec![false; domain.predicates.len()];
        for a in &domain.actions {
            effect_preds(&a.effect, &mut fluent_pred);
        }
        // Derived atoms are recomputed in every state, never folded.
        for (f, p) in fluent_pred.iter_mut().zip(&domain.predicates) {
            *f |= p.derived;
        }
        let init = problem.init.iter().map(|a| AtomKey { predicate: a.predicate, args: a.args.clone().into_boxed_slice() }).collect();
        let values = problem.init_values.iter().map(|v| ((v.function, v.args.clone().into_boxed_slice()), v.value)).collect();
        let total_cost = domain.functions.iter().position(|f| domain.name_of(f.name).eq_ignore_ascii_case("total-cost")).map(|i| FuncId(i as u32));
        let uses_costs = match &problem.metric {
            Some(Metric { maximize: false, expr: NumExpr::Fluent { fluent }, .. }) => Some(fluent.function) == total_cost,
            _ => false,
        };
        Grounder { opts, objects_of, fluent_pred, init, values, total_cost, uses_costs }
    }

    fn candidates(&self, types: &[TypeId]) -> Vec<ObjectId> {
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

    fn atom_key(a: &Atom, binding: &[ObjectId]) -> AtomKey {
        AtomKey { predicate: a.predicate, args: a.args.iter().map(|&t| Self::term(t, binding)).collect() }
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

    fn formula(&self, f: &Formula, vars: &[VarDef], binding: &mut Vec<ObjectId>, positive: bool) -> Result<G, GroundError> {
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
                let key = Self::atom_key(atom, binding);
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

    fn effects(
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
                out.push(LitEffect { condition: condition.clone(), atom: Self::atom_key(atom, binding), add: matches!(e.kind, EffectKind::Add { .. }) });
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
    fn condition<'f>(&self, domain: &'f Domain, src: Source) -> (Vec<&'f Formula>, &'f [VarDef]) {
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
    fn ground_condition(&self, domain: &Domain, src: Source, args: &[ObjectId]) -> Result<G, GroundError> {
        let (formulas, vars) = self.condition(domain, src);
        let mut full: Vec<ObjectId> = vec![ObjectId(0); vars.len()];
        full[..args.len()].copy_from_slice(args);
        Ok(and(formulas.into_iter().map(|f| self.formula(f, vars, &mut full, true)).collect::<Result<_, _>>()?))
    }
}

/// What a binding instantiates: a behavior, or a derived-predicate rule
/// (by index in `domain.derived`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Source {
    Action(ActionId),
    Rule(u32),
}

fn source_params(domain: &Domain, src: Source) -> &[VarDef] {
    match src {
        Source::Action(a) => domain.actions[a.index()].params(),
        Source::Rule(r) => {
            let r = &domain.derived[r as usize];
            let arity = domain.predicates[r.predicate.index()].params.len().min(r.vars.len());
            &r.vars[..arity]
        }
    }
}

/// Positive atoms of a formula's top-level conjunction: the join atoms.
fn join_atoms<'f>(f: &'f Formula, out: &mut Vec<&'f Atom>) {
    match &f.kind {
        FormulaKind::And { args } => args.iter().for_each(|x| join_atoms(x, out)),
        FormulaKind::Atom { atom } => out.push(atom),
        _ => {}
    }
}

/// The facts reached so far, by predicate, in insertion order.
struct Store {
    atoms: Vec<AtomKey>,
    index: HashMap<AtomKey, u32>,
    by_pred: Vec<Vec<u32>>,
}

impl Store {
    fn insert(&mut self, key: AtomKey) {
        if self.index.contains_key(&key) {
            return;
        }
        let id = self.atoms.len() as u32;
        self.by_pred[key.predicate.index()].push(id);
        self.index.insert(key.clone(), id);
        self.atoms.push(key);
    }

    /// Facts of `pred` with id in `lo..hi`.
    fn range(&self, pred: PredId, lo: u32, hi: u32) -> &[u32] {
        let list = &self.by_pred[pred.index()];
        let a = list.partition_point(|&i| i < lo);
        let b = list.partition_point(|&i| i < hi);
        &list[a..b]
    }
}

struct Schema<'f> {
    atoms: Vec<&'f Atom>,
    /// Allowed objects per parameter.
    allowed: Vec<Vec<bool>>,
}

/// Enumerates bindings of a schema's parameters in which join atom `pivot`
/// matches a fact in `delta` and the others match older/all facts.
struct Join<'s> {
    store: &'s Store,
    schema: &'s Schema<'s>,
    order: Vec<usize>,
    /// For each atom (by position in `order`), the id range it may match.
    ranges: Vec<(u32, u32)>,
}

impl Join<'_> {
    fn run(&self, depth: usize, binding: &mut [Option<ObjectId>], out: &mut dyn FnMut(&[Option<ObjectId>])) {
        if depth == self.order.len() {
            out(binding);
            return;
        }
        let atom = self.schema.atoms[self.order[depth]];
        let (lo, hi) = self.ranges[depth];
        let mut newly: Vec<usize> = Vec::with_capacity(atom.args.len());
        'facts: for &fid in self.store.range(atom.predicate, lo, hi) {
            let fact = &self.store.atoms[fid as usize];
            newly.clear();
            for (&t, &o) in atom.args.iter().zip(fact.args.iter()) {
                match t {
                    Term::Object(c) if c != o => {
                        for &v in &newly {
                            binding[v] = None;
                        }
                        continue 'facts;
                    }
                    Term::Object(_) => {}
                    Term::Var(v) => match binding[v.index()] {
                        Some(b) if b != o => {
                            for &v in &newly {
                                binding[v] = None;
                            }
                            continue 'facts;
                        }
                        Some(_) => {}
                        None => {
                            if !self.schema.allowed[v.index()].get(o.index()).copied().unwrap_or(false) {
                                for &v in &newly {
                                    binding[v] = None;
                                }
                                continue 'facts;
                            }
                            binding[v.index()] = Some(o);
                            newly.push(v.index());
                        }
                    },
                }
            }
            self.run(depth + 1, binding, out);
            for &v in &newly {
                binding[v] = None;
            }
        }
    }
}

pub fn ground(domain: &Domain, problem: &Problem, opts: &GroundOptions) -> Result<Grounded, GroundError> {
    let strata = bladec_compiler::strata::strata(domain).map_err(|p| {
        let span = domain.derived.iter().find(|r| r.predicate == p).map_or_else(Span::default, |r| r.span);
        unsupported(
            format!("derived predicate `{}` depends on its own negation", domain.name_of(domain.predicates[p.index()].name)),
            span,
            "PDDL requires derived predicates to be stratified: no rule may read, under `not`, a predicate that depends on the rule's own head",
        )
    })?;
    let g = Grounder::new(domain, problem, opts);
    let n_obj = problem.objects.len();
    let sources: Vec<Source> =
        (0..domain.actions.len()).map(|a| Source::Action(ActionId(a as u32))).chain((0..domain.derived.len()).map(|r| Source::Rule(r as u32))).collect();
    let schemas: Vec<Schema> = sources
        .iter()
        .map(|&src| {
            let mut atoms = Vec::new();
            for f in g.condition(domain, src).0 {
                join_atoms(f, &mut atoms);
            }
            let allowed = source_params(domain, src)
                .iter()
                .map(|p| {
                    let mut v = vec![false; n_obj];
                    for o in g.candidates(&p.types) {
                        v[o.index()] = true;
                    }
                    v
                })
                .collect();
            Schema { atoms, allowed }
        })
        .collect();

    // Stage 2: semi-naive relaxed reachability.
    let mut store = Store { atoms: Vec::new(), index: HashMap::new(), by_pred: vec![Vec::new(); domain.predicates.len()] };
    for a in &problem.init {
        store.insert(AtomKey { predicate: a.predicate, args: a.args.clone().into_boxed_slice() });
    }
    let mut bindings: Vec<(Source, Box<[ObjectId]>)> = Vec::new();
    let mut seen: HashSet<(Source, Box<[ObjectId]>)> = HashSet::new();
    let mut old_end = 0u32;
    let mut first_round = true;
    loop {
        let new_end = store.atoms.len() as u32;
        if new_end == old_end && !first_round {
            break;
        }
        let mut found: Vec<(Source, Box<[ObjectId]>)> = Vec::new();
        for (&src, schema) in sources.iter().zip(&schemas) {
            let params = source_params(domain, src);
            let arity = params.len();
            let mut emit = |partial: &[Option<ObjectId>]| {
                // Parameters no join atom bound range over their type.
                let mut full: Vec<ObjectId> = vec![ObjectId(0); arity];
                let free: Vec<usize> = (0..arity).filter(|&i| partial[i].is_none()).collect();
                for i in 0..arity {
                    if let Some(o) = partial[i] {
                        full[i] = o;
                    }
                }
                let choices: Vec<Vec<ObjectId>> = free.iter().map(|&i| g.candidates(&params[i].types)).collect();
                if choices.iter().any(Vec::is_empty) {
                    return;
                }
                let mut idx = vec![0usize; free.len()];
                loop {
                    for (k, &i) in free.iter().enumerate() {
                        full[i] = choices[k][idx[k]];
                    }
                    found.push((src, full.clone().into_boxed_slice()));
                    let mut k = 0;
                    while k < idx.len() {
                        idx[k] += 1;
                        if idx[k] < choices[k].len() {
                            break;
                        }
                        idx[k] = 0;
                        k += 1;
                    }
                    if k == idx.len() {
                        break;
                    }
                }
            };
            let mut binding = vec![None; arity];
            if schema.atoms.is_empty() {
                if first_round {
                    emit(&binding);
                }
                continue;
            }
            for pivot in 0..schema.atoms.len() {
                let mut order = vec![pivot];
                order.extend((0..schema.atoms.len()).filter(|&i| i != pivot));
                let ranges = order
                    .iter()
                    .map(|&i| {
                        if i == pivot {
                            (old_end, new_end)
                        } else if i < pivot {
                            (0, old_end)
                        } else {
                            (0, new_end)
                        }
                    })
                    .collect();
                let join = Join { store: &store, schema, order, ranges };
                join.run(0, &mut binding, &mut emit);
            }
        }
        first_round = false;
        old_end = new_end;
        for (src, args) in found {
            if !seen.insert((src, args.clone())) {
                continue;
            }
            // Static parts decide now; fluent literals count as reachable.
            if g.ground_condition(domain, src, &args)? == G::False {
                continue;
            }
            match src {
                Source::Action(ai) => {
                    let action = &domain.actions[ai.index()];
                    let mut full: Vec<ObjectId> = vec![ObjectId(0); action.vars.len()];
                    full[..args.len()].copy_from_slice(&args);
                    let mut lits = Vec::new();
                    let mut cost = 0.0;
                    g.effects(&action.effect, &action.vars, &mut full, &G::True, &mut lits, &mut cost)?;
                    for l in lits {
                        if l.add {
                            store.insert(l.atom);
                        }
                    }
                }
                Source::Rule(r) => store.insert(AtomKey { predicate: domain.derived[r as usize].predicate, args: args.clone() }),
            }
            bindings.push((src, args));
        }
    }

    // Stage 3: instantiate over reachable fluent atoms.
    let mut task = Task { uses_costs: g.uses_costs, ..Task::default() };
    let mut fact_of: HashMap<AtomKey, FactId> = HashMap::new();
    for key in &store.atoms {
        if g.fluent_pred[key.predicate.index()] {
            fact_of.insert(key.clone(), FactId(task.facts.len() as u32));
            task.facts.push(Fact { atom: Some(key.clone()), negated: false });
        }
    }
    let static_atoms = store.atoms.len() - task.facts.len();
    // Fluent atoms never reached are false forever.
    fn settle(g: &G, fact_of: &HashMap<AtomKey, FactId>) -> G {
        match g {
            G::Lit(k, p) if !fact_of.contains_key(k) => {
                if *p {
                    G::False
                } else {
                    G::True
                }
            }
            G::And(xs) => and(xs.iter().map(|x| settle(x, fact_of)).collect()),
            G::Or(xs) => or(xs.iter().map(|x| settle(x, fact_of)).collect()),
            other => other.clone(),
        }
    }
    let too_complex = |span: Span| {
        unsupported(
            "a precondition has too many alternatives after grounding",
            span,
            "split the behavior into simpler ones; its disjunctions multiply out to more than 4096 cases",
        )
    };
    let mut negated_used: HashSet<FactId> = HashSet::new();
    type Lits = Vec<(FactId, bool)>;
    let to_lits = |conj: Vec<(AtomKey, bool)>, fact_of: &HashMap<AtomKey, FactId>| -> Lits {
        conj.into_iter().filter_map(|(k, p)| fact_of.get(&k).map(|&f| (f, p))).collect()
    };
    struct RawOp {
        action: ActionId,
        args: Box<[ObjectId]>,
        pre: Lits,
        add: Vec<FactId>,
        del: Vec<FactId>,
        cond: Vec<(Lits, Vec<FactId>, Vec<FactId>)>,
        cost: u32,
        higher: Vec<(u32, Vec<Vec<GroundLiteral>>)>,
    }
    let mut raw: Vec<RawOp> = Vec::new();
    // (stratum, head, body) per disjunct of a rule's body.
    let mut raw_axioms: Vec<(usize, FactId, Lits)> = Vec::new();
    for (src, args) in &bindings {
        let pre = settle(&g.ground_condition(domain, *src, args)?, &fact_of);
        if pre == G::False {
            continue;
        }
        let ai = match *src {
            Source::Action(ai) => ai,
            Source::Rule(r) => {
                let rule = &domain.derived[r as usize];
                let head = AtomKey { predicate: rule.predicate, args: args.clone() };
                let Some(&head) = fact_of.get(&head) else { continue };
                for conj in dnf(&pre).map_err(|_| too_complex(rule.span))? {
                    let body = to_lits(conj, &fact_of);
                    negated_used.extend(body.iter().filter(|(_, p)| !p).map(|(f, _)| *f));
                    raw_axioms.push((strata[rule.predicate.index()], head, body));
                }
                continue;
            }
        };
        let action = &domain.actions[ai.index()];
        let mut full: Vec<ObjectId> = vec![ObjectId(0); action.vars.len()];
        full[..args.len()].copy_from_slice(args);
        let disjuncts = dnf(&pre).map_err(|_| too_complex(action.span))?;
        let mut lits = Vec::new();
        let mut cost = 0.0;
        g.effects(&action.effect, &action.vars, &mut full, &G::True, &mut lits, &mut cost)?;
        let cost = if g.uses_costs {
            if cost < 0.0 || cost.fract() != 0.0 || cost > u32::MAX as f64 {
                return Err(unsupported(format!("action cost {cost} is not a non-negative whole number"), action.span, "bladec's search uses integer costs"));
            }
            cost as u32
        } else {
            1
        };
        let (mut add, mut del, mut cond) = (Vec::new(), Vec::new(), Vec::new());
        for l in lits {
            let Some(&f) = fact_of.get(&l.atom) else { continue };
            let c = settle(&l.condition, &fact_of);
            if c == G::False {
                continue;
            }
            if c == G::True {
                if l.add {
                    add.push(f)
                } else {
                    del.push(f)
                }
                continue;
            }
            for conj in dnf(&c).map_err(|_| too_complex(action.span))? {
                let conj = to_lits(conj, &fact_of);
                let (a, d) = if l.add { (vec![f], vec![]) } else { (vec![], vec![f]) };
                cond.push((conj, a, d));
            }
        }
        add.sort();
        add.dedup();
        del.sort();
        del.dedup();
        // PDDL applies deletes before adds: an atom both added and deleted stays true.
        del.retain(|f| add.binary_search(f).is_err());
        let mut higher = Vec::new();
        if !opts.all_levels {
            for c in action.preconditions.iter().filter(|c| c.level >= 2) {
                let gf = g.formula(&c.formula, &action.vars, &mut full, true)?;
                let d = dnf(&gf).map_err(|_| too_complex(action.span))?;
                higher.push((c.level, d.into_iter().map(|conj| conj.into_iter().map(|(atom, positive)| GroundLiteral { atom, positive }).collect()).collect()));
            }
        }
        for conj in disjuncts {
            let pre = to_lits(conj, &fact_of);
            for &(f, p) in &pre {
                if !p {
                    negated_used.insert(f);
                }
            }
            for (c, _, _) in &cond {
                for &(f, p) in c {
                    if !p {
                        negated_used.insert(f);
                    }
                }
            }
            raw.push(RawOp { action: ai, args: args.clone(), pre, add: add.clone(), del: del.clone(), cond: cond.clone(), cost, higher: higher.clone() });
        }
    }

    // The goal.
    let mut goal_binding: Vec<ObjectId> = vec![ObjectId(0); problem.goal_vars.len()];
    let goal = settle(&g.formula(&problem.goal, &problem.goal_vars, &mut goal_binding, true)?, &fact_of);
    let goal_dnf = dnf(&goal).map_err(|_| too_complex(problem.goal.span))?;
    let goal_lits: Vec<Lits> = goal_dnf.into_iter().map(|c| to_lits(c, &fact_of)).collect();
    for c in &goal_lits {
        for &(f, p) in c {
            if !p {
                negated_used.insert(f);
            }
        }
    }

    // Stage 4: complements for facts used negatively.
    let mut complement: HashMap<FactId, FactId> = HashMap::new();
    let mut negs: Vec<FactId> = negated_used.into_iter().collect();
    negs.sort();
    for f in negs {
        let id = FactId(task.facts.len() as u32);
        let atom = task.facts[f.index()].atom.clone();
        task.facts.push(Fact { atom, negated: true });
        complement.insert(f, id);
    }
    let positive = |lits: &Lits| -> Vec<FactId> {
        let mut v: Vec<FactId> = lits.iter().map(|&(f, p)| if p { f } else { complement[&f] }).collect();
        v.sort();
        v.dedup();
        v
    };
    let with_complements = |add: &[FactId], del: &[FactId]| -> (Vec<FactId>, Vec<FactId>) {
        let mut a = add.to_vec();
        let mut d = del.to_vec();
        for f in del {
            if let Some(&c) = complement.get(f) {
                a.push(c);
            }
        }
        for f in add {
            if let Some(&c) = complement.get(f) {
                d.push(c);
            }
        }
        a.sort();
        a.dedup();
        d.sort();
        d.dedup();
        d.retain(|f| a.binary_search(f).is_err());
        (a, d)
    };
    for r in raw {
        let (add, del) = with_complements(&r.add, &r.del);
        let cond = r
            .cond
            .iter()
            .map(|(c, a, d)| {
                let (add, del) = with_complements(a, d);
                CondEffect { condition: positive(c), add, del }
            })
            .collect();
        let mut touched: Vec<(FactId, FactId)> = r
            .add
            .iter()
            .chain(&r.del)
            .chain(r.cond.iter().flat_map(|(_, a, d)| a.iter().chain(d)))
            .filter_map(|f| complement.get(f).map(|&c| (*f, c)))
            .collect();
        touched.sort();
        touched.dedup();
        task.ops.push(Operator {
            action: Some(r.action),
            args: r.args.into_vec(),
            pre: positive(&r.pre),
            add,
            del,
            cond,
            cost: r.cost,
            complements: touched,
            higher_levels: r.higher,
        });
    }
    let is_derived = |f: FactId| task.facts[f.index()].atom.as_ref().is_some_and(|a| domain.predicates[a.predicate.index()].derived);
    let derived: Vec<(usize, FactId, Option<FactId>)> = (0..task.facts.len() as u32)
        .map(FactId)
        .filter(|&f| !task.facts[f.index()].negated && is_derived(f))
        .map(|f| (task.facts[f.index()].atom.as_ref().map_or(0, |a| strata[a.predicate.index()]), f, complement.get(&f).copied()))
        .collect();
    let init_set: HashSet<FactId> =
        problem.init.iter().filter_map(|a| fact_of.get(&AtomKey { predicate: a.predicate, args: a.args.clone().into_boxed_slice() }).copied()).collect();
    task.init = init_set.iter().copied().collect();
    for (&f, &c) in &complement {
        // Derived complements come from the axioms, in `initial_state`.
        if !init_set.contains(&f) && !is_derived(f) {
            task.init.push(c);
        }
    }
    task.init.sort();
    let unsolvable = goal_lits.is_empty();
    if goal_lits.len() == 1 {
        task.goal = positive(&goal_lits[0]);
    } else if goal_lits.len() > 1 {
        // A disjunctive goal: one zero-cost operator per disjunct reaches a goal fact.
        let gf = FactId(task.facts.len() as u32);
        task.facts.push(Fact { atom: None, negated: false });
        for c in &goal_lits {
            task.ops.push(Operator {
                action: None,
                args: vec![],
                pre: positive(c),
                add: vec![gf],
                del: vec![],
                cond: vec![],
                cost: 0,
                complements: vec![],
                higher_levels: vec![],
            });
        }
        task.goal = vec![gf];
    }
    let axioms = raw_axioms.into_iter().map(|(s, head, body)| (s, crate::axioms::Axiom { head, body: positive(&body) })).collect();
    task.axioms = crate::axioms::Axioms::new(axioms, derived, task.facts.len());
    let stats = GroundStats { bindings: bindings.len(), reachable_atoms: store.atoms.len(), static_atoms };
    Ok(Grounded { task, stats, unsolvable })
}
