//! Segmentation agreement over simulator demos: generates N play-like
//! demos of a scene (`bladec sim demos`' generator, in memory), segments
//! each proprioception stream as `bladec segment` does, and scores it
//! against the demo's true primitive stream (`bladec segment
//! --reference`'s metric); then re-segments the rough segment windows by
//! body over that segmentation and compares them with the segments' true
//! primitive runs. Optional Gaussian noise on the finger width (a worse
//! sensor than the simulator's) shows what the thresholds' flags are for.
//! Prints a Markdown table.
//!
//! usage: segment-agreement [--scene domains/calvin] [--n 200] [--seed 1]
//!        [--noise 0,0.001,0.002] [--open-width W --closed-width C --tolerance T --min-rows K]
//!
//! Each noise level is scored with the default thresholds and with the
//! given flags (default `--open-width 0.08 --closed-width 0 --tolerance
//! 0.008 --min-rows 1`, the simulated gripper's widths).

use bladec_demo::agreement::{compare, Agreement, SegmentBoundaries};
use bladec_demo::proprio::{parse_csv, ProprioRow};
use bladec_demo::resegment::resegment;
use bladec_demo::segment::{segment, Thresholds};
use bladec_demo::{DemoTrace, DomainIndex};
use bladec_planner::rng::SplitMix64;
use bladec_runtime::Vocabulary;
use bladec_sim::demos::{generate, DemoOptions};
use bladec_sim::SceneSpec;
use std::path::PathBuf;

struct Args {
    scene: PathBuf,
    n: u64,
    seed: u64,
    noise: Vec<f64>,
    flags: Thresholds,
}

fn parse_args() -> Result<Args, String> {
    let mut a = Args {
        scene: "domains/calvin".into(),
        n: 200,
        seed: 1,
        noise: vec![0.0, 0.001, 0.002],
        flags: Thresholds { open_width: Some(0.08), closed_width: Some(0.0), tolerance: Some(0.008), min_rows: 1 },
    };
    let mut it = std::env::args().skip(1);
    let val = |v: Option<String>, f: &str| v.ok_or(format!("{f} needs a value"));
    let num = |v: Option<String>, f: &str| val(v, f)?.parse::<f64>().map_err(|e| format!("{f}: {e}"));
    while let Some(arg) = it.next() {
        match arg.as_str() {
            "--scene" => a.scene = val(it.next(), "--scene")?.into(),
            "--n" => a.n = num(it.next(), "--n")? as u64,
            "--seed" => a.seed = num(it.next(), "--seed")? as u64,
            "--noise" => a.noise = val(it.next(), "--noise")?.split(',').map(|s| s.trim().parse::<f64>().map_err(|e| format!("--noise: {e}"))).collect::<Result<_, _>>()?,
            "--open-width" => a.flags.open_width = Some(num(it.next(), "--open-width")?),
            "--closed-width" => a.flags.closed_width = Some(num(it.next(), "--closed-width")?),
            "--tolerance" => a.flags.tolerance = Some(num(it.next(), "--tolerance")?),
            "--min-rows" => a.flags.min_rows = num(it.next(), "--min-rows")? as usize,
            other => return Err(format!("unknown argument `{other}`\nusage: segment-agreement [--scene DIR] [--n N] [--seed S] [--noise a,b,..] [--open-width W --closed-width C --tolerance T --min-rows K]")),
        }
    }
    Ok(a)
}

fn load(dir: &std::path::Path) -> Result<(SceneSpec, Vec<Vocabulary>), String> {
    let scene = SceneSpec::load(&dir.join("scene.toml")).map_err(|e| format!("{}: {e:?}", dir.join("scene.toml").display()))?;
    let domain = std::fs::read_to_string(dir.join("domain.bpddl")).map_err(|e| format!("{}: {e}", dir.join("domain.bpddl").display()))?;
    let mut problems: Vec<PathBuf> = std::fs::read_dir(dir.join("problems"))
        .map_err(|e| format!("{}: {e}", dir.join("problems").display()))?
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.file_name().is_some_and(|n| n.to_string_lossy().starts_with("task")))
        .collect();
    problems.sort();
    let vocabs = problems
        .iter()
        .map(|p| {
            // A problem whose :init is partial has its true state in truth/taskN.bpddl.
            let p = &p.file_name().map(|n| dir.join("truth").join(n)).filter(|t| t.is_file()).unwrap_or_else(|| p.clone());
            let text = std::fs::read_to_string(p).map_err(|e| format!("{}: {e}", p.display()))?;
            bladec_runtime::Vocabulary::load(&domain, &text).map_err(|e| format!("{}: {e:?}", p.display()))
        })
        .collect::<Result<Vec<_>, _>>()?;
    if vocabs.is_empty() {
        return Err(format!("{} has no problems/task*.bpddl", dir.display()));
    }
    Ok((scene, vocabs))
}

/// Box-Muller from the runtime's generator: deterministic noise.
fn gauss(rng: &mut SplitMix64) -> f64 {
    let u = ((rng.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64;
    let v = ((rng.next_u64() >> 11) as f64) / (1u64 << 53) as f64;
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

#[derive(Default)]
struct Reseg {
    unmatched: usize,
    boundaries: SegmentBoundaries,
}

fn score(demos: &[(DemoTrace, Vec<ProprioRow>)], ix: &DomainIndex, sigma: f64, th: &Thresholds, seed: u64) -> Result<(Agreement, Reseg), String> {
    let mut total = Agreement::default();
    let mut re = Reseg::default();
    let mut rng = SplitMix64::new(seed ^ sigma.to_bits());
    for (trace, rows) in demos {
        let noisy: Vec<ProprioRow> = rows.iter().map(|r| ProprioRow { gripper_width: r.gripper_width + sigma * gauss(&mut rng), ..r.clone() }).collect();
        let got = segment(&noisy, th).map_err(|e| e.to_string())?;
        total.add(&compare(&trace.primitives, &got).agreement);
        let r = resegment(ix, trace, &got).map_err(|e| e.to_string())?;
        re.unmatched += r.unmatched.len();
        re.boundaries.add(&r.demo.segments, &trace.segments);
    }
    Ok((total, re))
}

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(2);
    }
}

fn run() -> Result<(), String> {
    let a = parse_args()?;
    let (scene, vocabs) = load(&a.scene)?;
    let mut demos = Vec::new();
    for i in 0..a.n {
        let d = generate(&scene, &vocabs, a.seed, i, &DemoOptions::default()).map_err(|e| format!("demo {i}: {e}"))?;
        let rows = parse_csv(&d.proprio_csv()).map_err(|e| format!("demo {i}: {e}"))?;
        demos.push((d.trace, rows));
    }
    let ix = DomainIndex::new(&vocabs[0].domain, None);
    let frames: usize = demos.iter().map(|(_, r)| r.len()).sum();
    let segments: usize = demos.iter().map(|(t, _)| t.segments.len()).sum();
    println!("{}: {} demos (seed {}), {segments} segments, {frames} frames\n", scene.name, a.n, a.seed);
    println!("| width noise (m) | thresholds | primitives | name agreement | argument agreement | boundary error mean / max (frames) | exact boundaries | re-segmented exactly |");
    println!("|---|---|---|---|---|---|---|---|");
    let f = &a.flags;
    let flag = |name: &str, v: Option<f64>| v.map(|v| format!("--{name} {v} ")).unwrap_or_default();
    let flags =
        format!("{}{}{}--min-rows {}", flag("open-width", f.open_width), flag("closed-width", f.closed_width), flag("tolerance", f.tolerance), f.min_rows);
    for &sigma in &a.noise {
        for (label, th) in [("defaults", Thresholds::default()), (flags.as_str(), a.flags)] {
            let (g, re) = score(&demos, &ix, sigma, &th, a.seed)?;
            println!(
                "| {sigma} | {label} | {} | {:.2}% | {:.2}% | {:.2} / {} | {:.1}% | {} of {} ({} unmatched) |",
                g.reference,
                100.0 * g.name_agreement(),
                100.0 * g.argument_agreement(),
                g.mean_boundary_error(),
                g.max_boundary_error,
                100.0 * g.exact_boundary_share(),
                re.boundaries.exact,
                re.boundaries.segments,
                re.unmatched
            );
        }
    }
    Ok(())
}
