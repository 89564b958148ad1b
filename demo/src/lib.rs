//! `bladec-demo`: the demo side of BLADE (paper, Sec. 4.1-4.2 and
//! appendix): the one demonstration and trace format, abstract
//! verification (Algorithm 1), automatic predicate annotation
//! (Algorithm 2), and temporal segmentation with re-segmentation by body.
//! Floor 3, beside the planner: it may depend on `bladec-compiler` (the
//! typed IR it checks demos against) and `bladec-grammar`, nothing above.
//! It does no printing, and its only IO is `corpus` (demo files read in
//! batches): functions take texts or parsed values and return values or
//! located [`DemoError`]s; the CLI and the Python package run demos in
//! parallel and write.
//!
//! Modules: `format` (serde types of a demo trace), `view` (a demo over
//! borrowed names) and `scan` (its fast reader, with the serde path as
//! the fallback that words the errors), `proprio` (the
//! proprioception stream), `world` (a demo's objects and interned atoms),
//! `ground` (grounding to negation normal form, three-valued evaluation),
//! `episode` (the partial map atom -> value, unrolled segment by segment),
//! `verify`, `report` (a corpus's verification and its JSON document, shared
//! by `bladec verify` and the Python package), `findings` (verification summarised per behavior, for the
//! editor), `annotate`, `observations` (the point clouds, proprioception and
//! per-frame ground truth beside a demo, as Parquet), `segment` (stream -> primitives), `resegment`
//! (segment boundaries moved onto the body's primitives) and `agreement`
//! (a segmentation scored against the primitives that really happened);
//! `db` (verification as salsa queries over the compiler's database, for
//! the language server).

pub mod agreement;
pub mod annotate;
pub mod blame;
pub mod corpus;
pub mod culprit;
pub mod db;
pub mod episode;
pub mod findings;
pub mod format;
pub mod ground;
pub mod observations;
pub mod proprio;
pub mod report;
pub mod resegment;
mod scan;
pub mod segment;
pub mod verify;
pub mod view;
pub mod world;

pub use annotate::{annotate_demo, annotate_demo_with, annotate_view, Annotation, Conflict, Label, Mode};
pub use format::{is_demo_file_name, parse_demo, parse_view, DemoError, DemoTrace, PrimitiveCall, Segment};
pub use verify::{verify_demo, verify_demo_with, verify_view, BehaviorStat, DemoReport, Finding, FindingKind, Tally};
pub use view::DemoView;
pub use world::{DomainIndex, ObjectSource, Reuse};

#[cfg(test)]
mod tests;
