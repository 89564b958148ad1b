//! The paper's examples on the shipped CALVIN domain: a hand-worked
//! annotation of a 4-segment demo, checked frame by frame, and the
//! `lift-block-table` re-segmentation.

use super::annotate::{annotate_demo, Mode};
use super::format::{parse_demo, PrimitiveCall};
use super::resegment::resegment;
use super::verify::{verify_demo, Options};
use super::world::DomainIndex;
use bladec_compiler::ir::Domain;
use bladec_compiler::{check, FileId, Input};
use std::collections::BTreeMap;

fn calvin() -> Domain {
    let text = include_str!("../../domains/calvin/domain.bpddl");
    let a = check(Input { file: FileId(1), text }, &[]);
    assert_eq!(a.error_count(), 0, "{:?}", a.diagnostics);
    a.domain.expect("the shipped domain lowers")
}

const FOUR: &str = r#"{"id": "four", "frames": 40,
  "objects": {"table": "item", "drawer": "item", "red-block": "item"},
  "segments": [
    {"behavior": "open-drawer", "args": ["drawer"], "start": 0, "end": 9, "language": "open the drawer"},
    {"behavior": "lift-block-table", "args": ["red-block", "table"], "start": 10, "end": 19},
    {"behavior": "place-in-drawer", "args": ["red-block", "drawer"], "start": 20, "end": 29},
    {"behavior": "close-drawer", "args": ["drawer"], "start": 30, "end": 39}]}"#;

/// Per atom, one character per frame: `T`, `F`, or `.` for no label.
fn frames(domain: &Domain, demo: &str, mode: Mode) -> BTreeMap<String, String> {
    let ix = DomainIndex::new(domain, None);
    let demo = parse_demo(demo).expect("valid demo");
    let ann = annotate_demo(&ix, &demo, mode).expect("annotates");
    let mut out: BTreeMap<String, Vec<u8>> = BTreeMap::new();
    for l in &ann.labels {
        let row = out.entry(l.atom.clone()).or_insert_with(|| vec![b'.'; demo.frames as usize]);
        for f in l.start..=l.end {
            assert_eq!(row[f as usize], b'.', "two labels on {} at frame {f}", l.atom);
            row[f as usize] = if l.value { b'T' } else { b'F' };
        }
    }
    assert!(ann.conflicts.is_empty(), "{:?}", ann.conflicts);
    out.into_iter().map(|(k, v)| (k, String::from_utf8(v).unwrap_or_default())).collect()
}

#[test]
fn hand_worked_annotation_of_a_four_segment_calvin_demo() {
    let d = calvin();
    let got = frames(&d, FOUR, Mode::Propagate);
    // Worked out by hand from the domain (frames 0..39; segments at 0-9,
    // 10-19, 20-29, 30-39). At each start: preconditions, and negated
    // effects; from each end: effects, carried up to the start of the next
    // behavior that alters the atom, or to frame 39. `not (exists (?o)
    // (lifted ?o))` labels every object not lifted; lift-block-table's
    // `forall (?s) (not (is-blocking ?block ?s))` labels all three
    // `is-blocking` atoms true at its start and false from its end. The
    // drawer's conditional effects on `is-visible` only fire for
    // close-drawer, whose condition `(is-in red-block drawer)` is known
    // from place-in-drawer.
    let want: BTreeMap<String, String> = [
        ("(is-block red-block)", "..........T.........T..................."),
        ("(is-blocking red-block drawer)", "..........T........FFFFFFFFFFFFFFFFFFFFF"),
        ("(is-blocking red-block red-block)", "..........T........FFFFFFFFFFFFFFFFFFFFF"),
        ("(is-blocking red-block table)", "..........T........FFFFFFFFFFFFFFFFFFFFF"),
        ("(is-close drawer)", "T........FFFFFFFFFFFFFFFFFFFFFF........T"),
        ("(is-drawer drawer)", "T...................T.........T........."),
        ("(is-in red-block drawer)", "....................F........TTTTTTTTTTT"),
        ("(is-on red-block table)", "..........T........FFFFFFFFFFFFFFFFFFFFF"),
        ("(is-open drawer)", "F........TTTTTTTTTTTTTTTTTTTTTT........F"),
        ("(is-table table)", "..........T............................."),
        ("(is-visible red-block)", "..........T...................T........F"),
        ("(lifted drawer)", "F.........F...................F........."),
        ("(lifted red-block)", "F.........F........TT........FFFFFFFFFFF"),
        ("(lifted table)", "F.........F...................F........."),
    ]
    .into_iter()
    .map(|(a, f)| (a.to_string(), f.to_string()))
    .collect();
    for (atom, row) in &want {
        assert_eq!(got.get(atom), Some(row), "frames of {atom}");
    }
    assert_eq!(got.len(), want.len(), "extra atoms: {:?}", got.keys().filter(|k| !want.contains_key(*k)).collect::<Vec<_>>());
}

#[test]
fn first_last_only_labels_just_the_segment_ends() {
    let d = calvin();
    let got = frames(&d, FOUR, Mode::FirstLastOnly);
    assert_eq!(got["(is-open drawer)"], "F........T..........T.........T........F");
    assert_eq!(got["(lifted red-block)"], "F.........F........TT........FF.........");
    assert_eq!(got["(is-in red-block drawer)"], "....................F........T..........");
}

#[test]
fn the_four_segment_demo_verifies() {
    let d = calvin();
    let ix = DomainIndex::new(&d, None);
    let r = verify_demo(&ix, &parse_demo(FOUR).expect("valid"), &Options::default()).expect("verifies");
    assert!(r.findings.is_empty(), "{:?}", r.findings);
    assert_eq!(r.occurrences.len(), 4);
}

#[test]
fn labels_that_disagree_on_a_frame_are_conflicts_and_left_out() {
    // Turning the lightbulb on twice: at frame 5 the carried `is-turned-off`
    // = false from segment 0 meets segment 1's precondition (true), and the
    // carried `is-turned-on` = true meets the negation of segment 1's effect.
    let d = calvin();
    let ix = DomainIndex::new(&d, None);
    let demo = parse_demo(
        r#"{"id": "twice", "frames": 10, "objects": {"lightbulb": "item"}, "segments": [
        {"behavior": "turn-on-lightbulb", "args": ["lightbulb"], "start": 0, "end": 4},
        {"behavior": "turn-on-lightbulb", "args": ["lightbulb"], "start": 5, "end": 9}]}"#,
    )
    .expect("valid");
    let ann = annotate_demo(&ix, &demo, Mode::Propagate).expect("annotates");
    let conflicts: Vec<(String, u32, u32, Vec<u32>)> = ann.conflicts.iter().map(|c| (c.atom.clone(), c.start, c.end, c.segments.clone())).collect();
    assert_eq!(conflicts, [("(is-turned-off lightbulb)".to_string(), 5, 5, vec![0, 1]), ("(is-turned-on lightbulb)".to_string(), 5, 5, vec![0, 1])]);
    let off: Vec<(bool, u32, u32)> = ann.labels.iter().filter(|l| l.atom == "(is-turned-off lightbulb)").map(|l| (l.value, l.start, l.end)).collect();
    assert_eq!(off, [(true, 0, 0), (false, 4, 4), (false, 9, 9)]);
    // Algorithm 1 flags the second occurrence.
    let r = verify_demo(&ix, &demo, &Options::default()).expect("verifies");
    let f: Vec<(u32, &str, u32)> = r.findings.iter().map(|f| (f.segment, f.literal.as_str(), f.set_by_segment.unwrap_or(99))).collect();
    assert_eq!(f, [(1, "(is-turned-off lightbulb)", 0)]);
}

fn prim(name: &str, args: &[&str], start: u32, end: u32) -> PrimitiveCall {
    PrimitiveCall { name: name.into(), args: args.iter().map(|s| s.to_string()).collect(), start, end }
}

#[test]
fn lift_block_table_is_resegmented_onto_grasp_and_move() {
    // The paper: the annotation "lift-block-table" covers move-to, grasp,
    // move, place; its body (grasp ?block ?table) (move ?block) picks out
    // the middle two, and the place goes to the next behavior.
    let d = calvin();
    let ix = DomainIndex::new(&d, None);
    let demo = parse_demo(
        r#"{"id": "lift", "frames": 41, "segments": [
        {"behavior": "lift-block-table", "args": ["red-block", "table"], "start": 0, "end": 35, "language": "lift the red block from the table"},
        {"behavior": "place-on-table", "args": ["red-block", "table"], "start": 28, "end": 40, "language": "place the block on the table"}]}"#,
    )
    .expect("valid");
    let stream = vec![
        prim("move-to", &["red-block"], 0, 9),
        prim("grasp", &["red-block", "table"], 10, 14),
        prim("move", &["red-block"], 15, 30),
        prim("place", &["red-block", "table"], 31, 35),
        prim("move-to", &[], 36, 40),
    ];
    let r = resegment(&ix, &demo, &stream).expect("resegments");
    assert!(r.unmatched.is_empty(), "{:?}", r.unmatched);
    let segs: Vec<(u32, u32, usize)> = r.demo.segments.iter().map(|s| (s.start, s.end, s.primitives.as_ref().map_or(0, Vec::len))).collect();
    assert_eq!(segs, [(10, 30, 2), (31, 35, 1)]);
    assert_eq!(r.demo.segments[0].primitives.as_deref(), Some(&stream[1..3]));
    // The result verifies, primitives included.
    let v = verify_demo(&ix, &r.demo, &Options::default()).expect("verifies");
    assert!(v.findings.is_empty(), "{:?}", v.findings);
}

#[test]
fn resegmentation_unifies_arguments_and_reports_what_it_cannot_place() {
    let d = calvin();
    let ix = DomainIndex::new(&d, None);
    let demo = parse_demo(
        r#"{"id": "two", "frames": 30, "segments": [
        {"behavior": "lift-block-table", "args": ["blue-block", "table"], "start": 0, "end": 29},
        {"behavior": "open-drawer", "args": ["drawer"], "start": 0, "end": 29}]}"#,
    )
    .expect("valid");
    // Only the second grasp is of the blue block; no push of the drawer exists.
    let stream = vec![
        prim("grasp", &["red-block", "table"], 0, 4),
        prim("move", &["red-block"], 5, 9),
        prim("place", &["red-block", "table"], 10, 14),
        prim("grasp", &["blue-block"], 15, 19),
        prim("move", &[], 20, 29),
    ];
    let r = resegment(&ix, &demo, &stream).expect("resegments");
    assert_eq!((r.demo.segments[0].start, r.demo.segments[0].end), (15, 29));
    assert_eq!(r.unmatched.len(), 1);
    assert_eq!(r.unmatched[0].segment, 1);
    assert!(r.unmatched[0].reason.contains("(then (close) (push drawer) (open))"), "{}", r.unmatched[0].reason);
}
