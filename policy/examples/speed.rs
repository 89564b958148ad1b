//! Times the diffusion policy's two hot paths on this machine (feature
//! `torch`): one training step (batch 256, the default network) per libtorch
//! thread count, and one policy step at run time (a chunk sampled with the
//! default 10 DDIM steps through the runtime's TorchScript loader, then the
//! steps that replay the chunk), printed as a table:
//! `cargo run --release -p bladec-policy --features torch --example speed [-- --hidden 256 --layers 3]`
//! (the denoiser's width and depth, as `bladec train policies` takes them).

#[cfg(feature = "torch")]
fn main() -> Result<(), Box<dyn std::error::Error>> {
    use bladec_policy::network::{Denoiser, NetConfig, Shapes};
    use bladec_runtime::bindings::ModelLoader;
    use bladec_runtime::diffusion::{DiffusionRunner, DiffusionSpec, Prediction, ScheduleKind};
    use std::time::Instant;
    use tch::nn::{self, OptimizerConfig};
    use tch::{Device, Kind, Tensor};

    let args: Vec<String> = std::env::args().skip(1).collect();
    let flag = |name: &str| args.windows(2).find(|w| w[0] == name).map(|w| w[1].parse::<i64>().map_err(|_| format!("{name} takes a number")));
    let mut net_config = NetConfig::default();
    if let Some(h) = flag("--hidden") {
        net_config.hidden = h?;
    }
    if let Some(l) = flag("--layers") {
        net_config.layers = l? as usize;
    }
    println!("denoiser: {} hidden layers of {}", net_config.layers, net_config.hidden);
    // A two-argument behavior: gripper (6) + two objects' pose, start, joint (9 each).
    let shapes = Shapes { history: 2, obs: 24, chunk: 16, action: 5 };
    let batch = 256;
    println!("{:<44} {:>10} {:>12}", "measure", "threads", "ms");
    for threads in [1, 2] {
        tch::set_num_threads(threads);
        tch::manual_seed(0);
        let vs = nn::VarStore::new(Device::Cpu);
        let eye = Tensor::eye(shapes.obs, (Kind::Float, Device::Cpu));
        let zero = Tensor::zeros([shapes.obs], (Kind::Float, Device::Cpu));
        let net = Denoiser::new(&vs.root(), shapes, net_config, (&eye, &zero));
        let mut opt = nn::Adam::default().build(&vs, 1e-3)?;
        let obs = Tensor::randn([batch, shapes.obs_in()], (Kind::Float, Device::Cpu));
        let x = Tensor::randn([batch, shapes.actions()], (Kind::Float, Device::Cpu));
        let t = Tensor::randint(100, [batch], (Kind::Int64, Device::Cpu)).to_kind(Kind::Float);
        let done = Tensor::zeros([batch, shapes.chunk], (Kind::Float, Device::Cpu));
        let n = 50;
        let mut best = f64::INFINITY;
        for round in 0..3 {
            let t0 = Instant::now();
            for _ in 0..n {
                let (eps, logits) = net.parts(&obs, &x, &t);
                let loss = eps.mse_loss(&x, tch::Reduction::Mean) + logits.binary_cross_entropy_with_logits::<Tensor>(&done, None, None, tch::Reduction::Mean);
                opt.backward_step_clip_norm(&loss, 1.0);
            }
            if round > 0 {
                best = best.min(t0.elapsed().as_secs_f64() * 1e3 / n as f64);
            }
        }
        println!("{:<44} {:>10} {:>12.2}", format!("training step (batch {batch})"), threads, best);
    }
    // Export a network and run it as the runtime does.
    tch::set_num_threads(1);
    let vs = nn::VarStore::new(Device::Cpu);
    let eye = Tensor::eye(shapes.obs, (Kind::Float, Device::Cpu));
    let zero = Tensor::zeros([shapes.obs], (Kind::Float, Device::Cpu));
    let net = Denoiser::new(&vs.root(), shapes, net_config, (&eye, &zero));
    let mut vs = vs;
    vs.freeze();
    let example = Tensor::randn([1, shapes.input()], (Kind::Float, Device::Cpu));
    let module = tch::CModule::create_by_tracing("DiffusionPolicy", "forward", &[example], &mut |xs: &[Tensor]| vec![net.forward_flat(&xs[0])])?;
    let path = std::env::temp_dir().join(format!("bladec-policy-speed-{}.pt", std::process::id()));
    module.save(&path)?;
    let mut model = bladec_runtime::torch::TorchLoader.load(&path)?;
    let _ = std::fs::remove_file(&path);
    let spec = DiffusionSpec {
        history: 2,
        chunk: 16,
        execute: 8,
        train_steps: 100,
        sampling_steps: 10,
        schedule: ScheduleKind::Cosine,
        prediction: Prediction::Sample,
        action_scale: vec![0.012, 0.012, 0.012, 0.06, 0.04],
        action_offset: vec![0.0, 0.0, 0.0, 0.0, 0.04],
    };
    let size = spec.input_size(shapes.obs as usize);
    let mut denoise = |x: &[f32]| model.forward(x, &[1, size]);
    let obs = vec![0.1f32; shapes.obs as usize];
    let rounds = 200;
    let (mut sample, mut replay) = (Vec::new(), Vec::new());
    for r in 0..rounds {
        let mut runner = DiffusionRunner::new(spec.clone(), r, vec![]);
        let t0 = Instant::now();
        runner.step(obs.clone(), &mut denoise)?;
        sample.push(t0.elapsed().as_secs_f64() * 1e3);
        let t1 = Instant::now();
        for _ in 1..spec.execute {
            runner.step(obs.clone(), &mut denoise)?;
        }
        replay.push(t1.elapsed().as_secs_f64() * 1e3 / (spec.execute - 1) as f64);
    }
    sample.sort_by(f64::total_cmp);
    replay.sort_by(f64::total_cmp);
    let p = |v: &[f64], q: f64| v[((v.len() - 1) as f64 * q) as usize];
    println!("{:<44} {:>10} {:>12.3}", "policy step that samples a chunk (median)", 1, p(&sample, 0.5));
    println!("{:<44} {:>10} {:>12.3}", "policy step that samples a chunk (p99)", 1, p(&sample, 0.99));
    println!("{:<44} {:>10} {:>12.4}", "policy step from the chunk (median)", 1, p(&replay, 0.5));
    println!(
        "{:<44} {:>10} {:>12.3}",
        "policy step, mean over a chunk",
        1,
        (p(&sample, 0.5) + p(&replay, 0.5) * (spec.execute - 1) as f64) / spec.execute as f64
    );
    Ok(())
}

#[cfg(not(feature = "torch"))]
fn main() {
    eprintln!("the speed example needs the `torch` feature: cargo run --release -p bladec-policy --features torch --example speed");
    std::process::exit(2);
}
