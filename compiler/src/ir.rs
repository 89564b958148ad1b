//! The typed IR: what a domain or problem *means*. Names are interned
//! [`Symbol`]s, every reference is a resolved id into a contiguous table,
//! parameters carry their types, and every node keeps its source span.
//! It is serde-serializable because the planner, the runtime and external
//! tools read it (`bladec check --emit ir`).

use crate::intern::{Interner, Symbol};
use bladec_grammar::ast::{ActionKeyword, ArithOp, AssignOp, CompareOp, PredicateKind};
use bladec_grammar::Span;
use serde::{Deserialize, Serialize};

macro_rules! id {
    ($($name:ident),*) => {$(
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
        #[serde(transparent)]
        pub struct $name(pub u32);
        impl $name {
            pub fn index(self) -> usize { self.0 as usize }
        }
    )*};
}
id!(TypeId, PredId, FuncId, ObjectId, VarId, ActionId, PrimId, StateId);

impl TypeId {
    /// The root type, present in every domain.
    pub const OBJECT: TypeId = TypeId(0);
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TypeDef {
    pub name: Symbol,
    /// Direct supertypes; empty only for `object`.
    pub parents: Vec<TypeId>,
    /// Where it was first declared (`None` for the implicit `object`).
    pub span: Option<Span>,
}

/// A constant (domain) or object (problem). Typed by a union of types.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObjectDef {
    pub name: Symbol,
    pub types: Vec<TypeId>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Param {
    pub name: Symbol,
    /// A union (`either`); `[object]` when untyped.
    pub types: Vec<TypeId>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PredicateDef {
    pub name: Symbol,
    pub params: Vec<Param>,
    pub kind: PredicateKind,
    /// Defined by a `:derived` rule rather than by effects.
    pub derived: bool,
    pub doc: Option<String>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FunctionDef {
    pub name: Symbol,
    pub params: Vec<Param>,
    pub doc: Option<String>,
    pub span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Term {
    Var(VarId),
    Object(ObjectId),
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Atom {
    pub predicate: PredId,
    pub args: Vec<Term>,
    pub span: Span,
}

impl Atom {
    /// Same predicate and arguments (spans ignored).
    pub fn same_as(&self, other: &Atom) -> bool {
        self.predicate == other.predicate && self.args == other.args
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Fluent {
    pub function: FuncId,
    pub args: Vec<Term>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Formula {
    #[serde(flatten)]
    pub kind: FormulaKind,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "op", rename_all = "lowercase")]
pub enum FormulaKind {
    And {
        args: Vec<Formula>,
    },
    Or {
        args: Vec<Formula>,
    },
    Not {
        arg: Box<Formula>,
    },
    Imply {
        premise: Box<Formula>,
        conclusion: Box<Formula>,
    },
    Exists {
        vars: Vec<VarId>,
        body: Box<Formula>,
    },
    Forall {
        vars: Vec<VarId>,
        body: Box<Formula>,
    },
    Atom {
        atom: Atom,
    },
    Equal {
        left: Term,
        right: Term,
    },
    Compare {
        cmp: CompareOp,
        left: NumExpr,
        right: NumExpr,
    },
    /// Stands for input that did not resolve (already reported); evaluates to false.
    Invalid,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "op", rename_all = "lowercase")]
pub enum NumExpr {
    Number { value: f64, span: Span },
    Fluent { fluent: Fluent },
    Binary { arith: ArithOp, left: Box<NumExpr>, right: Box<NumExpr>, span: Span },
    Neg { arg: Box<NumExpr>, span: Span },
    Invalid { span: Span },
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Effect {
    #[serde(flatten)]
    pub kind: EffectKind,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "op", rename_all = "lowercase")]
pub enum EffectKind {
    And { args: Vec<Effect> },
    Add { atom: Atom },
    Delete { atom: Atom },
    Forall { vars: Vec<VarId>, body: Box<Effect> },
    When { condition: Formula, body: Box<Effect> },
    Numeric { assign: AssignOp, fluent: Fluent, value: NumExpr },
    Invalid,
}

/// A precondition at one level: 1 is planned over, >= 2 checked in the now.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LeveledCondition {
    pub level: u32,
    pub formula: Formula,
}

/// One step of a behavior body. Omitted trailing arguments are simply absent.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Step {
    pub primitive: PrimId,
    pub args: Vec<Term>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BodyDef {
    pub steps: Vec<Step>,
    /// The legal shape it matched (e.g. `C`), when it matched one.
    pub shape: Option<String>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VarDef {
    pub name: Symbol,
    pub types: Vec<TypeId>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ActionDef {
    pub name: Symbol,
    pub keyword: ActionKeyword,
    /// All variables of the action: its parameters first (`VarId(0..arity)`),
    /// then every quantified variable.
    pub vars: Vec<VarDef>,
    pub arity: u32,
    /// Sorted by level; at most one entry per level.
    pub preconditions: Vec<LeveledCondition>,
    pub effect: Effect,
    pub body: Option<BodyDef>,
    pub doc: Option<String>,
    pub span: Span,
}

impl ActionDef {
    pub fn params(&self) -> &[VarDef] {
        &self.vars[..self.arity as usize]
    }

    pub fn precondition(&self, level: u32) -> Option<&Formula> {
        self.preconditions.iter().find(|c| c.level == level).map(|c| &c.formula)
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DerivedDef {
    pub predicate: PredId,
    /// Head parameters first, then quantified variables.
    pub vars: Vec<VarDef>,
    pub formula: Formula,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PrimitiveDef {
    pub name: Symbol,
    pub params: Vec<Symbol>,
    pub from: Vec<StateId>,
    pub to: StateId,
    pub doc: Option<String>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShapeDef {
    /// Not interned: shape names (`A`..`D`) must not decide how same-named
    /// objects of a problem are spelled.
    pub name: String,
    /// Each step: the primitive and the shape variables (by index) it takes.
    pub steps: Vec<(PrimId, Vec<u32>)>,
    pub var_names: Vec<Symbol>,
    pub doc: Option<String>,
    pub span: Span,
}

/// The contact primitives, gripper automaton and legal body shapes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PrimitiveLib {
    pub name: Symbol,
    pub states: Vec<Symbol>,
    pub primitives: Vec<PrimitiveDef>,
    pub shapes: Vec<ShapeDef>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Domain {
    pub name: Symbol,
    pub symbols: Interner,
    pub requirements: Vec<String>,
    pub types: Vec<TypeDef>,
    pub constants: Vec<ObjectDef>,
    pub predicates: Vec<PredicateDef>,
    pub functions: Vec<FunctionDef>,
    pub actions: Vec<ActionDef>,
    pub derived: Vec<DerivedDef>,
    /// The primitive library the bodies were checked against.
    pub primitives: PrimitiveLib,
    pub name_span: Span,
    pub span: Span,
}

impl Domain {
    pub fn name_of(&self, s: Symbol) -> &str {
        self.symbols.resolve(s)
    }

    pub fn predicate_by_name(&self, name: &str) -> Option<PredId> {
        let sym = self.symbols.get(name)?;
        self.predicates.iter().position(|p| p.name == sym).map(|i| PredId(i as u32))
    }

    pub fn action_by_name(&self, name: &str) -> Option<ActionId> {
        let sym = self.symbols.get(name)?;
        self.actions.iter().position(|a| a.name == sym).map(|i| ActionId(i as u32))
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GroundAtom {
    pub predicate: PredId,
    pub args: Vec<ObjectId>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InitValue {
    pub function: FuncId,
    pub args: Vec<ObjectId>,
    pub value: f64,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Metric {
    pub maximize: bool,
    pub expr: NumExpr,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Problem {
    pub name: Symbol,
    pub domain_name: Symbol,
    /// Extends the domain's table: the domain's symbols keep their ids.
    pub symbols: Interner,
    /// The domain's constants first (same ids), then the problem's objects.
    pub objects: Vec<ObjectDef>,
    pub init: Vec<GroundAtom>,
    pub init_values: Vec<InitValue>,
    /// Variables bound by quantifiers in the goal.
    pub goal_vars: Vec<VarDef>,
    pub goal: Formula,
    pub metric: Option<Metric>,
    pub span: Span,
}

impl Problem {
    pub fn object_by_name(&self, name: &str) -> Option<ObjectId> {
        let sym = self.symbols.get(name)?;
        self.objects.iter().position(|o| o.name == sym).map(|i| ObjectId(i as u32))
    }
}
