//! How a robot stack links the runtime: implement the four interfaces over
//! your sensors and controllers, hand them to the executor, read the trace.
//!
//! Here the "robot" is a one-joint drawer world: the drawer's opening (in
//! metres) is the only state, a velocity command moves it, perception
//! thresholds the measured opening, and the policies are proportional
//! controllers that report done at their target. A real stack would wrap
//! its cameras, classifiers and motion controllers the same way.
//!
//! `cargo run -p bladec-runtime --example robot_stack`

use bladec_runtime::{
    Action, AtomReading, BehaviorCall, Environment, Executor, ExecutorConfig, Observation, Parts, Perception, Policies, Policy, PolicyStep, RuntimeError,
    Tensor, Vocabulary,
};

const DOMAIN: &str = r#"
(define (domain drawer-bot)
  (:requirements :strips :typing :negative-preconditions :blade)
  (:types drawer)
  (:predicates (is-open ?d - drawer))
  (:behavior open-drawer
    :parameters (?d - drawer)
    :precondition (not (is-open ?d))
    :effect (is-open ?d)
    :body (then (close) (push ?d) (open)))
  (:behavior close-drawer
    :parameters (?d - drawer)
    :precondition (is-open ?d)
    :effect (not (is-open ?d))
    :body (then (close) (push ?d) (open))))
"#;

const PROBLEM: &str = "(define (problem open-it) (:domain drawer-bot) (:objects top - drawer) (:init) (:goal (is-open top)))";

/// The world: the drawer's opening, moved by velocity commands.
struct DrawerWorld {
    opening: f32,
    frame: u64,
}

impl DrawerWorld {
    fn observation(&self) -> Observation {
        let mut o = Observation { frame: self.frame, ..Observation::default() };
        o.features.insert("pose top".into(), Tensor::vector(vec![self.opening]));
        o
    }
}

impl Environment for DrawerWorld {
    fn observe(&mut self, _vocab: &Vocabulary) -> Result<Observation, RuntimeError> {
        Ok(self.observation())
    }

    fn step(&mut self, action: &Action, _vocab: &Vocabulary) -> Result<Observation, RuntimeError> {
        let Action::Command(v) = action else { return Err(RuntimeError::new("this robot takes velocity commands")) };
        let velocity = v.first().copied().unwrap_or(0.0).clamp(-0.05, 0.05);
        self.opening = (self.opening + velocity).clamp(0.0, 0.3);
        self.frame += 1;
        Ok(self.observation())
    }
}

/// `(is-open d)` when the measured opening exceeds 20 cm; confidence grows
/// with the distance from that threshold.
struct OpeningSensor;

impl Perception for OpeningSensor {
    fn perceive(&mut self, obs: &Observation, vocab: &Vocabulary) -> Result<Vec<AtomReading>, RuntimeError> {
        let mut out = Vec::new();
        for name in ["top"] {
            let Some(t) = obs.features.get(&format!("pose {name}")) else { continue };
            let atom = vocab.parse_atom(&format!("(is-open {name})")).map_err(RuntimeError::new)?;
            let x = t.data[0];
            out.push(AtomReading { atom, value: x > 0.2, confidence: (0.5 + (x - 0.2).abs() * 5.0).min(1.0) });
        }
        Ok(out)
    }
}

/// A proportional controller towards a target opening.
struct Reach {
    target: f32,
}

impl Policy for Reach {
    fn act(&mut self, obs: &Observation) -> Result<PolicyStep, RuntimeError> {
        let x = obs.features.get("pose top").map_or(0.0, |t| t.data[0]);
        let error = self.target - x;
        Ok(PolicyStep { action: Action::Command(vec![error]), done: error.abs() < 0.06 })
    }
}

struct Controllers;

impl Policies for Controllers {
    fn start(&mut self, call: &BehaviorCall, vocab: &Vocabulary) -> Result<Box<dyn Policy>, RuntimeError> {
        match vocab.action_name(call.action).as_str() {
            "open-drawer" => Ok(Box::new(Reach { target: 0.3 })),
            "close-drawer" => Ok(Box::new(Reach { target: 0.0 })),
            other => Err(RuntimeError::new(format!("no controller for {other}"))),
        }
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let vocab = bladec_runtime::vocab::load(DOMAIN, PROBLEM)?;
    let mut world = DrawerWorld { opening: 0.0, frame: 0 };
    let mut executor = Executor::new(&vocab, ExecutorConfig::default());
    let report = executor.run(Parts { environment: &mut world, perception: &mut OpeningSensor, policies: &mut Controllers, geometry: None }, "drawer-demo")?;
    println!("stop: {} ({}), {} low-level steps, {} replans", report.stop.category(), report.stop.detail(), report.steps, report.replans);
    println!("{}", serde_json::to_string_pretty(&report.trace)?);
    Ok(())
}
