//! The simulator commands: `bladec run` (one episode, a progress line per
//! behavior, its trace and optionally a replay page) and `bladec sim eval`
//! (tasks over initial states x seeds in Table 1's layout, `--format json`
//! as `{"tasks": [{"task", "category", "episodes", "successes",
//! "success_rate", "mean_replans", "mean_steps"}]}`, and the noise plot).
//! `bladec sim demos` writes play-like demonstrations.

use super::load::domain_and_problem;
use super::{EXIT_ERRORS, EXIT_OK, EXIT_USAGE};
use crate::{Format, Io};
use bladec_runtime::Vocabulary;
use bladec_sim::episode::{category_of, explain_failure, run_task_episode_with, sim_executor_config, Learned, TaskSetup};
use bladec_sim::evaluate::{evaluate_task_with, noise_plot, table, EvalOptions, TaskEval, TaskSpec, Variant};
use bladec_sim::{EpisodeSpec, SceneSpec};
use clap::{Args, Subcommand};
use std::path::{Path, PathBuf};

#[derive(Args)]
pub struct SceneArg {
    /// A scene name under `domains/` (`calvin`) or a scene file; the domain
    /// is the `domain.bpddl` beside it, the tasks its `problems/task*.bpddl`.
    #[arg(long, default_value = "calvin")]
    pub scene: String,
}

#[derive(Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub scene: SceneArg,
    /// Task number (`problems/taskN.bpddl`).
    #[arg(long)]
    pub task: u32,
    /// Seed of the gripper's start and of perception noise.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Which sampled initial state.
    #[arg(long, default_value_t = 0)]
    pub state: u64,
    /// Probability that a perceived fluent atom is flipped.
    #[arg(long, default_value_t = 0.0)]
    pub noise: f64,
    /// Probability of each of the scene's scripted perturbations for this
    /// task (the paper's: a person moves the kettle out of the sink, closes
    /// the drawer); in a scene without any, that a person disturbs the
    /// scene as a behavior starts.
    #[arg(long, default_value_t = 0.0)]
    pub perturb: f64,
    /// Where to write the execution trace (demo-trace JSON).
    #[arg(long, default_value = "trace.json")]
    pub trace: PathBuf,
    /// Also write a frame-by-frame replay page (HTML) here.
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// Learned artifacts (an artifacts.toml): its classifiers perceive from
    /// the depth camera's clouds, its policies drive their behaviors; what
    /// it does not bind stays ground truth or scripted.
    #[arg(long)]
    pub artifacts: Option<PathBuf>,
}

#[derive(Subcommand)]
pub enum SimCommand {
    /// Evaluate tasks over initial states x seeds (Table 1 layout).
    Eval(SimEvalArgs),
    /// Write play-like demonstrations: traces, proprioception, features.
    Demos(DemosArgs),
}

#[derive(Args)]
pub struct DemosArgs {
    #[command(flatten)]
    pub scene: SceneArg,
    /// How many demos.
    #[arg(long, default_value_t = 100)]
    pub n: u64,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output directory: per demo DEMO.json (demo trace), DEMO.proprio.csv,
    /// DEMO.features.jsonl and, from a scene with a depth camera,
    /// DEMO.frames.parquet, DEMO.clouds.parquet and DEMO.truth.parquet.
    #[arg(short, long, default_value = "demos")]
    pub out: PathBuf,
    /// Record point clouds and ground truth every this many frames (and at
    /// every annotated segment boundary); 0: none.
    #[arg(long, default_value_t = 5)]
    pub perceive_every: u32,
    #[arg(long, default_value_t = 3)]
    pub min_behaviors: usize,
    #[arg(long, default_value_t = 6)]
    pub max_behaviors: usize,
    /// Largest shift of an annotated segment boundary, in frames.
    #[arg(long, default_value_t = 6)]
    pub boundary_noise: u64,
}

#[derive(Args)]
pub struct SimEvalArgs {
    #[command(flatten)]
    pub scene: SceneArg,
    /// Task numbers (default: every `problems/task*.bpddl`).
    #[arg(long, value_delimiter = ',')]
    pub tasks: Vec<u32>,
    #[arg(long, default_value_t = 20)]
    pub states: u64,
    #[arg(long, default_value_t = 3)]
    pub seeds: u64,
    /// Probability that a perceived fluent atom is flipped.
    #[arg(long, default_value_t = 0.0)]
    pub noise: f64,
    /// Probability of each of the scene's scripted perturbations per task
    /// (the paper's real-world ones); in a scene without any, that a person
    /// disturbs the scene as a behavior starts (closes an open drawer or
    /// door, moves a block elsewhere).
    #[arg(long, default_value_t = 0.0)]
    pub perturb: f64,
    /// Write an SVG of success rate against these noise levels (runs each).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    #[arg(long, value_delimiter = ',', default_value = "0,0.01,0.02,0.05,0.1")]
    pub noise_levels: Vec<f64>,
    #[arg(long, value_enum, default_value = "human")]
    pub format: Format,
    /// Learned artifacts (an artifacts.toml), as for `bladec run`.
    #[arg(long)]
    pub artifacts: Option<PathBuf>,
}

/// `bladec eval --env sim ...` is `bladec sim eval ...`: the symbolic
/// evaluation's arguments (a domain and a problem) do not apply to the
/// simulator, which reads its scene's tasks.
pub fn route_eval_env_sim(args: Vec<std::ffi::OsString>) -> Vec<std::ffi::OsString> {
    let is_sim =
        |k: usize| args.get(k).is_some_and(|a| a == "--env") && args.get(k + 1).is_some_and(|a| a == "sim") || args.get(k).is_some_and(|a| a == "--env=sim");
    if args.get(1).is_none_or(|a| a != "eval") {
        return args;
    }
    let Some(k) = (2..args.len()).find(|&k| is_sim(k)) else { return args };
    let width = if args[k] == "--env=sim" { 1 } else { 2 };
    let mut out: Vec<std::ffi::OsString> = vec![args[0].clone(), "sim".into(), "eval".into()];
    out.extend(args[2..k].iter().cloned());
    out.extend(args[k + width..].iter().cloned());
    out
}

struct Scene {
    spec: SceneSpec,
    dir: PathBuf,
}

fn scene(arg: &SceneArg, io: &mut Io) -> Result<Scene, u8> {
    let path = if arg.scene.ends_with(".toml") || arg.scene.contains('/') {
        PathBuf::from(&arg.scene)
    } else {
        Path::new("domains").join(&arg.scene).join("scene.toml")
    };
    let spec = SceneSpec::load(&path).map_err(|e| {
        let _ = writeln!(io.err, "error: {e}");
        if !path.exists() {
            let shipped = shipped_scenes();
            if !shipped.is_empty() {
                let _ = writeln!(io.err, "help: scenes under domains/: {}; or give a path to a scene.toml", shipped.join(", "));
            }
        }
        EXIT_USAGE
    })?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_else(|| PathBuf::from("."));
    Ok(Scene { spec, dir })
}

/// Names of the folders under `domains/` that hold a scene, sorted.
fn shipped_scenes() -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir("domains")
        .into_iter()
        .flatten()
        .flatten()
        .filter(|e| e.path().join("scene.toml").is_file())
        .filter_map(|e| e.file_name().into_string().ok())
        .collect();
    names.sort();
    names
}

/// One problem of a task and, from `truth/STEM.bpddl` when there is one,
/// the true initial state (a task whose robot does not know it: partial
/// observability) and the truth problem's own vocabulary (where demos start).
fn variant(scene: &Scene, stem: &str, io: &mut Io) -> Result<(Variant, Option<Vocabulary>), u8> {
    let problem = scene.dir.join("problems").join(format!("{stem}.bpddl"));
    let domain = scene.dir.join("domain.bpddl");
    let loaded = domain_and_problem(&domain, &problem, io)?;
    let vocab = Vocabulary::new(loaded.domain, loaded.problem);
    let truth_file = scene.dir.join("truth").join(format!("{stem}.bpddl"));
    let (truth, truth_vocab) = if truth_file.exists() {
        let t = domain_and_problem(&domain, &truth_file, io)?;
        let tv = Vocabulary::new(t.domain, t.problem);
        match bladec_runtime::eval::truth_from(&vocab, &tv) {
            Ok(atoms) => (Some(atoms), Some(tv)),
            Err(e) => {
                let _ = writeln!(io.err, "error: {}: {e}", truth_file.display());
                let _ = writeln!(io.err, "help: the true initial state must declare the same objects as {}", problem.display());
                return Err(EXIT_USAGE);
            }
        }
    } else {
        (None, None)
    };
    let label = stem.split_once('-').map(|(_, l)| l.to_string()).unwrap_or_default();
    Ok((Variant { label, vocab, truth }, truth_vocab))
}

/// Task `n`: `problems/taskN.bpddl` and its variations `problems/taskN-*.bpddl`
/// (sorted), each with the truth beside it; also the vocabularies demos start from.
fn task_with_starts(scene: &Scene, n: u32, io: &mut Io) -> Result<(TaskSpec, Vec<Vocabulary>), u8> {
    let main = format!("task{n}");
    let problem = scene.dir.join("problems").join(format!("{main}.bpddl"));
    if !problem.exists() {
        let _ = writeln!(io.err, "error: task {n} of scene `{}`: {} does not exist", scene.spec.name, problem.display());
        return Err(EXIT_USAGE);
    }
    let category = std::fs::read_to_string(&problem).map(|t| category_of(&t)).unwrap_or_default();
    let mut stems = vec![main.clone()];
    let mut more: Vec<String> = std::fs::read_dir(scene.dir.join("problems"))
        .into_iter()
        .flatten()
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter_map(|f| f.strip_suffix(".bpddl").filter(|s| s.strip_prefix(&main).is_some_and(|r| r.starts_with('-'))).map(str::to_string))
        .collect();
    more.sort();
    stems.extend(more);
    let (mut variants, mut starts) = (Vec::new(), Vec::new());
    for stem in &stems {
        let (v, truth_vocab) = variant(scene, stem, io)?;
        let names = |v: &Vocabulary| (0..v.num_objects() as u32).map(|o| v.object_name(bladec_compiler::ir::ObjectId(o))).collect::<Vec<_>>();
        if let Some(first) = variants.first() {
            let first: &Variant = first;
            if names(&first.vocab) != names(&v.vocab) {
                let _ = writeln!(io.err, "error: problems/{stem}.bpddl declares other objects than problems/{main}.bpddl");
                let _ = writeln!(io.err, "help: the variations of a task declare the same objects in the same order");
                return Err(EXIT_USAGE);
            }
        }
        starts.push(match truth_vocab {
            Some(tv) => tv,
            None => {
                let again = variant(scene, stem, io)?.0;
                again.vocab
            }
        });
        variants.push(v);
    }
    Ok((TaskSpec { name: main, category, variants }, starts))
}

fn task(scene: &Scene, n: u32, io: &mut Io) -> Result<TaskSpec, u8> {
    task_with_starts(scene, n, io).map(|t| t.0)
}

fn all_tasks(scene: &Scene) -> Vec<u32> {
    let mut out: Vec<u32> = std::fs::read_dir(scene.dir.join("problems"))
        .map(|rd| {
            rd.filter_map(|e| e.ok())
                // `task4.bpddl`; variations (`task4-blue.bpddl`) belong to their task.
                .filter_map(|e| e.file_name().to_str().and_then(|n| n.strip_prefix("task")?.strip_suffix(".bpddl")?.parse().ok()))
                .collect()
        })
        .unwrap_or_default();
    out.sort_unstable();
    out
}

fn write(path: &Path, text: &str, io: &mut Io) -> Result<(), u8> {
    crate::atomic::write(path, text.as_bytes()).map_err(|e| {
        let _ = writeln!(io.err, "error: cannot write {}: {e}", path.display());
        EXIT_USAGE
    })
}

fn check_noise(p: f64, io: &mut Io) -> Result<(), u8> {
    if (0.0..=1.0).contains(&p) {
        return Ok(());
    }
    let _ = writeln!(io.err, "error: --noise and --perturb must be probabilities in [0, 1], got {p}");
    Err(EXIT_USAGE)
}

pub fn run(args: &RunArgs, io: &mut Io) -> u8 {
    match run_inner(args, io) {
        Ok(code) | Err(code) => code,
    }
}

fn run_inner(args: &RunArgs, io: &mut Io) -> Result<u8, u8> {
    check_noise(args.noise, io)?;
    let scene = scene(&args.scene, io)?;
    let t = task(&scene, args.task, io)?;
    check_noise(args.perturb, io)?;
    let ep = EpisodeSpec { state: args.state, seed: args.seed, noise: args.noise, perturb: args.perturb, record: args.record.is_some() };
    let _ = writeln!(io.out, "{} {} ({}), state {}, seed {}", scene.spec.name, t.name, t.category, args.state, args.seed);
    let mut k = 0;
    let v = t.variant(args.state);
    if !v.label.is_empty() {
        let _ = writeln!(io.out, "variation: {} (problems/{}-{}.bpddl)", v.label, t.name, v.label);
    }
    let setup = TaskSetup { name: t.name.clone(), truth: v.truth.clone() };
    let mut stack = match &args.artifacts {
        Some(path) => Some(super::artifacts::load(path, &v.vocab, io)?),
        None => None,
    };
    let out = &mut *io.out;
    let e = run_task_episode_with(
        &scene.spec,
        &v.vocab,
        &setup,
        &ep,
        &sim_executor_config(),
        &mut |b| {
            k += 1;
            let _ = writeln!(out, "[{k}] {b}");
            let _ = out.flush();
        },
        learned(&mut stack),
    );
    let e = match e {
        Ok(e) => e,
        Err(m) => {
            let _ = writeln!(io.err, "error: {m}");
            return Err(EXIT_USAGE);
        }
    };
    for s in &e.report.trace.segments {
        if !s.finished {
            let _ = writeln!(io.out, "  ({} {}) did not finish within its step budget (frames {}..{})", s.behavior, s.args.join(" "), s.start, s.end);
        }
    }
    for f in &e.report.trace.faults {
        let _ = writeln!(io.out, "  perturbation: {f}");
    }
    let verdict = if e.success { "success".to_string() } else { format!("failure: {}", explain_failure(&e)) };
    let _ = writeln!(io.out, "{verdict}; {} replans, {} steps, {} physics steps", e.report.replans, e.report.steps, e.physics_steps);
    let text = serde_json::to_string_pretty(&e.report.trace).unwrap_or_default() + "\n";
    write(&args.trace, &text, io)?;
    let _ = writeln!(io.out, "trace: {}", args.trace.display());
    if let (Some(path), Some(frames)) = (&args.record, &e.recording) {
        let marks: Vec<(u64, String)> = e.report.trace.segments.iter().map(|s| (s.start, format!("({} {})", s.behavior, s.args.join(" ")))).collect();
        let page = bladec_sim::record::html(&scene.spec, frames, &marks, &format!("{} {} state {} seed {}", scene.spec.name, t.name, args.state, args.seed));
        write(path, &page, io)?;
        let _ = writeln!(io.out, "replay: {} ({} frames)", path.display(), frames.len());
    }
    Ok(if e.success { EXIT_OK } else { EXIT_ERRORS })
}

pub fn sim(cmd: &SimCommand, io: &mut Io) -> u8 {
    let r = match cmd {
        SimCommand::Eval(a) => eval(a, io),
        SimCommand::Demos(a) => demos(a, io),
    };
    match r {
        Ok(code) | Err(code) => code,
    }
}

/// The learned parts of an episode from what `--artifacts` loaded.
fn learned(stack: &mut Option<super::artifacts::Learned>) -> Learned<'_> {
    match stack {
        Some(s) => Learned {
            perception: Some(&mut *s.perception),
            policies: s.policies.as_mut().map(|(p, bound)| (&mut **p as &mut dyn bladec_runtime::Policies, &*bound)),
        },
        None => Learned::default(),
    }
}

fn evaluate_all(scene: &Scene, tasks: &[TaskSpec], opts: &EvalOptions, artifacts: Option<&Path>, io: &mut Io) -> Result<Vec<TaskEval>, u8> {
    let mut out = Vec::new();
    for t in tasks {
        let mut stack = match artifacts {
            Some(path) => Some(super::artifacts::load(path, &t.variants[0].vocab, io)?),
            None => None,
        };
        match evaluate_task_with(&scene.spec, t, opts, &mut learned(&mut stack), |_, _| {}) {
            Ok(e) => out.push(e),
            Err(m) => {
                let _ = writeln!(io.err, "error: {m}");
                return Err(EXIT_USAGE);
            }
        }
    }
    Ok(out)
}

fn eval(args: &SimEvalArgs, io: &mut Io) -> Result<u8, u8> {
    check_noise(args.noise, io)?;
    for &p in &args.noise_levels {
        check_noise(p, io)?;
    }
    let scene = scene(&args.scene, io)?;
    let numbers = if args.tasks.is_empty() { all_tasks(&scene) } else { args.tasks.clone() };
    let tasks = numbers.iter().map(|&n| task(&scene, n, io)).collect::<Result<Vec<_>, _>>()?;
    check_noise(args.perturb, io)?;
    let opts = EvalOptions { states: args.states, seeds: args.seeds, noise: args.noise, perturb: args.perturb, executor: sim_executor_config() };
    let evals = evaluate_all(&scene, &tasks, &opts, args.artifacts.as_deref(), io)?;
    let steps: u64 = evals.iter().map(|e| e.physics_steps).sum();
    let secs: f64 = evals.iter().map(|e| e.physics_time.as_secs_f64()).sum();
    match args.format {
        Format::Json => {
            let results: Vec<_> = evals.iter().map(|e| &e.result).collect();
            let _ = writeln!(io.out, "{}", serde_json::json!({ "tasks": results }));
        }
        Format::Human => {
            let _ = writeln!(
                io.out,
                "scene {}: {} initial states x {} seeds per task, perception {}, perturbation rate {}",
                scene.spec.name,
                args.states,
                args.seeds,
                match &args.artifacts {
                    Some(a) => format!("learned ({})", a.display()),
                    None => format!("ground truth with noise {}", args.noise),
                },
                args.perturb
            );
            let _ = write!(io.out, "{}", table(&evals));
            for e in &evals {
                for f in &e.result.failures {
                    let _ = writeln!(io.out, "failed: {} {f}", e.result.task);
                }
            }
            let _ = writeln!(
                io.out,
                "episodes ran {steps} physics steps in {secs:.1} s ({:.0} steps/s including perception and control)",
                steps as f64 / secs.max(1e-9)
            );
        }
    }
    if let Some(path) = &args.plot {
        let mut series: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
        for &p in &args.noise_levels {
            let evals = evaluate_all(&scene, &tasks, &EvalOptions { noise: p, ..opts.clone() }, args.artifacts.as_deref(), io)?;
            for e in &evals {
                let name = format!("{} ({})", e.result.task, e.result.category);
                match series.iter_mut().find(|s| s.0 == name) {
                    Some(s) => s.1.push((p, e.result.success_rate)),
                    None => series.push((name, vec![(p, e.result.success_rate)])),
                }
            }
        }
        let svg = noise_plot(&format!("{}: success rate against perception noise ({} states x {} seeds)", scene.spec.name, args.states, args.seeds), &series);
        write(path, &svg, io)?;
        if args.format == Format::Human {
            let _ = writeln!(io.out, "plot: {}", path.display());
        }
    }
    Ok(EXIT_OK)
}

fn demos(args: &DemosArgs, io: &mut Io) -> Result<u8, u8> {
    if args.min_behaviors == 0 || args.min_behaviors > args.max_behaviors {
        let _ = writeln!(io.err, "error: need 1 <= --min-behaviors <= --max-behaviors, got {} and {}", args.min_behaviors, args.max_behaviors);
        return Err(EXIT_USAGE);
    }
    let scene = scene(&args.scene, io)?;
    // Demos start from every variation's true initial state.
    let mut vocabs = Vec::new();
    for n in all_tasks(&scene) {
        vocabs.extend(task_with_starts(&scene, n, io)?.1);
    }
    if vocabs.is_empty() {
        let _ = writeln!(io.err, "error: scene `{}` has no problems/task*.bpddl to start demos from", scene.spec.name);
        return Err(EXIT_USAGE);
    }
    if let Err(e) = std::fs::create_dir_all(&args.out) {
        let _ = writeln!(io.err, "error: cannot create {}: {e}", args.out.display());
        return Err(EXIT_USAGE);
    }
    let opts = bladec_sim::demos::DemoOptions {
        min_behaviors: args.min_behaviors,
        max_behaviors: args.max_behaviors,
        boundary_noise: args.boundary_noise,
        perceive_every: args.perceive_every,
        ..Default::default()
    };
    let (mut segments, mut frames) = (0usize, 0u64);
    let t0 = std::time::Instant::now();
    // Demos are independent: generated in parallel chunks, written in order.
    let chunk = (rayon::current_num_threads() * 2) as u64;
    let mut next = 0u64;
    while next < args.n {
        let ids: Vec<u64> = (next..(next + chunk).min(args.n)).collect();
        next += ids.len() as u64;
        use rayon::prelude::*;
        let made: Vec<Result<bladec_sim::demos::Demo, String>> =
            ids.par_iter().map(|&i| bladec_sim::demos::generate(&scene.spec, &vocabs, args.seed, i, &opts)).collect();
        for (&i, d) in ids.iter().zip(made) {
            write_demo(&args.out, i, args.n, d, &mut segments, &mut frames, io)?;
        }
    }
    let _ = writeln!(io.out, "{} demos, {segments} segments, {frames} frames in {} ({:.1} s)", args.n, args.out.display(), t0.elapsed().as_secs_f64());
    Ok(EXIT_OK)
}

/// Writes demo `i`'s files (or reports why it could not be made).
fn write_demo(out: &Path, i: u64, n: u64, d: Result<bladec_sim::demos::Demo, String>, segments: &mut usize, frames: &mut u64, io: &mut Io) -> Result<(), u8> {
    let d = match d {
        Ok(d) => d,
        Err(m) => {
            let _ = writeln!(io.err, "error: demo {i}: {m}");
            return Err(EXIT_USAGE);
        }
    };
    let stem = out.join(&d.trace.id);
    let csv = d.proprio_csv();
    let mut jsonl = String::new();
    for f in &d.features {
        jsonl.push_str(&f.to_string());
        jsonl.push('\n');
    }
    write(&stem.with_extension("json"), &(serde_json::to_string_pretty(&d.trace).unwrap_or_default() + "\n"), io)?;
    write(&stem.with_extension("proprio.csv"), &csv, io)?;
    write(&stem.with_extension("features.jsonl"), &jsonl, io)?;
    if !d.clouds.is_empty() {
        use bladec_demo::observations::{encode_clouds, encode_frames, encode_truth};
        for (suffix, bytes) in
            [("frames.parquet", encode_frames(&d.frames)), ("clouds.parquet", encode_clouds(&d.clouds)), ("truth.parquet", encode_truth(&d.truth))]
        {
            let path = stem.with_extension(suffix);
            let bytes = bytes.map_err(|e| {
                let _ = writeln!(io.err, "error: demo {i}: cannot encode {}: {e}", path.display());
                EXIT_USAGE
            })?;
            crate::atomic::write(&path, &bytes).map_err(|e| {
                let _ = writeln!(io.err, "error: cannot write {}: {e}", path.display());
                EXIT_USAGE
            })?;
        }
    }
    *segments += d.trace.segments.len();
    *frames += u64::from(d.trace.frames);
    if (i + 1) % 100 == 0 {
        let _ = writeln!(io.err, "{} / {n} demos", i + 1);
    }
    Ok(())
}
