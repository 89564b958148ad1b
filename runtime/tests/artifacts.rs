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
    /// A batch `[B, n]` in, one output per row.
    fn forward(&mut self, x: &[f32], shape: &[usize]) -> Result<Vec<f32>, RuntimeError> {
        let width = shape.get(1).copied().unwrap_or(x.len()).max(1);
        Ok(match self.0.as_str() {
            "atom_classifier.pt" => x.chunks(width).map(|r| r[0] * r[1] + 0.5 * (1.0 - r[1])).collect(),
            "done_policy.pt" => x.chunks(width).map(|_| 1.0 / (1.0 + (-8.0f32).exp())).collect(),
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
        assert_eq!(reference.len(), got.len());
        assert!(reference.iter().zip(&got).all(|(a, b)| (a - b).abs() < 1e-6));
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
    assert_eq!(
        error_for("threshold = 0.5", "threshold = 0.5\nscope = [[[\"is-visible\"]], []]"),
        format!("{f}:28:9: scope names `is-visible`, which is not a static unary predicate of the domain\n  help: a scope restricts arguments by predicates no behavior changes, such as `is-block`")
    );
    assert_eq!(
        error_for("threshold = 0.5", "threshold = 0.5\nscope = [[]]"),
        format!("{f}:28:9: scope has 1 argument list(s) but `is-placed-on` takes 2 argument(s)\n  help: give one list of kinds per argument (each a list of static unary predicates), `[]` for any object")
    );
    assert_eq!(
        error_for("version = 1", "version = 1\ndomain = \"nowhere.bpddl\""),
        format!("{f}:9:10: domain file `tests/data/make-tea/nowhere.bpddl` does not exist\n  help: paths are relative to the manifest's directory")
    );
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

#[test]
fn fluent_predicates_the_manifest_leaves_out_are_read_from_the_sensors() {
    // `holding` without an entry: its readings come from the observation itself.
    let vocab = world("task6");
    let text = std::fs::read_to_string(manifest_path()).expect("manifest");
    let entry = "[[predicate]]\nname = \"holding\"\nsource = \"model\"\nmodel = \"models/atom_classifier.pt\"\ninputs = [\"truth holding {0}\"]\ninput_shape = [2]\noutput_shape = [1]\n";
    assert!(text.contains(entry));
    let m = Manifest::parse(&manifest_path(), &text.replacen(entry, "", 1), &vocab).expect("a partial manifest is valid");
    assert!(!m.predicates.contains_key("holding"));
    let mut env = SymbolicEnv::new(
        &vocab,
        vocab.problem.init.iter().map(|a| bladec_planner::task::AtomKey { predicate: a.predicate, args: a.args.clone().into_boxed_slice() }).collect(),
        Faults::NONE,
        0,
    )
    .expect("world")
    .with_features();
    let mut p = ManifestPerception::new(m, &vocab, &mut Reference).expect("loads");
    use bladec_runtime::{Environment, Perception};
    let obs = env.observe(&vocab).expect("observes");
    let readings = p.perceive(&obs, &vocab).expect("perceives");
    let holding = vocab.predicate("holding").expect("holding");
    let passed: Vec<_> = readings.iter().filter(|r| r.atom.predicate == holding).collect();
    let reported: Vec<_> = obs.atoms.iter().filter(|r| r.atom.predicate == holding).collect();
    assert!(!reported.is_empty());
    assert_eq!(passed, reported, "the sensor's own readings, unchanged");
}

/// A classifier that answers `NaN`, or one value whatever the batch.
struct Broken(&'static str);
struct BrokenModel(&'static str);

impl Model for BrokenModel {
    fn forward(&mut self, _x: &[f32], shape: &[usize]) -> Result<Vec<f32>, RuntimeError> {
        Ok(match self.0 {
            "nan" if shape[0] == 1 && _x.iter().all(|&v| v == 0.0) => vec![0.5],
            "nan" => vec![f32::NAN; shape[0]],
            _ => vec![0.5],
        })
    }
}

impl ModelLoader for Broken {
    fn load(&mut self, _path: &Path) -> Result<Box<dyn Model>, RuntimeError> {
        Ok(Box::new(BrokenModel(self.0)))
    }
}

#[test]
fn classifiers_that_do_not_batch_or_answer_nan_are_errors() {
    let vocab = world("task6");
    let m = Manifest::load(&manifest_path(), &vocab).expect("valid");
    let e = ManifestPerception::new(m.clone(), &vocab, &mut Broken("unbatched")).expect_err("refused at load");
    assert_eq!(
        e.message(),
        "tests/data/make-tea/artifacts.toml: predicate `holding`: tests/data/make-tea/models/atom_classifier.pt maps a batch of 2 inputs to 1 values; a classifier maps [B, 2] to B probabilities"
    );
    let mut p = ManifestPerception::new(m, &vocab, &mut Broken("nan")).expect("loads: zeros give a number");
    let mut env = SymbolicEnv::new(
        &vocab,
        vocab.problem.init.iter().map(|a| bladec_planner::task::AtomKey { predicate: a.predicate, args: a.args.clone().into_boxed_slice() }).collect(),
        Faults::NONE,
        0,
    )
    .expect("world")
    .with_features();
    use bladec_runtime::{Environment, Perception};
    let obs = env.observe(&vocab).expect("observes");
    let e = p.perceive(&obs, &vocab).expect_err("NaN is refused");
    assert!(e.to_string().starts_with("classifier tests/data/make-tea/models/atom_classifier.pt returned NaN for (holding "), "{}", e.to_string());
    assert!(e.to_string().ends_with("; a probability must be a number in [0, 1]"), "{}", e.to_string());
}

#[test]
fn a_manifest_names_its_domain() {
    let dir = std::env::temp_dir().join(format!("bladec-manifest-domain-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    std::fs::write(dir.join("domain.bpddl"), "(define (domain d))").expect("domain");
    std::fs::write(dir.join("a.toml"), "version = 1\ndomain = \"domain.bpddl\"\n[fields]\n").expect("manifest");
    assert_eq!(Manifest::declared_domain(&dir.join("a.toml")).expect("reads"), Some(dir.join("domain.bpddl")));
    std::fs::write(dir.join("b.toml"), "version = 1\n").expect("manifest");
    assert_eq!(Manifest::declared_domain(&dir.join("b.toml")).expect("reads"), None);
    std::fs::write(dir.join("c.toml"), "version = 1\ndomain = 3\n").expect("manifest");
    let e = Manifest::declared_domain(&dir.join("c.toml")).expect_err("not a string");
    assert_eq!((e.line, e.column), (2, 10), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
