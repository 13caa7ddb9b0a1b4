//! A time panel: curves over a time window, the y-range from what is on scale, off-scale
//! parts (a stopped vehicle, a diverged run's blow-up, the raw band of u) drawn faint and
//! clipped to the axis, the event lines labelled at their top, and a legend.

use plotters::prelude::*;

use super::backend::Area;
use super::series::{Marker, MarkerKind};
use super::{draw_err, PlotError, FONT};

/// One curve of a panel.
pub(crate) struct Curve<'a> {
    pub label: String,
    /// Its column in the figure's CSV (`e_x_cm_vehicle_1`).
    pub column: String,
    pub color: RGBColor,
    pub t: &'a [f64],
    pub y: &'a [f64],
    pub width: u32,
    /// Intervals `[from, to)` [s] whose samples are off scale: drawn faint, clipped to the
    /// axis, left out of the y-range.
    pub off: Vec<[f64; 2]>,
    /// What the legend says of the off-scale part (`stopped 6.0 s`).
    pub off_note: Option<String>,
    /// Values drawn as a faint band behind the curve (clipped, not in the y-range), and their
    /// CSV column: the raw u behind its moving mean.
    pub band: Option<(&'a [f64], String)>,
}

impl<'a> Curve<'a> {
    pub fn new(label: String, column: String, color: RGBColor, t: &'a [f64], y: &'a [f64]) -> Self {
        Curve {
            label,
            column,
            color,
            t,
            y,
            width: 2,
            off: Vec::new(),
            off_note: None,
            band: None,
        }
    }

    fn is_off(&self, t: f64) -> bool {
        self.off.iter().any(|[a, b]| t >= *a && t < *b)
    }
}

/// The range of the finite on-scale values of `curves` at times inside `window`, padded by
/// 5 %; if no value is on scale, that of all finite values.
pub(crate) fn y_range(curves: &[Curve<'_>], window: [f64; 2]) -> [f64; 2] {
    let range = |on_only: bool| {
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for c in curves {
            for (t, y) in c.t.iter().zip(c.y) {
                if y.is_finite() && *t >= window[0] && *t <= window[1] && !(on_only && c.is_off(*t))
                {
                    lo = lo.min(*y);
                    hi = hi.max(*y);
                }
            }
        }
        (lo, hi)
    };
    let (mut lo, mut hi) = range(true);
    if !lo.is_finite() {
        (lo, hi) = range(false);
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

/// The points of a curve inside `window`, split at non-finite values and where they go off
/// or on scale (the point where they change belongs to both): `(off, points)`.
#[allow(clippy::type_complexity)]
fn segments(c: &Curve<'_>, y: &[f64], window: [f64; 2]) -> Vec<(bool, Vec<(f64, f64)>)> {
    let mut out: Vec<(bool, Vec<(f64, f64)>)> = Vec::new();
    let mut current: Vec<(f64, f64)> = Vec::new();
    let mut current_off = false;
    for (&t, &y) in c.t.iter().zip(y) {
        if t < window[0] || t > window[1] {
            continue;
        }
        if !y.is_finite() {
            if !current.is_empty() {
                out.push((current_off, std::mem::take(&mut current)));
            }
            continue;
        }
        let off = c.is_off(t);
        if off != current_off && !current.is_empty() {
            let last = *current.last().expect("not empty");
            out.push((current_off, std::mem::take(&mut current)));
            current.push(last);
        }
        current_off = off;
        current.push((t, y));
    }
    if !current.is_empty() {
        out.push((current_off, current));
    }
    out
}

/// A curve with more points than `columns` pixel columns: its mean per column (the line) and
/// its range per column (the band, `(t, min, max)`); a shorter one is its own line.
#[allow(clippy::type_complexity)]
pub(crate) fn envelope(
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

/// The parts of a polyline inside `lo <= y <= hi`, cut where it crosses the bounds.
pub(crate) fn clip_y(points: &[(f64, f64)], lo: f64, hi: f64) -> Vec<Vec<(f64, f64)>> {
    let inside = |y: f64| y >= lo && y <= hi;
    let mut out = Vec::new();
    let mut current: Vec<(f64, f64)> = Vec::new();
    if points.len() == 1 && inside(points[0].1) {
        return vec![points.to_vec()];
    }
    for w in points.windows(2) {
        let ((t0, y0), (t1, y1)) = (w[0], w[1]);
        // the part of the segment inside, by its parameter s in [0, 1]
        let (mut s0, mut s1) = (0.0f64, 1.0f64);
        let dy = y1 - y0;
        if dy == 0.0 {
            if !inside(y0) {
                s1 = -1.0;
            }
        } else {
            let (a, b) = ((lo - y0) / dy, (hi - y0) / dy);
            let (a, b) = (a.min(b), a.max(b));
            s0 = s0.max(a);
            s1 = s1.min(b);
        }
        if s1 < s0 {
            if !current.is_empty() {
                out.push(std::mem::take(&mut current));
            }
            continue;
        }
        let at = |s: f64| (t0 + s * (t1 - t0), (y0 + s * dy).clamp(lo, hi));
        let (p0, p1) = (at(s0), at(s1));
        if current.last() != Some(&p0) {
            if !current.is_empty() {
                out.push(std::mem::take(&mut current));
            }
            current.push(p0);
        }
        current.push(p1);
        if s1 < 1.0 {
            out.push(std::mem::take(&mut current));
        }
    }
    if !current.is_empty() {
        out.push(current);
    }
    out
}

/// The markers inside `window` that a panel draws, one per kind and pixel column of `px`;
/// faults last, on top of the mode changes they cause.
pub(crate) fn visible_markers(markers: &[Marker], window: [f64; 2], px: f64) -> Vec<&Marker> {
    let mut sorted: Vec<&Marker> = markers.iter().collect();
    sorted.sort_by_key(|m| match m.kind {
        MarkerKind::ModeChange => 0,
        MarkerKind::Collision => 1,
        MarkerKind::Fault => 2,
    });
    let mut drawn: Vec<(MarkerKind, i64)> = Vec::new();
    let mut out = Vec::new();
    for m in sorted {
        if m.t < window[0] || m.t > window[1] {
            continue;
        }
        let column = ((m.t - window[0]) / (window[1] - window[0]) * px) as i64;
        if drawn.contains(&(m.kind, column)) {
            continue;
        }
        drawn.push((m.kind, column));
        out.push(m);
    }
    out
}

/// More event lines of a kind than this in a panel are drawn as ticks at its top, unlabelled
/// (a diverged run's hundreds of mode changes would hide the curves).
const MAX_LINES: usize = 12;
/// More legend entries than this go beside the panel instead of inside it.
const MAX_INSIDE: usize = 8;
/// The font sizes a legend beside the panel tries, largest first [px].
const SIDE_FONTS: [u32; 4] = [15, 13, 11, 10];

/// One entry of a legend.
pub(crate) struct Entry {
    pub label: String,
    pub color: RGBColor,
    /// An event line (a vertical bar), else a curve.
    pub marker: bool,
    pub dashed: bool,
}

/// The width of the legend of [`legend`] [px].
fn legend_width(
    area: &Area<'_>,
    figure: &str,
    entries: &[Entry],
    height: u32,
    font: u32,
) -> Result<i32, PlotError> {
    let err = draw_err(figure);
    let style = TextStyle::from((FONT, font).into_font());
    let row = (f64::from(font) * 1.4).ceil() as i32;
    let per_column = ((height as i32 - 8) / row).max(1) as usize;
    let mut total = 8;
    for c in entries.chunks(per_column) {
        let mut w = 0;
        for e in c {
            let (tw, _) = area
                .estimate_text_size(&e.label, &style)
                .map_err(|e| err(e.to_string()))?;
            w = w.max(tw as i32);
        }
        total += w + 40;
    }
    Ok(total)
}

/// Draws `entries` as a legend in `area` (pixel coordinates): at `(x, y)` its upper right
/// corner (`right`) or upper left, in columns of at most `height` pixels.
pub(crate) fn legend(
    area: &Area<'_>,
    figure: &str,
    entries: &[Entry],
    (x, y): (i32, i32),
    right: bool,
    height: u32,
    font: u32,
) -> Result<(), PlotError> {
    if entries.is_empty() {
        return Ok(());
    }
    let err = draw_err(figure);
    let style = TextStyle::from((FONT, font).into_font());
    let row = (f64::from(font) * 1.4).ceil() as i32;
    let per_column = ((height as i32 - 8) / row).max(1) as usize;
    let columns: Vec<&[Entry]> = entries.chunks(per_column).collect();
    let mut widths = Vec::new();
    for c in &columns {
        let mut w = 0;
        for e in c.iter() {
            let (tw, _) = area
                .estimate_text_size(&e.label, &style)
                .map_err(|e| err(e.to_string()))?;
            w = w.max(tw as i32);
        }
        widths.push(w + 40);
    }
    let total: i32 = widths.iter().sum::<i32>() + 8;
    let rows = columns.first().map_or(0, |c| c.len()) as i32;
    let x0 = if right { x - total } else { x };
    let (x1, y1) = (x0 + total, y + rows * row + 8);
    area.draw(&Rectangle::new(
        [(x0, y), (x1, y1)],
        WHITE.mix(0.85).filled(),
    ))
    .map_err(|e| err(e.to_string()))?;
    area.draw(&Rectangle::new(
        [(x0, y), (x1, y1)],
        RGBColor(160, 160, 160),
    ))
    .map_err(|e| err(e.to_string()))?;
    let mut cx = x0 + 6;
    for (c, w) in columns.iter().zip(&widths) {
        for (k, e) in c.iter().enumerate() {
            let cy = y + 4 + k as i32 * row + row / 2;
            let line = if e.marker {
                vec![(cx + 12, cy - row / 2 + 2), (cx + 12, cy + row / 2 - 2)]
            } else {
                vec![(cx, cy), (cx + 26, cy)]
            };
            if e.dashed && !e.marker {
                for k in 0..3 {
                    let a = cx + k * 10;
                    area.draw(&PathElement::new(
                        vec![(a, cy), (a + 6, cy)],
                        e.color.stroke_width(3),
                    ))
                    .map_err(|e| err(e.to_string()))?;
                }
            } else {
                area.draw(&PathElement::new(line, e.color.stroke_width(3)))
                    .map_err(|e| err(e.to_string()))?;
            }
            area.draw(&Text::new(
                e.label.clone(),
                (cx + 34, cy - font as i32 / 2),
                style.clone(),
            ))
            .map_err(|e| err(e.to_string()))?;
        }
        cx += w;
    }
    Ok(())
}

/// A time panel: the curves over `window`, the markers inside it labelled, a legend.
#[allow(clippy::too_many_arguments)]
pub(crate) fn time_panel(
    area: &Area<'_>,
    figure: &str,
    title: &str,
    y_desc: &str,
    window: [f64; 2],
    curves: &[Curve<'_>],
    markers: &[Marker],
) -> Result<(), PlotError> {
    let err = draw_err(figure);
    let [y0, y1] = y_range(curves, window);
    let kinds = {
        let mut k: Vec<MarkerKind> = Vec::new();
        for m in markers
            .iter()
            .filter(|m| m.t >= window[0] && m.t <= window[1])
        {
            if !k.contains(&m.kind) {
                k.push(m.kind);
            }
        }
        k
    };
    // Event lines: a kind with too many is drawn as ticks at the top.
    let (area_w, area_h) = area.dim_in_pixel();
    let approx_columns = f64::from(area_w.saturating_sub(96 + 24).max(1));
    let count = |k: MarkerKind| {
        visible_markers(markers, window, approx_columns)
            .iter()
            .filter(|m| m.kind == k && !m.diverged)
            .count()
    };
    let ticks = |m: &Marker| !m.diverged && count(m.kind) > MAX_LINES;
    let mut entries: Vec<Entry> = Vec::new();
    for kind in [
        MarkerKind::ModeChange,
        MarkerKind::Collision,
        MarkerKind::Fault,
    ] {
        if !kinds.contains(&kind) {
            continue;
        }
        let n = count(kind);
        let label = if n > MAX_LINES {
            format!("{} ({n}, ticks at the top)", kind.label())
        } else {
            kind.label().to_string()
        };
        entries.push(Entry {
            label,
            color: kind.color(),
            marker: true,
            dashed: kind.dashed(),
        });
    }
    // A curve's legend says whether it has off-scale samples, and whether they leave the axis.
    for c in curves.iter().filter(|c| !c.label.is_empty()) {
        let off: Vec<f64> = c
            .t
            .iter()
            .zip(c.y)
            .filter(|(t, y)| **t >= window[0] && **t <= window[1] && y.is_finite() && c.is_off(**t))
            .map(|(_, y)| *y)
            .collect();
        let label = match &c.off_note {
            Some(note) if off.iter().any(|y| *y < y0 || *y > y1) => {
                format!("{} ({note}, off scale)", c.label)
            }
            Some(note) if !off.is_empty() => format!("{} ({note})", c.label),
            _ => c.label.clone(),
        };
        entries.push(Entry {
            label,
            color: c.color,
            marker: false,
            dashed: false,
        });
    }
    let (main, beside) = if entries.len() > MAX_INSIDE {
        let height = area_h.saturating_sub(16);
        let mut pick = (SIDE_FONTS[SIDE_FONTS.len() - 1], 0);
        for font in SIDE_FONTS {
            let w = legend_width(area, figure, &entries, height, font)?;
            pick = (font, w);
            if f64::from(w) <= 0.3 * f64::from(area_w) {
                break;
            }
        }
        let (a, b) = area.split_horizontally(area_w.saturating_sub(pick.1 as u32 + 8));
        (a, Some((b, pick.0)))
    } else {
        (area.clone(), None)
    };
    let mut chart = ChartBuilder::on(&main)
        .caption(title, (FONT, 24))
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
    let plot = chart.plotting_area().clone();
    let (plot_w, plot_h) = plot.dim_in_pixel();
    let columns = f64::from(plot_w.max(1));
    let pixel_y = (y1 - y0) / f64::from(plot_h.max(1));
    let pixel_t = (window[1] - window[0]) / columns;

    // Event lines first, under the curves; a kind with too many, as ticks at the top.
    let shown = visible_markers(markers, window, columns);
    for m in &shown {
        let c = m.kind.color();
        let style = c.mix(0.75).stroke_width(2);
        let bottom = if ticks(m) { y1 - 12.0 * pixel_y } else { y0 };
        let line = vec![(m.t, bottom), (m.t, y1)];
        if m.kind.dashed() && !ticks(m) {
            chart
                .draw_series(DashedLineSeries::new(line, 7, 5, style))
                .map_err(|e| err(e.to_string()))?;
        } else {
            chart
                .draw_series(std::iter::once(PathElement::new(line, style)))
                .map_err(|e| err(e.to_string()))?;
        }
    }

    // A line is drawn as 1-pixel strokes (one per pixel of its width, offset vertically):
    // plotters joins wider strokes with miters, which spike at the sharp turns of noise.
    for c in curves {
        if let Some((band, _)) = &c.band {
            let faint = c.color.mix(0.07).stroke_width(1);
            for (_, seg) in segments(c, band, window) {
                let (_, columns_band) = envelope(&seg, window, columns);
                let lines: Vec<PathElement<(f64, f64)>> = if columns_band.is_empty() {
                    clip_y(&seg, y0, y1)
                        .into_iter()
                        .map(|p| PathElement::new(p, faint))
                        .collect()
                } else {
                    columns_band
                        .into_iter()
                        .filter(|(_, lo, hi)| *hi >= y0 && *lo <= y1)
                        .map(|(t, lo, hi)| {
                            PathElement::new(vec![(t, lo.max(y0)), (t, hi.min(y1))], faint)
                        })
                        .collect()
                };
                chart.draw_series(lines).map_err(|e| err(e.to_string()))?;
            }
        }
        for (off, seg) in segments(c, c.y, window) {
            let (line, band) = envelope(&seg, window, columns);
            if off {
                let faint = c.color.mix(0.4).stroke_width(1);
                for part in clip_y(&line, y0, y1) {
                    chart
                        .draw_series(DashedLineSeries::new(part, 6, 4, faint))
                        .map_err(|e| err(e.to_string()))?;
                }
                continue;
            }
            if !band.is_empty() && c.band.is_none() {
                let faint = c.color.mix(0.3).stroke_width(1);
                chart
                    .draw_series(
                        band.into_iter()
                            .filter(|(_, lo, hi)| *hi >= y0 && *lo <= y1)
                            .map(|(t, lo, hi)| {
                                PathElement::new(vec![(t, lo.max(y0)), (t, hi.min(y1))], faint)
                            }),
                    )
                    .map_err(|e| err(e.to_string()))?;
            }
            // centred, so that a wider curve drawn first shows on both sides of a narrower one
            let width = c.width.max(1);
            for part in clip_y(&line, y0, y1) {
                for k in 0..width {
                    let dy = (f64::from(k) - f64::from(width - 1) / 2.0).round() * pixel_y;
                    let shifted: Vec<(f64, f64)> = part.iter().map(|&(t, y)| (t, y + dy)).collect();
                    chart
                        .draw_series(LineSeries::new(shifted, c.color.stroke_width(1)))
                        .map_err(|e| err(e.to_string()))?;
                }
            }
        }
    }

    // The labels of the event lines at their top, left out where they would overlap.
    let label_font = (FONT, 14).into_font();
    let label_style = TextStyle::from(label_font.clone());
    let mut taken: Vec<(i64, i64, i64)> = Vec::new(); // (row, from px, to px)
    let mut rows_used = 0;
    // faults first, then collisions, then mode changes
    let mut by_priority: Vec<&&Marker> = shown.iter().filter(|m| !ticks(m)).collect();
    by_priority.sort_by_key(|m| match m.kind {
        MarkerKind::Fault => 0,
        MarkerKind::Collision => 1,
        MarkerKind::ModeChange => 2,
    });
    for m in by_priority {
        let (w, h) = plot
            .estimate_text_size(&m.label, &label_style)
            .map_err(|e| err(e.to_string()))?;
        let x = ((m.t - window[0]) / pixel_t) as i64 + 3;
        let (w, h) = (i64::from(w) + 4, i64::from(h) + 2);
        if x + w > i64::from(plot_w) {
            continue;
        }
        let Some(row) = (0..3).find(|row| {
            !taken
                .iter()
                .any(|(r, a, b)| r == row && x < *b + 4 && x + w + 4 > *a)
        }) else {
            continue;
        };
        taken.push((row, x, x + w));
        rows_used = rows_used.max(row + 1);
        let top = (2 + row * (h + 2)) as i32;
        let colour = m.kind.color();
        let text = EmptyElement::at((m.t, y1))
            + Rectangle::new(
                [(2, top), (w as i32 + 1, top + h as i32)],
                WHITE.mix(0.8).filled(),
            )
            + Text::new(
                m.label.clone(),
                (4, top + 1),
                label_font.clone().color(&colour),
            );
        plot.draw(&text).map_err(|e| err(e.to_string()))?;
    }

    match beside {
        Some((b, font)) => {
            let (_, h) = b.dim_in_pixel();
            legend(
                &b,
                figure,
                &entries,
                (4, 8),
                false,
                h.saturating_sub(16),
                font,
            )
        }
        None => {
            let pixels = plot.strip_coord_spec();
            // below the labels of the event lines, and below the ticks
            let ticked = shown.iter().any(|m| ticks(m));
            let top = 6 + rows_used as i32 * 18 + if ticked { 12 } else { 0 };
            legend(
                &pixels,
                figure,
                &entries,
                (plot_w as i32 - 6, top),
                true,
                plot_h.saturating_sub(top as u32),
                16,
            )
        }
    }
}
