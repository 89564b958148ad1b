//! `bladec train policies DOMAIN --demos DIR -o OUTDIR`: a diffusion policy
//! per behavior from the demos' segments (`bladec-policy`), written as
//! TorchScript with the `artifacts.toml` that binds them and a report.
//! Training needs the `torch` feature; a build without it says how to get
//! one that trains (exit 1).

use super::EXIT_ERRORS;
#[cfg(feature = "torch")]
use super::{EXIT_OK, EXIT_USAGE};
use crate::args::{self, OutDir};
use crate::Io;
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct PolicyArgs {
    /// The behavior library the demos are segmented by.
    pub domain: PathBuf,
    /// A folder of demos as `bladec sim demos` writes it (ID.json with ID.features.jsonl beside).
    #[arg(long)]
    pub demos: PathBuf,
    /// Output folder (created if missing): policies/BEHAVIOR.pt, artifacts.toml, report.json.
    #[arg(short = 'o', long = "out-dir", visible_alias = "out", value_name = "DIR", value_parser = args::out_dir)]
    pub out_dir: OutDir,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Passes over each behavior's training frames.
    #[arg(long, default_value_t = 60, allow_negative_numbers = true, value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    pub epochs: u64,
    /// Train only these behaviors (default: every behavior with segments).
    #[arg(long, value_delimiter = ',')]
    pub behaviors: Vec<String>,
    #[arg(long, default_value_t = 256, allow_negative_numbers = true, value_parser = clap::value_parser!(u64).range(1..=65_536))]
    pub batch: u64,
    /// Share of demos held out to measure action error.
    #[arg(long, default_value_t = 0.1, allow_negative_numbers = true, value_parser = args::probability)]
    pub held_out: f64,
    /// Observations a policy sees (the current one and those before it).
    #[arg(long, default_value_t = 2, allow_negative_numbers = true, value_parser = clap::value_parser!(u64).range(1..=64))]
    pub history: u64,
    /// Actions per predicted chunk.
    #[arg(long, default_value_t = 16, allow_negative_numbers = true, value_parser = clap::value_parser!(u64).range(1..=256))]
    pub chunk: u64,
    /// Actions of a chunk run before sampling the next (at most --chunk).
    #[arg(long, default_value_t = 8, allow_negative_numbers = true, value_parser = clap::value_parser!(u64).range(1..=256))]
    pub execute: u64,
    /// DDPM training timesteps.
    #[arg(long, default_value_t = 100, allow_negative_numbers = true, value_parser = clap::value_parser!(u64).range(1..=10_000))]
    pub train_steps: u64,
    /// DDIM steps per sampled chunk (at most --train-steps).
    #[arg(long, default_value_t = 10, allow_negative_numbers = true, value_parser = clap::value_parser!(u64).range(1..=10_000))]
    pub sampling_steps: u64,
    /// What the denoiser outputs: the clean action chunk (`sample`) or its noise (`epsilon`, Chi et al.'s choice).
    #[arg(long, default_value = "sample", value_parser = ["sample", "epsilon"])]
    pub prediction: String,
    /// Ablation: repeat a segment's first observation as its history instead of drawing it from before the segment.
    #[arg(long)]
    pub no_history_from_before: bool,
    /// Ablation: draw training frames uniformly instead of favouring segment starts.
    #[arg(long)]
    pub no_start_bias: bool,
    /// Ablation: repeat the last action past a segment's end instead of no-op padding marked done (the policy then never reports done).
    #[arg(long)]
    pub no_end_padding: bool,
    /// Train on the CPU even when CUDA is available.
    #[arg(long)]
    pub cpu: bool,
    /// Behaviors trained at once (default: one per core on the CPU, one on CUDA).
    #[arg(long, allow_negative_numbers = true, value_parser = clap::value_parser!(u64).range(1..=1024))]
    pub jobs: Option<u64>,
    /// Width of the denoiser's hidden layers.
    #[arg(long, default_value_t = 256, allow_negative_numbers = true, value_parser = clap::value_parser!(u64).range(8..=8192))]
    pub hidden: u64,
    /// Hidden layers of the denoiser.
    #[arg(long, default_value_t = 3, allow_negative_numbers = true, value_parser = clap::value_parser!(u64).range(1..=32))]
    pub layers: u64,
    /// Adam's learning rate (it decays to a tenth over the run).
    #[arg(long, default_value_t = 1e-3, allow_negative_numbers = true, value_parser = args::positive)]
    pub learning_rate: f64,
    /// libtorch threads per job.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true, value_parser = clap::value_parser!(u64).range(1..=1024))]
    pub threads: u64,
}

#[cfg(not(feature = "torch"))]
pub fn policies(_args: &PolicyArgs, io: &mut Io) -> u8 {
    let _ = writeln!(io.err, "error: `bladec train policies` trains with libtorch");
    let _ = writeln!(io.err, "help: {}", bladec_learn::NEEDS_TORCH);
    EXIT_ERRORS
}

#[cfg(feature = "torch")]
pub fn policies(a: &PolicyArgs, io: &mut Io) -> u8 {
    use bladec_policy::train::{train_policies, DeviceChoice, TrainConfig};
    use bladec_policy::windows::{Chaining, WindowSpec};
    if a.execute > a.chunk {
        let _ = writeln!(io.err, "error: --execute ({}) must be at most --chunk ({})", a.execute, a.chunk);
        return EXIT_USAGE;
    }
    if a.sampling_steps > a.train_steps {
        let _ = writeln!(io.err, "error: --sampling-steps ({}) must be at most --train-steps ({})", a.sampling_steps, a.train_steps);
        return EXIT_USAGE;
    }
    let (files, domain, _) = match super::load::read_and_check(&a.domain, None, io) {
        Ok(l) => l,
        Err(code) => return code,
    };
    drop(files);
    let Some(domain) = domain else {
        let _ = writeln!(io.err, "error: {} defines no domain", a.domain.display());
        return EXIT_USAGE;
    };
    let paths = match bladec_policy::data::demo_files(&a.demos) {
        Ok(p) => p,
        Err(e) => {
            let _ = writeln!(io.err, "error: {e}");
            return EXIT_USAGE;
        }
    };
    let mut demos = Vec::with_capacity(paths.len());
    for p in &paths {
        match bladec_policy::data::Demo::read(p) {
            Ok(d) => demos.push(d),
            Err(e) => {
                let _ = writeln!(io.err, "error: {e}");
                return EXIT_ERRORS;
            }
        }
    }
    let cfg = TrainConfig {
        seed: a.seed,
        epochs: a.epochs as usize,
        batch: a.batch as usize,
        held_out: a.held_out,
        window: WindowSpec { history: a.history as usize, chunk: a.chunk as usize, ..WindowSpec::default() },
        chaining: Chaining { history_from_before: !a.no_history_from_before, start_bias: !a.no_start_bias, end_padding: !a.no_end_padding },
        train_steps: a.train_steps as usize,
        sampling_steps: a.sampling_steps as usize,
        prediction: bladec_runtime::diffusion::Prediction::parse(&a.prediction).unwrap_or(bladec_runtime::diffusion::Prediction::Sample),
        execute: a.execute as usize,
        device: if a.cpu { DeviceChoice::Cpu } else { DeviceChoice::Auto },
        behaviors: a.behaviors.iter().map(|b| b.to_ascii_lowercase()).collect(),
        jobs: a.jobs.unwrap_or(0) as usize,
        net: bladec_policy::network::NetConfig { hidden: a.hidden as i64, layers: a.layers as usize, ..Default::default() },
        learning_rate: a.learning_rate,
        threads: a.threads as usize,
        ..TrainConfig::default()
    };
    let ix = bladec_demo::DomainIndex::new(&domain, None);
    let name = domain.name_of(domain.name).to_string();
    let terminal = io.err_is_terminal;
    let trained = {
        let mut progress = super::progress::Stages::new(&mut *io.err, terminal);
        train_policies(&ix, &name, &demos, a.out_dir.path(), &cfg, &mut progress)
    };
    let report = match trained {
        Ok(r) => r,
        Err(e) => {
            let _ = writeln!(io.err, "error: {e}");
            return EXIT_ERRORS;
        }
    };
    let _ = writeln!(
        io.out,
        "{} policies from {} demos ({} held out) in {:.1} s on {}: {}",
        report.behaviors.len(),
        demos.len(),
        report.demos.held_out,
        report.seconds,
        report.device,
        a.out_dir.path().join("artifacts.toml").display()
    );
    if !report.skipped.is_empty() {
        let _ = writeln!(io.out, "{} segments left out (see report.json `skipped`)", report.skipped.len());
    }
    EXIT_OK
}
