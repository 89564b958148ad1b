//! Abstract verification (the paper's Algorithm 1) and the primitive-level
//! checks: a segment's primitives must match its behavior's `:body`, and a
//! demo's primitive stream must be runnable by the gripper automaton.

use super::culprit::{self, LiteralFinding, Suspect};
use super::episode::{Check, Episode, Origin};
use super::format::{check_view_order, DemoError, DemoTrace};
use super::ground::Tri;
use super::view::{DemoView, PrimitiveView};
use super::world::{resolve_view, DomainIndex, ObjectSource, Reuse, World};
use bladec_compiler::ir::{ActionDef, Term};
use serde::Serialize;

/// What kind of check a finding comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum FindingKind {
    /// A precondition literal disagrees with the map (Algorithm 1).
    Precondition,
    /// A non-literal precondition conjunct (or, exists, equality, ...) is
    /// false under three-valued evaluation.
    Condition,
    /// The segment's primitives do not match the behavior's body.
    Body,
    /// The primitive stream breaks the gripper automaton.
    Gripper,
}

/// `true`/`false` for literals, text for primitive-level findings.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
#[serde(untagged)]
pub enum Value {
    Bool(bool),
    Text(String),
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Finding {
    pub demo: String,
    /// 0-based index into the demo's `segments`.
    pub segment: u32,
    pub behavior: String,
    /// The ground literal (`(not (lifted red-block))`), condition, or primitives.
    pub literal: String,
    pub expected: Value,
    pub found: Value,
    /// The earlier segment whose precondition or effect set the conflicting
    /// value; `null` when it came from `init` or does not apply.
    pub set_by_segment: Option<u32>,
    pub kind: FindingKind,
    /// `init`, `precondition` or `effect`, for literal findings.
    pub set_by: Option<&'static str>,
    /// The precondition level of the literal.
    pub level: Option<u32>,
    /// The segment's first frame.
    pub frame: u32,
    pub message: String,
    /// The segments that ran between the one that set the value found and
    /// this one (all earlier segments when the value came from `init`).
    pub between: Vec<u32>,
    /// Who likely caused it, highest share first: this segment (`checker`),
    /// the one that set the value (`setter`), the last one that needed the
    /// value and left it (`keeper`), and those between that could have
    /// changed it (`changer`, `toucher`); see [`culprit`].
    pub culprits: Vec<Suspect>,
}

#[derive(Clone, Copy, Debug)]
pub struct Options {
    /// Also check segment primitives against bodies and the gripper automaton.
    pub primitives: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options { primitives: true }
    }
}

/// One demo verified.
#[derive(Clone, Debug)]
pub struct DemoReport {
    pub id: String,
    pub objects: ObjectSource,
    /// Per segment: its behavior (index into the domain's actions) and
    /// whether the occurrence is erroneous.
    pub occurrences: Vec<(u32, bool)>,
    pub findings: Vec<Finding>,
}

/// Runs Algorithm 1 (and the primitive checks) on one demo.
pub fn verify_demo(ix: &DomainIndex, demo: &DemoTrace, opts: &Options) -> Result<DemoReport, DemoError> {
    verify_demo_with(ix, demo, opts, &mut Reuse::default())
}

/// [`verify_demo`], reusing the previous demo's world when the objects are
/// the same (one [`Reuse`] per thread).
pub fn verify_demo_with(ix: &DomainIndex, demo: &DemoTrace, opts: &Options, reuse: &mut Reuse) -> Result<DemoReport, DemoError> {
    verify_view(ix, &DemoView::of(demo), opts, reuse)
}

/// [`verify_demo_with`] on a view (what the CLI reads demos into).
pub fn verify_view(ix: &DomainIndex, demo: &DemoView, opts: &Options, reuse: &mut Reuse) -> Result<DemoReport, DemoError> {
    check_view_order(demo)?;
    let resolved = resolve_view(ix, demo, reuse)?;
    let (mut ep, calls) = Episode::new(ix, resolved);
    let mut findings = Vec::new();
    for (i, call) in calls.iter().enumerate() {
        let index = i as u32;
        let seg = &demo.segments[i];
        let behavior = || ix.action_name(call.action);
        ep.step(index, call);
        let step = &ep.last;
        for lit in &step.literals {
            if let Check::Disagrees { found, origin, confirmed } = lit.check {
                let atom = ep.world.atom_text(ix, lit.atom);
                let literal = if lit.value { atom.clone() } else { format!("(not {atom})") };
                let by = match origin {
                    Origin::Init => "the demo's init".to_string(),
                    Origin::Precondition(s) => format!("a precondition of segment {s} ({})", demo.segment_text(&demo.segments[s as usize])),
                    Origin::Effect(s) => format!("an effect of segment {s} ({})", demo.segment_text(&demo.segments[s as usize])),
                };
                let analysis = culprit::literal(ix, &ep.world, &calls, &LiteralFinding { segment: index, atom: lit.atom, found, origin, confirmed });
                findings.push(Finding {
                    demo: demo.id.to_string(),
                    segment: index,
                    behavior: behavior(),
                    message: format!("{} needs {literal}, but {atom} is {found}, set by {by}", demo.segment_text(seg)),
                    literal,
                    expected: Value::Bool(lit.value),
                    found: Value::Bool(found),
                    set_by_segment: origin.segment(),
                    kind: FindingKind::Precondition,
                    set_by: Some(origin.kind()),
                    level: Some(lit.level),
                    frame: seg.start,
                    between: analysis.between,
                    culprits: analysis.suspects,
                });
            }
        }
        for c in &step.complex {
            if c.value == Tri::False {
                let literal = c.cond.text(ix, &ep.world);
                // The most recent segment that decided one of its atoms.
                let mut atoms = Vec::new();
                c.cond.atoms(&mut atoms);
                let by = atoms.iter().filter_map(|&a| ep.state.origin(a)).filter_map(|o| o.segment()).filter(|&s| s != index).max();
                let analysis = culprit::local(ix, &calls, index, by);
                findings.push(Finding {
                    demo: demo.id.to_string(),
                    segment: index,
                    behavior: behavior(),
                    message: format!("{} needs {literal}, which is false here", demo.segment_text(seg)),
                    literal,
                    expected: Value::Bool(true),
                    found: Value::Bool(false),
                    set_by_segment: by,
                    kind: FindingKind::Condition,
                    set_by: None,
                    level: Some(c.level),
                    frame: seg.start,
                    between: analysis.between,
                    culprits: analysis.suspects,
                });
            }
        }
        if opts.primitives {
            if let Some(prims) = demo.segment_primitives(seg) {
                let action = &ix.domain.actions[call.action.index()];
                if let Some(f) = check_body(ix, &ep.world, action, &call.args, demo, prims) {
                    let culprits = culprit::local(ix, &calls, index, None).suspects;
                    findings.push(Finding { demo: demo.id.to_string(), segment: index, behavior: behavior(), frame: seg.start, culprits, ..f });
                }
            }
        }
    }
    if opts.primitives {
        let from = findings.len();
        gripper(ix, demo, &mut findings);
        for f in &mut findings[from..] {
            f.culprits = culprit::local(ix, &calls, f.segment, None).suspects;
        }
    }
    findings.sort_by_key(|f| f.segment);
    let mut occurrences: Vec<(u32, bool)> = calls.iter().map(|c| (c.action.0, false)).collect();
    for f in &findings {
        if let Some(o) = occurrences.get_mut(f.segment as usize) {
            o.1 = true;
        }
    }
    let objects = ep.world.source;
    reuse.recycle(ep.into_world());
    Ok(DemoReport { id: demo.id.to_string(), objects, occurrences, findings })
}

/// Names are case-insensitive; most are written as declared.
fn same_name(a: &str, b: &str) -> bool {
    a == b || a.eq_ignore_ascii_case(b)
}

fn steps_text(demo: &DemoView, prims: &[PrimitiveView]) -> String {
    let parts: Vec<String> = prims.iter().map(|p| demo.prim_text(p)).collect();
    format!("(then {})", parts.join(" "))
}

/// The segment's primitives must be the body's, with the arguments it
/// names (a primitive may leave trailing arguments out).
fn check_body(ix: &DomainIndex, world: &World, action: &ActionDef, args: &[u32], demo: &DemoView, prims: &[PrimitiveView]) -> Option<Finding> {
    let body = action.body.as_ref()?;
    let lib = &ix.domain.primitives;
    // The object a body argument must be, if the body names one.
    let object = |t: &Term| -> Option<&str> {
        let o = match *t {
            Term::Var(v) => *args.get(v.index())?,
            Term::Object(c) => *world.constants.get(c.index())?,
        };
        world.names.get(o as usize).map(String::as_str)
    };
    let matches = body.steps.len() == prims.len()
        && body.steps.iter().zip(prims).all(|(step, p)| {
            same_name(ix.domain.name_of(lib.primitives[step.primitive.index()].name), demo.prim_name(p))
                && step.args.iter().zip(demo.prim_args(p)).all(|(t, a)| object(t).is_none_or(|o| same_name(o, a)))
        });
    if matches {
        return None;
    }
    let expected_parts: Vec<String> = body
        .steps
        .iter()
        .map(|step| {
            let name = ix.domain.name_of(lib.primitives[step.primitive.index()].name);
            let ground: Vec<String> = step.args.iter().map(|t| object(t).unwrap_or("?").to_string()).collect();
            super::format::call_text(name, &ground)
        })
        .collect();
    let expected = format!("(then {})", expected_parts.join(" "));
    let found = steps_text(demo, prims);
    Some(Finding {
        demo: String::new(),
        segment: 0,
        behavior: String::new(),
        message: format!("the primitives {found} do not match the body {expected}"),
        literal: found.clone(),
        expected: Value::Text(expected),
        found: Value::Text(found),
        set_by_segment: None,
        kind: FindingKind::Body,
        set_by: None,
        level: None,
        frame: 0,
        between: Vec::new(),
        culprits: Vec::new(),
    })
}

/// Runs the gripper automaton over the demo's primitive stream: the
/// top-level `primitives` when given, else the segments' in order.
fn gripper(ix: &DomainIndex, demo: &DemoView, findings: &mut Vec<Finding>) {
    let lib = &ix.domain.primitives;
    if demo.segments.is_empty() {
        return;
    }
    let own = demo.segments.iter().enumerate().flat_map(|(i, s)| demo.segment_primitives(s).into_iter().flatten().map(move |p| (p, Some(i))));
    let top = demo.top_primitives().iter().map(|p| (p, None));
    let stream: Box<dyn Iterator<Item = (&PrimitiveView, Option<usize>)>> = if demo.top_primitives().is_empty() { Box::new(own) } else { Box::new(top) };
    let owner = |p: &PrimitiveView, seg: Option<usize>| -> usize {
        seg.or_else(|| demo.segments.iter().position(|s| s.start <= p.start && p.start <= s.end))
            .or_else(|| demo.segments.iter().position(|s| s.start > p.start))
            .unwrap_or(demo.segments.len() - 1)
    };
    let all: u64 = if lib.states.len() >= 64 { u64::MAX } else { (1u64 << lib.states.len()) - 1 };
    let mut current = all;
    let mut prev: Option<&PrimitiveView> = None;
    let state_name = |s: usize| ix.domain.name_of(lib.states[s]).to_string();
    for (p, seg) in stream {
        let name = demo.prim_name(p);
        let Some(def) = ix.primitive(name).map(|i| &lib.primitives[i]) else {
            let i = owner(p, seg);
            let names: Vec<&str> = lib.primitives.iter().map(|d| ix.domain.name_of(d.name)).collect();
            findings.push(gripper_finding(
                demo,
                i,
                p,
                Value::Text(format!("one of the primitives {}", names.join(", "))),
                Value::Text(name.to_ascii_lowercase()),
                format!("`{name}` is not a contact primitive"),
            ));
            current = all;
            prev = Some(p);
            continue;
        };
        let from = def.from.iter().fold(0u64, |m, s| m | (1 << s.index()));
        if current & from == 0 {
            let i = owner(p, seg);
            let needs: Vec<String> = def.from.iter().map(|s| state_name(s.index())).collect();
            let now: Vec<String> = (0..lib.states.len()).filter(|s| current & (1 << s) != 0).map(state_name).collect();
            let after = prev.map(|q| format!(" after {}", demo.prim_text(q))).unwrap_or_default();
            findings.push(gripper_finding(
                demo,
                i,
                p,
                Value::Text(format!("gripper {}", needs.join(" or "))),
                Value::Text(format!("gripper {}{after}", now.join(" or "))),
                format!("{} cannot come here: it needs the gripper {}, but it is {}{after}", demo.prim_text(p), needs.join(" or "), now.join(" or ")),
            ));
        }
        current = 1 << def.to.index();
        prev = Some(p);
    }
}

fn gripper_finding(demo: &DemoView, i: usize, p: &PrimitiveView, expected: Value, found: Value, message: String) -> Finding {
    let seg = &demo.segments[i];
    Finding {
        demo: demo.id.to_string(),
        segment: i as u32,
        behavior: demo.behavior(seg).to_ascii_lowercase(),
        literal: demo.prim_text(p),
        expected,
        found,
        set_by_segment: None,
        kind: FindingKind::Gripper,
        set_by: None,
        level: None,
        frame: p.start,
        message,
        between: Vec::new(),
        culprits: Vec::new(),
    }
}

/// Occurrence counts per behavior, summed over demos.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Tally {
    pub demos: u64,
    pub occurrences: Vec<u64>,
    pub erroneous: Vec<u64>,
}

/// One row of the per-behavior table.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BehaviorStat {
    pub name: String,
    pub occurrences: u64,
    pub erroneous: u64,
    pub error_rate: f64,
    pub regenerate: bool,
    /// Findings' culprit shares blamed on this behavior, over the demos
    /// that are not outliers ([`crate::blame`]); 0 until annotated.
    pub blame: f64,
    /// Among the likely causes: at least half the top blame.
    pub culprit: bool,
}

impl Tally {
    pub fn new(ix: &DomainIndex) -> Self {
        let n = ix.domain.actions.len();
        Tally { demos: 0, occurrences: vec![0; n], erroneous: vec![0; n] }
    }

    pub fn add(&mut self, report: &DemoReport) {
        self.demos += 1;
        for &(a, bad) in &report.occurrences {
            self.occurrences[a as usize] += 1;
            if bad {
                self.erroneous[a as usize] += 1;
            }
        }
    }

    pub fn merge(&mut self, other: &Tally) {
        self.demos += other.demos;
        for (a, b) in self.occurrences.iter_mut().zip(&other.occurrences) {
            *a += b;
        }
        for (a, b) in self.erroneous.iter_mut().zip(&other.erroneous) {
            *a += b;
        }
    }

    /// Every behavior of the domain, in declaration order; `regenerate`
    /// when the error rate exceeds `threshold` (Algorithm 1, last loop).
    pub fn behaviors(&self, ix: &DomainIndex, threshold: f64) -> Vec<BehaviorStat> {
        (0..self.occurrences.len())
            .map(|i| BehaviorStat::new(ix.action_name(bladec_compiler::ir::ActionId(i as u32)), self.occurrences[i], self.erroneous[i], threshold))
            .collect()
    }
}

impl BehaviorStat {
    /// The row of a behavior seen `occurrences` times, `erroneous` of them
    /// wrong: the one definition of the error rate and of `regenerate`.
    pub fn new(name: String, occurrences: u64, erroneous: u64, threshold: f64) -> Self {
        let rate = if occurrences == 0 { 0.0 } else { erroneous as f64 / occurrences as f64 };
        BehaviorStat { name, occurrences, erroneous, error_rate: rate, regenerate: rate > threshold, blame: 0.0, culprit: false }
    }
}
