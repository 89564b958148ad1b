//! One propose run, the paper's loop: group the annotations into tasks
//! (asking the model which sentences name the same task when their words
//! do not tell); propose the predicate vocabulary when the skeleton has
//! none; ask the model for one behavior per task (syntax, type and format
//! problems go back to it, a bounded number of times); map every
//! annotated segment to a call of its task's behavior; re-segment the
//! demos by the proposed bodies; verify (Algorithm 1, with culprits and
//! outliers); ask again, with the findings, for the behaviors over the
//! threshold and the likely culprits; for a bounded number of rounds.

use crate::answer::code_block;
use crate::client::{Client, LlmError, Message};
use crate::dialog::{self, DialogError, Question};
use crate::library::{self, Library, Proposal};
use crate::mapping::{self, Mapped, Occurrence};
use crate::predicates::{self, Vocabulary};
use crate::prompt::Templates;
use crate::report::{Report, Round, TaskEntry};
use crate::tasks::{self, Seg, Task};
use crate::verification;
use bladec_compiler::fmt::{format_source, FormatOptions};
use bladec_compiler::ir::{ActionDef, Domain};
use bladec_demo::{DemoTrace, DomainIndex};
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
    /// Drop the predicates no behavior uses from the library (else they
    /// are reported).
    pub prune_unused: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options { rounds: 3, threshold: 0.2, repairs: 2, primitives: true, environment: None, prune_unused: false }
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
    /// No predicate vocabulary passed the front end; the last problems.
    Predicates(Vec<String>),
}

impl std::fmt::Display for ProposeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ProposeError::Skeleton(d) => write!(f, "the skeleton does not check:\n{}", d.join("\n")),
            ProposeError::Demo(m) | ProposeError::Prompt(m) => write!(f, "{m}"),
            ProposeError::Llm(e) => write!(f, "{e}"),
            ProposeError::Predicates(p) => {
                write!(f, "the skeleton declares no predicates, and the model's vocabulary still does not check after the repairs:\n{}", p.join("\n"))
            }
        }
    }
}

impl From<LlmError> for ProposeError {
    fn from(e: LlmError) -> Self {
        ProposeError::Llm(e)
    }
}

impl From<DialogError> for ProposeError {
    fn from(e: DialogError) -> Self {
        match e {
            DialogError::Llm(e) => ProposeError::Llm(e),
            DialogError::Prompt(m) => ProposeError::Prompt(m),
        }
    }
}

/// Descriptions put to the model in the one grouping request.
const MAX_GROUPING: usize = 80;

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
    asked_maps: BTreeMap<String, Result<Vec<String>, String>>,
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
        let messages = self.messages_for(task, extra)?;
        let purpose = if extra.is_some() { "regenerate" } else { "propose" };
        let q = Question {
            purpose: format!("{purpose} {}", task.label),
            messages,
            label: &task.label,
            what: "lifted description",
            block: "mechanism",
            repairs: self.opts.repairs,
        };
        let (lib, skeleton_actions) = (&self.lib, self.skeleton_actions);
        let report = &mut self.report;
        let answered =
            dialog::ask(&mut *self.client, self.templates, q, &mut |ex| report.add(ex), |answer| problems(lib, skeleton_actions, &task.label, answer))?;
        round.repairs += answered.repairs;
        Ok(match answered.value {
            Ok(p) => {
                round.accepted.push(p.name.clone());
                Ok(p)
            }
            Err(last) => Err(last.join("; ")),
        })
    }

    /// The call of `seg`'s behavior, or why there is none.
    fn map_segment(
        &mut self,
        domain: &Domain,
        task: &str,
        init: &[String],
        objects: &[(String, String)],
        seg: &Seg,
    ) -> Result<(String, Vec<String>, &'static str), String> {
        let prop = self.lib.behaviors.get(task).ok_or_else(|| format!("the task \"{task}\" has no behavior"))?.clone();
        let action = domain.actions.iter().find(|a| domain.name_of(a.name).eq_ignore_ascii_case(&prop.name)).ok_or("the behavior is not in the library")?;
        let types = bladec_compiler::types::TypeTable::new(&domain.types);
        let statics = mapping::static_predicates(domain);
        let occ = Occurrence { objects, init, primitives: &seg.primitives, mentions: &seg.mentions };
        match mapping::map(domain, &types, &statics, action, &occ) {
            Mapped::Args { args, how } => Ok((prop.name, args, how)),
            Mapped::Open { candidates, .. } => self.ask_mapping(domain, action, &prop, objects, seg, &candidates).map(|a| (prop.name, a, "model")),
        }
    }

    /// Asks the model which candidates fill `action`'s parameters in `seg`.
    fn ask_mapping(
        &mut self,
        domain: &Domain,
        action: &ActionDef,
        prop: &Proposal,
        objects: &[(String, String)],
        seg: &Seg,
        candidates: &[Vec<String>],
    ) -> Result<Vec<String>, String> {
        let params: Vec<String> = action.params().iter().map(|p| domain.name_of(p.name).to_string()).collect();
        let prims: Vec<String> = seg.primitives.iter().map(|(n, a)| format!("({n}{})", a.iter().map(|x| format!(" {x}")).collect::<String>())).collect();
        let known: Vec<String> = params.iter().zip(candidates).map(|(p, c)| format!("{p}: one of {}", c.join(", "))).collect();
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
            return cached.clone();
        }
        let q = Question {
            purpose: format!("map {}", seg.label),
            messages: vec![Message::system(self.system.clone()), Message::user(prompt.clone())],
            label: &seg.label,
            what: "call",
            block: "call",
            repairs: self.opts.repairs,
        };
        let report = &mut self.report;
        let name = &prop.name;
        let answered = dialog::ask(&mut *self.client, self.templates, q, &mut |ex| report.add(ex), |answer| parse_call(answer, name, &params, candidates))
            .map_err(|e| match e {
                DialogError::Llm(e) => e.to_string(),
                DialogError::Prompt(m) => m,
            })?;
        let out = answered.value.map_err(|p| format!("the model named no valid call of `{name}`: {}", p.join("; ")));
        self.asked_maps.insert(prompt, out.clone());
        out
    }

    /// Asks the model which of the `which` groups are one task; the merged
    /// groups (unchanged when the answer never passes its checks).
    fn ask_same_task(&mut self, segs: &[Seg], groups: Vec<tasks::Group>, which: &[usize]) -> Result<Vec<tasks::Group>, ProposeError> {
        let listing = tasks::same_task_listing(segs, &groups, which);
        let prompt = self.templates.render("same-task", &[("descriptions", &listing)]).map_err(ProposeError::Prompt)?;
        let q = Question {
            purpose: "group labels".into(),
            messages: vec![Message::user(prompt)],
            label: "the annotation groups",
            what: "answer",
            block: "same",
            repairs: self.opts.repairs,
        };
        let report = &mut self.report;
        let n = which.len();
        let answered = dialog::ask(&mut *self.client, self.templates, q, &mut |ex| report.add(ex), |answer| {
            let block = code_block(answer, "same").map_err(|m| vec![format!("- {}", m.message("same"))])?;
            tasks::parse_same(block, n)
        })?;
        Ok(match answered.value {
            Ok(sets) => {
                let merged: Vec<String> = sets
                    .iter()
                    .map(|set| set.iter().filter_map(|&k| groups[which[k]].labels.keys().next()).map(|l| format!("\"{l}\"")).collect::<Vec<_>>().join(" = "))
                    .collect();
                self.report.grouping = Some(format!(
                    "{n} descriptions asked; {}",
                    if merged.is_empty() { "none merged".to_string() } else { format!("merged {}", merged.join("; ")) }
                ));
                tasks::merge(segs, groups, which, &sets)
            }
            Err(p) => {
                self.report.grouping = Some(format!("the model's answer never passed its checks ({}); the descriptions stay apart", p.join("; ")));
                groups
            }
        })
    }
}

/// The `<code name="call">` answer: one object per parameter, each among
/// its candidates.
fn parse_call(answer: &str, name: &str, params: &[String], candidates: &[Vec<String>]) -> Result<Vec<String>, Vec<String>> {
    let block = code_block(answer, "call").map_err(|m| vec![format!("- {}", m.message("call"))])?;
    let inner = block.trim().strip_prefix('(').and_then(|b| b.strip_suffix(')')).ok_or_else(|| vec![format!("- write the call as ({name} OBJECT ...)")])?;
    let mut words = inner.split_whitespace();
    let head = words.next().unwrap_or("");
    if !head.eq_ignore_ascii_case(name) {
        return Err(vec![format!("- the call must be of `{name}`, not `{head}`")]);
    }
    let args: Vec<String> = words.map(|w| w.to_ascii_lowercase()).collect();
    if args.len() != candidates.len() {
        return Err(vec![format!("- `{name}` takes {} arguments ({}), the call gives {}", candidates.len(), params.join(" "), args.len())]);
    }
    let wrong: Vec<String> = args
        .iter()
        .zip(candidates)
        .zip(params)
        .filter(|((a, c), _)| !c.contains(a))
        .map(|((a, c), p)| format!("- `{a}` cannot be {p}: it is one of {}", c.join(", ")))
        .collect();
    if wrong.is_empty() {
        Ok(args)
    } else {
        Err(wrong)
    }
}

/// The proposal in `answer` for `task`, or what is wrong with it.
fn problems(lib: &Library, skeleton_actions: usize, task: &str, answer: &str) -> Result<Proposal, Vec<String>> {
    let block = code_block(answer, "mechanism").map_err(|m| vec![format!("- {}", m.message("mechanism"))])?;
    let head = block.trim_start().trim_start_matches('(').trim_start();
    let keyword = head.split_whitespace().next().unwrap_or("");
    if !matches!(keyword.to_ascii_lowercase().as_str(), ":action" | ":mechanism" | ":behavior") {
        return Err(vec![format!("- the block must hold one (:mechanism NAME ...) definition, but it starts with `{keyword}`")]);
    }
    let name = head.split_whitespace().nth(1).unwrap_or("").trim_end_matches(')').to_ascii_lowercase();
    if let Some((other, _)) = lib.behaviors.iter().find(|(t, p)| t.as_str() != task && p.name == name) {
        return Err(vec![format!("- the name `{name}` is already the behavior of the task \"{other}\"; give this task's behavior its own name")]);
    }
    let p = Proposal { name, text: block.to_string() };
    let assembled = lib.assemble(None, Some((task, &p))).map_err(|e| vec![e])?;
    let analysis = lib.check(&assembled.text);
    let problems = lib.problems_of(&assembled, &analysis, task);
    if !problems.is_empty() {
        return Err(problems);
    }
    let defined = analysis.domain.as_ref().map_or(0, |d| d.actions.len());
    let others = lib.behaviors.keys().filter(|t| t.as_str() != task).count();
    if defined != skeleton_actions + others + 1 {
        return Err(vec!["- the block must hold exactly one behavior definition".into()]);
    }
    Ok(p)
}

/// The demo's init without atoms over predicates `domain` lacks (demos
/// annotated before the vocabulary was proposed), and how many went.
fn init_in(domain: &Domain, init: &[String]) -> (Vec<String>, usize) {
    let known = |a: &str| {
        let a = a.trim().trim_start_matches('(').trim_start();
        let a = a.strip_prefix("not").map(|r| r.trim_start().trim_start_matches('(')).unwrap_or(a);
        let name = a.split(|c: char| c.is_whitespace() || c == ')').next().unwrap_or("");
        domain.predicate_by_name(name).is_some()
    };
    let kept: Vec<String> = init.iter().filter(|a| known(a)).cloned().collect();
    let dropped = init.len() - kept.len();
    (kept, dropped)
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
    let lib = Library::new(skeleton, problem);
    let base = lib.check(&lib.assemble(None, None).map_err(|e| ProposeError::Skeleton(vec![e]))?.text);
    let Some(skel) = base.domain.as_ref().filter(|_| base.error_count() == 0) else {
        return Err(ProposeError::Skeleton(base.diagnostics.iter().filter(|d| d.is_error()).map(|d| format!("[{}] {}", d.code.as_str(), d.message)).collect()));
    };
    let (demos, unknown) = tasks::unname_unknown(demos, |b| skel.actions.iter().any(|a| skel.name_of(a.name).eq_ignore_ascii_case(b)));
    let demos = &demos[..];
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
    let names: Vec<Vec<String>> = objects.iter().map(|o| o.iter().map(|(n, _)| n.clone()).collect()).collect();
    let segs = tasks::segments(demos, &names).map_err(ProposeError::Demo)?;
    let report = Report {
        model: client.config.model.clone(),
        base_url: client.config.base_url.clone(),
        threshold: opts.threshold,
        max_rounds: opts.rounds,
        unknown_behaviors: unknown.into_iter().collect(),
        ..Report::default()
    };
    let mut run = Run { lib, templates, client, system: String::new(), skeleton_actions: skel.actions.len(), opts, report, asked_maps: BTreeMap::new() };

    // Tasks from the annotations; the model decides what the words cannot.
    let mut groups = tasks::groups(&segs);
    let mut which = tasks::ambiguous(&groups);
    let left_out = which.len().saturating_sub(MAX_GROUPING);
    which.truncate(MAX_GROUPING);
    if !which.is_empty() {
        groups = run.ask_same_task(&segs, groups, &which)?;
        if left_out > 0 {
            if let Some(g) = run.report.grouping.as_mut() {
                g.push_str(&format!("; {left_out} more descriptions not asked (one request holds at most {MAX_GROUPING}), kept apart"));
            }
        }
    }
    let tasks = tasks::tasks(demos, &segs, &groups);
    let task_of = tasks::task_of_segments(&tasks, segs.len());

    let all_objects: BTreeSet<(String, String)> = objects.iter().flatten().cloned().collect();
    let environment = match &opts.environment {
        Some(e) => e.trim_end().to_string(),
        None => all_objects.iter().map(|(n, t)| format!("- {n} (a {t})")).collect::<Vec<_>>().join("\n"),
    };

    // The vocabulary, when the skeleton has none.
    let mut vocabulary_domain = None;
    if skel.predicates.is_empty() {
        let labels: Vec<String> = segs.iter().map(|s| s.label.clone()).collect::<BTreeSet<_>>().into_iter().collect();
        let objects: Vec<(String, String)> = all_objects.iter().cloned().collect();
        let v = Vocabulary { skeleton: skel, environment: &environment, labels: &labels, objects: &objects };
        let report = &mut run.report;
        let proposed = predicates::propose(&run.lib, templates, &mut *run.client, opts.repairs, &mut |ex| report.add(ex), &v)?;
        let (block, entry) = proposed.map_err(ProposeError::Predicates)?;
        run.lib.predicates = Some(block);
        run.report.predicates = Some(entry);
        let text = run.lib.assemble(None, None).map_err(|e| ProposeError::Skeleton(vec![e]))?.text;
        vocabulary_domain = run.lib.check(&text).domain;
    }
    let vocab = vocabulary_domain.as_ref().unwrap_or(skel);
    // Demos annotated before the vocabulary existed may state init atoms
    // over other predicates: those are left out.
    let inits: Vec<Vec<String>> = demos
        .iter()
        .map(|d| {
            let (kept, dropped) = init_in(vocab, &d.init);
            run.report.init_atoms_dropped += dropped;
            kept
        })
        .collect();

    let render = |name: &str| templates.render(name, &[]).map_err(ProposeError::Prompt);
    run.system = templates
        .render(
            "system",
            &[
                ("primitives", &render("primitives")?),
                ("predicates", &predicates_text(vocab)),
                ("environment", &environment),
                ("example", &render("example")?),
                ("instructions", &render("instructions")?),
            ],
        )
        .map_err(ProposeError::Prompt)?;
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
        let assembled = run.lib.assemble(None, None).map_err(|e| ProposeError::Skeleton(vec![e]))?;
        let analysis = run.lib.check(&assembled.text);
        let Some(domain) = analysis.domain.as_ref() else { return Err(ProposeError::Skeleton(vec!["the library did not lower".into()])) };
        let problem_ir = analysis.problems.first();
        let ix = DomainIndex::new(domain, problem_ir);
        let mut mapped_by: BTreeMap<String, BTreeMap<String, usize>> = BTreeMap::new();
        let mut unmapped = Vec::new();
        let mut mapped_demos: Vec<Option<DemoTrace>> = demos.iter().zip(&inits).map(|(d, init)| Some(DemoTrace { init: init.clone(), ..d.clone() })).collect();
        for (i, s) in segs.iter().enumerate() {
            if mapped_demos[s.demo].is_none() {
                continue;
            }
            match run.map_segment(domain, &task_of[i], &inits[s.demo], &objects[s.demo], s) {
                Ok((name, args, how)) => {
                    *mapped_by.entry(task_of[i].clone()).or_default().entry(how.to_string()).or_default() += 1;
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
        let checked = verification::check(&ix, mapped_demos.into_iter().flatten(), opts.primitives, opts.threshold);
        unmapped.extend(checked.failed.iter().cloned());
        let findings = checked.findings();
        let stats = checked.stats.clone();
        let flagged: Vec<String> = stats.iter().filter(|b| b.regenerate || b.culprit).map(|b| b.name.clone()).collect();
        // Only proposed behaviors are asked again; the skeleton's are the user's.
        to_ask = run.lib.behaviors.iter().filter(|(_, p)| flagged.contains(&p.name)).map(|(t, _)| t.clone()).collect();
        extra.clear();
        for t in &to_ask {
            let p = &run.lib.behaviors[t];
            let f = verification::findings_text(&p.name, &findings);
            let text =
                templates.render("regenerate", &[("label", t), ("behavior", p.text.trim()), ("findings", f.trim_end())]).map_err(ProposeError::Prompt)?;
            extra.insert(t.clone(), text);
        }
        round.verification = stats;
        round.outliers = checked.outliers.clone();
        round.regenerate = flagged;
        round.demos_verified = checked.demos_verified;
        run.report.unmapped = unmapped;
        run.report.tasks = tasks
            .values()
            .map(|t| TaskEntry {
                label: t.label.clone(),
                labels: t.labels.clone(),
                grouped_by: t.by.to_string(),
                behavior: run.lib.behaviors.get(&t.label).map(|p| p.name.clone()),
                occurrences: t.segs.len(),
                mapped_by: mapped_by.remove(&t.label).unwrap_or_default(),
                failure: failures.get(&t.label).cloned(),
            })
            .collect();
        let done = to_ask.is_empty();
        run.report.clean = done && failures.is_empty() && run.report.unmapped.is_empty();
        run.report.rounds.push(round);
        final_demos = checked.demos;
        if done {
            break;
        }
    }
    let assembled = run.lib.assemble(None, None).map_err(|e| ProposeError::Skeleton(vec![e]))?;
    let mut text = assembled.text;
    let unused = library::unused_predicates(&run.lib.check(&text));
    let unused_names: Vec<String> = unused.iter().map(|(n, _)| n.clone()).collect();
    if opts.prune_unused && !unused.is_empty() {
        let pruned = library::remove_declarations(&text, &unused.iter().map(|(_, r)| r.clone()).collect::<Vec<_>>());
        // Keep the pruned text only when it checks as well as before.
        if run.lib.check(&pruned).error_count() == 0 {
            text = pruned;
            let pruned_domain = run.lib.check(&text).domain;
            if let Some(d) = pruned_domain.as_ref() {
                for demo in &mut final_demos {
                    demo.init = init_in(d, &demo.init).0;
                }
            }
            run.report.pruned_predicates = unused_names;
        } else {
            run.report.unused_predicates = unused_names;
        }
    } else {
        run.report.unused_predicates = unused_names;
    }
    let domain = format_source(&text, &FormatOptions::default()).unwrap_or(text);
    Ok(Outcome { domain, report: run.report, demos: final_demos })
}
