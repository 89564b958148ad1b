//! A scene of named, posed shapes for a real stack's geometry oracle: the
//! region a door or slider sweeps (poses from [`Motion`]), and the
//! geometric relations BLADE domains check in the now (blocking, on, in,
//! reachability, free placement), with a [`GeometryOracle`] that evaluates
//! geometric predicates through a table of [`Relation`]s.

use super::Motion;
use crate::{Atom, GeometryOracle, Observation, Vocabulary};
use parry3d::bounding_volume::Aabb;
use parry3d::math::{Pose, Vector};
use parry3d::query::{distance, intersection_test};
use parry3d::shape::{Ball, Cuboid, Cylinder, Shape};
use serde::Deserialize;
use std::collections::BTreeMap;

/// A primitive shape, centred on its pose.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(rename_all = "lowercase", tag = "kind")]
pub enum ShapeSpec {
    Cuboid {
        half_extents: [f32; 3],
    },
    Ball {
        radius: f32,
    },
    /// Axis along local y.
    Cylinder {
        half_height: f32,
        radius: f32,
    },
}

impl ShapeSpec {
    fn shape(&self) -> Box<dyn Shape> {
        match *self {
            ShapeSpec::Cuboid { half_extents: [x, y, z] } => Box::new(Cuboid::new(Vector::new(x, y, z))),
            ShapeSpec::Ball { radius } => Box::new(Ball::new(radius)),
            ShapeSpec::Cylinder { half_height, radius } => Box::new(Cylinder::new(half_height, radius)),
        }
    }
}

/// How an articulated object moves when it opens or closes.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(rename_all = "lowercase", tag = "kind")]
pub enum Sweep {
    /// Rotation about the world axis through `pivot` by `angle` radians.
    Hinge { pivot: [f32; 3], axis: [f32; 3], angle: f32 },
    /// Translation by `offset`.
    Slide { offset: [f32; 3] },
}

#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct SceneObject {
    pub shape: ShapeSpec,
    /// World position of the shape's centre.
    pub position: [f32; 3],
    /// Axis-angle rotation (axis scaled by the angle, radians).
    #[serde(default)]
    pub rotation: [f32; 3],
    #[serde(default)]
    pub sweep: Option<Sweep>,
}

impl SceneObject {
    pub fn pose(&self) -> Pose {
        Pose::new(v(self.position), v(self.rotation))
    }

    fn aabb(&self) -> Aabb {
        self.shape.shape().compute_aabb(&self.pose())
    }
}

fn v(a: [f32; 3]) -> Vector {
    Vector::new(a[0], a[1], a[2])
}

/// Poses sampled along a sweep, from closed to open.
const SWEEP_SAMPLES: usize = 16;

/// Named posed shapes.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
pub struct Scene {
    pub objects: BTreeMap<String, SceneObject>,
}

impl Scene {
    fn get(&self, name: &str) -> Option<&SceneObject> {
        self.objects.get(name)
    }

    fn intersects(a: &SceneObject, pa: &Pose, b: &SceneObject) -> bool {
        let (sa, sb) = (a.shape.shape(), b.shape.shape());
        intersection_test(pa, sa.as_ref(), &b.pose(), sb.as_ref()).is_ok_and(|r| r.intersecting)
    }

    /// The poses `name` passes through as it sweeps (its own pose first).
    pub fn sweep_poses(&self, name: &str) -> Vec<Pose> {
        let Some(o) = self.get(name) else { return vec![] };
        let start = o.pose();
        let Some(sweep) = &o.sweep else { return vec![start] };
        let (motion, range) = match sweep {
            Sweep::Hinge { pivot, axis, angle } => (Motion::Hinge { pivot: v(*pivot), axis: v(*axis).normalize_or_zero() }, *angle),
            Sweep::Slide { offset } => (Motion::Slide { direction: v(*offset).normalize_or_zero() }, v(*offset).length()),
        };
        motion.sweep(&start, 0.0, range, SWEEP_SAMPLES + 1)
    }

    /// `obstacle` intersects the region `mover` sweeps.
    pub fn blocks(&self, obstacle: &str, mover: &str) -> bool {
        if obstacle == mover {
            return false;
        }
        let (Some(m), Some(o)) = (self.get(mover), self.get(obstacle)) else { return false };
        self.sweep_poses(mover).iter().any(|p| Self::intersects(m, p, o))
    }

    /// `top` rests on `bottom`: its lowest point is within `tolerance` of
    /// the support's top and its centre is over the support's footprint.
    pub fn on(&self, top: &str, bottom: &str, tolerance: f32) -> bool {
        let (Some(t), Some(b)) = (self.get(top), self.get(bottom)) else { return false };
        if top == bottom {
            return false;
        }
        let (ta, ba) = (t.aabb(), b.aabb());
        let c = ta.center();
        (ta.mins.y - ba.maxs.y).abs() <= tolerance && c.x >= ba.mins.x && c.x <= ba.maxs.x && c.z >= ba.mins.z && c.z <= ba.maxs.z
    }

    /// `inner`'s bounding box lies inside `outer`'s.
    pub fn inside(&self, inner: &str, outer: &str) -> bool {
        let (Some(i), Some(o)) = (self.get(inner), self.get(outer)) else { return false };
        if inner == outer {
            return false;
        }
        let (ia, oa) = (i.aabb(), o.aabb());
        ia.mins.cmpge(oa.mins).all() && ia.maxs.cmple(oa.maxs).all()
    }

    /// Something other than `surface` and `ignore` rests on `surface`.
    pub fn occupied(&self, surface: &str, tolerance: f32) -> bool {
        self.objects.keys().any(|k| k != surface && self.on(k, surface, tolerance))
    }

    /// `name` placed at `position` collides with no other object.
    pub fn placement_free(&self, name: &str, position: [f32; 3]) -> bool {
        let Some(o) = self.get(name) else { return false };
        let pose = Pose::new(v(position), v(o.rotation));
        self.objects.iter().filter(|(k, _)| k.as_str() != name).all(|(_, other)| !Self::intersects(o, &pose, other))
    }

    /// Some point of `name` lies within `radius` of `base` (e.g. the arm's
    /// shoulder and its reach).
    pub fn reachable(&self, name: &str, base: [f32; 3], radius: f32) -> bool {
        let Some(o) = self.get(name) else { return false };
        let point = Ball::new(1e-4);
        let shape = o.shape.shape();
        distance(&Pose::from_translation(v(base)), &point, &o.pose(), shape.as_ref()).is_ok_and(|d| d.distance <= radius)
    }

    /// Reads poses from observation features `pose NAME` = `[x, y, z]` or
    /// `[x, y, z, rx, ry, rz]` (axis-angle), for objects of the scene.
    pub fn update_from(&mut self, obs: &Observation) {
        for (name, o) in &mut self.objects {
            if let Some(t) = obs.features.get(&format!("pose {name}")) {
                if t.data.len() >= 3 {
                    o.position = [t.data[0], t.data[1], t.data[2]];
                }
                if t.data.len() >= 6 {
                    o.rotation = [t.data[3], t.data[4], t.data[5]];
                }
            }
        }
    }
}

/// What a geometric predicate means, by argument position.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(rename_all = "snake_case", tag = "relation")]
pub enum Relation {
    /// Argument `obstacle` is in the region swept by the named object
    /// `mover` (a door), or by argument `mover_arg`.
    Blocks {
        obstacle: usize,
        mover: Option<String>,
        mover_arg: Option<usize>,
    },
    /// Something stands on argument `surface`.
    Occupied {
        surface: usize,
    },
    On {
        top: usize,
        bottom: usize,
    },
    Inside {
        inner: usize,
        outer: usize,
    },
    /// Argument `object` is within `radius` of the point `base`.
    Reachable {
        object: usize,
        base: [f32; 3],
        radius: f32,
    },
}

/// A [`GeometryOracle`] over a [`Scene`]: predicate name -> relation.
#[derive(Clone, Debug)]
pub struct SceneOracle {
    pub scene: Scene,
    pub relations: BTreeMap<String, Relation>,
    /// Contact tolerance (metres) for `on` and `occupied`.
    pub tolerance: f32,
}

impl SceneOracle {
    pub fn new(scene: Scene, relations: BTreeMap<String, Relation>) -> Self {
        SceneOracle { scene, relations, tolerance: 0.01 }
    }
}

impl GeometryOracle for SceneOracle {
    fn evaluate(&mut self, atom: &Atom, observation: &Observation, vocab: &Vocabulary) -> Option<bool> {
        let rel = self.relations.get(&vocab.predicate_name(atom.predicate))?.clone();
        self.scene.update_from(observation);
        let arg = |i: usize| atom.args.get(i).map(|&o| vocab.object_name(o));
        Some(match rel {
            Relation::Blocks { obstacle, mover, mover_arg } => {
                let mover = mover.or_else(|| mover_arg.and_then(arg))?;
                self.scene.blocks(&arg(obstacle)?, &mover)
            }
            Relation::Occupied { surface } => self.scene.occupied(&arg(surface)?, self.tolerance),
            Relation::On { top, bottom } => self.scene.on(&arg(top)?, &arg(bottom)?, self.tolerance),
            Relation::Inside { inner, outer } => self.scene.inside(&arg(inner)?, &arg(outer)?),
            Relation::Reachable { object, base, radius } => self.scene.reachable(&arg(object)?, base, radius),
        })
    }
}
