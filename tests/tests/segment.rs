//! `bladec segment --reference`: a segmentation scored against the
//! primitives that really happened, on a hand-written stream (snapshot of
//! the report, exact JSON counts) and on simulator demos, which must
//! segment back into the primitives that produced them.

use bladec_tests::{bladec, repo_root, scratch_dir};
use serde_json::Value;

const STREAM: &str = "tests/data/segment/drawer.proprio.csv";
const REFERENCE: &str = "tests/data/segment/drawer.reference.json";

fn snapshot(name: &str, text: String) {
    insta::with_settings!({ snapshot_path => repo_root().join("tests/snapshots"), prepend_module_to_snapshot => false, omit_expression => true }, {
        insta::assert_snapshot!(name, text);
    });
}

#[test]
fn the_report_lists_what_disagrees() {
    let r = bladec(&["segment", STREAM, "--reference", REFERENCE]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    snapshot("segment_reference_human", r.stdout);
}

#[test]
fn the_json_report_counts_names_arguments_and_boundaries() {
    let r = bladec(&["segment", STREAM, "--reference", REFERENCE, "--format", "json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let v: Value = serde_json::from_str(&r.stdout).expect("JSON");
    let a = &v["agreement"];
    // Worked by hand: the five primitives are all found; the fingers
    // brushed the block in the drawer for more rows than the drawer, so
    // push and the move-to before it name the block (0 of 3 arguments);
    // the reference lets the opening run one frame longer (2 boundaries of
    // 10 off by one frame).
    assert_eq!((a["reference"].as_u64(), a["segmented"].as_u64(), a["edit_distance"].as_u64()), (Some(5), Some(5), Some(0)));
    assert_eq!(a["name_agreement"].as_f64(), Some(1.0));
    assert_eq!((a["arguments"].as_u64(), a["arguments_agreeing"].as_u64()), (Some(3), Some(0)));
    assert_eq!((a["boundaries"].as_u64(), a["boundary_error_sum"].as_u64(), a["max_boundary_error"].as_u64()), (Some(10), Some(2), Some(1)));
    let ops: Vec<&str> = v["alignment"].as_array().expect("alignment").iter().map(|s| s["op"].as_str().unwrap_or("")).collect();
    assert_eq!(ops, ["match"; 5]);
    assert_eq!(v["alignment"][2]["segmented"]["primitive"], "(push red-block)");
    // Thresholds change the segmentation being scored: with 5-row stable
    // runs only the closed fingers' run (rows 6-12) is long enough, so the
    // segmentation is one push and four reference primitives are missing.
    let r = bladec(&["segment", STREAM, "--reference", REFERENCE, "--format", "json", "--min-rows", "5"]);
    let v: Value = serde_json::from_str(&r.stdout).expect("JSON");
    assert_eq!((v["agreement"]["segmented"].as_u64(), v["agreement"]["edit_distance"].as_u64()), (Some(1), Some(4)), "{}", v["agreement"]);
}

#[test]
fn a_reference_needs_primitives_and_a_stream() {
    let dir = scratch_dir("segment-reference");
    let bare = dir.join("bare.json");
    std::fs::write(&bare, r#"{"id": "bare", "frames": 18, "segments": [{"behavior": "close-drawer", "args": ["drawer"], "start": 0, "end": 17}]}"#)
        .expect("writable");
    let r = bladec(&["segment", STREAM, "--reference", bare.to_str().unwrap_or_default()]);
    assert_eq!(r.code, 1);
    assert!(r.stderr.contains("the reference demo `bare` has no primitives to compare with"), "{}", r.stderr);
    let r = bladec(&["segment", "--reference", REFERENCE]);
    assert_eq!(r.code, 2, "{}", r.stderr);
}

#[test]
fn simulator_demos_segment_back_into_their_primitives() {
    let dir = scratch_dir("segment-sim");
    let run = bladec(&["sim", "demos", "--n", "4", "--seed", "9", "--out-dir", dir.to_str().unwrap_or_default()]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let (mut longest, mut distance, mut args, mut agreeing) = (0, 0, 0, 0);
    for i in 0..4 {
        let stem = dir.join(format!("calvin-demo-{i:05}"));
        let stream = stem.with_extension("proprio.csv");
        let reference = stem.with_extension("json");
        let r = bladec(&["segment", stream.to_str().unwrap_or_default(), "--reference", reference.to_str().unwrap_or_default(), "--format", "json"]);
        assert_eq!(r.code, 0, "{}", r.stderr);
        let v: Value = serde_json::from_str(&r.stdout).expect("JSON");
        let a = &v["agreement"];
        let n = |k: &str| a[k].as_u64().unwrap_or(0);
        longest += n("longest");
        distance += n("edit_distance");
        args += n("arguments");
        agreeing += n("arguments_agreeing");
    }
    assert!(longest >= 20, "{longest}");
    let names = 1.0 - distance as f64 / longest as f64;
    assert!(names > 0.95, "name agreement {names}");
    assert!(agreeing as f64 > 0.95 * args as f64, "{agreeing} of {args} arguments");
}
