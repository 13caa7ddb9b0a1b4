//! Why the iceoryx2 set-up failed ([`IpcError`]), with the service or port it concerns.

use std::fmt;

/// Why the iceoryx2 set-up failed, with the service or port it concerns.
#[derive(Debug)]
pub struct IpcError {
    pub what: String,
    pub cause: String,
}

impl fmt::Display for IpcError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "iceoryx2: {}: {}", self.what, self.cause)
    }
}

impl std::error::Error for IpcError {}

/// Attaches what was attempted to an iceoryx2 error.
pub fn ipc<T, E: fmt::Debug>(what: &str, r: Result<T, E>) -> Result<T, IpcError> {
    r.map_err(|e| IpcError {
        what: what.to_string(),
        cause: format!("{e:?}"),
    })
}

pub(crate) fn ipc_err(what: impl Into<String>) -> impl FnOnce(&dyn fmt::Debug) -> IpcError {
    let what = what.into();
    move |cause| IpcError {
        what,
        cause: format!("{cause:?}"),
    }
}
