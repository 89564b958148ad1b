//! The real-world perturbations of the paper's kitchen experiments, as a
//! person would cause them between behaviors: an open drawer or door is
//! pushed back to its lower limit, or a free object resting on a support is
//! put somewhere else on it ([`disturb`], random); or what a scene's
//! `[[perturbation]]` scripts once a named behavior has run ([`apply`]:
//! the kettle moved from the sink to the table, the drawer closed).

use crate::scene::{BodyKind, PerturbAction};
use crate::world::World;
use bladec_planner::rng::SplitMix64;
use rapier3d::prelude::*;

/// Disturbs the scene once; returns what was done, `None` when nothing
/// could be disturbed. Held objects are never touched, and only what the
/// scene's `[person]` allows is done.
pub fn disturb(w: &mut World, rng: &mut SplitMix64) -> Option<String> {
    let n = w.bodies.len();
    let held = w.holding();
    let person = &w.spec.person;
    let open = |i: usize| w.spec.bodies[i].joint.as_ref().is_some_and(|j| w.joint(i).is_some_and(|q| q > j.limits[0] + 0.02));
    let joints: Vec<usize> = (0..n).filter(|&i| open(i) && held != Some(i) && person.may_close(&w.spec.bodies[i].name)).collect();
    let free: Vec<usize> = (0..n).filter(|&i| w.spec.bodies[i].kind == BodyKind::Dynamic && w.spec.bodies[i].joint.is_none() && held != Some(i)).collect();
    let on_table = |w: &World, i: usize| -> Option<usize> {
        (0..n).find(|&s| s != i && w.spec.bodies[s].place_region.is_some() && w.spec.bodies[s].interior.is_none() && crate::truth::rests_on(w, i, s))
    };
    let movable: Vec<(usize, usize)> =
        free.iter().filter(|&&i| person.may_move(&w.spec.bodies[i].name)).filter_map(|&i| on_table(w, i).map(|s| (i, s))).collect();
    if joints.is_empty() && movable.is_empty() {
        return None;
    }
    let pick_joint = !joints.is_empty() && (movable.is_empty() || rng.chance(0.5));
    if pick_joint {
        let j = joints[rng.below(joints.len())];
        drive(w, j, false);
        return Some(format!("pushed {} back to its lower limit", w.spec.bodies[j].name));
    }
    let (i, s) = movable[rng.below(movable.len())];
    move_onto(w, i, s, rng).then(|| format!("moved {} elsewhere on {}", w.spec.bodies[i].name, w.spec.bodies[s].name))
}

/// Drives jointed body `j` to its upper or lower limit; what lies inside travels with it.
fn drive(w: &mut World, j: usize, upper: bool) {
    let Some(limits) = w.spec.bodies[j].joint.as_ref().map(|js| js.limits) else { return };
    let n = w.bodies.len();
    let held = w.holding();
    let riders: Vec<(usize, Pose)> = (0..n)
        .filter(|&i| {
            Some(i) != held && i != j && w.spec.bodies[i].kind == BodyKind::Dynamic && w.spec.bodies[i].joint.is_none() && crate::truth::is_inside(w, i, j)
        })
        .map(|i| (i, w.pose(i)))
        .collect();
    let before = w.pose(j);
    w.set_joint(j, if upper { limits[1] } else { limits[0] });
    let delta = w.pose(j) * before.inverse();
    for (i, p) in riders {
        w.set_full_pose(i, delta * p);
    }
}

/// Drives jointed body `j` to a limit the way a person's hand does: its
/// velocity is set towards the limit at every physics step until it gets
/// there, so what lies inside rides along through contact (teleporting a
/// jointed body under resting objects makes rapier drop them).
fn push_to_limit(w: &mut World, j: usize, upper: bool) {
    let b = w.spec.bodies[j].clone();
    let Some(js) = &b.joint else { return };
    let target = if upper { js.limits[1] } else { js.limits[0] };
    let axis = crate::world::v(js.axis).normalize();
    let revolute = js.kind == crate::scene::JointKind::Revolute;
    // About 0.25 m/s or 1.5 rad/s, slowing down near the limit.
    let speed = if revolute { 1.5 } else { 0.25 };
    for _ in 0..600 {
        let Some(q) = w.joint(j) else { return };
        let err = target - q;
        if err.abs() < 0.002 {
            break;
        }
        let vel = axis * (err.signum() * speed.min(err.abs() * 20.0));
        if let Some(rb) = w.physics.bodies.get_mut(w.bodies[j].handle) {
            if revolute {
                rb.set_angvel(vel, true);
                rb.set_linvel(Vector::ZERO, true);
            } else {
                rb.set_linvel(vel, true);
            }
        }
        w.settle(1);
    }
    if let Some(rb) = w.physics.bodies.get_mut(w.bodies[j].handle) {
        rb.set_linvel(Vector::ZERO, true);
        rb.set_angvel(Vector::ZERO, true);
    }
    w.settle(10);
}

/// Applies a scripted perturbation; what was done, or `None` when it
/// cannot be done now (the body is held, or no free spot is left).
pub fn apply(w: &mut World, action: &PerturbAction, rng: &mut SplitMix64) -> Option<String> {
    let joint_of = |w: &World, n: &str| {
        let i = w.spec.body_index(n)?;
        if w.spec.bodies[i].joint.is_some() {
            return Some(i);
        }
        w.spec.bodies[i].articulation.as_ref().and_then(|a| w.spec.body_index(a))
    };
    match action {
        PerturbAction::Close(n) | PerturbAction::Open(n) => {
            let j = joint_of(w, n)?;
            if w.holding() == Some(j) {
                return None;
            }
            let upper = matches!(action, PerturbAction::Open(_));
            push_to_limit(w, j, upper);
            Some(format!("{} {n}", if upper { "opened" } else { "closed" }))
        }
        PerturbAction::Move { body, onto } => {
            let (i, s) = (w.spec.body_index(body)?, w.spec.body_index(onto)?);
            if w.holding() == Some(i) {
                return None;
            }
            move_onto(w, i, s, rng).then(|| format!("moved {body} onto {onto}"))
        }
    }
}

/// Puts free body `i` on a free spot of `s`'s place region, clear of the
/// other free bodies and of every joint's sweep.
fn move_onto(w: &mut World, i: usize, s: usize, rng: &mut SplitMix64) -> bool {
    let n = w.bodies.len();
    let held = w.holding();
    let free: Vec<usize> = (0..n).filter(|&o| w.spec.bodies[o].kind == BodyKind::Dynamic && w.spec.bodies[o].joint.is_none() && held != Some(o)).collect();
    let Some([lo, hi]) = w.spec.bodies[s].place_region else { return false };
    let half = w.aabb(i).map(|a| a.half_extents()).unwrap_or(Vector::splat(0.025));
    let top = w.aabb(s).map_or(0.0, |a| a.maxs.z);
    let others: Vec<Vector> = free.iter().filter(|&&o| o != i).map(|&o| w.position(o)).collect();
    for _ in 0..100 {
        let x = lo[0] + half.x + (hi[0] - lo[0] - 2.0 * half.x) * rng.next_f64() as f32;
        let y = lo[1] + half.y + (hi[1] - lo[1] - 2.0 * half.y) * rng.next_f64() as f32;
        let p = w.pose(s).transform_point(Vector::new(x, y, 0.0));
        let at = Vector::new(p.x, p.y, top + half.z + 0.002);
        if others.iter().all(|o| (o.x - p.x).abs() > 0.075 || (o.y - p.y).abs() > 0.12) && clear_of_sweeps(w, i, at) {
            w.set_pose(i, at, w.yaw(i));
            return true;
        }
    }
    false
}

/// Whether body `i` at `at` stays out of every revolute joint's sweep
/// (a person does not put things in a door's way unless scripted to).
fn clear_of_sweeps(w: &World, i: usize, at: Vector) -> bool {
    let mine = crate::kinematics::boxes(&w.spec.bodies[i], &Pose::from_parts(at, Rotation::from_rotation_z(w.yaw(i))));
    w.spec.bodies.iter().all(|b| {
        !b.joint.as_ref().is_some_and(|j| j.kind == crate::scene::JointKind::Revolute) || !crate::kinematics::in_sweep(b, &mine, crate::truth::BLOCK_MARGIN)
    })
}
