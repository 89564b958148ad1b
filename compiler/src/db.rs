//! The incremental form of the pipeline: salsa queries keyed by file.
//!
//! Inputs are [`SourceFile`] (one text, set by the caller on every edit) and
//! [`Workspace`] (the set of files that may link to each other). Queries,
//! from the text up:
//!
//! - [`parse_file`]: one file's AST and syntax diagnostics;
//! - [`header`]: what a file defines (its domain's name, the domains its
//!   problems name). Salsa backdates it when an edit leaves it unchanged,
//!   so editing a behavior never re-runs the linking below;
//! - [`domain_for`] / [`problems_of`]: the links of a workspace, a problem's
//!   `(:domain X)` resolved to the file defining domain X;
//! - [`analysis`]: [`check_parsed`] on a domain file and its problems, the
//!   same function `bladec check DOMAIN PROBLEM...` ends in, fed from the
//!   cached parses;
//! - [`file_diagnostics`]: what an editor shows for one file.
//!
//! An edit to one file re-parses only that file; only the analysis of the
//! domain it belongs to re-runs. Verification against demos builds on these
//! queries in `bladec-demo`'s `db` module.

use crate::analysis::{check_parsed, Analysis, ParsedInput};
use bladec_grammar::ast::Document;
use bladec_grammar::{parse, Diagnostic, FileId};
use std::sync::{Arc, Mutex};

/// The database: salsa's storage plus an optional log of the queries that
/// ran (tests and benchmarks use it to see what an edit re-computed).
#[salsa::db]
#[derive(Clone, Default)]
pub struct Database {
    storage: salsa::Storage<Self>,
    log: Option<Arc<Mutex<Vec<String>>>>,
}

#[salsa::db]
impl salsa::Database for Database {}

impl Database {
    /// A database that records the name of every query it executes.
    pub fn with_log() -> Self {
        let log = Arc::new(Mutex::new(Vec::new()));
        let sink = log.clone();
        let storage = salsa::Storage::new(Some(Box::new(move |event: salsa::Event| {
            if let salsa::EventKind::WillExecute { database_key } = event.kind {
                if let Ok(mut l) = sink.lock() {
                    l.push(format!("{database_key:?}"));
                }
            }
        })));
        Database { storage, log: Some(log) }
    }

    /// The queries executed since the last call (empty without a log).
    pub fn take_log(&self) -> Vec<String> {
        self.log.as_ref().and_then(|l| l.lock().ok().map(|mut l| std::mem::take(&mut *l))).unwrap_or_default()
    }
}

/// One source text. `path` is what the caller calls it (a path or URI); it
/// is used only to pick the nearest of several same-named domains.
#[salsa::input(debug)]
pub struct SourceFile {
    pub file: FileId,
    #[returns(ref)]
    pub path: String,
    #[returns(ref)]
    pub text: String,
}

/// The files that may link to each other (the editor's workspace folders
/// plus the open documents).
#[salsa::input(debug)]
pub struct Workspace {
    #[returns(ref)]
    pub files: Vec<SourceFile>,
}

#[derive(Debug, PartialEq)]
pub struct ParsedFile {
    pub documents: Vec<Document>,
    pub diagnostics: Vec<Diagnostic>,
}

// `no_eq`: after a text change the tree almost never compares equal (its
// spans move), so comparing it with the old one would only cost time;
// `header` below is where unchanged results stop the re-computation.
#[salsa::tracked(no_eq)]
pub fn parse_file(db: &dyn salsa::Database, file: SourceFile) -> Arc<ParsedFile> {
    let parsed = parse(file.file(db), file.text(db));
    Arc::new(ParsedFile { documents: parsed.documents, diagnostics: parsed.diagnostics })
}

/// What a file defines, names lowercased (PDDL names are case-insensitive).
#[derive(Clone, Debug, Default, PartialEq, Eq, Hash)]
pub struct Header {
    /// The name of the file's first domain.
    pub domain: Option<String>,
    /// The domain named by each problem of the file, in order.
    pub problem_domains: Vec<Option<String>>,
}

#[salsa::tracked]
pub fn header(db: &dyn salsa::Database, file: SourceFile) -> Header {
    let mut h = Header::default();
    for doc in &parse_file(db, file).documents {
        match doc {
            Document::Domain(d) if h.domain.is_none() => h.domain = Some(d.name.text.to_ascii_lowercase()),
            Document::Problem(p) => h.problem_domains.push(p.domain.as_ref().map(|n| n.text.to_ascii_lowercase())),
            _ => {}
        }
    }
    h
}

/// How many leading path components two paths share (to prefer the domain
/// closest to a problem when several files define the same domain name).
fn closeness(a: &str, b: &str) -> usize {
    a.split(['/', '\\']).zip(b.split(['/', '\\'])).take_while(|(x, y)| x == y).count()
}

/// The file whose analysis covers `file`: the file itself when it defines a
/// domain, else the file defining the domain its first problem names.
#[salsa::tracked]
pub fn domain_for(db: &dyn salsa::Database, ws: Workspace, file: SourceFile) -> Option<SourceFile> {
    let h = header(db, file);
    if h.domain.is_some() {
        return Some(file);
    }
    let wanted = h.problem_domains.iter().flatten().next()?;
    let path = file.path(db);
    ws.files(db)
        .iter()
        .copied()
        .filter(|&f| f != file && header(db, f).domain.as_ref() == Some(wanted))
        .max_by_key(|&f| (closeness(f.path(db), path), std::cmp::Reverse(f.file(db))))
}

/// The problem files (other than the domain's own file) linked to `domain`.
#[salsa::tracked]
pub fn problems_of(db: &dyn salsa::Database, ws: Workspace, domain: SourceFile) -> Vec<SourceFile> {
    ws.files(db).iter().copied().filter(|&f| f != domain && header(db, f).domain.is_none() && domain_for(db, ws, f) == Some(domain)).collect()
}

/// `bladec check` on a domain file and its linked problems (`no_eq` for
/// the same reason as `parse_file`).
#[salsa::tracked(no_eq)]
pub fn analysis(db: &dyn salsa::Database, ws: Workspace, domain: SourceFile) -> Arc<Analysis> {
    let parsed_domain = parse_file(db, domain);
    let problems = problems_of(db, ws, domain);
    let parsed: Vec<(FileId, Arc<ParsedFile>)> = problems.iter().map(|&p| (p.file(db), parse_file(db, p))).collect();
    let inputs: Vec<ParsedInput> = parsed.iter().map(|(file, p)| ParsedInput { file: *file, documents: &p.documents, diagnostics: &p.diagnostics }).collect();
    let domain_input = ParsedInput { file: domain.file(db), documents: &parsed_domain.documents, diagnostics: &parsed_domain.diagnostics };
    Arc::new(check_parsed(domain_input, &inputs))
}

/// The diagnostics of one file: those of its domain's analysis that lie in
/// it, or only its syntax diagnostics when no domain is found.
#[salsa::tracked]
pub fn file_diagnostics(db: &dyn salsa::Database, ws: Workspace, file: SourceFile) -> Arc<Vec<Diagnostic>> {
    let id = file.file(db);
    match domain_for(db, ws, file) {
        Some(domain) => Arc::new(analysis(db, ws, domain).diagnostics.iter().filter(|d| d.primary.span.file == id).cloned().collect()),
        None => Arc::new(parse_file(db, file).diagnostics.clone()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{check, Input};
    use salsa::Setter;

    const DOMAIN: &str = "(define (domain d) (:predicates (p ?x) (q ?x))\n (:action a :parameters (?x) :precondition (p ?x) :effect (q ?x)))\n";
    const PROBLEM: &str = "(define (problem t) (:domain d) (:objects o) (:init (p o)) (:goal (q o)))\n";

    fn setup(db: &Database) -> (Workspace, SourceFile, SourceFile) {
        let d = SourceFile::new(db, FileId(1), "w/domain.pddl".into(), DOMAIN.into());
        let p = SourceFile::new(db, FileId(2), "w/p1.pddl".into(), PROBLEM.into());
        (Workspace::new(db, vec![d, p]), d, p)
    }

    #[test]
    fn agrees_with_check() {
        let mut db = Database::default();
        let (ws, d, p) = setup(&db);
        let text = PROBLEM.replace("(q o)", "(r o)");
        p.set_text(&mut db).to(text.clone());
        let cli = check(Input { file: FileId(1), text: DOMAIN }, &[Input { file: FileId(2), text: &text }]);
        assert!(cli.error_count() > 0);
        let mut ours: Vec<Diagnostic> = file_diagnostics(&db, ws, d).to_vec();
        ours.extend(file_diagnostics(&db, ws, p).iter().cloned());
        assert_eq!(ours, cli.diagnostics);
    }

    #[test]
    fn a_problem_edit_does_not_reparse_the_domain() {
        let mut db = Database::with_log();
        let (ws, _d, p) = setup(&db);
        assert!(file_diagnostics(&db, ws, p).is_empty());
        db.take_log();
        p.set_text(&mut db).to(PROBLEM.replace("(p o)", "(p o) (q o)"));
        let _ = file_diagnostics(&db, ws, p);
        let log = db.take_log().join("\n");
        assert!(log.contains("analysis"), "{log}");
        assert_eq!(log.matches("parse_file").count(), 1, "only the problem is parsed again:\n{log}");
    }

    #[test]
    fn a_body_edit_keeps_the_links() {
        let mut db = Database::with_log();
        let (ws, d, _p) = setup(&db);
        let _ = file_diagnostics(&db, ws, d);
        db.take_log();
        d.set_text(&mut db).to(DOMAIN.replace(":effect (q ?x)", ":effect (and (q ?x) (not (p ?x)))"));
        let _ = file_diagnostics(&db, ws, d);
        let log = db.take_log().join("\n");
        assert!(!log.contains("problems_of"), "the header was backdated:\n{log}");
        assert!(log.contains("analysis"), "{log}");
    }

    #[test]
    fn a_problem_finds_the_nearest_domain_of_its_name() {
        let db = Database::default();
        let far = SourceFile::new(&db, FileId(1), "a/domain.pddl".into(), DOMAIN.into());
        let near = SourceFile::new(&db, FileId(2), "b/domain.pddl".into(), DOMAIN.into());
        let p = SourceFile::new(&db, FileId(3), "b/problems/p.pddl".into(), PROBLEM.into());
        let ws = Workspace::new(&db, vec![far, near, p]);
        assert_eq!(domain_for(&db, ws, p), Some(near));
        assert_eq!(problems_of(&db, ws, far), vec![]);
        assert_eq!(problems_of(&db, ws, near), vec![p]);
    }
}
