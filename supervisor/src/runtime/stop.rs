//! Ending the children: patience for the ones that end by themselves (the plant's STOP), then
//! SIGTERM, then SIGKILL, and every one reaped. A stopped child is continued first, so it can
//! act on SIGTERM.

use super::spawn::{ChildChange, ChildProc};
use std::time::{Duration, Instant};

/// How long children get to end by themselves after SIGTERM before SIGKILL.
const GRACE: Duration = Duration::from_secs(2);

/// Waits up to `patience` for the children to exit by themselves, then SIGTERMs (SIGCONT
/// first for stopped ones) and SIGKILLs the rest; `on_exit` sees each exit.
pub(crate) fn stop_children(
    children: &mut [ChildProc],
    patience: Duration,
    mut on_exit: impl FnMut(&ChildProc),
) {
    let mut reap = |children: &mut [ChildProc]| {
        let mut running = 0;
        for c in children.iter_mut() {
            if let Some(ChildChange::Exited(_)) = c.poll() {
                on_exit(c);
            }
            running += usize::from(c.exit.is_none());
        }
        running
    };
    let until = Instant::now() + patience;
    while reap(children) > 0 && Instant::now() < until {
        std::thread::sleep(Duration::from_millis(2));
    }
    if reap(children) == 0 {
        return;
    }
    for c in children.iter_mut().filter(|c| c.exit.is_none()) {
        if c.stopped || c.stop_scheduled {
            c.signal(libc::SIGCONT);
        }
        c.signal(libc::SIGTERM);
        c.signalled_at_stop = Some(libc::SIGTERM);
    }
    let until = Instant::now() + GRACE;
    while reap(children) > 0 && Instant::now() < until {
        std::thread::sleep(Duration::from_millis(5));
    }
    for c in children.iter_mut().filter(|c| c.exit.is_none()) {
        c.signal(libc::SIGKILL);
        c.signalled_at_stop = Some(libc::SIGKILL);
    }
    while reap(children) > 0 {
        std::thread::sleep(Duration::from_millis(2));
    }
}
