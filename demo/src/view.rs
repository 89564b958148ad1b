//! A demo as verification and annotation read it: every name in one arena
//! of strings borrowed from the JSON text (owned only where the text
//! escapes a character or the demo came through the serde path), so that
//! reading a demo allocates a handful of vectors instead of a string per
//! name. [`DemoView::of`] borrows an owned [`DemoTrace`]; `scan` builds a
//! view straight from JSON text.

use super::format::{DemoTrace, PrimitiveCall, Segment};
use std::borrow::Cow;
use std::ops::Range;

/// A range of indices into one of the view's arenas.
pub type Ix = Range<u32>;

/// One segment; its strings are indices into the view's arena.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SegmentView {
    pub behavior: u32,
    pub args: Ix,
    pub start: u32,
    pub end: u32,
    pub language: Option<u32>,
    /// Indices into the view's primitives.
    pub primitives: Option<Ix>,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PrimitiveView {
    pub name: u32,
    pub args: Ix,
    pub start: u32,
    pub end: u32,
}

/// A demo trace over an arena of strings.
#[derive(Clone, Debug, Default)]
pub struct DemoView<'a> {
    pub id: Cow<'a, str>,
    pub frames: u32,
    /// `(name, type)` pairs back to back in the arena, sorted by name with
    /// each name once (the last one written wins), as a JSON object read
    /// into a `BTreeMap` is.
    pub(crate) objects: Option<Ix>,
    pub(crate) init: Ix,
    pub segments: Vec<SegmentView>,
    /// The segments' primitives and the top-level stream.
    pub(crate) primitives: Vec<PrimitiveView>,
    /// The top-level stream, in `primitives`.
    pub(crate) top: Ix,
    pub(crate) strs: Vec<Cow<'a, str>>,
}

fn range(r: &Ix) -> Range<usize> {
    r.start as usize..r.end as usize
}

impl<'a> DemoView<'a> {
    pub fn str(&self, i: u32) -> &str {
        &self.strs[i as usize]
    }

    pub fn strs(&self, r: &Ix) -> &[Cow<'a, str>] {
        &self.strs[range(r)]
    }

    /// `(name, type)` of each object, sorted by name; `None` when the demo
    /// lists no objects.
    pub fn objects(&self) -> Option<impl ExactSizeIterator<Item = (&str, &str)> + '_> {
        let r = self.objects.as_ref()?;
        Some(self.strs[range(r)].chunks_exact(2).map(|p| (&*p[0], &*p[1])))
    }

    pub fn init(&self) -> &[Cow<'a, str>] {
        self.strs(&self.init)
    }

    pub fn behavior(&self, s: &SegmentView) -> &str {
        self.str(s.behavior)
    }

    pub fn args(&self, s: &SegmentView) -> &[Cow<'a, str>] {
        self.strs(&s.args)
    }

    /// The segment's own primitives, when it lists them.
    pub fn segment_primitives(&self, s: &SegmentView) -> Option<&[PrimitiveView]> {
        s.primitives.as_ref().map(|r| &self.primitives[range(r)])
    }

    /// The demo's top-level primitive stream.
    pub fn top_primitives(&self) -> &[PrimitiveView] {
        &self.primitives[range(&self.top)]
    }

    pub fn prim_name(&self, p: &PrimitiveView) -> &str {
        self.str(p.name)
    }

    pub fn prim_args(&self, p: &PrimitiveView) -> &[Cow<'a, str>] {
        self.strs(&p.args)
    }

    /// `(lift-block-table red-block table)`, lowercase.
    pub fn segment_text(&self, s: &SegmentView) -> String {
        call_text(self.behavior(s), self.args(s))
    }

    /// `(grasp red-block table)`, lowercase.
    pub fn prim_text(&self, p: &PrimitiveView) -> String {
        call_text(self.prim_name(p), self.prim_args(p))
    }

    pub(crate) fn push(&mut self, s: Cow<'a, str>) -> u32 {
        self.strs.push(s);
        self.strs.len() as u32 - 1
    }

    pub(crate) fn mark(&self) -> u32 {
        self.strs.len() as u32
    }

    /// Ends the objects, written as `(name, type)` pairs from arena index
    /// `from` to the end: orders them by name and keeps the last of equal
    /// names, as reading a JSON object into a `BTreeMap` does.
    pub(crate) fn close_objects(&mut self, from: u32) {
        let tail = &self.strs[from as usize..];
        let sorted = tail.chunks_exact(2).zip(tail.chunks_exact(2).skip(1)).all(|(a, b)| a[0] < b[0]);
        if !sorted {
            let mut pairs: Vec<(Cow<'a, str>, Cow<'a, str>)> = Vec::with_capacity(tail.len() / 2);
            let mut it = self.strs.drain(from as usize..);
            while let (Some(n), Some(t)) = (it.next(), it.next()) {
                pairs.push((n, t));
            }
            drop(it);
            // Stable, so that of equal names the last written stays last.
            pairs.sort_by(|a, b| a.0.cmp(&b.0));
            let mut i = 0;
            while i < pairs.len() {
                if i + 1 < pairs.len() && pairs[i].0 == pairs[i + 1].0 {
                    i += 1;
                    continue;
                }
                let (n, t) = std::mem::take(&mut pairs[i]);
                self.strs.push(n);
                self.strs.push(t);
                i += 1;
            }
        }
        self.objects = Some(from..self.mark());
    }

    /// A view borrowing an owned trace.
    pub fn of(trace: &'a DemoTrace) -> DemoView<'a> {
        let mut v = DemoView { id: Cow::Borrowed(&trace.id), frames: trace.frames, ..DemoView::default() };
        v.fill(
            trace.objects.as_ref().map(|o| o.iter().map(|(a, b)| (Cow::Borrowed(a.as_str()), Cow::Borrowed(b.as_str())))),
            trace.init.iter().map(|s| Cow::Borrowed(s.as_str())),
            trace.segments.iter().map(|s| SegmentParts {
                behavior: Cow::Borrowed(&s.behavior),
                args: s.args.iter().map(|a| Cow::Borrowed(a.as_str())).collect(),
                start: s.start,
                end: s.end,
                language: s.language.as_deref().map(Cow::Borrowed),
                primitives: s.primitives.as_ref().map(|ps| ps.iter().map(borrow_prim).collect()),
            }),
            trace.primitives.iter().map(borrow_prim),
        );
        v
    }

    /// A view owning the strings of a trace (the serde path's result).
    pub fn from_trace(trace: DemoTrace) -> DemoView<'static> {
        let mut v = DemoView { id: Cow::Owned(trace.id), frames: trace.frames, ..DemoView::default() };
        v.fill(
            trace.objects.map(|o| o.into_iter().map(|(a, b)| (Cow::Owned(a), Cow::Owned(b)))),
            trace.init.into_iter().map(Cow::Owned),
            trace.segments.into_iter().map(|s| SegmentParts {
                behavior: Cow::Owned(s.behavior),
                args: s.args.into_iter().map(Cow::Owned).collect(),
                start: s.start,
                end: s.end,
                language: s.language.map(Cow::Owned),
                primitives: s.primitives.map(|ps| ps.into_iter().map(own_prim).collect()),
            }),
            trace.primitives.into_iter().map(own_prim),
        );
        v
    }

    fn fill(
        &mut self,
        objects: Option<impl Iterator<Item = (Cow<'a, str>, Cow<'a, str>)>>,
        init: impl Iterator<Item = Cow<'a, str>>,
        segments: impl Iterator<Item = SegmentParts<'a>>,
        top: impl Iterator<Item = PrimParts<'a>>,
    ) {
        if let Some(objects) = objects {
            let from = self.mark();
            for (n, t) in objects {
                self.push(n);
                self.push(t);
            }
            self.close_objects(from);
        }
        let from = self.mark();
        self.strs.extend(init);
        self.init = from..self.mark();
        for s in segments {
            let behavior = self.push(s.behavior);
            let from = self.mark();
            self.strs.extend(s.args);
            let args = from..self.mark();
            let language = s.language.map(|l| self.push(l));
            let primitives = s.primitives.map(|ps| {
                let from = self.primitives.len() as u32;
                for p in ps {
                    self.push_prim(p);
                }
                from..self.primitives.len() as u32
            });
            self.segments.push(SegmentView { behavior, args, start: s.start, end: s.end, language, primitives });
        }
        let from = self.primitives.len() as u32;
        for p in top {
            self.push_prim(p);
        }
        self.top = from..self.primitives.len() as u32;
    }

    fn push_prim(&mut self, p: PrimParts<'a>) {
        let name = self.push(p.name);
        let from = self.mark();
        self.strs.extend(p.args);
        self.primitives.push(PrimitiveView { name, args: from..self.mark(), start: p.start, end: p.end });
    }

    /// The owned trace (what the serde path gives for the same text).
    pub fn to_trace(&self) -> DemoTrace {
        let owned = |r: &Ix| self.strs(r).iter().map(|s| s.to_string()).collect::<Vec<String>>();
        let prim = |p: &PrimitiveView| PrimitiveCall { name: self.prim_name(p).to_string(), args: owned(&p.args), start: p.start, end: p.end };
        DemoTrace {
            id: self.id.to_string(),
            frames: self.frames,
            objects: self.objects().map(|o| o.map(|(a, b)| (a.to_string(), b.to_string())).collect()),
            init: owned(&self.init),
            segments: self
                .segments
                .iter()
                .map(|s| Segment {
                    behavior: self.behavior(s).to_string(),
                    args: owned(&s.args),
                    start: s.start,
                    end: s.end,
                    language: s.language.map(|l| self.str(l).to_string()),
                    primitives: self.segment_primitives(s).map(|ps| ps.iter().map(prim).collect()),
                    ..Segment::default()
                })
                .collect(),
            primitives: self.top_primitives().iter().map(prim).collect(),
        }
    }
}

struct SegmentParts<'a> {
    behavior: Cow<'a, str>,
    args: Vec<Cow<'a, str>>,
    start: u32,
    end: u32,
    language: Option<Cow<'a, str>>,
    primitives: Option<Vec<PrimParts<'a>>>,
}

struct PrimParts<'a> {
    name: Cow<'a, str>,
    args: Vec<Cow<'a, str>>,
    start: u32,
    end: u32,
}

fn borrow_prim(p: &PrimitiveCall) -> PrimParts<'_> {
    PrimParts { name: Cow::Borrowed(&p.name), args: p.args.iter().map(|a| Cow::Borrowed(a.as_str())).collect(), start: p.start, end: p.end }
}

fn own_prim(p: PrimitiveCall) -> PrimParts<'static> {
    PrimParts { name: Cow::Owned(p.name), args: p.args.into_iter().map(Cow::Owned).collect(), start: p.start, end: p.end }
}

/// `(name arg ...)`, lowercase.
pub(crate) fn call_text<S: AsRef<str>>(name: &str, args: &[S]) -> String {
    let mut s = String::with_capacity(name.len() + 2 + args.iter().map(|a| a.as_ref().len() + 1).sum::<usize>());
    s.push('(');
    s.push_str(&name.to_ascii_lowercase());
    for a in args {
        s.push(' ');
        s.push_str(&a.as_ref().to_ascii_lowercase());
    }
    s.push(')');
    s
}
