//! Several `artifacts.toml` files used as one: `--artifacts A --artifacts B`
//! on `run` and `sim eval`. Learned classifiers and learned policies are
//! trained by different commands into different folders, and a table of
//! the four settings (scripted or learned policies, ground truth or
//! learned perception) swaps them independently, so the runtime takes the
//! union of the manifests rather than asking for a hand-merged file.
//!
//! The union is strict: a predicate or behavior bound by two manifests is
//! an error naming both places (which one should win is the user's
//! choice, not the loader's), and a field both declare must have the
//! same size in each. Model paths are already resolved against their own
//! manifest's folder when each is loaded, so entries keep their files.

use crate::manifest::{Entry, Location, Manifest, ManifestError};
use crate::vocab::Vocabulary;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Loads and validates every manifest of `paths` against `vocab`, then merges them in order.
pub fn load(paths: &[PathBuf], vocab: &Vocabulary) -> Result<Manifest, ManifestError> {
    let mut all = Vec::with_capacity(paths.len());
    for p in paths {
        all.push(Manifest::load(p, vocab)?);
    }
    merge(all)
}

/// The union of `manifests` (at least one): the first one's path and the
/// first named domain; every entry from the manifest that binds it.
pub fn merge(manifests: Vec<Manifest>) -> Result<Manifest, ManifestError> {
    let mut it = manifests.into_iter();
    let Some(mut out) = it.next() else {
        return Err(ManifestError {
            file: PathBuf::new(),
            line: 1,
            column: 1,
            message: "no manifest to load".into(),
            help: Some("give an artifacts.toml with --artifacts".into()),
        });
    };
    for m in it {
        for (name, size) in &m.fields {
            if let Some(&had) = out.fields.get(name) {
                if had != *size {
                    let entry = Entry::Field(name.clone());
                    return Err(conflict(
                        &m,
                        &entry,
                        format!("{entry} has {size} values here but {had} in {}", place(&out, &entry)),
                        "a field is one observation feature: both manifests must give it the same shape",
                    ));
                }
            }
        }
        twice(&out, &m, &out.predicates, &m.predicates, Entry::Predicate, "each predicate takes its value from one manifest: remove one of the two entries")?;
        twice(
            &out,
            &m,
            &out.behaviors,
            &m.behaviors,
            Entry::Behavior,
            "each behavior runs one policy: remove one of the two entries, or leave one manifest out",
        )?;
        if out.domain.is_none() {
            out.domain = m.domain;
        }
        out.fields.extend(m.fields);
        out.predicates.extend(m.predicates);
        out.behaviors.extend(m.behaviors);
        // Fields both declare keep the first place.
        for (entry, at) in m.origins {
            out.origins.entry(entry).or_insert(at);
        }
    }
    Ok(out)
}

/// An error when `later` binds a name (of `new`) that `earlier` binds (in `had`).
fn twice<V>(
    earlier: &Manifest,
    later: &Manifest,
    had: &BTreeMap<String, V>,
    new: &BTreeMap<String, V>,
    entry: fn(String) -> Entry,
    help: &str,
) -> Result<(), ManifestError> {
    match new.keys().find(|name| had.contains_key(*name)) {
        Some(name) => {
            let e = entry(name.clone());
            Err(conflict(later, &e, format!("{e} is bound twice: here and in {}", place(earlier, &e)), help))
        }
        None => Ok(()),
    }
}

/// Where `entry` was written in `m` (its file when unknown).
fn place(m: &Manifest, entry: &Entry) -> String {
    m.origins.get(entry).map_or_else(|| m.path.display().to_string(), Location::to_string)
}

/// The error at `entry` in `later`, a manifest that binds it again.
fn conflict(later: &Manifest, entry: &Entry, message: String, help: &str) -> ManifestError {
    let at = later.origins.get(entry).cloned().unwrap_or(Location { file: later.path.clone(), line: 1, column: 1 });
    ManifestError { file: at.file, line: at.line, column: at.column, message, help: Some(help.into()) }
}
