//! The type hierarchy: declared types with (possibly several) supertypes,
//! the subtype relation as precomputed ancestor bitsets, and the
//! compatibility test used when checking arguments.

use crate::ir::{TypeDef, TypeId};

#[derive(Clone, Debug, Default)]
pub struct TypeTable {
    /// `ancestors[t]` has bit `u` set iff `t` is a subtype of `u` (reflexive).
    ancestors: Vec<Vec<u64>>,
}

impl TypeTable {
    /// Builds the closure. Cycles must have been rejected before; should one
    /// remain, the closure still terminates (it is a fixpoint over bitsets).
    pub fn new(types: &[TypeDef]) -> Self {
        let n = types.len();
        let words = n.div_ceil(64).max(1);
        let mut anc = vec![vec![0u64; words]; n];
        for (t, row) in anc.iter_mut().enumerate() {
            row[t / 64] |= 1 << (t % 64);
        }
        let mut changed = true;
        while changed {
            changed = false;
            for t in 0..n {
                for p in &types[t].parents {
                    let p = p.index();
                    if p == t || p >= n {
                        continue;
                    }
                    let parent_row = anc[p].clone();
                    for (word, parent_word) in anc[t].iter_mut().zip(parent_row) {
                        if *word | parent_word != *word {
                            *word |= parent_word;
                            changed = true;
                        }
                    }
                }
            }
        }
        // Everything is an object.
        for row in &mut anc {
            row[0] |= 1;
        }
        TypeTable { ancestors: anc }
    }

    pub fn is_subtype(&self, t: TypeId, of: TypeId) -> bool {
        let (t, u) = (t.index(), of.index());
        self.ancestors.get(t).is_some_and(|row| row.get(u / 64).is_some_and(|w| w & (1 << (u % 64)) != 0))
    }

    /// Whether a value typed by the union `arg` can ever be a value of the
    /// union `param`: some member of one is a subtype of a member of the
    /// other. PDDL lets a supertype-typed variable fill a subtype-typed
    /// slot (the atom is simply false for the others), so only disjoint
    /// types are an error.
    pub fn compatible(&self, arg: &[TypeId], param: &[TypeId]) -> bool {
        arg.iter().any(|&a| param.iter().any(|&p| self.is_subtype(a, p) || self.is_subtype(p, a)))
    }

    /// `arg` is always a value of `param` (every member is a subtype).
    pub fn always_within(&self, arg: &[TypeId], param: &[TypeId]) -> bool {
        arg.iter().all(|&a| param.iter().any(|&p| self.is_subtype(a, p)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::intern::Symbol;

    fn t(parents: &[u32]) -> TypeDef {
        TypeDef { name: Symbol(0), parents: parents.iter().map(|&p| TypeId(p)).collect(), span: None }
    }

    #[test]
    fn multiple_supertypes_and_transitivity() {
        // 0 object, 1 vehicle, 2 truck < vehicle, 3 cargo, 4 amphibian < vehicle, cargo
        let table = TypeTable::new(&[t(&[]), t(&[0]), t(&[1]), t(&[0]), t(&[1, 3])]);
        assert!(table.is_subtype(TypeId(2), TypeId(0)));
        assert!(table.is_subtype(TypeId(4), TypeId(3)));
        assert!(!table.is_subtype(TypeId(2), TypeId(3)));
        assert!(table.compatible(&[TypeId(1)], &[TypeId(2)]));
        assert!(!table.compatible(&[TypeId(2)], &[TypeId(3)]));
        assert!(table.always_within(&[TypeId(2), TypeId(4)], &[TypeId(1)]));
    }
}
