//! Regenerates the tiny TorchScript test models of
//! `runtime/tests/data/make-tea/models/` with `tch` (no Python needed) and
//! their expected outputs (`expected.json`):
//! `cargo run -p bladec-runtime --features torch --example make_models`.
//!
//! - `atom_classifier.pt`: input `[B, 2]` = (value, observable) of each
//!   atom's feature; output `[B, 1]` = `value * observable + 0.5 * (1 -
//!   observable)`, the probability that the atom holds (0.5: unknown).
//! - `done_policy.pt`: input `[1, 1]` = the frame index; output `[1, 1]` =
//!   `sigmoid(0 * frame + 8)`, a policy that finishes its behavior in one
//!   step (a symbolic policy: `command_size = 0`).

#[cfg(feature = "torch")]
fn main() -> Result<(), Box<dyn std::error::Error>> {
    use tch::{CModule, Kind, Tensor};
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/make-tea/models");
    std::fs::create_dir_all(&dir)?;
    let example = Tensor::from_slice(&[1.0f32, 1.0]).reshape([1, 2]);
    let classifier = CModule::create_by_tracing("AtomClassifier", "forward", &[example], &mut |xs: &[Tensor]| {
        let value = xs[0].select(1, 0);
        let observable = xs[0].select(1, 1);
        let known: Tensor = &value * &observable;
        let unknown: Tensor = (observable.ones_like() - &observable) * 0.5;
        vec![(known + unknown).reshape([-1, 1])]
    })?;
    classifier.save(dir.join("atom_classifier.pt"))?;
    let frame = Tensor::from_slice(&[3.0f32]).reshape([1, 1]);
    let policy = CModule::create_by_tracing("DonePolicy", "forward", &[frame], &mut |xs: &[Tensor]| {
        let logit: Tensor = &xs[0] * 0.0 + 8.0;
        vec![logit.sigmoid()]
    })?;
    policy.save(dir.join("done_policy.pt"))?;

    // Expected outputs, from the saved files reloaded.
    let run = |file: &str, input: &[f32], shape: &[i64]| -> Result<Vec<f32>, Box<dyn std::error::Error>> {
        let m = CModule::load(dir.join(file))?;
        let y = m.forward_ts(&[Tensor::from_slice(input).reshape(shape)])?.to_kind(Kind::Float).flatten(0, -1);
        Ok(Vec::<f32>::try_from(&y)?)
    };
    let mut cases = Vec::new();
    for input in [[1.0f32, 1.0], [0.0, 1.0], [0.5, 0.0], [1.0, 0.0]] {
        cases.push(serde_json::json!({"model": "atom_classifier.pt", "input": input, "shape": [1, 2], "output": run("atom_classifier.pt", &input, &[1, 2])?}));
    }
    // A batch of three atoms in one forward pass.
    let batch = [1.0f32, 1.0, 0.0, 1.0, 0.5, 0.0];
    cases.push(serde_json::json!({"model": "atom_classifier.pt", "input": batch, "shape": [3, 2], "output": run("atom_classifier.pt", &batch, &[3, 2])?}));
    for input in [[0.0f32], [17.0]] {
        cases.push(serde_json::json!({"model": "done_policy.pt", "input": input, "shape": [1, 1], "output": run("done_policy.pt", &input, &[1, 1])?}));
    }
    std::fs::write(dir.join("expected.json"), serde_json::to_string_pretty(&cases)? + "\n")?;
    println!("wrote {}", dir.display());
    Ok(())
}

#[cfg(not(feature = "torch"))]
fn main() {
    eprintln!("make_models needs the `torch` feature: cargo run -p bladec-runtime --features torch --example make_models");
    std::process::exit(2);
}
