//! Hover: what a name is, from its declaration (signature, kind, doc
//! comment; a behavior's parameters, levels and body; a type's hierarchy).

use crate::symbols::Key;
use crate::world::{first_domain, Idx, World};
use bladec_compiler::stdlib::builtin_ast;
use bladec_grammar::ast::{self, Document, PredicateKind};
use bladec_grammar::lexer::{lex, Tok};
use bladec_grammar::{FileId, Span};

fn eq(a: &str, b: &str) -> bool {
    a.eq_ignore_ascii_case(b)
}

fn code(text: &str) -> String {
    format!("```bpddl\n{text}\n```")
}

fn typed_list(list: &[ast::Typed]) -> String {
    list.iter()
        .map(|t| match t.ty.names.as_slice() {
            [] => t.name.text.to_string(),
            [one] if !t.ty.either => format!("{} - {}", t.name.text, one.text),
            names => format!("{} - (either {})", t.name.text, names.iter().map(|n| n.text.as_str()).collect::<Vec<_>>().join(" ")),
        })
        .collect::<Vec<_>>()
        .join(" ")
}

fn with_doc(mut s: String, doc: &Option<String>) -> String {
    if let Some(d) = doc {
        s.push_str("\n\n");
        s.push_str(d.trim());
    }
    s
}

/// The type written after a variable's binder (`?x ?y - block`: `block`).
fn binder_type(text: &str, binder: Span) -> String {
    let rest = text.get(binder.end as usize..).unwrap_or("");
    let toks = lex(FileId(0), rest).tokens;
    let mut iter = toks.iter();
    while let Some(t) = iter.next() {
        match t.kind {
            Tok::Variable => continue,
            Tok::Dash => {
                return match iter.next() {
                    Some(n) if n.kind == Tok::Name => rest[n.start as usize..n.end as usize].to_string(),
                    Some(n) if n.kind == Tok::LParen => {
                        let close = toks.iter().find(|c| c.kind == Tok::RParen && c.start > n.start).map_or(rest.len(), |c| c.end as usize);
                        rest[n.start as usize..close].to_string()
                    }
                    _ => "object".to_string(),
                }
            }
            _ => break,
        }
    }
    "object".to_string()
}

fn kind_text(k: PredicateKind) -> &'static str {
    match k {
        PredicateKind::Ordinary => "ordinary predicate (planned over)",
        PredicateKind::Geometric => "geometric predicate (evaluated from the scene; levels >= 2, effects and goals only)",
        PredicateKind::Visibility => "visibility predicate (whether an object can be observed)",
    }
}

fn type_hover(d: &ast::Domain, name: &str) -> String {
    let parents_of = |n: &str| -> Vec<String> {
        let mut out = Vec::new();
        for t in d.types.iter().filter(|t| eq(&t.name.text, n)) {
            out.extend(t.ty.names.iter().map(|p| p.text.to_string()));
        }
        if out.is_empty() && !eq(n, "object") {
            out.push("object".to_string());
        }
        out
    };
    // The chain up to `object`, following the first parent (cycles stop).
    let mut chain = vec![name.to_string()];
    let mut cur = name.to_string();
    while let Some(p) = parents_of(&cur).first().cloned() {
        if chain.iter().any(|c| eq(c, &p)) {
            break;
        }
        chain.push(p.clone());
        cur = p;
    }
    let mut s = format!("type `{}`\n\n{}", name, chain.join(" < "));
    let parents = parents_of(name);
    if parents.len() > 1 {
        s.push_str(&format!("\n\nsupertypes: {}", parents.join(", ")));
    }
    let subs: Vec<&str> = d.types.iter().filter(|t| t.ty.names.iter().any(|p| eq(&p.text, name))).map(|t| t.name.text.as_str()).collect();
    if !subs.is_empty() {
        s.push_str(&format!("\n\nsubtypes: {}", subs.join(", ")));
    }
    s
}

fn action_hover(world: &World, a: &ast::Action) -> String {
    let kw = match a.keyword {
        ast::ActionKeyword::Action => "action",
        ast::ActionKeyword::Behavior => "behavior",
        ast::ActionKeyword::Mechanism => "mechanism",
    };
    let mut s = code(&format!("(:{kw} {} :parameters ({}))", a.name.text, typed_list(&a.params)));
    let levels: Vec<String> = a.preconditions.iter().map(|p| p.level.to_string()).collect();
    s.push_str(&format!("\n\nprecondition levels: {}", if levels.is_empty() { "none".to_string() } else { levels.join(", ") }));
    match &a.body {
        Some(body) => {
            let text = world.source_of(body.span).unwrap_or("");
            s.push_str(&format!("\n\nbody ({} step{}):\n{}", body.steps.len(), if body.steps.len() == 1 { "" } else { "s" }, code(text)));
        }
        None => s.push_str("\n\nno `:body`"),
    }
    with_doc(s, &a.doc)
}

pub fn hover(world: &World, i: Idx, offset: u32) -> Option<(Span, String)> {
    let syms = world.symbols(i);
    let occ = syms.at(offset)?.clone();
    let domain = world.domain_ast(i);
    let d = domain.as_ref().and_then(|(_, p)| first_domain(p));
    let text = match &occ.key {
        Key::Predicate(name) => {
            let p = d?.predicates.iter().find(|p| eq(&p.name.text, name))?;
            let derived = d?.derived.iter().any(|r| eq(&r.name.text, name));
            let sig = format!("({}{}{})", p.name.text, if p.params.is_empty() { "" } else { " " }, typed_list(&p.params));
            let what = if derived { format!("{} defined by a `:derived` rule", kind_text(p.kind)) } else { kind_text(p.kind).to_string() };
            with_doc(format!("{}\n\n{what}", code(&sig)), &p.doc)
        }
        Key::Function(name) => {
            let f = d?.functions.iter().find(|f| eq(&f.name.text, name))?;
            with_doc(format!("{}\n\nnumeric function", code(&format!("({} {})", f.name.text, typed_list(&f.params)))), &f.doc)
        }
        Key::Action(name) => {
            let mut s = action_hover(world, d?.actions.iter().find(|a| eq(&a.name.text, name))?);
            if let Some(line) = domain.as_ref().and_then(|(di, _)| crate::demos::stat_line(world, *di, name)) {
                s.push_str(&format!("\n\n{line}"));
            }
            s
        }
        Key::Type(name) => match d {
            Some(d) => type_hover(d, name),
            None => format!("type `{name}`"),
        },
        Key::Constant(name) => {
            let c = d?.constants.iter().find(|c| eq(&c.name.text, name))?;
            format!("constant {}", code(&typed_list(std::slice::from_ref(c))))
        }
        Key::Object(problem, name) => {
            let parsed = world.documents(i);
            let o = parsed.documents.iter().find_map(|doc| match doc {
                Document::Problem(p) if p.span == *problem => p.objects.iter().find(|o| eq(&o.name.text, name)),
                _ => None,
            })?;
            format!("object {}", code(&typed_list(std::slice::from_ref(o))))
        }
        Key::Variable(binder) => {
            let bi = world.idx_of(binder.file)?;
            let name = world.source_of(*binder)?;
            format!("variable {}", code(&format!("{name} - {}", binder_type(world.text(bi), *binder))))
        }
        Key::Primitive(name) => {
            let lib = builtin_ast();
            let p = lib.primitives.iter().find(|p| eq(&p.name.text, name))?;
            let params: Vec<&str> = p.params.iter().map(|n| n.text.as_str()).collect();
            let from: Vec<&str> = p.from.iter().map(|n| n.text.as_str()).collect();
            let to = p.to.as_ref().map_or("?", |n| n.text.as_str());
            let sig = format!("({}{}{})", p.name.text, if params.is_empty() { "" } else { " " }, params.join(" "));
            with_doc(format!("{}\n\ncontact primitive of `{}`; gripper: {} -> {to}", code(&sig), lib.name.text, from.join(" | ")), &p.doc)
        }
        Key::Domain(name) => {
            let d = d.filter(|d| eq(&d.name.text, name))?;
            format!("domain `{}`: {} behaviors, {} predicates, {} types", d.name.text, d.actions.len(), d.predicates.len(), d.types.len())
        }
    };
    Some((occ.span, text))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn binder_types_follow_the_typed_list() {
        let text = "(?x ?y - block ?z - (either a b) ?w)";
        let at = |v: &str| {
            let s = text.find(v).unwrap_or(0);
            Span::new(FileId(1), s, s + v.len())
        };
        assert_eq!(binder_type(text, at("?x")), "block");
        assert_eq!(binder_type(text, at("?z")), "(either a b)");
        assert_eq!(binder_type(text, at("?w")), "object");
    }
}
