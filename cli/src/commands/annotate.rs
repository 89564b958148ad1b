//! `bladec annotate DOMAIN DEMOS... [-o labels.jsonl|.csv|.parquet] [--per-frame]
//! [--first-last-only]`: predicate annotation (Algorithm 2), in parallel
//! batches, written in input order through an atomic streaming writer.
//! Conflicting labels are reported on standard error and left out.
//!
//! Exit codes: 0 written; 1 a malformed demo (without `--keep-going`) or
//! domain errors; 2 an unreadable or unwritable file.

use super::demos::{self, Bad, Batch, PrintBad};
use super::label_parquet::LabelWriter;
use super::{EXIT_ERRORS, EXIT_OK, EXIT_USAGE};
use crate::args::OutFile;
use crate::atomic::AtomicFile;
use crate::Io;
use bladec_demo::{annotate_view, parse_view, Annotation, DomainIndex, Mode, Reuse};
use rayon::prelude::*;
use std::io::Write;
use std::path::PathBuf;

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LabelFormat {
    /// One JSON object per line: {"demo", "atom", "value", "start", "end"}.
    Jsonl,
    /// A header `demo,atom,value,start,end`, then one row per label.
    Csv,
    /// A Parquet file with those columns (needs `-o`), a row group per batch.
    Parquet,
}

pub struct AnnotateOptions {
    pub domain: PathBuf,
    pub demos: Vec<PathBuf>,
    pub problem: Option<PathBuf>,
    pub out: Option<OutFile>,
    /// `--out-format`; default from the output's extension.
    pub format: Option<LabelFormat>,
    pub per_frame: bool,
    pub first_last_only: bool,
    pub keep_going: bool,
    pub progress: bool,
}

/// Conflicts printed one by one before only their count is given.
const SHOWN_CONFLICTS: usize = 20;

pub fn run(o: &AnnotateOptions, io: &mut Io) -> u8 {
    let format = match (o.format, &o.out) {
        (Some(f), _) => f,
        (None, Some(p)) => match p.path().extension().and_then(|x| x.to_str()) {
            Some("csv") => LabelFormat::Csv,
            Some("jsonl") | Some("json") | None => LabelFormat::Jsonl,
            Some("parquet") => LabelFormat::Parquet,
            Some(other) => {
                let _ = writeln!(
                    io.err,
                    "error: cannot tell the label format from `.{other}`; use `--out-format jsonl`, `--out-format csv` or `--out-format parquet`"
                );
                return EXIT_USAGE;
            }
        },
        (None, None) => LabelFormat::Jsonl,
    };
    if format == LabelFormat::Parquet && o.out.is_none() {
        let _ = writeln!(io.err, "error: Parquet output is a binary file: give it a name with `-o labels.parquet`");
        return EXIT_USAGE;
    }
    let loaded = match demos::load(&o.domain, o.problem.as_deref(), io) {
        Ok(l) => l,
        Err(code) => return code,
    };
    let ix = DomainIndex::new(&loaded.domain, loaded.problem.as_ref());
    let files = match demos::collect(&o.demos, io) {
        Ok(f) => f,
        Err(code) => return code,
    };
    let mut inputs: Vec<&std::path::Path> = files.iter().map(PathBuf::as_path).collect();
    inputs.push(&o.domain);
    inputs.extend(o.problem.as_deref());
    if let Err(code) = super::refuse_output_among_inputs(o.out.as_ref(), &inputs, io) {
        return code;
    }
    let out_path = o.out.as_ref().map(OutFile::path);
    let mode = if o.first_last_only { Mode::FirstLastOnly } else { Mode::Propagate };
    let mut file = match out_path {
        Some(p) => match AtomicFile::create(p) {
            Ok(f) => Some(f),
            Err(e) => {
                let _ = writeln!(io.err, "error: cannot write `{}`: {e}", p.display());
                return EXIT_USAGE;
            }
        },
        None => None,
    };
    let mut parquet = None;
    if format == LabelFormat::Parquet {
        if let (Some(f), Some(p)) = (file.take(), out_path) {
            match LabelWriter::new(f) {
                Ok(w) => parquet = Some(w),
                Err(e) => return cannot_write(p, &e, io),
            }
        }
    }
    let mut buf: Vec<u8> = Vec::with_capacity(1 << 20);
    if format == LabelFormat::Csv {
        buf.extend_from_slice(b"demo,atom,value,start,end\n");
    }
    let (mut demos_done, mut rows, mut conflicts, mut skipped) = (0u64, 0u64, 0u64, 0u64);
    let progress = super::progress::Bar::new(o.progress, &files, "annotating");
    let per_frame = o.per_frame;
    let result = demos::batches(&files, io, |batch: &Batch, io| {
        let items = batch.items();
        let results: Vec<_> = items
            .par_iter()
            .map_init(Reuse::default, |reuse, it| {
                parse_view(it.text).and_then(|d| {
                    let ann = annotate_view(&ix, &d, mode, reuse)?;
                    let mut text = Vec::new();
                    // Parquet columns, and per-frame rows (which may be many
                    // more than the labels), are written in order below,
                    // streaming; ranges are rendered here, in parallel.
                    let n = if format == LabelFormat::Parquet || per_frame { 0 } else { write_rows(&mut text, &d.id, &ann, format, false, &mut |_| true) };
                    Ok((d.id.to_string(), ann, text, n))
                })
            })
            .collect();
        for (item, r) in items.iter().zip(results) {
            match r {
                Ok((id, ann, text, n)) => {
                    demos_done += 1;
                    rows += n;
                    for c in &ann.conflicts {
                        if conflicts < SHOWN_CONFLICTS as u64 {
                            let segs: Vec<String> = c.segments.iter().map(u32::to_string).collect();
                            let _ = writeln!(
                                io.err,
                                "warning: demo {id}: labels of {} disagree on frames {}..={} (segments {}); left out",
                                c.atom,
                                c.start,
                                c.end,
                                segs.join(", ")
                            );
                        }
                        conflicts += 1;
                    }
                    buf.extend_from_slice(&text);
                    if per_frame && format != LabelFormat::Parquet {
                        let mut failed = false;
                        rows += write_rows(&mut buf, &id, &ann, format, true, &mut |b| {
                            failed = failed || flush(b, file.as_mut(), io).is_err();
                            !failed
                        });
                        if failed {
                            return Err(EXIT_USAGE);
                        }
                    }
                    if let Some(w) = parquet.as_mut() {
                        let demo = LabelWriter::<AtomicFile>::demo_value(&id);
                        let mut failed = None;
                        rows += for_each_row(&ann, per_frame, |atom, value, start, end| {
                            if failed.is_none() {
                                failed = w.row(&demo, atom, value, start, end).err();
                            }
                        });
                        if let (Some(e), Some(p)) = (failed, out_path) {
                            return Err(cannot_write(p, &e, io));
                        }
                    }
                }
                Err(e) => {
                    let bad = Bad::new(item, e);
                    bad.print(io);
                    if !o.keep_going {
                        let _ = writeln!(io.err, "error: stopping at the first malformed demo (nothing written); `--keep-going` reports and skips such demos");
                        return Err(EXIT_ERRORS);
                    }
                    skipped += 1;
                }
            }
        }
        flush(&mut buf, file.as_mut(), io)?;
        if let (Some(w), Some(p)) = (parquet.as_mut(), out_path) {
            w.flush().map_err(|e| cannot_write(p, &e, io))?;
        }
        progress.advance(batch.len() as u64, batch.bytes());
        Ok(())
    });
    progress.finish();
    if let Err(code) = result {
        return code;
    }
    if let Err(code) = flush(&mut buf, file.as_mut(), io) {
        return code;
    }
    if let (Some(w), Some(p)) = (parquet, out_path) {
        match w.finish() {
            Ok(f) => file = Some(f),
            Err(e) => return cannot_write(p, &e, io),
        }
    }
    if let (Some(f), Some(p)) = (file, out_path) {
        if let Err(e) = f.commit() {
            let _ = writeln!(io.err, "error: cannot write `{}`: {e}", p.display());
            return EXIT_USAGE;
        }
    }
    if conflicts > SHOWN_CONFLICTS as u64 {
        let _ = writeln!(io.err, "warning: ... {} more conflicts", conflicts - SHOWN_CONFLICTS as u64);
    }
    let target = out_path.map_or("standard output".to_string(), |p| format!("`{}`", p.display()));
    let _ = writeln!(
        io.err,
        "Annotated {demos_done} demo{} ({}): {rows} label row{} to {target}, {conflicts} conflict{} left out{}",
        if demos_done == 1 { "" } else { "s" },
        if o.first_last_only { "first and last frames only" } else { "with propagation" },
        if rows == 1 { "" } else { "s" },
        if conflicts == 1 { "" } else { "s" },
        if skipped > 0 { format!(", {skipped} malformed demo(s) skipped") } else { String::new() }
    );
    EXIT_OK
}

fn cannot_write(path: &std::path::Path, e: &dyn std::fmt::Display, io: &mut Io) -> u8 {
    let _ = writeln!(io.err, "error: cannot write `{}`: {e}", path.display());
    EXIT_USAGE
}

fn flush(buf: &mut Vec<u8>, file: Option<&mut AtomicFile>, io: &mut Io) -> Result<(), u8> {
    let r = match file {
        Some(f) => f.write_all(buf),
        None => io.out.write_all(buf),
    };
    buf.clear();
    r.map_err(|e| {
        let _ = writeln!(io.err, "error: cannot write the labels: {e}");
        EXIT_USAGE
    })
}

/// Calls `row(atom, value, start, end)` for each output row of the demo:
/// its labels as ranges, or frame by frame (atoms in order within a frame)
/// with `per_frame`. Returns how many. Frame by frame is a sweep over the
/// frames with the labels active at each, so memory is the labels' and
/// not one entry per (frame, atom) row.
fn for_each_row(ann: &Annotation, per_frame: bool, mut row: impl FnMut(&str, bool, u32, u32)) -> u64 {
    let mut n = 0;
    if per_frame {
        // Labels by start frame; the active ones ordered as rows are within a frame.
        let mut by_start: Vec<usize> = (0..ann.labels.len()).collect();
        by_start.sort_unstable_by_key(|&k| ann.labels[k].start);
        let mut active: std::collections::BTreeSet<(&str, bool, usize)> = std::collections::BTreeSet::new();
        let mut ends: std::collections::BinaryHeap<std::cmp::Reverse<(u32, usize)>> = std::collections::BinaryHeap::new();
        let mut next = 0;
        let mut frame = by_start.first().map_or(0, |&k| ann.labels[k].start);
        while next < by_start.len() || !active.is_empty() {
            if active.is_empty() {
                frame = frame.max(ann.labels[by_start[next]].start);
            }
            while next < by_start.len() && ann.labels[by_start[next]].start <= frame {
                let l = &ann.labels[by_start[next]];
                active.insert((l.atom.as_str(), l.value, by_start[next]));
                ends.push(std::cmp::Reverse((l.end, by_start[next])));
                next += 1;
            }
            for &(atom, value, _) in &active {
                row(atom, value, frame, frame);
                n += 1;
            }
            while let Some(&std::cmp::Reverse((end, k))) = ends.peek() {
                if end > frame {
                    break;
                }
                ends.pop();
                active.remove(&(ann.labels[k].atom.as_str(), ann.labels[k].value, k));
            }
            match frame.checked_add(1) {
                Some(f) => frame = f,
                None => break,
            }
        }
    } else {
        for l in &ann.labels {
            row(&l.atom, l.value, l.start, l.end);
            n += 1;
        }
    }
    n
}

/// Text rows buffered before `spill` is asked to write them out.
const SPILL_BYTES: usize = 8 << 20;

/// Appends the demo's label rows as JSONL or CSV text; returns how many.
/// Past [`SPILL_BYTES`] the buffer is handed to `spill` (which writes and
/// empties it; `false` stops the rows).
fn write_rows(out: &mut Vec<u8>, demo: &str, ann: &Annotation, format: LabelFormat, per_frame: bool, spill: &mut dyn FnMut(&mut Vec<u8>) -> bool) -> u64 {
    let mut stopped = false;
    let demo_field = match format {
        LabelFormat::Csv => csv_field(demo),
        _ => serde_json::to_string(demo).unwrap_or_default(),
    };
    let mut digits = Digits([0; 10]);
    for_each_row(ann, per_frame, |atom, value, start, end| {
        if stopped {
            return;
        }
        // Built by hand: `write!` per row dominated annotation time.
        let v: &[u8] = if value { b"true" } else { b"false" };
        if format == LabelFormat::Csv {
            out.extend_from_slice(demo_field.as_bytes());
            out.push(b',');
            push_csv(out, atom);
            out.push(b',');
            out.extend_from_slice(v);
            out.push(b',');
            out.extend_from_slice(digits.of(start));
            out.push(b',');
            out.extend_from_slice(digits.of(end));
            out.push(b'\n');
        } else {
            out.extend_from_slice(b"{\"demo\":");
            out.extend_from_slice(demo_field.as_bytes());
            out.extend_from_slice(b",\"atom\":");
            push_json(out, atom);
            out.extend_from_slice(b",\"value\":");
            out.extend_from_slice(v);
            out.extend_from_slice(b",\"start\":");
            out.extend_from_slice(digits.of(start));
            out.extend_from_slice(b",\"end\":");
            out.extend_from_slice(digits.of(end));
            out.extend_from_slice(b"}\n");
        }
        if out.len() >= SPILL_BYTES && !spill(out) {
            stopped = true;
        }
    })
}

/// Decimal digits of a frame number, without allocating.
struct Digits([u8; 10]);

impl Digits {
    fn of(&mut self, mut n: u32) -> &[u8] {
        let mut i = self.0.len();
        loop {
            i -= 1;
            self.0[i] = b'0' + (n % 10) as u8;
            n /= 10;
            if n == 0 {
                return &self.0[i..];
            }
        }
    }
}

/// Appends `s` as a JSON string, without allocating for plain names.
fn push_json(out: &mut Vec<u8>, s: &str) {
    if s.bytes().any(|b| b == b'"' || b == b'\\' || b < 0x20) {
        out.extend_from_slice(json_str(s).as_bytes());
    } else {
        out.push(b'"');
        out.extend_from_slice(s.as_bytes());
        out.push(b'"');
    }
}

/// Appends `s` as a CSV field, without allocating for plain names.
fn push_csv(out: &mut Vec<u8>, s: &str) {
    if s.contains([',', '"', '\n', '\r']) {
        out.extend_from_slice(csv_field(s).as_bytes());
    } else {
        out.extend_from_slice(s.as_bytes());
    }
}

/// A JSON string; atoms are almost always plain names, so skip serde then.
fn json_str(s: &str) -> String {
    if s.bytes().any(|b| b == b'"' || b == b'\\' || b < 0x20) {
        serde_json::to_string(s).unwrap_or_default()
    } else {
        format!("\"{s}\"")
    }
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn per_frame_rows_are_the_labels_expanded_in_frame_and_atom_order() {
        use bladec_demo::Label;
        let label = |atom: &str, value, start, end| Label { atom: atom.into(), value, start, end };
        let ann = Annotation {
            labels: vec![label("(b)", true, 2, 5), label("(a)", false, 0, 3), label("(c)", true, 9, 9), label("(a)", true, 4, 4), label("(b)", false, 7, 8)],
            ..Annotation::default()
        };
        let mut swept = Vec::new();
        let n = for_each_row(&ann, true, |a, v, s, e| swept.push((s, a.to_string(), v, e)));
        let mut naive: Vec<(u32, String, bool, u32)> =
            ann.labels.iter().flat_map(|l| (l.start..=l.end).map(move |f| (f, l.atom.clone(), l.value, f))).collect();
        naive.sort();
        assert_eq!(swept, naive);
        assert_eq!(n as usize, naive.len());
    }

    #[test]
    fn digits_and_escaping() {
        let mut d = Digits([0; 10]);
        for n in [0u32, 7, 10, 123, u32::MAX] {
            assert_eq!(d.of(n), n.to_string().as_bytes());
        }
        assert_eq!(json_str("(p a)"), "\"(p a)\"");
        assert_eq!(json_str("(p \"a\")"), "\"(p \\\"a\\\")\"");
        assert_eq!(csv_field("(p a,b)"), "\"(p a,b)\"");
        assert_eq!(csv_field("x"), "x");
        for s in ["(p a)", "(p \"a\")", "(p a,b)", "x\ny"] {
            let (mut j, mut c) = (Vec::new(), Vec::new());
            push_json(&mut j, s);
            push_csv(&mut c, s);
            assert_eq!((j, c), (json_str(s).into_bytes(), csv_field(s).into_bytes()), "{s}");
        }
    }
}
