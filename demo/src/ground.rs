//! Grounding a behavior's preconditions and effects with a segment's
//! arguments over the demo's objects, and three-valued (Kleene) evaluation
//! over a partial map atom -> value.
//!
//! Formulas are brought into negation normal form while grounding:
//! `exists` becomes a disjunction and `forall` a conjunction over the
//! objects of the variables' types, `imply` becomes `(or (not p) q)`,
//! equality is decided at once, and numeric comparisons are unknown.

use super::world::{DomainIndex, World};
use bladec_compiler::ir::{ActionDef, Effect, EffectKind, Formula, FormulaKind, Term, VarId};

/// A truth value that may be unknown.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tri {
    True,
    False,
    Unknown,
}

impl Tri {
    pub fn from_bool(b: bool) -> Tri {
        if b {
            Tri::True
        } else {
            Tri::False
        }
    }
}

/// A ground condition in negation normal form.
#[derive(Clone, Debug, PartialEq)]
pub enum Cond {
    /// `atom` must have `value`.
    Lit {
        atom: u32,
        value: bool,
    },
    /// `(= left right)` (or its negation when `!value`), already decided.
    Eq {
        left: u32,
        right: u32,
        value: bool,
    },
    /// A numeric comparison: never known from the demo.
    Numeric,
    And(Vec<Cond>),
    Or(Vec<Cond>),
}

/// The value of each atom seen so far; `None` = unknown.
pub trait Lookup {
    fn value(&self, atom: u32) -> Option<bool>;
}

impl Cond {
    pub fn eval(&self, map: &impl Lookup) -> Tri {
        match self {
            Cond::Lit { atom, value } => match map.value(*atom) {
                Some(v) => Tri::from_bool(v == *value),
                None => Tri::Unknown,
            },
            Cond::Eq { left, right, value } => Tri::from_bool((left == right) == *value),
            Cond::Numeric => Tri::Unknown,
            Cond::And(cs) => {
                let mut out = Tri::True;
                for c in cs {
                    match c.eval(map) {
                        Tri::False => return Tri::False,
                        Tri::Unknown => out = Tri::Unknown,
                        Tri::True => {}
                    }
                }
                out
            }
            Cond::Or(cs) => {
                let mut out = Tri::False;
                for c in cs {
                    match c.eval(map) {
                        Tri::True => return Tri::True,
                        Tri::Unknown => out = Tri::Unknown,
                        Tri::False => {}
                    }
                }
                out
            }
        }
    }

    /// Lowercase text with single spaces: `(not (lifted red-block))`.
    pub fn text(&self, ix: &DomainIndex, world: &World) -> String {
        match self {
            Cond::Lit { atom, value: true } => world.atom_text(ix, *atom),
            Cond::Lit { atom, value: false } => format!("(not {})", world.atom_text(ix, *atom)),
            Cond::Eq { left, right, value } => {
                let eq = format!("(= {} {})", world.object_name(*left), world.object_name(*right));
                if *value {
                    eq
                } else {
                    format!("(not {eq})")
                }
            }
            Cond::Numeric => "(numeric comparison)".into(),
            Cond::And(cs) | Cond::Or(cs) => {
                let op = if matches!(self, Cond::And(_)) { "and" } else { "or" };
                let parts: Vec<String> = cs.iter().map(|c| c.text(ix, world)).collect();
                if parts.is_empty() {
                    format!("({op})")
                } else {
                    format!("({op} {})", parts.join(" "))
                }
            }
        }
    }

    /// Every atom the condition mentions.
    pub fn atoms(&self, out: &mut Vec<u32>) {
        match self {
            Cond::Lit { atom, .. } => out.push(*atom),
            Cond::And(cs) | Cond::Or(cs) => cs.iter().for_each(|c| c.atoms(out)),
            Cond::Eq { .. } | Cond::Numeric => {}
        }
    }
}

/// Binds an action's variables (parameters first, then quantified ones).
pub struct Grounder<'a, 'd> {
    pub ix: &'a DomainIndex<'d>,
    pub action: &'a ActionDef,
    binding: Vec<u32>,
    key: Vec<u32>,
}

const UNBOUND: u32 = u32::MAX;

impl<'a, 'd> Grounder<'a, 'd> {
    pub fn new(ix: &'a DomainIndex<'d>, action: &'a ActionDef, args: &[u32]) -> Self {
        let mut binding = vec![UNBOUND; action.vars.len()];
        binding[..args.len()].copy_from_slice(args);
        Grounder { ix, action, binding, key: Vec::with_capacity(4) }
    }

    fn term(&self, world: &World, t: Term) -> u32 {
        match t {
            Term::Var(v) => self.binding[v.index()],
            Term::Object(o) => world.constants.get(o.index()).copied().unwrap_or(UNBOUND),
        }
    }

    /// The precondition of every level, flattened into its top-level
    /// conjuncts, each tagged with its level.
    pub fn preconditions(&mut self, world: &mut World, out: &mut Vec<(u32, Cond)>) {
        let action = self.action;
        for lc in &action.preconditions {
            self.conjuncts(world, &lc.formula, false, lc.level, out);
        }
    }

    /// Pushes the conjuncts of `f` (negated when `neg`) without building the
    /// conjunction itself: most preconditions are conjunctions of literals,
    /// some under `forall` or `(not (exists ...))`.
    fn conjuncts(&mut self, world: &mut World, f: &Formula, neg: bool, level: u32, out: &mut Vec<(u32, Cond)>) {
        match &f.kind {
            FormulaKind::And { args } if !neg => args.iter().for_each(|a| self.conjuncts(world, a, neg, level, out)),
            FormulaKind::Or { args } if neg => args.iter().for_each(|a| self.conjuncts(world, a, neg, level, out)),
            FormulaKind::Not { arg } => self.conjuncts(world, arg, !neg, level, out),
            FormulaKind::Imply { premise, conclusion } if neg => {
                self.conjuncts(world, premise, false, level, out);
                self.conjuncts(world, conclusion, true, level, out);
            }
            FormulaKind::Forall { vars, body } if !neg => self.each_binding(world, vars, &mut |g, w| g.conjuncts(w, body, neg, level, out)),
            FormulaKind::Exists { vars, body } if neg => self.each_binding(world, vars, &mut |g, w| g.conjuncts(w, body, neg, level, out)),
            _ => {
                let c = self.formula(world, f, neg);
                flatten_and(c, level, out);
            }
        }
    }

    /// A body step's arguments, ground.
    pub fn terms(&self, world: &World, terms: &[Term]) -> Vec<u32> {
        terms.iter().map(|&t| self.term(world, t)).collect()
    }

    pub fn formula(&mut self, world: &mut World, f: &Formula, neg: bool) -> Cond {
        match &f.kind {
            FormulaKind::And { args } | FormulaKind::Or { args } => {
                let conj = matches!(f.kind, FormulaKind::And { .. }) != neg;
                let parts = args.iter().map(|a| self.formula(world, a, neg)).collect();
                junction(conj, parts)
            }
            FormulaKind::Not { arg } => self.formula(world, arg, !neg),
            FormulaKind::Imply { premise, conclusion } => {
                let p = self.formula(world, premise, !neg);
                let c = self.formula(world, conclusion, neg);
                if neg {
                    Cond::And(vec![p, c])
                } else {
                    Cond::Or(vec![p, c])
                }
            }
            FormulaKind::Exists { vars, body } | FormulaKind::Forall { vars, body } => {
                let conj = matches!(f.kind, FormulaKind::Forall { .. }) != neg;
                let mut parts = Vec::new();
                self.each_binding(world, vars, &mut |g, w| parts.push(g.formula(w, body, neg)));
                junction(conj, parts)
            }
            FormulaKind::Atom { atom } => {
                self.key.clear();
                self.key.push(atom.predicate.0);
                for &t in &atom.args {
                    let o = self.term(world, t);
                    self.key.push(o);
                }
                Cond::Lit { atom: world.atom(&self.key), value: !neg }
            }
            FormulaKind::Equal { left, right } => Cond::Eq { left: self.term(world, *left), right: self.term(world, *right), value: !neg },
            FormulaKind::Compare { .. } => Cond::Numeric,
            // Unresolved input was reported by the checker; such a domain is
            // not verified, but be safe: an impossible condition.
            FormulaKind::Invalid => Cond::Or(Vec::new()),
        }
    }

    /// Calls `f` once per assignment of `vars` to objects of their types.
    fn each_binding(&mut self, world: &mut World, vars: &[VarId], f: &mut dyn FnMut(&mut Self, &mut World)) {
        let Some((&first, rest)) = vars.split_first() else {
            f(self, world);
            return;
        };
        let types = &self.action.vars[first.index()].types;
        let entry = world.objects_of(&self.ix.types, types);
        let mut k = 0;
        while let Some(o) = world.typed_object(entry, k) {
            self.binding[first.index()] = o;
            self.each_binding(world, rest, f);
            k += 1;
        }
        self.binding[first.index()] = UNBOUND;
    }

    /// The effect as ground updates `(condition, atom, value)`; the condition
    /// is `None` when unconditional.
    pub fn effects(&mut self, world: &mut World, out: &mut Vec<Update>) {
        let action = self.action;
        self.effect(world, &action.effect, None, out);
    }

    fn effect(&mut self, world: &mut World, e: &Effect, cond: Option<&Cond>, out: &mut Vec<Update>) {
        match &e.kind {
            EffectKind::And { args } => args.iter().for_each(|a| self.effect(world, a, cond, out)),
            EffectKind::Add { atom } | EffectKind::Delete { atom } => {
                self.key.clear();
                self.key.push(atom.predicate.0);
                for &t in &atom.args {
                    let o = self.term(world, t);
                    self.key.push(o);
                }
                out.push(Update { atom: world.atom(&self.key), value: matches!(e.kind, EffectKind::Add { .. }), condition: cond.cloned() });
            }
            EffectKind::Forall { vars, body } => {
                self.each_binding(world, vars, &mut |g, w| g.effect(w, body, cond, out));
            }
            EffectKind::When { condition, body } => {
                let c = self.formula(world, condition, false);
                let c = match cond {
                    Some(outer) => Cond::And(vec![outer.clone(), c]),
                    None => c,
                };
                self.effect(world, body, Some(&c), out);
            }
            // Numeric fluents are not tracked by the demo-side algorithms.
            EffectKind::Numeric { .. } | EffectKind::Invalid => {}
        }
    }
}

/// One ground effect.
#[derive(Clone, Debug, PartialEq)]
pub struct Update {
    pub atom: u32,
    pub value: bool,
    pub condition: Option<Cond>,
}

/// A conjunction or disjunction; one part stands for itself.
fn junction(conj: bool, mut parts: Vec<Cond>) -> Cond {
    if parts.len() == 1 {
        return parts.pop().unwrap_or(Cond::Numeric);
    }
    if conj {
        Cond::And(parts)
    } else {
        Cond::Or(parts)
    }
}

fn flatten_and(c: Cond, level: u32, out: &mut Vec<(u32, Cond)>) {
    match c {
        Cond::And(parts) => parts.into_iter().for_each(|p| flatten_and(p, level, out)),
        other => out.push((level, other)),
    }
}
