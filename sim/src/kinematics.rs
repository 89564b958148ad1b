//! Joint kinematics and box geometry of the scene's bodies: where a
//! jointed body is at joint coordinate `q`, its oriented boxes, and the
//! region a joint sweeps (sampled poses, tested box against box). The
//! geometry itself is the runtime's (`bladec_runtime::geometry`: motions,
//! sweeps, box overlap), so "the door's sweep" means the same thing to
//! ground truth, the sampler, the controllers and a real stack's oracle;
//! this module only reads the scene's body and joint specs into it.

use crate::scene::{BodySpec, JointKind, JointSpec};
use crate::world::v;
use bladec_runtime::geometry::{aabb, overlap, Aabb, Motion, Obb};
use rapier3d::prelude::*;

/// Poses sampled along a revolute sweep (every ~5 degrees over 1.5 rad).
const SWEEP_SAMPLES: usize = 18;

/// The body's declared pose (`q = 0` for jointed bodies).
pub fn rest_pose(b: &BodySpec) -> Pose {
    Pose::from_parts(v(b.position), Rotation::from_rotation_z(b.yaw))
}

/// How joint `j` of body `b` moves, in the world.
fn motion(b: &BodySpec, j: &JointSpec) -> Motion {
    match j.kind {
        JointKind::Prismatic => Motion::slide(v(j.axis)),
        JointKind::Revolute => Motion::hinge(rest_pose(b).transform_point(v(j.anchor)), v(j.axis)),
    }
}

/// The pose of jointed body `b` at joint coordinate `q`.
pub fn joint_pose(b: &BodySpec, j: &JointSpec, q: f32) -> Pose {
    motion(b, j).pose_at(&rest_pose(b), q)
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
    b.shapes.iter().map(|s| Obb::new(*pose * Pose::from_translation(v(s.offset)), v(s.cuboid))).collect()
}

/// Poses of a jointed body over its whole range, lower to upper limit.
pub fn sweep_poses(b: &BodySpec, j: &JointSpec) -> Vec<Pose> {
    let n = match j.kind {
        JointKind::Prismatic => 2,
        JointKind::Revolute => SWEEP_SAMPLES.max(((j.limits[1] - j.limits[0]) / 0.08).ceil() as usize + 1),
    };
    motion(b, j).sweep(&rest_pose(b), j.limits[0], j.limits[1], n)
}

/// Whether boxes `obstacle` intersect the region jointed body `b` sweeps.
pub fn in_sweep(b: &BodySpec, obstacle: &[Obb], margin: f32) -> bool {
    let Some(j) = &b.joint else { return false };
    let oa = aabb(obstacle);
    sweep_poses(b, j).iter().any(|p| {
        let door = boxes(b, p);
        // Box tests only where the axis-aligned boxes meet.
        let da = aabb(&door);
        (0..3).all(|k| oa.mins[k] < da.maxs[k] && da.mins[k] < oa.maxs[k]) && overlap(&door, obstacle, margin)
    })
}

/// The axis-aligned box around everything a jointed body sweeps.
pub fn sweep_aabb(b: &BodySpec) -> Option<Aabb> {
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
        let block = |x: f32, y: f32| vec![Obb::new(Pose::from_translation(Vector::new(x, y, 0.05)), Vector::splat(0.03))];
        assert!(in_sweep(&d, &block(0.08, -0.08), 0.002));
        assert!(!in_sweep(&d, &block(0.08, 0.08), 0.002));
        assert!(!in_sweep(&d, &block(0.3, -0.05), 0.002));
    }
}
