//! Search algorithms over the grounded task, each documented in its module:
//!
//! | `--search` | module | complete | optimal |
//! |---|---|---|---|
//! | `ff`: enforced hill-climbing, then greedy best-first search | [`eager`] | yes | no |
//! | `ehc`: enforced hill-climbing alone | [`eager`] | no | no |
//! | `gbfs`: eager greedy best-first, alternating open lists | [`eager`] | yes | no |
//! | `astar`: A* with reopening | [`eager`] | yes | with an admissible heuristic |
//! | `lama`: lazy greedy best-first with h_FF and landmark count, preferred operators, boosting | [`lazy`] | yes | no |
//! | `iw1`, `iw2`: breadth-first search pruned by novelty | [`width`] | no | no |
//! | `bfws`: best-first width search | [`width`] | yes | no |
//! | `portfolio` (the default): `lama` and `bfws` interleaved | [`portfolio`] | yes | no |
//!
//! Dead ends (states from which the relaxed goal is unreachable) are
//! pruned by the searches that evaluate h_FF, which is safe: the delete
//! relaxation never loses a solution.

pub mod eager;
pub mod lazy;
pub mod portfolio;
pub(crate) mod space;
pub mod width;

use crate::heuristic::{HeuristicCosts, HeuristicKind, RelaxedCost};
use crate::limits::{Budget, LimitHit};
use crate::task::{OpId, Task};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Algorithm {
    Ff,
    Ehc,
    Gbfs,
    Astar,
    Lama,
    Iw1,
    Iw2,
    Bfws,
    /// The default: `lama` and `bfws` interleaved ([`portfolio`]).
    Portfolio,
}

impl Algorithm {
    /// Every algorithm, in the order `--search` lists them.
    pub const ALL: [Algorithm; 9] = [
        Algorithm::Portfolio,
        Algorithm::Ff,
        Algorithm::Ehc,
        Algorithm::Gbfs,
        Algorithm::Astar,
        Algorithm::Lama,
        Algorithm::Iw1,
        Algorithm::Iw2,
        Algorithm::Bfws,
    ];

    /// The algorithm `name` names (see [`Algorithm::name`]).
    pub fn from_name(name: &str) -> Option<Algorithm> {
        Algorithm::ALL.into_iter().find(|a| a.name() == name)
    }

    /// The name `--search` takes.
    pub fn name(self) -> &'static str {
        match self {
            Algorithm::Ff => "ff",
            Algorithm::Ehc => "ehc",
            Algorithm::Gbfs => "gbfs",
            Algorithm::Astar => "astar",
            Algorithm::Lama => "lama",
            Algorithm::Iw1 => "iw1",
            Algorithm::Iw2 => "iw2",
            Algorithm::Bfws => "bfws",
            Algorithm::Portfolio => "portfolio",
        }
    }

    /// One line on what it does, for `--search`'s help and Python's docstrings.
    pub fn summary(self) -> &'static str {
        match self {
            Algorithm::Ff => "Enforced hill-climbing, then greedy best-first search (FF).",
            Algorithm::Ehc => "Enforced hill-climbing only (incomplete).",
            Algorithm::Gbfs => "Greedy best-first search with preferred operators.",
            Algorithm::Astar => "A* (optimal with --heuristic max, blind or lmcut).",
            Algorithm::Lama => "LAMA's first iteration: lazy greedy search with h_FF and landmark count, preferred operators, boosting.",
            Algorithm::Iw1 => "IW(1): breadth-first search pruning states that make no fact true for the first time (incomplete).",
            Algorithm::Iw2 => "IW(2): the same with pairs of facts (incomplete).",
            Algorithm::Bfws => "Best-first width search: novelty within (goals left, relevant facts reached), then goals left.",
            Algorithm::Portfolio => "The default: lama and bfws interleaved in equal time slices; says which found the plan.",
        }
    }

    /// Whether its plans are optimal (with an admissible heuristic).
    pub fn optimal(self) -> bool {
        self == Algorithm::Astar
    }
}

#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub enum Status {
    Solved(Vec<OpId>),
    /// The whole reachable space (modulo dead ends) was searched.
    #[default]
    Unsolvable,
    /// An incomplete algorithm (EHC alone, IW) gave up.
    Failed,
    /// A time or memory limit stopped the run (in the phase it names).
    Limit(LimitHit),
}

#[derive(Clone, Debug, Default)]
pub struct Stats {
    pub expansions: u64,
    pub evaluations: u64,
    pub generated: u64,
    pub states: usize,
    pub ehc_failed: bool,
    pub search_bytes: usize,
    /// Landmarks found (searches that use them).
    pub landmarks: usize,
    /// Which component of a portfolio found the plan.
    pub solved_by: Option<&'static str>,
    /// Units of work (roughly, table entries touched) by the searches that
    /// count it: what the portfolio shares out between its components, so
    /// that the same input gives the same plan on every run and machine.
    pub work: u64,
}

impl Stats {
    /// Adds the work of a later run (a portfolio's next component).
    pub fn absorb(&mut self, other: &Stats) {
        self.expansions += other.expansions;
        self.evaluations += other.evaluations;
        self.generated += other.generated;
        self.states = self.states.max(other.states);
        self.ehc_failed |= other.ehc_failed;
        self.search_bytes = self.search_bytes.max(other.search_bytes);
        self.landmarks = self.landmarks.max(other.landmarks);
        self.work += other.work;
    }
}

/// What [`HeuristicCosts::Auto`] means for `algorithm`: action costs for
/// A*, unit costs for the greedy searches.
pub fn relaxed_costs(algorithm: Algorithm, costs: HeuristicCosts) -> RelaxedCost {
    match costs {
        HeuristicCosts::Auto if algorithm == Algorithm::Astar => RelaxedCost::Action,
        HeuristicCosts::Auto => RelaxedCost::Unit,
        HeuristicCosts::Action => RelaxedCost::Action,
        HeuristicCosts::Unit => RelaxedCost::Unit,
        HeuristicCosts::PlusOne => RelaxedCost::PlusOne,
    }
}

/// Runs `algorithm` with `heuristic` on `task`, the heuristic counting
/// costs as [`HeuristicCosts::Auto`] says.
pub fn search(task: &Task, algorithm: Algorithm, heuristic: HeuristicKind, budget: &Budget) -> (Status, Stats) {
    search_with_costs(task, algorithm, heuristic, HeuristicCosts::Auto, budget)
}

/// [`search`] with an explicit choice of the costs the heuristic counts.
/// `heuristic` is what the eager searches use; `lama` uses h_FF and
/// landmarks, the width searches their own measures.
pub fn search_with_costs(task: &Task, algorithm: Algorithm, heuristic: HeuristicKind, costs: HeuristicCosts, budget: &Budget) -> (Status, Stats) {
    let relaxed = relaxed_costs(algorithm, costs);
    match algorithm {
        Algorithm::Ff | Algorithm::Ehc | Algorithm::Gbfs | Algorithm::Astar => eager::run(task, algorithm, heuristic, relaxed, budget),
        Algorithm::Lama => match lazy::Lazy::new(task, lazy::LazyOptions::lama_first(relaxed), budget) {
            Ok(mut l) => l.run(budget),
            Err(hit) => (Status::Limit(hit), Stats::default()),
        },
        Algorithm::Iw1 => width::iw(task, 1, budget),
        Algorithm::Iw2 => width::iw(task, 2, budget),
        Algorithm::Bfws => width::bfws(task, relaxed, budget),
        Algorithm::Portfolio => portfolio::run(task, relaxed, budget),
    }
}
