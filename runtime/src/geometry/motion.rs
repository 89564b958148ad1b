//! How a jointed object moves: sliding along a direction or turning about
//! a hinge, as a function of the joint coordinate (metres or radians), and
//! the poses a sweep over a range of coordinates passes through. A door's
//! sweep means the same to the runtime's blocking test, the simulator's
//! ground truth, its sampler and its controllers because all of them take
//! poses from here.

use parry3d::math::{Pose, Rotation, Vector};

/// The motion of a joint, in world coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Motion {
    /// Translation along `direction` (unit) by the coordinate.
    Slide { direction: Vector },
    /// Rotation about the line through `pivot` along `axis` (unit) by the
    /// coordinate, right-handed.
    Hinge { pivot: Vector, axis: Vector },
}

impl Motion {
    /// A slide along `direction`, normalised.
    pub fn slide(direction: Vector) -> Self {
        Motion::Slide { direction: direction.normalize() }
    }

    /// A hinge through `pivot` about `axis`, normalised.
    pub fn hinge(pivot: Vector, axis: Vector) -> Self {
        Motion::Hinge { pivot, axis: axis.normalize() }
    }

    /// The pose of an object at `rest` (coordinate 0) moved to coordinate `q`.
    pub fn pose_at(&self, rest: &Pose, q: f32) -> Pose {
        match *self {
            Motion::Slide { direction } => Pose::from_parts(rest.translation + direction * q, rest.rotation),
            Motion::Hinge { pivot, axis } => {
                let r = Rotation::from_axis_angle(axis, q);
                Pose::from_parts(pivot + r * (rest.translation - pivot), r * rest.rotation)
            }
        }
    }

    /// `samples` poses (at least two) at evenly spaced coordinates from
    /// `from` to `to`, both included.
    pub fn sweep(&self, rest: &Pose, from: f32, to: f32, samples: usize) -> Vec<Pose> {
        let n = samples.max(2);
        (0..n).map(|k| self.pose_at(rest, from + (to - from) * k as f32 / (n - 1) as f32)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_hinge_turns_about_its_pivot_and_a_slide_keeps_the_rotation() {
        let rest = Pose::from_translation(Vector::new(0.1, 0.0, 0.1));
        let door = Motion::hinge(Vector::new(0.0, 0.0, 0.1), Vector::new(0.0, 0.0, -2.0));
        let open = door.pose_at(&rest, std::f32::consts::FRAC_PI_2);
        assert!((open.translation - Vector::new(0.0, -0.1, 0.1)).length() < 1e-6, "{:?}", open.translation);
        let drawer = Motion::slide(Vector::new(0.0, 3.0, 0.0));
        let out = drawer.pose_at(&rest, 0.2);
        assert!((out.translation - Vector::new(0.1, 0.2, 0.1)).length() < 1e-6);
        assert_eq!(out.rotation, rest.rotation);
        let poses = door.sweep(&rest, 0.0, 1.0, 5);
        assert_eq!(poses.len(), 5);
        assert_eq!(poses[0], door.pose_at(&rest, 0.0));
        assert_eq!(poses[4], door.pose_at(&rest, 1.0));
    }
}
