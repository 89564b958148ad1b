//! A progress bar (indicatif, on standard error) for large demo inputs,
//! measured in bytes read so that JSONL files need no counting pass.

use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;

/// Inputs smaller than this finish too fast for a bar to help.
const MIN_BYTES: u64 = 8 << 20;

pub struct Bar(Option<ProgressBar>);

impl Bar {
    /// A bar when `enabled` (standard error is a terminal and not turned
    /// off) and the files are large; otherwise nothing is drawn.
    pub fn new(enabled: bool, files: &[PathBuf], what: &str) -> Self {
        if !enabled {
            return Bar(None);
        }
        let total: u64 = files.iter().filter_map(|f| std::fs::metadata(f).ok()).map(|m| m.len()).sum();
        if total < MIN_BYTES {
            return Bar(None);
        }
        let bar = ProgressBar::new(total);
        if let Ok(style) = ProgressStyle::with_template("{msg} [{bar:40}] {bytes}/{total_bytes} {eta}") {
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_message(what.to_string());
        Bar(Some(bar))
    }

    pub fn advance(&self, _demos: u64, bytes: u64) {
        if let Some(b) = &self.0 {
            b.inc(bytes);
        }
    }

    pub fn finish(&self) {
        if let Some(b) = &self.0 {
            b.finish_and_clear();
        }
    }
}

#[cfg(feature = "torch")]
/// A bar per stage of learning (one per predicate trained, then the
/// scoring), when standard error is a terminal; a line per finished stage
/// otherwise, so logs show how far a long run got.
pub struct Stages<'a> {
    err: &'a mut dyn std::io::Write,
    bar: Option<ProgressBar>,
    terminal: bool,
    what: String,
    started: std::time::Instant,
}

#[cfg(feature = "torch")]
impl<'a> Stages<'a> {
    /// Lines go to `err` (standard error); a bar is drawn when it is a terminal.
    pub fn new(err: &'a mut dyn std::io::Write, terminal: bool) -> Self {
        Stages { err, bar: None, terminal, what: String::new(), started: std::time::Instant::now() }
    }
}

#[cfg(feature = "torch")]
impl bladec_learn::progress::Progress for Stages<'_> {
    fn begin(&mut self, what: &str, total: u64) {
        self.what = what.to_string();
        self.started = std::time::Instant::now();
        if self.terminal {
            let bar = ProgressBar::new(total);
            if let Ok(style) = ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} {eta}") {
                bar.set_style(style.progress_chars("=> "));
            }
            bar.set_message(what.to_string());
            self.bar = Some(bar);
        }
    }

    fn advance(&mut self, units: u64) {
        if let Some(b) = &self.bar {
            b.inc(units);
        }
    }

    fn end(&mut self, summary: &str) {
        if let Some(b) = self.bar.take() {
            b.finish_and_clear();
        }
        let sep = if summary.is_empty() { "" } else { ", " };
        let _ = writeln!(self.err, "{}: done in {:.1} s{sep}{summary}", self.what, self.started.elapsed().as_secs_f64());
    }
}
