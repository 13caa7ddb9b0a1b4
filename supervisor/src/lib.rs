//! The supervisor of the platoon simulator: the `platoon` command, the in-process (`fused`)
//! runner, the metrics of the paper (eqs. (41), (42), mesh ratio, path departure) and reports.

mod cli;
mod fused;
mod metrics;
mod report;

pub use cli::{execute, run_and_measure, Cli, CliError, Command, MetricsReport, Mode};
pub use fused::{diverged, run_fused, FusedEnd, DIVERGENCE_LIMIT_M};
pub use metrics::{
    ChannelEstimation, MetricsAccumulator, ObserverMetrics, RunMetrics, VehicleMetrics,
};
