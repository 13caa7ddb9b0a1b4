//! What every process of a run sets up for itself: iceoryx2's log level, the signal handling of
//! the plant and agent processes, and how long a waiting process yields before it blocks.

use iceoryx2::prelude::*;

/// Quiets iceoryx2's own logger (it would print a warning about its missing config file);
/// errors still show. `PLATOON_IOX_LOG` (`trace`, `debug`, `info`, `warn`, `error`, `fatal`)
/// sets another level, to see what iceoryx2 says about its connections.
pub fn quiet_iceoryx2() {
    let level = match std::env::var("PLATOON_IOX_LOG").as_deref() {
        Ok("trace") => LogLevel::Trace,
        Ok("debug") => LogLevel::Debug,
        Ok("info") => LogLevel::Info,
        Ok("warn") => LogLevel::Warn,
        Ok("fatal") => LogLevel::Fatal,
        _ => LogLevel::Error,
    };
    set_log_level(level);
}

static TERMINATE: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

extern "C" fn on_terminate(_: libc::c_int) {
    TERMINATE.store(true, std::sync::atomic::Ordering::SeqCst);
}

/// Signal handling of the plant and agent processes: SIGINT is ignored (a Ctrl-C in a terminal
/// reaches the whole process group; the supervisor alone decides how the run ends) and SIGTERM
/// (sent by the supervisor, or by the kernel when the supervisor dies) asks for a clean exit,
/// seen by [`termination_requested`] at the next wake-up.
pub fn install_child_signal_handling() {
    // SAFETY: the handler only stores into an atomic; SIG_IGN needs no handler.
    unsafe {
        libc::signal(libc::SIGINT, libc::SIG_IGN);
        let mut action: libc::sigaction = std::mem::zeroed();
        action.sa_sigaction = on_terminate as *const () as usize;
        libc::sigemptyset(&mut action.sa_mask);
        libc::sigaction(libc::SIGTERM, &action, std::ptr::null_mut());
    }
}

/// True once SIGTERM arrived (see [`install_child_signal_handling`]).
pub fn termination_requested() -> bool {
    TERMINATE.load(std::sync::atomic::Ordering::SeqCst)
}

/// How many `yield_now` calls a waiting process makes before it blocks. Yielding catches an
/// answer that is microseconds away: about 2x faster end to end at 6 followers, and at 64
/// followers 1357 against 696 steps/s (recorded: 668 against 20, where blocked publishers
/// starved the recorder). `PLATOON_YIELDS` overrides.
pub fn yields_before_blocking() -> usize {
    std::env::var("PLATOON_YIELDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20)
}
