//! The abstract syntax tree: what the user wrote, organised into PDDL's
//! structure, with spans. It carries syntax only: names are unresolved and
//! keep their original spelling; meaning (resolved ids, types, kinds checked)
//! lives in the compiler's typed IR.

use crate::span::Span;
use smol_str::SmolStr;

/// A name (`pick-up`), variable (`?x`, text includes the `?`) or keyword.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Name {
    pub text: SmolStr,
    pub span: Span,
}

/// The type after `-` in a typed list. No names means the implicit `object`.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct TypeSpec {
    pub names: Vec<Name>,
    /// Written as `(either ...)`.
    pub either: bool,
    pub span: Option<Span>,
}

/// One entry of a typed list: `a - t`, `?x - (either t u)`, or untyped `b`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Typed {
    pub name: Name,
    pub ty: TypeSpec,
}

// A file holds one or two documents; boxing the domain would buy nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq)]
pub enum Document {
    Domain(Domain),
    Problem(Problem),
    Primitives(PrimitiveLib),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PredicateKind {
    /// Planned over; a classifier grounds it.
    Ordinary,
    /// Evaluated from scene geometry in the now; only in levels >= 2, effects and goals.
    Geometric,
    /// Whether an object can be observed (partial observability).
    Visibility,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Domain {
    pub name: Name,
    pub span: Span,
    pub requirements: Vec<Name>,
    pub types: Vec<Typed>,
    pub constants: Vec<Typed>,
    pub predicates: Vec<PredicateDecl>,
    pub functions: Vec<FunctionDecl>,
    pub actions: Vec<Action>,
    pub derived: Vec<Derived>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct PredicateDecl {
    pub name: Name,
    pub params: Vec<Typed>,
    pub kind: PredicateKind,
    /// Text of the `;` comment lines directly above the declaration.
    pub doc: Option<String>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct FunctionDecl {
    pub name: Name,
    pub params: Vec<Typed>,
    /// `number` unless stated otherwise (object fluents are unsupported).
    pub ty: Option<Name>,
    pub doc: Option<String>,
    pub span: Span,
}

/// `:action`, `:behavior` and `:mechanism` mean the same thing; the keyword is
/// kept so the formatter and the LSP can echo what the user wrote.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ActionKeyword {
    Action,
    Behavior,
    Mechanism,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Action {
    pub keyword: ActionKeyword,
    pub name: Name,
    pub params: Vec<Typed>,
    /// Level 1 is `:precondition`; `:precondition-level N` gives level N >= 2.
    pub preconditions: Vec<Precondition>,
    pub effect: Option<Effect>,
    pub body: Option<Body>,
    pub doc: Option<String>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Precondition {
    pub level: u32,
    /// The `:precondition` / `:precondition-level N` keyword (and number).
    pub keyword_span: Span,
    pub formula: Formula,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Derived {
    pub name: Name,
    pub params: Vec<Typed>,
    pub formula: Formula,
    pub span: Span,
}

/// A behavior's contact-primitive sequence, `(then (grasp ?x ?y) (move ?x))`.
#[derive(Clone, Debug, PartialEq)]
pub struct Body {
    pub steps: Vec<Step>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    pub name: Name,
    pub args: Vec<Term>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Term {
    Var(Name),
    Const(Name),
}

impl Term {
    pub fn name(&self) -> &Name {
        match self {
            Term::Var(n) | Term::Const(n) => n,
        }
    }

    pub fn span(&self) -> Span {
        self.name().span
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct AtomicFormula {
    pub predicate: Name,
    pub args: Vec<Term>,
    pub span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum CompareOp {
    #[serde(rename = "=")]
    Eq,
    #[serde(rename = "<")]
    Lt,
    #[serde(rename = "<=")]
    Le,
    #[serde(rename = ">")]
    Gt,
    #[serde(rename = ">=")]
    Ge,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Formula {
    And(Vec<Formula>, Span),
    Or(Vec<Formula>, Span),
    Not(Box<Formula>, Span),
    Imply(Box<Formula>, Box<Formula>, Span),
    Exists(Vec<Typed>, Box<Formula>, Span),
    Forall(Vec<Typed>, Box<Formula>, Span),
    Atom(AtomicFormula),
    Equal(Term, Term, Span),
    Compare(CompareOp, NumExpr, NumExpr, Span),
    /// Malformed input, already reported.
    Error(Span),
}

impl Formula {
    pub fn span(&self) -> Span {
        match self {
            Formula::And(_, s)
            | Formula::Or(_, s)
            | Formula::Not(_, s)
            | Formula::Imply(_, _, s)
            | Formula::Exists(_, _, s)
            | Formula::Forall(_, _, s)
            | Formula::Equal(_, _, s)
            | Formula::Compare(_, _, _, s)
            | Formula::Error(s) => *s,
            Formula::Atom(a) => a.span,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ArithOp {
    Add,
    Sub,
    Mul,
    Div,
}

#[derive(Clone, Debug, PartialEq)]
pub struct FluentTerm {
    pub function: Name,
    pub args: Vec<Term>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum NumExpr {
    Number(f64, Span),
    Fluent(FluentTerm),
    Binary(ArithOp, Box<NumExpr>, Box<NumExpr>, Span),
    Neg(Box<NumExpr>, Span),
    Error(Span),
}

impl NumExpr {
    pub fn span(&self) -> Span {
        match self {
            NumExpr::Number(_, s) | NumExpr::Binary(_, _, _, s) | NumExpr::Neg(_, s) | NumExpr::Error(s) => *s,
            NumExpr::Fluent(f) => f.span,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AssignOp {
    Assign,
    Increase,
    Decrease,
    ScaleUp,
    ScaleDown,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Effect {
    And(Vec<Effect>, Span),
    Add(AtomicFormula),
    Delete(AtomicFormula, Span),
    Forall(Vec<Typed>, Box<Effect>, Span),
    When(Formula, Box<Effect>, Span),
    Numeric { op: AssignOp, fluent: FluentTerm, value: NumExpr, span: Span },
    Error(Span),
}

impl Effect {
    pub fn span(&self) -> Span {
        match self {
            Effect::And(_, s) | Effect::Delete(_, s) | Effect::Forall(_, _, s) | Effect::When(_, _, s) | Effect::Error(s) => *s,
            Effect::Numeric { span, .. } => *span,
            Effect::Add(a) => a.span,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Problem {
    pub name: Name,
    pub domain: Option<Name>,
    pub span: Span,
    pub requirements: Vec<Name>,
    pub objects: Vec<Typed>,
    pub init: Vec<InitItem>,
    pub goal: Option<Formula>,
    pub metric: Option<Metric>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum InitItem {
    Atom(AtomicFormula),
    /// `(not (p a))`: redundant under the closed-world assumption but legal.
    Not(AtomicFormula, Span),
    Assign(FluentTerm, NumExpr, Span),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Metric {
    pub maximize: bool,
    pub expr: NumExpr,
    pub span: Span,
}

/// A library of contact primitives (the stdlib): gripper states, primitives
/// with their gripper transitions, and the legal body shapes.
#[derive(Clone, Debug, PartialEq)]
pub struct PrimitiveLib {
    pub name: Name,
    pub span: Span,
    pub states: Vec<Name>,
    pub primitives: Vec<PrimitiveDecl>,
    pub shapes: Vec<ShapeDecl>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct PrimitiveDecl {
    pub name: Name,
    pub params: Vec<Name>,
    /// Gripper states the primitive may start in.
    pub from: Vec<Name>,
    /// The gripper state it leaves behind.
    pub to: Option<Name>,
    pub doc: Option<String>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct ShapeDecl {
    pub name: Name,
    pub body: Body,
    pub doc: Option<String>,
    pub span: Span,
}
