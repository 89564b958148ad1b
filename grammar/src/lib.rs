//! `bladec-grammar`: the lowest layer of bladec. It turns BPDDL text (PDDL
//! plus BLADE behaviors) into an AST with spans: a logos lexer, a balancing
//! pass for parentheses, a lalrpop s-expression grammar, and a builder that
//! recognizes PDDL's structure. Parsing never fails: it always returns a
//! (possibly partial) tree plus diagnostics. It depends on no other bladec
//! crate; it also owns the shared [`Diagnostic`] type.
//!
//! Pipeline: `lexer` -> `balance` -> `sexpr.lalrpop` (CST) -> `build` (AST).

pub mod ast;
mod balance;
pub mod cst;
mod cst_to_ast;
pub mod diagnostic;
pub mod lexer;
pub mod span;
pub mod suggest;

#[allow(clippy::all, clippy::unwrap_used, unused_parens, dead_code)]
mod sexpr {
    include!(concat!(env!("OUT_DIR"), "/sexpr.rs"));
}

pub use balance::MAX_DEPTH;
pub use cst_to_ast::{ACTION_KEYS, DOMAIN_SECTIONS, PROBLEM_SECTIONS};
pub use diagnostic::{Code, Diagnostic, Label, Severity, Suggestion};
pub use span::{line_col, FileId, LineCol, LineIndex, Span, Utf16Pos};

use lexer::Comment;

/// The result of parsing one file: CST (for the formatter), AST documents,
/// comments, and every diagnostic found along the way.
#[derive(Debug)]
pub struct Parsed {
    pub cst: Vec<cst::SExpr>,
    pub documents: Vec<ast::Document>,
    pub comments: Vec<Comment>,
    pub diagnostics: Vec<Diagnostic>,
}

/// Parses only the concrete syntax (s-expressions and comments).
pub fn parse_cst(file: FileId, text: &str) -> (Vec<cst::SExpr>, Vec<Comment>, Vec<Diagnostic>) {
    let lexed = lexer::lex(file, text);
    let mut diagnostics = lexed.errors;
    let tokens = balance::balance(file, text, lexed.tokens, &mut diagnostics);
    let stream = tokens.into_iter().map(|t| Ok::<_, ()>((t.start as usize, t.kind, t.end as usize)));
    let cst = match sexpr::FormsParser::new().parse(file, stream) {
        Ok(forms) => forms,
        Err(_) => {
            // Unreachable by construction (the stream is balanced); report rather than panic.
            diagnostics.push(Diagnostic::new(Code::Expected, Span::new(file, 0, 0), "internal error: the balanced token stream did not parse"));
            Vec::new()
        }
    };
    (cst, lexed.comments, diagnostics)
}

/// Parses a BPDDL/PDDL file into AST documents, recovering from errors.
pub fn parse(file: FileId, text: &str) -> Parsed {
    let (cst, comments, mut diagnostics) = parse_cst(file, text);
    let documents = cst_to_ast::Builder { src: text, comments: &comments, diags: &mut diagnostics }.file(&cst, Span::new(file, 0, text.len()));
    diagnostics.sort_by_key(|d| (d.primary.span.start, d.primary.span.end));
    Parsed { cst, documents, comments, diagnostics }
}
