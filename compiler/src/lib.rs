//! `bladec-compiler`: the meaning of BPDDL. It resolves names, checks types,
//! kinds, levels and behavior bodies, and lowers the AST of `bladec-grammar`
//! into the typed, serializable IR that the planner, runtime and tools read.
//! It depends only on `bladec-grammar`; it does no IO and no printing (the
//! CLI and the LSP render its diagnostics).
//!
//! Entry point: [`check`] on in-memory texts. Modules, in pipeline order:
//! `stdlib` (the primitive library), `types` (hierarchy), `resolve` (terms,
//! atoms, formulas, effects), `body` (primitive sequences), `domain` and
//! `problem` (lowering), `lints` (whole-domain checks), `costs` (the one
//! range of action costs, shared with the planner and validator), `strata`
//! (derived-predicate stratification), `ir` (the output). Demonstrations
//! live a floor up, in `bladec-demo`.
//! `db` holds the same pipeline as incremental salsa queries keyed by file
//! (what the language server runs; `bladec check` runs [`check`] directly,
//! and both end in [`check_parsed`], so they agree).

mod analysis;
mod body;
pub mod costs;
pub mod db;
pub mod deps;
mod domain;
pub mod fmt;
pub mod intern;
pub mod ir;
mod lints;
mod problem;
mod resolve;
pub mod stdlib;
pub mod strata;
pub mod types;

pub use analysis::{check, check_parsed, Analysis, Input, ParsedInput};
pub use bladec_grammar::{Code, Diagnostic, FileId, Severity, Span};
pub use body::shape_text;
pub use domain::KNOWN_REQUIREMENTS;
