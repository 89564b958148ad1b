//! `bladec segment [STREAM] [--domain D --demo DEMO] [-o OUT]`:
//! temporal segmentation of a proprioception stream (CSV or JSONL) into
//! contact primitives, written as a demo with a top-level `primitives`
//! list; with `--domain` and `--demo`, re-segmentation of the demo's rough
//! segments onto the primitives that match each behavior's body (the
//! stream's primitives when STREAM is given, else the demo's own).
//!
//! With `--reference DEMO`, the segmentation is scored against the demo's
//! primitives instead of printed (`-o` still writes it): name agreement,
//! argument agreement and boundary error (`docs/demos.md`), and the
//! alignment's disagreements; `--format json` for the same as one object.
//!
//! Exit codes: 0 done; 1 a malformed input, a reference without
//! primitives, or a segment that no run of primitives matches (the demo is
//! still written, that segment unchanged); 2 usage or IO errors.

use super::demos::{self, Bad, Item, PrintBad};
use super::{EXIT_ERRORS, EXIT_OK, EXIT_USAGE};
use crate::args::OutFile;
use crate::{Format, Io};
use bladec_demo::agreement::{compare, Comparison, Step};
use bladec_demo::proprio::{parse_csv, parse_jsonl};
use bladec_demo::resegment::resegment;
use bladec_demo::segment::{segment, Thresholds};
use bladec_demo::{parse_demo, DemoTrace, DomainIndex, PrimitiveCall};
use std::path::PathBuf;

pub struct SegmentOptions {
    pub stream: Option<PathBuf>,
    pub domain: Option<PathBuf>,
    pub demo: Option<PathBuf>,
    pub out: Option<OutFile>,
    pub id: Option<String>,
    pub thresholds: Thresholds,
    pub reference: Option<PathBuf>,
    pub format: Format,
}

fn read(path: &std::path::Path, io: &mut Io) -> Result<String, u8> {
    crate::files::read_text(path).map_err(|e| {
        let _ = writeln!(io.err, "error: {e}");
        EXIT_USAGE
    })
}

pub fn run(o: &SegmentOptions, io: &mut Io) -> u8 {
    let inputs: Vec<&std::path::Path> = [&o.stream, &o.domain, &o.demo, &o.reference].into_iter().flatten().map(PathBuf::as_path).collect();
    if let Err(code) = super::refuse_output_among_inputs(o.out.as_ref(), &inputs, io) {
        return code;
    }
    if o.domain.is_some() != o.demo.is_some() {
        let _ = writeln!(io.err, "error: re-segmentation needs both `--domain` and `--demo`");
        return EXIT_USAGE;
    }
    if o.stream.is_none() && o.demo.is_none() {
        let _ = writeln!(io.err, "error: give a proprioception stream to segment, or `--domain` and `--demo` to re-segment");
        return EXIT_USAGE;
    }
    if o.reference.is_some() && o.stream.is_none() {
        let _ = writeln!(io.err, "error: `--reference` scores a segmentation: give the proprioception stream to segment");
        return EXIT_USAGE;
    }
    let mut primitives: Vec<PrimitiveCall> = Vec::new();
    let mut frames = 0;
    if let Some(path) = &o.stream {
        let text = match read(path, io) {
            Ok(t) => t,
            Err(c) => return c,
        };
        let parsed = if path.extension().is_some_and(|x| x == "jsonl" || x == "json") { parse_jsonl(&text) } else { parse_csv(&text) };
        let name = path.display().to_string();
        let item = Item { file: &name, line: Some(1), text: "" };
        let rows = match parsed.and_then(|rows| segment(&rows, &o.thresholds).map(|p| (rows, p))) {
            Ok((rows, p)) => {
                frames = rows.last().map_or(0, |r| r.t + 1);
                p
            }
            Err(e) => {
                Bad::new(&item, e).print(io);
                return EXIT_ERRORS;
            }
        };
        primitives = rows;
    }
    let (doc, code) = match (&o.domain, &o.demo) {
        (Some(domain), Some(demo_path)) => {
            let loaded = match demos::load(domain, None, io) {
                Ok(l) => l,
                Err(c) => return c,
            };
            let ix = DomainIndex::new(&loaded.domain, None);
            let text = match read(demo_path, io) {
                Ok(t) => t,
                Err(c) => return c,
            };
            let name = demo_path.display().to_string();
            let item = Item { file: &name, line: None, text: &text };
            let result = parse_demo(item.text).and_then(|d| resegment(&ix, &d, &primitives));
            let r = match result {
                Ok(r) => r,
                Err(e) => {
                    Bad::new(&item, e).print(io);
                    return EXIT_ERRORS;
                }
            };
            for u in &r.unmatched {
                let _ = writeln!(io.err, "warning: segment {} ({}) keeps its boundaries: {}", u.segment, u.behavior, u.reason);
            }
            let code = if r.unmatched.is_empty() { EXIT_OK } else { EXIT_ERRORS };
            (r.demo, code)
        }
        _ => {
            let id =
                o.id.clone()
                    .or_else(|| o.stream.as_ref().and_then(|p| p.file_stem()).map(|s| s.to_string_lossy().into_owned()))
                    .unwrap_or_else(|| "demo".into());
            (DemoTrace { id, frames, objects: None, init: vec![], segments: vec![], primitives }, EXIT_OK)
        }
    };
    let mut text = serde_json::to_string_pretty(&doc).unwrap_or_default();
    text.push('\n');
    match o.out.as_ref().map(OutFile::path) {
        Some(p) => {
            if let Err(e) = crate::atomic::write(p, text.as_bytes()) {
                let _ = writeln!(io.err, "error: cannot write `{}`: {e}", p.display());
                return EXIT_USAGE;
            }
        }
        None if o.reference.is_none() => {
            let _ = io.out.write_all(text.as_bytes());
        }
        None => {}
    }
    match (&o.reference, &o.stream) {
        (Some(r), Some(stream)) => score(r, stream, &doc.primitives, o.format, io),
        _ => code,
    }
}

/// `--reference`: the segmentation against the reference demo's primitives.
fn score(path: &std::path::Path, stream: &std::path::Path, segmented: &[PrimitiveCall], format: Format, io: &mut Io) -> u8 {
    let text = match read(path, io) {
        Ok(t) => t,
        Err(c) => return c,
    };
    let name = path.display().to_string();
    let item = Item { file: &name, line: None, text: &text };
    let reference = match parse_demo(item.text) {
        Ok(d) => d,
        Err(e) => {
            Bad::new(&item, e).print(io);
            return EXIT_ERRORS;
        }
    };
    let prims: Vec<PrimitiveCall> = if reference.primitives.is_empty() {
        reference.segments.iter().flat_map(|s| s.primitives.iter().flatten().cloned()).collect()
    } else {
        reference.primitives.clone()
    };
    if prims.is_empty() {
        let _ = writeln!(io.err, "error: {name}: the reference demo `{}` has no primitives to compare with", reference.id);
        let _ = writeln!(io.err, "  = hint: give it a top-level `primitives` list (as `bladec sim demos` writes) or `primitives` in its segments");
        return EXIT_ERRORS;
    }
    let c = compare(&prims, segmented);
    match format {
        Format::Json => {
            let v = serde_json::json!({
                "stream": stream.display().to_string(),
                "reference": name,
                "demo": reference.id,
                "agreement": c.agreement.to_json(),
                "alignment": alignment_json(&c, &prims, segmented),
            });
            let _ = writeln!(io.out, "{}", serde_json::to_string_pretty(&v).unwrap_or_default());
        }
        Format::Human => human(&c, &prims, segmented, stream, &name, io),
    }
    EXIT_OK
}

fn at(p: &PrimitiveCall) -> String {
    format!("{}@{}-{}", p.text(), p.start, p.end)
}

fn alignment_json(c: &Comparison, r: &[PrimitiveCall], s: &[PrimitiveCall]) -> serde_json::Value {
    let side = |p: &PrimitiveCall| serde_json::json!({"primitive": p.text(), "start": p.start, "end": p.end});
    c.alignment
        .iter()
        .map(|step| match *step {
            Step::Match { r: i, s: j } => serde_json::json!({"op": "match", "reference": side(&r[i]), "segmented": side(&s[j])}),
            Step::Substitute { r: i, s: j } => serde_json::json!({"op": "substitute", "reference": side(&r[i]), "segmented": side(&s[j])}),
            Step::Missing { r: i } => serde_json::json!({"op": "missing", "reference": side(&r[i])}),
            Step::Extra { s: j } => serde_json::json!({"op": "extra", "segmented": side(&s[j])}),
        })
        .collect()
}

fn human(c: &Comparison, r: &[PrimitiveCall], s: &[PrimitiveCall], stream: &std::path::Path, reference: &str, io: &mut Io) {
    let a = &c.agreement;
    let _ = writeln!(io.out, "{} against {reference}", stream.display());
    let _ = writeln!(
        io.out,
        "  names       {:.3}  (edit distance {} over {} reference and {} segmented primitives)",
        a.name_agreement(),
        a.edit_distance,
        a.reference,
        a.segmented
    );
    let _ = writeln!(
        io.out,
        "  arguments   {:.3}  ({} of {} reference arguments of matched primitives)",
        a.argument_agreement(),
        a.arguments_agreeing,
        a.arguments
    );
    let _ = writeln!(
        io.out,
        "  boundaries  {:.2} frames mean error, {} max, {} of {} exact",
        a.mean_boundary_error(),
        a.max_boundary_error,
        a.exact_boundaries,
        a.boundaries
    );
    for step in &c.alignment {
        let line = match *step {
            Step::Match { r: i, s: j } if r[i].args != s[j].args || r[i].start != s[j].start || r[i].end != s[j].end => {
                format!("  differs     {} segmented as {}", at(&r[i]), at(&s[j]))
            }
            Step::Match { .. } => continue,
            Step::Substitute { r: i, s: j } => format!("  substituted {} segmented as {}", at(&r[i]), at(&s[j])),
            Step::Missing { r: i } => format!("  missing     {}", at(&r[i])),
            Step::Extra { s: j } => format!("  extra       {}", at(&s[j])),
        };
        let _ = writeln!(io.out, "{line}");
    }
}
