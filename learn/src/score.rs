//! Scoring bound classifiers against the demos' ground truth (`bladec
//! score`, and the held-out columns of `report.json`): every perceived
//! frame of every demo becomes the observation a robot would have there
//! (the argument clouds now and at the start), goes through the runtime's
//! `ManifestPerception` (the batched path the executor runs), and each
//! reading of a classifier is compared with the truth where the truth is
//! observable (the camera sees the atom's arguments; a hidden object's
//! atoms are left to the executor's belief, not to perception).

use crate::dataset::DemoData;
use crate::error::LearnError;
use crate::metrics::{Counts, Scores};
use bladec_demo::observations::{cloud_feature, CLOUD_FIELD, FEATURE_CHANNELS, START_CLOUD_FIELD};
use bladec_runtime::bindings::{ManifestPerception, ModelLoader};
use bladec_runtime::manifest::{Binding, Manifest};
use bladec_runtime::{Observation, Perception, Tensor, Vocabulary};
use serde::Serialize;
use std::collections::{BTreeMap, HashMap};
use std::path::Path;
use std::time::{Duration, Instant};

/// A predicate's counts.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PredicateScore {
    pub name: String,
    #[serde(flatten)]
    pub scores: Scores,
}

/// `bladec score --format json`: per predicate, then summed over all, the
/// unary (object states) and the binary (relations) predicates.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ScoreTable {
    pub predicates: Vec<PredicateScore>,
    pub overall: Scores,
    pub unary: Scores,
    pub binary: Scores,
}

/// Counts per predicate with each predicate's arity.
#[derive(Clone, Debug, Default)]
pub struct Tally {
    pub counts: BTreeMap<String, (usize, Counts)>,
    /// Perceptions run and the time they took (observation building excluded).
    pub perceptions: u64,
    pub perceive_time: Duration,
}

impl Tally {
    pub fn table(&self) -> ScoreTable {
        let (mut overall, mut unary, mut binary) = (Counts::default(), Counts::default(), Counts::default());
        let mut predicates = Vec::new();
        for (name, (arity, c)) in &self.counts {
            overall.merge(c);
            match arity {
                1 => unary.merge(c),
                2 => binary.merge(c),
                _ => {}
            }
            predicates.push(PredicateScore { name: name.clone(), scores: c.scores() });
        }
        ScoreTable { predicates, overall: overall.scores(), unary: unary.scores(), binary: binary.scores() }
    }
}

/// The observation at perceived frame `fi` of `demo`: each object's cloud
/// now and at the demo's first perceived frame.
pub fn observation(demo: &DemoData, fi: usize) -> Result<Observation, LearnError> {
    let mut obs = Observation { frame: demo.frames[fi] as u64, ..Default::default() };
    let n = demo.points;
    for (prefix, at) in [(CLOUD_FIELD, fi), (START_CLOUD_FIELD, 0)] {
        for c in &demo.clouds[at] {
            let data = cloud_feature(c, n).map_err(|e| LearnError::at(&demo.trace, None, e))?;
            obs.features.insert(format!("{prefix}{}", c.object), Tensor::new(vec![n, FEATURE_CHANNELS], data)?);
        }
    }
    Ok(obs)
}

/// A problem over the demo's objects whose initial state is the demo's,
/// so that classifier scopes see the objects' tags.
pub fn problem_text(domain_name: &str, demo: &DemoData) -> String {
    let mut s = format!("(define (problem {}-objects) (:domain {domain_name})\n  (:objects", sanitize(&demo.id));
    for (o, t) in &demo.objects {
        s.push_str(&format!(" {o} - {t}"));
    }
    s.push_str(")\n  (:init");
    for a in &demo.init {
        if !a.trim_start().starts_with("(not") {
            s.push(' ');
            s.push_str(a);
        }
    }
    s.push_str(")\n  (:goal (and)))\n");
    s
}

fn sanitize(id: &str) -> String {
    let s: String = id.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '-' }).collect();
    if s.starts_with(|c: char| c.is_ascii_alphabetic()) {
        s
    } else {
        format!("demo-{s}")
    }
}

/// Scores the classifiers of the manifest (`manifest_text`, read from
/// `manifest_path`) on every perceived frame of `demos`.
pub fn score(
    manifest_path: &Path,
    manifest_text: &str,
    domain_src: &str,
    demos: &[&DemoData],
    loader: &mut dyn ModelLoader,
    progress: &mut dyn crate::progress::Progress,
) -> Result<Tally, LearnError> {
    let name = crate::domain::name(domain_src)?;
    let mut tally = Tally::default();
    // One vocabulary and perception per distinct problem (usually one).
    let mut cache: HashMap<String, (Vocabulary, ManifestPerception, BTreeMap<String, usize>)> = HashMap::new();
    progress.begin("scoring", demos.iter().map(|d| d.frames.len() as u64).sum());
    for demo in demos {
        let text = problem_text(&name, demo);
        if !cache.contains_key(&text) {
            let vocab = bladec_runtime::Vocabulary::load(domain_src, &text)
                .map_err(|e| LearnError::at(&demo.trace, None, format!("its objects do not fit the domain: {e}")))?;
            let manifest = Manifest::parse(manifest_path, manifest_text, &vocab)?;
            let bound: BTreeMap<String, usize> = manifest
                .predicates
                .iter()
                .filter(|(_, b)| matches!(b, Binding::Model(_)))
                .filter_map(|(p, _)| vocab.predicate(p).map(|id| (p.clone(), vocab.domain.predicates[id.index()].params.len())))
                .collect();
            let perception = ManifestPerception::new(manifest, &vocab, loader)?;
            cache.insert(text.clone(), (vocab, perception, bound));
        }
        let Some((vocab, perception, bound)) = cache.get_mut(&text) else { continue };
        for (p, &arity) in bound.iter() {
            tally.counts.entry(p.clone()).or_insert((arity, Counts::default()));
        }
        let truth = demo.truth()?;
        let mut at: HashMap<(u32, &str), (bool, bool)> = HashMap::with_capacity(truth.len());
        for t in &truth {
            at.insert((t.frame, t.atom.as_str()), (t.value, t.observable));
        }
        for fi in 0..demo.frames.len() {
            let obs = observation(demo, fi)?;
            let t0 = Instant::now();
            let readings = perception.perceive(&obs, vocab).map_err(bladec_runtime::RuntimeError::Perception)?;
            tally.perceive_time += t0.elapsed();
            tally.perceptions += 1;
            for r in readings {
                let p = vocab.predicate_name(r.atom.predicate);
                let Some(entry) = tally.counts.get_mut(&p) else { continue };
                let atom = vocab.atom_text(&r.atom);
                if let Some(&(value, true)) = at.get(&(demo.frames[fi], atom.as_str())) {
                    entry.1.add(r.value, value);
                }
            }
            progress.advance(1);
        }
    }
    progress.end("");
    Ok(tally)
}
