//! The depth camera and the segmented object point clouds it yields: the
//! simulator's stand-in for the paper's real-world perception (RGB-D
//! cameras, an open-vocabulary detector that segments each object, a
//! point cloud per object).
//!
//! Every camera with a `depth` table in the scene is a pinhole camera
//! (`resolution`, focal lengths `fx`, `fy` and principal point `cx`, `cy`
//! in pixels, looking from `position` at `look_at`). Each pixel's ray is
//! cast through the rapier3d scene; the depth along the optical axis gets
//! Gaussian noise of standard deviation `noise` metres, and the collider
//! the ray hits says which body, and so which object, the pixel belongs to
//! (a perfect detector). The gripper is masked out (rays pass through it,
//! as the paper masks the robot arm), scenery that is no object of the
//! problem is dropped, and an articulated object's moving part (the
//! slider's door) belongs to its object.
//!
//! A pixel is back-projected from its noisy depth into the world frame and
//! coloured by its body: the scene colour, darkened to 30% while a
//! switched light is off, and half mixed with blue once a fillable body
//! holds water. Each object's cloud is then `cloud_points` of its pixels
//! (all cameras together) drawn at random without replacement, or with
//! replacement when it has fewer; an object no ray reaches has an empty
//! cloud (`hits == 0`).

use crate::scene::{DepthCamera, SceneSpec};
use crate::truth::Grounding;
use crate::world::{v, World};
use bladec_compiler::ir::ObjectId;
use bladec_demo::observations::{ObjectCloud, CLOUD_CHANNELS};
use bladec_planner::rng::SplitMix64;
use bladec_runtime::Vocabulary;
use rapier3d::prelude::*;
use std::collections::HashMap;

/// One camera's fixed rays: origin and, per pixel, the unit direction in
/// the world frame and its component along the optical axis.
#[derive(Clone, Debug)]
struct Rays {
    origin: Vector,
    dirs: Vec<(Vector, f32)>,
    noise: f32,
    range: f32,
}

/// The scene's depth cameras, rays computed once (the cameras do not move).
#[derive(Clone, Debug)]
pub struct DepthRig {
    cameras: Vec<Rays>,
}

/// Pixels per object: world points and colours, `CLOUD_CHANNELS` values each.
pub type Pixels = Vec<f32>;

fn rays(position: Vector, d: &DepthCamera) -> Rays {
    let forward = (v(d.look_at) - position).normalize_or_zero();
    let right = forward.cross(v(d.up)).normalize_or_zero();
    // Image y grows downwards.
    let down = forward.cross(right);
    let [w, h] = d.resolution;
    let cx = d.cx.unwrap_or(w as f32 / 2.0);
    let cy = d.cy.unwrap_or(h as f32 / 2.0);
    let mut dirs = Vec::with_capacity((w * h) as usize);
    for py in 0..h {
        for px in 0..w {
            let x = (px as f32 + 0.5 - cx) / d.fx;
            let y = (py as f32 + 0.5 - cy) / d.fy;
            let dir = forward + right * x + down * y;
            let len = dir.length();
            dirs.push((dir / len, 1.0 / len));
        }
    }
    Rays { origin: position, dirs, noise: d.noise, range: d.range }
}

/// A standard normal sample (Box-Muller).
fn gaussian(rng: &mut SplitMix64) -> f32 {
    let u1 = rng.next_f64().max(1e-12);
    let u2 = rng.next_f64();
    ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()) as f32
}

/// The colour a camera sees on body `i` now.
fn shade(w: &World, i: usize) -> [f32; 3] {
    let mut c = w.spec.bodies[i].color;
    if w.switches[i] == Some(false) {
        c = c.map(|x| x * 0.3);
    }
    if w.filled[i] {
        let water = [0.2, 0.4, 0.9];
        c = [0, 1, 2].map(|k| (c[k] + water[k]) / 2.0);
    }
    c
}

impl DepthRig {
    /// The rig of every camera with a `depth` table; `None` when there is none.
    pub fn new(spec: &SceneSpec) -> Option<DepthRig> {
        let cameras: Vec<Rays> =
            std::iter::once(&spec.camera).chain(&spec.cameras).filter_map(|c| c.depth.as_ref().map(|d| rays(v(c.position), d.get_ref()))).collect();
        (!cameras.is_empty()).then_some(DepthRig { cameras })
    }

    /// Rays cast per observation.
    pub fn rays(&self) -> usize {
        self.cameras.iter().map(|c| c.dirs.len()).sum()
    }

    /// Casts every ray; the pixels that hit body `b` are in `out[b]`.
    pub fn render(&self, w: &World, rng: &mut SplitMix64) -> Vec<Pixels> {
        let mut owner: HashMap<ColliderHandle, usize> = HashMap::new();
        for (i, b) in w.bodies.iter().enumerate() {
            for &c in &b.colliders {
                owner.insert(c, i);
            }
        }
        let colors: Vec<[f32; 3]> = (0..w.bodies.len()).map(|i| shade(w, i)).collect();
        let filter = QueryFilter::default().exclude_rigid_body(w.gripper.handle);
        let qp = w.physics.broad_phase.as_query_pipeline(w.physics.narrow_phase.query_dispatcher(), &w.physics.bodies, &w.physics.colliders, filter);
        let mut out: Vec<Pixels> = vec![Vec::new(); w.bodies.len()];
        for cam in &self.cameras {
            for &(dir, along) in &cam.dirs {
                let ray = Ray::new(cam.origin, dir);
                let Some((hit, t)) = qp.cast_ray(&ray, cam.range / along, true) else { continue };
                let Some(&body) = owner.get(&hit) else { continue };
                let mut depth = t * along;
                if cam.noise > 0.0 {
                    depth = (depth + cam.noise * gaussian(rng)).max(0.0);
                }
                let p = cam.origin + dir * (depth / along);
                let c = colors[body];
                out[body].extend_from_slice(&[p.x, p.y, p.z, c[0], c[1], c[2]]);
            }
        }
        out
    }
}

/// For each object of the problem, its name and the bodies whose pixels
/// are its (its own and its articulation's moving part).
pub fn segmentation(scene: &SceneSpec, vocab: &Vocabulary, grounding: &Grounding) -> Vec<(String, Vec<usize>)> {
    grounding
        .body_of
        .iter()
        .enumerate()
        .map(|(o, &b)| {
            let mut bodies = vec![b];
            if let Some(part) = scene.bodies[b].articulation.as_ref().and_then(|a| scene.body_index(a)) {
                bodies.push(part);
            }
            (vocab.object_name(ObjectId(o as u32)), bodies)
        })
        .collect()
}

/// Draws `n` points of `pixels` (without replacement when there are enough).
fn sample(pixels: &[f32], n: usize, rng: &mut SplitMix64) -> Vec<f32> {
    let hits = pixels.len() / CLOUD_CHANNELS;
    let mut out = Vec::with_capacity(n * CLOUD_CHANNELS);
    if hits == 0 {
        return out;
    }
    if hits <= n {
        out.extend_from_slice(pixels);
        for _ in hits..n {
            let k = rng.below(hits);
            out.extend_from_slice(&pixels[k * CLOUD_CHANNELS..(k + 1) * CLOUD_CHANNELS]);
        }
        return out;
    }
    // A partial Fisher-Yates shuffle over point indices.
    let mut idx: Vec<usize> = (0..hits).collect();
    for i in 0..n {
        let j = i + rng.below(hits - i);
        idx.swap(i, j);
        let k = idx[i];
        out.extend_from_slice(&pixels[k * CLOUD_CHANNELS..(k + 1) * CLOUD_CHANNELS]);
    }
    out
}

/// Every object's cloud of `n` points, in `objects` order.
pub fn object_clouds(pixels: &[Pixels], objects: &[(String, Vec<usize>)], n: usize, rng: &mut SplitMix64) -> Vec<ObjectCloud> {
    objects
        .iter()
        .map(|(name, bodies)| {
            let mine: Vec<f32> = bodies.iter().flat_map(|&b| pixels[b].iter().copied()).collect();
            let hits = (mine.len() / CLOUD_CHANNELS) as u32;
            ObjectCloud { object: name.clone(), hits, points: sample(&mine, n, rng) }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sampling_keeps_points_whole_and_fills_short_clouds() {
        let mut rng = SplitMix64::new(3);
        let pixels: Vec<f32> = (0..5).flat_map(|k| [k as f32, 0.0, 0.0, 1.0, 1.0, 1.0]).collect();
        let few = sample(&pixels, 8, &mut rng);
        assert_eq!(few.len(), 8 * CLOUD_CHANNELS);
        assert_eq!(&few[..pixels.len()], &pixels[..], "every pixel is kept before any repeats");
        let many = sample(&pixels, 3, &mut rng);
        let xs: std::collections::BTreeSet<i32> = many.chunks(CLOUD_CHANNELS).map(|p| p[0] as i32).collect();
        assert_eq!(xs.len(), 3, "without replacement: {many:?}");
        assert!(sample(&[], 4, &mut rng).is_empty());
    }
}
