//! `platoon schema`: the JSON Schema of a resolved scenario.

use crate::error::CliError;
use platoon_model::Scenario;

/// `platoon schema`.
pub fn run() -> Result<(), CliError> {
    crate::console::out(&Scenario::json_schema()).map_err(CliError::Stdout)
}
