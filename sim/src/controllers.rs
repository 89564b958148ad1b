//! Scripted controllers for the seven contact primitives, composed into a
//! behavior by its `:body`. A primitive's waypoints are planned when it
//! starts, from the observation's features alone (poses, boxes, joint
//! states), so the same policies would run on a real robot's state
//! estimate. What a primitive aims for comes from the behavior's effects
//! read through the scene's rules: `(is-open ?d)` is "joint above t", so
//! `push ?d` drives the drawer's joint up; `(pushed-right ?b)` is "moved
//! along +x", so `push ?b` pushes it right; `(is-in ?b ?d)` makes `place`
//! or `push` aim for `?d`'s interior.
//!
//! Positions are glam vectors (rapier's `Vector`), world frame, metres;
//! the gripper's command is `[dx, dy, dz, dyaw, width]` per step.

use crate::scene::{JointKind, Rule, SceneSpec};
use crate::world::{v, MAX_STEP};
use bladec_compiler::ir::{ActionId, Effect, EffectKind, ObjectId, PredId, Term};
use bladec_demo::PrimitiveCall;
use bladec_runtime::{Action, BehaviorCall, ComponentError, Observation, Policies, Policy, PolicyStep, Vocabulary};
use rapier3d::prelude::Vector;
use std::cell::RefCell;
use std::collections::VecDeque;
use std::rc::Rc;
use std::sync::Arc;

/// Speed (metres per step) of moves in contact: pushing, pulling, setting down.
const SLOW: f32 = 0.006;
/// How far past a revolute limit the fingers push (radians).
const ARC_OVERSHOOT: f32 = 0.08;
/// How far past a prismatic limit the fingers push (metres), so the joint
/// reaches its limit despite contact slack.
const SLIDE_OVERSHOOT: f32 = 0.01;
/// Joint-angle step (radians) between waypoints that follow an arc.
const ARC_STEP: f32 = 0.05;
/// Clearance (metres) left under an object set down on a surface.
const SET_DOWN_GAP: f32 = 0.004;
/// How far the fingers rise (metres) after letting go of a handle.
const RELEASE_LIFT: f32 = 0.06;
/// How far above the floor (metres) a held object leaves a side opening.
const FLOOR_CLEARANCE: f32 = 0.012;
/// Lift (metres) before turning a held body in place.
const TURN_LIFT: f32 = 0.04;
/// Yaw (radians) a `turned` intent of 1 asks for.
const TURN_PER_UNIT: f32 = 1.6;
/// Gap (metres) between the fingers and the side of a body they push.
const PUSH_GAP: f32 = 0.012;
/// Extra travel (metres) beyond a side opening's depth, to be clear of it.
const OPENING_CLEARANCE: f32 = 0.06;
/// Press a button this far below its top (metres), from this far above it.
const PRESS_DEPTH: f32 = 0.01;
const PRESS_APPROACH: f32 = 0.06;
/// Margin (metres) kept from an interior's walls when placing into it.
const WALL_MARGIN: f32 = 0.035;
/// Candidate placements per side of a placement region's grid.
const SPOT_GRID: usize = 9;

/// A ground effect literal of the behavior being run.
#[derive(Clone, Debug, PartialEq)]
struct EffectLit {
    predicate: PredId,
    args: Vec<ObjectId>,
    positive: bool,
}

fn effect_lits(e: &Effect, args: &[ObjectId], out: &mut Vec<EffectLit>) {
    let ground = |ts: &[Term]| -> Option<Vec<ObjectId>> {
        ts.iter()
            .map(|t| match *t {
                Term::Object(o) => Some(o),
                Term::Var(v) => args.get(v.index()).copied(),
            })
            .collect()
    };
    match &e.kind {
        EffectKind::And { args: es } => es.iter().for_each(|e| effect_lits(e, args, out)),
        EffectKind::Add { atom } | EffectKind::Delete { atom } => {
            if let Some(a) = ground(&atom.args) {
                out.push(EffectLit { predicate: atom.predicate, args: a, positive: matches!(e.kind, EffectKind::Add { .. }) });
            }
        }
        _ => {}
    }
}

/// One primitive of the running behavior: the call as demos record it
/// (object names; frames filled in when it ends) and the bodies it moves
/// (a cabinet's moving part for the cabinet).
#[derive(Clone, Debug, PartialEq)]
struct Step {
    call: PrimitiveCall,
    bodies: Vec<usize>,
}

/// The primitives of the behaviors run so far, with their frame spans, in
/// the demo crate's type (demos read them back).
pub type PrimitiveLog = Vec<PrimitiveCall>;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Wp {
    Go { to: Vector, speed: f32 },
    Turn { yaw: f32 },
    Width(f32),
}

/// What the behavior's effects ask of one object.
#[derive(Clone, Debug, Default)]
struct Intent {
    joint_up: Option<bool>,
    turn: Option<f32>,
    moved: Option<(Vector, f32)>,
    into: Option<usize>,
    onto: Option<usize>,
    /// Turn this jointed body until its outlet is over that body's interior.
    over: Option<usize>,
}

#[derive(Debug)]
struct Shared {
    spec: SceneSpec,
    body_of: Vec<usize>,
    rules: Vec<Rule>,
}

/// Scripted policies for every behavior of a domain with bodies.
#[derive(Clone, Debug)]
pub struct ScriptedPolicies {
    shared: Arc<Shared>,
    /// Shared with the caller, to read primitive boundaries (demos).
    pub log: Rc<RefCell<PrimitiveLog>>,
}

impl ScriptedPolicies {
    pub fn new(spec: SceneSpec, body_of: Vec<usize>, rules: Vec<Rule>) -> Self {
        ScriptedPolicies { shared: Arc::new(Shared { spec, body_of, rules }), log: Rc::new(RefCell::new(PrimitiveLog::default())) }
    }
}

struct Scripted {
    shared: Arc<Shared>,
    steps: VecDeque<Step>,
    current: Option<Step>,
    started: u64,
    wps: VecDeque<Wp>,
    intents: Vec<Intent>,
    /// Where each grasped body was picked from (put back there when the
    /// body places it on the support it came from).
    picked: Vec<Option<Vector>>,
    log: Rc<RefCell<PrimitiveLog>>,
}

impl Policies for ScriptedPolicies {
    fn start(&mut self, call: &BehaviorCall, vocab: &Vocabulary) -> Result<Box<dyn Policy>, ComponentError> {
        let s = &self.shared;
        let action = &vocab.domain.actions[call.action.index()];
        let Some(body) = &action.body else {
            return Err(ComponentError::from(format!("behavior `{}` has no :body, so the simulator has no controller for it", vocab.action_name(call.action))));
        };
        let mut steps = VecDeque::new();
        for step in &body.steps {
            let name = vocab.domain.name_of(vocab.domain.primitives.primitives[step.primitive.index()].name).to_ascii_lowercase();
            let mut bodies = Vec::new();
            let mut objects = Vec::new();
            for t in &step.args {
                let o = match *t {
                    Term::Object(o) => o,
                    Term::Var(v) => *call
                        .args
                        .get(v.index())
                        .ok_or_else(|| ComponentError::from(format!("body of `{}` uses a variable that is not a parameter", vocab.action_name(call.action))))?,
                };
                let b = s.body_of[o.index()];
                // The manipulated object (first argument) of a cabinet is
                // its moving part; a place target stays the cabinet.
                let moving = if bodies.is_empty() { s.spec.bodies[b].articulation.as_ref().and_then(|a| s.spec.body_index(a)) } else { None };
                bodies.push(moving.unwrap_or(b));
                objects.push(vocab.object_name(o));
            }
            steps.push_back(Step { call: PrimitiveCall { name, args: objects, start: 0, end: 0 }, bodies });
        }
        let intents = intents(s, vocab, call.action, &call.args);
        let n = s.spec.bodies.len();
        Ok(Box::new(Scripted {
            shared: self.shared.clone(),
            steps,
            current: None,
            started: 0,
            wps: VecDeque::new(),
            intents,
            picked: vec![None; n],
            log: self.log.clone(),
        }))
    }
}

fn intents(s: &Shared, vocab: &Vocabulary, action: ActionId, args: &[ObjectId]) -> Vec<Intent> {
    let mut lits = Vec::new();
    effect_lits(&vocab.domain.actions[action.index()].effect, args, &mut lits);
    let mut out = vec![Intent::default(); s.spec.bodies.len()];
    for l in lits.iter().filter(|l| l.positive) {
        let b: Vec<usize> = l.args.iter().map(|o| s.body_of[o.index()]).collect();
        let Some(&x) = b.first() else { continue };
        let owner = |x: usize| s.spec.bodies[x].articulation.as_ref().and_then(|a| s.spec.body_index(a)).unwrap_or(x);
        match &s.rules[l.predicate.index()] {
            Rule::JointAbove(_) => out[owner(x)].joint_up = Some(true),
            Rule::JointBelow(_) => out[owner(x)].joint_up = Some(false),
            Rule::Turned(a) => out[x].turn = Some(*a),
            Rule::Moved { direction, distance } => out[x].moved = Some((v(*direction), *distance)),
            Rule::Inside => out[x].into = b.get(1).copied(),
            Rule::Over => out[owner(x)].over = b.get(1).copied(),
            Rule::On | Rule::OnTagged(_) => out[x].onto = b.get(1).copied(),
            _ => {}
        }
    }
    out
}

fn feat<'o>(obs: &'o Observation, key: &str) -> Result<&'o [f32], ComponentError> {
    obs.features.get(key).map(|t| t.data.as_slice()).ok_or_else(|| ComponentError::from(format!("the observation has no feature `{key}`")))
}

fn vec3(s: &[f32]) -> Vector {
    Vector::new(s[0], s[1], s[2])
}

/// `p` turned by `yaw` about the vertical axis.
fn yawed(yaw: f32, p: Vector) -> Vector {
    let (s, c) = yaw.sin_cos();
    Vector::new(c * p.x - s * p.y, s * p.x + c * p.y, p.z)
}

/// An axis-aligned box `[minx, miny, minz, maxx, maxy, maxz]` (observation `aabb/NAME`).
type Box6 = [f32; 6];

fn box_centre_top(a: &Box6) -> Vector {
    Vector::new((a[0] + a[3]) / 2.0, (a[1] + a[4]) / 2.0, a[5])
}

/// The frame as the demo format counts it.
fn frame32(frame: u64) -> u32 {
    u32::try_from(frame).unwrap_or(u32::MAX)
}

impl Scripted {
    fn name(&self, b: usize) -> &str {
        &self.shared.spec.bodies[b].name
    }

    fn pose(&self, obs: &Observation, b: usize) -> Result<(Vector, f32), ComponentError> {
        let p = feat(obs, &format!("pose/{}", self.name(b)))?;
        Ok((vec3(p), p[3]))
    }

    fn aabb(&self, obs: &Observation, b: usize) -> Result<Box6, ComponentError> {
        let a = feat(obs, &format!("aabb/{}", self.name(b)))?;
        let mut out = [0.0; 6];
        out.copy_from_slice(&a[..6]);
        Ok(out)
    }

    fn joint(&self, obs: &Observation, b: usize) -> Result<f32, ComponentError> {
        Ok(feat(obs, &format!("joint/{}", self.name(b)))?[0])
    }

    /// A point given in body `b`'s frame, in the world.
    fn local(&self, obs: &Observation, b: usize, p: [f32; 3]) -> Result<Vector, ComponentError> {
        let (c, yaw) = self.pose(obs, b)?;
        Ok(c + yawed(yaw, v(p)))
    }

    /// Above `p` at the carrying height (or `p` itself when higher).
    fn up(&self, p: Vector) -> Vector {
        Vector::new(p.x, p.y, self.shared.spec.gripper.carry_height.max(p.z))
    }

    /// Up from `here`, over to above `to`, down onto it: the approach of
    /// every primitive that starts in contact.
    fn approach(&self, here: Vector, to: Vector) -> [Wp; 3] {
        [Wp::Go { to: self.up(here), speed: MAX_STEP }, Wp::Go { to: self.up(to), speed: MAX_STEP }, Wp::Go { to, speed: MAX_STEP }]
    }

    /// A free spot for `x` on or in `target`: its interior or its place
    /// region, away from other bodies and from every joint's sweep.
    fn spot(&self, obs: &Observation, x: usize, target: usize) -> Result<Vector, ComponentError> {
        let spec = &self.shared.spec;
        let xa = self.aabb(obs, x)?;
        let half_h = (xa[5] - xa[2]) / 2.0;
        let tb = &spec.bodies[target];
        let (region, z) = if let Some([lo, hi]) = tb.place_region {
            let a = self.local(obs, target, [lo[0], lo[1], 0.0])?;
            let b = self.local(obs, target, [hi[0], hi[1], 0.0])?;
            let z = match &tb.interior {
                Some(int) => self.local(obs, target, int.offset)?.z - int.half_extents[2] + half_h + 0.01,
                None => self.aabb(obs, target)?[5] + half_h + SET_DOWN_GAP,
            };
            ([[a.x.min(b.x), a.y.min(b.y)], [a.x.max(b.x), a.y.max(b.y)]], z)
        } else if let Some(int) = &tb.interior {
            let c = self.local(obs, target, int.offset)?;
            let h = int.half_extents;
            let m = WALL_MARGIN;
            ([[c.x - h[0] + m, c.y - h[1] + m], [c.x + h[0] - m, c.y + h[1] - m]], c.z - h[2] + half_h + 0.01)
        } else {
            // Stacking: on top of the target's box.
            let ta = self.aabb(obs, target)?;
            let c = box_centre_top(&ta);
            return Ok(Vector::new(c.x, c.y, c.z + half_h + SET_DOWN_GAP));
        };
        // In a drawer that slides out under a table, only the part outside
        // is reachable: prefer spots the camera sees, by distance from
        // other bodies on a grid; sweeps and other objects are avoided.
        let others: Vec<Box6> = (0..spec.bodies.len())
            .filter(|&i| i != x && i != target && spec.bodies[i].kind == crate::scene::BodyKind::Dynamic && spec.bodies[i].joint.is_none())
            .filter_map(|i| self.aabb(obs, i).ok())
            .collect();
        let sweeps: Vec<Box6> =
            (0..spec.bodies.len()).filter(|&i| spec.bodies[i].joint.is_some() && i != target).filter_map(|i| self.swept(obs, i).ok()).collect();
        let covered: Vec<Box6> = (0..spec.bodies.len())
            .filter(|&i| i != x && i != target && spec.bodies[i].kind == crate::scene::BodyKind::Fixed)
            .filter_map(|i| self.aabb(obs, i).ok())
            .filter(|a| a[2] > z)
            .collect();
        let mut best: Option<(f32, Vector)> = None;
        let n = SPOT_GRID;
        for i in 0..n {
            for j in 0..n {
                let px = region[0][0] + (region[1][0] - region[0][0]) * i as f32 / (n - 1) as f32;
                let py = region[0][1] + (region[1][1] - region[0][1]) * j as f32 / (n - 1) as f32;
                let hx = (xa[3] - xa[0]) / 2.0 + 0.01;
                let hy = (xa[4] - xa[1]) / 2.0 + 0.01;
                let overlaps = |a: &Box6| px + hx > a[0] && px - hx < a[3] && py + hy > a[1] && py - hy < a[4];
                if sweeps.iter().any(|s| overlaps(s) && z - half_h < s[5] && z + half_h > s[2])
                    || covered.iter().any(|c| c[0] <= px && px <= c[3] && c[1] <= py && py <= c[4])
                {
                    continue;
                }
                let clear = others
                    .iter()
                    .map(|a| {
                        let dx = (px - (a[0] + a[3]) / 2.0).abs() - (a[3] - a[0]) / 2.0;
                        let dy = (py - (a[1] + a[4]) / 2.0).abs() - (a[4] - a[1]) / 2.0;
                        dx.max(dy)
                    })
                    .fold(0.3f32, f32::min);
                // Prefer clearance, then the region's centre.
                let centre = ((px - (region[0][0] + region[1][0]) / 2.0).powi(2) + (py - (region[0][1] + region[1][1]) / 2.0).powi(2)).sqrt();
                let score = clear.min(0.12) * 10.0 - centre;
                if best.is_none_or(|(s, _)| score > s) {
                    best = Some((score, Vector::new(px, py, z)));
                }
            }
        }
        // Nowhere free (a closed drawer believed open): aim at the middle;
        // the behavior then fails physically and the executor replans.
        Ok(best.map_or(Vector::new((region[0][0] + region[1][0]) / 2.0, (region[0][1] + region[1][1]) / 2.0, z), |b| b.1))
    }

    /// The axis-aligned box jointed body `j` sweeps over its whole range.
    fn swept(&self, obs: &Observation, j: usize) -> Result<Box6, ComponentError> {
        let spec = &self.shared.spec.bodies[j];
        let Some(js) = &spec.joint else { return Err(ComponentError::from("no joint")) };
        if js.kind == JointKind::Revolute {
            return crate::kinematics::sweep_aabb(spec).map(|a| crate::truth::aabb_array(&a)).ok_or_else(|| ComponentError::from("no sweep"));
        }
        let q = self.joint(obs, j)?;
        let a = self.aabb(obs, j)?;
        let ax = v(js.axis).normalize();
        let mut out = a;
        for lim in js.limits {
            let d = ax * (lim - q);
            for k in 0..3 {
                out[k] = out[k].min(a[k] + d[k]);
                out[k + 3] = out[k + 3].max(a[k + 3] + d[k]);
            }
        }
        Ok(out)
    }

    /// The container whose interior holds `x` now and opens sideways, with
    /// its opening (world, unit) and how far to travel to be out of it.
    fn side_container(&self, obs: &Observation, x: usize) -> Result<Option<(Vector, f32)>, ComponentError> {
        let spec = &self.shared.spec;
        let (p, _) = self.pose(obs, x)?;
        for (c, b) in spec.bodies.iter().enumerate() {
            let Some(int) = &b.interior else { continue };
            if c == x {
                continue;
            }
            let (cp, cyaw) = self.pose(obs, c)?;
            let rel = yawed(-cyaw, p - cp);
            if (0..3).all(|k| (rel[k] - int.offset[k]).abs() <= int.half_extents[k]) {
                if let Some(side) = self.side_opening(obs, c)? {
                    return Ok(Some(side));
                }
            }
        }
        Ok(None)
    }

    /// The interior opening of `target` when it is sideways (world, unit),
    /// with the distance that takes a held object from inside to outside.
    fn side_opening(&self, obs: &Observation, target: usize) -> Result<Option<(Vector, f32)>, ComponentError> {
        let b = &self.shared.spec.bodies[target];
        let Some(int) = &b.interior else { return Ok(None) };
        let opening = v(int.opening);
        let n = opening.length();
        if n < 1e-6 || opening.z > 0.7 * n {
            return Ok(None);
        }
        let (_, yaw) = self.pose(obs, target)?;
        let o = opening * (1.0 / n);
        let depth = (0..3).map(|k| int.half_extents[k] * o[k].abs()).sum::<f32>() * 2.0;
        Ok(Some((yawed(yaw, o), depth + OPENING_CLEARANCE)))
    }

    /// Whether revolute body `x` at joint coordinate `q` has its outlet over `y`'s interior.
    fn over_at(&self, obs: &Observation, x: usize, q: f32, y: usize) -> Result<bool, ComponentError> {
        let spec = &self.shared.spec;
        let b = &spec.bodies[x];
        let Some(j) = &b.joint else { return Ok(false) };
        let Some(int) = &spec.bodies[y].interior else { return Ok(false) };
        let local = b.water.as_ref().map_or([0.0; 3], |w| w.outlet);
        let out = crate::kinematics::joint_pose(b, j, q).transform_point(v(local));
        let (yp, yyaw) = self.pose(obs, y)?;
        let l = yawed(-yyaw, out - yp) - v(int.offset);
        let h = int.half_extents;
        Ok(l.x.abs() <= h[0] && l.y.abs() <= h[1] && l.z >= -h[2])
    }

    /// Waypoints that carry a point held in revolute body `x`'s frame
    /// along its arc from joint coordinate `from` to `to`.
    fn along_arc(&self, x: usize, point: Vector, from: f32, to: f32) -> Vec<Wp> {
        let b = &self.shared.spec.bodies[x];
        let Some(j) = &b.joint else { return vec![] };
        let n = ((to - from).abs() / ARC_STEP).ceil().max(1.0) as usize;
        (1..=n)
            .map(|k| Wp::Go { to: crate::kinematics::joint_pose(b, j, from + (to - from) * k as f32 / n as f32).transform_point(point), speed: SLOW })
            .collect()
    }

    /// Pushing (or pulling) revolute body `x` to a limit: the fingers go
    /// down beside its handle point and follow that point's arc about the
    /// hinge past the limit, then rise.
    fn arc(&self, obs: &Observation, x: usize, here: Vector) -> Result<Vec<Wp>, ComponentError> {
        let spec = &self.shared.spec;
        let b = &spec.bodies[x];
        let Some(j) = &b.joint else { return Ok(vec![]) };
        let it = &self.intents[x];
        let q = self.joint(obs, x)?;
        let upward = match (it.joint_up, it.over) {
            (Some(u), _) => u,
            (None, Some(y)) => !self.over_at(obs, x, j.limits[0], y)? || self.over_at(obs, x, j.limits[1], y)?,
            (None, None) => true,
        };
        let (goal, handle, sign) = if upward { (j.limits[1], j.handle_up, 1.0) } else { (j.limits[0], j.handle_down, -1.0) };
        let end = goal + sign * ARC_OVERSHOOT;
        let start = crate::kinematics::joint_pose(b, j, q).transform_point(v(handle));
        let mut wps = self.approach(here, start).to_vec();
        wps.extend(self.along_arc(x, v(handle), q, end));
        let last = crate::kinematics::joint_pose(b, j, end).transform_point(v(handle));
        wps.push(Wp::Go { to: self.up(last), speed: MAX_STEP });
        Ok(wps)
    }

    /// The waypoints of one primitive, planned from `obs`.
    fn plan(&mut self, p: &Step, obs: &Observation) -> Result<Vec<Wp>, ComponentError> {
        let g = feat(obs, "gripper")?;
        let here = vec3(g);
        let max_w = self.shared.spec.gripper.max_width;
        let arg = |k: usize| p.bodies.get(k).copied().ok_or_else(|| ComponentError::from(format!("primitive `{}` needs {} argument(s)", p.call.name, k + 1)));
        match p.call.name.as_str() {
            "open" => Ok(vec![Wp::Width(max_w)]),
            "close" => Ok(vec![Wp::Width(0.0)]),
            "move-to" => {
                let (t, _) = self.pose(obs, arg(0)?)?;
                Ok(vec![Wp::Go { to: self.up(here), speed: MAX_STEP }, Wp::Go { to: self.up(t), speed: MAX_STEP }])
            }
            "grasp" => self.plan_grasp(obs, arg(0)?, here),
            "move" => self.plan_move(obs, arg(0)?, here, g[3]),
            "place" => self.plan_place(obs, arg(0)?, arg(1)?, here),
            "push" => self.plan_push(obs, arg(0)?, here),
            other => Err(ComponentError::from(format!("the simulator has no controller for primitive `{other}`"))),
        }
    }

    /// Open, reach the grasp point (a jointed body's handle for the way
    /// its joint is to go; through a side opening when `x` is inside a
    /// cabinet), close.
    fn plan_grasp(&mut self, obs: &Observation, x: usize, here: Vector) -> Result<Vec<Wp>, ComponentError> {
        let spec = &self.shared.spec;
        let max_w = spec.gripper.max_width;
        let b = &spec.bodies[x];
        let target = match &b.joint {
            Some(j) if j.grasped => self.local(obs, x, if self.intents[x].joint_up.unwrap_or(true) { j.handle_up } else { j.handle_down })?,
            _ => self.local(obs, x, b.grasp_point)?,
        };
        self.picked[x] = Some(self.pose(obs, x)?.0);
        let mut wps = vec![Wp::Width(max_w)];
        if let Some((o, depth)) = self.side_container(obs, x)? {
            // Reach in through the opening at the grasp point's height.
            let front = target + o * depth;
            wps.extend(self.approach(here, front));
        } else {
            wps.extend([Wp::Go { to: self.up(here), speed: MAX_STEP }, Wp::Go { to: self.up(target), speed: MAX_STEP }]);
        }
        wps.extend([Wp::Go { to: target, speed: MAX_STEP }, Wp::Width(0.0)]);
        Ok(wps)
    }

    /// Move what is held: a grasped joint to the limit its behavior asks
    /// for (along the arc of a revolute one), a body turned in place, out
    /// through a side opening, or up to the carrying height.
    fn plan_move(&mut self, obs: &Observation, x: usize, here: Vector, gripper_yaw: f32) -> Result<Vec<Wp>, ComponentError> {
        let spec = &self.shared.spec;
        let it = self.intents[x].clone();
        if let (Some(j), Some(upward)) = (&spec.bodies[x].joint, it.joint_up) {
            let q = self.joint(obs, x)?;
            let goal = if upward { j.limits[1] } else { j.limits[0] };
            if j.kind == JointKind::Revolute {
                // Holding the handle: carry it along its arc about the hinge.
                let held = crate::kinematics::joint_pose(&spec.bodies[x], j, q).inverse_transform_point(here);
                return Ok(self.along_arc(x, held, q, goal));
            }
            return Ok(vec![Wp::Go { to: here + v(j.axis).normalize() * (goal - q), speed: SLOW }]);
        }
        if let Some(a) = it.turn {
            let start = feat(obs, &format!("start/{}", spec.bodies[x].name))?[3];
            let (_, yaw) = self.pose(obs, x)?;
            let goal_yaw = start + a * TURN_PER_UNIT;
            let gy = gripper_yaw + crate::world::wrap(goal_yaw - yaw);
            return Ok(vec![Wp::Go { to: here + Vector::new(0.0, 0.0, TURN_LIFT), speed: MAX_STEP }, Wp::Turn { yaw: gy }]);
        }
        if let Some((o, depth)) = self.side_container(obs, x)? {
            // Out through the opening, just clear of the floor, then up.
            let lift = Vector::new(0.0, 0.0, FLOOR_CLEARANCE);
            let out = here + (o * depth + lift);
            return Ok(vec![Wp::Go { to: here + lift, speed: SLOW }, Wp::Go { to: out, speed: SLOW }, Wp::Go { to: self.up(out), speed: MAX_STEP }]);
        }
        Ok(vec![Wp::Go { to: self.up(here), speed: MAX_STEP }])
    }

    /// Set `x` down on or into `target` (back where it was picked from when
    /// it was turned on its own region) and let go; a handle is just let go.
    fn plan_place(&mut self, obs: &Observation, x: usize, target: usize, here: Vector) -> Result<Vec<Wp>, ComponentError> {
        let spec = &self.shared.spec;
        let max_w = spec.gripper.max_width;
        if spec.bodies[x].joint.is_some() {
            return Ok(vec![
                Wp::Width(max_w),
                Wp::Go { to: here + Vector::new(0.0, 0.0, RELEASE_LIFT), speed: MAX_STEP },
                Wp::Go { to: self.up(here), speed: MAX_STEP },
            ]);
        }
        let (xc, _) = self.pose(obs, x)?;
        // The gripper holds `x` at an offset; keep it.
        let off = here - xc;
        let spot = match (self.picked[x], spec.bodies[target].place_region.is_some() && self.intents[x].turn.is_some()) {
            (Some(from), true) => from + Vector::new(0.0, 0.0, SET_DOWN_GAP),
            _ => self.spot(obs, x, target)?,
        };
        let g_spot = spot + off;
        if let Some((o, depth)) = self.side_opening(obs, target)? {
            let front = g_spot + o * depth;
            return Ok(vec![
                Wp::Go { to: self.up(here), speed: MAX_STEP },
                Wp::Go { to: self.up(front), speed: MAX_STEP },
                Wp::Go { to: front, speed: SLOW },
                Wp::Go { to: g_spot, speed: SLOW },
                Wp::Width(max_w),
                Wp::Go { to: front, speed: MAX_STEP },
                Wp::Go { to: self.up(front), speed: MAX_STEP },
            ]);
        }
        Ok(vec![
            Wp::Go { to: self.up(here), speed: MAX_STEP },
            Wp::Go { to: self.up(g_spot), speed: MAX_STEP },
            Wp::Go { to: g_spot, speed: SLOW },
            Wp::Width(max_w),
            Wp::Go { to: self.up(g_spot), speed: MAX_STEP },
        ])
    }

    /// Push `x` with closed fingers: press its switch's button, swing a
    /// revolute body along its arc, slide a prismatic one to a limit, or
    /// push a free body into a container, in a direction, or a little +x.
    fn plan_push(&mut self, obs: &Observation, x: usize, here: Vector) -> Result<Vec<Wp>, ComponentError> {
        let spec = &self.shared.spec;
        let fingers = spec.gripper.fingers;
        let b = &spec.bodies[x];
        let it = self.intents[x].clone();
        let stroke = |from: Vector, to: Vector| {
            let mut wps = self.approach(here, from).to_vec();
            wps.extend([Wp::Go { to, speed: SLOW }, Wp::Go { to: self.up(to), speed: MAX_STEP }]);
            wps
        };
        if let Some(button) = b.switch.as_ref().and_then(|s| spec.body_index(&s.button)) {
            let c = box_centre_top(&self.aabb(obs, button)?);
            let above = Vector::new(c.x, c.y, c.z + fingers[2] + PRESS_APPROACH);
            let down = Vector::new(c.x, c.y, c.z + fingers[2] - PRESS_DEPTH);
            let mut wps = self.approach(here, above).to_vec();
            wps.extend([Wp::Go { to: down, speed: SLOW }, Wp::Go { to: above, speed: MAX_STEP }]);
            return Ok(wps);
        }
        if b.joint.as_ref().is_some_and(|j| j.kind == JointKind::Revolute) {
            return self.arc(obs, x, here);
        }
        if let Some(j) = &b.joint {
            let upward = it.joint_up.unwrap_or(true);
            let q = self.joint(obs, x)?;
            let goal = if upward { j.limits[1] } else { j.limits[0] };
            let h = self.local(obs, x, if upward { j.handle_up } else { j.handle_down })?;
            let sign = if upward { 1.0 } else { -1.0 };
            let end = h + v(j.axis).normalize() * (goal - q + sign * SLIDE_OVERSHOOT);
            return Ok(stroke(h, end));
        }
        let (c, _) = self.pose(obs, x)?;
        let xa = self.aabb(obs, x)?;
        let (dir, distance) = if let Some(inside) = it.into {
            // Towards the container's interior centre, along the axis that
            // separates them most (a straight push).
            let ib = &spec.bodies[inside];
            let int = ib.interior.as_ref().ok_or_else(|| ComponentError::from(format!("`{}` has no interior to push into", ib.name)))?;
            let d = self.local(obs, inside, int.offset)? - c;
            if d.x.abs() > d.y.abs() {
                (Vector::new(d.x.signum(), 0.0, 0.0), d.x.abs())
            } else {
                (Vector::new(0.0, d.y.signum(), 0.0), d.y.abs())
            }
        } else if let Some((d, k)) = it.moved {
            (d * (1.0 / d.length().max(1e-6)), k * 2.0)
        } else {
            (Vector::new(1.0, 0.0, 0.0), 0.05)
        };
        let half = ((xa[3] - xa[0]).abs() * dir.x.abs() + (xa[4] - xa[1]).abs() * dir.y.abs()) / 2.0;
        let behind = Vector::new(c.x, c.y, xa[2] + fingers[2] + SET_DOWN_GAP) + dir * -(half + fingers[1] + PUSH_GAP);
        Ok(stroke(behind, behind + dir * distance))
    }
}

impl Policy for Scripted {
    fn act(&mut self, obs: &Observation) -> Result<PolicyStep, ComponentError> {
        let g = feat(obs, "gripper")?.to_vec();
        let here = vec3(&g);
        loop {
            if self.wps.is_empty() {
                if let Some(mut done) = self.current.take() {
                    done.call.start = frame32(self.started);
                    done.call.end = frame32(obs.frame);
                    self.log.borrow_mut().push(done.call);
                }
                let Some(next) = self.steps.pop_front() else {
                    return Ok(PolicyStep { action: Action::Command(vec![0.0, 0.0, 0.0, 0.0, g[4]]), done: true });
                };
                self.wps = self.plan(&next, obs)?.into();
                self.started = obs.frame;
                self.current = Some(next);
                continue;
            }
            let Some(&wp) = self.wps.front() else { continue };
            match wp {
                Wp::Width(w) => {
                    let d = w - g[4];
                    // Closing fingers stop on the object they grasp.
                    let blocked = d < 0.0 && g.get(5).is_some_and(|&held| held > 0.5);
                    if d.abs() < 1e-4 || blocked {
                        self.wps.pop_front();
                        continue;
                    }
                    let step = d.clamp(-0.02, 0.02);
                    return Ok(PolicyStep { action: Action::Command(vec![0.0, 0.0, 0.0, 0.0, g[4] + step]), done: false });
                }
                Wp::Go { to, speed } => {
                    let d = here.distance(to);
                    if d < 5e-4 {
                        self.wps.pop_front();
                        continue;
                    }
                    let k = if d > speed { speed / d } else { 1.0 };
                    let step = (to - here) * k;
                    return Ok(PolicyStep { action: Action::Command(vec![step.x, step.y, step.z, 0.0, g[4]]), done: false });
                }
                Wp::Turn { yaw } => {
                    let d = crate::world::wrap(yaw - g[3]);
                    if d.abs() < 1e-3 {
                        self.wps.pop_front();
                        continue;
                    }
                    return Ok(PolicyStep { action: Action::Command(vec![0.0, 0.0, 0.0, d.clamp(-0.06, 0.06), g[4]]), done: false });
                }
            }
        }
    }
}
