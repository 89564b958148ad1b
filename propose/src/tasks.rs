//! Annotated segments grouped into tasks, one behavior asked per task
//! (paper, appendix on behavior description generation: per annotation
//! label all its observed primitive sequences, and the tasks seen before
//! and after it).
//!
//! Each unmapped segment is read against its demo's objects
//! ([`labels::read`]); segments whose labels share a [`labels::key`] form
//! one group. Groups that the key cannot tell apart from another
//! ([`labels::ambiguous`]: sentences over the same objects in other
//! words) are listed for the model ([`same_task_listing`]), and its answer
//! ([`parse_same`]) merges them. A task's label is that of its most
//! frequent annotation's reading.

use crate::labels;
use bladec_demo::{DemoTrace, PrimitiveCall, Segment};
use std::collections::{BTreeMap, BTreeSet};

/// One annotated segment: where, its label and what the label names, the
/// primitives observed around it.
#[derive(Clone, Debug)]
pub struct Seg {
    pub demo: usize,
    pub segment: usize,
    pub label: String,
    /// The reading's task (before grouping).
    pub reading: String,
    pub key: Vec<String>,
    pub classes: Vec<String>,
    pub mentions: Vec<String>,
    pub primitives: Vec<(String, Vec<String>)>,
}

/// Segments whose labels share a key.
#[derive(Clone, Debug)]
pub struct Group {
    /// The task label: the most frequent reading's.
    pub label: String,
    /// Distinct labels with their counts.
    pub labels: BTreeMap<String, usize>,
    pub segs: Vec<usize>,
    pub key: Vec<String>,
    pub classes: Vec<String>,
    pub sentence: bool,
    /// How the group came about: `words` (the key), or `model` (merged on
    /// the model's answer).
    pub by: &'static str,
}

/// One task: the prompt's material.
#[derive(Clone, Debug)]
pub struct Task {
    pub label: String,
    pub labels: BTreeMap<String, usize>,
    pub segs: Vec<usize>,
    pub sequences: Vec<String>,
    pub previous: BTreeSet<String>,
    pub next: BTreeSet<String>,
    pub by: &'static str,
}

/// Sequences shown per task (the prompt grows with each).
pub const MAX_SEQUENCES: usize = 6;

/// The primitives observed in a segment's window: the demo's stream where
/// it has one (what really happened, noise included), else its own.
fn window(demo: &DemoTrace, s: &Segment) -> Vec<PrimitiveCall> {
    if demo.primitives.is_empty() {
        return s.primitives.clone().unwrap_or_default();
    }
    demo.primitives.iter().filter(|p| p.end >= s.start && p.start <= s.end).cloned().collect()
}

/// The paper's `primitive_sequence` block.
pub fn sequence_text(prims: &[(String, Vec<String>)]) -> String {
    let mut s = String::from("<code name=\"primitive_sequence\">\nprimitives = [\n");
    // The paper's layout (`{"name": ..., "arguments": [...]}`, name first),
    // which serde_json's sorted keys would turn around.
    let quote = |x: &str| serde_json::Value::from(x).to_string();
    for (name, args) in prims {
        let args: Vec<String> = if args.is_empty() { vec![quote("")] } else { args.iter().map(|a| quote(a)).collect() };
        s.push_str(&format!("  {{\"name\": {}, \"arguments\": [{}]}}\n", quote(name), args.join(", ")));
    }
    s.push_str("]\n</code>");
    s
}

/// `demos` with the segments that name a behavior `known` rejects (one the
/// skeleton lacks) turned into annotations: their `language` where they
/// have one, else the call itself (`rotate-block-left red-block table`,
/// read like a label). Unstripped `bladec sim demos` output and demos
/// written for another library are proposed from instead of failing to
/// map. Returns the demos and the behavior names let go.
pub fn unname_unknown(demos: &[DemoTrace], known: impl Fn(&str) -> bool) -> (Vec<DemoTrace>, BTreeSet<String>) {
    let mut gone = BTreeSet::new();
    let demos = demos
        .iter()
        .map(|d| {
            let mut d = d.clone();
            for s in d.segments.iter_mut().filter(|s| s.is_mapped() && !known(&s.behavior)) {
                if s.language.as_deref().is_none_or(|l| l.trim().is_empty()) {
                    s.language = Some(std::iter::once(s.behavior.as_str()).chain(s.args.iter().map(String::as_str)).collect::<Vec<_>>().join(" "));
                }
                gone.insert(std::mem::take(&mut s.behavior));
                s.args.clear();
            }
            d
        })
        .collect();
    (demos, gone)
}

/// The unmapped segments of `demos` (`objects[d]`: demo d's object names).
/// A segment with neither a behavior nor a label is an error.
pub fn segments(demos: &[DemoTrace], objects: &[Vec<String>]) -> Result<Vec<Seg>, String> {
    let mut segs = Vec::new();
    for (di, d) in demos.iter().enumerate() {
        let names: Vec<&str> = objects[di].iter().map(String::as_str).collect();
        for (si, s) in d.segments.iter().enumerate() {
            if s.is_mapped() {
                continue;
            }
            let Some(label) = s.language.as_deref().filter(|l| !l.trim().is_empty()) else {
                return Err(format!("demo {} segment {si} has neither a behavior nor a language annotation", d.id));
            };
            let r = labels::read(label, &names);
            let prims = window(d, s).into_iter().map(|p| (p.name.to_ascii_lowercase(), p.args.iter().map(|a| a.to_ascii_lowercase()).collect())).collect();
            segs.push(Seg {
                demo: di,
                segment: si,
                label: label.to_string(),
                key: labels::key(&r),
                reading: r.task,
                classes: r.classes,
                mentions: r.mentions.into_iter().map(|m| m.object).collect(),
                primitives: prims,
            });
        }
    }
    Ok(segs)
}

/// The most frequent reading of `segs` (ties: the shorter, then the first
/// in order), the group's label.
fn representative(all: &[Seg], segs: &[usize]) -> String {
    let mut counts: BTreeMap<&str, usize> = BTreeMap::new();
    for &i in segs {
        *counts.entry(all[i].reading.as_str()).or_default() += 1;
    }
    counts.into_iter().max_by(|a, b| a.1.cmp(&b.1).then(b.0.len().cmp(&a.0.len())).then(b.0.cmp(a.0))).map(|(r, _)| r.to_string()).unwrap_or_default()
}

fn group_of(all: &[Seg], segs: Vec<usize>, by: &'static str) -> Group {
    let mut labels: BTreeMap<String, usize> = BTreeMap::new();
    for &i in &segs {
        *labels.entry(all[i].label.clone()).or_default() += 1;
    }
    let first = &all[segs[0]];
    Group {
        label: representative(all, &segs),
        sentence: labels.keys().any(|l| labels::is_sentence(l)),
        labels,
        key: first.key.clone(),
        classes: first.classes.clone(),
        segs,
        by,
    }
}

/// Segments grouped by key, in the order of their labels.
pub fn groups(segs: &[Seg]) -> Vec<Group> {
    let mut by_key: BTreeMap<&[String], Vec<usize>> = BTreeMap::new();
    for (i, s) in segs.iter().enumerate() {
        by_key.entry(&s.key).or_default().push(i);
    }
    let mut out: Vec<Group> = by_key.into_values().map(|v| group_of(segs, v, "words")).collect();
    out.sort_by(|a, b| a.label.cmp(&b.label));
    out
}

/// The groups the key cannot tell apart from some other group: sentence
/// groups over the same objects in other words. Indices into `groups`.
pub fn ambiguous(groups: &[Group]) -> Vec<usize> {
    let mut out = BTreeSet::new();
    for (i, a) in groups.iter().enumerate() {
        for (j, b) in groups.iter().enumerate().skip(i + 1) {
            if a.sentence && b.sentence && labels::ambiguous(&a.key, &a.classes, &b.key, &b.classes) {
                out.insert(i);
                out.insert(j);
            }
        }
    }
    out.into_iter().collect()
}

/// The numbered list of `which` groups for the `same-task` prompt: each
/// group's labels (at most three) and one observed primitive sequence.
pub fn same_task_listing(segs: &[Seg], groups: &[Group], which: &[usize]) -> String {
    let mut s = String::new();
    for (n, &g) in which.iter().enumerate() {
        let g = &groups[g];
        let labels: Vec<String> = g.labels.keys().take(3).map(|l| format!("\"{l}\"")).collect();
        let prims: Vec<String> =
            segs[g.segs[0]].primitives.iter().map(|(p, a)| if a.is_empty() { p.clone() } else { format!("{p} {}", a.join(" ")) }).collect();
        s.push_str(&format!(
            "{}. {} ({} occurrence{}; observed primitives, e.g.: {})\n",
            n + 1,
            labels.join(", "),
            g.segs.len(),
            if g.segs.len() == 1 { "" } else { "s" },
            prims.join(", ")
        ));
    }
    s.trim_end().to_string()
}

/// Reads the `same-task` answer's block: one line per set of numbers
/// (1..=n) that name the same behavior, `none` when all differ. Each
/// number at most once; a set has at least two.
pub fn parse_same(block: &str, n: usize) -> Result<Vec<Vec<usize>>, Vec<String>> {
    let mut sets = Vec::new();
    let mut seen = BTreeSet::new();
    let mut problems = Vec::new();
    for line in block.lines().map(str::trim).filter(|l| !l.is_empty()) {
        if line.eq_ignore_ascii_case("none") {
            continue;
        }
        let mut set = Vec::new();
        for part in line.split(|c: char| c == ',' || c.is_whitespace()).filter(|p| !p.is_empty()) {
            match part.trim_end_matches('.').parse::<usize>() {
                Ok(k) if (1..=n).contains(&k) => {
                    if !seen.insert(k) {
                        problems.push(format!("- {k} is in more than one line; a description belongs to one set"));
                    }
                    set.push(k - 1);
                }
                Ok(k) => problems.push(format!("- there is no description {k}; the numbers are 1 to {n}")),
                Err(_) => problems.push(format!("- `{part}` is not a description number (write the numbers separated by commas, one set per line, or `none`)")),
            }
        }
        set.sort_unstable();
        set.dedup();
        if set.len() == 1 {
            problems.push(format!("- the line `{line}` names one description; a line lists two or more that are the same behavior"));
        } else if set.len() > 1 {
            sets.push(set);
        }
    }
    if problems.is_empty() {
        Ok(sets)
    } else {
        Err(problems)
    }
}

/// `groups` with each set of `which`-positions in `sets` merged into one.
pub fn merge(segs: &[Seg], groups: Vec<Group>, which: &[usize], sets: &[Vec<usize>]) -> Vec<Group> {
    let mut into: BTreeMap<usize, usize> = BTreeMap::new();
    for set in sets {
        let head = which[set[0]];
        for &k in set {
            into.insert(which[k], head);
        }
    }
    let mut merged: BTreeMap<usize, Vec<usize>> = BTreeMap::new();
    for (g, group) in groups.iter().enumerate() {
        merged.entry(*into.get(&g).unwrap_or(&g)).or_default().extend(&group.segs);
    }
    let mut out: Vec<Group> = merged
        .into_iter()
        .map(|(head, mut v)| {
            v.sort_unstable();
            let by = if v.len() > groups[head].segs.len() { "model" } else { groups[head].by };
            group_of(segs, v, by)
        })
        .collect();
    out.sort_by(|a, b| a.label.cmp(&b.label));
    out
}

/// The tasks of `groups`: their sequences and neighbours. Two groups with
/// one label (possible only after merging) keep apart by a suffix.
pub fn tasks(demos: &[DemoTrace], segs: &[Seg], groups: &[Group]) -> BTreeMap<String, Task> {
    let mut task_of: BTreeMap<(usize, usize), String> = BTreeMap::new();
    let mut out: BTreeMap<String, Task> = BTreeMap::new();
    for g in groups {
        let mut label = g.label.clone();
        let mut n = 2;
        while out.contains_key(&label) {
            label = format!("{}_{n}", g.label);
            n += 1;
        }
        for &i in &g.segs {
            task_of.insert((segs[i].demo, segs[i].segment), label.clone());
        }
        out.insert(
            label.clone(),
            Task { label, labels: g.labels.clone(), segs: g.segs.clone(), sequences: Vec::new(), previous: BTreeSet::new(), next: BTreeSet::new(), by: g.by },
        );
    }
    let neighbour =
        |di: usize, si: usize| -> String { task_of.get(&(di, si)).cloned().unwrap_or_else(|| demos[di].segments[si].behavior.to_ascii_lowercase()) };
    for t in out.values_mut() {
        for &i in &t.segs {
            let s = &segs[i];
            let seq = sequence_text(&s.primitives);
            if !t.sequences.contains(&seq) && t.sequences.len() < MAX_SEQUENCES {
                t.sequences.push(seq);
            }
            if s.segment > 0 {
                t.previous.insert(neighbour(s.demo, s.segment - 1));
            }
            if s.segment + 1 < demos[s.demo].segments.len() {
                t.next.insert(neighbour(s.demo, s.segment + 1));
            }
        }
    }
    out
}

/// The task label of each segment (index into `segs`).
pub fn task_of_segments(tasks: &BTreeMap<String, Task>, n: usize) -> Vec<String> {
    let mut out = vec![String::new(); n];
    for t in tasks.values() {
        for &i in &t.segs {
            out[i] = t.label.clone();
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn demo(labels: &[&str]) -> DemoTrace {
        let segments = labels
            .iter()
            .enumerate()
            .map(|(i, l)| Segment { language: Some(l.to_string()), start: i as u32 * 10, end: i as u32 * 10 + 9, ..Segment::default() })
            .collect();
        DemoTrace { id: "d".into(), frames: 10 * labels.len() as u32, objects: None, init: Vec::new(), segments, primitives: Vec::new() }
    }

    const OBJECTS: &[&str] = &["table", "drawer", "red-block", "blue-block"];

    fn grouped(labels: &[&str]) -> (Vec<Seg>, Vec<Group>) {
        let d = demo(labels);
        let objects = vec![OBJECTS.iter().map(|s| s.to_string()).collect::<Vec<_>>()];
        let segs = segments(std::slice::from_ref(&d), &objects).expect("labelled");
        let g = groups(&segs);
        (segs, g)
    }

    #[test]
    fn wordings_of_one_task_share_a_group_and_the_rest_is_asked() {
        let (segs, g) = grouped(&[
            "lift the red block from the table",
            "Lift the blue block from the table.",
            "lift_red_block_table",
            "pick up the blue block off the table",
            "open the drawer",
            "close the drawer",
        ]);
        let labels: Vec<&str> = g.iter().map(|g| g.label.as_str()).collect();
        assert_eq!(labels, ["close_drawer", "lift_block_from_table", "open_drawer", "pick_up_block_off_table"]);
        let lift = &g[1];
        assert_eq!(lift.segs.len(), 3, "{lift:?}");
        // Only "pick up ... off" against "lift ... from" is left to the model.
        let which = ambiguous(&g);
        assert_eq!(which, [1, 3]);
        let listing = same_task_listing(&segs, &g, &which);
        assert!(
            listing.starts_with("1. \"Lift the blue block from the table.\", \"lift the red block from the table\", \"lift_red_block_table\" (3 occurrences"),
            "{listing}"
        );
        let merged = merge(&segs, g, &which, &[vec![0, 1]]);
        assert_eq!(merged.len(), 3);
        let lift = merged.iter().find(|g| g.segs.len() == 4).expect("merged");
        assert_eq!((lift.label.as_str(), lift.by), ("lift_block_from_table", "model"));
    }

    #[test]
    fn the_same_task_answer_is_checked() {
        assert_eq!(parse_same("none", 3), Ok(vec![]));
        assert_eq!(parse_same("1, 3\n", 3), Ok(vec![vec![0, 2]]));
        assert_eq!(parse_same("2 4\n1,3", 4), Ok(vec![vec![1, 3], vec![0, 2]]));
        let e = parse_same("1, 5\n1, 2\nthree", 3).expect_err("bad");
        assert!(e.iter().any(|p| p.contains("no description 5")), "{e:?}");
        assert!(e.iter().any(|p| p.contains("1 is in more than one line")), "{e:?}");
        assert!(e.iter().any(|p| p.contains("`three`")), "{e:?}");
        assert!(parse_same("2", 3).expect_err("one").iter().any(|p| p.contains("names one description")));
    }

    #[test]
    fn behaviors_the_skeleton_lacks_become_annotations() {
        let mut d = demo(&["open the drawer", "", ""]);
        d.segments[1].behavior = "lift-block-table".into();
        d.segments[1].args = vec!["red-block".into(), "table".into()];
        d.segments[1].language = None;
        d.segments[2].behavior = "close-drawer".into();
        d.segments[2].args = vec!["drawer".into()];
        d.segments[2].language = Some("close the drawer".into());
        let (out, gone) = unname_unknown(std::slice::from_ref(&d), |b| b == "close-drawer");
        assert_eq!(gone.into_iter().collect::<Vec<_>>(), ["lift-block-table"]);
        let s = &out[0].segments;
        assert_eq!((s[1].behavior.as_str(), s[1].args.len(), s[1].language.as_deref()), ("", 0, Some("lift-block-table red-block table")));
        assert_eq!((s[2].behavior.as_str(), s[2].args.len()), ("close-drawer", 1), "a behavior the skeleton has is kept as given");
        let objects = vec![OBJECTS.iter().map(|s| s.to_string()).collect::<Vec<_>>()];
        let segs = segments(&out, &objects).expect("labelled");
        assert_eq!(segs.len(), 2);
        // Read as the simulator's own annotation of that call ("lift block
        // table red block table") is: the same task for every block.
        let sim = labels::read("lift block table red block table", OBJECTS);
        assert_eq!((segs[1].reading.as_str(), &segs[1].mentions), (sim.task.as_str(), &sim.mentions.into_iter().map(|m| m.object).collect::<Vec<_>>()));
        assert!(segs[1].mentions.contains(&"red-block".to_string()));
    }

    #[test]
    fn tasks_see_their_neighbours() {
        let d = demo(&["open the drawer", "lift the red block from the table", "place the red block in the drawer"]);
        let objects = vec![OBJECTS.iter().map(|s| s.to_string()).collect::<Vec<_>>()];
        let segs = segments(std::slice::from_ref(&d), &objects).expect("labelled");
        let g = groups(&segs);
        let t = tasks(std::slice::from_ref(&d), &segs, &g);
        let lift = &t["lift_block_from_table"];
        assert_eq!(lift.previous.iter().collect::<Vec<_>>(), ["open_drawer"]);
        assert_eq!(lift.next.iter().collect::<Vec<_>>(), ["place_block_in_drawer"]);
        assert_eq!(task_of_segments(&t, segs.len())[2], "place_block_in_drawer");
    }
}
