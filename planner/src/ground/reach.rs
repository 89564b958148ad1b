//! Relaxed reachability, the grounder's first and decisive stage (as in
//! Fast Downward's translator, which instantiates only what a relaxed
//! exploration reaches): starting from the initial atoms, a behavior's (or
//! rule's) parameters are bound by joining the positive atoms of its
//! precondition's top-level conjunction against the atoms reached so far,
//! semi-naively (one pivot atom matched against the newest atoms per join,
//! so each binding is found once per round), and the add effects of every
//! binding whose static part holds are reached in turn. Parameters that no
//! join atom binds range over their type. The cartesian product of all
//! objects is never built.

use super::formula::G;
use super::lifted::{source_params, Grounder, Source};
use super::GroundFailure;
use crate::fxhash::{FxBuild, FxHashMap};
use crate::limits::Budget;
use crate::task::AtomKey;
use bladec_compiler::ir::*;
use hashbrown::HashTable;
use std::hash::BuildHasher;

/// The atoms reached so far, by predicate, in the order they were reached,
/// and by predicate, argument position and object (so that a join looks up
/// the atoms that agree with a bound argument instead of scanning all).
pub(crate) struct Store {
    pub(crate) atoms: Vec<AtomKey>,
    index: FxHashMap<AtomKey, u32>,
    by_pred: Vec<Vec<u32>>,
    /// `[predicate][position]`: object -> the atoms with it there, by id.
    by_arg: Vec<Vec<FxHashMap<ObjectId, Vec<u32>>>>,
}

impl Store {
    fn new(domain: &Domain) -> Store {
        Store {
            atoms: Vec::new(),
            index: FxHashMap::default(),
            by_pred: vec![Vec::new(); domain.predicates.len()],
            by_arg: domain.predicates.iter().map(|p| (0..p.params.len()).map(|_| FxHashMap::default()).collect()).collect(),
        }
    }

    fn insert(&mut self, key: AtomKey) {
        if self.index.contains_key(&key) {
            return;
        }
        let id = self.atoms.len() as u32;
        let pred = key.predicate.index();
        self.by_pred[pred].push(id);
        for (pos, &o) in key.args.iter().enumerate() {
            if let Some(m) = self.by_arg[pred].get_mut(pos) {
                m.entry(o).or_default().push(id);
            }
        }
        self.index.insert(key.clone(), id);
        self.atoms.push(key);
    }

    /// Atoms of `pred` with id in `lo..hi`, and with object `bound.1` at
    /// position `bound.0` when given.
    fn range(&self, pred: PredId, bound: Option<(usize, ObjectId)>, lo: u32, hi: u32) -> &[u32] {
        let list: &[u32] = match bound {
            None => &self.by_pred[pred.index()],
            Some((pos, o)) => match self.by_arg[pred.index()].get(pos).and_then(|m| m.get(&o)) {
                Some(l) => l,
                None => &[],
            },
        };
        let a = list.partition_point(|&i| i < lo);
        let b = list.partition_point(|&i| i < hi);
        &list[a..b]
    }
}

/// A reachable binding: what it instantiates and its parameters' objects.
pub(crate) type Binding = (Source, Box<[ObjectId]>);

/// What relaxed reachability found.
pub(crate) struct Reached {
    pub(crate) store: Store,
    /// In the order they were found (which fixes the order of operators).
    pub(crate) bindings: Vec<Binding>,
}

/// The join atoms of one source, and which objects each parameter allows.
struct Schema<'f> {
    atoms: Vec<&'f Atom>,
    allowed: Vec<Vec<bool>>,
}

/// Positive atoms of a formula's top-level conjunction: the join atoms.
fn join_atoms<'f>(f: &'f Formula, out: &mut Vec<&'f Atom>) {
    match &f.kind {
        FormulaKind::And { args } => args.iter().for_each(|x| join_atoms(x, out)),
        FormulaKind::Atom { atom } => out.push(atom),
        _ => {}
    }
}

/// Enumerates bindings of a schema's parameters in which the join atom in
/// `order[0]` (the pivot) matches an atom in its range and the others match
/// older or all atoms.
struct Join<'s> {
    store: &'s Store,
    schema: &'s Schema<'s>,
    order: Vec<usize>,
    /// For each atom (by position in `order`), the id range it may match.
    ranges: Vec<(u32, u32)>,
}

type Emit<'e> = dyn FnMut(&[Option<ObjectId>]) -> Result<(), GroundFailure> + 'e;

impl Join<'_> {
    fn run(&self, depth: usize, binding: &mut [Option<ObjectId>], budget: &Budget, out: &mut Emit) -> Result<(), GroundFailure> {
        if depth == self.order.len() {
            return out(binding);
        }
        let atom = self.schema.atoms[self.order[depth]];
        let (lo, hi) = self.ranges[depth];
        // The decided argument with the fewest atoms narrows the look-up.
        let candidates = atom
            .args
            .iter()
            .enumerate()
            .filter_map(|(pos, t)| match *t {
                Term::Object(o) => Some((pos, o)),
                Term::Var(v) => binding[v.index()].map(|o| (pos, o)),
            })
            .map(|b| self.store.range(atom.predicate, Some(b), lo, hi));
        let atoms = candidates.min_by_key(|l| l.len()).unwrap_or_else(|| self.store.range(atom.predicate, None, lo, hi));
        let mut newly: Vec<usize> = Vec::with_capacity(atom.args.len());
        for &fid in atoms {
            budget.tick()?;
            let fact = &self.store.atoms[fid as usize];
            newly.clear();
            let mut matches = true;
            for (&t, &o) in atom.args.iter().zip(fact.args.iter()) {
                match t {
                    Term::Object(c) => matches = c == o,
                    Term::Var(v) => match binding[v.index()] {
                        Some(b) => matches = b == o,
                        None => {
                            matches = self.schema.allowed[v.index()].get(o.index()).copied().unwrap_or(false);
                            if matches {
                                binding[v.index()] = Some(o);
                                newly.push(v.index());
                            }
                        }
                    },
                }
                if !matches {
                    break;
                }
            }
            if matches {
                self.run(depth + 1, binding, budget, out)?;
            }
            for &v in &newly {
                binding[v] = None;
            }
        }
        Ok(())
    }
}

/// Every binding of a source's parameters that completes `partial`, given
/// to `each`: the parameters no join atom bound range over the objects of
/// their types.
fn complete(
    g: &Grounder,
    params: &[VarDef],
    partial: &[Option<ObjectId>],
    budget: &Budget,
    each: &mut dyn FnMut(&[ObjectId]) -> Result<(), GroundFailure>,
) -> Result<(), GroundFailure> {
    let free: Vec<usize> = (0..params.len()).filter(|&i| partial[i].is_none()).collect();
    let mut full: Vec<ObjectId> = partial.iter().map(|o| o.unwrap_or(ObjectId(0))).collect();
    let choices: Vec<Vec<ObjectId>> = free.iter().map(|&i| g.candidates(&params[i].types)).collect();
    if choices.iter().any(Vec::is_empty) {
        return Ok(());
    }
    let mut idx = vec![0usize; free.len()];
    loop {
        budget.tick()?;
        for (k, &i) in free.iter().enumerate() {
            full[i] = choices[k][idx[k]];
        }
        each(&full)?;
        // The next combination, like an odometer.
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
            return Ok(());
        }
    }
}

/// The bindings found so far, each once: a table of indices into the list
/// (the list is the output; a set of copies would double its memory).
struct Found {
    bindings: Vec<Binding>,
    index: HashTable<u32>,
}

impl Found {
    fn hash(src: Source, args: &[ObjectId]) -> u64 {
        FxBuild::default().hash_one((src, args))
    }

    fn contains(&self, src: Source, args: &[ObjectId]) -> bool {
        let b = &self.bindings;
        self.index.find(Self::hash(src, args), |&i| b[i as usize].0 == src && *b[i as usize].1 == *args).is_some()
    }

    fn insert(&mut self, src: Source, args: &[ObjectId]) {
        let id = self.bindings.len() as u32;
        self.bindings.push((src, args.into()));
        let b = &self.bindings;
        self.index.insert_unique(Self::hash(src, args), id, |&i| Self::hash(b[i as usize].0, &b[i as usize].1));
    }
}

/// The pivot first, then repeatedly the atom with the most variables
/// already bound (ties in precondition order), so that every lookup after
/// the first is narrowed by a bound argument where the precondition allows.
fn join_order(schema: &Schema, pivot: usize) -> Vec<usize> {
    let vars = |i: usize| schema.atoms[i].args.iter().filter_map(|t| if let Term::Var(v) = t { Some(*v) } else { None }).collect::<Vec<VarId>>();
    let mut order = vec![pivot];
    let mut bound: Vec<VarId> = vars(pivot);
    let mut left: Vec<usize> = (0..schema.atoms.len()).filter(|&i| i != pivot).collect();
    while !left.is_empty() {
        let (k, _) =
            left.iter().enumerate().max_by_key(|&(k, &i)| (vars(i).iter().filter(|v| bound.contains(v)).count(), std::cmp::Reverse(k))).unwrap_or((0, &0));
        let i = left.remove(k);
        bound.extend(vars(i));
        order.push(i);
    }
    order
}

/// The semi-naive fixpoint: rounds until no new atom is reached. Each
/// binding is checked as it is found (its static part must hold), and the
/// atoms it adds join the store after the round.
pub(crate) fn relaxed_reachability(g: &Grounder, domain: &Domain, problem: &Problem, budget: &Budget) -> Result<Reached, GroundFailure> {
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

    let mut store = Store::new(domain);
    for a in &problem.init {
        store.insert(AtomKey::from(a));
    }
    let mut found = Found { bindings: Vec::new(), index: HashTable::new() };
    let mut old_end = 0u32;
    let mut first_round = true;
    loop {
        let new_end = store.atoms.len() as u32;
        if new_end == old_end && !first_round {
            break;
        }
        let mut pending: Vec<AtomKey> = Vec::new();
        for (&src, schema) in sources.iter().zip(&schemas) {
            let params = source_params(domain, src);
            let mut each = |args: &[ObjectId]| -> Result<(), GroundFailure> {
                if found.contains(src, args) {
                    return Ok(());
                }
                // Static parts decide now; fluent literals count as reachable.
                if g.ground_condition(domain, src, args)? == G::False {
                    return Ok(());
                }
                match src {
                    Source::Action(ai) => {
                        let action = &domain.actions[ai.index()];
                        let mut full: Vec<ObjectId> = vec![ObjectId(0); action.vars.len()];
                        full[..args.len()].copy_from_slice(args);
                        let mut lits = Vec::new();
                        let mut cost = 0.0;
                        g.effects(&action.effect, &action.vars, &mut full, &G::True, &mut lits, &mut cost)?;
                        pending.extend(lits.into_iter().filter(|l| l.add).map(|l| l.atom));
                    }
                    Source::Rule(r) => pending.push(AtomKey::new(domain.derived[r as usize].predicate, args)),
                }
                found.insert(src, args);
                Ok(())
            };
            let mut binding = vec![None; params.len()];
            if schema.atoms.is_empty() {
                if first_round {
                    complete(g, params, &binding, budget, &mut each)?;
                }
                continue;
            }
            let mut emit = |partial: &[Option<ObjectId>]| complete(g, params, partial, budget, &mut each);
            for pivot in 0..schema.atoms.len() {
                let order = join_order(schema, pivot);
                // Atoms before the pivot match only older atoms, so that a
                // binding matching new atoms at several places is found once.
                let ranges = order
                    .iter()
                    .map(|&i| match i.cmp(&pivot) {
                        std::cmp::Ordering::Equal => (old_end, new_end),
                        std::cmp::Ordering::Less => (0, old_end),
                        std::cmp::Ordering::Greater => (0, new_end),
                    })
                    .collect();
                let join = Join { store: &store, schema, order, ranges };
                join.run(0, &mut binding, budget, &mut emit)?;
            }
        }
        first_round = false;
        old_end = new_end;
        for a in pending {
            store.insert(a);
        }
    }
    Ok(Reached { store, bindings: found.bindings })
}
