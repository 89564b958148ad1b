//! The simulator commands: `bladec run` (one episode, a progress line per
//! behavior, its trace and optionally a replay page) and `bladec sim eval`
//! (tasks over initial states x seeds in Table 1's layout, `--format json`
//! as `{"tasks": [{"task", "category", "episodes", "successes",
//! "success_rate", "mean_replans", "mean_steps"}]}`, and the noise plot).
//! `bladec sim demos` writes play-like demonstrations.

use super::eval::OutcomeArgs;
use super::load::texts_and_check;
use super::{EXIT_ERRORS, EXIT_OK, EXIT_USAGE};
use crate::args::{self, OutDir, OutFile};
use crate::scenes::SceneRoot;
use crate::{Format, Io};
use bladec_runtime::Vocabulary;
use bladec_sim::episode::{category_of, explain_failure, run_task_episode_with, sim_executor_config, Learned, TaskSetup};
use bladec_sim::evaluate::{evaluate_task_with, noise_plot, table, EvalOptions, TaskEval, TaskSpec, Variant};
use bladec_sim::{EpisodeSpec, SceneSpec};
use clap::{Args, Subcommand};
use std::path::{Path, PathBuf};

#[derive(Args)]
pub struct SceneArg {
    /// A shipped scene by name (calvin, boil-water, make-tea; built into
    /// bladec) or the path of a `scene.toml` or of its folder, which holds
    /// `domain.bpddl`, `problems/taskN.bpddl` and optionally `truth/taskN.bpddl`.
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
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true, value_parser = args::probability)]
    pub noise: f64,
    /// Probability of each of the scene's scripted perturbations for this
    /// task (the paper's: a person moves the kettle out of the sink, closes
    /// the drawer); in a scene without any, that a person disturbs the
    /// scene as a behavior starts.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true, value_parser = args::probability)]
    pub perturb: f64,
    /// Write the execution trace (demo-trace JSON) here.
    #[arg(long, short, value_name = "FILE", value_parser = args::out_file)]
    pub out: Option<OutFile>,
    /// Also write a frame-by-frame replay page (HTML) here.
    #[arg(long, value_name = "FILE", value_parser = args::out_file)]
    pub record: Option<OutFile>,
    /// Learned artifacts (an artifacts.toml): its classifiers perceive from
    /// the depth camera's clouds, its policies drive their behaviors; what
    /// it does not bind stays ground truth or scripted. Repeatable: the
    /// manifests are used as one (a classifier manifest beside a policy
    /// manifest), and an entry two of them bind is an error.
    #[arg(long, value_name = "FILE")]
    pub artifacts: Vec<PathBuf>,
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
    #[arg(long, default_value_t = 100, allow_negative_numbers = true, value_parser = clap::value_parser!(u64).range(1..=10_000_000))]
    pub n: u64,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output folder (created if missing): per demo DEMO.json (demo trace),
    /// DEMO.proprio.csv, DEMO.features.jsonl and, from a scene with a depth
    /// camera, DEMO.frames.parquet, DEMO.clouds.parquet and
    /// DEMO.truth.parquet. `-o` is kept for folders here (the documented
    /// `sim demos -o DIR`).
    #[arg(short = 'o', long, value_name = "DIR", value_parser = args::out_dir)]
    pub out_dir: OutDir,
    /// Record point clouds and ground truth every this many frames (and at
    /// every annotated segment boundary); 0: none.
    #[arg(long, default_value_t = 5, allow_negative_numbers = true, value_parser = clap::value_parser!(u32).range(0..=1_000_000))]
    pub perceive_every: u32,
    #[arg(long, default_value_t = 3, allow_negative_numbers = true, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub min_behaviors: u32,
    #[arg(long, default_value_t = 6, allow_negative_numbers = true, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub max_behaviors: u32,
    /// Largest shift of an annotated segment boundary, in frames.
    #[arg(long, default_value_t = 6, allow_negative_numbers = true, value_parser = clap::value_parser!(u32).range(0..=100_000))]
    pub boundary_noise: u32,
}

/// The simulator evaluation's options (`bladec sim eval`, `bladec eval --env sim`).
#[derive(Args)]
#[command(next_help_heading = "Simulator (--env sim)")]
pub struct SimEvalOptions {
    #[command(flatten)]
    pub scene: SceneArg,
    /// Task numbers (default: every `problems/task*.bpddl`).
    #[arg(long, value_delimiter = ',')]
    pub tasks: Vec<u32>,
    #[arg(long, default_value_t = 20, allow_negative_numbers = true, value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    pub states: u64,
    #[arg(long, default_value_t = 3, allow_negative_numbers = true, value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    pub seeds: u64,
    /// Probability that a perceived fluent atom is flipped.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true, value_parser = args::probability)]
    pub noise: f64,
    /// Probability of each of the scene's scripted perturbations per task
    /// (the paper's real-world ones); in a scene without any, that a person
    /// disturbs the scene as a behavior starts (closes an open drawer or
    /// door, moves a block elsewhere).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true, value_parser = args::probability)]
    pub perturb: f64,
    /// Write an SVG of success rate against these noise levels (runs each).
    #[arg(long, value_name = "FILE", value_parser = args::out_file)]
    pub plot: Option<OutFile>,
    #[arg(long, value_delimiter = ',', default_value = "0,0.01,0.02,0.05,0.1", allow_negative_numbers = true, value_parser = args::probability)]
    pub noise_levels: Vec<f64>,
    /// Learned artifacts (an artifacts.toml; repeatable), as for `bladec run`.
    #[arg(long, value_name = "FILE")]
    pub artifacts: Vec<PathBuf>,
}

#[derive(Args)]
pub struct SimEvalArgs {
    #[command(flatten)]
    pub options: SimEvalOptions,
    #[command(flatten)]
    pub outcome: OutcomeArgs,
}

struct Scene {
    spec: SceneSpec,
    root: SceneRoot,
}

fn scene(arg: &SceneArg, io: &mut Io) -> Result<Scene, u8> {
    let fail = |io: &mut Io, e: &dyn std::fmt::Display| {
        let _ = writeln!(io.err, "error: {e}");
        EXIT_USAGE
    };
    let root = SceneRoot::resolve(&arg.scene).map_err(|e| fail(io, &e))?;
    let file = match root.file("scene.toml") {
        Ok(Some(f)) => f,
        Ok(None) => return Err(fail(io, &format!("{} does not exist", root.describe("scene.toml")))),
        Err(e) => return Err(fail(io, &e)),
    };
    let spec = SceneSpec::parse(&file.text, Path::new(&file.name)).map_err(|e| fail(io, &e))?;
    Ok(Scene { spec, root })
}

/// A file of the scene that must exist.
fn scene_file(scene: &Scene, rel: &str, io: &mut Io) -> Result<(String, String), u8> {
    match scene.root.file(rel) {
        Ok(Some(f)) => Ok((f.name, f.text)),
        Ok(None) => {
            let _ = writeln!(io.err, "error: scene `{}`: {} does not exist", scene.spec.name, scene.root.describe(rel));
            Err(EXIT_USAGE)
        }
        Err(e) => {
            let _ = writeln!(io.err, "error: {e}");
            Err(EXIT_USAGE)
        }
    }
}

/// One problem of a task and, from `truth/STEM.bpddl` when there is one,
/// the true initial state (a task whose robot does not know it: partial
/// observability); also the vocabulary demos start from (the truth
/// problem's own, else the problem's).
fn variant(scene: &Scene, stem: &str, io: &mut Io) -> Result<(Variant, Vocabulary), u8> {
    let domain = scene_file(scene, "domain.bpddl", io)?;
    let problem = scene_file(scene, &format!("problems/{stem}.bpddl"), io)?;
    let problem_name = problem.0.clone();
    let loaded = texts_and_check(domain.clone(), problem.clone(), io)?;
    let vocab = Vocabulary::new(loaded.domain, loaded.problem);
    let truth_rel = format!("truth/{stem}.bpddl");
    let (truth, start) = match scene.root.file(&truth_rel) {
        Ok(Some(f)) => {
            let truth_name = f.name.clone();
            let t = texts_and_check(domain, (f.name, f.text), io)?;
            let tv = Vocabulary::new(t.domain, t.problem);
            match vocab.atoms_of_problem(&tv) {
                Ok(atoms) => (Some(atoms), tv),
                Err(e) => {
                    let _ = writeln!(io.err, "error: {truth_name}: {e}");
                    let _ = writeln!(io.err, "help: the true initial state must declare the same objects as {problem_name}");
                    return Err(EXIT_USAGE);
                }
            }
        }
        Ok(None) => {
            let again = texts_and_check(domain, problem, io)?;
            (None, Vocabulary::new(again.domain, again.problem))
        }
        Err(e) => {
            let _ = writeln!(io.err, "error: {e}");
            return Err(EXIT_USAGE);
        }
    };
    let label = stem.split_once('-').map(|(_, l)| l.to_string()).unwrap_or_default();
    Ok((Variant { label, vocab: vocab.into(), truth }, start))
}

/// Task `n`: `problems/taskN.bpddl` and its variations `problems/taskN-*.bpddl`
/// (sorted), each with the truth beside it; also the vocabularies demos start from.
fn task_with_starts(scene: &Scene, n: u32, io: &mut Io) -> Result<(TaskSpec, Vec<Vocabulary>), u8> {
    let main = format!("task{n}");
    let problem_rel = format!("problems/{main}.bpddl");
    let category = match scene.root.file(&problem_rel) {
        Ok(Some(f)) => category_of(&f.text),
        _ => {
            let known = scene.root.tasks().iter().map(u32::to_string).collect::<Vec<_>>().join(", ");
            let _ =
                writeln!(io.err, "error: task {n} of scene `{}`: {} does not exist (its tasks: {known})", scene.spec.name, scene.root.describe(&problem_rel));
            return Err(EXIT_USAGE);
        }
    };
    let mut stems = vec![main.clone()];
    stems.extend(scene.root.variations(n));
    let (mut variants, mut starts) = (Vec::<Variant>::new(), Vec::new());
    let names = |v: &Vocabulary| (0..v.num_objects() as u32).map(|o| v.object_name(bladec_compiler::ir::ObjectId(o)).to_string()).collect::<Vec<_>>();
    for stem in &stems {
        let (v, start) = variant(scene, stem, io)?;
        if let Some(first) = variants.first() {
            if names(&first.vocab) != names(&v.vocab) {
                let _ = writeln!(io.err, "error: problems/{stem}.bpddl declares other objects than problems/{main}.bpddl");
                let _ = writeln!(io.err, "help: the variations of a task declare the same objects in the same order");
                return Err(EXIT_USAGE);
            }
        }
        starts.push(start);
        variants.push(v);
    }
    Ok((TaskSpec { name: main, category, variants }, starts))
}

fn task(scene: &Scene, n: u32, io: &mut Io) -> Result<TaskSpec, u8> {
    task_with_starts(scene, n, io).map(|t| t.0)
}

fn write(path: &Path, text: &str, io: &mut Io) -> Result<(), u8> {
    crate::atomic::write(path, text.as_bytes()).map_err(|e| {
        let _ = writeln!(io.err, "error: cannot write {}: {e}", path.display());
        EXIT_USAGE
    })
}

pub fn run(args: &RunArgs, io: &mut Io) -> u8 {
    match run_inner(args, io) {
        Ok(code) | Err(code) => code,
    }
}

fn run_inner(args: &RunArgs, io: &mut Io) -> Result<u8, u8> {
    let scene = scene(&args.scene, io)?;
    let t = task(&scene, args.task, io)?;
    let ep = EpisodeSpec { state: args.state, seed: args.seed, noise: args.noise, perturb: args.perturb, record: args.record.is_some() };
    let _ = writeln!(io.out, "{} {} ({}), state {}, seed {}", scene.spec.name, t.name, t.category, args.state, args.seed);
    let mut k = 0;
    let v = t.variant(args.state);
    if !v.label.is_empty() {
        let _ = writeln!(io.out, "variation: {} (problems/{}-{}.bpddl)", v.label, t.name, v.label);
    }
    let setup = TaskSetup { name: t.name.clone(), truth: v.truth.clone() };
    let mut stack = super::artifacts::load_any(&args.artifacts, &v.vocab, io)?;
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
    for s in &e.report.trace.demo.segments {
        if s.finished == Some(false) {
            let _ = writeln!(io.out, "  ({} {}) did not finish within its step budget (frames {}..{})", s.behavior, s.args.join(" "), s.start, s.end);
        }
    }
    for f in &e.report.trace.faults {
        let _ = writeln!(io.out, "  perturbation: {f}");
    }
    let verdict = if e.success { "success".to_string() } else { format!("failure: {}", explain_failure(&e)) };
    let _ = writeln!(io.out, "{verdict}; {} replans, {} steps, {} physics steps", e.report.replans, e.report.steps, e.physics_steps);
    if let Some(out) = &args.out {
        let text = serde_json::to_string_pretty(&e.report.trace).unwrap_or_default() + "\n";
        write(out.path(), &text, io)?;
        let _ = writeln!(io.out, "trace: {}", out.path().display());
    }
    if let (Some(path), Some(frames)) = (args.record.as_ref().map(OutFile::path), &e.recording) {
        let marks: Vec<(u64, String)> =
            e.report.trace.demo.segments.iter().map(|s| (u64::from(s.start), format!("({} {})", s.behavior, s.args.join(" ")))).collect();
        let page = bladec_sim::record::html(&scene.spec, frames, &marks, &format!("{} {} state {} seed {}", scene.spec.name, t.name, args.state, args.seed));
        write(path, &page, io)?;
        let _ = writeln!(io.out, "replay: {} ({} frames)", path.display(), frames.len());
    }
    Ok(if e.success { EXIT_OK } else { EXIT_ERRORS })
}

pub fn sim(cmd: &SimCommand, io: &mut Io) -> u8 {
    let r = match cmd {
        SimCommand::Eval(a) => return eval(&a.options, &a.outcome, io),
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

fn evaluate_all(scene: &Scene, tasks: &[TaskSpec], opts: &EvalOptions, artifacts: &[PathBuf], io: &mut Io) -> Result<Vec<TaskEval>, u8> {
    let mut out = Vec::new();
    for t in tasks {
        let mut stack = super::artifacts::load_any(artifacts, &t.variants[0].vocab, io)?;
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

/// `bladec sim eval` and `bladec eval --env sim`.
pub fn eval(args: &SimEvalOptions, outcome: &OutcomeArgs, io: &mut Io) -> u8 {
    match eval_inner(args, outcome, io) {
        Ok(code) | Err(code) => code,
    }
}

fn eval_inner(args: &SimEvalOptions, outcome: &OutcomeArgs, io: &mut Io) -> Result<u8, u8> {
    let scene = scene(&args.scene, io)?;
    let numbers = if args.tasks.is_empty() { scene.root.tasks() } else { args.tasks.clone() };
    let tasks = numbers.iter().map(|&n| task(&scene, n, io)).collect::<Result<Vec<_>, _>>()?;
    let opts = EvalOptions { states: args.states, seeds: args.seeds, noise: args.noise, perturb: args.perturb, executor: sim_executor_config() };
    let evals = evaluate_all(&scene, &tasks, &opts, &args.artifacts, io)?;
    let steps: u64 = evals.iter().map(|e| e.physics_steps).sum();
    let secs: f64 = evals.iter().map(|e| e.physics_time.as_secs_f64()).sum();
    let format = outcome.report.format;
    match format {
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
                match args.artifacts.as_slice() {
                    [] => format!("ground truth with noise {}", args.noise),
                    a => format!("learned ({})", a.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")),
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
    if let Some(path) = args.plot.as_ref().map(OutFile::path) {
        let mut series: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
        for &p in &args.noise_levels {
            let evals = evaluate_all(&scene, &tasks, &EvalOptions { noise: p, ..opts.clone() }, &args.artifacts, io)?;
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
        if format == Format::Human {
            let _ = writeln!(io.out, "plot: {}", path.display());
        }
    }
    Ok(outcome.exit_code(evals.iter().map(|e| e.result.success_rate)))
}

fn demos(args: &DemosArgs, io: &mut Io) -> Result<u8, u8> {
    if args.min_behaviors == 0 || args.min_behaviors > args.max_behaviors {
        let _ = writeln!(io.err, "error: need 1 <= --min-behaviors <= --max-behaviors, got {} and {}", args.min_behaviors, args.max_behaviors);
        return Err(EXIT_USAGE);
    }
    let scene = scene(&args.scene, io)?;
    // Demos start from every variation's true initial state.
    let mut vocabs = Vec::new();
    for n in scene.root.tasks() {
        vocabs.extend(task_with_starts(&scene, n, io)?.1);
    }
    if vocabs.is_empty() {
        let _ = writeln!(io.err, "error: scene `{}` has no problems/task*.bpddl to start demos from", scene.spec.name);
        return Err(EXIT_USAGE);
    }
    let out_dir = args.out_dir.path();
    if let Err(e) = std::fs::create_dir_all(out_dir) {
        let _ = writeln!(io.err, "error: cannot create {}: {e}", out_dir.display());
        return Err(EXIT_USAGE);
    }
    let opts = bladec_sim::demos::DemoOptions {
        min_behaviors: args.min_behaviors as usize,
        max_behaviors: args.max_behaviors as usize,
        boundary_noise: u64::from(args.boundary_noise),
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
            write_demo(out_dir, i, args.n, d, &mut segments, &mut frames, io)?;
        }
    }
    let _ = writeln!(io.out, "{} demos, {segments} segments, {frames} frames in {} ({:.1} s)", args.n, out_dir.display(), t0.elapsed().as_secs_f64());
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
    if (i + 1).is_multiple_of(100) {
        let _ = writeln!(io.err, "{} / {n} demos", i + 1);
    }
    Ok(())
}
