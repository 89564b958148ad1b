//! Build script: embeds the shipped scenes (`domains/*/` folders with a
//! `scene.toml`: the scene, its `domain.bpddl`, `problems/*.bpddl` and
//! `truth/*.bpddl`) into the binary, so `--scene calvin` works wherever
//! `bladec` runs, not only from the repository root. With the `torch`
//! feature, the binary (and the tests) also get libtorch's lib dir as RUNPATH
//! (torch-sys exports it as DEP_TCH_LIBTORCH_LIB), so they run without
//! LD_LIBRARY_PATH.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn bpddl_files(dir: &Path) -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && p.extension().is_some_and(|x| x == "bpddl"))
        .collect();
    out.sort();
    out
}

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    if let Ok(dir) = std::env::var("DEP_TCH_LIBTORCH_LIB") {
        println!("cargo:rustc-link-arg=-Wl,-rpath,{dir}");
    }
    let manifest = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
    let domains = manifest.join("../domains");
    println!("cargo:rerun-if-changed={}", domains.display());
    let mut scenes: Vec<PathBuf> = std::fs::read_dir(&domains)
        .into_iter()
        .flatten()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("scene.toml").is_file() && p.join("domain.bpddl").is_file())
        .collect();
    scenes.sort();
    let mut code = String::from("pub static SHIPPED: &[ShippedScene] = &[\n");
    for dir in &scenes {
        let name = dir.file_name().and_then(|n| n.to_str()).expect("scene folder names are UTF-8");
        println!("cargo:rerun-if-changed={}", dir.display());
        let mut files = vec![dir.join("scene.toml"), dir.join("domain.bpddl")];
        for sub in ["problems", "truth"] {
            // Only folders that exist: cargo takes a missing path as changed
            // and would rebuild the CLI on every build (the scene folder,
            // watched above, notices one being added).
            if dir.join(sub).is_dir() {
                println!("cargo:rerun-if-changed={}", dir.join(sub).display());
            }
            files.extend(bpddl_files(&dir.join(sub)));
        }
        let _ = writeln!(code, "    ShippedScene {{ name: {name:?}, files: &[");
        for f in &files {
            println!("cargo:rerun-if-changed={}", f.display());
            let rel = f.strip_prefix(dir).expect("inside the scene folder").to_string_lossy().replace('\\', "/");
            let abs = f.canonicalize().expect("scene file exists");
            let _ = writeln!(code, "        ({rel:?}, include_str!({:?})),", abs.display().to_string());
        }
        code.push_str("    ] },\n");
    }
    code.push_str("];\n");
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR")).join("shipped_scenes.rs");
    std::fs::write(out, code).expect("OUT_DIR is writable");
    if let Ok(dir) = std::env::var("DEP_TCH_LIBTORCH_LIB") {
        println!("cargo:rustc-link-arg=-Wl,-rpath,{dir}");
    }
}
