//! The primitive library: lowering `(define (primitives ...))` documents to
//! the IR, and the built-in stdlib (`stdlib/contact.bpddl`), embedded in the
//! binary so that bladec needs no files at run time.

use crate::intern::Interner;
use crate::ir::{PrimId, PrimitiveDef, PrimitiveLib, ShapeDef, StateId};
use bladec_grammar::ast::{self, Document, Term};
use bladec_grammar::{parse, Code, Diagnostic, FileId};
use std::sync::OnceLock;

/// The file id the built-in stdlib's spans refer to.
pub const STDLIB_FILE: FileId = FileId(0);
pub const STDLIB_PATH: &str = "<stdlib>/contact.bpddl";
pub const STDLIB_TEXT: &str = include_str!("../../stdlib/contact.bpddl");

/// The parsed built-in library (parsed once per process).
pub fn builtin_ast() -> &'static ast::PrimitiveLib {
    static LIB: OnceLock<ast::PrimitiveLib> = OnceLock::new();
    LIB.get_or_init(|| {
        let parsed = parse(STDLIB_FILE, STDLIB_TEXT);
        parsed
            .documents
            .into_iter()
            .find_map(|d| match d {
                Document::Primitives(p) => Some(p),
                _ => None,
            })
            .unwrap_or_else(|| ast::PrimitiveLib {
                name: ast::Name { text: "contact".into(), span: Default::default() },
                span: Default::default(),
                states: vec![],
                primitives: vec![],
                shapes: vec![],
            })
    })
}

/// Lowers a primitive library, interning its names into `symbols`.
pub fn lower(lib: &ast::PrimitiveLib, symbols: &mut Interner, diags: &mut Vec<Diagnostic>) -> PrimitiveLib {
    let states: Vec<_> = lib.states.iter().map(|s| symbols.intern(&s.text)).collect();
    let state = |n: &ast::Name, symbols: &mut Interner, diags: &mut Vec<Diagnostic>| -> Option<StateId> {
        let sym = symbols.intern(&n.text);
        let found = states.iter().position(|&s| s == sym).map(|i| StateId(i as u32));
        if found.is_none() {
            diags.push(Diagnostic::new(Code::MissingPart, n.span, format!("unknown gripper state `{}`", n.text)).label("not listed in `:gripper-states`"));
        }
        found
    };
    let mut primitives: Vec<PrimitiveDef> = Vec::new();
    for p in &lib.primitives {
        let name = symbols.intern(&p.name.text);
        if let Some(prev) = primitives.iter().find(|q| q.name == name) {
            diags.push(
                Diagnostic::new(Code::Duplicate, p.name.span, format!("primitive `{}` is declared twice", p.name.text))
                    .with_label(prev.span, "first declared here"),
            );
            continue;
        }
        let from: Vec<StateId> = p.from.iter().filter_map(|n| state(n, symbols, diags)).collect();
        let to = match &p.to {
            Some(n) => state(n, symbols, diags),
            None => {
                diags.push(
                    Diagnostic::new(Code::MissingPart, p.name.span, format!("primitive `{}` has no `:to` state", p.name.text))
                        .label("gripper state after the primitive is missing"),
                );
                None
            }
        };
        let (Some(to), false) = (to, from.is_empty()) else {
            if p.from.is_empty() {
                diags.push(
                    Diagnostic::new(Code::MissingPart, p.name.span, format!("primitive `{}` has no `:from` states", p.name.text))
                        .label("gripper states before the primitive are missing"),
                );
            }
            continue;
        };
        primitives.push(PrimitiveDef { name, params: p.params.iter().map(|n| symbols.intern(&n.text)).collect(), from, to, doc: p.doc.clone(), span: p.span });
    }
    let mut shapes = Vec::new();
    'shapes: for s in &lib.shapes {
        let mut var_names = Vec::new();
        let mut steps = Vec::new();
        for step in &s.body.steps {
            let sym = symbols.intern(&step.name.text);
            let Some(pid) = primitives.iter().position(|p| p.name == sym) else {
                diags.push(Diagnostic::new(
                    Code::UnknownPrimitive,
                    step.name.span,
                    format!("shape `{}` uses unknown primitive `{}`", s.name.text, step.name.text),
                ));
                continue 'shapes;
            };
            let mut vars = Vec::new();
            for a in &step.args {
                let Term::Var(v) = a else {
                    diags.push(Diagnostic::new(Code::Expected, a.span(), "shape arguments must be variables").label("expected `?x`"));
                    continue 'shapes;
                };
                let vs = symbols.intern(&v.text);
                let idx = var_names.iter().position(|&x| x == vs).unwrap_or_else(|| {
                    var_names.push(vs);
                    var_names.len() - 1
                });
                vars.push(idx as u32);
            }
            steps.push((PrimId(pid as u32), vars));
        }
        shapes.push(ShapeDef { name: s.name.text.to_string(), steps, var_names, doc: s.doc.clone(), span: s.span });
    }
    PrimitiveLib { name: symbols.intern(&lib.name.text), states, primitives, shapes }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_stdlib_is_clean_and_complete() {
        let parsed = parse(STDLIB_FILE, STDLIB_TEXT);
        assert!(parsed.diagnostics.is_empty(), "{:?}", parsed.diagnostics);
        let mut symbols = Interner::default();
        let mut diags = Vec::new();
        let lib = lower(builtin_ast(), &mut symbols, &mut diags);
        assert!(diags.is_empty(), "{diags:?}");
        let names: Vec<&str> = lib.primitives.iter().map(|p| symbols.resolve(p.name)).collect();
        assert_eq!(names, ["grasp", "place", "move", "push", "move-to", "open", "close"]);
        let shapes: Vec<&str> = lib.shapes.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(shapes, ["A", "B", "C", "D"]);
        assert!(lib.primitives.iter().all(|p| p.doc.is_some()));
    }
}
