//! Two behavior libraries compared up to renaming: does a proposed library
//! say what a reference one says? Behaviors are matched by their effects
//! and bodies; parameters correspond by position (their names do not
//! matter, their types do); predicates, primitives, types and constants
//! correspond by name; quantified variables by where they are bound.
//! Conjunctions compare as sets. Behaviors whose effects and bodies agree
//! are told apart by their preconditions (`turn-on-led` and
//! `turn-on-lightbulb` differ only there), which are compared and
//! reported but not required to agree.

use bladec_compiler::ir::{ActionDef, Domain, Effect, EffectKind, Formula, FormulaKind, Term, VarId};
use serde::Serialize;
use std::collections::{BTreeMap, BTreeSet};

/// One behavior of the reference and the candidate behavior that says the same.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Matched {
    pub reference: String,
    pub candidate: String,
    /// The preconditions agree too (every level, up to renaming).
    pub same_precondition: bool,
}

#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Comparison {
    pub matched: Vec<Matched>,
    /// Reference behaviors no candidate behavior matches, with the nearest
    /// candidate's difference where one has the same body.
    pub missing: Vec<String>,
    /// Candidate behaviors that match no reference behavior.
    pub extra: Vec<String>,
}

impl Comparison {
    /// The reference behaviors matched, by name.
    pub fn matched_names(&self) -> BTreeSet<&str> {
        self.matched.iter().map(|m| m.reference.as_str()).collect()
    }
}

/// A behavior in canonical text: what must agree, and the preconditions.
struct Canonical {
    name: String,
    /// Parameter types by position, the effect, the body.
    key: String,
    effect: String,
    body: String,
    /// Top-level precondition conjuncts per level.
    precondition: BTreeSet<String>,
}

/// Canonical names of variables in scope: parameters `?0`, `?1`, ...;
/// quantified ones `?q{depth}.{k}`.
struct Scope<'d> {
    d: &'d Domain,
    a: &'d ActionDef,
    names: BTreeMap<u32, String>,
    depth: usize,
}

impl<'d> Scope<'d> {
    fn new(d: &'d Domain, a: &'d ActionDef) -> Self {
        let names = (0..a.arity).map(|i| (i, format!("?{i}"))).collect();
        Scope { d, a, names, depth: 0 }
    }

    fn term(&self, t: &Term) -> String {
        match t {
            Term::Var(v) => self.names.get(&v.0).cloned().unwrap_or_else(|| format!("?free{}", v.0)),
            Term::Object(o) => self.d.name_of(self.d.constants[o.index()].name).to_ascii_lowercase(),
        }
    }

    fn types(&self, v: VarId) -> String {
        let mut t: Vec<String> = self.a.vars[v.index()].types.iter().map(|t| self.d.name_of(self.d.types[t.index()].name).to_ascii_lowercase()).collect();
        t.sort();
        t.join("|")
    }

    /// `f` with the variables `vars` bound one level deeper.
    fn bind<T>(&mut self, vars: &[VarId], f: impl FnOnce(&mut Self) -> T) -> (String, T) {
        self.depth += 1;
        let mut decl = Vec::new();
        let saved: Vec<(u32, Option<String>)> = vars.iter().map(|v| (v.0, self.names.get(&v.0).cloned())).collect();
        for (k, v) in vars.iter().enumerate() {
            let name = format!("?q{}.{k}", self.depth);
            decl.push(format!("{name} - {}", self.types(*v)));
            self.names.insert(v.0, name);
        }
        let out = f(self);
        for (v, old) in saved {
            match old {
                Some(o) => self.names.insert(v, o),
                None => self.names.remove(&v),
            };
        }
        self.depth -= 1;
        (decl.join(" "), out)
    }

    fn atom(&self, atom: &bladec_compiler::ir::Atom) -> String {
        let mut s = format!("({}", self.d.name_of(self.d.predicates[atom.predicate.index()].name).to_ascii_lowercase());
        for t in &atom.args {
            s.push(' ');
            s.push_str(&self.term(t));
        }
        s.push(')');
        s
    }

    /// Conjuncts of `f` (flattened `and`s), each canonical, sorted.
    fn conjuncts(&mut self, f: &Formula) -> BTreeSet<String> {
        match &f.kind {
            FormulaKind::And { args } => args.iter().flat_map(|a| self.conjuncts(a)).collect(),
            _ => [self.formula(f)].into(),
        }
    }

    fn formula(&mut self, f: &Formula) -> String {
        match &f.kind {
            FormulaKind::And { .. } => format!("(and {})", self.conjuncts(f).into_iter().collect::<Vec<_>>().join(" ")),
            FormulaKind::Or { args } => {
                let parts: BTreeSet<String> = args.iter().map(|a| self.formula(a)).collect();
                format!("(or {})", parts.into_iter().collect::<Vec<_>>().join(" "))
            }
            FormulaKind::Not { arg } => format!("(not {})", self.formula(arg)),
            FormulaKind::Imply { premise, conclusion } => format!("(imply {} {})", self.formula(premise), self.formula(conclusion)),
            FormulaKind::Exists { vars, body } => {
                let (decl, b) = self.bind(vars, |s| s.formula(body));
                format!("(exists ({decl}) {b})")
            }
            FormulaKind::Forall { vars, body } => {
                let (decl, b) = self.bind(vars, |s| s.formula(body));
                format!("(forall ({decl}) {b})")
            }
            FormulaKind::Atom { atom } => self.atom(atom),
            FormulaKind::Equal { left, right } => {
                let mut pair = [self.term(left), self.term(right)];
                pair.sort();
                format!("(= {} {})", pair[0], pair[1])
            }
            // Numeric comparisons keep their debug form: CALVIN-like
            // libraries have none, and any difference shows.
            FormulaKind::Compare { cmp, left, right } => format!("(compare {cmp:?} {left:?} {right:?})"),
            FormulaKind::Invalid => "(invalid)".into(),
        }
    }

    fn effects(&mut self, e: &Effect) -> BTreeSet<String> {
        match &e.kind {
            EffectKind::And { args } => args.iter().flat_map(|a| self.effects(a)).collect(),
            _ => [self.effect(e)].into(),
        }
    }

    fn effect(&mut self, e: &Effect) -> String {
        match &e.kind {
            EffectKind::And { .. } => format!("(and {})", self.effects(e).into_iter().collect::<Vec<_>>().join(" ")),
            EffectKind::Add { atom } => self.atom(atom),
            EffectKind::Delete { atom } => format!("(not {})", self.atom(atom)),
            EffectKind::Forall { vars, body } => {
                let (decl, b) = self.bind(vars, |s| s.effect(body));
                format!("(forall ({decl}) {b})")
            }
            EffectKind::When { condition, body } => format!("(when {} {})", self.formula(condition), self.effect(body)),
            EffectKind::Numeric { assign, fluent, value } => format!("(numeric {assign:?} {fluent:?} {value:?})"),
            EffectKind::Invalid => "(invalid)".into(),
        }
    }
}

fn canonical(d: &Domain, a: &ActionDef) -> Canonical {
    let mut s = Scope::new(d, a);
    let params: Vec<String> = (0..a.arity).map(|i| s.types(VarId(i))).collect();
    let effect = s.effects(&a.effect).into_iter().collect::<Vec<_>>().join(" ");
    let body = a
        .body
        .iter()
        .flat_map(|b| &b.steps)
        .map(|st| {
            let mut x = format!("({}", d.name_of(d.primitives.primitives[st.primitive.index()].name).to_ascii_lowercase());
            for t in &st.args {
                x.push(' ');
                x.push_str(&s.term(t));
            }
            x + ")"
        })
        .collect::<Vec<_>>()
        .join(" ");
    let mut precondition = BTreeSet::new();
    for c in &a.preconditions {
        for p in s.conjuncts(&c.formula) {
            precondition.insert(format!("{}:{p}", c.level));
        }
    }
    Canonical { name: d.name_of(a.name).to_string(), key: format!("({}) {effect} | {body}", params.join(" ")), effect, body, precondition }
}

/// Compares `candidate` with `reference`.
pub fn compare(reference: &Domain, candidate: &Domain) -> Comparison {
    let refs: Vec<Canonical> = reference.actions.iter().map(|a| canonical(reference, a)).collect();
    let cands: Vec<Canonical> = candidate.actions.iter().map(|a| canonical(candidate, a)).collect();
    // Pairs with the same key, the most shared precondition conjuncts first.
    let mut pairs: Vec<(usize, usize, usize)> = Vec::new();
    for (i, r) in refs.iter().enumerate() {
        for (j, c) in cands.iter().enumerate() {
            if r.key == c.key {
                pairs.push((r.precondition.intersection(&c.precondition).count(), i, j));
            }
        }
    }
    pairs.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let (mut ref_used, mut cand_used) = (vec![false; refs.len()], vec![false; cands.len()]);
    let mut out = Comparison::default();
    for (_, i, j) in pairs {
        if ref_used[i] || cand_used[j] {
            continue;
        }
        ref_used[i] = true;
        cand_used[j] = true;
        out.matched.push(Matched {
            reference: refs[i].name.clone(),
            candidate: cands[j].name.clone(),
            same_precondition: refs[i].precondition == cands[j].precondition,
        });
    }
    out.matched.sort_by(|a, b| a.reference.cmp(&b.reference));
    for (i, r) in refs.iter().enumerate().filter(|(i, _)| !ref_used[*i]) {
        let _ = i;
        // The nearest candidate: one with the same body, if any, shows what differs.
        let near = cands.iter().enumerate().find(|(j, c)| !cand_used[*j] && c.body == r.body && c.effect != r.effect);
        out.missing.push(match near {
            Some((_, c)) => format!("{}: `{}` has its body, but its effect is {} where the reference's is {}", r.name, c.name, c.effect, r.effect),
            None => r.name.clone(),
        });
    }
    out.extra = cands.iter().enumerate().filter(|(j, _)| !cand_used[*j]).map(|(_, c)| c.name.clone()).collect();
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use bladec_compiler::{check, FileId, Input};

    fn domain(text: &str) -> Domain {
        let a = check(Input { file: FileId(1), text }, &[]);
        assert_eq!(a.error_count(), 0, "{:?}", a.diagnostics);
        a.domain.expect("lowers")
    }

    const HEAD: &str = "(define (domain d) (:requirements :strips :typing :negative-preconditions :conditional-effects :blade) (:types item)
      (:predicates (is-led ?x - item) (is-bulb ?x - item) (on ?x - item) (off ?x - item) (in ?x - item ?y - item) (vis ?x - item))";

    #[test]
    fn renamed_behaviors_match_and_twins_are_told_apart_by_preconditions() {
        let reference = domain(&format!(
            "{HEAD}
            (:action turn-on-led :parameters (?l - item) :precondition (and (is-led ?l) (off ?l)) :effect (and (on ?l) (not (off ?l))) :body (then (close) (push ?l) (open)))
            (:action turn-on-bulb :parameters (?b - item) :precondition (and (is-bulb ?b) (off ?b)) :effect (and (on ?b) (not (off ?b))) :body (then (close) (push ?b) (open)))
            (:action open-it :parameters (?d - item) :precondition (off ?d) :effect (and (on ?d) (forall (?o - item) (when (in ?o ?d) (vis ?o)))) :body (then (close) (push ?d) (open))))"
        ));
        // Names, parameter names, conjunct order and bound variables differ.
        let candidate = domain(&format!(
            "{HEAD}
            (:action b2 :parameters (?x - item) :precondition (and (off ?x) (is-bulb ?x)) :effect (and (not (off ?x)) (on ?x)) :body (then (close) (push ?x) (open)))
            (:action b1 :parameters (?y - item) :precondition (and (is-led ?y) (off ?y)) :effect (and (not (off ?y)) (on ?y)) :body (then (close) (push ?y) (open)))
            (:action b3 :parameters (?z - item) :precondition (off ?z) :effect (and (forall (?k - item) (when (in ?k ?z) (vis ?k))) (on ?z)) :body (then (close) (push ?z) (open))))"
        ));
        let c = compare(&reference, &candidate);
        assert!(c.missing.is_empty() && c.extra.is_empty(), "{c:?}");
        let pairs: Vec<(&str, &str, bool)> = c.matched.iter().map(|m| (m.reference.as_str(), m.candidate.as_str(), m.same_precondition)).collect();
        assert_eq!(pairs, [("open-it", "b3", true), ("turn-on-bulb", "b2", true), ("turn-on-led", "b1", true)]);
    }

    #[test]
    fn a_missing_effect_or_a_swapped_argument_is_a_difference() {
        let reference = domain(&format!(
            "{HEAD} (:action put :parameters (?x - item ?y - item) :precondition (on ?x) :effect (and (in ?x ?y) (not (on ?x))) :body (then (place ?x ?y))))"
        ));
        let dropped =
            domain(&format!("{HEAD} (:action put :parameters (?x - item ?y - item) :precondition (on ?x) :effect (in ?x ?y) :body (then (place ?x ?y))))"));
        let c = compare(&reference, &dropped);
        assert_eq!(c.extra, ["put"]);
        assert!(c.missing[0].contains("has its body, but its effect is (in ?0 ?1) where the reference's is (in ?0 ?1) (not (on ?0))"), "{c:?}");
        let swapped = domain(&format!(
            "{HEAD} (:action put :parameters (?y - item ?x - item) :precondition (on ?x) :effect (and (in ?x ?y) (not (on ?x))) :body (then (place ?x ?y))))"
        ));
        assert_eq!(compare(&reference, &swapped).matched.len(), 0, "parameters correspond by position");
        let other_pre = domain(&format!(
            "{HEAD} (:action put :parameters (?x - item ?y - item) :precondition (and (on ?x) (vis ?x)) :effect (and (in ?x ?y) (not (on ?x))) :body (then (place ?x ?y))))"
        ));
        let c = compare(&reference, &other_pre);
        assert_eq!(c.matched, [Matched { reference: "put".into(), candidate: "put".into(), same_precondition: false }]);
    }
}
