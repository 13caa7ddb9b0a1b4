//! Overlays of several runs (`platoon compare`): one curve per run, [`OVERLAY_FIGURES`], PNG.

use std::path::{Path, PathBuf};

use super::backend::{figure, Format};
use super::panel::{time_panel, Curve};
use super::run_figures::{trajectories, whole, zoom};
use super::series::RunSeries;
use super::{color, PlotError, OVERLAY_FIGURES};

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
        figure(path, Format::Png, |root| {
            let panels = root.split_evenly((3, 1));
            let what = [("|e_x|", "cm"), ("|e_y|", "cm"), ("|e_θ|", "deg")];
            for (p, (w, unit)) in what.iter().enumerate() {
                let curves: Vec<Curve<'_>> = runs
                    .iter()
                    .zip(&means)
                    .enumerate()
                    .map(|(i, (r, m))| Curve {
                        width: overlay_width(i, runs.len()),
                        ..Curve::new(r.label.clone(), r.label.clone(), color(i), &r.t, &m[p])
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
    panels_of(&paths[1], zoom(first, whole(first)).0, true)?;

    let tail = first.followers();
    let tails: Vec<(&RunSeries, &[usize])> = runs
        .iter()
        .map(|r| (r, std::slice::from_ref(&tail)))
        .collect();
    trajectories(
        &paths[2],
        Format::Png,
        &tails,
        &format!("path of the tail vehicle {tail} per method, and the leader's path"),
        whole(first),
    )?;

    // Fig. 9: the third vehicle (or the last, in a shorter platoon) as the representative.
    let v = 3.min(first.followers()).max(1);
    let name = paths[3].display().to_string();
    figure(&paths[3], Format::Png, |root| {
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
                    width: overlay_width(i, runs.len()),
                    ..Curve::new(
                        r.label.clone(),
                        r.label.clone(),
                        color(i),
                        &r.t,
                        &pick(r)[v - 1],
                    )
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
