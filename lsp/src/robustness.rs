//! Property tests: every feature answers on arbitrary text at arbitrary
//! positions (mutated real files and token soup), without panicking.

use crate::world::World;
use crate::{actions, complete, demos, diagnostics, hover, nav, outline, search, tokens};
use bladec_demo::db::{DemoFile, DemoSet};
use lsp_types::{Position, Range, Url};
use proptest::prelude::*;

const CALVIN: &str = include_str!("../../domains/calvin/domain.bpddl");
const TASK: &str = include_str!("../../domains/calvin/problems/task4.bpddl");
const DEMO: &str = include_str!("../../domains/calvin/demos/task4-001.json");

fn exercise(domain: &str, problem: &str, offsets: &[usize]) {
    let mut w = World::new();
    let (Ok(du), Ok(pu)) = (Url::parse("file:///ws/domain.bpddl"), Url::parse("file:///ws/problems/p.bpddl")) else {
        return;
    };
    let d = w.set(&du, domain.to_string());
    let p = w.set(&pu, problem.to_string());
    // The domain is verified against a shipped demo and a cut-off copy.
    let files = vec![
        DemoFile::new(&w.db, "/ws/demos/a.json".into(), DEMO.into()),
        DemoFile::new(&w.db, "/ws/demos/b.jsonl".into(), DEMO[..DEMO.len() / 2].replace('\n', " ")),
    ];
    let set = DemoSet::new(&w.db, files, 0.2, true);
    w.demos.insert(d, Some(demos::Setup { set, paths: vec!["/ws/demos/a.json".into(), "/ws/demos/b.jsonl".into()] }));
    let _ = search::symbols(&w, "a");
    for i in [d, p] {
        let _ = diagnostics::for_file(&w, i);
        let _ = demos::diagnostics(&w, i);
        let _ = outline::outline(&w, i);
        let _ = tokens::tokens(&w, i);
        let whole = Range { start: Position::new(0, 0), end: Position::new(u32::MAX, 0) };
        let _ = actions::actions(&w, i, whole);
        let len = w.text(i).len();
        for &o in offsets {
            let off = (o % (len + 1)) as u32;
            let _ = hover::hover(&w, i, off);
            let _ = nav::definition(&w, i, off);
            let _ = nav::references(&w, i, off, true);
            let _ = nav::prepare(&w, i, off);
            let _ = nav::rename(&w, i, off, "renamed");
            let _ = nav::rename(&w, i, off, "?renamed");
            let _ = complete::complete(&w, i, off, true);
        }
    }
}

fn mutate(base: &str, cuts: &[(usize, usize, String)]) -> String {
    let mut s = base.to_string();
    for (at, del, ins) in cuts {
        let mut a = at % (s.len() + 1);
        while !s.is_char_boundary(a) {
            a -= 1;
        }
        let mut b = (a + del).min(s.len());
        while !s.is_char_boundary(b) {
            b -= 1;
        }
        s.replace_range(a..b.max(a), ins);
    }
    s
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn features_survive_mutated_files(
        cuts in prop::collection::vec((any::<usize>(), 0usize..40, "[()?:a-z \\-\\n;é0-9]{0,12}"), 1..6),
        offsets in prop::collection::vec(any::<usize>(), 8),
    ) {
        exercise(&mutate(CALVIN, &cuts), &mutate(TASK, &cuts), &offsets);
    }

    #[test]
    fn features_survive_token_soup(
        text in "(\\(|\\)|:[a-z]+|\\?[a-z]|[a-z]+|-|define|domain|problem|:predicates|:behavior|:body|:init|:goal| |\\n){0,80}",
        offsets in prop::collection::vec(any::<usize>(), 8),
    ) {
        exercise(&text, &text, &offsets);
    }
}
