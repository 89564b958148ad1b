//! Unrolling a demo's behaviors over the partial map atom -> value, the
//! state shared by abstract verification (Algorithm 1) and predicate
//! annotation (Algorithm 2).
//!
//! Per segment: each precondition literal whose atom is unseen sets it, one
//! that is seen is compared; the other (non-literal) conjuncts are evaluated
//! three-valued after the literals; then the effects overwrite the map.
//! Effect conditions are evaluated in the state before the effects (with the
//! segment's preconditions assumed); an effect whose condition is unknown
//! makes its atom unknown unless every outcome gives the atom its current
//! value. An add wins over a delete of the same atom, as in PDDL.

use super::ground::{Cond, Grounder, Lookup, Tri};
use super::world::{Call, DomainIndex, Grounded, Resolved, World};
use serde::Serialize;

/// Who set an atom's value in the map.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(tag = "by", content = "segment", rename_all = "lowercase")]
pub enum Origin {
    /// The demo's `init`.
    Init,
    /// A precondition of that segment assumed it.
    Precondition(u32),
    /// An effect of that segment set it.
    Effect(u32),
}

impl Origin {
    pub fn segment(self) -> Option<u32> {
        match self {
            Origin::Init => None,
            Origin::Precondition(s) | Origin::Effect(s) => Some(s),
        }
    }

    pub fn kind(self) -> &'static str {
        match self {
            Origin::Init => "init",
            Origin::Precondition(_) => "precondition",
            Origin::Effect(_) => "effect",
        }
    }
}

#[derive(Clone, Copy, Debug)]
struct Known {
    value: bool,
    origin: Origin,
    /// The last segment whose precondition agreed with the value: it was
    /// right up to there, which clears whoever set it (culprit analysis).
    confirmed: Option<u32>,
}

#[derive(Default)]
pub struct State {
    map: Vec<Option<Known>>,
}

impl State {
    fn get(&self, atom: u32) -> Option<Known> {
        self.map.get(atom as usize).copied().flatten()
    }

    fn set(&mut self, atom: u32, k: Option<Known>) {
        let i = atom as usize;
        if i >= self.map.len() {
            self.map.resize(i + 1, None);
        }
        self.map[i] = k;
    }

    pub fn origin(&self, atom: u32) -> Option<Origin> {
        self.get(atom).map(|k| k.origin)
    }
}

impl Lookup for State {
    fn value(&self, atom: u32) -> Option<bool> {
        self.get(atom).map(|k| k.value)
    }
}

/// What checking one precondition literal against the map gave.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Check {
    /// The atom was unseen: the literal set it.
    Set,
    Agrees,
    /// The map held `found`, set by `origin`.
    Disagrees {
        found: bool,
        origin: Origin,
        /// The last segment whose precondition agreed with `found`.
        confirmed: Option<u32>,
    },
}

#[derive(Clone, Debug)]
pub struct Literal {
    pub level: u32,
    pub atom: u32,
    pub value: bool,
    pub check: Check,
}

/// A non-literal conjunct of a precondition and its three-valued value.
#[derive(Clone, Debug)]
pub struct Complex {
    pub level: u32,
    pub cond: Cond,
    pub value: Tri,
}

/// One segment unrolled.
#[derive(Clone, Debug, Default)]
pub struct Step {
    pub literals: Vec<Literal>,
    pub complex: Vec<Complex>,
    /// Each atom the effects may change: `Some(v)` when it surely ends as
    /// `v`, `None` when the outcome is unknown (an effect condition is).
    pub effects: Vec<(u32, Option<bool>)>,
}

/// Sets flag `slot` of `atom` in an effect outcome (atoms in order of
/// their first update).
fn record(outcome: &mut Vec<(u32, [bool; 4])>, atom: u32, slot: usize) {
    match outcome.iter_mut().find(|(a, _)| *a == atom) {
        Some((_, flags)) => flags[slot] = true,
        None => {
            let mut flags = [false; 4];
            flags[slot] = true;
            outcome.push((atom, flags));
        }
    }
}

/// A demo being unrolled.
pub struct Episode<'a, 'd> {
    pub ix: &'a DomainIndex<'d>,
    pub world: World,
    pub state: State,
    /// The segment last unrolled by [`Episode::step`] (buffers reused).
    pub last: Step,
    key: Vec<u32>,
    outcome: Vec<(u32, [bool; 4])>,
}

impl<'a, 'd> Episode<'a, 'd> {
    /// Ends the episode, giving back its world for the next demo.
    pub fn into_world(self) -> World {
        self.world
    }

    pub fn new(ix: &'a DomainIndex<'d>, resolved: Resolved) -> (Self, Vec<Call>) {
        let mut state = State::default();
        for &(atom, value) in &resolved.init {
            state.set(atom, Some(Known { value, origin: Origin::Init, confirmed: None }));
        }
        (Episode { ix, world: resolved.world, state, last: Step::default(), key: Vec::new(), outcome: Vec::new() }, resolved.calls)
    }

    /// Unrolls segment `index`, a call of its behavior, into [`Episode::last`].
    pub fn step(&mut self, index: u32, call: &Call) {
        let g = self.grounded(call);
        let mut step = std::mem::take(&mut self.last);
        step.literals.clear();
        step.complex.clear();
        step.effects.clear();
        let grounded = &self.world.groundings[g];
        for (level, cond) in &grounded.conds {
            match *cond {
                Cond::Lit { atom, value } => {
                    let check = match self.state.get(atom) {
                        None => {
                            self.state.set(atom, Some(Known { value, origin: Origin::Precondition(index), confirmed: None }));
                            Check::Set
                        }
                        Some(k) if k.value == value => {
                            self.state.set(atom, Some(Known { confirmed: Some(index), ..k }));
                            Check::Agrees
                        }
                        Some(k) => Check::Disagrees { found: k.value, origin: k.origin, confirmed: k.confirmed },
                    };
                    step.literals.push(Literal { level: *level, atom, value, check });
                }
                ref other => step.complex.push(Complex { level: *level, cond: other.clone(), value: Tri::Unknown }),
            }
        }
        for c in &mut step.complex {
            c.value = c.cond.eval(&self.state);
        }
        self.apply(g, index, &mut step);
        self.last = step;
    }

    /// The call's grounding in [`World::groundings`], made on first use.
    fn grounded(&mut self, call: &Call) -> usize {
        self.key.clear();
        self.key.push(call.action.0);
        self.key.extend_from_slice(&call.args);
        if let Some(g) = self.world.grounding(&self.key) {
            return g;
        }
        let action = &self.ix.domain.actions[call.action.index()];
        let mut g = Grounder::new(self.ix, action, &call.args);
        let mut grounded = Grounded::default();
        g.preconditions(&mut self.world, &mut grounded.conds);
        g.effects(&mut self.world, &mut grounded.updates);
        if grounded.updates.iter().all(|u| u.condition.is_none()) {
            let mut outcome = Vec::new();
            for u in &grounded.updates {
                record(&mut outcome, u.atom, if u.value { 0 } else { 2 });
            }
            grounded.unconditional = Some(outcome);
        }
        let key = std::mem::take(&mut self.key);
        let i = self.world.store_grounding(&key, grounded);
        self.key = key;
        i
    }

    fn apply(&mut self, grounding: usize, index: u32, step: &mut Step) {
        // Per atom: (surely added, maybe added, surely deleted, maybe deleted).
        let mut outcome = std::mem::take(&mut self.outcome);
        outcome.clear();
        let grounded = &self.world.groundings[grounding];
        if let Some(fixed) = &grounded.unconditional {
            outcome.extend_from_slice(fixed);
        }
        for u in grounded.updates.iter().filter(|_| grounded.unconditional.is_none()) {
            let sure = match &u.condition {
                None => true,
                Some(c) => match c.eval(&self.state) {
                    Tri::True => true,
                    Tri::False => continue,
                    Tri::Unknown => false,
                },
            };
            let slot = if u.value {
                if sure {
                    0
                } else {
                    1
                }
            } else if sure {
                2
            } else {
                3
            };
            record(&mut outcome, u.atom, slot);
        }
        for &(atom, [add, maybe_add, del, maybe_del]) in &outcome {
            let current = self.state.value(atom);
            let result = if add {
                Some(true)
            } else if del {
                if maybe_add {
                    None
                } else {
                    Some(false)
                }
            } else {
                // Only conditional changes: when none of them could change
                // the value, the atom is not altered at all.
                let stays = |v: bool| current == Some(v);
                if (!maybe_add || stays(true)) && (!maybe_del || stays(false)) {
                    continue;
                }
                None
            };
            match result {
                Some(value) => self.state.set(atom, Some(Known { value, origin: Origin::Effect(index), confirmed: None })),
                None => self.state.set(atom, None),
            }
            step.effects.push((atom, result));
        }
        self.outcome = outcome;
    }
}
