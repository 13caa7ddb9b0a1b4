//! The plant and vehicle-agent processes a supervised run starts (hidden subcommands of
//! `platoon`, and the standalone `plant` and `vehicle-agent` binaries). The resolved scenario
//! and the run's iceoryx2 namespace come in the environment.

use crate::cli::{AgentRoleArgs, CliError, Mode, PlantRoleArgs};
use crate::runtime::ENV_SCENARIO;
use platoon_ipc::RunNamespace;
use platoon_model::{Scenario, ScenarioError};

/// Logs of a child process: plain `LEVEL target: file:line: message` lines on stderr, which
/// the supervisor reads, echoes and records as `foxglove.Log`.
fn init_child_logging() {
    let _ = tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_ansi(false)
        .without_time()
        .with_file(true)
        .with_line_number(true)
        .with_max_level(tracing::Level::INFO)
        .try_init();
}

fn from_environment() -> Result<(Scenario, RunNamespace), CliError> {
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

pub fn plant_role(args: &PlantRoleArgs) -> Result<(), CliError> {
    init_child_logging();
    let (scenario, ns) = from_environment()?;
    let pacing = match args.mode {
        Mode::Realtime => plant::Pacing::Realtime,
        _ => plant::Pacing::Lockstep,
    };
    plant::run_plant_process(&scenario, &ns, pacing)
        .map(|_| ())
        .map_err(|e| {
            tracing::error!("plant: {e}");
            CliError::RunFailed(format!("plant: {e}"))
        })
}

pub fn agent_role(args: &AgentRoleArgs) -> Result<(), CliError> {
    init_child_logging();
    let (scenario, ns) = from_environment()?;
    vehicle_agent::run_agent_process(
        &scenario,
        &ns,
        args.vehicle,
        args.mode == Mode::Realtime,
        args.floor,
    )
    .map(|_| ())
    .map_err(|e| {
        tracing::error!("vehicle-agent {}: {e}", args.vehicle);
        CliError::RunFailed(format!("vehicle-agent {}: {e}", args.vehicle))
    })
}

#[derive(Debug, clap::Parser)]
#[command(
    name = "plant",
    about = "The plant process of a `platoon run` (started by the supervisor)"
)]
struct PlantCli {
    #[command(flatten)]
    args: PlantRoleArgs,
}

#[derive(Debug, clap::Parser)]
#[command(
    name = "vehicle-agent",
    about = "A vehicle-agent process of a `platoon run` (started by the supervisor)"
)]
struct AgentCli {
    #[command(flatten)]
    args: AgentRoleArgs,
}

fn exit_code(r: Result<(), CliError>) -> i32 {
    match r {
        Ok(()) => 0,
        Err(e) => {
            crate::console::note!("error: {e}");
            e.exit_code()
        }
    }
}

/// Entry point of the standalone `plant` binary.
pub fn plant_main() -> i32 {
    let cli = <PlantCli as clap::Parser>::parse();
    exit_code(plant_role(&cli.args))
}

/// Entry point of the standalone `vehicle-agent` binary.
pub fn vehicle_agent_main() -> i32 {
    let cli = <AgentCli as clap::Parser>::parse();
    exit_code(agent_role(&cli.args))
}
