//! The relative posture error dynamics of Section III-B as functions of the quantities they are
//! written in: Phi and delta of (7), the error rates (4)-(6), and the lumped kinematic
//! disturbances Delta of (10)-(12), which are the Delta_p of (14) that the observer (15)-(20)
//! estimates. A controller evaluates Phi from what it measures; the plant evaluates all of
//! them from the true states and the injected disturbances (`/plant/disturbance`).

use crate::geometry::RelativeErrors;

/// The known terms Phi_x, Phi_y, Phi_theta of (7).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Phi {
    pub x: f64,
    pub y: f64,
    pub theta: f64,
}

/// Phi of (7) from the predecessor's speed and angular velocity, alpha, alpha-dot and the
/// relative errors:
/// - Phi_x = (omega - alpha') e_y - v cos(alpha) - l (omega - alpha'/2) sin(alpha/2)
/// - Phi_y = (alpha' - omega) e_x - v sin(alpha) + l (omega - alpha'/2) cos(alpha/2)
/// - Phi_theta = -omega + alpha'
pub fn phi(
    v_pred: f64,
    omega_pred: f64,
    alpha: f64,
    alpha_dot: f64,
    l: f64,
    e: &RelativeErrors,
) -> Phi {
    let w = omega_pred - 0.5 * alpha_dot;
    Phi {
        x: (omega_pred - alpha_dot) * e.e_y - v_pred * alpha.cos() - l * w * (0.5 * alpha).sin(),
        y: (alpha_dot - omega_pred) * e.e_x - v_pred * alpha.sin() + l * w * (0.5 * alpha).cos(),
        theta: -omega_pred + alpha_dot,
    }
}

/// The disturbances delta_v, delta_omega of (1) acting on one vehicle at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SpeedDisturbance {
    pub delta_v: f64,
    pub delta_omega: f64,
}

/// `[delta_x, delta_y, delta_theta]` of (7) of a follower with errors `e`, look-ahead `l` and
/// arc angle `alpha`, from its own disturbances and its predecessor's:
/// - delta_x = delta_omega,i-1 (e_y - l sin(alpha/2)) + delta_v,i cos e_theta - delta_v,i-1 cos alpha
/// - delta_y = delta_omega,i-1 (l cos(alpha/2) - e_x) + delta_v,i sin e_theta - delta_v,i-1 sin alpha
/// - delta_theta = delta_omega,i - delta_omega,i-1
pub fn deltas(
    l: f64,
    alpha: f64,
    e: &RelativeErrors,
    own: SpeedDisturbance,
    pred: SpeedDisturbance,
) -> [f64; 3] {
    let (half_sin, half_cos) = (0.5 * alpha).sin_cos();
    [
        pred.delta_omega * (e.e_y - l * half_sin) + own.delta_v * e.e_theta.cos()
            - pred.delta_v * alpha.cos(),
        pred.delta_omega * (l * half_cos - e.e_x) + own.delta_v * e.e_theta.sin()
            - pred.delta_v * alpha.sin(),
        own.delta_omega - pred.delta_omega,
    ]
}

/// The error rates of (4)-(6), their last lines: `e-dot = (v cos e_theta + Phi_x + delta_x,
/// v sin e_theta + Phi_y + delta_y, omega + Phi_theta + delta_theta)`, with the follower's
/// speed `v` and angular velocity `omega` (the input of (1), without delta_omega).
pub fn error_rates(
    v: f64,
    omega: f64,
    e: &RelativeErrors,
    phi: &Phi,
    delta: &[f64; 3],
) -> [f64; 3] {
    [
        v * e.e_theta.cos() + phi.x + delta[0],
        v * e.e_theta.sin() + phi.y + delta[1],
        omega + phi.theta + delta[2],
    ]
}

/// The lumped kinematic disturbances of (10)-(12), Delta_p of (14):
/// `Delta_x = lambda delta_x - q e-dot_x,i+1`, `Delta_y = lambda delta_y - q e-dot_y,i+1`,
/// `Delta_theta = delta_theta - theta_pse-dot`, from delta of (7), the rear vehicle's error
/// rates `(e-dot_x,i+1, e-dot_y,i+1)` of (4)-(5) (q = 0 at the tail) and the pseudo heading's
/// rate.
pub fn lumped_disturbance(
    lambda: f64,
    q: f64,
    delta: &[f64; 3],
    rear_rates: [f64; 2],
    theta_pse_rate: f64,
) -> [f64; 3] {
    [
        lambda * delta[0] - q * rear_rates[0],
        lambda * delta[1] - q * rear_rates[1],
        delta[2] - theta_pse_rate,
    ]
}

// Tolerances: 1e-15 is the rounding of the few products of values of order 1 (an ulp of 1 is
// 2.2e-16); every expected value is worked by hand in the comment above it.
#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, what: &str) {
        assert!((a - b).abs() < 1e-15, "{what}: {a} vs {b}");
    }

    #[test]
    fn eq_7_deltas_on_a_straight_line_at_the_target() {
        // alpha = 0, e = 0: delta_x = delta_v,i - delta_v,i-1, delta_y = l delta_omega,i-1,
        // delta_theta = delta_omega,i - delta_omega,i-1.
        let e = RelativeErrors::default();
        let own = SpeedDisturbance {
            delta_v: 0.05,
            delta_omega: 0.02,
        };
        let pred = SpeedDisturbance {
            delta_v: 0.01,
            delta_omega: -0.1,
        };
        let d = deltas(0.5, 0.0, &e, own, pred);
        close(d[0], 0.04, "delta_x");
        close(d[1], -0.05, "delta_y");
        close(d[2], 0.12, "delta_theta");
    }

    #[test]
    fn eq_7_deltas_at_a_generic_point_have_every_term() {
        // alpha = pi/3 (sin(alpha/2) = 1/2, cos(alpha/2) = sqrt(3)/2, cos alpha = 1/2,
        // sin alpha = sqrt(3)/2), e = (0.1, 0.2, pi/2), l = 0.5, own delta_v = 0.3,
        // delta_omega = 0.7, predecessor's 0.4 and 0.6:
        // delta_x = 0.6 (0.2 - 0.25) + 0.3 * 0 - 0.4 * 0.5 = -0.03 - 0.2 = -0.23
        // delta_y = 0.6 (0.25 sqrt(3) - 0.1) + 0.3 * 1 - 0.4 * sqrt(3)/2
        //         = 0.15 sqrt(3) - 0.06 + 0.3 - 0.2 sqrt(3) = 0.24 - 0.05 sqrt(3)
        // delta_theta = 0.7 - 0.6 = 0.1
        let e = RelativeErrors {
            e_x: 0.1,
            e_y: 0.2,
            e_theta: std::f64::consts::FRAC_PI_2,
        };
        let own = SpeedDisturbance {
            delta_v: 0.3,
            delta_omega: 0.7,
        };
        let pred = SpeedDisturbance {
            delta_v: 0.4,
            delta_omega: 0.6,
        };
        let d = deltas(0.5, std::f64::consts::FRAC_PI_3, &e, own, pred);
        close(d[0], -0.23, "delta_x");
        close(d[1], 0.24 - 0.05 * 3f64.sqrt(), "delta_y");
        assert!((d[2] - 0.1).abs() < 1e-15, "delta_theta {}", d[2]);
    }

    #[test]
    fn eq_10_to_12_lumped_disturbance_of_a_constant_speed_disturbance() {
        // A constant delta_v = 0.05 m/s on follower i only, straight line, at its target:
        // delta = (0.05, 0, 0). The rear vehicle (delta_v,i+1 = 0) then sees its predecessor
        // pull away at e-dot_x,i+1 = -0.05 (its delta_x = -delta_v,i). With lambda = 0.99,
        // q = 1, theta_pse-dot = 0.01:
        // Delta_x = 0.99 * 0.05 - 1 * (-0.05) = 0.0995, Delta_y = 0, Delta_theta = -0.01.
        let e = RelativeErrors::default();
        let none = SpeedDisturbance::default();
        let own = SpeedDisturbance {
            delta_v: 0.05,
            delta_omega: 0.0,
        };
        let delta = deltas(0.5, 0.0, &e, own, none);
        let rear_delta = deltas(0.5, 0.0, &e, none, own);
        // both at v = 3 behind a predecessor at 3: Phi_x = -3, Phi_y = 0.5 * 0 = 0
        let p = phi(3.0, 0.0, 0.0, 0.0, 0.5, &e);
        let rear = error_rates(3.0, 0.0, &e, &p, &rear_delta);
        close(rear[0], -0.05, "e-dot_x,i+1");
        close(rear[1], 0.0, "e-dot_y,i+1");
        let d = lumped_disturbance(0.99, 1.0, &delta, [rear[0], rear[1]], 0.01);
        close(d[0], 0.0995, "Delta_x");
        close(d[1], 0.0, "Delta_y");
        close(d[2], -0.01, "Delta_theta");
        // at the tail (q = 0) only lambda delta_x is left
        let tail = lumped_disturbance(0.99, 0.0, &delta, [rear[0], rear[1]], 0.0);
        close(tail[0], 0.0495, "Delta_x at the tail");
    }
}
