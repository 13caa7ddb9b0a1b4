//! `platoon __plant` (hidden) and the standalone `plant` binary: the plant process of a
//! supervised run.

use super::child::{from_environment, init_child_logging};
use crate::args::Mode;
use crate::error::{exit_status, CliError};
use clap::Args;

/// Arguments of the plant process (the scenario and namespace come in the environment).
#[derive(Debug, Clone, Args)]
pub struct PlantRoleArgs {
    #[arg(long, value_enum, default_value_t = Mode::Lockstep)]
    pub mode: Mode,
}

/// Runs the plant of the run the environment names.
pub fn run(args: &PlantRoleArgs) -> Result<(), CliError> {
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
            CliError::Plant(e)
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

/// Entry point of the standalone `plant` binary.
pub fn main() -> i32 {
    let cli = <PlantCli as clap::Parser>::parse();
    exit_status(run(&cli.args))
}
