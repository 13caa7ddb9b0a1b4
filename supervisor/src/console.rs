//! Writing to stdout and stderr without panicking (`print!` and `eprintln!` panic on a closed
//! pipe or a full device). A failed stdout write is an error of the command (exit 1, the cause on
//! stderr); a failed stderr write cannot be reported, so it is remembered and the command exits
//! 1 at the end.

use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};

static STDERR_FAILED: AtomicBool = AtomicBool::new(false);

/// Writes `text` to stdout and flushes it.
pub fn out(text: &str) -> Result<(), std::io::Error> {
    let mut stdout = std::io::stdout().lock();
    stdout.write_all(text.as_bytes())?;
    stdout.flush()
}

/// Writes `args` and a newline to stderr; a failure is remembered ([`stderr_failed`]).
pub fn write_note(args: std::fmt::Arguments) {
    let mut stderr = std::io::stderr().lock();
    if writeln!(stderr, "{args}")
        .and_then(|()| stderr.flush())
        .is_err()
    {
        STDERR_FAILED.store(true, Ordering::Relaxed);
    }
}

/// Whether a write to stderr failed (a closed pipe, a full device).
pub fn stderr_failed() -> bool {
    STDERR_FAILED.load(Ordering::Relaxed)
}

/// `eprintln!` that never panics: see [`write_note`].
macro_rules! note {
    ($($arg:tt)*) => {
        $crate::console::write_note(format_args!($($arg)*))
    };
}
pub(crate) use note;
