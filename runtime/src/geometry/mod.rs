//! The one geometry of bladec, shared by the runtime's `GeometryOracle`
//! for real stacks and by the simulator's ground truth, sampler and
//! controllers: poses along a joint's motion ([`Motion`]), the poses a
//! sweep passes through, oriented boxes and their overlap ([`Obb`]), and a
//! scene of posed shapes with the geometric relations BLADE domains check
//! in the now ([`Scene`], [`SceneOracle`]).
//!
//! Math types are glam's through parry3d (`Pose`, `Vector`, `Rotation`):
//! parry3d 0.31 and the rapier3d built on it no longer use nalgebra, so a
//! rapier world feeds these functions its poses directly.

mod boxes;
mod motion;
mod scene;

pub use boxes::{aabb, overlap, Obb};
pub use motion::Motion;
pub use parry3d::bounding_volume::Aabb;
pub use parry3d::math::{Pose, Rotation, Vector};
pub use scene::{Relation, Scene, SceneObject, SceneOracle, ShapeSpec, Sweep};
