//! Diffusion policies at run time (the paper's policy appendix, after Chi et
//! al.'s Diffusion Policy): a learned denoiser predicts the noise in a
//! chunk of future actions given a short history of observations, and the
//! runtime turns seeded Gaussian noise into actions with DDIM, then runs
//! the first actions of the chunk before sampling again.
//!
//! The denoiser is an ordinary model (`bindings::Model`): one flat input,
//! `[observation history | noisy action chunk | timestep]`, one flat output,
//! `[chunk, command_size + 1]`: per chunk step the predicted noise of each
//! action value (or the clean value, `prediction = "sample"`) and the probability that the behavior is done at that step
//! (a function of the observations only). Actions live in `[-1, 1]` inside
//! the model; `action_scale` and `action_offset` map them to commands. The
//! noise schedule is named in the manifest and computed here, so a denoiser
//! trained anywhere runs the same way, and the sampling steps are the
//! runtime's choice (any number up to the training steps).
//!
//! One schedule definition serves training (`bladec train policies`) and
//! sampling, so the two cannot drift apart.

use crate::RuntimeError;
use bladec_planner::rng::SplitMix64;
use std::collections::VecDeque;

/// The noise schedules a diffusion policy may name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ScheduleKind {
    /// Nichol and Dhariwal's cosine schedule (diffusers' `squaredcos_cap_v2`).
    Cosine,
}

impl ScheduleKind {
    pub fn parse(name: &str) -> Option<ScheduleKind> {
        match name {
            "cosine" => Some(ScheduleKind::Cosine),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            ScheduleKind::Cosine => "cosine",
        }
    }
}

/// What the denoiser's action outputs are.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Prediction {
    /// The noise in the noisy chunk (Ho et al.'s epsilon prediction).
    Epsilon,
    /// The clean chunk itself (sample prediction): on low-dimensional
    /// actions it is right in the mean from the noisiest timesteps on, so a
    /// small denoiser samples good chunks after far fewer training steps.
    Sample,
}

impl Prediction {
    pub fn parse(name: &str) -> Option<Prediction> {
        match name {
            "epsilon" => Some(Prediction::Epsilon),
            "sample" => Some(Prediction::Sample),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Prediction::Epsilon => "epsilon",
            Prediction::Sample => "sample",
        }
    }
}

/// The cumulative signal fractions `alpha_bar[t]` of a schedule with
/// `steps` training timesteps (`t = 0` is the least noisy).
pub fn alpha_bars(kind: ScheduleKind, steps: usize) -> Vec<f64> {
    match kind {
        ScheduleKind::Cosine => {
            let f = |t: f64| (((t / steps as f64) + 0.008) / 1.008 * std::f64::consts::FRAC_PI_2).cos().powi(2);
            let mut out = Vec::with_capacity(steps);
            let mut prod = 1.0;
            for i in 0..steps {
                let beta = (1.0 - f(i as f64 + 1.0) / f(i as f64)).min(0.999);
                prod *= 1.0 - beta;
                out.push(prod);
            }
            out
        }
    }
}

/// The timesteps DDIM visits when sampling in `k` of `n` training steps:
/// evenly spaced from the noisiest, `n - 1` (where the pure noise the
/// sampler starts from belongs), down (the last update goes to the clean
/// chunk).
pub fn sampling_timesteps(n: usize, k: usize) -> Vec<usize> {
    let (n, k) = (n.max(1), k.clamp(1, n.max(1)));
    (0..k).map(|i| n - 1 - i * n / k).collect()
}

/// Everything about a diffusion policy that is not its weights.
#[derive(Clone, Debug, PartialEq)]
pub struct DiffusionSpec {
    /// Observations the denoiser sees: the current one and `history - 1` before it.
    pub history: usize,
    /// Actions per predicted chunk.
    pub chunk: usize,
    /// Actions of a chunk run before sampling the next one.
    pub execute: usize,
    pub train_steps: usize,
    pub sampling_steps: usize,
    pub schedule: ScheduleKind,
    /// What the denoiser predicts (the manifest's `prediction`, default epsilon).
    pub prediction: Prediction,
    /// Command = `action_offset + action_scale * a` for `a` in `[-1, 1]`.
    pub action_scale: Vec<f32>,
    pub action_offset: Vec<f32>,
}

impl DiffusionSpec {
    pub fn command_size(&self) -> usize {
        self.action_scale.len()
    }

    /// The denoiser's input size for observations of `obs_size` values.
    pub fn input_size(&self, obs_size: usize) -> usize {
        self.history * obs_size + self.chunk * self.command_size() + 1
    }

    /// The denoiser's output size.
    pub fn output_size(&self) -> usize {
        self.chunk * (self.command_size() + 1)
    }
}

/// Standard normal samples from the one seeded generator (Box-Muller).
#[derive(Clone, Debug)]
pub struct Gaussian {
    rng: SplitMix64,
    spare: Option<f64>,
}

impl Gaussian {
    pub fn new(seed: u64) -> Self {
        Gaussian { rng: SplitMix64::new(seed), spare: None }
    }

    pub fn sample(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        // 1 - u is in (0, 1], so the logarithm is finite.
        let u = 1.0 - self.rng.next_f64();
        let v = self.rng.next_f64();
        let r = (-2.0 * u.ln()).sqrt();
        let (s, c) = (2.0 * std::f64::consts::PI * v).sin_cos();
        self.spare = Some(r * s);
        r * c
    }

    pub fn fill(&mut self, out: &mut [f32]) {
        for x in out {
            *x = self.sample() as f32;
        }
    }
}

/// One DDIM update (deterministic, eta = 0) of `x` at signal fraction `ab`
/// to `ab_prev`, given the denoiser's output (the noise or the clean chunk,
/// as `prediction` says); the clean chunk is clipped to `[-1, 1]`, the
/// range actions are trained in, and the noise is the one that clean chunk
/// implies.
pub fn ddim_step(x: &mut [f32], out: &[f32], ab: f64, ab_prev: f64, prediction: Prediction) {
    let (sa, sn) = (ab.sqrt(), (1.0 - ab).sqrt().max(1e-12));
    let (pa, pn) = (ab_prev.sqrt(), (1.0 - ab_prev).sqrt());
    for (xi, &o) in x.iter_mut().zip(out) {
        let xt = *xi as f64;
        let x0 = match prediction {
            Prediction::Epsilon => (xt - sn * o as f64) / sa,
            Prediction::Sample => o as f64,
        }
        .clamp(-1.0, 1.0);
        let eps = (xt - sa * x0) / sn;
        *xi = (pa * x0 + pn * eps) as f32;
    }
}

/// One denoiser call: the flat input (history, noisy chunk, timestep) to
/// the flat output (per chunk step the predicted noise and the done probability).
pub type Denoise<'a> = dyn FnMut(&[f32]) -> Result<Vec<f32>, RuntimeError> + 'a;

/// The state of one running diffusion policy: its observation history and
/// the actions still queued from the last sampled chunk.
#[derive(Debug)]
pub struct DiffusionRunner {
    spec: DiffusionSpec,
    alpha_bar: Vec<f64>,
    timesteps: Vec<usize>,
    noise: Gaussian,
    history: VecDeque<Vec<f32>>,
    /// (command, done probability) still to run.
    queue: VecDeque<(Vec<f32>, f32)>,
}

/// What a diffusion policy does at one step.
#[derive(Clone, Debug, PartialEq)]
pub struct DiffusionStep {
    pub command: Vec<f32>,
    /// The probability that the behavior is done after this command.
    pub done: f32,
}

impl DiffusionRunner {
    /// A runner seeded with `seed`; `before` are observation vectors seen
    /// just before the behavior started (oldest first), which fill the
    /// history the paper's policies are trained to take from before the
    /// skill (missing ones repeat the first observation).
    pub fn new(spec: DiffusionSpec, seed: u64, before: Vec<Vec<f32>>) -> Self {
        let alpha_bar = alpha_bars(spec.schedule, spec.train_steps);
        let timesteps = sampling_timesteps(spec.train_steps, spec.sampling_steps);
        let keep = spec.history.saturating_sub(1);
        let mut history: VecDeque<Vec<f32>> = before.into_iter().collect();
        while history.len() > keep {
            history.pop_front();
        }
        DiffusionRunner { spec, alpha_bar, timesteps, noise: Gaussian::new(seed), history, queue: VecDeque::new() }
    }

    pub fn spec(&self) -> &DiffusionSpec {
        &self.spec
    }

    /// The next command for observation `obs` (the policy's inputs, flat),
    /// sampling a new chunk through `denoise` when the last one is used up.
    pub fn step(&mut self, obs: Vec<f32>, denoise: &mut Denoise<'_>) -> Result<DiffusionStep, RuntimeError> {
        let h = self.spec.history;
        if let Some(first) = self.history.front().map(|o| o.len()) {
            if first != obs.len() {
                return Err(RuntimeError::Invalid(format!("observation of {} values after {first}", obs.len())));
            }
        }
        self.history.push_back(obs);
        while self.history.len() > h {
            self.history.pop_front();
        }
        if self.queue.is_empty() {
            self.sample(denoise)?;
        }
        let (command, done) = self.queue.pop_front().ok_or_else(|| RuntimeError::State("a diffusion policy sampled no actions".into()))?;
        Ok(DiffusionStep { command, done })
    }

    fn sample(&mut self, denoise: &mut Denoise<'_>) -> Result<(), RuntimeError> {
        let s = &self.spec;
        let a = s.command_size();
        let n = s.chunk * a;
        // The history, oldest first; too short at the start: repeat the oldest.
        let mut input = Vec::new();
        let oldest = self.history.front().cloned().unwrap_or_default();
        for _ in self.history.len()..s.history {
            input.extend_from_slice(&oldest);
        }
        for o in &self.history {
            input.extend_from_slice(o);
        }
        let obs_len = input.len();
        input.resize(obs_len + n + 1, 0.0);
        let mut x = vec![0.0f32; n];
        self.noise.fill(&mut x);
        let mut done = Vec::new();
        for (i, &t) in self.timesteps.iter().enumerate() {
            input[obs_len..obs_len + n].copy_from_slice(&x);
            input[obs_len + n] = t as f32;
            let y = denoise(&input)?;
            if y.len() != s.output_size() {
                return Err(RuntimeError::Artifact(format!(
                    "the denoiser returned {} values; a chunk of {} steps of {a} action values and a done probability is {}",
                    y.len(),
                    s.chunk,
                    s.output_size()
                )));
            }
            if let Some(bad) = y.iter().find(|v| !v.is_finite()) {
                return Err(RuntimeError::Artifact(format!("the denoiser returned {bad}; its outputs must be finite")));
            }
            let eps: Vec<f32> = y.chunks(a + 1).flat_map(|row| row[..a].iter().copied()).collect();
            if i == 0 {
                done = y.chunks(a + 1).map(|row| row[a]).collect();
            }
            let ab = self.alpha_bar[t];
            let ab_prev = self.timesteps.get(i + 1).map_or(1.0, |&p| self.alpha_bar[p]);
            ddim_step(&mut x, &eps, ab, ab_prev, s.prediction);
        }
        for k in 0..s.execute.min(s.chunk) {
            let command = (0..a).map(|j| s.action_offset[j] + s.action_scale[j] * x[k * a + j].clamp(-1.0, 1.0)).collect();
            self.queue.push_back((command, done[k]));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cosine_schedule_goes_from_signal_to_noise() {
        let ab = alpha_bars(ScheduleKind::Cosine, 100);
        assert_eq!(ab.len(), 100);
        assert!(ab[0] > 0.99 && ab[0] < 1.0, "{}", ab[0]);
        assert!(ab[99] < 1e-3, "{}", ab[99]);
        assert!(ab.windows(2).all(|w| w[1] < w[0]));
    }

    #[test]
    fn ddim_visits_evenly_spaced_timesteps_down_to_zero() {
        assert_eq!(sampling_timesteps(100, 10), vec![99, 89, 79, 69, 59, 49, 39, 29, 19, 9]);
        assert_eq!(sampling_timesteps(100, 1), vec![99]);
        assert_eq!(sampling_timesteps(10, 50), (0..10).rev().collect::<Vec<_>>());
    }

    #[test]
    fn gaussian_samples_are_seeded_and_standard() {
        let mut g = Gaussian::new(3);
        let xs: Vec<f64> = (0..20_000).map(|_| g.sample()).collect();
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / xs.len() as f64;
        assert!(mean.abs() < 0.03 && (var - 1.0).abs() < 0.05, "{mean} {var}");
        let mut h = Gaussian::new(3);
        assert_eq!(xs[..5], (0..5).map(|_| h.sample()).collect::<Vec<_>>()[..]);
    }

    fn spec() -> DiffusionSpec {
        DiffusionSpec {
            history: 2,
            chunk: 4,
            execute: 2,
            train_steps: 50,
            sampling_steps: 5,
            schedule: ScheduleKind::Cosine,
            prediction: Prediction::Epsilon,
            action_scale: vec![2.0, 0.5],
            action_offset: vec![1.0, 0.0],
        }
    }

    /// The exact noise predictor of a data distribution concentrated on
    /// one chunk `c`: eps = (x - sqrt(ab) c) / sqrt(1 - ab).
    fn oracle(c: Vec<f32>, done_at: usize) -> impl FnMut(&[f32]) -> Result<Vec<f32>, RuntimeError> {
        let ab = alpha_bars(ScheduleKind::Cosine, 50);
        move |input: &[f32]| {
            let n = c.len();
            let obs_len = input.len() - n - 1;
            let t = input[obs_len + n] as usize;
            let x = &input[obs_len..obs_len + n];
            let (sa, sn) = (ab[t].sqrt() as f32, (1.0 - ab[t]).sqrt() as f32);
            let mut out = Vec::new();
            for k in 0..4 {
                for j in 0..2 {
                    out.push((x[k * 2 + j] - sa * c[k * 2 + j]) / sn);
                }
                out.push(if k >= done_at { 1.0 } else { 0.0 });
            }
            Ok(out)
        }
    }

    #[test]
    fn ddim_recovers_the_chunk_an_exact_denoiser_describes_and_runs_it_in_order() {
        let chunk = vec![0.5, -0.5, 0.25, 1.0, -1.0, 0.0, 0.0, 0.0];
        let mut denoise = oracle(chunk.clone(), 1);
        let calls = std::cell::Cell::new(0);
        let mut counted = |x: &[f32]| {
            calls.set(calls.get() + 1);
            denoise(x)
        };
        let mut r = DiffusionRunner::new(spec(), 9, vec![]);
        let a = r.step(vec![0.0, 1.0], &mut counted).expect("steps");
        let b = r.step(vec![0.0, 1.0], &mut counted).expect("steps");
        // Command = offset + scale * a.
        assert!((a.command[0] - 2.0).abs() < 1e-3 && (a.command[1] + 0.25).abs() < 1e-3, "{a:?}");
        assert!((b.command[0] - 1.5).abs() < 1e-3 && (b.command[1] - 0.5).abs() < 1e-3, "{b:?}");
        assert_eq!((a.done, b.done), (0.0, 1.0));
        assert_eq!(calls.get(), 5, "one chunk sampled in five DDIM steps, run for `execute` = 2 steps");
        r.step(vec![0.0, 1.0], &mut counted).expect("steps");
        assert_eq!(calls.get(), 10, "the third step samples again");
    }

    #[test]
    fn a_sample_predicting_denoiser_that_knows_the_chunk_gives_it() {
        let chunk = vec![0.5, -0.5, 0.25, 1.0, -1.0, 0.0, 0.0, 0.0];
        let c = chunk.clone();
        let mut denoise = move |_: &[f32]| Ok((0..4).flat_map(|k| [c[2 * k], c[2 * k + 1], 0.0]).collect::<Vec<f32>>());
        let mut r = DiffusionRunner::new(DiffusionSpec { prediction: Prediction::Sample, ..spec() }, 2, vec![]);
        let a = r.step(vec![0.0, 1.0], &mut denoise).expect("steps");
        assert!((a.command[0] - 2.0).abs() < 1e-4 && (a.command[1] + 0.25).abs() < 1e-4, "{a:?}");
        assert_eq!(Prediction::parse("sample"), Some(Prediction::Sample));
        assert_eq!(Prediction::parse(Prediction::Epsilon.name()), Some(Prediction::Epsilon));
    }

    #[test]
    fn history_comes_from_before_the_behavior_and_fills_up_by_repetition() {
        let mut seen = Vec::new();
        let mut record = |x: &[f32]| {
            seen.push(x[..4].to_vec());
            Ok(vec![0.0; 12])
        };
        let mut r = DiffusionRunner::new(spec(), 1, vec![vec![7.0, 7.0], vec![8.0, 8.0]]);
        r.step(vec![9.0, 9.0], &mut record).expect("steps");
        assert_eq!(seen[0], vec![8.0, 8.0, 9.0, 9.0], "the last observation before the behavior, then the current one");
        let mut seen2 = Vec::new();
        let mut record2 = |x: &[f32]| {
            seen2.push(x[..4].to_vec());
            Ok(vec![0.0; 12])
        };
        DiffusionRunner::new(spec(), 1, vec![]).step(vec![9.0, 9.0], &mut record2).expect("steps");
        assert_eq!(seen2[0], vec![9.0, 9.0, 9.0, 9.0], "nothing before: the current observation repeated");
    }

    #[test]
    fn bad_denoiser_outputs_are_errors() {
        let mut short = |_: &[f32]| Ok(vec![0.0; 3]);
        let e = DiffusionRunner::new(spec(), 1, vec![]).step(vec![0.0], &mut short).expect_err("too short");
        assert!(e.to_string().contains("returned 3 values") && e.to_string().contains("is 12"), "{e}");
        let mut nan = |_: &[f32]| Ok(vec![f32::NAN; 12]);
        let e = DiffusionRunner::new(spec(), 1, vec![]).step(vec![0.0], &mut nan).expect_err("nan");
        assert!(e.to_string().contains("NaN") && e.to_string().contains("finite"), "{e}");
    }

    #[test]
    fn the_same_seed_samples_the_same_actions() {
        let run = |seed| {
            // A contraction of the noisy chunk: deterministic given the noise.
            let mut d = |x: &[f32]| Ok((0..4).flat_map(|k| [0.3 * x[4 + 2 * k], 0.3 * x[5 + 2 * k], 0.0]).collect::<Vec<f32>>());
            let mut r = DiffusionRunner::new(spec(), seed, vec![]);
            (0..4).map(|_| r.step(vec![0.1, 0.2], &mut d).expect("steps").command).collect::<Vec<_>>()
        };
        assert_eq!(run(5), run(5));
        assert_ne!(run(5), run(6));
    }
}
