//! The paper's figures of a run, and overlays of several runs, as PNG, SVG or PDF files,
//! and beside each figure (on request) a CSV of exactly what it draws.
//!
//! [`RunSeries`] is a [`StepSink`]: fed a run's steps (live, or played back from a recording)
//! it keeps what the figures show. [`plot_run`] draws them like the paper's Figs. 4-10, and
//! [`plot_overlays`] draws one curve per run (per method of `platoon compare`). Faults, mode
//! changes and collisions are marked and labelled on every time axis, in colours no vehicle
//! has.
//!
//! [`PlotOptions`] choose the followers drawn, the time window of every time axis, the file
//! format and the CSVs. A vehicle that is stopped (a kill, or the plant's hold, brake and
//! standstill modes) is drawn faint from then on and left out of the y-range, and so are the
//! last samples of a run that diverged; the control input u is drawn as its moving mean over
//! [`U_MEAN_S`] with the raw range as a faint band.
//!
//! Drawing is pure Rust (plotters' bitmap and SVG backends, and a small vector PDF backend of
//! our own whose text is the glyph outlines of the bundled font) with a bundled font (DejaVu
//! Sans), so no system font or fontconfig is needed. Every file is written under a temporary
//! name beside it and renamed when complete, and carries the mark that tells a figure platoon
//! wrote: the PNG text chunk `Software: platoon`, the SVG comment `<!-- Software: platoon -->`
//! after the opening `<svg` tag, or the PDF's `/Producer (platoon)`.
//!
//! The modules: [`series`] (the sink), [`panel`] (a time panel: ranges, off-scale curves,
//! event lines), [`backend`] (the formats, atomic writes), [`pdf`] (the PDF backend),
//! [`run_figures`] (Figs. 4-10), [`overlays`] (`compare`) and [`csv`].
//!
//! [`StepSink`]: platoon_model::sink::StepSink

use std::path::PathBuf;

use plotters::prelude::RGBColor;
use plotters::style::{register_font, FontStyle};

pub(crate) mod backend;
mod csv;
mod overlays;
mod panel;
mod pdf;
mod run_figures;
mod series;

pub use backend::{encode_png, write_png, Format};
pub use overlays::plot_overlays;
pub use run_figures::{plot_run, plot_run_with, run_outputs, string_peaks, string_peaks_in};
pub use series::{Marker, MarkerKind, RunSeries};

/// Size of every figure [px; pt for PDF].
pub const FIGURE_SIZE: (u32, u32) = (1600, 1000);
/// The figures of [`plot_run`], in order (PNG; [`Format::name`] gives another format's name).
pub const RUN_FIGURES: [&str; 7] = [
    "trajectories.png",
    "errors_x.png",
    "errors_y.png",
    "errors_theta.png",
    "velocity_control.png",
    "observer.png",
    "string_stability.png",
];
/// The CSV of the event lines of [`plot_run`] (with [`PlotOptions::csv`]).
pub const EVENTS_CSV: &str = "events.csv";
/// The figures of [`plot_overlays`], in order.
pub const OVERLAY_FIGURES: [&str; 4] = [
    "overlay_errors.png",
    "overlay_errors_zoom.png",
    "overlay_trajectories.png",
    "overlay_vehicle3.png",
];
/// The mark every figure carries (the PNG text chunk `Software`, the SVG comment, the PDF
/// producer), to tell a figure platoon wrote.
pub const PNG_SOFTWARE: &str = "platoon";
/// The SVG mark, right after the opening `<svg` tag.
pub const SVG_MARK: &str = "<!-- Software: platoon -->";
/// The PDF mark, in the info dictionary.
pub const PDF_MARK: &str = "/Producer (platoon)";
/// The window of the moving mean that draws the control input u [s].
pub const U_MEAN_S: f64 = 0.05;
/// At most this many samples per series are kept; longer runs keep every k-th step.
const MAX_SAMPLES: u64 = 20_000;
const FONT: &str = "sans-serif";

/// Why a figure could not be made.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("{figure}: cannot draw: {message}")]
    Draw { figure: String, message: String },
    #[error("{}: cannot write: {source}", .path.display())]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{0}: nothing to plot (no step)")]
    Empty(String),
}

/// What [`plot_run_with`] draws: the followers, the time window, the format, the CSVs.
#[derive(Debug, Clone, PartialEq)]
pub struct PlotOptions {
    /// The followers drawn (1..=n, in this order); `None` for all. The leader's path is
    /// always drawn in the trajectories.
    pub vehicles: Option<Vec<usize>>,
    /// `[from, to]` of every time axis [s of simulation time]; `None` for the whole run.
    /// Clipped to the run.
    pub window: Option<[f64; 2]>,
    pub format: Format,
    /// A CSV beside each figure with exactly what it draws, and [`EVENTS_CSV`].
    pub csv: bool,
}

impl Default for PlotOptions {
    fn default() -> PlotOptions {
        PlotOptions {
            vehicles: None,
            window: None,
            format: Format::Png,
            csv: false,
        }
    }
}

/// Registers the bundled font once (plotters' `ab_glyph` text needs a registered font); every
/// figure of the crate draws with it.
pub(crate) fn fonts() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // The bundled fonts are valid; a failure would only leave text undrawn.
        let _ = register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
        let _ = register_font(FONT, FontStyle::Bold, dejavu::sans::bold());
    });
}

/// Distinct colours for curves, cycled: tab10 without its red and its grey, which the event
/// lines use ([`MarkerKind`]).
pub(crate) fn color(i: usize) -> RGBColor {
    const C: [RGBColor; 9] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(188, 189, 34),
        RGBColor(23, 190, 207),
        RGBColor(57, 59, 121),
    ];
    C[i % C.len()]
}

/// The colour of follower `v` (1..=n) in every figure, whichever followers are drawn.
pub(crate) fn vehicle_color(v: usize) -> RGBColor {
    color(v.saturating_sub(1))
}

fn draw_err(figure: &str) -> impl Fn(String) -> PlotError + '_ {
    move |message| PlotError::Draw {
        figure: figure.to_string(),
        message,
    }
}

#[cfg(test)]
mod tests;
