//! What a platoon run measures, computed from its steps (live, as a [`StepSink`], or from a
//! recording): the paper's averages (41) and estimation errors (42), the mesh ratio, the path
//! departure, the bumper-to-bumper gaps and the time spent in each degraded mode; and the
//! tables and plots of a parameter sweep (`platoon sweep`).
//!
//! [`StepSink`]: platoon_model::sink::StepSink

mod metrics;
pub mod sweep_plot;
pub mod sweep_table;

pub use metrics::{
    ChannelEstimation, DetectionRecord, MetricsAccumulator, ObserverMetrics, RunMetrics,
    StepLatencyMetrics, VehicleMetrics, VehicleModes, SETTLED_FROM_S,
};
