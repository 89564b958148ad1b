//! `bladec-sim`: a rapier3d tabletop that runs BLADE behavior libraries end
//! to end through the runtime. Floor 5, above the runtime: it depends on
//! `bladec-runtime` (and the compiler, planner and grammar below it); the
//! runtime never depends on it, so a real robot executor does not link a
//! physics engine.
//!
//! - [`scene`]: scene files (bodies, shapes, joints, camera, predicate rules).
//! - [`world`]: the rapier3d world and the kinematic gripper.
//! - [`camera`]: depth cameras and segmented object point clouds.
//! - [`kinematics`]: joint poses, oriented boxes, revolute sweeps.
//! - [`truth`]: ground-truth atoms from the physics state.
//! - [`controllers`]: scripted contact primitives composed by `:body`.
//! - [`env`]: the runtime's `Environment` (with the clouds as a sensor) and a
//!   noisy ground-truth `Perception`.
//! - [`stall`]: behaviors that finish without their effects, for failure messages.
//! - [`perturb`]: a person's disturbances between behaviors (`--perturb`).
//! - [`sampler`]: initial states realised from a problem's `:init`.
//! - [`episode`]: episodes through the executor; [`evaluate`]: tasks over
//!   states x seeds, Table 1 and the noise plot; [`record`]: replay pages.

pub mod camera;
pub mod controllers;
pub mod demos;
pub mod env;
pub mod episode;
pub mod evaluate;
pub mod kinematics;
pub mod perturb;
pub mod record;
pub mod sampler;
pub mod scene;
pub mod stall;
pub mod truth;
pub mod world;

pub use episode::{run_episode, EpisodeSpec, SimEpisode, TaskResult};
pub use scene::{SceneError, SceneSpec};
