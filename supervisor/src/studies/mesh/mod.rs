//! Mesh stability measured from runs (README, "Long platoons"): how an error made at one
//! vehicle travels along the string, and what a run's mesh ratio is made of.
//!
//! **Propagation from one source** ([`propagation`]). Theorem 2 calls the platoon mesh
//! stable when the error propagation transfer functions H_i = E_i+1 / E_i of (38) are at most
//! 1: an error does not grow as it passes from vehicle to vehicle. It is measured here the
//! way it is defined, on one error at a time: the scenario is run twice in the fused runner,
//! with its disturbances on the source vehicle k only and with none, the same seed (so the
//! same noise), and the difference of the two runs' true errors (3) is the response to that
//! one disturbance. Its peak over the run is taken per follower and axis (x, y).
//!
//! The source's disturbance forces two error systems directly, not one: vehicle k's own
//! errors, and those of its follower k + 1, whose relative errors are measured against k
//! (delta of (7) holds delta_v,i-1 and delta_omega,i-1). So the pair (k, k + 1) is where the
//! error is made, and propagation is what reaches the vehicles beyond it: ahead of k through
//! the rear coupling q of (8), behind k + 1 through the predecessor's beacon of (2), (7).
//! [`Propagation::worst_ratio`] is the largest ratio of one vehicle's peak to its neighbour's
//! nearer the pair, going away from the pair (behind: H_i of (38); ahead: what the rear
//! coupling carries to the front, which (38) does not look at); a ratio whose nearer peak is
//! below [`RESOLUTION`] of the pair's is not counted (such peaks are the rounding and the
//! noise's interplay with a trajectory that moved, not a travelling error).
//!
//! **What a run's mesh ratio is made of** ([`forcing`]). The run's mesh ratio (metrics,
//! `mesh_ratio_x`, `mesh_ratio_y`) divides the peak errors of neighbours over the disturbance
//! window while every follower is disturbed at once, each by its own disturbance: a ratio of
//! two responses to two different inputs. [`forcing`] sets each follower's peak error beside
//! the peak of what drives it, the true delta of (7) from the injected disturbances
//! (`/plant/disturbance`), over the same window.
//!
//! ```no_run
//! use platoon_model::{Scenario, ScenarioSource};
//! let sets = ["platoon.followers=16".to_string(), "controller.q=0.0".to_string()];
//! let scenario = Scenario::resolve(ScenarioSource::BuiltIn, &sets).unwrap();
//! let p = platoon::mesh::propagation(&scenario, 8).unwrap();
//! println!("H_i at most {:?}", p.worst_ratio(platoon::mesh::Direction::Behind));
//! ```

#[cfg(test)]
mod tests;

use crate::fused::{run_fused_with, FusedEnd};
use platoon_model::Scenario;
use std::fmt;

/// Peaks below this fraction of the source pair's peak are not compared (see the module).
pub const RESOLUTION: f64 = 0.01;

/// Why [`propagation`] could not measure.
#[derive(Debug, Clone, PartialEq)]
pub enum PropagationError {
    /// The source is not a follower of the scenario (1..=followers).
    SourceOutOfRange { source: usize, followers: usize },
    /// The scenario has no disturbance to put on the source.
    NoDisturbance,
}

impl fmt::Display for PropagationError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::SourceOutOfRange { source, followers } => write!(
                f,
                "source vehicle {source} is not a follower: expected 1 to {followers}"
            ),
            Self::NoDisturbance => write!(
                f,
                "the scenario has no `disturbances`: nothing to put on the source vehicle"
            ),
        }
    }
}

impl std::error::Error for PropagationError {}

/// The response of the string to the disturbances of one vehicle (see the module).
#[derive(Debug, Clone, PartialEq)]
pub struct Propagation {
    /// The disturbed vehicle k (1..=n).
    pub source: usize,
    /// Per follower (index i is vehicle i + 1): the peak |e_x|, |e_y| [m] of the difference of
    /// the two runs' true errors (3).
    pub peaks: Vec<[f64; 2]>,
    /// How the run with the source's disturbances ended.
    pub disturbed: FusedEnd,
    /// How the run without disturbances ended.
    pub undisturbed: FusedEnd,
}

impl Propagation {
    /// Both runs ran to the end.
    pub fn held(&self) -> bool {
        matches!(self.disturbed, FusedEnd::Completed { .. })
            && matches!(self.undisturbed, FusedEnd::Completed { .. })
    }

    /// Per axis, the larger peak of the pair the source's disturbance forces directly: the
    /// source k and its follower k + 1 (the source alone when it is the tail).
    pub fn forced(&self) -> [f64; 2] {
        let k = self.source - 1;
        let pair = &self.peaks[k..self.peaks.len().min(k + 2)];
        [0, 1].map(|p| pair.iter().map(|v| v[p]).fold(0.0, f64::max))
    }

    /// Per axis, the largest peak of a vehicle outside the pair over the pair's
    /// ([`Propagation::forced`]): how much of the error made at the pair reaches the rest of
    /// the string at most.
    pub fn gain(&self) -> [f64; 2] {
        let k = self.source - 1;
        let forced = self.forced();
        [0, 1].map(|p| {
            self.peaks
                .iter()
                .enumerate()
                .filter(|(i, _)| *i < k || *i > k + 1)
                .map(|(_, v)| v[p] / forced[p])
                .fold(0.0, f64::max)
        })
    }

    /// Per axis, the largest ratio of a vehicle's peak to the peak of its neighbour nearer the
    /// source pair, going away from the pair in `direction`, where the nearer peak is at least
    /// [`RESOLUTION`] of the pair's; `None` when there is no such neighbour (the error has not
    /// left the pair that way). [`Direction::Behind`] is H_i of (38).
    pub fn worst_ratio(&self, direction: Direction) -> [Option<f64>; 2] {
        let k = self.source - 1;
        let n = self.peaks.len();
        let forced = self.forced();
        let pairs: Vec<(usize, usize)> = match direction {
            Direction::Ahead => (1..=k).map(|j| (j, j - 1)).collect(),
            Direction::Behind => (k + 1..n.saturating_sub(1)).map(|j| (j, j + 1)).collect(),
        };
        [0, 1].map(|p| {
            let floor = RESOLUTION * forced[p];
            pairs
                .iter()
                .filter(|&&(near, _)| self.peaks[near][p] >= floor && self.peaks[near][p] > 0.0)
                .map(|&(near, far)| self.peaks[far][p] / self.peaks[near][p])
                .reduce(f64::max)
        })
    }

    /// Mesh stable on this run: both runs held, and no ratio either way, on either axis, is
    /// above 1 (behind: Theorem 2's H_i <= 1 of (38); ahead: the same for what the rear
    /// coupling of (8) carries to the front, which (38) does not look at).
    pub fn mesh_stable(&self) -> bool {
        self.held()
            && [Direction::Ahead, Direction::Behind]
                .iter()
                .flat_map(|&d| self.worst_ratio(d))
                .all(|r| r.is_none_or(|r| r <= 1.0))
    }
}

/// Which way from the source pair [`Propagation::worst_ratio`] looks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// Towards the leader, from the source k (what the rear coupling q of (8) carries).
    Ahead,
    /// Towards the tail, from the source's follower k + 1 (H_i of (38)).
    Behind,
}

/// Runs `scenario` twice in the fused runner, with its disturbances on `source` only and with
/// none, and measures the response (see the module).
pub fn propagation(scenario: &Scenario, source: usize) -> Result<Propagation, PropagationError> {
    Ok(propagations(scenario, &[source])?.remove(0))
}

/// [`propagation`] from each of `sources`, with one undisturbed run for all of them (kept in
/// memory: 16 bytes per follower and step).
pub fn propagations(
    scenario: &Scenario,
    sources: &[usize],
) -> Result<Vec<Propagation>, PropagationError> {
    let followers = scenario.platoon.followers;
    if let Some(&source) = sources.iter().find(|&&s| s == 0 || s > followers) {
        return Err(PropagationError::SourceOutOfRange { source, followers });
    }
    if scenario.disturbances.is_empty() {
        return Err(PropagationError::NoDisturbance);
    }
    let mut undisturbed = scenario.clone();
    undisturbed.disturbances.clear();
    let steps = (scenario.time.duration / scenario.time.dt).round() as usize + 1;
    let mut reference: Vec<[f64; 2]> = Vec::with_capacity(steps * followers);
    let undisturbed_end = run_fused_with(&undisturbed, |view| {
        reference.extend(view.truth.errors.iter().map(|e| [e.e_x, e.e_y]));
    });
    Ok(sources
        .iter()
        .map(|&source| {
            let mut disturbed = scenario.clone();
            for d in &mut disturbed.disturbances {
                d.vehicles = vec![source];
            }
            let mut peaks = vec![[0.0f64; 2]; followers];
            let mut at = 0;
            let disturbed_end = run_fused_with(&disturbed, |view| {
                for (peak, e) in peaks.iter_mut().zip(&view.truth.errors) {
                    // The undisturbed run may have ended earlier (diverged): compare what
                    // both have.
                    let Some(r) = reference.get(at) else { return };
                    peak[0] = peak[0].max((e.e_x - r[0]).abs());
                    peak[1] = peak[1].max((e.e_y - r[1]).abs());
                    at += 1;
                }
            });
            Propagation {
                source,
                peaks,
                disturbed: disturbed_end,
                undisturbed: undisturbed_end,
            }
        })
        .collect())
}

/// One follower's peak errors over the disturbance window and the peaks of what drives them.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ForcingRow {
    /// Peak |e_x|, |e_y| of (3) over `metrics.disturbance_window` [m] (the run's mesh ratio
    /// divides these).
    pub error: [f64; 2],
    /// Peak |delta_x|, |delta_y| of (7) over the same window [m/s]: the true kinematic
    /// disturbances from the injected ones (own and predecessor's, `platoon_model::lumped`).
    pub delta: [f64; 2],
}

/// Runs `scenario` once in the fused runner and returns, per follower, its peak errors and
/// the peaks of the delta of (7) that drives them over the disturbance window, with how the
/// run ended.
pub fn forcing(scenario: &Scenario) -> (Vec<ForcingRow>, FusedEnd) {
    let [from, to] = scenario.metrics.disturbance_window;
    // The metrics' tolerance on the window's ends: a small fraction of a control period.
    let slack = 1e-6 * scenario.time.dt;
    let mut rows = vec![ForcingRow::default(); scenario.platoon.followers];
    let end = run_fused_with(scenario, |view| {
        if view.t < from - slack || view.t > to + slack {
            return;
        }
        for (i, (row, e)) in rows.iter_mut().zip(&view.truth.errors).enumerate() {
            row.error[0] = row.error[0].max(e.e_x.abs());
            row.error[1] = row.error[1].max(e.e_y.abs());
            if let Some(plant_row) = view.rows.get(i + 1) {
                let delta = plant_row.disturbance.delta;
                row.delta[0] = row.delta[0].max(delta[0].abs());
                row.delta[1] = row.delta[1].max(delta[1].abs());
            }
        }
    });
    (rows, end)
}
