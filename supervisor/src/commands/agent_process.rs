//! `platoon __vehicle-agent` (hidden) and the standalone `vehicle-agent` binary: one vehicle
//! agent process of a supervised run.

use super::child::{environment_error, init_child_logging, run_environment};
use crate::args::Mode;
use crate::error::{exit_status, CliError};
use clap::Args;

/// Arguments of a vehicle-agent process.
#[derive(Debug, Clone, Args)]
pub struct AgentRoleArgs {
    /// Vehicle id (0 = leader); default: `PLATOON_VEHICLE` of the environment.
    #[arg(long)]
    pub vehicle: Option<usize>,
    /// Answer every step at once with a zero control (no math): the benchmark floor.
    #[arg(long)]
    pub floor: bool,
    /// lockstep or realtime; default: `PLATOON_MODE` of the environment, else lockstep.
    #[arg(long, value_enum)]
    pub mode: Option<Mode>,
}

/// Runs the agent of `args.vehicle` (or of `PLATOON_VEHICLE`) in the run the environment names.
pub fn run(args: &AgentRoleArgs) -> Result<(), CliError> {
    init_child_logging();
    let env = run_environment()?;
    let vehicle = args.vehicle.or(env.vehicle).ok_or_else(|| {
        environment_error(format!(
            "no --vehicle, and {} is not set",
            platoon_ipc::environment::ENV_VEHICLE
        ))
    })?;
    let realtime = args.mode.map_or(env.realtime, |m| m == Mode::Realtime);
    vehicle_agent::run_agent_process(&env.scenario, &env.ns, vehicle, realtime, args.floor)
        .map(|_| ())
        .map_err(|source| {
            tracing::error!("vehicle-agent {vehicle}: {source}");
            CliError::VehicleAgent { vehicle, source }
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
