//! The denoiser of a diffusion policy (feature `torch`): a residual MLP over
//! the noisy action chunk whose blocks are modulated (FiLM, as Chi et al.'s
//! U-Net is) by the condition, an embedding of the normalized observation
//! history and of the timestep, predicting the clean chunk (or its noise,
//! as `TrainConfig::prediction` says); beside it a
//! done head over the observations alone, one logit per chunk step.
//!
//! An MLP rather than the 1-D temporal U-Net of Chi et al.: the inputs are a
//! few dozen numbers of object state, not images, and at this size it
//! trains in minutes per behavior on a CPU and samples a chunk in about a
//! millisecond.
//!
//! The observation normalization is part of the network, as fixed weights:
//! object positions are made relative to the gripper's and every value is
//! standardized with the training data's mean and deviation. The exported
//! module therefore takes raw observation fields, as the runtime gathers
//! them, and nothing about the data has to be written beside it.

use tch::nn::{self, Module};
use tch::{Kind, Tensor};

/// Sizes of the network.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct NetConfig {
    pub hidden: i64,
    pub layers: usize,
    pub time_dim: i64,
    pub done_hidden: i64,
}

impl Default for NetConfig {
    fn default() -> Self {
        NetConfig { hidden: 256, layers: 3, time_dim: 32, done_hidden: 128 }
    }
}

/// The shapes a denoiser works on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shapes {
    pub history: i64,
    pub obs: i64,
    pub chunk: i64,
    pub action: i64,
}

impl Shapes {
    pub fn obs_in(&self) -> i64 {
        self.history * self.obs
    }

    pub fn actions(&self) -> i64 {
        self.chunk * self.action
    }

    /// The exported module's input: history, noisy chunk, timestep.
    pub fn input(&self) -> i64 {
        self.obs_in() + self.actions() + 1
    }
}

/// A residual block whose features are modulated by the condition (FiLM:
/// a per-feature scale and shift computed from observations and timestep).
#[derive(Debug)]
struct Block {
    norm: nn::LayerNorm,
    a: nn::Linear,
    film: nn::Linear,
    b: nn::Linear,
}

impl Block {
    fn new(vs: &nn::Path, hidden: i64, cond: i64) -> Block {
        Block {
            norm: nn::layer_norm(vs / "norm", vec![hidden], Default::default()),
            a: nn::linear(vs / "a", hidden, hidden, Default::default()),
            film: nn::linear(vs / "film", cond, 2 * hidden, Default::default()),
            b: nn::linear(vs / "b", hidden, hidden, Default::default()),
        }
    }

    fn forward(&self, h: &Tensor, cond: &Tensor) -> Tensor {
        let ss = self.film.forward(cond).chunk(2, 1);
        let y = self.a.forward(&self.norm.forward(h));
        let y = (y * (ss[0].ones_like() + &ss[0]) + &ss[1]).mish();
        h + self.b.forward(&y)
    }
}

#[derive(Debug)]
pub struct Denoiser {
    pub shapes: Shapes,
    time_dim: i64,
    /// One observation's normalization: `y = x W^T + b` (not trained).
    norm_w: Tensor,
    norm_b: Tensor,
    cond: nn::Linear,
    input: nn::Linear,
    blocks: Vec<Block>,
    out_norm: nn::LayerNorm,
    out: nn::Linear,
    done_in: nn::Linear,
    done_out: nn::Linear,
}

impl Denoiser {
    /// A fresh network under `vs`; `norm` is one observation's
    /// normalization `(W [obs x obs], b [obs])`.
    pub fn new(vs: &nn::Path, shapes: Shapes, cfg: NetConfig, norm: (&Tensor, &Tensor)) -> Denoiser {
        let norm_w = vs.zeros_no_train("norm_w", &[shapes.obs, shapes.obs]);
        let norm_b = vs.zeros_no_train("norm_b", &[shapes.obs]);
        tch::no_grad(|| {
            norm_w.shallow_clone().copy_(norm.0);
            norm_b.shallow_clone().copy_(norm.1);
        });
        let h = cfg.hidden;
        let cond = nn::linear(vs / "cond", shapes.obs_in() + cfg.time_dim, h, Default::default());
        let input = nn::linear(vs / "input", shapes.actions(), h, Default::default());
        let blocks = (0..cfg.layers).map(|i| Block::new(&(vs / format!("block{i}")), h, h)).collect();
        let out_norm = nn::layer_norm(vs / "out_norm", vec![h], Default::default());
        let out = nn::linear(vs / "out", h, shapes.actions(), Default::default());
        let done_in = nn::linear(vs / "done_in", shapes.obs_in(), cfg.done_hidden, Default::default());
        let done_out = nn::linear(vs / "done_out", cfg.done_hidden, shapes.chunk, Default::default());
        Denoiser { shapes, time_dim: cfg.time_dim, norm_w, norm_b, cond, input, blocks, out_norm, out, done_in, done_out }
    }

    fn normalized(&self, obs: &Tensor) -> Tensor {
        let s = self.shapes;
        let b = obs.size()[0];
        (obs.reshape([b, s.history, s.obs]).matmul(&self.norm_w.tr()) + &self.norm_b).reshape([b, s.obs_in()])
    }

    fn time_embedding(&self, t: &Tensor) -> Tensor {
        let half = self.time_dim / 2;
        let freqs = (Tensor::arange(half, (Kind::Float, t.device())) * (-(10000f64.ln()) / half as f64)).exp();
        let args = t.reshape([-1, 1]) * freqs.reshape([1, half]);
        Tensor::cat(&[args.sin(), args.cos()], 1)
    }

    /// The predicted noise `[B, chunk * action]` and done logits `[B, chunk]`
    /// for raw observations `[B, history * obs]`, noisy normalized actions
    /// and timesteps `[B]` (as floats).
    pub fn parts(&self, obs: &Tensor, x: &Tensor, t: &Tensor) -> (Tensor, Tensor) {
        let o = self.normalized(obs);
        let cond = self.cond.forward(&Tensor::cat(&[o.shallow_clone(), self.time_embedding(t)], 1)).mish();
        let mut h = self.input.forward(x);
        for b in &self.blocks {
            h = b.forward(&h, &cond);
        }
        let eps = self.out.forward(&self.out_norm.forward(&h).mish());
        let done = self.done_out.forward(&self.done_in.forward(&o).mish());
        (eps, done)
    }

    /// The exported forward: `[B, input]` to `[B, chunk, action + 1]`, per
    /// step the predicted noise and the done probability.
    pub fn forward_flat(&self, input: &Tensor) -> Tensor {
        let s = self.shapes;
        let obs = input.narrow(1, 0, s.obs_in());
        let x = input.narrow(1, s.obs_in(), s.actions());
        let t = input.narrow(1, s.obs_in() + s.actions(), 1).reshape([-1]);
        let (eps, done) = self.parts(&obs, &x, &t);
        let b = input.size()[0];
        Tensor::cat(&[eps.reshape([b, s.chunk, s.action]), done.sigmoid().reshape([b, s.chunk, 1])], 2)
    }
}
