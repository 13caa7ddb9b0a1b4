//! The supervisor of the platoon simulator: the `platoon` command, the process runtime and its
//! collector, the in-process (`fused`) runner, the sinks a run's steps go to (recording,
//! metrics), the metrics of the paper (eqs. (41), (42), mesh ratio, path departure) and reports.

pub mod agents;
mod args;
#[cfg(feature = "zenoh")]
mod bridge;
mod commands;
mod console;
mod error;
mod event_line;
mod fused;
pub mod linear;
mod live;
mod live_client;
mod look;
mod measure;
pub mod mesh;
pub mod outputs;
mod report;
mod runtime;
pub mod signals;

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
    run_processes, Pacing, ProcessOutcome, ProcessRun, RecordingError, RuntimeError, StreamCount,
    Unscheduled,
};

pub use platoon_ipc::quiet_iceoryx2;
