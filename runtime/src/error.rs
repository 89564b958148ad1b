//! The runtime's error type. A robot stack's components fail with their own
//! error types ([`ComponentError`] boxes any of them); the executor wraps
//! each failure in the [`RuntimeError`] variant that names the component,
//! so a caller can tell a camera fault from a bad artifact or a task the
//! planner cannot ground without parsing messages.

use std::fmt;

/// What a component implementation (perception, a policy, the environment,
/// a model) returns on failure: any error, boxed. `"text".into()` and `?` on
/// the stack's own error types both produce one.
pub type ComponentError = Box<dyn std::error::Error + Send + Sync + 'static>;

/// Why a runtime call failed.
#[derive(Debug)]
#[non_exhaustive]
pub enum RuntimeError {
    /// The robot stack's `Perception` failed.
    Perception(ComponentError),
    /// `Policies::start` or `Policy::act` failed for this behavior.
    Policy { behavior: String, source: ComponentError },
    /// The robot stack's `Environment` failed to observe or to act.
    Environment(ComponentError),
    /// The task cannot be grounded for planning (an unsupported construct,
    /// or a grounding limit).
    Grounding(String),
    /// An artifact manifest, a model file or a model's output is wrong.
    Artifact(String),
    /// A value handed to the runtime is malformed: a tensor whose shape and
    /// data disagree, an atom that does not parse or names unknown symbols.
    Invalid(String),
    /// The API was used out of order (a step after the episode stopped).
    State(String),
}

impl RuntimeError {
    /// The same error with the component and the cause spelled out, for
    /// people (`Display` says the same).
    pub fn message(&self) -> String {
        self.to_string()
    }

    pub(crate) fn policy(behavior: &str, source: ComponentError) -> Self {
        RuntimeError::Policy { behavior: behavior.to_string(), source }
    }
}

impl fmt::Display for RuntimeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RuntimeError::Perception(e) => write!(f, "perception failed: {e}"),
            RuntimeError::Policy { behavior, source } => write!(f, "the policy of {behavior} failed: {source}"),
            RuntimeError::Environment(e) => write!(f, "the environment failed: {e}"),
            RuntimeError::Grounding(m) => write!(f, "grounding failed: {m}"),
            RuntimeError::Artifact(m) | RuntimeError::Invalid(m) | RuntimeError::State(m) => f.write_str(m),
        }
    }
}

impl std::error::Error for RuntimeError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            RuntimeError::Perception(e) | RuntimeError::Environment(e) | RuntimeError::Policy { source: e, .. } => Some(e.as_ref()),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_the_component_and_keeps_the_cause() {
        let e = RuntimeError::policy("(open-drawer drawer)", "gripper stalled".into());
        assert_eq!(e.to_string(), "the policy of (open-drawer drawer) failed: gripper stalled");
        assert_eq!(std::error::Error::source(&e).map(|s| s.to_string()).as_deref(), Some("gripper stalled"));
        let io = std::io::Error::new(std::io::ErrorKind::TimedOut, "camera timed out");
        let e = RuntimeError::Perception(Box::new(io));
        assert!(e.to_string().contains("camera timed out"));
    }
}
