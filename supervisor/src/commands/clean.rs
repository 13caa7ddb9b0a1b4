//! `platoon clean`: removes what runs whose supervisor is gone left in shared memory and in
//! the iceoryx2 directories (a supervisor killed by SIGKILL cannot clean up after itself; its
//! children die with it). Runs whose supervisor lives are left alone. Every run also does this
//! when it starts.

use crate::error::CliError;
use platoon_ipc::RunNamespace;

/// `platoon clean`.
pub fn run() -> Result<(), CliError> {
    let removed = RunNamespace::sweep_stale_runs();
    let line = match removed {
        0 => "platoon clean: nothing left behind by runs whose supervisor is gone\n".to_string(),
        n => format!(
            "platoon clean: removed {n} files and directories of runs whose supervisor is gone\n"
        ),
    };
    crate::console::out(&line).map_err(CliError::Stdout)
}
