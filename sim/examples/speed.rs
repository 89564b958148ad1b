//! Simulation speed on the CALVIN desk, printed as a table:
//! `cargo run --release -p bladec-sim --example speed`.
//! Rows: raw physics steps (rapier only), control steps (physics +
//! ground-truth perception + observation features, what an episode pays
//! per frame), depth-camera renders (every pixel's ray and the objects'
//! point clouds, what learned perception pays per perception), and whole
//! task-2 episodes through the executor.

use bladec_runtime::{Action, Environment};
use bladec_sim::env::SimEnv;
use bladec_sim::episode::sim_executor_config;
use bladec_sim::truth::Grounding;
use bladec_sim::world::World;
use bladec_sim::{run_episode, EpisodeSpec, SceneSpec};
use std::path::Path;
use std::time::Instant;

fn main() -> Result<(), String> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../domains/calvin");
    let scene = SceneSpec::load(&dir.join("scene.toml")).map_err(|e| e.to_string())?;
    let d = std::fs::read_to_string(dir.join("domain.bpddl")).map_err(|e| e.to_string())?;
    let p = std::fs::read_to_string(dir.join("problems/task2.bpddl")).map_err(|e| e.to_string())?;
    let vocab = std::sync::Arc::new(bladec_runtime::Vocabulary::load(&d, &p).map_err(|e| e.to_string())?);
    println!("{:<44} {:>12} {:>14}", "measure", "count", "per second");

    let mut w = World::new(scene.clone());
    let n = 20_000;
    let t = Instant::now();
    w.settle(n);
    println!("{:<44} {:>12} {:>14.0}", "physics steps (rapier, 1/60 s each)", n, n as f64 / t.elapsed().as_secs_f64());

    let g = Grounding::new(&scene, &vocab)?;
    let mut env = SimEnv::new(World::new(scene.clone()), g);
    let n = 3_000u64;
    let t = Instant::now();
    for k in 0..n {
        let dx = if (k / 50) % 2 == 0 { 0.005 } else { -0.005 };
        env.step(&Action::Command(vec![dx, 0.0, 0.0, 0.0, 0.08]), &vocab).map_err(|e| e.to_string())?;
    }
    let s = t.elapsed().as_secs_f64();
    println!("{:<44} {:>12} {:>14.0}", "control steps (2 physics + truth + features)", n, n as f64 / s);

    let mut clouds = bladec_sim::env::CloudSensor::new(&scene, &vocab, &env.grounding, 1).ok_or("the CALVIN scene has a depth camera")?;
    let n = 300u64;
    let t = Instant::now();
    for _ in 0..n {
        std::hint::black_box(clouds.clouds(&env.world));
    }
    println!("{:<44} {:>12} {:>14.0}", "depth renders (6912 rays, 8 object clouds)", n, n as f64 / t.elapsed().as_secs_f64());

    let episodes = 10;
    let t = Instant::now();
    let mut physics = 0;
    for state in 0..episodes {
        let e = run_episode(&scene, &vocab, &EpisodeSpec { state, seed: 0, noise: 0.0, perturb: 0.0, record: false }, &sim_executor_config())?;
        physics += e.physics_steps;
    }
    let s = t.elapsed().as_secs_f64();
    println!("{:<44} {:>12} {:>14.2}", "task-2 episodes (4 behaviors, ~500 frames)", episodes, episodes as f64 / s);
    println!("{:<44} {:>12} {:>14.0}", "  physics steps within them", physics, physics as f64 / s);
    Ok(())
}
