//! Play-like demonstrations (`bladec sim demos`): from a sampled initial
//! state, random feasible behaviors run by the scripted primitives, with
//! the issue-3/4 demo-trace JSON (segments with language, primitives with
//! their frames), a proprioception stream (`t,gripper_width,contact`) and
//! per-frame observation features (gripper, object poses, joint states).
//!
//! A behavior is chosen only if its preconditions hold both in the true
//! state and in the state predicted from the demo's `init` and earlier
//! effects, and the demo ends at the first behavior whose effects do not
//! come true, so `bladec verify` accepts every demo by construction.
//! Segment boundaries are then moved by a few frames at random, as human
//! annotations of play data are: windows cut into or spill over their
//! neighbours.
//!
//! The demo's top-level `primitives` is the whole contact-primitive stream
//! that really happened, by the definition `bladec segment` follows
//! (`docs/demos.md`): a frame belongs to the primitive whose command
//! produced it; commands that change the finger width are gripper events
//! (named by the true gripper states before and after: grasp, place, open,
//! close), the others are arm motion typed by the gripper state (move-to,
//! move, push); frame 0 belongs to the first motion. Arguments come from
//! the controllers (the behavior's objects) and the physics (what is
//! held). Each segment's `primitives` are the run of that stream its
//! body consumed, exact; its `start`/`end` are the rough window.

use crate::camera::DepthRig;
use crate::controllers::{PrimitiveLog, ScriptedPolicies};
use crate::env::{CloudSensor, SimEnv};
use crate::sampler::{init_atoms, realise};
use crate::scene::SceneSpec;
use crate::truth::Grounding;
use crate::world::World;
use bladec_demo::observations::{CloudFrame, FrameRow, TruthRow};
use bladec_planner::ground::{ground, GroundOptions};
use bladec_planner::rng::SplitMix64;
use bladec_planner::task::OpId;
use bladec_runtime::behavior::{all_hold, dnf_holds, AtomSet, GroundBehavior};
use bladec_runtime::{Action, Environment, Policies, Vocabulary};
use serde::Serialize;
use std::collections::BTreeSet;

/// Demos are written in the compiler's demo-trace types, so what the
/// simulator writes is by construction what `bladec verify` reads.
pub use bladec_demo::{DemoTrace, PrimitiveCall as Primitive, Segment as DemoSegment};

/// One proprioception row.
#[derive(Clone, Debug, Serialize)]
pub struct Proprio {
    pub t: u64,
    pub gripper_width: f32,
    /// The object in contact with the fingers (held or pushed), or empty;
    /// a domain object's name (a slider, not its door).
    pub contact: String,
    /// What the contacted object is in or rests on, or empty.
    pub support: String,
}

impl Demo {
    /// The proprioception stream as `bladec segment` reads it.
    pub fn proprio_csv(&self) -> String {
        let mut csv = String::from("t,gripper_width,contact,support\n");
        for r in &self.proprio {
            csv.push_str(&format!("{},{:.4},{},{}\n", r.t, r.gripper_width, r.contact, r.support));
        }
        csv
    }
}

/// The true gripper state after one frame: the commanded finger width and
/// the body held through the fingers' joint.
#[derive(Clone, Copy, Debug)]
struct GripTruth {
    width: f32,
    held: Option<usize>,
}

/// Names bodies as the domain's objects: an object's body by the object,
/// an articulated object's moving part (a slider's door) by its owner, and
/// scenery by its own name; `owner` maps each body to the object's body.
struct Names {
    name: Vec<String>,
    owner: Vec<usize>,
}

impl Names {
    fn new(scene: &SceneSpec, vocab: &Vocabulary, grounding: &Grounding) -> Names {
        let mut name: Vec<String> = scene.bodies.iter().map(|b| b.name.clone()).collect();
        let mut owner: Vec<usize> = (0..scene.bodies.len()).collect();
        for (o, &b) in grounding.body_of.iter().enumerate() {
            let object = vocab.object_name(bladec_compiler::ir::ObjectId(o as u32));
            if let Some(part) = scene.bodies[b].articulation.as_ref().and_then(|a| scene.body_index(a)) {
                name[part] = object.clone();
                owner[part] = b;
            }
            name[b] = object;
        }
        Names { name, owner }
    }
}

#[derive(Clone, Debug)]
pub struct Demo {
    pub trace: DemoTrace,
    pub proprio: Vec<Proprio>,
    /// One JSON object per frame.
    pub features: Vec<serde_json::Value>,
    /// Proprioception and the command of every frame.
    pub frames: Vec<FrameRow>,
    /// The objects' point clouds at the perceived frames (none when
    /// perception is off or the scene has no depth camera).
    pub clouds: Vec<CloudFrame>,
    /// Every fluent atom's true value at the perceived frames.
    pub truth: Vec<TruthRow>,
}

#[derive(Clone, Debug)]
pub struct DemoOptions {
    pub min_behaviors: usize,
    pub max_behaviors: usize,
    /// Largest shift of an annotated boundary, frames.
    pub boundary_noise: u64,
    pub max_behavior_steps: u64,
    /// Perceive (point clouds and ground truth) every this many frames,
    /// and at every annotated segment boundary; 0: no perception.
    pub perceive_every: u32,
}

impl Default for DemoOptions {
    fn default() -> Self {
        DemoOptions { min_behaviors: 3, max_behaviors: 6, boundary_noise: 6, max_behavior_steps: 900, perceive_every: 0 }
    }
}

/// What one perception records: the clouds and every fluent atom's truth.
struct Perceiver<'a> {
    sensor: CloudSensor,
    at: &'a BTreeSet<u32>,
    clouds: Vec<CloudFrame>,
    truth: Vec<TruthRow>,
}

impl Perceiver<'_> {
    fn frame(&mut self, env: &SimEnv, vocab: &Vocabulary, frame: u64) {
        let frame = frame as u32;
        if !self.at.contains(&frame) {
            return;
        }
        self.clouds.push(CloudFrame { frame, clouds: self.sensor.clouds(&env.world) });
        let t = env.truth(vocab);
        for (atom, value) in &t.values {
            if env.grounding.rules[atom.predicate.index()] == crate::scene::Rule::Tag {
                continue;
            }
            let observable = env.grounding.visibility[atom.predicate.index()] || atom.args.iter().all(|o| t.visible[o.index()]);
            self.truth.push(TruthRow { frame, atom: vocab.atom_text(atom), value: *value, observable });
        }
    }

    fn truncate(&mut self, keep: usize) {
        self.clouds.retain(|c| (c.frame as usize) < keep);
        self.truth.retain(|c| (c.frame as usize) < keep);
    }
}

/// The frames to perceive: every `every`-th and each segment's annotated start and end.
fn perceived_frames(trace: &DemoTrace, every: u32) -> BTreeSet<u32> {
    let mut at: BTreeSet<u32> = (0..trace.frames).step_by(every.max(1) as usize).collect();
    for s in &trace.segments {
        at.insert(s.start);
        at.insert(s.end);
    }
    at
}

/// Generates demo `index` as [`generate_plain`] does and, when
/// `opts.perceive_every > 0` and the scene has a depth camera, perceives it:
/// the demo is simulated a second time, identically, rendering the clouds
/// at the frames its first run says (every `perceive_every`-th and each
/// annotated segment boundary, which are only known once the demo ends).
pub fn generate(scene: &SceneSpec, vocabs: &[Vocabulary], seed: u64, index: u64, opts: &DemoOptions) -> Result<Demo, String> {
    let first = generate_plain(scene, vocabs, seed, index, opts, None)?;
    if opts.perceive_every == 0 || DepthRig::new(scene).is_none() {
        return Ok(first);
    }
    let at = perceived_frames(&first.trace, opts.perceive_every);
    let second = generate_plain(scene, vocabs, seed, index, opts, Some(&at))?;
    if second.trace != first.trace {
        return Err(format!("demo {index} did not replay identically when perceived (the simulation is not deterministic)"));
    }
    Ok(second)
}

fn candidates(vocab: &Vocabulary, predicted: &AtomSet, truth: &AtomSet) -> Result<Vec<GroundBehavior>, String> {
    let problem = vocab.problem_with_init(predicted);
    let g = ground(&vocab.domain, &problem, &GroundOptions::default()).map_err(|e| e.message)?;
    Ok((0..g.task.ops.len() as u32)
        .filter_map(|i| GroundBehavior::from_task(&g.task, OpId(i)))
        .filter(|b| all_hold(&b.pre, predicted) && all_hold(&b.pre, truth) && b.higher.iter().all(|(_, d)| dnf_holds(d, truth)))
        .collect())
}

/// The body touching the fingers: the held one, one in contact with the
/// closed fingers, or a switch whose button they press.
fn contact(env: &SimEnv) -> Option<usize> {
    let w = &env.world;
    if let Some(i) = w.holding() {
        return Some(i);
    }
    let enabled = w.physics.colliders.get(w.gripper.collider).is_some_and(|c| c.is_enabled());
    if !enabled {
        return None;
    }
    for pair in w.physics.narrow_phase.contact_pairs_with(w.gripper.collider) {
        if !pair.has_any_active_contact() {
            continue;
        }
        let other = if pair.collider1 == w.gripper.collider { pair.collider2 } else { pair.collider1 };
        if let Some(i) = w.bodies.iter().position(|b| b.colliders.contains(&other)) {
            return Some(i);
        }
    }
    // Buttons are fixed, so pressing one makes no contact pair: test boxes.
    let g = w.gripper.position;
    let f = w.spec.gripper.fingers;
    for (i, b) in w.spec.bodies.iter().enumerate() {
        let Some(button) = b.switch.as_ref().and_then(|s| w.spec.body_index(&s.button)) else { continue };
        if let Some(a) = w.aabb(button) {
            if g.x >= a.mins.x && g.x <= a.maxs.x && g.y >= a.mins.y && g.y <= a.maxs.y && g.z - f[2] <= a.maxs.z + 0.001 {
                return Some(i);
            }
        }
    }
    None
}

/// What object body `x` is in, or else rests on or is about to land on:
/// the body whose top is nearest to `x`'s bottom (from 1.5 cm into it to
/// 5 cm below it) with `x`'s centre over it. Unlike the `is-on` rule this
/// holds for a held body too, so the support is read at the moment of
/// grasping and of release (a body whose box is taller than what it
/// stands on, a kettle with its handle, is let go a little above it).
fn support(w: &World, names: &Names, x: usize) -> Option<usize> {
    let others = || (0..w.bodies.len()).filter(move |&y| names.owner[y] == y && y != x);
    if let Some(y) = others().find(|&y| crate::truth::is_inside(w, x, y)) {
        return Some(y);
    }
    let a = w.aabb(x)?;
    let c = w.position(x);
    others()
        .filter_map(|y| {
            let b = w.aabb(y)?;
            let gap = a.mins.z - b.maxs.z;
            ((-0.015..=0.05).contains(&gap) && c.x >= b.mins.x && c.x <= b.maxs.x && c.y >= b.mins.y && c.y <= b.maxs.y).then_some((y, gap.abs()))
        })
        .min_by(|p, q| p.1.total_cmp(&q.1))
        .map(|(y, _)| y)
}

fn proprio_row(env: &SimEnv, names: &Names, t: u64) -> (Proprio, GripTruth) {
    let w = &env.world;
    let touched = contact(env);
    let object = touched.map(|i| names.owner[i]);
    let support = object.and_then(|x| support(w, names, x));
    let name = |b: Option<usize>| b.map(|b| names.name[b].clone()).unwrap_or_default();
    (
        Proprio { t, gripper_width: w.gripper.width, contact: name(object), support: name(support) },
        GripTruth { width: w.gripper.width, held: w.holding().map(|i| names.owner[i]) },
    )
}

fn features(obs: &bladec_runtime::Observation) -> serde_json::Value {
    let mut m = serde_json::Map::new();
    m.insert("t".into(), obs.frame.into());
    for (k, t) in &obs.features {
        if k.starts_with("aabb/") || k.starts_with("start/") {
            continue;
        }
        m.insert(k.clone(), serde_json::Value::from(t.data.iter().map(|x| (*x as f64 * 1e4).round() / 1e4).collect::<Vec<f64>>()));
    }
    serde_json::Value::Object(m)
}

fn language(behavior: &str, args: &[String]) -> String {
    let mut s = behavior.replace('-', " ");
    for a in args {
        s.push(' ');
        s.push_str(&a.replace('-', " "));
    }
    s
}

/// Generates demo `index` from the problems' initial states (`vocabs`, over
/// the same domain), reproducibly from `seed`, perceiving at the frames
/// `perceive` lists.
fn generate_plain(
    scene: &SceneSpec,
    vocabs: &[Vocabulary],
    seed: u64,
    index: u64,
    opts: &DemoOptions,
    perceive: Option<&BTreeSet<u32>>,
) -> Result<Demo, String> {
    let mut rng = SplitMix64::new(seed ^ index.wrapping_mul(0x2545_F491_4F6C_DD1D));
    let vocab = vocabs.get(rng.below(vocabs.len().max(1))).ok_or("no problems to start from")?;
    let grounding = Grounding::new(scene, vocab)?;
    let mut world = World::new(scene.clone());
    realise(&mut world, vocab, &grounding, &init_atoms(vocab), rng.next_u64())?;
    let mut env = SimEnv::new(world, grounding.clone());
    let mut perceiver = match perceive {
        Some(at) => CloudSensor::new(scene, vocab, &grounding, seed ^ index).map(|sensor| Perceiver { sensor, at, clouds: Vec::new(), truth: Vec::new() }),
        None => None,
    };
    let mut policies = ScriptedPolicies::new(scene.clone(), grounding.body_of.clone(), grounding.rules.clone());
    let truth0 = env.truth(vocab).atoms;
    let mut predicted = truth0.clone();
    let mut obs = env.observe(vocab).map_err(|e| e.to_string())?;
    let names = Names::new(scene, vocab, &grounding);
    let (row, grip) = proprio_row(&env, &names, 0);
    let (mut proprio, mut grips) = (vec![row], vec![grip]);
    let mut feats = vec![features(&obs)];
    let mut rows = vec![frame_row(&obs, 0)];
    if let Some(p) = perceiver.as_mut() {
        p.frame(&env, vocab, 0);
    }
    // Every behavior's controller log, frames absolute.
    let mut log: Vec<LogEntry> = Vec::new();
    let mut segments: Vec<DemoSegment> = Vec::new();
    let want = opts.min_behaviors + rng.below(opts.max_behaviors.saturating_sub(opts.min_behaviors) + 1);
    let mut last: Option<String> = None;
    while segments.len() < want {
        let truth = env.truth(vocab).atoms;
        let mut cands = candidates(vocab, &predicted, &truth)?;
        // Play data rarely repeats the behavior just done.
        if cands.len() > 1 {
            cands.retain(|b| Some(b.call.text(vocab)) != last);
        }
        if cands.is_empty() {
            break;
        }
        let b = cands.swap_remove(rng.below(cands.len()));
        *policies.log.borrow_mut() = PrimitiveLog::default();
        let mut policy = policies.start(&b.call, vocab).map_err(|e| e.to_string())?;
        let start = obs.frame;
        let mut done = false;
        for _ in 0..opts.max_behavior_steps {
            let step = policy.act(&obs).map_err(|e| e.to_string())?;
            if let (Some(last), Action::Command(c)) = (rows.last_mut(), &step.action) {
                last.command = (c.len() == 5).then(|| [c[0], c[1], c[2], c[3], c[4]]);
            }
            obs = env.step(&step.action, vocab).map_err(|e| e.to_string())?;
            let (row, grip) = proprio_row(&env, &names, obs.frame);
            proprio.push(row);
            grips.push(grip);
            feats.push(features(&obs));
            rows.push(frame_row(&obs, obs.frame));
            if let Some(p) = perceiver.as_mut() {
                p.frame(&env, vocab, obs.frame);
            }
            if step.done {
                done = true;
                break;
            }
        }
        let effects = b.effects_in(&predicted);
        let after = env.truth(vocab).atoms;
        if !done || !effects.iter().all(|(a, v)| after.contains(a) == *v) {
            // Drop the failed behavior's frames: the demo ends before it.
            proprio.truncate(start as usize + 1);
            grips.truncate(start as usize + 1);
            feats.truncate(start as usize + 1);
            rows.truncate(start as usize + 1);
            if let Some(p) = perceiver.as_mut() {
                p.truncate(start as usize + 1);
            }
            break;
        }
        b.apply(&mut predicted);
        let args: Vec<String> = b.call.args.iter().map(|&o| vocab.object_name(o)).collect();
        let name = vocab.action_name(b.call.action);
        let body: Vec<Primitive> = policies.log.borrow().clone();
        log.extend(body.iter().cloned());
        last = Some(b.call.text(vocab));
        segments.push(DemoSegment {
            language: Some(language(&name, &args)),
            behavior: name,
            args,
            start: start as u32,
            end: obs.frame as u32,
            primitives: Some(body),
            ..DemoSegment::default()
        });
    }
    // Each segment takes the run of the true stream its body consumed; a
    // behavior whose body did not happen as written (a grasp that caught
    // another object) ends the demo before it, as a failed effect does.
    let stream = loop {
        let stream = reference(&grips, &log, &names, scene.gripper.max_width);
        match consume(&mut segments, &stream) {
            None => break stream,
            Some(i) => {
                let keep = segments[i].start as usize + 1;
                segments.truncate(i);
                proprio.truncate(keep);
                grips.truncate(keep);
                feats.truncate(keep);
                rows.truncate(keep);
                if let Some(p) = perceiver.as_mut() {
                    p.truncate(keep);
                }
                log.retain(|p| (p.end as usize) < keep);
            }
        }
    };
    let frames = proprio.len() as u32;
    jitter(&mut segments, frames, opts.boundary_noise, &mut rng);
    let objects = vocab
        .problem
        .objects
        .iter()
        .enumerate()
        .map(|(i, o)| {
            let ty = o.types.first().map(|t| vocab.domain.name_of(vocab.domain.types[t.index()].name).to_ascii_lowercase()).unwrap_or_else(|| "object".into());
            (vocab.object_name(bladec_compiler::ir::ObjectId(i as u32)), ty)
        })
        .collect();
    let trace = DemoTrace {
        id: format!("{}-demo-{index:05}", scene.name),
        frames,
        objects: Some(objects),
        init: truth0.iter().map(|a| vocab.atom_text(a)).collect(),
        segments,
        primitives: stream,
    };
    if let Some(last) = rows.last_mut() {
        last.command = None;
    }
    let (clouds, truth) = perceiver.map(|p| (p.clouds, p.truth)).unwrap_or_default();
    let perceived: BTreeSet<u32> = clouds.iter().map(|c| c.frame).collect();
    for f in &mut rows {
        f.perceived = perceived.contains(&f.frame);
    }
    Ok(Demo { trace, proprio, features: feats, frames: rows, clouds, truth })
}

/// Proprioception of one frame (its command is filled in when issued).
fn frame_row(obs: &bladec_runtime::Observation, frame: u64) -> FrameRow {
    let mut gripper = [0.0; 6];
    if let Some(g) = obs.features.get("gripper") {
        for (dst, src) in gripper.iter_mut().zip(&g.data) {
            *dst = *src;
        }
    }
    FrameRow { frame: frame as u32, gripper, command: None, perceived: false }
}

/// A body primitive as the controller ran it: its commands were issued at
/// frames `start..end`, so they produced frames `start+1..=end`.
type LogEntry = Primitive;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum State {
    Open,
    Closed,
    Holding,
    /// Fingers between fully open and closed, nothing held.
    Between,
}

/// The true primitive stream of frames `0..grips.len()` (see the module
/// comment for the definition).
fn reference(grips: &[GripTruth], log: &[LogEntry], names: &Names, max_width: f32) -> Vec<Primitive> {
    let state = |g: &GripTruth| match g.held {
        Some(_) => State::Holding,
        None if g.width >= max_width - 1e-4 => State::Open,
        None if g.width <= 1e-4 => State::Closed,
        None => State::Between,
    };
    // Frame r was produced by the controller primitive that issued the command at r-1.
    let producer = |r: usize| log.iter().find(|p| (p.start as usize) < r && r <= p.end as usize);
    let arg_of = |r: usize, name: &str, k: usize| producer(r).filter(|p| p.name == name).and_then(|p| p.args.get(k).cloned());
    let n = grips.len();
    // A width change while holding is no event unless it releases.
    let event = |r: usize| r > 0 && (grips[r].width - grips[r - 1].width).abs() > 1e-6 && !(grips[r].held.is_some() && grips[r - 1].held.is_some());
    let mut out: Vec<Primitive> = Vec::new();
    let mut r = 0;
    while r < n {
        let from = r;
        if event(r) {
            // Up to the first frame in a stable state.
            while state(&grips[r]) == State::Between && r + 1 < n && event(r + 1) {
                r += 1;
            }
            let (before, after) = (&grips[from - 1], &grips[r]);
            let held = |b: usize| names.name[b].clone();
            let (name, args) = match (before.held, after.held) {
                (None, Some(x)) => ("grasp", [Some(held(x)), arg_of(r, "grasp", 1)].into_iter().flatten().collect()),
                (Some(x), _) => ("place", [Some(held(x)), arg_of(from, "place", 1)].into_iter().flatten().collect()),
                _ if after.width > before.width => ("open", vec![]),
                _ => ("close", vec![]),
            };
            out.push(Primitive { name: name.into(), args, start: from as u32, end: r as u32 });
        } else {
            let s = state(&grips[r]);
            while r + 1 < n && !event(r + 1) && state(&grips[r + 1]) == s {
                r += 1;
            }
            let (name, args) = match (s, grips[r].held) {
                (State::Holding, Some(x)) => ("move", vec![names.name[x].clone()]),
                (State::Closed, _) => ("push", (from..=r).find_map(|k| arg_of(k, "push", 0)).into_iter().collect()),
                (State::Between, _) if grips[r].width < max_width / 2.0 => ("push", vec![]),
                _ => ("move-to", vec![]),
            };
            match out.last_mut() {
                Some(p) if p.name == name && p.args == args && p.end as usize + 1 == from => p.end = r as u32,
                _ => out.push(Primitive { name: name.into(), args, start: from as u32, end: r as u32 }),
            }
        }
        r += 1;
    }
    // move-to(x): towards the object of the next event.
    for i in 0..out.len() {
        if out[i].name == "move-to" {
            let x = match out.get(i + 1).map(|p| p.name.as_str()) {
                Some("grasp") => out[i + 1].args.first().cloned(),
                Some("close") => out.get(i + 2).filter(|p| p.name == "push").and_then(|p| p.args.first().cloned()),
                _ => None,
            };
            out[i].args = x.into_iter().collect();
        }
    }
    out
}

/// Gives each segment the contiguous run of `stream` that matches its
/// body (names and the body's arguments), searching forward from the end
/// of the previous segment's run, starting inside the segment's frames.
/// Returns the first segment without one.
fn consume(segments: &mut [DemoSegment], stream: &[Primitive]) -> Option<usize> {
    let mut cursor = 0;
    for (i, seg) in segments.iter_mut().enumerate() {
        let body = seg.primitives.as_deref().unwrap_or_default();
        let n = body.len();
        let fits = |j: usize| {
            j + n <= stream.len()
                && stream[j].end > seg.start
                && stream[j].start <= seg.end
                && body
                    .iter()
                    .zip(&stream[j..j + n])
                    .all(|(b, p)| b.name == p.name && b.args.iter().zip(&p.args).all(|(x, y)| x == y) && b.args.len() == p.args.len())
        };
        match (cursor..stream.len()).find(|&j| fits(j)) {
            Some(j) if n > 0 => {
                seg.primitives = Some(stream[j..j + n].to_vec());
                cursor = j + n;
            }
            _ => return Some(i),
        }
    }
    None
}

/// Moves each annotated boundary by up to `noise` frames, keeping the
/// segments ordered, non-empty and inside the demo. Primitive frames stay exact.
fn jitter(segments: &mut [DemoSegment], frames: u32, noise: u64, rng: &mut SplitMix64) {
    if noise == 0 || frames == 0 {
        return;
    }
    let shift = |x: u32, rng: &mut SplitMix64| -> u32 {
        let d = rng.below(2 * noise as usize + 1) as i64 - noise as i64;
        (x as i64 + d).clamp(0, frames as i64 - 1) as u32
    };
    let n = segments.len();
    for i in 0..n {
        let lo = if i == 0 { 0 } else { segments[i - 1].end + 1 };
        let s = shift(segments[i].start, rng).max(lo);
        let e = shift(segments[i].end, rng).max(s);
        let hi = if i + 1 < n { segments[i + 1].start.max(e) } else { frames - 1 };
        segments[i].start = s.min(hi);
        segments[i].end = e.min(hi).max(segments[i].start);
    }
}
