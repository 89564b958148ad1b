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
    /// predicates to the scene's rules; the error names the scene file (and
    /// line, where the scene says something) and what to add.
    pub fn new(spec: &SceneSpec, vocab: &Vocabulary) -> Result<Grounding, String> {
        let mut body_of = Vec::new();
        for o in 0..vocab.num_objects() {
            let name = vocab.object_name(ObjectId(o as u32));
            match spec.body_index(&name) {
                Some(i) => body_of.push(i),
                None => {
                    let names = spec.bodies.iter().map(|b| b.name.as_str());
                    let hint =
                        bladec_grammar::suggest::closest(&name, names).map(|s| format!(" (there is a body `{s}`: did you mean it?)")).unwrap_or_default();
                    let message = format!("the problem's object `{name}` has no body in scene `{}`{hint}", spec.name);
                    return Err(spec.error_at(&name, message, &format!("add a [[body]] with `name = \"{name}\"`: every problem object is a body")).to_string());
                }
            }
        }
        let mut rules = Vec::new();
        let mut visibility = Vec::new();
        for p in 0..vocab.domain.predicates.len() {
            let name = vocab.predicate_name(PredId(p as u32));
            let arity = vocab.domain.predicates[p].params.len();
            let Some(rule) = spec.predicates.get(&name) else {
                let names = spec.predicates.keys().map(String::as_str);
                let hint =
                    bladec_grammar::suggest::closest(&name, names).map(|s| format!(" (there is a rule for `{s}`: did you mean it?)")).unwrap_or_default();
                let message = format!("the domain's predicate `{name}` has no rule in scene `{}`{hint}", spec.name);
                let help = if arity > 2 {
                    format!("add `{name} = {{ facts = [[...]] }}` under [predicates] (a static relation; the other rules take 1 or 2 arguments)")
                } else {
                    format!("add `{name} = ...` under [predicates] (docs/sim.md lists the rules; `facts` for a static relation)")
                };
                return Err(spec.error_at("[predicates]", message, &help).to_string());
            };
            if let Some(n) = rule.arity().filter(|&n| n != arity) {
                let message = format!(
                    "the domain's predicate `{name}` takes {arity} argument{}, but its rule `{}` in scene `{}` is about {n}",
                    if arity == 1 { "" } else { "s" },
                    rule.name(),
                    spec.name
                );
                let help = "give it a rule of its arity (docs/sim.md lists them); a static relation is `facts = [[\"a\", \"b\"]]`";
                return Err(spec.error_at(&name, message, help).to_string());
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
        Rule::On | Rule::OnTagged(_) | Rule::NotOn | Rule::Inside | Rule::Blocking | Rule::Over | Rule::Facts(_) => false,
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
                && match (rule, b.as_slice()) {
                    (Rule::Facts(facts), _) => facts.iter().any(|f| f.len() == b.len() && f.iter().zip(&b).all(|(n, &x)| w.spec.bodies[x].name == *n)),
                    (_, [x]) => unary(w, rule, &name, *x, &body_visible),
                    (_, [x, y]) => binary(w, rule, *x, *y),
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

/// Why `atom` is false in the world, in the scene's terms: the rule that
/// computes it and what it measured (a joint's position against the
/// threshold, what the gripper holds, where a body rests), so a behavior
/// whose effect never holds can be debugged from the message.
pub fn why_false(w: &World, vocab: &Vocabulary, g: &Grounding, atom: &AtomKey) -> String {
    let p = atom.predicate.index();
    let name = vocab.predicate_name(atom.predicate);
    let b: Vec<usize> = atom.args.iter().map(|o| g.body_of[o.index()]).collect();
    let body = |i: usize| w.spec.bodies[i].name.as_str();
    if let Some(tags) = w.spec.scope.get(&name) {
        let outside = |(x, t): &(usize, &String)| !t.is_empty() && !w.spec.bodies[*x].tags.iter().any(|bt| bt == *t);
        if let Some((x, t)) = b.iter().copied().zip(tags).find(outside) {
            return format!("`[scope]` limits `{name}` to bodies tagged `{t}`, and `{}` is not", body(x));
        }
    }
    let rule = &g.rules[p];
    let measured = match (rule, b.as_slice()) {
        (Rule::JointAbove(t) | Rule::JointBelow(t), [x]) => match articulation(w, *x).and_then(|j| w.joint(j).map(|q| (j, q))) {
            Some((j, q)) => {
                let limits = w.spec.bodies[j].joint.as_ref().map_or([0.0; 2], |js| js.limits);
                let side = if matches!(rule, Rule::JointAbove(_)) { "above" } else { "below" };
                format!("`{}`'s joint is at {q:.3}, not {side} {t} (its limits are [{}, {}])", body(j), limits[0], limits[1])
            }
            None => format!("`{}` has no joint", body(*x)),
        },
        (Rule::SwitchOn | Rule::SwitchOff, [x]) => match w.switches[*x] {
            Some(on) => format!("`{}`'s switch is {}", body(*x), if on { "on" } else { "off" }),
            None => format!("`{}` has no switch", body(*x)),
        },
        (Rule::Held, [x]) => match w.holding() {
            Some(h) => format!("the gripper holds `{}`, not `{}`", body(h), body(*x)),
            None => format!("the gripper holds nothing (`{}` was not grasped, or slipped)", body(*x)),
        },
        (Rule::On | Rule::OnTagged(_), [x, y]) => {
            let where_ = (0..w.bodies.len()).find(|&s| s != *x && on(w, *x, s)).map_or_else(
                || if w.holding() == Some(*x) { "it is held".to_string() } else { "it rests on nothing the scene knows".to_string() },
                |s| format!("it rests on `{}`", body(s)),
            );
            format!("`{}` does not rest on `{}`: {where_}", body(*x), body(*y))
        }
        (Rule::Inside, [x, y]) => {
            let p = w.position(*x);
            format!("`{}`'s centre ({:.3}, {:.3}, {:.3}) is not in `{}`'s interior", body(*x), p.x, p.y, p.z, body(*y))
        }
        (Rule::Filled, [x]) => format!("no running outlet has been over `{}`'s interior", body(*x)),
        (Rule::Visible, [x]) => format!("no camera ray reaches `{}`", body(*x)),
        (Rule::Tag, [x]) => format!("`{}` is not tagged `{name}`", body(*x)),
        (Rule::Facts(_), _) => "the scene does not list it among the rule's facts".to_string(),
        _ => format!("its rule `{}` does not hold", rule.name()),
    };
    format!("{} is computed by the rule `{}`: {measured}", vocab.atom_text(atom), rule.name())
}
