//! Annotation to behavior call: which objects fill a proposed behavior's
//! parameters in one annotated segment (`lift_red_block_table` ->
//! `(lift-block-table red-block table)`).
//!
//! Evidence, strongest first: the behavior's `:body` unified with a run of
//! the segment's observed primitives (`(grasp ?block ?table)` against
//! `(grasp red-block table)`); then the objects the label names, given to
//! parameters still open, in order, where their types fit; then the
//! static type literals of the precondition (`(is-block ?b)`) against the
//! demo's `init`. A parameter left with one candidate takes it; one with
//! none or several is [`Open`], and the caller asks the model.

use bladec_compiler::ir::{ActionDef, Domain, Effect, EffectKind, Formula, FormulaKind, Term, TypeId};
use bladec_compiler::types::TypeTable;
use std::collections::BTreeSet;

/// What the mapper knows of one segment.
pub struct Occurrence<'a> {
    /// The demo's objects and their type names.
    pub objects: &'a [(String, String)],
    pub init: &'a [String],
    /// Observed primitives around the segment: (name, args).
    pub primitives: &'a [(String, Vec<String>)],
    /// Objects the label names, in order.
    pub mentions: &'a [String],
}

/// The mapping, or the parameters it could not decide with their candidates.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Mapped {
    Args { args: Vec<String>, how: &'static str },
    Open { partial: Vec<Option<String>>, candidates: Vec<Vec<String>> },
}

/// Predicates no behavior of `domain` changes.
pub fn static_predicates(domain: &Domain) -> BTreeSet<u32> {
    fn changed(e: &Effect, out: &mut BTreeSet<u32>) {
        match &e.kind {
            EffectKind::And { args } => args.iter().for_each(|a| changed(a, out)),
            EffectKind::Add { atom } | EffectKind::Delete { atom } => {
                out.insert(atom.predicate.0);
            }
            EffectKind::Forall { body, .. } | EffectKind::When { body, .. } => changed(body, out),
            _ => {}
        }
    }
    let mut dynamic = BTreeSet::new();
    for a in &domain.actions {
        changed(&a.effect, &mut dynamic);
    }
    (0..domain.predicates.len() as u32).filter(|p| !dynamic.contains(p)).collect()
}

fn type_id(domain: &Domain, name: &str) -> Option<TypeId> {
    domain.types.iter().position(|t| domain.name_of(t.name).eq_ignore_ascii_case(name)).map(|i| TypeId(i as u32))
}

/// Maps one occurrence of `action`.
pub fn map(domain: &Domain, types: &TypeTable, statics: &BTreeSet<u32>, action: &ActionDef, occ: &Occurrence) -> Mapped {
    let params = action.params();
    let fits = |o: &str, p: usize| -> bool {
        let Some((_, ty)) = occ.objects.iter().find(|(n, _)| n.eq_ignore_ascii_case(o)) else { return false };
        match type_id(domain, ty) {
            Some(t) => params[p].types.iter().any(|&u| types.is_subtype(t, u)),
            None => false,
        }
    };
    let mut bound: Vec<Option<String>> = vec![None; params.len()];
    // The strongest evidence used: body, then label, then facts.
    let mut how = "facts";
    // 1. The body against the observed primitives: the first run that unifies.
    if let Some(body) = &action.body {
        let n = body.steps.len();
        'runs: for start in 0..occ.primitives.len().saturating_sub(n.saturating_sub(1)) {
            let mut trial = bound.clone();
            for (step, (name, args)) in body.steps.iter().zip(&occ.primitives[start..start + n]) {
                if !domain.name_of(domain.primitives.primitives[step.primitive.index()].name).eq_ignore_ascii_case(name) {
                    continue 'runs;
                }
                for (t, a) in step.args.iter().zip(args) {
                    let Term::Var(v) = t else { continue };
                    let v = v.index();
                    if v >= params.len() || a.is_empty() {
                        continue;
                    }
                    match &trial[v] {
                        Some(b) if !b.eq_ignore_ascii_case(a) => continue 'runs,
                        Some(_) => {}
                        None if fits(a, v) => trial[v] = Some(a.to_ascii_lowercase()),
                        None => continue 'runs,
                    }
                }
            }
            if trial.iter().any(Option::is_some) {
                how = "body";
            }
            bound = trial;
            break;
        }
    }
    // 2. The label's objects, in order, to the open parameters they fit.
    for m in occ.mentions {
        if bound.iter().flatten().any(|b| b.eq_ignore_ascii_case(m)) {
            continue;
        }
        if let Some(p) = (0..params.len()).find(|&p| bound[p].is_none() && fits(m, p) && statically_ok(domain, statics, action, occ, p, m)) {
            bound[p] = Some(m.to_ascii_lowercase());
            if how == "facts" {
                how = "label";
            }
        }
    }
    // 3. Static literals narrow what is left.
    let mut candidates = Vec::with_capacity(params.len());
    for (p, b) in bound.iter().enumerate() {
        let c: Vec<String> = match b {
            Some(b) => vec![b.clone()],
            None => {
                occ.objects.iter().map(|(n, _)| n.to_ascii_lowercase()).filter(|o| fits(o, p) && statically_ok(domain, statics, action, occ, p, o)).collect()
            }
        };
        candidates.push(c);
    }
    if candidates.iter().all(|c| c.len() == 1) {
        let args = candidates.into_iter().map(|mut c| c.remove(0)).collect();
        return Mapped::Args { args, how };
    }
    Mapped::Open { partial: bound, candidates }
}

/// Whether `object` in parameter `p` satisfies every positive unary static
/// literal of the precondition about `p` that the demo's init can decide
/// (the init mentions that predicate).
fn statically_ok(domain: &Domain, statics: &BTreeSet<u32>, action: &ActionDef, occ: &Occurrence, p: usize, object: &str) -> bool {
    let mut preds = Vec::new();
    for c in &action.preconditions {
        unary_literals(&c.formula, p as u32, &mut preds);
    }
    preds.into_iter().filter(|q| statics.contains(q)).all(|q| {
        let name = domain.name_of(domain.predicates[q as usize].name).to_ascii_lowercase();
        let prefix = format!("({name} ");
        let known: Vec<&String> = occ.init.iter().filter(|a| a.to_ascii_lowercase().starts_with(&prefix)).collect();
        known.is_empty() || known.iter().any(|a| a.to_ascii_lowercase() == format!("({name} {})", object.to_ascii_lowercase()))
    })
}

/// Predicates of the positive top-level literals `(q ?p)` in `f`.
fn unary_literals(f: &Formula, p: u32, out: &mut Vec<u32>) {
    match &f.kind {
        FormulaKind::And { args } => args.iter().for_each(|a| unary_literals(a, p, out)),
        FormulaKind::Atom { atom } if atom.args.len() == 1 && matches!(atom.args[0], Term::Var(v) if v.0 == p) => out.push(atom.predicate.0),
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bladec_compiler::{check, FileId, Input};

    const LIB: &str = "(define (domain d) (:requirements :strips :typing :negative-preconditions :blade) (:types item)
      (:predicates (is-led ?x - item) (is-bulb ?x - item) (on ?x - item) (off ?x - item))
      (:action press :parameters (?x - item) :precondition (and (is-bulb ?x) (off ?x)) :effect (and (on ?x) (not (off ?x))) :body (then (close) (push ?x) (open))))";

    fn mapped(primitives: &[(&str, &[&str])], mentions: &[&str], init: &[&str]) -> Mapped {
        let a = check(Input { file: FileId(1), text: LIB }, &[]);
        let d = a.domain.expect("lowers");
        let objects: Vec<(String, String)> = ["led", "bulb"].iter().map(|o| (o.to_string(), "item".to_string())).collect();
        let prims: Vec<(String, Vec<String>)> = primitives.iter().map(|(n, a)| (n.to_string(), a.iter().map(|x| x.to_string()).collect())).collect();
        let mentions: Vec<String> = mentions.iter().map(|m| m.to_string()).collect();
        let init: Vec<String> = init.iter().map(|m| m.to_string()).collect();
        let occ = Occurrence { objects: &objects, init: &init, primitives: &prims, mentions: &mentions };
        map(&d, &TypeTable::new(&d.types), &static_predicates(&d), &d.actions[0], &occ)
    }

    #[test]
    fn the_body_the_label_and_the_facts_decide_in_that_order() {
        let by_body = mapped(&[("close", &[]), ("push", &["bulb"]), ("open", &[])], &["led"], &[]);
        assert_eq!(by_body, Mapped::Args { args: vec!["bulb".into()], how: "body" }, "the observed push outweighs the label");
        let by_label = mapped(&[("close", &[]), ("push", &[]), ("open", &[])], &["bulb"], &[]);
        assert_eq!(by_label, Mapped::Args { args: vec!["bulb".into()], how: "label" });
        let by_facts = mapped(&[("close", &[]), ("push", &[]), ("open", &[])], &[], &["(is-bulb bulb)", "(is-led led)"]);
        assert_eq!(by_facts, Mapped::Args { args: vec!["bulb".into()], how: "facts" }, "is-bulb is static: only the bulb fits");
    }

    #[test]
    fn what_nothing_decides_is_left_open_with_its_candidates() {
        // A push segmented without its object, a label that names none, no facts.
        let open = mapped(&[("close", &[]), ("push", &[]), ("open", &[])], &[], &[]);
        assert_eq!(open, Mapped::Open { partial: vec![None], candidates: vec![vec!["led".into(), "bulb".into()]] });
    }
}
