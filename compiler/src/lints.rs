//! Whole-domain static checks that need the finished IR: self-contradictory
//! effects and preconditions, unused predicates, unreachable visibility,
//! derived predicates that cannot be stratified.

use crate::deps::{achieved, required as needed};
use crate::ir::*;
use bladec_grammar::ast::PredicateKind;
use bladec_grammar::{Code, Diagnostic};

/// The literals asserted directly (through `and` only) by one effect context.
fn direct_literals<'e>(e: &'e Effect, adds: &mut Vec<&'e Atom>, dels: &mut Vec<&'e Atom>, nested: &mut Vec<&'e Effect>) {
    match &e.kind {
        EffectKind::And { args } => args.iter().for_each(|x| direct_literals(x, adds, dels, nested)),
        EffectKind::Add { atom } => adds.push(atom),
        EffectKind::Delete { atom } => dels.push(atom),
        EffectKind::Forall { body, .. } | EffectKind::When { body, .. } => nested.push(body),
        EffectKind::Numeric { .. } | EffectKind::Invalid => {}
    }
}

fn atom_text(d: &Domain, a: &ActionDef, atom: &Atom) -> String {
    let mut s = format!("({}", d.name_of(d.predicates[atom.predicate.index()].name));
    for t in &atom.args {
        s.push(' ');
        s.push_str(match t {
            Term::Var(v) => d.name_of(a.vars[v.index()].name),
            Term::Object(o) => d.constants.get(o.index()).map_or("?", |c| d.name_of(c.name)),
        });
    }
    s.push(')');
    s
}

fn contradictory_effects(d: &Domain, a: &ActionDef, diags: &mut Vec<Diagnostic>) {
    let mut contexts = vec![&a.effect];
    while let Some(ctx) = contexts.pop() {
        let (mut adds, mut dels) = (Vec::new(), Vec::new());
        direct_literals(ctx, &mut adds, &mut dels, &mut contexts);
        for add in &adds {
            if let Some(del) = dels.iter().find(|x| x.same_as(add)) {
                let text = atom_text(d, a, add);
                diags.push(
                    Diagnostic::new(Code::ContradictoryEffect, del.span, format!("the effect of `{}` both adds and deletes `{text}`", d.name_of(a.name)))
                        .label("deleted here")
                        .with_label(add.span, "added here")
                        .help("PDDL applies deletes before adds, so the atom ends up true; if that is intended, drop the delete"),
                );
            }
        }
    }
}

fn conjuncts<'f>(f: &'f Formula, out: &mut Vec<(&'f Atom, bool)>) {
    match &f.kind {
        FormulaKind::And { args } => args.iter().for_each(|x| conjuncts(x, out)),
        FormulaKind::Atom { atom } => out.push((atom, true)),
        FormulaKind::Not { arg } => {
            if let FormulaKind::Atom { atom } = &arg.kind {
                out.push((atom, false));
            }
        }
        _ => {}
    }
}

fn unsatisfiable_preconditions(d: &Domain, a: &ActionDef, diags: &mut Vec<Diagnostic>) {
    // Literals required at any level must hold together when the behavior runs.
    let mut lits = Vec::new();
    for c in &a.preconditions {
        conjuncts(&c.formula, &mut lits);
    }
    for (i, (pos, positive)) in lits.iter().enumerate() {
        if !positive {
            continue;
        }
        if let Some((neg, _)) = lits.iter().enumerate().find(|(j, (x, p))| *j != i && !p && x.same_as(pos)).map(|(_, x)| x) {
            let text = atom_text(d, a, pos);
            diags.push(
                Diagnostic::new(Code::UnsatisfiablePrecondition, neg.span, format!("`{}` requires both `{text}` and its negation", d.name_of(a.name)))
                    .label("required false here")
                    .with_label(pos.span, "required true here")
                    .help("the behavior can never be applied; remove one of the two"),
            );
        }
    }
}

fn unreachable_visibility(d: &Domain, diags: &mut Vec<Diagnostic>) {
    let mut literals = Vec::new();
    for a in &d.actions {
        achieved(&a.effect, &mut literals);
    }
    let added: Vec<PredId> = literals.iter().filter(|(_, positive)| *positive).map(|(atom, _)| atom.predicate).collect();
    for (i, p) in d.predicates.iter().enumerate() {
        let pid = PredId(i as u32);
        if p.kind != PredicateKind::Visibility || added.contains(&pid) || p.derived {
            continue;
        }
        let mut required = false;
        for a in &d.actions {
            let mut atoms = Vec::new();
            for c in &a.preconditions {
                needed(&c.formula, true, &mut atoms);
            }
            required |= atoms.iter().any(|(x, _)| x.predicate == pid);
        }
        if required {
            let name = d.name_of(p.name);
            diags.push(
                Diagnostic::new(Code::UnreachableVisibility, p.span, format!("no behavior can make `{name}` true"))
                    .label("required by preconditions, added by no effect")
                    .help("objects that start out of view can then never be used; give the behaviors that reveal objects (opening a drawer, sliding a door) an optimistic effect such as `(forall (?o - item) (when (in ?o ?d) (visible ?o)))`"),
            );
        }
    }
}

/// Checks on one domain that do not depend on problems.
pub(crate) fn domain_lints(d: &Domain, diags: &mut Vec<Diagnostic>) {
    for a in &d.actions {
        contradictory_effects(d, a, diags);
        unsatisfiable_preconditions(d, a, diags);
    }
    unreachable_visibility(d, diags);
    unstratified_derived(d, diags);
}

/// Derived predicates on a cycle through negation have no PDDL meaning.
fn unstratified_derived(d: &Domain, diags: &mut Vec<Diagnostic>) {
    let Err(p) = crate::strata::strata(d) else { return };
    let name = d.name_of(d.predicates[p.index()].name);
    let Some(rule) = d.derived.iter().find(|r| r.predicate == p) else { return };
    diags.push(
        Diagnostic::new(Code::UnstratifiedDerived, rule.span, format!("derived predicate `{name}` depends on its own negation"))
            .label("this rule reads, under `not`, a predicate that depends on its head")
            .help("PDDL requires derived predicates to be stratified: rewrite the rules so that no predicate is defined through its own negation"),
    );
}

/// Predicates that nothing references (after counting the problems' uses).
pub(crate) fn unused_predicates(d: &Domain, uses: &[u32], diags: &mut Vec<Diagnostic>) {
    for (p, &n) in d.predicates.iter().zip(uses) {
        if n == 0 && !p.derived {
            let name = d.name_of(p.name);
            diags.push(
                Diagnostic::new(Code::UnusedPredicate, p.span, format!("predicate `{name}` is never used"))
                    .label("no behavior, derived predicate or checked problem refers to it")
                    .help("remove it, or use it; if only problems use it, check them together: `bladec check DOMAIN PROBLEM...`"),
            );
        }
    }
}
