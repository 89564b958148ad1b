//! Training on a small synthetic dataset whose answers are known (feature
//! `torch`): two boxes on a line, `(left-of a b)` when a's cloud lies left
//! of b's and `(raised x)` when x's cloud is high, labels on every frame.
//! The classifiers must beat chance on the held-out demos by a wide
//! margin, the same seed must give the same report, the manifest must
//! round-trip through the runtime, and bad inputs must be clear errors.
#![cfg(feature = "torch")]

use bladec_demo::observations::{encode_clouds, encode_truth, CloudFrame, ObjectCloud, TruthRow};
use bladec_learn::classifier::train::{train_classifiers, Inputs, TrainOptions};
use bladec_learn::device::DeviceChoice;
use bladec_learn::progress::Silent;
use bladec_planner::rng::SplitMix64;
use std::path::{Path, PathBuf};

const DOMAIN: &str = "(define (domain boxes)
  (:requirements :strips :typing :negative-preconditions)
  (:types thing)
  (:predicates (is-box ?x - thing) (left-of ?x - thing ?y - thing) (raised ?x - thing))
  (:action swap :parameters (?x - thing ?y - thing)
    :precondition (and (is-box ?x) (is-box ?y) (left-of ?x ?y))
    :effect (and (left-of ?y ?x) (not (left-of ?x ?y))))
  (:action raise :parameters (?x - thing)
    :precondition (and (is-box ?x) (not (raised ?x)))
    :effect (raised ?x)))
";

const POINTS: usize = 16;

/// A box's cloud around `(x, 0, z)`.
fn cloud(name: &str, x: f32, z: f32, rng: &mut SplitMix64) -> ObjectCloud {
    let mut points = Vec::new();
    for _ in 0..POINTS {
        let j = |r: &mut SplitMix64| (r.next_f64() as f32 - 0.5) * 0.04;
        points.extend_from_slice(&[x + j(rng), j(rng), z + j(rng), 0.8, 0.2, 0.2]);
    }
    ObjectCloud { object: name.into(), hits: 40, points }
}

/// `n` demos of 40 frames (every other one perceived), their truth, and
/// labels covering every frame.
fn dataset(dir: &Path, n: usize) -> PathBuf {
    std::fs::create_dir_all(dir).expect("dir");
    let mut rng = SplitMix64::new(42);
    let mut labels = String::new();
    for d in 0..n {
        let id = format!("boxes-{d:03}");
        let trace = serde_json::json!({
            "id": id, "frames": 40, "objects": {"a": "thing", "b": "thing"},
            "init": ["(is-box a)", "(is-box b)"], "segments": []
        });
        std::fs::write(dir.join(format!("{id}.json")), trace.to_string()).expect("trace");
        let (mut frames, mut truth) = (Vec::new(), Vec::new());
        let mut pos = [rng.next_f64() as f32 - 0.5, rng.next_f64() as f32 - 0.5];
        let mut high = [false, false];
        for f in (0..40).step_by(2) {
            if f % 10 == 0 {
                pos = [rng.next_f64() as f32 - 0.5, rng.next_f64() as f32 - 0.5];
                high = [rng.chance(0.5), rng.chance(0.5)];
            }
            let z = |h: bool| if h { 0.3 } else { 0.02 };
            frames.push(CloudFrame { frame: f, clouds: vec![cloud("a", pos[0], z(high[0]), &mut rng), cloud("b", pos[1], z(high[1]), &mut rng)] });
            let facts = [
                ("(left-of a b)", pos[0] < pos[1]),
                ("(left-of b a)", pos[1] < pos[0]),
                ("(left-of a a)", false),
                ("(left-of b b)", false),
                ("(raised a)", high[0]),
                ("(raised b)", high[1]),
            ];
            for (atom, value) in facts {
                truth.push(TruthRow { frame: f, atom: atom.into(), value, observable: true });
                if !atom.contains("a a") && !atom.contains("b b") {
                    labels.push_str(&serde_json::json!({"demo": id, "atom": atom, "value": value, "start": f, "end": f + 1}).to_string());
                    labels.push('\n');
                }
            }
        }
        std::fs::write(dir.join(format!("{id}.clouds.parquet")), encode_clouds(&frames).expect("clouds")).expect("write");
        std::fs::write(dir.join(format!("{id}.truth.parquet")), encode_truth(&truth).expect("truth")).expect("write");
    }
    let path = dir.join("labels.jsonl");
    std::fs::write(&path, labels).expect("labels");
    std::fs::write(dir.join("domain.pddl"), DOMAIN).expect("domain");
    path
}

fn options(seed: u64) -> TrainOptions {
    TrainOptions { seed, epochs: 25, examples_per_epoch: 2048, hidden: 32, device: DeviceChoice::Cpu, ..TrainOptions::default() }
}

/// The report without its times (everything else follows from the seed).
fn timeless(mut v: serde_json::Value) -> serde_json::Value {
    if let Some(o) = v.as_object_mut() {
        o.remove("seconds");
        o.remove("perception_ms");
    }
    for p in v["predicates"].as_array_mut().into_iter().flatten() {
        if let Some(o) = p.as_object_mut() {
            o.remove("seconds");
        }
    }
    v
}

#[test]
fn classifiers_beat_chance_reproducibly_and_their_manifest_loads() {
    let root = std::env::temp_dir().join(format!("bladec-learn-train-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let demos = root.join("demos");
    let labels = dataset(&demos, 16);
    let domain = demos.join("domain.pddl");
    let run = |out: &str, seed: u64| {
        let out = root.join(out);
        std::fs::create_dir_all(&out).expect("out");
        let t = train_classifiers(&Inputs { domain: &domain, labels: &labels, demos: &demos, out: &out }, &options(seed), &mut Silent).expect("trains");
        (out, t)
    };
    let (out, t) = run("a", 3);
    let report = serde_json::to_value(&t.report).expect("json");
    assert!(t.report.demos.test >= 2, "{report}");
    for p in &t.report.predicates {
        let s = p.test.unwrap_or_else(|| panic!("{} was scored: {report}", p.name));
        // Balanced labels: chance is an F1 near 0.5; these are easy.
        assert!(s.f1 > 0.85 && s.tp + s.fn_ > 0, "{}: {s:?}", p.name);
    }
    assert!(t.report.binary.f1 > 0.85 && t.report.unary.f1 > 0.85, "{report}");
    // No label repeats an object, so `(left-of a a)` is not asked.
    assert!(t.manifest.contains("distinct = true"), "{}", t.manifest);
    // Same seed, same report.
    let (_, again) = run("b", 3);
    assert_eq!(timeless(serde_json::to_value(&again.report).expect("json")), timeless(report.clone()));
    // The manifest loads in the runtime against the copied domain.
    std::fs::write(out.join("artifacts.toml"), &t.manifest).expect("manifest");
    let vocab = bladec_learn::domain::vocabulary(DOMAIN).expect("domain");
    let m = bladec_runtime::manifest::Manifest::load(&out.join("artifacts.toml"), &vocab).expect("valid manifest");
    assert_eq!(m.domain, Some(out.join("domain.bpddl")));
    assert_eq!(m.predicates.len(), 2);
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn bad_inputs_are_clear_errors() {
    let root = std::env::temp_dir().join(format!("bladec-learn-bad-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let demos = root.join("demos");
    let labels = dataset(&demos, 3);
    let domain = demos.join("domain.pddl");
    let out = root.join("out");
    let train = |labels: &Path, demos: &Path| train_classifiers(&Inputs { domain: &domain, labels, demos, out: &out }, &options(0), &mut Silent);
    // Labels about demos that are not there.
    let other = root.join("other.jsonl");
    std::fs::write(&other, "{\"demo\":\"nope\",\"atom\":\"(raised a)\",\"value\":true,\"start\":0,\"end\":3}\n").expect("write");
    let e = train(&other, &demos).expect_err("no demo matches").to_string();
    assert!(e.contains("no label row is about a demo of"), "{e}");
    // A folder without observations.
    let empty = root.join("empty");
    std::fs::create_dir_all(&empty).expect("dir");
    let e = train(&labels, &empty).expect_err("no clouds").to_string();
    assert!(e.contains("no demo here has point clouds") && e.contains("bladec sim demos"), "{e}");
    // A clouds file that is not one.
    std::fs::write(demos.join("boxes-001.clouds.parquet"), b"not parquet").expect("write");
    let e = train(&labels, &demos).expect_err("bad clouds").to_string();
    assert!(e.contains("boxes-001.clouds.parquet: not a Parquet file"), "{e}");
    assert!(!out.join("artifacts.toml").exists(), "no manifest after a failed run");
    let _ = std::fs::remove_dir_all(&root);
}
