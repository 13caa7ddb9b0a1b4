//! The paper's figures of a run, and overlays of several runs, as PNG files.
//!
//! [`RunSeries`] is a [`StepSink`]: fed a run's steps (live, or played back from a recording)
//! it keeps what the figures show. [`plot_run`] draws them like the paper's Figs. 4-10, and
//! [`plot_overlays`] draws one curve per run (per method of `platoon compare`). Faults, mode
//! changes and collisions are marked on every time axis.
//!
//! Drawing is pure Rust (plotters' bitmap backend) with a bundled font (DejaVu Sans), so no
//! system font or fontconfig is needed. Every file is written under a temporary name beside
//! it and renamed when complete, and carries the PNG text chunk `Software: platoon`.

use std::path::{Path, PathBuf};

use platoon_model::sink::{SinkError, StepSink, StepView};
use platoon_model::{Event, EventDetail, ObserverTelemetry, Scenario};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};

use crate::metrics::{estimation_error, true_estimation_error, TrueAt, CM_PER_M};

/// Size of every figure [px].
pub const FIGURE_SIZE: (u32, u32) = (1600, 1000);
/// The figures of [`plot_run`], in order.
pub const RUN_FIGURES: [&str; 7] = [
    "trajectories.png",
    "errors_x.png",
    "errors_y.png",
    "errors_theta.png",
    "velocity_control.png",
    "observer.png",
    "string_stability.png",
];
/// The figures of [`plot_overlays`], in order.
pub const OVERLAY_FIGURES: [&str; 4] = [
    "overlay_errors.png",
    "overlay_errors_zoom.png",
    "overlay_trajectories.png",
    "overlay_vehicle3.png",
];
/// The text chunk every figure carries (`Software`), to tell a figure platoon wrote.
pub const PNG_SOFTWARE: &str = "platoon";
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

/// What a marker on the time axes stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MarkerKind {
    Fault,
    ModeChange,
    Collision,
}

impl MarkerKind {
    fn label(self) -> &'static str {
        match self {
            MarkerKind::Fault => "fault",
            MarkerKind::ModeChange => "mode change",
            MarkerKind::Collision => "collision",
        }
    }

    fn color(self) -> RGBColor {
        match self {
            MarkerKind::Fault => RGBColor(214, 39, 40),
            MarkerKind::ModeChange => RGBColor(255, 140, 0),
            MarkerKind::Collision => RGBColor(0, 0, 0),
        }
    }
}

/// An event drawn on the time axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Marker {
    pub t: f64,
    pub kind: MarkerKind,
}

/// The time series of one run that the figures show (module docs).
#[derive(Debug, Clone)]
pub struct RunSeries {
    /// The run's name in legends and titles (the method in overlays).
    pub label: String,
    dt: f64,
    stride: u64,
    followers: usize,
    disturbance_window: [f64; 2],
    pub steps: u64,
    /// Sample times [s].
    pub t: Vec<f64>,
    /// Per vehicle 0..=n: positions [m].
    pub x: Vec<Vec<f64>>,
    pub y: Vec<Vec<f64>>,
    /// Per follower 1..=n (index i - 1): e_x, e_y [cm], e_theta [deg] of (3).
    pub e_x: Vec<Vec<f64>>,
    pub e_y: Vec<Vec<f64>>,
    pub e_theta: Vec<Vec<f64>>,
    /// Per follower: velocity error v_pse - v [m/s] (NaN without telemetry).
    pub e_v: Vec<Vec<f64>>,
    /// Per follower: pseudo velocity v_pse of (24) [m/s].
    pub v_pse: Vec<Vec<f64>>,
    /// Per follower: applied inputs u [m/s^2] and omega [rad/s].
    pub u: Vec<Vec<f64>>,
    pub omega: Vec<Vec<f64>>,
    /// Vehicle-averaged estimation errors Delta-tilde_p of Fig. 10 (x, y [cm/s], theta
    /// [deg/s]) and adaptive gains gamma-hat_p.
    /// Against the true Delta of (10)-(12) where the rows carry the plant's true disturbances,
    /// else against the residual of (14).
    pub estimation: [Vec<f64>; 3],
    /// True once a sample of `estimation` was against the true Delta.
    pub estimation_true: bool,
    pub gamma_hat: [Vec<f64>; 3],
    pub markers: Vec<Marker>,
    last_telemetry: Vec<Option<ObserverTelemetry>>,
    /// Per vehicle 0..=n: the plant's true disturbances of the latest step, and lambda of (8).
    last_truth: Vec<Option<TrueAt>>,
    lambda: Vec<f64>,
    /// The sample whose estimation error waits for the next step's telemetry.
    estimation_slot: Option<(u64, usize)>,
}

impl RunSeries {
    pub fn new(scenario: &Scenario, label: &str) -> RunSeries {
        let n = scenario.platoon.followers;
        let per = |k: usize| vec![Vec::new(); k];
        RunSeries {
            label: label.to_string(),
            dt: scenario.time.dt,
            stride: scenario.time.steps().div_ceil(MAX_SAMPLES).max(1),
            followers: n,
            disturbance_window: scenario.metrics.disturbance_window,
            steps: 0,
            t: Vec::new(),
            x: per(n + 1),
            y: per(n + 1),
            e_x: per(n),
            e_y: per(n),
            e_theta: per(n),
            e_v: per(n),
            v_pse: per(n),
            u: per(n),
            omega: per(n),
            estimation: Default::default(),
            estimation_true: false,
            gamma_hat: Default::default(),
            markers: Vec::new(),
            last_telemetry: vec![None; n + 1],
            last_truth: vec![None; n + 1],
            lambda: (0..=n).map(|i| scenario.gains_of(i).lambda).collect(),
            estimation_slot: None,
        }
    }

    pub fn followers(&self) -> usize {
        self.followers
    }

    fn push_step(&mut self, view: &StepView<'_>) {
        self.steps += 1;
        let n = self.followers;
        // Delta-tilde of the previous step needs this step's telemetry.
        let mut sum = [0.0; 3];
        let mut count = 0u32;
        for v in 1..=n {
            let now = view
                .agents
                .get(v)
                .and_then(Option::as_ref)
                .filter(|r| r.has_telemetry != 0)
                .map(|r| r.telemetry);
            if let (Some(prev), Some(now)) = (self.last_telemetry[v], now) {
                if prev.step + 1 == now.step {
                    let truth = self.last_truth[v].filter(|a| a.step == prev.step);
                    self.estimation_true |= truth.is_some();
                    let e = match truth {
                        Some(a) => true_estimation_error(&prev, &now, &a, self.lambda[v], self.dt),
                        None => estimation_error(&prev, &now, self.dt),
                    };
                    for p in 0..3 {
                        sum[p] += e[p];
                    }
                    count += 1;
                }
            }
            self.last_telemetry[v] = now;
            self.last_truth[v] = TrueAt::of_rows(view.rows, v);
        }
        if let Some((step, slot)) = self.estimation_slot.take() {
            if step + 1 == view.step && count > 0 {
                let c = f64::from(count);
                self.estimation[0][slot] = sum[0] / c * CM_PER_M;
                self.estimation[1][slot] = sum[1] / c * CM_PER_M;
                self.estimation[2][slot] = (sum[2] / c).to_degrees();
            }
        }
        if !view.step.is_multiple_of(self.stride) {
            return;
        }
        self.t.push(view.t);
        for v in 0..=n {
            let p = view.truth.vehicles.get(v);
            self.x[v].push(p.map_or(f64::NAN, |p| p.x));
            self.y[v].push(p.map_or(f64::NAN, |p| p.y));
        }
        for i in 0..n {
            let e = view.truth.errors.get(i);
            self.e_x[i].push(e.map_or(f64::NAN, |e| e.e_x * CM_PER_M));
            self.e_y[i].push(e.map_or(f64::NAN, |e| e.e_y * CM_PER_M));
            self.e_theta[i].push(e.map_or(f64::NAN, |e| e.e_theta.to_degrees()));
            let v = i + 1;
            let telemetry = self.last_telemetry[v];
            let speed = view.truth.vehicles.get(v).map_or(f64::NAN, |p| p.v);
            self.v_pse[i].push(telemetry.map_or(f64::NAN, |t| t.v_pse));
            self.e_v[i].push(telemetry.map_or(f64::NAN, |t| t.v_pse - speed));
            let row = view.rows.get(v);
            self.u[i].push(row.map_or(f64::NAN, |r| r.applied.u));
            self.omega[i].push(row.map_or(f64::NAN, |r| r.applied.omega));
        }
        let with: Vec<&ObserverTelemetry> = self.last_telemetry[1..].iter().flatten().collect();
        for p in 0..3 {
            let g = if with.is_empty() {
                f64::NAN
            } else {
                with.iter().map(|t| t.gamma_hat[p]).sum::<f64>() / with.len() as f64
            };
            self.gamma_hat[p].push(g);
            self.estimation[p].push(f64::NAN);
        }
        self.estimation_slot = Some((view.step, self.t.len() - 1));
    }
}

impl StepSink for RunSeries {
    fn step(&mut self, view: &StepView<'_>) -> Result<(), SinkError> {
        self.push_step(view);
        Ok(())
    }

    fn event(&mut self, e: &Event) -> Result<(), SinkError> {
        let kind = match e.detail {
            EventDetail::FaultApplied { .. }
            | EventDetail::FaultEnded { .. }
            | EventDetail::FaultDetected { .. }
            | EventDetail::Recovered { .. }
            | EventDetail::RestartFailed { .. } => MarkerKind::Fault,
            EventDetail::ModeEntered { .. } | EventDetail::ModeLeft { .. } => {
                MarkerKind::ModeChange
            }
            EventDetail::Collision { .. } | EventDetail::Diverged {} => MarkerKind::Collision,
            _ => return Ok(()),
        };
        self.markers.push(Marker { t: e.t, kind });
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// Drawing.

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

/// Distinct colours for lines (tab10), cycled.
fn color(i: usize) -> RGBColor {
    const C: [RGBColor; 10] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
        RGBColor(188, 189, 34),
        RGBColor(23, 190, 207),
        RGBColor(57, 59, 121),
    ];
    C[i % C.len()]
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

fn draw_err(figure: &str) -> impl Fn(String) -> PlotError + '_ {
    move |message| PlotError::Draw {
        figure: figure.to_string(),
        message,
    }
}

/// One curve of a panel.
struct Curve<'a> {
    label: String,
    color: RGBColor,
    t: &'a [f64],
    y: &'a [f64],
    width: u32,
}

/// The range of the finite values of `ys` (at times inside `window`), padded by 5 %.
fn y_range<'a>(curves: impl Iterator<Item = (&'a [f64], &'a [f64])>, window: [f64; 2]) -> [f64; 2] {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for (t, y) in curves {
        for (t, y) in t.iter().zip(y) {
            if y.is_finite() && *t >= window[0] && *t <= window[1] {
                lo = lo.min(*y);
                hi = hi.max(*y);
            }
        }
    }
    if !lo.is_finite() {
        return [-1.0, 1.0];
    }
    let span = hi - lo;
    let pad = if span > 0.0 {
        0.05 * span
    } else {
        (0.05 * lo.abs()).max(1e-6)
    };
    [lo - pad, hi + pad]
}

/// The points of a curve inside `window`, split at non-finite values.
fn segments(t: &[f64], y: &[f64], window: [f64; 2]) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut current = Vec::new();
    for (&t, &y) in t.iter().zip(y) {
        if t < window[0] || t > window[1] {
            continue;
        }
        if y.is_finite() {
            current.push((t, y));
        } else if !current.is_empty() {
            out.push(std::mem::take(&mut current));
        }
    }
    if !current.is_empty() {
        out.push(current);
    }
    out
}

/// A curve with more points than `columns` pixel columns: its mean per column (the line) and
/// its range per column (the band, `(t, min, max)`); a shorter one is its own line.
#[allow(clippy::type_complexity)]
fn envelope(
    points: &[(f64, f64)],
    window: [f64; 2],
    columns: f64,
) -> (Vec<(f64, f64)>, Vec<(f64, f64, f64)>) {
    if (points.len() as f64) <= 2.0 * columns {
        return (points.to_vec(), Vec::new());
    }
    let width = (window[1] - window[0]) / columns;
    let mut line = Vec::new();
    let mut band = Vec::new();
    let mut i = 0;
    while i < points.len() {
        let column = ((points[i].0 - window[0]) / width).floor();
        let (mut sum, mut n, mut lo, mut hi, mut t_sum) =
            (0.0, 0.0, f64::INFINITY, f64::NEG_INFINITY, 0.0);
        while i < points.len() && ((points[i].0 - window[0]) / width).floor() == column {
            let (t, y) = points[i];
            sum += y;
            t_sum += t;
            n += 1.0;
            lo = lo.min(y);
            hi = hi.max(y);
            i += 1;
        }
        line.push((t_sum / n, sum / n));
        band.push((t_sum / n, lo, hi));
    }
    (line, band)
}

/// A time panel: the curves over `window`, the markers inside it, a legend.
fn time_panel(
    area: &Area<'_>,
    figure: &str,
    title: &str,
    y_desc: &str,
    window: [f64; 2],
    curves: &[Curve<'_>],
    markers: &[Marker],
) -> Result<(), PlotError> {
    let err = draw_err(figure);
    let [y0, y1] = y_range(curves.iter().map(|c| (c.t, c.y)), window);
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, 26))
        .margin(12)
        .x_label_area_size(52)
        .y_label_area_size(96)
        .build_cartesian_2d(window[0]..window[1], y0..y1)
        .map_err(|e| err(e.to_string()))?;
    chart
        .configure_mesh()
        .x_desc("t [s]")
        .y_desc(y_desc)
        .label_style((FONT, 18))
        .axis_desc_style((FONT, 20))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|e| err(e.to_string()))?;
    // Markers first, under the curves; one per pixel column and kind at most.
    let px = f64::from(area.dim_in_pixel().0.max(1));
    let mut drawn: Vec<(MarkerKind, i64)> = Vec::new();
    let mut labelled: Vec<MarkerKind> = Vec::new();
    // faults last, on top of the mode changes they cause
    let mut markers: Vec<&Marker> = markers.iter().collect();
    markers.sort_by_key(|m| match m.kind {
        MarkerKind::ModeChange => 0,
        MarkerKind::Collision => 1,
        MarkerKind::Fault => 2,
    });
    for m in markers {
        if m.t < window[0] || m.t > window[1] {
            continue;
        }
        let column = ((m.t - window[0]) / (window[1] - window[0]) * px) as i64;
        if drawn.contains(&(m.kind, column)) {
            continue;
        }
        drawn.push((m.kind, column));
        let style = m.kind.color().mix(0.7).stroke_width(2);
        let line = PathElement::new(vec![(m.t, y0), (m.t, y1)], style);
        let s = chart
            .draw_series(std::iter::once(line))
            .map_err(|e| err(e.to_string()))?;
        if !labelled.contains(&m.kind) {
            labelled.push(m.kind);
            let c = m.kind.color();
            s.label(m.kind.label()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y - 8), (x, y + 8)], c.stroke_width(3))
            });
        }
    }
    // A line is drawn as 1-pixel strokes (one per pixel of its width, offset vertically):
    // plotters joins wider strokes with miters, which spike at the sharp turns of noise.
    let columns = f64::from(area.dim_in_pixel().0.saturating_sub(96 + 24).max(1));
    let rows = f64::from(area.dim_in_pixel().1.saturating_sub(52 + 40).max(1));
    let pixel_y = (y1 - y0) / rows;
    for c in curves {
        let mut first = true;
        for seg in segments(c.t, c.y, window) {
            let (line, band) = envelope(&seg, window, columns);
            if !band.is_empty() {
                let faint = c.color.mix(0.3).stroke_width(1);
                chart
                    .draw_series(
                        band.into_iter()
                            .map(|(t, lo, hi)| PathElement::new(vec![(t, lo), (t, hi)], faint)),
                    )
                    .map_err(|e| err(e.to_string()))?;
            }
            // centred, so that a wider curve drawn first shows on both sides of a narrower one
            let width = c.width.max(1);
            for k in 0..width {
                let dy = (f64::from(k) - f64::from(width - 1) / 2.0).round() * pixel_y;
                let shifted: Vec<(f64, f64)> = line.iter().map(|&(t, y)| (t, y + dy)).collect();
                let s = chart
                    .draw_series(LineSeries::new(shifted, c.color.stroke_width(1)))
                    .map_err(|e| err(e.to_string()))?;
                if first && k == 0 && !c.label.is_empty() {
                    let color = c.color;
                    s.label(c.label.clone()).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(3))
                    });
                }
            }
            first = false;
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(160, 160, 160))
        .label_font((FONT, 17))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|e| err(e.to_string()))?;
    Ok(())
}

/// Renders `draw` into a white RGB buffer of [`FIGURE_SIZE`] and writes it as `path`.
fn figure(
    path: &Path,
    draw: impl FnOnce(&Area<'_>) -> Result<(), PlotError>,
) -> Result<(), PlotError> {
    fonts();
    let (w, h) = FIGURE_SIZE;
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        draw(&root)?;
        root.present().map_err(|e| PlotError::Draw {
            figure: path.display().to_string(),
            message: e.to_string(),
        })?;
    }
    write_png(path, &buf, w, h)
}

/// An RGB image as PNG bytes, with the text chunk `Software: platoon` that tells platoon's
/// figures from other images (so only those are replaced without `--force`).
pub fn encode_png(rgb: &[u8], w: u32, h: u32) -> Result<Vec<u8>, png::EncodingError> {
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.add_text_chunk("Software".to_string(), PNG_SOFTWARE.to_string())?;
    let mut writer = enc.write_header()?;
    writer.write_image_data(rgb)?;
    writer.finish()?;
    Ok(out)
}

/// Writes an RGB image as PNG through a temporary file beside `path`.
pub fn write_png(path: &Path, rgb: &[u8], w: u32, h: u32) -> Result<(), PlotError> {
    use std::sync::atomic::{AtomicU64, Ordering};
    static NEXT: AtomicU64 = AtomicU64::new(0);
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(
        ".{name}.{}-{}.tmp",
        std::process::id(),
        NEXT.fetch_add(1, Ordering::Relaxed)
    ));
    let io = |source| PlotError::Write {
        path: path.to_path_buf(),
        source,
    };
    let png = encode_png(rgb, w, h).map_err(|e| io(std::io::Error::other(e)))?;
    let written = std::fs::File::options()
        .write(true)
        .create_new(true)
        .open(&tmp)
        .and_then(|mut f| {
            use std::io::Write;
            f.write_all(&png)?;
            f.sync_all()
        })
        .and_then(|()| std::fs::rename(&tmp, path));
    written.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        io(e)
    })
}

fn whole(series: &RunSeries) -> [f64; 2] {
    let first = series.t.first().copied().unwrap_or(0.0);
    let last = series.t.last().copied().unwrap_or(1.0);
    if last > first {
        [first, last]
    } else {
        [first, first + series.dt.max(1e-3)]
    }
}

fn vehicle_curves<'a>(series: &'a RunSeries, data: &'a [Vec<f64>]) -> Vec<Curve<'a>> {
    data.iter()
        .enumerate()
        .map(|(i, y)| Curve {
            label: format!("vehicle {}", i + 1),
            color: color(i),
            t: &series.t,
            y,
            width: 2,
        })
        .collect()
}

/// The zoom window of Figs. 5-7: the disturbance window, clipped to the run, and its title;
/// the whole run when the window lies outside it.
fn zoom(series: &RunSeries) -> ([f64; 2], String) {
    let [a, b] = whole(series);
    let [z0, z1] = series.disturbance_window;
    let (lo, hi) = (z0.max(a), z1.min(b));
    if hi > lo {
        (
            [lo, hi],
            format!("zoom on the disturbance window {lo:.1}-{hi:.1} s"),
        )
    } else {
        (
            [a, b],
            format!("the whole run (the disturbance window {z0:.1}-{z1:.1} s lies outside it)"),
        )
    }
}

/// Fig. 4: every vehicle's path on the plane, with the leader's path, to scale.
fn trajectories(
    path: &Path,
    runs: &[(&RunSeries, &[usize])],
    title: &str,
) -> Result<(), PlotError> {
    let figure_name = path.display().to_string();
    figure(path, |root| {
        let err = draw_err(&figure_name);
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for (s, vehicles) in runs {
            for &v in vehicles.iter().chain(std::iter::once(&0)) {
                for (x, y) in s.x[v].iter().zip(&s.y[v]) {
                    if x.is_finite() && y.is_finite() {
                        lo = [lo[0].min(*x), lo[1].min(*y)];
                        hi = [hi[0].max(*x), hi[1].max(*y)];
                    }
                }
            }
        }
        if !lo[0].is_finite() {
            lo = [0.0, 0.0];
            hi = [1.0, 1.0];
        }
        // Same metres per pixel on both axes.
        let (w, h) = root.dim_in_pixel();
        let plot_w = f64::from(w) - 96.0 - 24.0;
        let plot_h = f64::from(h) - 52.0 - 24.0 - 40.0;
        let mut span = [
            (hi[0] - lo[0]).max(1e-3) * 1.06,
            (hi[1] - lo[1]).max(1e-3) * 1.06,
        ];
        let scale = (span[0] / plot_w).max(span[1] / plot_h);
        span = [scale * plot_w, scale * plot_h];
        let centre = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0];
        let xr = centre[0] - span[0] / 2.0..centre[0] + span[0] / 2.0;
        let yr = centre[1] - span[1] / 2.0..centre[1] + span[1] / 2.0;
        let mut chart = ChartBuilder::on(root)
            .caption(title, (FONT, 28))
            .margin(12)
            .x_label_area_size(52)
            .y_label_area_size(96)
            .build_cartesian_2d(xr, yr)
            .map_err(|e| err(e.to_string()))?;
        chart
            .configure_mesh()
            .x_desc("x [m]")
            .y_desc("y [m]")
            .label_style((FONT, 18))
            .axis_desc_style((FONT, 20))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(|e| err(e.to_string()))?;
        let leader = runs[0].0;
        let path_style = RGBColor(60, 60, 60).mix(0.35).stroke_width(10);
        let pts: Vec<(f64, f64)> = leader.x[0]
            .iter()
            .zip(&leader.y[0])
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .map(|(x, y)| (*x, *y))
            .collect();
        chart
            .draw_series(LineSeries::new(pts, path_style))
            .map_err(|e| err(e.to_string()))?
            .label("leader's path (vehicle 0)")
            .legend(|(x, y)| {
                PathElement::new(
                    vec![(x, y), (x + 24, y)],
                    RGBColor(60, 60, 60).mix(0.35).stroke_width(8),
                )
            });
        let mut k = 0;
        for (s, vehicles) in runs {
            for &v in vehicles.iter() {
                let c = color(k);
                k += 1;
                let pts: Vec<(f64, f64)> = s.x[v]
                    .iter()
                    .zip(&s.y[v])
                    .filter(|(x, y)| x.is_finite() && y.is_finite())
                    .map(|(x, y)| (*x, *y))
                    .collect();
                let label = if runs.len() > 1 {
                    format!("{}: vehicle {v}", s.label)
                } else {
                    format!("vehicle {v}")
                };
                chart
                    .draw_series(LineSeries::new(pts, c.stroke_width(2)))
                    .map_err(|e| err(e.to_string()))?
                    .label(label)
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 24, y)], c.stroke_width(3))
                    });
            }
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .label_font((FONT, 17))
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(|e| err(e.to_string()))?;
        Ok(())
    })
}

/// Figs. 5-7: one error per vehicle over the run, and zoomed on the disturbance window.
fn error_figure(
    path: &Path,
    series: &RunSeries,
    data: &[Vec<f64>],
    what: &str,
    unit: &str,
) -> Result<(), PlotError> {
    let name = path.display().to_string();
    figure(path, |root| {
        let err = draw_err(&name);
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let panels = root.split_evenly((2, 1));
        let curves = vehicle_curves(series, data);
        let desc = format!("{what} [{unit}]");
        time_panel(
            &panels[0],
            &name,
            &format!("{}: {what} of every follower", series.label),
            &desc,
            whole(series),
            &curves,
            &series.markers,
        )?;
        let (window, title) = zoom(series);
        time_panel(
            &panels[1],
            &name,
            &title,
            &desc,
            window,
            &curves,
            &series.markers,
        )
    })
}

/// Draws the figures of one run into `dir` (Figs. 4-10, see [`RUN_FIGURES`]); returns their
/// paths.
pub fn plot_run(series: &RunSeries, dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
    if series.t.is_empty() {
        return Err(PlotError::Empty(series.label.clone()));
    }
    let paths: Vec<PathBuf> = RUN_FIGURES.iter().map(|f| dir.join(f)).collect();
    let followers: Vec<usize> = (1..=series.followers).collect();
    trajectories(
        &paths[0],
        &[(series, &followers)],
        &format!("{}: trajectories and the leader's path", series.label),
    )?;
    error_figure(&paths[1], series, &series.e_x, "e_x", "cm")?;
    error_figure(&paths[2], series, &series.e_y, "e_y", "cm")?;
    error_figure(&paths[3], series, &series.e_theta, "e_θ", "deg")?;

    let name = paths[4].display().to_string();
    figure(&paths[4], |root| {
        let err = draw_err(&name);
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let panels = root.split_evenly((3, 1));
        let w = whole(series);
        let label = &series.label;
        time_panel(
            &panels[0],
            &name,
            &format!("{label}: longitudinal velocity error e_v = v_pse - v"),
            "e_v [m/s]",
            w,
            &vehicle_curves(series, &series.e_v),
            &series.markers,
        )?;
        time_panel(
            &panels[1],
            &name,
            "control input u (applied)",
            "u [m/s²]",
            w,
            &vehicle_curves(series, &series.u),
            &series.markers,
        )?;
        time_panel(
            &panels[2],
            &name,
            "angular velocity input ω (applied)",
            "ω [rad/s]",
            w,
            &vehicle_curves(series, &series.omega),
            &series.markers,
        )
    })?;

    let name = paths[5].display().to_string();
    figure(&paths[5], |root| {
        let err = draw_err(&name);
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let panels = root.split_evenly((2, 2));
        let w = whole(series);
        let est = |p: usize| Curve {
            label: "mean over the followers".to_string(),
            color: color(p),
            t: &series.t,
            y: &series.estimation[p],
            width: 2,
        };
        // against the true Delta of (10)-(12), or (older recordings) the residual of (14)
        let against = if series.estimation_true {
            "true Δ"
        } else {
            "Δ = residual of (14)"
        };
        let titles = [
            (
                format!("estimation error of Δ_x (Fig. 10a), {against}"),
                "|Δx - Δx est.| [cm/s]",
            ),
            (
                format!("estimation error of Δ_y (Fig. 10b), {against}"),
                "|Δy - Δy est.| [cm/s]",
            ),
            (
                format!("estimation error of Δ_θ (Fig. 10c), {against}"),
                "|Δθ - Δθ est.| [deg/s]",
            ),
        ];
        for (p, (title, desc)) in titles.iter().enumerate() {
            time_panel(
                &panels[p],
                &name,
                &format!("{}: {title}", series.label),
                desc,
                w,
                &[est(p)],
                &series.markers,
            )?;
        }
        let gains: Vec<Curve<'_>> = ["x", "y", "θ"]
            .iter()
            .enumerate()
            .map(|(p, c)| Curve {
                label: format!("γ̂_{c} (mean)"),
                color: color(p),
                t: &series.t,
                y: &series.gamma_hat[p],
                width: 2,
            })
            .collect();
        time_panel(
            &panels[3],
            &name,
            "adaptive gains, mean over the followers (Fig. 10d)",
            "gain [-]",
            w,
            &gains,
            &series.markers,
        )
    })?;
    string_figure(&paths[6], series)?;
    Ok(paths)
}

/// Per follower (index i - 1), the peak |e_x|, |e_y| [cm] and |e_theta| [deg] of (3) over the
/// run's samples (the finite ones): the string-stability picture, peaks against the vehicle
/// index.
pub fn string_peaks(series: &RunSeries) -> [Vec<f64>; 3] {
    let peak = |d: &[Vec<f64>]| -> Vec<f64> {
        d.iter()
            .map(|v| {
                v.iter()
                    .filter(|x| x.is_finite())
                    .fold(0.0f64, |m, x| m.max(x.abs()))
            })
            .collect()
    };
    [peak(&series.e_x), peak(&series.e_y), peak(&series.e_theta)]
}

/// `string_stability.png`: [`string_peaks`] against the follower's index, log scale.
fn string_figure(path: &Path, series: &RunSeries) -> Result<(), PlotError> {
    let name = path.display().to_string();
    let peaks = string_peaks(series);
    figure(path, |root| {
        let err = draw_err(&name);
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let n = series.followers.max(1) as f64;
        let positive = || peaks.iter().flatten().copied().filter(|p| *p > 0.0);
        let hi = positive().fold(0.0f64, f64::max);
        let lo = positive().fold(f64::INFINITY, f64::min);
        let (lo, hi) = if hi > 0.0 {
            (lo.max(hi * 1e-9) / 2.0, hi * 2.0)
        } else {
            (1e-3, 1.0)
        };
        let mut chart = ChartBuilder::on(root)
            .caption(
                format!("{}: peak errors along the string (whole run)", series.label),
                (FONT, 26),
            )
            .margin(12)
            .x_label_area_size(52)
            .y_label_area_size(96)
            .build_cartesian_2d(0.5..n + 0.5, (lo..hi).log_scale())
            .map_err(|e| err(e.to_string()))?;
        chart
            .configure_mesh()
            .x_desc("follower i")
            .y_desc("peak |e_x|, |e_y| [cm], |e_θ| [deg]")
            .label_style((FONT, 18))
            .axis_desc_style((FONT, 20))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(|e| err(e.to_string()))?;
        for (p, label) in ["peak |e_x| [cm]", "peak |e_y| [cm]", "peak |e_θ| [deg]"]
            .iter()
            .enumerate()
        {
            let points: Vec<(f64, f64)> = peaks[p]
                .iter()
                .enumerate()
                .filter(|(_, v)| **v > 0.0)
                .map(|(i, v)| ((i + 1) as f64, *v))
                .collect();
            let c = color(p);
            chart
                .draw_series(LineSeries::new(points.clone(), c.stroke_width(2)))
                .map_err(|e| err(e.to_string()))?
                .label(*label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 24, y)], c.stroke_width(3))
                });
            chart
                .draw_series(
                    points
                        .iter()
                        .map(|&(x, y)| Circle::new((x, y), 3, c.filled())),
                )
                .map_err(|e| err(e.to_string()))?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .label_font((FONT, 17))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(|e| err(e.to_string()))?;
        Ok(())
    })
}

/// Picks one per-follower series of a run.
type Pick = fn(&RunSeries) -> &Vec<Vec<f64>>;

/// The width of curve `i` of `n` in an overlay: the first widest, so that a curve that lies
/// on an earlier one (C1 on the proposed method) leaves it visible at its edges.
fn overlay_width(i: usize, n: usize) -> u32 {
    (2 + n.saturating_sub(i + 1)).min(6) as u32
}

/// Platoon mean of |values| per sample over the followers.
fn mean_abs(data: &[Vec<f64>]) -> Vec<f64> {
    let len = data.first().map_or(0, Vec::len);
    (0..len)
        .map(|k| {
            let vals: Vec<f64> = data
                .iter()
                .filter_map(|d| d.get(k))
                .map(|v| v.abs())
                .collect();
            if vals.is_empty() {
                f64::NAN
            } else {
                vals.iter().sum::<f64>() / vals.len() as f64
            }
        })
        .collect()
}

/// Draws the overlays of several runs into `dir` (one curve per run, [`OVERLAY_FIGURES`]);
/// returns their paths.
pub fn plot_overlays(runs: &[RunSeries], dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
    let Some(first) = runs.first() else {
        return Err(PlotError::Empty("compare".into()));
    };
    if let Some(empty) = runs.iter().find(|r| r.t.is_empty()) {
        return Err(PlotError::Empty(empty.label.clone()));
    }
    let paths: Vec<PathBuf> = OVERLAY_FIGURES.iter().map(|f| dir.join(f)).collect();
    let means: Vec<[Vec<f64>; 3]> = runs
        .iter()
        .map(|r| [mean_abs(&r.e_x), mean_abs(&r.e_y), mean_abs(&r.e_theta)])
        .collect();
    let panels_of = |path: &Path, window: [f64; 2], zoomed: bool| -> Result<(), PlotError> {
        let name = path.display().to_string();
        figure(path, |root| {
            let err = draw_err(&name);
            root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
            let panels = root.split_evenly((3, 1));
            let what = [("|e_x|", "cm"), ("|e_y|", "cm"), ("|e_θ|", "deg")];
            for (p, (w, unit)) in what.iter().enumerate() {
                let curves: Vec<Curve<'_>> = runs
                    .iter()
                    .zip(&means)
                    .enumerate()
                    .map(|(i, (r, m))| Curve {
                        label: r.label.clone(),
                        color: color(i),
                        t: &r.t,
                        y: &m[p],
                        width: overlay_width(i, runs.len()),
                    })
                    .collect();
                let title = if zoomed {
                    format!(
                        "mean {w} over the followers, zoom on {:.1}-{:.1} s",
                        window[0], window[1]
                    )
                } else {
                    format!("mean {w} over the followers, per method")
                };
                // Markers of the first run only: the scenario's faults are the same in all.
                time_panel(
                    &panels[p],
                    &name,
                    &title,
                    &format!("{w} [{unit}]"),
                    window,
                    &curves,
                    &first.markers,
                )?;
            }
            Ok(())
        })
    };
    panels_of(&paths[0], whole(first), false)?;
    panels_of(&paths[1], zoom(first).0, true)?;

    let tail = first.followers;
    let tails: Vec<(&RunSeries, &[usize])> = runs
        .iter()
        .map(|r| (r, std::slice::from_ref(&tail)))
        .collect();
    trajectories(
        &paths[2],
        &tails,
        &format!("path of the tail vehicle {tail} per method, and the leader's path"),
    )?;

    // Fig. 9: the third vehicle (or the last, in a shorter platoon) as the representative.
    let v = 3.min(first.followers).max(1);
    let name = paths[3].display().to_string();
    figure(&paths[3], |root| {
        let err = draw_err(&name);
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let panels = root.split_evenly((3, 1));
        let rows: [(&str, &str, Pick); 3] = [
            ("e_y", "e_y [cm]", |r| &r.e_y),
            ("pseudo velocity v_pse (Fig. 9a)", "v_pse [m/s]", |r| {
                &r.v_pse
            }),
            ("angular velocity input ω (Fig. 9b)", "ω [rad/s]", |r| {
                &r.omega
            }),
        ];
        for (p, (title, desc, pick)) in rows.iter().enumerate() {
            let curves: Vec<Curve<'_>> = runs
                .iter()
                .enumerate()
                .map(|(i, r)| Curve {
                    label: r.label.clone(),
                    color: color(i),
                    t: &r.t,
                    y: &pick(r)[v - 1],
                    width: overlay_width(i, runs.len()),
                })
                .collect();
            time_panel(
                &panels[p],
                &name,
                &format!("vehicle {v}: {title}, per method"),
                desc,
                whole(first),
                &curves,
                &first.markers,
            )?;
        }
        Ok(())
    })?;
    Ok(paths)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn string_peaks_are_the_largest_finite_absolute_errors_per_follower_and_draw_on_a_log_axis() {
        let mut s = Scenario::paper_sim();
        s.platoon.followers = 3;
        let mut r = RunSeries::new(&s, "three");
        r.t = vec![0.0, 1.0, 2.0];
        r.e_x = vec![
            vec![1.0, -3.0, 2.0],
            vec![0.5, f64::NAN, -0.25],
            vec![0.0, 0.0, 0.0],
        ];
        r.e_y = vec![
            vec![-0.1, 0.0, 0.0],
            vec![0.0, 0.2, 0.0],
            vec![0.0, 0.0, -0.4],
        ];
        r.e_theta = vec![
            vec![0.0; 3],
            vec![0.0, -7.0, 1.0],
            vec![f64::INFINITY, 1e-3, 0.0],
        ];
        let p = string_peaks(&r);
        assert_eq!(p[0], vec![3.0, 0.5, 0.0]);
        assert_eq!(p[1], vec![0.1, 0.2, 0.4]);
        assert_eq!(p[2], vec![0.0, 7.0, 1e-3]);
        let dir = std::env::temp_dir().join(format!("platoon-string-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("string_stability.png");
        string_figure(&file, &r).unwrap();
        assert!(std::fs::metadata(&file).unwrap().len() > 1000);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
