//! The figures of one run (Figs. 4-10 of the paper, [`RUN_FIGURES`]), in the window and for
//! the followers of [`PlotOptions`], each with its CSV on request.

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use super::backend::{figure, Area, Format};
use super::csv::{self, columns_of, Table};
use super::panel::{time_panel, Curve};
use super::series::RunSeries;
use super::{
    color, draw_err, vehicle_color, PlotError, PlotOptions, EVENTS_CSV, FONT, RUN_FIGURES, U_MEAN_S,
};

/// Stops shorter than this are drawn as they are (a hold of a step or two).
const MIN_STOP_S: f64 = 0.05;

/// The files [`plot_run_with`] writes for `format` (and the CSVs, with `csv`), in order:
/// the figures, then the CSVs.
pub fn run_outputs(format: Format, csv: bool) -> Vec<String> {
    let mut out: Vec<String> = RUN_FIGURES.iter().map(|f| format.name(f)).collect();
    if csv {
        out.extend(RUN_FIGURES.iter().map(|f| csv_name(f)));
        out.push(EVENTS_CSV.to_string());
    }
    out
}

fn csv_name(figure: &str) -> String {
    let stem = figure.strip_suffix(".png").unwrap_or(figure);
    format!("{stem}.csv")
}

/// The first and last sample times of the run.
pub(crate) fn whole(series: &RunSeries) -> [f64; 2] {
    let first = series.t.first().copied().unwrap_or(0.0);
    let last = series.t.last().copied().unwrap_or(1.0);
    if last > first {
        [first, last]
    } else {
        [first, first + series.dt.max(1e-3)]
    }
}

/// `window` clipped to the run (the whole run without one); `None` if it misses the run.
pub(crate) fn plot_window(series: &RunSeries, window: Option<[f64; 2]>) -> Option<[f64; 2]> {
    let [a, b] = whole(series);
    match window {
        None => Some([a, b]),
        Some([from, to]) => {
            let (lo, hi) = (from.max(a), to.min(b));
            (hi > lo).then_some([lo, hi])
        }
    }
}

/// The zoom window of Figs. 5-7: the disturbance window inside `within`, and its title;
/// `within` itself when they do not intersect, saying so.
pub(crate) fn zoom(series: &RunSeries, within: [f64; 2]) -> ([f64; 2], String) {
    let [a, b] = within;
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
            format!("{a:.1}-{b:.1} s (the disturbance window {z0:.1}-{z1:.1} s lies outside it)"),
        )
    }
}

/// Where a diverged run blew one curve up: the first sample in the second half of `window`
/// that is not finite or exceeds 3 times the largest magnitude of the first half (from there
/// on the curve is drawn off scale). `None` if there is none.
fn blow_up(t: &[f64], y: &[f64], window: [f64; 2]) -> Option<f64> {
    let mid = window[0] + 0.5 * (window[1] - window[0]);
    let typical = t
        .iter()
        .zip(y)
        .filter(|(t, y)| **t >= window[0] && **t <= mid && y.is_finite())
        .fold(0.0f64, |m, (_, y)| m.max(y.abs()));
    if typical <= 0.0 {
        return None;
    }
    t.iter()
        .zip(y)
        .find(|(t, y)| **t > mid && **t <= window[1] && (!y.is_finite() || y.abs() > 3.0 * typical))
        .map(|(t, _)| *t)
}

/// What a figure of the run needs: the series, the options, the window, the followers.
struct Ctx<'a> {
    s: &'a RunSeries,
    dir: &'a Path,
    format: Format,
    window: [f64; 2],
    vehicles: Vec<usize>,
}

impl<'a> Ctx<'a> {
    /// The off-scale intervals of follower `v` and what the legend says of them.
    fn off_of(&self, v: usize, t: &[f64], y: &[f64]) -> (Vec<[f64; 2]>, Option<String>) {
        let stops: Vec<[f64; 2]> = self
            .s
            .stopped
            .get(v)
            .map(|i| {
                i.iter()
                    .filter(|[a, b]| b - a >= MIN_STOP_S)
                    .copied()
                    .collect()
            })
            .unwrap_or_default();
        if let Some([from, _]) = stops.first() {
            return (stops.clone(), Some(format!("stopped {from:.1} s")));
        }
        if self.s.diverged() {
            if let Some(from) = blow_up(t, y, self.window) {
                return (
                    vec![[from, f64::INFINITY]],
                    Some(format!("diverging {from:.1} s")),
                );
            }
        }
        (Vec::new(), None)
    }

    /// One curve per follower drawn, of `data` (per follower), named `what_unit_vehicle_v`.
    fn vehicle_curves(&self, data: &'a [Vec<f64>], column: &str) -> Vec<Curve<'a>> {
        self.vehicles
            .iter()
            .filter_map(|&v| {
                let y = data.get(v - 1)?;
                let mut c = Curve::new(
                    format!("vehicle {v}"),
                    format!("{column}_vehicle_{v}"),
                    vehicle_color(v),
                    &self.s.t,
                    y,
                );
                (c.off, c.off_note) = self.off_of(v, &self.s.t, y);
                Some(c)
            })
            .collect()
    }

    fn name(&self, k: usize) -> String {
        self.format.name(RUN_FIGURES[k])
    }

    fn path(&self, k: usize) -> PathBuf {
        self.dir.join(self.name(k))
    }
}

/// Draws the figures of one run into `dir` (Figs. 4-10, see [`RUN_FIGURES`]) as PNG, the
/// whole run and every follower; returns their paths.
pub fn plot_run(series: &RunSeries, dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
    plot_run_with(series, dir, &PlotOptions::default())
}

/// Draws the figures of one run into `dir` as `options` say ([`run_outputs`] names the
/// files); returns the paths written, figures first. Followers the run does not have are
/// left out; a window that misses the run draws the whole run (the caller checks both).
pub fn plot_run_with(
    series: &RunSeries,
    dir: &Path,
    options: &PlotOptions,
) -> Result<Vec<PathBuf>, PlotError> {
    if series.t.is_empty() {
        return Err(PlotError::Empty(series.label.clone()));
    }
    let window = plot_window(series, options.window).unwrap_or_else(|| whole(series));
    let vehicles: Vec<usize> = match &options.vehicles {
        Some(v) => v
            .iter()
            .copied()
            .filter(|v| (1..=series.followers()).contains(v))
            .collect(),
        None => (1..=series.followers()).collect(),
    };
    let ctx = Ctx {
        s: series,
        dir,
        format: options.format,
        window,
        vehicles,
    };
    let mut figures = Vec::new();
    let mut tables: Vec<(String, String)> = Vec::new();
    let mut add = |k: usize, table: Table, figures: &mut Vec<PathBuf>| {
        figures.push(ctx.path(k));
        tables.push((csv_name(RUN_FIGURES[k]), table.text()));
    };

    let t = trajectories(
        &ctx.path(0),
        options.format,
        &[(series, &ctx.vehicles)],
        &format!("{}: trajectories and the leader's path", series.label),
        window,
    )?;
    add(0, t, &mut figures);
    let t = error_figure(&ctx, 1, &series.e_x, "e_x", "cm", "e_x_cm")?;
    add(1, t, &mut figures);
    let t = error_figure(&ctx, 2, &series.e_y, "e_y", "cm", "e_y_cm")?;
    add(2, t, &mut figures);
    let t = error_figure(&ctx, 3, &series.e_theta, "e_θ", "deg", "e_theta_deg")?;
    add(3, t, &mut figures);
    let t = velocity_figure(&ctx)?;
    add(4, t, &mut figures);
    let t = observer_figure(&ctx)?;
    add(5, t, &mut figures);
    let t = string_figure(&ctx)?;
    add(6, t, &mut figures);

    if options.csv {
        for (name, text) in &tables {
            let path = dir.join(name);
            csv::write(&path, text)?;
            figures.push(path);
        }
        let path = dir.join(EVENTS_CSV);
        csv::write(&path, &csv::events_text(&series.markers, window))?;
        figures.push(path);
    }
    Ok(figures)
}

/// Fig. 4: the paths on the plane of the vehicles of `runs` (and the leader's path of the
/// first), their samples inside `window`, to scale. Returns the CSV table of the first run.
pub(crate) fn trajectories(
    path: &Path,
    format: Format,
    runs: &[(&RunSeries, &[usize])],
    title: &str,
    window: [f64; 2],
) -> Result<Table, PlotError> {
    let figure_name = path.display().to_string();
    let inside = |s: &RunSeries, v: usize| -> Vec<(f64, f64)> {
        s.t.iter()
            .zip(s.x[v].iter().zip(&s.y[v]))
            .filter(|(t, (x, y))| {
                **t >= window[0] && **t <= window[1] && x.is_finite() && y.is_finite()
            })
            .map(|(_, (x, y))| (*x, *y))
            .collect()
    };
    // A diverged run's path is drawn up to where it blows up, so it does not set the scale.
    let until = |s: &RunSeries, v: usize| -> f64 {
        if !s.diverged() || v == 0 {
            return f64::INFINITY;
        }
        let e = |d: &[Vec<f64>]| blow_up(&s.t, &d[v - 1], window).unwrap_or(f64::INFINITY);
        e(&s.e_x).min(e(&s.e_y))
    };
    figure(path, format, |root| {
        let err = draw_err(&figure_name);
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for (s, vehicles) in runs {
            for &v in vehicles.iter().chain(std::iter::once(&0)) {
                let stop = until(s, v);
                for ((x, y), t) in s.x[v].iter().zip(&s.y[v]).zip(&s.t) {
                    if x.is_finite()
                        && y.is_finite()
                        && *t >= window[0]
                        && *t <= window[1].min(stop)
                    {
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
        let (xlo, xhi, ylo, yhi) = (xr.start, xr.end, yr.start, yr.end);
        let title = if window == whole(runs[0].0) {
            title.to_string()
        } else {
            format!("{title}, {:.1}-{:.1} s", window[0], window[1])
        };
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
        // inside the axes only
        let clip = |pts: Vec<(f64, f64)>| -> Vec<Vec<(f64, f64)>> {
            let mut out = Vec::new();
            let mut cur = Vec::new();
            for (x, y) in pts {
                if x >= xlo && x <= xhi && y >= ylo && y <= yhi {
                    cur.push((x, y));
                } else if !cur.is_empty() {
                    out.push(std::mem::take(&mut cur));
                }
            }
            if !cur.is_empty() {
                out.push(cur);
            }
            out
        };
        let leader = runs[0].0;
        let path_style = RGBColor(60, 60, 60).mix(0.35).stroke_width(10);
        for (i, part) in clip(inside(leader, 0)).into_iter().enumerate() {
            let s = chart
                .draw_series(LineSeries::new(part, path_style))
                .map_err(|e| err(e.to_string()))?;
            if i == 0 {
                s.label("leader's path (vehicle 0)").legend(|(x, y)| {
                    PathElement::new(
                        vec![(x, y), (x + 24, y)],
                        RGBColor(60, 60, 60).mix(0.35).stroke_width(8),
                    )
                });
            }
        }
        let mut k = 0;
        for (s, vehicles) in runs {
            for &v in vehicles.iter() {
                let c = if runs.len() > 1 {
                    color(k)
                } else {
                    vehicle_color(v)
                };
                k += 1;
                let label = if runs.len() > 1 {
                    format!("{}: vehicle {v}", s.label)
                } else {
                    format!("vehicle {v}")
                };
                let stop = until(s, v);
                let label = if stop.is_finite() {
                    format!("{label} (faint from {stop:.1} s: diverging)")
                } else {
                    label
                };
                let (before, after): (Vec<_>, Vec<_>) =
                    s.t.iter()
                        .zip(s.x[v].iter().zip(&s.y[v]))
                        .filter(|(t, (x, y))| {
                            **t >= window[0] && **t <= window[1] && x.is_finite() && y.is_finite()
                        })
                        .partition(|(t, _)| **t < stop);
                let pts = |p: Vec<(&f64, (&f64, &f64))>| -> Vec<(f64, f64)> {
                    p.into_iter().map(|(_, (x, y))| (*x, *y)).collect()
                };
                for part in clip(pts(after)) {
                    chart
                        .draw_series(LineSeries::new(part, c.mix(0.25).stroke_width(1)))
                        .map_err(|e| err(e.to_string()))?;
                }
                for (i, part) in clip(pts(before)).into_iter().enumerate() {
                    let series = chart
                        .draw_series(LineSeries::new(part, c.stroke_width(2)))
                        .map_err(|e| err(e.to_string()))?;
                    if i == 0 {
                        series.label(label.clone()).legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 24, y)], c.stroke_width(3))
                        });
                    }
                }
            }
        }
        let entries = runs.iter().map(|r| r.1.len()).sum::<usize>() + 1;
        let font = ((f64::from(h) * 0.6 / (entries as f64 * 1.45)) as u32).clamp(9, 17);
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .label_font((FONT, font))
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(|e| err(e.to_string()))?;
        Ok(())
    })?;
    let (s, vehicles) = runs[0];
    let mut columns: Vec<(String, &[f64])> = Vec::new();
    for &v in std::iter::once(&0).chain(vehicles.iter()) {
        columns.push((format!("x_m_vehicle_{v}"), &s.x[v]));
        columns.push((format!("y_m_vehicle_{v}"), &s.y[v]));
    }
    Ok(Table::of_time(&s.t, window, &columns))
}

/// Figs. 5-7: one error per follower drawn over the window, and zoomed on the disturbance
/// window inside it.
fn error_figure(
    ctx: &Ctx<'_>,
    k: usize,
    data: &[Vec<f64>],
    what: &str,
    unit: &str,
    column: &str,
) -> Result<Table, PlotError> {
    let s = ctx.s;
    let path = ctx.path(k);
    let name = path.display().to_string();
    let curves = ctx.vehicle_curves(data, column);
    figure(&path, ctx.format, |root| {
        let panels = root.split_evenly((2, 1));
        let desc = format!("{what} [{unit}]");
        time_panel(
            &panels[0],
            &name,
            &format!(
                "{}: {what} of {}, {:.1}-{:.1} s",
                s.label,
                followers_title(&ctx.vehicles, s.followers()),
                ctx.window[0],
                ctx.window[1]
            ),
            &desc,
            ctx.window,
            &curves,
            &s.markers,
        )?;
        let (window, title) = zoom(s, ctx.window);
        time_panel(
            &panels[1], &name, &title, &desc, window, &curves, &s.markers,
        )
    })?;
    Ok(Table::of_time(&s.t, ctx.window, &columns_of(&[&curves])))
}

/// "every follower", or "followers 1, 3".
fn followers_title(vehicles: &[usize], n: usize) -> String {
    if vehicles.len() == n {
        return "every follower".into();
    }
    let list: Vec<String> = vehicles.iter().map(usize::to_string).collect();
    match vehicles.len() {
        1 => format!("follower {}", list[0]),
        _ => format!("followers {}", list.join(", ")),
    }
}

/// The moving mean of `y` over `k` samples centred on each (of its finite values; NaN where
/// there is none).
pub(crate) fn moving_mean(y: &[f64], k: usize) -> Vec<f64> {
    let k = k.clamp(1, y.len().max(1));
    let (before, after) = ((k - 1) / 2, k / 2);
    let mut sum = vec![0.0; y.len() + 1];
    let mut count = vec![0usize; y.len() + 1];
    for (i, v) in y.iter().enumerate() {
        let finite = v.is_finite();
        sum[i + 1] = sum[i] + if finite { *v } else { 0.0 };
        count[i + 1] = count[i] + usize::from(finite);
    }
    (0..y.len())
        .map(|i| {
            if !y[i].is_finite() {
                return f64::NAN;
            }
            let (a, b) = (i.saturating_sub(before), (i + after + 1).min(y.len()));
            let n = count[b] - count[a];
            if n == 0 {
                f64::NAN
            } else {
                (sum[b] - sum[a]) / n as f64
            }
        })
        .collect()
}

/// The time between samples [s].
fn sample_period(series: &RunSeries) -> f64 {
    match series.t.as_slice() {
        [a, b, ..] if b > a => b - a,
        _ => series.dt.max(1e-6),
    }
}

/// Fig. 8: velocity error, the control input u (its moving mean over [`U_MEAN_S`], the raw
/// range as a faint band) and the angular velocity input.
fn velocity_figure(ctx: &Ctx<'_>) -> Result<Table, PlotError> {
    let s = ctx.s;
    let path = ctx.path(4);
    let name = path.display().to_string();
    let k = (U_MEAN_S / sample_period(s)).round().max(1.0) as usize;
    let means: Vec<Vec<f64>> = s.u.iter().map(|u| moving_mean(u, k)).collect();
    let ms = (U_MEAN_S * 1000.0).round();
    let e_v = ctx.vehicle_curves(&s.e_v, "e_v_m_s");
    let mut u = ctx.vehicle_curves(&means, &format!("u_mean_{ms}ms_m_s2"));
    // the curves are in the order of the followers drawn
    for (c, &v) in u.iter_mut().zip(&ctx.vehicles) {
        c.band = Some((&s.u[v - 1], format!("u_m_s2_vehicle_{v}")));
    }
    let omega = ctx.vehicle_curves(&s.omega, "omega_rad_s");
    figure(&path, ctx.format, |root| {
        let panels = root.split_evenly((3, 1));
        let w = ctx.window;
        time_panel(
            &panels[0],
            &name,
            &format!("{}: longitudinal velocity error e_v = v_pse - v", s.label),
            "e_v [m/s]",
            w,
            &e_v,
            &s.markers,
        )?;
        time_panel(
            &panels[1],
            &name,
            &format!(
                "control input u (applied): moving mean over {ms} ms; faint: the raw range (off scale where it leaves the axis)"
            ),
            "u [m/s²]",
            w,
            &u,
            &s.markers,
        )?;
        time_panel(
            &panels[2],
            &name,
            "angular velocity input ω (applied)",
            "ω [rad/s]",
            w,
            &omega,
            &s.markers,
        )
    })?;
    Ok(Table::of_time(
        &s.t,
        ctx.window,
        &columns_of(&[&e_v, &u, &omega]),
    ))
}

/// Fig. 10: the estimation errors of the observer and its adaptive gains, means over the
/// followers of the run.
fn observer_figure(ctx: &Ctx<'_>) -> Result<Table, PlotError> {
    let s = ctx.s;
    let path = ctx.path(5);
    let name = path.display().to_string();
    let w = ctx.window;
    // against the true Delta of (10)-(12), or (older recordings) the residual of (14)
    let against = if s.estimation_true {
        "true Δ"
    } else {
        "Δ = residual of (14)"
    };
    let titles = [
        (
            format!("estimation error of Δ_x (Fig. 10a), {against}"),
            "|Δx - Δx est.| [cm/s]",
            "est_error_x_cm_s_mean",
        ),
        (
            format!("estimation error of Δ_y (Fig. 10b), {against}"),
            "|Δy - Δy est.| [cm/s]",
            "est_error_y_cm_s_mean",
        ),
        (
            format!("estimation error of Δ_θ (Fig. 10c), {against}"),
            "|Δθ - Δθ est.| [deg/s]",
            "est_error_theta_deg_s_mean",
        ),
    ];
    let off = |y: &[f64]| -> (Vec<[f64; 2]>, Option<String>) {
        match s.diverged().then(|| blow_up(&s.t, y, w)).flatten() {
            Some(from) => (
                vec![[from, f64::INFINITY]],
                Some(format!("diverging {from:.1} s")),
            ),
            None => (Vec::new(), None),
        }
    };
    let est: Vec<Vec<Curve<'_>>> = titles
        .iter()
        .enumerate()
        .map(|(p, (_, _, column))| {
            let mut c = Curve::new(
                "mean over the followers".into(),
                column.to_string(),
                color(p),
                &s.t,
                &s.estimation[p],
            );
            (c.off, c.off_note) = off(&s.estimation[p]);
            vec![c]
        })
        .collect();
    let gains: Vec<Curve<'_>> = ["x", "y", "theta"]
        .iter()
        .zip(["x", "y", "θ"])
        .enumerate()
        .map(|(p, (col, c))| {
            let mut curve = Curve::new(
                format!("γ̂_{c} (mean)"),
                format!("gamma_hat_{col}_mean"),
                color(p),
                &s.t,
                &s.gamma_hat[p],
            );
            (curve.off, curve.off_note) = off(&s.gamma_hat[p]);
            curve
        })
        .collect();
    figure(&path, ctx.format, |root| {
        let panels = root.split_evenly((2, 2));
        for (p, (title, desc, _)) in titles.iter().enumerate() {
            time_panel(
                &panels[p],
                &name,
                &format!("{}: {title}", s.label),
                desc,
                w,
                &est[p],
                &s.markers,
            )?;
        }
        time_panel(
            &panels[3],
            &name,
            "adaptive gains, mean over the followers (Fig. 10d)",
            "gain [-]",
            w,
            &gains,
            &s.markers,
        )
    })?;
    Ok(Table::of_time(
        &s.t,
        w,
        &columns_of(&[&est[0], &est[1], &est[2], &gains]),
    ))
}

/// Per follower (index i - 1), the peak |e_x|, |e_y| [cm] and |e_theta| [deg] of (3) over the
/// run's samples (the finite ones).
pub fn string_peaks(series: &RunSeries) -> [Vec<f64>; 3] {
    string_peaks_in(series, [f64::NEG_INFINITY, f64::INFINITY])
}

/// [`string_peaks`] over the samples at times inside `window` (`[from, to]` [s]): the
/// string-stability picture over the disturbance window, peaks against the vehicle index.
pub fn string_peaks_in(series: &RunSeries, window: [f64; 2]) -> [Vec<f64>; 3] {
    let peak = |d: &[Vec<f64>]| -> Vec<f64> {
        d.iter()
            .map(|v| {
                series
                    .t
                    .iter()
                    .zip(v)
                    .filter(|(t, x)| **t >= window[0] && **t <= window[1] && x.is_finite())
                    .fold(0.0f64, |m, (_, x)| m.max(x.abs()))
            })
            .collect()
    };
    [peak(&series.e_x), peak(&series.e_y), peak(&series.e_theta)]
}

/// The window of the string-stability figure: the disturbance window inside `within`, or
/// `within` when they do not intersect; and its words for the title.
fn string_window(series: &RunSeries, within: [f64; 2]) -> ([f64; 2], String) {
    let [a, b] = within;
    let [z0, z1] = series.disturbance_window;
    let (lo, hi) = (z0.max(a), z1.min(b));
    if hi > lo {
        (
            [lo, hi],
            format!("over the disturbance window {lo:.1}-{hi:.1} s"),
        )
    } else {
        (
            [a, b],
            format!(
                "over {a:.1}-{b:.1} s (the disturbance window {z0:.1}-{z1:.1} s lies outside it)"
            ),
        )
    }
}

/// `string_stability`: the peaks of the followers drawn over the disturbance window (inside
/// the plot window), one panel per error against the follower's index. A follower stopped
/// inside the window: its peak before it stopped, a hollow marker.
fn string_figure(ctx: &Ctx<'_>) -> Result<Table, PlotError> {
    let s = ctx.s;
    let path = ctx.path(6);
    let name = path.display().to_string();
    let (window, words) = string_window(s, ctx.window);
    // a stopped vehicle: its peaks up to the stop
    let stop_of = |v: usize| -> Option<f64> {
        s.stopped
            .get(v)?
            .iter()
            .find(|[a, b]| b - a >= MIN_STOP_S && *a < window[1] && *b > window[0])
            .map(|[a, _]| *a)
    };
    let rows: Vec<(usize, [f64; 3], Option<f64>)> = ctx
        .vehicles
        .iter()
        .map(|&v| {
            let stop = stop_of(v);
            if stop.is_some_and(|t| t <= window[0]) {
                // stopped before the window: no peak of its own
                return (v, [f64::NAN; 3], stop);
            }
            let w = [window[0], stop.map_or(window[1], |t| t.min(window[1]))];
            let p = string_peaks_in(s, w);
            (v, [p[0][v - 1], p[1][v - 1], p[2][v - 1]], stop)
        })
        .collect();
    let before: Vec<String> = rows
        .iter()
        .filter(|(_, p, stop)| stop.is_some() && p[0].is_nan())
        .map(|(v, _, _)| v.to_string())
        .collect();
    let words = if before.is_empty() {
        words
    } else {
        format!(
            "{words}; stopped before it (no peak): vehicle {}",
            before.join(", ")
        )
    };
    let n = s.followers().max(1) as f64;
    let what = [
        ("peak |e_x| [cm]", "|e_x|"),
        ("peak |e_y| [cm]", "|e_y|"),
        ("peak |e_θ| [deg]", "|e_θ|"),
    ];
    figure(&path, ctx.format, |root| {
        let err = draw_err(&name);
        let (top, rest) = root.split_vertically(48);
        top.draw(&Text::new(
            match s.markers.iter().find(|m| m.diverged) {
                Some(m) => format!(
                    "{}: peak errors along the string, {words}; the run diverged at {:.1} s",
                    s.label, m.t
                ),
                None => format!("{}: peak errors along the string, {words}", s.label),
            },
            (16, 12),
            (FONT, 26).into_font(),
        ))
        .map_err(|e| err(e.to_string()))?;
        let panels = rest.split_evenly((3, 1));
        for (p, (desc, short)) in what.iter().enumerate() {
            let points: Vec<(f64, f64, bool)> = rows
                .iter()
                .map(|(v, peaks, stop)| (*v as f64, peaks[p], stop.is_some()))
                .collect();
            let hi = points
                .iter()
                .filter(|q| q.1.is_finite())
                .fold(0.0f64, |m, q| m.max(q.1));
            let hi = if hi > 0.0 { hi * 1.12 } else { 1.0 };
            string_panel(&panels[p], &name, desc, short, n, hi, &points, p)?;
        }
        Ok(())
    })?;
    let header = [
        "vehicle",
        "peak_abs_e_x_cm",
        "peak_abs_e_y_cm",
        "peak_abs_e_theta_deg",
        "from_s",
        "to_s",
        "stopped_from_s",
    ];
    Ok(Table {
        header: header.iter().map(|h| h.to_string()).collect(),
        rows: rows
            .iter()
            .map(|(v, p, stop)| {
                vec![
                    *v as f64,
                    p[0],
                    p[1],
                    p[2],
                    if p[0].is_nan() { f64::NAN } else { window[0] },
                    if p[0].is_nan() {
                        f64::NAN
                    } else {
                        stop.map_or(window[1], |t| t.min(window[1]))
                    },
                    stop.unwrap_or(f64::NAN),
                ]
            })
            .collect(),
    })
}

/// One panel of `string_stability`: a peak against the follower index, from 0.
#[allow(clippy::too_many_arguments)]
fn string_panel(
    area: &Area<'_>,
    name: &str,
    desc: &str,
    short: &str,
    n: f64,
    hi: f64,
    points: &[(f64, f64, bool)],
    p: usize,
) -> Result<(), PlotError> {
    let err = draw_err(name);
    let ticks = (n as usize).min(25);
    let c = color(p);
    // the line breaks at a follower without a peak (stopped before the window)
    let lines: Vec<Vec<(f64, f64)>> = points
        .split(|q| !q.1.is_finite())
        .filter(|l| !l.is_empty())
        .map(|l| l.iter().map(|q| (q.0, q.1)).collect())
        .collect();
    let points: Vec<(f64, f64, bool)> =
        points.iter().copied().filter(|q| q.1.is_finite()).collect();
    let stopped: Vec<(f64, f64)> = points.iter().filter(|q| q.2).map(|q| (q.0, q.1)).collect();
    // peaks spanning more than two decades (a diverged run): a log axis, so every follower
    // shows
    let lo = points
        .iter()
        .map(|q| q.1)
        .filter(|y| *y > 0.0)
        .fold(f64::INFINITY, f64::min);
    let log = lo.is_finite() && hi / lo > 100.0;
    macro_rules! draw {
        ($chart:ident, $desc:expr) => {{
            $chart
                .configure_mesh()
                .x_desc("follower i")
                .y_desc($desc)
                .x_labels(ticks)
                .x_label_formatter(&|x| format!("{x:.0}"))
                .label_style((FONT, 17))
                .axis_desc_style((FONT, 18))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .map_err(|e| err(e.to_string()))?;
            for line in &lines {
                $chart
                    .draw_series(LineSeries::new(line.clone(), c.stroke_width(2)))
                    .map_err(|e| err(e.to_string()))?;
            }
            $chart
                .draw_series(
                    points
                        .iter()
                        .filter(|q| !q.2)
                        .map(|&(x, y, _)| Circle::new((x, y), 5, c.filled())),
                )
                .map_err(|e| err(e.to_string()))?;
            if !stopped.is_empty() {
                $chart
                    .draw_series(
                        stopped
                            .iter()
                            .map(|&(x, y)| Circle::new((x, y), 6, c.stroke_width(2))),
                    )
                    .map_err(|e| err(e.to_string()))?
                    .label(format!(
                        "hollow: stopped in the window, its peak {short} before it stopped (none: stopped before it)"
                    ))
                    .legend(move |(x, y)| Circle::new((x + 12, y), 6, c.stroke_width(2)));
                $chart
                    .configure_series_labels()
                    .background_style(WHITE.mix(0.85))
                    .border_style(RGBColor(160, 160, 160))
                    .label_font((FONT, 16))
                    .position(SeriesLabelPosition::UpperRight)
                    .draw()
                    .map_err(|e| err(e.to_string()))?;
            }
        }};
    }
    let builder = || {
        let mut b = ChartBuilder::on(area);
        b.margin(10).x_label_area_size(44).y_label_area_size(96);
        b
    };
    if log {
        let mut chart = builder()
            .build_cartesian_2d(0.5..n + 0.5, (lo / 1.5..hi * 1.5).log_scale())
            .map_err(|e| err(e.to_string()))?;
        draw!(chart, format!("{desc}, log"));
    } else {
        let mut chart = builder()
            .build_cartesian_2d(0.5..n + 0.5, 0.0..hi)
            .map_err(|e| err(e.to_string()))?;
        draw!(chart, desc.to_string());
    }
    Ok(())
}
