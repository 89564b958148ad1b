//! Width-based search (Lipovetzky and Geffner 2012, 2017). The *novelty*
//! of a state, relative to the states generated before it in the same
//! partition, is the size of the smallest set of facts it makes true for
//! the first time: 1 when some fact is new, 2 when some pair is, else more
//! (counted as 3). Facts are tracked exactly; pairs only for pairs that
//! contain a fact the last operator made true (as width-based planners do,
//! so that a state costs its size times the operator's adds, not its size
//! squared).
//!
//! - `iw1`, `iw2`: IW(k), breadth-first search that prunes every state of
//!   novelty above k. Polynomial, incomplete: it gives up when the space
//!   it keeps is exhausted.
//! - `bfws`: best-first width search BFWS(f5): states ordered by novelty,
//!   then by the number of goal facts still false (#g); novelty is taken
//!   within the partition of states with the same #g and the same #r, the
//!   number of facts of the initial state's relaxed plan (h_FF) made true on
//!   the way. No state is pruned, so it is complete; states of novelty 1 and
//!   2 go first, which is what lets width-friendly domains (visitall) fall
//!   without a heuristic's plateaus.

use super::space::{Node, Space};
use super::{Stats, Status};
use crate::fxhash::FxHashMap;
use crate::heuristic::{Heuristic, HeuristicKind, RelaxedCost};
use crate::limits::{Budget, Phase};
use crate::state::{has, StateId};
use crate::successors::{apply, satisfies, Successors};
use crate::task::{FactId, Task};
use std::cmp::Reverse;
use std::collections::{BinaryHeap, VecDeque};

/// Memory the pair tables of all partitions may take together; past it,
/// new partitions track facts only (their states then count as novelty 3
/// when no fact is new).
const PAIR_TABLES_BYTES: usize = 256 << 20;

/// Seen facts and seen pairs, per partition.
struct Novelty {
    facts: usize,
    index: FxHashMap<(u64, u64), usize>,
    seen1: Vec<Vec<u64>>,
    seen2: Vec<Option<Vec<u64>>>,
    pair_bytes: usize,
    track_pairs: bool,
    /// Pair checks so far (work).
    checked: u64,
}

impl Novelty {
    fn new(facts: usize, track_pairs: bool) -> Novelty {
        Novelty { facts, index: FxHashMap::default(), seen1: Vec::new(), seen2: Vec::new(), pair_bytes: 0, track_pairs, checked: 0 }
    }

    fn pair_bit(&self, a: usize, b: usize) -> usize {
        let (a, b) = if a < b { (a, b) } else { (b, a) };
        a * self.facts - a * (a + 1) / 2 + (b - a - 1)
    }

    fn partition(&mut self, key: (u64, u64)) -> usize {
        if let Some(&p) = self.index.get(&key) {
            return p;
        }
        let p = self.seen1.len();
        self.index.insert(key, p);
        self.seen1.push(vec![0; self.facts.div_ceil(64)]);
        let pairs = self.facts * self.facts.saturating_sub(1) / 2;
        let bytes = pairs.div_ceil(64) * 8;
        if self.track_pairs && self.pair_bytes + bytes <= PAIR_TABLES_BYTES {
            self.pair_bytes += bytes;
            self.seen2.push(Some(vec![0; pairs.div_ceil(64)]));
        } else {
            self.seen2.push(None);
        }
        p
    }

    /// [`Novelty::evaluate`] and the work it did (facts scanned and pairs
    /// checked), for the portfolio's accounting.
    fn evaluate_counted(&mut self, key: (u64, u64), state: &[u64], new: &[FactId]) -> (u8, u64) {
        let before = self.checked;
        let w = self.evaluate(key, state, new);
        (w, state.len() as u64 + (self.checked - before))
    }

    /// The novelty (1, 2 or 3) of `state` in partition `key`, recording its
    /// facts and its pairs with `new` (the facts its operator made true;
    /// all of them for the initial state).
    fn evaluate(&mut self, key: (u64, u64), state: &[u64], new: &[FactId]) -> u8 {
        let p = self.partition(key);
        let mut w = 3;
        let seen1 = &mut self.seen1[p];
        for (word, (s, seen)) in state.iter().zip(seen1.iter_mut()).enumerate() {
            let fresh = s & !*seen;
            if fresh != 0 && word * 64 + (fresh.trailing_zeros() as usize) < self.facts {
                w = 1;
            }
            *seen |= s;
        }
        if self.seen2[p].is_none() {
            return w;
        }
        let true_facts: Vec<usize> = (0..self.facts).filter(|&f| has(state, f)).collect();
        self.checked += (self.facts + new.len() * true_facts.len()) as u64;
        let mut bits = Vec::with_capacity(new.len() * true_facts.len());
        for a in new {
            for &b in &true_facts {
                if a.index() != b {
                    bits.push(self.pair_bit(a.index(), b));
                }
            }
        }
        if let Some(seen2) = self.seen2[p].as_mut() {
            for bit in bits {
                let (word, mask) = (bit / 64, 1u64 << (bit % 64));
                if seen2[word] & mask == 0 {
                    seen2[word] |= mask;
                    w = w.min(2);
                }
            }
        }
        w
    }
}

/// The facts true in `child` and not in `parent`.
fn made_true(parent: &[u64], child: &[u64], facts: usize, out: &mut Vec<FactId>) {
    out.clear();
    for (w, (p, c)) in parent.iter().zip(child).enumerate() {
        let mut bits = c & !p;
        while bits != 0 {
            let f = w * 64 + bits.trailing_zeros() as usize;
            bits &= bits - 1;
            if f < facts {
                out.push(FactId(f as u32));
            }
        }
    }
}

fn all_true(state: &[u64], facts: usize) -> Vec<FactId> {
    (0..facts).filter(|&f| has(state, f)).map(|f| FactId(f as u32)).collect()
}

/// IW(k) for k = 1 or 2.
pub fn iw(task: &Task, k: u8, budget: &Budget) -> (Status, Stats) {
    budget.enter(Phase::Search);
    let n = task.num_facts();
    let succ = Successors::new(task);
    let mut space = Space::new(task);
    let mut stats = Stats::default();
    let mut novelty = Novelty::new(n, k >= 2);
    let init = task.initial_state();
    let (init_id, _) = space.intern(&init);
    space.nodes[init_id as usize].g = 0;
    if satisfies(&init, &task.goal) {
        return (Status::Solved(vec![]), stats);
    }
    novelty.evaluate((0, 0), &init, &all_true(&init, n));
    let mut open: VecDeque<StateId> = VecDeque::from([init_id]);
    let (mut ops, mut child, mut parent, mut new) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    while let Some(id) = open.pop_front() {
        stats.expansions += 1;
        parent.clear();
        parent.extend_from_slice(space.state(id));
        succ.applicable(task, &parent, &mut ops);
        let g = space.nodes[id as usize].g;
        for &op in &ops {
            if let Err(hit) = budget.tick() {
                stats.states = space.len();
                return (Status::Limit(hit), stats);
            }
            apply(task, &parent, op, &mut child);
            stats.generated += 1;
            let (cid, fresh) = space.intern(&child);
            if !fresh {
                continue;
            }
            space.nodes[cid as usize] = Node { parent: id, op, g: g + task.ops[op.index()].cost as u64 };
            if satisfies(&child, &task.goal) {
                stats.states = space.len();
                return (Status::Solved(space.path(cid)), stats);
            }
            made_true(&parent, &child, n, &mut new);
            stats.evaluations += 1;
            if novelty.evaluate((0, 0), &child, &new) <= k {
                open.push_back(cid);
            }
        }
    }
    stats.states = space.len();
    (Status::Failed, stats)
}

/// BFWS(f5) as one run: see the module comment.
pub fn bfws(task: &Task, costs: RelaxedCost, budget: &Budget) -> (Status, Stats) {
    let mut search = Bfws::new(task, costs, budget);
    let status = search.step(budget, u64::MAX).unwrap_or(Status::Unsolvable);
    (status, search.stats())
}

/// BFWS(f5) that can stop at a budget's end and go on later.
pub struct Bfws<'t> {
    task: &'t Task,
    succ: Successors,
    relevant: Vec<FactId>,
    words: usize,
    space: Space,
    stats: Stats,
    novelty: Novelty,
    /// Per state id: the relevant facts reached on its path.
    achieved: Vec<u64>,
    open: BinaryHeap<Reverse<(u8, u64, u64, StateId)>>,
    counter: u64,
    done: Option<Status>,
}

impl<'t> Bfws<'t> {
    pub fn new(task: &'t Task, costs: RelaxedCost, budget: &Budget) -> Bfws<'t> {
        budget.enter(Phase::HeuristicSetup);
        let n = task.num_facts();
        let init = task.initial_state();
        let mut search = Bfws {
            task,
            succ: Successors::new(task),
            relevant: Vec::new(),
            words: 1,
            space: Space::new(task),
            stats: Stats::default(),
            novelty: Novelty::new(n, true),
            achieved: Vec::new(),
            open: BinaryHeap::new(),
            counter: 0,
            done: None,
        };
        // The relevant facts: what the initial state's relaxed plan makes true.
        let mut ff = Heuristic::new(task, HeuristicKind::Ff, costs);
        if ff.evaluate(task, &init).h.is_none() {
            search.done = Some(Status::Unsolvable);
            return search;
        }
        let mut relevant: Vec<FactId> =
            ff.relaxed_plan().iter().flat_map(|o| task.ops[o.index()].add.iter().copied()).filter(|f| !has(&init, f.index())).collect();
        relevant.sort_unstable();
        relevant.dedup();
        search.words = relevant.len().div_ceil(64).max(1);
        search.relevant = relevant;
        let (init_id, _) = search.space.intern(&init);
        search.space.nodes[init_id as usize].g = 0;
        if satisfies(&init, &task.goal) {
            search.done = Some(Status::Solved(vec![]));
            return search;
        }
        search.achieved.resize(search.words, 0);
        let g0 = search.goals_false(&init);
        let w0 = search.novelty.evaluate((g0, 0), &init, &all_true(&init, n));
        search.open.push(Reverse((w0, g0, 0, init_id)));
        search
    }

    fn goals_false(&self, s: &[u64]) -> u64 {
        self.task.goal.iter().filter(|g| !has(s, g.index())).count() as u64
    }

    pub fn stats(&self) -> Stats {
        let mut stats = self.stats.clone();
        stats.states = self.space.len();
        stats.search_bytes = self.space.bytes() + self.achieved.capacity() * 8 + self.novelty.pair_bytes;
        stats
    }

    /// Searches until a plan, exhaustion, a limit, or `work` more units of
    /// work ([`Stats::work`]; `None`: paused, calling again goes on where it
    /// stopped: the budget and the work are checked between expansions).
    pub fn step(&mut self, budget: &Budget, work: u64) -> Option<Status> {
        if let Some(done) = &self.done {
            return Some(done.clone());
        }
        budget.enter(Phase::Search);
        let status = self.search(budget, work)?;
        self.done = Some(status.clone());
        Some(status)
    }

    fn search(&mut self, budget: &Budget, work: u64) -> Option<Status> {
        let (task, n, words) = (self.task, self.task.num_facts(), self.words);
        let (mut ops, mut child, mut parent, mut new, mut mine) = (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let until = self.stats.work.saturating_add(work);
        loop {
            if let Err(hit) = budget.tick() {
                return Some(Status::Limit(hit));
            }
            if self.stats.work >= until {
                return None;
            }
            let Some(Reverse((_, _, _, id))) = self.open.pop() else { return Some(Status::Unsolvable) };
            self.stats.expansions += 1;
            parent.clear();
            parent.extend_from_slice(self.space.state(id));
            self.succ.applicable(task, &parent, &mut ops);
            let g = self.space.nodes[id as usize].g;
            for &op in &ops {
                apply(task, &parent, op, &mut child);
                self.stats.generated += 1;
                let (cid, fresh) = self.space.intern(&child);
                if !fresh {
                    continue;
                }
                self.space.nodes[cid as usize] = Node { parent: id, op, g: g + task.ops[op.index()].cost as u64 };
                if satisfies(&child, &task.goal) {
                    return Some(Status::Solved(self.space.path(cid)));
                }
                mine.clear();
                mine.extend_from_slice(&self.achieved[id as usize * words..(id as usize + 1) * words]);
                for (i, f) in self.relevant.iter().enumerate() {
                    if has(&child, f.index()) {
                        mine[i / 64] |= 1 << (i % 64);
                    }
                }
                self.achieved.extend_from_slice(&mine);
                let r = mine.iter().map(|w| w.count_ones() as u64).sum();
                let goals = self.goals_false(&child);
                made_true(&parent, &child, n, &mut new);
                self.stats.evaluations += 1;
                let (w, cost) = self.novelty.evaluate_counted((goals, r), &child, &new);
                self.stats.work += cost + task.ops[op.index()].pre.len() as u64 + words as u64;
                self.counter += 1;
                self.open.push(Reverse((w, goals, self.counter, cid)));
            }
        }
    }
}
