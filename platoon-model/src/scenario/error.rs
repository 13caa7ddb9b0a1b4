//! The user-facing error of scenario resolution: what went wrong, and in which file, line or
//! override.

use crate::problem::KeyProblem;

/// Why a scenario could not be resolved. Every variant names where the problem is.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    #[error("{path}: cannot read the scenario file: {source}")]
    Read {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: cannot read the scenario file: it is {what}, not a regular file")]
    NotAFile { path: String, what: &'static str },
    #[error(
        "{path}: cannot read the scenario file: it has {bytes} bytes, more than the limit of {limit}"
    )]
    TooLarge {
        path: String,
        bytes: u64,
        limit: u64,
    },
    #[error("{path}: TOML syntax error: {message}")]
    Syntax { path: String, message: String },
    #[error("{origin}: key `{key}`: {message}")]
    Invalid {
        /// The file, or the `--set` override, that holds the bad value.
        origin: String,
        key: String,
        message: String,
    },
    #[error("{origin}: {message}")]
    Override {
        /// `--set \`spec\``, or the named option it came from (e.g. `--dt 0`).
        origin: String,
        message: String,
    },
}

impl ScenarioError {
    /// `problem`, blamed on `origin` (a file, `FILE:LINE`, or an override).
    pub(crate) fn invalid(origin: impl Into<String>, problem: KeyProblem) -> ScenarioError {
        let KeyProblem { key, message } = problem;
        ScenarioError::Invalid {
            origin: origin.into(),
            key,
            message,
        }
    }
}
