//! `bladec eval --env symbolic`: the exact JSON, seeded reproducibility,
//! the true state from `--truth`, traces, any domain (plain PDDL too), and
//! bad input.

use bladec_tests::{bladec, scratch_dir, shipped_domains, Run};

const TEA: &str = "domains/make-tea/domain.bpddl";

/// The JSON summary of a run that completed: exit 0 (every episode
/// succeeded) or 1 (a success rate below `--min-success`, by default 1).
fn json(run: &Run) -> serde_json::Value {
    assert!(run.code <= 1, "stdout:\n{}\nstderr:\n{}", run.stdout, run.stderr);
    serde_json::from_str(&run.stdout).unwrap_or_else(|e| panic!("not JSON ({e}):\n{}", run.stdout))
}

#[test]
fn json_has_exactly_the_documented_fields() {
    let run = bladec(&[
        "eval",
        "--env",
        "symbolic",
        "domains/boil-water/domain.bpddl",
        "domains/boil-water/problems/task1.bpddl",
        "--episodes",
        "5",
        "--format",
        "json",
    ]);
    let v = json(&run);
    assert_eq!(
        v,
        serde_json::json!({"episodes": 5, "successes": 5, "success_rate": 1.0, "mean_replans": 0.0, "mean_steps": 6.0, "outcomes": {"goal": 5, "budget": 0, "dead_end": 0}})
    );
}

#[test]
fn seeded_faults_are_reproducible() {
    let args = ["eval", TEA, "domains/make-tea/problems/task6.bpddl", "--episodes", "30", "--fault", "flip", "--fault-rate", "0.4", "--format", "json"];
    let a = json(&bladec(&[&args[..], &["--seed", "3"]].concat()));
    let b = json(&bladec(&[&args[..], &["--seed", "3"]].concat()));
    assert_eq!(a, b);
    assert!(a["mean_replans"].as_f64().is_some_and(|r| r > 1.0), "{a}");
    let fail = json(&bladec(&[
        "eval",
        TEA,
        "domains/make-tea/problems/task6.bpddl",
        "--episodes",
        "30",
        "--fault",
        "fail",
        "--fault-rate",
        "0.3",
        "--format",
        "json",
    ]));
    // Failed behaviors are retried: more steps than the 6 of a clean run.
    assert!(fail["mean_steps"].as_f64().is_some_and(|s| s > 6.5), "{fail}");
    assert_eq!(fail["successes"], 30);
}

#[test]
fn truth_file_sets_where_the_hidden_kettle_is() {
    let p = "domains/make-tea/problems/task7.bpddl";
    let with = json(&bladec(&["eval", TEA, p, "--truth", "domains/make-tea/truth/task7.bpddl", "--episodes", "3", "--format", "json"]));
    assert_eq!(with["successes"], 3, "{with}");
    assert_eq!(with["mean_replans"], 1.0, "the left cabinet is searched first, in vain: {with}");
    // Without a truth the kettle is nowhere: no episode succeeds, and every one ends.
    let run = bladec(&["eval", TEA, p, "--episodes", "3", "--format", "json"]);
    assert_eq!(run.code, 1, "0% success is below the default --min-success of 1");
    let without = json(&run);
    assert_eq!(without["successes"], 0, "{without}");
    let o = &without["outcomes"];
    assert_eq!(o["budget"].as_u64().unwrap_or(0) + o["dead_end"].as_u64().unwrap_or(0), 3, "{without}");
}

#[test]
fn traces_are_written_per_episode() {
    let dir = scratch_dir("eval-traces");
    let d = dir.display().to_string();
    let run = bladec(&["eval", TEA, "domains/make-tea/problems/task6.bpddl", "--episodes", "2", "--out-dir", &d]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(run.stdout.contains("success: 2/2 (100.0%)"), "{}", run.stdout);
    for i in 0..2 {
        let text = std::fs::read_to_string(dir.join(format!("episode-{i:04}.json"))).expect("trace written");
        let t: serde_json::Value = serde_json::from_str(&text).expect("JSON");
        assert_eq!(t["segments"][0]["behavior"], "move-teapot-away");
        assert_eq!(t["outcome"]["stop"], "goal");
        assert!(t["plans"].as_array().is_some_and(|p| p.iter().any(|p| p["depth"] == 1)));
    }
    // A trace is a demo: the demo tools read it, and a fault-free run agrees
    // with the behaviors it executed.
    let verify = bladec(&["verify", TEA, &d, "--format", "json"]);
    assert_eq!(verify.code, 0, "{}\n{}", verify.stdout, verify.stderr);
    let report: serde_json::Value = serde_json::from_str(&verify.stdout).expect("verify JSON");
    assert_eq!(report["demos"], 2);
    assert_eq!(report["findings"].as_array().map(Vec::len), Some(0), "{}", verify.stdout);
}

#[test]
fn any_domain_plain_pddl_included() {
    let dir = bladec_tests::ipc_dir().join("blocks");
    let (d, p) = (dir.join("domain.pddl").display().to_string(), dir.join("p01.pddl").display().to_string());
    let clean = json(&bladec(&["eval", &d, &p, "--episodes", "2", "--format", "json"]));
    assert_eq!(clean["successes"], 2, "{clean}");
    let v = json(&bladec(&["eval", &d, &p, "--episodes", "20", "--fault", "perturb", "--fault-rate", "0.5", "--format", "json"]));
    assert_eq!(v["episodes"], 20);
    let o = &v["outcomes"];
    assert_eq!(o["goal"].as_u64().unwrap_or(0) + o["budget"].as_u64().unwrap_or(0) + o["dead_end"].as_u64().unwrap_or(0), 20);
    assert!(v["mean_replans"].as_f64().is_some_and(|r| r > 0.5), "a person re-stacks blocks: {v}");
    // What the planner cannot ground (numeric fluents beyond action costs)
    // is an error, not a silent failure.
    let run = bladec(&["eval", "tests/data/plans/lamps/domain.pddl", "tests/data/plans/lamps/p1.pddl"]);
    assert_eq!(run.code, 2);
    assert!(run.stderr.contains("numeric effects only as action costs"), "{}", run.stderr);
}

#[test]
fn every_fault_on_every_shipped_task_ends_within_budget() {
    for (domain, problems) in shipped_domains() {
        for p in problems {
            for fault in ["none", "fail", "perturb", "flip"] {
                let v = json(&bladec(&[
                    "eval",
                    &domain.display().to_string(),
                    &p.display().to_string(),
                    "--episodes",
                    "10",
                    "--fault",
                    fault,
                    "--fault-rate",
                    "0.5",
                    "--max-steps",
                    "40",
                    "--format",
                    "json",
                ]));
                let o = &v["outcomes"];
                assert_eq!(
                    o["goal"].as_u64().unwrap_or(0) + o["budget"].as_u64().unwrap_or(0) + o["dead_end"].as_u64().unwrap_or(0),
                    10,
                    "{}: {fault}: {v}",
                    p.display()
                );
                assert!(v["mean_steps"].as_f64().is_some_and(|s| s <= 40.0));
            }
        }
    }
}

#[test]
fn the_exit_code_says_whether_the_success_rate_reached_min_success() {
    let p = "domains/make-tea/problems/task6.bpddl";
    let args = ["eval", TEA, p, "--episodes", "20", "--seed", "1", "--fault", "perturb", "--fault-rate", "0.3", "--format", "json"];
    let run = bladec(&args);
    let rate = json(&run)["success_rate"].as_f64().unwrap_or(-1.0);
    assert!(rate > 0.0 && rate < 1.0, "this seed has some failed episodes: {rate}");
    assert_eq!(run.code, 1, "below the default --min-success 1");
    assert_eq!(bladec(&[&args[..], &["--min-success", &format!("{rate}")]].concat()).code, 0, "at the threshold");
    assert_eq!(bladec(&[&args[..], &["--min-success", &format!("{}", (rate + 0.01).min(1.0))]].concat()).code, 1, "just below it");
    assert_eq!(bladec(&[&args[..], &["--min-success", "0"]].concat()).code, 0);
}

#[test]
fn bad_input_is_reported() {
    let run = bladec(&["eval", TEA, "domains/make-tea/problems/task6.bpddl", "--fault-rate", "1.5"]);
    assert_eq!(run.code, 2);
    assert!(
        run.stderr.starts_with("error: invalid value '1.5' for '--fault-rate <FAULT_RATE>': expected a number between 0 and 1, got `1.5`"),
        "{}",
        run.stderr
    );
    for (flag, value) in [("--time-limit", "1e300"), ("--time-limit", "-1"), ("--time-limit", "nan"), ("--episodes", "0"), ("--min-success", "2")] {
        let run = bladec(&["eval", TEA, "domains/make-tea/problems/task6.bpddl", flag, value]);
        assert_eq!(run.code, 2, "{flag} {value}: {}", run.stderr);
        assert!(run.stderr.contains(&format!("invalid value '{value}' for '{flag}")), "{flag} {value}: {}", run.stderr);
    }
    // The flags of the other environment are refused, not ignored.
    let run = bladec(&["eval", "--env", "sim", "--fault", "flip"]);
    assert_eq!(run.code, 2);
    assert!(run.stderr.contains("--fault only applies with `--env symbolic`"), "{}", run.stderr);
    let run = bladec(&["eval", TEA, "domains/make-tea/problems/task6.bpddl", "--states", "3"]);
    assert_eq!(run.code, 2);
    assert!(run.stderr.contains("--states only applies with `--env sim`"), "{}", run.stderr);
    let run = bladec(&["eval", TEA]);
    assert_eq!(run.code, 2);
    assert!(run.stderr.contains("`--env symbolic` needs PROBLEM"), "{}", run.stderr);
    let run = bladec(&["eval", TEA, "domains/make-tea/problems/task6.bpddl", "--truth", "domains/boil-water/problems/task1.bpddl"]);
    assert_eq!(run.code, 1, "a truth for another domain fails its check");
    let run = bladec(&["eval", TEA, "domains/make-tea/problems/task6.bpddl", "--fault", "gremlins"]);
    assert_eq!(run.code, 2);
    assert!(run.stderr.contains("gremlins"), "{}", run.stderr);
}

#[test]
fn scripted_events_reproduce_the_paper_perturbations() {
    // Make Tea Task 5: the drawer is closed again after the robot opens it.
    let v = json(&bladec(&[
        "eval",
        TEA,
        "domains/make-tea/problems/task5.bpddl",
        "--episodes",
        "2",
        "--event",
        "open-drawer: -(is-drawer-open drawer) -(is-visible teabag)",
        "--format",
        "json",
    ]));
    assert_eq!(
        v,
        serde_json::json!({"episodes": 2, "successes": 2, "success_rate": 1.0, "mean_replans": 1.0, "mean_steps": 6.0, "outcomes": {"goal": 2, "budget": 0, "dead_end": 0}})
    );
    // Boil Water Task 2: the kettle is moved from the sink to the table.
    let v = json(&bladec(&[
        "eval",
        "domains/boil-water/domain.bpddl",
        "domains/boil-water/problems/task2.bpddl",
        "--episodes",
        "1",
        "--event",
        "turn-faucet-head-towards-sink#1: -(is-placed-in kettle sink) +(is-placed-on kettle table)",
        "--format",
        "json",
    ]));
    assert_eq!(v["successes"], 1, "{v}");
    assert!(v["mean_replans"].as_f64().is_some_and(|r| r >= 1.0), "{v}");
    for (bad, msg) in [
        ("open-drawer -(is-drawer-open drawer)", "expected `BEHAVIOR[#N]"),
        ("open-drawers: -(is-drawer-open drawer)", "`open-drawers` is not a behavior"),
        ("open-drawer#0: -(is-drawer-open drawer)", "positive number"),
        ("open-drawer: (is-drawer-open drawer)", "starts with `+`"),
        ("open-drawer: -(is-drawer-open cupboard)", "unknown object `cupboard`"),
        // Misspellings get a suggestion; an atom that could never hold or
        // never be observed is an error, not a silent no-op.
        ("open-drawr: -(is-drawer-open drawer)", "did you mean `open-drawer`?"),
        ("open-drawer: -(is-drawer-opn drawer)", "did you mean `is-drawer-open`?"),
        ("open-drawer: -(is-drawer-open drawr)", "did you mean `drawer`?"),
        ("open-drawer: -(is-drawer-open kettle)", "`kettle` is of type container, but `is-drawer-open` takes drawer-box there"),
        ("open-drawer: +(is-placed-on stove table)", "the edit could never be observed"),
    ] {
        let run = bladec(&["eval", TEA, "domains/make-tea/problems/task5.bpddl", "--event", bad]);
        assert_eq!(run.code, 2, "{bad}");
        assert!(run.stderr.contains(msg), "{bad}: {}", run.stderr);
    }
}

#[test]
fn human_output_and_errors_snapshot() {
    let ok = bladec(&[
        "eval",
        "domains/boil-water/domain.bpddl",
        "domains/boil-water/problems/task3.bpddl",
        "--episodes",
        "50",
        "--seed",
        "7",
        "--fault",
        "fail",
        "--fault-rate",
        "0.2",
    ]);
    assert_eq!(ok.code, 0, "{}", ok.stderr);
    let truth = bladec(&["eval", TEA, "domains/make-tea/problems/task6.bpddl", "--truth", "tests/data/eval/make-tea-truth-extra-object.bpddl"]);
    let event = bladec(&["eval", TEA, "domains/make-tea/problems/task6.bpddl", "--event", "open-drawer: +(is-drawer-open drawer"]);
    let text = format!("$ bladec eval ... boil-water task3 --fault fail --fault-rate 0.2\n{}\n$ bladec eval ... --truth <an extra object>  (exit {})\n{}\n$ bladec eval ... --event <unclosed>  (exit {})\n{}", ok.stdout, truth.code, truth.stderr, event.code, event.stderr);
    insta::with_settings!({ snapshot_path => bladec_tests::repo_root().join("tests/snapshots"), prepend_module_to_snapshot => false, omit_expression => true }, {
        insta::assert_snapshot!("eval-human", text);
    });
}
