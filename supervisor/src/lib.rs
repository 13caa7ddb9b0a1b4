//! The supervisor of the platoon simulator: the `platoon` command (its subcommands, the
//! arguments they share, their errors and the files they write), the multi-process runtime
//! (the plant and one agent process per vehicle, the fault schedule's process actions, the
//! collector), the in-process (`fused`) runner, running and measuring a run (the metrics JSON),
//! readable reports, the live view (Foxglove over WebSocket), a user's own programs as vehicles,
//! the Zenoh bridge of a remote vehicle, and the studies (`linear`: the linear analysis of the
//! sampled closed loop; `mesh`: mesh stability from runs).
//!
//! The metrics of the paper (eqs. (41), (42), mesh ratio, path departure) live in
//! `platoon-analysis`, the MCAP recording and its reading in `platoon-recording`; the types of
//! theirs a run hands out are re-exported here.

pub mod agent_programs;
mod args;
#[cfg(feature = "zenoh")]
mod bridge;
mod commands;
mod console;
mod error;
mod event_line;
mod fused;
mod live;
mod live_client;
mod measure;
pub mod outputs;
mod report;
mod runtime;
pub mod signals;
mod studies;

pub use args::Mode;
pub use commands::{command_line, execute, plant_main, sweep, vehicle_agent_main, Cli, Command};
pub use error::{
    BenchError, CliError, InfoError, InspectError, PlotCommandError, RecoverCommandError,
    RemoteCliError, SceneGrowthError,
};
pub use fused::{diverged, run_fused, run_fused_with, FusedEnd, DIVERGENCE_LIMIT_M};
pub use live::{AddressError, LiveError, LiveServer};
pub use measure::{run_and_measure, run_fused_recorded, FaultReport, MetricsReport};
pub use platoon_analysis::{
    ChannelEstimation, DetectionRecord, MetricsAccumulator, ObserverMetrics, RunMetrics,
    VehicleMetrics, VehicleModes,
};
pub use platoon_model::sink::{
    notable, EventDeriver, Fanout, LogLine, NotableEvents, SinkError, StepSink, StepView,
};
pub use platoon_recording::{RecordError, RecordSummary, Recorder};
pub use runtime::{
    run_processes, AgentEnd, Pacing, ProcessOutcome, ProcessRun, RecordingError, RuntimeError,
    StreamCount, Unscheduled,
};
pub use studies::{linear, mesh};

pub use platoon_ipc::quiet_iceoryx2;
