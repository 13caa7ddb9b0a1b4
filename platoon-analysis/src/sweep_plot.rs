//! The plots of a parameter sweep: each metric against the first varied key, one curve per
//! controller (and per value of the other varied keys), the mean over the seeds with a bar of
//! +- one standard deviation; diverged runs are left out of the means and get two plots of
//! their own: the fraction of the seeds that diverged, and when they diverged (the mean
//! simulated time over the seeds that did; a point where every seed held is left out). With
//! `--vary platoon.followers=...` the second is the divergence time against platoon length, one
//! curve per method. Without a varied key the x axis is the seed. PNG, drawn with plotters and
//! the bundled DejaVu Sans font.

use crate::sweep_table::{Group, Sweep, PLOTTED_METRICS, SWEEP_METRICS};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

/// Size of every plot [px].
const WIDTH: u32 = 960;
const HEIGHT: u32 = 600;
/// A metric spanning more than this ratio (all values > 0) gets a logarithmic axis.
const LOG_AXIS_RATIO: f64 = 30.0;

/// One curve: (x, mean, standard deviation) per point, in x order.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    pub label: String,
    pub points: Vec<(f64, f64, f64)>,
}

/// The x axis of a sweep's plots: its name, and the labels of a key whose values are not all
/// numbers (plotted at 0, 1, 2, ...).
#[derive(Debug, Clone, PartialEq)]
pub struct XAxis {
    pub label: String,
    pub categories: Option<Vec<String>>,
}

fn x_axis(sweep: &Sweep) -> XAxis {
    let Some(key) = sweep.keys.first() else {
        return XAxis {
            label: "seed".into(),
            categories: None,
        };
    };
    let mut values: Vec<String> = Vec::new();
    for r in &sweep.rows {
        if !values.contains(&r.params[0]) {
            values.push(r.params[0].clone());
        }
    }
    let numeric = values.iter().all(|v| v.trim().parse::<f64>().is_ok());
    XAxis {
        label: key.clone(),
        categories: (!numeric).then_some(values),
    }
}

fn x_of(axis: &XAxis, value: &str) -> f64 {
    match &axis.categories {
        Some(c) => c.iter().position(|v| v == value).unwrap_or(0) as f64,
        None => value.trim().parse().unwrap_or(f64::NAN),
    }
}

/// The label of a group's curve: the controller and the other varied keys' values.
fn curve_label(sweep: &Sweep, g: &Group) -> String {
    let mut s = g.controller.clone();
    for (k, v) in sweep.keys.iter().zip(&g.params).skip(1) {
        s.push_str(&format!(", {k}={v}"));
    }
    s
}

/// What a sweep plot's curves show per point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// Metric `m` (an index into [`SWEEP_METRICS`]) over the runs that did not diverge.
    Metric(usize),
    /// The fraction of the runs that diverged.
    DivergedFraction,
    /// The simulated time at which the runs that diverged did [s] (NaN where none did).
    DivergedAt,
}

/// The mean and the sample standard deviation of `values` (NaN, 0 for none; 0 spread for one).
fn mean_std(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    if values.is_empty() {
        return (f64::NAN, 0.0);
    }
    let mean = values.iter().sum::<f64>() / n;
    if values.len() < 2 {
        return (mean, 0.0);
    }
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, var.sqrt())
}

/// The curves of `q` against the first varied key.
pub fn curves(sweep: &Sweep, q: Quantity) -> (XAxis, Vec<Curve>) {
    let axis = x_axis(sweep);
    let mut out: Vec<Curve> = Vec::new();
    let mut push =
        |label: String, point: (f64, f64, f64)| match out.iter_mut().find(|c| c.label == label) {
            Some(c) => c.points.push(point),
            None => out.push(Curve {
                label,
                points: vec![point],
            }),
        };
    if sweep.keys.is_empty() {
        for r in &sweep.rows {
            let y = match q {
                Quantity::Metric(m) if !r.diverged => r.metrics[m],
                Quantity::Metric(_) => f64::NAN,
                Quantity::DivergedFraction => f64::from(u8::from(r.diverged)),
                Quantity::DivergedAt => r.diverged_at_s.unwrap_or(f64::NAN),
            };
            push(r.controller.clone(), (r.seed as f64, y, 0.0));
        }
    } else {
        for g in sweep.groups() {
            let x = x_of(&axis, &g.params[0]);
            let (y, sd) = match q {
                Quantity::Metric(m) => (g.stats[m].mean, g.stats[m].std),
                Quantity::DivergedFraction => (g.diverged as f64 / g.runs.max(1) as f64, 0.0),
                Quantity::DivergedAt => {
                    let times: Vec<f64> = sweep
                        .rows
                        .iter()
                        .filter(|r| r.params == g.params && r.controller == g.controller)
                        .filter_map(|r| r.diverged_at_s)
                        .collect();
                    mean_std(&times)
                }
            };
            push(curve_label(sweep, &g), (x, y, sd));
        }
    }
    for c in &mut out {
        c.points.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    (axis, out)
}

/// Why a sweep plot could not be made: the drawing failed (plotters' message), or the PNG
/// encoding.
#[derive(Debug, thiserror::Error)]
pub enum SweepPlotError {
    #[error("{0}")]
    Draw(String),
    #[error(transparent)]
    Png(#[from] png::EncodingError),
}

fn draw_err<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> SweepPlotError {
    SweepPlotError::Draw(e.to_string())
}

/// The axes of a line plot: the x and y ranges, padded, and whether y is logarithmic (then the
/// y range is of log10 values, and `low` the smallest mean).
struct Axes {
    x: (f64, f64),
    y: (f64, f64),
    log: bool,
    low: f64,
}

impl Axes {
    /// The axes that show every finite point of `curves` and its error bar.
    fn of(curves: &[Curve]) -> Axes {
        let all: Vec<(f64, f64, f64)> = curves
            .iter()
            .flat_map(|c| c.points.iter().filter(finite).copied())
            .collect();
        let (mut x0, mut x1) = all
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p.0), b.max(p.0))
            });
        let (ymin, ymax) = all
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p.1 - p.2.max(0.0)), b.max(p.1 + p.2.max(0.0)))
            });
        let low = all.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
        let log = low > 0.0 && ymax / low > LOG_AXIS_RATIO;
        let axes = Axes {
            x: (0.0, 0.0),
            y: (0.0, 0.0),
            log,
            low,
        };
        let (mut y0, mut y1) = if all.is_empty() {
            (0.0, 1.0)
        } else {
            (
                axes.tr(ymin.max(if log { low * 0.5 } else { ymin })),
                axes.tr(ymax),
            )
        };
        if !(x0.is_finite() && x1.is_finite()) {
            (x0, x1) = (0.0, 1.0);
        }
        if x1 - x0 <= 0.0 {
            (x0, x1) = (x0 - 0.5, x1 + 0.5);
        } else {
            let pad = 0.03 * (x1 - x0);
            (x0, x1) = (x0 - pad, x1 + pad);
        }
        if y1 - y0 <= 0.0 {
            (y0, y1) = (y0 - 0.5, y1 + 0.5);
        } else {
            let pad = 0.06 * (y1 - y0);
            (y0, y1) = (
                if log || y0 < 0.0 {
                    y0 - pad
                } else {
                    (y0 - pad).max(0.0)
                },
                y1 + pad,
            );
        }
        Axes {
            x: (x0, x1),
            y: (y0, y1),
            ..axes
        }
    }

    /// A value on the y axis (its log10 on a logarithmic one).
    fn tr(&self, y: f64) -> f64 {
        if self.log {
            y.max(self.low * 0.5).log10()
        } else {
            y
        }
    }

    /// The label of a y tick at `y` (on the axis' scale).
    fn y_label(&self, y: f64) -> String {
        let v = if self.log { 10f64.powf(y) } else { y };
        let a = v.abs();
        if a != 0.0 && !(1e-3..1e5).contains(&a) {
            format!("{v:.1e}")
        } else if self.log {
            // three significant digits: 31.6, 3.16, 0.316
            let decimals = (2 - a.log10().floor() as i32).max(0) as usize;
            format!("{v:.decimals$}")
        } else {
            format!("{}", (v * 1e4).round() / 1e4)
        }
    }
}

/// A point that can be drawn.
fn finite(p: &&(f64, f64, f64)) -> bool {
    p.0.is_finite() && p.1.is_finite()
}

/// The label of an x tick at `x`: the category there, if the axis has categories.
fn x_label(axis: &XAxis, x: f64) -> String {
    match &axis.categories {
        Some(c) => {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < c.len() {
                c[i as usize].clone()
            } else {
                String::new()
            }
        }
        None => format!("{}", (x * 1e9).round() / 1e9),
    }
}

type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Curve `i`: its line (broken at NaN points), its points, its error bars, its legend entry.
fn draw_curve(
    chart: &mut Chart<'_, '_>,
    axes: &Axes,
    i: usize,
    c: &Curve,
) -> Result<(), SweepPlotError> {
    let color = Palette99::pick(i).to_rgba();
    // segments between consecutive finite points only: a NaN breaks the line
    let mut runs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    for p in &c.points {
        if p.0.is_finite() && p.1.is_finite() {
            runs.last_mut()
                .expect("non-empty")
                .push((p.0, axes.tr(p.1)));
        } else if !runs.last().expect("non-empty").is_empty() {
            runs.push(Vec::new());
        }
    }
    let mut first = true;
    for run in runs.into_iter().filter(|r| !r.is_empty()) {
        let series = chart
            .draw_series(LineSeries::new(run.clone(), color.stroke_width(2)))
            .map_err(draw_err)?;
        if first {
            series.label(c.label.as_str()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(3))
            });
            first = false;
        }
        chart
            .draw_series(run.iter().map(|&p| Circle::new(p, 3, color.filled())))
            .map_err(draw_err)?;
    }
    chart
        .draw_series(
            c.points
                .iter()
                .filter(finite)
                .filter(|p| p.2 > 0.0)
                .map(|p| {
                    PathElement::new(
                        vec![(p.0, axes.tr(p.1 - p.2)), (p.0, axes.tr(p.1 + p.2))],
                        color,
                    )
                }),
        )
        .map_err(draw_err)?;
    Ok(())
}

/// A line plot of `curves` as PNG bytes. NaN points are left out (a gap in the line).
pub fn line_plot_png(
    title: &str,
    axis: &XAxis,
    y_label: &str,
    curves: &[Curve],
) -> Result<Vec<u8>, SweepPlotError> {
    crate::plots::fonts();
    let axes = Axes::of(curves);
    let mut buf = vec![0u8; (WIDTH * HEIGHT * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (WIDTH, HEIGHT)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(14)
            .x_label_area_size(48)
            .y_label_area_size(72)
            .build_cartesian_2d(axes.x.0..axes.x.1, axes.y.0..axes.y.1)
            .map_err(draw_err)?;
        let x_format = |x: &f64| x_label(axis, *x);
        let y_format = |y: &f64| axes.y_label(*y);
        chart
            .configure_mesh()
            .x_desc(axis.label.as_str())
            .y_desc(if axes.log {
                format!("{y_label} (log scale)")
            } else {
                y_label.to_string()
            })
            .x_labels(match &axis.categories {
                Some(c) => c.len().max(2),
                None => 10,
            })
            .x_label_formatter(&x_format)
            .y_label_formatter(&y_format)
            .label_style(("sans-serif", 15))
            .draw()
            .map_err(draw_err)?;
        for (i, c) in curves.iter().enumerate() {
            draw_curve(&mut chart, &axes, i, c)?;
        }
        if !curves.is_empty() {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperLeft)
                .label_font(("sans-serif", 15))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .draw()
                .map_err(draw_err)?;
        }
        root.present().map_err(draw_err)?;
    }
    Ok(crate::plots::encode_png(&buf, WIDTH, HEIGHT)?)
}

/// The file names of a sweep's plots, in the order [`sweep_plots`] makes them.
pub fn plot_files() -> Vec<String> {
    SWEEP_METRICS[..PLOTTED_METRICS]
        .iter()
        .map(|m| format!("{}.png", m.key))
        .chain(["diverged.png".to_string(), "diverged_at.png".to_string()])
        .collect()
}

/// Every plot of a sweep: `(file name, PNG bytes)`, one per plotted metric, one of the
/// fraction of diverged runs and one of when they diverged.
pub fn sweep_plots(sweep: &Sweep) -> Result<Vec<(String, Vec<u8>)>, SweepPlotError> {
    let mut out = Vec::new();
    for (m, metric) in SWEEP_METRICS[..PLOTTED_METRICS].iter().enumerate() {
        let (axis, c) = curves(sweep, Quantity::Metric(m));
        let title = format!("{}: {}", sweep.scenario, metric.label);
        out.push((
            format!("{}.png", metric.key),
            line_plot_png(&title, &axis, metric.label, &c)?,
        ));
    }
    let (axis, c) = curves(sweep, Quantity::DivergedFraction);
    let title = format!("{}: runs that diverged", sweep.scenario);
    out.push((
        "diverged.png".into(),
        line_plot_png(&title, &axis, "fraction of the seeds diverged", &c)?,
    ));
    let (axis, c) = curves(sweep, Quantity::DivergedAt);
    let title = format!(
        "{}: when the runs diverged (a point where all held is left out)",
        sweep.scenario
    );
    out.push((
        "diverged_at.png".into(),
        line_plot_png(&title, &axis, "diverged at [s] (simulated)", &c)?,
    ));
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sweep_table::SweepRow;

    fn sweep(keys: &[&str], values: &[&str]) -> Sweep {
        let mut rows = Vec::new();
        for (i, v) in values.iter().enumerate() {
            for (j, c) in ["proposed", "c2"].iter().enumerate() {
                for seed in 1..=2u64 {
                    let e = (i + 1) as f64 * (j + 1) as f64 + seed as f64 * 0.1;
                    rows.push(SweepRow {
                        run: rows.len(),
                        controller: c.to_string(),
                        seed,
                        params: keys.iter().map(|_| v.to_string()).collect(),
                        diverged: i == 2 && j == 1,
                        diverged_at_s: (i == 2 && j == 1).then_some(seed as f64 + 3.0),
                        unscheduled: 0,
                        metrics: vec![e; SWEEP_METRICS.len()],
                        wall_s: 0.0,
                    });
                }
            }
        }
        Sweep {
            scenario: "test".into(),
            keys: keys.iter().map(|k| k.to_string()).collect(),
            controllers: vec!["proposed".into(), "c2".into()],
            seeds: vec![1, 2],
            faults: vec![],
            grid: None,
            part: None,
            rows,
        }
    }

    #[test]
    fn one_curve_per_controller_of_the_seed_means_against_the_varied_key() {
        let s = sweep(&["time.dt"], &["0.001", "0.002", "0.005"]);
        let (axis, c) = curves(&s, Quantity::Metric(0));
        assert_eq!(axis.label, "time.dt");
        assert_eq!(axis.categories, None);
        assert_eq!(c.len(), 2);
        assert_eq!(c[0].label, "proposed");
        assert_eq!(c[0].points.len(), 3);
        // mean of 1.1 and 1.2; sample std of the two
        let (x, y, sd) = c[0].points[0];
        assert_eq!(x, 0.001);
        // the mean and spread of two numbers: a few roundings of values of order 1
        assert!((y - 1.15).abs() < 1e-12 && (sd - 0.05f64.hypot(0.05)).abs() < 1e-12);
        // c2 diverged on both seeds at the last point: no mean there
        assert!(c[1].points[2].1.is_nan());
        let (_, d) = curves(&s, Quantity::DivergedFraction);
        assert_eq!(d[1].points[2].1, 1.0);
        assert_eq!(d[0].points[2].1, 0.0);
        // c2 diverged at 4 s (seed 1) and 5 s (seed 2) at the last point; nothing else did
        let (_, t) = curves(&s, Quantity::DivergedAt);
        let (x, y, sd) = t[1].points[2];
        assert_eq!((x, y), (0.005, 4.5));
        assert!((sd - 0.5f64.sqrt()).abs() < 1e-12, "{sd}");
        assert!(t[0].points.iter().all(|p| p.1.is_nan()));
        assert!(t[1].points[..2].iter().all(|p| p.1.is_nan()));
    }

    #[test]
    fn values_that_are_not_numbers_are_categories_and_no_key_means_the_seed_axis() {
        let s = sweep(
            &["controller.observer.discretisation"],
            &["implicit", "explicit"],
        );
        let (axis, c) = curves(&s, Quantity::Metric(1));
        assert_eq!(
            axis.categories,
            Some(vec!["implicit".to_string(), "explicit".to_string()])
        );
        assert_eq!(c[0].points[1].0, 1.0);
        let s = sweep(&[], &["x"]);
        let (axis, c) = curves(&s, Quantity::Metric(0));
        assert_eq!(axis.label, "seed");
        assert_eq!(
            c[0].points.iter().map(|p| p.0).collect::<Vec<_>>(),
            [1.0, 2.0]
        );
    }

    #[test]
    fn every_plot_is_a_png_of_the_set_size() {
        let s = sweep(&["v2v.delay"], &["0", "0.01", "0.02"]);
        let plots = sweep_plots(&s).unwrap();
        assert_eq!(
            plots.iter().map(|p| p.0.clone()).collect::<Vec<_>>(),
            plot_files()
        );
        for (name, png) in &plots {
            assert!(png.starts_with(b"\x89PNG\r\n\x1a\n"), "{name}");
            // IHDR: width and height, big endian, at bytes 16..24
            assert_eq!(&png[16..20], &WIDTH.to_be_bytes(), "{name}");
            assert_eq!(&png[20..24], &HEIGHT.to_be_bytes(), "{name}");
        }
        // an empty sweep still draws (empty axes)
        let empty = Sweep { rows: vec![], ..s };
        assert!(sweep_plots(&empty).is_ok());
    }
}
