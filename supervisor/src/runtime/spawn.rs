//! Starting the plant and agent processes: each is the `platoon` executable started again in
//! its role (named `plant` / `vehicle-agent` in `ps`), or a user's own agent program, with the
//! run's identity in its environment ([`platoon_ipc::environment`]), dying with the supervisor
//! (`PR_SET_PDEATHSIG`), its stderr (and a user's program's stdout) read line by line into the
//! recording's log.

use super::{Note, RuntimeError, LINK_LINE};
use platoon_model::{Event, EventDetail, ExitCause};
use std::collections::VecDeque;
use std::io::{BufRead, BufReader, Read};
use std::os::unix::process::CommandExt;
use std::process::{Child, Command, Stdio};
use std::sync::{mpsc, Arc, Mutex};
use std::thread::JoinHandle;

/// How many of a child's last stderr lines a failure's summary shows.
pub(crate) const STDERR_TAIL: usize = 12;

/// The last [`STDERR_TAIL`] lines of a child's stderr, kept by its log reader thread (never
/// touched on a step's path).
#[derive(Debug, Clone, Default)]
pub(crate) struct StderrTail(Arc<Mutex<VecDeque<String>>>);

impl StderrTail {
    fn push(&self, line: &str) {
        let mut t = self.0.lock().unwrap_or_else(|e| e.into_inner());
        if t.len() == STDERR_TAIL {
            t.pop_front();
        }
        t.push_back(line.to_string());
    }

    /// The lines kept, oldest first.
    pub fn lines(&self) -> Vec<String> {
        let t = self.0.lock().unwrap_or_else(|e| e.into_inner());
        t.iter().cloned().collect()
    }
}

/// What a child process is in the run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Role {
    Plant,
    Agent { vehicle: usize },
}

/// A child process and what the supervisor knows of it.
pub(crate) struct ChildProc {
    /// `plant`, `vehicle-agent 3`, `vehicle-agent 3 (restart 1)`.
    pub name: String,
    pub role: Role,
    pub child: Child,
    pub pid: libc::pid_t,
    /// How it ended, once reaped.
    pub exit: Option<ExitCause>,
    /// The schedule killed it (its exit is not a fault to detect).
    pub kill_scheduled: bool,
    /// The schedule stopped it (SIGSTOP) and has not continued it yet.
    pub stop_scheduled: bool,
    /// Stopped by a signal, as last seen.
    pub stopped: bool,
    /// The threads that read its stderr (and stdout) into the log.
    pub log_readers: Vec<JoinHandle<()>>,
    /// The last [`STDERR_TAIL`] lines of its stderr (complete once its log readers are
    /// joined): what a failure's summary shows.
    pub stderr_tail: StderrTail,
    /// The command line of a user's own agent program.
    pub command: Option<Vec<String>>,
    /// The strongest signal the end of the run had to send it (SIGTERM, SIGKILL): it did not
    /// exit by itself in time.
    pub signalled_at_stop: Option<i32>,
}

/// What a child process runs.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Program<'a> {
    /// The `platoon` executable in a role, with these arguments.
    BuiltIn(&'a [String]),
    /// A user's own agent program: the program and its arguments.
    External(&'a [String]),
}

/// Starts `role` running `program` with `env` added to its environment.
pub(crate) fn spawn(
    role: Role,
    name: String,
    program: Program<'_>,
    env: &[(&'static str, String)],
    notes: &mpsc::Sender<Note>,
) -> Result<ChildProc, RuntimeError> {
    let spawn_error = |source| RuntimeError::Spawn {
        what: name.clone(),
        source,
    };
    // SAFETY: getpid has no preconditions.
    let supervisor = unsafe { libc::getpid() };
    let is_bridge =
        matches!(program, Program::BuiltIn(args) if args.first().is_some_and(|a| a == BRIDGE_ROLE));
    let mut cmd = match program {
        Program::BuiltIn(args) => {
            let exe = std::env::current_exe().map_err(spawn_error)?;
            let mut cmd = Command::new(exe);
            cmd.arg0(match role {
                Role::Plant => "plant",
                Role::Agent { .. } if is_bridge => "zenoh-bridge",
                Role::Agent { .. } => "vehicle-agent",
            })
            .args(args)
            // a bridge's stdout has its link's round trip (LINK_LINE)
            .stdout(if is_bridge {
                Stdio::piped()
            } else {
                Stdio::null()
            });
            cmd
        }
        Program::External(command) => {
            let mut cmd = Command::new(&command[0]);
            cmd.args(&command[1..]).stdout(Stdio::piped());
            cmd
        }
    };
    cmd.envs(env.iter().map(|(k, v)| (k, v)))
        .stdin(Stdio::null())
        .stderr(Stdio::piped());
    // SAFETY: prctl and getppid are async-signal-safe; nothing else runs between fork and exec.
    unsafe {
        cmd.pre_exec(move || {
            // The child dies with the supervisor, even by SIGKILL.
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            if libc::getppid() != supervisor {
                libc::_exit(1);
            }
            Ok(())
        });
    }
    let mut child = cmd.spawn().map_err(spawn_error)?;
    let mut log_readers = Vec::new();
    let stderr_tail = StderrTail::default();
    if let Some(stderr) = child.stderr.take() {
        let tail = Some(stderr_tail.clone());
        log_readers.push(log_reader(stderr, name.clone(), None, tail, notes.clone()));
    }
    if let Some(stdout) = child.stdout.take() {
        let link_of = match role {
            Role::Agent { vehicle } if is_bridge => Some(vehicle as u32),
            _ => None,
        };
        log_readers.push(log_reader(
            stdout,
            name.clone(),
            link_of,
            None,
            notes.clone(),
        ));
    }
    let pid = child.id() as libc::pid_t;
    Ok(ChildProc {
        name,
        role,
        child,
        pid,
        exit: None,
        kill_scheduled: false,
        stop_scheduled: false,
        stopped: false,
        log_readers,
        stderr_tail,
        command: match program {
            Program::External(c) => Some(c.to_vec()),
            Program::BuiltIn(_) => None,
        },
        signalled_at_stop: None,
    })
}

/// A thread that sends every line of `pipe` to the log as `process`'s (and keeps the last ones
/// in `tail`); with `link_of`, a bridge's [`LINK_LINE`] becomes a `link_latency` event of that
/// vehicle.
fn log_reader(
    pipe: impl Read + Send + 'static,
    process: String,
    link_of: Option<u32>,
    tail: Option<StderrTail>,
    tx: mpsc::Sender<Note>,
) -> JoinHandle<()> {
    std::thread::spawn(move || {
        for line in BufReader::new(pipe).lines().map_while(Result::ok) {
            if let Some(t) = &tail {
                t.push(&line);
            }
            let link = link_of.and_then(|v| Some((v, link_latency(&line)?)));
            let note = match link {
                Some((v, detail)) => Note::Event(Event::new(0, 0.0, Some(v), detail)),
                None => Note::Log {
                    process: process.clone(),
                    line,
                },
            };
            if tx.send(note).is_err() {
                break;
            }
        }
    })
}

/// The `link_latency` event of a bridge's [`LINK_LINE`], if `line` is one.
fn link_latency(line: &str) -> Option<EventDetail> {
    let json = line.strip_prefix(LINK_LINE)?;
    serde_json::from_str::<EventDetail>(json)
        .ok()
        .filter(|d| matches!(d, EventDetail::LinkLatency { .. }))
}

/// The arguments of an agent process.
pub(crate) fn agent_args(vehicle: usize, realtime: bool, floor: bool) -> Vec<String> {
    let mut a = vec![
        "__vehicle-agent".into(),
        "--vehicle".into(),
        vehicle.to_string(),
        "--mode".into(),
        if realtime { "realtime" } else { "lockstep" }.into(),
    ];
    if floor {
        a.push("--floor".into());
    }
    a
}

/// The hidden role of a remote vehicle's Zenoh bridge.
const BRIDGE_ROLE: &str = "__zenoh-bridge";

/// The arguments of a remote vehicle's bridge, listening on `listen`.
pub(crate) fn bridge_args(vehicle: usize, listen: &str) -> Vec<String> {
    vec![
        BRIDGE_ROLE.into(),
        "--vehicle".into(),
        vehicle.to_string(),
        "--listen".into(),
        listen.into(),
    ]
}

/// What changed about a child since the last look.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum ChildChange {
    Exited(ExitCause),
    Stopped { signal: i32 },
    Continued,
}

impl ChildProc {
    /// Looks at the child without waiting: its exit (through std, which reaps it), else a stop
    /// or a continue (through `waitid` without `WEXITED`, which never reaps).
    pub fn poll(&mut self) -> Option<ChildChange> {
        if self.exit.is_some() {
            return None;
        }
        if let Ok(Some(status)) = self.child.try_wait() {
            use std::os::unix::process::ExitStatusExt;
            let cause = ExitCause::from_status(status.code(), status.signal());
            self.exit = Some(cause);
            return Some(ChildChange::Exited(cause));
        }
        // SAFETY: a zeroed siginfo_t is a valid out-parameter for waitid.
        let mut info: libc::siginfo_t = unsafe { std::mem::zeroed() };
        // SAFETY: waitid on our own child; WNOHANG never blocks; no WEXITED, so it never reaps.
        let r = unsafe {
            libc::waitid(
                libc::P_PID,
                self.pid as libc::id_t,
                &mut info,
                libc::WSTOPPED | libc::WCONTINUED | libc::WNOHANG,
            )
        };
        // SAFETY: si_pid/si_status read the fields waitid filled in.
        if r != 0 || unsafe { info.si_pid() } == 0 {
            return None;
        }
        match info.si_code {
            libc::CLD_STOPPED => {
                self.stopped = true;
                // SAFETY: as above.
                Some(ChildChange::Stopped {
                    signal: unsafe { info.si_status() },
                })
            }
            libc::CLD_CONTINUED => {
                self.stopped = false;
                Some(ChildChange::Continued)
            }
            _ => None,
        }
    }

    /// Sends `signal` unless the child has been reaped (its pid may be reused then).
    pub fn signal(&self, signal: i32) {
        if self.exit.is_none() {
            // SAFETY: signalling our own child, which has not been reaped.
            unsafe {
                libc::kill(self.pid, signal);
            }
        }
    }

    pub fn vehicle(&self) -> Option<usize> {
        match self.role {
            Role::Agent { vehicle } => Some(vehicle),
            Role::Plant => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bridges_link_line_is_its_link_latency_event_and_nothing_else_is() {
        let detail = EventDetail::LinkLatency {
            samples: 2000,
            p50_us: 180.0,
            p99_us: 410.0,
            max_us: 2100.0,
        };
        let line = format!("{LINK_LINE}{}", serde_json::to_string(&detail).unwrap());
        assert_eq!(link_latency(&line), Some(detail));
        assert_eq!(link_latency("platoon-link-latency {oops"), None);
        assert_eq!(
            link_latency(&format!(
                "{LINK_LINE}{{\"kind\":\"deadline_miss\",\"detail\":{{}}}}"
            )),
            None,
            "only a link_latency event"
        );
        assert_eq!(link_latency("INFO zenoh-bridge: listening"), None);
    }
}
