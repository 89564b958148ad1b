//! Lazy best-first search with deferred evaluation, the search of LAMA's
//! iterations (Richter and Westphal 2010): a state is evaluated only when it
//! is taken from an open list, and its successors enter the lists with its
//! own heuristic values (so a state with a thousand successors costs one
//! evaluation, not a thousand). Two heuristics, h_FF and the landmark count,
//! each with a list of all successors and a list of successors reached by a
//! preferred operator; the lists are served in alternation, and every time a
//! heuristic reaches a new best value the preferred lists are boosted
//! (served the next `boost` times first). Greedy (priority h) or weighted
//! A* (priority g + w * h), optionally pruning nodes whose g reaches a cost
//! bound (what the anytime iterations use). Closed states are never
//! reopened. Complete on finite spaces; not optimal.

use super::space::{Node, Space};
use super::{Stats, Status};
use crate::heuristic::{Heuristic, HeuristicKind, RelaxedCost};
use crate::landmarks::graph::LandmarkOptions;
use crate::landmarks::{LandmarkCount, LandmarkGraph};
use crate::limits::{Budget, LimitHit, Phase};
use crate::state::StateId;
use crate::successors::{apply, satisfies, Successors};
use crate::task::{OpId, Task};
use std::cmp::Reverse;
use std::collections::BinaryHeap;

#[derive(Clone, Copy, Debug)]
pub struct LazyOptions {
    /// Use the landmark-count heuristic beside h_FF.
    pub landmarks: bool,
    /// The landmark heuristic's own preferred operators (LAMA's first
    /// iteration takes preferred operators from h_FF alone).
    pub landmark_preferred: bool,
    /// What the heuristics count per operator.
    pub costs: RelaxedCost,
    /// `None`: greedy; `Some(w)`: priority g + w * h.
    pub weight: Option<u64>,
    pub boost: i64,
    /// Prune nodes whose g (action costs) is at least this.
    pub bound: Option<u64>,
}

impl LazyOptions {
    /// LAMA's first iteration: greedy, unit costs, h_FF and landmarks,
    /// h_FF's preferred operators, boost 1000.
    pub fn lama_first(costs: RelaxedCost) -> LazyOptions {
        LazyOptions { landmarks: true, landmark_preferred: false, costs, weight: None, boost: 1000, bound: None }
    }
}

/// One open-list entry: the parent and the operator to apply to it, with
/// the successor's g.
type Entry = Reverse<(u64, u64, StateId, OpId, u64)>;

/// The heuristics of a task, set up once and re-used by every run (the
/// anytime iterations run again with other weights and bounds).
pub struct Lazy<'t> {
    task: &'t Task,
    pub options: LazyOptions,
    /// What one evaluation costs, in [`Stats::work`] units: the relaxed
    /// exploration's size plus the landmarks counted.
    work_per_evaluation: u64,
    succ: Successors,
    ff: Heuristic,
    lm: Option<LandmarkCount>,
}

impl<'t> Lazy<'t> {
    pub fn new(task: &'t Task, options: LazyOptions, budget: &Budget) -> Result<Lazy<'t>, LimitHit> {
        let lm = if options.landmarks {
            let graph = LandmarkGraph::generate(task, &LandmarkOptions::default(), budget)?;
            Some(LandmarkCount::new(task, graph, options.costs))
        } else {
            None
        };
        budget.enter(Phase::HeuristicSetup);
        let ff = Heuristic::new(task, HeuristicKind::Ff, options.costs);
        let succ = Successors::new(task);
        budget.check()?;
        let work_per_evaluation = ff.size() as u64 + lm.as_ref().map_or(0, |l| l.num_landmarks() as u64);
        Ok(Lazy { task, options, work_per_evaluation, succ, ff, lm })
    }

    pub fn landmarks(&self) -> Option<&LandmarkGraph> {
        self.lm.as_ref().map(|l| l.graph())
    }

    /// One complete run with the current options.
    pub fn run(&mut self, budget: &Budget) -> (Status, Stats) {
        budget.enter(Phase::Search);
        let mut run = Run::new(self);
        let status = match run.start(self) {
            Some(done) => done,
            None => run.step(self, budget, u64::MAX).unwrap_or(Status::Unsolvable),
        };
        (status, run.stats(self))
    }
}

/// A lazy search that can stop at a budget's end and go on later: what a
/// portfolio interleaves.
pub struct LazySearch<'t> {
    lazy: Lazy<'t>,
    run: Run,
    done: Option<Status>,
}

impl<'t> LazySearch<'t> {
    pub fn new(lazy: Lazy<'t>) -> LazySearch<'t> {
        let mut lazy = lazy;
        let mut run = Run::new(&lazy);
        let done = run.start(&mut lazy);
        LazySearch { lazy, run, done }
    }

    /// Searches until a plan, exhaustion, a limit, or `work` more units
    /// of work ([`Stats::work`]; `None`: paused, calling again goes on
    /// where it stopped).
    pub fn step(&mut self, budget: &Budget, work: u64) -> Option<Status> {
        if let Some(done) = &self.done {
            return Some(done.clone());
        }
        budget.enter(Phase::Search);
        let status = self.run.step(&mut self.lazy, budget, work)?;
        self.done = Some(status.clone());
        Some(status)
    }

    pub fn stats(&self) -> Stats {
        self.run.stats(&self.lazy)
    }
}

/// The state of one run.
struct Run {
    space: Space,
    stats: Stats,
    /// Per state id, its landmark reached-set (`words` each).
    reached: Vec<u64>,
    words: usize,
    /// [h_FF all, h_FF preferred, landmarks all, landmarks preferred].
    queues: Vec<BinaryHeap<Entry>>,
    priority: Vec<i64>,
    best: Vec<u64>,
    counter: u64,
    is_preferred: Vec<bool>,
    ops: Vec<OpId>,
    scratch: Vec<u64>,
    lm_buf: Vec<u64>,
    preferred: Vec<OpId>,
}

impl Run {
    fn new(lazy: &Lazy) -> Run {
        let heuristics = if lazy.lm.is_some() { 2 } else { 1 };
        Run {
            space: Space::new(lazy.task),
            stats: Stats::default(),
            reached: Vec::new(),
            words: lazy.lm.as_ref().map_or(0, |l| l.words()),
            queues: (0..2 * heuristics).map(|_| BinaryHeap::new()).collect(),
            priority: vec![0; 2 * heuristics],
            best: vec![u64::MAX; heuristics],
            counter: 0,
            is_preferred: vec![false; lazy.task.ops.len()],
            ops: Vec::new(),
            scratch: Vec::new(),
            lm_buf: Vec::new(),
            preferred: Vec::new(),
        }
    }

    /// Evaluates a state just reached from `parent` (`None`: the initial
    /// state): its heuristic values (`None`: a dead end), its landmark set
    /// stored under `id`, and its preferred operators in `self.preferred`.
    fn evaluate(&mut self, lazy: &mut Lazy, id: StateId, parent: Option<StateId>, state: &[u64]) -> Option<[u64; 2]> {
        self.stats.evaluations += 1;
        self.stats.work += lazy.work_per_evaluation;
        let e = lazy.ff.evaluate(lazy.task, state);
        self.preferred.clear();
        self.preferred.extend_from_slice(&e.preferred);
        let mut hs = [e.h.unwrap_or(u64::MAX), 0];
        if let Some(lm) = lazy.lm.as_mut() {
            let w = self.words;
            let parent_set = parent.map(|p| &self.reached[p as usize * w..(p as usize + 1) * w]);
            lm.progress(parent_set, state, &mut self.lm_buf);
            debug_assert_eq!(self.reached.len(), id as usize * w);
            self.reached.extend_from_slice(&self.lm_buf);
            let mut lm_pref = Vec::new();
            hs[1] = lm.evaluate(lazy.task, &self.lm_buf, state, lazy.options.landmark_preferred.then_some(&mut lm_pref));
            for op in lm_pref {
                if !self.preferred.contains(&op) {
                    self.preferred.push(op);
                }
            }
        }
        e.h.map(|_| hs)
    }

    /// Puts the successors of `id` on the open lists with `id`'s values.
    fn expand(&mut self, lazy: &Lazy, id: StateId, hs: [u64; 2]) {
        let g = self.space.nodes[id as usize].g;
        lazy.succ.applicable(lazy.task, self.space.state(id), &mut self.ops);
        for &op in &self.preferred {
            self.is_preferred[op.index()] = true;
        }
        for &op in &self.ops {
            let g2 = g.saturating_add(lazy.task.ops[op.index()].cost as u64);
            if lazy.options.bound.is_some_and(|b| g2 >= b) {
                continue;
            }
            self.counter += 1;
            self.stats.generated += 1;
            for (i, &h) in hs.iter().enumerate().take(self.best.len()) {
                let key = match lazy.options.weight {
                    None => h,
                    Some(w) => g2.saturating_add(w.saturating_mul(h)),
                };
                let entry = Reverse((key, self.counter, id, op, g2));
                if self.is_preferred[op.index()] {
                    self.queues[2 * i + 1].push(entry);
                }
                self.queues[2 * i].push(entry);
            }
        }
        for &op in &self.preferred {
            self.is_preferred[op.index()] = false;
        }
    }

    /// A new best value for some heuristic boosts the preferred lists.
    fn progress(&mut self, lazy: &Lazy, hs: [u64; 2]) {
        let mut improved = false;
        for (i, best) in self.best.iter_mut().enumerate() {
            if hs[i] < *best {
                *best = hs[i];
                improved = true;
            }
        }
        if improved {
            for q in (1..self.priority.len()).step_by(2) {
                self.priority[q] -= lazy.options.boost;
            }
        }
    }

    /// The next entry: from the non-empty list served least so far.
    fn pop(&mut self) -> Option<(StateId, OpId, u64)> {
        let q = (0..self.queues.len()).filter(|&q| !self.queues[q].is_empty()).min_by_key(|&q| (self.priority[q], q))?;
        self.priority[q] += 1;
        self.queues[q].pop().map(|Reverse((_, _, parent, op, g))| (parent, op, g))
    }

    fn stats(&self, lazy: &Lazy) -> Stats {
        let mut stats = self.stats.clone();
        stats.states = self.space.len();
        stats.search_bytes =
            self.space.bytes() + self.reached.capacity() * 8 + self.queues.iter().map(|q| q.capacity() * std::mem::size_of::<Entry>()).sum::<usize>();
        stats.landmarks = lazy.lm.as_ref().map_or(0, |l| l.num_landmarks());
        stats
    }

    /// Evaluates the initial state and opens its successors; a final status
    /// if that already decides the task.
    fn start(&mut self, lazy: &mut Lazy) -> Option<Status> {
        let task = lazy.task;
        let init = task.initial_state();
        let (init_id, _) = self.space.intern(&init);
        self.space.nodes[init_id as usize].g = 0;
        let Some(hs) = self.evaluate(lazy, init_id, None, &init) else { return Some(Status::Unsolvable) };
        if satisfies(&init, &task.goal) {
            return Some(Status::Solved(vec![]));
        }
        if lazy.lm.as_ref().is_some_and(|l| l.graph().unsolvable) {
            return Some(Status::Unsolvable);
        }
        self.progress(lazy, hs);
        self.expand(lazy, init_id, hs);
        None
    }

    /// The search loop, from where it stopped, for `work` more units: the
    /// budget and the work are checked before each entry is taken, so
    /// pausing loses nothing (`None`: paused).
    fn step(&mut self, lazy: &mut Lazy, budget: &Budget, work: u64) -> Option<Status> {
        let task = lazy.task;
        let mut state = Vec::new();
        let until = self.stats.work.saturating_add(work);
        loop {
            if let Err(hit) = budget.tick() {
                return Some(Status::Limit(hit));
            }
            if self.stats.work >= until {
                return None;
            }
            let Some((parent, op, g)) = self.pop() else { return Some(Status::Unsolvable) };
            state.clear();
            state.extend_from_slice(self.space.state(parent));
            apply(task, &state, op, &mut self.scratch);
            let (id, new) = self.space.intern(&self.scratch);
            if !new {
                continue;
            }
            self.space.nodes[id as usize] = Node { parent, op, g };
            if satisfies(&self.scratch, &task.goal) {
                return Some(Status::Solved(self.space.path(id)));
            }
            self.stats.expansions += 1;
            let child = std::mem::take(&mut self.scratch);
            let hs = self.evaluate(lazy, id, Some(parent), &child);
            self.scratch = child;
            let Some(hs) = hs else {
                continue;
            };
            self.progress(lazy, hs);
            self.expand(lazy, id, hs);
        }
    }
}
