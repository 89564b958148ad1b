//! Property tests standing in for a fuzzer (bounded, so they run in CI):
//! no input makes the front end panic, every diagnostic points inside its
//! file, generated well-formed domains check clean, and `fmt` keeps their
//! meaning. `PROPTEST_CASES` raises the case count for longer runs.

use bladec_compiler::fmt::{format_source, FormatOptions};
use bladec_compiler::{check, FileId, Input};
use bladec_tests::{ipc_suites, ir_without_spans, shipped_domains};
use proptest::prelude::*;

fn assert_sane(domain: &str, problem: Option<&str>) {
    let problems: Vec<Input> = problem.map(|t| Input { file: FileId(2), text: t }).into_iter().collect();
    let analysis = check(Input { file: FileId(1), text: domain }, &problems);
    for d in &analysis.diagnostics {
        let text = if d.primary.span.file == FileId(1) { domain } else { problem.unwrap_or("") };
        let s = d.primary.span;
        assert!(s.start <= s.end && (s.end as usize) <= text.len(), "span {s:?} outside the file for {d:?}");
        assert!(text.is_char_boundary(s.start as usize) && text.is_char_boundary(s.end as usize), "span {s:?} splits a character");
        assert!(!d.message.is_empty());
    }
    if let Ok(out) = format_source(domain, &FormatOptions::default()) {
        assert_eq!(format_source(&out, &FormatOptions::default()).ok().as_deref(), Some(out.as_str()), "fmt is not idempotent");
    }
}

/// Token soup drawn from PDDL's vocabulary plus junk.
fn pddl_soup() -> impl Strategy<Value = String> {
    let token = prop_oneof![
        Just("(".to_string()),
        Just(")".to_string()),
        Just("(".to_string()),
        Just(")".to_string()),
        prop::sample::select(vec![
            "define",
            "domain",
            "problem",
            ":domain",
            ":requirements",
            ":strips",
            ":types",
            "-",
            "either",
            ":constants",
            ":predicates",
            ":geometric-predicates",
            ":visibility-predicates",
            ":functions",
            ":action",
            ":behavior",
            ":mechanism",
            ":parameters",
            ":precondition",
            ":precondition-level",
            "2",
            "1",
            ":effect",
            ":body",
            "then",
            "grasp",
            "place",
            "move",
            "push",
            "open",
            "close",
            "and",
            "or",
            "not",
            "imply",
            "exists",
            "forall",
            "when",
            "=",
            "<=",
            "increase",
            "(total-cost)",
            ":derived",
            ":objects",
            ":init",
            ":goal",
            ":metric",
            "minimize",
            "primitives",
            ":primitive",
            ":shape",
            ":from",
            ":to",
        ])
        .prop_map(str::to_string),
        "[a-z]{1,6}".prop_map(|s| s),
        "\\?[a-z]{1,3}".prop_map(|s| s),
        "[0-9]{1,3}".prop_map(|s| s),
        Just("; comment\n".to_string()),
        Just("\n".to_string()),
        "[\\PC]{1,2}".prop_map(|s| s),
    ];
    prop::collection::vec(token, 0..200).prop_map(|ts| ts.join(" "))
}

/// Every IPC and shipped domain, read once per test process.
fn corpus() -> &'static [String] {
    static FILES: std::sync::OnceLock<Vec<String>> = std::sync::OnceLock::new();
    FILES.get_or_init(|| ipc_suites().into_iter().chain(shipped_domains()).map(|(d, _)| std::fs::read_to_string(d).expect("readable")).collect())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: std::env::var("PROPTEST_CASES").ok().and_then(|c| c.parse().ok()).unwrap_or(256), ..ProptestConfig::default() })]

    #[test]
    fn token_soup_never_panics(domain in pddl_soup(), problem in pddl_soup()) {
        assert_sane(&domain, Some(&problem));
    }

    #[test]
    fn arbitrary_text_never_panics(text in "\\PC{0,400}") {
        assert_sane(&text, None);
    }

    #[test]
    fn mutated_real_files_never_panic(pick in any::<prop::sample::Index>(), edits in prop::collection::vec((any::<prop::sample::Index>(), 0usize..40, 0u8..3), 1..6)) {
        let files = corpus();
        let mut text = files[pick.index(files.len())].clone();
        for (at, len, kind) in edits {
            let mut start = at.index(text.len().max(1)).min(text.len());
            while !text.is_char_boundary(start) { start -= 1; }
            let mut end = (start + len).min(text.len());
            while !text.is_char_boundary(end) { end -= 1; }
            let piece = text[start..end].to_string();
            match kind {
                0 => text.replace_range(start..end, ""),
                1 => text.insert_str(start, &piece),
                _ => text.insert(end, ')'),
            }
        }
        assert_sane(&text, None);
    }

    #[test]
    fn generated_strips_domains_check_clean_and_survive_fmt(
        arities in prop::collection::vec(0usize..3, 1..6),
        actions in prop::collection::vec((1usize..3, prop::collection::vec((any::<prop::sample::Index>(), any::<bool>(), any::<prop::sample::Index>()), 1..5)), 1..5),
    ) {
        let text = generated_domain(&arities, &actions);
        let (ir, errors) = ir_without_spans(&text, &[]);
        prop_assert_eq!(errors, 0, "generated domain has errors:\n{}", text);
        let formatted = format_source(&text, &FormatOptions { width: 40, indent: 2 }).expect("formats");
        let (ir2, _) = ir_without_spans(&formatted, &[]);
        prop_assert!(ir == ir2, "fmt changed the IR:\n{}\n---\n{}", text, formatted);
    }
}

/// One atom of a generated action: which predicate, negated, first argument.
type GenAtom = (prop::sample::Index, bool, prop::sample::Index);

/// A STRIPS domain with predicates `p0..` of the given arities and actions
/// whose atoms use only their own parameters.
fn generated_domain(arities: &[usize], actions: &[(usize, Vec<GenAtom>)]) -> String {
    let mut s = String::from("(define (domain gen) (:requirements :strips :negative-preconditions) (:types thing) (:predicates");
    for (i, a) in arities.iter().enumerate() {
        s.push_str(&format!(" (p{i}"));
        for j in 0..*a {
            s.push_str(&format!(" ?a{j} - thing"));
        }
        s.push(')');
    }
    s.push(')');
    for (k, (nparams, atoms)) in actions.iter().enumerate() {
        let params: Vec<String> = (0..*nparams).map(|i| format!("?x{i}")).collect();
        let mut pre = Vec::new();
        let mut eff = Vec::new();
        for (n, (p, negated, arg)) in atoms.iter().enumerate() {
            let pi = p.index(arities.len());
            let args: Vec<String> = (0..arities[pi]).map(|j| params[(arg.index(params.len()) + j) % params.len()].clone()).collect();
            let atom = if args.is_empty() { format!("(p{pi})") } else { format!("(p{pi} {})", args.join(" ")) };
            let lit = if *negated { format!("(not {atom})") } else { atom };
            if n % 2 == 0 {
                pre.push(lit)
            } else {
                eff.push(lit)
            }
        }
        // Use every parameter so that no warning about unused ones distracts.
        let typing: Vec<String> = params.iter().map(|p| format!("(not (= {p} {p}))")).collect();
        s.push_str(&format!(
            " (:action a{k} :parameters ({} - thing) :precondition (and {} (or {} (and))) :effect (and {}))",
            params.join(" "),
            pre.join(" "),
            typing.join(" "),
            eff.join(" ")
        ));
    }
    s.push(')');
    s
}
