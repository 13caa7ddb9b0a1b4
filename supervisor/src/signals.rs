//! The supervisor's stop signals: SIGINT (Ctrl-C), SIGTERM and SIGHUP (the terminal closed) all
//! set one flag. Every mode polls it between steps, stops its children, finishes the recording
//! and exits with 128 + the signal.

use std::sync::atomic::{AtomicI32, Ordering};

/// The signals that stop a run.
pub const STOP_SIGNALS: [libc::c_int; 3] = [libc::SIGINT, libc::SIGTERM, libc::SIGHUP];

static STOP_SIGNAL: AtomicI32 = AtomicI32::new(0);

extern "C" fn on_stop_signal(sig: libc::c_int) {
    // the first signal is the one reported
    let _ = STOP_SIGNAL.compare_exchange(0, sig, Ordering::SeqCst, Ordering::SeqCst);
}

/// Routes SIGINT, SIGTERM and SIGHUP to the flag [`stop_signal`] reads. Calling it again is
/// harmless.
pub fn install_stop_handlers() {
    for sig in STOP_SIGNALS {
        // SAFETY: a handler that only stores into an atomic is async-signal-safe.
        unsafe {
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = on_stop_signal as *const () as usize;
            libc::sigemptyset(&mut action.sa_mask);
            action.sa_flags = 0;
            libc::sigaction(sig, &action, std::ptr::null_mut());
        }
    }
}

/// The signal that asked the supervisor to stop, if any.
pub fn stop_signal() -> Option<i32> {
    match STOP_SIGNAL.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}
