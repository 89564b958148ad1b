//! Stratification of derived predicates (PDDL 2.2): which rules must be
//! final before others may read them under negation. `bladec check` reports
//! rules that cannot be stratified; the planner and the validator evaluate
//! derived predicates stratum by stratum in this order.

use crate::ir::{Domain, Formula, FormulaKind, PredId};

/// The stratum of every derived predicate (by `PredId`; basic predicates
/// get 0), or the predicate on a cycle through negation when the rules
/// cannot be stratified.
pub fn strata(domain: &Domain) -> Result<Vec<usize>, PredId> {
    fn deps(f: &Formula, negated: bool, out: &mut Vec<(PredId, bool)>) {
        match &f.kind {
            FormulaKind::And { args } | FormulaKind::Or { args } => args.iter().for_each(|a| deps(a, negated, out)),
            FormulaKind::Not { arg } => deps(arg, !negated, out),
            FormulaKind::Imply { premise, conclusion } => {
                deps(premise, !negated, out);
                deps(conclusion, negated, out);
            }
            // Grounded, a quantifier is a finite conjunction or disjunction:
            // monotone in its body, so it keeps the body's polarity.
            FormulaKind::Exists { body, .. } | FormulaKind::Forall { body, .. } => deps(body, negated, out),
            FormulaKind::Atom { atom } => out.push((atom.predicate, negated)),
            _ => {}
        }
    }
    let is_derived = |p: PredId| domain.predicates.get(p.index()).is_some_and(|d| d.derived);
    let rule_deps: Vec<Vec<(PredId, bool)>> = domain
        .derived
        .iter()
        .map(|r| {
            let mut d = Vec::new();
            deps(&r.formula, false, &mut d);
            d.retain(|(p, _)| is_derived(*p));
            d
        })
        .collect();
    let mut stratum = vec![0usize; domain.predicates.len()];
    // Strata only rise, and a stratifiable program needs no stratum above
    // the number of rules: beyond it, a cycle through negation is rising.
    let limit = domain.derived.len();
    loop {
        let mut changed = false;
        for (r, rule) in domain.derived.iter().enumerate() {
            let need = rule_deps[r].iter().map(|&(q, neg)| stratum[q.index()] + usize::from(neg)).max().unwrap_or(0);
            let head = rule.predicate.index();
            if need > stratum[head] {
                if need > limit {
                    return Err(rule.predicate);
                }
                stratum[head] = need;
                changed = true;
            }
        }
        if !changed {
            return Ok(stratum);
        }
    }
}
