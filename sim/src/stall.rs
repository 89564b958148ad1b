//! Behaviors that finish without their effects. A scene that cannot do what
//! a behavior promises (a door that swings back, a knob out of reach) makes
//! the executor replan the same behavior until its budget runs out; this
//! keeps, per behavior call, how often in a row it finished with a promised
//! effect false in the true state, and why (the rule and what it measured,
//! [`crate::truth::why_false`]), so a failed episode says what to fix.

use crate::env::SimEnv;
use crate::truth::why_false;
use bladec_compiler::ir::{EffectKind, Term};
use bladec_planner::task::AtomKey;
use bladec_runtime::{BehaviorCall, Vocabulary};

/// A behavior call that finished `times` times in a row without `unmet`.
#[derive(Clone, Debug, PartialEq)]
pub struct Stall {
    pub call: String,
    pub times: usize,
    /// Each promised literal that did not hold, with why.
    pub unmet: Vec<String>,
}

#[derive(Debug, Default)]
pub struct Stalls {
    current: Option<Stall>,
    /// The longest run so far.
    worst: Option<Stall>,
}

impl Stalls {
    /// Checks the effects `call` promises against the true state after it.
    pub fn behavior_finished(&mut self, call: &BehaviorCall, env: &SimEnv, vocab: &Vocabulary) {
        let (adds, dels) = promised(call, vocab);
        let truth = env.truth(vocab);
        let mut unmet: Vec<String> = adds.iter().filter(|a| !truth.atoms.contains(*a)).map(|a| why_false(&env.world, vocab, &env.grounding, a)).collect();
        unmet.extend(dels.iter().filter(|a| truth.atoms.contains(*a)).map(|a| format!("{} still holds after it", vocab.atom_text(a))));
        let text = call.text(vocab);
        if unmet.is_empty() {
            self.current = None;
            return;
        }
        let times = self.current.as_ref().filter(|s| s.call == text).map_or(0, |s| s.times) + 1;
        let stall = Stall { call: text, times, unmet };
        if self.worst.as_ref().is_none_or(|w| w.times <= times) {
            self.worst = Some(stall.clone());
        }
        self.current = Some(stall);
    }

    /// What to say about a failed episode: the behavior that most often
    /// finished in a row without its effects, when it did so at least twice.
    pub fn diagnosis(&self) -> Option<String> {
        let s = self.worst.as_ref().filter(|s| s.times >= 2)?;
        Some(format!(
            "behavior {} finished {} times in a row without its effects: {}; the scene cannot do what the behavior promises (see docs/sim.md, \"When a behavior never achieves its effects\")",
            s.call,
            s.times,
            s.unmet.join("; ")
        ))
    }
}

/// The unconditional literals a behavior call's effect promises (those
/// under `when`/`forall` depend on the state and are not checked).
fn promised(call: &BehaviorCall, vocab: &Vocabulary) -> (Vec<AtomKey>, Vec<AtomKey>) {
    let (mut adds, mut dels) = (Vec::new(), Vec::new());
    let Some(action) = vocab.domain.actions.get(call.action.index()) else { return (adds, dels) };
    let mut stack = vec![&action.effect];
    while let Some(e) = stack.pop() {
        match &e.kind {
            EffectKind::And { args } => stack.extend(args),
            EffectKind::Add { atom } | EffectKind::Delete { atom } => {
                let args: Option<Vec<_>> = atom
                    .args
                    .iter()
                    .map(|t| match *t {
                        Term::Object(o) => Some(o),
                        Term::Var(v) => call.args.get(v.index()).copied(),
                    })
                    .collect();
                let Some(args) = args else { continue };
                let key = AtomKey::new(atom.predicate, args);
                if matches!(e.kind, EffectKind::Add { .. }) {
                    adds.push(key)
                } else {
                    dels.push(key)
                }
            }
            EffectKind::Forall { .. } | EffectKind::When { .. } | EffectKind::Numeric { .. } | EffectKind::Invalid => {}
        }
    }
    // A literal both added and deleted is added (PDDL applies deletes first).
    dels.retain(|d| !adds.contains(d));
    (adds, dels)
}
