//! Diffusion policies bound through `artifacts.toml`: the manifest's
//! diffusion keys validated with line-precise errors, and an executor
//! driving a point robot with a denoiser (an exact one, written here, in
//! place of a trained network): the policy reaches its target and reports
//! done; one that never reports done is stopped by the step budget and
//! replanned until the replan budget ends the run; unbound behaviors go to
//! the fallback policies, whose observations feed the next policy's history.

use bladec_runtime::bindings::{ManifestPolicies, Model, ModelLoader};
use bladec_runtime::diffusion::{alpha_bars, ScheduleKind};
use bladec_runtime::manifest::Manifest;
use bladec_runtime::{
    Action, AtomReading, BehaviorCall, BudgetKind, Budgets, ComponentError, Environment, Executor, ExecutorConfig, Observation, Parts, Perception, Policies,
    Policy, PolicyStep, RuntimeError, Stop, Tensor, Vocabulary,
};
use std::cell::RefCell;
use std::path::{Path, PathBuf};
use std::rc::Rc;

const DOMAIN: &str = "(define (domain reach) (:requirements :strips :typing) (:types place)
  (:predicates (at ?p - place) (rested))
  (:action go :parameters (?p - place) :precondition (and) :effect (and (at ?p)))
  (:action rest :parameters () :precondition (and) :effect (and (rested))))";

/// The same, where `go` needs `rest` first.
const RESTED_FIRST: &str = "(define (domain reach) (:requirements :strips :typing) (:types place)
  (:predicates (at ?p - place) (rested))
  (:action go :parameters (?p - place) :precondition (rested) :effect (and (at ?p)))
  (:action rest :parameters () :precondition (and) :effect (and (rested))))";

fn problem(goal: &str) -> String {
    format!("(define (problem p) (:domain reach) (:objects a b - place) (:init) (:goal (and {goal})))")
}

/// A point on a line: command `[dx]` (clamped to 0.05) moves it; `(at p)`
/// holds within 0.02 of `p`'s target; `(rested)` after two commands of
/// exactly `[-0.01]` (what the `rest` policy below commands).
struct Line {
    x: f32,
    targets: [f32; 2],
    frame: u64,
    rested: bool,
    rests: u32,
}

impl Line {
    fn obs(&self, vocab: &Vocabulary) -> Observation {
        let mut features = std::collections::BTreeMap::new();
        features.insert("pos".to_string(), Tensor::vector(vec![self.x]));
        features.insert("target a".to_string(), Tensor::vector(vec![self.targets[0]]));
        features.insert("target b".to_string(), Tensor::vector(vec![self.targets[1]]));
        let mut atoms = Vec::new();
        for (i, name) in ["a", "b"].iter().enumerate() {
            let atom = vocab.parse_atom(&format!("(at {name})")).expect("atom");
            atoms.push(AtomReading { atom, value: (self.x - self.targets[i]).abs() < 0.02, confidence: 1.0 });
        }
        atoms.push(AtomReading { atom: vocab.parse_atom("(rested)").expect("atom"), value: self.rested, confidence: 1.0 });
        Observation { frame: self.frame, features, atoms }
    }
}

impl Environment for Line {
    fn observe(&mut self, vocab: &Vocabulary) -> Result<Observation, ComponentError> {
        Ok(self.obs(vocab))
    }

    fn step(&mut self, action: &Action, vocab: &Vocabulary) -> Result<Observation, ComponentError> {
        let Action::Command(c) = action else { return Err("commands only".into()) };
        if c[0] == -0.01 {
            self.rests += 1;
            self.rested = self.rests >= 2;
        }
        self.x += c[0].clamp(-0.05, 0.05);
        self.frame += 1;
        Ok(self.obs(vocab))
    }
}

struct Truth;

impl Perception for Truth {
    fn perceive(&mut self, observation: &Observation, _vocab: &Vocabulary) -> Result<Vec<AtomReading>, ComponentError> {
        Ok(observation.atoms.clone())
    }
}

/// Writes a manifest binding `go` to a diffusion denoiser into a fresh
/// directory (with an empty model file: the loader below is the model).
fn manifest_dir(name: &str, extra: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("bladec-diffusion-test-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    std::fs::write(dir.join("go.pt"), b"").expect("model file");
    let text = format!(
        r#"version = 1

[fields]
"pos" = {{ shape = [1] }}
"target {{0}}" = {{ shape = [1] }}

[[predicate]]
name = "at"
source = "sensor"

[[predicate]]
name = "rested"
source = "sensor"

[[behavior]]
name = "go"
model = "go.pt"
kind = "diffusion"
inputs = ["pos", "target {{0}}"]
history = 2
chunk = 4
execute = 2
train_steps = 50
sampling_steps = 8
schedule = "cosine"
command_size = 1
action_scale = [0.05]
action_offset = [0.0]
input_shape = [9]
output_shape = [4, 2]
done_threshold = 0.5
{extra}"#
    );
    std::fs::write(dir.join("artifacts.toml"), text).expect("manifest");
    dir
}

/// The exact denoiser of a data distribution concentrated on one chunk:
/// every step moves towards the target of the current observation, done
/// once there (`never_done`: done never, and standing still). It records
/// every history it is given.
struct Exact {
    never_done: bool,
    histories: Rc<RefCell<Vec<Vec<f32>>>>,
}

struct ExactModel {
    never_done: bool,
    alpha_bar: Vec<f64>,
    histories: Rc<RefCell<Vec<Vec<f32>>>>,
}

impl Model for ExactModel {
    fn forward(&mut self, x: &[f32], shape: &[usize]) -> Result<Vec<f32>, RuntimeError> {
        if shape != [1, 9] || x.len() != 9 {
            return Err(RuntimeError::Artifact(format!("shape {shape:?}")));
        }
        // [pos, target] x 2 history, 4 noisy actions, timestep.
        let (pos, target) = (x[2], x[3]);
        let t = x[8] as usize;
        self.histories.borrow_mut().push(x[..4].to_vec());
        let (sa, sn) = (self.alpha_bar[t].sqrt() as f32, (1.0 - self.alpha_bar[t]).sqrt() as f32);
        let mut out = Vec::new();
        let mut p = pos;
        for k in 0..4 {
            let a = if self.never_done { 0.0 } else { ((target - p) / 0.05).clamp(-1.0, 1.0) };
            p += a * 0.05;
            out.push((x[4 + k] - sa * a) / sn);
            let done = !self.never_done && (target - pos).abs() < 0.01;
            out.push(if done { 1.0 } else { 0.0 });
        }
        Ok(out)
    }
}

impl ModelLoader for Exact {
    fn load(&mut self, _path: &Path) -> Result<Box<dyn Model>, RuntimeError> {
        Ok(Box::new(ExactModel { never_done: self.never_done, alpha_bar: alpha_bars(ScheduleKind::Cosine, 50), histories: self.histories.clone() }))
    }
}

fn config(max_replans: u32) -> ExecutorConfig {
    ExecutorConfig { budgets: Budgets { max_replans, max_steps: 2000, max_behavior_steps: 60, ..Budgets::default() }, ..ExecutorConfig::default() }
}

#[test]
fn a_diffusion_policy_reaches_its_target_and_reports_done() {
    let vocab = Vocabulary::load(DOMAIN, &problem("(at b)")).expect("checks");
    let dir = manifest_dir("reach", "");
    let manifest = Manifest::load(&dir.join("artifacts.toml"), &vocab).expect("valid");
    let spec = manifest.behaviors["go"].diffusion.clone().expect("a diffusion policy");
    assert_eq!((spec.history, spec.chunk, spec.execute, spec.sampling_steps), (2, 4, 2, 8));
    let histories = Rc::new(RefCell::new(Vec::new()));
    let mut policies = ManifestPolicies::new(manifest, &mut Exact { never_done: false, histories: histories.clone() }).expect("loads").with_seed(3);
    let mut env = Line { x: 0.0, targets: [0.3, 0.5], frame: 0, rested: false, rests: 0 };
    let exec = Executor::new(vocab, config(3));
    let report = exec.run(&mut env, Parts::new(Truth, &mut policies), "reach").expect("runs");
    assert_eq!(report.stop, Stop::Goal, "{:#?}", report.trace.outcome);
    assert_eq!(report.replans, 0);
    let seg = &report.trace.demo.segments[0];
    assert_eq!((seg.behavior.as_str(), seg.finished), ("go", Some(true)));
    // 0.5 in steps of 0.05, then the step that reports done.
    assert!((10..=12).contains(&(seg.end - seg.start)), "{seg:?}");
    assert!((env.x - 0.5).abs() < 0.02, "{}", env.x);
}

#[test]
fn a_policy_that_never_reports_done_is_stopped_by_the_step_budget_and_replanned() {
    let vocab = Vocabulary::load(DOMAIN, &problem("(at b)")).expect("checks");
    let dir = manifest_dir("never", "");
    let manifest = Manifest::load(&dir.join("artifacts.toml"), &vocab).expect("valid");
    let histories = Rc::new(RefCell::new(Vec::new()));
    let mut policies = ManifestPolicies::new(manifest, &mut Exact { never_done: true, histories }).expect("loads");
    let mut env = Line { x: 0.0, targets: [0.3, 0.5], frame: 0, rested: false, rests: 0 };
    let exec = Executor::new(vocab, config(2));
    let report = exec.run(&mut env, Parts::new(Truth, &mut policies), "never").expect("runs");
    assert_eq!(report.stop, Stop::Budget(BudgetKind::Replans), "{:#?}", report.trace.outcome);
    let segs = &report.trace.demo.segments;
    assert_eq!(segs.len(), 3, "the first run and two replanned ones");
    assert!(segs.iter().all(|s| s.finished == Some(false) && s.end - s.start == 60), "{segs:?}");
    let reasons: Vec<&str> = report.trace.plans.iter().skip(1).map(|p| p.reason.as_str()).collect();
    assert_eq!(reasons, vec!["(go b) did not finish within 60 steps"; 2]);
}

/// `rest` as a scripted fallback policy: `[-0.01]` three times.
struct Rest;
struct Resting(u32);

impl Policy for Resting {
    fn act(&mut self, _observation: &Observation) -> Result<PolicyStep, ComponentError> {
        self.0 += 1;
        Ok(PolicyStep { action: Action::Command(vec![-0.01]), done: self.0 >= 3 })
    }
}

impl Policies for Rest {
    fn start(&mut self, call: &BehaviorCall, vocab: &Vocabulary) -> Result<Box<dyn Policy>, ComponentError> {
        assert_eq!(vocab.action_name(call.action), "rest", "only unbound behaviors reach the fallback");
        Ok(Box::new(Resting(0)))
    }
}

#[test]
fn unbound_behaviors_fall_back_and_their_observations_start_the_next_history() {
    let vocab = Vocabulary::load(RESTED_FIRST, &problem("(at a)")).expect("checks");
    let dir = manifest_dir("fallback", "");
    let manifest = Manifest::load(&dir.join("artifacts.toml"), &vocab).expect("valid");
    let histories = Rc::new(RefCell::new(Vec::new()));
    let mut policies =
        ManifestPolicies::new(manifest, &mut Exact { never_done: false, histories: histories.clone() }).expect("loads").with_fallback(Box::new(Rest));
    assert!(policies.binds("go") && !policies.binds("rest"));
    // Loading ran the model once on zeros, to check its shapes.
    histories.borrow_mut().clear();
    let mut env = Line { x: 0.1, targets: [0.3, 0.5], frame: 0, rested: false, rests: 0 };
    let exec = Executor::new(vocab, config(3));
    let report = exec.run(&mut env, Parts::new(Truth, &mut policies), "mixed").expect("runs");
    assert_eq!(report.stop, Stop::Goal, "{:#?}", report.trace);
    let order: Vec<&str> = report.trace.demo.segments.iter().map(|s| s.behavior.as_str()).collect();
    assert_eq!(order, ["rest", "go"]);
    // `rest` saw x = 0.1, 0.09, 0.08 and left the point at 0.07: `go`'s first
    // history is the last observation `rest` was given, then its own.
    let first = histories.borrow()[0].clone();
    let want = [0.08, 0.3, 0.07, 0.3];
    assert!(first.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-5), "{first:?}");
}

/// The test manifest with `from` replaced by `to`, validated.
fn error_for(from: &str, to: &str) -> String {
    let vocab = Vocabulary::load(DOMAIN, &problem("(at b)")).expect("checks");
    let dir = manifest_dir("errors", "");
    let path = dir.join("artifacts.toml");
    let text = std::fs::read_to_string(&path).expect("manifest");
    assert!(text.contains(from), "{from}");
    match Manifest::parse(&path, &text.replacen(from, to, 1), &vocab) {
        Ok(_) => panic!("accepted: {to}"),
        Err(e) => e.to_string().replace(&format!("{}", path.display()), "artifacts.toml"),
    }
}

#[test]
fn bad_diffusion_entries_name_the_line() {
    assert_eq!(
        error_for("kind = \"diffusion\"", "kind = \"difusion\""),
        "artifacts.toml:18:8: unknown policy kind `difusion`\n  help: a policy is `direct` (observation in, action out) or `diffusion`"
    );
    assert_eq!(error_for("execute = 2", "execute = 5"), "artifacts.toml:22:11: `execute` is 5 but must be between 1 and chunk (4)");
    assert_eq!(
        error_for("sampling_steps = 8", "sampling_steps = 80"),
        "artifacts.toml:24:18: `sampling_steps` is 80 but must be between 1 and train_steps (50)\n  help: DDIM samples in a subset of the training timesteps"
    );
    assert_eq!(error_for("history = 2", "history = 0"), "artifacts.toml:20:11: `history` must be at least 1");
    assert_eq!(
        error_for("schedule = \"cosine\"", "schedule = \"linear\""),
        "artifacts.toml:25:12: unknown noise schedule `linear`\n  help: the runtime knows `cosine`"
    );
    assert_eq!(
        error_for("schedule = \"cosine\"", "schedule = \"cosine\"\nprediction = \"x0\""),
        "artifacts.toml:26:14: unknown denoiser prediction `x0`\n  help: `epsilon` (the noise, the default) or `sample` (the clean chunk)"
    );
    assert_eq!(error_for("action_scale = [0.05]", "action_scale = [0.05, 1.0]"), "artifacts.toml:27:16: `action_scale` has 2 values but command_size is 1");
    assert_eq!(error_for("action_scale = [0.05]", "action_scale = [0.0]"), "artifacts.toml:27:16: `action_scale` holds 0; every value must be positive");
    assert_eq!(
        error_for("input_shape = [9]", "input_shape = [8]"),
        "artifacts.toml:29:15: input_shape [8] has 8 values; a diffusion denoiser takes history (2) x the inputs (2) + chunk (4) x command_size (1) + 1 timestep = 9\n  help: use input_shape = [9]"
    );
    assert_eq!(
        error_for("output_shape = [4, 2]", "output_shape = [4, 1]"),
        "artifacts.toml:30:16: output_shape [4, 1] has 4 values; a diffusion denoiser outputs, per chunk step, command_size (1) noise values and a done probability\n  help: use output_shape = [4, 2]"
    );
    let e = error_for("train_steps = 50\n", "");
    assert!(e.starts_with("artifacts.toml:16:8: diffusion policy `go` needs `train_steps`"), "{e}");
    assert_eq!(error_for("kind = \"diffusion\"\n", ""), "artifacts.toml:19:11: `history` is only for kind = \"diffusion\" (behavior `go`)");
}
