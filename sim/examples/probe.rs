//! Physics probe for scene tuning: drives the gripper to the drawer's
//! handle gap, pulls, and prints the joint (`cargo run --example probe`).
use bladec_sim::world::World;
use bladec_sim::SceneSpec;
use std::path::Path;

fn main() -> Result<(), String> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../domains/calvin");
    let scene = SceneSpec::load(&dir.join("scene.toml")).map_err(|e| e.to_string())?;
    let mut w = World::new(scene.clone());
    if std::env::args().nth(1).is_some() {
        let d = std::fs::read_to_string(dir.join("domain.bpddl")).map_err(|e| e.to_string())?;
        let p = std::fs::read_to_string(dir.join("problems/task2.bpddl")).map_err(|e| e.to_string())?;
        let vocab = bladec_runtime::Vocabulary::load(&d, &p).map_err(|e| e.to_string())?;
        let g = bladec_sim::truth::Grounding::new(&scene, &vocab)?;
        bladec_sim::sampler::realise(&mut w, &vocab, &g, &bladec_sim::sampler::init_atoms(&vocab), 0)?;
    }
    w.settle(10);
    let d = w.spec.body_index("drawer").ok_or("no drawer")?;
    println!("drawer q={:?} pos={:?}", w.joint(d), w.position(d));
    let go = |w: &mut World, to: [f32; 3], width: f32| {
        for _ in 0..300 {
            let p = w.gripper.position;
            let dd = [to[0] - p.x, to[1] - p.y, to[2] - p.z];
            if (dd[0] * dd[0] + dd[1] * dd[1] + dd[2] * dd[2]).sqrt() < 1e-3 {
                break;
            }
            w.command(&[dd[0], dd[1], dd[2], 0.0, width]);
        }
    };
    go(&mut w, [0.0, -0.3125, 0.25], 0.0);
    go(&mut w, [0.0, -0.3125, -0.09], 0.0);
    println!("at gap: q={:?} g={:?} enabled={:?}", w.joint(d), w.gripper.position, w.physics.colliders.get(w.gripper.collider).map(|c| c.is_enabled()));
    for k in 0..40 {
        let p = w.gripper.position;
        w.command(&[0.0, -0.006, 0.0, 0.0, 0.0]);
        if k % 5 == 0 {
            println!("g.y={:.3} q={:?} dpos={:?}", p.y, w.joint(d), w.position(d));
        }
    }
    Ok(())
}
