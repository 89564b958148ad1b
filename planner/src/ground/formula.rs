//! Ground formulas in negation normal form and their disjunctive normal
//! form: what a precondition, an effect condition or a goal becomes once
//! its variables are bound and its static atoms decided.

use crate::task::AtomKey;

/// A ground formula in negation normal form.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub(crate) enum G {
    True,
    False,
    Lit(AtomKey, bool),
    And(Vec<G>),
    Or(Vec<G>),
}

/// A conjunction of ground literals (atom, positive).
pub(crate) type Conj = Vec<(AtomKey, bool)>;

pub(crate) fn and(parts: Vec<G>) -> G {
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

pub(crate) fn or(parts: Vec<G>) -> G {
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

impl G {
    /// Decides every literal `known` has an answer for (`Some(value)`),
    /// keeping the others.
    pub(crate) fn settle(&self, known: &impl Fn(&AtomKey) -> Option<bool>) -> G {
        match self {
            G::Lit(k, p) => match known(k) {
                Some(v) if v == *p => G::True,
                Some(_) => G::False,
                None => self.clone(),
            },
            G::And(xs) => and(xs.iter().map(|x| x.settle(known)).collect()),
            G::Or(xs) => or(xs.iter().map(|x| x.settle(known)).collect()),
            other => other.clone(),
        }
    }
}

/// DNF disjuncts beyond this are refused rather than exploding memory.
pub(crate) const MAX_DISJUNCTS: usize = 4096;

/// Disjunctive normal form: a list of conjunctions of literals. `[]` is
/// false, `[[]]` is true. Contradictory conjunctions are dropped. `Err`
/// when more than [`MAX_DISJUNCTS`] would be needed.
pub(crate) fn dnf(g: &G) -> Result<Vec<Conj>, ()> {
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
            let mut acc: Vec<Conj> = vec![vec![]];
            for x in xs {
                let d = dnf(x)?;
                let mut next = Vec::with_capacity(acc.len() * d.len());
                for a in &acc {
                    for b in &d {
                        if let Some(c) = conjoin(a, b) {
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

/// `a` and `b` as one conjunction; `None` if they contradict each other.
fn conjoin(a: &Conj, b: &Conj) -> Option<Conj> {
    let mut c = a.clone();
    for lit in b {
        if c.iter().any(|(k, p)| k == &lit.0 && *p != lit.1) {
            return None;
        }
        if !c.contains(lit) {
            c.push(lit.clone());
        }
    }
    Some(c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use bladec_compiler::ir::{ObjectId, PredId};

    fn lit(p: u32, positive: bool) -> G {
        G::Lit(AtomKey::new(PredId(p), vec![ObjectId(0)]), positive)
    }

    #[test]
    fn dnf_multiplies_out_and_drops_contradictions() {
        // (a or b) and (not a or c) = (a c) | (b not-a) | (b c)
        let g = and(vec![or(vec![lit(0, true), lit(1, true)]), or(vec![lit(0, false), lit(2, true)])]);
        let d = dnf(&g).expect("small");
        assert_eq!(d.len(), 3);
        assert!(d.iter().all(|c| !(c.contains(&(AtomKey::new(PredId(0), vec![ObjectId(0)]), true)) && c.len() == 1)));
        assert_eq!(dnf(&G::False), Ok(vec![]));
        assert_eq!(dnf(&G::True), Ok(vec![vec![]]));
    }

    #[test]
    fn settle_decides_known_literals() {
        let g = and(vec![lit(0, true), or(vec![lit(1, false), lit(2, true)])]);
        let known = |a: &AtomKey| (a.predicate == PredId(1)).then_some(false);
        assert_eq!(g.settle(&known), lit(0, true));
        let known = |a: &AtomKey| (a.predicate == PredId(0)).then_some(false);
        assert_eq!(g.settle(&known), G::False);
    }
}
