//! Lowers a domain's AST to the typed IR: declares types, constants,
//! predicates and functions, then resolves every behavior and derived rule
//! against them.

use crate::body::check_body;
use crate::intern::{Interner, Symbol};
use crate::ir::*;
use crate::resolve::{Place, Resolver, Scope, Tables};
use crate::types::TypeTable;
use bladec_grammar::ast::{self, ActionKeyword};
use bladec_grammar::suggest::closest;
use bladec_grammar::{Code, Diagnostic, Span};
use std::collections::HashMap;

pub const KNOWN_REQUIREMENTS: &[&str] = &[
    ":strips",
    ":typing",
    ":negative-preconditions",
    ":disjunctive-preconditions",
    ":equality",
    ":existential-preconditions",
    ":universal-preconditions",
    ":quantified-preconditions",
    ":conditional-effects",
    ":fluents",
    ":numeric-fluents",
    ":object-fluents",
    ":adl",
    ":durative-actions",
    ":duration-inequalities",
    ":continuous-effects",
    ":derived-predicates",
    ":timed-initial-literals",
    ":preferences",
    ":constraints",
    ":action-costs",
    ":expression-evaluation",
    ":domain-axioms",
    ":subgoals-through-axioms",
    ":safety-constraints",
    ":open-world",
    ":true-negation",
    ":ucpop",
    ":blade",
];

pub(crate) fn check_requirements(reqs: &[ast::Name], diags: &mut Vec<Diagnostic>) -> Vec<String> {
    let mut out = Vec::new();
    for r in reqs {
        let lower = r.text.to_ascii_lowercase();
        if !KNOWN_REQUIREMENTS.contains(&lower.as_str()) {
            let mut d = Diagnostic::new(Code::UnknownRequirement, r.span, format!("unknown requirement `{}`", r.text))
                .label("bladec does not know this flag and ignores it");
            if let Some(s) = closest(&lower, KNOWN_REQUIREMENTS.iter().copied()) {
                d = d.help(format!("did you mean `{s}`?")).suggest(r.span, s);
            }
            diags.push(d);
        }
        out.push(lower);
    }
    out
}

fn duplicate(diags: &mut Vec<Diagnostic>, what: &str, name: &ast::Name, first: Span) {
    diags.push(
        Diagnostic::new(Code::Duplicate, name.span, format!("{what} `{}` is defined twice", name.text))
            .label("second definition")
            .with_label(first, "first defined here")
            .help("remove one of them, or rename it"),
    );
}

/// Declares every type: those listed, and parents named only after `-`.
fn declare_types(d: &ast::Domain, symbols: &mut Interner, diags: &mut Vec<Diagnostic>) -> (Vec<TypeDef>, HashMap<Symbol, TypeId>) {
    let object = symbols.intern("object");
    let mut defs = vec![TypeDef { name: object, parents: vec![], span: None }];
    let mut index = HashMap::from([(object, TypeId::OBJECT)]);
    let mut declare = |n: &ast::Name, defs: &mut Vec<TypeDef>, symbols: &mut Interner| -> TypeId {
        let sym = symbols.intern(&n.text);
        *index.entry(sym).or_insert_with(|| {
            defs.push(TypeDef { name: sym, parents: vec![], span: Some(n.span) });
            TypeId(defs.len() as u32 - 1)
        })
    };
    let mut edge_spans: HashMap<(TypeId, TypeId), Span> = HashMap::new();
    for t in &d.types {
        let child = declare(&t.name, &mut defs, symbols);
        let parents: Vec<TypeId> =
            if t.ty.names.is_empty() { vec![TypeId::OBJECT] } else { t.ty.names.iter().map(|p| declare(p, &mut defs, symbols)).collect() };
        for &p in &parents {
            edge_spans.entry((child, p)).or_insert(t.name.span);
        }
        if child == TypeId::OBJECT {
            continue;
        }
        for p in parents {
            if p == child {
                diags.push(
                    Diagnostic::new(Code::TypeCycle, t.name.span, format!("type `{}` is declared as its own supertype", t.name.text))
                        .label("a type cannot be a subtype of itself")
                        .help("remove the `- ...` part or name a different supertype"),
                );
            } else if !defs[child.index()].parents.contains(&p) {
                defs[child.index()].parents.push(p);
            }
        }
    }
    for def in defs.iter_mut().skip(1) {
        if def.parents.is_empty() {
            def.parents.push(TypeId::OBJECT);
        }
    }
    break_cycles(&mut defs, &edge_spans, symbols, diags);
    let index = by_name(&defs, |t| t.name, TypeId);
    (defs, index)
}

/// Reports each cycle once and cuts the edge that closes it.
fn break_cycles(defs: &mut [TypeDef], edge_spans: &HashMap<(TypeId, TypeId), Span>, symbols: &Interner, diags: &mut Vec<Diagnostic>) {
    // 0 = unvisited, 1 = on the DFS path, 2 = done.
    let mut state = vec![0u8; defs.len()];
    let mut path: Vec<usize> = Vec::new();
    struct Ctx<'c> {
        edge_spans: &'c HashMap<(TypeId, TypeId), Span>,
        symbols: &'c Interner,
    }
    fn visit(t: usize, defs: &mut [TypeDef], state: &mut [u8], path: &mut Vec<usize>, cx: &Ctx, diags: &mut Vec<Diagnostic>) {
        state[t] = 1;
        path.push(t);
        let mut i = 0;
        while i < defs[t].parents.len() {
            let p = defs[t].parents[i].index();
            if state[p] == 1 {
                let start = path.iter().position(|&x| x == p).unwrap_or(0);
                let mut names: Vec<&str> = path[start..].iter().map(|&x| cx.symbols.resolve(defs[x].name)).collect();
                names.push(cx.symbols.resolve(defs[p].name));
                let span = cx.edge_spans.get(&(TypeId(t as u32), TypeId(p as u32))).copied().or(defs[t].span).unwrap_or_default();
                diags.push(
                    Diagnostic::new(Code::TypeCycle, span, format!("the type hierarchy has a cycle: {}", names.join(" < ")))
                        .label("this declaration closes the cycle")
                        .help("a type cannot be its own supertype; remove one of the `-` links"),
                );
                defs[t].parents.remove(i);
                continue;
            }
            if state[p] == 0 {
                visit(p, defs, state, path, cx, diags);
            }
            i += 1;
        }
        path.pop();
        state[t] = 2;
    }
    let cx = Ctx { edge_spans, symbols };
    for t in 0..defs.len() {
        if state[t] == 0 {
            visit(t, defs, &mut state, &mut path, &cx, diags);
        }
    }
}

/// Declared parameters of a predicate or function; duplicate names reported.
fn params(r: &mut Resolver, list: &[ast::Typed]) -> Vec<Param> {
    let mut scope = Scope::default();
    let ids = r.bind_checked(&mut scope, list, false);
    ids.into_iter()
        .map(|v| {
            let def = &scope.vars[v.index()];
            Param { name: def.name, types: def.types.clone(), span: def.span }
        })
        .collect()
}

/// Declares each item under its name; a name given twice is reported and
/// the second item skipped.
fn declare_unique<T, D>(
    r: &mut Resolver,
    what: &str,
    items: &[T],
    name_of: impl Fn(&T) -> &ast::Name,
    mut make: impl FnMut(&mut Resolver, Symbol, &T) -> D,
) -> Vec<D> {
    let mut seen: HashMap<Symbol, Span> = HashMap::new();
    let mut out = Vec::with_capacity(items.len());
    for item in items {
        let name = name_of(item);
        let sym = r.symbols.intern(&name.text);
        if let Some(&first) = seen.get(&sym) {
            duplicate(r.diags, what, name, first);
            continue;
        }
        seen.insert(sym, name.span);
        out.push(make(r, sym, item));
    }
    out
}

pub(crate) struct LoweredDomain {
    pub domain: Domain,
    pub pred_uses: Vec<u32>,
}

pub(crate) fn lower(d: &ast::Domain, lib: &ast::PrimitiveLib, diags: &mut Vec<Diagnostic>) -> LoweredDomain {
    let mut symbols = Interner::default();
    let name = symbols.intern(&d.name.text);
    let requirements = check_requirements(&d.requirements, diags);
    let (type_defs, type_index) = declare_types(d, &mut symbols, diags);
    let mut t = Tables { types: TypeTable::new(&type_defs), type_defs, type_index, ..Tables::default() };

    // Everything below resolves types, which needs only `t.types`/`t.type_defs`.
    let mut no_uses: Vec<u32> = Vec::new();
    let (constants, preds, funcs) = {
        let mut r = Resolver { symbols: &mut symbols, t: &t, diags, pred_uses: &mut no_uses };
        (
            declare_unique(&mut r, "constant", &d.constants, |c| &c.name, |r, name, c| ObjectDef { name, types: r.type_spec(&c.ty), span: c.name.span }),
            declare_unique(
                &mut r,
                "predicate",
                &d.predicates,
                |p| &p.name,
                |r, name, p| PredicateDef { name, params: params(r, &p.params), kind: p.kind, derived: false, doc: p.doc.clone(), span: p.span },
            ),
            declare_unique(
                &mut r,
                "function",
                &d.functions,
                |f| &f.name,
                |r, name, f| FunctionDef { name, params: params(r, &f.params), doc: f.doc.clone(), span: f.span },
            ),
        )
    };
    t.object_index = by_name(&constants, |o| o.name, ObjectId);
    t.objects = constants;
    t.pred_index = by_name(&preds, |p| p.name, PredId);
    t.preds = preds;
    t.func_index = by_name(&funcs, |f| f.name, FuncId);
    t.funcs = funcs;
    let mut action_spans: Vec<(Symbol, Span)> = Vec::new();
    for a in &d.actions {
        let sym = symbols.intern(&a.name.text);
        if let Some(&(_, first)) = action_spans.iter().find(|(s, _)| *s == sym) {
            duplicate(diags, "behavior", &a.name, first);
        }
        action_spans.push((sym, a.name.span));
        t.action_names.entry(sym).or_insert(a.name.span);
    }
    // Mark derived predicates before resolving anything that uses them.
    let mut derived_heads = Vec::new();
    for x in &d.derived {
        match symbols.get(&x.name.text).and_then(|s| t.pred_index.get(&s)).copied() {
            Some(pid) => {
                t.preds[pid.index()].derived = true;
                derived_heads.push(Some(pid));
            }
            None => {
                diags.push(
                    Diagnostic::new(Code::UndeclaredPredicate, x.name.span, format!("derived predicate `{}` is not declared", x.name.text))
                        .label("not declared in `:predicates`")
                        .help(format!("declare it: `(:predicates ({} ...))`", x.name.text)),
                );
                derived_heads.push(None);
            }
        }
    }

    let lib_ir = crate::stdlib::lower(lib, &mut symbols, diags);
    let mut pred_uses = vec![0u32; t.preds.len()];
    let mut r = Resolver { symbols: &mut symbols, t: &t, diags, pred_uses: &mut pred_uses };

    let mut derived = Vec::new();
    for (x, head) in d.derived.iter().zip(derived_heads) {
        let Some(pid) = head else { continue };
        let decl_arity = r.t.preds[pid.index()].params.len();
        if x.params.len() != decl_arity {
            let decl_span = r.t.preds[pid.index()].span;
            r.diags.push(
                Diagnostic::new(
                    Code::WrongArity,
                    x.name.span,
                    format!(
                        "derived predicate `{}` has {} parameter{} here but {} in its declaration",
                        x.name.text,
                        x.params.len(),
                        if x.params.len() == 1 { "" } else { "s" },
                        decl_arity
                    ),
                )
                .label("parameter count differs")
                .with_label(decl_span, "declared here"),
            );
            continue;
        }
        let mut scope = Scope::default();
        r.bind(&mut scope, &x.params);
        let formula = r.formula(&mut scope, &x.formula, Place::Derived);
        derived.push(DerivedDef { predicate: pid, vars: scope.vars, formula, span: x.span });
    }

    let mut actions = Vec::new();
    for a in &d.actions {
        let mut scope = Scope::default();
        r.bind(&mut scope, &a.params);
        let arity = scope.vars.len() as u32;
        let mut preconditions: Vec<LeveledCondition> = Vec::new();
        for p in &a.preconditions {
            let formula = r.formula(&mut scope, &p.formula, Place::Precondition(p.level));
            // A level given twice (already reported) means both conditions.
            match preconditions.iter_mut().find(|c| c.level == p.level) {
                Some(c) => {
                    let span = c.formula.span.to(formula.span);
                    let first = std::mem::replace(&mut c.formula, Formula { kind: FormulaKind::Invalid, span });
                    c.formula = Formula { kind: FormulaKind::And { args: vec![first, formula] }, span };
                }
                None => preconditions.push(LeveledCondition { level: p.level, formula }),
            }
        }
        preconditions.sort_by_key(|c| c.level);
        let effect = match &a.effect {
            Some(e) => r.effect(&mut scope, e),
            None => Effect { kind: EffectKind::And { args: vec![] }, span: a.name.span },
        };
        let body = a.body.as_ref().map(|b| check_body(&mut r, &mut scope, &lib_ir, b, &a.name.text));
        if a.body.is_none() && a.keyword != ActionKeyword::Action {
            r.diags.push(
                Diagnostic::new(Code::MissingBody, a.name.span, format!("behavior `{}` has no `:body`", a.name.text))
                    .label("no contact-primitive sequence")
                    .help("without a body, demonstrations cannot be re-segmented for this behavior; add e.g. `:body (then (grasp ?x ?y) (move ?x))`"),
            );
        }
        for (i, v) in scope.vars[..arity as usize].iter().enumerate() {
            if scope.uses[i] == 0 {
                let name = r.symbols.resolve(v.name).to_string();
                r.diags.push(
                    Diagnostic::new(Code::UnusedParameter, v.span, format!("parameter `{name}` of `{}` is never used", a.name.text))
                        .label("not used in any precondition, effect or body step")
                        .help("remove it, or use it: an unused parameter multiplies the grounded actions for nothing"),
                );
            }
        }
        actions.push(ActionDef {
            name: r.symbols.intern(&a.name.text),
            keyword: a.keyword,
            vars: scope.vars,
            arity,
            preconditions,
            effect,
            body,
            doc: a.doc.clone(),
            span: a.span,
        });
    }
    let Tables { type_defs, objects, preds, funcs, .. } = t;
    let domain = Domain {
        name,
        symbols,
        requirements,
        types: type_defs,
        constants: objects,
        predicates: preds,
        functions: funcs,
        actions,
        derived,
        primitives: lib_ir,
        name_span: d.name.span,
        span: d.span,
    };
    LoweredDomain { domain, pred_uses }
}

/// The id of each item by its name, ids being positions in `items`.
fn by_name<T, I>(items: &[T], name: impl Fn(&T) -> Symbol, id: impl Fn(u32) -> I) -> HashMap<Symbol, I> {
    items.iter().enumerate().map(|(i, x)| (name(x), id(i as u32))).collect()
}

/// Rebuilds the lookup tables of a lowered domain (for problems).
pub(crate) fn tables_of(d: &Domain) -> Tables {
    Tables {
        types: TypeTable::new(&d.types),
        type_index: by_name(&d.types, |t| t.name, TypeId),
        type_defs: d.types.clone(),
        pred_index: by_name(&d.predicates, |p| p.name, PredId),
        preds: d.predicates.clone(),
        func_index: by_name(&d.functions, |f| f.name, FuncId),
        funcs: d.functions.clone(),
        object_index: by_name(&d.constants, |o| o.name, ObjectId),
        objects: d.constants.clone(),
        action_names: d.actions.iter().map(|a| (a.name, a.span)).collect(),
    }
}
