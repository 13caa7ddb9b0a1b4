//! [`RunSeries`]: the sink that keeps what the figures of a run show, and the [`Marker`]s of
//! its events.

use platoon_model::sink::{SinkError, StepSink, StepView};
use platoon_model::{Event, EventDetail, FaultKind, Mode, ObserverTelemetry, Scenario};
use plotters::prelude::RGBColor;

use super::MAX_SAMPLES;
use crate::metrics::{estimation_error, true_estimation_error, TrueAt, CM_PER_M};

/// The modes in which the plant stops a vehicle: its curves are drawn off scale from then on.
const STOPPING: [Mode; 3] = [Mode::Hold, Mode::Brake, Mode::Standstill];

/// What a marker on the time axes stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MarkerKind {
    Fault,
    ModeChange,
    Collision,
}

impl MarkerKind {
    pub(crate) fn label(self) -> &'static str {
        match self {
            MarkerKind::Fault => "fault",
            MarkerKind::ModeChange => "mode change",
            MarkerKind::Collision => "collision, divergence",
        }
    }

    /// The kind's name in `events.csv`.
    pub(crate) fn name(self) -> &'static str {
        match self {
            MarkerKind::Fault => "fault",
            MarkerKind::ModeChange => "mode_change",
            MarkerKind::Collision => "collision",
        }
    }

    /// Colours no vehicle curve has ([`super::color`] leaves out red and grey).
    pub(crate) fn color(self) -> RGBColor {
        match self {
            MarkerKind::Fault => RGBColor(214, 39, 40),
            MarkerKind::ModeChange => RGBColor(110, 110, 110),
            MarkerKind::Collision => RGBColor(0, 0, 0),
        }
    }

    /// Mode changes are dashed (there are many, and they sit under the faults that cause
    /// them).
    pub(crate) fn dashed(self) -> bool {
        self == MarkerKind::ModeChange
    }
}

/// An event drawn on the time axes, with its short label (`kill 3`, `3 brake`,
/// `collision 1-2`).
#[derive(Debug, Clone, PartialEq)]
pub struct Marker {
    pub t: f64,
    pub kind: MarkerKind,
    /// The vehicle concerned, if any.
    pub vehicle: Option<u32>,
    pub label: String,
    /// The `diverged` event (the run stopped there).
    pub diverged: bool,
}

impl Marker {
    /// The marker of an event that the figures show, if it is one.
    pub fn of(e: &Event) -> Option<Marker> {
        let v = e.vehicle.map_or(String::new(), |v| v.to_string());
        let with_v = |what: &str| {
            if v.is_empty() {
                what.to_string()
            } else {
                format!("{v} {what}")
            }
        };
        let (kind, label) = match &e.detail {
            EventDetail::FaultApplied { fault, .. } => (
                MarkerKind::Fault,
                format!("{} {v}", fault.name()).trim().to_string(),
            ),
            EventDetail::FaultEnded { fault, .. } => (
                MarkerKind::Fault,
                format!("{} {v} end", fault.name()).replace("  ", " "),
            ),
            EventDetail::FaultDetected { .. } => (MarkerKind::Fault, with_v("silent")),
            EventDetail::Recovered { .. } => (MarkerKind::Fault, with_v("back")),
            EventDetail::RestartFailed { .. } => (MarkerKind::Fault, with_v("restart failed")),
            EventDetail::ModeEntered { mode } => (MarkerKind::ModeChange, with_v(mode.name())),
            EventDetail::ModeLeft { mode, .. } => (
                MarkerKind::ModeChange,
                with_v(&format!("{} end", mode.name())),
            ),
            EventDetail::Collision { .. } => {
                let label = match e.vehicle {
                    Some(v) if v > 0 => format!("collision {}-{v}", v - 1),
                    _ => with_v("collision"),
                };
                (MarkerKind::Collision, label)
            }
            EventDetail::Diverged {} => (MarkerKind::Collision, "diverged".to_string()),
            _ => return None,
        };
        Some(Marker {
            t: e.t,
            kind,
            vehicle: e.vehicle,
            label,
            diverged: matches!(e.detail, EventDetail::Diverged {}),
        })
    }
}

/// The time series of one run that the figures show (module docs).
#[derive(Debug, Clone)]
pub struct RunSeries {
    /// The run's name in legends and titles (the method in overlays).
    pub label: String,
    pub(crate) dt: f64,
    stride: u64,
    followers: usize,
    pub(crate) disturbance_window: [f64; 2],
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
    /// Per vehicle 0..=n: the intervals `[from, to)` [s] in which it was stopped (a kill not
    /// yet restarted, or the plant's hold, brake or standstill mode); `to` is infinite while
    /// it still is.
    pub stopped: Vec<Vec<[f64; 2]>>,
    /// Per vehicle: the stopping modes it is in, and whether it was killed.
    stop_state: Vec<(Vec<Mode>, bool)>,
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
            stopped: vec![Vec::new(); n + 1],
            stop_state: vec![(Vec::new(), false); n + 1],
            last_telemetry: vec![None; n + 1],
            last_truth: vec![None; n + 1],
            lambda: (0..=n).map(|i| scenario.gains_of(i).lambda).collect(),
            estimation_slot: None,
        }
    }

    pub fn followers(&self) -> usize {
        self.followers
    }

    /// Whether a `diverged` event ended the run.
    pub fn diverged(&self) -> bool {
        self.markers.iter().any(|m| m.diverged)
    }

    /// Updates the stopped intervals of `v` with an event of it at `t`.
    fn stop_event(&mut self, v: usize, t: f64, detail: &EventDetail) {
        let Some((modes, killed)) = self.stop_state.get_mut(v) else {
            return;
        };
        let before = !modes.is_empty() || *killed;
        match *detail {
            EventDetail::FaultApplied {
                fault: FaultKind::Kill,
                ..
            } => *killed = true,
            EventDetail::FaultApplied {
                fault: FaultKind::Restart,
                ..
            }
            | EventDetail::Recovered { .. } => *killed = false,
            EventDetail::ModeEntered { mode } if STOPPING.contains(&mode) => {
                if !modes.contains(&mode) {
                    modes.push(mode);
                }
            }
            EventDetail::ModeLeft { mode, .. } => modes.retain(|m| *m != mode),
            _ => return,
        }
        let after = !modes.is_empty() || *killed;
        let intervals = &mut self.stopped[v];
        if !before && after {
            intervals.push([t, f64::INFINITY]);
        } else if before && !after {
            if let Some(last) = intervals.last_mut() {
                last[1] = t;
            }
        }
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
        let vehicle = e.vehicle.map(|v| v as usize);
        if let Some(v) = vehicle {
            self.stop_event(v, e.t, &e.detail);
        }
        if let Some(marker) = Marker::of(e) {
            self.markers.push(marker);
        }
        Ok(())
    }
}
