//! What a platoon run measures, computed from its steps (live, as a [`StepSink`], or from a
//! recording): the paper's averages (41) and estimation errors (42), the mesh ratio, the path
//! departure, the bumper-to-bumper gaps and the time spent in each degraded mode; the paper's
//! figures of a run, and overlays of several, as PNG, SVG or PDF files with their CSVs
//! ([`plot_run`], [`plot_run_with`], [`plot_overlays`]);
//! and the tables and plots of a parameter sweep (`platoon sweep`).
//!
//! [`StepSink`]: platoon_model::sink::StepSink

mod metrics;
mod plots;
pub mod sweep_plot;
mod sweep_read;
pub mod sweep_table;

pub use metrics::{
    ChannelEstimation, DetectionRecord, EnvelopeExit, LinkRoundTrip, MetricsAccumulator,
    ObserverChannels, ObserverMetrics, RunMetrics, StepLatencyMetrics, VehicleMetrics,
    VehicleModes, ENVELOPE_M, RESIDUAL_FORM, SETTLED_FROM_S, TRUE_FORM,
};
pub use plots::{
    plot_overlays, plot_run, plot_run_with, run_outputs, string_peaks, string_peaks_in, write_png,
    Format, Marker, MarkerKind, PlotError, PlotOptions, RunSeries, EVENTS_CSV, FIGURE_SIZE,
    OVERLAY_FIGURES, PDF_MARK, PNG_SOFTWARE, RUN_FIGURES, SVG_MARK, U_MEAN_S,
};
pub use sweep_read::SweepReadError;
