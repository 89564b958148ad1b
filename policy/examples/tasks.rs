//! Tasks run by learned skills (feature `torch`): a scene's tasks through the
//! simulator and the runtime's executor, over initial states x seeds, with
//! the scripted controllers and, in the same run, with the diffusion
//! policies an `artifacts.toml` binds (behaviors it does not bind stay
//! scripted; perception is the scene's ground truth in both). Prints one
//! row per task (success of each, learned / scripted) and one per learned
//! behavior (calls, and how many reported done before their step budget),
//! then the first failed learned episode of each task, explained:
//!
//! `cargo run --release -p bladec-policy --features torch --example tasks -- domains/calvin OUT/artifacts.toml [--tasks 1,2,3,6] [--states 20] [--seeds 3]`

#[cfg(feature = "torch")]
fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}

#[cfg(feature = "torch")]
fn run() -> Result<(), String> {
    use bladec_runtime::bindings::ManifestPolicies;
    use bladec_runtime::manifest::Manifest;
    use bladec_runtime::torch::TorchLoader;
    use bladec_runtime::Vocabulary;
    use bladec_sim::episode::{explain_failure, run_task_episode, run_task_episode_with, sim_executor_config, Learned, TaskSetup};
    use bladec_sim::{EpisodeSpec, SceneSpec};
    use std::collections::BTreeMap;
    use std::path::PathBuf;

    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: tasks SCENE_DIR ARTIFACTS [--tasks 1,2,3,6] [--states 20] [--seeds 3]";
    let (dir, artifacts) = match (args.first(), args.get(1)) {
        (Some(d), Some(a)) if !d.starts_with("--") && !a.starts_with("--") => (PathBuf::from(d), PathBuf::from(a)),
        _ => return Err(usage.into()),
    };
    let flag = |name: &str, default: &str| -> String { args.windows(2).find(|w| w[0] == name).map_or(default.to_string(), |w| w[1].clone()) };
    let number = |name: &str, default: &str| -> Result<u64, String> { flag(name, default).parse().map_err(|_| format!("{name} takes a number\n{usage}")) };
    let tasks: Vec<u32> = flag("--tasks", "1,2,3,6")
        .split(',')
        .map(|t| t.trim().parse().map_err(|_| format!("--tasks: `{t}` is not a task number")))
        .collect::<Result<_, _>>()?;
    let (states, seeds) = (number("--states", "20")?, number("--seeds", "3")?);
    let read = |p: PathBuf| std::fs::read_to_string(&p).map_err(|e| format!("{}: {e}", p.display()));
    let scene = SceneSpec::load(&dir.join("scene.toml")).map_err(|e| e.to_string())?;
    let domain = read(dir.join("domain.bpddl"))?;
    let config = sim_executor_config();
    println!("{:<8} {:>10} {:>12} {:>10} {:>10} {:>14}", "task", "episodes", "scripted %", "learned %", "ratio", "learned steps");
    // Per learned behavior: calls, finished (done before the budget).
    let mut calls: BTreeMap<String, (usize, usize)> = BTreeMap::new();
    // The first failed learned episode of each task, explained.
    let mut failures = Vec::new();
    let t0 = std::time::Instant::now();
    for n in tasks {
        let problem = read(dir.join(format!("problems/task{n}.bpddl")))?;
        let vocab = std::sync::Arc::new(Vocabulary::load(&domain, &problem).map_err(|e| format!("task{n}: {e}"))?);
        let truth_path = dir.join(format!("truth/task{n}.bpddl"));
        let truth = match truth_path.is_file() {
            true => Some(vocab.atoms_of_problem(&Vocabulary::load(&domain, &read(truth_path)?).map_err(|e| e.to_string())?).map_err(|e| e.to_string())?),
            false => None,
        };
        let setup = TaskSetup { name: format!("task{n}"), truth };
        let manifest = Manifest::load(&artifacts, &vocab).map_err(|e| e.to_string())?;
        let bound: std::collections::BTreeSet<String> = manifest.behaviors.keys().cloned().collect();
        let (mut scripted_ok, mut learned_ok, mut learned_steps, mut episodes) = (0usize, 0usize, 0u64, 0usize);
        for seed in 0..seeds {
            for state in 0..states {
                let ep = EpisodeSpec { state, seed, noise: 0.0, perturb: 0.0, record: false };
                let s = run_task_episode(&scene, &vocab, &setup, &ep, &config, &mut |_| {})?;
                // Fresh policies per episode: no history or noise stream carried over.
                let mut policies =
                    ManifestPolicies::new(manifest.clone(), &mut TorchLoader).map_err(|e| e.to_string())?.with_seed(seed.wrapping_mul(1000) + state);
                let learned = Learned { perception: None, policies: Some((&mut policies, &bound)) };
                let l = run_task_episode_with(&scene, &vocab, &setup, &ep, &config, &mut |_| {}, learned)?;
                for seg in &l.report.trace.demo.segments {
                    if manifest.behaviors.contains_key(&seg.behavior) {
                        let c = calls.entry(seg.behavior.clone()).or_default();
                        c.0 += 1;
                        c.1 += usize::from(seg.finished != Some(false));
                    }
                }
                if !l.success && failures.len() < 20 && !failures.iter().any(|(t, _): &(u32, String)| *t == n) {
                    failures.push((n, format!("task{n} state {state} seed {seed}: {}", explain_failure(&l))));
                }
                episodes += 1;
                scripted_ok += usize::from(s.success);
                learned_ok += usize::from(l.success);
                learned_steps += l.report.steps;
            }
        }
        let pct = |k: usize| 100.0 * k as f64 / episodes.max(1) as f64;
        let ratio = if scripted_ok == 0 { f64::NAN } else { learned_ok as f64 / scripted_ok as f64 };
        println!(
            "{:<8} {:>10} {:>12.1} {:>10.1} {:>10.2} {:>14.1}",
            format!("task{n}"),
            episodes,
            pct(scripted_ok),
            pct(learned_ok),
            ratio,
            learned_steps as f64 / episodes.max(1) as f64
        );
    }
    println!();
    println!("{:<24} {:>8} {:>16}", "learned behavior", "calls", "reported done %");
    for (b, (n, done)) in &calls {
        println!("{:<24} {:>8} {:>16.1}", b, n, 100.0 * *done as f64 / (*n).max(1) as f64);
    }
    for (_, f) in &failures {
        println!("{f}");
    }
    println!("({:.0} s)", t0.elapsed().as_secs_f64());
    Ok(())
}

#[cfg(not(feature = "torch"))]
fn main() {
    eprintln!("the tasks example needs the `torch` feature: cargo run --release -p bladec-policy --features torch --example tasks -- SCENE_DIR ARTIFACTS");
    std::process::exit(2);
}
