//! The step-wise executor as a robot stack drives it: stepping by hand is
//! the same episode as `Executor::run`, the observer sees every plan and
//! every behavior start and end in order, the API refuses misuse, and a
//! failing component is named in the error.

use bladec_runtime::testing::{Faults, ReadingsPerception, SymbolicEnv, SymbolicPolicies};
use bladec_runtime::{
    AtomReading, BehaviorCall, ComponentError, Decision, Environment, Executor, ExecutorConfig, Observation, Observer, Parts, Perception, PlanRecord,
    RuntimeError, Stop, Vocabulary,
};
use std::sync::Arc;

fn world(domain: &str, task: &str) -> Arc<Vocabulary> {
    let d = std::fs::read_to_string(format!("../domains/{domain}/domain.bpddl")).expect("domain file");
    let p = std::fs::read_to_string(format!("../domains/{domain}/problems/{task}.bpddl")).expect("problem file");
    Arc::new(Vocabulary::load(&d, &p).expect("shipped files check"))
}

fn env(v: &Vocabulary) -> SymbolicEnv {
    SymbolicEnv::new(v, v.initial_atoms(), Faults::NONE, 0).expect("world")
}

#[derive(Debug, PartialEq)]
enum Event {
    Planned(String),
    Started(String, u32),
    Ended(String, u32, u32),
    Stopped(String),
}

#[derive(Default)]
struct Recorder(Vec<Event>);

impl Observer for Recorder {
    fn planned(&mut self, record: &PlanRecord) {
        self.0.push(Event::Planned(record.goal.clone()));
    }

    fn behavior_started(&mut self, call: &BehaviorCall, frame: u32, vocab: &Vocabulary) {
        self.0.push(Event::Started(call.text(vocab), frame));
    }

    fn behavior_ended(&mut self, segment: &bladec_demo::Segment) {
        self.0.push(Event::Ended(segment.text(), segment.start, segment.end));
    }

    fn stopped(&mut self, stop: &Stop) {
        self.0.push(Event::Stopped(stop.category().into()));
    }
}

/// Drives `episode` against `env` by hand, as a robot's control loop would.
fn drive(episode: &mut bladec_runtime::Episode<'_>, env: &mut SymbolicEnv, vocab: &Vocabulary) -> Vec<&'static str> {
    let mut decisions = Vec::new();
    let mut obs = env.observe(vocab).expect("observes");
    loop {
        match episode.step(obs).expect("steps") {
            Decision::Act(a) => {
                decisions.push("act");
                obs = env.step(&a, vocab).expect("acts");
            }
            Decision::Observe => {
                decisions.push("observe");
                obs = env.observe(vocab).expect("observes");
            }
            Decision::Stop(_) => {
                decisions.push("stop");
                return decisions;
            }
        }
    }
}

#[test]
fn stepping_by_hand_is_the_same_episode_as_run() {
    // Boil Water task 3: a level-2 subplan (the pot blocks the stove) and replans.
    let v = world("boil-water", "task3");
    let whole = Executor::new(v.clone(), ExecutorConfig::default()).run(&mut env(&v), Parts::new(ReadingsPerception, SymbolicPolicies), "t3").expect("runs");
    let exec = Executor::new(v.clone(), ExecutorConfig::default());
    let mut e = env(&v);
    let mut episode = exec.start(Parts::new(ReadingsPerception, SymbolicPolicies), "t3");
    let decisions = drive(&mut episode, &mut e, &v);
    let stepped = episode.finish().expect("report");
    assert_eq!(stepped.stop, Stop::Goal);
    assert_eq!(stepped.trace, whole.trace);
    assert_eq!(stepped.belief, whole.belief);
    // One action per behavior in the symbolic world, and the goal is
    // confirmed by a second look before the stop.
    assert_eq!(decisions.iter().filter(|d| **d == "act").count(), stepped.trace.demo.segments.len());
    assert_eq!(&decisions[decisions.len() - 2..], ["observe", "stop"]);
}

#[test]
fn the_observer_sees_every_plan_and_behavior_in_order() {
    let v = world("boil-water", "task3");
    let mut recorder = Recorder::default();
    let report = Executor::new(v.clone(), ExecutorConfig::default())
        .run(&mut env(&v), Parts::new(ReadingsPerception, SymbolicPolicies).with_observer(&mut recorder), "t3")
        .expect("runs");
    let events = recorder.0;
    let plans: Vec<&Event> = events.iter().filter(|e| matches!(e, Event::Planned(_))).collect();
    assert_eq!(plans.len(), report.trace.plans.len());
    assert_eq!(events.first(), Some(&Event::Planned("the problem's goal".into())));
    assert_eq!(events.last(), Some(&Event::Stopped("goal".into())));
    // Starts and ends alternate, and each pair is the trace's segment.
    let runs: Vec<&Event> = events.iter().filter(|e| matches!(e, Event::Started(..) | Event::Ended(..))).collect();
    assert_eq!(runs.len(), 2 * report.trace.demo.segments.len());
    for (pair, seg) in runs.chunks(2).zip(&report.trace.demo.segments) {
        assert_eq!(pair[0], &Event::Started(seg.text(), seg.start));
        assert_eq!(pair[1], &Event::Ended(seg.text(), seg.start, seg.end));
    }
}

#[test]
fn the_api_refuses_a_step_after_the_stop_and_an_early_finish_interrupts() {
    let v = world("boil-water", "task1");
    let exec = Executor::new(v.clone(), ExecutorConfig::default());
    let mut e = env(&v);
    let mut episode = exec.start(Parts::new(ReadingsPerception, SymbolicPolicies), "t1");
    drive(&mut episode, &mut e, &v);
    assert!(episode.is_stopped());
    let again = episode.step(e.observe(&v).expect("observes"));
    assert!(matches!(again, Err(RuntimeError::State(_))), "{again:?}");

    // Finished after the first action: the running behavior is recorded as
    // unfinished and the episode as interrupted.
    let mut episode = exec.start(Parts::new(ReadingsPerception, SymbolicPolicies), "t1-early");
    let mut e = env(&v);
    let Decision::Act(_) = episode.step(e.observe(&v).expect("observes")).expect("steps") else { panic!("the first decision acts") };
    assert_eq!(episode.behaviors_started(), 1);
    let report = episode.finish().expect("report");
    assert_eq!(report.stop.category(), "budget");
    assert_eq!(report.trace.outcome.detail, "the caller ended the episode");
    assert_eq!(report.trace.demo.segments.len(), 1);
    assert_eq!(report.trace.demo.segments[0].finished, Some(false));
}

/// A camera that fails on its third frame.
struct FlakyCamera(usize);

impl Perception for FlakyCamera {
    fn perceive(&mut self, observation: &Observation, vocab: &Vocabulary) -> Result<Vec<AtomReading>, ComponentError> {
        self.0 += 1;
        if self.0 == 3 {
            return Err(Box::new(std::io::Error::new(std::io::ErrorKind::TimedOut, "camera frame timed out")));
        }
        ReadingsPerception.perceive(observation, vocab)
    }
}

struct NoControllers;

impl bladec_runtime::Policies for NoControllers {
    fn start(&mut self, call: &BehaviorCall, vocab: &Vocabulary) -> Result<Box<dyn bladec_runtime::Policy>, ComponentError> {
        Err(format!("no controller for {}", vocab.action_name(call.action)).into())
    }
}

#[test]
fn a_failing_component_is_named_in_the_error() {
    let v = world("boil-water", "task3");
    let exec = Executor::new(v.clone(), ExecutorConfig::default());
    let err = exec.run(&mut env(&v), Parts::new(FlakyCamera(0), SymbolicPolicies), "flaky").expect_err("the camera fails");
    let RuntimeError::Perception(source) = &err else { panic!("not a perception error: {err:?}") };
    assert!(source.to_string().contains("timed out"));
    assert!(err.to_string().starts_with("perception failed: "), "{err}");

    let err = exec.run(&mut env(&v), Parts::new(ReadingsPerception, NoControllers), "no-controllers").expect_err("no policy");
    let RuntimeError::Policy { behavior, source } = &err else { panic!("not a policy error: {err:?}") };
    assert!(behavior.starts_with('('), "{behavior}");
    assert!(source.to_string().starts_with("no controller for "), "{source}");
}
