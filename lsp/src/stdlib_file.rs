//! Where "go to definition" on a contact primitive lands. The built-in
//! library (`stdlib/contact.bpddl`) is embedded in the binary, so the
//! editor needs a file to open; in order of preference:
//!
//! 1. a workspace file with exactly the embedded text (the bladec
//!    repository opened as the workspace);
//! 2. the library's source file of this build, when it is still on disk
//!    and unchanged (a binary run from its checkout);
//! 3. a read-only copy, written once and atomically, at
//!    `$TMPDIR/bladec-stdlib-<hash of the text>/contact.bpddl`.
//!
//! A file rather than a virtual document: every client opens `file://`
//! URIs, while a custom scheme needs code in each client (VS Code's
//! content providers; Neovim has no such thing).

use crate::lines::Lines;
use crate::world::World;
use bladec_compiler::stdlib::{builtin_ast, STDLIB_TEXT};
use lsp_types::{Location, Url};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// FNV-1a: names the copy after its text, so a newer bladec never opens
/// an older library.
fn fnv(text: &str) -> u64 {
    text.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| (h ^ b as u64).wrapping_mul(0x100_0000_01b3))
}

fn write_copy(path: &Path) -> std::io::Result<()> {
    let dir = path.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir)?;
    let tmp = dir.join(format!(".contact.bpddl.{}.tmp", std::process::id()));
    let mut f = std::fs::File::create(&tmp)?;
    f.write_all(STDLIB_TEXT.as_bytes())?;
    f.sync_all()?;
    let mut perms = f.metadata()?.permissions();
    perms.set_readonly(true);
    std::fs::set_permissions(&tmp, perms)?;
    std::fs::rename(&tmp, path).inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
}

/// The build's source file or the temporary copy (decided once).
fn outside_workspace() -> Option<&'static PathBuf> {
    static PATH: OnceLock<Option<PathBuf>> = OnceLock::new();
    PATH.get_or_init(|| {
        let same = |p: &Path| std::fs::read_to_string(p).is_ok_and(|t| t == STDLIB_TEXT);
        let build = Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join("stdlib").join("contact.bpddl");
        if same(&build) {
            return build.canonicalize().ok();
        }
        let copy = std::env::temp_dir().join(format!("bladec-stdlib-{:016x}", fnv(STDLIB_TEXT))).join("contact.bpddl");
        if same(&copy) || write_copy(&copy).is_ok() {
            return Some(copy);
        }
        None
    })
    .as_ref()
}

/// The declaration of primitive `name` in the built-in library.
pub fn definition(world: &World, name: &str) -> Option<Location> {
    static LINES: OnceLock<Lines> = OnceLock::new();
    let p = builtin_ast().primitives.iter().find(|p| p.name.text.eq_ignore_ascii_case(name))?;
    let uri = match world.files.iter().find(|e| !e.removed && e.source.text(&world.db) == STDLIB_TEXT) {
        Some(e) => e.uri.clone(),
        None => Url::from_file_path(outside_workspace()?).ok()?,
    };
    let lines = LINES.get_or_init(|| Lines::new(STDLIB_TEXT));
    Some(Location { uri, range: lines.range(STDLIB_TEXT, p.name.span.start, p.name.span.end) })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_copy_is_written_atomically_and_read_only() {
        let dir = std::env::temp_dir().join(format!("bladec-stdlib-test-{}", std::process::id()));
        let path = dir.join("contact.bpddl");
        write_copy(&path).expect("writes");
        assert_eq!(std::fs::read_to_string(&path).expect("reads"), STDLIB_TEXT);
        assert!(std::fs::metadata(&path).expect("exists").permissions().readonly());
        write_copy(&path).expect("replaces a read-only copy");
        let left: Vec<_> = std::fs::read_dir(&dir).expect("dir").flatten().map(|e| e.file_name()).collect();
        assert_eq!(left.len(), 1, "no temporary left behind: {left:?}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
