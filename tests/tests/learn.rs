//! The learning pipeline through the CLI on the CALVIN desk: `sim demos`
//! writes observations that `annotate` and `verify` take as they are,
//! `train classifiers` writes models, a manifest and a report, `check`
//! validates the manifest, `score` reproduces the report's held-out counts,
//! and `run --artifacts` runs a task with the learned perception. Without
//! the `torch` feature, the commands say how to get a build that has it.

use bladec_tests::{bladec, scratch_dir};

const DOMAIN: &str = "domains/calvin/domain.bpddl";

#[cfg(not(feature = "torch"))]
#[test]
fn without_libtorch_the_learning_commands_say_how_to_get_it() {
    for args in [
        vec!["train", "classifiers", DOMAIN, "--labels", "l.jsonl", "--demos", "d", "-o", "o"],
        vec!["score", "--artifacts", "runtime/tests/data/make-tea/artifacts.toml", "d"],
    ] {
        let r = bladec(&args);
        assert_eq!(r.code, 2, "{r:?}");
        assert!(r.stderr.contains("cargo build --release -p bladec --features torch") && r.stderr.contains("install-libtorch.sh"), "{}", r.stderr);
    }
    // A valid manifest is checked, then refused with the same help.
    let r = bladec(&["run", "--scene", "make-tea", "--task", "6", "--artifacts", "runtime/tests/data/make-tea/artifacts.toml"]);
    assert_eq!(r.code, 2, "{r:?}");
    assert!(r.stderr.contains("is valid, but running its TorchScript models needs libtorch"), "{}", r.stderr);
}

/// `--artifacts` twice: the manifests are validated as one, so the same
/// file given twice binds every entry twice, which names both places.
#[test]
fn artifacts_given_twice_are_merged_and_a_double_binding_names_both_files() {
    let m = "runtime/tests/data/make-tea/artifacts.toml";
    for cmd in [vec!["run", "--scene", "make-tea", "--task", "6"], vec!["sim", "eval", "--scene", "make-tea", "--tasks", "6", "--states", "1", "--seeds", "1"]]
    {
        let mut args = cmd.clone();
        args.extend(["--artifacts", m, "--artifacts", m]);
        let r = bladec(&args);
        assert_eq!(r.code, 1, "{r:?}");
        assert!(r.stderr.contains(&format!("{m}:54:8: predicate `holding` is bound twice: here and in {m}:54:8")), "{}", r.stderr);
    }
}

#[test]
fn check_validates_a_manifest_against_a_domain_without_libtorch() {
    let m = "runtime/tests/data/make-tea/artifacts.toml";
    let ok = bladec(&["check", m, "--domain", "domains/make-tea/domain.bpddl"]);
    assert_eq!(ok.code, 0, "{ok:?}");
    assert!(ok.stdout.starts_with(&format!("{m}: valid for domain `make-tea`: 6 classifier(s), 2 sensor, 0 geometry, 11 policies")), "{}", ok.stdout);
    let wrong = bladec(&["check", m, "--domain", DOMAIN, "--format", "json"]);
    assert_eq!(wrong.code, 1, "{wrong:?}");
    let v: serde_json::Value = serde_json::from_str(&wrong.stdout).expect("JSON");
    assert_eq!(v["diagnostics"][0]["message"], "the domain has no predicate `is-placed-on`");
    assert_eq!((v["diagnostics"][0]["line"].as_u64(), v["diagnostics"][0]["column"].as_u64()), (Some(20), Some(8)));
    let none = bladec(&["check", m]);
    assert_eq!(none.code, 2);
    assert!(none.stderr.contains("names no domain") && none.stderr.contains("--domain"), "{}", none.stderr);
}

#[test]
fn annotate_and_verify_take_a_sim_demos_folder_as_it_is() {
    let dir = scratch_dir("learn-folder");
    let demos = dir.join("demos");
    let d = demos.to_str().unwrap_or_default();
    let r = bladec(&["sim", "demos", "--n", "3", "--seed", "4", "-o", d]);
    assert_eq!(r.code, 0, "{r:?}");
    for id in ["calvin-demo-00000", "calvin-demo-00002"] {
        for suffix in ["json", "proprio.csv", "features.jsonl", "frames.parquet", "clouds.parquet", "truth.parquet"] {
            assert!(demos.join(format!("{id}.{suffix}")).is_file(), "{id}.{suffix}");
        }
    }
    let v = bladec(&["verify", DOMAIN, d]);
    assert_eq!(v.code, 0, "{v:?}");
    assert!(v.stdout.contains("No behavior needs regenerating"), "{}", v.stdout);
    let labels = dir.join("labels.jsonl");
    let a = bladec(&["annotate", DOMAIN, d, "-o", labels.to_str().unwrap_or_default()]);
    assert_eq!(a.code, 0, "{a:?}");
    assert!(a.stderr.contains("Annotated 3 demos"), "{}", a.stderr);
}

#[cfg(feature = "torch")]
#[test]
fn demos_to_labels_to_classifiers_to_a_learned_episode() {
    let dir = scratch_dir("learn-pipeline");
    let (demos, labels, out) = (dir.join("demos"), dir.join("labels.jsonl"), dir.join("out"));
    let p = |x: &std::path::Path| x.to_str().unwrap_or_default().to_string();
    assert_eq!(bladec(&["sim", "demos", "--n", "8", "--seed", "5", "-o", &p(&demos)]).code, 0);
    assert_eq!(bladec(&["annotate", DOMAIN, &p(&demos), "-o", &p(&labels)]).code, 0);
    let t = bladec(&[
        "train",
        "classifiers",
        DOMAIN,
        "--labels",
        &p(&labels),
        "--demos",
        &p(&demos),
        "-o",
        &p(&out),
        "--seed",
        "1",
        "--epochs",
        "2",
        "--examples-per-epoch",
        "256",
        "--device",
        "cpu",
    ]);
    assert_eq!(t.code, 0, "{t:?}");
    assert!(t.stdout.contains("held-out frames against ground truth"), "{}", t.stdout);
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).expect("report")).expect("JSON");
    let trained: Vec<&serde_json::Value> = report["predicates"].as_array().expect("predicates").iter().filter(|p| p["trained"] == true).collect();
    assert!(trained.len() >= 8, "{report}");
    for p in &trained {
        assert!(p["labels"]["positive"].as_u64() > Some(0) && p["labels"]["negative"].as_u64() > Some(0), "{p}");
        assert!(out.join(p["model"].as_str().unwrap_or_default()).is_file(), "{p}");
    }
    // The manifest is valid on its own (it names the copied domain).
    let c = bladec(&["check", &p(&out.join("artifacts.toml"))]);
    assert_eq!(c.code, 0, "{c:?}");
    // Scoring the held-out demos reproduces the report's test counts.
    let held: Vec<String> =
        report["held_out_demos"].as_array().expect("ids").iter().map(|i| p(&demos.join(format!("{}.json", i.as_str().unwrap_or_default())))).collect();
    assert!(!held.is_empty());
    let mut args = vec!["score", "--artifacts"];
    let manifest = p(&out.join("artifacts.toml"));
    args.push(&manifest);
    args.extend(held.iter().map(String::as_str));
    args.extend(["--format", "json"]);
    let s = bladec(&args);
    assert_eq!(s.code, 0, "{s:?}");
    let score: serde_json::Value = serde_json::from_str(&s.stdout).expect("JSON");
    let mut keys: Vec<&str> = score.as_object().map(|o| o.keys().map(String::as_str).collect()).unwrap_or_default();
    keys.sort_unstable();
    assert_eq!(keys, ["binary", "overall", "predicates", "unary"]);
    for row in score["predicates"].as_array().expect("rows") {
        let mut k: Vec<&str> = row.as_object().map(|o| o.keys().map(String::as_str).collect()).unwrap_or_default();
        k.sort_unstable();
        assert_eq!(k, ["f1", "fn", "fp", "name", "precision", "recall", "tn", "tp"]);
        let r = trained.iter().find(|p| p["name"] == row["name"]).expect("a trained predicate");
        for c in ["tp", "fp", "fn", "tn"] {
            assert_eq!(row[c], r["test"][c], "{} {c}", row["name"]);
        }
    }
    assert_eq!(score["overall"]["tp"], report["overall"]["tp"]);
    // An episode with the learned perception runs to its end.
    let trace = dir.join("trace.json");
    let r = bladec(&["run", "--scene", "calvin", "--task", "1", "--artifacts", &manifest, "-o", &p(&trace)]);
    assert!(r.code <= 1, "{r:?}");
    assert!(trace.is_file(), "{r:?}");
    // A manifest whose model is gone is refused with its line.
    let text = std::fs::read_to_string(out.join("artifacts.toml")).expect("manifest");
    let first_model = trained[0]["model"].as_str().unwrap_or_default();
    std::fs::remove_file(out.join(first_model)).expect("remove a model");
    let c = bladec(&["check", &manifest]);
    assert_eq!(c.code, 1, "{c:?}");
    let line = text.lines().position(|l| l.contains(first_model)).map_or(0, |i| i + 1);
    assert!(c.stderr.contains(&format!("artifacts.toml:{line}:9: model file")) && c.stderr.contains("does not exist"), "{}", c.stderr);
}
