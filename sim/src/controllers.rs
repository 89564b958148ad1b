//! Scripted controllers for the seven contact primitives, composed into a
//! behavior by its `:body`. A primitive's waypoints are planned when it
//! starts, from the observation's features alone (poses, boxes, joint
//! states), so the same policies would run on a real robot's state
//! estimate. What a primitive aims for comes from the behavior's effects
//! read through the scene's rules: `(is-open ?d)` is "joint above t", so
//! `push ?d` drives the drawer's joint up; `(pushed-right ?b)` is "moved
//! along +x", so `push ?b` pushes it right; `(is-in ?b ?d)` makes `place`
//! or `push` aim for `?d`'s interior.

use crate::scene::{JointKind, Rule, SceneSpec};
use crate::world::MAX_STEP;
use bladec_compiler::ir::{ActionId, Effect, EffectKind, ObjectId, PredId, Term};
use bladec_runtime::{Action, BehaviorCall, ComponentError, Observation, Policies, Policy, PolicyStep, Vocabulary};
use std::cell::RefCell;
use std::collections::VecDeque;
use std::rc::Rc;
use std::sync::Arc;

type P3 = [f32; 3];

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

/// A primitive with its ground arguments, as body indices.
#[derive(Clone, Debug, PartialEq)]
pub struct PrimitiveCall {
    pub name: String,
    /// The bodies the controller moves (a cabinet's moving part for the cabinet).
    pub args: Vec<usize>,
    /// The domain's objects, as the behavior's body names them: what demos record.
    pub objects: Vec<String>,
}

/// Where the primitives of the current behavior began and ended, for demos.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PrimitiveLog {
    /// `(name, object args, start frame, end frame)`.
    pub entries: Vec<(String, Vec<String>, u64, u64)>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Wp {
    Go { to: P3, speed: f32 },
    Turn { yaw: f32 },
    Width(f32),
}

/// What the behavior's effects ask of one object.
#[derive(Clone, Debug, Default)]
struct Intent {
    joint_up: Option<bool>,
    turn: Option<f32>,
    moved: Option<(P3, f32)>,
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
    prims: VecDeque<PrimitiveCall>,
    current: Option<PrimitiveCall>,
    started: u64,
    wps: VecDeque<Wp>,
    intents: Vec<Intent>,
    /// Where each grasped body was picked from (put back there when the
    /// body places it on the support it came from).
    picked: Vec<Option<P3>>,
    log: Rc<RefCell<PrimitiveLog>>,
}

impl Policies for ScriptedPolicies {
    fn start(&mut self, call: &BehaviorCall, vocab: &Vocabulary) -> Result<Box<dyn Policy>, ComponentError> {
        let s = &self.shared;
        let action = &vocab.domain.actions[call.action.index()];
        let Some(body) = &action.body else {
            return Err(ComponentError::from(format!("behavior `{}` has no :body, so the simulator has no controller for it", vocab.action_name(call.action))));
        };
        let mut prims = VecDeque::new();
        for step in &body.steps {
            let name = vocab.domain.name_of(vocab.domain.primitives.primitives[step.primitive.index()].name).to_ascii_lowercase();
            let mut args = Vec::new();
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
                let moving = if args.is_empty() { s.spec.bodies[b].articulation.as_ref().and_then(|a| s.spec.body_index(a)) } else { None };
                args.push(moving.unwrap_or(b));
                objects.push(vocab.object_name(o));
            }
            prims.push_back(PrimitiveCall { name, args, objects });
        }
        let intents = intents(s, vocab, call.action, &call.args);
        let n = s.spec.bodies.len();
        Ok(Box::new(Scripted {
            shared: self.shared.clone(),
            prims,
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
            Rule::Moved { direction, distance } => out[x].moved = Some((*direction, *distance)),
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

fn dist(a: P3, b: P3) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

fn rot(yaw: f32, p: P3) -> P3 {
    let (s, c) = yaw.sin_cos();
    [c * p[0] - s * p[1], s * p[0] + c * p[1], p[2]]
}

fn add(a: P3, b: P3) -> P3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn scale(a: P3, k: f32) -> P3 {
    [a[0] * k, a[1] * k, a[2] * k]
}

const SLOW: f32 = 0.006;
/// How far past a revolute limit the fingers push (radians).
const ARC_OVERSHOOT: f32 = 0.08;

impl Scripted {
    fn name(&self, b: usize) -> &str {
        &self.shared.spec.bodies[b].name
    }

    fn pose(&self, obs: &Observation, b: usize) -> Result<(P3, f32), ComponentError> {
        let p = feat(obs, &format!("pose/{}", self.name(b)))?;
        Ok(([p[0], p[1], p[2]], p[3]))
    }

    fn aabb(&self, obs: &Observation, b: usize) -> Result<[f32; 6], ComponentError> {
        let a = feat(obs, &format!("aabb/{}", self.name(b)))?;
        let mut out = [0.0; 6];
        out.copy_from_slice(&a[..6]);
        Ok(out)
    }

    fn local(&self, obs: &Observation, b: usize, p: P3) -> Result<P3, ComponentError> {
        let (c, yaw) = self.pose(obs, b)?;
        Ok(add(c, rot(yaw, p)))
    }

    /// A free spot for `x` on or in `target`: its interior or its place
    /// region, away from other bodies and from every joint's sweep.
    fn spot(&self, obs: &Observation, x: usize, target: usize) -> Result<P3, ComponentError> {
        let spec = &self.shared.spec;
        let xa = self.aabb(obs, x)?;
        let half_h = (xa[5] - xa[2]) / 2.0;
        let tb = &spec.bodies[target];
        let (region, z) = if let Some([lo, hi]) = tb.place_region {
            let a = self.local(obs, target, [lo[0], lo[1], 0.0])?;
            let b = self.local(obs, target, [hi[0], hi[1], 0.0])?;
            let z = match &tb.interior {
                Some(int) => self.local(obs, target, int.offset)?[2] - int.half_extents[2] + half_h + 0.01,
                None => self.aabb(obs, target)?[5] + half_h + 0.004,
            };
            ([[a[0].min(b[0]), a[1].min(b[1])], [a[0].max(b[0]), a[1].max(b[1])]], z)
        } else if let Some(int) = &tb.interior {
            let c = self.local(obs, target, int.offset)?;
            let h = int.half_extents;
            let m = 0.035;
            ([[c[0] - h[0] + m, c[1] - h[1] + m], [c[0] + h[0] - m, c[1] + h[1] - m]], c[2] - h[2] + half_h + 0.01)
        } else {
            // Stacking: on top of the target's box.
            let ta = self.aabb(obs, target)?;
            return Ok([(ta[0] + ta[3]) / 2.0, (ta[1] + ta[4]) / 2.0, ta[5] + half_h + 0.004]);
        };
        // In a drawer that slides out under a table, only the part outside
        // is reachable: prefer spots the camera sees, by distance from
        // other bodies on a grid; sweeps and other objects are avoided.
        let others: Vec<[f32; 6]> = (0..spec.bodies.len())
            .filter(|&i| i != x && i != target && spec.bodies[i].kind == crate::scene::BodyKind::Dynamic && spec.bodies[i].joint.is_none())
            .filter_map(|i| self.aabb(obs, i).ok())
            .collect();
        let sweeps: Vec<[f32; 6]> =
            (0..spec.bodies.len()).filter(|&i| spec.bodies[i].joint.is_some() && i != target).filter_map(|i| self.swept(obs, i).ok()).collect();
        let covered: Vec<[f32; 6]> = (0..spec.bodies.len())
            .filter(|&i| i != x && i != target && spec.bodies[i].kind == crate::scene::BodyKind::Fixed)
            .filter_map(|i| self.aabb(obs, i).ok())
            .filter(|a| a[2] > z)
            .collect();
        let mut best: Option<(f32, P3)> = None;
        let n = 9;
        for i in 0..n {
            for j in 0..n {
                let px = region[0][0] + (region[1][0] - region[0][0]) * i as f32 / (n - 1) as f32;
                let py = region[0][1] + (region[1][1] - region[0][1]) * j as f32 / (n - 1) as f32;
                let hx = (xa[3] - xa[0]) / 2.0 + 0.01;
                let hy = (xa[4] - xa[1]) / 2.0 + 0.01;
                let overlaps = |a: &[f32; 6]| px + hx > a[0] && px - hx < a[3] && py + hy > a[1] && py - hy < a[4];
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
                    best = Some((score, [px, py, z]));
                }
            }
        }
        // Nowhere free (a closed drawer believed open): aim at the middle;
        // the behavior then fails physically and the executor replans.
        Ok(best.map_or([(region[0][0] + region[1][0]) / 2.0, (region[0][1] + region[1][1]) / 2.0, z], |b| b.1))
    }

    fn swept(&self, obs: &Observation, j: usize) -> Result<[f32; 6], ComponentError> {
        let spec = &self.shared.spec.bodies[j];
        let Some(js) = &spec.joint else { return Err(ComponentError::from("no joint")) };
        if js.kind == JointKind::Revolute {
            return crate::kinematics::sweep_aabb(spec).ok_or_else(|| ComponentError::from("no sweep"));
        }
        let q = feat(obs, &format!("joint/{}", spec.name))?[0];
        let a = self.aabb(obs, j)?;
        let n = crate::scene::norm(js.axis);
        let ax = scale(js.axis, 1.0 / n);
        let mut out = a;
        for lim in js.limits {
            let d = scale(ax, lim - q);
            for k in 0..3 {
                out[k] = out[k].min(a[k] + d[k]);
                out[k + 3] = out[k + 3].max(a[k + 3] + d[k]);
            }
        }
        Ok(out)
    }

    /// The container whose interior holds `x` now and opens sideways, with
    /// its opening (world, unit) and how far to travel to be out of it.
    fn side_container(&self, obs: &Observation, x: usize) -> Result<Option<(P3, f32)>, ComponentError> {
        let spec = &self.shared.spec;
        let (p, _) = self.pose(obs, x)?;
        for (c, b) in spec.bodies.iter().enumerate() {
            let Some(int) = &b.interior else { continue };
            if c == x {
                continue;
            }
            let (cp, cyaw) = self.pose(obs, c)?;
            let rel = rot(-cyaw, [p[0] - cp[0], p[1] - cp[1], p[2] - cp[2]]);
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
    fn side_opening(&self, obs: &Observation, target: usize) -> Result<Option<(P3, f32)>, ComponentError> {
        let b = &self.shared.spec.bodies[target];
        let Some(int) = &b.interior else { return Ok(None) };
        let n = crate::scene::norm(int.opening);
        if n < 1e-6 || int.opening[2] > 0.7 * n {
            return Ok(None);
        }
        let (_, yaw) = self.pose(obs, target)?;
        let o = scale(int.opening, 1.0 / n);
        let depth = (0..3).map(|k| int.half_extents[k] * o[k].abs()).sum::<f32>() * 2.0;
        Ok(Some((rot(yaw, o), depth + 0.06)))
    }

    /// Whether revolute body `x` at joint coordinate `q` has its outlet over `y`'s interior.
    fn over_at(&self, obs: &Observation, x: usize, q: f32, y: usize) -> Result<bool, ComponentError> {
        let spec = &self.shared.spec;
        let b = &spec.bodies[x];
        let Some(j) = &b.joint else { return Ok(false) };
        let Some(int) = &spec.bodies[y].interior else { return Ok(false) };
        let local = b.water.as_ref().map_or([0.0; 3], |w| w.outlet);
        let out = crate::kinematics::joint_pose(b, j, q).transform_point(crate::world::v(local));
        let (yp, yyaw) = self.pose(obs, y)?;
        let rel = rot(-yyaw, [out.x - yp[0], out.y - yp[1], out.z - yp[2]]);
        let l = [rel[0] - int.offset[0], rel[1] - int.offset[1], rel[2] - int.offset[2]];
        let h = int.half_extents;
        Ok(l[0].abs() <= h[0] && l[1].abs() <= h[1] && l[2] >= -h[2])
    }

    /// Pushing (or pulling) revolute body `x` to a limit: the fingers go
    /// down beside its handle point and follow that point's arc about the
    /// hinge past the limit, then rise.
    fn arc(&self, obs: &Observation, x: usize, here: P3) -> Result<Vec<Wp>, ComponentError> {
        let spec = &self.shared.spec;
        let b = &spec.bodies[x];
        let Some(j) = &b.joint else { return Ok(vec![]) };
        let it = &self.intents[x];
        let q = feat(obs, &format!("joint/{}", b.name))?[0];
        let upward = match (it.joint_up, it.over) {
            (Some(u), _) => u,
            (None, Some(y)) => !self.over_at(obs, x, j.limits[0], y)? || self.over_at(obs, x, j.limits[1], y)?,
            (None, None) => true,
        };
        let (goal, handle, sign) = if upward { (j.limits[1], j.handle_up, 1.0) } else { (j.limits[0], j.handle_down, -1.0) };
        let end = goal + sign * ARC_OVERSHOOT;
        let at = |t: f32| -> P3 {
            let p = crate::kinematics::joint_pose(b, j, t).transform_point(crate::world::v(handle));
            [p.x, p.y, p.z]
        };
        let carry = spec.gripper.carry_height;
        let up = |p: P3| [p[0], p[1], carry.max(p[2])];
        let start = at(q);
        let mut wps = vec![Wp::Go { to: up(here), speed: MAX_STEP }, Wp::Go { to: up(start), speed: MAX_STEP }, Wp::Go { to: start, speed: MAX_STEP }];
        let n = ((end - q).abs() / 0.05).ceil().max(1.0) as usize;
        for k in 1..=n {
            wps.push(Wp::Go { to: at(q + (end - q) * k as f32 / n as f32), speed: SLOW });
        }
        wps.push(Wp::Go { to: up(at(end)), speed: MAX_STEP });
        Ok(wps)
    }

    /// The waypoints of one primitive, planned from `obs`.
    fn plan(&mut self, p: &PrimitiveCall, obs: &Observation) -> Result<Vec<Wp>, ComponentError> {
        let spec = &self.shared.spec;
        let g = feat(obs, "gripper")?;
        let here = [g[0], g[1], g[2]];
        let carry = spec.gripper.carry_height;
        let up = |p: P3| [p[0], p[1], carry.max(p[2])];
        let max_w = spec.gripper.max_width;
        let fingers = spec.gripper.fingers;
        let arg = |k: usize| p.args.get(k).copied().ok_or_else(|| ComponentError::from(format!("primitive `{}` needs {} argument(s)", p.name, k + 1)));
        let fast = MAX_STEP;
        Ok(match p.name.as_str() {
            "open" => vec![Wp::Width(max_w)],
            "close" => vec![Wp::Width(0.0)],
            "move-to" => {
                let (t, _) = self.pose(obs, arg(0)?)?;
                vec![Wp::Go { to: up(here), speed: fast }, Wp::Go { to: up(t), speed: fast }]
            }
            "grasp" => {
                let x = arg(0)?;
                let b = &spec.bodies[x];
                let target = match &b.joint {
                    Some(j) if j.grasped => self.local(obs, x, if self.intents[x].joint_up.unwrap_or(true) { j.handle_up } else { j.handle_down })?,
                    _ => self.local(obs, x, b.grasp_point)?,
                };
                self.picked[x] = Some(self.pose(obs, x)?.0);
                if let Some((o, depth)) = self.side_container(obs, x)? {
                    // Reach in through the opening at the grasp point's height.
                    let front = add(target, scale(o, depth));
                    vec![
                        Wp::Width(max_w),
                        Wp::Go { to: up(here), speed: fast },
                        Wp::Go { to: up(front), speed: fast },
                        Wp::Go { to: front, speed: fast },
                        Wp::Go { to: target, speed: fast },
                        Wp::Width(0.0),
                    ]
                } else {
                    vec![
                        Wp::Width(max_w),
                        Wp::Go { to: up(here), speed: fast },
                        Wp::Go { to: up(target), speed: fast },
                        Wp::Go { to: target, speed: fast },
                        Wp::Width(0.0),
                    ]
                }
            }
            "move" => {
                let x = arg(0)?;
                let it = self.intents[x].clone();
                if let (Some(j), Some(upward)) = (&spec.bodies[x].joint, it.joint_up) {
                    let q = feat(obs, &format!("joint/{}", spec.bodies[x].name))?[0];
                    let goal = if upward { j.limits[1] } else { j.limits[0] };
                    if j.kind == JointKind::Revolute {
                        // Holding the handle: carry it along its arc about the hinge.
                        let b = &spec.bodies[x];
                        let pose = crate::kinematics::joint_pose(b, j, q);
                        let held = pose.inverse_transform_point(crate::world::v(here));
                        let n = ((goal - q).abs() / 0.05).ceil().max(1.0) as usize;
                        (1..=n)
                            .map(|k| {
                                let p = crate::kinematics::joint_pose(b, j, q + (goal - q) * k as f32 / n as f32).transform_point(held);
                                Wp::Go { to: [p.x, p.y, p.z], speed: SLOW }
                            })
                            .collect()
                    } else {
                        let ax = scale(j.axis, 1.0 / crate::scene::norm(j.axis));
                        vec![Wp::Go { to: add(here, scale(ax, goal - q)), speed: SLOW }]
                    }
                } else if let Some(a) = it.turn {
                    let start = feat(obs, &format!("start/{}", spec.bodies[x].name))?[3];
                    let (_, yaw) = self.pose(obs, x)?;
                    let goal_yaw = start + a * 1.6;
                    let gy = g[3] + crate::world::wrap(goal_yaw - yaw);
                    vec![Wp::Go { to: add(here, [0.0, 0.0, 0.04]), speed: fast }, Wp::Turn { yaw: gy }]
                } else if let Some((o, depth)) = self.side_container(obs, x)? {
                    // Out through the opening, just clear of the floor, then up.
                    let out = add(here, add(scale(o, depth), [0.0, 0.0, 0.012]));
                    vec![Wp::Go { to: add(here, [0.0, 0.0, 0.012]), speed: SLOW }, Wp::Go { to: out, speed: SLOW }, Wp::Go { to: up(out), speed: fast }]
                } else {
                    vec![Wp::Go { to: up(here), speed: fast }]
                }
            }
            "place" => {
                let (x, target) = (arg(0)?, arg(1)?);
                if spec.bodies[x].joint.is_some() {
                    vec![Wp::Width(max_w), Wp::Go { to: add(here, [0.0, 0.0, 0.06]), speed: fast }, Wp::Go { to: up(here), speed: fast }]
                } else {
                    let xa = self.aabb(obs, x)?;
                    let (xc, _) = self.pose(obs, x)?;
                    // The gripper holds `x` at an offset; keep it.
                    let off = [here[0] - xc[0], here[1] - xc[1], here[2] - xc[2]];
                    let spot = match (self.picked[x], spec.bodies[target].place_region.is_some() && self.intents[x].turn.is_some()) {
                        (Some(from), true) => [from[0], from[1], from[2] + 0.004],
                        _ => self.spot(obs, x, target)?,
                    };
                    let _ = xa;
                    let g_spot = add(spot, off);
                    if let Some((o, depth)) = self.side_opening(obs, target)? {
                        let front = add(g_spot, scale(o, depth));
                        vec![
                            Wp::Go { to: up(here), speed: fast },
                            Wp::Go { to: up(front), speed: fast },
                            Wp::Go { to: front, speed: SLOW },
                            Wp::Go { to: g_spot, speed: SLOW },
                            Wp::Width(max_w),
                            Wp::Go { to: front, speed: fast },
                            Wp::Go { to: up(front), speed: fast },
                        ]
                    } else {
                        vec![
                            Wp::Go { to: up(here), speed: fast },
                            Wp::Go { to: up(g_spot), speed: fast },
                            Wp::Go { to: g_spot, speed: SLOW },
                            Wp::Width(max_w),
                            Wp::Go { to: up(g_spot), speed: fast },
                        ]
                    }
                }
            }
            "push" => {
                let x = arg(0)?;
                let b = &spec.bodies[x];
                let it = self.intents[x].clone();
                if let Some(button) = b.switch.as_ref().and_then(|s| spec.body_index(&s.button)) {
                    let a = self.aabb(obs, button)?;
                    let c = [(a[0] + a[3]) / 2.0, (a[1] + a[4]) / 2.0, a[5]];
                    let above = [c[0], c[1], c[2] + fingers[2] + 0.06];
                    let down = [c[0], c[1], c[2] + fingers[2] - 0.01];
                    vec![
                        Wp::Go { to: up(here), speed: fast },
                        Wp::Go { to: up(above), speed: fast },
                        Wp::Go { to: above, speed: fast },
                        Wp::Go { to: down, speed: SLOW },
                        Wp::Go { to: above, speed: fast },
                    ]
                } else if b.joint.as_ref().is_some_and(|j| j.kind == JointKind::Revolute) {
                    self.arc(obs, x, here)?
                } else if let Some(j) = &b.joint {
                    let upward = it.joint_up.unwrap_or(true);
                    let q = feat(obs, &format!("joint/{}", b.name))?[0];
                    let goal = if upward { j.limits[1] } else { j.limits[0] };
                    let h = self.local(obs, x, if upward { j.handle_up } else { j.handle_down })?;
                    let ax = scale(j.axis, 1.0 / crate::scene::norm(j.axis));
                    let sign = if upward { 1.0 } else { -1.0 };
                    let end = add(h, scale(ax, goal - q + sign * 0.01));
                    vec![
                        Wp::Go { to: up(here), speed: fast },
                        Wp::Go { to: up(h), speed: fast },
                        Wp::Go { to: h, speed: fast },
                        Wp::Go { to: end, speed: SLOW },
                        Wp::Go { to: up(end), speed: fast },
                    ]
                } else {
                    let (c, _) = self.pose(obs, x)?;
                    let xa = self.aabb(obs, x)?;
                    let (dir, distance) = if let Some(inside) = it.into {
                        // Towards the container's interior centre, along the
                        // axis that separates them most (a straight push).
                        let ib = &spec.bodies[inside];
                        let int = ib.interior.as_ref().ok_or_else(|| ComponentError::from(format!("`{}` has no interior to push into", ib.name)))?;
                        let ic = self.local(obs, inside, int.offset)?;
                        let d = [ic[0] - c[0], ic[1] - c[1]];
                        if d[0].abs() > d[1].abs() {
                            ([d[0].signum(), 0.0, 0.0], d[0].abs())
                        } else {
                            ([0.0, d[1].signum(), 0.0], d[1].abs())
                        }
                    } else if let Some((d, k)) = it.moved {
                        let n = crate::scene::norm(d).max(1e-6);
                        (scale(d, 1.0 / n), k * 2.0)
                    } else {
                        ([1.0, 0.0, 0.0], 0.05)
                    };
                    let half = ((xa[3] - xa[0]).abs() * dir[0].abs() + (xa[4] - xa[1]).abs() * dir[1].abs()) / 2.0;
                    let behind = add([c[0], c[1], xa[2] + fingers[2] + 0.004], scale(dir, -(half + fingers[1] + 0.012)));
                    let end = add(behind, scale(dir, distance));
                    vec![
                        Wp::Go { to: up(here), speed: fast },
                        Wp::Go { to: up(behind), speed: fast },
                        Wp::Go { to: behind, speed: fast },
                        Wp::Go { to: end, speed: SLOW },
                        Wp::Go { to: up(end), speed: fast },
                    ]
                }
            }
            other => return Err(ComponentError::from(format!("the simulator has no controller for primitive `{other}`"))),
        })
    }
}

impl Policy for Scripted {
    fn act(&mut self, obs: &Observation) -> Result<PolicyStep, ComponentError> {
        let g = feat(obs, "gripper")?.to_vec();
        let here = [g[0], g[1], g[2]];
        loop {
            if self.wps.is_empty() {
                if let Some(done) = self.current.take() {
                    self.log.borrow_mut().entries.push((done.name.clone(), done.objects.clone(), self.started, obs.frame));
                }
                let Some(next) = self.prims.pop_front() else {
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
                    let d = dist(here, to);
                    if d < 5e-4 {
                        self.wps.pop_front();
                        continue;
                    }
                    let k = if d > speed { speed / d } else { 1.0 };
                    return Ok(PolicyStep {
                        action: Action::Command(vec![(to[0] - here[0]) * k, (to[1] - here[1]) * k, (to[2] - here[2]) * k, 0.0, g[4]]),
                        done: false,
                    });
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
