//! `platoon show`: the resolved scenario (after every override) as TOML.

use crate::args::ScenarioArgs;
use crate::error::CliError;

/// `platoon show [SCENARIO] [options]`.
pub fn run(args: &ScenarioArgs) -> Result<(), CliError> {
    crate::console::out(&args.resolve()?.to_toml()).map_err(CliError::Stdout)
}
