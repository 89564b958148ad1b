//! How a robot stack links the runtime: implement perception and policies
//! over your sensors and controllers, keep your own control loop, and step
//! the executor with each observation; an observer sees every plan and
//! every behavior start and end.
//!
//! Here the "robot" is a one-joint drawer: the drawer's opening (in metres)
//! is the only state, a velocity command moves it, perception thresholds
//! the measured opening, and the policies are proportional controllers
//! that report done at their target. A real stack would wrap its cameras,
//! classifiers and motion controllers the same way, and call
//! `episode.step` from its control loop at its own rate.
//!
//! `cargo run -p bladec-runtime --example robot_stack`

use bladec_runtime::{
    Action, AtomReading, BehaviorCall, ComponentError, Decision, Executor, ExecutorConfig, Observation, Observer, Parts, Perception, PlanRecord, Policies,
    Policy, PolicyStep, Stop, Tensor, Vocabulary,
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

    /// Applies one velocity command (the robot's driver would do this).
    fn apply(&mut self, action: &Action) -> Result<(), ComponentError> {
        let Action::Command(v) = action else { return Err("this robot takes velocity commands".into()) };
        let velocity = v.first().copied().unwrap_or(0.0).clamp(-0.05, 0.05);
        self.opening = (self.opening + velocity).clamp(0.0, 0.3);
        self.frame += 1;
        Ok(())
    }
}

/// `(is-open d)` when the measured opening exceeds 20 cm; confidence grows
/// with the distance from that threshold.
struct OpeningSensor;

impl Perception for OpeningSensor {
    fn perceive(&mut self, obs: &Observation, vocab: &Vocabulary) -> Result<Vec<AtomReading>, ComponentError> {
        let mut out = Vec::new();
        for name in ["top"] {
            let Some(t) = obs.features.get(&format!("pose {name}")) else { continue };
            let atom = vocab.parse_atom(&format!("(is-open {name})"))?;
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
    fn act(&mut self, obs: &Observation) -> Result<PolicyStep, ComponentError> {
        let x = obs.features.get("pose top").map_or(0.0, |t| t.data[0]);
        let error = self.target - x;
        Ok(PolicyStep { action: Action::Command(vec![error]), done: error.abs() < 0.06 })
    }
}

struct Controllers;

impl Policies for Controllers {
    fn start(&mut self, call: &BehaviorCall, vocab: &Vocabulary) -> Result<Box<dyn Policy>, ComponentError> {
        match vocab.action_name(call.action).as_str() {
            "open-drawer" => Ok(Box::new(Reach { target: 0.3 })),
            "close-drawer" => Ok(Box::new(Reach { target: 0.0 })),
            other => Err(format!("no controller for {other}").into()),
        }
    }
}

/// Logs what the executor does, as a robot stack's monitoring would.
struct Log;

impl Observer for Log {
    fn planned(&mut self, record: &PlanRecord) {
        println!("frame {:>3}: planned {} ({}): {}", record.frame, record.goal, record.reason, record.plan.join(" "));
    }

    fn behavior_started(&mut self, call: &BehaviorCall, frame: u32, vocab: &Vocabulary) {
        println!("frame {frame:>3}: start {}", call.text(vocab));
    }

    fn behavior_ended(&mut self, segment: &bladec_demo::Segment) {
        println!("frame {:>3}: end {} (finished: {})", segment.end, segment.text(), segment.finished == Some(true));
    }

    fn stopped(&mut self, stop: &Stop) {
        println!("stop: {} ({})", stop.category(), stop.detail());
    }
}

fn main() -> Result<(), ComponentError> {
    let vocab = Vocabulary::load(DOMAIN, PROBLEM)?;
    let mut robot = DrawerWorld { opening: 0.0, frame: 0 };
    let executor = Executor::new(vocab, ExecutorConfig::default());
    let mut episode = executor.start(Parts::new(OpeningSensor, Controllers).with_observer(Log), "drawer-demo");
    // The robot's control loop: observe, let the executor decide, act.
    loop {
        match episode.step(robot.observation())? {
            Decision::Act(action) => robot.apply(&action)?,
            Decision::Observe => {}
            Decision::Stop(_) => break,
        }
    }
    let report = episode.finish()?;
    println!("{} low-level steps, {} replans", report.steps, report.replans);
    println!("{}", serde_json::to_string_pretty(&report.trace)?);
    Ok(())
}
