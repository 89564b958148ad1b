//! What a demo talks about: the domain's lookup tables (built once, shared
//! by every demo and thread), the demo's objects, and its ground atoms
//! interned to dense ids.

use super::format::{parse_atom_text, DemoError, DemoTrace};
use super::view::DemoView;
use bladec_compiler::ir::{ActionId, Domain, PredId, Problem, TypeId};
use bladec_compiler::types::TypeTable;
use bladec_grammar::suggest::closest;
use bladec_grammar::Code;
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// A small multiplicative hasher: atom keys are short integer slices, and
/// SipHash would dominate verification time.
#[derive(Default)]
pub struct FxHasher(u64);

impl Hasher for FxHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        // Eight bytes a step: names are hashed on every lookup.
        let mut chunks = bytes.chunks_exact(8);
        for c in &mut chunks {
            let mut w = [0u8; 8];
            w.copy_from_slice(c);
            self.write_u64(u64::from_le_bytes(w));
        }
        for &b in chunks.remainder() {
            self.write_u64(b as u64);
        }
    }
    fn write_u32(&mut self, n: u32) {
        self.write_u64(n as u64);
    }
    fn write_usize(&mut self, n: usize) {
        self.write_u64(n as u64);
    }
    fn write_u64(&mut self, n: u64) {
        self.0 = (self.0.rotate_left(5) ^ n).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
    fn write_u128(&mut self, n: u128) {
        self.write_u64(n as u64);
        self.write_u64((n >> 64) as u64);
    }
}

pub type FxMap<K, V> = HashMap<K, V, BuildHasherDefault<FxHasher>>;

/// Where a demo's objects came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ObjectSource {
    /// The demo's own `objects` field.
    Demo,
    /// The problem file given with `--problem`.
    Problem,
    /// Collected from the arguments of the segments and `init` atoms, each
    /// typed by the parameters it fills.
    Inferred,
}

/// The domain's by-name tables, built once per run.
pub struct DomainIndex<'d> {
    pub domain: &'d Domain,
    pub types: TypeTable,
    actions: FxMap<String, ActionId>,
    predicates: FxMap<String, PredId>,
    type_names: FxMap<String, TypeId>,
    primitives: FxMap<String, usize>,
    problem_objects: Option<Vec<(String, Vec<TypeId>)>>,
}

impl<'d> DomainIndex<'d> {
    /// `problem`, when given, supplies the objects of demos that list none.
    pub fn new(domain: &'d Domain, problem: Option<&Problem>) -> Self {
        let name = |s| domain.name_of(s).to_ascii_lowercase();
        DomainIndex {
            domain,
            types: TypeTable::new(&domain.types),
            actions: domain.actions.iter().enumerate().map(|(i, a)| (name(a.name), ActionId(i as u32))).collect(),
            predicates: domain.predicates.iter().enumerate().map(|(i, p)| (name(p.name), PredId(i as u32))).collect(),
            type_names: domain.types.iter().enumerate().map(|(i, t)| (name(t.name), TypeId(i as u32))).collect(),
            primitives: domain.primitives.primitives.iter().enumerate().map(|(i, p)| (name(p.name), i)).collect(),
            problem_objects: problem.map(|p| p.objects.iter().map(|o| (p.symbols.resolve(o.name).to_ascii_lowercase(), o.types.clone())).collect()),
        }
    }

    pub fn action(&self, name: &str) -> Option<ActionId> {
        match self.actions.get(name) {
            Some(a) => Some(*a),
            None => self.actions.get(&name.to_ascii_lowercase()).copied(),
        }
    }

    /// The index of a contact primitive in the domain's primitive library.
    pub fn primitive(&self, name: &str) -> Option<usize> {
        match self.primitives.get(name) {
            Some(p) => Some(*p),
            None => self.primitives.get(&name.to_ascii_lowercase()).copied(),
        }
    }

    pub fn predicate(&self, name: &str) -> Option<PredId> {
        match self.predicates.get(name) {
            Some(p) => Some(*p),
            None => self.predicates.get(&name.to_ascii_lowercase()).copied(),
        }
    }

    pub fn action_name(&self, a: ActionId) -> String {
        self.domain.name_of(self.domain.actions[a.index()].name).to_ascii_lowercase()
    }

    pub fn predicate_name(&self, p: PredId) -> String {
        self.domain.name_of(self.domain.predicates[p.index()].name).to_ascii_lowercase()
    }

    /// The error for a behavior name the domain lacks (E0305, with "did
    /// you mean"): the same wherever a demo names one (verify, annotate,
    /// re-segmentation).
    pub fn unknown_action(&self, field: String, name: &str) -> DemoError {
        if name.is_empty() {
            return DemoError::new(field, "the segment names no behavior (it has only its annotation)")
                .expected("the name of a behavior of the domain")
                .hint("map the annotations to behaviors first: `bladec propose` writes the library and the mapped demos")
                .code(Code::DemoBehavior);
        }
        let mut names: Vec<&str> = self.actions.keys().map(String::as_str).collect();
        names.sort_unstable(); // a deterministic choice among equally close names
        let mut e =
            DemoError::new(field, format!("the domain has no behavior `{name}`")).expected("the name of a behavior of the domain").code(Code::DemoBehavior);
        if let Some(c) = closest(name, names.iter().copied()) {
            e = e.hint(format!("did you mean `{c}`?"));
        }
        e
    }

    fn unknown_predicate(&self, field: String, name: &str) -> DemoError {
        let mut names: Vec<&str> = self.predicates.keys().map(String::as_str).collect();
        names.sort_unstable();
        let mut e =
            DemoError::new(field, format!("the domain has no predicate `{name}`")).expected("an atom over a predicate of the domain").code(Code::DemoAtom);
        if let Some(c) = closest(name, names.iter().copied()) {
            e = e.hint(format!("did you mean `{c}`?"));
        }
        e
    }
}

/// A resolved segment: the behavior and its arguments as object ids.
#[derive(Clone, Debug)]
pub struct Call {
    pub action: ActionId,
    pub args: Vec<u32>,
}

/// A demo's objects (index = object id) and its interned ground atoms.
pub struct World {
    pub names: Vec<String>,
    pub types: Vec<Vec<TypeId>>,
    pub source: ObjectSource,
    index: FxMap<String, u32>,
    /// Domain constant (by `ObjectId`) -> object id here.
    pub constants: Vec<u32>,
    /// `[predicate, args...]` of every atom, back to back; atom `a` is
    /// `arena[offsets[a]..offsets[a + 1]]`.
    arena: Vec<u32>,
    offsets: Vec<u32>,
    /// Keys of up to four words packed into one integer (no allocation
    /// per lookup); longer ones in `long`.
    packed: FxMap<u128, u32>,
    long: FxMap<Box<[u32]>, u32>,
    /// Objects per quantified type union, computed once per demo.
    by_type: Vec<(Vec<TypeId>, Vec<u32>)>,
    /// Behaviors grounded with given arguments, by `[action, args...]`:
    /// a world is reused across demos with the same objects (see
    /// [`Reuse`]), and so are its groundings.
    grounded: FxMap<u128, usize>,
    grounded_long: FxMap<Box<[u32]>, usize>,
    pub groundings: Vec<Grounded>,
}

/// A behavior grounded with one list of arguments: its precondition
/// conjuncts (with levels) and its effects.
#[derive(Clone, Debug, Default)]
pub struct Grounded {
    pub conds: Vec<(u32, super::ground::Cond)>,
    pub updates: Vec<super::ground::Update>,
    /// When no update has a condition: per atom, in order of first
    /// update, (added, maybe added, deleted, maybe deleted), which then
    /// does not depend on the state.
    pub unconditional: Option<Vec<(u32, [bool; 4])>>,
}

/// Groundings kept per world before the cache is emptied (bounds memory on
/// huge object sets).
const MAX_GROUNDINGS: usize = 1 << 16;

/// Worlds one thread keeps (most recently used last), and init blocks
/// kept per world: demos generated from a few tasks cycle through a few
/// object sets and initial states.
const KEPT_WORLDS: usize = 8;
const KEPT_INITS: usize = 16;

/// What one thread keeps from one demo to the next: the last few worlds
/// (their objects, atoms and groundings) and, per world, the last few init
/// blocks resolved to atoms, reused when a later demo has the same objects
/// (and init). Results do not depend on it.
#[derive(Default)]
pub struct Reuse {
    kept: Vec<Kept>,
    /// The entry whose world the current demo borrows (or will add).
    current: Option<Kept>,
}

struct Kept {
    /// `None` while lent to a demo.
    world: Option<World>,
    /// The `objects` the world was built from (`None`: from the problem).
    objects: Option<Vec<(String, String)>>,
    inits: Vec<KeptInit>,
}

/// An init block's texts and the `(atom, value)` pairs they resolved to.
type KeptInit = (Vec<String>, Vec<(u32, bool)>);

impl Reuse {
    /// Hands a world back after its demo, for the next ones.
    pub fn recycle(&mut self, world: World) {
        let Some(mut entry) = self.current.take() else { return };
        if world.source == ObjectSource::Inferred {
            return;
        }
        entry.world = Some(world);
        if self.kept.len() >= KEPT_WORLDS {
            self.kept.remove(0);
        }
        self.kept.push(entry);
    }

    /// Takes out the kept world for these objects, if any.
    fn take(&mut self, ix: &DomainIndex, demo: &DemoView) -> Option<World> {
        self.current = None;
        let i = self.kept.iter().position(|k| match (demo.objects(), &k.objects) {
            (Some(objects), Some(prev)) => objects.len() == prev.len() && objects.zip(prev).all(|((a, b), (c, d))| a == c && b == d),
            (None, None) => ix.problem_objects.is_some(),
            _ => false,
        })?;
        let mut entry = self.kept.remove(i);
        let world = entry.world.take();
        self.current = Some(entry);
        world
    }
}

/// The demo resolved against the domain.
pub struct Resolved {
    pub world: World,
    pub calls: Vec<Call>,
    /// `(atom, value)` known at frame 0.
    pub init: Vec<(u32, bool)>,
}

impl World {
    fn new(source: ObjectSource) -> Self {
        let mut w = World {
            names: Vec::new(),
            types: Vec::new(),
            source,
            index: FxMap::default(),
            constants: Vec::new(),
            arena: Vec::with_capacity(512),
            offsets: Vec::with_capacity(160),
            packed: FxMap::with_capacity_and_hasher(128, Default::default()),
            long: FxMap::default(),
            by_type: Vec::new(),
            grounded: FxMap::default(),
            grounded_long: FxMap::default(),
            groundings: Vec::new(),
        };
        w.offsets.push(0);
        w
    }

    fn add(&mut self, name: &str, types: &[TypeId]) -> u32 {
        let key = name.to_ascii_lowercase();
        if let Some(&i) = self.index.get(&key) {
            for t in types {
                if !self.types[i as usize].contains(t) {
                    self.types[i as usize].push(*t);
                }
            }
            return i;
        }
        let i = self.names.len() as u32;
        self.names.push(key.clone());
        self.types.push(types.to_vec());
        self.index.insert(key, i);
        i
    }

    pub fn object(&self, name: &str) -> Option<u32> {
        match self.index.get(name) {
            Some(i) => Some(*i),
            None => self.index.get(&name.to_ascii_lowercase()).copied(),
        }
    }

    /// Which entry of the by-type cache lists the objects within the union
    /// `of` (computed on first use).
    pub fn objects_of(&mut self, table: &TypeTable, of: &[TypeId]) -> usize {
        if let Some(i) = self.by_type.iter().position(|(t, _)| t == of) {
            return i;
        }
        let objects = (0..self.names.len() as u32).filter(|&o| self.types[o as usize].iter().any(|&t| of.iter().any(|&u| table.is_subtype(t, u)))).collect();
        self.by_type.push((of.to_vec(), objects));
        self.by_type.len() - 1
    }

    /// The `k`-th object of by-type cache entry `entry`.
    pub fn typed_object(&self, entry: usize, k: usize) -> Option<u32> {
        self.by_type[entry].1.get(k).copied()
    }

    /// The id of the ground atom `key` = `[predicate, args...]`.
    pub fn atom(&mut self, key: &[u32]) -> u32 {
        let packed = pack(key);
        let found = match packed {
            Some(p) => self.packed.get(&p).copied(),
            None => self.long.get(key).copied(),
        };
        if let Some(a) = found {
            return a;
        }
        let a = self.offsets.len() as u32 - 1;
        self.arena.extend_from_slice(key);
        self.offsets.push(self.arena.len() as u32);
        match packed {
            Some(p) => self.packed.insert(p, a),
            None => self.long.insert(key.into(), a),
        };
        a
    }

    /// The index in [`World::groundings`] of `action` with `args`, if grounded.
    pub fn grounding(&self, key: &[u32]) -> Option<usize> {
        match pack(key) {
            Some(p) => self.grounded.get(&p).copied(),
            None => self.grounded_long.get(key).copied(),
        }
    }

    pub fn store_grounding(&mut self, key: &[u32], g: Grounded) -> usize {
        if self.groundings.len() >= MAX_GROUNDINGS {
            self.groundings.clear();
            self.grounded.clear();
            self.grounded_long.clear();
        }
        let i = self.groundings.len();
        self.groundings.push(g);
        match pack(key) {
            Some(p) => self.grounded.insert(p, i),
            None => self.grounded_long.insert(key.into(), i),
        };
        i
    }

    /// `[predicate, args...]` of an atom.
    pub fn key(&self, atom: u32) -> &[u32] {
        let a = atom as usize;
        &self.arena[self.offsets[a] as usize..self.offsets[a + 1] as usize]
    }

    pub fn atom_count(&self) -> usize {
        self.offsets.len() - 1
    }

    /// `(pred a b)`, lowercase, single spaces.
    pub fn atom_text(&self, ix: &DomainIndex, atom: u32) -> String {
        let key = self.key(atom);
        let mut s = String::from("(");
        s.push_str(&ix.predicate_name(PredId(key[0])));
        for &o in &key[1..] {
            s.push(' ');
            s.push_str(&self.names[o as usize]);
        }
        s.push(')');
        s
    }

    pub fn object_name(&self, o: u32) -> &str {
        &self.names[o as usize]
    }
}

/// Up to four words, each below 2^31, in one integer; the length goes in
/// the top bits so that keys of different lengths differ.
fn pack(key: &[u32]) -> Option<u128> {
    if key.len() > 4 || key.iter().any(|&w| w >= 1 << 31) {
        return None;
    }
    let mut p = (key.len() as u128) << 124;
    for (i, &w) in key.iter().enumerate() {
        p |= (w as u128) << (31 * i);
    }
    Some(p)
}

/// Resolves a demo's objects, segments and init atoms against the domain.
pub fn resolve(ix: &DomainIndex, demo: &DemoTrace) -> Result<Resolved, DemoError> {
    resolve_view(ix, &DemoView::of(demo), &mut Reuse::default())
}

/// [`resolve`], starting from a kept world when the demo has the same
/// objects as an earlier one.
pub fn resolve_with(ix: &DomainIndex, demo: &DemoTrace, reuse: &mut Reuse) -> Result<Resolved, DemoError> {
    resolve_view(ix, &DemoView::of(demo), reuse)
}

/// [`resolve_with`] on a view.
pub fn resolve_view(ix: &DomainIndex, demo: &DemoView, reuse: &mut Reuse) -> Result<Resolved, DemoError> {
    let domain = ix.domain;
    let reused = reuse.take(ix, demo);
    let fresh = reused.is_none();
    let mut world = match (reused, demo.objects(), &ix.problem_objects) {
        (Some(w), _, _) => w,
        (None, Some(objects), _) => {
            let mut w = World::new(ObjectSource::Demo);
            let mut owned = Vec::with_capacity(objects.len());
            for (name, ty) in objects {
                let Some(&t) = ix.type_names.get(ty).or_else(|| ix.type_names.get(&ty.to_ascii_lowercase())) else {
                    let mut names: Vec<&str> = ix.type_names.keys().map(String::as_str).collect();
                    names.sort_unstable();
                    let mut e = DemoError::new(format!("objects.{name}"), format!("the domain has no type `{ty}`"))
                        .expected("a type of the domain")
                        .code(Code::DemoObject);
                    if let Some(c) = closest(ty, names.iter().copied()) {
                        e = e.hint(format!("did you mean `{c}`?"));
                    }
                    return Err(e);
                };
                w.add(name, &[t]);
                owned.push((name.to_string(), ty.to_string()));
            }
            reuse.current = Some(Kept { world: None, objects: Some(owned), inits: Vec::new() });
            w
        }
        (None, None, Some(objects)) => {
            let mut w = World::new(ObjectSource::Problem);
            for (name, types) in objects {
                w.add(name, types);
            }
            reuse.current = Some(Kept { world: None, objects: None, inits: Vec::new() });
            w
        }
        (None, None, None) => World::new(ObjectSource::Inferred),
    };
    let closed = world.source != ObjectSource::Inferred;
    if fresh {
        world.constants = domain.constants.iter().map(|c| world.add(domain.name_of(c.name), &c.types)).collect();
    }

    let mut calls = Vec::with_capacity(demo.segments.len());
    for (i, seg) in demo.segments.iter().enumerate() {
        let (behavior, seg_args) = (demo.behavior(seg), demo.args(seg));
        let Some(action) = ix.action(behavior) else { return Err(ix.unknown_action(format!("segments[{i}].behavior"), behavior)) };
        let def = &domain.actions[action.index()];
        let params = def.params();
        if seg_args.len() != params.len() {
            let sig: Vec<String> = params.iter().map(|p| domain.name_of(p.name).to_string()).collect();
            return Err(DemoError::new(
                format!("segments[{i}].args"),
                format!(
                    "`{}` takes {} argument{} but {} {} given",
                    ix.action_name(action),
                    params.len(),
                    if params.len() == 1 { "" } else { "s" },
                    seg_args.len(),
                    if seg_args.len() == 1 { "was" } else { "were" }
                ),
            )
            .expected(format!("{} object names", params.len()))
            .hint(format!("the behavior is declared as `({} {})`", ix.action_name(action), sig.join(" ")))
            .code(Code::DemoBehavior));
        }
        let mut args = Vec::with_capacity(params.len());
        for (k, (name, p)) in seg_args.iter().zip(params).enumerate() {
            let name: &str = name;
            let field = || format!("segments[{i}].args[{k}]");
            let o = if closed {
                match world.object(name) {
                    Some(o) => o,
                    None => return Err(unknown_object(&world, field(), name)),
                }
            } else {
                world.add(name, &p.types)
            };
            if !world.types[o as usize].iter().any(|&t| p.types.iter().any(|&u| ix.types.is_subtype(t, u))) {
                let want: Vec<&str> = p.types.iter().map(|t| domain.name_of(domain.types[t.index()].name)).collect();
                return Err(DemoError::new(field(), format!("`{name}` is not of the type of parameter `{}`", domain.name_of(p.name)))
                    .expected(format!("an object of type {}", want.join(" or ")))
                    .code(Code::DemoObject));
            }
            args.push(o);
        }
        calls.push(Call { action, args });
    }

    let texts = demo.init();
    let kept = reuse.current.as_ref().and_then(|k| k.inits.iter().find(|(t, _)| t.len() == texts.len() && t.iter().zip(texts).all(|(a, b)| a == b)));
    if let Some((_, init)) = kept {
        return Ok(Resolved { world, calls, init: init.clone() });
    }
    let mut init = Vec::with_capacity(texts.len());
    let mut key = Vec::new();
    for (i, text) in texts.iter().enumerate() {
        let field = || format!("init[{i}]");
        let atom =
            parse_atom_text(text).map_err(|m| DemoError::new(field(), m).expected("an atom such as \"(is-on red-block table)\"").code(Code::DemoAtom))?;
        let Some(pred) = ix.predicate(atom.predicate) else { return Err(ix.unknown_predicate(field(), atom.predicate)) };
        let def = &domain.predicates[pred.index()];
        if def.params.len() != atom.args.len() {
            return Err(DemoError::new(field(), format!("`{}` takes {} arguments but {} were given", atom.predicate, def.params.len(), atom.args.len()))
                .code(Code::DemoAtom));
        }
        key.clear();
        key.push(pred.0);
        for (name, p) in atom.args.iter().zip(&def.params) {
            let o = if closed {
                match world.object(name) {
                    Some(o) => o,
                    None => return Err(unknown_object(&world, field(), name)),
                }
            } else {
                world.add(name, &p.types)
            };
            key.push(o);
        }
        let a = world.atom(&key);
        init.push((a, atom.positive));
    }
    if let Some(k) = reuse.current.as_mut() {
        if k.inits.len() >= KEPT_INITS {
            k.inits.remove(0);
        }
        k.inits.push((texts.iter().map(|t| t.to_string()).collect(), init.clone()));
    }
    Ok(Resolved { world, calls, init })
}

fn unknown_object(world: &World, field: String, name: &str) -> DemoError {
    let mut e = DemoError::new(field, format!("`{name}` is not an object of this demo"))
        .expected(match world.source {
            ObjectSource::Demo => "one of the names in the demo's `objects`",
            _ => "an object of the problem given with --problem",
        })
        .code(Code::DemoObject);
    if let Some(c) = closest(name, world.names.iter().map(String::as_str)) {
        e = e.hint(format!("did you mean `{c}`?"));
    }
    e
}
