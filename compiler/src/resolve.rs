//! Name resolution and type checking of terms, atoms, formulas and effects,
//! shared by domains (behaviors, derived predicates) and problems (init,
//! goal, metric). Every failure is a diagnostic plus an `Invalid` node, so
//! one pass reports every error.

use crate::intern::{Interner, Symbol};
use crate::ir::*;
use crate::types::TypeTable;
use bladec_grammar::ast::{self, PredicateKind};
use bladec_grammar::suggest::closest;
use bladec_grammar::{Code, Diagnostic, Span};
use std::collections::HashMap;

/// The resolved declarations that formulas refer to.
#[derive(Default)]
pub(crate) struct Tables {
    pub type_defs: Vec<TypeDef>,
    pub types: TypeTable,
    pub type_index: HashMap<Symbol, TypeId>,
    pub preds: Vec<PredicateDef>,
    pub pred_index: HashMap<Symbol, PredId>,
    pub funcs: Vec<FunctionDef>,
    pub func_index: HashMap<Symbol, FuncId>,
    pub objects: Vec<ObjectDef>,
    pub object_index: HashMap<Symbol, ObjectId>,
    /// Behavior names, only to improve messages ("`pick` is a behavior").
    pub action_names: HashMap<Symbol, Span>,
}

/// Where a formula or atom occurs; decides which predicate kinds are legal.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Place {
    Precondition(u32),
    /// The condition of a conditional effect: evaluated by the planner, like level 1.
    WhenCondition,
    Effect,
    Derived,
    Goal,
    Init,
}

/// Variables in scope while resolving one behavior, rule or goal.
#[derive(Default)]
pub(crate) struct Scope {
    pub vars: Vec<VarDef>,
    stack: Vec<VarId>,
    /// How often each variable is referenced.
    pub uses: Vec<u32>,
}

impl Scope {
    fn lookup(&self, sym: Symbol) -> Option<VarId> {
        self.stack.iter().rev().copied().find(|v| self.vars[v.index()].name == sym)
    }

    fn in_scope_names<'s>(&'s self, symbols: &'s Interner) -> impl Iterator<Item = &'s str> + 's {
        self.stack.iter().map(move |v| symbols.resolve(self.vars[v.index()].name))
    }

    pub fn pop_to(&mut self, depth: usize) {
        self.stack.truncate(depth);
    }

    pub fn depth(&self) -> usize {
        self.stack.len()
    }
}

/// What an argument list is checked against: a predicate's or function's declaration.
struct Signature<'d> {
    what: &'static str,
    name: &'d str,
    params: &'d [Param],
    span: Span,
}

pub(crate) struct Resolver<'a> {
    pub symbols: &'a mut Interner,
    pub t: &'a Tables,
    pub diags: &'a mut Vec<Diagnostic>,
    /// References per predicate (for the unused-predicate lint).
    pub pred_uses: &'a mut [u32],
}

pub(crate) fn type_names(symbols: &Interner, t: &Tables, types: &[TypeId]) -> String {
    let names: Vec<&str> = types.iter().map(|ty| t.type_defs.get(ty.index()).map_or("?", |d| symbols.resolve(d.name))).collect();
    if names.len() == 1 {
        format!("`{}`", names[0])
    } else {
        format!("`(either {})`", names.join(" "))
    }
}

impl Resolver<'_> {
    fn err(&mut self, d: Diagnostic) {
        self.diags.push(d);
    }

    /// Resolves the type after `-`; untyped means `object`.
    pub fn type_spec(&mut self, spec: &ast::TypeSpec) -> Vec<TypeId> {
        if spec.names.is_empty() {
            return vec![TypeId::OBJECT];
        }
        let mut out = Vec::new();
        for n in &spec.names {
            match self.symbols.get(&n.text).and_then(|s| self.t.type_index.get(&s)) {
                Some(&id) => {
                    if !out.contains(&id) {
                        out.push(id);
                    }
                }
                None => {
                    let mut d = Diagnostic::new(Code::UndeclaredType, n.span, format!("undeclared type `{}`", n.text)).label("not declared in `:types`");
                    let candidates: Vec<&str> = self.t.type_defs.iter().map(|t| self.symbols.resolve(t.name)).collect();
                    if let Some(s) = closest(&n.text, candidates) {
                        d = d.help(format!("did you mean `{s}`?")).suggest(n.span, s);
                    } else {
                        d = d.help(format!("declare it: `(:types {} ...)`", n.text));
                    }
                    self.err(d);
                }
            }
        }
        if out.is_empty() {
            out.push(TypeId::OBJECT);
        }
        out
    }

    /// Adds variables to the scope; reports duplicates within one list.
    pub fn bind(&mut self, scope: &mut Scope, list: &[ast::Typed]) -> Vec<VarId> {
        self.bind_checked(scope, list, true)
    }

    /// `check_duplicates` is off for predicate and function declarations,
    /// where parameter names are documentation only (IPC's logistics
    /// declares `(in ?obj ?obj)`).
    pub fn bind_checked(&mut self, scope: &mut Scope, list: &[ast::Typed], check_duplicates: bool) -> Vec<VarId> {
        let mut ids = Vec::new();
        for (i, v) in list.iter().enumerate() {
            let name = self.symbols.intern(&v.name.text);
            let earlier = if check_duplicates { list[..i].iter().find(|p| p.name.text.eq_ignore_ascii_case(&v.name.text)) } else { None };
            if let Some(prev) = earlier {
                self.err(
                    Diagnostic::new(Code::Duplicate, v.name.span, format!("variable `{}` is declared twice", v.name.text))
                        .label("second declaration")
                        .with_label(prev.name.span, "first declared here")
                        .help("give each variable its own name"),
                );
                // Both spellings then mean the first variable (no cascade of
                // "unused" warnings for it).
                if let Some(first) = scope.lookup(name) {
                    ids.push(first);
                    continue;
                }
            } else if let Some(outer) = scope.lookup(name) {
                let outer_span = scope.vars[outer.index()].span;
                self.err(
                    Diagnostic::new(Code::ShadowedVariable, v.name.span, format!("`{}` hides a variable of the same name", v.name.text))
                        .label("this binding hides the outer one")
                        .with_label(outer_span, "outer variable")
                        .help("rename one of them; inside this quantifier the outer one cannot be referred to"),
                );
            }
            let types = self.type_spec(&v.ty);
            let id = VarId(scope.vars.len() as u32);
            scope.vars.push(VarDef { name, types, span: v.name.span });
            scope.uses.push(0);
            scope.stack.push(id);
            ids.push(id);
        }
        ids
    }

    pub fn term(&mut self, scope: &mut Scope, term: &ast::Term, place: Place) -> Option<Term> {
        match term {
            ast::Term::Var(n) => {
                if let Some(v) = self.symbols.get(&n.text).and_then(|s| scope.lookup(s)) {
                    scope.uses[v.index()] += 1;
                    return Some(Term::Var(v));
                }
                let (code, msg, help) = match place {
                    Place::Init => (
                        Code::FreeVariable,
                        format!("variable `{}` in the initial state", n.text),
                        "the initial state lists ground facts: use an object name".to_string(),
                    ),
                    Place::Goal => (
                        Code::UndeclaredVariable,
                        format!("unbound variable `{}`", n.text),
                        format!("bind it with `(exists ({} - type) ...)` or use an object", n.text),
                    ),
                    _ => {
                        (Code::UndeclaredVariable, format!("undeclared variable `{}`", n.text), format!("add it to `:parameters`, e.g. `({} - type)`", n.text))
                    }
                };
                let mut d = Diagnostic::new(code, n.span, msg).label("not bound here");
                let names: Vec<&str> = scope.in_scope_names(self.symbols).collect();
                if let Some(s) = closest(&n.text, names) {
                    let s = s.to_string();
                    d = d.help(format!("did you mean `{s}`?")).suggest(n.span, s);
                } else {
                    d = d.help(help);
                }
                self.err(d);
                None
            }
            ast::Term::Const(n) => {
                if let Some(&o) = self.symbols.get(&n.text).and_then(|s| self.t.object_index.get(&s)) {
                    return Some(Term::Object(o));
                }
                let mut d = Diagnostic::new(Code::UndeclaredObject, n.span, format!("undeclared object `{}`", n.text));
                let candidates: Vec<&str> = self.t.objects.iter().map(|o| self.symbols.resolve(o.name)).collect();
                let suggestion = closest(&n.text, candidates).map(str::to_string);
                let in_domain = !matches!(place, Place::Init | Place::Goal);
                d = d.label(if in_domain { "not a constant of the domain" } else { "not an object of the problem or a constant of the domain" });
                let var_like = scope.in_scope_names(self.symbols).find(|v| v.trim_start_matches('?').eq_ignore_ascii_case(&n.text)).map(str::to_string);
                if let Some(v) = var_like {
                    d = d.help(format!("variables start with `?`: did you mean `{v}`?")).suggest(n.span, v);
                } else if let Some(s) = suggestion {
                    d = d.help(format!("did you mean `{s}`?")).suggest(n.span, s);
                } else if in_domain {
                    d = d.help(format!("declare it in `(:constants {} - type)`, or use a variable `?{}`", n.text, n.text));
                } else {
                    d = d.help(format!("declare it in `(:objects {} - type)`", n.text));
                }
                self.err(d);
                None
            }
        }
    }

    fn check_args(&mut self, scope: &mut Scope, sig: Signature, args: &[ast::Term], span: Span, place: Place) -> Option<Vec<Term>> {
        let Signature { what, name, params: decl, span: decl_span } = sig;
        let t: &Tables = self.t;
        let mut out = Vec::with_capacity(args.len());
        let mut ok = true;
        for (i, a) in args.iter().enumerate() {
            let Some(term) = self.term(scope, a, place) else {
                ok = false;
                continue;
            };
            let types = match term {
                Term::Var(v) => scope.vars[v.index()].types.as_slice(),
                Term::Object(o) => t.objects[o.index()].types.as_slice(),
            };
            if let Some(p) = decl.get(i) {
                if !t.types.compatible(types, &p.types) {
                    let d = Diagnostic::new(
                        Code::TypeMismatch,
                        a.span(),
                        format!(
                            "type mismatch: `{}` is {}, but {what} `{name}` expects {} here",
                            a.name().text,
                            type_names(self.symbols, t, types),
                            type_names(self.symbols, t, &p.types)
                        ),
                    )
                    .label(format!("has type {}", type_names(self.symbols, t, types)))
                    .with_label(p.span, format!("parameter {} declared here", i + 1))
                    .help("no object can have both types, so this can never hold");
                    self.err(d);
                    ok = false;
                }
            }
            out.push(term);
        }
        if args.len() != decl.len() {
            let sig = decl.iter().map(|p| self.symbols.resolve(p.name).to_string()).collect::<Vec<_>>().join(" ");
            self.err(
                Diagnostic::new(
                    Code::WrongArity,
                    span,
                    format!(
                        "{what} `{name}` takes {} argument{} but {} {} given",
                        decl.len(),
                        if decl.len() == 1 { "" } else { "s" },
                        args.len(),
                        if args.len() == 1 { "was" } else { "were" }
                    ),
                )
                .label(format!("expected {} argument{}", decl.len(), if decl.len() == 1 { "" } else { "s" }))
                .with_label(decl_span, format!("declared here as `({name}{}{sig})`", if sig.is_empty() { "" } else { " " }))
                .help(format!("write `({name}{}{sig})`", if sig.is_empty() { "" } else { " " })),
            );
            ok = false;
        }
        ok.then_some(out)
    }

    pub fn atom(&mut self, scope: &mut Scope, a: &ast::AtomicFormula, place: Place) -> Option<Atom> {
        let name = &a.predicate;
        let Some(&pid) = self.symbols.get(&name.text).and_then(|s| self.t.pred_index.get(&s)) else {
            let mut d =
                Diagnostic::new(Code::UndeclaredPredicate, name.span, format!("undeclared predicate `{}`", name.text)).label("not declared in `:predicates`");
            let sym = self.symbols.get(&name.text);
            let candidates: Vec<&str> = self.t.preds.iter().map(|p| self.symbols.resolve(p.name)).collect();
            // An exact name of another kind of thing explains more than a near miss.
            if sym.is_some_and(|s| self.t.func_index.contains_key(&s)) {
                d = d.help(format!("`{}` is a function: compare it, e.g. `(> ({}) 0)`", name.text, name.text));
            } else if sym.is_some_and(|s| self.t.action_names.contains_key(&s)) {
                d = d.help(format!("`{}` is a behavior, not a predicate; a precondition can only test predicates", name.text));
            } else if let Some(s) = closest(&name.text, candidates) {
                d = d.help(format!("did you mean `{s}`?")).suggest(name.span, s);
            } else {
                let params: Vec<String> = (0..a.args.len()).map(|i| format!("?x{}", i + 1)).collect();
                d = d.help(format!("declare it: `(:predicates ({}{}{}))`", name.text, if params.is_empty() { "" } else { " " }, params.join(" ")));
            }
            self.err(d);
            // Still resolve the arguments, to report undeclared variables too.
            for t in &a.args {
                self.term(scope, t, place);
            }
            return None;
        };
        self.pred_uses[pid.index()] += 1;
        let t: &Tables = self.t;
        let decl = &t.preds[pid.index()];
        if decl.kind == PredicateKind::Geometric && matches!(place, Place::Precondition(1) | Place::WhenCondition) {
            {
                let (where_, help) = if place == Place::WhenCondition {
                    ("the condition of a conditional effect", "the planner evaluates `when` conditions ahead of time; use an ordinary predicate here, or check the geometry in a `:precondition-level 2 (...)`")
                } else {
                    ("a level-1 precondition", "geometric conditions are checked in the now: move it to `:precondition-level 2 (...)`")
                };
                let d = Diagnostic::new(Code::GeometricInLevelOne, name.span, format!("geometric predicate `{}` in {where_}", name.text))
                    .label("the planner cannot evaluate geometry ahead of time")
                    .with_label(decl.span, "declared in `:geometric-predicates` here")
                    .help(help);
                self.err(d);
            }
        }
        if decl.derived && matches!(place, Place::Effect | Place::Init) {
            let d = Diagnostic::new(
                Code::DerivedMisuse,
                name.span,
                format!(
                    "derived predicate `{}` cannot be {}",
                    name.text,
                    if place == Place::Effect { "changed by an effect" } else { "listed in the initial state" }
                ),
            )
            .label("derived predicates are computed from their rule")
            .with_label(decl.span, "declared here")
            .help("change the basic predicates its `:derived` rule reads instead");
            self.err(d);
        }
        let sig = Signature { what: "predicate", name: &name.text, params: &decl.params, span: decl.span };
        let args = self.check_args(scope, sig, &a.args, a.span, place)?;
        Some(Atom { predicate: pid, args, span: a.span })
    }

    pub fn fluent(&mut self, scope: &mut Scope, f: &ast::FluentTerm, place: Place) -> Option<Fluent> {
        let name = &f.function;
        let Some(&fid) = self.symbols.get(&name.text).and_then(|s| self.t.func_index.get(&s)) else {
            let mut d =
                Diagnostic::new(Code::UndeclaredFunction, name.span, format!("undeclared function `{}`", name.text)).label("not declared in `:functions`");
            let candidates: Vec<&str> = self.t.funcs.iter().map(|p| self.symbols.resolve(p.name)).collect();
            if let Some(s) = closest(&name.text, candidates) {
                d = d.help(format!("did you mean `{s}`?")).suggest(name.span, s);
            } else {
                d = d.help(format!("declare it: `(:functions ({}) - number)`", name.text));
            }
            self.err(d);
            return None;
        };
        let t: &Tables = self.t;
        let decl = &t.funcs[fid.index()];
        let sig = Signature { what: "function", name: &name.text, params: &decl.params, span: decl.span };
        let args = self.check_args(scope, sig, &f.args, f.span, place)?;
        Some(Fluent { function: fid, args, span: f.span })
    }

    pub fn num_expr(&mut self, scope: &mut Scope, e: &ast::NumExpr, place: Place) -> NumExpr {
        match e {
            ast::NumExpr::Number(v, span) => NumExpr::Number { value: *v, span: *span },
            ast::NumExpr::Fluent(f) => match self.fluent(scope, f, place) {
                Some(fluent) => NumExpr::Fluent { fluent },
                None => NumExpr::Invalid { span: f.span },
            },
            ast::NumExpr::Binary(op, a, b, span) => {
                NumExpr::Binary { arith: *op, left: Box::new(self.num_expr(scope, a, place)), right: Box::new(self.num_expr(scope, b, place)), span: *span }
            }
            ast::NumExpr::Neg(a, span) => NumExpr::Neg { arg: Box::new(self.num_expr(scope, a, place)), span: *span },
            ast::NumExpr::Error(span) => NumExpr::Invalid { span: *span },
        }
    }

    pub fn formula(&mut self, scope: &mut Scope, f: &ast::Formula, place: Place) -> Formula {
        let span = f.span();
        let kind = match f {
            ast::Formula::And(xs, _) => FormulaKind::And { args: xs.iter().map(|x| self.formula(scope, x, place)).collect() },
            ast::Formula::Or(xs, _) => FormulaKind::Or { args: xs.iter().map(|x| self.formula(scope, x, place)).collect() },
            ast::Formula::Not(x, _) => FormulaKind::Not { arg: Box::new(self.formula(scope, x, place)) },
            ast::Formula::Imply(a, b, _) => {
                FormulaKind::Imply { premise: Box::new(self.formula(scope, a, place)), conclusion: Box::new(self.formula(scope, b, place)) }
            }
            ast::Formula::Exists(vars, body, _) | ast::Formula::Forall(vars, body, _) => {
                let depth = scope.depth();
                let ids = self.bind(scope, vars);
                let body = Box::new(self.formula(scope, body, place));
                scope.pop_to(depth);
                if matches!(f, ast::Formula::Exists(..)) {
                    FormulaKind::Exists { vars: ids, body }
                } else {
                    FormulaKind::Forall { vars: ids, body }
                }
            }
            ast::Formula::Atom(a) => match self.atom(scope, a, place) {
                Some(atom) => FormulaKind::Atom { atom },
                None => FormulaKind::Invalid,
            },
            ast::Formula::Equal(a, b, _) => match (self.term(scope, a, place), self.term(scope, b, place)) {
                (Some(l), Some(r)) => FormulaKind::Equal { left: l, right: r },
                _ => FormulaKind::Invalid,
            },
            ast::Formula::Compare(op, a, b, _) => {
                FormulaKind::Compare { cmp: *op, left: self.num_expr(scope, a, place), right: self.num_expr(scope, b, place) }
            }
            ast::Formula::Error(_) => FormulaKind::Invalid,
        };
        Formula { kind, span }
    }

    pub fn effect(&mut self, scope: &mut Scope, e: &ast::Effect) -> Effect {
        let span = e.span();
        let kind = match e {
            ast::Effect::And(xs, _) => EffectKind::And { args: xs.iter().map(|x| self.effect(scope, x)).collect() },
            ast::Effect::Add(a) => match self.atom(scope, a, Place::Effect) {
                Some(atom) => EffectKind::Add { atom },
                None => EffectKind::Invalid,
            },
            ast::Effect::Delete(a, _) => match self.atom(scope, a, Place::Effect) {
                Some(atom) => EffectKind::Delete { atom },
                None => EffectKind::Invalid,
            },
            ast::Effect::Forall(vars, body, _) => {
                let depth = scope.depth();
                let ids = self.bind(scope, vars);
                let body = Box::new(self.effect(scope, body));
                scope.pop_to(depth);
                EffectKind::Forall { vars: ids, body }
            }
            ast::Effect::When(cond, body, _) => {
                let condition = self.formula(scope, cond, Place::WhenCondition);
                EffectKind::When { condition, body: Box::new(self.effect(scope, body)) }
            }
            ast::Effect::Numeric { op, fluent, value, .. } => {
                let fl = self.fluent(scope, fluent, Place::Effect);
                let value = self.num_expr(scope, value, Place::Effect);
                match fl {
                    Some(fluent) => EffectKind::Numeric { assign: *op, fluent, value },
                    None => EffectKind::Invalid,
                }
            }
            ast::Effect::Error(_) => EffectKind::Invalid,
        };
        Effect { kind, span }
    }
}
