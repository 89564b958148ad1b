//! Artifact manifests at the command line: `bladec check artifacts.toml
//! [--domain D]` validates one against a domain without loading libtorch
//! (model files must exist; their contents are not opened), and
//! `--artifacts A.toml` (on `run` and `sim eval`, repeatable: the
//! manifests are merged) loads the bound classifiers and policies. A build without the `torch` feature validates
//! the manifest and then says how to get a build that runs it.

use super::{EXIT_ERRORS, EXIT_OK, EXIT_USAGE};
use crate::{Format, Io};
use bladec_runtime::manifest::{Binding, Manifest, ManifestError};
use bladec_runtime::{Perception, Policies, Vocabulary};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

fn print_error(e: &ManifestError, format: Format, io: &mut Io) {
    match format {
        Format::Json => {
            let d = serde_json::json!({"diagnostics": [{
                "file": e.file.display().to_string(), "line": e.line, "column": e.column,
                "severity": "error", "message": e.message, "help": e.help,
            }]});
            let _ = writeln!(io.out, "{d}");
        }
        Format::Human => {
            let _ = writeln!(io.err, "error: {e}");
        }
    }
}

/// The domain a manifest is checked against: `--domain`, else its own `domain` key.
fn domain_of(path: &Path, domain: Option<&Path>, format: Format, io: &mut Io) -> Result<PathBuf, u8> {
    if let Some(d) = domain {
        return Ok(d.to_path_buf());
    }
    match Manifest::declared_domain(path) {
        Ok(Some(d)) => Ok(d),
        Ok(None) => {
            let _ = writeln!(io.err, "error: {} names no domain (no `domain = \"...\"` key)", path.display());
            let _ = writeln!(io.err, "help: give the domain: `bladec check {} --domain DOMAIN.bpddl`", path.display());
            Err(EXIT_USAGE)
        }
        Err(e) => {
            print_error(&e, format, io);
            Err(EXIT_ERRORS)
        }
    }
}

/// `bladec check artifacts.toml [--domain D]`: exit 0 valid, 1 invalid, 2 usage or IO.
pub fn check(path: &Path, domain: Option<&Path>, format: Format, io: &mut Io) -> u8 {
    let domain = match domain_of(path, domain, format, io) {
        Ok(d) => d,
        Err(code) => return code,
    };
    let src = match std::fs::read_to_string(&domain) {
        Ok(s) => s,
        Err(e) => {
            let _ = writeln!(io.err, "error: cannot read the domain {}: {e}", domain.display());
            return EXIT_USAGE;
        }
    };
    let vocab = match bladec_learn::domain::vocabulary(&src) {
        Ok(v) => v,
        Err(e) => {
            let _ = writeln!(io.err, "error: {}: {e}", domain.display());
            return EXIT_ERRORS;
        }
    };
    let m = match Manifest::load(path, &vocab) {
        Ok(m) => m,
        Err(e) => {
            print_error(&e, format, io);
            return EXIT_ERRORS;
        }
    };
    let count = |f: fn(&Binding) -> bool| m.predicates.values().filter(|b| f(b)).count();
    let fluent = bladec_planner::ground::changed_predicates(&vocab.domain);
    let unbound: Vec<String> = (0..vocab.domain.predicates.len())
        .filter(|&i| fluent[i])
        .map(|i| vocab.predicate_name(bladec_compiler::ir::PredId(i as u32)))
        .filter(|p| !m.predicates.contains_key(p))
        .collect();
    match format {
        Format::Json => {
            let _ = writeln!(io.out, "{}", serde_json::json!({"diagnostics": []}));
        }
        Format::Human => {
            let _ = writeln!(
                io.out,
                "{}: valid for domain `{}`: {} classifier(s), {} sensor, {} geometry, {} polic{}",
                path.display(),
                vocab.domain.name_of(vocab.domain.name),
                count(|b| matches!(b, Binding::Model(_))),
                count(|b| matches!(b, Binding::Sensor)),
                count(|b| matches!(b, Binding::Geometry)),
                m.behaviors.len(),
                if m.behaviors.len() == 1 { "y" } else { "ies" }
            );
            if !unbound.is_empty() {
                let _ = writeln!(io.out, "not bound (read from the sensors): {}", unbound.join(", "));
            }
        }
    }
    EXIT_OK
}

/// What `--artifacts` gives an episode.
pub struct Learned {
    pub perception: Box<dyn Perception>,
    /// Policy artifacts and the behaviors they drive (others stay scripted).
    pub policies: Option<(Box<dyn Policies>, BTreeSet<String>)>,
}

/// Validates the manifests (`--artifacts`, repeatable) for `vocab`, merges
/// them (`bladec_runtime::manifests`) and loads their models; `None` when
/// none is given.
pub fn load_any(paths: &[PathBuf], vocab: &Vocabulary, io: &mut Io) -> Result<Option<Learned>, u8> {
    if paths.is_empty() {
        return Ok(None);
    }
    let m = bladec_runtime::manifests::load(paths, vocab).map_err(|e| {
        print_error(&e, Format::Human, io);
        EXIT_ERRORS
    })?;
    with_models(m, vocab, io).map(Some)
}

#[cfg(feature = "torch")]
fn with_models(m: Manifest, vocab: &Vocabulary, io: &mut Io) -> Result<Learned, u8> {
    use bladec_runtime::bindings::{ManifestPerception, ManifestPolicies};
    use bladec_runtime::torch::TorchLoader;
    let fail = |e: bladec_runtime::RuntimeError, io: &mut Io| {
        let _ = writeln!(io.err, "error: {e}");
        EXIT_ERRORS
    };
    let bound: BTreeSet<String> = m.behaviors.keys().cloned().collect();
    let perception = ManifestPerception::new(m.clone(), vocab, &mut TorchLoader).map_err(|e| fail(e, io))?;
    let policies = if bound.is_empty() {
        None
    } else {
        let p = ManifestPolicies::new(m, &mut TorchLoader).map_err(|e| fail(e, io))?;
        Some((Box::new(p) as Box<dyn Policies>, bound))
    };
    Ok(Learned { perception: Box::new(perception), policies })
}

#[cfg(not(feature = "torch"))]
fn with_models(m: Manifest, _vocab: &Vocabulary, io: &mut Io) -> Result<Learned, u8> {
    let _ = writeln!(io.err, "error: {} is valid, but running its TorchScript models needs libtorch", m.path.display());
    let _ = writeln!(io.err, "help: {}", bladec_learn::NEEDS_TORCH);
    Err(EXIT_USAGE)
}
