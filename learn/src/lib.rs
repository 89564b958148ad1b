//! `bladec-learn`: what BLADE learns from demonstrations once the behavior
//! descriptions exist (paper, Sec. 4.2 and the classifier appendix): one
//! state classifier per predicate, trained on Algorithm 2's labels over the
//! segmented point clouds of the predicate's arguments, exported as
//! TorchScript and bound by an `artifacts.toml` the runtime loads.
//!
//! Floor 5, beside the simulator: it may depend on `bladec-demo` (demo
//! traces and the observation files), `bladec-runtime` (the manifest and
//! model-binding types, so that scoring goes through the same batched
//! perception the executor runs) and `bladec-compiler`. Training and
//! TorchScript export need libtorch (`tch`) behind the `torch` feature;
//! without it the crate still reads datasets, splits them, counts labels,
//! scores and writes reports and manifests. It prints nothing: progress goes
//! through [`progress::Progress`], results come back as values and files.
//!
//! Layout, shared by every learner (the state classifiers now; behavior
//! policies can sit beside them in a `policy` module):
//! - [`domain`]: the domain's name, vocabulary and predicate signature.
//! - [`labels`]: Algorithm 2's label rows (JSONL, CSV or Parquet).
//! - [`dataset`]: a folder of demos with their observation files, read once.
//! - [`split`]: the seeded held-out split by demo.
//! - [`metrics`]: confusion counts, precision, recall, F1.
//! - [`report`]: `report.json`; [`artifacts`]: writing `artifacts.toml`.
//! - [`score`]: bound classifiers against the demos' ground truth, through
//!   the runtime's `ManifestPerception`.
//! - [`files`]: atomic writes.
//! - `device`, `batches`, `export` (feature `torch`): device selection,
//!   seeded minibatches, TorchScript export.
//! - [`classifier`]: which examples a predicate gets, its scope, and (with
//!   `torch`) the point-cloud network and its training.

pub mod artifacts;
#[cfg(feature = "torch")]
pub mod batches;
pub mod classifier;
pub mod dataset;
#[cfg(feature = "torch")]
pub mod device;
pub mod domain;
pub mod error;
#[cfg(feature = "torch")]
pub mod export;
pub mod files;
pub mod labels;
pub mod metrics;
pub mod progress;
pub mod report;
pub mod score;
pub mod split;

pub use error::LearnError;

/// How a build without the `torch` feature says where training lives.
pub const NEEDS_TORCH: &str = "this bladec was built without libtorch; install it with \
`bash ../shared/scripts/install-libtorch.sh ~/.cache/bladec-libtorch && source ~/.cache/bladec-libtorch/env.sh` \
and build with `cargo build --release -p bladec --features torch`";
