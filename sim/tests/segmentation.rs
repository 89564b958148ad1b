//! Generated demos of every shipped scene (`domains/*/scene.toml`)
//! segment back into the primitives that produced them (issue 7): each demo's proprioception stream, read as `bladec segment`
//! reads the CSV, is segmented with the default thresholds and scored
//! against the demo's true primitive stream; the rough (jittered) segment
//! windows, re-segmented by body over that segmentation, land on the
//! segments' true primitive runs. The default thresholds also hold when
//! the width readings are noisier than the simulator's.

use bladec_demo::agreement::{compare, Agreement, SegmentBoundaries};
use bladec_demo::proprio::{parse_csv, ProprioRow};
use bladec_demo::resegment::resegment;
use bladec_demo::segment::{segment, Thresholds};
use bladec_demo::{parse_demo, DomainIndex};
use bladec_runtime::Vocabulary;
use bladec_sim::demos::{generate, DemoOptions};
use bladec_sim::SceneSpec;
use std::path::{Path, PathBuf};

/// Every shipped scene: `domains/*/scene.toml` with its domain and task
/// problems (their true initial states, where `truth/` has them).
fn scenes() -> Vec<(SceneSpec, Vec<Vocabulary>)> {
    let root = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../domains"));
    let mut dirs: Vec<PathBuf> =
        std::fs::read_dir(root).expect("domains/").filter_map(|e| e.ok()).map(|e| e.path()).filter(|d| d.join("scene.toml").is_file()).collect();
    dirs.sort();
    dirs.iter()
        .map(|dir| {
            let scene = SceneSpec::load(&dir.join("scene.toml")).expect("scene loads");
            let d = std::fs::read_to_string(dir.join("domain.bpddl")).expect("domain");
            let mut problems: Vec<PathBuf> = std::fs::read_dir(dir.join("problems"))
                .expect("problems/")
                .filter_map(|e| e.ok())
                .map(|e| e.path())
                .filter(|p| p.file_name().is_some_and(|n| n.to_string_lossy().starts_with("task")))
                .collect();
            problems.sort();
            // A problem whose :init is partial has its true state in truth/taskN.bpddl.
            let full = |p: &PathBuf| p.file_name().map(|n| dir.join("truth").join(n)).filter(|t| t.is_file()).unwrap_or_else(|| p.clone());
            let vocabs =
                problems.iter().map(|p| bladec_runtime::Vocabulary::load(&d, &std::fs::read_to_string(full(p)).expect("problem")).expect("checks")).collect();
            (scene, vocabs)
        })
        .collect()
}

#[test]
fn simulator_demos_segment_back_into_their_primitives() {
    let all = scenes();
    assert!(all.iter().any(|(s, _)| s.name == "calvin"), "the CALVIN scene is shipped");
    for (scene, vocabs) in &all {
        check_scene(scene, vocabs);
    }
}

fn check_scene(scene: &SceneSpec, vocabs: &[Vocabulary]) {
    let domain = &vocabs[0].domain;
    let ix = DomainIndex::new(domain, None);
    let mut total = Agreement::default();
    let mut noisy_total = Agreement::default();
    let mut rng = bladec_planner::rng::SplitMix64::new(17);
    let (mut reseg, mut unmatched) = (SegmentBoundaries::default(), 0);
    let mut behaviors = std::collections::BTreeSet::new();
    for i in 0..16 {
        let d = generate(scene, vocabs, 3, i, &DemoOptions::default()).expect("demo");
        let json = serde_json::to_string(&d.trace).expect("serializes");
        let trace = parse_demo(&json).expect("the trace parses as a demo");
        let rows = parse_csv(&d.proprio_csv()).expect("the stream parses");
        let got = segment(&rows, &Thresholds::default()).expect("segments");
        let c = compare(&trace.primitives, &got);
        if c.agreement.edit_distance > 0 {
            let show = |p: &[bladec_demo::PrimitiveCall]| p.iter().map(|p| format!("{}@{}-{}", p.text(), p.start, p.end)).collect::<Vec<_>>().join(" ");
            eprintln!("{}:\n  true {}\n  got  {}", trace.id, show(&trace.primitives), show(&got));
        }
        total.add(&c.agreement);
        // A worse sensor: +-1.5 mm of uniform noise on every width reading.
        let noisy: Vec<ProprioRow> = rows
            .iter()
            .map(|r| ProprioRow { gripper_width: r.gripper_width + 0.003 * ((rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64 - 0.5), ..r.clone() })
            .collect();
        noisy_total.add(&compare(&trace.primitives, &segment(&noisy, &Thresholds::default()).expect("segments")).agreement);
        let r = resegment(&ix, &trace, &got).expect("re-segments");
        behaviors.extend(r.demo.segments.iter().map(|seg| seg.behavior.clone()));
        reseg.add(&r.demo.segments, &trace.segments);
        unmatched += r.unmatched.len();
    }
    let name = &scene.name;
    eprintln!("{name}: {}", total.to_json());
    eprintln!(
        "{name}: re-segmentation: {} segments, {} exact, {} unmatched, {} frames off in all; behaviors {behaviors:?}",
        reseg.segments, reseg.exact, unmatched, reseg.error_sum
    );
    assert!(2 * behaviors.len() >= domain.actions.len().min(16), "{name}: too few behaviors covered: {behaviors:?}");
    assert!(total.reference >= 60, "{name}: {}", total.reference);
    assert!(total.name_agreement() > 0.95, "{name}: name agreement {}", total.name_agreement());
    assert!(total.argument_agreement() > 0.95, "{name}: argument agreement {}", total.argument_agreement());
    assert!(total.mean_boundary_error() < 1.0, "{name}: boundary error {}", total.mean_boundary_error());
    assert!(reseg.exact as f64 > 0.95 * reseg.segments as f64, "{name}: {} of {} re-segmented exactly", reseg.exact, reseg.segments);
    eprintln!("{name}: with noise: {}", noisy_total.to_json());
    assert!(noisy_total.name_agreement() > 0.95, "{name}: name agreement with noise {}", noisy_total.name_agreement());
    assert!(noisy_total.argument_agreement() > 0.95, "{name}: argument agreement with noise {}", noisy_total.argument_agreement());
}
