//! Go to definition, find references, rename.

use crate::symbols::Key;
use crate::world::{Idx, World};
use bladec_grammar::lexer::{lex, Tok};
use bladec_grammar::FileId;
use lsp_types::{Location, Range, TextEdit, WorkspaceEdit};
use std::collections::HashMap;

pub fn definition(world: &World, i: Idx, offset: u32) -> Vec<Location> {
    let Some(occ) = world.symbols(i).at(offset).cloned() else {
        return Vec::new();
    };
    match &occ.key {
        Key::Variable(binder) => return world.location(*binder).into_iter().collect(),
        Key::Primitive(name) => return crate::stdlib_file::definition(world, name).into_iter().collect(),
        _ => {}
    }
    world.occurrences(i, &occ.key).into_iter().filter(|(_, _, def)| *def).filter_map(|(_, span, _)| world.location(span)).collect()
}

pub fn references(world: &World, i: Idx, offset: u32, include_declaration: bool) -> Vec<Location> {
    let Some(occ) = world.symbols(i).at(offset).cloned() else {
        return Vec::new();
    };
    world.occurrences(i, &occ.key).into_iter().filter(|(_, _, def)| include_declaration || !def).filter_map(|(_, span, _)| world.location(span)).collect()
}

/// Names PDDL gives a meaning of its own beyond its keywords
/// ([`crate::tokens::KEYWORDS`]): neither can name anything.
const RESERVED_NAMES: &[&str] = &["object", "number", "total-time"];

fn what(key: &Key) -> &'static str {
    match key {
        Key::Domain(_) => "domain",
        Key::Type(_) => "type",
        Key::Predicate(_) => "predicate",
        Key::Function(_) => "function",
        Key::Constant(_) => "constant",
        Key::Object(..) => "object",
        Key::Action(_) => "behavior",
        Key::Primitive(_) => "primitive",
        Key::Variable(_) => "variable",
    }
}

/// The range to rename at `offset`, or why it cannot be renamed.
pub fn prepare(world: &World, i: Idx, offset: u32) -> Result<Range, String> {
    let syms = world.symbols(i);
    let occ = syms.at(offset).ok_or("there is no name here to rename")?;
    match &occ.key {
        Key::Primitive(name) => return Err(format!("`{name}` is a contact primitive of the built-in library; it cannot be renamed")),
        Key::Type(name) if name == "object" => return Err("`object` is the built-in root type; it cannot be renamed".to_string()),
        _ => {}
    }
    if !world.occurrences(i, &occ.key).iter().any(|(_, _, def)| *def) && !matches!(occ.key, Key::Variable(_)) {
        return Err(format!("this {} is not declared in the workspace; declare it before renaming it", what(&occ.key)));
    }
    Ok(world.lines(i).range(world.text(i), occ.span.start, occ.span.end))
}

/// Why `new_name` cannot replace a name of kind `key`, if it cannot.
fn invalid(key: &Key, new_name: &str) -> Option<String> {
    let lexed = lex(FileId(0), new_name);
    let kind = match (lexed.tokens.as_slice(), lexed.errors.is_empty() && lexed.comments.is_empty()) {
        ([t], true) if t.start == 0 && t.end as usize == new_name.len() => t.kind,
        _ => return Some(format!("`{new_name}` is not a single PDDL name")),
    };
    let want = if matches!(key, Key::Variable(_)) { Tok::Variable } else { Tok::Name };
    if kind != want {
        return Some(match want {
            Tok::Variable => format!("`{new_name}` is not a variable name: variables start with `?`, e.g. `?x`"),
            _ => format!("`{new_name}` is not a valid {} name: use letters, digits, `-` and `_`, starting with a letter", what(key)),
        });
    }
    let lower = new_name.to_ascii_lowercase();
    if crate::tokens::KEYWORDS.contains(&lower.as_str()) || RESERVED_NAMES.contains(&lower.as_str()) {
        return Some(format!("`{new_name}` is a reserved word of PDDL"));
    }
    None
}

pub fn rename(world: &World, i: Idx, offset: u32, new_name: &str) -> Result<WorkspaceEdit, String> {
    prepare(world, i, offset)?;
    let syms = world.symbols(i);
    let occ = syms.at(offset).ok_or("there is no name here to rename")?;
    if let Some(why) = invalid(&occ.key, new_name) {
        return Err(why);
    }
    let lower = new_name.to_ascii_lowercase();
    let clash = match &occ.key {
        Key::Domain(_) => Key::Domain(lower),
        Key::Type(_) => Key::Type(lower),
        Key::Predicate(_) => Key::Predicate(lower),
        Key::Function(_) => Key::Function(lower),
        Key::Constant(_) => Key::Constant(lower),
        Key::Object(p, _) => Key::Object(*p, lower),
        Key::Action(_) => Key::Action(lower),
        Key::Primitive(_) | Key::Variable(_) => Key::Primitive(String::new()),
    };
    if clash != occ.key && world.occurrences(i, &clash).iter().any(|(_, _, def)| *def) {
        return Err(format!("a {} named `{new_name}` already exists", what(&occ.key)));
    }
    if let Key::Variable(binder) = occ.key {
        if variable_taken(world, i, binder, &new_name.to_ascii_lowercase()) {
            return Err(format!("a variable `{new_name}` is already bound in this definition; renaming would merge the two"));
        }
    }
    let mut changes: HashMap<lsp_types::Url, Vec<TextEdit>> = HashMap::new();
    for (f, span, _) in world.occurrences(i, &occ.key) {
        let range = world.lines(f).range(world.text(f), span.start, span.end);
        changes.entry(world.files[f].uri.clone()).or_default().push(TextEdit { range, new_text: new_name.to_string() });
    }
    Ok(WorkspaceEdit { changes: Some(changes), ..WorkspaceEdit::default() })
}

/// Whether another variable named `new_name` is bound in the definition
/// (behavior, derived rule, declaration, problem) that binds `binder`.
fn variable_taken(world: &World, i: Idx, binder: bladec_grammar::Span, new_name: &str) -> bool {
    use bladec_grammar::ast::Document;
    let parsed = world.documents(i);
    let mut owners = Vec::new();
    for doc in &parsed.documents {
        match doc {
            Document::Domain(d) => {
                owners.extend(d.actions.iter().map(|a| a.span));
                owners.extend(d.derived.iter().map(|r| r.span));
                owners.extend(d.predicates.iter().map(|p| p.span));
                owners.extend(d.functions.iter().map(|f| f.span));
            }
            Document::Problem(p) => owners.push(p.span),
            Document::Primitives(_) => {}
        }
    }
    let Some(owner) = owners.into_iter().find(|o| o.start <= binder.start && binder.end <= o.end) else {
        return false;
    };
    world.symbols(i).occurrences.iter().any(|o| {
        o.def
            && matches!(o.key, Key::Variable(_))
            && o.span != binder
            && owner.start <= o.span.start
            && o.span.end <= owner.end
            && world.source_of(o.span).is_some_and(|t| t.eq_ignore_ascii_case(new_name))
    })
}
