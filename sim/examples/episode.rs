//! Runs one CALVIN-desk episode and prints what happened, behavior by
//! behavior: `cargo run -p bladec-sim --example episode -- TASK STATE [SEED]`.

use bladec_sim::episode::{explain_failure, sim_executor_config};
use bladec_sim::{run_episode, EpisodeSpec, SceneSpec};
use std::path::Path;

fn main() -> Result<(), String> {
    let args: Vec<u64> = std::env::args().skip(1).map(|a| a.parse().map_err(|e| format!("{a}: {e}"))).collect::<Result<_, _>>()?;
    let (task, state, seed) = (args.first().copied().unwrap_or(1), args.get(1).copied().unwrap_or(0), args.get(2).copied().unwrap_or(0));
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../domains/calvin");
    let scene = SceneSpec::load(&dir.join("scene.toml")).map_err(|e| e.to_string())?;
    let d = std::fs::read_to_string(dir.join("domain.bpddl")).map_err(|e| e.to_string())?;
    let p = std::fs::read_to_string(dir.join(format!("problems/task{task}.bpddl"))).map_err(|e| e.to_string())?;
    let vocab = bladec_runtime::vocab::load(&d, &p)?;
    let e = run_episode(&scene, &vocab, &EpisodeSpec { state, seed, noise: 0.0, perturb: 0.0, record: false }, &sim_executor_config())?;
    for pl in &e.report.trace.plans {
        println!("plan@{} d{} [{}] {:?} <- {}", pl.frame, pl.depth, pl.status, pl.plan, pl.reason);
    }
    for s in &e.report.trace.segments {
        println!("{} {:?} {}..{} finished={}", s.behavior, s.args, s.start, s.end, s.finished);
    }
    for (b, p) in e.bodies.iter().zip(&e.final_poses) {
        println!("  {b}: {p:?}");
    }
    println!("success={} {} physics_steps={} in {:?}", e.success, explain_failure(&e), e.physics_steps, e.physics_time);
    Ok(())
}
