//! The estimation errors of the disturbance observer, eq. (42) and Table 3: per follower and
//! step |Delta-tilde_pi(k)| = |Delta_pi(k) - Delta-hat_pi(k)|, against two forms of the lumped
//! disturbance Delta of (14):
//! - the residual of (14) from the agent's own telemetry, (e-bar(k+1) - e-bar(k))/dt - Gamma(k),
//!   which holds the derivative of the measurement noise ([`estimation_error`]);
//! - the true Delta of (10)-(12) from the plant's true disturbances (`/plant/disturbance`: delta
//!   of (7) and the rear vehicle's true error rates) and the agent's lambda, q and theta_pse
//!   ([`true_estimation_error`]).
//!
//! Then the vehicle average Delta-tilde_p(k) and its figures of Table 3.

use super::{ChannelEstimation, ObserverChannels, Windows, CM_PER_M};
use platoon_model::geometry::wrap_angle;
use platoon_model::lumped::lumped_disturbance;
use platoon_model::ObserverTelemetry;

/// |Delta-tilde_pi(k)| for p = x, y, theta [m/s, m/s, rad/s] from the telemetry of steps k and
/// k+1: the true lumped disturbance over the sample is the residual of eq. (14),
/// Delta_p(k) = (e-bar_p(k+1) - e-bar_p(k)) / dt - Gamma_p(k), and
/// Delta-tilde_pi(k) = Delta_p(k) - Delta-hat_p(k).
pub(crate) fn estimation_error(
    now: &ObserverTelemetry,
    next: &ObserverTelemetry,
    dt: f64,
) -> [f64; 3] {
    std::array::from_fn(|p| {
        let disturbance = (next.e_bar[p] - now.e_bar[p]) / dt - now.gamma[p];
        (disturbance - now.delta_hat[p]).abs()
    })
}

/// What the plant knew of follower i at step k: delta of (7) of i and the true error rates
/// (e-dot_x, e-dot_y) of (4)-(5) of its rear vehicle i+1 (zeros for the tail).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct TrueAt {
    pub(crate) step: u64,
    pub(crate) delta: [f64; 3],
    pub(crate) rear_rates: [f64; 2],
}

impl TrueAt {
    /// Of follower `i` (1..=n) from the plant rows of one step; None when the rows do not
    /// carry the true disturbances (a recording without `/plant/disturbance`).
    pub(crate) fn of_rows(rows: &[platoon_model::PlantRow], i: usize) -> Option<TrueAt> {
        let own = rows.get(i).filter(|r| r.disturbance.known != 0)?;
        let rear_rates = match rows.get(i + 1) {
            None => [0.0; 2],
            Some(r) if r.disturbance.known != 0 => [r.disturbance.e_dot[0], r.disturbance.e_dot[1]],
            Some(_) => return None,
        };
        Some(TrueAt {
            step: own.step,
            delta: own.disturbance.delta,
            rear_rates,
        })
    }
}

/// |Delta-tilde_pi(k)| [m/s, m/s, rad/s] against the true lumped disturbance of (10)-(12) at
/// t_k: Delta(k) from delta of (7) and the rear vehicle's true error rates (`truth`, of step
/// k), the vehicle's `lambda`, the q of (8) its agent had in effect at k (`now.q_coupling`), and
/// theta_pse-dot over the sample, wrap(theta_pse(k+1) - theta_pse(k)) / dt (the agent's own
/// variable, which the plant cannot know); Delta-tilde = Delta(k) - Delta-hat(k).
pub(crate) fn true_estimation_error(
    now: &ObserverTelemetry,
    next: &ObserverTelemetry,
    truth: &TrueAt,
    lambda: f64,
    dt: f64,
) -> [f64; 3] {
    let theta_pse_rate = wrap_angle(next.theta_pse - now.theta_pse) / dt;
    let disturbance = lumped_disturbance(
        lambda,
        now.q_coupling,
        &truth.delta,
        truth.rear_rates,
        theta_pse_rate,
    );
    std::array::from_fn(|p| (disturbance[p] - now.delta_hat[p]).abs())
}

/// Builds the vehicle-averaged estimation error series Delta-tilde_p(k).
pub(super) struct EstimationAccumulator {
    pub(super) received: bool,
    /// The step whose per-vehicle errors are still arriving.
    pending: Option<PendingStep>,
    series: Vec<EstimationSample>,
}

#[derive(Debug, Clone, Copy)]
struct PendingStep {
    step: u64,
    /// sum_i |Delta-tilde_pi(k)| [m/s, m/s, rad/s].
    sum_abs: [f64; 3],
    vehicles: u32,
}

/// Delta-tilde_p(k) = sum_i |Delta-tilde_pi(k)| / n [cm/s, cm/s, deg/s].
#[derive(Debug, Clone, Copy)]
struct EstimationSample {
    step: u64,
    value: [f64; 3],
}

impl EstimationAccumulator {
    pub(super) fn new(reserve: usize) -> Self {
        EstimationAccumulator {
            received: false,
            pending: None,
            series: Vec::with_capacity(reserve),
        }
    }

    /// Table 3 of the series, labelled `form`; None when no error was added.
    pub(super) fn finish(
        &mut self,
        form: &'static str,
        dt: f64,
        windows: &Windows,
    ) -> Option<ObserverChannels> {
        self.flush();
        self.received.then(|| {
            let channel = |p| channel_estimation(&self.series, p, dt, windows);
            ObserverChannels {
                form,
                x: channel(0),
                y: channel(1),
                theta: channel(2),
            }
        })
    }

    pub(super) fn add(&mut self, step: u64, abs_error: [f64; 3]) {
        self.received = true;
        if let Some(pending) = self.pending.as_mut().filter(|p| p.step == step) {
            for (sum, e) in pending.sum_abs.iter_mut().zip(abs_error) {
                *sum += e;
            }
            pending.vehicles += 1;
            return;
        }
        self.flush();
        self.pending = Some(PendingStep {
            step,
            sum_abs: abs_error,
            vehicles: 1,
        });
    }

    /// Closes the pending step. The average is over the followers that reported both k and
    /// k+1: n when every follower reports every step.
    fn flush(&mut self) {
        if let Some(pending) = self.pending.take() {
            let vehicles = f64::from(pending.vehicles);
            let [x, y, theta] = pending.sum_abs.map(|sum| sum / vehicles);
            self.series.push(EstimationSample {
                step: pending.step,
                value: [x * CM_PER_M, y * CM_PER_M, theta.to_degrees()],
            });
        }
    }
}

/// Eq. (42) and the transient figures of Table 3 for channel `p` of the series.
fn channel_estimation(
    series: &[EstimationSample],
    p: usize,
    dt: f64,
    windows: &Windows,
) -> ChannelEstimation {
    let samples = move || series.iter().map(move |s| (s.step as f64 * dt, s.value[p]));

    // sigma_p over the steady interval: the settling band is 3 sigma_p.
    let steady = move || {
        samples()
            .filter(move |&(t, _)| windows.within(t, windows.observer_steady))
            .map(|(_, value)| value)
    };
    let steady_count = steady().count();
    let band = (steady_count > 0).then(|| {
        let count = steady_count as f64;
        let mean = steady().sum::<f64>() / count;
        let variance = steady().map(|v| (v - mean) * (v - mean)).sum::<f64>() / count;
        3.0 * variance.sqrt()
    });

    let mut sum_abs = 0.0;
    let mut sum_sq = 0.0;
    let mut count = 0_u64;
    let mut peak = 0.0_f64;
    let mut settled_since = None;
    for (t, value) in samples() {
        let magnitude = value.abs();
        if windows.in_observer_steady_state(t) {
            sum_abs += magnitude;
            sum_sq += magnitude * magnitude;
            count += 1;
        } else {
            peak = peak.max(magnitude);
            if let Some(band) = band {
                if magnitude <= band {
                    settled_since.get_or_insert(t);
                } else {
                    settled_since = None;
                }
            }
        }
    }
    let (mae, rmse) = if count > 0 {
        let count = count as f64;
        (sum_abs / count, (sum_sq / count).sqrt())
    } else {
        (0.0, 0.0)
    };
    ChannelEstimation {
        mae,
        rmse,
        peak,
        settling_time_s: settled_since,
    }
}
