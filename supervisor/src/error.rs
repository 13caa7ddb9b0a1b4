//! How a command fails: [`CliError`], the error of every command, with its exit status (bad
//! input 2, a run or a write that failed 1, a stop signal 128 + the signal), and the errors of
//! the commands that look at a recording (`info`, `inspect`, `recover`, `plot`).
//!
//! Every message is the one the user reads after `error: ` (tests pin them); the cause of a
//! failure stays reachable through [`std::error::Error::source`].

use crate::live::LiveError;
use crate::outputs::{OutputError, WriteError};
use crate::runtime::RuntimeError;
use platoon_analysis::PlotError;
use platoon_model::sink::SinkError;
use platoon_model::ScenarioError;
use platoon_recording::{ReadError, RecordError, RecoverError, ReplayError, Scan};
use std::path::{Path, PathBuf};

/// How a command failed (see the module docs).
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    #[error(transparent)]
    Output(#[from] OutputError),
    /// An agent program of the user's own cannot be started (`--agent`, `[[agents]]`).
    #[error(transparent)]
    Agent(#[from] crate::agent_programs::AgentSpecError),
    #[error(transparent)]
    Write(#[from] WriteError),
    #[error("cannot write to standard output: {0}")]
    Stdout(#[source] std::io::Error),
    #[error("interrupted by signal {0} ({name})", name = signal_name(*.0))]
    Interrupted(i32),
    #[error(transparent)]
    Live(#[from] LiveError),
    /// A recording could not be created or finished.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// A step or an event could not be handed to a sink (the recorder) of a fused run.
    #[error("recording: {0}")]
    Recording(#[source] SinkError),
    /// A process run failed.
    #[error(transparent)]
    Runtime(#[from] RuntimeError),
    /// The run's platoon diverged, at the step and time of its `diverged` event if there was
    /// one.
    #[error(
        "the platoon diverged{}: a state became non-finite or an error exceeded {} m",
        diverged_at(.at),
        crate::fused::DIVERGENCE_LIMIT_M
    )]
    Diverged { at: Option<(u64, f64)> },
    /// `run --strict` saw faults nobody scheduled (their event lines).
    #[error("--strict: faults nobody scheduled: {}", .0.join("; "))]
    Unscheduled(Vec<String>),
    /// The run completed, degraded, after faults nobody scheduled (one line per failed
    /// vehicle): exit 3 unless `--accept-unscheduled`.
    #[error("the run completed with faults nobody scheduled: {}; `--accept-unscheduled` accepts them (exit 0)", .0.join("; "))]
    CompletedWithUnscheduled(Vec<String>),
    /// A figure of `compare --out` could not be drawn or written.
    #[error(transparent)]
    Figure(#[from] PlotError),
    /// The plots of `sweep` could not be drawn or encoded.
    #[error("plotting: {0}")]
    SweepPlots(#[source] platoon_analysis::sweep_plot::SweepPlotError),
    /// A measurement of `bench` failed.
    #[error(transparent)]
    Bench(#[from] BenchError),
    /// The plant process of a supervised run failed.
    #[error("plant: {0}")]
    Plant(#[source] plant::PlantProcessError),
    /// A vehicle-agent process of a supervised run failed.
    #[error("vehicle-agent {vehicle}: {source}")]
    VehicleAgent {
        vehicle: usize,
        #[source]
        source: vehicle_agent::AgentProcessError,
    },
    /// `run --topics`, `--exclude` or `--every` that takes no topic of the recording.
    #[error(transparent)]
    TopicSelection(#[from] platoon_recording::SelectionError),
    /// `sweep --runs` or `--shard` that is not a part of the grid.
    #[error(transparent)]
    SweepSelection(#[from] SelectionError),
    /// `sweep merge` of parts that do not make one grid, or that cannot be read.
    #[error(transparent)]
    SweepMerge(#[from] SweepMergeError),
    #[error(transparent)]
    Info(#[from] InfoError),
    #[error(transparent)]
    Inspect(#[from] InspectError),
    #[error(transparent)]
    Recover(#[from] RecoverCommandError),
    #[error(transparent)]
    Plot(#[from] PlotCommandError),
    #[error(transparent)]
    Export(#[from] ExportError),
    /// A vehicle on another host: a bad flag, a build without Zenoh, a failed link.
    #[error(transparent)]
    Remote(#[from] RemoteCliError),
    /// `check-agent`: the program failed these checks (their names).
    #[error("the program failed {} of {total} checks: {}", .failed.len(), .failed.join("; "))]
    ChecksFailed { failed: Vec<String>, total: usize },
}

/// Why a vehicle on another host (`--remote`, `platoon agent`, the bridge) failed.
#[derive(Debug, thiserror::Error)]
pub enum RemoteCliError {
    /// A flag's value is not one the remote link takes.
    #[error("{flag}: {message}")]
    Flag { flag: &'static str, message: String },
    /// This `platoon` was built without the `zenoh` feature.
    #[error("{what}: this platoon was built without Zenoh; build it with `cargo build --release --features zenoh`")]
    NotBuilt { what: String },
    /// The agent on another host failed.
    #[cfg(feature = "zenoh")]
    #[error("remote agent {vehicle}: {source}")]
    Agent {
        vehicle: usize,
        #[source]
        source: vehicle_agent::remote::RemoteAgentError,
    },
    /// The bridge of a remote vehicle failed (its link was lost, for one).
    #[cfg(feature = "zenoh")]
    #[error("zenoh-bridge {vehicle}: {source}")]
    Bridge {
        vehicle: usize,
        #[source]
        source: crate::bridge::BridgeError,
    },
}

impl RemoteCliError {
    fn exit_code(&self) -> i32 {
        match self {
            RemoteCliError::Flag { .. } | RemoteCliError::NotBuilt { .. } => 2,
            #[cfg(feature = "zenoh")]
            RemoteCliError::Agent { source, .. } => match source {
                vehicle_agent::remote::RemoteAgentError::Agent(
                    vehicle_agent::AgentProcessError::NoSuchVehicle { .. },
                ) => 2,
                _ => 1,
            },
            #[cfg(feature = "zenoh")]
            RemoteCliError::Bridge {
                source: crate::bridge::BridgeError::LinkLost { .. },
                ..
            } => crate::runtime::LINK_LOST_STATUS,
            #[cfg(feature = "zenoh")]
            RemoteCliError::Bridge { .. } => 1,
        }
    }
}

impl CliError {
    /// The exit status of the command that failed so.
    pub fn exit_code(&self) -> i32 {
        match self {
            CliError::Scenario(_)
            | CliError::Output(_)
            | CliError::Agent(_)
            | CliError::Live(_)
            | CliError::SweepSelection(_)
            | CliError::TopicSelection(_)
            | CliError::Runtime(crate::runtime::RuntimeError::AgentsFailedBeforeStart(_)) => 2,
            CliError::Write(_)
            | CliError::Stdout(_)
            | CliError::Record(_)
            | CliError::Recording(_)
            | CliError::Runtime(_)
            | CliError::Diverged { .. }
            | CliError::Unscheduled(_)
            | CliError::Figure(_)
            | CliError::SweepPlots(_)
            | CliError::Bench(_)
            | CliError::Plant(_)
            | CliError::VehicleAgent { .. }
            | CliError::ChecksFailed { .. } => 1,
            CliError::CompletedWithUnscheduled(_) => 3,
            CliError::Interrupted(sig) => 128 + sig,
            CliError::SweepMerge(e) => e.exit_code(),
            CliError::Info(e) => e.exit_code(),
            CliError::Inspect(e) => e.exit_code(),
            CliError::Recover(e) => e.exit_code(),
            CliError::Plot(e) => e.exit_code(),
            CliError::Export(e) => e.exit_code(),
            CliError::Remote(e) => e.exit_code(),
        }
    }
}

/// Prints the error of a command (`error: ...` on stderr) and returns its exit status.
pub(crate) fn exit_status(result: Result<(), CliError>) -> i32 {
    match result {
        Ok(()) => 0,
        Err(e) => {
            crate::console::note!("error: {e}");
            e.exit_code()
        }
    }
}

fn signal_name(sig: i32) -> &'static str {
    match sig {
        libc::SIGHUP => "SIGHUP",
        libc::SIGINT => "SIGINT",
        libc::SIGTERM => "SIGTERM",
        _ => "a signal",
    }
}

/// ` at step K (t = T s)`, or nothing.
fn diverged_at(at: &Option<(u64, f64)>) -> String {
    at.map(|(step, t)| format!(" at step {step} (t = {t:.3} s)"))
        .unwrap_or_default()
}

/// Why a measurement of `platoon bench` failed.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    #[error("the real-time run reported no step latency")]
    NoStepLatency,
    /// The live-view client beside a real-time run failed.
    #[error("the live-view client: {0}")]
    LiveClient(#[source] crate::live_client::LiveClientError),
    /// A fused recorded run of the scene-growth measurement, `seconds` long.
    #[error("scene growth, {seconds} s: {source}")]
    SceneGrowth {
        seconds: f64,
        #[source]
        source: SceneGrowthError,
    },
}

/// Why a recorded run of the scene-growth measurement failed.
#[derive(Debug, thiserror::Error)]
pub enum SceneGrowthError {
    #[error(transparent)]
    Record(#[from] RecordError),
    #[error(transparent)]
    Sink(SinkError),
    #[error("no file")]
    NoFile,
}

/// Why `platoon info` failed.
#[derive(Debug, thiserror::Error)]
pub enum InfoError {
    #[error(transparent)]
    Read(#[from] ReadError),
    #[error("{}: {}", .file.display(), damage_note(.file, .scan))]
    Damaged { file: PathBuf, scan: Box<Scan> },
    #[error("cannot write to standard output: {0}")]
    Stdout(#[source] std::io::Error),
}

impl InfoError {
    /// 2 for a file that cannot be read, 1 for a truncated or corrupt file or a failed write.
    pub fn exit_code(&self) -> i32 {
        match self {
            InfoError::Read(_) => 2,
            InfoError::Damaged { .. } | InfoError::Stdout(_) => 1,
        }
    }
}

/// Why `platoon inspect` (or the reading of `plot`) failed.
#[derive(Debug, thiserror::Error)]
pub enum InspectError {
    #[error(transparent)]
    Read(#[from] ReadError),
    #[error("{}: expected a platoon recording: {source}", .file.display())]
    NotPlatoon { file: PathBuf, source: ReplayError },
    #[error("{}: {source}", .file.display())]
    Replay { file: PathBuf, source: ReplayError },
    #[error("{}: {}", .file.display(), damage_note(.file, .scan))]
    Damaged { file: PathBuf, scan: Box<Scan> },
    #[error("cannot write to standard output: {0}")]
    Stdout(#[source] std::io::Error),
}

impl InspectError {
    /// 2 for a file that cannot be read or is no platoon recording, 1 otherwise.
    pub fn exit_code(&self) -> i32 {
        match self {
            InspectError::Read(_) | InspectError::NotPlatoon { .. } => 2,
            _ => 1,
        }
    }
}

/// Why `platoon recover` failed.
#[derive(Debug, thiserror::Error)]
pub enum RecoverCommandError {
    #[error(transparent)]
    Read(#[from] ReadError),
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error("--out {}: the file exists; pass --force to replace it", .0.display())]
    Exists(PathBuf),
    #[error("--out {}: it is the input {}; recover never writes over its input", .output.display(), .input.display())]
    IsInput { output: PathBuf, input: PathBuf },
    #[error(transparent)]
    Recover(#[from] RecoverError),
    #[error("cannot write to standard output: {0}")]
    Stdout(#[source] std::io::Error),
}

impl RecoverCommandError {
    /// 2 for bad input (the file, the output), 1 for a recovery or a write that failed.
    pub fn exit_code(&self) -> i32 {
        match self {
            RecoverCommandError::Read(_)
            | RecoverCommandError::Output(_)
            | RecoverCommandError::Exists(_)
            | RecoverCommandError::IsInput { .. } => 2,
            RecoverCommandError::Recover(_) | RecoverCommandError::Stdout(_) => 1,
        }
    }
}

/// Why `platoon plot` failed.
#[derive(Debug, thiserror::Error)]
pub enum PlotCommandError {
    #[error(transparent)]
    Inspect(#[from] InspectError),
    #[error(transparent)]
    Output(#[from] OutputError),
    /// The figures of the recording `file` (nothing to plot, a figure that cannot be drawn or
    /// written).
    #[error("{}: {source}", .file.display())]
    Plot { file: PathBuf, source: PlotError },
    #[error("cannot write to standard output: {0}")]
    Stdout(#[source] std::io::Error),
}

impl PlotCommandError {
    /// 2 for bad input (the file, the outputs), 1 for a figure or a write that failed.
    pub fn exit_code(&self) -> i32 {
        match self {
            PlotCommandError::Inspect(InspectError::Read(_) | InspectError::NotPlatoon { .. })
            | PlotCommandError::Output(_) => 2,
            _ => 1,
        }
    }
}

/// Why `platoon export` failed.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error(transparent)]
    Read(#[from] ReadError),
    /// `--topics` matched no topic of the file.
    #[error("{}: --topics `{globs}` matches none of its topics (`platoon info` lists them)", .file.display())]
    NoTopics { file: PathBuf, globs: String },
    /// A message that does not decode (nothing was written).
    #[error("{}: topic {topic}, message {index} (log time {log_time_ns} ns): {message}", .file.display())]
    Decode {
        file: PathBuf,
        topic: String,
        /// Its number on its topic, from 1.
        index: u64,
        log_time_ns: u64,
        message: String,
    },
    #[error(transparent)]
    Output(#[from] OutputError),
    /// `--ros2`: OUT_DIR cannot be the new bag directory.
    #[error("OUT_DIR {}: {why}", .dir.display())]
    BagDirectory { dir: PathBuf, why: String },
    /// `--ros2`: a message that does not convert (nothing was written).
    #[error("{}: {source}", .file.display())]
    Ros2Message {
        file: PathBuf,
        source: platoon_recording::Ros2ExportError,
    },
    /// `--ros2`: the bag's MCAP file could not be written.
    #[error(transparent)]
    Ros2Write(platoon_recording::Ros2ExportError),
    #[error(transparent)]
    Write(#[from] crate::outputs::WriteError),
    #[error("cannot write to standard output: {0}")]
    Stdout(#[source] std::io::Error),
}

impl ExportError {
    /// 2 for bad input (the file, a message of it, `--topics`, the outputs), 1 for a write
    /// that failed.
    pub fn exit_code(&self) -> i32 {
        match self {
            ExportError::Write(_) | ExportError::Stdout(_) | ExportError::Ros2Write(_) => 1,
            _ => 2,
        }
    }
}

/// What a truncated or corrupt `file` (its [`Scan`]) means for the reader, and how to get a
/// finished copy: where it is damaged and what was wrong, how many chunks and messages the
/// damaged places that were skipped took, where reading stopped.
pub(crate) fn damage_note(file: &Path, scan: &Scan) -> String {
    let mut parts = Vec::new();
    if let Some(first) = scan.skipped.first() {
        let (chunks, messages) = scan.lost();
        let places = match scan.skipped.len() {
            1 => String::new(),
            n => format!(" in {n} places, first"),
        };
        parts.push(format!(
            "the file is corrupt{places} {first}; reading went on at byte {}: {chunks} chunk{} lost ({messages} messages by their indexes)",
            first.resumed_at,
            if chunks == 1 { "" } else { "s" },
        ));
    }
    if let Some(broke) = &scan.broke {
        let what = if broke.data_complete {
            "its summary is damaged, every message is there"
        } else {
            "what could be read is shown"
        };
        let state = if broke.corrupt {
            "corrupt"
        } else {
            "truncated"
        };
        parts.push(format!("the file is {state} {broke} ({what})"));
    }
    format!(
        "{}; `platoon recover {}` writes a finished copy",
        parts.join("; "),
        file.display()
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::runtime::RecordingError;
    use std::error::Error;

    #[test]
    fn a_failure_reads_as_before_and_keeps_its_cause() {
        let e = CliError::from(RuntimeError::Spawn {
            what: "plant".into(),
            source: std::io::Error::other("no such file"),
        });
        assert_eq!(
            (e.to_string(), e.exit_code()),
            ("cannot start plant: no such file".into(), 1)
        );
        assert_eq!(e.source().unwrap().to_string(), "no such file");

        let e = CliError::from(RuntimeError::Recording(RecordingError::Sink(
            "disk full".into(),
        )));
        assert_eq!(e.to_string(), "recording: disk full");
        assert_eq!(e.source().unwrap().to_string(), "disk full");

        let e = CliError::from(WriteError {
            path: "out/m.json".into(),
            source: std::io::Error::other("read-only"),
        });
        assert_eq!(e.to_string(), "out/m.json: cannot write: read-only");
        assert_eq!(e.source().unwrap().to_string(), "read-only");

        let e = CliError::Diverged {
            at: Some((504, 0.504)),
        };
        assert!(
            e.to_string()
                .starts_with("the platoon diverged at step 504 (t = 0.504 s): a state"),
            "{e}"
        );
    }
}

/// Why `--runs` or `--shard` was refused.
#[derive(Debug, thiserror::Error)]
#[error("{option} `{spec}`: {message}")]
pub struct SelectionError {
    pub(crate) option: &'static str,
    pub(crate) spec: String,
    pub(crate) message: String,
}

/// Why the parts of a sweep could not be merged.
#[derive(Debug, thiserror::Error)]
pub enum SweepMergeError {
    #[error("{}: {source}", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: {source}", path.display())]
    Parse {
        path: PathBuf,
        #[source]
        source: platoon_analysis::SweepReadError,
    },
    #[error("{}: not written by `platoon sweep` of a version that merges (no `sweep.grid`)", path.display())]
    NoGrid { path: PathBuf },
    #[error("{} and {} are parts of different grids: {what}", first.display(), other.display())]
    OtherGrid {
        first: PathBuf,
        other: PathBuf,
        what: String,
    },
    #[error("run {run} is in {} and in {}", first.display(), other.display())]
    Twice {
        run: usize,
        first: PathBuf,
        other: PathBuf,
    },
    #[error("{}: run {run} is not a run of its grid (0 to {})", path.display(), runs.saturating_sub(1))]
    NotInGrid {
        path: PathBuf,
        run: usize,
        runs: usize,
    },
    #[error("the parts miss {} of the grid's {runs} runs: {}", missing.len(), first_few(missing))]
    Missing { missing: Vec<usize>, runs: usize },
}

impl SweepMergeError {
    /// A file that cannot be read is 1; parts that do not make one grid are bad input, 2.
    pub fn exit_code(&self) -> i32 {
        match self {
            SweepMergeError::Read { .. } => 1,
            _ => 2,
        }
    }
}

fn first_few(runs: &[usize]) -> String {
    let shown: Vec<String> = runs.iter().take(10).map(usize::to_string).collect();
    let more = if runs.len() > 10 { ", ..." } else { "" };
    format!("{}{more}", shown.join(", "))
}
