//! Document symbols: the outline of a domain (types, constants, predicates,
//! functions, behaviors, derived rules) or problem (objects, init, goal).

use crate::world::{Idx, World};
use bladec_grammar::ast::{Document, PredicateKind};
use bladec_grammar::Span;
use lsp_types::{DocumentSymbol, SymbolKind};

struct Doc<'a> {
    world: &'a World,
    i: Idx,
}

impl Doc<'_> {
    #[allow(deprecated)] // `deprecated` is a required field of the struct
    fn sym(&self, name: &str, detail: Option<String>, kind: SymbolKind, span: Span, name_span: Span, children: Vec<DocumentSymbol>) -> DocumentSymbol {
        let (text, lines) = (self.world.text(self.i), self.world.lines(self.i));
        let range = lines.range(text, span.start, span.end);
        let mut selection_range = lines.range(text, name_span.start, name_span.end);
        if selection_range.start < range.start || selection_range.end > range.end {
            selection_range = range;
        }
        DocumentSymbol {
            name: if name.is_empty() { "?".to_string() } else { name.to_string() },
            detail,
            kind,
            tags: None,
            deprecated: None,
            range,
            selection_range,
            children: (!children.is_empty()).then_some(children),
        }
    }
}

pub fn outline(world: &World, i: Idx) -> Vec<DocumentSymbol> {
    let parsed = world.documents(i);
    let doc = Doc { world, i };
    let mut out = Vec::new();
    for item in &parsed.documents {
        match item {
            Document::Domain(d) => {
                let mut kids = Vec::new();
                for t in &d.types {
                    kids.push(doc.sym(&t.name.text, t.ty.names.first().map(|n| format!("- {}", n.text)), SymbolKind::CLASS, t.name.span, t.name.span, vec![]));
                }
                for c in &d.constants {
                    kids.push(doc.sym(&c.name.text, Some("constant".into()), SymbolKind::CONSTANT, c.name.span, c.name.span, vec![]));
                }
                for p in &d.predicates {
                    let kind = match p.kind {
                        PredicateKind::Ordinary => "predicate",
                        PredicateKind::Geometric => "geometric predicate",
                        PredicateKind::Visibility => "visibility predicate",
                    };
                    kids.push(doc.sym(&p.name.text, Some(kind.into()), SymbolKind::FUNCTION, p.span, p.name.span, vec![]));
                }
                for f in &d.functions {
                    kids.push(doc.sym(&f.name.text, Some("function".into()), SymbolKind::FIELD, f.span, f.name.span, vec![]));
                }
                for a in &d.actions {
                    let levels: Vec<String> = a.preconditions.iter().map(|p| p.level.to_string()).collect();
                    let detail = format!("{} parameter{}, levels {}", a.params.len(), if a.params.len() == 1 { "" } else { "s" }, levels.join(","));
                    kids.push(doc.sym(&a.name.text, Some(detail), SymbolKind::METHOD, a.span, a.name.span, vec![]));
                }
                for r in &d.derived {
                    kids.push(doc.sym(&r.name.text, Some("derived".into()), SymbolKind::FUNCTION, r.span, r.name.span, vec![]));
                }
                out.push(doc.sym(&d.name.text, Some("domain".into()), SymbolKind::MODULE, d.span, d.name.span, kids));
            }
            Document::Problem(p) => {
                let mut kids = Vec::new();
                for o in &p.objects {
                    kids.push(doc.sym(&o.name.text, o.ty.names.first().map(|n| n.text.to_string()), SymbolKind::OBJECT, o.name.span, o.name.span, vec![]));
                }
                if let Some(g) = &p.goal {
                    kids.push(doc.sym("goal", None, SymbolKind::EVENT, g.span(), g.span(), vec![]));
                }
                out.push(doc.sym(&p.name.text, Some("problem".into()), SymbolKind::MODULE, p.span, p.name.span, kids));
            }
            Document::Primitives(_) => {}
        }
    }
    out
}

/// At least how many bytes `symbols` take as JSON (names and details plus
/// the keys and two ranges of each symbol, with seven-digit columns), to
/// size the answer's buffer: too small a guess costs a copy of the whole
/// answer, too large one only address space that is never touched.
pub fn json_size_hint(symbols: &[DocumentSymbol]) -> usize {
    symbols.iter().map(|s| 256 + s.name.len() + s.detail.as_ref().map_or(0, String::len) + s.children.as_deref().map_or(0, json_size_hint)).sum()
}
