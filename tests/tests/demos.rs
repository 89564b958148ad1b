//! Demonstrations end to end: the shipped CALVIN demos verify; mutated
//! domains are flagged exactly where Algorithm 1 says; annotation and
//! segmentation through the CLI; malformed demos are located.

use bladec_tests::{bladec, repo_root, scratch_dir};
use serde_json::Value;
use std::path::{Path, PathBuf};

const DOMAIN: &str = "domains/calvin/domain.bpddl";
const DEMOS: &str = "domains/calvin/demos";

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).expect("scratch is writable");
    p.display().to_string()
}

/// The shipped domain with the first `from` after `(:behavior NAME`
/// replaced by `to`.
fn mutated(dir: &Path, behavior: &str, from: &str, to: &str) -> String {
    let text = std::fs::read_to_string(repo_root().join(DOMAIN)).expect("shipped domain");
    let head = text.find(&format!("(:behavior {behavior}\n")).expect("behavior exists");
    let at = head + text[head..].find(from).expect("text to mutate exists");
    let out = format!("{}{to}{}", &text[..at], &text[at + from.len()..]);
    write(dir, "domain.bpddl", &out)
}

fn snapshot(name: &str, text: String) {
    insta::with_settings!({ snapshot_path => repo_root().join("tests/snapshots"), prepend_module_to_snapshot => false, omit_expression => true }, {
        insta::assert_snapshot!(name, text);
    });
}

fn json(args: &[&str]) -> (u8, Value) {
    let r = bladec(args);
    let v: Value = serde_json::from_str(&r.stdout).unwrap_or_else(|e| panic!("not JSON ({e}): {}\n{}", r.stdout, r.stderr));
    (r.code, v)
}

fn stats(v: &Value) -> Vec<(String, u64, u64, bool)> {
    v["behaviors"]
        .as_array()
        .expect("behaviors")
        .iter()
        .map(|b| {
            (
                b["name"].as_str().unwrap_or("").to_string(),
                b["occurrences"].as_u64().unwrap_or(0),
                b["erroneous"].as_u64().unwrap_or(0),
                b["regenerate"].as_bool().unwrap_or(false),
            )
        })
        .collect()
}

/// The shipped demos, in file order, as (id, behaviors of its segments).
fn shipped() -> Vec<(String, Vec<String>)> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(repo_root().join(DEMOS)).expect("demos dir").filter_map(|e| e.ok().map(|e| e.path())).collect();
    files.sort();
    files
        .iter()
        .map(|f| {
            let v: Value = serde_json::from_str(&std::fs::read_to_string(f).expect("readable")).expect("JSON");
            let segs = v["segments"].as_array().expect("segments").iter().map(|s| s["behavior"].as_str().unwrap_or("").to_string()).collect();
            (v["id"].as_str().unwrap_or("").to_string(), segs)
        })
        .collect()
}

#[test]
fn shipped_demos_cover_every_behavior_and_verify() {
    let (code, v) = json(&["verify", DOMAIN, DEMOS, "--format", "json"]);
    assert_eq!(code, 0);
    assert_eq!(v["demos"], 26);
    assert_eq!(v["threshold"], 0.2);
    assert_eq!(v["findings"], Value::Array(vec![]));
    let s = stats(&v);
    assert_eq!(s.len(), 23);
    for (name, occ, err, regen) in &s {
        assert!(*occ > 0, "{name} is never demonstrated");
        assert_eq!((*err, *regen), (0, false), "{name}");
    }
    // The counts agree with the files.
    let total: u64 = s.iter().map(|b| b.1).sum();
    assert_eq!(total as usize, shipped().iter().map(|d| d.1.len()).sum::<usize>());
    let human = bladec(&["verify", DOMAIN, DEMOS]);
    assert_eq!(human.code, 0);
    assert!(human.stdout.contains("No behavior needs regenerating."), "{}", human.stdout);
}

#[test]
fn a_flipped_precondition_is_flagged_at_every_occurrence_of_its_behavior() {
    // `(not (is-on ?block ?table))` in lift-block-table: every shipped demo
    // starts from a problem's complete initial state, so `is-on` of a block
    // about to be lifted from the table is always known true (from init, or
    // set by the place-on-table before). All 15 occurrences are erroneous,
    // nothing else is.
    let dir = scratch_dir("flip");
    let domain = mutated(&dir, "lift-block-table", "(is-on ?block ?table)", "(not (is-on ?block ?table))");
    let (code, v) = json(&["verify", &domain, DEMOS, "--format", "json"]);
    assert_eq!(code, 1, "a behavior must be regenerated");
    for (name, occ, err, regen) in stats(&v) {
        if name == "lift-block-table" {
            assert_eq!((occ, err, regen), (15, 15, true));
        } else {
            assert_eq!((err, regen), (0, false), "{name}");
        }
    }
    let findings = v["findings"].as_array().expect("findings");
    assert_eq!(findings.len(), 15);
    for f in findings {
        assert_eq!(f["behavior"], "lift-block-table");
        assert_eq!(f["kind"], "precondition");
        assert_eq!(f["expected"], false);
        assert_eq!(f["found"], true);
        let lit = f["literal"].as_str().expect("literal");
        assert!(lit.starts_with("(not (is-on ") && lit.ends_with(" table))"), "{lit}");
    }
}

#[test]
fn a_flipped_precondition_on_a_hand_written_demo() {
    // Worked by hand: segment 0 disagrees with init, segment 2 with the
    // effect of segment 1; segment 4 lifts the blue block, whose `is-on` is
    // unseen, so its precondition just sets it (no finding).
    let dir = scratch_dir("flip-hand");
    let domain = mutated(&dir, "lift-block-table", "(is-on ?block ?table)", "(not (is-on ?block ?table))");
    let demo = r#"{"id": "hand", "frames": 60,
      "objects": {"table": "item", "red-block": "item", "blue-block": "item"},
      "init": ["(is-table table)", "(is-block red-block)", "(is-block blue-block)", "(is-on red-block table)", "(is-visible red-block)", "(is-visible blue-block)"],
      "segments": [
        {"behavior": "lift-block-table", "args": ["red-block", "table"], "start": 0, "end": 9},
        {"behavior": "place-on-table", "args": ["red-block", "table"], "start": 10, "end": 19},
        {"behavior": "lift-block-table", "args": ["red-block", "table"], "start": 20, "end": 29},
        {"behavior": "place-on-table", "args": ["red-block", "table"], "start": 30, "end": 39},
        {"behavior": "lift-block-table", "args": ["blue-block", "table"], "start": 40, "end": 49},
        {"behavior": "stack-block", "args": ["blue-block", "red-block"], "start": 50, "end": 59}]}"#;
    let demo = write(&dir, "hand.json", demo);
    let (code, v) = json(&["verify", &domain, &demo, "--format", "json"]);
    assert_eq!(code, 1);
    let s: Vec<_> = stats(&v).into_iter().filter(|b| b.1 > 0).collect();
    assert_eq!(s, [("lift-block-table".into(), 3, 2, true), ("place-on-table".into(), 2, 0, false), ("stack-block".into(), 1, 0, false)]);
    let lift = &v["behaviors"].as_array().expect("rows")[0];
    assert!((lift["error_rate"].as_f64().unwrap_or(0.0) - 2.0 / 3.0).abs() < 1e-9);
    type Row<'a> = (u64, &'a str, &'a str, bool, bool, Option<u64>, &'a str);
    let f: Vec<Row> = v["findings"]
        .as_array()
        .expect("findings")
        .iter()
        .map(|f| {
            (
                f["segment"].as_u64().unwrap_or(99),
                f["demo"].as_str().unwrap_or(""),
                f["literal"].as_str().unwrap_or(""),
                f["expected"].as_bool().unwrap_or(true),
                f["found"].as_bool().unwrap_or(false),
                f["set_by_segment"].as_u64(),
                f["set_by"].as_str().unwrap_or(""),
            )
        })
        .collect();
    assert_eq!(
        f,
        [(0, "hand", "(not (is-on red-block table))", false, true, None, "init"), (2, "hand", "(not (is-on red-block table))", false, true, Some(1), "effect")]
    );
    // A higher threshold lets it pass.
    assert_eq!(bladec(&["verify", &domain, &demo, "--threshold", "0.7"]).code, 0);
}

#[test]
fn a_dropped_effect_is_flagged_at_the_later_behaviors_that_needed_it() {
    // Without `(lifted ?block)` among lift-block-table's effects, the map
    // keeps `lifted` false from the behavior's own precondition, so the
    // behavior right after each lift (the place or stack that needs the
    // block lifted) disagrees, and the lift itself is fine.
    let dir = scratch_dir("drop");
    let domain = mutated(&dir, "lift-block-table", "(and\n      (lifted ?block)\n", "(and\n");
    let (code, v) = json(&["verify", &domain, DEMOS, "--format", "json"]);
    // Independently of Algorithm 1: the segment after each lift-block-table.
    let mut want: Vec<(String, u64, String)> = Vec::new();
    for (id, segs) in shipped() {
        for i in 1..segs.len() {
            if segs[i - 1] == "lift-block-table" {
                want.push((id.clone(), i as u64, segs[i].clone()));
            }
        }
    }
    let findings = v["findings"].as_array().expect("findings");
    let got: Vec<(String, u64, String)> = findings
        .iter()
        .map(|f| (f["demo"].as_str().unwrap_or("").into(), f["segment"].as_u64().unwrap_or(0), f["behavior"].as_str().unwrap_or("").into()))
        .collect();
    assert_eq!(got, want);
    // Counted by hand in the shipped demos: 13 of the 15 lifts are followed
    // by another segment (task3-000 and task5-002 end with a lift).
    assert_eq!(want.len(), 13);
    for f in findings {
        assert!(f["literal"].as_str().unwrap_or("").starts_with("(lifted "), "{f}");
        assert_eq!((f["expected"].as_bool(), f["found"].as_bool()), (Some(true), Some(false)));
        // Set false by the first precondition that mentioned it (the lift's
        // own, or an earlier `(not (exists (?o) (lifted ?o)))`); agreeing
        // later does not re-set it.
        assert_eq!(f["set_by"], "precondition");
        assert!(f["set_by_segment"].as_u64().unwrap_or(99) < f["segment"].as_u64().unwrap_or(0), "{f}");
    }
    let lift = stats(&v).into_iter().find(|b| b.0 == "lift-block-table").expect("row");
    assert_eq!((lift.1, lift.2), (15, 0));
    let regen = stats(&v).iter().any(|b| b.3);
    assert_eq!(code, if regen { 1 } else { 0 });
}

fn first_shipped_demo() -> (String, Value) {
    let mut files: Vec<PathBuf> = std::fs::read_dir(repo_root().join(DEMOS)).expect("demos").filter_map(|e| e.ok().map(|e| e.path())).collect();
    files.sort();
    let text = std::fs::read_to_string(&files[0]).expect("readable");
    (files[0].display().to_string(), serde_json::from_str(&text).expect("JSON"))
}

#[test]
fn primitive_level_checks_find_body_mismatches_and_grasp_after_grasp() {
    let dir = scratch_dir("prims");
    let demo = r#"{"id": "p", "frames": 20, "segments": [
      {"behavior": "lift-block-table", "args": ["red-block", "table"], "start": 0, "end": 9,
       "primitives": [{"name": "grasp", "args": ["red-block", "table"], "start": 0, "end": 4}, {"name": "grasp", "args": ["red-block"], "start": 5, "end": 9}]},
      {"behavior": "place-on-table", "args": ["red-block", "table"], "start": 10, "end": 19,
       "primitives": [{"name": "place", "args": ["red-block", "table"], "start": 10, "end": 19}]}]}"#;
    let demo = write(&dir, "p.json", demo);
    let (code, v) = json(&["verify", DOMAIN, &demo, "--format", "json"]);
    assert_eq!(code, 1);
    let f: Vec<(&str, u64, &str)> = v["findings"]
        .as_array()
        .expect("findings")
        .iter()
        .map(|f| (f["kind"].as_str().unwrap_or(""), f["segment"].as_u64().unwrap_or(9), f["literal"].as_str().unwrap_or("")))
        .collect();
    assert_eq!(f, [("body", 0, "(then (grasp red-block table) (grasp red-block))"), ("gripper", 0, "(grasp red-block)")]);
    let body = &v["findings"][0];
    assert_eq!(body["expected"], "(then (grasp red-block table) (move red-block))");
    assert_eq!(v["findings"][1]["found"], "gripper holding after (grasp red-block table)");
    // The checks can be turned off.
    assert_eq!(bladec(&["verify", DOMAIN, &demo, "--no-primitives"]).code, 0);
}

#[test]
fn malformed_demos_are_located_and_skipped_only_with_keep_going() {
    let dir = scratch_dir("bad");
    let good = r#"{"id":"g","frames":5,"objects":{"led":"item"},"segments":[{"behavior":"turn-on-led","args":["led"],"start":0,"end":4}]}"#;
    let bad_type = r#"{"id":"b1","frames":5,"segments":[{"behavior":"turn-on-led","args":["led"],"start":"0","end":4}]}"#;
    let bad_name = r#"{"id":"b2","frames":5,"segments":[{"behavior":"turn-on-leds","args":["led"],"start":0,"end":4}]}"#;
    let jsonl = write(&dir, "set.jsonl", &format!("{good}\n\n{bad_type}\n{bad_name}\n"));
    let r = bladec(&["verify", DOMAIN, &jsonl]);
    assert_eq!(r.code, 1);
    assert!(r.stderr.contains(&format!("error[E0302]: {jsonl}:3: field `segments[0].start`: invalid type: string \"0\" (expected u32)")), "{}", r.stderr);
    assert!(!r.stdout.contains("Verified"), "no report after a malformed demo");
    let (code, v) = json(&["verify", DOMAIN, &jsonl, "--keep-going", "--format", "json"]);
    assert_eq!(code, 1, "skipped demos are input errors, with --keep-going too");
    assert_eq!(v["demos"], 1);
    let skipped = v["skipped"].as_array().expect("skipped");
    assert_eq!(skipped.len(), 2);
    assert_eq!((skipped[1]["line"].as_u64(), skipped[1]["field"].as_str()), (Some(4), Some("segments[0].behavior")));
    assert_eq!(skipped[1]["hint"], "did you mean `turn-on-led`?");
    assert_eq!((skipped[0]["code"].as_str(), skipped[1]["code"].as_str()), (Some("E0302"), Some("E0305")));
    // The codes are explained.
    let explained = bladec(&["explain", "E0305"]);
    assert_eq!(explained.code, 0);
    assert!(explained.stdout.contains("a segment whose behavior the domain lacks") && explained.stdout.contains("docs/demos.md"), "{}", explained.stdout);
    let r = bladec(&["verify", DOMAIN, &jsonl, "--keep-going"]);
    snapshot("demos-verify-keep-going", r.stderr.replace(&jsonl, "set.jsonl"));
    assert!(r.stdout.contains("No behavior needs regenerating by the 1 demo verified; 2 malformed demos could not be"), "{}", r.stdout);
    // Nothing readable: no claim about the behaviors.
    let all_bad = write(&dir, "bad.jsonl", &format!("{bad_type}\n{bad_name}\n"));
    let r = bladec(&["verify", DOMAIN, &all_bad, "--keep-going"]);
    assert_eq!(r.code, 1);
    assert!(r.stdout.contains("No demo could be verified: all 2 were malformed") && !r.stdout.contains("No behavior needs regenerating"), "{}", r.stdout);
    // Unknown objects when the demo lists them, and arity.
    let e = write(
        &dir,
        "obj.json",
        r#"{"id":"o","frames":5,"objects":{"led":"item"},"segments":[{"behavior":"turn-on-lightbulb","args":["lightbulb"],"start":0,"end":4}]}"#,
    );
    let r = bladec(&["verify", DOMAIN, &e]);
    assert!(r.stderr.contains("error[E0306]:") && r.stderr.contains("field `segments[0].args[0]`: `lightbulb` is not an object of this demo"), "{}", r.stderr);
    let e = write(&dir, "arity.json", r#"{"id":"a","frames":5,"segments":[{"behavior":"turn-on-led","args":[],"start":0,"end":4}]}"#);
    let r = bladec(&["verify", DOMAIN, &e]);
    assert!(r.stderr.contains("`turn-on-led` takes 1 argument but 0 were given"), "{}", r.stderr);
    // IO errors are usage errors.
    assert_eq!(bladec(&["verify", DOMAIN, "no/such/demo.json"]).code, 2);
}

#[test]
fn verify_human_output_on_a_mutated_domain() {
    let dir = scratch_dir("human");
    let domain = mutated(&dir, "lift-block-table", "(is-on ?block ?table)", "(not (is-on ?block ?table))");
    let (path, demo) = first_shipped_demo();
    let _ = path;
    let demo = write(&dir, "d.json", &demo.to_string());
    let r = bladec(&["verify", &domain, &demo]);
    snapshot("demos-verify-human", r.stdout.replace(&domain, "domain.bpddl"));
}

const FOUR: &str = r#"{"id": "four", "frames": 40, "objects": {"table": "item", "drawer": "item", "red-block": "item"}, "segments": [{"behavior": "open-drawer", "args": ["drawer"], "start": 0, "end": 9}, {"behavior": "lift-block-table", "args": ["red-block", "table"], "start": 10, "end": 19}, {"behavior": "place-in-drawer", "args": ["red-block", "drawer"], "start": 20, "end": 29}, {"behavior": "close-drawer", "args": ["drawer"], "start": 30, "end": 39}]}"#;

#[test]
fn annotate_writes_jsonl_csv_and_per_frame_rows() {
    let dir = scratch_dir("annotate");
    let demos = write(&dir, "four.jsonl", &format!("{FOUR}\n"));
    let out = dir.join("labels.jsonl");
    let r = bladec(&["annotate", DOMAIN, &demos, "-o", out.to_str().unwrap_or("")]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(r.stderr.contains("Annotated 1 demo (with propagation): 35 label rows"), "{}", r.stderr);
    let text = std::fs::read_to_string(&out).expect("written");
    let rows: Vec<Value> = text.lines().map(|l| serde_json::from_str(l).expect("JSON row")).collect();
    assert_eq!(rows.len(), 35);
    assert_eq!(rows[0], serde_json::json!({"demo": "four", "atom": "(is-close drawer)", "value": true, "start": 0, "end": 0}));
    assert!(rows.contains(&serde_json::json!({"demo": "four", "atom": "(is-open drawer)", "value": true, "start": 9, "end": 30})));
    // Per frame: one row per labelled (atom, frame).
    let per = bladec(&["annotate", DOMAIN, &demos, "--per-frame"]);
    let frames: u64 = rows.iter().map(|r| r["end"].as_u64().unwrap_or(0) - r["start"].as_u64().unwrap_or(0) + 1).sum();
    assert_eq!(per.stdout.lines().count() as u64, frames);
    // CSV.
    let csv = dir.join("labels.csv");
    assert_eq!(bladec(&["annotate", DOMAIN, &demos, "-o", csv.to_str().unwrap_or("")]).code, 0);
    let csv = std::fs::read_to_string(&csv).expect("csv");
    assert_eq!(csv.lines().next(), Some("demo,atom,value,start,end"));
    assert!(csv.contains("\nfour,(is-open drawer),true,9,30\n"), "{csv}");
    // The baseline labels fewer frames.
    let base = bladec(&["annotate", DOMAIN, &demos, "--first-last-only", "--per-frame"]);
    assert!(base.stdout.lines().count() < per.stdout.lines().count());
    // Parquet needs a file to write.
    let pq = bladec(&["annotate", DOMAIN, &demos, "--out-format", "parquet"]);
    assert_eq!(pq.code, 2);
    assert!(pq.stderr.contains("-o labels.parquet"), "{}", pq.stderr);
}

/// The rows of a Parquet label file, as the JSONL rows would be.
fn parquet_rows(path: &Path) -> Vec<Value> {
    use parquet::file::reader::{FileReader, SerializedFileReader};
    use parquet::record::RowAccessor;
    let reader = SerializedFileReader::new(std::fs::File::open(path).expect("written")).expect("a Parquet file");
    let fields: Vec<String> = reader.metadata().file_metadata().schema_descr().columns().iter().map(|c| c.name().to_string()).collect();
    assert_eq!(fields, ["demo", "atom", "value", "start", "end"]);
    reader
        .get_row_iter(None)
        .expect("rows")
        .map(|r| {
            let r = r.expect("a row");
            serde_json::json!({"demo": r.get_string(0).expect("demo"), "atom": r.get_string(1).expect("atom"), "value": r.get_bool(2).expect("value"), "start": r.get_long(3).expect("start"), "end": r.get_long(4).expect("end")})
        })
        .collect()
}

#[test]
fn annotate_writes_the_same_rows_as_parquet() {
    let dir = scratch_dir("annotate-parquet");
    for extra in [&[][..], &["--per-frame"], &["--first-last-only"]] {
        let run = |out: &Path| {
            let mut args = vec!["annotate", DOMAIN, DEMOS, "-o", out.to_str().unwrap_or("")];
            args.extend_from_slice(extra);
            let r = bladec(&args);
            assert_eq!(r.code, 0, "{}", r.stderr);
            r.stderr.lines().last().unwrap_or("").to_string()
        };
        let (jsonl, pq) = (dir.join("labels.jsonl"), dir.join("labels.parquet"));
        let said = run(&jsonl);
        let text = std::fs::read_to_string(&jsonl).expect("written");
        let rows: Vec<Value> = text.lines().map(|l| serde_json::from_str(l).expect("JSON row")).collect();
        assert!(rows.len() > 1000, "{extra:?}: {} rows", rows.len());
        assert_eq!(run(&pq), said.replace("labels.jsonl", "labels.parquet"), "the same summary");
        assert_eq!(parquet_rows(&pq), rows, "{extra:?}");
    }
    // `--format parquet` wins over the extension.
    let odd = dir.join("labels.bin");
    assert_eq!(bladec(&["annotate", DOMAIN, DEMOS, "--out-format", "parquet", "-o", odd.to_str().unwrap_or("")]).code, 0);
    assert!(!parquet_rows(&odd).is_empty());
}

#[test]
fn a_malformed_demo_leaves_no_parquet_file() {
    let dir = scratch_dir("annotate-parquet-bad");
    let demos = write(&dir, "d.jsonl", &format!("{FOUR}\n{{\"id\": \"x\"\n"));
    let out = dir.join("labels.parquet");
    let r = bladec(&["annotate", DOMAIN, &demos, "-o", out.to_str().unwrap_or("")]);
    assert_eq!(r.code, 1);
    assert!(!out.exists(), "no partial output");
    assert_eq!(std::fs::read_dir(&dir).expect("dir").count(), 1, "no temporary left behind");
}

#[test]
fn annotate_fails_without_writing_on_a_malformed_demo() {
    let dir = scratch_dir("annotate-bad");
    let demos = write(&dir, "d.jsonl", &format!("{FOUR}\n{{\"id\": \"x\"\n"));
    let out = dir.join("labels.jsonl");
    let r = bladec(&["annotate", DOMAIN, &demos, "-o", out.to_str().unwrap_or("")]);
    assert_eq!(r.code, 1);
    assert!(r.stderr.contains("d.jsonl:2:"), "{}", r.stderr);
    assert!(!out.exists(), "no partial output");
    assert_eq!(std::fs::read_dir(&dir).expect("dir").count(), 1, "no temporary left behind");
}

#[test]
fn segment_a_stream_then_resegment_a_rough_demo() {
    let dir = scratch_dir("segment");
    let mut csv = String::from("t,gripper_width,contact,support\n");
    let rows: &[(usize, f64, &str, &str)] = &[(4, 0.08, "", ""), (2, 0.05, "", ""), (6, 0.04, "red-block", "table"), (2, 0.06, "", ""), (3, 0.08, "", "")];
    let mut t = 0;
    for &(n, w, c, s) in rows {
        for _ in 0..n {
            csv.push_str(&format!("{t},{w},{c},{s}\n"));
            t += 1;
        }
    }
    let stream = write(&dir, "stream.csv", &csv);
    let r = bladec(&["segment", &stream]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let v: Value = serde_json::from_str(&r.stdout).expect("a demo");
    assert_eq!(v["id"], "stream");
    assert_eq!(v["frames"], 17);
    let prims: Vec<String> = v["primitives"]
        .as_array()
        .expect("primitives")
        .iter()
        .map(|p| format!("{}{:?}@{}-{}", p["name"].as_str().unwrap_or(""), p["args"].as_array().map(|a| a.len()).unwrap_or(0), p["start"], p["end"]))
        .collect();
    assert_eq!(prims, ["move-to1@0-3", "grasp2@4-6", "move1@7-11", "place2@12-14", "move-to0@15-16"]);
    // A rough annotation spanning everything is moved onto grasp+move.
    let rough = write(
        &dir,
        "rough.json",
        r#"{"id": "rough", "frames": 17, "segments": [{"behavior": "lift-block-table", "args": ["red-block", "table"], "start": 0, "end": 16, "language": "lift the red block"}]}"#,
    );
    let out = dir.join("fixed.json");
    let r = bladec(&["segment", &stream, "--domain", DOMAIN, "--demo", &rough, "-o", out.to_str().unwrap_or("")]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let fixed: Value = serde_json::from_str(&std::fs::read_to_string(&out).expect("written")).expect("JSON");
    assert_eq!((fixed["segments"][0]["start"].as_u64(), fixed["segments"][0]["end"].as_u64()), (Some(4), Some(11)));
    assert_eq!(bladec(&["verify", DOMAIN, out.to_str().unwrap_or("")]).code, 0);
    // A stream error names the line and the field.
    let bad = write(&dir, "bad.csv", "t,gripper_width,contact\n0,0.08,\n1,oops,\n");
    let r = bladec(&["segment", &bad]);
    assert_eq!(r.code, 1);
    assert!(r.stderr.contains(&format!("error[E0308]: {bad}:3: field `gripper_width`: `oops` is not a width")), "{}", r.stderr);
}

#[test]
fn objects_come_from_the_demo_the_problem_or_the_arguments() {
    // `(not (exists (?o) (lifted ?o)))` ranges over the objects, so where
    // they come from decides which atoms a precondition sets.
    let dir = scratch_dir("objects");
    let demo =
        r#"{"id": "o", "frames": 5, "init": ["(lifted pink-block)"], "segments": [{"behavior": "turn-off-led", "args": ["led"], "start": 0, "end": 4}]}"#;
    let demo = write(&dir, "o.json", demo);
    // From the problem: pink-block is an object, lifted, so turn-off-led's
    // "nothing is lifted" disagrees with init.
    let (code, v) = json(&["verify", DOMAIN, &demo, "--problem", "domains/calvin/problems/task1.bpddl", "--format", "json"]);
    assert_eq!(code, 1);
    assert_eq!(v["objects"]["problem"], 1);
    assert_eq!(v["findings"][0]["literal"], "(not (lifted pink-block))");
    assert_eq!(v["findings"][0]["set_by"], "init");
    // Inferred: pink-block is typed by `lifted`'s parameter (item), so the
    // same holds without a problem.
    let (code, v) = json(&["verify", DOMAIN, &demo, "--format", "json"]);
    assert_eq!((code, v["objects"]["inferred"].as_u64()), (1, Some(1)));
    // A demo's own objects win: without pink-block its init atom is an error.
    let own = write(
        &dir,
        "own.json",
        r#"{"id": "own", "frames": 5, "objects": {"led": "item"}, "init": ["(lifted pink-block)"], "segments": [{"behavior": "turn-off-led", "args": ["led"], "start": 0, "end": 4}]}"#,
    );
    let r = bladec(&["verify", DOMAIN, &own, "--problem", "domains/calvin/problems/task1.bpddl"]);
    assert_eq!(r.code, 1);
    assert!(r.stderr.contains("field `init[0]`: `pink-block` is not an object of this demo"), "{}", r.stderr);
}

#[test]
fn the_json_schema_matches_the_format() {
    let schema: Value = serde_json::from_str(&std::fs::read_to_string(repo_root().join("docs/demo-trace.schema.json")).expect("schema")).expect("JSON");
    assert_eq!(schema["required"], serde_json::json!(["id", "frames", "segments"]));
    let (_, demo) = first_shipped_demo();
    for key in demo.as_object().expect("object").keys() {
        assert!(schema["properties"].get(key).is_some(), "the schema lacks `{key}`");
    }
    for key in demo["segments"][0].as_object().expect("object").keys() {
        assert!(schema["$defs"]["segment"]["properties"].get(key).is_some(), "the schema lacks segments' `{key}`");
    }
}

#[test]
fn reusing_worlds_across_demos_changes_no_result() {
    use bladec_compiler::{check, FileId, Input};
    use bladec_demo::verify::Options;
    use bladec_demo::{annotate_demo, annotate_demo_with, parse_demo, verify_demo, verify_demo_with, DomainIndex, Mode, Reuse};
    let text = std::fs::read_to_string(repo_root().join(DOMAIN)).expect("domain");
    // A dropped effect, so that there are findings to compare.
    let text = text.replacen("(and\n      (lifted ?block)\n      (not (is-on ?block ?table))", "(and\n      (not (is-on ?block ?table))", 1);
    let a = check(Input { file: FileId(1), text: &text }, &[]);
    let domain = a.domain.expect("domain");
    let ix = DomainIndex::new(&domain, None);
    let mut files: Vec<PathBuf> = std::fs::read_dir(repo_root().join(DEMOS)).expect("demos").filter_map(|e| e.ok().map(|e| e.path())).collect();
    files.sort();
    let demos: Vec<_> = files.iter().map(|f| parse_demo(&std::fs::read_to_string(f).expect("readable")).expect("valid")).collect();
    let (mut reuse, mut findings) = (Reuse::default(), 0);
    // Twice over, so that every demo also meets a world built by another.
    for d in demos.iter().chain(demos.iter().rev()) {
        let fresh = verify_demo(&ix, d, &Options::default()).expect("verifies");
        let reused = verify_demo_with(&ix, d, &Options::default(), &mut reuse).expect("verifies");
        assert_eq!(fresh.findings, reused.findings, "{}", d.id);
        assert_eq!(fresh.occurrences, reused.occurrences);
        findings += fresh.findings.len();
        assert_eq!(annotate_demo(&ix, d, Mode::Propagate), annotate_demo_with(&ix, d, Mode::Propagate, &mut reuse), "{}", d.id);
    }
    assert_eq!(findings, 2 * 13);
}

#[test]
fn the_fast_reader_and_kept_worlds_give_the_serde_paths_results() {
    use bladec_compiler::{check, FileId, Input};
    use bladec_demo::verify::Options;
    use bladec_demo::{annotate_demo, annotate_view, parse_demo, parse_view, verify_demo, verify_view, DomainIndex, Mode, Reuse};
    let text = std::fs::read_to_string(repo_root().join(DOMAIN)).expect("domain");
    let text = text.replacen("(and\n      (lifted ?block)\n      (not (is-on ?block ?table))", "(and\n      (not (is-on ?block ?table))", 1);
    let a = check(Input { file: FileId(1), text: &text }, &[]);
    let domain = a.domain.expect("domain");
    let ix = DomainIndex::new(&domain, None);
    let mut files: Vec<PathBuf> = std::fs::read_dir(repo_root().join(DEMOS)).expect("demos").filter_map(|e| e.ok().map(|e| e.path())).collect();
    files.sort();
    let mut texts: Vec<String> = files.iter().map(|f| std::fs::read_to_string(f).expect("readable")).collect();
    // Variants whose init repeats its first atom k times: the same state
    // written 20 ways, more init blocks than a world keeps.
    let first: Value = serde_json::from_str(&texts[0]).expect("JSON");
    for k in 1..=20 {
        let mut v = first.clone();
        let atom = v["init"][0].clone();
        for _ in 0..k {
            v["init"].as_array_mut().expect("init").push(atom.clone());
        }
        texts.push(v.to_string());
    }
    // Round robin over the six tasks (as generated JSONL comes), so that a
    // thread meets several object sets and initial states in turn, then in
    // reverse.
    let mut order: Vec<usize> = (0..24).collect();
    order.sort_by_key(|&i| (i % 4, i / 4));
    order.extend(24..texts.len());
    let mut reuse = Reuse::default();
    for &i in order.iter().chain(order.iter().rev()).chain(order.iter()) {
        let slow = parse_demo(&texts[i]).expect("valid");
        let fast = parse_view(&texts[i]).expect("valid");
        let (a, b) =
            (verify_demo(&ix, &slow, &Options::default()).expect("verifies"), verify_view(&ix, &fast, &Options::default(), &mut reuse).expect("verifies"));
        assert_eq!((a.findings, a.occurrences), (b.findings, b.occurrences), "{}", slow.id);
        for mode in [Mode::Propagate, Mode::FirstLastOnly] {
            assert_eq!(annotate_demo(&ix, &slow, mode), annotate_view(&ix, &fast, mode, &mut reuse), "{}", slow.id);
        }
    }
}

/// (name, blame, culprit) of each behavior with blame.
fn blamed(v: &Value) -> Vec<(String, f64, bool)> {
    v["behaviors"]
        .as_array()
        .expect("behaviors")
        .iter()
        .filter(|b| b["blame"].as_f64().unwrap_or(0.0) > 0.0)
        .map(|b| (b["name"].as_str().unwrap_or("").to_string(), b["blame"].as_f64().unwrap_or(0.0), b["culprit"].as_bool().unwrap_or(false)))
        .collect()
}

#[test]
fn a_dropped_delete_makes_its_behavior_and_only_it_the_top_culprit() {
    // place-in-slider without `(not (lifted ?block))`: the block stays
    // lifted, so every later behavior that needs an empty gripper fails.
    // Algorithm 1 flags those innocent behaviors; the culprit analysis
    // must point at the placing that needed `lifted` and left it.
    let dir = scratch_dir("blame-drop");
    let domain = mutated(&dir, "place-in-slider", "(and (is-in ?block ?slider) (not (lifted ?block)))", "(is-in ?block ?slider)");
    let (code, v) = json(&["verify", &domain, DEMOS, "--format", "json"]);
    assert_eq!(code, 1);
    let flagged: Vec<String> = stats(&v).into_iter().filter(|b| b.2 > 0).map(|b| b.0).collect();
    assert!(!flagged.contains(&"place-in-slider".to_string()), "the culprit itself never fails a check: {flagged:?}");
    assert!(flagged.len() >= 2, "several innocent behaviors fail: {flagged:?}");
    let blame = blamed(&v);
    let top = blame.iter().max_by(|a, b| a.1.total_cmp(&b.1)).expect("some blame");
    assert_eq!(top.0, "place-in-slider", "{blame:?}");
    let culprits: Vec<&str> = blame.iter().filter(|b| b.2).map(|b| b.0.as_str()).collect();
    assert_eq!(culprits, ["place-in-slider"], "{blame:?}");
    // Each finding names the segments between and the placing as a keeper.
    for f in v["findings"].as_array().expect("findings") {
        let c = &f["culprits"][0];
        assert_eq!((c["behavior"].as_str(), c["role"].as_str()), (Some("place-in-slider"), Some("keeper")), "{f}");
        assert!(c["why"].as_str().unwrap_or("").contains("missing delete"), "{c}");
        let between = f["between"].as_array().expect("between");
        assert!(between.iter().all(|s| s.as_u64() < f["segment"].as_u64()), "{f}");
    }
    assert!(v["demo_scores"].as_array().expect("scores").iter().all(|d| d["outlier"] == false), "no demo is blamed for a domain error: {}", v["demo_scores"]);
    // The human table marks it, and each finding names it.
    let r = bladec(&["verify", &domain, DEMOS]);
    assert!(r.stdout.lines().any(|l| l.starts_with("place-in-slider") && l.ends_with("likely cause")), "{}", r.stdout);
    assert!(r.stdout.contains("likely cause: segment"), "{}", r.stdout);
}

#[test]
fn a_corrupted_demo_is_reported_as_an_outlier_not_as_broken_behaviors() {
    // One demo recorded wrongly: its annotations repeat a lift of a block
    // already in the hand (a gripper slip relabelled), so the checks after
    // it cascade. The domain is right; every other demo verifies clean.
    let dir = scratch_dir("blame-outlier");
    let mut files: Vec<PathBuf> = std::fs::read_dir(repo_root().join(DEMOS)).expect("demos").filter_map(|e| e.ok().map(|e| e.path())).collect();
    files.sort();
    let mut corrupted = None;
    for f in &files {
        let mut v: Value = serde_json::from_str(&std::fs::read_to_string(f).expect("readable")).expect("JSON");
        let segs = v["segments"].as_array_mut().expect("segments");
        if corrupted.is_none() {
            if let Some(i) = segs.iter().position(|s| s["behavior"] == "lift-block-table") {
                let again = segs[i].clone();
                segs.insert(i + 1, again);
                let n = segs.len();
                // Frames are re-laid so the copy fits: segment k covers 10k..10k+9.
                for (k, s) in segs.iter_mut().enumerate() {
                    s["start"] = (10 * k).into();
                    s["end"] = (10 * k + 9).into();
                    s.as_object_mut().expect("segment").remove("primitives");
                }
                v["frames"] = (10 * n).into();
                v.as_object_mut().expect("demo").remove("primitives");
                corrupted = Some(v["id"].as_str().unwrap_or("").to_string());
            }
        }
        write(&dir, &f.file_name().expect("name").to_string_lossy(), &v.to_string());
    }
    let corrupted = corrupted.expect("a demo lifts a block from the table");
    let (_, v) = json(&["verify", DOMAIN, &dir.display().to_string(), "--format", "json"]);
    let scores = v["demo_scores"].as_array().expect("scores");
    let outliers: Vec<&str> = scores.iter().filter(|d| d["outlier"] == true).map(|d| d["demo"].as_str().unwrap_or("")).collect();
    assert_eq!(outliers, [corrupted.as_str()], "{scores:?}");
    assert!(scores[0]["score"].as_f64().unwrap_or(0.0) > 0.0);
    assert!(blamed(&v).iter().all(|b| !b.2), "no behavior is a culprit: {:?}", blamed(&v));
    let r = bladec(&["verify", DOMAIN, &dir.display().to_string()]);
    assert!(r.stdout.contains(&format!("Demo {corrupted} looks corrupted")), "{}", r.stdout);
}
