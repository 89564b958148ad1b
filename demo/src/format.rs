//! The demonstration trace format (serde types, public so that the runtime
//! can write its execution traces in it) and its parsing from JSON text with
//! located errors. Documented in `docs/demos.md` and
//! `docs/demo-trace.schema.json`.

use super::view::DemoView;
use bladec_grammar::Code;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One demonstration: `frames` observations `0..frames-1`, cut into
/// behavior segments.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DemoTrace {
    pub id: String,
    pub frames: u32,
    /// Object name -> type name. When absent, objects come from a problem
    /// file or are inferred from the segments' arguments.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub objects: Option<BTreeMap<String, String>>,
    /// Atoms known at frame 0: `"(is-on red-block table)"`, or
    /// `"(not (lifted red-block))"` for one known to be false. Everything
    /// else starts unknown (open world).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub init: Vec<String>,
    pub segments: Vec<Segment>,
    /// The demo's whole primitive stream (as `bladec segment` writes it),
    /// when it is not (or not only) split over the segments.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub primitives: Vec<PrimitiveCall>,
}

/// A segment covers frames `start..=end` and is one occurrence of `behavior`.
/// A segment as a researcher first has it names no behavior: only its
/// `language` annotation and `primitives` (`behavior` empty or absent, no
/// `args`); `bladec propose` maps such segments to behaviors, and
/// verification refuses them until then.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Segment {
    /// The lifted behavior; empty when the segment is not mapped yet.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub behavior: String,
    #[serde(default)]
    pub args: Vec<String>,
    pub start: u32,
    pub end: u32,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub language: Option<String>,
    /// The contact primitives observed in this segment, in order.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub primitives: Option<Vec<PrimitiveCall>>,
    /// Execution traces only: whether the behavior's policy reported done
    /// (`false`: its step budget ran out first). Demo readers ignore it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub finished: Option<bool>,
    /// Execution traces only: the level >= 2 precondition a subplan ran
    /// this behavior for. Demo readers ignore it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub for_precondition: Option<String>,
}

/// One contact primitive over frames `start..=end`; arguments may be left
/// out (trailing ones), as in the paper.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PrimitiveCall {
    pub name: String,
    #[serde(default)]
    pub args: Vec<String>,
    pub start: u32,
    pub end: u32,
}

impl PrimitiveCall {
    /// `(grasp red-block table)`, lowercase.
    pub fn text(&self) -> String {
        call_text(&self.name, &self.args)
    }
}

impl Segment {
    /// Whether the segment names its behavior (else only its annotation).
    pub fn is_mapped(&self) -> bool {
        !self.behavior.is_empty()
    }

    /// `(lift-block-table red-block table)`, lowercase.
    pub fn text(&self) -> String {
        call_text(&self.behavior, &self.args)
    }
}

pub(crate) use super::view::call_text;

/// A problem in a demo file: where (a line and column inside the text given
/// to the parser, when known), which field, what was expected, and a hint.
/// The caller adds the file name and, for JSONL, the line offset.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct DemoError {
    /// The class of problem (E0300-E0349; `bladec explain` explains it).
    #[serde(serialize_with = "code_text")]
    pub code: Code,
    /// A path into the document such as `segments[2].start`; empty when the
    /// text is not JSON at all.
    pub field: String,
    pub message: String,
    pub expected: Option<String>,
    pub hint: Option<String>,
    /// 1-based, relative to the parsed text.
    pub line: Option<u32>,
    pub column: Option<u32>,
}

impl DemoError {
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        DemoError { code: Code::DemoMalformed, field: field.into(), message: message.into(), expected: None, hint: None, line: None, column: None }
    }

    pub fn code(mut self, code: Code) -> Self {
        self.code = code;
        self
    }

    pub fn expected(mut self, e: impl Into<String>) -> Self {
        self.expected = Some(e.into());
        self
    }

    pub fn hint(mut self, h: impl Into<String>) -> Self {
        self.hint = Some(h.into());
        self
    }
}

fn code_text<S: serde::Serializer>(code: &Code, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(code.as_str())
}

impl std::fmt::Display for DemoError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if !self.field.is_empty() {
            write!(f, "field `{}`: ", self.field)?;
        }
        write!(f, "{}", self.message)?;
        if let Some(e) = &self.expected {
            write!(f, " (expected {e})")?;
        }
        Ok(())
    }
}

/// Parses one demo from JSON text and checks its frame ranges.
pub fn parse_demo(text: &str) -> Result<DemoTrace, DemoError> {
    // The fast path; on failure parse again, tracking the path to the field.
    if let Ok(demo) = serde_json::from_str::<DemoTrace>(text) {
        check_frames(&demo)?;
        return Ok(demo);
    }
    let de = &mut serde_json::Deserializer::from_str(text);
    let demo: DemoTrace = serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let field = if path == "." { String::new() } else { path };
        let (message, expected) = split_serde_message(&inner.to_string());
        let syntax = inner.is_eof() || inner.is_syntax();
        let mut err = DemoError::new(field, message).code(if syntax { Code::DemoSyntax } else { Code::DemoField });
        err.expected = expected;
        err.line = Some(inner.line() as u32);
        err.column = Some(inner.column() as u32);
        if inner.is_eof() {
            err.hint = Some("the JSON ends early: a demo must be one complete object (in JSONL, one per line)".into());
        } else if inner.is_syntax() {
            err.hint = Some("this is not valid JSON here".into());
        }
        err
    })?;
    check_frames(&demo)?;
    Ok(demo)
}

/// serde says `invalid type: string "x", expected u32 at line 1 column 9`:
/// keep the message without the position, and the expectation apart.
fn split_serde_message(msg: &str) -> (String, Option<String>) {
    let msg = match msg.rfind(" at line ") {
        Some(i) => &msg[..i],
        None => msg,
    };
    match msg.split_once(", expected ") {
        Some((m, e)) => (m.to_string(), Some(e.to_string())),
        None => (msg.to_string(), None),
    }
}

/// Parses one demo into a [`DemoView`] that borrows its names from `text`:
/// the hand-written reader where it applies, else [`parse_demo`] (the same
/// demo, or its located error).
pub fn parse_view(text: &str) -> Result<DemoView<'_>, DemoError> {
    match super::scan::scan(text) {
        Some(v) => {
            check_view_frames(&v)?;
            Ok(v)
        }
        None => parse_demo(text).map(DemoView::from_trace),
    }
}

/// Every range lies inside `0..frames` with `start <= end`.
pub fn check_frames(demo: &DemoTrace) -> Result<(), DemoError> {
    check_view_frames(&DemoView::of(demo))
}

/// Whether a file in a folder of demos is a demo file, by its name:
/// `.json` or `.jsonl`, but not the per-frame observations `bladec sim
/// demos` writes beside each demo (`DEMO.features.jsonl`). The CLI and
/// the editor walk demo folders by this one rule.
pub fn is_demo_file_name(p: &std::path::Path) -> bool {
    let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
    (name.ends_with(".json") || name.ends_with(".jsonl")) && !name.ends_with(".features.jsonl")
}

/// The most frames a demo may have: 1,000,000 (over 9 hours at 30 Hz).
/// A larger count is a mistake, not a recording, and per-frame output
/// (`annotate --per-frame`) would be that many rows per atom.
pub const MAX_FRAMES: u32 = 1_000_000;

/// [`check_frames`] on a view.
pub fn check_view_frames(demo: &DemoView) -> Result<(), DemoError> {
    if demo.frames == 0 {
        return Err(DemoError::new("frames", "a demo needs at least one frame").expected("a positive number of observations").code(Code::DemoFrames));
    }
    if demo.frames > MAX_FRAMES {
        return Err(DemoError::new("frames", format!("{} frames is more than any recording: the limit is {MAX_FRAMES} (over 9 hours at 30 Hz)", demo.frames))
            .expected(format!("at most {MAX_FRAMES} frames"))
            .code(Code::DemoFrames));
    }
    let last = demo.frames - 1;
    let range = |field: &dyn Fn() -> String, start: u32, end: u32| -> Result<(), DemoError> {
        if start <= end && end <= last {
            return Ok(());
        }
        let field = field();
        if start > end {
            return Err(DemoError::new(field, format!("the range {start}..={end} is reversed"))
                .expected("start <= end")
                .hint("a segment covers frames start..=end, both inclusive")
                .code(Code::DemoFrames));
        }
        if end > last {
            return Err(DemoError::new(field, format!("frame {end} is past the last frame {last}"))
                .expected(format!("frames in 0..={last}"))
                .hint(format!("the demo has `\"frames\": {}`; frames are numbered from 0", demo.frames))
                .code(Code::DemoFrames));
        }
        Ok(())
    };
    for (i, s) in demo.segments.iter().enumerate() {
        range(&|| format!("segments[{i}]"), s.start, s.end)?;
        for (j, p) in demo.segment_primitives(s).into_iter().flatten().enumerate() {
            range(&|| format!("segments[{i}].primitives[{j}]"), p.start, p.end)?;
        }
    }
    for (j, p) in demo.top_primitives().iter().enumerate() {
        range(&|| format!("primitives[{j}]"), p.start, p.end)?;
    }
    Ok(())
}

/// Segments follow each other in time (a segment may start on the frame
/// where the previous one ends). Verification and annotation need this;
/// rough segments given to re-segmentation need not satisfy it.
pub fn check_order(demo: &DemoTrace) -> Result<(), DemoError> {
    check_view_order(&DemoView::of(demo))
}

/// [`check_order`] on a view.
pub fn check_view_order(demo: &DemoView) -> Result<(), DemoError> {
    for (i, w) in demo.segments.windows(2).enumerate() {
        if w[1].start < w[0].end {
            return Err(DemoError::new(
                format!("segments[{}].start", i + 1),
                format!("segment {} starts at frame {} before segment {i} ends at frame {}", i + 1, w[1].start, w[0].end),
            )
            .expected(format!("a start frame >= {}", w[0].end))
            .hint("segments must be in time order and may share only their boundary frame; re-segment rough annotations with `bladec segment --domain`")
            .code(Code::DemoOrder));
        }
    }
    Ok(())
}

/// An atom written as text, borrowing its names (compare them
/// case-insensitively).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AtomText<'a> {
    pub positive: bool,
    pub predicate: &'a str,
    pub args: Vec<&'a str>,
}

fn peel(s: &str) -> Option<&str> {
    s.trim().strip_prefix('(')?.strip_suffix(')')
}

/// Parses `(pred a b)` / `(not (pred a b))`; the error says what is wrong.
pub fn parse_atom_text(text: &str) -> Result<AtomText<'_>, String> {
    let bad = || format!("`{text}` is not an atom; write `(predicate arg ...)` or `(not (predicate arg ...))`");
    // Peel `(` ... `)` once (twice for `not`), then split on whitespace.
    let inner = peel(text).ok_or_else(bad)?;
    let trimmed = inner.trim_start();
    let (positive, inner) = match trimmed.split_once(|c: char| c.is_whitespace() || c == '(') {
        Some((head, _)) if head.eq_ignore_ascii_case("not") => (false, peel(&trimmed[3..]).ok_or_else(bad)?),
        _ => (true, inner),
    };
    if inner.contains(['(', ')']) {
        return Err(bad());
    }
    let mut words = inner.split_whitespace();
    let predicate = words.next().ok_or_else(bad)?;
    Ok(AtomText { positive, predicate, args: words.collect() })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_a_minimal_demo_and_keeps_optional_fields_out_of_the_output() {
        let d = parse_demo(r#"{"id":"d1","frames":10,"segments":[{"behavior":"open-drawer","args":["drawer"],"start":0,"end":9}]}"#).expect("valid");
        assert_eq!(d.segments[0].text(), "(open-drawer drawer)");
        let back = serde_json::to_string(&d).expect("serializes");
        assert_eq!(back, r#"{"id":"d1","frames":10,"segments":[{"behavior":"open-drawer","args":["drawer"],"start":0,"end":9}]}"#);
    }

    #[test]
    fn an_unmapped_segment_has_only_its_annotation_and_primitives() {
        let text = r#"{"id":"d","frames":10,"segments":[{"start":0,"end":9,"language":"lift_red_block_table","primitives":[{"name":"grasp","args":["red-block","table"],"start":0,"end":4}]}]}"#;
        let d = parse_demo(text).expect("no behavior is fine");
        assert!(!d.segments[0].is_mapped());
        assert_eq!(d.segments[0].language.as_deref(), Some("lift_red_block_table"));
        let back = serde_json::to_string(&d).expect("serializes");
        assert_eq!(back, text.replace(r#"{"start""#, r#"{"args":[],"start""#), "an unmapped segment is written back without `behavior`");
        assert_eq!(parse_view(text).expect("the scanner reads it too").to_trace(), d);
    }

    #[test]
    fn type_errors_name_the_field_and_the_expectation() {
        let e = parse_demo(r#"{"id":"d1","frames":10,"segments":[{"behavior":"b","args":[],"start":"zero","end":9}]}"#).expect_err("bad start");
        assert_eq!(e.field, "segments[0].start");
        assert_eq!(e.message, "invalid type: string \"zero\"");
        assert_eq!(e.expected.as_deref(), Some("u32"));
        assert_eq!(e.line, Some(1));
    }

    #[test]
    fn missing_fields_and_bad_ranges_are_located() {
        let e = parse_demo(r#"{"id":"d1","segments":[]}"#).expect_err("no frames");
        assert_eq!(e.message, "missing field `frames`");
        let e = parse_demo(r#"{"id":"d1","frames":5,"segments":[{"behavior":"b","start":3,"end":5}]}"#).expect_err("past the end");
        assert_eq!(e.field, "segments[0]");
        assert!(e.message.contains("past the last frame 4"), "{}", e.message);
        let e = parse_demo(r#"{"id":"d1","frames":5,"segments":[{"behavior":"b","start":3,"end":2}]}"#).expect_err("reversed");
        assert!(e.message.contains("reversed"));
    }

    #[test]
    fn overlapping_segments_are_out_of_order() {
        let d = parse_demo(
            r#"{"id":"d","frames":9,"segments":[{"behavior":"a","start":0,"end":4},{"behavior":"b","start":4,"end":6},{"behavior":"c","start":5,"end":8}]}"#,
        )
        .expect("ranges fine");
        let e = check_order(&d).expect_err("segment 2 overlaps segment 1");
        assert_eq!(e.field, "segments[2].start");
    }

    #[test]
    fn atom_texts() {
        assert_eq!(parse_atom_text("(is-on Red-Block  table)"), Ok(AtomText { positive: true, predicate: "is-on", args: vec!["Red-Block", "table"] }));
        assert_eq!(parse_atom_text(" ( not (lifted b) ) "), Ok(AtomText { positive: false, predicate: "lifted", args: vec!["b"] }));
        assert_eq!(parse_atom_text("(nothing b)"), Ok(AtomText { positive: true, predicate: "nothing", args: vec!["b"] }));
        assert!(parse_atom_text("lifted b").is_err());
        assert!(parse_atom_text("(and (p) (q))").is_err());
        assert!(parse_atom_text("()").is_err());
    }
}
