//! Verification against demos as salsa queries, on top of the compiler's
//! incremental database (`bladec_compiler::db`): what the language server
//! runs on every edit of a domain.
//!
//! - [`demo_findings`]: Algorithm 1 of a domain file against a [`DemoSet`]
//!   (the demos found beside the domain or named in `bladec.toml`; one
//!   [`DemoFile`] input per file, parsed by [`parse_demo_file`]).
//!
//! A domain edit re-runs the domain's analysis and with it the
//! verification, which reuses the cached demo parses: demo files are parsed
//! again only when their text is set anew.

use crate::findings::{parse_file_demos, summarize, Place, Summary};
use crate::verify::Options;
use crate::{DemoError, DemoTrace};
use bladec_compiler::db::{analysis, SourceFile, Workspace};
use std::sync::Arc;

/// One demo file (`.json`: one demo; `.jsonl`: one per line).
#[salsa::input(debug)]
pub struct DemoFile {
    #[returns(ref)]
    pub path: String,
    #[returns(ref)]
    pub text: String,
}

/// The demos a domain is verified against, and how (`bladec verify`'s
/// `--threshold` and `--no-primitives`).
#[salsa::input(debug)]
pub struct DemoSet {
    #[returns(ref)]
    pub files: Vec<DemoFile>,
    pub threshold: f64,
    pub primitives: bool,
}

/// The demos of one file, each with its JSONL line (`None` in a `.json` file).
pub type ParsedDemos = Vec<(Option<u32>, Result<DemoTrace, DemoError>)>;

#[salsa::tracked(no_eq)]
pub fn parse_demo_file(db: &dyn salsa::Database, file: DemoFile) -> Arc<ParsedDemos> {
    Arc::new(parse_file_demos(file.text(db), file.path(db).ends_with(".jsonl")))
}

/// Algorithm 1 of `domain` over `demos`; `None` while the domain file has
/// errors (as `bladec verify` refuses such a domain). Demos that do not
/// parse are left out here (the caller reports them from
/// [`parse_demo_file`]); those that do not fit the domain are in
/// `skipped`.
#[salsa::tracked(no_eq)]
pub fn demo_findings(db: &dyn salsa::Database, ws: Workspace, domain: SourceFile, demos: DemoSet) -> Option<Arc<Summary>> {
    let a = analysis(db, ws, domain);
    let id = domain.file(db);
    if a.diagnostics.iter().any(|d| d.is_error() && d.primary.span.file == id) {
        return None;
    }
    let ir = a.domain.as_ref()?;
    let parsed: Vec<Arc<ParsedDemos>> = demos.files(db).iter().map(|&f| parse_demo_file(db, f)).collect();
    let all =
        parsed.iter().enumerate().flat_map(|(i, p)| p.iter().filter_map(move |(line, r)| r.as_ref().ok().map(|d| (Place { file: i as u32, line: *line }, d))));
    Some(Arc::new(summarize(ir, all, &Options { primitives: demos.primitives(db) }, demos.threshold(db))))
}

#[cfg(test)]
mod tests {
    use super::*;
    use bladec_compiler::db::Database;
    use bladec_grammar::FileId;
    use salsa::Setter;

    const DOMAIN: &str = "(define (domain d) (:predicates (p ?x) (q ?x))\n (:action a :parameters (?x) :precondition (p ?x) :effect (q ?x)))\n";
    const PROBLEM: &str = "(define (problem t) (:domain d) (:objects o) (:init (p o)) (:goal (q o)))\n";

    fn setup(db: &Database) -> (Workspace, SourceFile, SourceFile) {
        let d = SourceFile::new(db, FileId(1), "w/domain.pddl".into(), DOMAIN.into());
        let p = SourceFile::new(db, FileId(2), "w/p1.pddl".into(), PROBLEM.into());
        (Workspace::new(db, vec![d, p]), d, p)
    }

    #[test]
    fn a_domain_edit_reverifies_without_reparsing_demos() {
        let mut db = Database::with_log();
        let (ws, d, _p) = setup(&db);
        let demo = r#"{"id":"x","frames":2,"objects":{"o":"object"},"init":["(p o)"],"segments":[{"behavior":"a","args":["o"],"start":0,"end":1}]}"#;
        let f = DemoFile::new(&db, "w/demos/x.json".into(), demo.into());
        let set = DemoSet::new(&db, vec![f], 0.2, true);
        let s = demo_findings(&db, ws, d, set).expect("a clean domain is verified");
        assert_eq!((s.demos, s.behaviors[0].stat.erroneous), (1, 0));
        db.take_log();
        // Requiring `(not (p ?x))` contradicts the demo's init.
        d.set_text(&mut db).to(DOMAIN.replace(":precondition (p ?x)", ":precondition (not (p ?x))"));
        let s = demo_findings(&db, ws, d, set).expect("verified");
        assert_eq!(s.behaviors[0].stat.erroneous, 1);
        assert_eq!(s.behaviors[0].examples[0].finding.literal, "(not (p o))");
        let log = db.take_log().join("\n");
        assert!(log.contains("demo_findings"), "{log}");
        assert!(!log.contains("parse_demo_file"), "the demo is not parsed again:\n{log}");
        // A domain with errors is not verified.
        d.set_text(&mut db).to(DOMAIN.replace(":precondition (p ?x)", ":precondition (r ?x)"));
        assert!(demo_findings(&db, ws, d, set).is_none());
    }
}
