//! Recognizes PDDL structure in the s-expression tree and builds the AST.
//! Every problem becomes a diagnostic and an error node or a skipped item,
//! never a failure: the rest of the file is still read, so one run reports
//! many errors.

use crate::ast::*;
use crate::cst::{Atom, List, SExpr};
use crate::diagnostic::{Code, Diagnostic};
use crate::lexer::{Comment, Tok};
use crate::span::Span;
use smol_str::SmolStr;

pub(crate) struct Builder<'a> {
    pub src: &'a str,
    pub comments: &'a [Comment],
    pub diags: &'a mut Vec<Diagnostic>,
}

/// The sections of a domain, as the parser reads them (and editors complete them).
pub const DOMAIN_SECTIONS: &[&str] = &[
    ":requirements",
    ":types",
    ":constants",
    ":predicates",
    ":geometric-predicates",
    ":visibility-predicates",
    ":functions",
    ":action",
    ":behavior",
    ":mechanism",
    ":derived",
];
/// The sections of a problem.
pub const PROBLEM_SECTIONS: &[&str] = &[":domain", ":requirements", ":objects", ":init", ":goal", ":metric"];
/// The parts of a behavior (or action, or mechanism).
pub const ACTION_KEYS: &[&str] = &[":parameters", ":precondition", ":precondition-level", ":effect", ":body"];
const UNSUPPORTED: &[(&str, &str)] = &[
    (":durative-action", "durative actions (temporal planning)"),
    (":constraints", "state-trajectory constraints"),
    (":process", "processes (PDDL+)"),
    (":event", "events (PDDL+)"),
];

fn eq(a: &str, b: &str) -> bool {
    a.eq_ignore_ascii_case(b)
}

impl<'a> Builder<'a> {
    fn text(&self, atom: &Atom) -> &'a str {
        &self.src[atom.span.range()]
    }

    fn name(&self, atom: &Atom) -> Name {
        Name { text: SmolStr::new(self.text(atom)), span: atom.span }
    }

    fn err(&mut self, d: Diagnostic) {
        self.diags.push(d);
    }

    fn expected(&mut self, span: Span, what: &str, found: &SExpr) -> Diagnostic {
        let found = self.describe(found);
        Diagnostic::new(Code::Expected, span, format!("expected {what}, found {found}")).label(format!("expected {what}"))
    }

    /// A short description of an element for "found ..." messages.
    fn describe(&self, e: &SExpr) -> String {
        match e {
            SExpr::Atom(a) => {
                let what = match a.kind {
                    Tok::Keyword => "keyword",
                    Tok::Variable => "variable",
                    Tok::Number => "number",
                    Tok::Name => "name",
                    Tok::String => "string",
                    _ => "symbol",
                };
                format!("{what} `{}`", self.text(a))
            }
            SExpr::List(l) => match l.items.first() {
                Some(SExpr::Atom(a)) => format!("list `({} ...)`", self.text(a)),
                Some(SExpr::List(_)) => "a nested list".to_string(),
                None => "empty list `()`".to_string(),
            },
        }
    }

    /// The head keyword or name of a list, lowercased for matching.
    fn head(&self, l: &List) -> Option<(String, Atom)> {
        match l.items.first() {
            Some(SExpr::Atom(a)) if matches!(a.kind, Tok::Keyword | Tok::Name | Tok::Operator | Tok::Dash) => Some((self.text(a).to_ascii_lowercase(), *a)),
            _ => None,
        }
    }

    /// The `;` comment lines directly above `offset`, joined, without the `;`s.
    fn doc_before(&self, offset: u32) -> Option<String> {
        let idx = self.comments.partition_point(|c| c.end <= offset);
        let mut lines = Vec::new();
        let mut next_start = offset;
        for c in self.comments[..idx].iter().rev() {
            let between = &self.src[c.end as usize..next_start as usize];
            // Only whitespace with at most one newline: the comment sits on the line just above.
            if !between.chars().all(char::is_whitespace) || between.matches('\n').count() != 1 {
                break;
            }
            // The comment must start its own line (not trail code).
            let line_start = self.src[..c.start as usize].rfind('\n').map_or(0, |i| i + 1);
            if !self.src[line_start..c.start as usize].trim().is_empty() {
                break;
            }
            lines.push(self.src[c.start as usize..c.end as usize].trim_start_matches(';').trim().to_string());
            next_start = c.start;
        }
        if lines.is_empty() {
            return None;
        }
        lines.reverse();
        Some(lines.join("\n"))
    }

    // ---------------------------------------------------------------- files

    pub fn file(&mut self, forms: &[SExpr], file_span: Span) -> Vec<Document> {
        let mut docs = Vec::new();
        let mut i = 0;
        while i < forms.len() {
            let form = &forms[i];
            i += 1;
            let Some(list) = form.as_list() else {
                let d = self.expected(form.span(), "`(define ...)`", form);
                self.err(d);
                continue;
            };
            match self.head(list) {
                Some((h, _)) if h == "define" => {
                    // Sections that follow the define at top level were cut off
                    // from it by an extra `)`: read them as part of it.
                    let mut items: Vec<&SExpr> = list.items.iter().collect();
                    while let Some(SExpr::List(next)) = forms.get(i) {
                        match self.head(next) {
                            Some((h, a)) if a.kind == Tok::Keyword && h != ":define" => {
                                let close = Span { start: list.span.end.saturating_sub(1), ..list.span };
                                self.err(
                                    Diagnostic::new(Code::OutsideDefine, next.span, format!("`({h} ...)` is outside of `(define ...)`"))
                                        .label("this section comes after the define was closed")
                                        .with_label(close, "the define is closed here")
                                        .help("remove the `)` that closes the define too early"),
                                );
                                items.push(&forms[i]);
                                i += 1;
                            }
                            _ => break,
                        }
                    }
                    if let Some(doc) = self.define(list, &items) {
                        docs.push(doc);
                    }
                }
                Some((h, a)) if a.kind == Tok::Keyword => {
                    self.err(
                        Diagnostic::new(Code::OutsideDefine, list.span, format!("`({h} ...)` is outside of `(define ...)`"))
                            .label("sections belong inside a define")
                            .help("wrap the file in `(define (domain NAME) ...)`"),
                    );
                }
                _ => {
                    let d =
                        self.expected(list.span, "`(define ...)`", form).help("a PDDL file is `(define (domain NAME) ...)` or `(define (problem NAME) ...)`");
                    self.err(d);
                }
            }
        }
        if docs.is_empty() && !self.diags.iter().any(|d| d.is_error()) {
            self.err(
                Diagnostic::new(Code::NoDefinition, Span { end: file_span.start, ..file_span }, "the file contains no `(define ...)`")
                    .label("expected a domain or problem definition")
                    .help("a PDDL file is `(define (domain NAME) ...)` or `(define (problem NAME) ...)`"),
            );
        }
        docs
    }

    fn define(&mut self, list: &List, items: &[&SExpr]) -> Option<Document> {
        let Some(header) = items.get(1) else {
            self.err(
                Diagnostic::new(Code::MissingPart, list.span, "`define` needs a header such as `(domain NAME)`")
                    .label("empty definition")
                    .help("write `(define (domain NAME) ...)` or `(define (problem NAME) ...)`"),
            );
            return None;
        };
        let header_list = match header {
            SExpr::List(h) if h.items.len() == 2 => h,
            _ => {
                let d = self.expected(header.span(), "`(domain NAME)`, `(problem NAME)` or `(primitives NAME)`", header);
                self.err(d);
                return None;
            }
        };
        let (kind, kind_atom) = self.head(header_list)?;
        let name = match &header_list.items[1] {
            SExpr::Atom(a) if a.kind == Tok::Name => self.name(a),
            other => {
                let d = self.expected(other.span(), "a name", other);
                self.err(d);
                return None;
            }
        };
        let body = &items[2..];
        match kind.as_str() {
            "domain" => Some(Document::Domain(self.domain(name, list.span, body))),
            "problem" => Some(Document::Problem(self.problem(name, list.span, body))),
            "primitives" => Some(Document::Primitives(self.primitives(name, list.span, body))),
            _ => {
                let mut d = Diagnostic::new(Code::UnknownKeyword, kind_atom.span, format!("unknown definition kind `{kind}`"))
                    .label("expected `domain`, `problem` or `primitives`");
                if let Some(s) = crate::suggest::closest(&kind, ["domain", "problem", "primitives"]) {
                    d = d.help(format!("did you mean `{s}`?")).suggest(kind_atom.span, s);
                }
                self.err(d);
                None
            }
        }
    }

    /// Checks that `e` is a section `(:keyword ...)`; reports and returns None otherwise.
    fn section<'e>(&mut self, e: &'e SExpr, known: &[&str]) -> Option<(String, Atom, &'e List)> {
        let Some(list) = e.as_list() else {
            let d = self.expected(e.span(), "a section like `(:predicates ...)`", e);
            self.err(d);
            return None;
        };
        match self.head(list) {
            Some((h, a)) if a.kind == Tok::Keyword => {
                if let Some((_, what)) = UNSUPPORTED.iter().find(|(k, _)| *k == h) {
                    self.err(
                        Diagnostic::new(Code::Unsupported, a.span, format!("bladec does not support {what}"))
                            .label("unsupported section")
                            .help("bladec reads classical PDDL (STRIPS, ADL, derived predicates, action costs) plus BLADE behaviors"),
                    );
                    return None;
                }
                if !known.contains(&h.as_str()) {
                    let d = Diagnostic::new(Code::UnknownKeyword, a.span, format!("unknown section `{h}`")).label("not a section of this definition");
                    if let Some(s) = crate::suggest::closest(&h, known.iter().copied()) {
                        // Read it as the section meant, so its contents are still checked.
                        self.err(d.help(format!("did you mean `{s}`? (read as `{s}`)")).suggest(a.span, s));
                        return Some((s.to_string(), a, list));
                    }
                    self.err(d.help(format!("the sections are {}", known.join(", "))));
                    return None;
                }
                Some((h, a, list))
            }
            _ => {
                let d = self.expected(list.span, "a section like `(:predicates ...)`", e);
                self.err(d);
                None
            }
        }
    }

    fn duplicate_section(&mut self, first: Span, again: Span, what: &str) {
        self.err(
            Diagnostic::new(Code::DuplicateSection, again, format!("`{what}` is given twice"))
                .label("second occurrence")
                .with_label(first, "first given here")
                .help("merge the two into one"),
        );
    }

    // --------------------------------------------------------------- domain

    fn domain(&mut self, name: Name, span: Span, items: &[&SExpr]) -> Domain {
        let mut d = Domain {
            name,
            span,
            requirements: vec![],
            types: vec![],
            constants: vec![],
            predicates: vec![],
            functions: vec![],
            actions: vec![],
            derived: vec![],
        };
        let mut seen: Vec<(String, Span)> = Vec::new();
        for item in items {
            let Some((h, head, list)) = self.section(item, DOMAIN_SECTIONS) else { continue };
            let rest = &list.items[1..];
            let once = matches!(h.as_str(), ":requirements" | ":types" | ":constants" | ":functions" | ":predicates");
            if once {
                if let Some((_, first)) = seen.iter().find(|(s, _)| *s == h) {
                    let first = *first;
                    self.duplicate_section(first, head.span, &h);
                }
                seen.push((h.clone(), head.span));
            }
            match h.as_str() {
                ":requirements" => d.requirements.extend(self.requirements(rest)),
                ":types" => d.types.extend(self.typed_list(rest, Tok::Name, "a type name")),
                ":constants" => d.constants.extend(self.typed_list(rest, Tok::Name, "a constant name")),
                ":predicates" => self.predicates(rest, PredicateKind::Ordinary, &mut d.predicates),
                ":geometric-predicates" => self.predicates(rest, PredicateKind::Geometric, &mut d.predicates),
                ":visibility-predicates" => self.predicates(rest, PredicateKind::Visibility, &mut d.predicates),
                ":functions" => self.functions(rest, &mut d.functions),
                ":action" | ":behavior" | ":mechanism" => {
                    let kw = match h.as_str() {
                        ":action" => ActionKeyword::Action,
                        ":behavior" => ActionKeyword::Behavior,
                        _ => ActionKeyword::Mechanism,
                    };
                    if let Some(a) = self.action(kw, head, list) {
                        d.actions.push(a);
                    }
                }
                ":derived" => {
                    if let Some(x) = self.derived(head, list) {
                        d.derived.push(x);
                    }
                }
                _ => unreachable!("section() only returns known sections"),
            }
        }
        d
    }

    fn requirements(&mut self, items: &[SExpr]) -> Vec<Name> {
        let mut out = Vec::new();
        for e in items {
            match e {
                SExpr::Atom(a) if a.kind == Tok::Keyword => out.push(self.name(a)),
                other => {
                    let d = self.expected(other.span(), "a requirement such as `:strips`", other);
                    self.err(d);
                }
            }
        }
        out
    }

    /// `a b - t c - (either u v) d`, where names are atoms of kind `want`.
    fn typed_list(&mut self, items: &[SExpr], want: Tok, what: &str) -> Vec<Typed> {
        let mut out: Vec<Typed> = Vec::new();
        let mut pending_from = 0;
        let mut i = 0;
        while i < items.len() {
            match &items[i] {
                SExpr::Atom(a) if a.kind == Tok::Dash => {
                    let ty = match items.get(i + 1) {
                        Some(t) => self.type_spec(t),
                        None => {
                            self.err(
                                Diagnostic::new(Code::MissingPart, a.span, "`-` must be followed by a type")
                                    .label("type missing after this `-`")
                                    .help("write `?x - type`, or remove the `-`"),
                            );
                            None
                        }
                    };
                    if pending_from == out.len() {
                        self.err(
                            Diagnostic::new(Code::Expected, a.span, format!("expected {what} before `-`"))
                                .label("nothing to give a type to")
                                .help("a typed list reads `name1 name2 - type`"),
                        );
                    }
                    if let Some(ty) = ty {
                        for t in &mut out[pending_from..] {
                            t.ty = ty.clone();
                        }
                    }
                    pending_from = out.len();
                    i += 2;
                    continue;
                }
                SExpr::Atom(a) if a.kind == want => {
                    out.push(Typed { name: self.name(a), ty: TypeSpec::default() });
                }
                SExpr::Atom(a) if want == Tok::Variable && a.kind == Tok::Name => {
                    // `(on x y)` for `(on ?x ?y)`: report, then read it as the variable meant.
                    let t = self.text(a);
                    let d = self.expected(items[i].span(), what, &items[i]).help(format!("variables start with `?`: `?{t}`")).suggest(a.span, format!("?{t}"));
                    self.err(d);
                    out.push(Typed { name: Name { text: SmolStr::new(format!("?{t}")), span: a.span }, ty: TypeSpec::default() });
                }
                other => {
                    let mut d = self.expected(other.span(), what, other);
                    if want == Tok::Name && matches!(other, SExpr::Atom(a) if a.kind == Tok::Variable) {
                        d = d.help("variables are only allowed in parameter lists and formulas");
                    }
                    self.err(d);
                }
            }
            i += 1;
        }
        out
    }

    fn type_spec(&mut self, e: &SExpr) -> Option<TypeSpec> {
        match e {
            SExpr::Atom(a) if a.kind == Tok::Name => Some(TypeSpec { names: vec![self.name(a)], either: false, span: Some(a.span) }),
            SExpr::List(l) if matches!(self.head(l), Some((ref h, _)) if h == "either") => {
                let mut names = Vec::new();
                for x in &l.items[1..] {
                    match x {
                        SExpr::Atom(a) if a.kind == Tok::Name => names.push(self.name(a)),
                        other => {
                            let d = self.expected(other.span(), "a type name", other);
                            self.err(d);
                        }
                    }
                }
                if names.is_empty() {
                    self.err(Diagnostic::new(Code::MissingPart, l.span, "`either` needs at least one type").label("empty `either`"));
                    return None;
                }
                Some(TypeSpec { names, either: true, span: Some(l.span) })
            }
            other => {
                let d = self.expected(other.span(), "a type name or `(either ...)`", other);
                self.err(d);
                None
            }
        }
    }

    fn predicates(&mut self, items: &[SExpr], kind: PredicateKind, out: &mut Vec<PredicateDecl>) {
        for e in items {
            let Some((name, params, span)) = self.skeleton(e, "a predicate declaration like `(on ?x ?y)`") else { continue };
            let doc = self.doc_before(span.start);
            out.push(PredicateDecl { name, params, kind, doc, span });
        }
    }

    /// `(name ?x - t ...)`, as used by predicate and function declarations.
    fn skeleton(&mut self, e: &SExpr, what: &str) -> Option<(Name, Vec<Typed>, Span)> {
        let SExpr::List(l) = e else {
            let mut d = self.expected(e.span(), what, e);
            if let SExpr::Atom(a) = e {
                if a.kind == Tok::Name {
                    let t = self.text(a);
                    d = d.help(format!("declarations are parenthesized: `({t})`")).suggest(a.span, format!("({t})"));
                }
            }
            self.err(d);
            return None;
        };
        match l.items.first() {
            Some(SExpr::Atom(a)) if a.kind == Tok::Name => {
                let params = self.typed_list(&l.items[1..], Tok::Variable, "a parameter variable like `?x`");
                Some((self.name(a), params, l.span))
            }
            Some(other) => {
                let d = self.expected(other.span(), "a name", other);
                self.err(d);
                None
            }
            None => {
                let d = self.expected(l.span, what, e);
                self.err(d);
                None
            }
        }
    }

    fn functions(&mut self, items: &[SExpr], out: &mut Vec<FunctionDecl>) {
        let start = out.len();
        let mut i = 0;
        while i < items.len() {
            match &items[i] {
                SExpr::Atom(a) if a.kind == Tok::Dash => {
                    match items.get(i + 1) {
                        Some(SExpr::Atom(t)) if t.kind == Tok::Name => {
                            let ty = self.name(t);
                            if !eq(&ty.text, "number") {
                                self.err(
                                    Diagnostic::new(Code::Unsupported, t.span, format!("function type `{}` is not supported", ty.text))
                                        .label("only `number` functions are supported")
                                        .help("object fluents are not part of the PDDL subset bladec plans with"),
                                );
                            }
                            for f in out[start..].iter_mut().filter(|f| f.ty.is_none()) {
                                f.ty = Some(ty.clone());
                            }
                        }
                        other => {
                            let span = other.map_or(a.span, |o| o.span());
                            self.err(Diagnostic::new(Code::MissingPart, span, "expected `number` after `-`").label("function type missing"));
                        }
                    }
                    i += 2;
                    continue;
                }
                e => {
                    if let Some((name, params, span)) = self.skeleton(e, "a function declaration like `(total-cost)`") {
                        let doc = self.doc_before(span.start);
                        out.push(FunctionDecl { name, params, ty: None, doc, span });
                    }
                }
            }
            i += 1;
        }
    }

    /// Reads `:key value` pairs after an action's name.
    fn action(&mut self, keyword: ActionKeyword, head: Atom, list: &List) -> Option<Action> {
        let name = match list.items.get(1) {
            Some(SExpr::Atom(a)) if a.kind == Tok::Name => self.name(a),
            Some(other) => {
                let d = self.expected(other.span(), "the behavior's name", other).help("write `(:action NAME :parameters (...) ...)`");
                self.err(d);
                return None;
            }
            None => {
                self.err(
                    Diagnostic::new(Code::MissingPart, list.span, "this definition has no name")
                        .label("name missing")
                        .help("write `(:action NAME :parameters (...) ...)`"),
                );
                return None;
            }
        };
        let mut action =
            Action { keyword, name, params: vec![], preconditions: vec![], effect: None, body: None, doc: self.doc_before(list.span.start), span: list.span };
        let mut seen: Vec<(String, Span)> = Vec::new();
        let items = &list.items[2..];
        let mut i = 0;
        while i < items.len() {
            let key = match &items[i] {
                SExpr::Atom(a) if a.kind == Tok::Keyword => *a,
                other => {
                    let d = self
                        .expected(other.span(), "a keyword such as `:precondition`", other)
                        .help(format!("the parts of a behavior are {}", ACTION_KEYS.join(", ")));
                    self.err(d);
                    i += 1;
                    continue;
                }
            };
            let k = self.text(&key).to_ascii_lowercase();
            if !ACTION_KEYS.contains(&k.as_str()) {
                let mut d = Diagnostic::new(Code::UnknownKeyword, key.span, format!("unknown keyword `{k}` in `{} {}`", self.text(&head), action.name.text))
                    .label("not part of a behavior");
                if let Some(s) = crate::suggest::closest(&k, ACTION_KEYS.iter().copied()) {
                    d = d.help(format!("did you mean `{s}`?")).suggest(key.span, s);
                } else {
                    d = d.help(format!("the parts of a behavior are {}", ACTION_KEYS.join(", ")));
                }
                self.err(d);
                // Skip the value too, if it is not itself a keyword.
                i += if matches!(items.get(i + 1), Some(SExpr::List(_))) { 2 } else { 1 };
                continue;
            }
            let mut level = 1u32;
            let mut key_span = key.span;
            if k == ":precondition-level" {
                match items.get(i + 1) {
                    Some(SExpr::Atom(n)) if n.kind == Tok::Number => {
                        key_span = key.span.to(n.span);
                        match self.text(n).parse::<u32>() {
                            Ok(v) if v >= 2 => level = v,
                            Ok(v) => {
                                self.err(
                                    Diagnostic::new(Code::BadLevel, key.span.to(n.span), format!("`:precondition-level {v}` is not allowed"))
                                        .label("levels given this way start at 2")
                                        .help("level 1 is the plain `:precondition`, the part the planner searches over"),
                                );
                                level = 2;
                            }
                            Err(_) => {
                                self.err(
                                    Diagnostic::new(Code::BadLevel, n.span, format!("`{}` is not a precondition level", self.text(n)))
                                        .label("expected a whole number >= 2")
                                        .help("level 1 is `:precondition`; write `:precondition-level 2 (...)` for conditions checked before execution"),
                                );
                                level = 2;
                            }
                        }
                        i += 1;
                    }
                    _ => {
                        self.err(
                            Diagnostic::new(Code::MissingPart, key.span, "`:precondition-level` needs a level number")
                                .label("level missing")
                                .help("write `:precondition-level 2 (formula)`"),
                        );
                        level = 2;
                    }
                }
            }
            let dup_key = if k == ":precondition-level" || k == ":precondition" { format!(":precondition level {level}") } else { k.clone() };
            if let Some((_, first)) = seen.iter().find(|(s, _)| *s == dup_key) {
                let first = *first;
                let what = if k == ":precondition-level" { format!(":precondition-level {level}") } else { k.clone() };
                self.duplicate_section(first, key_span, &what);
            }
            seen.push((dup_key, key_span));
            let Some(value) = items.get(i + 1) else {
                self.err(Diagnostic::new(Code::MissingPart, key_span, format!("`{k}` has no value")).label("value missing after this keyword").help(
                    match k.as_str() {
                        ":parameters" => "write `:parameters (?x - type ...)`",
                        ":body" => "write `:body (then (grasp ?x ?y) (move ?x))`",
                        _ => "write a formula in parentheses, e.g. `(and (p ?x))`",
                    },
                ));
                break;
            };
            if let SExpr::Atom(a) = value {
                if a.kind == Tok::Keyword {
                    self.err(
                        Diagnostic::new(Code::MissingPart, key_span, format!("`{k}` has no value"))
                            .label("value missing after this keyword")
                            .with_label(a.span, "the next keyword starts here"),
                    );
                    i += 1;
                    continue;
                }
            }
            match k.as_str() {
                ":parameters" => match value {
                    SExpr::List(l) => action.params = self.typed_list(&l.items, Tok::Variable, "a parameter variable like `?x`"),
                    other => {
                        let d = self.expected(other.span(), "a parameter list `(?x - type ...)`", other);
                        self.err(d);
                    }
                },
                ":precondition" | ":precondition-level" => {
                    let formula = self.formula(value);
                    action.preconditions.push(Precondition { level, keyword_span: key_span, formula });
                }
                ":effect" => {
                    // A second `:effect` (already reported) adds to the first.
                    let e = self.effect(value);
                    action.effect = Some(match action.effect.take() {
                        Some(first) => {
                            let span = first.span().to(e.span());
                            Effect::And(vec![first, e], span)
                        }
                        None => e,
                    });
                }
                ":body" => {
                    // A malformed body (already reported) still counts as given.
                    let body = self.body(value).unwrap_or(Body { steps: vec![], span: value.span() });
                    action.body.get_or_insert(body);
                }
                _ => unreachable!(),
            }
            i += 2;
        }
        Some(action)
    }

    fn derived(&mut self, head: Atom, list: &List) -> Option<Derived> {
        let Some(h) = list.items.get(1) else {
            self.err(
                Diagnostic::new(Code::MissingPart, head.span, "`:derived` needs a head and a formula")
                    .label("empty derived predicate")
                    .help("write `(:derived (p ?x) (formula))`"),
            );
            return None;
        };
        let (name, params, _) = self.skeleton(h, "the derived predicate, e.g. `(above ?x ?y)`")?;
        let formula = match list.items.get(2) {
            Some(f) => self.formula(f),
            None => {
                self.err(Diagnostic::new(Code::MissingPart, list.span, "`:derived` needs a formula after its head").label("formula missing"));
                Formula::Error(list.span)
            }
        };
        for extra in list.items.iter().skip(3) {
            let d = self.expected(extra.span(), "`)` after the derived predicate's formula", extra).help("combine several conditions with `(and ...)`");
            self.err(d);
        }
        Some(Derived { name, params, formula, span: list.span })
    }

    // ------------------------------------------------------------- formulas

    fn term(&mut self, e: &SExpr) -> Option<Term> {
        match e {
            SExpr::Atom(a) if a.kind == Tok::Variable => Some(Term::Var(self.name(a))),
            SExpr::Atom(a) if a.kind == Tok::Name => Some(Term::Const(self.name(a))),
            SExpr::List(_) => {
                let d = self.expected(e.span(), "a variable or object name", e).help("function terms (object fluents) are not supported as arguments");
                self.err(d);
                None
            }
            other => {
                let d = self.expected(other.span(), "a variable or object name", other);
                self.err(d);
                None
            }
        }
    }

    fn terms(&mut self, items: &[SExpr]) -> Vec<Term> {
        items.iter().filter_map(|e| self.term(e)).collect()
    }

    fn atomic(&mut self, l: &List, name: Atom) -> AtomicFormula {
        AtomicFormula { predicate: self.name(&name), args: self.terms(&l.items[1..]), span: l.span }
    }

    fn arity_error(&mut self, span: Span, what: &str, want: &str, help: &str) {
        self.err(Diagnostic::new(Code::Expected, span, format!("`{what}` takes {want}")).label("wrong number of parts").help(help.to_string()));
    }

    pub fn formula(&mut self, e: &SExpr) -> Formula {
        let l = match e {
            SExpr::List(l) => l,
            SExpr::Atom(a) => {
                let mut d = self.expected(a.span, "a formula in parentheses", e);
                if a.kind == Tok::Name {
                    let t = self.text(a);
                    d = d.help(format!("an atom is written `({t} ...)`")).suggest(a.span, format!("({t})"));
                }
                self.err(d);
                return Formula::Error(a.span);
            }
        };
        if l.items.is_empty() {
            // `()` is the empty conjunction: true.
            return Formula::And(vec![], l.span);
        }
        let Some((h, head)) = self.head(l) else {
            let d = self.expected(l.items[0].span(), "a predicate name or a connective like `and`", &l.items[0]);
            self.err(d);
            return Formula::Error(l.span);
        };
        let args = &l.items[1..];
        match h.as_str() {
            "and" | "or" => {
                let parts = args.iter().map(|x| self.formula(x)).collect();
                if h == "and" {
                    Formula::And(parts, l.span)
                } else {
                    Formula::Or(parts, l.span)
                }
            }
            "not" => {
                if args.len() != 1 {
                    self.arity_error(l.span, "not", "exactly one formula", "write `(not (p ?x))`");
                    return Formula::Error(l.span);
                }
                Formula::Not(Box::new(self.formula(&args[0])), l.span)
            }
            "imply" => {
                if args.len() != 2 {
                    self.arity_error(l.span, "imply", "two formulas", "write `(imply (condition) (consequence))`");
                    return Formula::Error(l.span);
                }
                Formula::Imply(Box::new(self.formula(&args[0])), Box::new(self.formula(&args[1])), l.span)
            }
            "exists" | "forall" => {
                if args.len() != 2 {
                    self.arity_error(l.span, &h, "a variable list and a formula", &format!("write `({h} (?x - type) (formula))`"));
                    return Formula::Error(l.span);
                }
                let vars = self.quantified_vars(&args[0]);
                let body = Box::new(self.formula(&args[1]));
                if h == "exists" {
                    Formula::Exists(vars, body, l.span)
                } else {
                    Formula::Forall(vars, body, l.span)
                }
            }
            "=" | "<" | "<=" | ">" | ">=" if head.kind == Tok::Operator => {
                if args.len() != 2 {
                    self.arity_error(l.span, &h, "two arguments", &format!("write `({h} a b)`"));
                    return Formula::Error(l.span);
                }
                let is_term = |x: &SExpr| matches!(x, SExpr::Atom(a) if matches!(a.kind, Tok::Variable | Tok::Name));
                if h == "=" && is_term(&args[0]) && is_term(&args[1]) {
                    match (self.term(&args[0]), self.term(&args[1])) {
                        (Some(a), Some(b)) => return Formula::Equal(a, b, l.span),
                        _ => return Formula::Error(l.span),
                    }
                }
                let op = match h.as_str() {
                    "=" => CompareOp::Eq,
                    "<" => CompareOp::Lt,
                    "<=" => CompareOp::Le,
                    ">" => CompareOp::Gt,
                    _ => CompareOp::Ge,
                };
                Formula::Compare(op, self.num_expr(&args[0]), self.num_expr(&args[1]), l.span)
            }
            "when" => {
                self.err(
                    Diagnostic::new(Code::Expected, head.span, "`when` is an effect, not a condition")
                        .label("not allowed in a formula")
                        .help("conditional effects go in `:effect`; in a condition, use `(imply a b)`"),
                );
                Formula::Error(l.span)
            }
            _ if head.kind == Tok::Name => Formula::Atom(self.atomic(l, head)),
            _ => {
                let d = self.expected(head.span, "a predicate name or a connective like `and`", &l.items[0]);
                self.err(d);
                Formula::Error(l.span)
            }
        }
    }

    fn quantified_vars(&mut self, e: &SExpr) -> Vec<Typed> {
        match e {
            SExpr::List(l) => self.typed_list(&l.items, Tok::Variable, "a variable like `?x`"),
            other => {
                let d = self.expected(other.span(), "a variable list `(?x - type)`", other);
                self.err(d);
                vec![]
            }
        }
    }

    fn num_expr(&mut self, e: &SExpr) -> NumExpr {
        match e {
            SExpr::Atom(a) if a.kind == Tok::Number => match self.text(a).parse::<f64>() {
                Ok(v) => NumExpr::Number(v, a.span),
                Err(_) => {
                    self.err(Diagnostic::new(Code::InvalidNumber, a.span, "malformed number").label("not a number"));
                    NumExpr::Error(a.span)
                }
            },
            SExpr::List(l) => {
                let Some((h, head)) = self.head(l) else {
                    let d = self.expected(l.span, "a numeric expression", e);
                    self.err(d);
                    return NumExpr::Error(l.span);
                };
                let args = &l.items[1..];
                let op = match (h.as_str(), head.kind) {
                    ("+", Tok::Operator) => Some(ArithOp::Add),
                    ("-", Tok::Dash) => Some(ArithOp::Sub),
                    ("*", Tok::Operator) => Some(ArithOp::Mul),
                    ("/", Tok::Operator) => Some(ArithOp::Div),
                    _ => None,
                };
                match op {
                    Some(ArithOp::Sub) if args.len() == 1 => NumExpr::Neg(Box::new(self.num_expr(&args[0])), l.span),
                    Some(op) if args.len() == 2 => NumExpr::Binary(op, Box::new(self.num_expr(&args[0])), Box::new(self.num_expr(&args[1])), l.span),
                    Some(_) => {
                        self.arity_error(l.span, &h, "two arguments", &format!("write `({h} a b)`"));
                        NumExpr::Error(l.span)
                    }
                    None if head.kind == Tok::Name => NumExpr::Fluent(FluentTerm { function: self.name(&head), args: self.terms(args), span: l.span }),
                    None => {
                        let d = self.expected(head.span, "a function name or `+ - * /`", &l.items[0]);
                        self.err(d);
                        NumExpr::Error(l.span)
                    }
                }
            }
            other => {
                let mut d = self.expected(other.span(), "a number or a function term like `(total-cost)`", other);
                if let SExpr::Atom(a) = other {
                    if a.kind == Tok::Name {
                        let t = self.text(a);
                        d = d.help(format!("functions are applied in parentheses: `({t})`")).suggest(a.span, format!("({t})"));
                    }
                }
                self.err(d);
                NumExpr::Error(other.span())
            }
        }
    }

    fn fluent(&mut self, e: &SExpr) -> Option<FluentTerm> {
        match self.num_expr(e) {
            NumExpr::Fluent(f) => Some(f),
            NumExpr::Error(_) => None,
            other => {
                self.err(
                    Diagnostic::new(Code::NumericMisuse, other.span(), "expected a function term like `(total-cost)`")
                        .label("only a function can be assigned to"),
                );
                None
            }
        }
    }

    pub fn effect(&mut self, e: &SExpr) -> Effect {
        let l = match e {
            SExpr::List(l) => l,
            SExpr::Atom(a) => {
                let d = self.expected(a.span, "an effect in parentheses", e);
                self.err(d);
                return Effect::Error(a.span);
            }
        };
        if l.items.is_empty() {
            return Effect::And(vec![], l.span);
        }
        let Some((h, head)) = self.head(l) else {
            let d = self.expected(l.items[0].span(), "a predicate name or `and`/`not`/`forall`/`when`", &l.items[0]);
            self.err(d);
            return Effect::Error(l.span);
        };
        let args = &l.items[1..];
        match h.as_str() {
            "and" => Effect::And(args.iter().map(|x| self.effect(x)).collect(), l.span),
            "not" => {
                if args.len() != 1 {
                    self.arity_error(l.span, "not", "exactly one atom", "write `(not (p ?x))`");
                    return Effect::Error(l.span);
                }
                match &args[0] {
                    SExpr::List(inner) => match self.head(inner) {
                        Some((ih, ia)) if ia.kind == Tok::Name && !matches!(ih.as_str(), "and" | "or" | "not" | "forall" | "when" | "exists" | "imply") => {
                            Effect::Delete(self.atomic(inner, ia), l.span)
                        }
                        _ => {
                            self.err(
                                Diagnostic::new(Code::Expected, inner.span, "an effect can only negate a single atom")
                                    .label("expected an atom like `(p ?x)`")
                                    .help("write each deleted atom as its own `(not (p ...))`"),
                            );
                            Effect::Error(l.span)
                        }
                    },
                    other => {
                        let d = self.expected(other.span(), "an atom in parentheses", other);
                        self.err(d);
                        Effect::Error(l.span)
                    }
                }
            }
            "forall" => {
                if args.len() != 2 {
                    self.arity_error(l.span, "forall", "a variable list and an effect", "write `(forall (?x - type) (effect))`");
                    return Effect::Error(l.span);
                }
                let vars = self.quantified_vars(&args[0]);
                Effect::Forall(vars, Box::new(self.effect(&args[1])), l.span)
            }
            "when" => {
                if args.len() != 2 {
                    self.arity_error(l.span, "when", "a condition and an effect", "write `(when (condition) (effect))`");
                    return Effect::Error(l.span);
                }
                let cond = self.formula(&args[0]);
                Effect::When(cond, Box::new(self.effect(&args[1])), l.span)
            }
            "increase" | "decrease" | "assign" | "scale-up" | "scale-down" => {
                let op = match h.as_str() {
                    "increase" => AssignOp::Increase,
                    "decrease" => AssignOp::Decrease,
                    "assign" => AssignOp::Assign,
                    "scale-up" => AssignOp::ScaleUp,
                    _ => AssignOp::ScaleDown,
                };
                if args.len() != 2 {
                    self.arity_error(l.span, &h, "a function term and a value", &format!("write `({h} (total-cost) 1)`"));
                    return Effect::Error(l.span);
                }
                let Some(fluent) = self.fluent(&args[0]) else { return Effect::Error(l.span) };
                let value = self.num_expr(&args[1]);
                Effect::Numeric { op, fluent, value, span: l.span }
            }
            "or" | "exists" | "imply" => {
                self.err(
                    Diagnostic::new(Code::Expected, head.span, format!("`{h}` cannot appear in an effect"))
                        .label("not an effect")
                        .help("effects are deterministic: use `and`, `not`, `forall` and `when`"),
                );
                Effect::Error(l.span)
            }
            _ if head.kind == Tok::Name => Effect::Add(self.atomic(l, head)),
            _ => {
                let d = self.expected(head.span, "a predicate name or `and`/`not`/`forall`/`when`", &l.items[0]);
                self.err(d);
                Effect::Error(l.span)
            }
        }
    }

    pub fn body(&mut self, e: &SExpr) -> Option<Body> {
        let SExpr::List(l) = e else {
            let d = self.expected(e.span(), "a primitive sequence `(then (grasp ?x ?y) ...)`", e);
            self.err(d);
            return None;
        };
        let steps_src: &[SExpr] = match self.head(l) {
            Some((h, _)) if h == "then" => &l.items[1..],
            // A single primitive is a sequence of one.
            Some((_, a)) if a.kind == Tok::Name => std::slice::from_ref(e),
            _ => {
                let d = self.expected(l.span, "a primitive sequence `(then (grasp ?x ?y) ...)`", e);
                self.err(d);
                return None;
            }
        };
        if steps_src.is_empty() {
            self.err(
                Diagnostic::new(Code::MissingPart, l.span, "the body has no primitives")
                    .label("empty `then`")
                    .help("list the contact primitives, e.g. `(then (grasp ?x ?y) (move ?x))`"),
            );
            return None;
        }
        let mut steps = Vec::new();
        for s in steps_src {
            match s {
                SExpr::List(sl) => match sl.items.first() {
                    Some(SExpr::Atom(a)) if a.kind == Tok::Name => {
                        steps.push(Step { name: self.name(a), args: self.terms(&sl.items[1..]), span: sl.span });
                    }
                    _ => {
                        let d = self.expected(sl.span, "a contact primitive like `(grasp ?x ?y)`", s);
                        self.err(d);
                    }
                },
                SExpr::Atom(a) => {
                    let mut d = self.expected(a.span, "a contact primitive in parentheses", s);
                    if a.kind == Tok::Name {
                        let t = self.text(a);
                        d = d.help(format!("write `({t})`")).suggest(a.span, format!("({t})"));
                    }
                    self.err(d);
                }
            }
        }
        Some(Body { steps, span: l.span })
    }

    // -------------------------------------------------------------- problem

    fn problem(&mut self, name: Name, span: Span, items: &[&SExpr]) -> Problem {
        let mut p = Problem { name, domain: None, span, requirements: vec![], objects: vec![], init: vec![], goal: None, metric: None };
        let mut seen: Vec<(String, Span)> = Vec::new();
        for item in items {
            let Some((h, head, list)) = self.section(item, PROBLEM_SECTIONS) else { continue };
            if let Some((_, first)) = seen.iter().find(|(s, _)| *s == h) {
                let first = *first;
                self.duplicate_section(first, head.span, &h);
            }
            seen.push((h.clone(), head.span));
            let rest = &list.items[1..];
            match h.as_str() {
                ":domain" => match rest {
                    [SExpr::Atom(a)] if a.kind == Tok::Name => p.domain = Some(self.name(a)),
                    _ => {
                        self.err(Diagnostic::new(Code::Expected, list.span, "expected `(:domain NAME)`").label("one domain name expected"));
                    }
                },
                ":requirements" => p.requirements.extend(self.requirements(rest)),
                ":objects" => p.objects.extend(self.typed_list(rest, Tok::Name, "an object name")),
                ":init" => {
                    for x in rest {
                        if let Some(item) = self.init_item(x) {
                            p.init.push(item);
                        }
                    }
                }
                ":goal" => {
                    if rest.len() != 1 {
                        self.err(
                            Diagnostic::new(Code::Expected, list.span, "`:goal` takes exactly one formula")
                                .label(if rest.is_empty() { "goal missing" } else { "more than one formula" })
                                .help("combine several goals with `(and ...)`"),
                        );
                    }
                    if let Some(g) = rest.first() {
                        p.goal = Some(self.formula(g));
                    }
                }
                ":metric" => {
                    let dir = rest.first().and_then(|x| x.as_atom()).map(|a| self.text(a).to_ascii_lowercase());
                    match (dir.as_deref(), rest.get(1)) {
                        (Some(d @ ("minimize" | "maximize")), Some(expr)) => {
                            let expr = self.num_expr(expr);
                            p.metric = Some(Metric { maximize: d == "maximize", expr, span: list.span });
                        }
                        _ => {
                            self.err(
                                Diagnostic::new(Code::Expected, list.span, "expected `(:metric minimize EXPR)` or `(:metric maximize EXPR)`")
                                    .label("malformed metric")
                                    .help("e.g. `(:metric minimize (total-cost))`"),
                            );
                        }
                    }
                }
                _ => unreachable!(),
            }
        }
        p
    }

    fn init_item(&mut self, e: &SExpr) -> Option<InitItem> {
        let SExpr::List(l) = e else {
            let mut d = self.expected(e.span(), "a fact like `(on a b)`", e);
            if let SExpr::Atom(a) = e {
                if a.kind == Tok::Name {
                    let t = self.text(a);
                    d = d.help(format!("facts are parenthesized: `({t})`")).suggest(a.span, format!("({t})"));
                }
            }
            self.err(d);
            return None;
        };
        let Some((h, head)) = self.head(l) else {
            let d = self.expected(l.span, "a fact like `(on a b)`", e);
            self.err(d);
            return None;
        };
        match h.as_str() {
            "=" if head.kind == Tok::Operator => {
                if l.items.len() != 3 {
                    self.arity_error(l.span, "=", "a function term and a value", "write `(= (road-length a b) 5)`");
                    return None;
                }
                let f = self.fluent(&l.items[1])?;
                let v = self.num_expr(&l.items[2]);
                Some(InitItem::Assign(f, v, l.span))
            }
            "not" => match l.items.get(1) {
                Some(SExpr::List(inner)) if l.items.len() == 2 => match self.head(inner) {
                    Some((_, a)) if a.kind == Tok::Name => Some(InitItem::Not(self.atomic(inner, a), l.span)),
                    _ => {
                        let d = self.expected(inner.span, "a fact like `(on a b)`", &l.items[1]);
                        self.err(d);
                        None
                    }
                },
                _ => {
                    self.arity_error(l.span, "not", "exactly one fact", "write `(not (p a))`");
                    None
                }
            },
            "at" if l.items.len() == 3 && matches!(l.items[1], SExpr::Atom(a) if a.kind == Tok::Number) => {
                self.err(
                    Diagnostic::new(Code::Unsupported, l.span, "timed initial literals are not supported")
                        .label("`(at TIME fact)`")
                        .help("bladec plans classically; drop the time or list the fact directly"),
                );
                None
            }
            "and" | "or" | "forall" | "exists" | "when" | "imply" => {
                self.err(
                    Diagnostic::new(Code::Expected, head.span, format!("`{h}` cannot appear in `:init`"))
                        .label("not a fact")
                        .help("the initial state is a list of ground facts"),
                );
                None
            }
            _ if head.kind == Tok::Name => Some(InitItem::Atom(self.atomic(l, head))),
            _ => {
                let d = self.expected(head.span, "a predicate name", &l.items[0]);
                self.err(d);
                None
            }
        }
    }

    // ----------------------------------------------------------- primitives

    fn primitives(&mut self, name: Name, span: Span, items: &[&SExpr]) -> PrimitiveLib {
        let mut lib = PrimitiveLib { name, span, states: vec![], primitives: vec![], shapes: vec![] };
        for item in items {
            let Some((h, head, list)) = self.section(item, &[":gripper-states", ":primitive", ":shape"]) else { continue };
            let rest = &list.items[1..];
            match h.as_str() {
                ":gripper-states" => lib.states.extend(self.names(rest, "a gripper state name")),
                ":primitive" => {
                    let Some(SExpr::Atom(n)) = rest.first() else {
                        self.err(Diagnostic::new(Code::MissingPart, head.span, "`:primitive` needs a name").label("name missing"));
                        continue;
                    };
                    let mut p =
                        PrimitiveDecl { name: self.name(n), params: vec![], from: vec![], to: None, doc: self.doc_before(list.span.start), span: list.span };
                    let mut i = 1;
                    while i + 1 < rest.len() {
                        let key = rest[i].as_atom().map(|a| self.text(a).to_ascii_lowercase());
                        let value = &rest[i + 1];
                        match (key.as_deref(), value) {
                            (Some(":parameters"), SExpr::List(l)) => p.params = self.names(&l.items, "a parameter variable"),
                            (Some(":from"), SExpr::List(l)) => p.from = self.names(&l.items, "a gripper state"),
                            (Some(":from"), SExpr::Atom(a)) => p.from = vec![self.name(a)],
                            (Some(":to"), SExpr::Atom(a)) => p.to = Some(self.name(a)),
                            _ => {
                                let d = self.expected(rest[i].span(), "`:parameters`, `:from` or `:to`", &rest[i]);
                                self.err(d);
                            }
                        }
                        i += 2;
                    }
                    if i < rest.len() {
                        let d = self.expected(rest[i].span(), "a value after the keyword", &rest[i]);
                        self.err(d);
                    }
                    lib.primitives.push(p);
                }
                ":shape" => {
                    let (Some(SExpr::Atom(n)), Some(b)) = (rest.first(), rest.get(1)) else {
                        self.err(Diagnostic::new(Code::MissingPart, head.span, "`:shape` needs a name and a body").label("write `(:shape A (then ...))`"));
                        continue;
                    };
                    if let Some(body) = self.body(b) {
                        lib.shapes.push(ShapeDecl { name: self.name(n), body, doc: self.doc_before(list.span.start), span: list.span });
                    }
                }
                _ => unreachable!(),
            }
        }
        lib
    }

    fn names(&mut self, items: &[SExpr], what: &str) -> Vec<Name> {
        let mut out = Vec::new();
        for e in items {
            match e {
                SExpr::Atom(a) if matches!(a.kind, Tok::Name | Tok::Variable) => out.push(self.name(a)),
                other => {
                    let d = self.expected(other.span(), what, other);
                    self.err(d);
                }
            }
        }
        out
    }
}
