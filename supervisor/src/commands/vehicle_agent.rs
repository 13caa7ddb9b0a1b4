//! `platoon __vehicle-agent` (hidden) and the standalone `vehicle-agent` binary: one vehicle
//! agent process of a supervised run.

use super::child::{from_environment, init_child_logging};
use crate::args::Mode;
use crate::error::{exit_status, CliError};
use clap::Args;

/// Arguments of a vehicle-agent process.
#[derive(Debug, Clone, Args)]
pub struct AgentRoleArgs {
    /// Vehicle id (0 = leader).
    #[arg(long)]
    pub vehicle: usize,
    /// Answer every step at once with a zero control (no math): the benchmark floor.
    #[arg(long)]
    pub floor: bool,
    #[arg(long, value_enum, default_value_t = Mode::Lockstep)]
    pub mode: Mode,
}

/// Runs the agent of `args.vehicle` in the run the environment names.
pub fn run(args: &AgentRoleArgs) -> Result<(), CliError> {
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
    .map_err(|source| {
        tracing::error!("vehicle-agent {}: {source}", args.vehicle);
        CliError::VehicleAgent {
            vehicle: args.vehicle,
            source,
        }
    })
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

/// Entry point of the standalone `vehicle-agent` binary.
pub fn main() -> i32 {
    let cli = <AgentCli as clap::Parser>::parse();
    exit_status(run(&cli.args))
}
