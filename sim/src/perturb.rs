//! The real-world perturbations of the paper's kitchen experiments, as a
//! person would cause them between behaviors: an open drawer or door is
//! pushed back to its lower limit, or a free object resting on a support is
//! put somewhere else on it.

use crate::scene::BodyKind;
use crate::world::World;
use bladec_runtime::rng::SplitMix64;
use rapier3d::prelude::*;

/// Disturbs the scene once; returns what was done, `None` when nothing
/// could be disturbed. Held objects are never touched.
pub fn disturb(w: &mut World, rng: &mut SplitMix64) -> Option<String> {
    let n = w.bodies.len();
    let held = w.holding();
    let joints: Vec<usize> = (0..n).filter(|&i| w.spec.bodies[i].joint.as_ref().is_some_and(|j| w.joint(i).is_some_and(|q| q > j.limits[0] + 0.02)) && held != Some(i)).collect();
    let free: Vec<usize> = (0..n).filter(|&i| w.spec.bodies[i].kind == BodyKind::Dynamic && w.spec.bodies[i].joint.is_none() && held != Some(i)).collect();
    let on_table = |w: &World, i: usize| -> Option<usize> {
        (0..n).find(|&s| s != i && w.spec.bodies[s].place_region.is_some() && w.spec.bodies[s].interior.is_none() && crate::truth::rests_on(w, i, s))
    };
    let movable: Vec<(usize, usize)> = free.iter().filter_map(|&i| on_table(w, i).map(|s| (i, s))).collect();
    if joints.is_empty() && movable.is_empty() {
        return None;
    }
    let pick_joint = !joints.is_empty() && (movable.is_empty() || rng.chance(0.5));
    if pick_joint {
        let j = joints[rng.below(joints.len())];
        let lo = w.spec.bodies[j].joint.as_ref().map_or(0.0, |js| js.limits[0]);
        // What lies inside travels with it.
        let riders: Vec<(usize, Vector, f32)> = free.iter().filter(|&&i| crate::truth::is_inside(w, i, j)).map(|&i| (i, w.position(i), w.yaw(i))).collect();
        let before = w.position(j);
        w.set_joint(j, lo);
        let d = w.position(j) - before;
        for (i, p, yaw) in riders {
            w.set_pose(i, p + d, yaw);
        }
        return Some(format!("pushed {} back to its lower limit", w.spec.bodies[j].name));
    }
    let (i, s) = movable[rng.below(movable.len())];
    let [lo, hi] = w.spec.bodies[s].place_region?;
    let half = w.aabb(i).map(|a| a.half_extents()).unwrap_or(Vector::splat(0.025));
    let top = w.aabb(s).map_or(0.0, |a| a.maxs.z);
    let others: Vec<Vector> = free.iter().filter(|&&o| o != i).map(|&o| w.position(o)).collect();
    for _ in 0..100 {
        let x = lo[0] + half.x + (hi[0] - lo[0] - 2.0 * half.x) * rng.next_f64() as f32;
        let y = lo[1] + half.y + (hi[1] - lo[1] - 2.0 * half.y) * rng.next_f64() as f32;
        let p = w.pose(s).transform_point(Vector::new(x, y, 0.0));
        if others.iter().all(|o| (o.x - p.x).abs() > 0.075 || (o.y - p.y).abs() > 0.12) {
            w.set_pose(i, Vector::new(p.x, p.y, top + half.z + 0.002), w.yaw(i));
            return Some(format!("moved {} elsewhere on {}", w.spec.bodies[i].name, w.spec.bodies[s].name));
        }
    }
    None
}
