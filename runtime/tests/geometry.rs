//! Scene geometry: blocking by swept regions, on/in by containment, free
//! placement, and the oracle deciding Make Tea's geometric predicates.

use bladec_runtime::geometry::{Relation, Scene, SceneOracle};
use bladec_runtime::{GeometryOracle, Observation, Tensor};
use std::collections::BTreeMap;

const SCENE: &str = r#"
[objects.left-door]
shape = { kind = "cuboid", half_extents = [0.2, 0.3, 0.01] }
position = [0.2, 0.3, 0.0]
sweep = { kind = "hinge", pivot = [0.0, 0.3, 0.0], axis = [0.0, 1.0, 0.0], angle = -1.5708 }

[objects.drawer]
shape = { kind = "cuboid", half_extents = [0.2, 0.1, 0.2] }
position = [-1.0, 0.1, 0.0]
sweep = { kind = "slide", offset = [0.0, 0.0, 0.35] }

[objects.teapot]
shape = { kind = "ball", radius = 0.05 }
position = [0.2, 0.3, 0.25]

[objects.stove]
shape = { kind = "cuboid", half_extents = [0.2, 0.02, 0.2] }
position = [1.5, 0.0, 0.5]

[objects.kettle]
shape = { kind = "cylinder", half_height = 0.1, radius = 0.08 }
position = [1.5, 0.12, 0.5]

[objects.teabag]
shape = { kind = "ball", radius = 0.02 }
position = [-1.0, 0.05, 0.0]
"#;

fn scene() -> Scene {
    toml::from_str(SCENE).expect("scene parses")
}

#[test]
fn blocking_is_intersection_with_the_swept_region() {
    let mut s = scene();
    assert!(s.blocks("teapot", "left-door"), "in the door's quarter circle");
    // Behind the door (negative z) the swing never reaches it.
    s.objects.get_mut("teapot").expect("teapot").position = [0.2, 0.3, -0.2];
    assert!(!s.blocks("teapot", "left-door"));
    // Beyond the door's reach.
    s.objects.get_mut("teapot").expect("teapot").position = [0.2, 0.3, 0.6];
    assert!(!s.blocks("teapot", "left-door"));
    // In front of the drawer, within its travel.
    s.objects.get_mut("teapot").expect("teapot").position = [-1.0, 0.1, 0.45];
    assert!(s.blocks("teapot", "drawer"));
    assert!(!s.blocks("teapot", "left-door"));
    assert!(!s.blocks("drawer", "drawer"));
}

#[test]
fn on_inside_and_free_placement() {
    let s = scene();
    assert!(s.on("kettle", "stove", 0.01));
    assert!(!s.on("stove", "kettle", 0.01));
    assert!(s.occupied("stove", 0.01));
    assert!(!s.occupied("drawer", 0.01), "the teabag is inside the drawer, not on it");
    assert!(s.inside("teabag", "drawer"));
    assert!(!s.inside("kettle", "drawer"));
    assert!(!s.placement_free("teapot", [1.5, 0.12, 0.5]), "the kettle is there");
    assert!(s.placement_free("teapot", [3.0, 0.05, 0.0]));
    // The kettle's near face is 1.42 m from the origin along x.
    assert!(s.reachable("kettle", [0.0, 0.12, 0.5], 1.45));
    assert!(!s.reachable("kettle", [0.0, 0.12, 0.5], 1.38));
}

#[test]
fn oracle_decides_geometric_predicates_from_observed_poses() {
    let d = std::fs::read_to_string("../domains/make-tea/domain.bpddl").expect("domain");
    let p = std::fs::read_to_string("../domains/make-tea/problems/task6.bpddl").expect("problem");
    let vocab = bladec_runtime::Vocabulary::load(&d, &p).expect("checks");
    let mut relations = BTreeMap::new();
    relations.insert("is-left-cabinet-door-blocked".to_string(), Relation::Blocks { obstacle: 0, mover: Some("left-door".into()), mover_arg: None });
    let mut oracle = SceneOracle::new(scene(), relations);
    let atom = vocab.parse_atom("(is-left-cabinet-door-blocked teapot)").expect("atom");
    let mut obs = Observation::default();
    assert_eq!(oracle.evaluate(&atom, &obs, &vocab), Some(true));
    // The perceived pose moves the teapot out of the way.
    obs.features.insert("pose teapot".into(), Tensor::vector(vec![0.9, 0.3, 0.25]));
    assert_eq!(oracle.evaluate(&atom, &obs, &vocab), Some(false));
    // Predicates without a relation are left to perception.
    let other = vocab.parse_atom("(is-right-cabinet-door-blocked teapot)").expect("atom");
    assert_eq!(oracle.evaluate(&other, &obs, &vocab), None);
}
