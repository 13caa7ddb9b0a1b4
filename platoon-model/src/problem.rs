//! The typed error of validation: a value that a key of the scenario (or of its fault list)
//! cannot take, and what was expected there.

/// A value that a key cannot take. [`ScenarioError::Invalid`](crate::ScenarioError::Invalid)
/// adds where the key was set (file and line, or the override).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("key `{key}`: {message}")]
pub struct KeyProblem {
    /// The key in the bracket form of scenario errors (`disturbances[0].profile.width`,
    /// `faults[2].start`; empty for the top level).
    pub key: String,
    /// What was expected, and what was found.
    pub message: String,
}

impl KeyProblem {
    pub fn new(key: impl Into<String>, message: impl Into<String>) -> KeyProblem {
        KeyProblem {
            key: key.into(),
            message: message.into(),
        }
    }
}
