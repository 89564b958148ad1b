//! Helpers shared by the planner's integration tests: checking PDDL texts
//! into IR, finding the shared IPC benchmarks, solving grounded tasks, and
//! writing random propositional STRIPS actions over `p0..p7` as PDDL.

#![allow(dead_code)]

use bladec_compiler::ir::{Domain, Problem};
use bladec_compiler::{check, FileId, Input};
use bladec_planner::{Algorithm, Budget, Config, HeuristicKind, Status, Task};
use std::path::{Path, PathBuf};

/// The IR of a domain and one problem; panics with the diagnostics if they
/// do not check.
pub fn load(domain: &str, problem: &str) -> (Domain, Problem) {
    let analysis = check(Input { file: FileId(0), text: domain }, &[Input { file: FileId(1), text: problem }]);
    let errors: Vec<String> = analysis.diagnostics.iter().filter(|d| d.is_error()).map(|d| d.message.clone()).collect();
    assert!(errors.is_empty(), "does not check: {errors:?}\n{domain}\n{problem}");
    (analysis.domain.expect("a domain"), analysis.problems.into_iter().next().expect("a problem"))
}

/// `../shared/benchmarks/ipc` beside the repository, or `$BLADEC_IPC_DIR`.
pub fn ipc_dir() -> PathBuf {
    match std::env::var_os("BLADEC_IPC_DIR") {
        Some(d) => PathBuf::from(d),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/benchmarks/ipc"),
    }
}

/// The IR of IPC problem `problem` (e.g. `p01`) of `domain`; panics if the
/// benchmarks are missing, so that no test passes without its data.
pub fn ipc(domain: &str, problem: &str) -> (Domain, Problem) {
    let dir = ipc_dir().join(domain);
    let read = |name: &str| {
        std::fs::read_to_string(dir.join(name))
            .unwrap_or_else(|e| panic!("{}/{name}: {e} (the IPC benchmarks are expected at ../shared/benchmarks/ipc or $BLADEC_IPC_DIR)", dir.display()))
    };
    load(&read("domain.pddl"), &read(&format!("{problem}.pddl")))
}

/// The problems (`pNN` stems) of an IPC domain, in version order.
pub fn ipc_problems(domain: &str) -> Vec<String> {
    let dir = ipc_dir().join(domain);
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.starts_with('p') && n.ends_with(".pddl") && !n.contains("domain"))
        .map(|n| n.trim_end_matches(".pddl").to_string())
        .collect();
    names.sort_by_key(|n| (n.len(), n.clone()));
    names
}

/// The cost of an optimal plan (A* with the blind heuristic), or `None`
/// when the task is proven unsolvable.
pub fn optimal_cost(task: &Task) -> Option<u64> {
    let config = Config { algorithm: Algorithm::Astar, heuristic: HeuristicKind::Blind, ..Config::default() };
    let solution = bladec_planner::solve(task, &config, &Budget::unlimited());
    match &solution.status {
        Status::Solved(_) => solution.cost(task),
        Status::Unsolvable => None,
        other => panic!("A* stopped with {other:?}"),
    }
}

/// A random propositional action over the facts `p0..p7`: each field is a
/// bit mask of fact indices (positive and negative preconditions, adds,
/// deletes).
#[derive(Clone, Debug)]
pub struct Action {
    pub pre: u8,
    pub neg: u8,
    pub add: u8,
    pub del: u8,
}

/// The literals of `mask` over the first `props` facts, each with a leading
/// space (`" (p0) (p3)"`, or negated `" (not (p0))"`).
pub fn lits(mask: u8, props: usize, negated: bool) -> String {
    (0..props).filter(|i| mask & (1 << i) != 0).map(|i| if negated { format!(" (not (p{i}))") } else { format!(" (p{i})") }).collect()
}
