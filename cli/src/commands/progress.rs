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
