//! Automatic predicate annotation (the paper's Algorithm 2): frame labels
//! for ground atoms, from the behaviors' preconditions and effects.
//!
//! Frame 0 starts all unknown. At the start frame of segment t its
//! precondition literals are labelled, and so are the negations of its
//! (sure) effect literals; at its end frame its effect literals are
//! labelled, and each such label is carried forward until a later
//! behavior's effect may alter that atom (the label then holds up to and
//! including that behavior's start frame), or to the last frame. Labels
//! that disagree on the same atom and frame are reported as conflicts and
//! left out. [`Mode::FirstLastOnly`] is the paper's ablation baseline:
//! labels only on each segment's first and last frame, no propagation.

use super::episode::Episode;
use super::format::{check_view_order, DemoError, DemoTrace};
use super::view::DemoView;
use super::world::{resolve_view, DomainIndex, FxMap, Reuse};
use serde::Serialize;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Mode {
    #[default]
    Propagate,
    FirstLastOnly,
}

/// `atom` has `value` on frames `start..=end`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Label {
    pub atom: String,
    pub value: bool,
    pub start: u32,
    pub end: u32,
}

/// Labels of both values on `atom` over frames `start..=end`, coming from
/// these segments; excluded from the output.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Conflict {
    pub atom: String,
    pub start: u32,
    pub end: u32,
    pub segments: Vec<u32>,
}

#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Annotation {
    /// Sorted by start frame, then atom, then end frame; no two labels of
    /// an atom overlap or touch with the same value.
    pub labels: Vec<Label>,
    pub conflicts: Vec<Conflict>,
}

#[derive(Clone, Copy, Debug)]
struct Raw {
    atom: u32,
    value: bool,
    start: u32,
    end: u32,
    segment: u32,
}

pub fn annotate_demo(ix: &DomainIndex, demo: &DemoTrace, mode: Mode) -> Result<Annotation, DemoError> {
    annotate_demo_with(ix, demo, mode, &mut Reuse::default())
}

/// [`annotate_demo`], reusing the previous demo's world when the objects
/// are the same (one [`Reuse`] per thread).
pub fn annotate_demo_with(ix: &DomainIndex, demo: &DemoTrace, mode: Mode, reuse: &mut Reuse) -> Result<Annotation, DemoError> {
    annotate_view(ix, &DemoView::of(demo), mode, reuse)
}

/// [`annotate_demo_with`] on a view (what the CLI reads demos into).
pub fn annotate_view(ix: &DomainIndex, demo: &DemoView, mode: Mode, reuse: &mut Reuse) -> Result<Annotation, DemoError> {
    check_view_order(demo)?;
    let resolved = resolve_view(ix, demo, reuse)?;
    let (mut ep, calls) = Episode::new(ix, resolved);
    let mut raw: Vec<Raw> = Vec::new();
    // atom -> (value, first frame, segment) of an effect label being carried.
    let mut carried: FxMap<u32, (bool, u32, u32)> = FxMap::default();
    for (i, call) in calls.iter().enumerate() {
        let (index, seg) = (i as u32, &demo.segments[i]);
        ep.step(index, call);
        let step = &ep.last;
        for lit in &step.literals {
            raw.push(Raw { atom: lit.atom, value: lit.value, start: seg.start, end: seg.start, segment: index });
        }
        for &(atom, outcome) in &step.effects {
            if let Some(v) = outcome {
                raw.push(Raw { atom, value: !v, start: seg.start, end: seg.start, segment: index });
            }
            if let Some((value, from, by)) = carried.remove(&atom) {
                raw.push(Raw { atom, value, start: from, end: seg.start, segment: by });
            }
        }
        for &(atom, outcome) in &step.effects {
            let Some(value) = outcome else { continue };
            match mode {
                Mode::Propagate => {
                    carried.insert(atom, (value, seg.end, index));
                }
                Mode::FirstLastOnly => raw.push(Raw { atom, value, start: seg.end, end: seg.end, segment: index }),
            }
        }
    }
    let last = demo.frames - 1;
    raw.extend(carried.into_iter().map(|(atom, (value, from, segment))| Raw { atom, value, start: from, end: last, segment }));

    let mut out = Annotation::default();
    raw.sort_by_key(|r| (r.atom, r.start, r.end));
    for group in raw.chunk_by(|a, b| a.atom == b.atom) {
        let text = ep.world.atom_text(ix, group[0].atom);
        resolve_atom(&text, group, &mut out);
    }
    out.labels.sort_by(|a, b| (a.start, &a.atom, a.end).cmp(&(b.start, &b.atom, b.end)));
    out.conflicts.sort_by(|a, b| (a.start, &a.atom).cmp(&(b.start, &b.atom)));
    reuse.recycle(ep.into_world());
    Ok(out)
}

/// Splits one atom's intervals at every boundary, drops the pieces labelled
/// both ways, and merges what remains into maximal runs.
fn resolve_atom(atom: &str, group: &[Raw], out: &mut Annotation) {
    // The common case: one value throughout; merge the (sorted) intervals.
    if group.iter().all(|r| r.value == group[0].value) {
        let value = group[0].value;
        let (mut start, mut end) = (group[0].start, group[0].end);
        for r in &group[1..] {
            if r.start <= end + 1 {
                end = end.max(r.end);
            } else {
                out.labels.push(Label { atom: atom.to_string(), value, start, end });
                (start, end) = (r.start, r.end);
            }
        }
        out.labels.push(Label { atom: atom.to_string(), value, start, end });
        return;
    }
    let mut cuts: Vec<u32> = group.iter().flat_map(|r| [r.start, r.end + 1]).collect();
    cuts.sort_unstable();
    cuts.dedup();
    // (start, end, Some(value) | None = conflict, segments)
    let mut pieces: Vec<(u32, u32, Option<bool>, Vec<u32>)> = Vec::new();
    for w in cuts.windows(2) {
        let (lo, hi) = (w[0], w[1] - 1);
        let covers = |r: &&Raw| r.start <= lo && hi <= r.end;
        let (mut t, mut f, mut any) = (false, false, false);
        for r in group.iter().filter(covers) {
            any = true;
            t |= r.value;
            f |= !r.value;
        }
        if !any {
            continue;
        }
        let value = if t && f { None } else { Some(t) };
        let mut segs: Vec<u32> = if value.is_none() { group.iter().filter(covers).map(|r| r.segment).collect() } else { Vec::new() };
        segs.sort_unstable();
        segs.dedup();
        match pieces.last_mut() {
            Some(last) if last.1 + 1 == lo && last.2 == value => {
                last.1 = hi;
                for s in segs {
                    if !last.3.contains(&s) {
                        last.3.push(s);
                    }
                }
                last.3.sort_unstable();
            }
            _ => pieces.push((lo, hi, value, segs)),
        }
    }
    for (start, end, value, segments) in pieces {
        match value {
            Some(value) => out.labels.push(Label { atom: atom.to_string(), value, start, end }),
            None => out.conflicts.push(Conflict { atom: atom.to_string(), start, end, segments }),
        }
    }
}
