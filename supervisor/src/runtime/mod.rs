//! The multi-process runtime: the supervisor creates the run's iceoryx2 services, starts the
//! plant and one vehicle-agent process per vehicle, carries out the process actions of the
//! fault schedule (kill, stop, continue, restart), watches the children for faults nobody
//! scheduled, collects (and records) every message in step order on a thread of its own, and
//! stops and cleans everything up on success, on failure and on a signal.
//!
//! - [`spawn`]: starting children in their roles;
//! - [`supervise`]: the supervisor's loop (requests of the plant, children's exits and stops,
//!   signals);
//! - [`stop`]: ending the children;
//! - [`collect`]: the collector thread.
//!
//! `docs/ARCHITECTURE.md` describes the processes, streams and the step schedule.

mod collect;
mod logs;
mod spawn;
mod stop;
mod supervise;

pub use supervise::run_processes;

/// The exit status of a remote vehicle's bridge whose Zenoh link was lost: the supervisor
/// starts a new bridge for the vehicle, so that a link that comes back is a restart.
pub const LINK_LOST_STATUS: i32 = 3;

/// How a remote vehicle's bridge tells the supervisor its link's round trip at its end: one
/// line on its stdout, this prefix and a `link_latency` event's kind and detail as JSON; the
/// supervisor records it as an event of the vehicle.
pub const LINK_LINE: &str = "platoon-link-latency ";

use platoon_analysis::RunMetrics;
use platoon_ipc::IpcError;
use platoon_model::sink::SinkError;
use platoon_model::{EndReason, Event, ExitCause, Scenario};
use platoon_recording::{RecordError, RecordSummary};

/// How the plant paces a process run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pacing {
    Lockstep,
    Realtime,
}

impl Pacing {
    pub fn name(self) -> &'static str {
        match self {
            Pacing::Lockstep => "lockstep",
            Pacing::Realtime => "realtime",
        }
    }
}

/// What a process run is asked to do.
#[derive(Clone)]
pub struct ProcessRun {
    pub pacing: Pacing,
    /// What the run records and where (no file with `--no-record`).
    pub recording: platoon_recording::RecordingPlan,
    /// The scenario file's text (attached to the recording), or the resolved TOML.
    pub scenario_text: String,
    pub progress: bool,
    /// Print the children's warnings and errors on stderr as they come (an external program's
    /// stderr lines among them); without, they are in the recording's `/log` only (the runs of
    /// `check-agent`, whose report names a failed vehicle with the last lines of its stderr).
    pub echo_warnings: bool,
    /// Agents answer at once with a zero control, without their controllers (bench floor).
    pub floor: bool,
    /// A program of the user's own that does not join before the first step fails the run
    /// before it starts ([`RuntimeError::AgentsFailedBeforeStart`]); without, its vehicle
    /// starts silent, a fault survived degraded (`run --accept-unscheduled`).
    pub agents_must_join: bool,
    /// Serve the run live (the recorder's steps go to it too).
    pub live: Option<std::sync::Arc<crate::live::LiveServer>>,
}

impl ProcessRun {
    /// A lockstep run of `scenario` recorded as `recording`, quiet (no progress; only warnings
    /// and errors on stderr), whose programs of the user's own must join before the first step: a run of a
    /// sweep or of `check-agent`.
    pub fn quiet_lockstep(
        scenario: &Scenario,
        recording: platoon_recording::RecordingPlan,
    ) -> ProcessRun {
        ProcessRun {
            pacing: Pacing::Lockstep,
            recording,
            scenario_text: scenario.to_toml(),
            progress: false,
            echo_warnings: true,
            floor: false,
            agents_must_join: true,
            live: None,
        }
    }
}

/// Published and recorded samples of one stream.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct StreamCount {
    pub stream: String,
    pub published: u64,
    pub recorded: u64,
}

/// How an agent process ended: by itself (after the plant's Stop, docs/AGENT-PROTOCOL.md,
/// section 5.4, or before it, which the plant detects as an exit), or only when the supervisor
/// signalled it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct AgentEnd {
    pub cause: ExitCause,
    /// The strongest signal the supervisor had to send it after the patience of the Stop.
    pub signalled: Option<i32>,
}

impl AgentEnd {
    /// It exited by itself with status 0, as an agent must after the Stop.
    pub fn is_clean(&self) -> bool {
        self.signalled.is_none() && self.cause.is_success()
    }
}

/// A fault nobody scheduled, as the supervisor saw it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Unscheduled {
    pub process: String,
    pub vehicle: Option<usize>,
    /// What happened, e.g. "was killed from outside by SIGKILL (9)".
    pub what: String,
}

/// What a process run produced.
#[derive(Debug)]
pub struct ProcessOutcome {
    /// Why the plant's steps ended (`None`: they did not end normally; the run failed or was
    /// cut short).
    pub end: Option<EndReason>,
    pub metrics: RunMetrics,
    /// Events worth a line in the summary (faults, detections, mode changes, collisions,
    /// unexpected exits).
    pub notable: Vec<Event>,
    pub recording: Option<RecordSummary>,
    pub wall_s: f64,
    /// The signal that ended the run early.
    pub interrupted: Option<i32>,
    pub unscheduled: Vec<Unscheduled>,
    pub streams: Vec<StreamCount>,
    /// Per vehicle: the last lines of the stderr of its agent's last process.
    pub agent_stderr: Vec<Vec<String>>,
    /// Per vehicle 0..=n: how its (last) agent process ended (`None`: none was started, a
    /// remote vehicle's bridge aside).
    pub agent_ends: Vec<Option<AgentEnd>>,
    /// CPU time of the supervisor process (collecting, recording, supervising) [s].
    pub supervisor_cpu_s: f64,
}

/// Why a process run failed.
#[derive(Debug, thiserror::Error)]
pub enum RuntimeError {
    #[error(transparent)]
    Ipc(#[from] IpcError),
    #[error("cannot start {what}: {source}")]
    Spawn {
        what: String,
        #[source]
        source: std::io::Error,
    },
    /// The recording could not be created or finished.
    #[error("recording: {0}")]
    Record(#[from] RecordError),
    /// The collector could not pass the run's messages on to the recording and the metrics.
    #[error("recording: {0}")]
    Recording(#[from] RecordingError),
    /// The plant process failed (it ended otherwise than by finishing its steps).
    #[error("the plant {0}")]
    PlantFailed(ExitCause),
    /// The plant ended, but the collector got no new step for `patience_s`.
    #[error(
        "the recorder received nothing from the plant for {patience_s} s after the plant ended (its last complete step: {stalled_at}); an iceoryx2 connection between them is broken"
    )]
    RecorderStalled { stalled_at: u64, patience_s: u64 },
    #[error("the collector thread ended before it was ready")]
    CollectorNotReady,
    /// Programs of the user's own did not join the run before its first step (bad input: the
    /// run never started, nothing of it is kept).
    #[error("{}", start_failures(.0))]
    AgentsFailedBeforeStart(Vec<AgentStartFailure>),
    #[error("the collector thread panicked")]
    CollectorPanicked,
}

/// A program of the user's own that did not join its run.
#[derive(Debug, Clone, PartialEq)]
pub struct AgentStartFailure {
    pub vehicle: usize,
    /// Its command line.
    pub command: Vec<String>,
    /// How its process ended before it joined; `None`: it was still running (silent, or
    /// refused for another protocol version).
    pub exited: Option<ExitCause>,
    /// How long the plant waited for it (`degraded.restart_timeout`) [s].
    pub waited_s: f64,
    /// The last lines of its stderr.
    pub stderr: Vec<String>,
}

impl std::fmt::Display for AgentStartFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let how = match self.exited {
            Some(cause) => format!("{cause} before it joined the run"),
            None => format!(
                "did not join the run within degraded.restart_timeout = {} s (it stayed silent, or the plant refused its join: the log names another protocol version)",
                self.waited_s
            ),
        };
        write!(
            f,
            "vehicle {}: its program `{}` {how}",
            self.vehicle,
            self.command.join(" ")
        )?;
        if self.stderr.is_empty() {
            write!(f, "; it wrote nothing on stderr")
        } else {
            write!(f, "; the last lines of its stderr:")?;
            for l in &self.stderr {
                write!(f, "\n    {l}")?;
            }
            Ok(())
        }
    }
}

fn start_failures(failed: &[AgentStartFailure]) -> String {
    let mut s = String::from("the platoon did not start: ");
    for (i, a) in failed.iter().enumerate() {
        if i > 0 {
            s.push('\n');
        }
        s.push_str(&a.to_string());
    }
    s
}

/// Why the collector could not pass the run's messages on to its sinks (the recorder, the
/// metrics).
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    #[error(transparent)]
    Sink(SinkError),
    /// A connection failed while the collector took the last messages after the steps.
    #[error(transparent)]
    Ipc(IpcError),
    /// The supervisor aborted the collector while it took the last messages.
    #[error("aborted")]
    Aborted,
    /// The plant received the control of `vehicle` for `step`, but its record (published
    /// before the control) did not come.
    #[error(
        "the record of vehicle {vehicle} for step {step} did not arrive although the plant received its control (records of it so far: {recorded}, the last sequence number {last_seq}, held back: {})",
        held_back(.held)
    )]
    MissingRecord {
        vehicle: usize,
        step: u64,
        recorded: u64,
        last_seq: u64,
        /// The step and phase of the record held back for a later step, if any.
        held: Option<(u64, u8)>,
    },
}

fn held_back(held: &Option<(u64, u8)>) -> String {
    match held {
        Some((step, phase)) => format!("step {step} phase {phase}"),
        None => "none".to_string(),
    }
}

/// Messages from the supervisor's main thread and the children's log readers to the
/// collector, recorded at the run's current simulation time.
pub(crate) enum Note {
    Log { process: String, line: String },
    Event(Event),
}

/// What the collector produced.
pub(crate) struct Collected {
    /// CPU time of the supervisor process when the collector finished [s].
    pub cpu_s: f64,
    pub end: Option<EndReason>,
    pub metrics: RunMetrics,
    pub notable: Vec<Event>,
    pub recording: Option<RecordSummary>,
    pub streams: Vec<StreamCount>,
}
