//! CALVIN tasks 1-6 end to end in the simulated desk: ground-truth
//! perception, scripted primitives, the runtime's executor.

use bladec_runtime::Vocabulary;
use bladec_sim::episode::{explain_failure, sim_executor_config};
use bladec_sim::{run_episode, EpisodeSpec, SceneSpec};
use std::path::Path;

fn root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

fn load(task: u32) -> (SceneSpec, Vocabulary) {
    let dir = root().join("domains/calvin");
    let scene = SceneSpec::load(&dir.join("scene.toml")).expect("scene loads");
    let d = std::fs::read_to_string(dir.join("domain.bpddl")).expect("domain");
    let p = std::fs::read_to_string(dir.join(format!("problems/task{task}.bpddl"))).expect("problem");
    (scene, bladec_runtime::vocab::load(&d, &p).expect("checks"))
}

fn episode(task: u32, state: u64) -> bladec_sim::SimEpisode {
    let (scene, vocab) = load(task);
    let e = run_episode(&scene, &vocab, &EpisodeSpec { state, seed: 0, noise: 0.0, record: false }, &sim_executor_config()).expect("episode runs");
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
                assert!(e.report.trace.segments.len() >= $min_behaviors, "{:?}", e.report.trace.segments);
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
