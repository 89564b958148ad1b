//! An independent, VAL-style plan validator over the *lifted* IR.
//!
//! It shares no code with grounding or search: it simulates the plan on a
//! closed-world state (a set of ground atoms plus numeric fluent values),
//! with PDDL's semantics:
//!
//! - objects of a type are those whose declared types are subtypes of it;
//!   `exists`/`forall` range over all objects (constants and problem
//!   objects) of the variable's types; `=` is object identity;
//! - a numeric comparison over an undefined fluent is false (and said so);
//! - applying an action evaluates every effect condition (`when`), every
//!   `forall` and every numeric value in the state *before* the action, then
//!   applies deletes first and adds second (an add wins over a delete of the
//!   same atom), then the numeric updates;
//! - derived predicates are recomputed after each step by a fixpoint over
//!   their rules, stratum by stratum (a rule that negates a derived
//!   predicate is evaluated after that predicate's rules);
//! - level-1 preconditions are always required; levels >= 2 are required
//!   only with [`Options::all_levels`], otherwise a false one is reported in
//!   [`Report::level2_unmet`] (the runtime checks them in the now).
//!
//! Failures explain themselves: which literals of the grounded condition are
//! false, and, where the history says, which earlier step deleted (or added)
//! them or that they were so in the initial state.

use bladec_compiler::costs;
use bladec_compiler::ir::{
    ActionDef, Domain, Effect, EffectKind, Formula, FormulaKind, FuncId, NumExpr, ObjectId, PredId, Problem, Term, TypeId, VarDef, VarId,
};
use bladec_compiler::types::TypeTable;
use bladec_grammar::ast::{ArithOp, AssignOp, CompareOp};
use serde::Serialize;
use std::collections::{HashMap, HashSet};
use std::fmt;

// ---------------------------------------------------------------------------
// Plan syntax
// ---------------------------------------------------------------------------

/// One step of a plan as written.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct PlanStep {
    pub name: String,
    pub args: Vec<String>,
    /// 1-based line in the plan text.
    pub line: u32,
    /// 1-based column (in characters) of the opening `(`.
    pub column: u32,
}

impl PlanStep {
    /// `(name arg ...)`, as written (spelling kept).
    pub fn text(&self) -> String {
        let mut s = format!("({}", self.name);
        for a in &self.args {
            s.push(' ');
            s.push_str(a);
        }
        s.push(')');
        s
    }
}

/// A plan that cannot be read; line and column are 1-based.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct PlanSyntaxError {
    pub line: u32,
    pub column: u32,
    pub message: String,
}

impl fmt::Display for PlanSyntaxError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}: {}", self.line, self.column, self.message)
    }
}

impl std::error::Error for PlanSyntaxError {}

/// Parses an IPC plan: `(name arg ...)` steps, any number per line; `;`
/// starts a comment to the end of the line; blank lines are skipped. A step
/// may be prefixed by a time stamp (`0:`, `1.000:`) and followed by a
/// duration or cost in brackets (`[1]`, `[1.000]`), as some planners write.
/// Nested parentheses, empty steps and any other text are errors.
pub fn parse_plan(text: &str) -> Result<Vec<PlanStep>, PlanSyntaxError> {
    let mut steps = Vec::new();
    for (lineno, raw) in text.lines().enumerate() {
        let line_no = lineno as u32 + 1;
        let content = match raw.find(';') {
            Some(i) => &raw[..i],
            None => raw,
        };
        let chars: Vec<char> = content.chars().collect();
        let err = |col: usize, message: String| PlanSyntaxError { line: line_no, column: col as u32 + 1, message };
        let mut i = 0;
        while i < chars.len() {
            let c = chars[i];
            if c.is_whitespace() {
                i += 1;
            } else if c == '(' {
                let open = i;
                i += 1;
                let mut words: Vec<String> = Vec::new();
                let mut word = String::new();
                loop {
                    if i >= chars.len() {
                        return Err(err(open, "this `(` is not closed on its line".into()));
                    }
                    let c = chars[i];
                    if c == ')' {
                        break;
                    } else if c == '(' {
                        return Err(err(i, "unexpected `(` inside a step (a step is `(action arg ...)`)".into()));
                    } else if c.is_whitespace() {
                        if !word.is_empty() {
                            words.push(std::mem::take(&mut word));
                        }
                    } else {
                        word.push(c);
                    }
                    i += 1;
                }
                if !word.is_empty() {
                    words.push(word);
                }
                i += 1; // past `)`
                if words.is_empty() {
                    return Err(err(open, "empty step `()`: expected `(action arg ...)`".into()));
                }
                let name = words.remove(0);
                steps.push(PlanStep { name, args: words, line: line_no, column: open as u32 + 1 });
            } else if c == '[' {
                // `[1]`, `[1.000]`: a duration or cost after a step.
                let start = i;
                let close = chars[i..].iter().position(|&c| c == ']').map(|p| p + i);
                let Some(close) = close else { return Err(err(start, "this `[` is not closed".into())) };
                let inner: String = chars[start + 1..close].iter().collect();
                if inner.trim().parse::<f64>().is_err() {
                    return Err(err(start, format!("expected a number in `[...]`, found `{}`", inner.trim())));
                }
                i = close + 1;
            } else if c.is_ascii_digit() || c == '.' {
                // `0:`, `1.5:`: a time stamp before a step.
                let start = i;
                while i < chars.len() && (chars[i].is_ascii_digit() || chars[i] == '.') {
                    i += 1;
                }
                let num: String = chars[start..i].iter().collect();
                while i < chars.len() && chars[i].is_whitespace() {
                    i += 1;
                }
                if i < chars.len() && chars[i] == ':' && num.parse::<f64>().is_ok() {
                    i += 1;
                } else {
                    return Err(err(start, format!("unexpected `{num}`: expected a step `(action arg ...)`")));
                }
            } else {
                let start = i;
                while i < chars.len() && !chars[i].is_whitespace() && chars[i] != '(' {
                    i += 1;
                }
                let tok: String = chars[start..i].iter().collect();
                return Err(err(start, format!("unexpected `{tok}`: expected a step `(action arg ...)`")));
            }
        }
    }
    Ok(steps)
}

// ---------------------------------------------------------------------------
// Report
// ---------------------------------------------------------------------------

/// What to check.
#[derive(Clone, Debug, Default)]
pub struct Options {
    /// Require the preconditions of level 2 and up as well (otherwise they
    /// are only reported in [`Report::level2_unmet`]).
    pub all_levels: bool,
}

/// A precondition of level >= 2 that was false when its step was applied
/// (not a failure unless [`Options::all_levels`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LevelNote {
    /// 1-based plan step.
    pub step: usize,
    pub level: u32,
    /// The false literals, grounded.
    pub unsatisfied: Vec<String>,
    /// Why, as in [`Failure::Precondition`].
    pub explanation: String,
}

/// Why a plan is invalid. Steps are 1-based indexes into the plan.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Failure {
    UnknownAction {
        step: usize,
        name: String,
        suggestion: Option<String>,
    },
    WrongArity {
        step: usize,
        action: String,
        expected: usize,
        found: usize,
    },
    UnknownObject {
        step: usize,
        arg_index: usize,
        name: String,
        suggestion: Option<String>,
    },
    ArgumentType {
        step: usize,
        arg_index: usize,
        param: String,
        object: String,
        expected_type: String,
        object_type: String,
    },
    /// A precondition is false; `unsatisfied` lists the false literals of the
    /// grounded condition (e.g. `(not (lifted red-block))`).
    Precondition {
        step: usize,
        level: u32,
        unsatisfied: Vec<String>,
        explanation: String,
    },
    /// An effect could not be computed (an undefined fluent, a division by zero).
    Numeric {
        step: usize,
        message: String,
    },
    GoalNotReached {
        unsatisfied: Vec<String>,
        explanation: String,
    },
}

impl Failure {
    /// The plan step it is about (1-based), if any.
    pub fn step(&self) -> Option<usize> {
        match self {
            Failure::UnknownAction { step, .. }
            | Failure::WrongArity { step, .. }
            | Failure::UnknownObject { step, .. }
            | Failure::ArgumentType { step, .. }
            | Failure::Precondition { step, .. }
            | Failure::Numeric { step, .. } => Some(*step),
            Failure::GoalNotReached { .. } => None,
        }
    }

    /// The kind, as in JSON (`unknown_action`, `precondition`, ...).
    pub fn kind(&self) -> &'static str {
        match self {
            Failure::UnknownAction { .. } => "unknown_action",
            Failure::WrongArity { .. } => "wrong_arity",
            Failure::UnknownObject { .. } => "unknown_object",
            Failure::ArgumentType { .. } => "argument_type",
            Failure::Precondition { .. } => "precondition",
            Failure::Numeric { .. } => "numeric",
            Failure::GoalNotReached { .. } => "goal_not_reached",
        }
    }

    /// What is wrong, without the step (the caller says which step and line).
    pub fn message(&self) -> String {
        match self {
            Failure::UnknownAction { name, suggestion, .. } => {
                format!("unknown action `{name}`{}", did_you_mean(suggestion))
            }
            Failure::WrongArity { action, expected, found, .. } => {
                format!("`{action}` takes {expected} argument{}, found {found}", plural(*expected))
            }
            Failure::UnknownObject { arg_index, name, suggestion, .. } => {
                format!("argument {arg_index}: unknown object `{name}`{}", did_you_mean(suggestion))
            }
            Failure::ArgumentType { arg_index, param, object, expected_type, object_type, .. } => {
                format!("argument {arg_index} (`{param}`): `{object}` is of type `{object_type}`, not `{expected_type}`")
            }
            Failure::Precondition { explanation, .. } => explanation.clone(),
            Failure::Numeric { message, .. } => message.clone(),
            Failure::GoalNotReached { explanation, .. } => explanation.clone(),
        }
    }
}

fn did_you_mean(s: &Option<String>) -> String {
    s.as_ref().map(|s| format!("; did you mean `{s}`?")).unwrap_or_default()
}

fn plural(n: usize) -> &'static str {
    if n == 1 {
        ""
    } else {
        "s"
    }
}

/// The outcome of [`validate`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report {
    pub valid: bool,
    /// Steps applied before the failure (all of them when only the goal fails).
    pub steps_executed: usize,
    /// The final value of `(total-cost)` if the domain declares it, else the
    /// number of steps executed. Summed in checked integer arithmetic over
    /// the compiler's range of action costs (`bladec_compiler::costs`), so it
    /// is exact where an `f64` sum would round past 2^53.
    pub cost: u64,
    pub failure: Option<Failure>,
    /// False preconditions of level >= 2 (without [`Options::all_levels`]).
    pub level2_unmet: Vec<LevelNote>,
    /// Things worth saying that do not make the plan invalid (e.g. a
    /// comparison over an undefined fluent that was false).
    pub warnings: Vec<String>,
    /// The ground atoms true in the last state reached (derived ones
    /// included), sorted.
    pub final_state: Vec<String>,
}

// ---------------------------------------------------------------------------
// Simulation
// ---------------------------------------------------------------------------

type GAtom = (PredId, Vec<ObjectId>);
type GFluent = (FuncId, Vec<ObjectId>);
type Env = Vec<Option<ObjectId>>;

/// A false literal of a grounded condition and, if known, why.
struct Lit {
    text: String,
    why: Option<String>,
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Change {
    Added,
    Deleted,
}

struct Sim<'a> {
    domain: &'a Domain,
    problem: &'a Problem,
    /// Objects of each type (subtypes included), by `TypeId`.
    by_type: Vec<Vec<ObjectId>>,
    atoms: HashSet<GAtom>,
    derived: HashSet<GAtom>,
    values: HashMap<GFluent, f64>,
    /// The last step (1-based) that changed an atom.
    history: HashMap<GAtom, (usize, Change)>,
    /// The steps applied so far, as written.
    applied: Vec<String>,
    /// Explaining the goal (after the plan) rather than a precondition.
    at_goal: bool,
    /// Undefined fluents met in comparisons (reported once each).
    undefined_seen: std::cell::RefCell<Vec<String>>,
    total_cost: Option<FuncId>,
    /// The value of `total-cost` so far (kept out of `values`: it is an
    /// integer, see [`Report::cost`]).
    cost: u64,
}

enum NumErr {
    Undefined(String),
    DivZero(String),
}

impl NumErr {
    fn describe(&self) -> String {
        match self {
            NumErr::Undefined(f) => format!("`{f}` is undefined"),
            NumErr::DivZero(e) => format!("`{e}` divides by zero"),
        }
    }
}

/// Checks `plan` against the domain and problem (both free of errors).
pub fn validate(domain: &Domain, problem: &Problem, plan: &[PlanStep], opts: &Options) -> Report {
    let mut sim = Sim::new(domain, problem);
    let mut level2_unmet = Vec::new();
    let mut failure = None;
    let mut executed = 0;
    'steps: for (i, step) in plan.iter().enumerate() {
        let k = i + 1;
        let (action, args) = match sim.resolve_step(k, step) {
            Ok(x) => x,
            Err(f) => {
                failure = Some(f);
                break;
            }
        };
        let mut env: Env = vec![None; action.vars.len()];
        for (slot, &o) in env.iter_mut().zip(&args) {
            *slot = Some(o);
        }
        for cond in &action.preconditions {
            if sim.eval(&cond.formula, &mut env, &action.vars) {
                continue;
            }
            let mut lits = Vec::new();
            sim.explain(&cond.formula, &mut env, &action.vars, true, &mut lits);
            let what = if cond.level == 1 { "precondition".to_string() } else { format!("level-{} precondition", cond.level) };
            let explanation = describe_lits(&what, &lits);
            let unsatisfied: Vec<String> = lits.iter().map(|l| l.text.clone()).collect();
            if cond.level == 1 || opts.all_levels {
                failure = Some(Failure::Precondition { step: k, level: cond.level, unsatisfied, explanation });
                break 'steps;
            }
            level2_unmet.push(LevelNote { step: k, level: cond.level, unsatisfied, explanation });
        }
        if let Err(message) = sim.apply(k, action, &mut env, step.text()) {
            failure = Some(Failure::Numeric { step: k, message });
            break;
        }
        executed = k;
    }
    if failure.is_none() {
        sim.at_goal = true;
        let mut env: Env = vec![None; problem.goal_vars.len()];
        if !sim.eval(&problem.goal, &mut env, &problem.goal_vars) {
            let mut lits = Vec::new();
            sim.explain(&problem.goal, &mut env, &problem.goal_vars, true, &mut lits);
            let explanation = format!("goal not reached: {}", describe_lits("", &lits));
            failure = Some(Failure::GoalNotReached { unsatisfied: lits.iter().map(|l| l.text.clone()).collect(), explanation });
        }
    }
    let cost = match sim.total_cost {
        Some(_) => sim.cost,
        None => executed as u64,
    };
    let warnings = sim.undefined_seen.borrow().iter().map(|f| format!("`{f}` is undefined where a comparison reads it (the comparison is false)")).collect();
    let mut final_state: Vec<String> = sim.atoms.iter().chain(sim.derived.iter()).map(|a| sim.show_gatom(a)).collect();
    final_state.sort();
    Report { valid: failure.is_none(), steps_executed: executed, cost, failure, level2_unmet, warnings, final_state }
}

/// "precondition `(clear b)` is false (deleted by step 2 (stack b a))", or
/// for several: "2 precondition literals are false: `a` (...); `b` (...)".
fn describe_lits(what: &str, lits: &[Lit]) -> String {
    let sp = if what.is_empty() { "" } else { " " };
    let one = |l: &Lit| match &l.why {
        Some(w) => format!("`{}` ({w})", l.text),
        None => format!("`{}`", l.text),
    };
    match lits {
        [] => format!("{what}{sp}is false"),
        [l] => match &l.why {
            Some(w) => format!("{what}{sp}`{}` is false ({w})", l.text),
            None => format!("{what}{sp}`{}` is false", l.text),
        },
        _ => {
            // The message names at most MAX; the failure's `unsatisfied` lists all.
            const MAX: usize = 5;
            let mut shown = lits.iter().take(MAX).map(one).collect::<Vec<_>>().join("; ");
            if lits.len() > MAX {
                shown.push_str(&format!("; and {} more", lits.len() - MAX));
            }
            format!("{} {what}{sp}literals are false: {shown}", lits.len())
        }
    }
}

impl<'a> Sim<'a> {
    fn new(domain: &'a Domain, problem: &'a Problem) -> Self {
        let table = TypeTable::new(&domain.types);
        let by_type = (0..domain.types.len())
            .map(|t| {
                (0..problem.objects.len())
                    .filter(|&o| problem.objects[o].types.iter().any(|&ot| table.is_subtype(ot, TypeId(t as u32))))
                    .map(|o| ObjectId(o as u32))
                    .collect()
            })
            .collect();
        let atoms = problem.init.iter().map(|a| (a.predicate, a.args.clone())).collect();
        let values = problem.init_values.iter().map(|v| ((v.function, v.args.clone()), v.value)).collect();
        let total_cost = costs::total_cost(domain);
        // `check` holds an initial `total-cost` to the same range.
        let cost = total_cost.and_then(|f| problem.init_values.iter().find(|v| v.function == f)).and_then(|v| costs::action_cost(v.value)).map_or(0, u64::from);
        let mut sim = Sim {
            domain,
            problem,
            by_type,
            atoms,
            derived: HashSet::new(),
            values,
            history: HashMap::new(),
            applied: Vec::new(),
            at_goal: false,
            undefined_seen: Default::default(),
            total_cost,
            cost,
        };
        sim.derive();
        sim
    }

    /// Names are shown in lowercase, as VAL does: PDDL is case-insensitive,
    /// and the interner keeps the *first* spelling of a name in any
    /// namespace (an object `b` may have been interned as the stdlib's
    /// shape `B`).
    fn name(&self, s: bladec_compiler::intern::Symbol) -> String {
        self.problem.symbols.resolve(s).to_ascii_lowercase()
    }

    fn obj(&self, o: ObjectId) -> String {
        self.problem.objects.get(o.index()).map_or("<invalid object>".into(), |d| self.name(d.name))
    }

    fn type_text(&self, types: &[TypeId]) -> String {
        let names: Vec<String> = types.iter().map(|t| self.domain.types.get(t.index()).map_or("<invalid type>".into(), |d| self.name(d.name))).collect();
        match names.as_slice() {
            [one] => one.clone(),
            many => format!("(either {})", many.join(" ")),
        }
    }

    fn objects_of(&self, types: &[TypeId]) -> Vec<ObjectId> {
        let mut out: Vec<ObjectId> = types.iter().flat_map(|t| self.by_type.get(t.index()).into_iter().flatten().copied()).collect();
        out.sort();
        out.dedup();
        out
    }

    /// Finds the action and objects of a step, checking arity and types.
    fn resolve_step(&self, k: usize, step: &PlanStep) -> Result<(&'a ActionDef, Vec<ObjectId>), Failure> {
        let domain = self.domain;
        let Some(aid) = domain.action_by_name(&step.name) else {
            let names = domain.actions.iter().map(|a| domain.name_of(a.name));
            let suggestion = bladec_grammar::suggest::closest(&step.name, names).map(str::to_ascii_lowercase);
            return Err(Failure::UnknownAction { step: k, name: step.name.clone(), suggestion });
        };
        let action = &domain.actions[aid.index()];
        let arity = action.arity as usize;
        if step.args.len() != arity {
            return Err(Failure::WrongArity { step: k, action: self.name(action.name), expected: arity, found: step.args.len() });
        }
        let mut objects = Vec::with_capacity(arity);
        for (i, (arg, param)) in step.args.iter().zip(action.params()).enumerate() {
            let Some(o) = self.problem.object_by_name(arg) else {
                let names = self.problem.objects.iter().map(|o| self.problem.symbols.resolve(o.name));
                let suggestion = bladec_grammar::suggest::closest(arg, names).map(str::to_ascii_lowercase);
                return Err(Failure::UnknownObject { step: k, arg_index: i + 1, name: arg.clone(), suggestion });
            };
            if !self.objects_of(&param.types).contains(&o) {
                return Err(Failure::ArgumentType {
                    step: k,
                    arg_index: i + 1,
                    param: self.name(param.name),
                    object: self.obj(o),
                    expected_type: self.type_text(&param.types),
                    object_type: self.type_text(&self.problem.objects[o.index()].types),
                });
            }
            objects.push(o);
        }
        Ok((action, objects))
    }

    // ----- evaluation -------------------------------------------------------

    fn term(&self, t: &Term, env: &Env) -> Option<ObjectId> {
        match *t {
            Term::Object(o) => Some(o),
            Term::Var(v) => env.get(v.index()).copied().flatten(),
        }
    }

    fn ground(&self, args: &[Term], env: &Env) -> Option<Vec<ObjectId>> {
        args.iter().map(|t| self.term(t, env)).collect()
    }

    fn holds(&self, a: &GAtom) -> bool {
        let derived = self.domain.predicates.get(a.0.index()).is_some_and(|p| p.derived);
        if derived {
            self.derived.contains(a)
        } else {
            self.atoms.contains(a)
        }
    }

    /// Calls `f` with every binding of `vars` (over their types) in `env`;
    /// stops early when `f` returns true, and returns whether it did.
    fn any_binding(&self, vars: &[VarId], scope: &[VarDef], env: &mut Env, f: &mut dyn FnMut(&Self, &mut Env) -> bool) -> bool {
        let Some((&first, rest)) = vars.split_first() else { return f(self, env) };
        let Some(def) = scope.get(first.index()) else { return false };
        let saved = env[first.index()];
        let mut found = false;
        for o in self.objects_of(&def.types) {
            env[first.index()] = Some(o);
            if self.any_binding(rest, scope, env, f) {
                found = true;
                break;
            }
        }
        env[first.index()] = saved;
        found
    }

    fn eval(&self, f: &Formula, env: &mut Env, scope: &[VarDef]) -> bool {
        match &f.kind {
            FormulaKind::And { args } => args.iter().all(|a| self.eval(a, env, scope)),
            FormulaKind::Or { args } => args.iter().any(|a| self.eval(a, env, scope)),
            FormulaKind::Not { arg } => !self.eval(arg, env, scope),
            FormulaKind::Imply { premise, conclusion } => !self.eval(premise, env, scope) || self.eval(conclusion, env, scope),
            FormulaKind::Exists { vars, body } => self.any_binding(vars, scope, env, &mut |s, env| s.eval(body, env, scope)),
            FormulaKind::Forall { vars, body } => !self.any_binding(vars, scope, env, &mut |s, env| !s.eval(body, env, scope)),
            FormulaKind::Atom { atom } => self.ground(&atom.args, env).is_some_and(|args| self.holds(&(atom.predicate, args))),
            FormulaKind::Equal { left, right } => match (self.term(left, env), self.term(right, env)) {
                (Some(a), Some(b)) => a == b,
                _ => false,
            },
            FormulaKind::Compare { cmp, left, right } => match (self.num(left, env), self.num(right, env)) {
                (Ok(l), Ok(r)) => compare(*cmp, l, r),
                (Err(e), _) | (_, Err(e)) => {
                    if let NumErr::Undefined(name) = e {
                        let mut seen = self.undefined_seen.borrow_mut();
                        if !seen.contains(&name) {
                            seen.push(name);
                        }
                    }
                    false
                }
            },
            FormulaKind::Invalid => false,
        }
    }

    fn num(&self, e: &NumExpr, env: &Env) -> Result<f64, NumErr> {
        match e {
            NumExpr::Number { value, .. } => Ok(*value),
            NumExpr::Fluent { fluent } => {
                let Some(args) = self.ground(&fluent.args, env) else { return Err(NumErr::Undefined(self.show_num(e, env))) };
                let key = (fluent.function, args);
                match self.values.get(&key) {
                    Some(v) => Ok(*v),
                    None if Some(fluent.function) == self.total_cost => Ok(self.cost as f64),
                    None => Err(NumErr::Undefined(self.show_num(e, env))),
                }
            }
            NumExpr::Binary { arith, left, right, .. } => {
                let (l, r) = (self.num(left, env)?, self.num(right, env)?);
                Ok(match arith {
                    ArithOp::Add => l + r,
                    ArithOp::Sub => l - r,
                    ArithOp::Mul => l * r,
                    ArithOp::Div => {
                        if r == 0.0 {
                            return Err(NumErr::DivZero(self.show_num(e, env)));
                        }
                        l / r
                    }
                })
            }
            NumExpr::Neg { arg, .. } => Ok(-self.num(arg, env)?),
            NumExpr::Invalid { .. } => Err(NumErr::Undefined("<invalid expression>".into())),
        }
    }

    // ----- explanation ------------------------------------------------------

    /// Pushes the literals that make `f` evaluate to `!want`.
    fn explain(&self, f: &Formula, env: &mut Env, scope: &[VarDef], want: bool, out: &mut Vec<Lit>) {
        match &f.kind {
            FormulaKind::And { args } if want => {
                for a in args {
                    if !self.eval(a, env, scope) {
                        self.explain(a, env, scope, true, out);
                    }
                }
            }
            FormulaKind::Or { args } if !want => {
                for a in args {
                    if self.eval(a, env, scope) {
                        self.explain(a, env, scope, false, out);
                    }
                }
            }
            FormulaKind::Or { args } if args.len() == 1 => self.explain(&args[0], env, scope, want, out),
            FormulaKind::And { args } if args.len() == 1 => self.explain(&args[0], env, scope, want, out),
            FormulaKind::Or { args } => {
                // want: none holds. Say why each alternative is false.
                let mut parts = Vec::new();
                for a in args {
                    let mut sub = Vec::new();
                    self.explain(a, env, scope, true, &mut sub);
                    parts.extend(sub.into_iter().map(|l| match l.why {
                        Some(w) => format!("`{}` {w}", l.text),
                        None => format!("`{}` is false", l.text),
                    }));
                }
                let why = format!("none of the alternatives holds: {}", parts.join("; "));
                out.push(Lit { text: self.show(f, env, scope, true), why: Some(why) });
            }
            FormulaKind::Not { arg } => self.explain(arg, env, scope, !want, out),
            FormulaKind::Imply { premise, conclusion } if want => {
                // The premise holds and the conclusion does not.
                let p = self.show(premise, env, scope, true);
                let before = out.len();
                self.explain(conclusion, env, scope, true, out);
                for l in &mut out[before..] {
                    let why = l.why.take().map(|w| format!("{w}; ")).unwrap_or_default();
                    l.why = Some(format!("{why}required because `{p}` holds"));
                }
            }
            FormulaKind::Exists { vars, body } if !want => {
                // A witness exists: explain the body under it.
                let mut witness = None;
                self.any_binding(vars, scope, env, &mut |s, env| {
                    if s.eval(body, env, scope) {
                        witness = Some(env.clone());
                        true
                    } else {
                        false
                    }
                });
                match witness {
                    Some(mut w) => self.explain(body, &mut w, scope, false, out),
                    None => out.push(Lit { text: self.show(f, env, scope, want), why: None }),
                }
            }
            FormulaKind::Forall { vars, body } if want => {
                let mut counter = None;
                self.any_binding(vars, scope, env, &mut |s, env| {
                    if !s.eval(body, env, scope) {
                        counter = Some(env.clone());
                        true
                    } else {
                        false
                    }
                });
                match counter {
                    Some(mut c) => self.explain(body, &mut c, scope, true, out),
                    None => out.push(Lit { text: self.show(f, env, scope, want), why: None }),
                }
            }
            FormulaKind::Exists { .. } => out.push(Lit { text: self.show(f, env, scope, true), why: Some("no object satisfies it".into()) }),
            FormulaKind::Atom { atom } => {
                let text = self.show(f, env, scope, want);
                let why = self.ground(&atom.args, env).map(|args| self.atom_why(&(atom.predicate, args), want));
                out.push(Lit { text, why });
            }
            FormulaKind::Compare { left, right, .. } => {
                let mut notes = Vec::new();
                for side in [left, right] {
                    if !matches!(side, NumExpr::Number { .. }) {
                        match self.num(side, env) {
                            Ok(v) => notes.push(format!("{} = {}", self.show_num(side, env), v)),
                            Err(e) => notes.push(e.describe().replace('`', "")),
                        }
                    }
                }
                let why = if notes.is_empty() { None } else { Some(notes.join(", ")) };
                out.push(Lit { text: self.show(f, env, scope, want), why });
            }
            _ => out.push(Lit { text: self.show(f, env, scope, want), why: None }),
        }
    }

    fn atom_why(&self, a: &GAtom, want: bool) -> String {
        let pred = &self.domain.predicates[a.0.index()];
        if pred.derived {
            return if want { "derived: its rule does not hold".into() } else { "derived: its rule holds".into() };
        }
        let earlier = if self.at_goal { "no step" } else { "no earlier step" };
        match (self.history.get(a), want) {
            (Some(&(k, Change::Deleted)), true) => format!("deleted by step {k} {}", self.applied[k - 1]),
            (Some(&(k, Change::Added)), false) => format!("added by step {k} {}", self.applied[k - 1]),
            (_, true) => format!("false in the initial state and {earlier} adds it"),
            (_, false) => format!("true in the initial state and {earlier} deletes it"),
        }
    }

    // ----- display ----------------------------------------------------------

    fn show_term(&self, t: &Term, env: &Env, scope: &[VarDef]) -> String {
        match self.term(t, env) {
            Some(o) => self.obj(o),
            None => match t {
                Term::Var(v) => format!("?{}", scope.get(v.index()).map_or("?".into(), |d| self.name(d.name)).trim_start_matches('?')),
                Term::Object(_) => "<invalid>".into(),
            },
        }
    }

    fn show_gatom(&self, a: &GAtom) -> String {
        let mut s = format!("({}", self.name(self.domain.predicates[a.0.index()].name));
        for &o in &a.1 {
            s.push(' ');
            s.push_str(&self.obj(o));
        }
        s.push(')');
        s
    }

    fn show_num(&self, e: &NumExpr, env: &Env) -> String {
        match e {
            NumExpr::Number { value, .. } => format!("{value}"),
            NumExpr::Fluent { fluent } => {
                let mut s = format!("({}", self.name(self.domain.functions[fluent.function.index()].name));
                for t in &fluent.args {
                    s.push(' ');
                    s.push_str(&self.show_term(t, env, &[]));
                }
                s.push(')');
                s
            }
            NumExpr::Binary { arith, left, right, .. } => {
                let op = match arith {
                    ArithOp::Add => "+",
                    ArithOp::Sub => "-",
                    ArithOp::Mul => "*",
                    ArithOp::Div => "/",
                };
                format!("({op} {} {})", self.show_num(left, env), self.show_num(right, env))
            }
            NumExpr::Neg { arg, .. } => format!("(- {})", self.show_num(arg, env)),
            NumExpr::Invalid { .. } => "<invalid>".into(),
        }
    }

    /// The formula with bound variables replaced by their objects; negated
    /// when `positive` is false.
    fn show(&self, f: &Formula, env: &Env, scope: &[VarDef], positive: bool) -> String {
        let s = match &f.kind {
            FormulaKind::And { args } => self.show_list("and", args, env, scope),
            FormulaKind::Or { args } => self.show_list("or", args, env, scope),
            FormulaKind::Not { arg } => {
                if !positive {
                    return self.show(arg, env, scope, true);
                }
                format!("(not {})", self.show(arg, env, scope, true))
            }
            FormulaKind::Imply { premise, conclusion } => {
                format!("(imply {} {})", self.show(premise, env, scope, true), self.show(conclusion, env, scope, true))
            }
            FormulaKind::Exists { vars, body } | FormulaKind::Forall { vars, body } => {
                let q = if matches!(f.kind, FormulaKind::Exists { .. }) { "exists" } else { "forall" };
                let mut inner = env.clone();
                for v in vars {
                    inner[v.index()] = None;
                }
                let decl: Vec<String> = vars
                    .iter()
                    .map(|v| {
                        let d = &scope[v.index()];
                        format!("?{} - {}", self.name(d.name).trim_start_matches('?'), self.type_text(&d.types))
                    })
                    .collect();
                format!("({q} ({}) {})", decl.join(" "), self.show(body, &inner, scope, true))
            }
            FormulaKind::Atom { atom } => {
                let mut s = format!("({}", self.name(self.domain.predicates[atom.predicate.index()].name));
                for t in &atom.args {
                    s.push(' ');
                    s.push_str(&self.show_term(t, env, scope));
                }
                s.push(')');
                s
            }
            FormulaKind::Equal { left, right } => format!("(= {} {})", self.show_term(left, env, scope), self.show_term(right, env, scope)),
            FormulaKind::Compare { cmp, left, right } => {
                let op = match cmp {
                    CompareOp::Eq => "=",
                    CompareOp::Lt => "<",
                    CompareOp::Le => "<=",
                    CompareOp::Gt => ">",
                    CompareOp::Ge => ">=",
                };
                format!("({op} {} {})", self.show_num(left, env), self.show_num(right, env))
            }
            FormulaKind::Invalid => "<invalid>".into(),
        };
        if positive {
            s
        } else {
            format!("(not {s})")
        }
    }

    fn show_list(&self, op: &str, args: &[Formula], env: &Env, scope: &[VarDef]) -> String {
        let mut s = format!("({op}");
        for a in args {
            s.push(' ');
            s.push_str(&self.show(a, env, scope, true));
        }
        s.push(')');
        s
    }

    // ----- effects ----------------------------------------------------------

    #[allow(clippy::too_many_arguments)]
    fn collect(
        &self,
        e: &Effect,
        env: &mut Env,
        scope: &[VarDef],
        adds: &mut Vec<GAtom>,
        dels: &mut Vec<GAtom>,
        nums: &mut Vec<(GFluent, AssignOp, f64, String)>,
    ) -> Result<(), String> {
        match &e.kind {
            EffectKind::And { args } => {
                for a in args {
                    self.collect(a, env, scope, adds, dels, nums)?;
                }
            }
            EffectKind::Add { atom } | EffectKind::Delete { atom } => {
                let Some(args) = self.ground(&atom.args, env) else { return Err("an effect has an unbound variable".into()) };
                if matches!(e.kind, EffectKind::Add { .. }) {
                    adds.push((atom.predicate, args));
                } else {
                    dels.push((atom.predicate, args));
                }
            }
            EffectKind::Forall { vars, body } => {
                let mut result = Ok(());
                self.any_binding(vars, scope, env, &mut |s, env| {
                    result = s.collect(body, env, scope, adds, dels, nums);
                    result.is_err()
                });
                result?;
            }
            EffectKind::When { condition, body } => {
                if self.eval(condition, env, scope) {
                    self.collect(body, env, scope, adds, dels, nums)?;
                }
            }
            EffectKind::Numeric { assign, fluent, value } => {
                let target = NumExpr::Fluent { fluent: fluent.clone() };
                let name = self.show_num(&target, env);
                let Some(args) = self.ground(&fluent.args, env) else { return Err(format!("`{name}` has an unbound variable")) };
                let v = self.num(value, env).map_err(|e| format!("the effect on `{name}` cannot be computed: {}", e.describe()))?;
                if *assign != AssignOp::Assign {
                    self.num(&target, env).map_err(|e| format!("the effect on `{name}` cannot be computed: {}", e.describe()))?;
                }
                nums.push(((fluent.function, args), *assign, v, name));
            }
            EffectKind::Invalid => {}
        }
        Ok(())
    }

    /// Applies an action (its preconditions already checked) as step `k`.
    fn apply(&mut self, k: usize, action: &ActionDef, env: &mut Env, text: String) -> Result<(), String> {
        let (mut adds, mut dels, mut nums) = (Vec::new(), Vec::new(), Vec::new());
        self.collect(&action.effect, env, &action.vars, &mut adds, &mut dels, &mut nums)?;
        let old: Vec<bool> = dels.iter().map(|a| self.atoms.contains(a)).collect();
        let old_add: Vec<bool> = adds.iter().map(|a| self.atoms.contains(a)).collect();
        for d in &dels {
            self.atoms.remove(d);
        }
        for a in &adds {
            self.atoms.insert(a.clone());
        }
        for (d, was) in dels.into_iter().zip(old) {
            if was && !self.atoms.contains(&d) {
                self.history.insert(d, (k, Change::Deleted));
            }
        }
        for (a, was) in adds.into_iter().zip(old_add) {
            if !was {
                self.history.insert(a, (k, Change::Added));
            }
        }
        let (cost_effects, nums): (Vec<_>, Vec<_>) = nums.into_iter().partition(|(key, ..)| Some(key.0) == self.total_cost);
        if !cost_effects.is_empty() {
            // `check` admits only `increase` of `total-cost`; the step's
            // increases together are one action cost.
            let step_cost: f64 = cost_effects.iter().map(|(_, op, v, _)| if *op == AssignOp::Increase { *v } else { f64::NAN }).sum();
            let c = costs::action_cost(step_cost).ok_or_else(|| format!("the step's {}", costs::out_of_range_message(step_cost)))?;
            self.cost = self.cost.checked_add(u64::from(c)).ok_or_else(|| format!("the plan's total cost overflows {}", u64::MAX))?;
        }
        for (key, op, v, name) in nums {
            let cur = self.values.get(&key).copied().unwrap_or(0.0);
            let new = match op {
                AssignOp::Assign => v,
                AssignOp::Increase => cur + v,
                AssignOp::Decrease => cur - v,
                AssignOp::ScaleUp => cur * v,
                AssignOp::ScaleDown => {
                    if v == 0.0 {
                        return Err(format!("the effect on `{name}` scales down by zero"));
                    }
                    cur / v
                }
            };
            self.values.insert(key, new);
        }
        self.applied.push(text);
        self.derive();
        Ok(())
    }

    /// Recomputes the derived atoms: stratum by stratum (a rule that uses
    /// a derived predicate under negation comes after that predicate's
    /// rules), each to a fixpoint.
    fn derive(&mut self) {
        if self.domain.derived.is_empty() {
            return;
        }
        self.derived.clear();
        let strata = self.strata();
        let top = strata.iter().copied().max().unwrap_or(0);
        for level in 0..=top {
            loop {
                let mut new = Vec::new();
                for (r, rule) in self.domain.derived.iter().enumerate() {
                    if strata[r] != level {
                        continue;
                    }
                    let arity = self.domain.predicates[rule.predicate.index()].params.len().min(rule.vars.len());
                    let head: Vec<VarId> = (0..arity as u32).map(VarId).collect();
                    let mut env: Env = vec![None; rule.vars.len()];
                    self.any_binding(&head, &rule.vars, &mut env, &mut |s, env| {
                        let args: Vec<ObjectId> = env[..arity].iter().map(|o| o.unwrap_or(ObjectId(0))).collect();
                        let a = (rule.predicate, args);
                        if !s.derived.contains(&a) && !new.contains(&a) && s.eval(&rule.formula, env, &rule.vars) {
                            new.push(a);
                        }
                        false
                    });
                }
                if new.is_empty() {
                    break;
                }
                self.derived.extend(new);
            }
        }
    }

    /// The stratum of each derived rule (by index in `domain.derived`).
    /// Rules that cannot be stratified (the planner refuses them) are
    /// evaluated as one stratum.
    fn strata(&self) -> Vec<usize> {
        let by_pred = bladec_compiler::strata::strata(self.domain).unwrap_or_default();
        self.domain.derived.iter().map(|r| by_pred.get(r.predicate.index()).copied().unwrap_or(0)).collect()
    }
}

fn compare(cmp: CompareOp, l: f64, r: f64) -> bool {
    match cmp {
        CompareOp::Eq => l == r,
        CompareOp::Lt => l < r,
        CompareOp::Le => l <= r,
        CompareOp::Gt => l > r,
        CompareOp::Ge => l >= r,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(steps: &[PlanStep]) -> Vec<(String, Vec<String>, u32)> {
        steps.iter().map(|s| (s.name.clone(), s.args.clone(), s.line)).collect()
    }

    #[test]
    fn parses_ipc_plans_with_comments_and_blank_lines() {
        let text = "; a plan\n\n(pick-up b)\n(stack b a) ; done\n  (move rooma roomb)(drop ball1 roomb left)\n; cost = 4 (unit cost)\n";
        let steps = parse_plan(text).expect("parses");
        assert_eq!(
            names(&steps),
            vec![
                ("pick-up".into(), vec!["b".into()], 3),
                ("stack".into(), vec!["b".into(), "a".into()], 4),
                ("move".into(), vec!["rooma".into(), "roomb".into()], 5),
                ("drop".into(), vec!["ball1".into(), "roomb".into(), "left".into()], 5),
            ]
        );
        assert_eq!(steps[3].column, 21);
        assert_eq!(steps[1].text(), "(stack b a)");
    }

    #[test]
    fn tolerates_time_stamps_and_durations() {
        let steps = parse_plan("0: (a x)\n1.000: (b) [1]\n  2 : ( c  y z ) [1.500]\n").expect("parses");
        assert_eq!(names(&steps), vec![("a".into(), vec!["x".into()], 1), ("b".into(), vec![], 2), ("c".into(), vec!["y".into(), "z".into()], 3)]);
    }

    #[test]
    fn empty_plan_is_empty() {
        assert_eq!(parse_plan("").expect("parses"), vec![]);
        assert_eq!(parse_plan("; nothing\n\n").expect("parses"), vec![]);
    }

    #[test]
    fn errors_name_line_and_column() {
        let e = parse_plan("(a)\n  (b c\n").expect_err("a syntax error");
        assert_eq!((e.line, e.column), (2, 3));
        assert_eq!(e.message, "this `(` is not closed on its line");
        let e = parse_plan("(a (b))").expect_err("a syntax error");
        assert_eq!((e.line, e.column, e.message.as_str()), (1, 4, "unexpected `(` inside a step (a step is `(action arg ...)`)"));
        let e = parse_plan("(a)\n\n   pick-up b").expect_err("a syntax error");
        assert_eq!((e.line, e.column), (3, 4));
        assert_eq!(e.message, "unexpected `pick-up`: expected a step `(action arg ...)`");
        let e = parse_plan(" ()").expect_err("a syntax error");
        assert_eq!((e.line, e.column), (1, 2));
        let e = parse_plan("(a) [x]").expect_err("a syntax error");
        assert_eq!((e.line, e.column), (1, 5));
        let e = parse_plan("3 (a)").expect_err("a syntax error");
        assert_eq!((e.line, e.column), (1, 1));
        let e = parse_plan("(a))").expect_err("a syntax error");
        assert_eq!((e.line, e.column), (1, 4));
        assert_eq!(e.to_string(), "1:4: unexpected `)`: expected a step `(action arg ...)`");
    }
}
