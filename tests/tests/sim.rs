//! The simulator commands: `bladec run` (progress, trace, replay page),
//! `bladec sim eval` (the exact JSON), `bladec sim demos`, and bad scenes.

use bladec_tests::{bladec, repo_root, scratch_dir};

#[test]
fn run_prints_a_line_per_behavior_and_writes_the_trace() {
    let dir = scratch_dir("sim-run");
    let trace = dir.join("t.json");
    let page = dir.join("r.html");
    let run = bladec(&[
        "run",
        "--scene",
        "calvin",
        "--task",
        "4",
        "--seed",
        "7",
        "-o",
        trace.to_str().unwrap_or_default(),
        "--record",
        page.to_str().unwrap_or_default(),
    ]);
    assert_eq!(run.code, 0, "{}\n{}", run.stdout, run.stderr);
    let lines: Vec<&str> = run.stdout.lines().filter(|l| l.starts_with('[')).collect();
    // The robot does not know where the red block is (truth/task4.bpddl): it searches the drawer.
    assert_eq!(
        lines,
        ["[1] (find-block-in-drawer red-block drawer)", "[2] (lift-block-drawer red-block drawer)", "[3] (place-on-table red-block table)"],
        "{}",
        run.stdout
    );
    let t: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&trace).unwrap_or_default()).expect("trace is JSON");
    assert_eq!(t["outcome"]["stop"], "goal");
    assert_eq!(t["segments"].as_array().map(Vec::len), Some(3));
    let frames = t["frames"].as_u64().unwrap_or(0);
    assert!(frames > 100, "{frames}");
    let html = std::fs::read_to_string(&page).unwrap_or_default();
    assert!(html.contains("<canvas") && html.contains("(lift-block-drawer red-block drawer)"));
}

#[test]
fn sim_eval_json_has_exactly_the_documented_fields() {
    let run = bladec(&["sim", "eval", "--tasks", "1,6", "--states", "2", "--seeds", "1", "--format", "json"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let v: serde_json::Value = serde_json::from_str(&run.stdout).expect("JSON");
    let tasks = v["tasks"].as_array().expect("tasks");
    assert_eq!(tasks.len(), 2);
    for t in tasks {
        let mut keys: Vec<&str> = t.as_object().map(|o| o.keys().map(String::as_str).collect()).unwrap_or_default();
        keys.sort_unstable();
        assert_eq!(keys, ["category", "episodes", "mean_replans", "mean_steps", "success_rate", "successes", "task"], "{t}");
        assert_eq!(t["episodes"], 2);
        assert_eq!(t["success_rate"], 1.0, "{t}");
    }
    assert_eq!(tasks[1]["category"], "Geometric Constraint");
    // Task 6 replans after the level-2 subplan moved the blocking block.
    assert!(tasks[1]["mean_replans"].as_f64().is_some_and(|r| r >= 1.0));
}

#[test]
fn eval_env_sim_is_the_simulator_evaluation() {
    let a = bladec(&["eval", "--env", "sim", "--tasks", "1", "--states", "1", "--seeds", "1", "--format", "json"]);
    let b = bladec(&["sim", "eval", "--tasks", "1", "--states", "1", "--seeds", "1", "--format", "json"]);
    assert_eq!(a.code, 0, "{}", a.stderr);
    assert_eq!(a.stdout, b.stdout);
    assert!(a.stdout.starts_with("{\"tasks\":[{"), "{}", a.stdout);
}

#[test]
fn demos_are_written_as_trace_proprioception_and_features() {
    let dir = scratch_dir("sim-demos");
    let run = bladec(&["sim", "demos", "--n", "2", "--seed", "5", "--out-dir", dir.to_str().unwrap_or_default()]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let trace: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("calvin-demo-00001.json")).unwrap_or_default()).expect("trace");
    let frames = trace["frames"].as_u64().unwrap_or(0) as usize;
    let csv = std::fs::read_to_string(dir.join("calvin-demo-00001.proprio.csv")).unwrap_or_default();
    assert_eq!(csv.lines().next(), Some("t,gripper_width,contact,support"));
    assert_eq!(csv.lines().count(), frames + 1);
    let feats = std::fs::read_to_string(dir.join("calvin-demo-00001.features.jsonl")).unwrap_or_default();
    let first: serde_json::Value = serde_json::from_str(feats.lines().next().unwrap_or_default()).expect("features row");
    assert!(first["pose/red-block"].is_array() && first["joint/drawer"].is_array() && first["gripper"].is_array(), "{first}");
    // Same seed, same demos.
    let again = scratch_dir("sim-demos-again");
    assert_eq!(bladec(&["sim", "demos", "--n", "2", "--seed", "5", "--out-dir", again.to_str().unwrap_or_default()]).code, 0);
    let read = |d: &std::path::Path| std::fs::read_to_string(d.join("calvin-demo-00001.json")).unwrap_or_default();
    assert_eq!(read(&again), read(&dir));
}

#[test]
fn generated_demos_pass_abstract_verification_with_the_shipped_domain() {
    let dir = scratch_dir("sim-demos-verify");
    assert_eq!(bladec(&["sim", "demos", "--n", "12", "--seed", "1", "--out-dir", dir.to_str().unwrap_or_default()]).code, 0);
    let mut traces: Vec<String> = std::fs::read_dir(&dir)
        .expect("demo dir")
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .map(|p| p.to_string_lossy().into_owned())
        .collect();
    traces.sort();
    assert_eq!(traces.len(), 12);
    // The primitives name the domain's objects (a behavior's arguments), not
    // the simulator's bodies (the slider's door, the drawer's handle).
    let mut segments = 0;
    for t in &traces {
        let demo: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(t).unwrap_or_default()).expect("trace");
        for seg in demo["segments"].as_array().into_iter().flatten() {
            segments += 1;
            let args: Vec<&str> = seg["args"].as_array().into_iter().flatten().filter_map(|a| a.as_str()).collect();
            for prim in seg["primitives"].as_array().into_iter().flatten() {
                for a in prim["args"].as_array().into_iter().flatten() {
                    assert!(
                        args.contains(&a.as_str().unwrap_or_default()),
                        "{t}: primitive {prim} names an object that is not an argument of {}",
                        seg["behavior"]
                    );
                }
            }
        }
    }
    let mut cmd = vec!["verify", "domains/calvin/domain.bpddl", "--format", "json"];
    cmd.extend(traces.iter().map(String::as_str));
    let run = bladec(&cmd);
    assert_eq!(run.code, 0, "{}\n{}", run.stdout, run.stderr);
    let report: serde_json::Value = serde_json::from_str(&run.stdout).expect("verify JSON");
    assert_eq!(report["findings"].as_array().map(Vec::len), Some(0), "{}", run.stdout);
    let occurrences: u64 = report["behaviors"].as_array().into_iter().flatten().filter_map(|b| b["occurrences"].as_u64()).sum();
    assert_eq!(occurrences, segments);
}

#[test]
fn a_bad_scene_is_reported_with_file_line_and_column() {
    let run = bladec(&["run", "--scene", "tests/data/sim/bad-scene.toml", "--task", "1"]);
    assert_eq!(run.code, 2);
    insta::with_settings!({ snapshot_path => repo_root().join("tests/snapshots"), prepend_module_to_snapshot => false, omit_expression => true }, {
        insta::assert_snapshot!("sim-bad-scene", run.stderr);
    });
}

#[test]
fn a_missing_task_and_bad_noise_are_usage_errors() {
    let run = bladec(&["run", "--scene", "calvin", "--task", "99"]);
    assert_eq!(run.code, 2);
    assert!(run.stderr.contains("task99.bpddl does not exist"), "{}", run.stderr);
    // A scene name that is not shipped lists the ones that are.
    let run = bladec(&["run", "--scene", "kitchen", "--task", "1"]);
    assert_eq!(run.code, 2);
    assert!(run.stderr.contains("no shipped scene `kitchen` (the shipped scenes: boil-water, calvin, make-tea)"), "{}", run.stderr);
    let run = bladec(&["sim", "eval", "--noise", "1.5"]);
    assert_eq!(run.code, 2);
    assert!(run.stderr.contains("invalid value '1.5' for '--noise <NOISE>': expected a number between 0 and 1"), "{}", run.stderr);
}

#[test]
fn run_selects_the_kitchen_scene_and_fills_the_kettle() {
    let dir = scratch_dir("sim-run-boil-water");
    let trace = dir.join("t.json");
    let page = dir.join("r.html");
    let run = bladec(&[
        "run",
        "--scene",
        "boil-water",
        "--task",
        "1",
        "--seed",
        "7",
        "-o",
        trace.to_str().unwrap_or_default(),
        "--record",
        page.to_str().unwrap_or_default(),
    ]);
    assert_eq!(run.code, 0, "{}\n{}", run.stdout, run.stderr);
    assert!(run.stdout.starts_with("boil-water task1 (Unseen Initial Condition), state 0, seed 7"), "{}", run.stdout);
    let lines: Vec<&str> = run.stdout.lines().filter(|l| l.starts_with('[')).collect();
    assert!(lines.iter().any(|l| l.ends_with("(turn-on-faucet faucet-knob faucet-head sink)")), "{}", run.stdout);
    assert!(lines.last().is_some_and(|l| l.ends_with("(place-kettle-on kettle stove)")), "{}", run.stdout);
    let t: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&trace).unwrap_or_default()).expect("trace is JSON");
    assert_eq!(t["outcome"]["stop"], "goal");
    assert!(std::fs::read_to_string(&page).unwrap_or_default().contains("faucet-head"));
}

#[test]
fn run_with_perturb_injects_the_papers_perturbation_and_recovers() {
    let dir = scratch_dir("sim-run-make-tea-5");
    let trace = dir.join("t.json");
    let run = bladec(&["run", "--scene", "make-tea", "--task", "5", "--seed", "1", "--perturb", "1", "-o", trace.to_str().unwrap_or_default()]);
    assert_eq!(run.code, 0, "{}\n{}", run.stdout, run.stderr);
    let t: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&trace).unwrap_or_default()).expect("trace is JSON");
    let faults: Vec<&str> = t["faults"].as_array().into_iter().flatten().filter_map(|f| f.as_str()).collect();
    assert!(faults.len() == 1 && faults[0].ends_with("a person closed drawer"), "{faults:?}");
    assert_eq!(run.stdout.lines().filter(|l| l.ends_with("(open-drawer drawer)")).count(), 2, "{}", run.stdout);
}

#[test]
fn kitchen_eval_json_reports_the_real_world_categories() {
    let run = bladec(&["eval", "--env", "sim", "--scene", "make-tea", "--tasks", "6,7", "--states", "1", "--seeds", "1", "--format", "json"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let v: serde_json::Value = serde_json::from_str(&run.stdout).expect("JSON");
    let tasks = v["tasks"].as_array().expect("tasks");
    let cats: Vec<&str> = tasks.iter().filter_map(|t| t["category"].as_str()).collect();
    assert_eq!(cats, ["Geometric Constraint", "Partial Observability"]);
    for t in tasks {
        assert_eq!(t["success_rate"], 1.0, "{t}");
        // The level-2 subplan (task 6) and the failed search (task 7) replan.
        assert!(t["mean_replans"].as_f64().is_some_and(|r| r >= 1.0), "{t}");
    }
}

/// The worked example of docs/sim.md ("A new scene, end to end"): a domain
/// of its own, a static relation, a person limited to what the scene
/// allows.
const DISHWASHER: &str = "tests/data/sim-dishwasher";

#[test]
fn a_new_scene_with_its_own_domain_runs_end_to_end() {
    let run = bladec(&["run", "--scene", DISHWASHER, "--task", "1", "--seed", "1"]);
    assert_eq!(run.code, 0, "{}\n{}", run.stdout, run.stderr);
    let lines: Vec<&str> = run.stdout.lines().filter(|l| l.starts_with('[')).collect();
    assert_eq!(
        lines,
        ["[1] (pull-out-rack rack washer)", "[2] (pick-cup cup counter)", "[3] (load-cup cup rack)", "[4] (push-in-rack rack washer)"],
        "{}",
        run.stdout
    );
    // `[person]` lets a person push the rack back in and never move the
    // cup: with a disturbance before every behavior, each one is the rack
    // (the executor replans after each; it cannot win against p = 1).
    let dir = scratch_dir("sim-dishwasher");
    let trace = dir.join("t.json");
    let run = bladec(&["run", "--scene", DISHWASHER, "--task", "1", "--seed", "1", "--perturb", "1", "-o", trace.to_str().unwrap_or_default()]);
    assert!(run.stdout.contains("replans"), "{}\n{}", run.stdout, run.stderr);
    let t: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&trace).unwrap_or_default()).expect("trace is JSON");
    let faults: Vec<&str> = t["faults"].as_array().into_iter().flatten().filter_map(|f| f.as_str()).collect();
    assert!(!faults.is_empty() && faults.iter().all(|f| f.contains("a person pushed rack back")), "{faults:?}");
}

/// Copies the worked example into a scratch folder with `edit` applied to
/// one of its files.
fn dishwasher_variant(name: &str, file: &str, edit: impl Fn(&str) -> String) -> bladec_tests::Scratch {
    let dir = scratch_dir(name);
    std::fs::create_dir_all(dir.join("problems")).expect("mkdir");
    for f in ["scene.toml", "domain.bpddl", "problems/task1.bpddl"] {
        let text = std::fs::read_to_string(repo_root().join(DISHWASHER).join(f)).expect("example file");
        std::fs::write(dir.join(f), if f == file { edit(&text) } else { text }).expect("write");
    }
    dir
}

#[test]
fn a_scene_that_does_not_fit_its_domain_says_where() {
    // A rule of the wrong arity: the scene file and line, the rule as the file spells it.
    let dir = dishwasher_variant("sim-dw-arity", "scene.toml", |t| t.replace("rack-of = { facts = [[\"rack\", \"washer\"]] }", "rack-of = \"tag\""));
    let run = bladec(&["run", "--scene", dir.to_str().unwrap_or_default(), "--task", "1"]);
    assert_ne!(run.code, 0);
    assert!(run.stderr.contains("scene.toml:7:1: the domain's predicate `rack-of` takes 2 arguments, but its rule `tag`"), "{}", run.stderr);
    assert!(!run.stderr.contains("Tag"), "{}", run.stderr);
    // A missing rule, with a near miss suggested.
    let dir = dishwasher_variant("sim-dw-missing", "scene.toml", |t| t.replace("in-rack = \"inside\"", "in-racks = \"inside\""));
    let run = bladec(&["run", "--scene", dir.to_str().unwrap_or_default(), "--task", "1"]);
    assert!(run.stderr.contains("the domain's predicate `in-rack` has no rule") && run.stderr.contains("did you mean it?"), "{}", run.stderr);
    assert!(run.stderr.contains("scene.toml:6:1"), "{}", run.stderr);
    // A fact naming an unknown body, and a person allowed to move a jointed one.
    let dir = dishwasher_variant("sim-dw-fact", "scene.toml", |t| t.replace("[[\"rack\", \"washer\"]]", "[[\"rack\", \"washr\"]]"));
    let run = bladec(&["run", "--scene", dir.to_str().unwrap_or_default(), "--task", "1"]);
    assert!(run.stderr.contains("a fact of `rack-of` names an unknown body `washr`"), "{}", run.stderr);
    let dir = dishwasher_variant("sim-dw-person", "scene.toml", |t| t.replace("move = []", "move = [\"rack\"]"));
    let run = bladec(&["run", "--scene", dir.to_str().unwrap_or_default(), "--task", "1"]);
    assert!(run.stderr.contains("lets a person move `rack`, which is not a free body"), "{}", run.stderr);
}

#[test]
fn a_behavior_the_scene_cannot_carry_out_is_named_with_the_measurement() {
    // The handle points moved far from the handle bar: pushing there never
    // moves the rack (the door that "snapped back"). The episode
    // fails, and says which effect never held and what the joint read.
    let dir = dishwasher_variant("sim-dw-stall", "scene.toml", |t| t.replace("handle_up = [0.0, -0.1625, 0.0]", "handle_up = [0.0, 0.1, 0.3]"));
    let run = bladec(&["run", "--scene", dir.to_str().unwrap_or_default(), "--task", "1", "--seed", "1"]);
    assert_eq!(run.code, 1, "{}\n{}", run.stdout, run.stderr);
    assert!(run.stdout.contains("behavior (pull-out-rack rack washer) finished"), "{}", run.stdout);
    assert!(run.stdout.contains("(is-out rack) is computed by the rule `joint-above`: `rack`'s joint is at"), "{}", run.stdout);
}
