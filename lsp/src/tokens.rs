//! Semantic tokens: names coloured by what they refer to (type, predicate,
//! behavior, variable, constant, primitive), plus keywords, comments,
//! numbers and strings from the lexer.

use crate::symbols::Key;
use crate::world::{Idx, World};
use bladec_grammar::lexer::{lex, Tok};
use bladec_grammar::FileId;
use lsp_types::{SemanticToken, SemanticTokenModifier, SemanticTokenType, SemanticTokensLegend};

const TYPES: &[SemanticTokenType] = &[
    SemanticTokenType::NAMESPACE,
    SemanticTokenType::TYPE,
    SemanticTokenType::FUNCTION,
    SemanticTokenType::METHOD,
    SemanticTokenType::PARAMETER,
    SemanticTokenType::ENUM_MEMBER,
    SemanticTokenType::MACRO,
    SemanticTokenType::KEYWORD,
    SemanticTokenType::COMMENT,
    SemanticTokenType::NUMBER,
    SemanticTokenType::STRING,
    SemanticTokenType::PROPERTY,
];
const DECLARATION: u32 = 1;
const DEFAULT_LIBRARY: u32 = 2;

pub fn legend() -> SemanticTokensLegend {
    SemanticTokensLegend { token_types: TYPES.to_vec(), token_modifiers: vec![SemanticTokenModifier::DECLARATION, SemanticTokenModifier::DEFAULT_LIBRARY] }
}

fn index(t: &SemanticTokenType) -> u32 {
    TYPES.iter().position(|x| x == t).unwrap_or(0) as u32
}

/// PDDL's keywords (highlighted as such; never valid as a name).
pub(crate) const KEYWORDS: &[&str] = &[
    "define",
    "domain",
    "problem",
    "and",
    "or",
    "not",
    "imply",
    "exists",
    "forall",
    "when",
    "either",
    "then",
    "increase",
    "decrease",
    "assign",
    "scale-up",
    "scale-down",
    "minimize",
    "maximize",
];

pub fn tokens(world: &World, i: Idx) -> Vec<SemanticToken> {
    let text = world.text(i);
    let lines = world.lines(i);
    let syms = world.symbols(i);
    let lexed = lex(FileId(0), text);
    let mut raw: Vec<(u32, u32, u32, u32)> = Vec::new();
    let mut occ = syms.occurrences.iter().peekable();
    for t in &lexed.tokens {
        while occ.peek().is_some_and(|o| o.span.start < t.start) {
            occ.next();
        }
        let here = occ.peek().filter(|o| o.span.start == t.start && o.span.end == t.end);
        let (ty, mods) = match (t.kind, here) {
            (Tok::Keyword, _) => (SemanticTokenType::KEYWORD, 0),
            (Tok::Number, _) => (SemanticTokenType::NUMBER, 0),
            (Tok::String, _) => (SemanticTokenType::STRING, 0),
            (Tok::Variable | Tok::Name, Some(o)) => {
                let ty = match o.key {
                    Key::Domain(_) => SemanticTokenType::NAMESPACE,
                    Key::Type(_) => SemanticTokenType::TYPE,
                    Key::Predicate(_) => SemanticTokenType::FUNCTION,
                    Key::Function(_) => SemanticTokenType::PROPERTY,
                    Key::Constant(_) | Key::Object(..) => SemanticTokenType::ENUM_MEMBER,
                    Key::Action(_) => SemanticTokenType::METHOD,
                    Key::Primitive(_) => SemanticTokenType::MACRO,
                    Key::Variable(_) => SemanticTokenType::PARAMETER,
                };
                let lib = if matches!(o.key, Key::Primitive(_)) || o.key == Key::Type("object".into()) { DEFAULT_LIBRARY } else { 0 };
                (ty, if o.def { DECLARATION } else { 0 } | lib)
            }
            (Tok::Variable, None) => (SemanticTokenType::PARAMETER, 0),
            (Tok::Name, None) if KEYWORDS.contains(&text[t.start as usize..t.end as usize].to_ascii_lowercase().as_str()) => (SemanticTokenType::KEYWORD, 0),
            _ => continue,
        };
        raw.push((t.start, t.end, index(&ty), mods));
    }
    for c in &lexed.comments {
        raw.push((c.start, c.end, index(&SemanticTokenType::COMMENT), 0));
    }
    raw.sort_by_key(|r| r.0);
    let (mut prev_line, mut prev_col) = (0, 0);
    let mut out = Vec::with_capacity(raw.len());
    for (start, end, ty, mods) in raw {
        let a = lines.position(text, start);
        let b = lines.position(text, end);
        if b.line != a.line {
            continue;
        }
        let delta_line = a.line - prev_line;
        let delta_start = if delta_line == 0 { a.character - prev_col } else { a.character };
        out.push(SemanticToken { delta_line, delta_start, length: b.character - a.character, token_type: ty, token_modifiers_bitset: mods });
        (prev_line, prev_col) = (a.line, a.character);
    }
    out
}
