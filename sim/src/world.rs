//! The rapier3d world of a scene: rigid bodies and their colliders,
//! prismatic joints to the world, switches, and the kinematic gripper.
//!
//! The gripper is a kinematic body driven by pose deltas plus a finger
//! width. Closing the fingers near a graspable body's grasp point attaches
//! it with a fixed joint (so it follows the gripper through the solver, not
//! by teleporting); opening them removes the joint. Closed empty fingers
//! have a collider and push things; open or holding fingers have none, so
//! the gripper can reach around objects.

use crate::kinematics::{joint_pose, revolute_angle};
use crate::scene::{BodyKind, JointKind, SceneSpec, V3};
use rapier3d::prelude::*;

/// Physics steps per control step (the control rate is 30 Hz at 60 Hz physics).
pub const SUBSTEPS: usize = 2;
/// Largest translation per control step, metres.
pub const MAX_STEP: f32 = 0.012;
/// Largest rotation per control step, radians.
pub const MAX_TURN: f32 = 0.08;

#[derive(Clone, Debug)]
pub struct Body {
    pub handle: RigidBodyHandle,
    pub colliders: Vec<ColliderHandle>,
    /// Position at `q = 0` for jointed bodies.
    pub rest: Vector,
}

/// The gripper's state.
#[derive(Clone, Debug)]
pub struct Gripper {
    pub position: Vector,
    pub yaw: f32,
    pub width: f32,
    /// The held body and the joint that holds it.
    pub held: Option<(usize, ImpulseJointHandle)>,
    pub handle: RigidBodyHandle,
    pub collider: ColliderHandle,
}

pub struct World {
    pub spec: SceneSpec,
    pub physics: PhysicsWorld,
    pub bodies: Vec<Body>,
    pub gripper: Gripper,
    /// Switch state per body (`None` for bodies without a switch).
    pub switches: Vec<Option<bool>>,
    /// Buttons currently pressed down (a press toggles once).
    latched: Vec<bool>,
    /// Pose of every body when the episode began (for `turned`/`moved`).
    pub reference: Vec<(Vector, f32)>,
    /// Physics steps taken.
    pub physics_steps: u64,
    /// Per body: filled with water (fillable bodies; it stays filled).
    pub filled: Vec<bool>,
}

impl std::fmt::Debug for World {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("World").field("scene", &self.spec.name).field("gripper", &self.gripper).finish()
    }
}

pub fn v(a: V3) -> Vector {
    Vector::new(a[0], a[1], a[2])
}

pub fn yaw_of(r: &Rotation) -> f32 {
    r.to_euler(rapier3d::glamx::EulerRot::ZYX).0
}

/// Wraps an angle to `(-pi, pi]`.
pub fn wrap(a: f32) -> f32 {
    let t = std::f32::consts::TAU;
    let mut a = a % t;
    if a > std::f32::consts::PI {
        a -= t;
    } else if a <= -std::f32::consts::PI {
        a += t;
    }
    a
}

impl World {
    pub fn new(spec: SceneSpec) -> World {
        let mut physics = PhysicsWorld::new();
        physics.gravity = Vector::new(0.0, 0.0, -9.81);
        let anchor = physics.bodies.insert(RigidBodyBuilder::fixed());
        let mut bodies = Vec::new();
        for b in &spec.bodies {
            let builder = match b.kind {
                BodyKind::Fixed => RigidBodyBuilder::fixed(),
                BodyKind::Dynamic => {
                    let revolute = b.joint.as_ref().is_some_and(|j| j.kind == JointKind::Revolute);
                    RigidBodyBuilder::dynamic().linear_damping(if b.joint.is_some() { 8.0 } else { 0.5 }).angular_damping(if revolute { 8.0 } else { 2.0 })
                }
            };
            let handle = physics.bodies.insert(builder.translation(v(b.position)).rotation(Vector::new(0.0, 0.0, b.yaw)).can_sleep(false));
            let colliders = b
                .shapes
                .iter()
                .map(|s| {
                    let c = ColliderBuilder::cuboid(s.cuboid[0], s.cuboid[1], s.cuboid[2]).translation(v(s.offset)).density(b.density).friction(b.friction);
                    physics.colliders.insert_with_parent(c, handle, &mut physics.bodies)
                })
                .collect();
            if let Some(j) = &b.joint {
                let axis = v(j.axis).normalize();
                match j.kind {
                    JointKind::Prismatic => {
                        let joint = PrismaticJointBuilder::new(axis).local_anchor1(v(b.position)).local_anchor2(Vector::ZERO).limits(j.limits);
                        physics.impulse_joints.insert(anchor, handle, joint, true);
                    }
                    JointKind::Revolute => {
                        // Both joint frames coincide at the declared pose, so
                        // rapier's angle (and its limits) is 0 there.
                        let rest = crate::kinematics::rest_pose(b);
                        let frame = Rotation::from_rotation_arc(Vector::X, axis);
                        let joint = GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
                            .local_frame1(Pose::from_parts(rest.transform_point(v(j.anchor)), frame))
                            .local_frame2(Pose::from_parts(v(j.anchor), rest.rotation.inverse() * frame))
                            .limits(JointAxis::AngX, j.limits);
                        physics.impulse_joints.insert(anchor, handle, joint, true);
                    }
                }
            }
            bodies.push(Body { handle, colliders, rest: v(b.position) });
        }
        let g = &spec.gripper;
        let handle = physics.bodies.insert(RigidBodyBuilder::kinematic_position_based().translation(v(g.home)).can_sleep(false));
        let collider = physics.colliders.insert_with_parent(
            ColliderBuilder::cuboid(g.fingers[0], g.fingers[1], g.fingers[2]).friction(0.5).density(1000.0),
            handle,
            &mut physics.bodies,
        );
        if let Some(c) = physics.colliders.get_mut(collider) {
            c.set_enabled(false);
        }
        let gripper = Gripper { position: v(g.home), yaw: 0.0, width: g.max_width, held: None, handle, collider };
        let switches = spec.bodies.iter().map(|b| b.switch.as_ref().map(|s| s.on)).collect();
        let n = spec.bodies.len();
        let mut w =
            World { spec, physics, bodies, gripper, switches, latched: vec![false; n], reference: Vec::new(), physics_steps: 0, filled: vec![false; n] };
        w.mark_reference();
        w
    }

    /// Remembers every body's pose as the episode's start.
    pub fn mark_reference(&mut self) {
        self.reference = (0..self.bodies.len()).map(|i| (self.position(i), self.yaw(i))).collect();
    }

    fn rb(&self, i: usize) -> Option<&RigidBody> {
        self.physics.bodies.get(self.bodies[i].handle)
    }

    pub fn position(&self, i: usize) -> Vector {
        self.rb(i).map(|b| b.translation()).unwrap_or(Vector::ZERO)
    }

    pub fn pose(&self, i: usize) -> Pose {
        self.rb(i).map(|b| *b.position()).unwrap_or(Pose::IDENTITY)
    }

    pub fn yaw(&self, i: usize) -> f32 {
        self.rb(i).map(|b| yaw_of(b.rotation())).unwrap_or(0.0)
    }

    /// The joint coordinate of a jointed body.
    pub fn joint(&self, i: usize) -> Option<f32> {
        let b = &self.spec.bodies[i];
        let j = b.joint.as_ref()?;
        Some(match j.kind {
            JointKind::Prismatic => (self.position(i) - self.bodies[i].rest).dot(v(j.axis).normalize()),
            JointKind::Revolute => revolute_angle(b, j, &self.pose(i)),
        })
    }

    /// Places a body (for initial states); velocities are cleared.
    pub fn set_pose(&mut self, i: usize, position: Vector, yaw: f32) {
        if let Some(b) = self.physics.bodies.get_mut(self.bodies[i].handle) {
            b.set_position(Pose::from_parts(position, Rotation::from_rotation_z(yaw)), true);
            b.set_linvel(Vector::ZERO, true);
            b.set_angvel(Vector::ZERO, true);
        }
    }

    pub fn set_joint(&mut self, i: usize, q: f32) {
        let b = &self.spec.bodies[i];
        let Some(j) = &b.joint else { return };
        let q = q.clamp(j.limits[0], j.limits[1]);
        match j.kind {
            JointKind::Prismatic => {
                let p = self.bodies[i].rest + v(j.axis).normalize() * q;
                self.set_pose(i, p, 0.0);
            }
            JointKind::Revolute => {
                let pose = joint_pose(b, j, q);
                self.set_full_pose(i, pose);
            }
        }
    }

    /// Places a body with any rotation; velocities are cleared.
    pub fn set_full_pose(&mut self, i: usize, pose: Pose) {
        if let Some(b) = self.physics.bodies.get_mut(self.bodies[i].handle) {
            b.set_position(pose, true);
            b.set_linvel(Vector::ZERO, true);
            b.set_angvel(Vector::ZERO, true);
        }
    }

    /// World AABB of body `i` (all its colliders) at its current pose.
    pub fn aabb(&self, i: usize) -> Option<Aabb> {
        let mut out: Option<Aabb> = None;
        for &c in &self.bodies[i].colliders {
            let Some(col) = self.physics.colliders.get(c) else { continue };
            let a = col.compute_aabb();
            out = Some(match out {
                Some(o) => o.merged(&a),
                None => a,
            });
        }
        out
    }

    /// The region body `i` sweeps over its whole joint range (for a
    /// revolute joint, the box around its sampled poses).
    pub fn swept(&self, i: usize) -> Option<Aabb> {
        let j = self.spec.bodies[i].joint.as_ref()?;
        if j.kind == JointKind::Revolute {
            return crate::kinematics::sweep_aabb(&self.spec.bodies[i]);
        }
        let q = self.joint(i)?;
        let a = self.aabb(i)?;
        let axis = v(j.axis).normalize();
        let lo = Aabb::new(a.mins + axis * (j.limits[0] - q), a.maxs + axis * (j.limits[0] - q));
        let hi = Aabb::new(a.mins + axis * (j.limits[1] - q), a.maxs + axis * (j.limits[1] - q));
        Some(lo.merged(&hi))
    }

    /// Advances physics without moving the gripper (settling an initial state).
    pub fn settle(&mut self, steps: usize) {
        for _ in 0..steps {
            self.physics.step();
            self.physics_steps += 1;
        }
    }

    pub fn holding(&self) -> Option<usize> {
        self.gripper.held.map(|(i, _)| i)
    }

    /// Applies one control command `[dx, dy, dz, dyaw, width]`.
    pub fn command(&mut self, c: &[f32]) {
        let get = |k: usize| c.get(k).copied().filter(|x| x.is_finite()).unwrap_or(0.0);
        let mut d = Vector::new(get(0), get(1), get(2));
        if d.length() > MAX_STEP {
            d = d.normalize() * MAX_STEP;
        }
        let dyaw = get(3).clamp(-MAX_TURN, MAX_TURN);
        let g = self.spec.gripper.clone();
        let width = if c.len() > 4 { get(4).clamp(0.0, g.max_width) } else { self.gripper.width };
        let (start, yaw0) = (self.gripper.position, self.gripper.yaw);
        let target = start + d;
        let closing = width < 0.3 * g.max_width;
        // Grasps happen as the fingers close, not while they stay closed
        // (closed fingers pushing a block must not pick it up).
        let was_open = self.gripper.width >= 0.3 * g.max_width;
        self.gripper.width = width;
        if closing && was_open && self.gripper.held.is_none() {
            self.try_grasp();
        }
        if width >= 0.5 * g.max_width {
            if let Some((_, j)) = self.gripper.held.take() {
                self.physics.impulse_joints.remove(j, true);
            }
        }
        let pushing = closing && self.gripper.held.is_none();
        if let Some(col) = self.physics.colliders.get_mut(self.gripper.collider) {
            if col.is_enabled() != pushing {
                col.set_enabled(pushing);
            }
        }
        if let Some(b) = self.physics.bodies.get_mut(self.gripper.handle) {
            b.wake_up(true);
        }
        for k in 1..=SUBSTEPS {
            let t = k as f32 / SUBSTEPS as f32;
            let p = start.lerp(target, t);
            let yaw = yaw0 + dyaw * t;
            if let Some(b) = self.physics.bodies.get_mut(self.gripper.handle) {
                b.set_next_kinematic_position(Pose::from_parts(p, Rotation::from_rotation_z(yaw)));
            }
            self.physics.step();
            self.physics_steps += 1;
        }
        self.gripper.position = target;
        self.gripper.yaw = wrap(yaw0 + dyaw);
        if pushing {
            self.press_buttons();
        }
        self.flow();
    }

    /// Running water fills the fillable body whose interior is under an outlet.
    fn flow(&mut self) {
        for h in 0..self.bodies.len() {
            let Some(w) = &self.spec.bodies[h].water else { continue };
            let Some(s) = self.spec.body_index(&w.switch) else { continue };
            if self.switches[s] != Some(true) {
                continue;
            }
            let out = self.pose(h).transform_point(v(w.outlet));
            for c in 0..self.bodies.len() {
                if self.spec.bodies[c].fillable && c != h && crate::truth::below_outlet(self, out, c) {
                    self.filled[c] = true;
                }
            }
        }
    }

    fn gripper_pose(&self) -> Pose {
        Pose::from_parts(self.gripper.position, Rotation::from_rotation_z(self.gripper.yaw))
    }

    /// The world position of body `i`'s grasp point.
    pub fn grasp_point(&self, i: usize) -> Vector {
        self.pose(i).transform_point(v(self.spec.bodies[i].grasp_point))
    }

    fn try_grasp(&mut self) {
        let reach = self.spec.gripper.reach;
        let p = self.gripper.position;
        let best = (0..self.bodies.len())
            .filter(|&i| self.spec.bodies[i].graspable || self.spec.bodies[i].joint.as_ref().is_some_and(|j| j.grasped))
            .map(|i| (i, (self.grasp_point(i) - p).length()))
            .filter(|&(_, d)| d <= reach)
            .min_by(|a, b| a.1.total_cmp(&b.1));
        if let Some((i, _)) = best {
            let frame1 = self.gripper_pose().inverse() * self.pose(i);
            let joint = FixedJointBuilder::new().local_frame1(frame1).local_frame2(Pose::IDENTITY);
            let h = self.physics.impulse_joints.insert(self.gripper.handle, self.bodies[i].handle, joint, true);
            self.gripper.held = Some((i, h));
        }
    }

    fn press_buttons(&mut self) {
        let g = &self.spec.gripper;
        let bottom = self.gripper.position.z - g.fingers[2];
        let p = self.gripper.position;
        for i in 0..self.bodies.len() {
            let Some(button) = self.spec.bodies[i].switch.as_ref().and_then(|s| self.spec.body_index(&s.button)) else { continue };
            let Some(a) = self.aabb(button) else { continue };
            let over = p.x >= a.mins.x && p.x <= a.maxs.x && p.y >= a.mins.y && p.y <= a.maxs.y;
            if over && bottom < a.maxs.z - 0.004 && !self.latched[button] {
                self.latched[button] = true;
                if let Some(s) = self.switches[i].as_mut() {
                    *s = !*s;
                }
            } else if !over || bottom > a.maxs.z + 0.01 {
                self.latched[button] = false;
            }
        }
    }

    /// Whether a ray from the camera reaches body `i` (any of its
    /// colliders' centres or upper faces), ignoring the gripper.
    pub fn visible(&self, i: usize) -> bool {
        if self.holding() == Some(i) {
            return true;
        }
        let cams: Vec<Vector> = std::iter::once(&self.spec.camera).chain(&self.spec.cameras).map(|c| v(c.position)).collect();
        cams.into_iter().any(|cam| self.visible_from(cam, i))
    }

    fn visible_from(&self, cam: Vector, i: usize) -> bool {
        let target = self.bodies[i].handle;
        let filter = QueryFilter::default().exclude_rigid_body(self.gripper.handle);
        let qp =
            self.physics.broad_phase.as_query_pipeline(self.physics.narrow_phase.query_dispatcher(), &self.physics.bodies, &self.physics.colliders, filter);
        for &c in &self.bodies[i].colliders {
            let Some(col) = self.physics.colliders.get(c) else { continue };
            let a = col.compute_aabb();
            let (ctr, h) = (a.center(), a.half_extents());
            let points = [
                ctr,
                ctr + Vector::new(0.0, 0.0, 0.8 * h.z),
                ctr + Vector::new(0.6 * h.x, 0.6 * h.y, 0.8 * h.z),
                ctr + Vector::new(-0.6 * h.x, -0.6 * h.y, 0.8 * h.z),
            ];
            for pt in points {
                let dir = pt - cam;
                let dist = dir.length();
                if dist < 1e-6 {
                    return true;
                }
                let ray = Ray::new(cam, dir / dist);
                if let Some((hit, _)) = qp.cast_ray(&ray, dist + 0.05, true) {
                    if self.physics.colliders.get(hit).and_then(|h| h.parent()) == Some(target) {
                        return true;
                    }
                }
            }
        }
        false
    }
}
