//! The argument types every command shares, so that a flag means one thing
//! everywhere: `--format human|json` shapes a report, `-o/--out FILE`
//! names an output file and `--out-dir DIR` an output folder, `--color`
//! (global) colours what goes to a terminal, and numeric flags are checked
//! by clap with a message that says what range is expected (a bad value is
//! a usage error, exit 2, never a panic deeper in).

use clap::{Args, ValueEnum};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// How a command prints its report: for people, or as one JSON document.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Format {
    Human,
    Json,
}

/// `--format human|json`, for the commands that print a report.
#[derive(Args, Clone, Copy, Debug)]
pub struct ReportArgs {
    /// How to print the report: for people, or one JSON document on standard output.
    #[arg(long, value_enum, default_value = "human")]
    pub format: Format,
}

/// `--color`: whether diagnostics and usage errors are coloured. `auto`
/// colours a terminal unless `NO_COLOR` is set (https://no-color.org).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ColorChoice {
    Auto,
    Always,
    Never,
}

impl ColorChoice {
    /// Whether to colour standard error.
    pub fn enabled(self, err_is_terminal: bool) -> bool {
        match self {
            ColorChoice::Always => true,
            ColorChoice::Never => false,
            ColorChoice::Auto => err_is_terminal && std::env::var_os("NO_COLOR").is_none_or(|v| v.is_empty()),
        }
    }
}

/// An output file (`-o/--out FILE`): checked when the flags are parsed, so
/// that a folder given where a file is meant is a usage error that says so.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct OutFile(pub PathBuf);

impl OutFile {
    pub fn path(&self) -> &Path {
        &self.0
    }
}

/// The value parser of [`OutFile`].
pub fn out_file(s: &str) -> Result<OutFile, String> {
    if s.is_empty() {
        return Err("an output file needs a name".into());
    }
    if s.ends_with('/') || s.ends_with(std::path::MAIN_SEPARATOR) {
        return Err(format!("`{s}` names a folder; give a file name (folders are `--out-dir`)"));
    }
    let p = PathBuf::from(s);
    if p.is_dir() {
        return Err(format!("`{s}` is a folder; give a file name inside it"));
    }
    Ok(OutFile(p))
}

/// An output folder (`--out-dir DIR`): created if missing.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct OutDir(pub PathBuf);

impl OutDir {
    pub fn path(&self) -> &Path {
        &self.0
    }
}

/// The value parser of [`OutDir`].
pub fn out_dir(s: &str) -> Result<OutDir, String> {
    if s.is_empty() {
        return Err("an output folder needs a name".into());
    }
    let p = PathBuf::from(s);
    if p.exists() && !p.is_dir() {
        return Err(format!("`{s}` exists and is not a folder"));
    }
    Ok(OutDir(p))
}

/// The largest number of seconds any limit accepts: about 31 years, far
/// beyond any real run, and well inside what a `Duration` holds.
pub const MAX_SECONDS: f64 = 1e9;

/// A positive, finite number of seconds (at most [`MAX_SECONDS`]).
pub fn seconds(s: &str) -> Result<Duration, String> {
    let v = number(s)?;
    if !(v > 0.0 && v <= MAX_SECONDS) {
        return Err(format!("expected a number of seconds above 0 and at most {MAX_SECONDS:e}, got `{s}`"));
    }
    Duration::try_from_secs_f64(v).map_err(|e| format!("`{s}` is not a duration: {e}"))
}

/// A probability or rate: a number in [0, 1].
pub fn probability(s: &str) -> Result<f64, String> {
    let v = number(s)?;
    if !(0.0..=1.0).contains(&v) {
        return Err(format!("expected a number between 0 and 1, got `{s}`"));
    }
    Ok(v)
}

/// A finite number that is not negative (a width, a distance).
pub fn non_negative(s: &str) -> Result<f64, String> {
    let v = number(s)?;
    if !(v >= 0.0 && v.is_finite()) {
        return Err(format!("expected a finite number of at least 0, got `{s}`"));
    }
    Ok(v)
}

/// A finite number above 0.
pub fn positive(s: &str) -> Result<f64, String> {
    let v = number(s)?;
    if !(v > 0.0 && v.is_finite()) {
        return Err(format!("expected a finite number above 0, got `{s}`"));
    }
    Ok(v)
}

fn number(s: &str) -> Result<f64, String> {
    let v: f64 = s.trim().parse().map_err(|_| format!("`{s}` is not a number"))?;
    if !v.is_finite() {
        return Err(format!("expected a finite number, got `{s}`"));
    }
    Ok(v)
}

/// The largest `--memory-limit`, in MiB (1 TiB): the limit is turned into
/// bytes, which must fit a `usize` on every platform bladec builds for.
pub const MAX_MEMORY_MIB: u64 = 1 << 20;

/// Refuses an output path that is also one of the inputs: writing it would
/// destroy the input before (or while) it is read. Paths are compared after
/// resolving links, so `./a` and `a`, or a symlink to `a`, are the same.
pub fn output_is_not_an_input(out: &Path, inputs: &[&Path]) -> Result<(), String> {
    let Some(out_id) = FileIdentity::of(out) else { return Ok(()) };
    for input in inputs {
        if FileIdentity::of(input).is_some_and(|i| i == out_id) {
            return Err(format!("the output `{}` is also an input (`{}`): choose another output file", out.display(), input.display()));
        }
    }
    Ok(())
}

/// What makes two paths the same file: device and inode where the platform
/// has them, else the canonical path.
#[derive(PartialEq, Eq)]
enum FileIdentity {
    #[cfg(unix)]
    Inode(u64, u64),
    #[cfg(not(unix))]
    Path(PathBuf),
}

impl FileIdentity {
    fn of(p: &Path) -> Option<FileIdentity> {
        #[cfg(unix)]
        {
            use std::os::unix::fs::MetadataExt;
            let m = std::fs::metadata(p).ok()?;
            Some(FileIdentity::Inode(m.dev(), m.ino()))
        }
        #[cfg(not(unix))]
        {
            std::fs::canonicalize(p).ok().map(FileIdentity::Path)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numeric_parsers_refuse_what_would_panic_or_mislead() {
        for bad in ["-1", "0", "nan", "inf", "-inf", "1e300", "", "x", "1e10"] {
            assert!(seconds(bad).is_err(), "{bad}");
        }
        assert_eq!(seconds("2.5"), Ok(Duration::from_millis(2500)));
        assert_eq!(seconds("1e9"), Ok(Duration::from_secs(1_000_000_000)));
        for bad in ["-0.1", "1.01", "nan", "inf"] {
            assert!(probability(bad).is_err(), "{bad}");
        }
        assert_eq!(probability("0"), Ok(0.0));
        assert_eq!(probability("1"), Ok(1.0));
        assert!(non_negative("-1").is_err() && non_negative("inf").is_err() && non_negative("0").is_ok());
        assert!(positive("0").is_err() && positive("1e-3").is_ok());
    }

    #[test]
    fn output_paths_name_files() {
        assert!(out_file("").is_err());
        assert!(out_file("some/dir/").is_err());
        let dir = std::env::temp_dir();
        assert!(out_file(&dir.display().to_string()).is_err(), "an existing folder is not a file");
        assert!(out_file("plan.txt").is_ok());
        assert!(out_dir("").is_err());
    }
}
