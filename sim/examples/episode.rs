//! Runs one episode and prints what happened, behavior by behavior:
//! `cargo run -p bladec-sim --example episode -- SCENE TASK STATE [SEED] [PERTURB]`
//! (SCENE a directory under `domains/`, e.g. `calvin`, `make-tea`).

use bladec_sim::episode::{explain_failure, run_task_episode, sim_executor_config, TaskSetup};
use bladec_sim::{EpisodeSpec, SceneSpec};
use std::path::Path;

fn main() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let scene_name = args.next().unwrap_or_else(|| "calvin".into());
    let nums: Vec<f64> = args.map(|a| a.parse().map_err(|e| format!("{a}: {e}"))).collect::<Result<_, _>>()?;
    let get = |k: usize, d: f64| nums.get(k).copied().unwrap_or(d);
    let (task, state, seed, perturb) = (get(0, 1.0) as u32, get(1, 0.0) as u64, get(2, 0.0) as u64, get(3, 0.0));
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../domains").join(&scene_name);
    let scene = SceneSpec::load(&dir.join("scene.toml")).map_err(|e| e.to_string())?;
    let d = std::fs::read_to_string(dir.join("domain.bpddl")).map_err(|e| e.to_string())?;
    let p = std::fs::read_to_string(dir.join(format!("problems/task{task}.bpddl"))).map_err(|e| e.to_string())?;
    let vocab = std::sync::Arc::new(bladec_runtime::Vocabulary::load(&d, &p).map_err(|e| e.to_string())?);
    let truth = match std::fs::read_to_string(dir.join(format!("truth/task{task}.bpddl"))) {
        Ok(t) => Some(vocab.atoms_of_problem(&bladec_runtime::Vocabulary::load(&d, &t).map_err(|e| e.to_string())?).map_err(|e| e.to_string())?),
        Err(_) => None,
    };
    let setup = TaskSetup { name: format!("task{task}"), truth };
    let e = run_task_episode(&scene, &vocab, &setup, &EpisodeSpec { state, seed, noise: 0.0, perturb, record: false }, &sim_executor_config(), &mut |_| {})?;
    println!("init: {:?}", e.report.trace.demo.init);
    for pl in &e.report.trace.plans {
        println!("plan@{} d{} [{}] {:?} <- {}", pl.frame, pl.depth, pl.status, pl.plan, pl.reason);
    }
    for s in &e.report.trace.demo.segments {
        println!("{} {:?} {}..{} finished={:?}", s.behavior, s.args, s.start, s.end, s.finished);
    }
    for f in &e.report.trace.faults {
        println!("fault: {f}");
    }
    for (b, p) in e.bodies.iter().zip(&e.final_poses) {
        println!("  {b}: {p:?}");
    }
    println!("final belief: {:?}", e.report.belief.iter().map(|a| vocab.atom_text(a)).collect::<Vec<_>>());
    println!("success={} {} physics_steps={} in {:?}", e.success, explain_failure(&e), e.physics_steps, e.physics_time);
    Ok(())
}
