//! Training diffusion policies (feature `torch`): for each behavior, DDPM
//! training of the denoiser on the behavior's policy segments (noise
//! prediction on normalized action chunks, a cosine schedule, Adam with a
//! cosine learning-rate decay and an exponential moving average of the
//! weights), the done head trained beside it on the padding marks, then
//! held-out evaluation through the runtime's own sampler
//! (`bladec_runtime::diffusion::DiffusionRunner`, so the error measured is
//! that of what the executor will run) and TorchScript export.
//!
//! Behaviors train in parallel, one per job, each on one libtorch thread:
//! on a shared or small machine that is faster than one behavior on many
//! threads (libtorch's threads wait on each other when the cores are
//! busy). Everything random comes from the one seeded generator, not from
//! libtorch's global one (weights, noise, timesteps, batches): the same seed
//! and data give the same losses, errors and models on the same machine,
//! whatever the number of jobs. Each behavior's generator is derived from
//! the seed and its name, so a behavior trains the same whatever else is
//! trained with it.

use crate::artifacts::{manifest_text, PolicyEntry};
use crate::data::{behavior_data, BehaviorData, Demo, SegmentData, COMMAND_SIZE};
use crate::network::{Denoiser, NetConfig, Shapes};
use crate::report::{ActionError, BehaviorReport, Counts, Report};
use crate::windows::{Batch, Chaining, Sampler, WindowSpec};
use bladec_demo::DomainIndex;
pub use bladec_learn::device::DeviceChoice;
use bladec_learn::files::write as write_atomic;
use bladec_learn::progress::Progress;
use bladec_learn::LearnError;
use bladec_planner::rng::SplitMix64;
use bladec_runtime::diffusion::{alpha_bars, DiffusionRunner, DiffusionSpec, Gaussian, Prediction, ScheduleKind};
use std::collections::BTreeSet;
use std::path::Path;
use std::time::Instant;
use tch::nn::{self, OptimizerConfig};
use tch::{CModule, Device, Tensor};

/// Everything a training run is told.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainConfig {
    pub seed: u64,
    pub epochs: usize,
    pub batch: usize,
    pub learning_rate: f64,
    /// Share of demos held out for evaluation.
    pub held_out: f64,
    pub window: WindowSpec,
    pub chaining: Chaining,
    pub train_steps: usize,
    pub sampling_steps: usize,
    /// What the denoiser learns to output: the clean chunk (default) or the noise.
    pub prediction: Prediction,
    /// Actions of a chunk run before sampling again.
    pub execute: usize,
    pub net: NetConfig,
    pub device: DeviceChoice,
    /// Weight of the done head's loss beside the noise loss.
    pub done_weight: f64,
    /// Decay of the weights' moving average (the exported weights).
    pub ema: f64,
    /// Held-out frames scored per behavior, at most.
    pub eval_frames: usize,
    /// Only these behaviors (lowercase); empty: every behavior with segments.
    pub behaviors: Vec<String>,
    /// Behaviors trained at once (0: one per core on the CPU, one on CUDA).
    pub jobs: usize,
    /// libtorch's intra-op threads per job.
    pub threads: usize,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            seed: 0,
            epochs: 60,
            batch: 256,
            learning_rate: 1e-3,
            held_out: 0.1,
            window: WindowSpec::default(),
            chaining: Chaining::ALL,
            train_steps: 100,
            sampling_steps: 10,
            prediction: Prediction::Sample,
            execute: 8,
            net: NetConfig::default(),
            device: DeviceChoice::Auto,
            done_weight: 1.0,
            ema: 0.995,
            eval_frames: 400,
            behaviors: Vec::new(),
            jobs: 0,
            threads: 1,
        }
    }
}

/// Fresh weights from the seeded generator, as libtorch draws them for a
/// linear layer (uniform within `1 / sqrt(fan_in)`); the normalization stays.
fn initialize(vs: &nn::VarStore, seed: u64) {
    let vars = vs.variables();
    // Layer norms keep libtorch's ones and zeros; linear layers are drawn.
    let mut names: Vec<&String> = vars.keys().filter(|n| !n.starts_with("norm_") && !n.contains("norm.") && !n.starts_with("out_norm")).collect();
    names.sort();
    let mut g = SplitMix64::new(seed);
    tch::no_grad(|| {
        for name in names {
            let t = &vars[name];
            let weight = name.strip_suffix(".bias").map_or(name.clone(), |stem| format!("{stem}.weight"));
            let fan_in = vars.get(&weight).map_or(1, |w| w.size().get(1).copied().unwrap_or(1)).max(1);
            let bound = 1.0 / (fan_in as f64).sqrt();
            let values: Vec<f32> = (0..t.numel()).map(|_| ((g.next_f64() * 2.0 - 1.0) * bound) as f32).collect();
            t.shallow_clone().copy_(&Tensor::from_slice(&values).reshape(t.size()).to_device(t.device()));
        }
    });
}

fn name_hash(s: &str) -> u64 {
    s.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3))
}

fn terr(e: tch::TchError) -> LearnError {
    let text = e.to_string();
    let cut = text.find("\nException raised from").or_else(|| text.find("\nframe #")).unwrap_or(text.len());
    LearnError::new(format!("libtorch: {}", text[..cut].trim_end()))
}

/// One observation's normalization: positions of `pose/` and `start/`
/// fields made relative to the gripper's, then every value standardized
/// over the training frames. Returns `(W, b)` with `y = W x + b`.
fn normalization(data: &BehaviorData, train: &[usize]) -> (Vec<f32>, Vec<f32>) {
    let d = data.obs_size;
    let mut r = vec![0.0f32; d * d];
    for i in 0..d {
        r[i * d + i] = 1.0;
    }
    let offsets: Vec<usize> = data.fields.iter().scan(0, |o, (_, k)| Some(std::mem::replace(o, *o + k))).collect();
    let gripper = data.fields.iter().zip(&offsets).find(|((n, k), _)| n == crate::data::GRIPPER && *k >= 3).map(|(_, &at)| at);
    for ((name, n), &at) in data.fields.iter().zip(&offsets) {
        if let (Some(g), true) = (gripper, (name.starts_with("pose/") || name.starts_with("start/")) && *n >= 3) {
            for j in 0..3 {
                r[(at + j) * d + g + j] = -1.0;
            }
        }
    }
    let (mut sum, mut sq, mut count) = (vec![0.0f64; d], vec![0.0f64; d], 0usize);
    for &s in train {
        let seg = &data.segments[s];
        for f in seg.start..=seg.end {
            let x = seg.obs_at(f, d);
            for i in 0..d {
                let y: f64 = (0..d).map(|j| r[i * d + j] as f64 * x[j] as f64).sum();
                sum[i] += y;
                sq[i] += y * y;
            }
            count += 1;
        }
    }
    let n = count.max(1) as f64;
    let mut w = r.clone();
    let mut b = vec![0.0f32; d];
    for i in 0..d {
        let mean = sum[i] / n;
        let std = (sq[i] / n - mean * mean).max(0.0).sqrt().max(1e-3);
        for j in 0..d {
            w[i * d + j] = (r[i * d + j] as f64 / std) as f32;
        }
        b[i] = (-mean / std) as f32;
    }
    (w, b)
}

/// `action_scale`, `action_offset` mapping `[-1, 1]` onto the training
/// actions' range (no-ops included), and the actions' mean.
fn action_range(data: &BehaviorData, train: &[usize], held: [bool; COMMAND_SIZE]) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
    let mut lo = [f32::INFINITY; COMMAND_SIZE];
    let mut hi = [f32::NEG_INFINITY; COMMAND_SIZE];
    let mut sum = [0.0f64; COMMAND_SIZE];
    let mut n = 0usize;
    for &s in train {
        let seg = &data.segments[s];
        for a in seg.actions.chunks(COMMAND_SIZE) {
            for j in 0..COMMAND_SIZE {
                lo[j] = lo[j].min(a[j]);
                hi[j] = hi[j].max(a[j]);
                sum[j] += a[j] as f64;
            }
            n += 1;
        }
    }
    for j in 0..COMMAND_SIZE {
        if !held[j] {
            lo[j] = lo[j].min(0.0);
            hi[j] = hi[j].max(0.0);
        }
        if !lo[j].is_finite() {
            (lo[j], hi[j]) = (0.0, 0.0);
        }
    }
    let scale = (0..COMMAND_SIZE).map(|j| ((hi[j] - lo[j]) / 2.0).max(1e-4)).collect();
    let offset = (0..COMMAND_SIZE).map(|j| (hi[j] + lo[j]) / 2.0).collect();
    let mean = sum.iter().map(|s| (s / n.max(1) as f64) as f32).collect();
    (scale, offset, mean)
}

/// The moving average `ema <- d ema + (1 - d) w` of every variable.
fn ema_update(ema: &nn::VarStore, vs: &nn::VarStore, d: f64) {
    let live = vs.variables();
    tch::no_grad(|| {
        for (name, mut e) in ema.variables() {
            if let Some(w) = live.get(&name) {
                let next = &e * d + w * (1.0 - d);
                e.copy_(&next);
            }
        }
    });
}

/// What training one behavior gives.
struct Outcome {
    entry: PolicyEntry,
    report: BehaviorReport,
}

struct Trainer<'a> {
    cfg: &'a TrainConfig,
    device: Device,
    alpha_bar: Vec<f64>,
    out: &'a Path,
}

impl Trainer<'_> {
    fn spec(&self, scale: Vec<f32>, offset: Vec<f32>) -> DiffusionSpec {
        DiffusionSpec {
            history: self.cfg.window.history,
            chunk: self.cfg.window.chunk,
            execute: self.cfg.execute.clamp(1, self.cfg.window.chunk),
            train_steps: self.cfg.train_steps,
            sampling_steps: self.cfg.sampling_steps.clamp(1, self.cfg.train_steps),
            schedule: ScheduleKind::Cosine,
            prediction: self.cfg.prediction,
            action_scale: scale,
            action_offset: offset,
        }
    }

    fn tensor(&self, v: &[f32], dims: &[i64]) -> Tensor {
        Tensor::from_slice(v).reshape(dims).to_device(self.device)
    }

    fn train(&self, data: &BehaviorData, train: Vec<usize>, test: Vec<usize>, events: &Events) -> Result<Outcome, LearnError> {
        let cfg = self.cfg;
        let t0 = Instant::now();
        let seed = cfg.seed ^ name_hash(&data.behavior);
        let mut rng = SplitMix64::new(seed);
        let mut noise_gen = Gaussian::new(seed ^ 0x006e_6f69_7365);
        let shapes = Shapes { history: cfg.window.history as i64, obs: data.obs_size as i64, chunk: cfg.window.chunk as i64, action: COMMAND_SIZE as i64 };
        let (w, b) = normalization(data, &train);
        let (scale, offset, mean) = action_range(data, &train, cfg.window.held);
        let spec = self.spec(scale.clone(), offset.clone());
        let norm = (self.tensor(&w, &[shapes.obs, shapes.obs]), self.tensor(&b, &[shapes.obs]));
        let vs = nn::VarStore::new(self.device);
        let net = Denoiser::new(&vs.root(), shapes, cfg.net, (&norm.0, &norm.1));
        initialize(&vs, seed ^ 0x7765_6967_6874);
        let mut ema_vs = nn::VarStore::new(self.device);
        let ema_net = Denoiser::new(&ema_vs.root(), shapes, cfg.net, (&norm.0, &norm.1));
        ema_vs.copy(&vs).map_err(terr)?;
        let mut opt = nn::Adam::default().build(&vs, cfg.learning_rate).map_err(terr)?;
        let sampler = Sampler::new(data, train.clone(), cfg.window, cfg.chaining);
        let per_epoch = steps_per_epoch(&sampler, cfg.batch);
        let total = per_epoch * cfg.epochs as u64;
        let scale_t = self.tensor(&scale.repeat(cfg.window.chunk), &[1, shapes.actions()]);
        let offset_t = self.tensor(&offset.repeat(cfg.window.chunk), &[1, shapes.actions()]);
        let mut losses = Vec::new();
        let mut step = 0u64;
        let mut noise = vec![0.0f32; cfg.batch * shapes.actions() as usize];
        for _ in 0..cfg.epochs {
            let mut sum = 0.0;
            for _ in 0..per_epoch {
                let lr = cfg.learning_rate * (0.1 + 0.9 * 0.5 * (1.0 + (std::f64::consts::PI * step as f64 / total as f64).cos()));
                opt.set_lr(lr);
                let batch: Batch = sampler.batch(cfg.batch, &mut rng);
                let n = batch.size as i64;
                let obs = self.tensor(&batch.obs, &[n, shapes.obs_in()]);
                let x0 = (self.tensor(&batch.actions, &[n, shapes.actions()]) - &offset_t) / &scale_t;
                let done = self.tensor(&batch.done, &[n, shapes.chunk]);
                // Timesteps and noise from the seeded generator.
                let ts: Vec<usize> = (0..n).map(|_| rng.below(cfg.train_steps)).collect();
                let signal: Vec<f32> = ts.iter().map(|&t| self.alpha_bar[t].sqrt() as f32).collect();
                let rest: Vec<f32> = ts.iter().map(|&t| (1.0 - self.alpha_bar[t]).sqrt() as f32).collect();
                let tf: Vec<f32> = ts.iter().map(|&t| t as f32).collect();
                noise_gen.fill(&mut noise);
                let eps_true = self.tensor(&noise, &[n, shapes.actions()]);
                let xt = &x0 * self.tensor(&signal, &[n, 1]) + &eps_true * self.tensor(&rest, &[n, 1]);
                let (pred, logits) = net.parts(&obs, &xt, &self.tensor(&tf, &[n]));
                let target = match cfg.prediction {
                    Prediction::Epsilon => &eps_true,
                    Prediction::Sample => &x0,
                };
                let loss = pred.mse_loss(target, tch::Reduction::Mean)
                    + logits.binary_cross_entropy_with_logits::<Tensor>(&done, None, None, tch::Reduction::Mean) * cfg.done_weight;
                opt.backward_step_clip_norm(&loss, 1.0);
                step += 1;
                ema_update(&ema_vs, &vs, cfg.ema.min((1.0 + step as f64) / (10.0 + step as f64)));
                sum += loss.double_value(&[]);
                events.advance(1);
            }
            losses.push(sum / per_epoch as f64);
        }
        let fit = self.evaluate(data, &train, &ema_net, &spec, &mean, &mut rng)?;
        let held = if test.is_empty() { None } else { Some(self.evaluate(data, &test, &ema_net, &spec, &mean, &mut rng)?) };
        let last = losses.last().copied().unwrap_or(0.0);
        let summary = match &held {
            Some(h) => format!(
                "{}: loss {last:.4}, action MSE {:.4} on training demos, {:.4} held out (constant action {:.4}), done {:.1}%",
                data.behavior,
                fit.mse,
                h.mse,
                h.constant_mse,
                100.0 * h.done_accuracy
            ),
            None => format!(
                "{}: loss {last:.4}, action MSE {:.4} on training demos (constant action {:.4}), no held-out demo",
                data.behavior, fit.mse, fit.constant_mse
            ),
        };
        events.note(summary);
        let model = format!("policies/{}.pt", data.behavior);
        ema_vs.set_device(Device::Cpu);
        // Traced weights are constants of the module: they must not require gradients.
        ema_vs.freeze();
        self.export(&ema_net, shapes, &self.out.join(&model), &mut rng)?;
        let frames = |idx: &[usize]| idx.iter().map(|&s| (data.segments[s].end - data.segments[s].start + 1) as usize).sum();
        let report = BehaviorReport {
            behavior: data.behavior.clone(),
            inputs: data.fields.iter().map(|(f, _)| f.clone()).collect(),
            segments: Counts { train: train.len(), held_out: test.len() },
            frames: Counts { train: frames(&train), held_out: frames(&test) },
            steps: total,
            loss: losses,
            fit,
            held_out: held,
            seconds: t0.elapsed().as_secs_f64(),
            model: model.clone(),
        };
        Ok(Outcome { entry: PolicyEntry { behavior: data.behavior.clone(), model, inputs: data.fields.clone(), spec, done_threshold: 0.5 }, report })
    }

    /// The first `execute` actions the runtime's sampler draws at held-out
    /// frames (with the real history before them) against the demos'.
    fn evaluate(
        &self,
        data: &BehaviorData,
        test: &[usize],
        net: &Denoiser,
        spec: &DiffusionSpec,
        mean: &[f32],
        rng: &mut SplitMix64,
    ) -> Result<ActionError, LearnError> {
        let cfg = self.cfg;
        let sampler = Sampler::new(data, test.to_vec(), cfg.window, cfg.chaining);
        let all = sampler.frames();
        let stride = all.len().div_ceil(cfg.eval_frames.max(1)).max(1);
        let d = data.obs_size;
        let size = spec.input_size(d) as i64;
        let device = self.device;
        let mut denoise = |x: &[f32]| -> Result<Vec<f32>, bladec_runtime::RuntimeError> {
            let y = tch::no_grad(|| net.forward_flat(&Tensor::from_slice(x).reshape([1, size]).to_device(device)));
            Vec::<f32>::try_from(y.to_device(Device::Cpu).flatten(0, -1)).map_err(|e| bladec_runtime::RuntimeError::Artifact(e.to_string()))
        };
        let (mut sq, mut sq_const, mut values, mut done_ok, mut done_n) = (0.0f64, 0.0f64, 0usize, 0usize, 0usize);
        let mut mae = [0.0f64; COMMAND_SIZE];
        let mut frames = 0;
        for &(s, f) in all.iter().step_by(stride) {
            let seg: &SegmentData = &data.segments[s];
            let hist: Vec<Vec<f32>> = (0..spec.history as u32).rev().map(|k| seg.obs_at(f.saturating_sub(k).max(seg.first), d).to_vec()).collect();
            let (before, now) = hist.split_at(hist.len() - 1);
            let mut runner = DiffusionRunner::new(spec.clone(), rng.next_u64(), before.to_vec());
            let last = seg.action_at(seg.end - 1).to_vec();
            for k in 0..spec.execute as u32 {
                let step = runner.step(now[0].clone(), &mut denoise).map_err(|e| LearnError::new(e.to_string()))?;
                let (target, is_done): (Vec<f32>, bool) = if f + k < seg.end {
                    (seg.action_at(f + k).to_vec(), false)
                } else if cfg.chaining.end_padding {
                    (last.iter().zip(cfg.window.held).map(|(&v, h)| if h { v } else { 0.0 }).collect(), true)
                } else {
                    (last.clone(), false)
                };
                for j in 0..COMMAND_SIZE {
                    let e = ((step.command[j] - target[j]) / spec.action_scale[j]) as f64;
                    let c = ((mean[j] - target[j]) / spec.action_scale[j]) as f64;
                    sq += e * e;
                    sq_const += c * c;
                    mae[j] += (step.command[j] - target[j]).abs() as f64;
                    values += 1;
                }
                done_ok += usize::from((step.done >= 0.5) == is_done);
                done_n += 1;
            }
            frames += 1;
        }
        let n = values.max(1) as f64;
        let steps = (values / COMMAND_SIZE).max(1) as f64;
        Ok(ActionError {
            frames,
            mse: sq / n,
            constant_mse: sq_const / n,
            mae: mae.iter().map(|m| m / steps).collect(),
            done_accuracy: done_ok as f64 / done_n.max(1) as f64,
        })
    }

    /// Traces the network's exported forward and saves it, then loads the
    /// file back and checks it computes what the network does.
    fn export(&self, net: &Denoiser, shapes: Shapes, path: &Path, rng: &mut SplitMix64) -> Result<(), LearnError> {
        let mut values = vec![0.0f32; shapes.input() as usize];
        Gaussian::new(rng.next_u64()).fill(&mut values);
        let example = Tensor::from_slice(&values).reshape([1, shapes.input()]);
        let module = CModule::create_by_tracing("DiffusionPolicy", "forward", &[example.shallow_clone()], &mut |xs: &[Tensor]| vec![net.forward_flat(&xs[0])])
            .map_err(terr)?;
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| LearnError::at(dir, None, format!("cannot create the folder: {e}")))?;
        }
        let tmp = bladec_learn::files::staging(path);
        module.save(&tmp).map_err(terr)?;
        let back = CModule::load(&tmp).map_err(terr)?;
        let (a, b) = tch::no_grad(|| (net.forward_flat(&example), back.forward_ts(&[example.shallow_clone()])));
        let b = b.map_err(terr)?;
        let diff = (a - b).abs().max().double_value(&[]);
        if diff.is_nan() || diff > 1e-4 {
            let _ = std::fs::remove_file(&tmp);
            return Err(LearnError::at(path, None, format!("the saved TorchScript model computes something else (max difference {diff})")));
        }
        bladec_learn::files::commit(&tmp, path)
    }
}

/// Steps per epoch: every sample frame once, in batches.
fn steps_per_epoch(sampler: &Sampler, batch: usize) -> u64 {
    sampler.len().div_ceil(batch as u64).max(1)
}

/// What workers tell the thread that reports progress.
enum Event {
    Advance(u64),
    Note(String),
}

/// A worker's end of the progress channel.
struct Events(std::sync::mpsc::Sender<Event>);

impl Events {
    fn advance(&self, n: u64) {
        let _ = self.0.send(Event::Advance(n));
    }

    fn note(&self, line: String) {
        let _ = self.0.send(Event::Note(line));
    }
}

/// One behavior to train: its data and its training and held-out segments.
struct Job<'d> {
    data: &'d BehaviorData,
    train: Vec<usize>,
    test: Vec<usize>,
}

/// Trains a policy for every behavior of `demos` with segments (or those
/// `cfg.behaviors` names) and writes `out/policies/*.pt`, `out/artifacts.toml`
/// and `out/report.json`.
pub fn train_policies(
    ix: &DomainIndex,
    domain: &str,
    demos: &[Demo],
    out: &Path,
    cfg: &TrainConfig,
    progress: &mut dyn Progress,
) -> Result<Report, LearnError> {
    let t0 = Instant::now();
    if cfg.epochs == 0 || cfg.batch == 0 {
        return Err(LearnError::new("epochs and batch size must be at least 1"));
    }
    // libtorch threads: `cfg.threads` per job, set after the device (which sets one).
    let (device, _) = bladec_learn::device::select(cfg.device);
    let device_name = if device == Device::Cpu { "cpu".to_string() } else { "cuda:0".to_string() };
    tch::set_num_threads(cfg.threads.max(1) as i32);
    let (mut data, mut skipped) = behavior_data(ix, demos, cfg.window.before)?;
    if !cfg.behaviors.is_empty() {
        let unknown: Vec<&String> = cfg.behaviors.iter().filter(|b| !data.iter().any(|d| &d.behavior == *b)).collect();
        if let Some(b) = unknown.first() {
            let known: Vec<&str> = data.iter().map(|d| d.behavior.as_str()).collect();
            return Err(LearnError::new(format!("no demo segment of behavior `{b}`")).help(format!("the demos have segments of: {}", known.join(", "))));
        }
        data.retain(|d| cfg.behaviors.contains(&d.behavior));
    }
    if data.is_empty() {
        return Err(
            LearnError::new("the demos have no segment a policy could be trained on").help("re-segmentation by :body needs the demos' primitive streams")
        );
    }
    let ids: Vec<&str> = demos.iter().map(|d| d.id.as_str()).collect();
    let held: BTreeSet<&str> = bladec_learn::split::by_id(&ids, cfg.seed, cfg.held_out).1.into_iter().map(|i| ids[i]).collect();
    std::fs::create_dir_all(out).map_err(|e| LearnError::at(out, None, format!("cannot create the output folder: {e}")))?;
    let mut jobs = Vec::new();
    for d in &data {
        let (test, train): (Vec<usize>, Vec<usize>) = (0..d.segments.len()).partition(|&s| held.contains(d.segments[s].demo.as_str()));
        if train.is_empty() {
            skipped.push(crate::data::Skipped {
                demo: String::new(),
                segment: 0,
                behavior: d.behavior.clone(),
                reason: format!("all {} segments are in held-out demos", test.len()),
            });
            continue;
        }
        jobs.push(Job { data: d, train, test });
    }
    let total: u64 =
        jobs.iter().map(|j| steps_per_epoch(&Sampler::new(j.data, j.train.clone(), cfg.window, cfg.chaining), cfg.batch) * cfg.epochs as u64).sum();
    let workers = match cfg.jobs {
        0 if device == Device::Cpu => std::thread::available_parallelism().map_or(1, |n| n.get()),
        0 => 1,
        n => n,
    }
    .min(jobs.len())
    .max(1);
    progress.begin(&format!("{} policies", jobs.len()), total);
    let trainer = Trainer { cfg, device, alpha_bar: alpha_bars(ScheduleKind::Cosine, cfg.train_steps), out };
    let queue = std::sync::Mutex::new((0..jobs.len()).collect::<std::collections::VecDeque<usize>>());
    let failed = std::sync::atomic::AtomicBool::new(false);
    let (tx, rx) = std::sync::mpsc::channel();
    let mut results: Vec<Option<Result<Outcome, LearnError>>> = (0..jobs.len()).map(|_| None).collect();
    std::thread::scope(|scope| {
        let handles: Vec<_> = (0..workers)
            .map(|_| {
                let (events, queue, failed, trainer, jobs) = (Events(tx.clone()), &queue, &failed, &trainer, &jobs);
                scope.spawn(move || {
                    let mut done = Vec::new();
                    loop {
                        if failed.load(std::sync::atomic::Ordering::Relaxed) {
                            break;
                        }
                        let Some(i) = queue.lock().ok().and_then(|mut q| q.pop_front()) else { break };
                        let j: &Job = &jobs[i];
                        let r = trainer.train(j.data, j.train.clone(), j.test.clone(), &events);
                        if r.is_err() {
                            failed.store(true, std::sync::atomic::Ordering::Relaxed);
                        }
                        done.push((i, r));
                    }
                    done
                })
            })
            .collect();
        drop(tx);
        for e in rx {
            match e {
                Event::Advance(n) => progress.advance(n),
                Event::Note(line) => progress.note(&line),
            }
        }
        for h in handles {
            match h.join() {
                Ok(done) => {
                    for (i, r) in done {
                        results[i] = Some(r);
                    }
                }
                Err(_) => failed.store(true, std::sync::atomic::Ordering::Relaxed),
            }
        }
    });
    let mut entries = Vec::new();
    let mut reports = Vec::new();
    for r in results {
        match r {
            Some(Ok(o)) => {
                entries.push(o.entry);
                reports.push(o.report);
            }
            Some(Err(e)) => {
                progress.end("failed");
                return Err(e);
            }
            None => {
                progress.end("failed");
                return Err(LearnError::new("a training job stopped without a result (it panicked)"));
            }
        }
    }
    progress.end(&format!("{} policies trained", entries.len()));
    let demo_counts = Counts { train: ids.len() - held.len(), held_out: held.len() };
    let report = Report {
        domain: domain.to_string(),
        demos: demo_counts,
        seed: cfg.seed,
        epochs: cfg.epochs,
        device: format!("{device_name} ({workers} jobs x {} thread)", cfg.threads.max(1)),
        chaining: cfg.chaining,
        window: cfg.window,
        train_steps: cfg.train_steps,
        sampling_steps: cfg.sampling_steps,
        prediction: cfg.prediction.name().to_string(),
        execute: cfg.execute,
        commands: demos.first().map_or(crate::data::CommandSource::Logged, |d| d.command_source),
        behaviors: reports,
        skipped,
        seconds: t0.elapsed().as_secs_f64(),
    };
    let header = format!(
        "Diffusion policies for domain `{domain}`, trained by `bladec train policies` (seed {}, {} epochs, {} training demos).",
        cfg.seed, cfg.epochs, report.demos.train
    );
    let json = serde_json::to_string_pretty(&report).map_err(|e| LearnError::new(e.to_string()))?;
    write_atomic(&out.join("report.json"), format!("{json}\n").as_bytes())?;
    write_atomic(&out.join("artifacts.toml"), manifest_text(&header, &entries).as_bytes())?;
    Ok(report)
}
