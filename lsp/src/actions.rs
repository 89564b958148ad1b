//! Code actions: the compiler's machine-applicable suggestions (a near-miss
//! name replaced by the one it resembles) and declaring a missing predicate
//! in the domain's `:predicates`, with the argument types of the use.

use crate::diagnostics::convert;
use crate::symbols::Key;
use crate::world::{Idx, World};
use bladec_grammar::cst::SExpr;
use bladec_grammar::{parse_cst, Code};
use lsp_types::{CodeAction, CodeActionKind, CodeActionOrCommand, Range, TextEdit, Url, WorkspaceEdit};
use std::collections::HashMap;

fn overlaps(a: Range, b: Range) -> bool {
    a.start <= b.end && b.start <= a.end
}

fn edit(uri: Url, range: Range, new_text: String) -> WorkspaceEdit {
    WorkspaceEdit { changes: Some(HashMap::from([(uri, vec![TextEdit { range, new_text }])])), ..WorkspaceEdit::default() }
}

pub fn actions(world: &World, i: Idx, range: Range) -> Vec<CodeActionOrCommand> {
    let mut out = Vec::new();
    let text = world.text(i);
    let lines = world.lines(i);
    for d in world.diagnostics(i).iter() {
        let at = lines.range(text, d.primary.span.start, d.primary.span.end);
        if !overlaps(at, range) {
            continue;
        }
        let lsp_diag = convert(world, i, d);
        if let Some(s) = &d.suggestion {
            if let Some(loc) = world.location(s.span) {
                let old = world.source_of(s.span).unwrap_or("");
                out.push(CodeActionOrCommand::CodeAction(CodeAction {
                    title: format!("replace `{old}` with `{}`", s.replacement),
                    kind: Some(CodeActionKind::QUICKFIX),
                    diagnostics: Some(vec![lsp_diag.clone()]),
                    edit: Some(edit(loc.uri, loc.range, s.replacement.clone())),
                    is_preferred: Some(true),
                    ..CodeAction::default()
                }));
            }
        }
        if d.code == Code::UndeclaredPredicate {
            if let Some(a) = declare_predicate(world, i, d.primary.span.start) {
                out.push(CodeActionOrCommand::CodeAction(CodeAction { diagnostics: Some(vec![lsp_diag]), ..a }));
            }
        }
    }
    out
}

fn declare_predicate(world: &World, i: Idx, offset: u32) -> Option<CodeAction> {
    let syms = world.symbols(i);
    let occ = syms.at(offset)?;
    let Key::Predicate(_) = &occ.key else {
        return None;
    };
    let name = world.source_of(occ.span)?;
    let params: Vec<String> = occ
        .arg_types
        .iter()
        .enumerate()
        .map(|(k, t)| match t {
            Some(t) => format!("?x{} - {t}", k + 1),
            None => format!("?x{}", k + 1),
        })
        .collect();
    let decl = format!("({name}{}{})", if params.is_empty() { "" } else { " " }, params.join(" "));
    let d = world.domain_file(i)?;
    let text = world.text(d);
    let (cst, _, _) = parse_cst(bladec_grammar::FileId(0), text);
    let define = cst
        .iter()
        .filter_map(SExpr::as_list)
        .find(|l| l.items.first().and_then(SExpr::as_atom).is_some_and(|a| a.text(text).eq_ignore_ascii_case("define")))?;
    let head_is =
        |e: &SExpr, kw: &str| e.as_list().and_then(|l| l.items.first()).and_then(SExpr::as_atom).is_some_and(|a| a.text(text).eq_ignore_ascii_case(kw));
    let lines = world.lines(d);
    let col = |off: u32| lines.position(text, off).character as usize;
    let (at, new_text) = match define.items.iter().find(|e| head_is(e, ":predicates")) {
        Some(SExpr::List(preds)) => {
            let last = preds.items.last()?;
            let indent = match preds.items.get(1) {
                Some(first) if lines.position(text, first.span().start).line != lines.position(text, preds.span.start).line => col(first.span().start),
                _ => col(preds.span.start) + 2,
            };
            (last.span().end, format!("\n{}{decl}", " ".repeat(indent)))
        }
        _ => {
            // No `:predicates` yet: add one after the sections that precede it.
            let before =
                define.items.iter().rev().find(|e| head_is(e, "domain") || head_is(e, ":requirements") || head_is(e, ":types") || head_is(e, ":constants"))?;
            let indent = col(before.span().start);
            (before.span().end, format!("\n{}(:predicates {decl})", " ".repeat(indent)))
        }
    };
    let pos = lines.position(text, at);
    Some(CodeAction {
        title: format!("declare predicate `{decl}`"),
        kind: Some(CodeActionKind::QUICKFIX),
        edit: Some(edit(world.files[d].uri.clone(), Range { start: pos, end: pos }, new_text)),
        ..CodeAction::default()
    })
}
