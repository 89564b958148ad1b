//! The one diagnostic type of bladec. Every layer (lexer, parser, resolver,
//! checks, demos) reports through it; renderers (ariadne in the CLI, LSP
//! conversion in `lsp/`) live at the edge. Codes are stable: once published a
//! code keeps its meaning, so tools and docs can refer to it.

use crate::span::Span;
use serde::Serialize;

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Severity {
    Error,
    Warning,
}

macro_rules! codes {
    ($($variant:ident = $code:literal, $severity:ident, $title:literal;)*) => {
        /// Stable diagnostic codes. `E` codes are errors, `W` codes warnings.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum Code { $($variant),* }

        impl Code {
            pub const ALL: &'static [Code] = &[$(Code::$variant),*];

            pub fn as_str(self) -> &'static str {
                match self { $(Code::$variant => $code),* }
            }

            /// One line saying what the code is about (used by `bladec explain`).
            pub fn title(self) -> &'static str {
                match self { $(Code::$variant => $title),* }
            }

            pub fn default_severity(self) -> Severity {
                match self { $(Code::$variant => Severity::$severity),* }
            }

            pub fn parse(s: &str) -> Option<Code> {
                match s.to_ascii_uppercase().as_str() { $($code => Some(Code::$variant),)* _ => None }
            }
        }
    };
}

codes! {
    // Lexical and syntactic errors.
    InvalidCharacter = "E0001", Error, "a character that cannot start any BPDDL token";
    UnclosedParen = "E0002", Error, "an opening parenthesis is never closed";
    UnmatchedParen = "E0003", Error, "a closing parenthesis has no opening partner";
    TooDeep = "E0004", Error, "expressions nested deeper than bladec accepts";
    Expected = "E0005", Error, "the parser expected a different kind of element here";
    UnknownKeyword = "E0006", Error, "an unknown section or keyword";
    MissingPart = "E0007", Error, "a required part of a definition is missing";
    Unsupported = "E0008", Error, "a PDDL feature that bladec does not support";
    OutsideDefine = "E0009", Error, "a section or form outside of `(define ...)`";
    DuplicateSection = "E0010", Error, "a section or keyword given twice";
    NoDefinition = "E0011", Error, "the file contains no `(define ...)`";
    InvalidNumber = "E0012", Error, "a malformed number";
    // Name resolution and typing.
    UndeclaredPredicate = "E0101", Error, "a predicate that is not declared";
    UndeclaredType = "E0102", Error, "a type that is not declared";
    UndeclaredObject = "E0103", Error, "an object or constant that is not declared";
    UndeclaredVariable = "E0104", Error, "a variable that is not bound by a parameter list or quantifier";
    WrongArity = "E0105", Error, "a predicate, function or primitive used with the wrong number of arguments";
    TypeMismatch = "E0106", Error, "an argument whose type can never match the parameter's type";
    Duplicate = "E0107", Error, "a name defined twice";
    UndeclaredFunction = "E0108", Error, "a numeric function that is not declared";
    TypeCycle = "E0109", Error, "a type that is its own supertype";
    DomainMismatch = "E0110", Error, "a problem that names a different domain";
    GeometricInLevelOne = "E0111", Error, "a geometric predicate in a level-1 precondition";
    BadLevel = "E0112", Error, "an invalid precondition level";
    DerivedMisuse = "E0113", Error, "a derived predicate used where only basic predicates may appear";
    FreeVariable = "E0114", Error, "a variable in a problem's initial state or goal that no quantifier binds";
    NumericMisuse = "E0115", Error, "a numeric expression where it does not belong, or a malformed one";
    UnstratifiedDerived = "E0116", Error, "derived predicates that depend on their own negation";
    // Behavior bodies.
    UnknownPrimitive = "E0201", Error, "a body step that is not a contact primitive";
    PrimitiveArity = "E0202", Error, "a contact primitive given more arguments than it takes";
    IllegalBodyShape = "E0203", Error, "a body that matches none of the legal body shapes";
    GripperViolation = "E0204", Error, "a body the gripper automaton cannot execute";
    // Demonstration files (`bladec verify`, `annotate`, `segment`; docs/demos.md).
    DemoMalformed = "E0300", Error, "a demonstration file bladec cannot use (the message says why)";
    DemoSyntax = "E0301", Error, "a demo that is not valid JSON (in JSONL, each line must be one complete object)";
    DemoField = "E0302", Error, "a demo field that is missing, given twice, or of the wrong type";
    DemoFrames = "E0303", Error, "a frame range that is reversed or lies past the demo's last frame";
    DemoOrder = "E0304", Error, "segments out of time order (they may share only a boundary frame)";
    DemoBehavior = "E0305", Error, "a segment whose behavior the domain lacks, or with the wrong number of arguments";
    DemoObject = "E0306", Error, "a demo object that is unknown, of the wrong type for its parameter, or of a type the domain lacks";
    DemoAtom = "E0307", Error, "an `init` atom that is malformed, over an unknown predicate, or with the wrong number of arguments";
    DemoStream = "E0308", Error, "a proprioception stream row that cannot be read (CSV or JSONL `t, gripper_width, contact`)";
    // Warnings.
    UnusedParameter = "W0001", Warning, "a parameter that nothing uses";
    UnusedPredicate = "W0002", Warning, "a predicate that no behavior, derived predicate or problem uses";
    OmittedArgument = "W0003", Warning, "a contact primitive with arguments left out";
    UnknownRequirement = "W0004", Warning, "a requirement flag bladec does not know";
    UnsatisfiablePrecondition = "W0005", Warning, "a precondition that requires an atom and its negation";
    MissingBody = "W0006", Warning, "a behavior without a `:body`";
    ShadowedVariable = "W0007", Warning, "a quantified variable that hides an outer one";
    UnreachableVisibility = "W0008", Warning, "a visibility predicate that no behavior can make true";
    ContradictoryEffect = "W0009", Warning, "an effect that both adds and deletes the same atom";
    // Demo verification (Algorithm 1) shown by the language server.
    DemoRegenerate = "W0100", Warning, "a behavior whose error rate against the demos exceeds the threshold: regenerate it or fix the literal";
    DemoVerified = "W0101", Warning, "a behavior's error rate against the demos, below the threshold (information, or a hint when no occurrence fails)";
}

impl std::fmt::Display for Code {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A span with a message, attached to a diagnostic.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Label {
    pub span: Span,
    pub message: String,
}

/// A machine-applicable replacement (used by LSP code actions and `--fix`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Suggestion {
    pub span: Span,
    pub replacement: String,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Diagnostic {
    pub code: Code,
    pub severity: Severity,
    pub message: String,
    /// The primary location; its message says what is wrong right there.
    pub primary: Label,
    /// Secondary locations (the earlier definition, the opening paren, ...).
    pub labels: Vec<Label>,
    pub help: Option<String>,
    pub suggestion: Option<Suggestion>,
}

impl Diagnostic {
    pub fn new(code: Code, span: Span, message: impl Into<String>) -> Self {
        Diagnostic {
            code,
            severity: code.default_severity(),
            message: message.into(),
            primary: Label { span, message: String::new() },
            labels: Vec::new(),
            help: None,
            suggestion: None,
        }
    }

    /// Sets the message shown under the primary span.
    pub fn label(mut self, message: impl Into<String>) -> Self {
        self.primary.message = message.into();
        self
    }

    pub fn with_label(mut self, span: Span, message: impl Into<String>) -> Self {
        self.labels.push(Label { span, message: message.into() });
        self
    }

    pub fn help(mut self, help: impl Into<String>) -> Self {
        self.help = Some(help.into());
        self
    }

    pub fn suggest(mut self, span: Span, replacement: impl Into<String>) -> Self {
        self.suggestion = Some(Suggestion { span, replacement: replacement.into() });
        self
    }

    pub fn is_error(&self) -> bool {
        self.severity == Severity::Error
    }

    pub fn span(&self) -> Span {
        self.primary.span
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_are_unique_and_round_trip() {
        let mut seen = std::collections::HashSet::new();
        for &code in Code::ALL {
            assert!(seen.insert(code.as_str()), "duplicate code {code}");
            assert_eq!(Code::parse(code.as_str()), Some(code));
            let is_warning = code.as_str().starts_with('W');
            assert_eq!(is_warning, code.default_severity() == Severity::Warning, "{code}");
        }
    }
}
