//! The paper's evaluation in the simulator: each task over initial states
//! x seeds, summarised per task and per category in Table 1's layout
//! (success rate mean +- std over seeds, replans, steps), and the success
//! rate against perception noise as an SVG plot. No IO: callers print and
//! write what these return.

use crate::episode::{explain_failure, run_task_episode_with, EpisodeSpec, Learned, SimEpisode, TaskResult, TaskSetup};
use crate::scene::SceneSpec;
use bladec_runtime::AtomSet;
use bladec_runtime::{ExecutorConfig, Vocabulary};
use std::fmt::Write;
use std::time::Duration;

/// One symbolic initial state of a task (the paper's task variations:
/// another block colour, the slider the other way, blocks elsewhere).
#[derive(Debug)]
pub struct Variant {
    /// `""` for the task's own problem, else the file's suffix (`blue` for `task4-blue.bpddl`).
    pub label: String,
    pub vocab: std::sync::Arc<Vocabulary>,
    /// The true initial state when it is not the problem's `:init`.
    pub truth: Option<AtomSet>,
}

/// One task to evaluate: its variants share the objects (same names, same
/// order), so one learned perception serves them all.
#[derive(Debug)]
pub struct TaskSpec {
    pub name: String,
    pub category: String,
    /// At least one; initial state `s` is sampled from variant `s % len`.
    pub variants: Vec<Variant>,
}

impl TaskSpec {
    /// The variant initial state `state` is drawn from.
    pub fn variant(&self, state: u64) -> &Variant {
        &self.variants[(state % self.variants.len().max(1) as u64) as usize]
    }
}

#[derive(Clone, Debug)]
pub struct EvalOptions {
    pub states: u64,
    pub seeds: u64,
    pub noise: f64,
    pub perturb: f64,
    pub executor: ExecutorConfig,
}

/// A task's result with what Table 1 and the speed measurement need.
#[derive(Clone, Debug)]
pub struct TaskEval {
    pub result: TaskResult,
    /// Success rate per seed (over the initial states).
    pub per_seed: Vec<f64>,
    pub physics_steps: u64,
    pub physics_time: Duration,
}

/// Runs `task` over `states x seeds` episodes; `each` sees every episode.
pub fn evaluate_task(scene: &SceneSpec, task: &TaskSpec, opts: &EvalOptions, each: impl FnMut(&EpisodeSpec, &SimEpisode)) -> Result<TaskEval, String> {
    evaluate_task_with(scene, task, opts, &mut Learned::default(), each)
}

/// [`evaluate_task`] with learned parts (see
/// [`crate::episode::run_task_episode_with`]), the same for every episode.
pub fn evaluate_task_with(
    scene: &SceneSpec,
    task: &TaskSpec,
    opts: &EvalOptions,
    learned: &mut Learned<'_>,
    mut each: impl FnMut(&EpisodeSpec, &SimEpisode),
) -> Result<TaskEval, String> {
    let (mut successes, mut replans, mut steps, mut episodes) = (0usize, 0u64, 0u64, 0usize);
    let (mut physics_steps, mut physics_time) = (0u64, Duration::ZERO);
    let mut per_seed = Vec::new();
    let mut failures = Vec::new();
    for seed in 0..opts.seeds {
        let mut ok = 0usize;
        for state in 0..opts.states {
            let ep = EpisodeSpec { state, seed, noise: opts.noise, perturb: opts.perturb, record: false };
            let variant = task.variant(state);
            let setup = TaskSetup { name: task.name.clone(), truth: variant.truth.clone() };
            // Reborrowed per episode (coerced to the episode's shorter lifetime).
            let perception: Option<&mut dyn bladec_runtime::Perception> = match learned.perception.as_mut() {
                Some(p) => Some(&mut **p),
                None => None,
            };
            let policies: Option<(&mut dyn bladec_runtime::Policies, &std::collections::BTreeSet<String>)> = match learned.policies.as_mut() {
                Some((p, bound)) => Some((&mut **p, *bound)),
                None => None,
            };
            let e = run_task_episode_with(scene, &variant.vocab, &setup, &ep, &opts.executor, &mut |_| {}, Learned { perception, policies })
                .map_err(|m| format!("{} (state {state}, seed {seed}): {m}", task.name))?;
            episodes += 1;
            ok += e.success as usize;
            replans += e.report.replans as u64;
            steps += e.report.steps;
            physics_steps += e.physics_steps;
            physics_time += e.physics_time;
            if !e.success {
                failures.push(format!("state {state} seed {seed}: {}", explain_failure(&e)));
            }
            each(&ep, &e);
        }
        successes += ok;
        per_seed.push(ok as f64 / opts.states.max(1) as f64);
    }
    let n = episodes.max(1) as f64;
    let result = TaskResult {
        task: task.name.clone(),
        category: task.category.clone(),
        episodes,
        successes,
        success_rate: successes as f64 / n,
        mean_replans: replans as f64 / n,
        mean_steps: steps as f64 / n,
        failures,
    };
    Ok(TaskEval { result, per_seed, physics_steps, physics_time })
}

fn mean_std(xs: &[f64]) -> (f64, f64) {
    if xs.is_empty() {
        return (0.0, 0.0);
    }
    let m = xs.iter().sum::<f64>() / xs.len() as f64;
    let v = xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / xs.len() as f64;
    (m, v.sqrt())
}

/// Table 1's layout: one row per task, then one per category, success as
/// mean +- std over seeds (percent).
pub fn table(evals: &[TaskEval]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "{:<24} {:<8} {:>16} {:>9} {:>9}", "category", "task", "success (%)", "replans", "steps");
    let row = |s: &mut String, cat: &str, task: &str, per_seed: &[f64], replans: f64, steps: f64| {
        let (m, sd) = mean_std(per_seed);
        let _ = writeln!(s, "{:<24} {:<8} {:>16} {:>9.2} {:>9.1}", cat, task, format!("{:.1} ± {:.1}", m * 100.0, sd * 100.0), replans, steps);
    };
    for e in evals {
        row(&mut s, &e.result.category, &e.result.task, &e.per_seed, e.result.mean_replans, e.result.mean_steps);
    }
    let mut cats: Vec<&str> = Vec::new();
    for e in evals {
        if !cats.contains(&e.result.category.as_str()) {
            cats.push(&e.result.category);
        }
    }
    let _ = writeln!(s, "{}", "-".repeat(70));
    for c in cats {
        let members: Vec<&TaskEval> = evals.iter().filter(|e| e.result.category == c).collect();
        let seeds = members.iter().map(|e| e.per_seed.len()).max().unwrap_or(0);
        let per_seed: Vec<f64> = (0..seeds).map(|k| members.iter().filter_map(|e| e.per_seed.get(k)).sum::<f64>() / members.len() as f64).collect();
        let k = members.len() as f64;
        row(
            &mut s,
            c,
            "all",
            &per_seed,
            members.iter().map(|e| e.result.mean_replans).sum::<f64>() / k,
            members.iter().map(|e| e.result.mean_steps).sum::<f64>() / k,
        );
    }
    s
}

/// An SVG line chart: success rate (y) against perception noise (x), one
/// line per series (`(name, [(noise, rate)])`).
pub fn noise_plot(title: &str, series: &[(String, Vec<(f64, f64)>)]) -> String {
    let (w, h, l, r, t, b) = (640.0, 400.0, 60.0, 170.0, 40.0, 50.0);
    let xmax = series.iter().flat_map(|s| s.1.iter().map(|p| p.0)).fold(0.0f64, f64::max).max(1e-9);
    let px = |x: f64| l + (w - l - r) * x / xmax;
    let py = |y: f64| t + (h - t - b) * (1.0 - y);
    let colors = ["#d62728", "#1f77b4", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2"];
    let mut s = String::new();
    let _ = writeln!(s, r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12">"#);
    let _ = writeln!(s, r#"<rect width="{w}" height="{h}" fill="white"/>"#);
    let _ = writeln!(s, r#"<text x="{}" y="22" text-anchor="middle" font-size="14">{}</text>"#, (l + w - r) / 2.0, xml(title));
    for k in 0..=5 {
        let y = k as f64 / 5.0;
        let _ = writeln!(
            s,
            r##"<line x1="{l}" y1="{0}" x2="{1}" y2="{0}" stroke="#ddd"/><text x="{2}" y="{3}" text-anchor="end">{4}%</text>"##,
            py(y),
            w - r,
            l - 6.0,
            py(y) + 4.0,
            (y * 100.0) as u32
        );
    }
    let mut xs: Vec<f64> = series.iter().flat_map(|s| s.1.iter().map(|p| p.0)).collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    for x in &xs {
        let _ = writeln!(s, r#"<text x="{}" y="{}" text-anchor="middle">{x}</text>"#, px(*x), h - b + 18.0);
    }
    let _ = writeln!(
        s,
        r#"<text x="{}" y="{}" text-anchor="middle">perception noise p (probability a fluent atom is flipped)</text>"#,
        (l + w - r) / 2.0,
        h - 10.0
    );
    let _ =
        writeln!(s, r#"<line x1="{l}" y1="{t}" x2="{l}" y2="{0}" stroke="black"/><line x1="{l}" y1="{0}" x2="{1}" y2="{0}" stroke="black"/>"#, h - b, w - r);
    for (i, (name, pts)) in series.iter().enumerate() {
        let c = colors[i % colors.len()];
        let path: Vec<String> = pts.iter().map(|(x, y)| format!("{:.1},{:.1}", px(*x), py(*y))).collect();
        let _ = writeln!(s, r#"<polyline fill="none" stroke="{c}" stroke-width="2" points="{}"/>"#, path.join(" "));
        for (x, y) in pts {
            let _ = writeln!(s, r#"<circle cx="{:.1}" cy="{:.1}" r="3" fill="{c}"/>"#, px(*x), py(*y));
        }
        let ly = t + 10.0 + 18.0 * i as f64;
        let _ = writeln!(
            s,
            r#"<line x1="{0}" y1="{ly}" x2="{1}" y2="{ly}" stroke="{c}" stroke-width="2"/><text x="{2}" y="{3}">{4}</text>"#,
            w - r + 10.0,
            w - r + 30.0,
            w - r + 36.0,
            ly + 4.0,
            xml(name)
        );
    }
    s.push_str("</svg>\n");
    s
}

fn xml(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_reports_mean_and_std_over_seeds_per_category() {
        let mk = |task: &str, cat: &str, per_seed: Vec<f64>| TaskEval {
            result: TaskResult {
                task: task.into(),
                category: cat.into(),
                episodes: 4,
                successes: 3,
                success_rate: 0.75,
                mean_replans: 1.0,
                mean_steps: 10.0,
                failures: vec![],
            },
            per_seed,
            physics_steps: 0,
            physics_time: Duration::ZERO,
        };
        let t = table(&[mk("task1", "Abstract Goal", vec![1.0, 0.5]), mk("task2", "Abstract Goal", vec![1.0, 1.0])]);
        assert!(t.contains("task1") && t.contains("75.0 ± 25.0"), "{t}");
        // Category: seeds averaged over tasks (1.0, 0.75): 87.5 +- 12.5.
        assert!(t.lines().last().is_some_and(|l| l.contains("all") && l.contains("87.5 ± 12.5")), "{t}");
    }

    #[test]
    fn plot_has_one_line_per_series() {
        let svg = noise_plot("t", &[("a".into(), vec![(0.0, 1.0), (0.1, 0.5)]), ("b<c".into(), vec![(0.0, 0.9)])]);
        assert_eq!(svg.matches("<polyline").count(), 2);
        assert!(svg.contains("b&lt;c") && svg.ends_with("</svg>\n"));
    }
}
