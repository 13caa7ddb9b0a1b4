//! The control laws behind one trait, [`PlatoonController`], and the pieces they share:
//! Phi of (7), the coupled errors (8), the robust term of (22)/(28) and the pseudo variables
//! (24).

use crate::observer::Aismdob;
use platoon_model::geometry::{wrap_angle, RelativeErrors};
use platoon_model::{
    ControllerSpec, Discretisation, LookAheadGains, ObserverTelemetry, ProposedGains, SmcGains,
};

pub use platoon_model::lumped::{phi, Phi};

/// Coupled relative spacing error (8): `lambda e_i - q e_i+1` (q = 0 at the tail).
pub fn coupled_error(lambda: f64, q: f64, own: f64, rear: f64) -> f64 {
    lambda * own - q * rear
}

/// The matrix Q of (37), `e-bar = Q e` for the stacked errors of n followers (Remark 4).
pub fn coupling_matrix(n: usize, lambda: f64, q: f64) -> nalgebra::DMatrix<f64> {
    nalgebra::DMatrix::from_fn(n, n, |i, j| {
        if i == j {
            lambda
        } else if j == i + 1 {
            -q
        } else {
            0.0
        }
    })
}

/// The gain from the coupled errors to the errors of a platoon of n followers, the infinity
/// norm of Q^-1 of (37): `||Q^-1||_inf = (1 / lambda) sum_{j=0}^{n-1} (q / lambda)^j` (its
/// first row; Q^-1 has `(1 / lambda) (q / lambda)^(j-i)` above the diagonal). With Theorem 2's
/// 0 < lambda <= q it grows with n (linearly at q = lambda, geometrically beyond: 6.22 at 6
/// followers, 90.3 at 64 with lambda = 0.99, q = 1), so residual coupled errors at the rear
/// reach the front summed over the string; with q < lambda it stays at most 1 / (lambda - q)
/// whatever n (docs/studies.md, "Long platoons").
pub fn coupling_gain(n: usize, lambda: f64, q: f64) -> f64 {
    (0..n).map(|j| (q / lambda).powi(j as i32)).sum::<f64>() / lambda
}

/// The time-varying term `exp(-varsigma t)` of the robust terms of (22) and (28), held at or
/// above `floor` (`controller.proposed.decay_floor`; 0 = as printed). The small-signal gain of
/// each robust term, `k + kbar^2 / decay` ([`robust_term`] at e -> 0), grows like
/// `exp(varsigma t)` as printed; with a floor it stops at `k + kbar^2 / floor` from
/// `t = ln(1 / floor) / varsigma` on. As printed, the coupled platoon of paper-sim loses
/// stability once varsigma t reaches about 4 (docs/studies.md, "Long runs").
pub fn robust_decay(varsigma: f64, t: f64, floor: f64) -> f64 {
    (-varsigma * t).exp().max(floor)
}

/// The robust term `k e + kbar^2 e / (|e| kbar + exp(-varsigma t))` of (22) and (28) (with
/// the sign left to the caller); `decay` is exp(-varsigma t), floored by [`robust_decay`].
pub fn robust_term(k: f64, kbar: f64, e: f64, decay: f64) -> f64 {
    k * e + kbar * kbar * e / (e.abs() * kbar + decay)
}

/// Pseudo longitudinal velocity and heading of (24):
/// `v_pse = (X cos e_theta + Y sin e_theta) / lambda`, `theta_pse = atan2(Y, X)`.
pub fn pseudo_variables(x: f64, y: f64, e_theta: f64, lambda: f64) -> (f64, f64) {
    ((x * e_theta.cos() + y * e_theta.sin()) / lambda, y.atan2(x))
}

/// The u line of (28), `u = -k e - kbar^2 e / (|e| kbar + decay)`, applied to the velocity
/// error e-bar-v, either as printed or by backward Euler of e-bar-v' = u: the implicit form
/// solves `e+ (1 + h k) + h kbar^2 e+ / (|e+| kbar + decay) = e` for e+ (a quadratic in |e+|,
/// root with the sign of e) and returns `(e+ - e) / h`. Its small-signal gain
/// k + kbar^2 / decay reaches ~2950 1/s at t = 20 s with Table 1's gains (4050 1/s at the
/// default floor of [`robust_decay`]), where the explicit form alternates in sign every sample
/// (period-2 chatter) once h exceeds 2 / gain.
pub fn velocity_input(k: f64, kbar: f64, e: f64, decay: f64, h: f64, d: Discretisation) -> f64 {
    match d {
        Discretisation::Explicit => -robust_term(k, kbar, e, decay),
        Discretisation::Implicit => {
            let m = e.abs();
            let a = (1.0 + h * k) * kbar;
            let b = (1.0 + h * k) * decay + h * kbar * kbar - m * kbar;
            let c = m * decay;
            let disc = (b * b + 4.0 * a * c).sqrt();
            let root = if b >= 0.0 {
                if b + disc == 0.0 {
                    0.0
                } else {
                    2.0 * c / (b + disc)
                }
            } else {
                (-b + disc) / (2.0 * a)
            };
            let e_next = root.copysign(e);
            (e_next - e) / h
        }
    }
}

/// Everything a follower's law needs at one step, formed from its own sensor and its
/// neighbours' beacons (no global position).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FollowerStep {
    pub t: f64,
    /// Own odometry speed.
    pub v: f64,
    /// Relative posture errors (3).
    pub e: RelativeErrors,
    /// Coupled spacing errors (8).
    pub e_bar_x: f64,
    pub e_bar_y: f64,
    pub phi: Phi,
    /// Phi of (7) as the X, Y lines of (22) feed it forward: `phi` in the paper's method;
    /// with `controller.variant = "leader_speed"`, Phi of (7) with the virtual leader's speed
    /// v_0(t) in place of v_i-1 ([`phi`] of v_0, omega_i-1, alpha, alpha-dot).
    pub phi_feedforward: Phi,
    pub v_pred: f64,
    pub omega_pred: f64,
    pub alpha_dot: f64,
}

/// What a law commands: the inputs of (1) and its internals for telemetry.
///
/// Make one with [`Command::new`], which refuses a value that is not finite and names it (a
/// NaN or an infinity would reach the plant and end the run far from where it was made). The
/// fields stay public for the laws that take a command apart; a law of your own that builds
/// `Command { u, omega }` itself is run as it is, and the follower says once on stderr when it
/// returns a value that is not finite.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Command {
    /// The acceleration input u of (1) [m/s^2].
    pub u: f64,
    /// The angular velocity omega of (1) [rad/s].
    pub omega: f64,
}

/// A [`Command`] field that is not finite, with its value.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum NonFiniteCommand {
    #[error("Command.u is not finite: {0}")]
    U(f64),
    #[error("Command.omega is not finite: {0}")]
    Omega(f64),
}

impl Command {
    /// The command of `u` and `omega`, both finite; else the first that is not.
    ///
    /// ```
    /// use vehicle_agent::{Command, NonFiniteCommand};
    /// assert_eq!(Command::new(0.5, -0.1), Ok(Command { u: 0.5, omega: -0.1 }));
    /// let e = Command::new(0.5, f64::NAN).unwrap_err();
    /// assert!(matches!(e, NonFiniteCommand::Omega(_)));
    /// assert_eq!(e.to_string(), "Command.omega is not finite: NaN");
    /// ```
    pub fn new(u: f64, omega: f64) -> Result<Command, NonFiniteCommand> {
        if !u.is_finite() {
            Err(NonFiniteCommand::U(u))
        } else if !omega.is_finite() {
            Err(NonFiniteCommand::Omega(omega))
        } else {
            Ok(Command { u, omega })
        }
    }

    /// This command if both its fields are finite ([`Command::new`] of them).
    pub fn checked(self) -> Result<Command, NonFiniteCommand> {
        Command::new(self.u, self.omega)
    }
}

/// A follower's platoon control law. One implementation per method of the paper.
pub trait PlatoonController {
    /// Computes this step's command; fills the law's fields of `telemetry`.
    fn control(&mut self, step: &FollowerStep, telemetry: &mut ObserverTelemetry) -> Command;

    /// The plant held your last command over `extra_periods` more control periods: that many
    /// samples were skipped (the agent was starved or stopped for less than
    /// `degraded.reinit_after`), and the next [`PlatoonController::control`] comes
    /// `(1 + extra_periods) h` after the last one, not h. Called just before that `control`,
    /// never with 0 (not after a gap that re-initialised the agent, which starts from a copy
    /// of the law as constructed, and not while the stop-and-go law of the `low_speed` mode
    /// had the command). A law with memory integrated per period (an observer, a filter) can
    /// carry it over the gap here; the default does nothing. The built-in proposed law and C1
    /// propagate their AISMDOBs of (15)-(20) with Gamma of (13)-(14) and Delta-hat held
    /// ([`Aismdob::propagate`]).
    fn propagate(&mut self, _extra_periods: u64) {}
}

/// Proposed method (AISMDOB (15)-(20), (22), (24), (28)); with `adaptive = false`, C1.
#[derive(Debug, Clone)]
pub struct ProposedLaw {
    gains: ProposedGains,
    lambda: f64,
    h: f64,
    observers: [Aismdob; 3],
}

impl ProposedLaw {
    pub fn new(spec: &ControllerSpec, adaptive: bool, h: f64) -> Self {
        let obs = Aismdob::new(&spec.observer, adaptive, h);
        ProposedLaw {
            gains: spec.proposed.clone(),
            lambda: spec.lambda,
            h,
            observers: [obs.clone(), obs.clone(), obs],
        }
    }
}

impl ProposedLaw {
    /// The three channels' observers (x, y, theta) of (15)-(20).
    pub fn observers(&self) -> &[Aismdob; 3] {
        &self.observers
    }

    pub fn observers_mut(&mut self) -> &mut [Aismdob; 3] {
        &mut self.observers
    }
}

impl PlatoonController for ProposedLaw {
    fn control(&mut self, k: &FollowerStep, tm: &mut ObserverTelemetry) -> Command {
        let g = &self.gains;
        let lambda = self.lambda;
        // exp(-varsigma t) of (22) and (28), floored (`decay_floor`)
        let decay = robust_decay(g.varsigma, k.t, g.decay_floor);
        // Algorithm 1, steps 3-6, in causal order: x, y observers -> X, Y -> theta_pse ->
        // e-bar-theta -> theta observer -> omega.
        let dx = self.observers[0].estimate(k.e_bar_x, k.t);
        let dy = self.observers[1].estimate(k.e_bar_y, k.t);
        // (22), feeding forward Phi of the variant (the paper's: `phi_feedforward = phi`)
        let ff = &k.phi_feedforward;
        let x = -robust_term(g.k_x, g.kbar_x, k.e_bar_x, decay) - lambda * ff.x - dx;
        let y = -robust_term(g.k_y, g.kbar_y, k.e_bar_y, decay) - lambda * ff.y - dy;
        // (24), (9)
        let (v_pse, theta_pse) = pseudo_variables(x, y, k.e.e_theta, lambda);
        let e_bar_theta = wrap_angle(k.e.e_theta - theta_pse);
        let dth = self.observers[2].estimate(e_bar_theta, k.t);
        // (28)
        let se = e_bar_theta.sin();
        let omega = -g.k_theta * se
            - g.kbar_theta * g.kbar_theta * se / (se.abs() * g.kbar_theta + decay)
            - k.phi.theta
            - dth;
        let e_v = k.v - v_pse;
        let u = velocity_input(g.k_v, g.kbar_v, e_v, decay, self.h, g.u_discretisation);
        // Gamma of (13) for the observers' next prediction (15)
        let gamma = [
            lambda * k.v * k.e.e_theta.cos() + lambda * k.phi.x,
            lambda * k.v * k.e.e_theta.sin() + lambda * k.phi.y,
            omega + k.phi.theta,
        ];
        for (p, obs) in self.observers.iter_mut().enumerate() {
            let st = obs.state();
            tm.delta_hat[p] = st.delta_hat;
            tm.gamma_hat[p] = st.gamma_hat;
            tm.s[p] = st.s;
            tm.s_bar[p] = st.s_bar;
            obs.advance(gamma[p]);
        }
        tm.e_bar = [k.e_bar_x, k.e_bar_y, e_bar_theta];
        tm.gamma = gamma;
        tm.v_pse = v_pse;
        tm.theta_pse = theta_pse;
        Command { u, omega }
    }

    /// The three observers of (15)-(20) over the skipped periods, Gamma of (13) and
    /// Delta-hat held ([`Aismdob::propagate`]).
    fn propagate(&mut self, extra_periods: u64) {
        for obs in &mut self.observers {
            obs.propagate(extra_periods);
        }
    }
}

fn sat(x: f64) -> f64 {
    x.clamp(-1.0, 1.0)
}

/// SMC law (39) on the coupled errors (C2), without observer; with alpha = 0 and q = 0 it is
/// the previous-vehicle following of ref. [26] (Fig. 4a). The velocity command v_pse of (24)
/// is tracked by a speed loop `u = k (v_pse - v)` (C2 commands velocities, Section V-A).
#[derive(Debug, Clone)]
pub struct SmcLaw {
    gains: SmcGains,
    lambda: f64,
    servo: f64,
}

impl SmcLaw {
    pub fn new(spec: &ControllerSpec) -> Self {
        SmcLaw {
            gains: spec.c2.clone(),
            lambda: spec.lambda,
            servo: spec.velocity_servo_gain,
        }
    }
}

impl PlatoonController for SmcLaw {
    fn control(&mut self, k: &FollowerStep, tm: &mut ObserverTelemetry) -> Command {
        let g = &self.gains;
        let lambda = self.lambda;
        // (39), first line
        let x = -g.a * (k.e_bar_x / g.a).tanh() - g.a_bar * sat(k.e_bar_x / g.d) - lambda * k.phi.x;
        let y = -g.a * (k.e_bar_y / g.a).tanh() - g.a_bar * sat(k.e_bar_y / g.d) - lambda * k.phi.y;
        let (v_pse, theta_pse) = pseudo_variables(x, y, k.e.e_theta, lambda);
        let e_bar_theta = wrap_angle(k.e.e_theta - theta_pse);
        // (39), second line
        let omega = -k.phi.theta - g.b * e_bar_theta.sin() - g.b_bar * sat(e_bar_theta / g.d);
        let u = self.servo * (v_pse - k.v);
        tm.e_bar = [k.e_bar_x, k.e_bar_y, e_bar_theta];
        tm.gamma = [
            lambda * k.v * k.e.e_theta.cos() + lambda * k.phi.x,
            lambda * k.v * k.e.e_theta.sin() + lambda * k.phi.y,
            omega + k.phi.theta,
        ];
        tm.v_pse = v_pse;
        tm.theta_pse = theta_pse;
        Command { u, omega }
    }
}

/// Extended look-ahead tracking (C3, ref. [24]): the target posture (2) is tracked with
/// Kanayama's kinematic law, uncoupled and without observer. With the target's error in the
/// follower's frame, `x_e = -(e_x cos e_theta + e_y sin e_theta)`,
/// `y_e = e_x sin e_theta - e_y cos e_theta`, `theta_e = -e_theta`, and the target moving at
/// the predecessor's speed v_r with heading rate omega_r = omega_pred - alpha-dot:
/// `v_cmd = v_r cos theta_e + k_x x_e`, `omega = omega_r + v_r (k_y y_e + k_theta sin theta_e)`,
/// and a speed loop `u = k (v_cmd - v)`.
#[derive(Debug, Clone)]
pub struct LookAheadLaw {
    gains: LookAheadGains,
    servo: f64,
}

impl LookAheadLaw {
    pub fn new(spec: &ControllerSpec) -> Self {
        LookAheadLaw {
            gains: spec.c3.clone(),
            servo: spec.velocity_servo_gain,
        }
    }
}

impl PlatoonController for LookAheadLaw {
    fn control(&mut self, k: &FollowerStep, tm: &mut ObserverTelemetry) -> Command {
        let g = &self.gains;
        let (c, s) = (k.e.e_theta.cos(), k.e.e_theta.sin());
        let x_e = -(k.e.e_x * c + k.e.e_y * s);
        let y_e = k.e.e_x * s - k.e.e_y * c;
        let theta_e = -k.e.e_theta;
        let v_r = k.v_pred;
        let omega_r = k.omega_pred - k.alpha_dot;
        let v_cmd = v_r * theta_e.cos() + g.k_x * x_e;
        let omega = omega_r + v_r * (g.k_y * y_e + g.k_theta * theta_e.sin());
        tm.e_bar = [k.e_bar_x, k.e_bar_y, k.e.e_theta];
        tm.v_pse = v_cmd;
        Command {
            u: self.servo * (v_cmd - k.v),
            omega,
        }
    }
}

/// Gain on the distance to the target point of the stop-and-go law [1/s^2].
const STOP_AND_GO_GAP_GAIN: f64 = 25.0;
/// Gain on the speed difference of the stop-and-go law [1/s]: with the gap gain, a critically
/// damped spacing loop at 5 rad/s.
const STOP_AND_GO_SPEED_GAIN: f64 = 10.0;
/// Largest path curvature the stop-and-go law steers [1/m].
const STOP_AND_GO_MAX_CURVATURE: f64 = 2.0;

/// The stop-and-go law of the `low_speed` degraded mode (ours, not the paper's): behind a
/// predecessor that is stopping, keep the target point l straight behind it and never turn on
/// the spot. With the predecessor at `p` in the own body frame (heading `theta_r`), the target
/// point is `t = p - l (cos theta_r, sin theta_r)`; then
/// `u = k_gap t_x + k_speed (v_pred cos theta_r - v)`, bounded by `max_accel` and by not
/// reversing within the sample `h`, and `omega = v kappa` with the pure-pursuit curvature
/// `kappa = 2 t_y / |t|^2` toward the target while it is ahead (0 once passed), bounded.
/// Without any measurement of the predecessor it brakes.
pub fn stop_and_go(
    predecessor: Option<&platoon_model::geometry::RelativePose>,
    look_ahead: f64,
    v: f64,
    v_pred: f64,
    h: f64,
    max_accel: f64,
) -> Command {
    let no_reverse = -v.max(0.0) / h;
    let Some(p) = predecessor else {
        return Command {
            u: (-max_accel).max(no_reverse),
            omega: 0.0,
        };
    };
    let (tx, ty) = (
        p.x - look_ahead * p.theta.cos(),
        p.y - look_ahead * p.theta.sin(),
    );
    let u = STOP_AND_GO_GAP_GAIN * tx + STOP_AND_GO_SPEED_GAIN * (v_pred * p.theta.cos() - v);
    let u = u.clamp(-max_accel, max_accel).max(no_reverse);
    let d2 = tx * tx + ty * ty;
    let kappa = if tx > 0.0 && d2 > 0.0 {
        (2.0 * ty / d2).clamp(-STOP_AND_GO_MAX_CURVATURE, STOP_AND_GO_MAX_CURVATURE)
    } else {
        0.0
    };
    Command {
        u,
        omega: v.max(0.0) * kappa,
    }
}

#[cfg(test)]
mod equation_tests;

// Tolerances of 1e-15 to 1e-10 below are float error bounds (an ulp of 1 is 2.2e-16) of the
// few operations between the code's value and the hand-computed one, with room; where a bound
// is a statistic or copied from a run, its reason is written next to it.
#[cfg(test)]
mod tests {
    use super::*;
    use platoon_model::geometry::{relative_errors, target_posture, Posture};

    #[test]
    fn a_command_is_made_of_finite_values_only_and_the_error_names_the_field() {
        assert_eq!(
            Command::new(1.5, -0.25),
            Ok(Command {
                u: 1.5,
                omega: -0.25
            })
        );
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let e = Command::new(bad, 0.0).unwrap_err();
            assert!(matches!(e, NonFiniteCommand::U(_)), "{e:?}");
            assert!(
                e.to_string().starts_with("Command.u is not finite: "),
                "{e}"
            );
            let e = Command::new(0.0, bad).unwrap_err();
            assert!(matches!(e, NonFiniteCommand::Omega(_)), "{e:?}");
            assert!(
                e.to_string().starts_with("Command.omega is not finite: "),
                "{e}"
            );
            assert!(Command { u: 1.0, omega: bad }.checked().is_err());
        }
        assert_eq!(
            Command::new(f64::INFINITY, f64::NAN)
                .unwrap_err()
                .to_string(),
            "Command.u is not finite: inf"
        );
        assert!(Command::default().checked().is_ok());
    }

    /// e of (3) for a follower and predecessor moving with constant inputs from given poses,
    /// with an arbitrary smooth alpha(t).
    fn errors_at(t: f64, alpha: &dyn Fn(f64) -> f64) -> RelativeErrors {
        // predecessor: v = 2.5, omega = 0.4 (circle) from (1, 2, 0.3)
        let (vp, wp) = (2.5, 0.4);
        let th_p = 0.3 + wp * t;
        let pred = Posture::new(
            1.0 + vp / wp * (th_p.sin() - 0.3f64.sin()),
            2.0 - vp / wp * (th_p.cos() - 0.3f64.cos()),
            th_p,
        );
        // follower: v = 2.0, omega = -0.2 from (0.2, 1.5, 0.1)
        let (vf, wf) = (2.0, -0.2);
        let th_f = 0.1 + wf * t;
        let me = Posture::new(
            0.2 + vf / wf * (th_f.sin() - 0.1f64.sin()),
            1.5 - vf / wf * (th_f.cos() - 0.1f64.cos()),
            th_f,
        );
        relative_errors(&me, &target_posture(&pred, 0.5, alpha(t)))
    }

    #[test]
    fn phi_of_eq_7_gives_the_derivative_of_the_relative_errors_of_eq_3() {
        // (4)-(6) without disturbances: e' = (v cos e_theta + Phi_x, v sin e_theta + Phi_y,
        // omega + Phi_theta), for any alpha(t), here a time-varying one.
        let alpha = |t: f64| 0.1 + 0.05 * (3.0 * t).sin();
        let alpha_dot = |t: f64| 0.15 * (3.0 * t).cos();
        for t in [0.0, 0.4, 1.3] {
            let h = 1e-6;
            let (a, b) = (errors_at(t - h, &alpha), errors_at(t + h, &alpha));
            let fd = [
                (b.e_x - a.e_x) / (2.0 * h),
                (b.e_y - a.e_y) / (2.0 * h),
                (b.e_theta - a.e_theta) / (2.0 * h),
            ];
            let e = errors_at(t, &alpha);
            let p = phi(2.5, 0.4, alpha(t), alpha_dot(t), 0.5, &e);
            let model = [
                2.0 * e.e_theta.cos() + p.x,
                2.0 * e.e_theta.sin() + p.y,
                -0.2 + p.theta,
            ];
            for j in 0..3 {
                // central difference at h = 1e-6: truncation h^2 / 6 |e^(3)| ~ 1e-12, rounding
                // eps |e| / h ~ 2e-10; measured up to 5.2e-10. The bound (was 1e-6) is 1e-8.
                assert!(
                    (fd[j] - model[j]).abs() < 1e-8,
                    "t {t} row {j}: {} vs {}",
                    fd[j],
                    model[j]
                );
            }
        }
    }

    #[test]
    fn coupling_matrix_of_eq_37_is_invertible_and_matches_eq_8() {
        let (n, lambda, q) = (6, 0.99, 1.0);
        let qm = coupling_matrix(n, lambda, q);
        // upper bidiagonal: det = lambda^n, never 0 for lambda > 0
        assert!((qm.determinant() - lambda.powi(n as i32)).abs() < 1e-12);
        // the per-vehicle form (8) with q = 0 at the tail is Q e
        let e = nalgebra::DVector::from_vec(vec![0.1, -0.2, 0.05, 0.3, -0.1, 0.02]);
        let e_bar = &qm * &e;
        for i in 0..n {
            let rear = if i + 1 < n { e[i + 1] } else { 0.0 };
            let q_i = if i + 1 < n { q } else { 0.0 };
            assert!((e_bar[i] - coupled_error(lambda, q_i, e[i], rear)).abs() < 1e-15);
        }
        // Q^-1 has the closed form (1/lambda) (q/lambda)^(j-i) above the diagonal
        let inv = qm.clone().try_inverse().expect("invertible");
        for i in 0..n {
            for j in 0..n {
                let expected = if j >= i {
                    (q / lambda).powi((j - i) as i32) / lambda
                } else {
                    0.0
                };
                assert!((inv[(i, j)] - expected).abs() < 1e-12);
            }
        }
        // Theorem 2: e-bar_i = 0 for i < n forces e_i+1 / e_i = lambda / q (<= 1)
        let mut e_bar = nalgebra::DVector::zeros(n);
        e_bar[n - 1] = lambda * 0.01;
        let e = inv * e_bar;
        for i in 0..n - 1 {
            assert!((e[i + 1] / e[i] - lambda / q).abs() < 1e-12);
        }
    }

    #[test]
    fn coupling_gain_is_the_infinity_norm_of_q_inverse_of_eq_37_and_grows_with_n_iff_q_ge_lambda() {
        for (lambda, q) in [(0.99, 1.0), (0.99, 0.5), (0.7, 0.7), (0.93, 1.07)] {
            for n in [1, 2, 6, 16, 64] {
                let inv = coupling_matrix(n, lambda, q)
                    .try_inverse()
                    .expect("invertible");
                let norm = (0..n)
                    .map(|i| (0..n).map(|j| inv[(i, j)].abs()).sum::<f64>())
                    .fold(0.0, f64::max);
                let g = coupling_gain(n, lambda, q);
                assert!(
                    (g - norm).abs() <= 1e-9 * norm,
                    "{lambda} {q} {n}: {g} vs {norm}"
                );
            }
        }
        // the paper's lambda = 0.99, q = 1: 6.22 at 6 followers, 90.3 at 64
        assert!((coupling_gain(6, 0.99, 1.0) - 6.2157).abs() < 1e-3);
        assert!((coupling_gain(64, 0.99, 1.0) - 90.26).abs() < 0.01);
        // q = lambda: n / lambda; q < lambda: at most 1 / (lambda - q) for every n
        assert!((coupling_gain(64, 0.7, 0.7) - 64.0 / 0.7).abs() < 1e-9);
        for n in [6, 64, 1000] {
            assert!(coupling_gain(n, 0.99, 0.5) <= (1.0 + 1e-12) / (0.99 - 0.5));
        }
    }

    #[test]
    fn pseudo_variables_of_eq_24_zero_the_residuals_xi_of_eq_26() {
        for (x, y) in [(2.9, 0.1), (-0.5, 1.2), (3.0, -0.7)] {
            let lambda = 0.99;
            let (v_pse, th) = pseudo_variables(x, y, 0.0, lambda);
            // atan2 property: X sin theta_pse = Y cos theta_pse
            assert!((x * th.sin() - y * th.cos()).abs() < 1e-12);
            // with e_theta = theta_pse and v = v_pse, lambda v (cos, sin) e_theta = (X, Y)
            let (v2, _) = pseudo_variables(x, y, th, lambda);
            assert!((lambda * v2 * th.cos() - x).abs() < 1e-12);
            assert!((lambda * v2 * th.sin() - y).abs() < 1e-12);
            // at e_theta = 0 the pseudo speed is the projection of (X, Y) / lambda on the
            // vehicle's axis: X / lambda
            assert!((v_pse - x / lambda).abs() < 1e-12);
        }
    }

    #[test]
    fn implicit_velocity_input_solves_the_backward_euler_equation_and_tends_to_eq_28() {
        let (k, kbar, decay) = (50.0, 20.0, (-0.1f64 * 20.0).exp());
        for e in [-0.3, -1e-4, 0.0, 2e-5, 0.01, 1.5] {
            for h in [0.001, 0.005] {
                let u = velocity_input(k, kbar, e, decay, h, Discretisation::Implicit);
                let e_next = e + h * u;
                let residual = e_next + h * robust_term(k, kbar, e_next, decay) - e;
                assert!(residual.abs() < 1e-12, "e {e} h {h}: residual {residual}");
                // never overshoots through zero: no period-2 chatter
                assert!(e_next * e >= 0.0 && e_next.abs() <= e.abs());
            }
            let u_fine = velocity_input(k, kbar, e, decay, 1e-9, Discretisation::Implicit);
            let u_explicit = velocity_input(k, kbar, e, decay, 1e-9, Discretisation::Explicit);
            // measured up to 6.7e-7 relative (h = 1e-9 against gains up to kbar^2 / eps =
            // 4e5 1/s); the bound is 15 times that
            assert!((u_fine - u_explicit).abs() <= 1e-5 * (1.0 + u_explicit.abs()));
        }
    }

    #[test]
    fn explicit_velocity_input_chatters_where_the_implicit_one_does_not() {
        // e' = u at h = 1 ms and t = 20 s: the explicit loop gain exceeds 2
        let (k, kbar, decay, h) = (50.0, 20.0, (-2.0f64).exp(), 0.001);
        let run = |d| {
            let mut e: f64 = 1e-4;
            let mut flips = 0;
            for _ in 0..50 {
                let next = e + h * velocity_input(k, kbar, e, decay, h, d);
                if next * e < 0.0 {
                    flips += 1;
                }
                e = next;
            }
            flips
        };
        assert!(run(Discretisation::Explicit) > 40);
        assert_eq!(run(Discretisation::Implicit), 0);
    }

    /// Small-signal gain of the robust term of (22)/(28) at the origin, from its values.
    fn gain_at_origin(k: f64, kbar: f64, decay: f64) -> f64 {
        let e = 1e-12;
        (robust_term(k, kbar, e, decay) - robust_term(k, kbar, -e, decay)) / (2.0 * e)
    }

    #[test]
    fn robust_decay_is_exp_minus_varsigma_t_down_to_the_floor_and_the_floor_after() {
        let varsigma = 0.1;
        // as printed (floor 0): exp(-varsigma t) at every t
        for t in [0.0, 20.0, 50.0, 200.0, 600.0] {
            assert_eq!(robust_decay(varsigma, t, 0.0), (-varsigma * t).exp());
        }
        // with a floor: the same up to t_f = ln(1 / floor) / varsigma, the floor after
        let floor: f64 = 0.1;
        let t_f = (1.0 / floor).ln() / varsigma; // 23.03 s
        for t in [0.0, 10.0, 20.0, t_f - 0.01] {
            assert_eq!(robust_decay(varsigma, t, floor), (-varsigma * t).exp());
        }
        for t in [t_f + 0.01, 50.0, 600.0, 1e6] {
            assert_eq!(robust_decay(varsigma, t, floor), floor);
        }
        // the gain k + kbar^2 / decay grows until t_f, then stays at k + kbar^2 / floor
        let (k, kbar) = (1.5, 0.5);
        let mut last = 0.0;
        for i in 0..=600 {
            let t = i as f64;
            let g = gain_at_origin(k, kbar, robust_decay(varsigma, t, floor));
            let expected = k + kbar * kbar / (-varsigma * t).exp().max(floor);
            // gain_at_origin is a difference quotient at e = 1e-12: measured up to 3.1e-12
            // relative (at the floor's gain). The bound (was 1e-9) is 1e-10, 30 times that.
            assert!(
                (g - expected).abs() <= 1e-10 * expected,
                "t {t}: {g} vs {expected}"
            );
            assert!(g >= last && g <= k + kbar * kbar / floor * (1.0 + 1e-12));
            last = g;
        }
        // measured 1.25e-11 (the difference quotient as above); the bound is 80 times that
        assert!((last - (k + kbar * kbar / floor)).abs() < 1e-9);
        // as printed it does not stop: 0.25 e^5 + 1.5 = 38.6 1/s at t = 50 s
        let literal = gain_at_origin(k, kbar, robust_decay(varsigma, 50.0, 0.0));
        // measured 2.8e-9 of 38.6 (the difference quotient); the bound (was 1e-6) is 1e-7
        assert!((literal - (1.5 + 0.25 * 5f64.exp())).abs() < 1e-7);
    }

    #[test]
    fn the_default_decay_floor_leaves_the_papers_20_s_untouched_and_bounds_every_gain() {
        let s = platoon_model::Scenario::paper_sim();
        let g = &s.controller.proposed;
        // the floor binds only after the paper's 20 s: Table 2 is computed with exp(-varsigma t)
        for i in 0..=20_000 {
            let t = i as f64 * 1e-3;
            assert_eq!(
                robust_decay(g.varsigma, t, g.decay_floor),
                (-g.varsigma * t).exp()
            );
        }
        // and it holds kbar^2 / decay of the x, y, theta lines (22), (28) at 2.5 1/s, a factor
        // 4 below where the literal law loses stability (kbar^2 e^(varsigma t) ~ 11-18 1/s,
        // varsigma t ~ 3.8-4.3; docs/studies.md, "Long runs")
        for kbar in [g.kbar_x, g.kbar_y, g.kbar_theta] {
            assert!(kbar * kbar / g.decay_floor <= 0.25 * 3.8f64.exp() / 4.0);
        }
    }

    /// A follower's first step at time `t` (the observers start with Delta-hat = 0, so the
    /// command depends on t only through exp(-varsigma t)).
    fn first_command(decay_floor: f64, t: f64) -> Command {
        let mut spec = platoon_model::Scenario::paper_sim().controller;
        spec.proposed.decay_floor = decay_floor;
        let mut law = ProposedLaw::new(&spec, true, 0.001);
        let e = RelativeErrors {
            e_x: 0.004,
            e_y: -0.003,
            e_theta: 0.002,
        };
        let step = FollowerStep {
            t,
            v: 2.9,
            e,
            e_bar_x: 0.99 * e.e_x - 0.001,
            e_bar_y: 0.99 * e.e_y + 0.002,
            phi: phi(3.0, 0.1, 0.02, 0.0, 0.5, &e),
            phi_feedforward: phi(3.0, 0.1, 0.02, 0.0, 0.5, &e),
            v_pred: 3.0,
            omega_pred: 0.1,
            alpha_dot: 0.0,
        };
        law.control(&step, &mut ObserverTelemetry::default())
    }

    #[test]
    fn the_decay_floor_stops_the_x_y_theta_and_u_lines_of_eq_22_and_28_from_growing() {
        // past t = 23 s every line uses the floor: the same command at 30, 100 and 300 s
        let floored = first_command(0.1, 30.0);
        for t in [100.0, 300.0] {
            assert_eq!(first_command(0.1, t), floored, "t {t}");
        }
        // and it is (22), (24), (9), (28) with decay = 0.1, computed here by hand
        let spec = platoon_model::Scenario::paper_sim().controller;
        let g = &spec.proposed;
        let e = RelativeErrors {
            e_x: 0.004,
            e_y: -0.003,
            e_theta: 0.002,
        };
        let p = phi(3.0, 0.1, 0.02, 0.0, 0.5, &e);
        let (ebx, eby) = (0.99 * e.e_x - 0.001, 0.99 * e.e_y + 0.002);
        let x = -(g.k_x * ebx + g.kbar_x.powi(2) * ebx / (ebx.abs() * g.kbar_x + 0.1)) - 0.99 * p.x;
        let y = -(g.k_y * eby + g.kbar_y.powi(2) * eby / (eby.abs() * g.kbar_y + 0.1)) - 0.99 * p.y;
        let v_pse = (x * e.e_theta.cos() + y * e.e_theta.sin()) / 0.99;
        let se = (e.e_theta - y.atan2(x)).sin();
        let omega =
            -g.k_theta * se - g.kbar_theta.powi(2) * se / (se.abs() * g.kbar_theta + 0.1) - p.theta;
        let u = velocity_input(g.k_v, g.kbar_v, 2.9 - v_pse, 0.1, 0.001, g.u_discretisation);
        assert!(
            (floored.omega - omega).abs() < 1e-12,
            "{} vs {omega}",
            floored.omega
        );
        // measured: both equal to the last bit (the hand computation repeats the law's
        // operations in order); 1e-12 (u's was 1e-9) leaves room for a reordering only
        assert!((floored.u - u).abs() < 1e-12, "{} vs {u}", floored.u);
        // as printed (floor 0) both u and omega keep changing with t
        let (a, b) = (first_command(0.0, 30.0), first_command(0.0, 100.0));
        assert!((a.u - b.u).abs() > 1e-3 && (a.omega - b.omega).abs() > 1e-3);
    }

    #[test]
    fn stop_and_go_stops_behind_a_stopping_predecessor_without_turning_or_reversing() {
        use platoon_model::geometry::RelativePose;
        // the predecessor brakes at 3 m/s^2 from 3 m/s on a straight line; the follower
        // starts on its target, 0.5 m behind, at the same speed
        let (h, l, decel) = (0.001, 0.5, 3.0);
        let (mut xp, mut vp) = (0.5, 3.0);
        let (mut x, mut v) = (0.0, 3.0);
        let mut closest = f64::INFINITY;
        for _ in 0..4000 {
            let p = RelativePose {
                x: xp - x,
                y: 0.0,
                theta: 0.0,
            };
            let c = stop_and_go(Some(&p), l, v, vp, h, 2.0 * decel);
            assert_eq!(c.omega, 0.0);
            v += c.u * h;
            assert!(v >= -1e-12, "reversed: {v}");
            x += v * h;
            let a = if vp > 0.0 { -decel } else { 0.0 };
            vp = (vp + a * h).max(0.0);
            xp += vp * h;
            closest = closest.min(xp - x);
        }
        // measured exactly 0 (the law brakes to v = 0 and holds); the bound (was 1e-6) is 1e-12
        assert!(v.abs() < 1e-12, "still moving at {v}");
        // the spacing loop (5 rad/s) lags a braking of a by about a / 25 s^-2 = 0.12 m; it
        // ends there, since it never reverses
        let stopped = xp - x;
        assert!(
            (l - 0.15..=l + 0.01).contains(&stopped),
            "stopped {stopped} m behind"
        );
        assert!(closest > l - 0.15, "came within {closest} m");
        // a target to the left, ahead: it steers left, proportionally to its speed
        let p = RelativePose {
            x: 1.5,
            y: 0.2,
            theta: 0.0,
        };
        let c = stop_and_go(Some(&p), l, 1.0, 1.0, h, 6.0);
        assert!(c.omega > 0.0 && c.omega <= STOP_AND_GO_MAX_CURVATURE);
        let at_rest = stop_and_go(Some(&p), l, 0.0, 0.0, h, 6.0);
        assert_eq!(at_rest.omega, 0.0, "no turning on the spot");
        // a target behind (too close): straight braking
        let close = RelativePose { x: 0.3, ..p };
        let c = stop_and_go(Some(&close), l, 1.0, 0.0, h, 6.0);
        assert!(c.u < 0.0 && c.omega == 0.0);
        // no measurement at all: brake
        assert!(stop_and_go(None, l, 2.0, 2.0, h, 6.0).u < 0.0);
    }

    #[test]
    fn robust_term_satisfies_the_bound_of_eq_32() {
        // -kbar^2 e^2 / (|e| kbar + eps) < -kbar |e| + eps
        for e in [-1.0, -0.01, 0.0, 1e-5, 0.3] {
            for (kbar, eps) in [(0.5, 0.1), (20.0, 1e-3)] {
                let lhs = -(robust_term(0.0, kbar, e, eps) * e);
                assert!(lhs < -kbar * f64::abs(e) + eps);
            }
        }
    }
}
