//! The eager searches: every generated state is evaluated at once.
//!
//! | algorithm | complete | optimal |
//! |---|---|---|
//! | enforced hill-climbing (FF): breadth-first plateau escape over helpful actions | no | no |
//! | greedy best-first, eager, alternating h, preferred-operator and type-based (h, g) open lists | yes | no |
//! | A* (reopening) | yes | with an admissible heuristic (`lmcut`, `max`, `blind`) |
//!
//! The default, [`Algorithm::Ff`], is FF's: enforced hill-climbing, and
//! greedy best-first search from the initial state if it fails. Dead ends
//! (states from which the relaxed goal is unreachable) are pruned, which is
//! safe: the delete relaxation never loses a solution.

use super::space::{Node, Space};
use super::{Algorithm, Stats, Status};
use crate::heuristic::{Heuristic, HeuristicKind, RelaxedCost};
use crate::limits::{Budget, Phase};
use crate::state::StateId;
use crate::successors::{apply, satisfies, Successors};
use crate::task::{OpId, Task};
use crate::type_buckets::TypeBuckets;
use std::cmp::Reverse;
use std::collections::{BinaryHeap, VecDeque};

struct Ctx<'t> {
    task: &'t Task,
    budget: &'t Budget,
    succ: Successors,
    heur: Heuristic,
    space: Space,
    stats: Stats,
    scratch: Vec<u64>,
    ops: Vec<OpId>,
}

/// Each evaluated state's preferred operators, in one arena indexed by
/// state id, so that no state owns a heap allocation.
#[derive(Default)]
struct PreferredArena {
    at: Vec<(u32, u32)>,
    ops: Vec<OpId>,
}

impl PreferredArena {
    fn set(&mut self, id: StateId, ops: &[OpId]) {
        if self.at.len() <= id as usize {
            self.at.resize(id as usize + 1, (0, 0));
        }
        self.at[id as usize] = (self.ops.len() as u32, ops.len() as u32);
        self.ops.extend_from_slice(ops);
    }

    fn get(&self, id: StateId) -> &[OpId] {
        let (start, len) = self.at.get(id as usize).copied().unwrap_or((0, 0));
        &self.ops[start as usize..(start + len) as usize]
    }
}

/// How far the preferred queue jumps ahead each time the best h improves.
/// Fixed, so that runs are reproducible.
const TYPE_SEED: u64 = 0x5eed_b1ade;

/// Expansions one enforced hill-climbing plateau search may use.
const EHC_PLATEAU_LIMIT: usize = 5_000;

impl<'t> Ctx<'t> {
    fn new(task: &'t Task, kind: HeuristicKind, costs: RelaxedCost, budget: &'t Budget) -> Self {
        budget.enter(Phase::HeuristicSetup);
        let heur = Heuristic::new(task, kind, costs);
        budget.enter(Phase::Search);
        Ctx { task, budget, succ: Successors::new(task), heur, space: Space::new(task), stats: Stats::default(), scratch: Vec::new(), ops: Vec::new() }
    }

    fn initial(&mut self) -> StateId {
        let s = self.task.initial_state();
        self.intern(&s)
    }

    fn intern(&mut self, s: &[u64]) -> StateId {
        self.space.intern(s).0
    }

    /// Counts an expansion against the budget.
    fn over_limit(&mut self) -> Option<Status> {
        if self.stats.expansions.is_multiple_of(256) {
            self.stats.search_bytes = self.stats.search_bytes.max(self.space.bytes());
        }
        self.budget.tick().err().map(Status::Limit)
    }

    fn evaluate(&mut self, id: StateId) -> crate::heuristic::Evaluation {
        self.stats.evaluations += 1;
        let state = self.space.state(id).to_vec();
        self.heur.evaluate(self.task, &state)
    }

    fn is_goal(&self, id: StateId) -> bool {
        satisfies(self.space.state(id), &self.task.goal)
    }

    fn successors(&mut self, id: StateId) -> Vec<OpId> {
        let state = self.space.state(id).to_vec();
        let mut ops = std::mem::take(&mut self.ops);
        self.succ.applicable(self.task, &state, &mut ops);
        let out = ops.clone();
        self.ops = ops;
        out
    }

    fn child(&mut self, id: StateId, op: OpId) -> StateId {
        let state = self.space.state(id).to_vec();
        let mut scratch = std::mem::take(&mut self.scratch);
        apply(self.task, &state, op, &mut scratch);
        let c = self.intern(&scratch);
        self.scratch = scratch;
        self.stats.generated += 1;
        c
    }

    fn path(&self, id: StateId) -> Vec<OpId> {
        self.space.path(id)
    }

    /// FF's enforced hill-climbing. `Err` carries a final status (a limit,
    /// or a proof of unsolvability); `Ok(None)` means it gave up.
    fn ehc(&mut self) -> Result<Option<Vec<OpId>>, Status> {
        let mut current = self.initial();
        let mut eval = self.evaluate(current);
        // A relaxed dead end at the start proves there is no plan at all.
        let Some(mut h) = eval.h else { return Err(Status::Unsolvable) };
        let mut plan = Vec::new();
        let mut preferred = std::mem::take(&mut eval.preferred);
        while !self.is_goal(current) {
            // Breadth-first search for a strictly better state, over helpful actions.
            let mut visited = std::collections::HashSet::new();
            visited.insert(current);
            let mut queue: VecDeque<(StateId, Vec<OpId>, Vec<OpId>)> = VecDeque::new();
            queue.push_back((current, Vec::new(), preferred.clone()));
            let mut improved = None;
            let mut plateau = 0usize;
            'bfs: while let Some((s, path, helpful)) = queue.pop_front() {
                self.stats.expansions += 1;
                // A huge plateau is better left to the complete search, which
                // keeps what it learns (FF's EHC would search it exhaustively).
                plateau += 1;
                if plateau > EHC_PLATEAU_LIMIT {
                    return Ok(None);
                }
                if let Some(st) = self.over_limit() {
                    return Err(st);
                }
                for op in helpful {
                    if let Some(st) = self.over_limit() {
                        return Err(st);
                    }
                    let c = self.child(s, op);
                    if !visited.insert(c) {
                        continue;
                    }
                    let e = self.evaluate(c);
                    let Some(hc) = e.h else { continue };
                    let mut p = path.clone();
                    p.push(op);
                    if hc < h || self.is_goal(c) {
                        improved = Some((c, p, hc, e.preferred));
                        break 'bfs;
                    }
                    queue.push_back((c, p, e.preferred));
                }
            }
            let Some((c, p, hc, pref)) = improved else { return Ok(None) };
            plan.extend(p);
            current = c;
            h = hc;
            preferred = pref;
        }
        Ok(Some(plan))
    }

    /// Eager greedy best-first search with a preferred-operator queue.
    fn gbfs(&mut self) -> Status {
        let init = self.initial();
        self.space.nodes[init as usize].g = 0;
        let e = self.evaluate(init);
        let Some(h0) = e.h else { return Status::Unsolvable };
        if self.is_goal(init) {
            return Status::Solved(vec![]);
        }
        let mut counter = 0u64;
        // Three open lists served in strict turn, as Fast Downward's
        // alternation without boosts: all successors by h, successors
        // reached by a preferred operator by h, and all successors by type
        // (h, g) for diversity. Boosting the preferred list on progress (the
        // other common choice) loses driverlog p16 and p20 within 60 s.
        let mut open: [BinaryHeap<Reverse<(u64, u64, StateId)>>; 2] = [BinaryHeap::new(), BinaryHeap::new()];
        let mut typed = TypeBuckets::new(TYPE_SEED);
        let mut preferred_of = PreferredArena::default();
        let mut closed: Vec<bool> = Vec::new();
        let ensure = |id: StateId, closed: &mut Vec<bool>| {
            if closed.len() <= id as usize {
                closed.resize(id as usize + 1, false);
            }
        };
        ensure(init, &mut closed);
        preferred_of.set(init, &e.preferred);
        open[0].push(Reverse((h0, 0, init)));
        open[1].push(Reverse((h0, 0, init)));
        typed.push((h0, 0), init);
        let mut turn = 0usize;
        let mut preferred = Vec::new();
        loop {
            let lens = [open[0].len(), open[1].len(), typed.len()];
            let Some(q) = (0..3).map(|k| (turn + k) % 3).find(|&q| lens[q] > 0) else { return Status::Unsolvable };
            turn = q + 1;
            let id = match q {
                2 => typed.pop(),
                _ => open[q].pop().map(|Reverse((_, _, id))| id),
            };
            let Some(id) = id else { return Status::Unsolvable };
            if closed[id as usize] {
                continue;
            }
            closed[id as usize] = true;
            self.stats.expansions += 1;
            if let Some(st) = self.over_limit() {
                return st;
            }
            preferred.clear();
            preferred.extend_from_slice(preferred_of.get(id));
            let g = self.space.nodes[id as usize].g;
            for op in self.successors(id) {
                if let Some(st) = self.over_limit() {
                    return st;
                }
                let c = self.child(id, op);
                ensure(c, &mut closed);
                if self.space.nodes[c as usize].g != u64::MAX {
                    continue;
                }
                let gc = g + self.task.ops[op.index()].cost as u64;
                self.space.nodes[c as usize] = Node { parent: id, op, g: gc };
                if self.is_goal(c) {
                    return Status::Solved(self.path(c));
                }
                let e = self.evaluate(c);
                let Some(hc) = e.h else {
                    closed[c as usize] = true;
                    continue;
                };
                preferred_of.set(c, &e.preferred);
                counter += 1;
                open[0].push(Reverse((hc, counter, c)));
                if preferred.contains(&op) {
                    open[1].push(Reverse((hc, counter, c)));
                }
                typed.push((hc, gc), c);
            }
        }
    }

    /// A* with reopening; optimal with an admissible heuristic.
    fn astar(&mut self) -> Status {
        let init = self.initial();
        self.space.nodes[init as usize].g = 0;
        let Some(h0) = self.evaluate(init).h else { return Status::Unsolvable };
        let mut h_of: Vec<u64> = vec![u64::MAX; init as usize + 1];
        h_of[init as usize] = h0;
        let mut open: BinaryHeap<Reverse<(u64, u64, u64, StateId)>> = BinaryHeap::new();
        let mut counter = 0u64;
        open.push(Reverse((h0, h0, 0, init)));
        while let Some(Reverse((f, _, _, id))) = open.pop() {
            let g = self.space.nodes[id as usize].g;
            let hid = h_of[id as usize];
            if f > g.saturating_add(hid) {
                continue; // stale entry
            }
            if self.is_goal(id) {
                return Status::Solved(self.path(id));
            }
            self.stats.expansions += 1;
            if let Some(st) = self.over_limit() {
                return st;
            }
            for op in self.successors(id) {
                if let Some(st) = self.over_limit() {
                    return st;
                }
                let c = self.child(id, op);
                let gc = g + self.task.ops[op.index()].cost as u64;
                if gc >= self.space.nodes[c as usize].g {
                    continue;
                }
                let is_new = self.space.nodes[c as usize].g == u64::MAX;
                self.space.nodes[c as usize] = Node { parent: id, op, g: gc };
                if h_of.len() <= c as usize {
                    h_of.resize(c as usize + 1, u64::MAX);
                }
                if is_new {
                    h_of[c as usize] = self.evaluate(c).h.unwrap_or(u64::MAX);
                }
                let hc = h_of[c as usize];
                if hc == u64::MAX {
                    continue;
                }
                counter += 1;
                open.push(Reverse((gc.saturating_add(hc), hc, counter, c)));
            }
        }
        Status::Unsolvable
    }
}

/// Runs one of the eager algorithms (`Ff`, `Ehc`, `Gbfs`, `Astar`) with
/// `heuristic` on `task`.
pub(crate) fn run(task: &Task, algorithm: Algorithm, heuristic: HeuristicKind, costs: RelaxedCost, budget: &Budget) -> (Status, Stats) {
    let mut cx = Ctx::new(task, heuristic, costs, budget);
    let status = match algorithm {
        Algorithm::Ehc | Algorithm::Ff => match cx.ehc() {
            Ok(Some(plan)) => Status::Solved(plan),
            Err(limit) => limit,
            Ok(None) if algorithm == Algorithm::Ehc => Status::Failed,
            Ok(None) => {
                // FF's fallback: a complete search from scratch.
                let expansions = cx.stats.expansions;
                let evaluations = cx.stats.evaluations;
                let mut fresh = Ctx::new(task, heuristic, costs, budget);
                fresh.stats.expansions = expansions;
                fresh.stats.evaluations = evaluations;
                fresh.stats.ehc_failed = true;
                let st = fresh.gbfs();
                cx = fresh;
                st
            }
        },
        Algorithm::Astar => cx.astar(),
        _ => cx.gbfs(),
    };
    cx.stats.states = cx.space.len();
    cx.stats.search_bytes = cx.stats.search_bytes.max(cx.space.bytes());
    (status, cx.stats)
}
