//! Joint kinematics and box geometry computed from the scene alone: where a
//! jointed body is at joint coordinate `q`, its oriented boxes, and the
//! region a revolute joint sweeps (sampled poses, tested box against box).
//! Ground truth, the sampler and the controllers share it, so "the door's
//! sweep" means the same thing to all three.

use crate::scene::{BodySpec, JointKind, JointSpec};
use crate::world::v;
use rapier3d::parry::query::intersection_test;
use rapier3d::parry::shape::Cuboid;
use rapier3d::prelude::*;

/// Poses sampled along a revolute sweep (every ~5 degrees over 1.5 rad).
const SWEEP_SAMPLES: usize = 18;

/// An oriented box: its pose and half extents.
pub type Obb = (Pose, Vector);

/// The body's declared pose (`q = 0` for jointed bodies).
pub fn rest_pose(b: &BodySpec) -> Pose {
    Pose::from_parts(v(b.position), Rotation::from_rotation_z(b.yaw))
}

/// The unit rotation of `q` radians about the joint's axis.
fn turn(j: &JointSpec, q: f32) -> Rotation {
    Rotation::from_axis_angle(v(j.axis).normalize(), q)
}

/// The pose of jointed body `b` at joint coordinate `q`.
pub fn joint_pose(b: &BodySpec, j: &JointSpec, q: f32) -> Pose {
    let rest = rest_pose(b);
    match j.kind {
        JointKind::Prismatic => Pose::from_parts(rest.translation + v(j.axis).normalize() * q, rest.rotation),
        JointKind::Revolute => {
            let anchor = rest.transform_point(v(j.anchor));
            let r = turn(j, q);
            Pose::from_parts(anchor + r * (rest.translation - anchor), r * rest.rotation)
        }
    }
}

/// The joint coordinate of a revolute body at `pose`: the signed angle
/// about the axis from its declared pose.
pub fn revolute_angle(b: &BodySpec, j: &JointSpec, pose: &Pose) -> f32 {
    let rel = pose.rotation * rest_pose(b).rotation.inverse();
    let (axis, angle) = rel.to_axis_angle();
    let signed = if axis.dot(v(j.axis).normalize()) < 0.0 { -angle } else { angle };
    crate::world::wrap(signed)
}

/// The body's cuboids in the world at `pose`.
pub fn boxes(b: &BodySpec, pose: &Pose) -> Vec<Obb> {
    b.shapes.iter().map(|s| (*pose * Pose::from_translation(v(s.offset)), v(s.cuboid))).collect()
}

/// Whether two sets of boxes overlap by more than `margin` (each box shrunk by it).
pub fn overlap(a: &[Obb], b: &[Obb], margin: f32) -> bool {
    a.iter().any(|(pa, ha)| {
        let ca = Cuboid::new((*ha - Vector::splat(margin)).max(Vector::splat(1e-4)));
        b.iter().any(|(pb, hb)| {
            let cb = Cuboid::new((*hb - Vector::splat(margin)).max(Vector::splat(1e-4)));
            intersection_test(pa, &ca, pb, &cb).is_ok_and(|i| i.intersecting)
        })
    })
}

/// Poses of a jointed body over its whole range, lower to upper limit.
pub fn sweep_poses(b: &BodySpec, j: &JointSpec) -> Vec<Pose> {
    let n = match j.kind {
        JointKind::Prismatic => 2,
        JointKind::Revolute => SWEEP_SAMPLES.max(((j.limits[1] - j.limits[0]) / 0.08).ceil() as usize + 1),
    };
    (0..n).map(|k| joint_pose(b, j, j.limits[0] + (j.limits[1] - j.limits[0]) * k as f32 / (n - 1).max(1) as f32)).collect()
}

/// Whether boxes `obstacle` intersect the region jointed body `b` sweeps.
pub fn in_sweep(b: &BodySpec, obstacle: &[Obb], margin: f32) -> bool {
    let Some(j) = &b.joint else { return false };
    let oa = aabb(obstacle);
    sweep_poses(b, j).iter().any(|p| {
        let door = boxes(b, p);
        // Box tests only where the axis-aligned boxes meet.
        let da = aabb(&door);
        (0..3).all(|k| oa[k] < da[k + 3] && da[k] < oa[k + 3]) && overlap(&door, obstacle, margin)
    })
}

/// `[minx, miny, minz, maxx, maxy, maxz]` of boxes.
pub fn aabb(boxes: &[Obb]) -> [f32; 6] {
    let mut out = [f32::INFINITY, f32::INFINITY, f32::INFINITY, f32::NEG_INFINITY, f32::NEG_INFINITY, f32::NEG_INFINITY];
    for (p, h) in boxes {
        for k in 0..8 {
            let c = Vector::new(if k & 1 == 0 { -h.x } else { h.x }, if k & 2 == 0 { -h.y } else { h.y }, if k & 4 == 0 { -h.z } else { h.z });
            let w = p.transform_point(c);
            for (i, x) in [w.x, w.y, w.z].into_iter().enumerate() {
                out[i] = out[i].min(x);
                out[i + 3] = out[i + 3].max(x);
            }
        }
    }
    out
}

/// The axis-aligned box around everything a jointed body sweeps.
pub fn sweep_aabb(b: &BodySpec) -> Option<[f32; 6]> {
    let j = b.joint.as_ref()?;
    let all: Vec<Obb> = sweep_poses(b, j).iter().flat_map(|p| boxes(b, p)).collect();
    Some(aabb(&all))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn door() -> BodySpec {
        let text = r#"
name = "door"
kind = "dynamic"
position = [0.1, 0.0, 0.1]
shapes = [{ cuboid = [0.1, 0.01, 0.1] }]
joint = { kind = "revolute", axis = [0.0, 0.0, -1.0], anchor = [-0.1, 0.0, 0.0], limits = [0.0, 1.5], handle_up = [0.0, 0.0, 0.0], handle_down = [0.0, 0.0, 0.0] }
"#;
        toml::from_str(text).expect("door")
    }

    #[test]
    fn a_door_turns_about_its_hinge() {
        let d = door();
        let j = d.joint.clone().expect("joint");
        let open = joint_pose(&d, &j, std::f32::consts::FRAC_PI_2);
        // Hinge at x = 0; a quarter turn clockwise from above puts the
        // door's centre in front of the hinge (-y).
        assert!((open.translation - Vector::new(0.0, -0.1, 0.1)).length() < 1e-4, "{:?}", open.translation);
        assert!((revolute_angle(&d, &j, &open) - std::f32::consts::FRAC_PI_2).abs() < 1e-4);
    }

    #[test]
    fn an_obstacle_in_front_of_the_door_is_in_its_sweep_and_one_behind_is_not() {
        let d = door();
        let block = |x: f32, y: f32| vec![(Pose::from_translation(Vector::new(x, y, 0.05)), Vector::splat(0.03))];
        assert!(in_sweep(&d, &block(0.08, -0.08), 0.002));
        assert!(!in_sweep(&d, &block(0.08, 0.08), 0.002));
        assert!(!in_sweep(&d, &block(0.3, -0.05), 0.002));
    }
}
