//! The artifact manifest: validation with line-precise errors, and
//! classifier + policy artifacts bound through it driving Make Tea tasks
//! end to end in the symbolic environment. The default build runs the
//! bindings over a Rust re-implementation of the two tiny models; with
//! `--features torch` the committed TorchScript files themselves run.

use bladec_runtime::bindings::{ManifestPerception, ManifestPolicies, Model, ModelLoader};
use bladec_runtime::manifest::{Binding, Manifest};
use bladec_runtime::testing::{Faults, SymbolicEnv};
use bladec_runtime::{Executor, ExecutorConfig, Parts, RuntimeError, Stop, Vocabulary};
use std::path::{Path, PathBuf};

const DIR: &str = "tests/data/make-tea";

fn world(task: &str) -> Vocabulary {
    let d = std::fs::read_to_string("../domains/make-tea/domain.bpddl").expect("domain");
    let p = std::fs::read_to_string(format!("../domains/make-tea/problems/{task}.bpddl")).expect("problem");
    bladec_runtime::Vocabulary::load(&d, &p).expect("checks")
}

fn manifest_path() -> PathBuf {
    Path::new(DIR).join("artifacts.toml")
}

/// The two test models, re-implemented (see examples/make_models.rs).
struct Reference;
struct RefModel(String);

impl Model for RefModel {
    fn forward(&mut self, x: &[f32], _shape: &[usize]) -> Result<Vec<f32>, RuntimeError> {
        Ok(match self.0.as_str() {
            "atom_classifier.pt" => vec![x[0] * x[1] + 0.5 * (1.0 - x[1])],
            "done_policy.pt" => vec![1.0 / (1.0 + (-8.0f32).exp())],
            other => return Err(RuntimeError::Artifact(format!("no reference for {other}"))),
        })
    }
}

impl ModelLoader for Reference {
    fn load(&mut self, path: &Path) -> Result<Box<dyn Model>, RuntimeError> {
        Ok(Box::new(RefModel(path.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default())))
    }
}

fn drive(task: &str, truth_task: Option<&str>, loader: &mut dyn ModelLoader) -> bladec_runtime::RunReport {
    let vocab = world(task);
    let manifest = Manifest::load(&manifest_path(), &vocab).expect("the manifest is valid");
    let truth = match truth_task {
        Some(t) => {
            let d = std::fs::read_to_string("../domains/make-tea/domain.bpddl").expect("domain");
            vocab.atoms_of_problem(&bladec_runtime::Vocabulary::load(&d, &std::fs::read_to_string(t).expect("truth")).expect("checks")).expect("fits")
        }
        None => vocab.initial_atoms(),
    };
    let mut env = SymbolicEnv::new(&vocab, truth.clone(), Faults::NONE, 0).expect("world").with_features();
    let mut perception = ManifestPerception::new(manifest.clone(), &vocab, loader).expect("classifiers load");
    let mut policies = ManifestPolicies::new(manifest, loader).expect("policies load");
    let exec = Executor::new(vocab.clone(), ExecutorConfig::default());
    let report = exec.run(&mut env, Parts::new(&mut perception, &mut policies), task).expect("runs");
    assert_eq!(vocab.goal_holds(env.truth()), report.stop == Stop::Goal, "the executor's goal belief matches the truth");
    report
}

#[test]
fn learned_artifacts_drive_make_tea_end_to_end() {
    let r = drive("task6", None, &mut Reference);
    assert_eq!(r.stop, Stop::Goal, "{:#?}", r.trace);
    assert_eq!(r.trace.demo.segments[0].behavior, "move-teapot-away");
    let r = drive("task7", Some("../domains/make-tea/truth/task7.bpddl"), &mut Reference);
    assert_eq!(r.stop, Stop::Goal, "{:#?}", r.trace);
    assert_eq!(r.replans, 1);
}

#[cfg(feature = "torch")]
#[test]
fn torchscript_artifacts_drive_make_tea_end_to_end() {
    use bladec_runtime::torch::TorchLoader;
    // The committed models reproduce their recorded outputs.
    let cases: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(Path::new(DIR).join("models/expected.json")).expect("expected.json")).expect("JSON");
    let mut loader = TorchLoader;
    for c in cases.as_array().expect("cases") {
        let mut m = loader.load(&Path::new(DIR).join("models").join(c["model"].as_str().expect("model"))).expect("loads");
        let input: Vec<f32> = c["input"].as_array().expect("input").iter().map(|v| v.as_f64().unwrap_or(f64::NAN) as f32).collect();
        let shape: Vec<usize> = c["shape"].as_array().expect("shape").iter().map(|v| v.as_u64().unwrap_or(0) as usize).collect();
        let want: Vec<f32> = c["output"].as_array().expect("output").iter().map(|v| v.as_f64().unwrap_or(f64::NAN) as f32).collect();
        let got = m.forward(&input, &shape).expect("forward");
        assert_eq!(got.len(), want.len());
        assert!(got.iter().zip(&want).all(|(a, b)| (a - b).abs() < 1e-6), "{c}: {got:?}");
        // And they agree with the reference implementation used without the feature.
        let reference = Reference.load(Path::new(c["model"].as_str().unwrap_or(""))).expect("ref").forward(&input, &shape).expect("ref");
        assert!((reference[0] - got[0]).abs() < 1e-6);
    }
    let r = drive("task6", None, &mut TorchLoader);
    assert_eq!(r.stop, Stop::Goal, "{:#?}", r.trace);
    assert_eq!(r.trace.demo.segments.len(), 6);
    let r = drive("task7", Some("../domains/make-tea/truth/task7.bpddl"), &mut TorchLoader);
    assert_eq!(r.stop, Stop::Goal, "{:#?}", r.trace);
}

#[test]
fn the_shipped_manifest_binds_every_fluent_predicate() {
    let vocab = world("task6");
    let m = Manifest::load(&manifest_path(), &vocab).expect("valid");
    assert_eq!(m.predicates.len(), 8);
    assert!(matches!(m.predicates["is-left-cabinet-door-blocked"], Binding::Sensor));
    let Binding::Model(c) = &m.predicates["is-placed-on"] else { panic!("a model binding") };
    assert_eq!((c.input_size, c.threshold), (2, 0.5));
    assert_eq!(m.behaviors.len(), 11);
}

/// The manifest with `from` replaced by `to`, validated.
fn error_for(from: &str, to: &str) -> String {
    let vocab = world("task6");
    let text = std::fs::read_to_string(manifest_path()).expect("manifest");
    assert!(text.contains(from), "{from}");
    let text = text.replacen(from, to, 1);
    match Manifest::parse(&manifest_path(), &text, &vocab) {
        Ok(_) => panic!("accepted: {to}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_manifests_name_the_line() {
    let f = "tests/data/make-tea/artifacts.toml";
    assert_eq!(error_for("name = \"is-drawer-open\"", "name = \"is-drawer-opened\""), format!("{f}:46:8: the domain has no predicate `is-drawer-opened`"));
    assert_eq!(
        error_for("model = \"models/atom_classifier.pt\"\ninputs = [\"truth holding {0}\"]", "model = \"models/missing.pt\"\ninputs = [\"truth holding {0}\"]"),
        format!("{f}:56:9: model file `tests/data/make-tea/models/missing.pt` does not exist\n  help: paths are relative to the manifest's directory")
    );
    assert_eq!(
        error_for("inputs = [\"truth is-visible {0}\"]\ninput_shape = [2]", "inputs = [\"truth is-visible {0}\"]\ninput_shape = [3]"),
        format!("{f}:66:15: input_shape [3] has 3 values but the inputs provide 2\n  help: input_shape must equal the concatenated input fields")
    );
    assert!(error_for("inputs = [\"truth holding {0}\"]", "inputs = [\"truth holding {1}\"]")
        .starts_with(&format!("{f}:57:11: input `truth holding {{1}}` is not a declared field")));
    assert_eq!(error_for("dtype = \"f32\"", "dtype = \"f16\""), format!("{f}:26:9: unsupported dtype `f16`\n  help: artifacts exchange `f32` tensors"));
    assert!(
        error_for("threshold = 0.5", "threshold = 0.5\nthreshhold = 0.4").starts_with(&format!("{f}:28:1: unknown field `threshhold`")),
        "{}",
        error_for("threshold = 0.5", "threshold = 0.5\nthreshhold = 0.4")
    );
    let syntax = error_for("threshold = 0.5", "threshold = 0.5.5");
    assert!(syntax.starts_with(&format!("{f}:27:")), "{syntax}");
    assert_eq!(error_for("version = 1", "version = 2"), format!("{f}:8:11: unsupported manifest version 2\n  help: this runtime reads `version = 1`"));
    // A fluent predicate without a source.
    let e = error_for("[[predicate]]\nname = \"holding\"\nsource = \"model\"\nmodel = \"models/atom_classifier.pt\"\ninputs = [\"truth holding {0}\"]\ninput_shape = [2]\noutput_shape = [1]\n", "");
    assert_eq!(e, format!("{f}:20:8: predicate `holding` has no source\n  help: add a [[predicate]] with name = \"holding\" and source = \"model\", \"geometry\" or \"sensor\""));
    assert_eq!(
        error_for("output_shape = [1]\ncommand_size = 0", "output_shape = [2]\ncommand_size = 0"),
        format!("{f}:82:16: output_shape [2] has 2 values; a policy outputs command_size (0) values and a done probability\n  help: use output_shape = [1]")
    );
    assert_eq!(error_for("name = \"open-drawer\"", "name = \"open-drawers\""), format!("{f}:121:8: the domain has no behavior `open-drawers`"));
}

/// A model that returns two values whatever it is asked.
struct Wide;
struct WideModel;

impl Model for WideModel {
    fn forward(&mut self, _x: &[f32], _shape: &[usize]) -> Result<Vec<f32>, RuntimeError> {
        Ok(vec![0.0, 1.0])
    }
}

impl ModelLoader for Wide {
    fn load(&mut self, _path: &Path) -> Result<Box<dyn Model>, RuntimeError> {
        Ok(Box::new(WideModel))
    }
}

#[test]
fn models_whose_shapes_disagree_with_the_manifest_are_refused_at_load() {
    let vocab = world("task6");
    let m = Manifest::load(&manifest_path(), &vocab).expect("valid");
    let e = ManifestPerception::new(m.clone(), &vocab, &mut Wide).expect_err("refused");
    assert_eq!(
        e.message(),
        "tests/data/make-tea/artifacts.toml: predicate `holding`: tests/data/make-tea/models/atom_classifier.pt outputs 2 values, the manifest declares 1"
    );
    let e = ManifestPolicies::new(m, &mut Wide).expect_err("refused");
    assert!(e.message().contains("outputs 2 values, the manifest declares 1"), "{}", e.message());
}
