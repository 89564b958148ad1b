//! Evaluating a lifted formula (the problem's goal) on a set of true atoms,
//! quantifiers ranging over the problem's objects of their types.

use crate::behavior::AtomSet;
use crate::vocab::Vocabulary;
use bladec_compiler::ir::{Formula, FormulaKind, ObjectId, Term, VarDef, VarId};
use bladec_planner::task::AtomKey;

/// `None` when the formula has a part that cannot be decided over atoms
/// (numeric comparisons, invalid nodes).
pub fn eval(f: &Formula, vars: &[VarDef], vocab: &Vocabulary, atoms: &AtomSet) -> Option<bool> {
    let mut binding = vec![ObjectId(0); vars.len()];
    go(f, vars, vocab, atoms, &mut binding)
}

fn term(t: Term, binding: &[ObjectId]) -> ObjectId {
    match t {
        Term::Var(v) => binding[v.index()],
        Term::Object(o) => o,
    }
}

fn go(f: &Formula, vars: &[VarDef], vocab: &Vocabulary, atoms: &AtomSet, binding: &mut Vec<ObjectId>) -> Option<bool> {
    Some(match &f.kind {
        FormulaKind::And { args } => {
            for a in args {
                if !go(a, vars, vocab, atoms, binding)? {
                    return Some(false);
                }
            }
            true
        }
        FormulaKind::Or { args } => {
            for a in args {
                if go(a, vars, vocab, atoms, binding)? {
                    return Some(true);
                }
            }
            false
        }
        FormulaKind::Not { arg } => !go(arg, vars, vocab, atoms, binding)?,
        FormulaKind::Imply { premise, conclusion } => !go(premise, vars, vocab, atoms, binding)? || go(conclusion, vars, vocab, atoms, binding)?,
        FormulaKind::Exists { vars: qv, body } => quantify(qv, body, vars, vocab, atoms, binding, true)?,
        FormulaKind::Forall { vars: qv, body } => quantify(qv, body, vars, vocab, atoms, binding, false)?,
        FormulaKind::Atom { atom } => atoms.contains(&AtomKey::bind(atom, binding)),
        FormulaKind::Equal { left, right } => term(*left, binding) == term(*right, binding),
        FormulaKind::Compare { .. } | FormulaKind::Invalid => return None,
    })
}

/// `exists` when `any`, else `forall`.
fn quantify(qv: &[VarId], body: &Formula, vars: &[VarDef], vocab: &Vocabulary, atoms: &AtomSet, binding: &mut Vec<ObjectId>, any: bool) -> Option<bool> {
    let Some((&first, rest)) = qv.split_first() else { return go(body, vars, vocab, atoms, binding) };
    if binding.len() <= first.index() {
        binding.resize(first.index() + 1, ObjectId(0));
    }
    for o in vocab.objects_of(&vars[first.index()].types) {
        binding[first.index()] = o;
        if quantify(rest, body, vars, vocab, atoms, binding, any)? == any {
            return Some(any);
        }
    }
    Some(!any)
}
