//! The logos lexer. Comments are not dropped: they come back on the side so
//! that doc comments reach the AST and the formatter keeps them.

use crate::diagnostic::{Code, Diagnostic};
use crate::span::{FileId, Span};
use logos::Logos;

#[derive(Logos, Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[logos(skip r"[ \t\r\n\f\u{feff}]+")]
pub enum Tok {
    #[token("(")]
    LParen,
    #[token(")")]
    RParen,
    /// `:requirements`, `:precondition`, `:strips`, ...
    #[regex(r":[A-Za-z_][A-Za-z0-9_\-\.]*")]
    Keyword,
    /// `?x`
    #[regex(r"\?[A-Za-z_][A-Za-z0-9_\-\.]*")]
    Variable,
    /// Integers and decimals; a leading `-` belongs to the number only when a
    /// digit follows directly.
    #[regex(r"-?[0-9]+(\.[0-9]+)?")]
    Number,
    /// Names may contain `-`, `_` and `.`; they may start with a digit when a
    /// letter follows later (`1st-floor`).
    #[regex(r"[A-Za-z_@][A-Za-z0-9_\-\.@]*")]
    #[regex(r"[0-9][0-9_\-\.]*[A-Za-z_@][A-Za-z0-9_\-\.@]*")]
    Name,
    /// The typed-list separator and the binary minus.
    #[token("-")]
    Dash,
    /// `=`, `<`, `<=`, `>`, `>=`, `+`, `*`, `/`.
    #[regex(r"=|<=?|>=?|\+|\*|/")]
    Operator,
    #[regex(r#""([^"\\\n]|\\.)*""#)]
    String,
    #[regex(r";[^\n]*", allow_greedy = true)]
    Comment,
}

/// A token with its byte range.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Token {
    pub kind: Tok,
    pub start: u32,
    pub end: u32,
}

/// A comment with its byte range (text includes the leading `;`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Comment {
    pub start: u32,
    pub end: u32,
}

pub struct Lexed {
    pub tokens: Vec<Token>,
    pub comments: Vec<Comment>,
    pub errors: Vec<Diagnostic>,
}

pub fn lex(file: FileId, text: &str) -> Lexed {
    let mut tokens = Vec::with_capacity(text.len() / 4);
    let mut comments = Vec::new();
    let mut errors: Vec<Diagnostic> = Vec::new();
    let mut lexer = Tok::lexer(text);
    while let Some(result) = lexer.next() {
        let range = lexer.span();
        let (start, end) = (range.start as u32, range.end as u32);
        match result {
            Ok(Tok::Comment) => comments.push(Comment { start, end }),
            Ok(kind) => tokens.push(Token { kind, start, end }),
            Err(()) => {
                // Merge a run of bad characters into one diagnostic.
                if let Some(last) = errors.last_mut() {
                    if last.code == Code::InvalidCharacter && last.primary.span.end == start {
                        last.primary.span.end = end;
                        continue;
                    }
                }
                let bad = &text[range.clone()];
                let help = if bad.starts_with('"') {
                    "strings must close on the same line with `\"`".to_string()
                } else if bad.starts_with('?') {
                    "a variable is `?` followed by a letter, e.g. `?x`".to_string()
                } else if bad.starts_with(':') {
                    "a keyword is `:` followed by a letter, e.g. `:parameters`".to_string()
                } else {
                    "names use letters, digits, `-` and `_`; comments start with `;`".to_string()
                };
                errors.push(
                    Diagnostic::new(Code::InvalidCharacter, Span::new(file, range.start, range.end), format!("unexpected character `{}`", bad.escape_debug()))
                        .label("not valid here")
                        .help(help),
                );
            }
        }
    }
    Lexed { tokens, comments, errors }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kinds(text: &str) -> Vec<Tok> {
        lex(FileId(0), text).tokens.iter().map(|t| t.kind).collect()
    }

    #[test]
    fn lexes_pddl_tokens() {
        use Tok::*;
        assert_eq!(
            kinds("(:action move-to :parameters (?x - item) ; hi\n (>= (f) -1.5))"),
            vec![LParen, Keyword, Name, Keyword, LParen, Variable, Dash, Name, RParen, LParen, Operator, LParen, Name, RParen, Number, RParen, RParen]
        );
    }

    #[test]
    fn names_may_start_with_digits_when_a_letter_follows() {
        assert_eq!(kinds("1st 12 a.b"), vec![Tok::Name, Tok::Number, Tok::Name]);
    }

    #[test]
    fn bad_characters_are_reported_once_per_run() {
        let lexed = lex(FileId(0), "(a $$$ b)");
        assert_eq!(lexed.errors.len(), 1);
        assert_eq!(lexed.errors[0].primary.span.range(), 3..6);
        assert_eq!(lexed.tokens.len(), 4);
    }
}
