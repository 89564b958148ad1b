//! Ground truth: every predicate of a domain computed from the physics
//! state through the scene's rules. Atoms about objects the camera cannot
//! see are not reported (unknown), except their visibility atom, which is
//! reported false: partial observability as a real camera gives it.

use crate::scene::{Rule, SceneSpec};
use crate::world::{v, wrap, World};
use bladec_compiler::ir::{ObjectId, PredId};
use bladec_grammar::ast::PredicateKind;
use bladec_planner::task::AtomKey;
use bladec_runtime::AtomSet;
use bladec_runtime::{AtomReading, Vocabulary};
use rapier3d::prelude::*;

/// Which body stands for each object and which rule computes each predicate.
#[derive(Clone, Debug)]
pub struct Grounding {
    /// Body index per `ObjectId`.
    pub body_of: Vec<usize>,
    /// Rule per `PredId`.
    pub rules: Vec<Rule>,
    pub visibility: Vec<bool>,
}

impl Grounding {
    /// Matches a problem's objects to bodies by name and the domain's
    /// predicates to the scene's rules; the error says what is missing.
    pub fn new(spec: &SceneSpec, vocab: &Vocabulary) -> Result<Grounding, String> {
        let mut body_of = Vec::new();
        for o in 0..vocab.num_objects() {
            let name = vocab.object_name(ObjectId(o as u32));
            match spec.body_index(&name) {
                Some(i) => body_of.push(i),
                None => return Err(format!("object `{name}` of the problem has no body in scene `{}` (add a [[body]] named \"{name}\")", spec.name)),
            }
        }
        let mut rules = Vec::new();
        let mut visibility = Vec::new();
        for p in 0..vocab.domain.predicates.len() {
            let name = vocab.predicate_name(PredId(p as u32));
            let arity = vocab.domain.predicates[p].params.len();
            let Some(rule) = spec.predicates.get(&name) else {
                return Err(format!("predicate `{name}` has no rule in scene `{}` (add it under [predicates])", spec.name));
            };
            if rule.arity() != arity {
                return Err(format!("predicate `{name}` takes {arity} argument(s) but its rule {rule:?} in scene `{}` takes {}", spec.name, rule.arity()));
            }
            visibility.push(vocab.kind(PredId(p as u32)) == PredicateKind::Visibility);
            rules.push(rule.clone());
        }
        Ok(Grounding { body_of, rules, visibility })
    }
}

/// The true state: all true atoms, and which objects the camera sees.
#[derive(Clone, Debug, PartialEq)]
pub struct Truth {
    pub atoms: AtomSet,
    pub visible: Vec<bool>,
    /// Every atom evaluated, true or false, in `vocab.atoms_of` order.
    pub values: Vec<(AtomKey, bool)>,
}

impl Truth {
    /// What a perfect camera-bound sensor reports: atoms about visible
    /// objects, and visibility atoms for all.
    pub fn readings(&self, g: &Grounding) -> Vec<AtomReading> {
        self.values
            .iter()
            .filter(|(a, _)| g.visibility[a.predicate.index()] || a.args.iter().all(|o| self.visible[o.index()]))
            .map(|(a, val)| AtomReading { atom: a.clone(), value: *val, confidence: 1.0 })
            .collect()
    }
}

fn inside(w: &World, x: usize, y: usize) -> bool {
    let Some(int) = &w.spec.bodies[y].interior else { return false };
    let local = w.pose(y).inverse_transform_point(w.position(x)) - v(int.offset);
    let h = int.half_extents;
    local.x.abs() <= h[0] && local.y.abs() <= h[1] && local.z.abs() <= h[2]
}

fn inside_anything(w: &World, x: usize) -> bool {
    (0..w.bodies.len()).any(|y| y != x && inside(w, x, y))
}

/// Whether the centre of `x` is in the interior of `y`.
pub fn is_inside(w: &World, x: usize, y: usize) -> bool {
    inside(w, x, y)
}

/// Whether free body `x` rests on top of `y` (and is inside nothing).
pub fn rests_on(w: &World, x: usize, y: usize) -> bool {
    on(w, x, y)
}

fn on(w: &World, x: usize, y: usize) -> bool {
    // Only free bodies rest on things; fixed and jointed ones are held in place.
    let free = w.spec.bodies[x].kind == crate::scene::BodyKind::Dynamic && w.spec.bodies[x].joint.is_none();
    if x == y || !free || w.holding() == Some(x) || inside_anything(w, x) {
        return false;
    }
    let (Some(a), Some(b)) = (w.aabb(x), w.aabb(y)) else { return false };
    let c = w.position(x);
    let gap = a.mins.z - b.maxs.z;
    (-0.015..=0.02).contains(&gap) && c.x >= b.mins.x && c.x <= b.maxs.x && c.y >= b.mins.y && c.y <= b.maxs.y
}

fn articulation(w: &World, x: usize) -> Option<usize> {
    if w.spec.bodies[x].joint.is_some() {
        return Some(x);
    }
    w.spec.bodies[x].articulation.as_ref().and_then(|a| w.spec.body_index(a))
}

/// Whether free body `x` stands in the region the joint of `y` (or of its
/// articulation) sweeps: a revolute sweep is sampled and tested box
/// against box, a prismatic one is the box between its limits.
pub fn blocking(w: &World, x: usize, y: usize) -> bool {
    let Some(j) = articulation(w, y) else { return false };
    if w.spec.bodies[j].joint.as_ref().is_some_and(|js| js.kind == crate::scene::JointKind::Revolute) {
        return revolute_blocking(w, x, j);
    }
    // What rides inside the moving body does not block it.
    if x == y || x == j || inside(w, x, j) {
        return false;
    }
    let (Some(s), Some(a)) = (w.swept(j), w.aabb(x)) else { return false };
    let m = 0.003;
    a.mins.x + m < s.maxs.x
        && a.maxs.x - m > s.mins.x
        && a.mins.y + m < s.maxs.y
        && a.maxs.y - m > s.mins.y
        && a.mins.z + m < s.maxs.z
        && a.maxs.z - m > s.mins.z
}

fn free(w: &World, x: usize) -> bool {
    w.spec.bodies[x].kind == crate::scene::BodyKind::Dynamic && w.spec.bodies[x].joint.is_none()
}

/// Whether free body `x`, at its current pose, stands in revolute body `j`'s sweep.
fn revolute_blocking(w: &World, x: usize, j: usize) -> bool {
    if x == j || !free(w, x) || w.holding() == Some(x) || inside(w, x, j) {
        return false;
    }
    crate::kinematics::in_sweep(&w.spec.bodies[j], &crate::kinematics::boxes(&w.spec.bodies[x], &w.pose(x)), BLOCK_MARGIN)
}

/// How far boxes must interpenetrate to count as blocking (resting contact does not).
pub const BLOCK_MARGIN: f32 = 0.003;

/// Whether water falling from `out` lands in `c`'s interior.
pub fn below_outlet(w: &World, out: rapier3d::prelude::Vector, c: usize) -> bool {
    let Some(int) = &w.spec.bodies[c].interior else { return false };
    let local = w.pose(c).inverse_transform_point(out) - v(int.offset);
    let h = int.half_extents;
    local.x.abs() <= h[0] && local.y.abs() <= h[1] && local.z >= -h[2]
}

/// Where `x`'s water comes out (its origin when it has no outlet).
pub fn outlet(w: &World, x: usize) -> rapier3d::prelude::Vector {
    let local = w.spec.bodies[x].water.as_ref().map_or([0.0; 3], |s| s.outlet);
    w.pose(x).transform_point(v(local))
}

/// Whether body `f`'s footprint fits nowhere on `x`'s place region clear
/// of the other free bodies resting on `x`.
pub fn no_room(w: &World, x: usize, f: usize) -> bool {
    let Some([lo, hi]) = w.spec.bodies[x].place_region else { return false };
    let fb = &w.spec.bodies[f];
    let a = bladec_runtime::geometry::aabb(&crate::kinematics::boxes(fb, &Pose::IDENTITY));
    let h = [(a.maxs.x - a.mins.x) / 2.0, (a.maxs.y - a.mins.y) / 2.0];
    let pose = w.pose(x);
    let occupants: Vec<Aabb> = (0..w.bodies.len()).filter(|&o| o != x && o != f && on(w, o, x)).filter_map(|o| w.aabb(o)).collect();
    let (x0, x1, y0, y1) = (lo[0] + h[0], hi[0] - h[0], lo[1] + h[1], hi[1] - h[1]);
    // A region smaller than the footprint has no room at all.
    if x1 < x0 || y1 < y0 {
        return true;
    }
    let n = 9;
    for i in 0..n {
        for k in 0..n {
            let (cx, cy) = (x0 + (x1 - x0) * i as f32 / (n - 1) as f32, y0 + (y1 - y0) * k as f32 / (n - 1) as f32);
            let c = pose.transform_point(rapier3d::prelude::Vector::new(cx, cy, 0.0));
            if occupants.iter().all(|a| c.x + h[0] <= a.mins.x || c.x - h[0] >= a.maxs.x || c.y + h[1] <= a.mins.y || c.y - h[1] >= a.maxs.y) {
                return false;
            }
        }
    }
    true
}

fn unary(w: &World, rule: &Rule, name: &str, x: usize, visible: &[bool]) -> bool {
    match rule {
        Rule::Tag => w.spec.bodies[x].tags.iter().any(|t| t == name),
        Rule::Held => w.holding() == Some(x),
        Rule::Visible => visible[x],
        Rule::SwitchOn => w.switches[x] == Some(true),
        Rule::SwitchOff => w.switches[x] == Some(false),
        Rule::JointAbove(t) => articulation(w, x).and_then(|j| w.joint(j)).is_some_and(|q| q > *t),
        Rule::JointBelow(t) => articulation(w, x).and_then(|j| w.joint(j)).is_some_and(|q| q < *t),
        Rule::Turned(a) => {
            let d = wrap(w.yaw(x) - w.reference[x].1);
            if *a >= 0.0 {
                d > *a
            } else {
                d < *a
            }
        }
        Rule::Moved { direction, distance } => {
            let dir = v(*direction).normalize_or_zero();
            (w.position(x) - w.reference[x].0).dot(dir) > *distance
        }
        Rule::Filled => w.filled[x],
        Rule::Blocks(j) => w.spec.body_index(j).is_some_and(|j| revolute_or_prismatic_blocking(w, x, j)),
        Rule::NoRoomFor(f) => w.spec.body_index(f).is_some_and(|f| no_room(w, x, f)),
        Rule::On | Rule::OnTagged(_) | Rule::NotOn | Rule::Inside | Rule::Blocking | Rule::Over => false,
    }
}

/// `Blocks`: only free bodies block; through [`blocking`] otherwise.
fn revolute_or_prismatic_blocking(w: &World, x: usize, j: usize) -> bool {
    free(w, x) && blocking(w, x, j)
}

/// Whether `x`'s outlet is above `y`'s interior.
pub fn over(w: &World, x: usize, y: usize) -> bool {
    let Some(int) = &w.spec.bodies[y].interior else { return false };
    let local = w.pose(y).inverse_transform_point(outlet(w, x)) - v(int.offset);
    let h = int.half_extents;
    local.x.abs() <= h[0] && local.y.abs() <= h[1] && local.z >= -h[2]
}

fn binary(w: &World, rule: &Rule, x: usize, y: usize) -> bool {
    match rule {
        Rule::On => on(w, x, y),
        Rule::OnTagged(tag) => w.spec.bodies[y].tags.iter().any(|t| t == tag) && on(w, x, y),
        Rule::NotOn => x != y && !on(w, x, y),
        Rule::Inside => x != y && inside(w, x, y),
        Rule::Blocking => blocking(w, x, y),
        Rule::Over => x != y && over(w, x, y),
        _ => false,
    }
}

/// Evaluates every atom of the world.
pub fn truth(w: &World, vocab: &Vocabulary, g: &Grounding) -> Truth {
    let body_visible: Vec<bool> = (0..w.bodies.len()).map(|i| w.visible(i)).collect();
    let visible: Vec<bool> = g.body_of.iter().map(|&b| body_visible[b]).collect();
    let mut values = Vec::new();
    for (p, rule) in g.rules.iter().enumerate() {
        let pid = PredId(p as u32);
        let name = vocab.predicate_name(pid);
        let scope = w.spec.scope.get(&name);
        for atom in vocab.atoms_of(pid) {
            let b: Vec<usize> = atom.args.iter().map(|o| g.body_of[o.index()]).collect();
            let in_scope = scope.is_none_or(|tags| b.iter().zip(tags).all(|(&x, t)| t.is_empty() || w.spec.bodies[x].tags.iter().any(|bt| bt == t)));
            let value = in_scope
                && match b.as_slice() {
                    [x] => unary(w, rule, &name, *x, &body_visible),
                    [x, y] => binary(w, rule, *x, *y),
                    _ => false,
                };
            values.push((atom, value));
        }
    }
    let atoms = values.iter().filter(|(_, v)| *v).map(|(a, _)| a.clone()).collect();
    Truth { atoms, visible, values }
}

/// World AABB as `[minx, miny, minz, maxx, maxy, maxz]`.
pub fn aabb_array(a: &Aabb) -> [f32; 6] {
    [a.mins.x, a.mins.y, a.mins.z, a.maxs.x, a.maxs.y, a.maxs.z]
}
