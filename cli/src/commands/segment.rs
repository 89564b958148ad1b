//! `bladec segment [STREAM] [--domain D --demo DEMO] [-o OUT]`:
//! temporal segmentation of a proprioception stream (CSV or JSONL) into
//! contact primitives, written as a demo with a top-level `primitives`
//! list; with `--domain` and `--demo`, re-segmentation of the demo's rough
//! segments onto the primitives that match each behavior's body (the
//! stream's primitives when STREAM is given, else the demo's own).
//!
//! Exit codes: 0 done; 1 a malformed input, or a segment that no run of
//! primitives matches (the demo is still written, that segment unchanged);
//! 2 usage or IO errors.

use super::demos::{self, Bad, Item};
use super::{EXIT_ERRORS, EXIT_OK, EXIT_USAGE};
use crate::Io;
use bladec_compiler::demo::proprio::{parse_csv, parse_jsonl};
use bladec_compiler::demo::resegment::resegment;
use bladec_compiler::demo::segment::{segment, Thresholds};
use bladec_compiler::demo::{parse_demo, DemoTrace, DomainIndex, PrimitiveCall};
use std::path::PathBuf;

pub struct SegmentOptions {
    pub stream: Option<PathBuf>,
    pub domain: Option<PathBuf>,
    pub demo: Option<PathBuf>,
    pub out: Option<PathBuf>,
    pub id: Option<String>,
    pub thresholds: Thresholds,
}

fn read(path: &PathBuf, io: &mut Io) -> Result<String, u8> {
    std::fs::read_to_string(path).map_err(|e| {
        let _ = writeln!(io.err, "error: cannot read `{}`: {e}", path.display());
        EXIT_USAGE
    })
}

pub fn run(o: &SegmentOptions, io: &mut Io) -> u8 {
    if o.domain.is_some() != o.demo.is_some() {
        let _ = writeln!(io.err, "error: re-segmentation needs both `--domain` and `--demo`");
        return EXIT_USAGE;
    }
    if o.stream.is_none() && o.demo.is_none() {
        let _ = writeln!(io.err, "error: give a proprioception stream to segment, or `--domain` and `--demo` to re-segment");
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
            let id = o.id.clone().or_else(|| o.stream.as_ref().and_then(|p| p.file_stem()).map(|s| s.to_string_lossy().into_owned())).unwrap_or_else(|| "demo".into());
            (DemoTrace { id, frames, objects: None, init: vec![], segments: vec![], primitives }, EXIT_OK)
        }
    };
    let mut text = serde_json::to_string_pretty(&doc).unwrap_or_default();
    text.push('\n');
    match &o.out {
        Some(p) => {
            if let Err(e) = crate::atomic::write(p, text.as_bytes()) {
                let _ = writeln!(io.err, "error: cannot write `{}`: {e}", p.display());
                return EXIT_USAGE;
            }
        }
        None => {
            let _ = io.out.write_all(text.as_bytes());
        }
    }
    code
}
