//! CALVIN tasks 1-6 end to end in the simulated desk: ground-truth
//! perception, scripted primitives, the runtime's executor.

use bladec_runtime::Vocabulary;
use bladec_sim::episode::{explain_failure, run_task_episode, sim_executor_config, TaskSetup};
use bladec_sim::{run_episode, EpisodeSpec, SceneSpec};
use std::path::Path;

fn root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

fn load(task: u32) -> (SceneSpec, std::sync::Arc<Vocabulary>) {
    let (scene, vocab, _) = load_with_truth(task);
    (scene, std::sync::Arc::new(vocab))
}

/// The task's problem (the robot's belief) and, for tasks 4 and 5, the
/// true initial state (`truth/taskN.bpddl`) as a vocabulary of its own.
fn load_with_truth(task: u32) -> (SceneSpec, Vocabulary, Option<Vocabulary>) {
    let dir = root().join("domains/calvin");
    let scene = SceneSpec::load(&dir.join("scene.toml")).expect("scene loads");
    let d = std::fs::read_to_string(dir.join("domain.bpddl")).expect("domain");
    let p = std::fs::read_to_string(dir.join(format!("problems/task{task}.bpddl"))).expect("problem");
    let truth = std::fs::read_to_string(dir.join(format!("truth/task{task}.bpddl"))).ok().map(|t| Vocabulary::load(&d, &t).expect("truth checks"));
    (scene, Vocabulary::load(&d, &p).expect("checks"), truth)
}

/// The vocabulary whose `:init` is the true initial state.
fn true_state(task: u32) -> Vocabulary {
    let (_, belief, truth) = load_with_truth(task);
    truth.unwrap_or(belief)
}

fn episode(task: u32, state: u64) -> bladec_sim::SimEpisode {
    let (scene, vocab, truth) = load_with_truth(task);
    let setup = TaskSetup { name: format!("task{task}"), truth: truth.map(|t| vocab.atoms_of_problem(&t).expect("same objects")) };
    let spec = EpisodeSpec { state, seed: 0, noise: 0.0, perturb: 0.0, record: false };
    let e = run_task_episode(&scene, &std::sync::Arc::new(vocab), &setup, &spec, &sim_executor_config(), &mut |_| {}).expect("episode runs");
    if !e.success {
        eprintln!("{}", serde_json::to_string_pretty(&e.report.trace).unwrap_or_default());
    }
    e
}

macro_rules! task_test {
    ($name:ident, $task:expr, $min_behaviors:expr) => {
        #[test]
        fn $name() {
            for state in 0..2 {
                let e = episode($task, state);
                assert!(e.success, "task {} state {state}: {}", $task, explain_failure(&e));
                assert!(e.report.trace.demo.segments.len() >= $min_behaviors, "{:?}", e.report.trace.demo.segments);
            }
        }
    };
}

task_test!(task1_turn_off_all_lights, 1, 2);
task_test!(task2_blocks_into_the_closed_drawer, 2, 4);
task_test!(task3_blocks_into_the_open_drawer, 3, 3);
task_test!(task4_red_block_hidden_in_the_drawer, 4, 3);
task_test!(task5_red_block_behind_the_sliding_door, 5, 3);
task_test!(task6_block_in_the_path_of_the_door, 6, 3);

#[test]
fn demos_follow_the_domain_and_the_gripper_automaton() {
    use bladec_runtime::behavior::{all_hold, AtomSet, GroundBehavior};
    let (scene, _) = load(1);
    // Demos start from the true initial states.
    let vocabs: Vec<Vocabulary> = (1..=6).map(true_state).collect();
    let opts = bladec_sim::demos::DemoOptions::default();
    let mut behaviors = 0;
    for i in 0..3 {
        let d = bladec_sim::demos::generate(&scene, &vocabs, 11, i, &opts).expect("demo");
        let v = &vocabs[0];
        assert_eq!(d.proprio.len(), d.trace.frames as usize);
        assert_eq!(d.features.len(), d.trace.frames as usize);
        assert!(d.proprio.iter().enumerate().all(|(k, r)| r.t == k as u64));
        // Replay: every segment's preconditions hold in the state predicted
        // from `init` and the earlier segments' effects (Algorithm 1).
        let mut state: AtomSet = d.trace.init.iter().map(|a| v.parse_atom(a).expect("init atom")).collect();
        let task = bladec_planner::ground(&v.domain, &v.problem_with_init(&state), &Default::default()).expect("grounds").task;
        let mut gripper = "open".to_string();
        let mut prev_end = None;
        for s in &d.trace.segments {
            assert!(s.start <= s.end && s.end < d.trace.frames, "{s:?}");
            assert!(prev_end.is_none_or(|e| s.start > e), "segments overlap: {s:?}");
            prev_end = Some(s.end);
            let b = (0..task.ops.len() as u32)
                .filter_map(|o| GroundBehavior::from_task(&task, bladec_planner::task::OpId(o)))
                .find(|b| v.action_name(b.call.action) == s.behavior && b.call.args.iter().map(|&o| v.object_name(o)).collect::<Vec<_>>() == s.args)
                .expect("segment is a ground behavior");
            assert!(all_hold(&b.pre, &state), "{} {:?}: preconditions fail", s.behavior, s.args);
            b.apply(&mut state);
            // The primitives are the behavior's body, in order, and drive the
            // gripper automaton legally.
            let body: Vec<String> = v.domain.actions[b.call.action.index()]
                .body
                .as_ref()
                .expect("body")
                .steps
                .iter()
                .map(|st| v.domain.name_of(v.domain.primitives.primitives[st.primitive.index()].name).to_string())
                .collect();
            let prims = s.primitives.as_deref().unwrap_or_default();
            assert_eq!(prims.iter().map(|p| p.name.clone()).collect::<Vec<_>>(), body);
            for p in prims {
                let def = v.domain.primitives.primitives.iter().find(|d| v.domain.name_of(d.name) == p.name).expect("primitive");
                let from: Vec<&str> = def.from.iter().map(|st| v.domain.name_of(v.domain.primitives.states[st.index()])).collect();
                assert!(from.contains(&gripper.as_str()), "{} from {gripper}", p.name);
                gripper = v.domain.name_of(v.domain.primitives.states[def.to.index()]).to_string();
            }
            behaviors += 1;
        }
        // Holding an object shows as contact in the proprioception stream.
        let lifts = d.trace.segments.iter().filter(|s| s.behavior.starts_with("lift")).count();
        if lifts > 0 {
            assert!(d.proprio.iter().any(|r| r.contact.ends_with("block")));
        }
    }
    assert!(behaviors >= 9, "{behaviors}");
}

#[test]
fn sampled_states_realise_the_problems_hidden_and_blocking_facts() {
    use bladec_sim::sampler::{init_atoms, realise};
    use bladec_sim::truth::{truth, Grounding};
    use bladec_sim::world::World;
    for (task, atom, holds) in [
        (4, "(is-in red-block drawer)", true),
        (4, "(is-visible red-block)", false),
        (5, "(is-visible red-block)", false),
        (6, "(is-blocking pink-block slider)", true),
        (1, "(is-blocking pink-block slider)", false),
    ] {
        let (scene, _) = load(task);
        let vocab = true_state(task);
        let g = Grounding::new(&scene, &vocab).expect("grounds");
        for state in 0..5 {
            let mut w = World::new(scene.clone());
            realise(&mut w, &vocab, &g, &init_atoms(&vocab), state).expect("realises");
            let t = truth(&w, &vocab, &g);
            let a = vocab.parse_atom(atom).expect("atom");
            assert_eq!(t.atoms.contains(&a), holds, "task {task} state {state}: {atom}");
            // Hidden objects' atoms are not reported to perception.
            if atom == "(is-visible red-block)" {
                let readings = t.readings(&g);
                assert!(readings.iter().any(|r| r.atom == a && !r.value));
                assert!(!readings.iter().any(|r| vocab.atom_text(&r.atom).starts_with("(is-in red-block")));
            }
        }
    }
}

#[test]
fn a_scene_must_cover_every_object_and_predicate() {
    let (mut scene, vocab) = load(1);
    scene.predicates.remove("is-blocking");
    let e = bladec_sim::truth::Grounding::new(&scene, &vocab).expect_err("missing rule");
    assert!(e.contains("predicate `is-blocking` has no rule"), "{e}");
    let (mut scene, vocab) = load(1);
    scene.bodies.retain(|b| b.name != "led");
    let e = bladec_sim::truth::Grounding::new(&scene, &vocab).expect_err("missing body");
    assert!(e.contains("object `led`"), "{e}");
}

#[test]
fn a_person_closing_the_drawer_makes_the_executor_open_it_again() {
    let (scene, vocab) = load(3);
    let e = run_episode(&scene, &vocab, &EpisodeSpec { state: 0, seed: 3, noise: 0.0, perturb: 0.6, record: false }, &sim_executor_config()).expect("runs");
    let t = &e.report.trace;
    assert!(t.faults.iter().any(|f| f.contains("pushed drawer back")), "{:?}", t.faults);
    assert!(e.success, "{}", explain_failure(&e));
    let names: Vec<&str> = t.demo.segments.iter().map(|s| s.behavior.as_str()).collect();
    assert!(names.contains(&"open-drawer"), "task 3 starts open; reopening shows recovery: {names:?}");
    assert!(e.report.replans >= 1);
}
