//! `bladec-lsp`: the language server behind `bladec lsp`. It is the only
//! crate that knows LSP and JSON-RPC; everything it shows comes from the
//! compiler's incremental database (`bladec_compiler::db`), so the editor
//! and `bladec check` agree. It depends on `bladec-grammar` and
//! `bladec-compiler` (never on the CLI or the planner).
//!
//! The server is synchronous (`lsp-server`, as rust-analyzer): one loop
//! reads a message, answers it from the database and goes on; every request
//! runs under `catch_unwind`, so a bug in one answer is logged and answered
//! with an error instead of killing the session.
//!
//! Modules: `framing` (the base protocol, read so that no frame stops the
//! server), `server` (state, loop, dispatch), `world` (the files and the
//! database queries the features read), `lines` (UTF-16 positions),
//! `symbols` (name occurrences), then one module per feature: `diagnostics`,
//! `nav` (definition, references, rename), `hover`, `complete`, `outline`,
//! `tokens` (semantic highlighting), `actions` (quick fixes), `demos`
//! (demo-verification findings on the behaviors, with `config`: the
//! `bladec.toml` that may say where the demos are), `search`
//! (workspace symbols), `stdlib_file` (the file that definitions of
//! contact primitives open).

mod actions;
mod complete;
mod config;
mod demos;
mod diagnostics;
pub mod framing;
mod hover;
pub mod lines;
mod nav;
mod outline;
#[cfg(test)]
mod robustness;
mod search;
mod server;
mod stdlib_file;
pub mod symbols;
mod tokens;
mod world;

pub use config::parse as parse_config;
pub use server::{run_stdio, serve, Ending};
