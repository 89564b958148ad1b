//! The real-world kitchens (Boil Water tasks 1-3, Make Tea tasks 4-7) end
//! to end in the simulator: sampled initial states realise the problems'
//! `:init`, ground-truth perception, scripted primitives, the paper's
//! perturbations, and the runtime's executor.

use bladec_runtime::AtomSet;
use bladec_runtime::Vocabulary;
use bladec_sim::episode::{explain_failure, run_task_episode, sim_executor_config, TaskSetup};
use bladec_sim::sampler::{init_atoms, realise};
use bladec_sim::truth::{truth, Grounding};
use bladec_sim::world::World;
use bladec_sim::{EpisodeSpec, SceneSpec, SimEpisode};
use std::path::Path;

fn dir(scene: &str) -> std::path::PathBuf {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../domains")).join(scene)
}

/// The scene, the task's vocabulary, and its true initial state when the
/// task has one (`truth/taskN.bpddl`).
fn load(scene: &str, task: u32) -> (SceneSpec, std::sync::Arc<Vocabulary>, TaskSetup) {
    let d = dir(scene);
    let spec = SceneSpec::load(&d.join("scene.toml")).expect("scene loads");
    let domain = std::fs::read_to_string(d.join("domain.bpddl")).expect("domain");
    let problem = std::fs::read_to_string(d.join(format!("problems/task{task}.bpddl"))).expect("problem");
    let vocab = bladec_runtime::Vocabulary::load(&domain, &problem).expect("checks");
    let truth = std::fs::read_to_string(d.join(format!("truth/task{task}.bpddl"))).ok().map(|t| {
        let tv = bladec_runtime::Vocabulary::load(&domain, &t).expect("truth checks");
        vocab.atoms_of_problem(&tv).expect("same objects")
    });
    (spec, std::sync::Arc::new(vocab), TaskSetup { name: format!("task{task}"), truth })
}

fn episode(scene: &str, task: u32, state: u64, seed: u64, perturb: f64) -> SimEpisode {
    let (spec, vocab, setup) = load(scene, task);
    let e = run_task_episode(&spec, &vocab, &setup, &EpisodeSpec { state, seed, noise: 0.0, perturb, record: false }, &sim_executor_config(), &mut |_| {})
        .expect("episode runs");
    if !e.success {
        eprintln!("{}", serde_json::to_string_pretty(&e.report.trace).unwrap_or_default());
    }
    e
}

fn behaviors(e: &SimEpisode) -> Vec<String> {
    e.report.trace.demo.segments.iter().map(|s| format!("({} {})", s.behavior, s.args.join(" "))).collect()
}

macro_rules! task_test {
    ($name:ident, $scene:expr, $task:expr, $must_run:expr) => {
        #[test]
        fn $name() {
            for (state, seed) in [(0, 0), (3, 1), (11, 2)] {
                let e = episode($scene, $task, state, seed, 0.0);
                assert!(e.success, "{} task {} state {state} seed {seed}: {}", $scene, $task, explain_failure(&e));
                let ran = behaviors(&e);
                for b in $must_run {
                    assert!(ran.iter().any(|r| r.starts_with(b)), "state {state}: {b} did not run: {ran:?}");
                }
            }
        }
    };
}

task_test!(
    task1_fills_the_kettle_in_the_sink_and_puts_it_on_the_free_stove,
    "boil-water",
    1,
    ["(turn-faucet-head-towards-sink", "(turn-on-faucet", "(turn-faucet-head-away", "(pick-kettle-from-sink", "(place-kettle-on kettle stove)"]
);
task_test!(task2_without_the_person_moves_the_pot_off_the_stove, "boil-water", 2, ["(move-pot pot stove"]);
task_test!(task3_moves_the_pot_that_blocks_the_stove, "boil-water", 3, ["(move-pot pot stove"]);
task_test!(task4_takes_the_kettle_from_the_open_cabinet, "make-tea", 4, ["(pick-kettle-from-left-cabinet", "(open-drawer", "(place-teabag-in-kettle"]);
task_test!(task5_without_the_person_opens_the_drawer_once, "make-tea", 5, ["(open-drawer"]);
task_test!(task6_moves_the_teapot_out_of_the_doors_way_first, "make-tea", 6, ["(move-teapot-away teapot", "(open-left-cabinet-door"]);
task_test!(task7_searches_the_cabinets_for_the_hidden_kettle, "make-tea", 7, ["(find-object-in-", "(pick-kettle-from-right-cabinet"]);

#[test]
fn task2_recovers_when_a_person_takes_the_kettle_out_of_the_sink() {
    for state in [0, 5] {
        let e = episode("boil-water", 2, state, 0, 1.0);
        let t = &e.report.trace;
        assert!(t.faults.iter().any(|f| f.contains("moved kettle onto table")), "{:?}", t.faults);
        assert!(e.success, "state {state}: {}", explain_failure(&e));
        // The kettle goes back into the sink before the water runs.
        let ran = behaviors(&e);
        let back = ran.iter().position(|b| b.starts_with("(place-kettle-in-sink") || b.starts_with("(move-pot kettle")).expect("the kettle is put back");
        let water = ran.iter().position(|b| b.starts_with("(turn-on-faucet")).expect("the water runs");
        assert!(back < water, "{ran:?}");
        assert!(e.report.replans >= 1);
    }
}

#[test]
fn task5_opens_the_drawer_again_after_a_person_closes_it() {
    for state in [0, 6] {
        let e = episode("make-tea", 5, state, 0, 1.0);
        let t = &e.report.trace;
        assert!(t.faults.iter().any(|f| f.contains("closed drawer")), "{:?}", t.faults);
        assert!(e.success, "state {state}: {}", explain_failure(&e));
        let opens = behaviors(&e).iter().filter(|b| b.starts_with("(open-drawer")).count();
        assert_eq!(opens, 2, "{:?}", behaviors(&e));
    }
}

/// What the sampler must realise: the true initial state.
fn stated(vocab: &Vocabulary, setup: &TaskSetup) -> AtomSet {
    setup.truth.clone().unwrap_or_else(|| init_atoms(vocab))
}

#[test]
fn sampled_initial_states_have_exactly_the_problems_fluents() {
    for (scene, tasks) in [("boil-water", vec![1, 2, 3]), ("make-tea", vec![4, 5, 6, 7])] {
        for task in tasks {
            let (spec, vocab, setup) = load(scene, task);
            let g = Grounding::new(&spec, &vocab).expect("grounds");
            let init = stated(&vocab, &setup);
            for state in 0..6 {
                let mut w = World::new(spec.clone());
                realise(&mut w, &vocab, &g, &init, state).expect("realises");
                let t = truth(&w, &vocab, &g);
                let visibility = |a: &bladec_planner::task::AtomKey| g.visibility[a.predicate.index()];
                // Every fluent but visibility: exactly the stated atoms.
                let got: Vec<String> = t.atoms.iter().filter(|a| !visibility(a)).map(|a| vocab.atom_text(a)).collect();
                let want: Vec<String> = init.iter().filter(|a| !visibility(a)).map(|a| vocab.atom_text(a)).collect();
                assert_eq!(got, want, "{scene} task {task} state {state}");
                // Stated visibility holds; what is stated inside a closed
                // cabinet or drawer without it is hidden from every camera.
                for a in init.iter().filter(|a| visibility(a)) {
                    assert!(t.atoms.contains(a), "{scene} task {task} state {state}: {} does not hold", vocab.atom_text(a));
                }
            }
        }
    }
}

#[test]
fn hidden_kettle_and_teabag_are_not_reported_to_perception() {
    let (spec, vocab, setup) = load("make-tea", 7);
    let g = Grounding::new(&spec, &vocab).expect("grounds");
    let mut w = World::new(spec.clone());
    realise(&mut w, &vocab, &g, &stated(&vocab, &setup), 0).expect("realises");
    let t = truth(&w, &vocab, &g);
    let readings = t.readings(&g);
    for hidden in ["kettle", "teabag"] {
        let vis = vocab.parse_atom(&format!("(is-visible {hidden})")).expect("atom");
        assert!(readings.iter().any(|r| r.atom == vis && !r.value), "{hidden} is seen");
        assert!(!readings.iter().any(|r| vocab.atom_text(&r.atom).starts_with(&format!("(is-placed-inside {hidden}"))), "{hidden}'s place is reported");
    }
    // The truth knows where the kettle is: in the right cabinet.
    assert!(t.atoms.contains(&vocab.parse_atom("(is-placed-inside kettle right-cabinet)").expect("atom")));
}

#[test]
fn the_teapot_blocks_both_doors_only_where_task6_puts_it() {
    for (task, blocks) in [(6, true), (4, false), (7, false)] {
        let (spec, vocab, setup) = load("make-tea", task);
        let g = Grounding::new(&spec, &vocab).expect("grounds");
        for state in 0..5 {
            let mut w = World::new(spec.clone());
            realise(&mut w, &vocab, &g, &stated(&vocab, &setup), state).expect("realises");
            let t = truth(&w, &vocab, &g);
            for door in ["left", "right"] {
                let a = vocab.parse_atom(&format!("(is-{door}-cabinet-door-blocked teapot)")).expect("atom");
                assert_eq!(t.atoms.contains(&a), blocks, "task {task} state {state} {door}");
            }
        }
    }
}

#[test]
fn running_water_fills_the_container_under_the_aligned_head_and_it_stays_filled() {
    let (spec, vocab, setup) = load("boil-water", 1);
    let g = Grounding::new(&spec, &vocab).expect("grounds");
    let mut w = World::new(spec.clone());
    realise(&mut w, &vocab, &g, &stated(&vocab, &setup), 0).expect("realises");
    let body = |n: &str| spec.body_index(n).expect("body");
    let (head, knob, kettle, pot) = (body("faucet-head"), body("faucet-knob"), body("kettle"), body("pot"));
    let idle = [0.0, 0.0, 0.0, 0.0, 0.08];
    // Water on, head turned away: it runs beside the sink.
    w.switches[knob] = Some(true);
    w.command(&idle);
    assert!(!w.filled[kettle]);
    // Head over the sink: the kettle standing there fills, the pot on the table does not.
    w.set_joint(head, 1.3);
    w.command(&idle);
    assert!(w.filled[kettle] && !w.filled[pot]);
    let t = truth(&w, &vocab, &g);
    assert!(t.atoms.contains(&vocab.parse_atom("(is-aligned faucet-head sink)").expect("atom")));
    assert!(!t.atoms.contains(&vocab.parse_atom("(is-turned-away faucet-head)").expect("atom")));
    w.switches[knob] = Some(false);
    w.set_joint(head, 0.0);
    w.command(&idle);
    assert!(w.filled[kettle], "water stays in the kettle");
}

#[test]
fn a_revolute_door_pushed_by_its_handle_opens_about_its_hinge() {
    let (spec, vocab, setup) = load("make-tea", 6);
    let e = episode("make-tea", 6, 1, 0, 0.0);
    assert!(e.success, "{}", explain_failure(&e));
    let door = spec.body_index("left-door").expect("door");
    // The door turned (it stays open), about the hinge at its left edge.
    let [x, y, _, yaw] = e.final_poses[door];
    assert!(yaw < -1.0, "yaw {yaw}");
    let hinge = (spec.bodies[door].position[0] - 0.125, spec.bodies[door].position[1]);
    let r = ((x - hinge.0).powi(2) + (y - hinge.1).powi(2)).sqrt();
    assert!((r - 0.125).abs() < 0.01, "the door's centre stays 0.125 from its hinge: {r}");
    let _ = (vocab, setup);
}

#[test]
fn a_grasped_revolute_door_is_carried_along_its_arc() {
    // The same kitchen with a door one grasps by its handle (as CALVIN's
    // sliding door) and a behavior that grasps, moves and lets go of it.
    let (mut spec, _, _) = load("make-tea", 4);
    let i = spec.body_index("left-door").expect("door");
    if let Some(j) = spec.bodies[i].joint.as_mut() {
        j.grasped = true;
        spec.bodies[i].grasp_point = j.handle_up;
    }
    let domain = "(define (domain door) (:requirements :strips :typing :negative-preconditions :blade)
      (:types door surface - item)
      (:predicates (is-cabinet-door-open ?d - door))
      (:behavior swing-open :parameters (?d - door ?t - surface)
        :precondition (not (is-cabinet-door-open ?d))
        :effect (is-cabinet-door-open ?d)
        :body (then (grasp ?d ?t) (move ?d) (place ?d ?t))))";
    let problem = "(define (problem p) (:domain door) (:objects left-door - door table - surface) (:init) (:goal (is-cabinet-door-open left-door)))";
    let vocab = std::sync::Arc::new(bladec_runtime::Vocabulary::load(domain, problem).expect("checks"));
    let e = run_task_episode(
        &spec,
        &vocab,
        &TaskSetup::default(),
        &EpisodeSpec { state: 0, seed: 0, noise: 0.0, perturb: 0.0, record: false },
        &sim_executor_config(),
        &mut |_| {},
    )
    .expect("runs");
    assert!(e.success, "{}", explain_failure(&e));
    assert!(e.final_poses[i][3] < -1.0, "the door turned open: {:?}", e.final_poses[i]);
}
