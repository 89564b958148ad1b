//! Tasks run by learned skills (feature `torch`): a scene's tasks through the
//! simulator and the runtime's executor, over initial states x seeds, with
//! the scripted controllers and, in the same run, with the diffusion
//! policies an `artifacts.toml` binds (behaviors it does not bind stay
//! scripted; perception is the scene's ground truth in both), and, when
//! the manifests bind classifiers, both again with learned perception (the
//! four settings). Prints one row per task (success of each, learned /
//! scripted) and one per learned
//! behavior (calls, and how many reported done before their step budget),
//! then the first failed learned episode of each task, explained:
//!
//! `cargo run --release -p bladec-policy --features torch --example tasks -- domains/calvin OUT/artifacts.toml [MORE.toml ...] [--tasks 1,2,3,6] [--states 20] [--seeds 3]`
//!
//! Several manifests are merged (`bladec_runtime::manifests`), so a policy
//! manifest beside a classifier manifest runs learned policies with learned
//! perception.

#[cfg(feature = "torch")]
fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}

#[cfg(feature = "torch")]
fn run() -> Result<(), String> {
    use bladec_runtime::bindings::{ManifestPerception, ManifestPolicies};
    use bladec_runtime::manifest::Binding;
    use bladec_runtime::torch::TorchLoader;
    use bladec_runtime::Vocabulary;
    use bladec_sim::episode::{explain_failure, run_task_episode_with, sim_executor_config, Learned, TaskSetup};
    use bladec_sim::{EpisodeSpec, SceneSpec};
    use std::collections::BTreeMap;
    use std::path::PathBuf;

    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: tasks SCENE_DIR ARTIFACTS [MORE_ARTIFACTS ...] [--tasks 1,2,3,6] [--states 20] [--seeds 3]";
    let positional: Vec<PathBuf> = args.iter().take_while(|a| !a.starts_with("--")).map(PathBuf::from).collect();
    let (dir, artifacts) = match positional.split_first() {
        Some((d, a)) if !a.is_empty() => (d.clone(), a.to_vec()),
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
    // The settings run: policies scripted or learned, perception ground
    // truth or the merged manifests' classifiers (when they bind any).
    let mut settings = vec![("scripted", false, false), ("learned", true, false)];
    let mut header = format!("{:<8} {:>9} {:>12} {:>11} {:>7}", "task", "episodes", "scripted %", "learned %", "ratio");
    let with_classifiers = {
        let first = tasks.first().ok_or("--tasks names no task")?;
        let vocab = Vocabulary::load(&domain, &read(dir.join(format!("problems/task{first}.bpddl")))?).map_err(|e| format!("task{first}: {e}"))?;
        let m = bladec_runtime::manifests::load(&artifacts, &vocab).map_err(|e| e.to_string())?;
        m.predicates.values().any(|b| matches!(b, Binding::Model(_)))
    };
    if with_classifiers {
        settings.push(("scripted+classifiers", false, true));
        settings.push(("learned+classifiers", true, true));
        header = format!("{header} {:>14} {:>14} {:>7}", "scr+class. %", "lrn+class. %", "ratio");
    }
    println!("{header}");
    // Per learned behavior: calls, finished (done before the budget).
    let mut calls: BTreeMap<String, (usize, usize)> = BTreeMap::new();
    // The first failed learned episode of each task and setting, explained.
    let mut failures: Vec<(u32, &str, String)> = Vec::new();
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
        let manifest = bladec_runtime::manifests::load(&artifacts, &vocab).map_err(|e| e.to_string())?;
        let bound: std::collections::BTreeSet<String> = manifest.behaviors.keys().cloned().collect();
        let mut perception =
            if with_classifiers { Some(ManifestPerception::new(manifest.clone(), &vocab, &mut TorchLoader).map_err(|e| e.to_string())?) } else { None };
        let mut ok = vec![0usize; settings.len()];
        let mut episodes = 0usize;
        for seed in 0..seeds {
            for state in 0..states {
                let ep = EpisodeSpec { state, seed, noise: 0.0, perturb: 0.0, record: false };
                for (k, &(name, learned_policies, classifiers)) in settings.iter().enumerate() {
                    // Fresh policies per episode: no history or noise stream carried over.
                    let mut policies = match learned_policies {
                        true => Some(
                            ManifestPolicies::new(manifest.clone(), &mut TorchLoader).map_err(|e| e.to_string())?.with_seed(seed.wrapping_mul(1000) + state),
                        ),
                        false => None,
                    };
                    let learned = Learned {
                        perception: match (classifiers, perception.as_mut()) {
                            (true, Some(p)) => Some(p as &mut dyn bladec_runtime::Perception),
                            _ => None,
                        },
                        policies: policies.as_mut().map(|p| (p as &mut dyn bladec_runtime::Policies, &bound)),
                    };
                    let e = run_task_episode_with(&scene, &vocab, &setup, &ep, &config, &mut |_| {}, learned)?;
                    if learned_policies {
                        for seg in &e.report.trace.demo.segments {
                            if manifest.behaviors.contains_key(&seg.behavior) {
                                let c = calls.entry(seg.behavior.clone()).or_default();
                                c.0 += 1;
                                c.1 += usize::from(seg.finished != Some(false));
                            }
                        }
                    }
                    if !e.success && k > 0 && !failures.iter().any(|(t, s, _)| *t == n && *s == name) {
                        failures.push((n, name, format!("task{n} {name} state {state} seed {seed}: {}", explain_failure(&e))));
                    }
                    ok[k] += usize::from(e.success);
                }
                episodes += 1;
            }
        }
        let pct = |k: usize| 100.0 * k as f64 / episodes.max(1) as f64;
        let ratio = |a: usize, b: usize| if b == 0 { f64::NAN } else { a as f64 / b as f64 };
        let mut row = format!("{:<8} {:>9} {:>12.1} {:>11.1} {:>7.2}", format!("task{n}"), episodes, pct(ok[0]), pct(ok[1]), ratio(ok[1], ok[0]));
        if settings.len() == 4 {
            row = format!("{row} {:>14.1} {:>14.1} {:>7.2}", pct(ok[2]), pct(ok[3]), ratio(ok[3], ok[2]));
        }
        println!("{row}");
    }
    println!();
    println!("{:<24} {:>8} {:>16}", "learned behavior", "calls", "reported done %");
    for (b, (n, done)) in &calls {
        println!("{:<24} {:>8} {:>16.1}", b, n, 100.0 * *done as f64 / (*n).max(1) as f64);
    }
    println!();
    for (_, _, f) in &failures {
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
