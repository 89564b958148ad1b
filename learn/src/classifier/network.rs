//! The point-cloud classifier, trained from scratch (the paper's
//! real-world classifier is a PCT over segmented object clouds; this is
//! the smaller PointNet form of the same idea). Its input is the flat
//! manifest input: `2k` clouds of `N` points (the `k` arguments now, then
//! at the start), `FEATURE_CHANNELS` values per point (`x, y, z, r, g, b,
//! valid`).
//!
//! - Every point gets its identity channels, as the paper does: a one-hot
//!   of which argument it belongs to and whether it is from the start.
//!   Concatenating them before the first layer equals adding a learned
//!   per-point bias `W_id * identity`, which is how it is computed (the
//!   identity is a constant, so the traced model takes any batch size).
//! - A shared two-layer MLP maps each point to `hidden` features; points
//!   that are padding (`valid = 0`: the object was not seen) are zeroed.
//! - Max pooling over each cloud gives one vector per argument and time,
//!   plus a flag for whether that cloud was seen; an MLP head over their
//!   concatenation gives the logit.

use bladec_demo::observations::FEATURE_CHANNELS;
use tch::nn::{self, Module};
use tch::{Device, Kind, Tensor};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NetConfig {
    pub arity: usize,
    pub points: usize,
    pub hidden: usize,
}

impl NetConfig {
    /// Clouds per input: the arguments now and at the start.
    pub fn groups(&self) -> usize {
        2 * self.arity
    }

    pub fn input_size(&self) -> usize {
        self.groups() * self.points * FEATURE_CHANNELS
    }
}

#[derive(Debug)]
pub struct CloudNet {
    cfg: NetConfig,
    point1: nn::Linear,
    identity1: nn::Linear,
    point2: nn::Linear,
    head1: nn::Linear,
    head2: nn::Linear,
    /// `[groups * points, arity + 1]`: each point's identity channels.
    identity: Tensor,
}

impl CloudNet {
    pub fn new(vs: &nn::Path, cfg: NetConfig, device: Device) -> CloudNet {
        let (g, n, h, k) = (cfg.groups() as i64, cfg.points as i64, cfg.hidden as i64, cfg.arity as i64);
        let c = FEATURE_CHANNELS as i64;
        let mut id = vec![0f32; (g * n * (k + 1)) as usize];
        for group in 0..g {
            for p in 0..n {
                let row = ((group * n + p) * (k + 1)) as usize;
                id[row + (group % k) as usize] = 1.0;
                id[row + k as usize] = (group / k) as f32;
            }
        }
        let no_bias = nn::LinearConfig { bias: false, ..Default::default() };
        CloudNet {
            cfg,
            point1: nn::linear(vs / "point1", c, h, Default::default()),
            identity1: nn::linear(vs / "identity1", k + 1, h, no_bias),
            point2: nn::linear(vs / "point2", h, h, Default::default()),
            head1: nn::linear(vs / "head1", g * h + g, h, Default::default()),
            head2: nn::linear(vs / "head2", h, 1, Default::default()),
            identity: Tensor::from_slice(&id).view([g * n, k + 1]).to_device(device),
        }
    }

    pub fn config(&self) -> NetConfig {
        self.cfg
    }

    /// `[B, input_size]` -> `[B]` logits.
    pub fn logits(&self, x: &Tensor) -> Tensor {
        let (g, n, h) = (self.cfg.groups() as i64, self.cfg.points as i64, self.cfg.hidden as i64);
        let c = FEATURE_CHANNELS as i64;
        let clouds = x.view([-1, g, n, c]);
        let points = x.view([-1, g * n, c]);
        let valid = points.narrow(2, c - 1, 1);
        let h1 = (self.point1.forward(&points) + self.identity1.forward(&self.identity)).relu();
        let h2 = self.point2.forward(&h1).relu() * valid;
        let pooled = h2.view([-1, g, n, h]).amax([2].as_slice(), false).view([-1, g * h]);
        let seen = clouds.narrow(3, c - 1, 1).amax([2, 3].as_slice(), false);
        let z = Tensor::cat(&[pooled, seen], 1);
        self.head2.forward(&self.head1.forward(&z).relu()).view([-1])
    }

    /// `[B, input_size]` -> `[B, 1]` probabilities: the exported model.
    pub fn probabilities(&self, x: &Tensor) -> Tensor {
        self.logits(x).sigmoid().view([-1, 1]).to_kind(Kind::Float)
    }
}
