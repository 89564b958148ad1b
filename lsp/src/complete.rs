//! Completion in context. The context is read off the tokens before the
//! cursor (which lists are open, their heads, the last `:keyword` in each),
//! so it works in half-typed text where the AST is incomplete.

use crate::symbols::Key;
use crate::world::{first_domain, Idx, World};
use bladec_compiler::stdlib::builtin_ast;
use bladec_compiler::KNOWN_REQUIREMENTS;
use bladec_grammar::ast::Document;
use bladec_grammar::lexer::{lex, Tok};
use bladec_grammar::{FileId, ACTION_KEYS, DOMAIN_SECTIONS, PROBLEM_SECTIONS};
use lsp_types::{CompletionItem, CompletionItemKind, CompletionTextEdit, InsertTextFormat, Range, TextEdit};

const CONDITION_HEADS: &[&str] = &["and", "or", "not", "imply", "exists", "forall", "="];
const EFFECT_HEADS: &[&str] = &["and", "not", "forall", "when", "increase", "decrease", "assign"];

#[derive(Default, Clone)]
struct Frame {
    /// The list's first element, lowercased.
    head: Option<String>,
    /// The last `:keyword` among its elements.
    last_kw: Option<String>,
    /// The section this list is inside (`:precondition`, `:init`, `define`, ...).
    ctx: Option<String>,
    /// The element before the cursor is `-` (a type follows).
    dash: bool,
}

/// Where the cursor is, syntactically.
#[derive(Debug, PartialEq, Eq)]
pub enum Context {
    /// The first element of a list inside the given section.
    Head { ctx: Option<String> },
    /// A later element of a list with the given head.
    Arg { head: Option<String>, ctx: Option<String>, dash: bool, keyword: bool },
}

/// The context at `offset` and the byte where the word being typed starts.
pub fn context(text: &str, offset: usize) -> (Context, usize) {
    let offset = offset.min(text.len());
    let lexed = lex(FileId(0), text);
    let mut stack: Vec<Frame> = vec![Frame::default()];
    let mut prefix_start = offset;
    let mut prefix_is_kw = false;
    for t in &lexed.tokens {
        let (s, e) = (t.start as usize, t.end as usize);
        if s >= offset {
            break;
        }
        let word = matches!(t.kind, Tok::Name | Tok::Keyword | Tok::Variable);
        if word && e >= offset {
            // The word being typed: not an element yet.
            prefix_start = s;
            prefix_is_kw = t.kind == Tok::Keyword;
            break;
        }
        let top = stack.len() - 1;
        match t.kind {
            Tok::LParen => {
                let p = &stack[top];
                let ctx = p.last_kw.clone().or_else(|| p.head.clone().filter(|h| h.starts_with(':') || h == "define")).or_else(|| p.ctx.clone());
                stack[top].dash = false;
                stack.push(Frame { ctx, ..Frame::default() });
            }
            Tok::RParen => {
                if stack.len() > 1 {
                    stack.pop();
                }
                let top = stack.len() - 1;
                let f = &mut stack[top];
                if f.head.is_none() {
                    f.head = Some("(".to_string());
                }
                f.dash = false;
            }
            _ => {
                let f = &mut stack[top];
                let txt = text[s..e].to_ascii_lowercase();
                if f.head.is_none() {
                    f.head = Some(txt.clone());
                } else if t.kind == Tok::Keyword {
                    f.last_kw = Some(txt.clone());
                }
                f.dash = t.kind == Tok::Dash;
            }
        }
    }
    if prefix_start == offset && offset > 0 && matches!(text.as_bytes()[offset - 1], b':' | b'?') {
        // A lone `:` or `?` is no token yet, but it starts the word.
        prefix_start = offset - 1;
        prefix_is_kw = text.as_bytes()[offset - 1] == b':';
    }
    let f = stack.pop().unwrap_or_default();
    if stack.is_empty() {
        return (Context::Arg { head: None, ctx: None, dash: false, keyword: prefix_is_kw }, prefix_start);
    }
    let ctx = match f.head {
        None => Context::Head { ctx: f.ctx },
        Some(head) => {
            let ctx = f.last_kw.clone().or(f.ctx.clone());
            Context::Arg { head: Some(head), ctx, dash: f.dash, keyword: prefix_is_kw }
        }
    };
    (ctx, prefix_start)
}

struct Out {
    items: Vec<CompletionItem>,
    range: Range,
    snippets: bool,
}

impl Out {
    fn add(&mut self, label: &str, kind: CompletionItemKind, detail: Option<String>, snippet: Option<String>) {
        if self.items.iter().any(|i| i.label.eq_ignore_ascii_case(label)) {
            return;
        }
        let (text, format) = match snippet.filter(|_| self.snippets) {
            Some(s) => (s, InsertTextFormat::SNIPPET),
            None => (label.to_string(), InsertTextFormat::PLAIN_TEXT),
        };
        self.items.push(CompletionItem {
            label: label.to_string(),
            kind: Some(kind),
            detail,
            insert_text_format: Some(format),
            text_edit: Some(CompletionTextEdit::Edit(TextEdit { range: self.range, new_text: text })),
            ..CompletionItem::default()
        });
    }

    fn keywords(&mut self, words: &[&str]) {
        for w in words {
            self.add(w, CompletionItemKind::KEYWORD, None, None);
        }
    }
}

fn is_formula_ctx(ctx: &str) -> bool {
    ctx.starts_with(":precondition") || ctx == ":goal" || ctx == ":effect" || ctx == ":init" || ctx == ":derived"
}

pub fn complete(world: &World, i: Idx, offset: u32, snippets: bool) -> Vec<CompletionItem> {
    let text = world.text(i);
    let (cx, start) = context(text, offset as usize);
    let lines = world.lines(i);
    let mut out = Out { items: Vec::new(), range: lines.range(text, start as u32, offset), snippets };
    let domain = world.domain_ast(i);
    let d = domain.as_ref().and_then(|(_, p)| first_domain(p));
    let own = world.documents(i);
    let in_problem = own.documents.iter().any(|doc| matches!(doc, Document::Problem(p) if p.span.start as usize <= start && start <= p.span.end as usize));
    let predicates = |out: &mut Out, typed_placeholders: bool| {
        for p in d.map(|d| d.predicates.as_slice()).unwrap_or_default() {
            let params: Vec<String> = p
                .params
                .iter()
                .map(|t| if typed_placeholders { t.ty.names.first().map_or("object".to_string(), |n| n.text.to_string()) } else { t.name.text.to_string() })
                .collect();
            let sig = format!("({}{}{})", p.name.text, if p.params.is_empty() { "" } else { " " }, params.join(" "));
            let snippet = params.iter().enumerate().fold(p.name.text.to_string(), |s, (k, a)| format!("{s} ${{{}:{}}}", k + 1, a.replace('$', "")));
            out.add(&p.name.text, CompletionItemKind::FUNCTION, Some(sig), Some(snippet));
        }
    };
    match cx {
        Context::Head { ctx } => match ctx.as_deref() {
            Some("define") => {
                if own.documents.is_empty() {
                    out.keywords(&["domain", "problem"]);
                }
                out.keywords(if in_problem { PROBLEM_SECTIONS } else { DOMAIN_SECTIONS });
            }
            Some(":body") => {
                out.add("then", CompletionItemKind::KEYWORD, Some("a sequence of primitives".to_string()), None);
                for p in &builtin_ast().primitives {
                    let params: Vec<&str> = p.params.iter().map(|n| n.text.as_str()).collect();
                    let snippet = params.iter().enumerate().fold(p.name.text.to_string(), |s, (k, a)| format!("{s} ${{{}:{a}}}", k + 1));
                    out.add(&p.name.text, CompletionItemKind::OPERATOR, Some(format!("({} {})", p.name.text, params.join(" "))), Some(snippet));
                }
            }
            Some(c) if is_formula_ctx(c) => {
                predicates(&mut out, c == ":init" || c == ":goal");
                out.keywords(match c {
                    ":effect" => EFFECT_HEADS,
                    ":init" => &["not", "="],
                    _ => CONDITION_HEADS,
                });
            }
            _ => {}
        },
        Context::Arg { head, ctx, dash, keyword } => {
            let head = head.unwrap_or_default();
            if keyword {
                match head.as_str() {
                    ":action" | ":behavior" | ":mechanism" => out.keywords(ACTION_KEYS),
                    ":requirements" => out.keywords(KNOWN_REQUIREMENTS),
                    _ => {}
                }
            } else if dash || head == "either" {
                out.add("object", CompletionItemKind::CLASS, Some("the root type".to_string()), None);
                for t in d.map(|d| d.types.as_slice()).unwrap_or_default() {
                    out.add(&t.name.text, CompletionItemKind::CLASS, None, None);
                }
            } else if head == ":domain" {
                for f in 0..world.files.len() {
                    if world.lookup(&world.files[f].uri).is_none() {
                        continue;
                    }
                    if let Some(dom) = first_domain(&world.documents(f)) {
                        out.add(&dom.name.text, CompletionItemKind::MODULE, Some(world.files[f].uri.to_string()), None);
                    }
                }
            } else if head.starts_with(':') || head == "(" || head == "define" {
                // A section's own elements (declarations), or a list head: nothing to offer.
            } else if ctx.as_deref().is_some_and(|c| is_formula_ctx(c) || c == ":body") {
                if in_problem {
                    for doc in &own.documents {
                        if let Document::Problem(p) = doc {
                            for o in &p.objects {
                                out.add(&o.name.text, CompletionItemKind::CONSTANT, o.ty.names.first().map(|n| n.text.to_string()), None);
                            }
                        }
                    }
                } else {
                    // Variables bound before the cursor inside the same behavior.
                    let action = d.and_then(|d| d.actions.iter().find(|a| a.span.start <= offset && offset <= a.span.end));
                    if let Some(a) = action {
                        let syms = world.symbols(i);
                        for o in syms
                            .occurrences
                            .iter()
                            .filter(|o| o.def && matches!(o.key, Key::Variable(_)) && o.span.start >= a.span.start && o.span.end <= offset)
                        {
                            if let Some(name) = world.source_of(o.span) {
                                out.add(name, CompletionItemKind::VARIABLE, None, None);
                            }
                        }
                    }
                }
                for k in d.map(|d| d.constants.as_slice()).unwrap_or_default() {
                    out.add(&k.name.text, CompletionItemKind::CONSTANT, Some("constant".to_string()), None);
                }
            }
        }
    }
    out.items
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ctx_at(text: &str) -> Context {
        let at = text.find('|').unwrap_or(text.len());
        let clean = text.replace('|', "");
        context(&clean, at).0
    }

    #[test]
    fn contexts() {
        assert_eq!(ctx_at("(define (domain d) (:action a :precondition (and (|"), Context::Head { ctx: Some(":precondition".into()) });
        assert_eq!(ctx_at("(define (domain d) (:action a :precondition (and (on|"), Context::Head { ctx: Some(":precondition".into()) });
        assert_eq!(ctx_at("(define (domain d) (:action a :body (then (gr|"), Context::Head { ctx: Some(":body".into()) });
        assert_eq!(ctx_at("(define (problem p) (:init (on a b) (|"), Context::Head { ctx: Some(":init".into()) });
        assert_eq!(ctx_at("(define (domain d) (|"), Context::Head { ctx: Some("define".into()) });
        assert!(matches!(ctx_at("(define (domain d) (:action a :parameters (?x - |"), Context::Arg { dash: true, .. }));
        assert!(matches!(ctx_at("(define (domain d) (:action a :par|"), Context::Arg { keyword: true, .. }));
        assert!(matches!(ctx_at("(define (problem p) (:goal (on |"), Context::Arg { ctx: Some(c), .. } if c == ":goal"));
    }
}
