//! `bladec plan DOMAIN PROBLEM` and `bladec ground DOMAIN PROBLEM`.
//!
//! Exit codes beyond the common ones: 3 the problem is proven unsolvable,
//! 4 the time limit was reached, 5 the memory limit was reached, 6 an
//! incomplete search (`--search ehc`) gave up.

use super::load::{domain_and_problem, Loaded};
use super::{EXIT_ERRORS, EXIT_OK, EXIT_USAGE};
use crate::args::OutFile;
use crate::{Format, Io};
use bladec_compiler::ir::{Domain, Problem};
use bladec_planner::limits::PhaseWatch;
use bladec_planner::state::has;
use bladec_planner::task::{Fact, GroundLiteral, Task};
use bladec_planner::{
    op_text, Algorithm, Budget, Config, GroundError, GroundOptions, HeuristicCosts, HeuristicKind, LimitHit, LimitKind, Limits, OpId, Outcome, Phase, Status,
};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

pub const EXIT_UNSOLVABLE: u8 = 3;
pub const EXIT_TIME_LIMIT: u8 = 4;
pub const EXIT_MEMORY_LIMIT: u8 = 5;
pub const EXIT_GAVE_UP: u8 = 6;

/// The longest `--time-limit` accepted: a year, far beyond any real run
/// and well inside what a `Duration` holds.
pub const MAX_TIME_LIMIT_S: f64 = 365.0 * 24.0 * 3600.0;
/// The largest `--memory-limit` accepted, in MiB (16 TiB).
pub const MAX_MEMORY_LIMIT_MB: u64 = 1 << 24;

/// `--time-limit`: seconds, a finite number above 0 and at most a year.
pub fn parse_time_limit(text: &str) -> Result<f64, String> {
    let s: f64 = text.trim().parse().map_err(|_| format!("`{text}` is not a number of seconds"))?;
    if !s.is_finite() || s <= 0.0 || s > MAX_TIME_LIMIT_S {
        return Err(format!("the time limit must be more than 0 and at most {MAX_TIME_LIMIT_S} seconds (a year), not `{text}`"));
    }
    Ok(s)
}

/// `--memory-limit`: MiB, a whole number from 1 to 16 TiB.
pub fn parse_memory_limit(text: &str) -> Result<u64, String> {
    let m: u64 = text.trim().parse().map_err(|_| format!("`{text}` is not a whole number of MiB"))?;
    if m == 0 || m > MAX_MEMORY_LIMIT_MB {
        return Err(format!("the memory limit must be from 1 to {MAX_MEMORY_LIMIT_MB} MiB, not `{text}`"));
    }
    Ok(m)
}

#[derive(Clone)]
pub struct PlanOptions {
    pub domain: PathBuf,
    pub problem: PathBuf,
    pub algorithm: Algorithm,
    pub heuristic: HeuristicKind,
    pub heuristic_costs: HeuristicCosts,
    pub time_limit: Option<f64>,
    pub memory_limit_mb: Option<u64>,
    pub out: Option<OutFile>,
    pub format: Format,
    pub all_levels: bool,
    pub explain: bool,
    pub keep_redundant: bool,
    pub anytime: bool,
}

fn ground_error(io: &mut Io, e: &GroundError, loaded: &Loaded) {
    let mut d = bladec_grammar::Diagnostic::new(bladec_grammar::Code::Unsupported, e.span.unwrap_or_default(), e.message.clone()).label("here");
    if let Some(h) = &e.help {
        d = d.help(h.clone());
    }
    if e.span.is_some() {
        let _ = crate::render::human(&loaded.files, &d, io.color(), io.err);
    } else {
        let _ = writeln!(io.err, "error: {}", e.message);
        if let Some(h) = &e.help {
            let _ = writeln!(io.err, "help: {h}");
        }
    }
}

pub fn fact_text(domain: &Domain, problem: &Problem, fact: &Fact) -> String {
    let Some(atom) = &fact.atom else { return "(goal-reached)".to_string() };
    let text = literal_text(domain, problem, &GroundLiteral { atom: atom.clone(), positive: true });
    if fact.negated {
        format!("(not {text})")
    } else {
        text
    }
}

fn literal_text(domain: &Domain, problem: &Problem, l: &GroundLiteral) -> String {
    let mut s = format!("({}", domain.name_of(domain.predicates[l.atom.predicate.index()].name));
    for a in l.atom.args.iter() {
        s.push(' ');
        s.push_str(problem.symbols.resolve(problem.objects[a.index()].name));
    }
    s.push(')');
    if l.positive {
        s
    } else {
        format!("(not {s})")
    }
}

/// The level >= 2 conditions of `op` that do not hold in the initial state.
fn unmet_levels(domain: &Domain, problem: &Problem, task: &Task, op: OpId) -> Vec<(u32, String)> {
    let init: std::collections::HashSet<(u32, Vec<u32>)> = problem.init.iter().map(|a| (a.predicate.0, a.args.iter().map(|o| o.0).collect())).collect();
    let holds = |l: &GroundLiteral| init.contains(&(l.atom.predicate.0, l.atom.args.iter().map(|o| o.0).collect())) == l.positive;
    let mut out = Vec::new();
    for (level, dnf) in &task.ops[op.index()].higher_levels {
        if dnf.iter().any(|conj| conj.iter().all(holds)) {
            continue;
        }
        // Name the literals of the first alternative that fail.
        let failing: Vec<String> = dnf.first().map(|c| c.iter().filter(|l| !holds(l)).map(|l| literal_text(domain, problem, l)).collect()).unwrap_or_default();
        out.push((*level, if failing.is_empty() { "no alternative holds".to_string() } else { failing.join(" ") }));
    }
    out
}

fn peak_rss_mb() -> Option<f64> {
    bladec_planner::limits::peak_rss_bytes().map(|b| b as f64 / (1024.0 * 1024.0))
}

#[derive(Serialize)]
struct JsonStep {
    action: String,
    cost: u32,
}

#[derive(Serialize)]
struct JsonStats {
    facts: usize,
    operators: usize,
    bindings: usize,
    expansions: u64,
    evaluations: u64,
    generated: u64,
    states: usize,
    ehc_failed: bool,
    /// Landmarks the search used (lama, the portfolio, anytime).
    landmarks: usize,
    /// Redundant steps removed from the search's plan.
    eliminated: usize,
    ground_seconds: f64,
    /// The grounder's named stages with their times.
    ground_stages: Vec<bladec_planner::ground::StageTime>,
    search_seconds: f64,
    peak_rss_mb: Option<f64>,
}

#[derive(Serialize)]
struct JsonImprovement {
    cost: u64,
    seconds: f64,
    by: &'static str,
}

#[derive(Serialize)]
struct JsonLevel {
    level: u32,
    unmet: String,
}

#[derive(Serialize)]
struct JsonPlan {
    status: &'static str,
    /// The limit that stopped the run and the phase it stopped.
    #[serde(skip_serializing_if = "Option::is_none")]
    limit: Option<LimitHit>,
    plan: Option<Vec<JsonStep>>,
    cost: Option<u64>,
    /// The search (or portfolio component, or `anytime`) that found the plan.
    found_by: Option<&'static str>,
    /// Each plan found, in order (several with `--anytime`).
    improvements: Vec<JsonImprovement>,
    unit_cost: bool,
    first_step_unmet: Vec<JsonLevel>,
    stats: JsonStats,
}

fn status_name(s: &Status) -> (&'static str, u8) {
    match s {
        Status::Solved(_) => ("solved", EXIT_OK),
        Status::Unsolvable => ("unsolvable", EXIT_UNSOLVABLE),
        Status::Limit(LimitHit { kind: LimitKind::Time, .. }) => ("time-limit", EXIT_TIME_LIMIT),
        Status::Limit(LimitHit { kind: LimitKind::Memory, .. }) => ("memory-limit", EXIT_MEMORY_LIMIT),
        Status::Failed => ("gave-up", EXIT_GAVE_UP),
    }
}

/// A plan in IPC format with its cost line.
fn plan_text(d: &Domain, p: &Problem, task: &Task, plan: &[OpId], cost: u64) -> String {
    let mut text = String::new();
    for &op in plan {
        text.push_str(&op_text(d, p, task, op));
        text.push('\n');
    }
    text.push_str(&format!("; cost = {cost} ({})\n", if task.uses_costs { "general cost" } else { "unit cost" }));
    text
}

/// Causal links: for each step, which earlier step (or the initial state)
/// supplies each of its preconditions.
fn explain(loaded: &Loaded, outcome: &Outcome, plan: &[OpId], io: &mut Io) {
    let (d, p, task) = (&loaded.domain, &loaded.problem, &outcome.task);
    let mut supplier: Vec<Option<usize>> = vec![None; task.num_facts()];
    let mut state = task.initial_state();
    let mut next = Vec::new();
    let _ = writeln!(io.out, "; causal links (step <- supplier)");
    for (i, &op) in plan.iter().enumerate() {
        let o = &task.ops[op.index()];
        let _ = writeln!(io.out, "; {}. {}", i + 1, op_text(d, p, task, op));
        for f in &o.pre {
            let from = match supplier[f.index()] {
                Some(s) => format!("step {}", s + 1),
                None => "initial state".to_string(),
            };
            let _ = writeln!(io.out, ";      {:<40} <- {from}", fact_text(d, p, &task.facts[f.index()]));
        }
        for (level, dnf) in &o.higher_levels {
            let text: Vec<String> = dnf.iter().map(|c| c.iter().map(|l| literal_text(d, p, l)).collect::<Vec<_>>().join(" ")).collect();
            let _ = writeln!(io.out, ";      level {level}, checked in the now: {}", if text.is_empty() { "false".to_string() } else { text.join(" | ") });
        }
        // The step supplies what it makes true.
        bladec_planner::successors::apply(task, &state, op, &mut next);
        for (f, s) in supplier.iter_mut().enumerate() {
            if !has(&state, f) && has(&next, f) {
                *s = Some(i);
            }
        }
        std::mem::swap(&mut state, &mut next);
    }
}

/// What the run stopped on when a limit was hit before planning began.
fn limit_outcome(hit: LimitHit) -> Outcome {
    let solution = bladec_planner::Solution { status: Status::Limit(hit), ..Default::default() };
    Outcome { task: Default::default(), ground_stats: Default::default(), ground_time: Duration::ZERO, solution }
}

/// `bladec plan`. With a time limit, the run happens under the watchdog:
/// the planner stops itself at the deadline in every phase, and if some
/// stretch of code does not, the watchdog reports the limit and the phase
/// shortly after.
pub fn run(opts: &PlanOptions, io: &mut Io) -> u8 {
    if let Err(code) = super::refuse_output_among_inputs(opts.out.as_ref(), &[&opts.domain, &opts.problem], io) {
        return code;
    }
    // The time limit counts from here: reading and checking the input too.
    let start = Instant::now();
    let watch = PhaseWatch::default();
    let Some(limit) = opts.time_limit else { return run_within(opts, io, start, &watch) };
    let deadline = start + Duration::from_secs_f64(limit);
    let (worker_opts, worker_watch) = (opts.clone(), watch.clone());
    super::watchdog::run(
        io,
        deadline,
        move |io| run_within(&worker_opts, io, start, &worker_watch),
        |io, _| {
            let hit = LimitHit { kind: LimitKind::Time, phase: watch.phase() };
            if opts.format == Format::Json {
                let doc = serde_json::json!({ "status": "time-limit", "limit": hit, "plan": null, "cost": null, "watchdog": true });
                let _ = writeln!(io.out, "{}", serde_json::to_string_pretty(&doc).unwrap_or_default());
            }
            let _ = writeln!(
                io.err,
                "no plan found: the time limit ({limit} s) was reached during {}; the watchdog stopped the run (this proves nothing about solvability)",
                hit.phase
            );
            EXIT_TIME_LIMIT
        },
    )
}

fn run_within(opts: &PlanOptions, io: &mut Io, start: Instant, watch: &PhaseWatch) -> u8 {
    let limits = Limits {
        time: opts.time_limit.map(Duration::from_secs_f64),
        memory: opts.memory_limit_mb.and_then(|m| usize::try_from(m).ok()).map(|m| m.saturating_mul(1 << 20)),
    };
    let budget = Budget::since(&limits, start).watched_by(watch);
    budget.enter(Phase::Input);
    let loaded = match domain_and_problem(&opts.domain, &opts.problem, io) {
        Ok(l) => l,
        Err(code) => return code,
    };
    // The output is opened before the search, so an unwritable `-o` is
    // reported at once rather than after it; it is committed only with a plan.
    let mut out_file = match opts.out.as_ref().map(|o| crate::atomic::AtomicFile::create(o.path())) {
        Some(Ok(f)) => Some(f),
        Some(Err(e)) => {
            let _ = writeln!(io.err, "error: cannot write `{}`: {e}", opts.out.as_ref().map_or(String::new(), |o| o.path().display().to_string()));
            return EXIT_USAGE;
        }
        None => None,
    };
    let config = Config {
        algorithm: opts.algorithm,
        heuristic: opts.heuristic,
        heuristic_costs: opts.heuristic_costs,
        ground: GroundOptions { all_levels: opts.all_levels, keep_unsolvable: false },
        limits,
        eliminate_redundant: !opts.keep_redundant,
        anytime: opts.anytime,
    };
    // In anytime mode every better plan is printed (or written) when found,
    // so that the best so far is out whenever the run ends.
    let (d, p) = (&loaded.domain, &loaded.problem);
    let mut write_failed = None;
    let mut printed = 0usize;
    let mut on_plan = |task: &Task, found: &bladec_planner::Improvement| {
        if !opts.anytime {
            return;
        }
        let text = plan_text(d, p, task, &found.plan, found.cost);
        if let Some(path) = opts.out.as_ref().map(|o| o.path()) {
            if let Err(e) = crate::atomic::write(path, text.as_bytes()) {
                write_failed = Some(format!("error: cannot write `{}`: {e}", path.display()));
            }
        } else if opts.format == Format::Human {
            let _ = write!(io.out, "{}{text}", if printed > 0 { "\n" } else { "" });
        }
        if opts.format == Format::Human {
            let _ = writeln!(io.err, "plan {} found by {} after {:.3} s: cost {}", printed + 1, found.by, found.seconds, found.cost);
        }
        printed += 1;
    };
    let outcome = match budget.check() {
        Err(hit) => limit_outcome(hit),
        Ok(()) => match bladec_planner::plan_observed(d, p, &config, &budget, &mut on_plan) {
            Ok(o) => o,
            Err(e) => {
                ground_error(io, &e, &loaded);
                return EXIT_ERRORS;
            }
        },
    };
    if let Some(e) = write_failed {
        let _ = writeln!(io.err, "{e}");
        return EXIT_USAGE;
    }
    let task = &outcome.task;
    let (status, code) = status_name(outcome.status());
    let plan = outcome.plan();
    let unmet = plan.as_ref().and_then(|pl| pl.first()).map(|&op| unmet_levels(d, p, task, op)).unwrap_or_default();
    let stats = JsonStats {
        facts: task.num_facts(),
        operators: task.ops.len(),
        bindings: outcome.ground_stats.bindings,
        expansions: outcome.solution.stats.expansions,
        evaluations: outcome.solution.stats.evaluations,
        generated: outcome.solution.stats.generated,
        states: outcome.solution.stats.states,
        ehc_failed: outcome.solution.stats.ehc_failed,
        landmarks: outcome.solution.stats.landmarks,
        eliminated: outcome.solution.eliminated,
        ground_seconds: outcome.ground_time.as_secs_f64(),
        ground_stages: outcome.ground_stats.stages.clone(),
        search_seconds: outcome.solution.time.as_secs_f64(),
        peak_rss_mb: peak_rss_mb(),
    };
    let text = plan.as_ref().map(|pl| plan_text(d, p, task, pl, outcome.cost().unwrap_or(0))).unwrap_or_default();
    // In anytime mode each better plan was written when found (above).
    if let (Some(out), Some(_), false) = (&opts.out, &plan, opts.anytime) {
        let path = out.path();
        let written = out_file.take().map_or(Ok(()), |mut f| {
            std::io::Write::write_all(&mut f, text.as_bytes())?;
            f.commit()
        });
        if let Err(e) = written {
            let _ = writeln!(io.err, "error: cannot write `{}`: {e}", path.display());
            return EXIT_USAGE;
        }
    }
    match opts.format {
        Format::Json => {
            let doc = JsonPlan {
                status,
                limit: match outcome.status() {
                    Status::Limit(hit) => Some(*hit),
                    _ => None,
                },
                plan: plan.as_ref().map(|pl| pl.iter().map(|&op| JsonStep { action: op_text(d, p, task, op), cost: task.ops[op.index()].cost }).collect()),
                cost: outcome.cost(),
                found_by: outcome.solution.found_by,
                improvements: outcome.solution.improvements.iter().map(|&(cost, seconds, by)| JsonImprovement { cost, seconds, by }).collect(),
                unit_cost: !task.uses_costs,
                first_step_unmet: unmet.iter().map(|(level, u)| JsonLevel { level: *level, unmet: u.clone() }).collect(),
                stats,
            };
            let _ = writeln!(io.out, "{}", serde_json::to_string_pretty(&doc).unwrap_or_default());
        }
        Format::Human => {
            if opts.out.is_none() && !opts.anytime {
                let _ = write!(io.out, "{text}");
            }
            if opts.explain {
                if let Some(pl) = &plan {
                    explain(&loaded, &outcome, pl, io);
                }
            }
            let s = &stats;
            let _ = writeln!(
                io.err,
                "{status}{}: {} facts, {} operators; {} expansions, {} evaluations{}{}; ground {:.3} s, search {:.3} s{}",
                outcome.solution.found_by.map(|b| format!(" by {b}")).unwrap_or_default(),
                s.facts,
                s.operators,
                s.expansions,
                s.evaluations,
                if s.ehc_failed { " (EHC failed, GBFS fallback)" } else { "" },
                if s.eliminated > 0 { format!("; {} redundant steps removed", s.eliminated) } else { String::new() },
                s.ground_seconds,
                s.search_seconds,
                s.peak_rss_mb.map(|m| format!(", peak memory {m:.1} MB")).unwrap_or_default()
            );
            for (level, u) in &unmet {
                let _ = writeln!(io.err, "note: before step 1 the runtime must still achieve its level-{level} precondition: {u}");
            }
            match outcome.status() {
                Status::Unsolvable => {
                    let _ = writeln!(
                        io.err,
                        "the problem is unsolvable: no plan exists (proven by exhausting the reachable states{})",
                        if outcome.solution.stats.expansions == 0 { "; the goal is not even relaxed-reachable" } else { "" }
                    );
                }
                Status::Limit(hit) => {
                    let what = match hit.kind {
                        LimitKind::Time => format!("time limit ({} s)", opts.time_limit.unwrap_or_default()),
                        LimitKind::Memory => format!("memory limit ({} MiB of peak resident memory)", opts.memory_limit_mb.unwrap_or_default()),
                    };
                    let _ = writeln!(io.err, "no plan found: the {what} was reached during {} (this proves nothing about solvability)", hit.phase);
                }
                Status::Failed => {
                    let what = match opts.algorithm {
                        Algorithm::Iw1 | Algorithm::Iw2 => "width-based search (IW) pruned every way on and gave up",
                        _ => "enforced hill-climbing gave up",
                    };
                    let _ = writeln!(io.err, "{what}; it is incomplete: try the default portfolio, `--search lama` or `--search ff`");
                }
                Status::Solved(_) => {}
            }
        }
    }
    code
}

pub fn ground_cmd(domain: &Path, problem: &Path, verbose: bool, all_levels: bool, io: &mut Io) -> u8 {
    let loaded = match domain_and_problem(domain, problem, io) {
        Ok(l) => l,
        Err(code) => return code,
    };
    let grounded = match bladec_planner::ground(&loaded.domain, &loaded.problem, &GroundOptions { all_levels, keep_unsolvable: false }) {
        Ok(g) => g,
        Err(e) => {
            ground_error(io, &e, &loaded);
            return EXIT_ERRORS;
        }
    };
    let (d, p, t) = (&loaded.domain, &loaded.problem, &grounded.task);
    let complements = t.facts.iter().filter(|f| f.negated).count();
    let conditional = t.ops.iter().filter(|o| !o.cond.is_empty()).count();
    let _ = writeln!(io.out, "facts: {} ({} fluent atoms, {} complements for negative conditions)", t.num_facts(), t.num_facts() - complements, complements);
    let _ = writeln!(io.out, "operators: {} ({} with conditional effects) from {} reachable bindings", t.ops.len(), conditional, grounded.stats.bindings);
    let _ = writeln!(io.out, "static atoms folded away: {}", grounded.stats.static_atoms);
    let _ = writeln!(
        io.out,
        "initial state: {} facts; goal: {} facts{}",
        t.init.len(),
        t.goal.len(),
        if grounded.unsolvable { " (unreachable: unsolvable)" } else { "" }
    );
    let _ = writeln!(io.out, "costs: {}", if t.uses_costs { "from (total-cost)" } else { "unit" });
    // Times vary from run to run, so they go to standard error.
    let stages: Vec<String> = grounded.stats.stages.iter().map(|s| format!("{} {:.3} s", s.stage, s.seconds)).collect();
    let _ = writeln!(io.err, "stages: {}", stages.join(", "));
    if verbose {
        let _ = writeln!(io.out, "\n; facts");
        for (i, f) in t.facts.iter().enumerate() {
            let _ = writeln!(io.out, "{i:>6} {}", fact_text(d, p, f));
        }
        let _ = writeln!(io.out, "\n; operators");
        for (i, o) in t.ops.iter().enumerate() {
            let names = |fs: &[bladec_planner::FactId]| fs.iter().map(|f| fact_text(d, p, &t.facts[f.index()])).collect::<Vec<_>>().join(" ");
            let _ = writeln!(
                io.out,
                "{i:>6} {} cost {}\n         pre: {}\n         add: {}\n         del: {}",
                op_text(d, p, t, OpId(i as u32)),
                o.cost,
                names(&o.pre),
                names(&o.add),
                names(&o.del)
            );
            for c in &o.cond {
                let _ = writeln!(io.out, "         when {}: add {} del {}", names(&c.condition), names(&c.add), names(&c.del));
            }
            for (level, dnf) in &o.higher_levels {
                let _ = writeln!(io.out, "         level {level}: {} alternative(s)", dnf.len());
            }
        }
        let _ = writeln!(io.out, "\n; init: {}", t.init.iter().map(|f| fact_text(d, p, &t.facts[f.index()])).collect::<Vec<_>>().join(" "));
        let _ = writeln!(io.out, "; goal: {}", t.goal.iter().map(|f| fact_text(d, p, &t.facts[f.index()])).collect::<Vec<_>>().join(" "));
    }
    EXIT_OK
}
