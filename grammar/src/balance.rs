//! Parenthesis balancing before parsing. S-expression syntax has exactly two
//! ways to go wrong structurally — a `(` never closed or a `)` never opened —
//! and a plain LR parser explains both badly (an error at end of file, far
//! from the cause). This pass repairs the token stream so that the parser
//! always sees balanced input, and says where the repair was made. Where a
//! `(` is missing its `)`, indentation tells us the likely spot: the first
//! later line that starts at or left of the unclosed `(`. It also caps the
//! nesting depth, so that no later recursive pass can overflow the stack.

use crate::diagnostic::{Code, Diagnostic};
use crate::lexer::{Tok, Token};
use crate::span::{FileId, Span};

/// Deeper nesting than any real domain uses; beyond it subtrees are dropped.
pub const MAX_DEPTH: usize = 256;

pub fn balance(file: FileId, text: &str, tokens: Vec<Token>, diags: &mut Vec<Diagnostic>) -> Vec<Token> {
    // First pass: how many `(` remain open at the end, ignoring unmatched `)`.
    let (mut depth, mut max_depth, mut unmatched) = (0usize, 0usize, 0usize);
    for t in &tokens {
        match t.kind {
            Tok::LParen => {
                depth += 1;
                max_depth = max_depth.max(depth);
            }
            Tok::RParen if depth == 0 => unmatched += 1,
            Tok::RParen => depth -= 1,
            _ => {}
        }
    }
    if depth == 0 && unmatched == 0 && max_depth <= MAX_DEPTH {
        return tokens;
    }
    let mut budget = depth;
    let line_starts = line_starts(text);
    let line_col = |offset: u32| -> (usize, u32) {
        let line = line_starts.partition_point(|&s| s <= offset) - 1;
        (line, offset - line_starts[line])
    };

    struct Open {
        index: usize,
        line: usize,
        col: u32,
    }
    let mut out: Vec<Token> = Vec::with_capacity(tokens.len() + depth);
    let mut stack: Vec<Open> = Vec::new();
    let mut skip_depth = 0usize;
    let mut prev_line = usize::MAX;
    // The column of the first token of the current line: a list is taken to
    // end before the first later line indented no deeper than the line it
    // opened on (so `:precondition (and` followed by deeper lines is fine).
    let mut line_indent = 0u32;
    for tok in tokens {
        if skip_depth > 0 {
            match tok.kind {
                Tok::LParen => skip_depth += 1,
                Tok::RParen => skip_depth -= 1,
                _ => {}
            }
            continue;
        }
        let (line, col) = line_col(tok.start);
        let starts_line = line != prev_line;
        prev_line = line;
        if starts_line {
            line_indent = col;
        }
        if budget > 0 && starts_line && matches!(tok.kind, Tok::LParen | Tok::Keyword) {
            while budget > 0 {
                let Some(top) = stack.last() else { break };
                if top.line >= line || top.col < col {
                    break;
                }
                let at = out.last().map_or(tok.start, |t| t.end);
                let open = out[top.index];
                diags.push(unclosed(file, text, open, Span::new(file, at as usize, at as usize), Span::new(file, tok.start as usize, tok.end as usize)));
                out.push(Token { kind: Tok::RParen, start: at, end: at });
                stack.pop();
                budget -= 1;
            }
        }
        match tok.kind {
            Tok::LParen if stack.len() >= MAX_DEPTH => {
                diags.push(
                    Diagnostic::new(
                        Code::TooDeep,
                        Span::new(file, tok.start as usize, tok.end as usize),
                        format!("expressions are nested more than {MAX_DEPTH} levels deep"),
                    )
                    .label("this expression is skipped")
                    .help("no PDDL construct needs this much nesting; check for a generated file gone wrong"),
                );
                skip_depth = 1;
            }
            Tok::LParen => {
                stack.push(Open { index: out.len(), line, col: line_indent });
                out.push(tok);
            }
            Tok::RParen if stack.is_empty() => {
                let mut d = Diagnostic::new(Code::UnmatchedParen, Span::new(file, tok.start as usize, tok.end as usize), "unmatched `)`")
                    .label("this `)` closes nothing")
                    .help("remove it; or, if an earlier `)` closes a list too soon (see the other errors), remove that one instead");
                if let Some(prev) = out.last() {
                    d = d.with_label(Span::new(file, prev.start as usize, prev.end as usize), "everything up to here is already closed");
                }
                diags.push(d);
            }
            Tok::RParen => {
                stack.pop();
                out.push(tok);
            }
            _ => out.push(tok),
        }
    }
    let end = text.len() as u32;
    while let Some(open) = stack.pop() {
        let open_tok = out[open.index];
        let eof = Span::new(file, end as usize, end as usize);
        diags.push(unclosed(file, text, open_tok, eof, eof));
        out.push(Token { kind: Tok::RParen, start: end, end });
    }
    out
}

fn unclosed(file: FileId, text: &str, open: Token, insert_at: Span, next: Span) -> Diagnostic {
    // Show the head of the list ("(:action pick") so the user knows which one.
    let head_end = text[open.end as usize..].find(['\n', '(', ')']).map_or(text.len(), |i| open.end as usize + i);
    let head = text[open.start as usize..head_end].trim_end();
    let head = if head.chars().count() > 40 { format!("{}…", head.chars().take(40).collect::<String>()) } else { head.to_string() };
    let mut d = Diagnostic::new(Code::UnclosedParen, Span::new(file, open.start as usize, open.end as usize), format!("unclosed `{head}`"))
        .label("this `(` is never closed");
    if next == insert_at {
        d = d.with_label(insert_at, "the file ends here");
    } else {
        d = d.with_label(next, "this line starts at or left of the `(`, so the list probably ends before it");
    }
    d.help("add the missing `)`").suggest(insert_at, ")")
}

fn line_starts(text: &str) -> Vec<u32> {
    let mut v = vec![0];
    v.extend(text.bytes().enumerate().filter(|&(_, b)| b == b'\n').map(|(i, _)| i as u32 + 1));
    v
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lexer::lex;

    fn run(text: &str) -> (String, Vec<Diagnostic>) {
        let lexed = lex(FileId(0), text);
        let mut diags = Vec::new();
        let toks = balance(FileId(0), text, lexed.tokens, &mut diags);
        let shape: String = toks
            .iter()
            .map(|t| match t.kind {
                Tok::LParen => "(",
                Tok::RParen if t.start == t.end => "]",
                Tok::RParen => ")",
                _ => "x",
            })
            .collect();
        (shape, diags)
    }

    #[test]
    fn balanced_input_is_untouched() {
        let (shape, diags) = run("(a (b c))");
        assert_eq!(shape, "(x(xx))");
        assert!(diags.is_empty());
    }

    #[test]
    fn missing_close_is_inserted_where_indentation_says() {
        let text = "(define\n  (:action a\n    :parameters (?x\n    :effect (p))\n  (:action b))";
        let (shape, diags) = run(text);
        assert_eq!(shape, "(x(xxx(x]x(x))(xx))");
        assert_eq!(diags.len(), 1);
        assert_eq!(diags[0].code, Code::UnclosedParen);
        assert_eq!(diags[0].span().range(), 37..38);
    }

    #[test]
    fn unmatched_close_is_dropped_and_reported() {
        let (shape, diags) = run("(a))");
        assert_eq!(shape, "(x)");
        assert_eq!(diags[0].code, Code::UnmatchedParen);
    }

    #[test]
    fn deep_nesting_is_cut() {
        let text = format!("{}{}", "(".repeat(10_000), ")".repeat(10_000));
        let (shape, diags) = run(&text);
        assert_eq!(shape.len(), 2 * MAX_DEPTH);
        assert_eq!(diags.len(), 1);
        assert_eq!(diags[0].code, Code::TooDeep);
    }
}
