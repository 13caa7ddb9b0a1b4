//! What the plant and vehicle-agent processes of a supervised run share: their logging, and
//! the resolved scenario and the run's iceoryx2 namespace, which come in the environment.

use crate::error::CliError;
use platoon_ipc::{RunEnvironment, RunEnvironmentError, RunNamespace};
use platoon_model::{Scenario, ScenarioError};

/// Logs of a child process: plain `LEVEL target: file:line: message` lines on stderr, which
/// the supervisor reads, echoes and records as `foxglove.Log`.
pub(super) fn init_child_logging() {
    let _ = tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_ansi(false)
        .without_time()
        .with_file(true)
        .with_line_number(true)
        .with_max_level(tracing::Level::INFO)
        .try_init();
}

/// The scenario and the namespace `platoon run` put in the environment of its children.
pub(super) fn from_environment() -> Result<(Scenario, RunNamespace), CliError> {
    let env = run_environment()?;
    Ok((env.scenario, env.ns))
}

/// The run `platoon run` put in the environment of its children.
pub(super) fn run_environment() -> Result<RunEnvironment, CliError> {
    RunEnvironment::from_env().map_err(|e| match e {
        RunEnvironmentError::Scenario(e) => CliError::Scenario(e),
        other => environment_error(other.to_string()),
    })
}

/// A problem with the environment of a child, as a scenario error of origin `environment`.
pub(super) fn environment_error(message: String) -> CliError {
    CliError::Scenario(ScenarioError::Invalid {
        origin: "environment".into(),
        key: "run".into(),
        message,
    })
}
