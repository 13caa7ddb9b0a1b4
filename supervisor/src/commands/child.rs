//! What the plant and vehicle-agent processes of a supervised run share: their logging, and
//! the resolved scenario and the run's iceoryx2 namespace, which come in the environment.

use crate::error::CliError;
use crate::runtime::ENV_SCENARIO;
use platoon_ipc::RunNamespace;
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
    let missing = |what: &str| {
        CliError::Scenario(ScenarioError::Invalid {
            origin: "environment".into(),
            key: what.into(),
            message: "expected the variable set by `platoon run` (this process is started by the supervisor)".into(),
        })
    };
    let text = std::env::var(ENV_SCENARIO).map_err(|_| missing(ENV_SCENARIO))?;
    let prefix =
        std::env::var(RunNamespace::ENV_PREFIX).map_err(|_| missing(RunNamespace::ENV_PREFIX))?;
    let scenario = Scenario::resolve_text(&format!("${ENV_SCENARIO}"), &text)?;
    let ns = RunNamespace::existing(prefix, &scenario);
    Ok((scenario, ns))
}
