//! Oriented boxes: what a body made of cuboids occupies at a pose, whether
//! two sets of boxes overlap by more than a margin (the blocking test of a
//! sweep, sampled pose by pose), and the axis-aligned box around a set
//! (a cheap prefilter before the oriented test).

use parry3d::bounding_volume::Aabb;
use parry3d::math::{Pose, Vector};
use parry3d::query::intersection_test;
use parry3d::shape::Cuboid;

/// A box: its centre's pose and its half extents along the pose's axes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Obb {
    pub pose: Pose,
    pub half_extents: Vector,
}

impl Obb {
    pub fn new(pose: Pose, half_extents: Vector) -> Self {
        Obb { pose, half_extents }
    }

    /// The box's eight corners in the world.
    pub fn corners(&self) -> [Vector; 8] {
        let h = self.half_extents;
        std::array::from_fn(|k| {
            let c = Vector::new(if k & 1 == 0 { -h.x } else { h.x }, if k & 2 == 0 { -h.y } else { h.y }, if k & 4 == 0 { -h.z } else { h.z });
            self.pose.transform_point(c)
        })
    }
}

/// Whether two sets of boxes overlap by more than `margin` (each box shrunk
/// by it, so boxes merely touching, or resting on each other, do not).
pub fn overlap(a: &[Obb], b: &[Obb], margin: f32) -> bool {
    let shrunk = |o: &Obb| Cuboid::new((o.half_extents - Vector::splat(margin)).max(Vector::splat(1e-4)));
    a.iter().any(|oa| {
        let ca = shrunk(oa);
        b.iter().any(|ob| intersection_test(&oa.pose, &ca, &ob.pose, &shrunk(ob)).is_ok_and(|i| i.intersecting))
    })
}

/// The axis-aligned box around `boxes` (an empty, inverted box for none).
pub fn aabb(boxes: &[Obb]) -> Aabb {
    let mut out = Aabb::new_invalid();
    for b in boxes {
        for c in b.corners() {
            out.mins = out.mins.min(c);
            out.maxs = out.maxs.max(c);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn boxes_overlap_beyond_the_margin_only() {
        let at = |x: f32| [Obb::new(Pose::from_translation(Vector::new(x, 0.0, 0.0)), Vector::splat(0.05))];
        assert!(overlap(&at(0.0), &at(0.08), 0.002));
        // Touching faces are not an overlap once shrunk by the margin.
        assert!(!overlap(&at(0.0), &at(0.1), 0.002));
        assert!(!overlap(&at(0.0), &at(0.3), 0.0));
        let a = aabb(&[at(0.0)[0], at(0.3)[0]]);
        assert!((a.mins - Vector::splat(-0.05)).length() < 1e-6 && (a.maxs - Vector::new(0.35, 0.05, 0.05)).length() < 1e-6, "{a:?}");
    }
}
