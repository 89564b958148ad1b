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

use crate::controllers::{PrimitiveLog, ScriptedPolicies};
use crate::env::SimEnv;
use crate::sampler::{init_atoms, realise};
use crate::scene::SceneSpec;
use crate::truth::Grounding;
use crate::world::World;
use bladec_planner::ground::{ground, GroundOptions};
use bladec_planner::task::OpId;
use bladec_runtime::behavior::{all_hold, dnf_holds, AtomSet, GroundBehavior};
use bladec_runtime::planning::problem_with_init;
use bladec_runtime::rng::SplitMix64;
use bladec_runtime::{Environment, Policies, Vocabulary};
use serde::Serialize;
use std::collections::BTreeMap;

#[derive(Clone, Debug, Serialize)]
pub struct Primitive {
    pub name: String,
    pub args: Vec<String>,
    pub start: u64,
    pub end: u64,
}

#[derive(Clone, Debug, Serialize)]
pub struct DemoSegment {
    pub behavior: String,
    pub args: Vec<String>,
    pub start: u64,
    pub end: u64,
    pub language: String,
    pub primitives: Vec<Primitive>,
}

/// One demo in the demo-trace format.
#[derive(Clone, Debug, Serialize)]
pub struct DemoTrace {
    pub id: String,
    pub frames: u64,
    pub objects: BTreeMap<String, String>,
    pub init: Vec<String>,
    pub segments: Vec<DemoSegment>,
}

/// One proprioception row.
#[derive(Clone, Debug, Serialize)]
pub struct Proprio {
    pub t: u64,
    pub gripper_width: f32,
    /// The object in contact with the fingers (held or pushed), or empty.
    pub contact: String,
}

#[derive(Clone, Debug)]
pub struct Demo {
    pub trace: DemoTrace,
    pub proprio: Vec<Proprio>,
    /// One JSON object per frame.
    pub features: Vec<serde_json::Value>,
}

#[derive(Clone, Debug)]
pub struct DemoOptions {
    pub min_behaviors: usize,
    pub max_behaviors: usize,
    /// Largest shift of an annotated boundary, frames.
    pub boundary_noise: u64,
    pub max_behavior_steps: u64,
}

impl Default for DemoOptions {
    fn default() -> Self {
        DemoOptions { min_behaviors: 3, max_behaviors: 6, boundary_noise: 6, max_behavior_steps: 900 }
    }
}

fn candidates(vocab: &Vocabulary, predicted: &AtomSet, truth: &AtomSet) -> Result<Vec<GroundBehavior>, String> {
    let problem = problem_with_init(vocab, predicted);
    let g = ground(&vocab.domain, &problem, &GroundOptions::default()).map_err(|e| e.message)?;
    Ok((0..g.task.ops.len() as u32)
        .filter_map(|i| GroundBehavior::from_task(&g.task, OpId(i)))
        .filter(|b| all_hold(&b.pre, predicted) && all_hold(&b.pre, truth) && b.higher.iter().all(|(_, d)| dnf_holds(d, truth)))
        .collect())
}

fn contact(env: &SimEnv) -> String {
    let w = &env.world;
    if let Some(i) = w.holding() {
        return w.spec.bodies[i].name.clone();
    }
    let enabled = w.physics.colliders.get(w.gripper.collider).is_some_and(|c| c.is_enabled());
    if !enabled {
        return String::new();
    }
    for pair in w.physics.narrow_phase.contact_pairs_with(w.gripper.collider) {
        if !pair.has_any_active_contact() {
            continue;
        }
        let other = if pair.collider1 == w.gripper.collider { pair.collider2 } else { pair.collider1 };
        if let Some(i) = w.bodies.iter().position(|b| b.colliders.contains(&other)) {
            return w.spec.bodies[i].name.clone();
        }
    }
    // Buttons are fixed, so pressing one makes no contact pair: test boxes.
    let g = w.gripper.position;
    let f = w.spec.gripper.fingers;
    for (i, b) in w.spec.bodies.iter().enumerate() {
        let Some(button) = b.switch.as_ref().and_then(|s| w.spec.body_index(&s.button)) else { continue };
        if let Some(a) = w.aabb(button) {
            if g.x >= a.mins.x && g.x <= a.maxs.x && g.y >= a.mins.y && g.y <= a.maxs.y && g.z - f[2] <= a.maxs.z + 0.001 {
                return w.spec.bodies[i].name.clone();
            }
        }
    }
    String::new()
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
/// the same domain), reproducibly from `seed`.
pub fn generate(scene: &SceneSpec, vocabs: &[Vocabulary], seed: u64, index: u64, opts: &DemoOptions) -> Result<Demo, String> {
    let mut rng = SplitMix64::new(seed ^ index.wrapping_mul(0x2545_F491_4F6C_DD1D));
    let vocab = vocabs.get(rng.below(vocabs.len().max(1))).ok_or("no problems to start from")?;
    let grounding = Grounding::new(scene, vocab)?;
    let mut world = World::new(scene.clone());
    realise(&mut world, vocab, &grounding, &init_atoms(vocab), rng.next_u64())?;
    let mut env = SimEnv::new(world, grounding.clone());
    let mut policies = ScriptedPolicies::new(scene.clone(), grounding.body_of.clone(), grounding.rules.clone());
    let truth0 = env.truth(vocab).atoms;
    let mut predicted = truth0.clone();
    let mut obs = env.observe(vocab).map_err(|e| e.message)?;
    let mut proprio = vec![Proprio { t: 0, gripper_width: env.world.gripper.width, contact: contact(&env) }];
    let mut feats = vec![features(&obs)];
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
        let mut policy = policies.start(&b.call, vocab).map_err(|e| e.message)?;
        let start = obs.frame;
        let mut done = false;
        for _ in 0..opts.max_behavior_steps {
            let step = policy.act(&obs).map_err(|e| e.message)?;
            obs = env.step(&step.action, vocab).map_err(|e| e.message)?;
            proprio.push(Proprio { t: obs.frame, gripper_width: env.world.gripper.width, contact: contact(&env) });
            feats.push(features(&obs));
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
            feats.truncate(start as usize + 1);
            break;
        }
        b.apply(&mut predicted);
        let args: Vec<String> = b.call.args.iter().map(|&o| vocab.object_name(o)).collect();
        let name = vocab.action_name(b.call.action);
        let prims = policies.log.borrow().entries.iter().map(|(n, a, s, e)| Primitive { name: n.clone(), args: a.clone(), start: *s, end: *e }).collect();
        last = Some(b.call.text(vocab));
        segments.push(DemoSegment { language: language(&name, &args), behavior: name, args, start, end: obs.frame, primitives: prims });
    }
    let frames = proprio.len() as u64;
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
    let trace = DemoTrace { id: format!("{}-demo-{index:05}", scene.name), frames, objects, init: truth0.iter().map(|a| vocab.atom_text(a)).collect(), segments };
    Ok(Demo { trace, proprio, features: feats })
}

/// Moves each annotated boundary by up to `noise` frames, keeping the
/// segments ordered, non-empty and inside the demo. Primitive frames stay exact.
fn jitter(segments: &mut [DemoSegment], frames: u64, noise: u64, rng: &mut SplitMix64) {
    if noise == 0 || frames == 0 {
        return;
    }
    let shift = |x: u64, rng: &mut SplitMix64| -> u64 {
        let d = rng.below(2 * noise as usize + 1) as i64 - noise as i64;
        (x as i64 + d).clamp(0, frames as i64 - 1) as u64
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
