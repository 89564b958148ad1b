//! `bladec-propose`: behaviors from language (paper, Sec. 4.1 and the
//! appendix on behavior description generation). From demonstrations
//! whose segments carry only a language annotation and their contact
//! primitives, and a skeleton domain (types and predicates), an LLM writes
//! one behavior per annotation task; the front end checks each answer and
//! sends problems back; annotations are mapped to behavior calls; the
//! demos are re-segmented by the proposed bodies and verified
//! (Algorithm 1, with culprits); behaviors that disagree are asked for
//! again with their findings. `goal` translates an instruction into a
//! goal formula checked against the domain.
//!
//! Floor 5: may depend on `bladec-demo`, `bladec-compiler` and
//! `bladec-grammar`, nothing above. Its only IO is the HTTP client
//! (`client`); the cache store is a trait the CLI implements on files,
//! and `scripted` is a real loopback server for tests and measurements.
//!
//! Modules: `client` (OpenAI-compatible chat completions: retries,
//! backoff, 429/5xx, refused keys, offline), `cache` (request hashes,
//! stores), `prompt` (templates), `dialog` (a question with bounded
//! repairs), `answer` (the `<code name=...>` block), `labels` (label
//! words, grouping keys), `tasks` (annotated segments grouped into tasks),
//! `predicates` (the vocabulary, when the skeleton has none), `library`
//! (skeleton plus proposals, checked; unused predicates), `mapping`
//! (annotation -> behavior call), `verification` (a round's re-segmentation,
//! Algorithm 1, blame and findings), `session` (the loop), `report`, `goal`,
//! `equivalence` (two libraries compared up to renaming), `scripted`.

pub mod answer;
pub mod cache;
pub mod client;
pub mod dialog;
pub mod equivalence;
pub mod goal;
pub mod labels;
pub mod library;
pub mod mapping;
pub mod predicates;
pub mod prompt;
pub mod report;
pub mod scripted;
pub mod session;
pub mod tasks;
pub mod verification;

pub use client::{Client, Config, Exchange, LlmError, Message, Usage};
pub use session::{propose, Options, Outcome, ProposeError};
