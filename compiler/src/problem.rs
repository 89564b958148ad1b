//! Lowers a problem's AST to the typed IR against an already lowered domain.

use crate::domain::{check_requirements, tables_of};
use crate::intern::Symbol;
use crate::ir::*;
use crate::resolve::{type_names, Place, Resolver, Scope};
use bladec_grammar::ast;
use bladec_grammar::{Code, Diagnostic};
use std::collections::HashMap;

pub(crate) fn lower(p: &ast::Problem, domain: &Domain, pred_uses: &mut [u32], diags: &mut Vec<Diagnostic>) -> Problem {
    let mut symbols = domain.symbols.clone();
    let name = symbols.intern(&p.name.text);
    check_requirements(&p.requirements, diags);
    let domain_name = match &p.domain {
        Some(n) => {
            if !n.text.eq_ignore_ascii_case(symbols.resolve(domain.name)) {
                diags.push(
                    Diagnostic::new(
                        Code::DomainMismatch,
                        n.span,
                        format!("problem `{}` is for domain `{}`, but it is checked against domain `{}`", p.name.text, n.text, symbols.resolve(domain.name)),
                    )
                    .label(format!("expected `{}`", symbols.resolve(domain.name)))
                    .with_label(domain.name_span, "the domain it is checked against")
                    .help("pass this problem together with its own domain, or fix `(:domain ...)`")
                    .suggest(n.span, symbols.resolve(domain.name).to_string()),
                );
            }
            symbols.intern(&n.text)
        }
        None => {
            diags.push(
                Diagnostic::new(Code::MissingPart, p.name.span, format!("problem `{}` does not say which domain it is for", p.name.text))
                    .label("no `(:domain NAME)`")
                    .help(format!("add `(:domain {})`", symbols.resolve(domain.name))),
            );
            domain.name
        }
    };
    let mut t = tables_of(domain);
    let mut new_objects: Vec<ObjectDef> = Vec::new();
    // Where each new object is in `new_objects`, by name: a hash lookup
    // per object, so a million objects are checked in linear time.
    let mut new_index: HashMap<Symbol, usize> = HashMap::new();
    {
        let mut no_uses: Vec<u32> = Vec::new();
        let mut r = Resolver { symbols: &mut symbols, t: &t, diags, pred_uses: &mut no_uses };
        for o in &p.objects {
            let sym = r.symbols.intern(&o.name.text);
            let types = r.type_spec(&o.ty);
            if let Some(&c) = r.t.object_index.get(&sym) {
                let constant = &r.t.objects[c.index()];
                if !r.t.types.always_within(&types, &constant.types) {
                    let msg = format!("object `{}` is also a constant of the domain, with type {}", o.name.text, type_names(r.symbols, r.t, &constant.types));
                    let d = Diagnostic::new(Code::Duplicate, o.name.span, msg)
                        .label(format!("declared here as {}", type_names(r.symbols, r.t, &types)))
                        .with_label(constant.span, "the domain's constant")
                        .help("drop it from `:objects`: constants are objects of every problem");
                    r.diags.push(d);
                }
                continue;
            }
            if let Some(prev) = new_index.get(&sym).map(|&k| &new_objects[k]) {
                let d = Diagnostic::new(Code::Duplicate, o.name.span, format!("object `{}` is declared twice", o.name.text))
                    .label("second declaration")
                    .with_label(prev.span, "first declared here")
                    .help("remove one of them");
                r.diags.push(d);
                continue;
            }
            new_index.insert(sym, new_objects.len());
            new_objects.push(ObjectDef { name: sym, types, span: o.name.span });
        }
    }
    for o in new_objects {
        t.object_index.insert(o.name, ObjectId(t.objects.len() as u32));
        t.objects.push(o);
    }
    let mut r = Resolver { symbols: &mut symbols, t: &t, diags, pred_uses };
    let mut init = Vec::new();
    let mut init_values = Vec::new();
    let ground = |args: &[Term]| -> Option<Vec<ObjectId>> {
        args.iter()
            .map(|a| match a {
                Term::Object(o) => Some(*o),
                Term::Var(_) => None,
            })
            .collect()
    };
    for item in &p.init {
        let mut scope = Scope::default();
        match item {
            ast::InitItem::Atom(a) => {
                if let Some(atom) = r.atom(&mut scope, a, Place::Init) {
                    if let Some(args) = ground(&atom.args) {
                        init.push(GroundAtom { predicate: atom.predicate, args, span: atom.span });
                    }
                }
            }
            // Closed world: a negative fact only needs to make sense.
            ast::InitItem::Not(a, _) => {
                r.atom(&mut scope, a, Place::Init);
            }
            ast::InitItem::Assign(f, v, span) => {
                let fluent = r.fluent(&mut scope, f, Place::Init);
                let value = match v {
                    ast::NumExpr::Number(x, _) => Some(*x),
                    ast::NumExpr::Error(_) => None,
                    other => {
                        r.diags.push(
                            Diagnostic::new(Code::NumericMisuse, other.span(), "initial values must be numbers")
                                .label("expected a number like `5`")
                                .help("the initial state assigns constants: `(= (f a) 5)`"),
                        );
                        None
                    }
                };
                if let (Some(fluent), Some(value)) = (fluent, value) {
                    if let Some(args) = ground(&fluent.args) {
                        init_values.push(InitValue { function: fluent.function, args, value, span: *span });
                    }
                }
            }
        }
    }
    let mut scope = Scope::default();
    let goal = match &p.goal {
        Some(g) => r.formula(&mut scope, g, Place::Goal),
        None => {
            r.diags.push(
                Diagnostic::new(Code::MissingPart, p.name.span, format!("problem `{}` has no goal", p.name.text))
                    .label("no `(:goal ...)`")
                    .help("add `(:goal (and ...))`"),
            );
            Formula { kind: FormulaKind::And { args: vec![] }, span: p.span }
        }
    };
    let metric = p.metric.as_ref().map(|m| Metric { maximize: m.maximize, expr: r.num_expr(&mut scope, &m.expr, Place::Goal), span: m.span });
    let goal_vars = scope.vars;
    Problem { name, domain_name, symbols, objects: t.objects, init, init_values, goal_vars, goal, metric, span: p.span }
}
