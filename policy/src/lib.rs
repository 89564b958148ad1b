//! `bladec-policy`: behavior policies learned from the segmented demos
//! (paper, Sec. 4.2 "Policy learning" and the policy appendix): for every
//! behavior, the demo frames re-segmentation by `:body` assigns to it become
//! the training data of one diffusion policy over action chunks, trained
//! with the paper's three changes that let learned policies chain (history
//! drawn from before the segment, starts sampled more often, zero-action
//! padding that teaches the policy to stop), exported as TorchScript and
//! bound in the `artifacts.toml` the runtime samples it from
//! (`bladec_runtime::diffusion`).
//!
//! Floor 5, beside the simulator: it may depend on `bladec-learn` (the
//! learning side it shares: the error type, the held-out split by demo,
//! device selection, atomic file writes, the progress trait), `bladec-demo` (demo
//! traces, re-segmentation), `bladec-runtime` (the manifest's diffusion
//! spec and noise schedule, so training and sampling share one
//! definition), `bladec-planner` (the seeded generator) and
//! `bladec-compiler` (the domain). Training needs libtorch (`tch`) behind
//! the `torch` feature; without it the crate still reads demos into
//! training data. It prints nothing: progress goes through
//! `bladec_learn::progress::Progress`, results come back as values and files.
//!
//! - [`data`]: demos (traces, per-frame features, commands) and the
//!   policy segments of each behavior; [`windows`]: training samples with
//!   the three chaining changes.
//! - [`report`]: `report.json`; [`artifacts`]: `artifacts.toml` entries.
//! - `network`, `train` (feature `torch`): the denoiser, DDPM training,
//!   DDIM evaluation on held-out demos, TorchScript export.

pub mod artifacts;
pub mod data;
#[cfg(feature = "torch")]
pub mod network;
pub mod report;
#[cfg(feature = "torch")]
pub mod train;
pub mod windows;
