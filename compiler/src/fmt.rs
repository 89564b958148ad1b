//! The canonical pretty printer behind `bladec fmt`.
//!
//! It works on the concrete syntax tree (`bladec_grammar::parse_cst`), so it
//! sees every token and comment exactly as written and never needs the AST.
//! A file with any syntax diagnostic is refused: it must never be rewritten.
//!
//! How it works, in three steps:
//!
//! 1. **Build** a [`Node`] tree from the CST and attach every comment to a
//!    node: a comment on the same line after an element *trails* it; a
//!    comment on its own line *leads* the next sibling (or *dangles* before
//!    the `)` when no sibling follows). Blank lines before an element are
//!    remembered (collapsed to one).
//! 2. **Plan** each list's [`Layout`] from its head alone (`define`,
//!    `:action`, `:types`, `and`, `forall`, ...): which items go on the
//!    opening line and which "units" (one item, a `:keyword value` pair, or
//!    a typed group `a b - t`) start lines of their own. The layout never
//!    depends on the input's line breaks, which is what makes formatting
//!    idempotent; only comments and blank lines carry over.
//! 3. **Print**: a list is printed flat when it has no comment or kept blank
//!    line inside and fits in the remaining width (counting the closing
//!    parens that follow it); otherwise it is printed by its layout. Closing
//!    parens stay on the last line (Lisp style), except after a comment,
//!    where the `)` has to go on a line of its own.

use bladec_grammar::cst::SExpr;
use bladec_grammar::lexer::{Comment, Tok};
use bladec_grammar::{Diagnostic, FileId};
use std::fmt;

/// Knobs of the formatter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FormatOptions {
    /// Target line width in columns (comments and unbreakable atoms may exceed it).
    pub width: usize,
    /// Spaces per indentation level.
    pub indent: usize,
}

impl Default for FormatOptions {
    fn default() -> Self {
        FormatOptions { width: 80, indent: 2 }
    }
}

/// Why a file was not formatted.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum FormatError {
    /// The file has syntax errors (every diagnostic `parse_cst` reported);
    /// it is left untouched.
    Syntax(Vec<Diagnostic>),
}

impl fmt::Display for FormatError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FormatError::Syntax(d) => {
                write!(f, "the file has {} syntax error{}; not formatted", d.len(), if d.len() == 1 { "" } else { "s" })
            }
        }
    }
}

impl std::error::Error for FormatError {}

/// Formats a whole file. Fails only if the file has syntax errors.
pub fn format_source(text: &str, opts: &FormatOptions) -> Result<String, FormatError> {
    format_file(FileId(0), text, opts)
}

/// Like [`format_source`], with diagnostics pointing into `file`.
pub fn format_file(file: FileId, text: &str, opts: &FormatOptions) -> Result<String, FormatError> {
    let (cst, comments, diagnostics) = bladec_grammar::parse_cst(file, text);
    if !diagnostics.is_empty() {
        return Err(FormatError::Syntax(diagnostics));
    }
    let mut builder = Builder { text, comments: &comments, next: 0 };
    let (items, dangling) = builder.children(&cst, 0, text.len());
    let mut p = Printer { out: String::with_capacity(text.len() + text.len() / 4), col: 0, need_break: false, opts: *opts };
    for item in &items {
        p.put(item, Put::Line, 0, None, 0);
    }
    for c in &dangling {
        p.comment_line(c, 0);
    }
    let body = p.out.trim_start_matches('\n');
    let mut out = String::with_capacity(body.len() + 1);
    out.push_str(body);
    out.push('\n');
    Ok(out)
}

// ---------------------------------------------------------------------------
// The tree

/// A comment on a line of its own.
#[derive(Debug)]
struct Lead<'a> {
    text: &'a str,
    /// A blank line precedes it.
    blank: bool,
}

#[derive(Debug)]
struct Node<'a> {
    /// `Some` for atoms.
    atom: Option<(Tok, &'a str)>,
    items: Vec<Node<'a>>,
    layout: Layout,
    /// Own-line comments right before this node.
    leads: Vec<Lead<'a>>,
    /// A blank line right before this node (after its leading comments).
    blank: bool,
    /// A comment after this node on the same line.
    trailing: Option<&'a str>,
    /// Own-line comments before this list's `)`.
    dangling: Vec<Lead<'a>>,
    /// The width of the flat rendering, if the node may be printed flat.
    flat: Option<usize>,
}

impl Node<'_> {
    fn is_atom(&self, kind: Tok) -> bool {
        matches!(self.atom, Some((k, _)) if k == kind)
    }
    fn is_list(&self) -> bool {
        self.atom.is_none()
    }
    /// The lowercase head name of a list, if its first item is an atom.
    fn head(&self) -> Option<(Tok, String)> {
        self.items.first().and_then(|h| h.atom).map(|(k, t)| (k, t.to_ascii_lowercase()))
    }
    fn has_comments(&self) -> bool {
        !self.leads.is_empty() || self.trailing.is_some()
    }
}

struct Builder<'t, 'c> {
    text: &'t str,
    comments: &'c [Comment],
    /// The next comment not attached yet.
    next: usize,
}

fn newlines(s: &str) -> usize {
    s.bytes().filter(|&b| b == b'\n').count()
}

impl<'t> Builder<'t, '_> {
    fn slice(&self, start: usize, end: usize) -> &'t str {
        self.text.get(start..end).unwrap_or("")
    }

    fn comment_text(&self, c: &Comment) -> &'t str {
        self.slice(c.start as usize, c.end as usize).trim_end()
    }

    /// Builds the nodes for `items`, which lie in `start..end` (inside the
    /// parens of their list), attaching the comments found there. Returns the
    /// nodes and the comments left before `end`.
    fn children(&mut self, items: &[SExpr], start: usize, end: usize) -> (Vec<Node<'t>>, Vec<Lead<'t>>) {
        let mut nodes: Vec<Node<'t>> = Vec::with_capacity(items.len());
        let mut prev_end = start;
        let mut pending: Vec<Lead<'t>> = Vec::new();
        for item in items {
            let span = item.span();
            let s = span.start as usize;
            self.take_comments(s, &mut prev_end, &mut nodes, &mut pending);
            let mut node = self.node(item);
            node.blank = newlines(self.slice(prev_end, s)) >= 2;
            node.leads = std::mem::take(&mut pending);
            nodes.push(node);
            prev_end = span.end as usize;
        }
        self.take_comments(end, &mut prev_end, &mut nodes, &mut pending);
        // No blank line right after an opening paren (or at the file start).
        if let Some(first) = nodes.first_mut() {
            match first.leads.first_mut() {
                Some(l) => l.blank = false,
                None => first.blank = false,
            }
        } else if let Some(l) = pending.first_mut() {
            l.blank = false;
        }
        (nodes, pending)
    }

    fn take_comments(&mut self, until: usize, prev_end: &mut usize, nodes: &mut [Node<'t>], pending: &mut Vec<Lead<'t>>) {
        while let Some(c) = self.comments.get(self.next) {
            let cs = c.start as usize;
            if cs >= until {
                break;
            }
            self.next += 1;
            let gap = self.slice(*prev_end, cs);
            let text = self.comment_text(c);
            match nodes.last_mut() {
                Some(last) if pending.is_empty() && last.trailing.is_none() && !gap.contains('\n') => last.trailing = Some(text),
                _ => pending.push(Lead { text, blank: newlines(gap) >= 2 }),
            }
            *prev_end = (c.end as usize).max(*prev_end);
        }
    }

    fn node(&mut self, e: &SExpr) -> Node<'t> {
        match e {
            SExpr::Atom(a) => {
                let text = self.slice(a.span.start as usize, a.span.end as usize);
                Node {
                    atom: Some((a.kind, text)),
                    items: Vec::new(),
                    layout: Layout::default(),
                    leads: Vec::new(),
                    blank: false,
                    trailing: None,
                    dangling: Vec::new(),
                    flat: Some(text.chars().count()),
                }
            }
            SExpr::List(l) => {
                let start = l.span.start as usize + 1;
                let end = if l.closed { (l.span.end as usize).saturating_sub(1) } else { l.span.end as usize };
                let (items, dangling) = self.children(&l.items, start, end.max(start));
                let layout = plan(&items);
                let mut node = Node { atom: None, items, layout, leads: Vec::new(), blank: false, trailing: None, dangling, flat: None };
                // Blank lines survive only where the layout starts a line
                // anyway; elsewhere they are dropped (and must not keep the
                // list from being flat, or formatting would not be idempotent).
                let kept = node.layout.blank_kept(&node.items);
                for (item, kept) in node.items.iter_mut().zip(kept) {
                    if !kept && item.leads.is_empty() {
                        item.blank = false;
                    }
                }
                node.flat = flat_width(&node);
                node
            }
        }
    }
}

fn flat_width(n: &Node) -> Option<usize> {
    if !n.dangling.is_empty() {
        return None;
    }
    let mut w = 2 + n.items.len().saturating_sub(1);
    for it in &n.items {
        if it.has_comments() || it.blank {
            return None;
        }
        w += it.flat?;
    }
    Some(w)
}

// ---------------------------------------------------------------------------
// Layout planning

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum UnitKind {
    /// Items separated by spaces on one line (`:keyword value`).
    Inline,
    /// A typed group `a b c - t`, filled up to the width; `- t` stays glued
    /// to the name before it.
    Fill,
}

#[derive(Clone, Copy, Debug)]
struct Unit {
    start: usize,
    end: usize,
    kind: UnitKind,
    /// Items after the first are indented relative to the unit's line
    /// (`:precondition (and` puts the conjuncts one indent in from
    /// `:precondition`, not from `(and`).
    anchored: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
enum KidIndent {
    /// One indent in from the list's anchor (usually its `(`).
    #[default]
    Indent,
    /// Aligned with the first item, one column after the `(` (lists of
    /// data such as `(?x ?y - t)`).
    Align,
}

#[derive(Debug, Default)]
struct Layout {
    /// Units on the opening line.
    first: Vec<Unit>,
    /// Units that each start a line of their own.
    rest: Vec<Unit>,
    kid: KidIndent,
    /// Never printed flat (`define`, `:action`).
    always_break: bool,
}

impl Layout {
    /// For each item, whether a blank line before it can be printed (the
    /// item starts a line in the broken layout).
    fn blank_kept(&self, items: &[Node]) -> Vec<bool> {
        let mut kept = vec![false; items.len()];
        let units = self.first.iter().map(|u| (true, u)).chain(self.rest.iter().map(|u| (false, u)));
        for (on_first_line, u) in units {
            let end = u.end.min(items.len());
            for (i, k) in kept.iter_mut().enumerate().take(end).skip(u.start) {
                *k = if i == u.start { !on_first_line } else { u.kind == UnitKind::Fill && seg_start(items, u.start, i) };
            }
        }
        kept
    }
}

const ALWAYS_BROKEN: &[&str] = &["action", "behavior", "mechanism", "durative-action", "derived", "process", "event"];
const NAMED: &[&str] = &["primitive", "shape"];
/// Sections whose items are filled up to the width, in typed groups.
const TYPED_SECTIONS: &[&str] = &["types", "objects", "constants", "requirements"];
const COMPOUND: &[&str] = &["and", "or", "not", "imply", "when", "then"];
const QUANTIFIERS: &[&str] = &["forall", "exists"];

fn is_compound_formula(n: &Node) -> bool {
    n.is_list() && matches!(n.head(), Some((Tok::Name, h)) if COMPOUND.contains(&h.as_str()) || QUANTIFIERS.contains(&h.as_str()))
}

fn unit(start: usize, end: usize, kind: UnitKind, anchored: bool) -> Unit {
    Unit { start, end, kind, anchored }
}

/// `:keyword value` (and `:keyword N (value)`) pairs, other items alone.
fn pairs(items: &[Node], from: usize) -> Vec<Unit> {
    let mut units = Vec::new();
    let mut i = from;
    while i < items.len() {
        let is_kw = |j: usize| items.get(j).is_some_and(|n| n.is_atom(Tok::Keyword));
        if is_kw(i) && i + 1 < items.len() && !is_kw(i + 1) {
            let level = items[i + 1].is_atom(Tok::Number) && items.get(i + 2).is_some_and(|n| n.is_list());
            let end = if level { i + 3 } else { i + 2 };
            units.push(unit(i, end, UnitKind::Inline, true));
            i = end;
        } else {
            units.push(unit(i, i + 1, UnitKind::Inline, false));
            i += 1;
        }
    }
    units
}

fn singles(items: &[Node], from: usize) -> Vec<Unit> {
    (from..items.len()).map(|i| unit(i, i + 1, UnitKind::Inline, false)).collect()
}

/// Typed-list groups `a b - t` of `items[from..]`.
fn groups(items: &[Node], from: usize) -> Vec<Unit> {
    let mut units = Vec::new();
    let mut start = from;
    let mut i = from;
    while i < items.len() {
        if items[i].is_atom(Tok::Dash) && i > start && i + 1 < items.len() {
            units.push(unit(start, i + 2, UnitKind::Fill, false));
            i += 2;
            start = i;
        } else {
            i += 1;
        }
    }
    if start < items.len() {
        units.push(unit(start, items.len(), UnitKind::Fill, false));
    }
    units
}

/// Whether `items[from..]` is a typed list: a `-` that follows a name.
fn typed(items: &[Node], from: usize) -> bool {
    items.iter().skip(from + 1).any(|n| n.is_atom(Tok::Dash))
}

/// Whether item `i` starts a fill segment: not a `-` and not the type after one.
fn seg_start(items: &[Node], unit_start: usize, i: usize) -> bool {
    i == unit_start || (!items[i].is_atom(Tok::Dash) && !items[i - 1].is_atom(Tok::Dash))
}

fn plan(items: &[Node]) -> Layout {
    let n = items.len();
    let mut l = Layout::default();
    if n == 0 {
        return l;
    }
    let head = items[0].atom.map(|(k, t)| (k, t.to_ascii_lowercase()));
    let inline1 = |s: usize| unit(s, s + 1, UnitKind::Inline, false);
    match head {
        Some((Tok::Name, h)) if h == "define" => {
            l.first = (0..n.min(2)).map(inline1).collect();
            l.rest = singles(items, 2);
            l.always_break = n > 2;
        }
        Some((Tok::Keyword, h)) => {
            let h = h.get(1..).unwrap_or("");
            if ALWAYS_BROKEN.contains(&h) || NAMED.contains(&h) {
                l.first.push(inline1(0));
                if n > 1 && !items[1].is_atom(Tok::Keyword) {
                    l.first.push(inline1(1));
                }
                l.rest = pairs(items, l.first.len());
                l.always_break = ALWAYS_BROKEN.contains(&h) && n > l.first.len();
            } else if n == 2 && is_compound_formula(&items[1]) {
                // `(:goal (and` keeps the formula on the keyword's line.
                l.first = vec![inline1(0), unit(1, 2, UnitKind::Inline, true)];
            } else if TYPED_SECTIONS.contains(&h) || typed(items, 1) {
                l.first.push(inline1(0));
                l.rest = groups(items, 1);
            } else {
                l.first.push(inline1(0));
                l.rest = pairs(items, 1);
            }
        }
        Some((Tok::Name, h)) if COMPOUND.contains(&h.as_str()) => {
            l.first.push(inline1(0));
            l.rest = singles(items, 1);
        }
        Some((Tok::Name, h)) if QUANTIFIERS.contains(&h.as_str()) && n > 1 && items[1].is_list() => {
            l.first = vec![inline1(0), inline1(1)];
            l.rest = singles(items, 2);
        }
        Some((Tok::Name | Tok::Operator | Tok::Dash, _)) => {
            l.first.push(inline1(0));
            if typed(items, 1) {
                let mut g = groups(items, 1);
                if !g.is_empty() {
                    l.first.push(g.remove(0));
                }
                l.rest = g;
            } else {
                if n > 1 {
                    l.first.push(inline1(1));
                }
                l.rest = pairs(items, 2);
            }
        }
        _ => {
            // A list of data: `(?x ?y - t)`, `((a) (b))`.
            l.kid = KidIndent::Align;
            if typed(items, 0) || items.iter().all(|i| !i.is_list()) {
                let mut g = groups(items, 0);
                if !g.is_empty() {
                    l.first.push(g.remove(0));
                }
                l.rest = g;
            } else {
                l.first.push(inline1(0));
                l.rest = singles(items, 1);
            }
        }
    }
    l
}

// ---------------------------------------------------------------------------
// Printing

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Put {
    /// Right after `(`.
    Direct,
    /// After a space on the current line.
    Space,
    /// At the start of a new line.
    Line,
}

struct Printer {
    out: String,
    /// The current column, in characters.
    col: usize,
    /// The current line ends in a comment: nothing more may go on it.
    need_break: bool,
    opts: FormatOptions,
}

impl Printer {
    fn write(&mut self, s: &str) {
        self.out.push_str(s);
        self.col += s.chars().count();
    }

    fn line_break(&mut self, indent: usize, blank: bool) {
        self.out.push('\n');
        if blank {
            self.out.push('\n');
        }
        for _ in 0..indent {
            self.out.push(' ');
        }
        self.col = indent;
        self.need_break = false;
    }

    fn comment_line(&mut self, c: &Lead, indent: usize) {
        self.line_break(indent, c.blank);
        self.write(c.text);
        self.need_break = true;
    }

    /// Places `n` (with its comments): leading comments on lines of their
    /// own at `cont`, the node itself per `how` (forced onto a new line at
    /// `cont` after a comment), then its trailing comment. `anchor` is the
    /// column a broken list indents its items from; `None` means the
    /// column it starts at.
    fn put(&mut self, n: &Node, mut how: Put, cont: usize, anchor: Option<usize>, suffix: usize) {
        if !n.leads.is_empty() || self.need_break {
            how = Put::Line;
        }
        for c in &n.leads {
            self.comment_line(c, cont);
        }
        match how {
            Put::Direct => {}
            Put::Space => self.write(" "),
            Put::Line => self.line_break(cont, n.blank),
        }
        let anchor = match (how, anchor) {
            (Put::Line, _) | (_, None) => self.col,
            (_, Some(a)) => a,
        };
        self.node(n, anchor, suffix);
        if let Some(t) = n.trailing {
            self.write(" ");
            self.write(t);
            self.need_break = true;
        }
    }

    fn flat(&mut self, n: &Node) {
        match n.atom {
            Some((_, t)) => self.write(t),
            None => {
                self.write("(");
                for (i, it) in n.items.iter().enumerate() {
                    if i > 0 {
                        self.write(" ");
                    }
                    self.flat(it);
                }
                self.write(")");
            }
        }
    }

    /// Prints node `n` starting at the current column. `suffix` is the
    /// number of `)` that will follow it on the same line.
    fn node(&mut self, n: &Node, anchor: usize, suffix: usize) {
        if n.atom.is_some() {
            return self.flat(n);
        }
        let col = self.col;
        if let Some(w) = n.flat {
            if !n.layout.always_break && col + w + suffix <= self.opts.width {
                return self.flat(n);
            }
        }
        let l = &n.layout;
        let kid = match l.kid {
            KidIndent::Indent => anchor + self.opts.indent,
            KidIndent::Align => col + 1,
        };
        let last = n.items.len().wrapping_sub(1);
        let last_suffix = match n.items.last() {
            Some(it) if n.dangling.is_empty() && it.trailing.is_none() => suffix + 1,
            _ => 0,
        };
        let suffix_of = |i: usize| if i == last { last_suffix } else { 0 };
        self.write("(");
        for (idx, u) in l.first.iter().enumerate() {
            let how = if idx == 0 { Put::Direct } else { Put::Space };
            self.unit(n, u, how, kid, anchor, &suffix_of);
        }
        for u in &l.rest {
            self.unit(n, u, Put::Line, kid, kid, &suffix_of);
        }
        for c in &n.dangling {
            self.comment_line(c, kid);
        }
        if self.need_break {
            self.line_break(anchor, false);
        }
        self.write(")");
    }

    /// Prints one unit of `n`'s items; its first item goes per `how`.
    /// `base` is the anchor of anchored units.
    fn unit(&mut self, n: &Node, u: &Unit, how: Put, kid: usize, base: usize, suffix_of: &dyn Fn(usize) -> usize) {
        let items = &n.items;
        let anchor = if u.anchored { Some(base) } else { None };
        let Some(first) = items.get(u.start) else { return };
        self.put(first, how, kid, anchor, suffix_of(u.start));
        let cont = if how == Put::Line && u.kind == UnitKind::Inline { kid + self.opts.indent } else { kid };
        for i in u.start + 1..u.end.min(items.len()) {
            let it = &items[i];
            let how = if u.kind == UnitKind::Fill && seg_start(items, u.start, i) {
                let end = (i + 1..u.end).find(|&j| seg_start(items, u.start, j)).unwrap_or(u.end).min(items.len());
                let width: Option<usize> = items[i..end].iter().map(|x| x.flat).sum::<Option<usize>>().map(|w| w + (end - i - 1));
                let suf = if end > last_index(items) { suffix_of(last_index(items)) } else { 0 };
                match width {
                    Some(w) if !it.blank && self.col + 1 + w + suf <= self.opts.width => Put::Space,
                    _ => Put::Line,
                }
            } else {
                Put::Space
            };
            self.put(it, how, cont, anchor, suffix_of(i));
        }
    }
}

fn last_index(items: &[Node]) -> usize {
    items.len().saturating_sub(1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::{Path, PathBuf};

    fn fmt_with(text: &str, width: usize) -> String {
        match format_source(text, &FormatOptions { width, indent: 2 }) {
            Ok(s) => s,
            Err(e) => panic!("format failed: {e}\n{text}"),
        }
    }

    fn fmt(text: &str) -> String {
        fmt_with(text, 80)
    }

    /// The atoms (kind and text) and parens of a file, in order.
    fn shape(text: &str) -> Vec<(Tok, String)> {
        fn walk(e: &SExpr, text: &str, out: &mut Vec<(Tok, String)>) {
            match e {
                SExpr::Atom(a) => out.push((a.kind, a.text(text).to_string())),
                SExpr::List(l) => {
                    out.push((Tok::LParen, String::new()));
                    for it in &l.items {
                        walk(it, text, out);
                    }
                    out.push((Tok::RParen, String::new()));
                }
            }
        }
        let (cst, _, diags) = bladec_grammar::parse_cst(FileId(0), text);
        assert!(diags.is_empty(), "output does not parse: {diags:?}\n{text}");
        let mut out = Vec::new();
        for e in &cst {
            walk(e, text, &mut out);
        }
        out
    }

    fn comments(text: &str) -> Vec<String> {
        let (_, comments, _) = bladec_grammar::parse_cst(FileId(0), text);
        comments.iter().map(|c| text[c.start as usize..c.end as usize].trim_end().to_string()).collect()
    }

    /// Every invariant the formatter promises, for one input.
    fn check_invariants(name: &str, text: &str, width: usize) -> String {
        let out = fmt_with(text, width);
        assert_eq!(shape(&out), shape(text), "{name}: structure changed");
        assert_eq!(comments(&out), comments(text), "{name}: comments changed");
        assert!(out.ends_with('\n') && !out.ends_with("\n\n"), "{name}: must end with exactly one newline");
        for (i, line) in out.lines().enumerate() {
            assert_eq!(line, line.trim_end(), "{name}: trailing whitespace on line {}", i + 1);
        }
        assert!(!out.contains("\n\n\n"), "{name}: more than one blank line");
        let lines: Vec<&str> = out.lines().collect();
        for w in lines.windows(2) {
            assert!(!(w[0].ends_with('(') && w[1].is_empty()), "{name}: blank line after `(`");
            assert!(!(w[0].is_empty() && w[1].trim_start().starts_with(')')), "{name}: blank line before `)`");
        }
        let again = fmt_with(&out, width);
        assert_eq!(again, out, "{name}: not idempotent");
        out
    }

    fn find_dir(candidates: &[&str]) -> Option<PathBuf> {
        let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
        candidates.iter().map(|c| manifest.join(c)).find(|p| p.is_dir())
    }

    fn ipc_files() -> Vec<PathBuf> {
        let dir = std::env::var_os("BLADEC_IPC_DIR")
            .map(PathBuf::from)
            .or_else(|| find_dir(&["../../shared/benchmarks/ipc"]))
            .expect("the IPC benchmarks (shared/benchmarks/ipc) are missing");
        let mut files = Vec::new();
        for d in std::fs::read_dir(&dir).into_iter().flatten().flatten() {
            for f in std::fs::read_dir(d.path()).into_iter().flatten().flatten() {
                if f.path().extension().is_some_and(|e| e == "pddl") {
                    files.push(f.path());
                }
            }
        }
        files.sort();
        assert!(files.len() > 20, "too few IPC files found in {}", dir.display());
        files
    }

    fn repo_root() -> PathBuf {
        find_dir(&[".."]).filter(|p| p.join("docs/language.md").is_file()).expect("repository root with docs/language.md not found")
    }

    // --- corpus -----------------------------------------------------------

    #[test]
    fn ipc_files_keep_structure_and_comments_and_are_idempotent() {
        for f in ipc_files() {
            let text = std::fs::read_to_string(&f).expect("readable benchmark");
            let name = f.display().to_string();
            for width in [80, 40, 120] {
                check_invariants(&name, &text, width);
            }
        }
    }

    /// Formatting speed is measured by `bench/parse-check.sh` (no
    /// wall-clock asserts in tests); here every IPC file must format.
    #[test]
    fn ipc_files_format() {
        let files = ipc_files();
        assert!(files.len() >= 90, "the IPC benchmarks hold {} files", files.len());
        for f in &files {
            let text = std::fs::read_to_string(f).expect("readable");
            assert!(format_source(&text, &FormatOptions::default()).is_ok(), "{}", f.display());
        }
    }

    #[test]
    fn ipc_lines_fit_the_width_where_possible() {
        // No IPC line needs to be wider than 80 columns except a comment.
        for f in ipc_files() {
            let text = std::fs::read_to_string(&f).expect("readable benchmark");
            let out = fmt(&text);
            for line in out.lines() {
                if line.chars().count() > 80 {
                    assert!(line.contains(';'), "{}: line too long: {line}", f.display());
                }
            }
        }
    }

    #[test]
    fn bpddl_examples_are_idempotent() {
        let root = repo_root();
        let stdlib = std::fs::read_to_string(root.join("stdlib/contact.bpddl")).expect("stdlib/contact.bpddl");
        let out = check_invariants("contact.bpddl", &stdlib, 80);
        // The stdlib is already written in the canonical style.
        assert_eq!(out, stdlib);
        let doc = std::fs::read_to_string(root.join("docs/language.md")).expect("docs/language.md");
        let mut blocks = 0;
        for block in doc.split("```pddl").skip(1) {
            let code = block.split("```").next().unwrap_or("");
            // Some examples elide parts with `...`, which is not BPDDL.
            let code = if format_source(code, &FormatOptions::default()).is_ok() { code.to_string() } else { code.replace("...", "") };
            assert!(format_source(&code, &FormatOptions::default()).is_ok(), "docs example does not parse:\n{code}");
            blocks += 1;
            for width in [80, 30] {
                check_invariants("language.md block", &code, width);
            }
        }
        assert!(blocks >= 4, "expected the pddl examples of docs/language.md");
    }

    // --- refusal and robustness -----------------------------------------

    #[test]
    fn mutated_ipc_files_never_panic() {
        // Delete or duplicate one byte at many places: the result is either
        // refused (syntax error) or formatted with every invariant intact.
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        for f in ipc_files().iter().step_by(4) {
            let text = std::fs::read_to_string(f).expect("readable benchmark");
            for _ in 0..8 {
                seed ^= seed << 13;
                seed ^= seed >> 7;
                seed ^= seed << 17;
                let at = (seed as usize) % text.len().max(1);
                if !text.is_char_boundary(at) || !text.is_char_boundary(at + 1) {
                    continue;
                }
                let mutated = if seed & 1 == 0 { format!("{}{}", &text[..at], &text[at + 1..]) } else { format!("{}{}", &text[..at + 1], &text[at..]) };
                if format_source(&mutated, &FormatOptions::default()).is_ok() {
                    check_invariants(&format!("{} mutated at {at}", f.display()), &mutated, 80);
                }
            }
        }
    }

    #[test]
    fn files_with_syntax_errors_are_refused() {
        for bad in ["(define (domain d)", "(a))", "(a $ b)", "(p \"unterminated)"] {
            match format_source(bad, &FormatOptions::default()) {
                Err(FormatError::Syntax(d)) => assert!(!d.is_empty()),
                Ok(s) => panic!("{bad:?} was formatted to {s:?}"),
            }
        }
        let deep = format!("{}{}", "(".repeat(300), ")".repeat(300));
        assert!(format_source(&deep, &FormatOptions::default()).is_err());
    }

    #[test]
    fn empty_and_comment_only_files() {
        assert_eq!(fmt(""), "\n");
        assert_eq!(fmt("  \n\n "), "\n");
        assert_eq!(fmt("; a\n\n\n; b   \n"), "; a\n\n; b\n");
        assert_eq!(fmt("(a)\n\n\n(b) ; c\n; d\n"), "(a)\n\n(b) ; c\n; d\n");
    }

    #[test]
    fn odd_options_do_not_panic() {
        let text = "(define (domain d) (:action a :parameters (?x - t) :precondition (and (p ?x) (q ?x)) :effect (not (p ?x))))";
        for (width, indent) in [(0, 0), (1, 7), (10, 2), (1000, 2)] {
            let opts = FormatOptions { width, indent };
            let out = format_source(text, &opts).expect("valid input");
            assert_eq!(shape(&out), shape(text));
            assert_eq!(format_source(&out, &opts).expect("valid output"), out);
        }
    }

    /// A small deterministic generator of s-expressions with comments,
    /// blank lines and odd spacing everywhere.
    #[test]
    fn random_inputs_keep_every_invariant() {
        struct Rng(u64);
        impl Rng {
            fn next(&mut self, n: u64) -> u64 {
                self.0 ^= self.0 << 13;
                self.0 ^= self.0 >> 7;
                self.0 ^= self.0 << 17;
                self.0 % n.max(1)
            }
        }
        const ATOMS: &[&str] = &[
            "and",
            "or",
            "not",
            "forall",
            "exists",
            "when",
            "then",
            "define",
            "domain",
            ":action",
            ":parameters",
            ":precondition",
            ":effect",
            ":types",
            ":objects",
            ":init",
            ":goal",
            ":precondition-level",
            "2",
            "-",
            "-1",
            "?x",
            "?y",
            "object",
            "a-long-name-for-a-thing",
            "=",
            ">=",
            "\"str\"",
            "On-Table",
            ":derived",
            ":behavior",
            "increase",
        ];
        fn space(r: &mut Rng, s: &mut String, n: &mut usize) {
            match r.next(10) {
                0 => s.push_str("\n\n\n"),
                1 => s.push('\n'),
                2 => {
                    *n += 1;
                    s.push_str(&format!(" ; c{n}\n"));
                }
                3 => {
                    *n += 1;
                    s.push_str(&format!("\n  ;; own {n}\n"));
                }
                _ => s.push(' '),
            }
        }
        fn gen(r: &mut Rng, depth: u32, s: &mut String, n: &mut usize) {
            if depth == 0 || r.next(3) == 0 {
                s.push_str(ATOMS[r.next(ATOMS.len() as u64) as usize]);
                return;
            }
            s.push('(');
            if r.next(4) == 0 {
                space(r, s, n);
            }
            let len = r.next(7);
            for i in 0..len {
                if i > 0 {
                    space(r, s, n);
                }
                gen(r, depth - 1, s, n);
            }
            if r.next(4) == 0 {
                space(r, s, n);
            }
            s.push(')');
        }
        let mut r = Rng(0x9e37_79b9_7f4a_7c15);
        let cases: usize = std::env::var("FMT_RANDOM_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(400);
        for case in 0..cases {
            let mut s = String::new();
            let mut n = 0;
            for _ in 0..1 + r.next(3) {
                gen(&mut r, 6, &mut s, &mut n);
                space(&mut r, &mut s, &mut n);
            }
            let width = [80, 30, 12][case % 3];
            check_invariants(&format!("random case {case}:\n{s}"), &s, width);
        }
    }

    // --- layout -----------------------------------------------------------

    #[test]
    fn short_lists_are_flat_and_spelling_is_kept() {
        assert_eq!(fmt("(  On-Table   ?X\n  B )"), "(On-Table ?X B)\n");
        assert_eq!(fmt("(=  (total-cost)  -1.5)"), "(= (total-cost) -1.5)\n");
        assert_eq!(fmt("(- ?x 1)"), "(- ?x 1)\n");
        assert_eq!(fmt("()"), "()\n");
    }

    #[test]
    fn domain_layout() {
        let text = "(define (domain blocks) (:requirements :strips :typing) (:types block table - item) \
                    (:predicates (on ?x - item ?y - item) (clear ?x - item)) \
                    (:action stack :parameters (?x - block ?y - block) \
                    :precondition (and (holding ?x) (clear ?y)) \
                    :effect (and (on ?x ?y) (not (holding ?x)) (not (clear ?y)) (clear ?x) (hand-empty))))";
        let expected = "\
(define (domain blocks)
  (:requirements :strips :typing)
  (:types block table - item)
  (:predicates (on ?x - item ?y - item) (clear ?x - item))
  (:action stack
    :parameters (?x - block ?y - block)
    :precondition (and (holding ?x) (clear ?y))
    :effect (and
      (on ?x ?y)
      (not (holding ?x))
      (not (clear ?y))
      (clear ?x)
      (hand-empty))))
";
        assert_eq!(fmt(text), expected);
    }

    #[test]
    fn define_and_actions_always_break() {
        assert_eq!(fmt("(define (domain d) (:predicates (p)))"), "(define (domain d)\n  (:predicates (p)))\n");
        assert_eq!(
            fmt("(define (domain d) (:action a :parameters () :effect (p)))"),
            "(define (domain d)\n  (:action a\n    :parameters ()\n    :effect (p)))\n"
        );
        assert_eq!(fmt("(define (domain d))"), "(define (domain d))\n");
        assert_eq!(fmt("(:derived (above ?x ?y) (on ?x ?y))"), "(:derived (above ?x ?y)\n  (on ?x ?y))\n");
    }

    #[test]
    fn problem_layout() {
        let text = "(define (problem p1) (:domain blocks) (:objects a b c d e f g h i j k l m n o p q r s t u v w x y z - block t1 - table) \
                    (:init (on a b) (clear a)) (:goal (and (on a b) (on b c) (on c d) (on d e) (on e f) (on f g) (on g h) (on h i))))";
        let expected = "\
(define (problem p1)
  (:domain blocks)
  (:objects
    a b c d e f g h i j k l m n o p q r s t u v w x y z - block
    t1 - table)
  (:init (on a b) (clear a))
  (:goal (and
    (on a b)
    (on b c)
    (on c d)
    (on d e)
    (on e f)
    (on f g)
    (on g h)
    (on h i))))
";
        assert_eq!(fmt(text), expected);
    }

    #[test]
    fn long_typed_groups_wrap_without_a_dash_at_line_start() {
        let text = "(:objects aaaa bbbb cccc dddd eeee ffff gggg - some-type hhhh - other)";
        let out = fmt_with(text, 30);
        assert_eq!(out, "(:objects\n  aaaa bbbb cccc dddd eeee\n  ffff gggg - some-type\n  hhhh - other)\n");
        let out = fmt_with("(:types a b c d - a-very-long-type-name)", 20);
        assert_eq!(out, "(:types\n  a b c\n  d - a-very-long-type-name)\n");
        for line in fmt_with("(:constants x1 x2 x3 x4 x5 - tt x6 - uu x7 x8 - vv)", 12).lines() {
            assert!(!line.trim_start().starts_with('-'), "{line}");
        }
    }

    #[test]
    fn untyped_sections_put_items_one_per_line() {
        let text = "(:requirements :strips :typing :negative-preconditions :disjunctive-preconditions :equality)";
        assert_eq!(fmt(text), "(:requirements\n  :strips :typing :negative-preconditions :disjunctive-preconditions :equality)\n");
    }

    #[test]
    fn long_predicate_and_parameter_lists() {
        assert_eq!(
            fmt_with("(:predicates (connected ?from - location ?to - location ?via - road))", 40),
            "(:predicates\n  (connected ?from - location\n    ?to - location\n    ?via - road))\n"
        );
        assert_eq!(
            fmt_with("(:action a :parameters (?from - location ?to - location ?v - vehicle) :effect (p))", 40),
            "(:action a\n  :parameters (?from - location\n               ?to - location\n               ?v - vehicle)\n  :effect (p))\n"
        );
    }

    #[test]
    fn behavior_layout() {
        let text = ";; Open a cabinet door that nothing blocks.
(:behavior open-cabinet-door
  :parameters (?d - door)
  :precondition (and (is-closed ?d) (visible ?d))
  :precondition-level 2 (not (exists (?o - item) (blocking ?o ?d)))
  :effect (and (is-open ?d) (not (is-closed ?d)))
  :body (then (close) (push ?d) (open)))
";
        assert_eq!(fmt(text), text);
        let narrow = fmt_with(text, 40);
        let expected = ";; Open a cabinet door that nothing blocks.
(:behavior open-cabinet-door
  :parameters (?d - door)
  :precondition (and
    (is-closed ?d)
    (visible ?d))
  :precondition-level 2 (not
    (exists (?o - item)
      (blocking ?o ?d)))
  :effect (and
    (is-open ?d)
    (not (is-closed ?d)))
  :body (then (close) (push ?d) (open)))
";
        assert_eq!(narrow, expected);
    }

    #[test]
    fn compound_formulas_break_one_argument_per_line() {
        let text = "(forall (?b - block) (when (and (on ?b ?x) (clear ?b)) (and (not (on ?b ?x)) (on-table ?b))))";
        let expected = "\
(forall (?b - block)
  (when
    (and (on ?b ?x) (clear ?b))
    (and (not (on ?b ?x)) (on-table ?b))))
";
        assert_eq!(fmt_with(text, 44), expected);
        assert_eq!(fmt_with("(imply (a-long-atom ?x) (another-long-atom ?y))", 30), "(imply\n  (a-long-atom ?x)\n  (another-long-atom ?y))\n");
    }

    #[test]
    fn other_lists_keep_head_and_first_argument() {
        assert_eq!(fmt_with("(increase (total-cost) (road-length ?from ?to))", 30), "(increase (total-cost)\n  (road-length ?from ?to))\n");
        assert_eq!(fmt_with("(f ?a ?b ?c)", 8), "(f ?a\n  ?b\n  ?c)\n");
    }

    #[test]
    fn closing_parens_count_toward_the_width() {
        // 19 columns flat plus 2 closing parens: 21 does not fit in 20.
        let out = fmt_with("(a (b (c d e f g h i j)))", 20);
        assert!(out.lines().all(|l| l.chars().count() <= 20), "{out}");
    }

    // --- comments and blank lines ------------------------------------------

    #[test]
    fn own_line_comments_stay_on_their_line_before_the_next_element() {
        let text = "(define (domain d)\n; about predicates\n(:predicates (p) ; the p\n (q))\n   ;; the action\n(:action a :parameters () :effect (p)))";
        let expected = "\
(define (domain d)
  ; about predicates
  (:predicates
    (p) ; the p
    (q))
  ;; the action
  (:action a
    :parameters ()
    :effect (p)))
";
        assert_eq!(fmt(text), expected);
    }

    #[test]
    fn trailing_comments_stay_after_their_element() {
        let text = "(:action a\n :parameters (?x) ; one param\n :precondition ; none really\n (and (p ?x) (q ?x)) :effect (and (r ?x) ; first\n (s ?x)))";
        let expected = "\
(:action a
  :parameters (?x) ; one param
  :precondition ; none really
    (and (p ?x) (q ?x))
  :effect (and
    (r ?x) ; first
    (s ?x)))
";
        assert_eq!(fmt(text), expected);
    }

    #[test]
    fn comments_before_a_closing_paren_force_it_onto_its_own_line() {
        assert_eq!(fmt("(:init (a) (b) ; last\n)"), "(:init\n  (a)\n  (b) ; last\n)\n");
        assert_eq!(fmt("(:init (a)\n ; (b) commented out\n)"), "(:init\n  (a)\n  ; (b) commented out\n)\n");
        assert_eq!(
            fmt("(define (domain d) (:action a :effect (and (p) ; c\n)))"),
            "(define (domain d)\n  (:action a\n    :effect (and\n      (p) ; c\n    )))\n"
        );
        assert_eq!(fmt("(; after paren\na b)"), "(\n  ; after paren\n  a b)\n");
        assert_eq!(fmt("(\n; nothing else\n)"), "(\n  ; nothing else\n)\n");
    }

    #[test]
    fn a_list_with_a_comment_is_never_flat() {
        assert_eq!(fmt("(and (a) ; x\n (b))"), "(and\n  (a) ; x\n  (b))\n");
        assert_eq!(fmt("(and (a)\n;x\n(b))"), "(and\n  (a)\n  ;x\n  (b))\n");
    }

    #[test]
    fn blank_lines_are_kept_collapsed_and_never_after_open_or_before_close() {
        let text = "(define (domain d)\n\n\n  (:requirements :strips)\n\n\n\n  (:predicates (p)\n\n (q))\n\n  (:action a :effect (p))\n\n)\n";
        let expected = "\
(define (domain d)

  (:requirements :strips)

  (:predicates
    (p)

    (q))

  (:action a
    :effect (p)))
";
        assert_eq!(fmt(text), expected);
        // A blank line inside a flat-sized list breaks it to keep the line.
        assert_eq!(fmt("(:init (a)\n\n(b))"), "(:init\n  (a)\n\n  (b))\n");
        // ...but one where no line starts (before a pair's value) is dropped.
        assert_eq!(fmt("(:action a :effect\n\n(p))"), "(:action a\n  :effect (p))\n");
    }

    #[test]
    fn comments_and_blank_lines_between_top_level_forms() {
        let text = ";;; header\n\n(define (problem p) (:domain d)) ; end\n\n\n;; footer\n";
        assert_eq!(fmt(text), ";;; header\n\n(define (problem p)\n  (:domain d)) ; end\n\n;; footer\n");
    }

    #[test]
    fn crlf_input() {
        let text = "; c\r\n(define (domain d)\r\n  (:predicates (p)))\r\n";
        assert_eq!(fmt(text), "; c\n(define (domain d)\n  (:predicates (p)))\n");
    }
}
