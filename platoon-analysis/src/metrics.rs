//! Run metrics, computed on the fly from `/plant/truth` and the observer telemetry.
//!
//! - The paper's average MAE and RMSE of the relative posture errors, eq. (41) (Tables 2, 4).
//! - The MAE and RMSE of the disturbance-estimation errors, eq. (42), with the peak error and
//!   the settling time of Table 3.
//! - Ours: per-vehicle peak errors over the disturbance window and their ratio between
//!   neighbours (string stability, "mesh ratio"), the followers' departure from the leader's
//!   path, and the adaptive gains gamma-hat of (17).
//!
//! Nothing per step is stored but the leader's positions (for the path departure) and the
//! vehicle-averaged estimation errors (3 values per step, for the settling time).

use platoon_model::sink::{gap_of, EventDeriver, SinkError, StepSink, StepView};
use platoon_model::{
    Detection, Event, EventDetail, Mode, ObserverTelemetry, PlantRow, Scenario, TruthSample,
};

use estimation::EstimationAccumulator;
pub(crate) use estimation::{estimation_error, true_estimation_error, TrueAt};
use serde::Serialize;
use std::collections::BTreeMap;

/// Metres to centimetres.
pub(crate) const CM_PER_M: f64 = 100.0;
/// Time comparisons against the metric windows allow this fraction of a control period, so a
/// sample time `k dt` computed in floating point lands on the intended side of a boundary.
const TIME_TOLERANCE: f64 = 1e-6;
/// The `*_from_5s` averages take the samples from this time on [s]: the errors of (41) once
/// the start-up transient from the initial postures of Table 1 is over (disturbance
/// rejection), as (42) takes k_0 at 5 s for Table 3.
pub const SETTLED_FROM_S: f64 = 5.0;

/// The envelope a follower's position error stays in: e_xy = |e_x| + |e_y| of (41) [m] at one
/// step. 0.5 m is the look-ahead l of Table 1, ten times the largest error the shipped methods
/// reach in the paper's scenario: a vehicle past it is a look-ahead away from its target, at
/// its predecessor's bumper or beside it. A vehicle leaves it when it passes it after it was
/// within it (the paper's followers start up to 1.2 m from their targets). A run's diagnosis
/// names the first vehicle to leave it.
pub const ENVELOPE_M: f64 = 0.5;

/// The first step at which a follower's e_xy passed [`ENVELOPE_M`] after it was within it.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct EnvelopeExit {
    pub step: u64,
    pub t: f64,
    /// e_xy = |e_x| + |e_y| at that step [m] (not finite when the error was not).
    pub e_xy_m: f64,
}
/// At most this many per-step entries are reserved up front (amortized pushes beyond).
const MAX_RESERVE: usize = 1 << 20;

/// The metrics of one run.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct RunMetrics {
    /// Truth samples pushed (N of (41)).
    pub steps: u64,
    /// e_xy^MAE of eq. (41) [cm].
    pub e_xy_mae_cm: f64,
    /// e_theta^MAE of eq. (41) [deg].
    pub e_theta_mae_deg: f64,
    /// e_xy^RMSE of eq. (41) [cm]: the mean over the followers of each one's RMS error.
    pub e_xy_rmse_cm: f64,
    /// e_theta^RMSE of eq. (41) [deg].
    pub e_theta_rmse_deg: f64,
    /// e_xy^MAE of eq. (41) over the samples from t = [`SETTLED_FROM_S`] on [cm].
    pub e_xy_mae_cm_from_5s: f64,
    /// e_theta^MAE of eq. (41) from t = 5 s on [deg].
    pub e_theta_mae_deg_from_5s: f64,
    /// e_xy^RMSE of eq. (41) from t = 5 s on [cm].
    pub e_xy_rmse_cm_from_5s: f64,
    /// e_theta^RMSE of eq. (41) from t = 5 s on [deg].
    pub e_theta_rmse_deg_from_5s: f64,
    /// Truth samples from t = 5 s on (N of the `*_from_5s` averages).
    pub settled_steps: u64,
    /// False if any truth error or state (or any telemetry value) was NaN or infinite.
    pub finite: bool,
    /// One per follower 1..=n.
    pub vehicles: Vec<VehicleMetrics>,
    /// Estimation errors of the disturbance observer, eq. (42); None when no telemetry was
    /// pushed.
    pub observer: Option<ObserverMetrics>,
    /// Smallest bumper-to-bumper gap between consecutive vehicles over the run [m].
    pub min_gap_m: Option<f64>,
    /// Collisions (gap below zero) that began.
    pub collisions: u64,
    /// Real-time controls that missed their deadline.
    pub deadline_misses: u64,
    /// The same per vehicle 0..=n (a remote vehicle's link latency shows here).
    pub deadline_misses_by_vehicle: Vec<u64>,
    /// Faults nobody scheduled, as detected.
    pub detections: Vec<DetectionRecord>,
    /// Per vehicle 0..=n: time in each degraded mode.
    pub modes: Vec<VehicleModes>,
    /// The plant's step latency (process runs): from sending a step's samples to having its
    /// controls [us]. A wall-clock figure, not part of the run's result (not serialized with
    /// it: the metrics JSON has it as `step_latency`).
    #[serde(skip)]
    pub step_latency: Option<StepLatencyMetrics>,
    /// The remote vehicles' Zenoh links, one per bridge (a link that came back is a new one), in
    /// the order they ended: the round trip from a step's sample to its control [us]. Wall
    /// clock, like `step_latency` (the metrics JSON has it as `link_round_trip`).
    #[serde(skip)]
    pub link_round_trip: Vec<LinkRoundTrip>,
}

impl RunMetrics {
    /// The largest mesh ratio of the run, over every follower and both axes; `None` when no
    /// follower has one (a single follower, or every peak 0).
    pub fn worst_mesh_ratio(&self) -> Option<f64> {
        self.vehicles
            .iter()
            .flat_map(|v| [v.mesh_ratio_x, v.mesh_ratio_y])
            .flatten()
            .reduce(f64::max)
    }
}

/// One remote vehicle's Zenoh link over one bridge's life ([`EventDetail::LinkLatency`]).
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct LinkRoundTrip {
    pub vehicle: u32,
    /// Steps whose control came back over the link.
    pub samples: u64,
    pub p50_us: f64,
    pub p99_us: f64,
    pub max_us: f64,
}

/// The plant's step latency over a run [us].
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct StepLatencyMetrics {
    pub steps: u64,
    pub p50_us: f64,
    pub p99_us: f64,
    pub max_us: f64,
}

/// A fault nobody scheduled.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct DetectionRecord {
    pub vehicle: u32,
    pub step: u64,
    pub t: f64,
    pub detection: Detection,
}

/// Time a vehicle spent in each degraded mode (modes it never entered are left out).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct VehicleModes {
    pub id: u32,
    /// Seconds per mode.
    pub time_s: BTreeMap<Mode, f64>,
}

/// The metrics of one follower.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct VehicleMetrics {
    pub id: u32,
    /// This vehicle alone: e_xy^MAE of eq. (41) with n = 1 [cm].
    pub e_xy_mae_cm: f64,
    /// This vehicle alone: e_theta^MAE of eq. (41) with n = 1 [deg].
    pub e_theta_mae_deg: f64,
    /// max |e_x| over the disturbance window (inclusive) [cm].
    pub peak_e_x_cm: f64,
    /// max |e_y| over the disturbance window (inclusive) [cm].
    pub peak_e_y_cm: f64,
    /// max |e_theta| over the disturbance window (inclusive) [deg].
    pub peak_e_theta_deg: f64,
    /// peak |e_x| of vehicle i+1 over peak |e_x| of vehicle i; None for the tail vehicle n and
    /// when vehicle i's peak is 0.
    pub mesh_ratio_x: Option<f64>,
    /// The same for e_y.
    pub mesh_ratio_y: Option<f64>,
    /// Largest distance from the leader's path over t in `metrics.path_departure_window` [cm].
    pub path_departure_cm: f64,
    /// Largest distance from the leader's path over the whole run [cm].
    pub path_departure_all_cm: f64,
    /// Last adaptive gains gamma-hat of (17) from telemetry (x, y, theta).
    pub final_gamma_hat: Option<[f64; 3]>,
    /// Largest adaptive gains gamma-hat of (17) from telemetry, per channel.
    pub max_gamma_hat: Option<[f64; 3]>,
    /// Smallest bumper-to-bumper gap to the predecessor [m].
    pub min_gap_m: Option<f64>,
    /// The first step its e_xy passed [`ENVELOPE_M`] after it was within it (`None`: it never
    /// did).
    pub first_past_envelope: Option<EnvelopeExit>,
}

/// [`ObserverMetrics::form`]: `x`, `y`, `theta` are against the residual of (14) from the
/// agents' telemetry, (e-bar(k+1) - e-bar(k)) / dt - Gamma(k).
pub const RESIDUAL_FORM: &str = "residual_of_14";
/// [`ObserverChannels::form`] of [`ObserverMetrics::true_disturbance`]: against the true Delta
/// of (10)-(12) from the plant's true disturbances (`/plant/disturbance`).
pub const TRUE_FORM: &str = "true_delta_of_10_to_12";

/// Estimation errors of the disturbance observer per channel, eq. (42) and Table 3.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ObserverMetrics {
    /// Delta-tilde_x [cm/s].
    pub x: ChannelEstimation,
    /// Delta-tilde_y [cm/s].
    pub y: ChannelEstimation,
    /// Delta-tilde_theta [deg/s].
    pub theta: ChannelEstimation,
    /// Which lumped disturbance `x`, `y`, `theta` are against: [`RESIDUAL_FORM`].
    pub form: &'static str,
    /// The same figures against the true lumped disturbance ([`TRUE_FORM`]); None when the
    /// run's rows do not carry the true disturbances (a recording without
    /// `/plant/disturbance`).
    pub true_disturbance: Option<ObserverChannels>,
}

/// The Table 3 figures of the three channels against one form of the lumped disturbance.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ObserverChannels {
    /// [`RESIDUAL_FORM`] or [`TRUE_FORM`].
    pub form: &'static str,
    /// Delta-tilde_x [cm/s].
    pub x: ChannelEstimation,
    /// Delta-tilde_y [cm/s].
    pub y: ChannelEstimation,
    /// Delta-tilde_theta [deg/s].
    pub theta: ChannelEstimation,
}

/// The Table 3 figures of one channel p of the vehicle-averaged estimation error
/// Delta-tilde_p(k) = sum_i |Delta-tilde_pi(k)| / n (units: cm/s for x and y, deg/s for theta).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ChannelEstimation {
    /// MAE of eq. (42): mean of |Delta-tilde_p(k)| over k >= k_0 (t >= `metrics.observer_from`).
    pub mae: f64,
    /// RMSE of eq. (42): sqrt of the mean of Delta-tilde_p(k)^2 over k >= k_0.
    pub rmse: f64,
    /// max |Delta-tilde_p(k)| over t in [0, `metrics.observer_from`).
    pub peak: f64,
    /// Earliest t in [0, `metrics.observer_from`) from which |Delta-tilde_p| stays within the
    /// band 3 sigma_p up to `metrics.observer_from`, sigma_p being the standard deviation over
    /// `metrics.observer_steady`; None if it never settles or there are no samples.
    pub settling_time_s: Option<f64>,
}

/// Accumulates ground truth (and optionally observer telemetry) of one run, step by step.
pub struct MetricsAccumulator {
    dt: f64,
    /// Of vehicles 0..=n [m].
    vehicle_lengths: Vec<f64>,
    windows: Windows,
    steps: u64,
    /// Truth samples from t = [`SETTLED_FROM_S`] on.
    settled_steps: u64,
    finite: bool,
    followers: Vec<FollowerAccumulator>,
    leader_path: LeaderPath,
    /// Against the residual of (14).
    estimation: EstimationAccumulator,
    /// Against the true Delta of (10)-(12).
    true_estimation: EstimationAccumulator,
    /// Per vehicle 0..=n, per mode: steps spent in it.
    mode_steps: Vec<[u64; Mode::ALL.len()]>,
    collisions: u64,
    deadline_misses: u64,
    deadline_misses_by_vehicle: Vec<u64>,
    detections: Vec<DetectionRecord>,
    step_latency: Option<StepLatencyMetrics>,
    link_round_trip: Vec<LinkRoundTrip>,
}

impl MetricsAccumulator {
    /// An empty accumulator for `scenario` (`platoon.followers`, `time.dt`, `metrics.*`).
    pub fn new(scenario: &Scenario) -> Self {
        let n = scenario.platoon.followers;
        let m = &scenario.metrics;
        let reserve = usize::try_from(scenario.time.steps())
            .unwrap_or(usize::MAX)
            .saturating_add(1)
            .min(MAX_RESERVE);
        Self {
            dt: scenario.time.dt,
            vehicle_lengths: scenario.vehicle_lengths(),
            mode_steps: vec![[0; Mode::ALL.len()]; n + 1],
            collisions: 0,
            deadline_misses: 0,
            deadline_misses_by_vehicle: vec![0; n + 1],
            detections: Vec::new(),
            step_latency: None,
            link_round_trip: Vec::new(),
            windows: Windows {
                tolerance: TIME_TOLERANCE * scenario.time.dt.abs(),
                disturbance: m.disturbance_window,
                path_departure: m.path_departure_window,
                observer_from: m.observer_from,
                observer_steady: m.observer_steady,
            },
            steps: 0,
            settled_steps: 0,
            finite: true,
            followers: (1..=n)
                .map(|i| FollowerAccumulator::new(i, scenario.gains_of(i).lambda))
                .collect(),
            leader_path: LeaderPath {
                points: Vec::with_capacity(reserve),
                backward: [-1.0, 0.0],
            },
            estimation: EstimationAccumulator::new(reserve),
            true_estimation: EstimationAccumulator::new(reserve),
        }
    }

    /// Truth samples pushed so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Adds the ground truth of the next step (k = 0, 1, 2, ... in order).
    pub fn push_truth(&mut self, truth: &TruthSample) {
        self.steps += 1;
        let t = truth.t;
        self.finite &= t.is_finite();
        let n = self.followers.len();

        let in_disturbance_window = self.windows.in_disturbance_window(t);
        let settled = self.windows.at_or_after(t, SETTLED_FROM_S);
        self.settled_steps += u64::from(settled);
        for e in &truth.errors {
            self.finite &= e.e_x.is_finite() && e.e_y.is_finite() && e.e_theta.is_finite();
            if let Some(i) = follower_index(e.id, n) {
                let f = &mut self.followers[i];
                f.push_error(e.e_x, e.e_y, e.e_theta, in_disturbance_window);
                let e_xy = e.e_x.abs() + e.e_y.abs();
                if e_xy <= ENVELOPE_M {
                    f.within_envelope = true;
                } else if f.within_envelope && f.first_past_envelope.is_none() {
                    f.first_past_envelope = Some(EnvelopeExit {
                        step: truth.step,
                        t,
                        e_xy_m: e_xy,
                    });
                }
                if settled {
                    f.settled.add(e.e_x, e.e_y, e.e_theta);
                }
            }
        }

        // The leader first: its current position is part of the path the followers are
        // measured against.
        for v in &truth.vehicles {
            self.finite &= [v.x, v.y, v.theta, v.v, v.omega]
                .iter()
                .all(|value| value.is_finite());
            if v.id == 0 {
                self.leader_path.push(v.x, v.y, v.theta);
            }
        }

        for (i, follower) in self.followers.iter_mut().enumerate() {
            if i + 1 < truth.vehicles.len() {
                let gap = gap_of(truth, i + 1, &self.vehicle_lengths);
                if gap.is_finite() {
                    follower.min_gap = follower.min_gap.min(gap);
                }
            }
        }

        let counts_for_departure = self.windows.within(t, self.windows.path_departure);
        for v in &truth.vehicles {
            let Some(i) = follower_index(v.id, n) else {
                continue;
            };
            if !(v.x.is_finite() && v.y.is_finite()) {
                continue;
            }
            let follower = &mut self.followers[i];
            if let Some(distance) = self
                .leader_path
                .distance([v.x, v.y], &mut follower.path_segment)
            {
                follower.path_departure_all = follower.path_departure_all.max(distance);
                if counts_for_departure {
                    follower.path_departure = follower.path_departure.max(distance);
                }
            }
        }
    }

    /// Adds one follower's telemetry of one step (steps in order, vehicles in any order within
    /// a step).
    pub fn push_observer(&mut self, t: &ObserverTelemetry) {
        self.estimation.received = true;
        self.finite &= t
            .e_bar
            .iter()
            .chain(&t.gamma)
            .chain(&t.delta_hat)
            .chain(&t.gamma_hat)
            .all(|value| value.is_finite());
        let Some(i) = follower_index(t.vehicle, self.followers.len()) else {
            return;
        };
        let follower = &mut self.followers[i];
        if let Some(previous) = follower.last_telemetry {
            if previous.step.checked_add(1) == Some(t.step) {
                self.estimation
                    .add(previous.step, estimation_error(&previous, t, self.dt));
                if let Some(truth) = follower.truth_at.filter(|a| a.step == previous.step) {
                    let e = true_estimation_error(&previous, t, &truth, follower.lambda, self.dt);
                    self.true_estimation.add(previous.step, e);
                }
            }
        }
        follower.max_gamma_hat = Some(match follower.max_gamma_hat {
            Some(max) => [
                max[0].max(t.gamma_hat[0]),
                max[1].max(t.gamma_hat[1]),
                max[2].max(t.gamma_hat[2]),
            ],
            None => t.gamma_hat,
        });
        follower.last_telemetry = Some(*t);
    }

    /// Adds the plant's true disturbances of a step (its rows, vehicles 0..=n), after that
    /// step's telemetry: the true Delta of step k is taken when the telemetry of k+1 arrives.
    pub fn push_disturbance(&mut self, rows: &[PlantRow]) {
        for (i, follower) in self.followers.iter_mut().enumerate() {
            follower.truth_at = TrueAt::of_rows(rows, i + 1);
        }
    }

    /// The metrics of the run.
    pub fn finish(mut self) -> RunMetrics {
        let n = self.followers.len() as f64;
        let samples = self.steps as f64;
        // Eq. (41); 0 when there is nothing to average.
        let average = |sum: f64, denominator: f64| {
            if denominator > 0.0 {
                sum / denominator
            } else {
                0.0
            }
        };
        let e_xy_mae = average(
            self.followers.iter().map(|f| f.sum_abs_e_xy).sum(),
            n * samples,
        );
        let e_theta_mae = average(
            self.followers.iter().map(|f| f.sum_abs_e_theta).sum(),
            n * samples,
        );
        let e_xy_rmse = self
            .followers
            .iter()
            .map(|f| average(f.sum_sq_e_xy, n * n * samples).sqrt())
            .sum::<f64>();
        let e_theta_rmse = self
            .followers
            .iter()
            .map(|f| average(f.sum_sq_e_theta, n * n * samples).sqrt())
            .sum::<f64>();
        let settled = Sums::average41(
            self.followers.iter().map(|f| &f.settled),
            self.settled_steps,
        );

        let vehicles = self
            .followers
            .iter()
            .enumerate()
            .map(|(i, f)| {
                let next = self.followers.get(i + 1);
                let mesh_ratio = |p: usize| {
                    next.and_then(|next| (f.peak[p] > 0.0).then_some(next.peak[p] / f.peak[p]))
                };
                VehicleMetrics {
                    id: f.id,
                    e_xy_mae_cm: average(f.sum_abs_e_xy, samples) * CM_PER_M,
                    e_theta_mae_deg: average(f.sum_abs_e_theta, samples).to_degrees(),
                    peak_e_x_cm: f.peak[0] * CM_PER_M,
                    peak_e_y_cm: f.peak[1] * CM_PER_M,
                    peak_e_theta_deg: f.peak[2].to_degrees(),
                    mesh_ratio_x: mesh_ratio(0),
                    mesh_ratio_y: mesh_ratio(1),
                    path_departure_cm: f.path_departure * CM_PER_M,
                    path_departure_all_cm: f.path_departure_all * CM_PER_M,
                    final_gamma_hat: f.last_telemetry.map(|t| t.gamma_hat),
                    max_gamma_hat: f.max_gamma_hat,
                    min_gap_m: f.min_gap.is_finite().then_some(f.min_gap),
                    first_past_envelope: f.first_past_envelope,
                }
            })
            .collect();

        let true_disturbance = self
            .true_estimation
            .finish(TRUE_FORM, self.dt, &self.windows);
        let observer = self
            .estimation
            .finish(RESIDUAL_FORM, self.dt, &self.windows)
            .map(|r| ObserverMetrics {
                x: r.x,
                y: r.y,
                theta: r.theta,
                form: r.form,
                true_disturbance,
            });

        let min_gap_m = self
            .followers
            .iter()
            .map(|f| f.min_gap)
            .filter(|g| g.is_finite())
            .reduce(f64::min);
        let modes = self
            .mode_steps
            .iter()
            .enumerate()
            .map(|(id, counts)| VehicleModes {
                id: id as u32,
                time_s: Mode::ALL
                    .into_iter()
                    .filter(|m| counts[*m as usize] > 0)
                    .map(|m| (m, counts[m as usize] as f64 * self.dt))
                    .collect(),
            })
            .collect();
        RunMetrics {
            min_gap_m,
            collisions: self.collisions,
            deadline_misses: self.deadline_misses,
            deadline_misses_by_vehicle: self.deadline_misses_by_vehicle,
            detections: self.detections,
            modes,
            step_latency: self.step_latency,
            link_round_trip: self.link_round_trip,
            steps: self.steps,
            e_xy_mae_cm: e_xy_mae * CM_PER_M,
            e_theta_mae_deg: e_theta_mae.to_degrees(),
            e_xy_rmse_cm: e_xy_rmse * CM_PER_M,
            e_theta_rmse_deg: e_theta_rmse.to_degrees(),
            e_xy_mae_cm_from_5s: settled[0] * CM_PER_M,
            e_theta_mae_deg_from_5s: settled[1].to_degrees(),
            e_xy_rmse_cm_from_5s: settled[2] * CM_PER_M,
            e_theta_rmse_deg_from_5s: settled[3].to_degrees(),
            settled_steps: self.settled_steps,
            finite: self.finite,
            vehicles,
            observer,
        }
    }
}

impl StepSink for MetricsAccumulator {
    fn step(&mut self, view: &StepView<'_>) -> Result<(), SinkError> {
        self.push_truth(view.truth);
        for (v, row) in view.rows.iter().enumerate() {
            let record = view.agents.get(v).and_then(Option::as_ref);
            if let Some(counts) = self.mode_steps.get_mut(v) {
                for m in EventDeriver::modes_of(row, record).iter() {
                    counts[m as usize] += 1;
                }
            }
            if let Some(r) = record.filter(|r| r.has_telemetry != 0) {
                self.push_observer(&r.telemetry);
            }
        }
        self.push_disturbance(view.rows);
        Ok(())
    }

    fn event(&mut self, e: &Event) -> Result<(), SinkError> {
        match e.detail {
            EventDetail::DeadlineMiss {} => {
                self.deadline_misses += 1;
                let v = e.vehicle.and_then(|v| usize::try_from(v).ok());
                if let Some(n) = v.and_then(|v| self.deadline_misses_by_vehicle.get_mut(v)) {
                    *n += 1;
                }
            }
            EventDetail::LinkLatency {
                samples,
                p50_us,
                p99_us,
                max_us,
            } => self.link_round_trip.push(LinkRoundTrip {
                vehicle: e.vehicle.unwrap_or(u32::MAX),
                samples,
                p50_us,
                p99_us,
                max_us,
            }),
            EventDetail::Collision { .. } => self.collisions += 1,
            EventDetail::FaultDetected { detection } => self.detections.push(DetectionRecord {
                vehicle: e.vehicle.unwrap_or(u32::MAX),
                step: e.step,
                t: e.t,
                detection,
            }),
            EventDetail::StepLatency {
                steps,
                p50_us,
                p99_us,
                max_us,
            } => {
                self.step_latency = Some(StepLatencyMetrics {
                    steps,
                    p50_us,
                    p99_us,
                    max_us,
                })
            }
            _ => {}
        }
        Ok(())
    }
}

/// The metric windows of the scenario, compared with a tolerance of a small fraction of dt.
#[derive(Debug, Clone, Copy)]
struct Windows {
    tolerance: f64,
    disturbance: [f64; 2],
    path_departure: [f64; 2],
    observer_from: f64,
    observer_steady: [f64; 2],
}

impl Windows {
    fn within(&self, t: f64, window: [f64; 2]) -> bool {
        (window[0] - self.tolerance..=window[1] + self.tolerance).contains(&t)
    }

    fn at_or_after(&self, t: f64, from: f64) -> bool {
        t >= from - self.tolerance
    }

    fn in_disturbance_window(&self, t: f64) -> bool {
        self.within(t, self.disturbance)
    }

    /// k >= k_0 of (42): t >= `observer_from`.
    fn in_observer_steady_state(&self, t: f64) -> bool {
        self.at_or_after(t, self.observer_from)
    }
}

/// Index into the followers of vehicle `id` (1..=n).
fn follower_index(id: u32, n: usize) -> Option<usize> {
    usize::try_from(id).ok()?.checked_sub(1).filter(|&i| i < n)
}

/// The sums of (41) of one follower over a set of samples.
#[derive(Debug, Clone, Copy, Default)]
struct Sums {
    /// sum_k |e_x(k)| + |e_y(k)| [m].
    abs_xy: f64,
    /// sum_k |e_theta(k)| [rad].
    abs_theta: f64,
    /// sum_k e_x(k)^2 + e_y(k)^2 [m^2].
    sq_xy: f64,
    /// sum_k e_theta(k)^2 [rad^2].
    sq_theta: f64,
}

impl Sums {
    fn add(&mut self, e_x: f64, e_y: f64, e_theta: f64) {
        self.abs_xy += e_x.abs() + e_y.abs();
        self.abs_theta += e_theta.abs();
        self.sq_xy += e_x * e_x + e_y * e_y;
        self.sq_theta += e_theta * e_theta;
    }

    /// Eq. (41) over n followers and N samples each: `[e_xy^MAE, e_theta^MAE, e_xy^RMSE,
    /// e_theta^RMSE]` in m and rad, the RMSE as printed, `sum_i sqrt(sum_k e^2 / (n^2 N))`;
    /// zeros without samples.
    fn average41<'a>(followers: impl Iterator<Item = &'a Sums> + Clone, samples: u64) -> [f64; 4] {
        let n = followers.clone().count() as f64;
        let big_n = samples as f64;
        if n == 0.0 || big_n == 0.0 {
            return [0.0; 4];
        }
        let f = followers.clone();
        [
            f.clone().map(|s| s.abs_xy).sum::<f64>() / (n * big_n),
            f.clone().map(|s| s.abs_theta).sum::<f64>() / (n * big_n),
            f.clone()
                .map(|s| (s.sq_xy / (n * n * big_n)).sqrt())
                .sum::<f64>(),
            f.map(|s| (s.sq_theta / (n * n * big_n)).sqrt())
                .sum::<f64>(),
        ]
    }
}

/// The running sums of one follower.
struct FollowerAccumulator {
    id: u32,
    /// sum_k |e_x(k)| + |e_y(k)| [m].
    sum_abs_e_xy: f64,
    /// sum_k |e_theta(k)| [rad].
    sum_abs_e_theta: f64,
    /// sum_k e_x(k)^2 + e_y(k)^2 [m^2].
    sum_sq_e_xy: f64,
    /// sum_k e_theta(k)^2 [rad^2].
    sum_sq_e_theta: f64,
    /// The sums of (41) from t = [`SETTLED_FROM_S`] on.
    settled: Sums,
    /// max |e_x|, |e_y|, |e_theta| over the disturbance window [m, m, rad].
    peak: [f64; 3],
    /// Index of the leader-path segment nearest to this follower; only moves forward.
    path_segment: usize,
    /// [m]
    path_departure: f64,
    /// [m]
    path_departure_all: f64,
    /// The telemetry of the latest step, for the one-sample residual of (14).
    last_telemetry: Option<ObserverTelemetry>,
    /// lambda of (8) of this vehicle.
    lambda: f64,
    /// The plant's true disturbances of the latest step, for the true Delta of (10)-(12).
    truth_at: Option<TrueAt>,
    max_gamma_hat: Option<[f64; 3]>,
    /// [m]
    min_gap: f64,
    first_past_envelope: Option<EnvelopeExit>,
    /// Its e_xy has been within [`ENVELOPE_M`] (a start outside it is not leaving it).
    within_envelope: bool,
}

impl FollowerAccumulator {
    fn new(id: usize, lambda: f64) -> Self {
        Self {
            lambda,
            truth_at: None,
            id: u32::try_from(id).unwrap_or(u32::MAX),
            sum_abs_e_xy: 0.0,
            sum_abs_e_theta: 0.0,
            sum_sq_e_xy: 0.0,
            sum_sq_e_theta: 0.0,
            settled: Sums::default(),
            peak: [0.0; 3],
            path_segment: 0,
            path_departure: 0.0,
            path_departure_all: 0.0,
            last_telemetry: None,
            max_gamma_hat: None,
            min_gap: f64::INFINITY,
            first_past_envelope: None,
            within_envelope: false,
        }
    }

    fn push_error(&mut self, e_x: f64, e_y: f64, e_theta: f64, in_disturbance_window: bool) {
        self.sum_abs_e_xy += e_x.abs() + e_y.abs();
        self.sum_abs_e_theta += e_theta.abs();
        self.sum_sq_e_xy += e_x * e_x + e_y * e_y;
        self.sum_sq_e_theta += e_theta * e_theta;
        if in_disturbance_window {
            self.peak[0] = self.peak[0].max(e_x.abs());
            self.peak[1] = self.peak[1].max(e_y.abs());
            self.peak[2] = self.peak[2].max(e_theta.abs());
        }
    }
}

/// The leader's path so far: the polyline through its positions, extended backwards from the
/// first position by a ray along minus its initial heading.
struct LeaderPath {
    /// Distinct consecutive positions (a standing leader adds no zero-length segment).
    points: Vec<[f64; 2]>,
    /// Unit direction of the backward ray, -(cos theta_0, sin theta_0).
    backward: [f64; 2],
}

impl LeaderPath {
    fn push(&mut self, x: f64, y: f64, theta: f64) {
        if !(x.is_finite() && y.is_finite()) {
            return;
        }
        match self.points.last() {
            None if !theta.is_finite() => return,
            None => self.backward = [-theta.cos(), -theta.sin()],
            Some(last) if *last == [x, y] => return,
            Some(_) => {}
        }
        self.points.push([x, y]);
    }

    /// Distance from `q` to the path, None while the path is empty. `segment` is the caller's
    /// monotone pointer to the nearest segment: it advances while the next segment is at least
    /// as close (segment 0 also covers the backward ray), so following a vehicle costs O(1)
    /// amortized per step.
    fn distance(&self, q: [f64; 2], segment: &mut usize) -> Option<f64> {
        let first = *self.points.first()?;
        let segments = self.points.len() - 1;
        let candidate = |j: usize| {
            let to_segment = if j < segments {
                segment_distance(q, self.points[j], self.points[j + 1])
            } else {
                f64::INFINITY
            };
            if j == 0 {
                to_segment.min(ray_distance(q, first, self.backward))
            } else {
                to_segment
            }
        };
        let mut best = candidate(*segment);
        while *segment + 1 < segments {
            let next = candidate(*segment + 1);
            if next <= best {
                *segment += 1;
                best = next;
            } else {
                break;
            }
        }
        Some(best)
    }
}

fn point_distance(q: [f64; 2], p: [f64; 2]) -> f64 {
    (q[0] - p[0]).hypot(q[1] - p[1])
}

/// Distance from `q` to the segment `[a, b]` (a point if `a == b`).
fn segment_distance(q: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let ab = [b[0] - a[0], b[1] - a[1]];
    let aq = [q[0] - a[0], q[1] - a[1]];
    let length_sq = ab[0] * ab[0] + ab[1] * ab[1];
    if length_sq <= 0.0 {
        return point_distance(q, a);
    }
    let u = ((aq[0] * ab[0] + aq[1] * ab[1]) / length_sq).clamp(0.0, 1.0);
    point_distance(q, [a[0] + u * ab[0], a[1] + u * ab[1]])
}

/// Distance from `q` to the ray from `origin` along the unit vector `direction`.
fn ray_distance(q: [f64; 2], origin: [f64; 2], direction: [f64; 2]) -> f64 {
    let w = [q[0] - origin[0], q[1] - origin[1]];
    let along = w[0] * direction[0] + w[1] * direction[1];
    if along <= 0.0 {
        point_distance(q, origin)
    } else {
        (w[0] * direction[1] - w[1] * direction[0]).abs()
    }
}

mod estimation;
#[cfg(test)]
mod tests;
