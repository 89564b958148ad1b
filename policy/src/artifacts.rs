//! `artifacts.toml` for trained policies: the observation fields they read
//! and one `kind = "diffusion"` `[[behavior]]` per policy, in the format
//! `bladec_runtime::manifest` validates (docs/runtime.md); `train.rs`
//! writes it through `bladec_learn::files`, so a crash leaves no half
//! manifest.

use bladec_runtime::diffusion::DiffusionSpec;
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// One trained policy as the manifest binds it.
#[derive(Clone, Debug, PartialEq)]
pub struct PolicyEntry {
    pub behavior: String,
    /// The model file, relative to the manifest.
    pub model: String,
    /// Input field templates with their sizes.
    pub inputs: Vec<(String, usize)>,
    pub spec: DiffusionSpec,
    pub done_threshold: f32,
}

fn quoted(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

fn floats(v: &[f32]) -> String {
    let items: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
    format!("[{}]", items.join(", "))
}

/// The manifest text binding `entries` and nothing else. It binds no
/// predicate: fluent predicates a manifest leaves unbound are read from
/// the observation's own atoms (the simulator's ground truth), so the
/// policies run with ground-truth perception on their own, and a
/// classifier manifest given beside this one (`--artifacts` twice,
/// `bladec_runtime::manifests`) binds perception without a conflict.
pub fn manifest_text(header: &str, entries: &[PolicyEntry]) -> String {
    let mut fields: BTreeMap<&str, usize> = BTreeMap::new();
    for e in entries {
        for (f, n) in &e.inputs {
            fields.insert(f, *n);
        }
    }
    let mut s = String::new();
    for line in header.lines() {
        let _ = writeln!(s, "# {line}");
    }
    s.push_str("version = 1\n\n[fields]\n");
    for (f, n) in &fields {
        let _ = writeln!(s, "{} = {{ shape = [{n}] }}", quoted(f));
    }
    s.push_str("\n# No [[predicate]]: perception is the sensors' (ground truth) unless a classifier manifest is given beside this one.\n");
    for e in entries {
        let d = &e.spec;
        let obs: usize = e.inputs.iter().map(|(_, n)| n).sum();
        let inputs: Vec<String> = e.inputs.iter().map(|(f, _)| quoted(f)).collect();
        let _ = write!(
            s,
            "\n[[behavior]]\nname = {}\nmodel = {}\nkind = \"diffusion\"\ninputs = [{}]\nhistory = {}\nchunk = {}\nexecute = {}\ntrain_steps = {}\nsampling_steps = {}\nschedule = {}\nprediction = {}\ncommand_size = {}\naction_scale = {}\naction_offset = {}\ninput_shape = [{}]\noutput_shape = [{}, {}]\ndone_threshold = {:?}\n",
            quoted(&e.behavior),
            quoted(&e.model),
            inputs.join(", "),
            d.history,
            d.chunk,
            d.execute,
            d.train_steps,
            d.sampling_steps,
            quoted(d.schedule.name()),
            quoted(d.prediction.name()),
            d.command_size(),
            floats(&d.action_scale),
            floats(&d.action_offset),
            d.input_size(obs),
            d.chunk,
            d.command_size() + 1,
            e.done_threshold
        );
    }
    s
}
