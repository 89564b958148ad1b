//! The concrete syntax tree: s-expressions exactly as written, with spans.
//! Both the AST builder and the formatter read it.

use crate::lexer::Tok;
use crate::span::Span;

#[derive(Clone, Debug, PartialEq)]
pub enum SExpr {
    List(List),
    Atom(Atom),
}

#[derive(Clone, Debug, PartialEq)]
pub struct List {
    /// From the `(` to the `)` inclusive.
    pub span: Span,
    pub items: Vec<SExpr>,
    /// False when the balancing pass had to supply the `)`.
    pub closed: bool,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Atom {
    pub kind: Tok,
    pub span: Span,
}

impl SExpr {
    pub fn span(&self) -> Span {
        match self {
            SExpr::List(l) => l.span,
            SExpr::Atom(a) => a.span,
        }
    }

    pub fn as_list(&self) -> Option<&List> {
        match self {
            SExpr::List(l) => Some(l),
            SExpr::Atom(_) => None,
        }
    }

    pub fn as_atom(&self) -> Option<&Atom> {
        match self {
            SExpr::Atom(a) => Some(a),
            SExpr::List(_) => None,
        }
    }
}

impl Atom {
    pub fn text<'a>(&self, src: &'a str) -> &'a str {
        &src[self.span.range()]
    }
}
