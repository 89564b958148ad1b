//! One propose run, the paper's loop: group the annotations into tasks;
//! ask the model for one behavior per task (syntax, type and format
//! problems go back to it, a bounded number of times); map every
//! annotated segment to a call of its task's behavior; re-segment the
//! demos by the proposed bodies; verify (Algorithm 1, with culprits and
//! outliers); ask again, with the findings, for the behaviors over the
//! threshold and the likely culprits; for a bounded number of rounds.

use crate::answer::code_block;
use crate::client::{Client, LlmError, Message};
use crate::labels;
use crate::library::{Library, Proposal};
use crate::mapping::{self, Mapped, Occurrence};
use crate::prompt::Templates;
use crate::report::{Report, Round, TaskEntry};
use bladec_compiler::fmt::{format_source, FormatOptions};
use bladec_compiler::ir::Domain;
use bladec_demo::blame::Blame;
use bladec_demo::resegment::resegment;
use bladec_demo::verify::{verify_demo, DemoReport, Options as VerifyOptions};
use bladec_demo::{DemoTrace, DomainIndex, Finding, PrimitiveCall, Tally};
use bladec_grammar::ast::PredicateKind;
use std::collections::{BTreeMap, BTreeSet};

#[derive(Clone, Debug)]
pub struct Options {
    /// Verification rounds after the first proposal (regenerations).
    pub rounds: u32,
    pub threshold: f64,
    /// Repairs per request for syntax, type and format problems.
    pub repairs: u32,
    /// Check segment primitives against bodies and the gripper automaton.
    pub primitives: bool,
    /// The environment description (`**Task Environment:**`); generated
    /// from the demos' objects when absent.
    pub environment: Option<String>,
}

impl Default for Options {
    fn default() -> Self {
        Options { rounds: 3, threshold: 0.2, repairs: 2, primitives: true, environment: None }
    }
}

/// What a run gives: the library (formatted), the report, the demos mapped
/// and re-segmented.
pub struct Outcome {
    pub domain: String,
    pub report: Report,
    pub demos: Vec<DemoTrace>,
}

#[derive(Debug)]
pub enum ProposeError {
    /// The skeleton does not check; the diagnostics, rendered.
    Skeleton(Vec<String>),
    /// A demo cannot be used (which, and why).
    Demo(String),
    Llm(LlmError),
    Prompt(String),
}

impl std::fmt::Display for ProposeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ProposeError::Skeleton(d) => write!(f, "the skeleton does not check:\n{}", d.join("\n")),
            ProposeError::Demo(m) | ProposeError::Prompt(m) => write!(f, "{m}"),
            ProposeError::Llm(e) => write!(f, "{e}"),
        }
    }
}

impl From<LlmError> for ProposeError {
    fn from(e: LlmError) -> Self {
        ProposeError::Llm(e)
    }
}

/// One annotated segment: where, its task, the objects its label names,
/// the primitives observed around it.
struct Seg {
    demo: usize,
    segment: usize,
    task: String,
    label: String,
    mentions: Vec<String>,
    primitives: Vec<(String, Vec<String>)>,
}

struct Task {
    label: String,
    segs: Vec<usize>,
    sequences: Vec<String>,
    previous: BTreeSet<String>,
    next: BTreeSet<String>,
}

/// Sequences shown per task (the prompt grows with each).
const MAX_SEQUENCES: usize = 6;
/// Findings shown per behavior in a regeneration prompt.
const MAX_FINDINGS: usize = 6;

/// The demo's objects with type names: its own, the problem's, or the
/// names its primitives use (typed as the domain's first type).
fn objects_of(demo: &DemoTrace, problem: Option<&[(String, String)]>, fallback: &str) -> Vec<(String, String)> {
    if let Some(o) = &demo.objects {
        return o.iter().map(|(a, b)| (a.to_ascii_lowercase(), b.to_ascii_lowercase())).collect();
    }
    if let Some(p) = problem {
        return p.to_vec();
    }
    let mut names = BTreeSet::new();
    for p in demo.primitives.iter().chain(demo.segments.iter().flat_map(|s| s.primitives.iter().flatten())) {
        names.extend(p.args.iter().filter(|a| !a.is_empty()).map(|a| a.to_ascii_lowercase()));
    }
    names.into_iter().map(|n| (n, fallback.to_string())).collect()
}

/// The primitives observed in a segment's window: the demo's stream where
/// it has one (what really happened, noise included), else its own.
fn window(demo: &DemoTrace, s: &bladec_demo::Segment) -> Vec<PrimitiveCall> {
    if demo.primitives.is_empty() {
        return s.primitives.clone().unwrap_or_default();
    }
    demo.primitives.iter().filter(|p| p.end >= s.start && p.start <= s.end).cloned().collect()
}

/// The paper's `primitive_sequence` block.
fn sequence_text(prims: &[(String, Vec<String>)]) -> String {
    let mut s = String::from("<code name=\"primitive_sequence\">\nprimitives = [\n");
    for (name, args) in prims {
        let args = if args.is_empty() { vec![String::new()] } else { args.clone() };
        s.push_str(&format!("  {}\n", serde_json::json!({"name": name, "arguments": args})));
    }
    s.push_str("]\n</code>");
    s
}

pub(crate) fn predicates_text(d: &Domain) -> String {
    let mut s = String::from("**Predicates for Preconditions and Effects:**\nThe list of all possible predicates for defining the preconditions and effects of the high-level routine are listed below:\n");
    for p in &d.predicates {
        let params: Vec<String> = p
            .params
            .iter()
            .map(|q| {
                let t: Vec<&str> = q.types.iter().map(|t| d.name_of(d.types[t.index()].name)).collect();
                format!("{} - {}", d.name_of(q.name), t.join(" "))
            })
            .collect();
        let head = if params.is_empty() { format!("({})", d.name_of(p.name)) } else { format!("({} {})", d.name_of(p.name), params.join(" ")) };
        let kind = match p.kind {
            PredicateKind::Ordinary => "",
            PredicateKind::Geometric => " (geometric: computed from the scene, usable in :precondition-level 2 and in effects)",
            PredicateKind::Visibility => " (visibility: whether the object can be observed)",
        };
        let doc = p.doc.as_deref().map(|x| x.split_whitespace().collect::<Vec<_>>().join(" ")).unwrap_or_default();
        s.push_str(&format!("- {head}:{}{kind}\n", if doc.is_empty() { String::new() } else { format!(" {doc}") }));
    }
    s
}

/// A run in progress.
struct Run<'a, 'c> {
    lib: Library<'a>,
    templates: &'a Templates,
    client: &'a mut Client<'c>,
    system: String,
    /// Behaviors the skeleton itself defines.
    skeleton_actions: usize,
    opts: &'a Options,
    report: Report,
    /// Mapping answers of the model, by request text.
    asked_maps: BTreeMap<String, Option<Vec<String>>>,
}

impl Run<'_, '_> {
    fn messages_for(&self, task: &Task, extra: Option<&str>) -> Result<Vec<Message>, ProposeError> {
        let list = |s: &BTreeSet<String>| if s.is_empty() { "none".to_string() } else { s.iter().cloned().collect::<Vec<_>>().join(", ") };
        let mut user = self
            .templates
            .render(
                "task",
                &[("label", &task.label), ("sequences", &task.sequences.join("\n\n")), ("previous", &list(&task.previous)), ("next", &list(&task.next))],
            )
            .map_err(ProposeError::Prompt)?;
        if let Some(x) = extra {
            user.push_str("\n\n");
            user.push_str(x);
        }
        Ok(vec![Message::system(self.system.clone()), Message::user(user)])
    }

    /// Asks for task's behavior until one passes the front end, or the
    /// repairs run out (then `Err(reason)`). `extra` is appended to the
    /// task prompt (the findings, when regenerating).
    fn ask(&mut self, task: &Task, extra: Option<&str>, round: &mut Round) -> Result<Result<Proposal, String>, ProposeError> {
        let mut messages = self.messages_for(task, extra)?;
        let purpose = if extra.is_some() { "regenerate" } else { "propose" };
        let mut last = String::new();
        for attempt in 0..=self.opts.repairs {
            let ex = self.client.complete(&format!("{purpose} {}", task.label), &messages)?;
            self.report.add(&ex);
            let answer = ex.answers.first().cloned().unwrap_or_default();
            let problems = self.problems(&task.label, &answer);
            match problems {
                Ok(p) => {
                    round.accepted.push(p.name.clone());
                    return Ok(Ok(p));
                }
                Err(problems) => {
                    last = problems.join("; ");
                    if attempt == self.opts.repairs {
                        break;
                    }
                    round.repairs += 1;
                    let repair =
                        self.templates.render("repair", &[("label", &task.label), ("problems", &problems.join("\n"))]).map_err(ProposeError::Prompt)?;
                    messages.push(Message::assistant(answer));
                    messages.push(Message::user(repair));
                }
            }
        }
        Ok(Err(last))
    }

    /// The proposal in `answer` for `task`, or what is wrong with it.
    fn problems(&self, task: &str, answer: &str) -> Result<Proposal, Vec<String>> {
        let block = code_block(answer, "mechanism").map_err(|m| vec![format!("- {m}")])?;
        let head = block.trim_start().trim_start_matches('(').trim_start();
        let keyword = head.split_whitespace().next().unwrap_or("");
        if !matches!(keyword.to_ascii_lowercase().as_str(), ":action" | ":mechanism" | ":behavior") {
            return Err(vec![format!("- the block must hold one (:mechanism NAME ...) definition, but it starts with `{keyword}`")]);
        }
        let name = head.split_whitespace().nth(1).unwrap_or("").trim_end_matches(')').to_ascii_lowercase();
        if let Some((other, _)) = self.lib.behaviors.iter().find(|(t, p)| t.as_str() != task && p.name == name) {
            return Err(vec![format!("- the name `{name}` is already the behavior of the task \"{other}\"; give this task's behavior its own name")]);
        }
        let p = Proposal { name, text: block.to_string() };
        let assembled = self.lib.assemble(Some((task, &p))).map_err(|e| vec![e])?;
        let analysis = self.lib.check(&assembled.text);
        let problems = self.lib.problems_of(&assembled, &analysis, task);
        if !problems.is_empty() {
            return Err(problems);
        }
        let defined = analysis.domain.as_ref().map_or(0, |d| d.actions.len());
        let others = self.lib.behaviors.keys().filter(|t| t.as_str() != task).count();
        if defined != self.skeleton_actions + others + 1 {
            return Err(vec!["- the block must hold exactly one behavior definition".into()]);
        }
        Ok(p)
    }

    /// The call of `seg`'s behavior, or why there is none.
    fn map_segment(
        &mut self,
        domain: &Domain,
        demo: &DemoTrace,
        objects: &[(String, String)],
        seg: &Seg,
    ) -> Result<(String, Vec<String>, &'static str), String> {
        let prop = self.lib.behaviors.get(&seg.task).ok_or_else(|| format!("the task \"{}\" has no behavior", seg.task))?;
        let action = domain.actions.iter().find(|a| domain.name_of(a.name).eq_ignore_ascii_case(&prop.name)).ok_or("the behavior is not in the library")?;
        let types = bladec_compiler::types::TypeTable::new(&domain.types);
        let statics = mapping::static_predicates(domain);
        let occ = Occurrence { objects, init: &demo.init, primitives: &seg.primitives, mentions: &seg.mentions };
        match mapping::map(domain, &types, &statics, action, &occ) {
            Mapped::Args { args, how } => Ok((prop.name.clone(), args, how)),
            Mapped::Open { candidates, .. } => {
                let params: Vec<String> = action.params().iter().map(|p| domain.name_of(p.name).to_string()).collect();
                let prims: Vec<String> =
                    seg.primitives.iter().map(|(n, a)| format!("({n}{})", a.iter().map(|x| format!(" {x}")).collect::<String>())).collect();
                let known: Vec<String> = params.iter().zip(&candidates).map(|(p, c)| format!("{p}: one of {}", c.join(", "))).collect();
                let example: Vec<String> = candidates.iter().map(|c| c.first().cloned().unwrap_or_else(|| "?".into())).collect();
                let prompt = self
                    .templates
                    .render(
                        "mapping",
                        &[
                            ("label", &seg.label),
                            ("behavior", &prop.text),
                            ("primitives", &prims.join(" ")),
                            ("objects", &objects.iter().map(|(n, t)| format!("{n} - {t}")).collect::<Vec<_>>().join(", ")),
                            ("known", &format!("Candidates by type and the demonstration's facts: {}", known.join("; "))),
                            ("name", &prop.name),
                            ("example_args", &example.join(" ")),
                        ],
                    )
                    .map_err(|e| e.to_string())?;
                if let Some(cached) = self.asked_maps.get(&prompt) {
                    return cached.clone().map(|a| (prop.name.clone(), a, "model")).ok_or_else(|| "the model named no valid call".into());
                }
                let name = prop.name.clone();
                let messages = [Message::system(self.system.clone()), Message::user(prompt.clone())];
                let ex = self.client.complete(&format!("map {}", seg.label), &messages).map_err(|e| e.to_string())?;
                self.report.add(&ex);
                let answer = ex.answers.first().cloned().unwrap_or_default();
                let parsed = code_block(&answer, "call").ok().and_then(|c| {
                    let inner = c.trim().strip_prefix('(')?.strip_suffix(')')?;
                    let mut words = inner.split_whitespace();
                    (words.next()?.eq_ignore_ascii_case(&name)).then(|| words.map(|w| w.to_ascii_lowercase()).collect::<Vec<_>>())
                });
                // The model's call must fit the parameters' candidates.
                let valid = parsed.filter(|a| a.len() == candidates.len() && a.iter().zip(&candidates).all(|(x, c)| c.contains(x)));
                self.asked_maps.insert(prompt, valid.clone());
                valid.map(|a| (name, a, "model")).ok_or_else(|| format!("the model's answer names no valid call of `{}`: {}", prop.name, answer.trim()))
            }
        }
    }
}

fn findings_text(name: &str, findings: &[&Finding]) -> String {
    let mut own = Vec::new();
    let mut caused = Vec::new();
    for f in findings {
        if f.behavior.eq_ignore_ascii_case(name) && own.len() < MAX_FINDINGS {
            own.push(format!("- in demo {} segment {}: {}", f.demo, f.segment, f.message));
        }
        if let Some(top) = f.culprits.first().filter(|c| c.behavior.eq_ignore_ascii_case(name) && c.segment != f.segment) {
            if caused.len() < MAX_FINDINGS {
                caused.push(format!("- in demo {} segment {} ({}): {}; it shows at segment {}: {}", f.demo, top.segment, name, top.why, f.segment, f.message));
            }
        }
    }
    let mut s = String::new();
    if !own.is_empty() {
        s.push_str("Its preconditions fail in these occurrences:\n");
        s.push_str(&own.join("\n"));
        s.push('\n');
    }
    if !caused.is_empty() {
        s.push_str("It is the likely cause of these failures of later behaviors:\n");
        s.push_str(&caused.join("\n"));
        s.push('\n');
    }
    s
}

/// Runs the loop. `problem` supplies objects for demos that list none.
pub fn propose(
    skeleton: &str,
    problem: Option<&str>,
    demos: &[DemoTrace],
    opts: &Options,
    templates: &Templates,
    client: &mut Client,
) -> Result<Outcome, ProposeError> {
    let lib = Library { skeleton, problem, behaviors: BTreeMap::new() };
    let base = lib.check(&lib.assemble(None).map_err(|e| ProposeError::Skeleton(vec![e]))?.text);
    let Some(skel) = base.domain.as_ref().filter(|_| base.error_count() == 0) else {
        return Err(ProposeError::Skeleton(base.diagnostics.iter().filter(|d| d.is_error()).map(|d| format!("[{}] {}", d.code.as_str(), d.message)).collect()));
    };
    let fallback = skel.types.first().map_or("object".to_string(), |t| skel.name_of(t.name).to_string());
    let problem_objects: Option<Vec<(String, String)>> = base.problems.first().map(|p| {
        p.objects
            .iter()
            .map(|o| {
                (
                    p.symbols.resolve(o.name).to_ascii_lowercase(),
                    o.types.first().map_or(fallback.clone(), |t| skel.name_of(skel.types[t.index()].name).to_string()),
                )
            })
            .collect()
    });
    let objects: Vec<Vec<(String, String)>> = demos.iter().map(|d| objects_of(d, problem_objects.as_deref(), &fallback)).collect();

    // Tasks from the annotations.
    let mut segs: Vec<Seg> = Vec::new();
    let mut seg_at: BTreeMap<(usize, usize), usize> = BTreeMap::new();
    for (di, d) in demos.iter().enumerate() {
        let names: Vec<&str> = objects[di].iter().map(|(n, _)| n.as_str()).collect();
        for (si, s) in d.segments.iter().enumerate() {
            if s.is_mapped() {
                continue;
            }
            let Some(label) = s.language.as_deref().filter(|l| !l.trim().is_empty()) else {
                return Err(ProposeError::Demo(format!("demo {} segment {si} has neither a behavior nor a language annotation", d.id)));
            };
            let r = labels::read(label, &names);
            let prims = window(d, s).into_iter().map(|p| (p.name.to_ascii_lowercase(), p.args.iter().map(|a| a.to_ascii_lowercase()).collect())).collect();
            seg_at.insert((di, si), segs.len());
            segs.push(Seg {
                demo: di,
                segment: si,
                task: r.task,
                label: label.to_string(),
                mentions: r.mentions.into_iter().map(|m| m.object).collect(),
                primitives: prims,
            });
        }
    }
    let neighbour = |di: usize, si: usize| -> String {
        match seg_at.get(&(di, si)) {
            Some(&i) => segs[i].task.clone(),
            None => demos[di].segments[si].behavior.to_ascii_lowercase(),
        }
    };
    let mut tasks: BTreeMap<String, Task> = BTreeMap::new();
    for (i, s) in segs.iter().enumerate() {
        let t = tasks.entry(s.task.clone()).or_insert_with(|| Task {
            label: s.task.clone(),
            segs: Vec::new(),
            sequences: Vec::new(),
            previous: BTreeSet::new(),
            next: BTreeSet::new(),
        });
        t.segs.push(i);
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

    let environment = match &opts.environment {
        Some(e) => e.trim_end().to_string(),
        None => {
            let all: BTreeSet<(String, String)> = objects.iter().flatten().cloned().collect();
            all.iter().map(|(n, t)| format!("- {n} (a {t})")).collect::<Vec<_>>().join("\n")
        }
    };
    let render = |name: &str| templates.render(name, &[]).map_err(ProposeError::Prompt);
    let system = templates
        .render(
            "system",
            &[
                ("primitives", &render("primitives")?),
                ("predicates", &predicates_text(skel)),
                ("environment", &environment),
                ("example", &render("example")?),
                ("instructions", &render("instructions")?),
            ],
        )
        .map_err(ProposeError::Prompt)?;
    let report = Report {
        model: client.config.model.clone(),
        base_url: client.config.base_url.clone(),
        threshold: opts.threshold,
        max_rounds: opts.rounds,
        ..Report::default()
    };
    let skeleton_actions = skel.actions.len();
    let mut run = Run { lib, templates, client, system, skeleton_actions, opts, report, asked_maps: BTreeMap::new() };
    let mut failures: BTreeMap<String, String> = BTreeMap::new();
    let mut to_ask: Vec<String> = tasks.keys().cloned().collect();
    let mut extra: BTreeMap<String, String> = BTreeMap::new();
    let mut final_demos = Vec::new();
    for round_no in 0..=opts.rounds {
        let mut round = Round { round: round_no, asked: to_ask.clone(), ..Round::default() };
        for label in &to_ask {
            let task = &tasks[label];
            match run.ask(task, extra.get(label).map(String::as_str), &mut round)? {
                Ok(p) => {
                    run.lib.behaviors.insert(label.clone(), p);
                    failures.remove(label);
                }
                // A regeneration that fails keeps the earlier behavior.
                Err(why) => {
                    if !run.lib.behaviors.contains_key(label) {
                        failures.insert(label.clone(), why);
                    }
                }
            }
        }
        // Map, re-segment and verify against the library as it stands.
        let assembled = run.lib.assemble(None).map_err(|e| ProposeError::Skeleton(vec![e]))?;
        let analysis = run.lib.check(&assembled.text);
        let Some(domain) = analysis.domain.as_ref() else { return Err(ProposeError::Skeleton(vec!["the library did not lower".into()])) };
        let problem_ir = analysis.problems.first();
        let ix = DomainIndex::new(domain, problem_ir);
        let mut mapped_by: BTreeMap<String, BTreeMap<String, usize>> = BTreeMap::new();
        let mut unmapped = Vec::new();
        let mut mapped_demos: Vec<Option<DemoTrace>> = demos.iter().map(|d| Some(d.clone())).collect();
        for s in &segs {
            if mapped_demos[s.demo].is_none() {
                continue;
            }
            match run.map_segment(domain, &demos[s.demo], &objects[s.demo], s) {
                Ok((name, args, how)) => {
                    *mapped_by.entry(s.task.clone()).or_default().entry(how.to_string()).or_default() += 1;
                    if let Some(d) = mapped_demos[s.demo].as_mut() {
                        d.segments[s.segment].behavior = name;
                        d.segments[s.segment].args = args;
                    }
                }
                Err(why) => {
                    unmapped.push(format!("demo {} segment {} (\"{}\"): {why}", demos[s.demo].id, s.segment, s.label));
                    mapped_demos[s.demo] = None;
                }
            }
        }
        let mut reports: Vec<DemoReport> = Vec::new();
        let mut verified: Vec<DemoTrace> = Vec::new();
        let vopts = VerifyOptions { primitives: opts.primitives };
        for d in mapped_demos.into_iter().flatten() {
            let has_stream = !d.primitives.is_empty() || d.segments.iter().all(|s| s.primitives.is_some());
            let stream: Vec<PrimitiveCall> =
                if d.primitives.is_empty() { d.segments.iter().flat_map(|s| s.primitives.clone().unwrap_or_default()).collect() } else { Vec::new() };
            let d = if has_stream { resegment(&ix, &d, &stream).map(|r| r.demo).unwrap_or(d) } else { d };
            match verify_demo(&ix, &d, &vopts) {
                Ok(r) => {
                    reports.push(r);
                    verified.push(d);
                }
                Err(e) => unmapped.push(format!("demo {}: {e}", d.id)),
            }
        }
        let mut blame = Blame::new(domain.actions.len());
        reports.iter().for_each(|r| blame.add(r));
        let blamed = blame.finish();
        let outliers: BTreeSet<&str> = blamed.outliers().collect();
        let mut tally = Tally::new(&ix);
        reports.iter().filter(|r| !outliers.contains(r.id.as_str())).for_each(|r| tally.add(r));
        let mut stats = tally.behaviors(&ix, opts.threshold);
        blamed.annotate(&mut stats);
        let findings: Vec<&Finding> = reports.iter().filter(|r| !outliers.contains(r.id.as_str())).flat_map(|r| &r.findings).collect();
        let flagged: Vec<String> = stats.iter().filter(|b| b.regenerate || b.culprit).map(|b| b.name.clone()).collect();
        // Only proposed behaviors are asked again; the skeleton's are the user's.
        to_ask = run.lib.behaviors.iter().filter(|(_, p)| flagged.contains(&p.name)).map(|(t, _)| t.clone()).collect();
        extra.clear();
        for t in &to_ask {
            let p = &run.lib.behaviors[t];
            let f = findings_text(&p.name, &findings);
            let text =
                templates.render("regenerate", &[("label", t), ("behavior", p.text.trim()), ("findings", f.trim_end())]).map_err(ProposeError::Prompt)?;
            extra.insert(t.clone(), text);
        }
        round.verification = stats;
        round.outliers = blamed.demos.into_iter().filter(|d| d.outlier).collect();
        round.regenerate = flagged;
        round.demos_verified = tally.demos;
        run.report.unmapped = unmapped;
        run.report.tasks = tasks
            .values()
            .map(|t| TaskEntry {
                label: t.label.clone(),
                behavior: run.lib.behaviors.get(&t.label).map(|p| p.name.clone()),
                occurrences: t.segs.len(),
                mapped_by: mapped_by.remove(&t.label).unwrap_or_default(),
                failure: failures.get(&t.label).cloned(),
            })
            .collect();
        let done = to_ask.is_empty();
        run.report.clean = done && failures.is_empty() && run.report.unmapped.is_empty();
        run.report.rounds.push(round);
        final_demos = verified;
        if done {
            break;
        }
    }
    let assembled = run.lib.assemble(None).map_err(|e| ProposeError::Skeleton(vec![e]))?;
    let domain = format_source(&assembled.text, &FormatOptions::default()).unwrap_or(assembled.text);
    Ok(Outcome { domain, report: run.report, demos: final_demos })
}
