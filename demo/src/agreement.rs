//! Agreement between a reference primitive sequence (what a demonstrator
//! or the simulator actually did) and a segmentation of the same demo
//! (what `segment` recovered from proprioception). Defined in
//! `docs/demos.md`, "Segmentation agreement".
//!
//! The two sequences are aligned by edit distance over primitive names
//! (insertion, deletion and substitution cost 1). From the alignment:
//! - *name agreement* `1 - distance / max(len)`, 1 when both are empty;
//! - *argument agreement*: over aligned pairs with the same name, the
//!   share of the reference's arguments that the segmentation gives, in
//!   the same position (an argument the segmentation leaves out disagrees;
//!   one only the segmentation has is not counted);
//! - *boundary error*: over the same pairs, `|start - start'|` and
//!   `|end - end'|` in frames, each counted as one boundary.
//!
//! [`Agreement`] values add up, so a corpus is scored as the sum of its
//! demos (distances over summed lengths, not a mean of ratios).

use super::format::{PrimitiveCall, Segment};
use serde::Serialize;

/// One step of the alignment; indices into the reference (`r`) and the
/// segmentation (`s`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(tag = "op", rename_all = "snake_case")]
pub enum Step {
    /// Same name.
    Match { r: usize, s: usize },
    /// Different names in the same place.
    Substitute { r: usize, s: usize },
    /// In the reference, missed by the segmentation.
    Missing { r: usize },
    /// Found by the segmentation, not in the reference.
    Extra { s: usize },
}

/// Counts from which the agreement ratios follow; they add over demos.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Agreement {
    pub demos: usize,
    /// Primitives in the reference and in the segmentation.
    pub reference: usize,
    pub segmented: usize,
    pub edit_distance: usize,
    /// Summed `max(len(reference), len(segmentation))` per demo.
    pub longest: usize,
    /// Aligned pairs with the same name.
    pub matched: usize,
    /// Demos whose name sequences are identical.
    pub exact_demos: usize,
    /// Reference arguments of matched pairs, and how many the segmentation gives equally.
    pub arguments: usize,
    pub arguments_agreeing: usize,
    /// Boundaries of matched pairs (two per pair), their summed and largest error in frames.
    pub boundaries: usize,
    pub boundary_error_sum: u64,
    pub max_boundary_error: u32,
    /// Boundaries that are exactly right.
    pub exact_boundaries: usize,
}

impl Agreement {
    pub fn name_agreement(&self) -> f64 {
        if self.longest == 0 {
            1.0
        } else {
            1.0 - self.edit_distance as f64 / self.longest as f64
        }
    }

    pub fn argument_agreement(&self) -> f64 {
        ratio(self.arguments_agreeing, self.arguments)
    }

    pub fn mean_boundary_error(&self) -> f64 {
        if self.boundaries == 0 {
            0.0
        } else {
            self.boundary_error_sum as f64 / self.boundaries as f64
        }
    }

    pub fn exact_boundary_share(&self) -> f64 {
        ratio(self.exact_boundaries, self.boundaries)
    }

    pub fn add(&mut self, o: &Agreement) {
        self.demos += o.demos;
        self.reference += o.reference;
        self.segmented += o.segmented;
        self.edit_distance += o.edit_distance;
        self.longest += o.longest;
        self.matched += o.matched;
        self.exact_demos += o.exact_demos;
        self.arguments += o.arguments;
        self.arguments_agreeing += o.arguments_agreeing;
        self.boundaries += o.boundaries;
        self.boundary_error_sum += o.boundary_error_sum;
        self.max_boundary_error = self.max_boundary_error.max(o.max_boundary_error);
        self.exact_boundaries += o.exact_boundaries;
    }

    /// The counts plus the ratios, for `--format json`.
    pub fn to_json(&self) -> serde_json::Value {
        let mut v = serde_json::to_value(self).unwrap_or_default();
        if let Some(m) = v.as_object_mut() {
            m.insert("name_agreement".into(), self.name_agreement().into());
            m.insert("argument_agreement".into(), self.argument_agreement().into());
            m.insert("mean_boundary_error".into(), self.mean_boundary_error().into());
            m.insert("exact_boundary_share".into(), self.exact_boundary_share().into());
        }
        v
    }
}

fn ratio(a: usize, b: usize) -> f64 {
    if b == 0 {
        1.0
    } else {
        a as f64 / b as f64
    }
}

/// One demo's comparison: the counts and the alignment behind them.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Comparison {
    pub agreement: Agreement,
    pub alignment: Vec<Step>,
}

/// Alignments of at most this many DP cells are computed with the full
/// table (16 MiB of `u32`); larger ones in linear space (Hirschberg), so
/// memory stays O(n + m) however long the demos are.
const FULL_TABLE_CELLS: usize = 1 << 22;

/// A minimum-cost alignment of the two name sequences. On ties the
/// backtrace prefers pairing (match or substitution) over a gap, so
/// neighbouring errors stay local. Time is O(n·m); memory is O(n + m)
/// beyond [`FULL_TABLE_CELLS`] (Hirschberg's divide and conquer), after a
/// common prefix and suffix are paired off, which makes agreeing
/// sequences linear in time too.
pub fn align(reference: &[PrimitiveCall], segmented: &[PrimitiveCall]) -> Vec<Step> {
    align_within(reference, segmented, FULL_TABLE_CELLS)
}

/// [`align`] with the full table used up to `cells` cells.
fn align_within(reference: &[PrimitiveCall], segmented: &[PrimitiveCall], cells: usize) -> Vec<Step> {
    // Names as small integers, compared without regard to case.
    let mut ids: std::collections::HashMap<String, u32> = std::collections::HashMap::new();
    let mut id = |p: &PrimitiveCall| {
        let n = ids.len() as u32;
        *ids.entry(p.name.to_ascii_lowercase()).or_insert(n)
    };
    let a: Vec<u32> = reference.iter().map(&mut id).collect();
    let b: Vec<u32> = segmented.iter().map(&mut id).collect();
    let prefix = a.iter().zip(&b).take_while(|(x, y)| x == y).count();
    let suffix = a[prefix..].iter().rev().zip(b[prefix..].iter().rev()).take_while(|(x, y)| x == y).count();
    let mut steps: Vec<Step> = (0..prefix).map(|k| Step::Match { r: k, s: k }).collect();
    steps.reserve(a.len().max(b.len()));
    divide(&a[prefix..a.len() - suffix], &b[prefix..b.len() - suffix], prefix, prefix, cells, &mut steps);
    steps.extend((0..suffix).map(|k| Step::Match { r: a.len() - suffix + k, s: b.len() - suffix + k }));
    steps
}

/// Hirschberg: aligns `a` (reference ids, from index `ra`) with `b`
/// (segmented ids, from `sb`), appending the steps in order.
fn divide(a: &[u32], b: &[u32], ra: usize, sb: usize, cells: usize, out: &mut Vec<Step>) {
    if a.is_empty() {
        out.extend((0..b.len()).map(|j| Step::Extra { s: sb + j }));
        return;
    }
    if b.is_empty() {
        out.extend((0..a.len()).map(|i| Step::Missing { r: ra + i }));
        return;
    }
    if a.len() == 1 || (a.len() + 1).saturating_mul(b.len() + 1) <= cells {
        full_table(a, b, ra, sb, out);
        return;
    }
    let mid = a.len() / 2;
    let forward = last_row(a[..mid].iter(), b.iter(), b.len());
    let backward = last_row(a[mid..].iter().rev(), b.iter().rev(), b.len());
    // Where the optimal path crosses row `mid`: the first split of least cost.
    let k = (0..=b.len()).min_by_key(|&j| forward[j] + backward[b.len() - j]).unwrap_or(0);
    divide(&a[..mid], &b[..k], ra, sb, cells, out);
    divide(&a[mid..], &b[k..], ra + mid, sb + k, cells, out);
}

/// The last row of the edit-distance table of `a` against `b` (two rows of memory).
fn last_row<'x>(a: impl Iterator<Item = &'x u32>, b: impl Iterator<Item = &'x u32> + Clone, m: usize) -> Vec<u32> {
    let mut prev: Vec<u32> = (0..=m as u32).collect();
    let mut row = vec![0u32; m + 1];
    for (i, x) in a.enumerate() {
        row[0] = i as u32 + 1;
        for (j, y) in b.clone().enumerate() {
            let diag = prev[j] + u32::from(x != y);
            row[j + 1] = diag.min(prev[j + 1] + 1).min(row[j] + 1);
        }
        std::mem::swap(&mut prev, &mut row);
    }
    prev
}

/// The whole table and its backtrace, for a small enough subproblem.
fn full_table(a: &[u32], b: &[u32], ra: usize, sb: usize, out: &mut Vec<Step>) {
    let (n, m) = (a.len(), b.len());
    let same = |i: usize, j: usize| a[i] == b[j];
    // d[i][j]: distance between the first i reference and first j segmented primitives.
    let w = m + 1;
    let mut d = vec![0u32; (n + 1) * w];
    for i in 0..=n {
        d[i * w] = i as u32;
    }
    for (j, cell) in d.iter_mut().enumerate().take(w) {
        *cell = j as u32;
    }
    for i in 1..=n {
        for j in 1..=m {
            let diag = d[(i - 1) * w + j - 1] + u32::from(!same(i - 1, j - 1));
            d[i * w + j] = diag.min(d[(i - 1) * w + j] + 1).min(d[i * w + j - 1] + 1);
        }
    }
    let mut steps = Vec::with_capacity(n.max(m));
    let (mut i, mut j) = (n, m);
    while i > 0 || j > 0 {
        let here = d[i * w + j];
        if i > 0 && j > 0 && here == d[(i - 1) * w + j - 1] + u32::from(!same(i - 1, j - 1)) {
            steps.push(if same(i - 1, j - 1) { Step::Match { r: ra + i - 1, s: sb + j - 1 } } else { Step::Substitute { r: ra + i - 1, s: sb + j - 1 } });
            i -= 1;
            j -= 1;
        } else if i > 0 && here == d[(i - 1) * w + j] + 1 {
            steps.push(Step::Missing { r: ra + i - 1 });
            i -= 1;
        } else {
            steps.push(Step::Extra { s: sb + j - 1 });
            j -= 1;
        }
    }
    out.extend(steps.into_iter().rev());
}

/// Scores `segmented` against `reference` (one demo).
pub fn compare(reference: &[PrimitiveCall], segmented: &[PrimitiveCall]) -> Comparison {
    let alignment = align(reference, segmented);
    let mut a =
        Agreement { demos: 1, reference: reference.len(), segmented: segmented.len(), longest: reference.len().max(segmented.len()), ..Agreement::default() };
    for step in &alignment {
        match *step {
            Step::Match { r, s } => {
                let (p, q) = (&reference[r], &segmented[s]);
                a.matched += 1;
                a.arguments += p.args.len();
                a.arguments_agreeing += p.args.iter().enumerate().filter(|(k, x)| q.args.get(*k).is_some_and(|y| y.eq_ignore_ascii_case(x))).count();
                for err in [p.start.abs_diff(q.start), p.end.abs_diff(q.end)] {
                    a.boundaries += 1;
                    a.boundary_error_sum += u64::from(err);
                    a.max_boundary_error = a.max_boundary_error.max(err);
                    a.exact_boundaries += usize::from(err == 0);
                }
            }
            Step::Substitute { .. } | Step::Missing { .. } | Step::Extra { .. } => a.edit_distance += 1,
        }
    }
    a.exact_demos = usize::from(a.edit_distance == 0);
    Comparison { agreement: a, alignment }
}

/// Segment boundaries after re-segmentation against the true primitive
/// runs of the same segments: a segment is exact when it starts on its
/// run's first frame and ends on its last. Adds up over demos.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SegmentBoundaries {
    /// Segments whose truth has a primitive run.
    pub segments: usize,
    pub exact: usize,
    /// Frames off at both ends, summed.
    pub error_sum: u64,
}

impl SegmentBoundaries {
    /// Scores `resegmented` against `truth`, segment by segment in order.
    pub fn add(&mut self, resegmented: &[Segment], truth: &[Segment]) {
        for (seg, t) in resegmented.iter().zip(truth) {
            let run = t.primitives.as_deref().unwrap_or_default();
            let (Some(first), Some(last)) = (run.first(), run.last()) else { continue };
            let err = u64::from(seg.start.abs_diff(first.start)) + u64::from(seg.end.abs_diff(last.end));
            self.segments += 1;
            self.error_sum += err;
            self.exact += usize::from(err == 0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(name: &str, args: &[&str], start: u32, end: u32) -> PrimitiveCall {
        PrimitiveCall { name: name.into(), args: args.iter().map(|s| s.to_string()).collect(), start, end }
    }

    #[test]
    fn segment_boundaries_count_frames_off_at_both_ends_of_the_true_run() {
        let seg = |start, end, run: Option<Vec<PrimitiveCall>>| Segment {
            behavior: "b".into(),
            args: vec![],
            start,
            end,
            language: None,
            primitives: run,
            ..Segment::default()
        };
        let truth = [seg(0, 9, Some(vec![p("grasp", &[], 2, 4), p("move", &[], 5, 8)])), seg(10, 20, Some(vec![p("place", &[], 12, 15)])), seg(21, 30, None)];
        let got = [seg(2, 8, None), seg(11, 17, None), seg(21, 30, None)];
        let mut b = SegmentBoundaries::default();
        b.add(&got, &truth);
        // The third segment has no true run and is not scored.
        assert_eq!(b, SegmentBoundaries { segments: 2, exact: 1, error_sum: 3 });
    }

    #[test]
    fn identical_sequences_agree_fully() {
        let r = [p("move-to", &["b"], 0, 4), p("grasp", &["b", "table"], 5, 7), p("move", &["b"], 8, 20)];
        let c = compare(&r, &r);
        assert_eq!(c.agreement.name_agreement(), 1.0);
        assert_eq!(c.agreement.argument_agreement(), 1.0);
        assert_eq!((c.agreement.boundaries, c.agreement.boundary_error_sum, c.agreement.exact_demos), (6, 0, 1));
    }

    #[test]
    fn a_missed_primitive_and_a_wrong_argument_and_shifted_boundaries() {
        let r = [p("move-to", &["b"], 0, 4), p("close", &[], 5, 8), p("push", &["b"], 9, 20), p("open", &[], 21, 24)];
        // The segmentation missed the close (fingers hidden), pushed the
        // wrong object, and saw the opening two frames late.
        let s = [p("move-to", &["b"], 0, 8), p("push", &["c"], 9, 22), p("open", &[], 23, 24)];
        let c = compare(&r, &s);
        assert_eq!(c.alignment, [Step::Match { r: 0, s: 0 }, Step::Missing { r: 1 }, Step::Match { r: 2, s: 1 }, Step::Match { r: 3, s: 2 }]);
        let a = &c.agreement;
        assert_eq!(a.edit_distance, 1);
        assert!((a.name_agreement() - 0.75).abs() < 1e-12);
        // Reference arguments of matched pairs: b (agrees), b (c: disagrees).
        assert_eq!((a.arguments, a.arguments_agreeing), (2, 1));
        // Boundaries: move-to 0/4 (0, 4), push 0/2, open 2/0.
        assert_eq!((a.boundaries, a.boundary_error_sum, a.max_boundary_error, a.exact_boundaries), (6, 8, 4, 3));
    }

    #[test]
    fn left_out_arguments_disagree_and_extra_ones_are_not_counted() {
        let r = [p("grasp", &["b", "table"], 0, 3), p("move", &[], 4, 9)];
        let s = [p("grasp", &["b"], 0, 3), p("move", &["b"], 4, 9)];
        let a = compare(&r, &s).agreement;
        assert_eq!((a.arguments, a.arguments_agreeing), (2, 1));
    }

    #[test]
    fn substitutions_and_extras_cost_one_and_corpora_add_up() {
        let r = [p("grasp", &[], 0, 3), p("move", &[], 4, 9), p("place", &[], 10, 12)];
        let s = [p("close", &[], 0, 3), p("push", &[], 4, 9), p("open", &[], 10, 12), p("move-to", &[], 13, 14)];
        let c = compare(&r, &s);
        assert_eq!(c.agreement.edit_distance, 4);
        assert_eq!(c.agreement.name_agreement(), 0.0);
        let mut total = compare(&r, &r).agreement;
        total.add(&c.agreement);
        assert_eq!((total.demos, total.edit_distance, total.longest, total.exact_demos), (2, 4, 7, 1));
        assert!((total.name_agreement() - 3.0 / 7.0).abs() < 1e-12);
        assert_eq!(compare(&[], &[]).agreement.name_agreement(), 1.0);
    }

    /// The linear-space alignment costs what the full table does, and is a
    /// valid alignment (every index once, in order).
    #[test]
    fn linear_space_alignment_is_optimal_and_valid() {
        let names = ["grasp", "move", "place", "push"];
        let mut seed = 7u64;
        let mut next = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 33) as usize
        };
        for _ in 0..200 {
            let (n, m) = (next() % 120, next() % 120);
            let r: Vec<PrimitiveCall> = (0..n).map(|_| p(names[next() % 4], &[], 0, 0)).collect();
            let s: Vec<PrimitiveCall> = (0..m).map(|_| p(names[next() % 4], &[], 0, 0)).collect();
            let (a, b): (Vec<u32>, Vec<u32>) = (
                r.iter().map(|x| names.iter().position(|y| *y == x.name).unwrap_or(0) as u32).collect(),
                s.iter().map(|x| names.iter().position(|y| *y == x.name).unwrap_or(0) as u32).collect(),
            );
            let best = last_row(a.iter(), b.iter(), b.len())[m];
            // A tiny full-table budget, so the divide and conquer runs at these sizes.
            let steps = align_within(&r, &s, 16);
            assert_eq!(
                steps.iter().filter(|st| !matches!(st, Step::Match { .. })).count(),
                align(&r, &s).iter().filter(|st| !matches!(st, Step::Match { .. })).count()
            );
            let cost = steps.iter().filter(|st| !matches!(st, Step::Match { .. })).count() as u32;
            assert_eq!(cost, best, "{n} x {m}");
            let (mut i, mut j) = (0, 0);
            for st in &steps {
                match *st {
                    Step::Match { r: x, s: y } | Step::Substitute { r: x, s: y } => {
                        assert_eq!((x, y), (i, j));
                        i += 1;
                        j += 1;
                    }
                    Step::Missing { r: x } => {
                        assert_eq!(x, i);
                        i += 1;
                    }
                    Step::Extra { s: y } => {
                        assert_eq!(y, j);
                        j += 1;
                    }
                }
            }
            assert_eq!((i, j), (n, m));
        }
    }
}
