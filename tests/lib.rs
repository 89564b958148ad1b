//! Shared helpers for bladec's end-to-end tests: locating the repository
//! and the shared IPC benchmarks, and running the CLI in-process.

use std::path::{Path, PathBuf};

/// The repository root (the parent of this crate).
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().map(Path::to_path_buf).unwrap_or_default()
}

/// `../shared/benchmarks/ipc` beside the repository, or `$BLADEC_IPC_DIR`.
pub fn ipc_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("BLADEC_IPC_DIR") {
        return PathBuf::from(dir);
    }
    repo_root().join("../shared/benchmarks/ipc")
}

/// IPC benchmark domains: (domain file, problem files), sorted.
pub fn ipc_suites() -> Vec<(PathBuf, Vec<PathBuf>)> {
    let mut suites = Vec::new();
    let Ok(entries) = std::fs::read_dir(ipc_dir()) else { return suites };
    let mut dirs: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.is_dir()).collect();
    dirs.sort();
    for dir in dirs {
        let domain = dir.join("domain.pddl");
        if !domain.exists() {
            continue;
        }
        let mut problems: Vec<PathBuf> = std::fs::read_dir(&dir)
            .into_iter()
            .flatten()
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
                name.starts_with('p') && name.ends_with(".pddl") && !name.contains("domain")
            })
            .collect();
        problems.sort();
        suites.push((domain, problems));
    }
    suites
}

/// Shipped BLADE domains: (domain file, problem files).
pub fn shipped_domains() -> Vec<(PathBuf, Vec<PathBuf>)> {
    let mut out = Vec::new();
    let root = repo_root().join("domains");
    let mut dirs: Vec<PathBuf> =
        std::fs::read_dir(&root).into_iter().flatten().filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.join("domain.bpddl").exists()).collect();
    dirs.sort();
    for dir in dirs {
        let mut problems: Vec<PathBuf> = std::fs::read_dir(dir.join("problems"))
            .into_iter()
            .flatten()
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "bpddl"))
            .collect();
        problems.sort();
        out.push((dir.join("domain.bpddl"), problems));
    }
    out
}

/// The result of one in-process CLI run.
#[derive(Debug)]
pub struct Run {
    pub code: u8,
    pub stdout: String,
    pub stderr: String,
}

/// Runs `bladec ARGS...` in-process, in the repository root (so relative
/// paths in arguments and in snapshots read `tests/...`, `domains/...`).
pub fn bladec(args: &[&str]) -> Run {
    static CWD: std::sync::Once = std::sync::Once::new();
    CWD.call_once(|| std::env::set_current_dir(repo_root()).expect("repository root exists"));
    let (mut out, mut err) = (Vec::new(), Vec::new());
    let argv = std::iter::once("bladec").chain(args.iter().copied()).map(String::from).collect::<Vec<_>>();
    let code = bladec::run(argv, &mut bladec::Io::new(&mut out, &mut err, false));
    Run { code, stdout: String::from_utf8_lossy(&out).into_owned(), stderr: String::from_utf8_lossy(&err).into_owned() }
}

/// A scratch directory: removed with everything in it when dropped (also
/// when the test fails), so thousands of property-test cases leave nothing
/// behind in the temp dir. Derefs to its path.
#[derive(Debug)]
pub struct Scratch(PathBuf);

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A fresh empty directory under the system temp dir, unique per call.
pub fn scratch_dir(name: &str) -> Scratch {
    use std::sync::atomic::{AtomicU32, Ordering};
    static COUNTER: AtomicU32 = AtomicU32::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("bladec-test-{}-{name}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir is writable");
    Scratch(dir)
}

/// Checks in memory and returns the IR as JSON with every span removed, so
/// two texts that mean the same thing compare equal.
pub fn ir_without_spans(domain: &str, problems: &[&str]) -> (serde_json::Value, usize) {
    use bladec_compiler::{check, FileId, Input};
    let inputs: Vec<Input> = problems.iter().enumerate().map(|(i, t)| Input { file: FileId(i as u32 + 2), text: t }).collect();
    let analysis = check(Input { file: FileId(1), text: domain }, &inputs);
    let mut value = serde_json::json!({ "domain": analysis.domain, "problems": analysis.problems });
    strip_spans(&mut value);
    (value, analysis.error_count())
}

fn strip_spans(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(map) => {
            map.retain(|k, _| k != "span" && !k.ends_with("_span"));
            map.values_mut().for_each(strip_spans);
        }
        serde_json::Value::Array(items) => items.iter_mut().for_each(strip_spans),
        _ => {}
    }
}
