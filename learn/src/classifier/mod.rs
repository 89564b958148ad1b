//! State classifiers (paper, Sec. 4.2 "Classifier learning" and the
//! classifier appendix): one per predicate, over the segmented point
//! clouds of its arguments. This module decides what each predicate is
//! trained on, independent of the network:
//!
//! - examples: every perceived frame of a training demo that a label row
//!   covers, with the atom's arguments and the label (one example per
//!   demo, frame and atom; a frame labelled both ways is dropped);
//! - scope: for each argument position, the kinds of objects labelled
//!   there, as alternatives of static unary predicates (tags such as
//!   `is-block`): the tag sets of the labelled objects, any two that share
//!   a tag merged into their common tags (red, blue and pink blocks give
//!   `is-block`; a drawer and a slider stay two kinds). The classifier
//!   later answers only for objects of those kinds (and, when no labelled
//!   atom repeats an object, only for atoms over different objects);
//! - input: the argument clouds now, then the same clouds at the demo's
//!   first frame (predicates such as `pushed-left` are relative to the
//!   start), each `points x FEATURE_CHANNELS`, the order of the manifest's
//!   `inputs`.
//!
//! `network` and `train` (feature `torch`) hold the model and its training.

#[cfg(feature = "torch")]
pub mod network;
#[cfg(feature = "torch")]
pub mod train;

use crate::dataset::{Dataset, DemoData};
use crate::error::LearnError;
use crate::labels::{split_atom, LabelRow};
use bladec_demo::observations::{cloud_feature, CLOUD_FIELD, START_CLOUD_FIELD};
use std::collections::{BTreeMap, BTreeSet, HashMap};

/// One labelled frame of one atom.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Example {
    pub demo: usize,
    /// Index into the demo's perceived frames.
    pub frame: usize,
    /// Object indices into the demo's `cloud_objects`.
    pub args: Vec<usize>,
    pub label: bool,
}

/// What one predicate is trained on.
#[derive(Clone, Debug, Default)]
pub struct PredicateData {
    pub name: String,
    pub arity: usize,
    pub examples: Vec<Example>,
    pub positives: usize,
    pub negatives: usize,
    /// Per argument, the kinds of objects labelled there (see the module comment).
    pub scope: Vec<Vec<Vec<String>>>,
    /// No labelled atom repeats an object among its arguments.
    pub distinct: bool,
}

/// A domain's predicates: name -> (arity, fluent).
pub type Signature = BTreeMap<String, (usize, bool)>;

/// The static unary atoms of a demo's initial state, per object.
fn tags(demo: &DemoData, signature: &Signature) -> HashMap<String, BTreeSet<String>> {
    let mut out: HashMap<String, BTreeSet<String>> = HashMap::new();
    for a in &demo.init {
        let Some((p, args)) = split_atom(a) else { continue };
        if args.len() == 1 && signature.get(&p).is_some_and(|&(arity, fluent)| arity == 1 && !fluent) {
            out.entry(args[0].clone()).or_default().insert(p);
        }
    }
    out
}

/// The training examples of every fluent predicate that has labels in the
/// `train` demos. Label rows of other demos (held out, or absent) are
/// left out; a row about an unknown predicate, a wrong arity or an
/// object without a cloud is an error naming the row.
pub fn examples(data: &Dataset, labels: &[LabelRow], train: &[usize], signature: &Signature) -> Result<BTreeMap<String, PredicateData>, LearnError> {
    let by_id = data.by_id();
    let train: BTreeSet<usize> = train.iter().copied().collect();
    // (predicate, demo, frame index, args) -> label, or None when labelled both ways.
    let mut seen: BTreeMap<(String, usize, usize, Vec<usize>), Option<bool>> = BTreeMap::new();
    let mut tagged: HashMap<usize, HashMap<String, BTreeSet<String>>> = HashMap::new();
    let mut scope: BTreeMap<String, Vec<BTreeSet<BTreeSet<String>>>> = BTreeMap::new();
    for (k, row) in labels.iter().enumerate() {
        let Some(&d) = by_id.get(row.demo.as_str()) else { continue };
        if !train.contains(&d) {
            continue;
        }
        let demo = &data.demos[d];
        let bad = |m: String| LearnError::new(format!("label row {} ({} in {}): {m}", k + 1, row.atom, row.demo));
        let (p, args) = split_atom(&row.atom).ok_or_else(|| bad("not an atom `(predicate arg ...)`".into()))?;
        let &(arity, fluent) = signature.get(&p).ok_or_else(|| bad(format!("the domain has no predicate `{p}`")))?;
        if arity != args.len() {
            return Err(bad(format!("`{p}` takes {arity} argument(s)")));
        }
        if !fluent || arity == 0 {
            continue;
        }
        let ix: Vec<usize> =
            args.iter().map(|a| demo.object_index(a).ok_or_else(|| bad(format!("the demo has no cloud of object `{a}`")))).collect::<Result<_, _>>()?;
        let t = tagged.entry(d).or_insert_with(|| tags(demo, signature));
        let s = scope.entry(p.clone()).or_insert_with(|| vec![BTreeSet::new(); arity]);
        for (slot, a) in s.iter_mut().zip(&args) {
            slot.insert(t.get(a).cloned().unwrap_or_default());
        }
        let lo = demo.frames.partition_point(|&f| f < row.start);
        let hi = demo.frames.partition_point(|&f| f <= row.end);
        for fi in lo..hi {
            let e = seen.entry((p.clone(), d, fi, ix.clone())).or_insert(Some(row.value));
            if *e != Some(row.value) {
                *e = None;
            }
        }
    }
    let mut out: BTreeMap<String, PredicateData> = BTreeMap::new();
    for ((p, demo, frame, args), label) in seen {
        let Some(label) = label else { continue };
        let arity = args.len();
        let e = out.entry(p.clone()).or_insert_with(|| PredicateData { name: p.clone(), arity, distinct: arity > 1, ..Default::default() });
        if args.iter().enumerate().any(|(i, a)| args[..i].contains(a)) {
            e.distinct = false;
        }
        if label {
            e.positives += 1;
        } else {
            e.negatives += 1;
        }
        e.examples.push(Example { demo, frame, args, label });
    }
    for (p, s) in scope {
        if let Some(d) = out.get_mut(&p) {
            d.scope = s.into_iter().map(kinds).collect();
        }
    }
    Ok(out)
}

/// Merges tag sets that share a tag into their common tags, until the
/// kinds left are disjoint; no kinds (any object) when an object without
/// tags was labelled.
fn kinds(sets: BTreeSet<BTreeSet<String>>) -> Vec<Vec<String>> {
    if sets.iter().any(BTreeSet::is_empty) {
        return Vec::new();
    }
    let mut kinds: Vec<BTreeSet<String>> = sets.into_iter().collect();
    'merge: loop {
        for i in 0..kinds.len() {
            for j in i + 1..kinds.len() {
                let common: BTreeSet<String> = kinds[i].intersection(&kinds[j]).cloned().collect();
                if !common.is_empty() {
                    kinds[i] = common;
                    kinds.remove(j);
                    continue 'merge;
                }
            }
        }
        break;
    }
    kinds.sort();
    kinds.into_iter().map(|k| k.into_iter().collect()).collect()
}

/// The manifest's input fields of a predicate of `arity`: the argument
/// clouds now, then at the start.
pub fn input_fields(arity: usize) -> Vec<String> {
    let mut out: Vec<String> = (0..arity).map(|k| format!("{CLOUD_FIELD}{{{k}}}")).collect();
    out.extend((0..arity).map(|k| format!("{START_CLOUD_FIELD}{{{k}}}")));
    out
}

/// Appends the classifier input of `args` at perceived frame `frame` of
/// `demo` (the layout of [`input_fields`]).
pub fn push_input(demo: &DemoData, frame: usize, args: &[usize], out: &mut Vec<f32>) -> Result<(), LearnError> {
    for fi in [frame, 0] {
        for &a in args {
            let f = cloud_feature(&demo.clouds[fi][a], demo.points).map_err(|e| LearnError::at(&demo.trace, None, e))?;
            out.extend_from_slice(&f);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::kinds;
    use std::collections::BTreeSet;

    fn set(tags: &[&[&str]]) -> BTreeSet<BTreeSet<String>> {
        tags.iter().map(|t| t.iter().map(|s| s.to_string()).collect()).collect()
    }

    #[test]
    fn kinds_merge_objects_that_share_a_tag() {
        assert_eq!(kinds(set(&[&["is-block", "is-red"], &["is-block", "is-blue"], &["is-pink", "is-block"]])), vec![vec!["is-block".to_string()]]);
        assert_eq!(kinds(set(&[&["is-drawer"], &["is-slider"]])), vec![vec!["is-drawer".to_string()], vec!["is-slider".to_string()]]);
        assert_eq!(kinds(set(&[&["is-drawer"], &[]])), Vec::<Vec<String>>::new(), "an untagged object: any object");
    }
}
