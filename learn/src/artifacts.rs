//! Writing an `artifacts.toml` (the runtime's manifest, docs/runtime.md)
//! that binds each trained classifier: its TorchScript file, the cloud
//! fields it reads, its shapes, threshold and scope. Predicates without a
//! classifier are left out, so the runtime reads them from its sensors.

use crate::classifier::input_fields;
use bladec_demo::observations::{CLOUD_FIELD, FEATURE_CHANNELS, START_CLOUD_FIELD};
use std::fmt::Write;

/// One bound classifier.
#[derive(Clone, Debug, PartialEq)]
pub struct BoundClassifier {
    pub predicate: String,
    pub arity: usize,
    /// Relative to the manifest.
    pub model: String,
    pub threshold: f32,
    /// Per argument, alternatives of tags (see `classifier`).
    pub scope: Vec<Vec<Vec<String>>>,
    pub distinct: bool,
}

/// A TOML basic string.
pub fn toml_str(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if (c as u32) < 0x20 || c == '\u{7f}' => {
                let _ = write!(out, "\\u{:04X}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// The manifest text: `domain` (relative to the manifest), the cloud
/// fields of `points` points, and one `[[predicate]]` per classifier.
pub fn manifest(header: &str, domain: &str, points: usize, classifiers: &[BoundClassifier]) -> String {
    let mut s = String::new();
    for line in header.lines() {
        let _ = writeln!(s, "# {line}");
    }
    let _ = writeln!(s, "version = 1\ndomain = {}\n\n[fields]", toml_str(domain));
    let arity = classifiers.iter().map(|c| c.arity).max().unwrap_or(0);
    for prefix in [CLOUD_FIELD, START_CLOUD_FIELD] {
        for k in 0..arity {
            let _ = writeln!(s, "{} = {{ shape = [{points}, {FEATURE_CHANNELS}] }}", toml_str(&format!("{prefix}{{{k}}}")));
        }
    }
    for c in classifiers {
        let inputs: Vec<String> = input_fields(c.arity).iter().map(|f| toml_str(f)).collect();
        let list = |items: Vec<String>| format!("[{}]", items.join(", "));
        let scope: Vec<String> = c.scope.iter().map(|arg| list(arg.iter().map(|kind| list(kind.iter().map(|t| toml_str(t)).collect())).collect())).collect();
        let _ = writeln!(
            s,
            "\n[[predicate]]\nname = {}\nsource = \"model\"\nmodel = {}\ninputs = [{}]\ninput_shape = [{}]\noutput_shape = [1]\nthreshold = {}\nscope = [{}]{}",
            toml_str(&c.predicate),
            toml_str(&c.model),
            inputs.join(", "),
            2 * c.arity * points * FEATURE_CHANNELS,
            c.threshold,
            scope.join(", "),
            if c.distinct { "\ndistinct = true" } else { "" }
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strings_are_escaped() {
        assert_eq!(toml_str("a\"b\\c\n"), "\"a\\\"b\\\\c\\u000A\"");
    }

    #[test]
    fn the_manifest_declares_the_fields_its_classifiers_read() {
        let c = BoundClassifier {
            predicate: "is-on".into(),
            arity: 2,
            model: "models/is-on.pt".into(),
            threshold: 0.5,
            scope: vec![vec![vec!["is-block".into()], vec!["is-slab".into(), "is-red".into()]], vec![]],
            distinct: true,
        };
        let m = manifest("made by a test", "domain.bpddl", 4, &[c]);
        let v: toml::Value = toml::from_str(&m).expect("TOML");
        assert_eq!(v["domain"].as_str(), Some("domain.bpddl"));
        assert_eq!(v["fields"]["cloud-start/{1}"]["shape"].as_array().map(|a| a.len()), Some(2));
        let p = &v["predicate"][0];
        assert_eq!(p["input_shape"][0].as_integer(), Some(2 * 2 * 4 * 7));
        assert_eq!(p["inputs"].as_array().map(|a| a.len()), Some(4));
        assert_eq!(p["scope"][0][1][1].as_str(), Some("is-red"));
        assert_eq!(p["scope"][1].as_array().map(|a| a.len()), Some(0));
        assert_eq!(p["distinct"].as_bool(), Some(true));
        assert!(m.starts_with("# made by a test\nversion = 1\n"));
    }
}
