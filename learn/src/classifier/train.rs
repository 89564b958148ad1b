//! `bladec train classifiers`: from a domain, Algorithm 2's labels and a
//! folder of demos with observations, one [`CloudNet`] per predicate that
//! has labels of both values in the training demos, each exported as
//! TorchScript into `OUT/models/`; the domain is copied to
//! `OUT/domain.bpddl`; the held-out demos are scored through the runtime's
//! batched perception; the manifest text and the report come back for the
//! caller to write (the manifest last, so a crash leaves none).
//!
//! Class imbalance: the loss weighs each example by `n / (2 n_class)`, so
//! both values count equally however lopsided the labels (hundreds of
//! `(is-open drawer)` positives against a handful of negatives). An epoch
//! is a seeded sample of at most `examples_per_epoch` examples, so the
//! cost per predicate is bounded however many demos there are.
//! Reproducible: the split, the initial weights (libtorch seeded per
//! predicate) and the batch order follow from the seed; on the CPU the same
//! seed gives the same report, times aside.

use super::network::{CloudNet, NetConfig};
use super::{examples, push_input, PredicateData};
use crate::artifacts::{manifest, BoundClassifier};
use crate::dataset::Dataset;
use crate::device::{select, DeviceChoice};
use crate::error::LearnError;
use crate::labels::read_labels;
use crate::progress::Progress;
use crate::report::{DemoCounts, LabelCounts, Network, PredicateReport, Report};
use crate::score::score;
use bladec_planner::rng::SplitMix64;
use std::path::Path;
use std::time::Instant;
use tch::nn::{self, OptimizerConfig};
use tch::{Device, Kind, Tensor};

#[derive(Clone, Debug)]
pub struct TrainOptions {
    pub seed: u64,
    pub epochs: usize,
    /// Share of demos held out for evaluation.
    pub held_out: f64,
    pub examples_per_epoch: usize,
    pub batch: usize,
    pub hidden: usize,
    pub learning_rate: f64,
    pub device: DeviceChoice,
}

impl Default for TrainOptions {
    fn default() -> Self {
        TrainOptions { seed: 0, epochs: 10, held_out: 0.2, examples_per_epoch: 4096, batch: 128, hidden: 32, learning_rate: 2e-3, device: DeviceChoice::Auto }
    }
}

/// Where things are.
#[derive(Clone, Copy, Debug)]
pub struct Inputs<'a> {
    pub domain: &'a Path,
    pub labels: &'a Path,
    pub demos: &'a Path,
    pub out: &'a Path,
}

#[derive(Debug)]
pub struct Trained {
    /// `OUT/artifacts.toml`, to be written last.
    pub manifest: String,
    pub report: Report,
}

/// A short hash of everything a run's models depend on, for their file names.
fn run_id(opts: &TrainOptions, labels: &[crate::labels::LabelRow], data: &Dataset) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for &b in bytes {
            h ^= b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    eat(format!("{}/{}/{}/{}/{}/{}", opts.seed, opts.epochs, opts.examples_per_epoch, opts.batch, opts.hidden, opts.learning_rate).as_bytes());
    for r in labels {
        eat(r.demo.as_bytes());
        eat(r.atom.as_bytes());
        eat(&[r.value as u8]);
        eat(&r.start.to_le_bytes());
        eat(&r.end.to_le_bytes());
    }
    for d in &data.demos {
        eat(d.id.as_bytes());
    }
    format!("{:08x}", h as u32 ^ (h >> 32) as u32)
}

/// Trains one predicate's network; returns it (on the CPU) and the last epoch's mean loss.
fn fit(
    data: &Dataset,
    pd: &PredicateData,
    cfg: NetConfig,
    opts: &TrainOptions,
    device: Device,
    seed: u64,
    progress: &mut dyn Progress,
) -> Result<(CloudNet, nn::VarStore, f64), LearnError> {
    tch::manual_seed(seed as i64);
    let vs = nn::VarStore::new(device);
    let net = CloudNet::new(&vs.root(), cfg, device);
    let mut opt = nn::Adam::default().build(&vs, opts.learning_rate).map_err(|e| LearnError::new(format!("optimizer: {e}")))?;
    let n = pd.examples.len();
    let (w_pos, w_neg) = (n as f32 / (2.0 * pd.positives.max(1) as f32), n as f32 / (2.0 * pd.negatives.max(1) as f32));
    let per_epoch = n.min(opts.examples_per_epoch);
    let steps_per_epoch = per_epoch.div_ceil(opts.batch.max(1));
    progress.begin(&format!("{} ({} examples)", pd.name, n), (opts.epochs * steps_per_epoch) as u64);
    let mut rng = SplitMix64::new(seed);
    let d = cfg.input_size();
    let mut last = f64::NAN;
    let mut x = Vec::new();
    for _ in 0..opts.epochs {
        let mut total = 0.0;
        for batch in crate::batches::epoch(n, per_epoch, opts.batch, &mut rng) {
            x.clear();
            let (mut y, mut w) = (Vec::with_capacity(batch.len()), Vec::with_capacity(batch.len()));
            for &i in &batch {
                let e = &pd.examples[i];
                push_input(&data.demos[e.demo], e.frame, &e.args, &mut x)?;
                y.push(e.label as u8 as f32);
                w.push(if e.label { w_pos } else { w_neg });
            }
            let b = batch.len() as i64;
            let xt = Tensor::from_slice(&x).view([b, d as i64]).to_device(device);
            let yt = Tensor::from_slice(&y).to_device(device);
            let wt = Tensor::from_slice(&w).to_device(device);
            let loss = net.logits(&xt).binary_cross_entropy_with_logits::<Tensor>(&yt, Some(wt), None, tch::Reduction::Mean);
            opt.backward_step(&loss);
            total += loss.to_kind(Kind::Double).double_value(&[]) * batch.len() as f64;
            progress.advance(1);
        }
        last = total / per_epoch.max(1) as f64;
    }
    progress.end(&format!("loss {last:.4}"));
    // The exported copy lives on the CPU, where the runtime runs it.
    let mut cpu = nn::VarStore::new(Device::Cpu);
    let cpu_net = CloudNet::new(&cpu.root(), cfg, Device::Cpu);
    cpu.copy(&vs).map_err(|e| LearnError::new(format!("copying the weights to the CPU: {e}")))?;
    cpu.freeze();
    Ok((cpu_net, cpu, last))
}

/// The whole run (see the module comment).
pub fn train_classifiers(inp: &Inputs, opts: &TrainOptions, progress: &mut dyn Progress) -> Result<Trained, LearnError> {
    let t0 = Instant::now();
    if opts.epochs == 0 || opts.batch == 0 || opts.examples_per_epoch == 0 || !(0.0..1.0).contains(&opts.held_out) {
        return Err(LearnError::new("epochs, batch and examples per epoch must be at least 1, and the held-out share in [0, 1)"));
    }
    let domain_src = std::fs::read_to_string(inp.domain).map_err(|e| LearnError::at(inp.domain, None, format!("cannot read the domain: {e}")))?;
    let sig = crate::domain::signature(&domain_src).map_err(|e| LearnError { file: Some(inp.domain.to_path_buf()), ..e })?;
    let labels = read_labels(inp.labels)?;
    let data = Dataset::read(inp.demos)?;
    let (train, test) = crate::split::by_demo(&data, opts.seed, opts.held_out);
    let known = data.by_id();
    if !labels.iter().any(|l| known.contains_key(l.demo.as_str())) {
        return Err(LearnError::at(inp.labels, None, format!("no label row is about a demo of {}", inp.demos.display()))
            .help("annotate the same folder: `bladec annotate DOMAIN DIR -o labels.jsonl`"));
    }
    let per_predicate = examples(&data, &labels, &train, &sig)?;
    let (device, device_name) = select(opts.device);
    let id = run_id(opts, &labels, &data);
    let models = inp.out.join("models");
    std::fs::create_dir_all(&models).map_err(|e| LearnError::at(&models, None, format!("cannot create: {e}")))?;
    crate::files::write(&inp.out.join("domain.bpddl"), domain_src.as_bytes())?;
    let points = data.demos[0].points;
    let mut bound = Vec::new();
    let mut reports = Vec::new();
    for (k, (name, &(arity, fluent))) in sig.iter().enumerate() {
        if !fluent {
            continue;
        }
        let started = Instant::now();
        let pd = per_predicate.get(name).cloned().unwrap_or_else(|| PredicateData { name: name.clone(), arity, ..Default::default() });
        let mut r = PredicateReport {
            name: name.clone(),
            arity,
            labels: LabelCounts { positive: pd.positives, negative: pd.negatives },
            trained: false,
            note: String::new(),
            model: None,
            scope: pd.scope.clone(),
            test: None,
            final_loss: None,
            seconds: 0.0,
        };
        r.note = if arity == 0 {
            "no arguments, so no clouds to classify; left to the runtime's sensors".into()
        } else if pd.examples.is_empty() {
            "no labels in the training demos; left to the runtime's sensors".into()
        } else if pd.positives == 0 || pd.negatives == 0 {
            format!("only {} labels; one value cannot be learned, left to the runtime's sensors", if pd.positives == 0 { "negative" } else { "positive" })
        } else {
            String::new()
        };
        if r.note.is_empty() {
            let cfg = NetConfig { arity, points, hidden: opts.hidden };
            let seed = opts.seed ^ (k as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
            let (net, _vs, loss) = fit(&data, &pd, cfg, opts, device, seed, progress)?;
            let file = format!("models/{name}-{id}.pt");
            let example = Tensor::zeros([2, cfg.input_size() as i64], (Kind::Float, Device::Cpu));
            let _guard = tch::no_grad_guard();
            let module: String = name.chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '_' }).collect();
            crate::export::save_traced(&format!("Classifier_{module}"), &example, &inp.out.join(&file), &mut |x| net.probabilities(x))?;
            bound.push(BoundClassifier { predicate: name.clone(), arity, model: file.clone(), threshold: 0.5, scope: pd.scope.clone(), distinct: pd.distinct });
            r.trained = true;
            r.note = format!("point-cloud classifier over {} cloud(s) of {points} points", 2 * arity);
            r.model = Some(file);
            r.final_loss = Some((loss * 1e4).round() / 1e4);
        }
        r.seconds = (started.elapsed().as_secs_f64() * 100.0).round() / 100.0;
        reports.push(r);
    }
    let header = format!(
        "Written by `bladec train classifiers` (seed {}, {} epochs): one TorchScript classifier per\npredicate over its arguments' segmented point clouds. Predicates without an\nentry are read from the runtime's sensors. See report.json.",
        opts.seed, opts.epochs
    );
    let text = manifest(&header, "domain.bpddl", points, &bound);
    let held_out: Vec<&crate::dataset::DemoData> = test.iter().map(|&i| &data.demos[i]).collect();
    let tally = if bound.is_empty() || held_out.is_empty() {
        crate::score::Tally::default()
    } else {
        score(&inp.out.join("artifacts.toml"), &text, &domain_src, &held_out, &mut bladec_runtime::torch::TorchLoader, progress)?
    };
    let table = tally.table();
    for r in &mut reports {
        if let Some((_, c)) = tally.counts.get(&r.name) {
            r.test = Some(c.scores());
        }
    }
    let report = Report {
        domain: inp.domain.display().to_string(),
        labels: inp.labels.display().to_string(),
        seed: opts.seed,
        epochs: opts.epochs,
        device: device_name,
        network: Network {
            kind: "PointNet over segmented clouds with per-point argument and time channels, max-pooled per cloud".into(),
            points_per_cloud: points,
            hidden: opts.hidden,
            batch: opts.batch,
            learning_rate: opts.learning_rate,
            examples_per_epoch: opts.examples_per_epoch,
            class_weighting: "binary cross-entropy, each example weighted n / (2 n_class)".into(),
        },
        held_out: opts.held_out,
        split: "by demo: a demo is held out when a seeded hash of its id is below the share".into(),
        demos: DemoCounts { train: train.len(), test: test.len(), without_observations: data.without_observations.len() },
        held_out_demos: test.iter().map(|&i| data.demos[i].id.clone()).collect(),
        predicates: reports,
        overall: table.overall,
        unary: table.unary,
        binary: table.binary,
        perception_ms: if tally.perceptions == 0 {
            0.0
        } else {
            ((tally.perceive_time.as_secs_f64() * 1e3 / tally.perceptions as f64) * 1000.0).round() / 1000.0
        },
        seconds: (t0.elapsed().as_secs_f64() * 10.0).round() / 10.0,
    };
    Ok(Trained { manifest: text, report })
}
