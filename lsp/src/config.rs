//! `bladec.toml`, the workspace settings the server reads: where a domain's
//! demos are and how to verify them. Found next to the domain file or in a
//! folder above it (the nearest wins):
//!
//! ```toml
//! demos = "recordings"   # a folder of .json/.jsonl demos, or one such file
//! threshold = 0.2        # regenerate above this error rate (bladec verify --threshold)
//! primitives = true      # also check bodies and the gripper (false: --no-primitives)
//! ```
//!
//! Paths are relative to the `bladec.toml`. Without the file, or without
//! `demos`, the domain's demos are the folder `demos/` beside it.

use serde::Deserialize;
use std::collections::BTreeMap;
use std::ops::Range;
use std::path::{Path, PathBuf};

pub const FILE_NAME: &str = "bladec.toml";
/// `bladec verify`'s default `--threshold`.
pub const DEFAULT_THRESHOLD: f64 = 0.2;
const KEYS: &str = "`demos`, `threshold` and `primitives`";

#[derive(Clone, Debug, PartialEq)]
pub struct Config {
    /// The `bladec.toml` read.
    pub path: PathBuf,
    pub demos: Option<PathBuf>,
    pub threshold: f64,
    pub primitives: bool,
    /// Problems worth a diagnostic on the file; settings with an error keep
    /// their defaults.
    pub problems: Vec<Problem>,
}

/// Something wrong in a `bladec.toml`, at a byte range of its text.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Problem {
    pub range: Range<usize>,
    pub message: String,
    pub error: bool,
}

#[derive(Deserialize)]
struct Raw {
    demos: Option<toml::Spanned<String>>,
    threshold: Option<toml::Spanned<f64>>,
    primitives: Option<bool>,
    #[serde(flatten)]
    other: BTreeMap<String, toml::Value>,
}

/// The nearest `bladec.toml` in `dir` or above it.
pub fn find(dir: &Path) -> Option<PathBuf> {
    dir.ancestors().map(|d| d.join(FILE_NAME)).find(|p| p.is_file())
}

/// Reads the settings from the text of the `bladec.toml` at `path`.
pub fn parse(path: &Path, text: &str) -> Config {
    let mut c = Config { path: path.to_path_buf(), demos: None, threshold: DEFAULT_THRESHOLD, primitives: true, problems: Vec::new() };
    let raw: Raw = match toml::from_str(text) {
        Ok(r) => r,
        Err(e) => {
            let range = e.span().unwrap_or(0..text.len().min(1));
            c.problems.push(Problem { range, message: format!("{FILE_NAME} is not valid here: {}", e.message().trim_end()), error: true });
            return c;
        }
    };
    let base = path.parent().unwrap_or(Path::new("."));
    if let Some(d) = raw.demos {
        let p = base.join(d.get_ref());
        if p.exists() {
            c.demos = Some(p);
        } else {
            c.problems.push(Problem {
                range: d.span(),
                message: format!("`{}` does not exist (relative to this file: {})", d.get_ref(), p.display()),
                error: true,
            });
        }
    }
    if let Some(t) = raw.threshold {
        if (0.0..=1.0).contains(t.get_ref()) {
            c.threshold = *t.get_ref();
        } else {
            c.problems.push(Problem { range: t.span(), message: format!("`threshold` is an error rate in 0..=1, not {}", t.get_ref()), error: true });
        }
    }
    c.primitives = raw.primitives.unwrap_or(true);
    for key in raw.other.keys() {
        c.problems.push(Problem { range: key_range(text, key), message: format!("unknown setting `{key}`; the language server reads {KEYS}"), error: false });
    }
    c
}

/// Where `key = ...` starts at the top of a line (the whole file when not found).
fn key_range(text: &str, key: &str) -> Range<usize> {
    let mut at = 0;
    for line in text.split_inclusive('\n') {
        let t = line.trim_start();
        if let Some(rest) = t.strip_prefix(key).or_else(|| t.strip_prefix(&format!("\"{key}\""))) {
            if rest.trim_start().starts_with('=') {
                let start = at + line.len() - t.len();
                return start..start + t.len() - rest.len();
            }
        }
        at += line.len();
    }
    0..text.len()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_settings_relative_to_the_file() {
        let dir = std::env::temp_dir().join(format!("bladec-config-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("rec")).expect("temp dir");
        let c = parse(&dir.join(FILE_NAME), "demos = \"rec\"\nthreshold = 0.5\nprimitives = false\n");
        assert_eq!(c.demos, Some(dir.join("rec")));
        assert_eq!((c.threshold, c.primitives, c.problems.len()), (0.5, false, 0));
        let text = "demos = \"missing\"\nthreshold = 2.0\ndemo = \"x\"\n";
        let c = parse(&dir.join(FILE_NAME), text);
        let at: Vec<(&str, bool)> = c.problems.iter().map(|p| (&text[p.range.clone()], p.error)).collect();
        assert_eq!(at, vec![("\"missing\"", true), ("2.0", true), ("demo", false)]);
        assert_eq!((c.demos, c.threshold), (None, DEFAULT_THRESHOLD));
        let c = parse(&dir.join(FILE_NAME), "threshold = \"high\"\n");
        assert!(c.problems[0].error && c.problems[0].message.contains("not valid"), "{:?}", c.problems);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
