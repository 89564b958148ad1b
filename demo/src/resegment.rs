//! Re-segmentation by body (paper, appendix "Temporal Segmentation"):
//! rough language-annotated segments are moved onto the contiguous run of
//! primitives that matches their behavior's `:body`.
//!
//! For each segment, in order, every run of the demo's primitives that has
//! the body's primitives, with arguments that unify with the segment's
//! (an argument left out on either side matches anything), is a candidate;
//! the one overlapping the rough window most wins (the earliest on a tie),
//! and runs never go back in time or share primitives. The segment then
//! spans its run's frames and carries its primitives. E.g. "lift the red
//! block" annotated over `move-to, grasp, move, place` becomes the
//! `grasp, move` of `lift-block-table`'s body.

use super::format::{DemoError, DemoTrace, PrimitiveCall};
use super::world::DomainIndex;
use bladec_compiler::ir::Term;
use serde::Serialize;

/// A segment that kept its rough boundaries, and why.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Unmatched {
    pub segment: u32,
    pub behavior: String,
    pub reason: String,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Resegmented {
    pub demo: DemoTrace,
    pub unmatched: Vec<Unmatched>,
}

/// Re-segments `demo` over `primitives` (the demo's own stream when empty).
pub fn resegment(ix: &DomainIndex, demo: &DemoTrace, primitives: &[PrimitiveCall]) -> Result<Resegmented, DemoError> {
    let stream: &[PrimitiveCall] = if primitives.is_empty() { &demo.primitives } else { primitives };
    if stream.is_empty() {
        return Err(DemoError::new("primitives", "there is no primitive stream to re-segment over")
            .hint("give the demo a top-level `primitives` list, or a proprioception stream to segment"));
    }
    let domain = ix.domain;
    let mut out = demo.clone();
    out.primitives = stream.to_vec();
    let mut unmatched = Vec::new();
    let mut cursor = 0usize;
    for (i, seg) in demo.segments.iter().enumerate() {
        let Some(a) = ix.action(&seg.behavior) else {
            return Err(ix.unknown_action(format!("segments[{i}].behavior"), &seg.behavior));
        };
        let action = &domain.actions[a.index()];
        let miss = |reason: String| Unmatched { segment: i as u32, behavior: ix.action_name(a), reason };
        let Some(body) = &action.body else {
            unmatched.push(miss("the behavior has no :body".into()));
            continue;
        };
        // The body's steps: primitive name and, per argument, the object it must be.
        let steps: Vec<(String, Vec<Option<String>>)> = body
            .steps
            .iter()
            .map(|s| {
                let name = domain.name_of(domain.primitives.primitives[s.primitive.index()].name).to_ascii_lowercase();
                let args = s
                    .args
                    .iter()
                    .map(|t| match *t {
                        Term::Var(v) => seg.args.get(v.index()).filter(|_| v.index() < action.arity as usize).map(|s| s.to_ascii_lowercase()),
                        Term::Object(o) => domain.constants.get(o.index()).map(|c| domain.name_of(c.name).to_ascii_lowercase()),
                    })
                    .collect();
                (name, args)
            })
            .collect();
        let n = steps.len();
        let fits = |j: usize| {
            steps.iter().zip(&stream[j..j + n]).all(|((name, args), p)| {
                p.name.eq_ignore_ascii_case(name) && args.iter().zip(&p.args).all(|(want, got)| want.as_ref().is_none_or(|w| got.eq_ignore_ascii_case(w)))
            })
        };
        let overlap = |j: usize| {
            let (lo, hi) = (stream[j].start.max(seg.start), stream[j + n - 1].end.min(seg.end));
            if lo <= hi {
                hi - lo + 1
            } else {
                0
            }
        };
        let best = (cursor..=stream.len().saturating_sub(n))
            .filter(|&j| j + n <= stream.len() && fits(j))
            .map(|j| (overlap(j), j))
            .filter(|&(o, _)| o > 0)
            .max_by_key(|&(o, j)| (o, std::cmp::Reverse(j)));
        match best {
            Some((_, j)) => {
                let s = &mut out.segments[i];
                s.start = stream[j].start;
                s.end = stream[j + n - 1].end;
                s.primitives = Some(stream[j..j + n].to_vec());
                cursor = j + n;
            }
            None => {
                let body_text: Vec<String> = steps
                    .iter()
                    .map(|(name, args)| super::format::call_text(name, &args.iter().map(|a| a.clone().unwrap_or_else(|| "_".into())).collect::<Vec<_>>()))
                    .collect();
                unmatched.push(miss(format!("no run of primitives (then {}) overlaps frames {}..={}", body_text.join(" "), seg.start, seg.end)));
            }
        }
    }
    Ok(Resegmented { demo: out, unmatched })
}
