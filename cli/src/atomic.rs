//! Output files that are never destroyed. An [`AtomicFile`] writes a
//! temporary file beside the target and renames it into place on
//! [`AtomicFile::commit`], so a crash, a full disk or an error leaves the
//! old file untouched and never a half-written one. What the rename would
//! get wrong is handled first:
//!
//! - a symbolic link is followed: its target is what gets replaced, the
//!   link stays a link;
//! - a special file (`/dev/null`, a FIFO, a terminal) is written through,
//!   never replaced by a regular file;
//! - a file with several hard links is rewritten in place on commit (from
//!   the complete temporary), so every link still shows the new content;
//! - a read-only file, or one this user cannot write, is refused;
//! - the replaced file's permissions (and, where allowed, owner) are kept;
//! - [`AtomicFile::replacing`] refuses to commit over a file that changed
//!   since it was read (`fmt --write` against an editor saving meanwhile);
//! - temporaries are registered, so SIGINT or SIGTERM removes them
//!   ([`remove_temporaries`], called by the binary's signal handler).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

/// Temporaries not yet committed or dropped, for the signal handler.
static TEMPORARIES: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// Removes every temporary still being written (on SIGINT/SIGTERM).
pub fn remove_temporaries() {
    let paths = TEMPORARIES.lock().map(|mut t| std::mem::take(&mut *t)).unwrap_or_default();
    for p in paths {
        let _ = std::fs::remove_file(p);
    }
}

fn register(p: &Path) {
    if let Ok(mut t) = TEMPORARIES.lock() {
        t.push(p.to_owned());
    }
}

fn unregister(p: &Path) {
    if let Ok(mut t) = TEMPORARIES.lock() {
        t.retain(|q| q != p);
    }
}

/// Writes `contents` to `path` atomically.
pub fn write(path: &Path, contents: &[u8]) -> std::io::Result<()> {
    let mut f = AtomicFile::create(path)?;
    f.write_all(contents)?;
    f.commit()
}

/// How the output reaches its target.
enum Mode {
    /// Rename the temporary over the target (or to a new file).
    Replace { tmp: PathBuf, keep: Option<std::fs::Metadata> },
    /// Copy the complete temporary into the target's inode (hard links).
    CopyInto { tmp: PathBuf },
    /// Write straight into a special file.
    Through,
}

/// A file written through a sibling temporary and moved into place on
/// [`AtomicFile::commit`]; dropped uncommitted (or on a failed commit), the
/// temporary is removed and the target left untouched. Output is buffered,
/// so large outputs can be streamed through it.
pub struct AtomicFile {
    target: PathBuf,
    mode: Mode,
    /// With [`AtomicFile::replacing`]: what the target must still hold at commit.
    expected: Option<Vec<u8>>,
    out: Option<std::io::BufWriter<std::fs::File>>,
}

/// Follows symbolic links to the file they finally name (which may not exist yet).
fn resolve_links(path: &Path) -> std::io::Result<PathBuf> {
    let mut p = path.to_path_buf();
    for _ in 0..40 {
        match std::fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let to = std::fs::read_link(&p)?;
                p = if to.is_absolute() { to } else { p.parent().unwrap_or(Path::new("")).join(to) };
            }
            _ => return Ok(p),
        }
    }
    Err(std::io::Error::other(format!("`{}`: too many levels of symbolic links", path.display())))
}

fn refuse(path: &Path, why: &str) -> std::io::Error {
    std::io::Error::new(std::io::ErrorKind::PermissionDenied, format!("`{}` {why}", path.display()))
}

#[cfg(unix)]
fn link_count(m: &std::fs::Metadata) -> u64 {
    std::os::unix::fs::MetadataExt::nlink(m)
}

#[cfg(not(unix))]
fn link_count(_: &std::fs::Metadata) -> u64 {
    1
}

impl AtomicFile {
    pub fn create(target: &Path) -> std::io::Result<Self> {
        let resolved = resolve_links(target)?;
        let mode = match std::fs::metadata(&resolved) {
            Ok(m) if m.is_dir() => return Err(std::io::Error::new(std::io::ErrorKind::IsADirectory, format!("`{}` is a directory", target.display()))),
            Ok(m) if !m.is_file() => Mode::Through,
            Ok(m) => {
                if m.permissions().readonly() {
                    return Err(refuse(target, "is read-only; bladec does not replace it (make it writable first)"));
                }
                // Opening for writing, without truncating, asks the OS whether this user may.
                if let Err(e) = std::fs::OpenOptions::new().write(true).open(&resolved) {
                    if e.kind() == std::io::ErrorKind::PermissionDenied {
                        return Err(refuse(target, "is not writable by this user; bladec does not replace it"));
                    }
                    return Err(e);
                }
                let tmp = temporary(&resolved)?;
                if link_count(&m) > 1 {
                    Mode::CopyInto { tmp }
                } else {
                    Mode::Replace { tmp, keep: Some(m) }
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Mode::Replace { tmp: temporary(&resolved)?, keep: None },
            Err(e) => return Err(e),
        };
        let file = match &mode {
            Mode::Replace { tmp, .. } | Mode::CopyInto { tmp } => {
                let f = std::fs::OpenOptions::new().write(true).create_new(true).open(tmp);
                match f {
                    Ok(f) => {
                        register(tmp);
                        f
                    }
                    Err(e) => return Err(e),
                }
            }
            Mode::Through => std::fs::OpenOptions::new().write(true).truncate(true).open(&resolved)?,
        };
        Ok(AtomicFile { target: resolved, mode, expected: None, out: Some(std::io::BufWriter::with_capacity(1 << 20, file)) })
    }

    /// Like [`AtomicFile::create`], for rewriting a file whose content was
    /// `original`: the commit fails, leaving the file alone, if it no longer is.
    pub fn replacing(target: &Path, original: &[u8]) -> std::io::Result<Self> {
        let mut f = Self::create(target)?;
        f.expected = Some(original.to_vec());
        Ok(f)
    }

    pub fn commit(mut self) -> std::io::Result<()> {
        let Some(out) = self.out.take() else { return Ok(()) };
        let f = out.into_inner().map_err(|e| e.into_error())?;
        if let Mode::Through = self.mode {
            return f.sync_all().or(Ok(()));
        }
        let result = self.finish(f);
        if let Mode::Replace { tmp, .. } | Mode::CopyInto { tmp } = &self.mode {
            let _ = std::fs::remove_file(tmp);
            unregister(tmp);
        }
        result
    }

    fn finish(&self, f: std::fs::File) -> std::io::Result<()> {
        f.sync_all()?;
        if let Some(expected) = &self.expected {
            if std::fs::read(&self.target).ok().as_deref() != Some(expected.as_slice()) {
                return Err(std::io::Error::other(format!("`{}` changed while bladec worked on it; it was left as it is now", self.target.display())));
            }
        }
        match &self.mode {
            Mode::Replace { tmp, keep } => {
                if let Some(m) = keep {
                    std::fs::set_permissions(tmp, m.permissions())?;
                    #[cfg(unix)]
                    {
                        use std::os::unix::fs::MetadataExt;
                        // Only root may give a file away; for others the owner is already theirs.
                        let _ = std::os::unix::fs::chown(tmp, Some(m.uid()), Some(m.gid()));
                    }
                }
                std::fs::rename(tmp, &self.target)
            }
            Mode::CopyInto { tmp } => {
                let mut from = std::fs::File::open(tmp)?;
                let mut to = std::fs::OpenOptions::new().write(true).truncate(true).open(&self.target)?;
                std::io::copy(&mut from, &mut to)?;
                to.sync_all()
            }
            Mode::Through => Ok(()),
        }
    }
}

/// A fresh temporary name beside `target`, unique in this process.
fn temporary(target: &Path) -> std::io::Result<PathBuf> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let dir = target.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if !dir.is_dir() {
        return Err(std::io::Error::new(std::io::ErrorKind::NotFound, format!("the folder `{}` does not exist", dir.display())));
    }
    let name = target.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    Ok(dir.join(format!(".{name}.bladec-{}-{n}.tmp", std::process::id())))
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
            if let Mode::Replace { tmp, .. } | Mode::CopyInto { tmp } = &self.mode {
                let _ = std::fs::remove_file(tmp);
                unregister(tmp);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A scratch folder under the temp dir, removed when the test ends
    /// (also when it fails), so test runs leave nothing behind.
    struct Scratch(PathBuf);

    impl std::ops::Deref for Scratch {
        type Target = Path;
        fn deref(&self) -> &Path {
            &self.0
        }
    }

    impl Drop for Scratch {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    fn dir(name: &str) -> Scratch {
        let d = std::env::temp_dir().join(format!("bladec-atomic-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).expect("temp is writable");
        Scratch(d)
    }

    fn leftovers(d: &Path) -> Vec<String> {
        std::fs::read_dir(d).into_iter().flatten().flatten().map(|e| e.file_name().to_string_lossy().into_owned()).filter(|n| n.ends_with(".tmp")).collect()
    }

    #[cfg(unix)]
    #[test]
    fn links_are_followed_and_kept() {
        let d = dir("links");
        let real = d.join("real.txt");
        std::fs::write(&real, "old").expect("write");
        let link = d.join("link.txt");
        std::os::unix::fs::symlink(&real, &link).expect("symlink");
        write(&link, b"new").expect("written");
        assert!(std::fs::symlink_metadata(&link).expect("meta").file_type().is_symlink(), "the link stays a link");
        assert_eq!(std::fs::read_to_string(&real).expect("read"), "new");
        // A hard link sees the new content too.
        let hard = d.join("hard.txt");
        std::fs::hard_link(&real, &hard).expect("hard link");
        write(&real, b"newer").expect("written");
        assert_eq!(std::fs::read_to_string(&hard).expect("read"), "newer");
        assert!(leftovers(&d).is_empty());
    }

    #[cfg(unix)]
    #[test]
    fn modes_are_kept_and_read_only_files_refused() {
        use std::os::unix::fs::PermissionsExt;
        let d = dir("modes");
        let f = d.join("script.sh");
        std::fs::write(&f, "a").expect("write");
        std::fs::set_permissions(&f, std::fs::Permissions::from_mode(0o750)).expect("chmod");
        write(&f, b"b").expect("written");
        assert_eq!(std::fs::metadata(&f).expect("meta").permissions().mode() & 0o777, 0o750);
        std::fs::set_permissions(&f, std::fs::Permissions::from_mode(0o444)).expect("chmod");
        let e = write(&f, b"c").expect_err("read-only is refused");
        assert!(e.to_string().contains("is read-only"), "{e}");
        assert_eq!(std::fs::read_to_string(&f).expect("read"), "b");
        assert!(leftovers(&d).is_empty());
    }

    #[cfg(unix)]
    #[test]
    fn special_files_are_written_through() {
        write(Path::new("/dev/null"), b"gone").expect("written through");
        assert!(!std::fs::metadata("/dev/null").expect("meta").is_file(), "/dev/null is still a device");
    }

    #[test]
    fn a_file_changed_meanwhile_is_not_replaced() {
        let d = dir("changed");
        let f = d.join("a.pddl");
        std::fs::write(&f, "original").expect("write");
        let mut out = AtomicFile::replacing(&f, b"original").expect("create");
        out.write_all(b"formatted").expect("write");
        std::fs::write(&f, "edited meanwhile").expect("write");
        let e = out.commit().expect_err("the edit wins");
        assert!(e.to_string().contains("changed while bladec worked on it"), "{e}");
        assert_eq!(std::fs::read_to_string(&f).expect("read"), "edited meanwhile");
        assert!(leftovers(&d).is_empty());
    }
}
