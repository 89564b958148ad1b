//! With the `torch` feature, the bladec binary (and the tests) get libtorch's lib dir as
//! RUNPATH (torch-sys exports it as DEP_TCH_LIBTORCH_LIB), so they run
//! without LD_LIBRARY_PATH. Without the feature this does nothing.

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    if let Ok(dir) = std::env::var("DEP_TCH_LIBTORCH_LIB") {
        println!("cargo:rustc-link-arg=-Wl,-rpath,{dir}");
    }
}
