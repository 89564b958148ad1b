//! Initial-state samplers: a problem's `:init` realised as a physical
//! scene, with random poses. Each location atom is inverted through its
//! rule: `(is-open d)` (joint above t) sets the joint to its upper limit,
//! `(is-in b d)` puts `b` at a random spot of `d`'s place region,
//! `(is-blocking b s)` puts `b` in the region `s`'s joint sweeps, `(is-on
//! b t)` at a random free spot of `t`, switches as stated. The result is
//! checked against ground truth, so a state the scene cannot realise is an
//! error rather than a silently different task.

use crate::kinematics::{boxes, in_sweep};
use crate::scene::{BodyKind, JointKind, Rule};
use crate::truth::{blocking, over, truth, Grounding, BLOCK_MARGIN};
use crate::world::{v, World};
use bladec_planner::rng::SplitMix64;
use bladec_planner::task::AtomKey;
use bladec_runtime::geometry::overlap;
use bladec_runtime::AtomSet;
use bladec_runtime::Vocabulary;
use rapier3d::prelude::*;

/// Minimum distance between two placed bodies' centres along x (so that
/// straight pushes do not hit a neighbour) or along y.
const SEPARATION: f32 = 0.075;

fn uniform(rng: &mut SplitMix64, lo: f32, hi: f32) -> f32 {
    lo + (hi - lo) * rng.next_f64() as f32
}

/// The problem's initial atoms.
pub fn init_atoms(vocab: &Vocabulary) -> AtomSet {
    vocab.problem.init.iter().map(AtomKey::from).collect()
}

/// Realises `init` in `world` with poses drawn from `seed`.
pub fn realise(world: &mut World, vocab: &Vocabulary, g: &Grounding, init: &AtomSet, seed: u64) -> Result<(), String> {
    let mut last = String::new();
    for attempt in 0..20u64 {
        let mut rng = SplitMix64::new(seed.wrapping_mul(0x9E37_79B9).wrapping_add(attempt));
        match try_realise(world, vocab, g, init, &mut rng) {
            Ok(()) => return Ok(()),
            Err(e) => last = e,
        }
    }
    Err(format!("cannot realise the initial state in scene `{}`: {last}", world.spec.name))
}

fn try_realise(world: &mut World, vocab: &Vocabulary, g: &Grounding, init: &AtomSet, rng: &mut SplitMix64) -> Result<(), String> {
    let spec = world.spec.clone();
    let n = spec.bodies.len();
    let owner = |x: usize| if spec.bodies[x].joint.is_some() { Some(x) } else { spec.bodies[x].articulation.as_ref().and_then(|a| spec.body_index(a)) };
    for (i, b) in spec.bodies.iter().enumerate() {
        world.set_pose(i, v(b.position), b.yaw);
        if let Some(s) = &b.switch {
            world.switches[i] = Some(s.on);
        }
        world.filled[i] = false;
    }
    // Atoms (p x) that say free body x blocks a revolute sweep (or not):
    // placements of x must agree with init on each of them.
    let mut sweep_atoms: Vec<Vec<(usize, bool)>> = vec![Vec::new(); n];
    for (p, rule) in g.rules.iter().enumerate() {
        let pid = bladec_compiler::ir::PredId(p as u32);
        for atom in vocab.atoms_of(pid) {
            let b: Vec<usize> = atom.args.iter().map(|o| g.body_of[o.index()]).collect();
            let (x, door) = match (rule, b.as_slice()) {
                (Rule::Blocks(d), [x]) => (*x, spec.body_index(d)),
                (Rule::Blocking, [x, y]) => (*x, owner(*y).filter(|&j| spec.bodies[j].joint.as_ref().is_some_and(|js| js.kind == JointKind::Revolute))),
                _ => continue,
            };
            if let Some(j) = door {
                sweep_atoms[x].push((j, init.contains(&atom)));
            }
        }
    }
    let mut support: Vec<Option<usize>> = vec![None; n];
    let mut blocks: Vec<Option<usize>> = vec![None; n];
    let mut inside: Vec<Option<usize>> = vec![None; n];
    for atom in init {
        let rule = &g.rules[atom.predicate.index()];
        let b: Vec<usize> = atom.args.iter().map(|o| g.body_of[o.index()]).collect();
        match (rule, b.as_slice()) {
            (Rule::JointAbove(_), [x]) => {
                if let Some(j) = owner(*x) {
                    let hi = spec.bodies[j].joint.as_ref().map_or(0.0, |js| js.limits[1]);
                    world.set_joint(j, hi);
                }
            }
            (Rule::JointBelow(_), [x]) => {
                if let Some(j) = owner(*x) {
                    let lo = spec.bodies[j].joint.as_ref().map_or(0.0, |js| js.limits[0]);
                    world.set_joint(j, lo);
                }
            }
            (Rule::Over, [x, y]) => {
                // The limit at which the outlet is over the target.
                if let Some(j) = owner(*x) {
                    let limits = spec.bodies[j].joint.as_ref().map_or([0.0, 0.0], |js| js.limits);
                    let at = limits.into_iter().rev().find(|&q| {
                        world.set_joint(j, q);
                        over(world, *x, *y)
                    });
                    if at.is_none() {
                        return Err(format!("`{}` is over `{}` at neither joint limit", spec.bodies[*x].name, spec.bodies[*y].name));
                    }
                }
            }
            (Rule::Filled, [x]) => world.filled[*x] = true,
            (Rule::SwitchOn, [x]) => world.switches[*x] = Some(true),
            (Rule::SwitchOff, [x]) => world.switches[*x] = Some(false),
            (Rule::On | Rule::OnTagged(_), [x, y]) => support[*x] = Some(*y),
            (Rule::Inside, [x, y]) => inside[*x] = Some(*y),
            (Rule::Blocking, [x, y]) => blocks[*x] = Some(*y),
            _ => {}
        }
    }
    // Bodies on other movable bodies (stacks) go after their supports.
    let mut order: Vec<usize> = (0..n).filter(|&i| spec.bodies[i].kind == BodyKind::Dynamic && spec.bodies[i].joint.is_none()).collect();
    order.sort_by_key(|&i| support[i].is_some_and(|s| spec.bodies[s].kind == BodyKind::Dynamic));
    let mut placed: Vec<Vector> = Vec::new();
    for &x in &order {
        let container = inside[x].or(support[x]);
        let Some(y) = container else { continue };
        let half = world.aabb(x).map(|a| a.half_extents()).unwrap_or(Vector::splat(0.025));
        let yaw = uniform(rng, -0.4, 0.4);
        let yb = &spec.bodies[y];
        let prismatic_block = blocks[x].filter(|&t| owner(t).is_some_and(|j| spec.bodies[j].joint.as_ref().is_some_and(|js| js.kind == JointKind::Prismatic)));
        let pos = if let Some(target) = prismatic_block {
            let j = owner(target).ok_or_else(|| format!("`{}` blocks `{}`, which has no joint", spec.bodies[x].name, yb.name))?;
            let (s, now) = (world.swept(j).ok_or("no sweep")?, world.aabb(j).ok_or("no box")?);
            // In the sweep, clear of where the moving body is now.
            let free: Vec<(f32, f32)> =
                [(s.mins.x + half.x, now.mins.x - half.x - 0.01), (now.maxs.x + half.x + 0.01, s.maxs.x - half.x)].into_iter().filter(|(a, b)| b > a).collect();
            let &(lo, hi) = free.get(rng.below(free.len().max(1))).ok_or("the sweep has no free room")?;
            let top = world.aabb(y).map_or(0.0, |a| a.maxs.z);
            Vector::new(uniform(rng, lo, hi), (s.mins.y + s.maxs.y) / 2.0, top + half.z + 0.002)
        } else if yb.kind == BodyKind::Dynamic && yb.joint.is_none() && inside[x].is_none() {
            let below = world.position(y);
            let top = world.aabb(y).map_or(0.0, |a| a.maxs.z);
            Vector::new(below.x, below.y, top + half.z + 0.002)
        } else {
            let [lo, hi] = yb
                .place_region
                .or_else(|| {
                    yb.interior.as_ref().map(|i| {
                        [[i.offset[0] - i.half_extents[0], i.offset[1] - i.half_extents[1]], [i.offset[0] + i.half_extents[0], i.offset[1] + i.half_extents[1]]]
                    })
                })
                .ok_or_else(|| format!("`{}` has no place_region or interior to put `{}` in", yb.name, spec.bodies[x].name))?;
            let pose = world.pose(y);
            let z = match (&yb.interior, inside[x].is_some()) {
                (Some(int), true) => pose.transform_point(v(int.offset)).z - int.half_extents[2] + half.z + 0.004,
                _ => world.aabb(y).map_or(0.0, |a| a.maxs.z) + half.z + 0.002,
            };
            let mut found = None;
            let tries = if sweep_atoms[x].is_empty() { 200 } else { 2000 };
            for _ in 0..tries {
                let local = Vector::new(uniform(rng, lo[0] + half.x, hi[0] - half.x), uniform(rng, lo[1] + half.y, hi[1] - half.y), 0.0);
                let p = pose.transform_point(local);
                if placed.iter().all(|q| (q.x - p.x).abs() > SEPARATION || (q.y - p.y).abs() > SEPARATION * 1.6)
                    && agrees_with_sweeps(world, x, Vector::new(p.x, p.y, z), yaw, &sweep_atoms[x])
                {
                    found = Some(p);
                    break;
                }
            }
            let p = found.ok_or_else(|| format!("no free spot for `{}` on `{}`", spec.bodies[x].name, yb.name))?;
            Vector::new(p.x, p.y, z)
        };
        world.set_pose(x, pos, yaw);
        placed.push(pos);
    }
    world.settle(30);
    world.mark_reference();
    // Check: every atom of init about a visible object holds, and no
    // location atom holds that init does not state.
    let t = truth(world, vocab, g);
    for (atom, value) in &t.values {
        let stated = init.contains(atom);
        let rule = &g.rules[atom.predicate.index()];
        if matches!(rule, Rule::NotOn | Rule::Turned(_) | Rule::Moved { .. }) {
            continue;
        }
        // Joint and switch atoms the problem leaves out may hold of
        // objects the domain does not use them for (a closed slider).
        // Problems state visibility for what must be seen; an object put
        // inside something without it must be hidden there.
        let location = match rule {
            Rule::Visible => atom.args.iter().all(|o| inside[g.body_of[o.index()]].is_some()),
            _ => matches!(
                rule,
                Rule::On
                    | Rule::OnTagged(_)
                    | Rule::Inside
                    | Rule::Blocking
                    | Rule::Held
                    | Rule::Filled
                    | Rule::Over
                    | Rule::Blocks(_)
                    | Rule::NoRoomFor(_)
                    | Rule::Facts(_)
            ),
        };
        if *value != stated && (stated || location) {
            return Err(format!("{} is {} after placing, but the problem says {}", vocab.atom_text(atom), value, stated));
        }
    }
    let _ = blocking;
    Ok(())
}

/// Whether `x` at `pos` blocks exactly the revolute sweeps init says it
/// blocks, and, where it must block one, stands clear of the door itself.
fn agrees_with_sweeps(world: &World, x: usize, pos: Vector, yaw: f32, atoms: &[(usize, bool)]) -> bool {
    let spec = &world.spec;
    let mine = boxes(&spec.bodies[x], &Pose::from_parts(pos, Rotation::from_rotation_z(yaw)));
    atoms.iter().all(|&(j, stated)| {
        let hit = in_sweep(&spec.bodies[j], &mine, BLOCK_MARGIN);
        hit == stated && (!stated || !overlap(&boxes(&spec.bodies[j], &world.pose(j)), &mine, 0.0))
    })
}
