//! Atomic file output: write a sibling temporary file, then rename it over
//! the target, so a crash or a full disk never leaves a half-written file.

use std::io::Write;
use std::path::{Path, PathBuf};

/// Writes `contents` to `path` atomically.
pub fn write(path: &Path, contents: &[u8]) -> std::io::Result<()> {
    let mut f = AtomicFile::create(path)?;
    f.write_all(contents)?;
    f.commit()
}

/// A file written through a sibling temporary and renamed into place on
/// [`AtomicFile::commit`]; dropped uncommitted (or on a failed commit), the
/// temporary is removed and the target left untouched. Output is buffered,
/// so large outputs can be streamed through it.
pub struct AtomicFile {
    target: PathBuf,
    tmp: PathBuf,
    out: Option<std::io::BufWriter<std::fs::File>>,
}

impl AtomicFile {
    pub fn create(target: &Path) -> std::io::Result<Self> {
        let dir = target.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        let name = target.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
        let tmp = dir.join(format!(".{name}.bladec-{}.tmp", std::process::id()));
        let f = std::fs::File::create(&tmp)?;
        Ok(AtomicFile { target: target.to_owned(), tmp, out: Some(std::io::BufWriter::with_capacity(1 << 20, f)) })
    }

    pub fn commit(mut self) -> std::io::Result<()> {
        let Some(out) = self.out.take() else { return Ok(()) };
        let result = (|| {
            let f = out.into_inner().map_err(|e| e.into_error())?;
            f.sync_all()?;
            // Keep the permissions of the file being replaced.
            if let Ok(meta) = std::fs::metadata(&self.target) {
                std::fs::set_permissions(&self.tmp, meta.permissions())?;
            }
            std::fs::rename(&self.tmp, &self.target)
        })();
        if result.is_err() {
            let _ = std::fs::remove_file(&self.tmp);
        }
        result
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match &mut self.out {
            Some(o) => o.write(buf),
            None => Err(std::io::Error::other("already committed")),
        }
    }
    fn flush(&mut self) -> std::io::Result<()> {
        match &mut self.out {
            Some(o) => o.flush(),
            None => Ok(()),
        }
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.out.take().is_some() {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}
