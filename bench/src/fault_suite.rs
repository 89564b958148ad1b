//! The runtime's fault-injection suite: every shipped task (domains/*/
//! problems/*.bpddl, with domains/*/truth/<task>.bpddl as the true initial
//! state where present) under each fault of the symbolic environment, N
//! seeded episodes each, printed as a Markdown table.
//!
//! Usage: `fault-suite [--episodes N] [--rate P] [--seed S] [DOMAINS-DIR]`.

use bladec_runtime::testing::{evaluate, EvalConfig};
use bladec_runtime::testing::{FaultKind, Faults};
use bladec_runtime::ExecutorConfig;
use bladec_runtime::Vocabulary;
use std::path::{Path, PathBuf};
use std::time::Instant;

fn sorted(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir).map(|r| r.filter_map(|e| e.ok().map(|e| e.path())).collect()).unwrap_or_default();
    v.sort();
    v
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut episodes = 100usize;
    let mut rate = 0.1f64;
    let mut seed = 0u64;
    let mut root = PathBuf::from("domains");
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--episodes" => episodes = args.next().ok_or("--episodes needs a value")?.parse()?,
            "--rate" => rate = args.next().ok_or("--rate needs a value")?.parse()?,
            "--seed" => seed = args.next().ok_or("--seed needs a value")?.parse()?,
            _ if a.starts_with('-') => return Err(format!("unknown flag {a}").into()),
            _ => root = PathBuf::from(a),
        }
    }
    let faults = [FaultKind::None, FaultKind::Fail, FaultKind::Perturb, FaultKind::Flip];
    println!("{episodes} episodes per cell, fault rate {rate}, seed {seed}; each cell: success % / mean replans / mean steps\n");
    print!("| task |");
    for f in faults {
        print!(" {} |", f.name());
    }
    println!("\n|---|{}", "---:|".repeat(faults.len()));
    let t0 = Instant::now();
    let mut total = 0usize;
    for domain_dir in sorted(&root) {
        let domain_file = domain_dir.join("domain.bpddl");
        let Ok(domain_src) = std::fs::read_to_string(&domain_file) else { continue };
        for problem in sorted(&domain_dir.join("problems")) {
            let name = format!(
                "{}/{}",
                domain_dir.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default(),
                problem.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default()
            );
            let vocab = std::sync::Arc::new(Vocabulary::load(&domain_src, &std::fs::read_to_string(&problem)?).map_err(|e| format!("{name}: {e}"))?);
            let truth_file = domain_dir.join("truth").join(problem.file_name().unwrap_or_default());
            let truth = match std::fs::read_to_string(&truth_file) {
                Ok(src) => Some(vocab.atoms_of_problem(&Vocabulary::load(&domain_src, &src).map_err(|e| format!("{}: {e}", truth_file.display()))?)?),
                Err(_) => None,
            };
            print!("| {name} |");
            for kind in faults {
                let config = EvalConfig {
                    episodes,
                    seed,
                    faults: Faults { kind, rate: if kind == FaultKind::None { 0.0 } else { rate } },
                    executor: ExecutorConfig::default(),
                    truth: truth.clone(),
                    events: vec![],
                };
                let s = evaluate(&vocab, &config, |_, _| {})?;
                total += episodes;
                print!(" {:.0}% / {:.2} / {:.2} |", s.success_rate * 100.0, s.mean_replans, s.mean_steps);
            }
            println!();
        }
    }
    println!("\n{total} episodes in {:.2} s", t0.elapsed().as_secs_f64());
    Ok(())
}
