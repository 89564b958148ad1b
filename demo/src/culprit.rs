//! Who likely caused a finding. A precondition literal that disagrees with
//! the map is only where an error *showed*: the value was set by an earlier
//! segment (or the demo's init), perhaps agreed with by later ones, and the
//! segments between could have been expected to change it. This module
//! names those suspects for one finding and shares one unit of blame among
//! them; `blame` sums the shares over demos.
//!
//! The suspects of a finding on atom `a` (found `v`, needed `!v`) at
//! segment `i`:
//! - the **checker** `i` (weight 1): its precondition may be wrong;
//! - the **setter** (weight 1), the segment whose effect (or precondition)
//!   gave `a` the value `v`, unless a later precondition agreed with `v`:
//!   then the value was right up to there and the setter is cleared;
//! - the **keeper** (weight 2), the last segment whose precondition agreed
//!   with `v`: it needed `a = v` and left it so, the usual place of a
//!   missing delete (or add);
//! - after the keeper (else the setter, else from the start), a **changer**
//!   (weight 2): a segment whose effects change the predicate of `a` for
//!   other arguments; a **toucher** (weight 1): one whose arguments
//!   include every object of `a`.
//!
//! Weights are normalised to shares summing to 1. The weights only rank:
//! a behavior whose missing effect breaks many later checks is a suspect
//! of all of them, while each innocent checker is a suspect of its own.

use super::episode::Origin;
use super::world::{Call, DomainIndex, World};
use serde::Serialize;

/// The part a suspect played in a finding.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    /// The segment whose precondition disagreed (or whose body or
    /// primitives were wrong).
    Checker,
    /// The segment that set the value found.
    Setter,
    /// The last segment that needed the value found and left it so.
    Keeper,
    /// A segment between that changes the atom's predicate for other arguments.
    Changer,
    /// A segment between that acts on every object of the atom.
    Toucher,
}

impl Role {
    fn weight(self) -> f64 {
        match self {
            Role::Checker | Role::Setter | Role::Toucher => 1.0,
            Role::Keeper | Role::Changer => 2.0,
        }
    }
}

/// One suspect of a finding.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Suspect {
    /// 0-based segment index in the demo.
    pub segment: u32,
    pub behavior: String,
    /// The behavior's index in the domain (for aggregation).
    #[serde(skip)]
    pub action: u32,
    pub role: Role,
    /// This suspect's part of the finding's one unit of blame.
    pub share: f64,
    /// Why it is a suspect, in words.
    pub why: String,
}

/// The segments that ran between the one that set the atom and the one
/// that contradicted it, and the suspects among them (shares summing to 1,
/// highest first).
pub struct Analysis {
    pub between: Vec<u32>,
    pub suspects: Vec<Suspect>,
}

/// One literal finding, as verification saw it.
pub struct LiteralFinding {
    pub segment: u32,
    pub atom: u32,
    pub found: bool,
    pub origin: Origin,
    pub confirmed: Option<u32>,
}

/// Suspects of a literal finding; `calls` are the demo's segments resolved,
/// all unrolled up to `f.segment` (so their groundings are in `world`).
pub fn literal(ix: &DomainIndex, world: &World, calls: &[Call], f: &LiteralFinding) -> Analysis {
    let key = world.key(f.atom);
    let (pred, objects) = (key[0], &key[1..]);
    let atom = world.atom_text(ix, f.atom);
    let value = if f.found { "true" } else { "false" };
    let name = |s: u32| ix.action_name(calls[s as usize].action);
    let mut weighted: Vec<(u32, Role, String)> = vec![(f.segment, Role::Checker, format!("its precondition needs {atom} to be {}", !f.found))];
    let setter = f.origin.segment();
    match (f.confirmed, setter) {
        (Some(_), _) | (None, None) => {}
        (None, Some(s)) => {
            let how = if matches!(f.origin, Origin::Effect(_)) { "its effect" } else { "its precondition" };
            weighted.push((s, Role::Setter, format!("{how} made {atom} {value}")));
        }
    }
    if let Some(c) = f.confirmed {
        let missing = if f.found { format!("a missing delete `(not {atom})`") } else { format!("a missing add `{atom}`") };
        weighted.push((c, Role::Keeper, format!("it needs {atom} {value} and leaves it so: {missing}?")));
    }
    // The value was last known right at the keeper, else at the setter.
    let from = f.confirmed.or(setter).map_or(0, |s| s + 1);
    let between: Vec<u32> = (from..f.segment).collect();
    for &j in &between {
        let call = &calls[j as usize];
        let changes = grounding(world, call).is_some_and(|g| g.updates.iter().any(|u| world.key(u.atom)[0] == pred));
        if changes {
            weighted.push((j, Role::Changer, format!("its effects change `{}` but not {atom}", ix.predicate_name(bladec_compiler::ir::PredId(pred)))));
        } else if !objects.is_empty() && objects.iter().all(|o| call.args.contains(o)) {
            weighted.push((
                j,
                Role::Toucher,
                format!("it acts on {} and leaves {atom} {value}", objects.iter().map(|&o| world.object_name(o)).collect::<Vec<_>>().join(", ")),
            ));
        }
    }
    let total: f64 = weighted.iter().map(|(_, r, _)| r.weight()).sum();
    let mut suspects: Vec<Suspect> = weighted
        .into_iter()
        .map(|(segment, role, why)| Suspect {
            segment,
            behavior: name(segment),
            action: calls[segment as usize].action.0,
            role,
            share: role.weight() / total,
            why,
        })
        .collect();
    suspects.sort_by(|a, b| b.share.total_cmp(&a.share).then(a.segment.cmp(&b.segment)));
    Analysis { between, suspects }
}

/// The checker alone (body and gripper findings: the segment's own body
/// or primitives) or with the segment that last set one of the condition's
/// atoms (non-literal conditions), shares even.
pub fn local(ix: &DomainIndex, calls: &[Call], segment: u32, setter: Option<u32>) -> Analysis {
    let mut segs = vec![(segment, Role::Checker)];
    if let Some(s) = setter.filter(|&s| s != segment) {
        segs.push((s, Role::Setter));
    }
    let share = 1.0 / segs.len() as f64;
    let suspects = segs
        .into_iter()
        .filter_map(|(s, role)| {
            let call = calls.get(s as usize)?;
            let why = match role {
                Role::Checker => "the check failed in this segment".to_string(),
                _ => "it last set an atom of the condition".to_string(),
            };
            Some(Suspect { segment: s, behavior: ix.action_name(call.action), action: call.action.0, role, share, why })
        })
        .collect();
    Analysis { between: setter.map_or_else(Vec::new, |s| (s + 1..segment).collect()), suspects }
}

fn grounding<'w>(world: &'w World, call: &Call) -> Option<&'w super::world::Grounded> {
    let mut key = Vec::with_capacity(call.args.len() + 1);
    key.push(call.action.0);
    key.extend_from_slice(&call.args);
    world.grounding(&key).map(|g| &world.groundings[g])
}
