//! Runs one episode of a domain and problem in the symbolic environment
//! and prints its trace as JSON:
//! `cargo run -p bladec-runtime --example symbolic_episode -- DOMAIN PROBLEM [TRUE-ATOM ...]`.

use bladec_runtime::testing::Faults;
use bladec_runtime::testing::{run_episode, EvalConfig};
use bladec_runtime::ExecutorConfig;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (Some(d), Some(p)) = (args.first(), args.get(1)) else {
        return Err("usage: symbolic_episode DOMAIN PROBLEM [EXTRA-TRUE-ATOM ...]".into());
    };
    let vocab = bladec_runtime::Vocabulary::load(&std::fs::read_to_string(d)?, &std::fs::read_to_string(p)?)?;
    let mut truth: bladec_runtime::AtomSet = vocab.initial_atoms();
    for t in &args[2..] {
        truth.insert(vocab.parse_atom(t)?);
    }
    let config = EvalConfig { episodes: 1, seed: 0, faults: Faults::NONE, executor: ExecutorConfig::default(), truth: Some(truth), events: vec![] };
    let e = run_episode(&std::sync::Arc::new(vocab), &config, 0)?;
    println!("{}", serde_json::to_string_pretty(&e.report.trace)?);
    println!("success: {}", e.success);
    Ok(())
}
