//! A run's namespace ([`RunNamespace`]): the prefix of every file iceoryx2 creates for it, the
//! configuration every process of the run uses, and the removal of what runs left behind.

use crate::capacities::Capacities;
use crate::error::{ipc_err, IpcError};
use iceoryx2::prelude::*;
use platoon_model::Scenario;

/// Where iceoryx2 keeps its node and service files: tmpfs, not the default `/tmp/iceoryx2`.
/// iceoryx2 fsyncs every such file it writes (13 per process start); on tmpfs that is free, so
/// a process (a restarted agent) starts in ~8 ms instead of 45-116 ms on a busy disk.
pub const IOX_ROOT: &str = "/dev/shm/platoon-iceoryx2/";

/// Identity of a run's shared resources: every file iceoryx2 creates starts with `prefix`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunNamespace {
    pub prefix: String,
    pub capacities: Capacities,
}

impl RunNamespace {
    /// A fresh namespace for a run of `scenario` started by this process.
    pub fn fresh(scenario: &Scenario) -> Self {
        use std::sync::atomic::{AtomicU32, Ordering};
        use std::time::{SystemTime, UNIX_EPOCH};
        // runs started in one process (a sweep's parallel runs of processes) differ by the
        // count even when they start in the same nanosecond
        static RUNS: AtomicU32 = AtomicU32::new(0);
        let nth = RUNS.fetch_add(1, Ordering::Relaxed);
        let nanos = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map(|d| d.subsec_nanos() ^ (d.as_secs() as u32))
            .unwrap_or(0)
            ^ nth.wrapping_mul(0x9E37_79B9);
        RunNamespace {
            prefix: format!("plt{}x{:08x}_", std::process::id(), nanos),
            capacities: Capacities::for_scenario(scenario),
        }
    }

    /// The namespace `prefix` of a run of `scenario` (in a child process).
    pub fn existing(prefix: String, scenario: &Scenario) -> Self {
        RunNamespace {
            prefix,
            capacities: Capacities::for_scenario(scenario),
        }
    }

    /// The configuration every process of the run uses.
    pub fn config(&self) -> Result<Config, IpcError> {
        let mut c = Config::default();
        c.global.prefix = FileName::new(self.prefix.as_bytes())
            .map_err(|e| ipc_err(format!("prefix `{}`", self.prefix))(&e))?;
        let root = Path::new(IOX_ROOT.as_bytes())
            .map_err(|e| ipc_err(format!("root path `{IOX_ROOT}`"))(&e))?;
        c.global.set_root_path(&root);
        let cap = &self.capacities;
        c.defaults.publish_subscribe.max_nodes = cap.nodes();
        c.defaults.event.max_nodes = cap.nodes();
        c.defaults.event.max_listeners = cap.tick_listeners();
        c.defaults.event.max_notifiers = cap.done_notifiers();
        Ok(c)
    }

    /// Environment passed to the children so that they rebuild the same namespace.
    pub const ENV_PREFIX: &'static str = "PLATOON_IOX_PREFIX";

    /// Removes every file of this run that is left (after every process exited), and the
    /// node directories (named by node id, not by prefix) that this empties.
    pub fn remove_leftovers(&self) -> usize {
        remove_prefixed(&self.prefix)
    }

    /// Removes what runs of supervisors that are no longer alive left behind (a supervisor
    /// killed by SIGKILL cannot clean up after itself).
    pub fn sweep_stale_runs() -> usize {
        let mut removed = 0;
        let mut prefixes = std::collections::BTreeSet::new();
        for d in roots() {
            collect_run_prefixes(std::path::Path::new(&d), &mut prefixes);
        }
        for (pid, prefix) in prefixes {
            // SAFETY: kill with signal 0 only checks whether the process exists.
            let alive = unsafe { libc::kill(pid as libc::pid_t, 0) } == 0;
            if !alive {
                removed += remove_prefixed(&prefix);
            }
        }
        removed
    }
}

/// `(pid, prefix)` of every run namespace (`plt<pid>x<nonce>_`) with files under `dir`.
fn collect_run_prefixes(
    dir: &std::path::Path,
    out: &mut std::collections::BTreeSet<(u32, String)>,
) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if let Some(rest) = name.strip_prefix("plt") {
            if let (Some(x), Some(u)) = (rest.find('x'), rest.find('_')) {
                if let Ok(pid) = rest[..x].parse::<u32>() {
                    if x < u {
                        out.insert((pid, format!("plt{}_", &rest[..u])));
                    }
                }
            }
        } else if e.path().is_dir() {
            collect_run_prefixes(&e.path(), out);
        }
    }
}

/// The directories a run's files can be in: shared memory (which holds [`IOX_ROOT`]) and
/// iceoryx2's default root (runs of earlier versions).
fn roots() -> [String; 2] {
    [
        "/dev/shm".to_string(),
        Config::default().global.root_path().to_string(),
    ]
}

fn remove_prefixed(prefix: &str) -> usize {
    roots()
        .iter()
        .map(|d| remove_prefixed_in(std::path::Path::new(d), prefix, 0))
        .sum()
}

fn remove_prefixed_in(dir: &std::path::Path, prefix: &str, depth: usize) -> usize {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    let mut removed = 0;
    for e in entries.flatten() {
        let path = e.path();
        let name = e.file_name();
        if name.to_string_lossy().starts_with(prefix) {
            let ok = if path.is_dir() {
                std::fs::remove_dir_all(&path).is_ok()
            } else {
                std::fs::remove_file(&path).is_ok()
            };
            removed += usize::from(ok);
        } else if path.is_dir() {
            let inner = remove_prefixed_in(&path, prefix, depth + 1);
            removed += inner;
            // a node directory (named by node id) that held only this run's files
            if inner > 0 && depth > 0 {
                let _ = std::fs::remove_dir(&path);
            }
        }
    }
    removed
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regression_runs_started_at_once_in_one_process_get_namespaces_of_their_own() {
        // a sweep starts its runs of processes from parallel threads of one process: the
        // prefix was the pid and the clock alone
        let s = Scenario::paper_sim();
        let prefixes: Vec<String> = std::thread::scope(|t| {
            let runs: Vec<_> = (0..16)
                .map(|_| t.spawn(|| RunNamespace::fresh(&s).prefix))
                .collect();
            runs.into_iter().map(|r| r.join().unwrap()).collect()
        });
        let mut unique = prefixes.clone();
        unique.sort();
        unique.dedup();
        assert_eq!(unique.len(), prefixes.len(), "{prefixes:?}");
        let pid = format!("plt{}x", std::process::id());
        for p in &prefixes {
            let hex = p.strip_prefix(&pid).and_then(|r| r.strip_suffix('_'));
            assert!(
                hex.is_some_and(|h| h.len() == 8 && h.chars().all(|c| c.is_ascii_hexdigit())),
                "{p}"
            );
        }
    }
}
