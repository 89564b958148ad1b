//! Every name occurrence of a file, with what it refers to: the index behind
//! definition, references, rename, hover, highlighting and code actions.
//! It is built from the AST alone, so a file with errors still gets an index
//! for all it could parse; names are compared case-insensitively, as PDDL
//! does.

use bladec_grammar::ast::{self, Document, Effect, Formula, NumExpr, Term};
use bladec_grammar::Span;

/// What a name refers to. Domain-level names are keyed by their lowercase
/// spelling, so uses in problem files link to the domain's declarations;
/// variables and problem objects are keyed by their binder.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Key {
    Domain(String),
    Type(String),
    Predicate(String),
    Function(String),
    Constant(String),
    /// An object of the problem whose span is given.
    Object(Span, String),
    Action(String),
    Primitive(String),
    /// A variable; the span is its binder's name.
    Variable(Span),
}

impl Key {
    /// Keys that can have occurrences in other files of the same domain.
    pub fn is_global(&self) -> bool {
        !matches!(self, Key::Object(..) | Key::Variable(_))
    }
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Occurrence {
    pub key: Key,
    pub span: Span,
    pub def: bool,
    /// For predicate uses: each argument's type as written at its binder
    /// (`None` when untyped or not a variable); used to declare a missing
    /// predicate with the right signature.
    pub arg_types: Vec<Option<String>>,
}

#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct FileSymbols {
    /// Sorted by start offset.
    pub occurrences: Vec<Occurrence>,
}

impl FileSymbols {
    /// The occurrence under byte `offset` (a cursor just after a name counts).
    /// Names do not overlap, so only the occurrences starting where the
    /// last one at or before `offset` starts can hold it: a binary search,
    /// not a scan of a document's every name.
    pub fn at(&self, offset: u32) -> Option<&Occurrence> {
        let end = self.occurrences.partition_point(|o| o.span.start <= offset);
        let start = self.occurrences[..end].last()?.span.start;
        let first = self.occurrences[..end].partition_point(|o| o.span.start < start);
        let near = &self.occurrences[first..end];
        let hit = |o: &&Occurrence| offset < o.span.end;
        let touch = |o: &&Occurrence| offset <= o.span.end;
        near.iter().find(hit).or_else(|| near.iter().find(touch))
    }

    pub fn of<'a>(&'a self, key: &'a Key) -> impl Iterator<Item = &'a Occurrence> + 'a {
        self.occurrences.iter().filter(move |o| &o.key == key)
    }
}

fn lower(s: &str) -> String {
    s.to_ascii_lowercase()
}

/// Variables in scope: name, binder span, declared type text.
type Scope = Vec<(String, Span, Option<String>)>;

fn type_text(t: &ast::TypeSpec) -> Option<String> {
    match t.names.as_slice() {
        [] => None,
        [one] if !t.either => Some(one.text.to_string()),
        names => Some(format!("(either {})", names.iter().map(|n| n.text.as_str()).collect::<Vec<_>>().join(" "))),
    }
}

struct Walker {
    out: Vec<Occurrence>,
    /// Objects of the problem being walked (a set: a lookup per term), and the problem's span.
    objects: Option<(Span, std::collections::HashSet<String>)>,
}

impl Walker {
    fn push(&mut self, key: Key, span: Span, def: bool) {
        self.out.push(Occurrence { key, span, def, arg_types: Vec::new() });
    }

    fn types(&mut self, t: &ast::TypeSpec) {
        for n in &t.names {
            self.push(Key::Type(lower(&n.text)), n.span, false);
        }
    }

    fn bind(&mut self, scope: &mut Scope, list: &[ast::Typed]) {
        for t in list {
            self.push(Key::Variable(t.name.span), t.name.span, true);
            self.types(&t.ty);
            scope.push((lower(&t.name.text), t.name.span, type_text(&t.ty)));
        }
    }

    fn term(&mut self, scope: &Scope, t: &Term) -> Option<String> {
        match t {
            Term::Var(n) => {
                let name = lower(&n.text);
                let (_, binder, ty) = scope.iter().rev().find(|(v, _, _)| *v == name)?;
                self.push(Key::Variable(*binder), n.span, false);
                ty.clone()
            }
            Term::Const(n) => {
                let name = lower(&n.text);
                let key = match &self.objects {
                    Some((problem, objects)) if objects.contains(&name) => Key::Object(*problem, name),
                    _ => Key::Constant(name),
                };
                self.push(key, n.span, false);
                None
            }
        }
    }

    fn atom(&mut self, scope: &Scope, a: &ast::AtomicFormula) {
        let at = self.out.len();
        self.push(Key::Predicate(lower(&a.predicate.text)), a.predicate.span, false);
        let types: Vec<Option<String>> = a.args.iter().map(|t| self.term(scope, t)).collect();
        self.out[at].arg_types = types;
    }

    fn fluent(&mut self, scope: &Scope, f: &ast::FluentTerm) {
        self.push(Key::Function(lower(&f.function.text)), f.function.span, false);
        for t in &f.args {
            self.term(scope, t);
        }
    }

    fn num(&mut self, scope: &Scope, e: &NumExpr) {
        match e {
            NumExpr::Fluent(f) => self.fluent(scope, f),
            NumExpr::Binary(_, a, b, _) => {
                self.num(scope, a);
                self.num(scope, b);
            }
            NumExpr::Neg(a, _) => self.num(scope, a),
            NumExpr::Number(..) | NumExpr::Error(_) => {}
        }
    }

    fn formula(&mut self, scope: &mut Scope, f: &Formula) {
        match f {
            Formula::And(args, _) | Formula::Or(args, _) => args.iter().for_each(|a| self.formula(scope, a)),
            Formula::Not(a, _) => self.formula(scope, a),
            Formula::Imply(a, b, _) => {
                self.formula(scope, a);
                self.formula(scope, b);
            }
            Formula::Exists(vars, body, _) | Formula::Forall(vars, body, _) => {
                let depth = scope.len();
                self.bind(scope, vars);
                self.formula(scope, body);
                scope.truncate(depth);
            }
            Formula::Atom(a) => self.atom(scope, a),
            Formula::Equal(a, b, _) => {
                self.term(scope, a);
                self.term(scope, b);
            }
            Formula::Compare(_, a, b, _) => {
                self.num(scope, a);
                self.num(scope, b);
            }
            Formula::Error(_) => {}
        }
    }

    fn effect(&mut self, scope: &mut Scope, e: &Effect) {
        match e {
            Effect::And(args, _) => args.iter().for_each(|a| self.effect(scope, a)),
            Effect::Add(a) | Effect::Delete(a, _) => self.atom(scope, a),
            Effect::Forall(vars, body, _) => {
                let depth = scope.len();
                self.bind(scope, vars);
                self.effect(scope, body);
                scope.truncate(depth);
            }
            Effect::When(c, body, _) => {
                self.formula(scope, c);
                self.effect(scope, body);
            }
            Effect::Numeric { fluent, value, .. } => {
                self.fluent(scope, fluent);
                self.num(scope, value);
            }
            Effect::Error(_) => {}
        }
    }

    fn domain(&mut self, d: &ast::Domain) {
        self.push(Key::Domain(lower(&d.name.text)), d.name.span, true);
        for t in &d.types {
            self.push(Key::Type(lower(&t.name.text)), t.name.span, true);
            self.types(&t.ty);
        }
        for c in &d.constants {
            self.push(Key::Constant(lower(&c.name.text)), c.name.span, true);
            self.types(&c.ty);
        }
        for p in &d.predicates {
            self.push(Key::Predicate(lower(&p.name.text)), p.name.span, true);
            self.bind(&mut Vec::new(), &p.params);
        }
        for f in &d.functions {
            self.push(Key::Function(lower(&f.name.text)), f.name.span, true);
            self.bind(&mut Vec::new(), &f.params);
        }
        for a in &d.actions {
            self.push(Key::Action(lower(&a.name.text)), a.name.span, true);
            let mut scope = Vec::new();
            self.bind(&mut scope, &a.params);
            for p in &a.preconditions {
                self.formula(&mut scope, &p.formula);
            }
            if let Some(e) = &a.effect {
                self.effect(&mut scope, e);
            }
            if let Some(body) = &a.body {
                for step in &body.steps {
                    self.push(Key::Primitive(lower(&step.name.text)), step.name.span, false);
                    for t in &step.args {
                        self.term(&scope, t);
                    }
                }
            }
        }
        for r in &d.derived {
            // A derived rule defines how its (declared) predicate holds.
            self.push(Key::Predicate(lower(&r.name.text)), r.name.span, false);
            let mut scope = Vec::new();
            self.bind(&mut scope, &r.params);
            self.formula(&mut scope, &r.formula);
        }
    }

    fn problem(&mut self, p: &ast::Problem) {
        if let Some(d) = &p.domain {
            self.push(Key::Domain(lower(&d.text)), d.span, false);
        }
        let names: std::collections::HashSet<String> = p.objects.iter().map(|o| lower(&o.name.text)).collect();
        self.objects = Some((p.span, names));
        for o in &p.objects {
            self.push(Key::Object(p.span, lower(&o.name.text)), o.name.span, true);
            self.types(&o.ty);
        }
        let scope = Vec::new();
        for item in &p.init {
            match item {
                ast::InitItem::Atom(a) | ast::InitItem::Not(a, _) => self.atom(&scope, a),
                ast::InitItem::Assign(f, v, _) => {
                    self.fluent(&scope, f);
                    self.num(&scope, v);
                }
            }
        }
        if let Some(goal) = &p.goal {
            self.formula(&mut Vec::new(), goal);
        }
        if let Some(m) = &p.metric {
            self.num(&scope, &m.expr);
        }
        self.objects = None;
    }
}

/// Indexes every document of one parsed file.
pub fn index(documents: &[Document]) -> FileSymbols {
    let mut w = Walker { out: Vec::new(), objects: None };
    for doc in documents {
        match doc {
            Document::Domain(d) => w.domain(d),
            Document::Problem(p) => w.problem(p),
            Document::Primitives(_) => {}
        }
    }
    w.out.sort_by_key(|o| (o.span.start, o.span.end));
    FileSymbols { occurrences: w.out }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bladec_grammar::{parse, FileId};

    #[test]
    fn variables_link_to_their_binder_and_shadowing_is_respected() {
        let text = "(define (domain d) (:predicates (p ?x))\n (:action a :parameters (?x) :precondition (and (p ?x) (exists (?x) (p ?x))) :effect (p ?x)))";
        let syms = index(&parse(FileId(1), text).documents);
        let var_at = |needle: &str, nth: usize| {
            let off = text.match_indices(needle).nth(nth).map(|(i, _)| i as u32).unwrap_or(0);
            syms.at(off).map(|o| o.key.clone())
        };
        let param = var_at("?x", 1);
        assert!(matches!(param, Some(Key::Variable(_))));
        assert_eq!(var_at("?x", 2), param, "use in the precondition");
        assert_ne!(var_at("?x", 4), param, "the exists binds its own ?x");
        assert_eq!(var_at("?x", 5), param, "the effect sees the parameter again");
    }

    #[test]
    fn problem_objects_shadow_constants_and_names_fold_case() {
        let text = "(define (problem t) (:domain D) (:objects a) (:init (P a b)) (:goal (p a)))";
        let syms = index(&parse(FileId(1), text).documents);
        let keys: Vec<&Key> = syms.occurrences.iter().map(|o| &o.key).collect();
        assert!(keys.contains(&&Key::Domain("d".into())));
        assert!(keys.contains(&&Key::Constant("b".into())));
        assert_eq!(keys.iter().filter(|k| matches!(k, Key::Object(_, n) if n == "a")).count(), 3);
        assert_eq!(keys.iter().filter(|k| ***k == Key::Predicate("p".into())).count(), 2);
    }
}
