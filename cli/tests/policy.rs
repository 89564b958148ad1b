//! `bladec train policies` end to end (feature `torch`, CPU libtorch): demos
//! from the simulator, a tiny diffusion policy trained on the segments of
//! one behavior, which imitates them far better than the best constant
//! action and learns when they end; the same seed trains the same policy;
//! the `artifacts.toml` it writes loads in the runtime, whose sampler then
//! drives the behavior with finite commands within the trained range.
#![cfg(feature = "torch")]

use bladec_runtime::bindings::ManifestPolicies;
use bladec_runtime::manifest::Manifest;
use bladec_runtime::torch::TorchLoader;
use bladec_runtime::{Action, BehaviorCall, Observation, Policies, Tensor, Vocabulary};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn bladec(args: &[&str]) -> Output {
    let out = Command::new(env!("CARGO_BIN_EXE_bladec")).args(args).current_dir(repo()).output().expect("bladec runs");
    assert_eq!(
        out.status.code(),
        Some(0),
        "bladec {args:?}\nstdout:\n{}\nstderr:\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn fresh(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("policy-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("the target tmp dir is writable");
    dir
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))).expect("JSON")
}

/// The behavior with the most segments in the demos, and one of its
/// segments (demo id, arguments, start frame).
fn busiest(demos: &Path) -> (String, (String, Vec<String>, u64)) {
    let mut by: BTreeMap<String, Vec<(String, Vec<String>, u64)>> = BTreeMap::new();
    for e in std::fs::read_dir(demos).expect("demos") {
        let p = e.expect("entry").path();
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or_default().to_string();
        if !name.ends_with(".json") {
            continue;
        }
        let t = json(&p);
        for s in t["segments"].as_array().expect("segments") {
            let args = s["args"].as_array().expect("args").iter().map(|a| a.as_str().expect("name").to_string()).collect();
            by.entry(s["behavior"].as_str().expect("behavior").to_string()).or_default().push((
                t["id"].as_str().expect("id").to_string(),
                args,
                s["start"].as_u64().expect("start"),
            ));
        }
    }
    let (b, segs) = by.into_iter().max_by_key(|(_, s)| s.len()).expect("the demos have segments");
    (b, segs[0].clone())
}

fn train(demos: &Path, out: &Path, behavior: &str) {
    let (d, o) = (demos.to_str().expect("utf-8"), out.to_str().expect("utf-8"));
    bladec(&[
        "train",
        "policies",
        "domains/calvin/domain.bpddl",
        "--demos",
        d,
        "-o",
        o,
        "--seed",
        "5",
        "--epochs",
        "120",
        "--batch",
        "32",
        "--hidden",
        "64",
        "--layers",
        "2",
        "--behaviors",
        behavior,
        "--jobs",
        "1",
    ]);
}

#[test]
fn a_tiny_policy_imitates_its_segments_reproducibly_and_runs_from_its_manifest() {
    let root = fresh("tiny");
    let demos = root.join("demos");
    bladec(&["sim", "demos", "--scene", "calvin", "--n", "6", "--seed", "2", "--out-dir", demos.to_str().expect("utf-8")]);
    let (behavior, (demo, args, start)) = busiest(&demos);
    let out = root.join("out");
    train(&demos, &out, &behavior);

    let report = json(&out.join("report.json"));
    let b = &report["behaviors"][0];
    assert_eq!(b["behavior"], behavior.as_str());
    let fit = &b["fit"];
    let (mse, constant) = (fit["mse"].as_f64().expect("mse"), fit["constant_mse"].as_f64().expect("constant"));
    assert!(mse < 0.5 * constant, "the policy's action error on its segments ({mse}) is not well below the best constant action's ({constant})");
    assert!(fit["done_accuracy"].as_f64().expect("done") > 0.85, "the done head does not learn where segments end: {fit}");
    let loss: Vec<f64> = b["loss"].as_array().expect("loss").iter().map(|l| l.as_f64().expect("number")).collect();
    assert!(loss.last() < loss.first(), "{loss:?}");

    // The same seed, the same policy.
    let again = root.join("again");
    train(&demos, &again, &behavior);
    assert_eq!(json(&again.join("report.json"))["behaviors"][0]["loss"], b["loss"]);

    // The manifest binds it and the runtime samples it.
    let domain = std::fs::read_to_string(repo().join("domains/calvin/domain.bpddl")).expect("domain");
    let problem = std::fs::read_to_string(repo().join("domains/calvin/problems/task1.bpddl")).expect("problem");
    let vocab = Vocabulary::load(&domain, &problem).expect("CALVIN checks");
    let manifest = Manifest::load(&out.join("artifacts.toml"), &vocab).unwrap_or_else(|e| panic!("{e}"));
    let spec = manifest.behaviors[&behavior].diffusion.clone().expect("a diffusion policy");
    let mut policies = ManifestPolicies::new(manifest, &mut TorchLoader).unwrap_or_else(|e| panic!("{e}")).with_seed(1);
    let call = BehaviorCall {
        action: vocab.domain.action_by_name(&behavior).expect("the behavior is in the domain"),
        args: args.iter().map(|a| vocab.object(a).unwrap_or_else(|| panic!("object {a}"))).collect(),
    };
    let mut policy = policies.start(&call, &vocab).expect("starts");
    let frames: Vec<serde_json::Value> = std::fs::read_to_string(demos.join(format!("{demo}.features.jsonl")))
        .expect("features")
        .lines()
        .map(|l| serde_json::from_str(l).expect("JSON"))
        .collect();
    let observe = |f: usize| {
        let features = frames[f]
            .as_object()
            .expect("a record")
            .iter()
            .filter_map(|(k, v)| v.as_array().map(|a| (k.clone(), Tensor::vector(a.iter().map(|x| x.as_f64().expect("number") as f32).collect()))))
            .collect();
        Observation { frame: f as u64, features, atoms: Vec::new() }
    };
    for k in 0..spec.execute {
        let step = policy.act(&observe(start as usize + 1 + k)).expect("acts");
        let Action::Command(c) = step.action else { panic!("a diffusion policy commands the gripper") };
        assert_eq!(c.len(), 5);
        for (j, v) in c.iter().enumerate() {
            let (lo, hi) = (spec.action_offset[j] - spec.action_scale[j], spec.action_offset[j] + spec.action_scale[j]);
            assert!(v.is_finite() && *v >= lo - 1e-6 && *v <= hi + 1e-6, "command {c:?} leaves the trained range [{lo}, {hi}] in value {j}");
        }
    }
}
