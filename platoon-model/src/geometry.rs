//! Relative posture geometry of Section III: the target posture (2), the relative posture
//! errors (3), and the curvature estimate behind the circular arc angle alpha.
//!
//! Agents compute (3) from what their own sensor sees (the predecessor's pose in their body
//! frame, [`relative_errors_from_sensed`]); the plant computes the same errors from true global
//! postures ([`relative_errors`]) for the ground truth. A test pins that both agree.
//!
//! ```
//! use platoon_model::geometry::{arc_angle, target_posture, Posture};
//! // On a circle of radius 2 the target lies on the circle, at chord length l behind.
//! let (r, l) = (2.0_f64, 0.5);
//! let alpha = arc_angle(l, 1.0 / r);
//! let pred = Posture::new(r, 0.0, std::f64::consts::FRAC_PI_2); // CCW around the origin
//! let d = target_posture(&pred, l, alpha);
//! assert!(((d.x * d.x + d.y * d.y).sqrt() - r).abs() < 1e-12);
//! assert!((((d.x - pred.x).powi(2) + (d.y - pred.y).powi(2)).sqrt() - l).abs() < 1e-12);
//! ```

#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;
use nalgebra::{Rotation2, Vector2};
use serde::{Deserialize, Serialize};

/// A planar posture: position (m) and heading (rad).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Posture {
    pub x: f64,
    pub y: f64,
    pub theta: f64,
}

impl Posture {
    pub fn new(x: f64, y: f64, theta: f64) -> Self {
        Posture { x, y, theta }
    }

    fn position(&self) -> Vector2<f64> {
        Vector2::new(self.x, self.y)
    }
}

/// The predecessor's pose as measured by a follower's onboard sensor, in the follower's body
/// frame (x forward, y left).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(
    feature = "ipc",
    derive(ZeroCopySend),
    type_name("platoon.RelativePose.v1")
)]
pub struct RelativePose {
    pub x: f64,
    pub y: f64,
    pub theta: f64,
}

/// Relative posture errors (e_x, e_y, e_theta) of (3).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct RelativeErrors {
    pub e_x: f64,
    pub e_y: f64,
    pub e_theta: f64,
}

/// Wraps an angle to (-pi, pi].
pub fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    if a > -PI && a <= PI {
        return a;
    }
    let r = (a + PI).rem_euclid(TAU) - PI;
    if r == -PI {
        PI
    } else {
        r
    }
}

/// Largest |l kappa / 2| used in alpha: keeps l <= 2/|kappa| of (2) with a margin.
pub const MAX_HALF_CHORD_CURVATURE: f64 = 0.95;

fn half_chord(l: f64, kappa: f64) -> f64 {
    (0.5 * l * kappa).clamp(-MAX_HALF_CHORD_CURVATURE, MAX_HALF_CHORD_CURVATURE)
}

/// Circular arc angle of (2): `alpha = 2 atan(l kappa / sqrt(4 - l^2 kappa^2))`, which equals
/// `2 asin(l kappa / 2)`: the angle a chord of length l subtends on a circle of curvature kappa.
/// |l kappa / 2| is clamped to [`MAX_HALF_CHORD_CURVATURE`].
pub fn arc_angle(l: f64, kappa: f64) -> f64 {
    2.0 * half_chord(l, kappa).asin()
}

/// Time derivative of [`arc_angle`]: `alpha' = l kappa' / sqrt(1 - (l kappa / 2)^2)`.
pub fn arc_angle_rate(l: f64, kappa: f64, kappa_dot: f64) -> f64 {
    let h = half_chord(l, kappa);
    if (0.5 * l * kappa).abs() > MAX_HALF_CHORD_CURVATURE {
        return 0.0; // clamped: alpha does not move
    }
    l * kappa_dot / (1.0 - h * h).sqrt()
}

/// Target posture (2) behind `pred` at chord length `l` on its arc of angle `alpha`.
pub fn target_posture(pred: &Posture, l: f64, alpha: f64) -> Posture {
    let dir = pred.theta - 0.5 * alpha;
    Posture {
        x: pred.x - l * dir.cos(),
        y: pred.y - l * dir.sin(),
        theta: pred.theta - alpha,
    }
}

/// Relative posture errors (3) of `vehicle` with respect to `target`: the vehicle's offset from
/// the target expressed in the target's frame, and its heading error, wrapped to (-pi, pi].
pub fn relative_errors(vehicle: &Posture, target: &Posture) -> RelativeErrors {
    let r = Rotation2::new(-target.theta);
    let e = r * (vehicle.position() - target.position());
    RelativeErrors {
        e_x: e.x,
        e_y: e.y,
        e_theta: wrap_angle(vehicle.theta - target.theta),
    }
}

/// The pose of `other` as seen from `observer`'s body frame.
pub fn relative_pose(observer: &Posture, other: &Posture) -> RelativePose {
    let p = Rotation2::new(-observer.theta) * (other.position() - observer.position());
    RelativePose {
        x: p.x,
        y: p.y,
        theta: wrap_angle(other.theta - observer.theta),
    }
}

/// Relative posture errors (3) from the sensed pose of the predecessor alone: the follower
/// places itself at the origin of its own frame, so no global position is involved.
pub fn relative_errors_from_sensed(pred: &RelativePose, l: f64, alpha: f64) -> RelativeErrors {
    let pred = Posture::new(pred.x, pred.y, pred.theta);
    let target = target_posture(&pred, l, alpha);
    relative_errors(&Posture::default(), &target)
}

/// Bumper-to-bumper gap between a vehicle and its predecessor [m]: the distance of their
/// centres minus half of each one's length (centres on the platoon's path); below zero they
/// collide. Of two vehicles of length `l`, the centre distance minus `l` exactly.
pub fn bumper_gap(vehicle: &Posture, predecessor: &Posture, length: f64, pred_length: f64) -> f64 {
    (predecessor.position() - vehicle.position()).norm() - 0.5 * (length + pred_length)
}

/// Curvature `omega / v` of a path driven at speed `v` and yaw rate `omega`; 0 when the
/// vehicle (almost) stands still, where the path has no defined curvature.
pub fn path_curvature(v: f64, omega: f64) -> f64 {
    const V_MIN: f64 = 1e-3;
    if v.abs() < V_MIN {
        0.0
    } else {
        omega / v
    }
}

/// First-order low-pass `tau kappa_f' = kappa - kappa_f` on a path curvature, discretised
/// exactly for an input held over the sample. alpha and alpha-dot of (2), (3) and (7) are both
/// taken from its output, so that a chattering yaw rate is not differentiated raw.
///
/// Over n periods with the input held, the exact solution is
/// `kappa_f(t + n dt) = kappa + (kappa_f(t) - kappa) exp(-n dt / tau)`:
/// [`CurvatureFilter::update_over`] takes that step at once (after samples that did not come),
/// and equals n calls of [`CurvatureFilter::update`] with the same input up to rounding.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurvatureFilter {
    tau: f64,
    dt: f64,
    /// `1 - exp(-dt / tau)`, the gain of one period.
    gain: f64,
    value: f64,
    initialized: bool,
}

impl CurvatureFilter {
    pub fn new(tau: f64, dt: f64) -> Self {
        CurvatureFilter {
            tau,
            dt,
            gain: 1.0 - (-dt / tau).exp(),
            value: 0.0,
            initialized: false,
        }
    }

    /// Feeds the raw curvature of this sample; returns the filtered curvature and its rate.
    /// The first sample initialises the filter at rest (rate 0). One period since the last
    /// sample: [`CurvatureFilter::update_over`] of 1.
    pub fn update(&mut self, kappa: f64) -> (f64, f64) {
        self.update_over(kappa, 1)
    }

    /// Feeds the raw curvature of a sample `periods` control periods after the last one (more
    /// than 1 when samples were skipped), the input held over the whole interval: the gain is
    /// `1 - exp(-periods dt / tau)`, the exact solution over `periods dt`. Returns the
    /// filtered curvature and its rate, as [`CurvatureFilter::update`]; the first sample
    /// initialises the filter at rest whatever `periods` is, and 0 periods leave the value
    /// as it is.
    pub fn update_over(&mut self, kappa: f64, periods: u64) -> (f64, f64) {
        if !self.initialized {
            self.value = kappa;
            self.initialized = true;
            return (kappa, 0.0);
        }
        // one period: the gain computed in `new`, so that `update` keeps its bits
        let gain = match periods {
            1 => self.gain,
            0 => 0.0,
            n => 1.0 - (-(n as f64) * self.dt / self.tau).exp(),
        };
        self.value += gain * (kappa - self.value);
        (self.value, (kappa - self.value) / self.tau)
    }

    pub fn value(&self) -> f64 {
        self.value
    }

    /// Sets the filtered curvature (the linear analysis perturbs it).
    pub fn set_value(&mut self, value: f64) {
        self.value = value;
    }
}

// Tolerances: the 1e-12 to 1e-15 bounds are float error bounds of a few operations on values
// of order 1 (an ulp of 1 is 2.2e-16; sin, cos, atan2 and hypot are within an ulp or two), with
// 5 to 5000 ulps of room; none is copied from a run.
#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    #[test]
    fn arc_angle_equals_the_printed_atan_form() {
        let l: f64 = 0.5;
        for kappa in [-2.0f64, -0.7, 0.0, 0.1, 1.3, 3.0] {
            let printed = 2.0 * (l * kappa / (4.0 - l * l * kappa * kappa).sqrt()).atan();
            assert!(
                (arc_angle(l, kappa) - printed).abs() < 1e-14,
                "kappa {kappa}"
            );
        }
    }

    #[test]
    fn target_lies_on_the_predecessors_arc_at_chord_length_l_with_the_arc_tangent_heading() {
        // Predecessor drives a circle of radius r around c, counter-clockwise and clockwise.
        for (r, ccw) in [(2.0, true), (5.0, false), (0.4, true)] {
            let c = Vector2::new(1.5, -3.0);
            let l = 0.5;
            let kappa = if ccw { 1.0 / r } else { -1.0 / r };
            let alpha = arc_angle(l, kappa);
            for phi in [0.0, 0.7, 2.5, -1.9] {
                // position on the circle and tangent heading
                let p = c + r * Vector2::new(f64::cos(phi), f64::sin(phi));
                let theta = if ccw {
                    phi + FRAC_PI_2
                } else {
                    phi - FRAC_PI_2
                };
                let pred = Posture::new(p.x, p.y, theta);
                let d = target_posture(&pred, l, alpha);
                let dp = Vector2::new(d.x, d.y);
                assert!(((dp - c).norm() - r).abs() < 1e-12, "on the circle");
                assert!(((dp - p).norm() - l).abs() < 1e-12, "chord l");
                // behind the predecessor: the target is where the predecessor was a time
                // l_arc / v ago; its tangent heading there is theta_d of (2).
                let phi_d = (dp.y - c.y).atan2(dp.x - c.x);
                let tangent = if ccw {
                    phi_d + FRAC_PI_2
                } else {
                    phi_d - FRAC_PI_2
                };
                assert!(
                    wrap_angle(tangent - d.theta).abs() < 1e-12,
                    "tangent heading"
                );
                // and it is behind, not ahead: moving along the heading brings it closer
                let ahead = Vector2::new(f64::cos(d.theta), f64::sin(d.theta));
                assert!((p - dp).dot(&ahead) > 0.0);
            }
        }
    }

    #[test]
    fn straight_path_target_is_l_straight_behind() {
        let pred = Posture::new(3.0, 4.0, 0.3);
        let d = target_posture(&pred, 0.5, 0.0);
        assert!((d.x - (3.0 - 0.5 * 0.3f64.cos())).abs() < 1e-15);
        assert!((d.y - (4.0 - 0.5 * 0.3f64.sin())).abs() < 1e-15);
        assert_eq!(d.theta, 0.3);
    }

    fn rigid(p: &Posture, rot: f64, tx: f64, ty: f64) -> Posture {
        let v = Rotation2::new(rot) * Vector2::new(p.x, p.y);
        Posture::new(v.x + tx, v.y + ty, p.theta + rot)
    }

    #[test]
    fn relative_errors_are_invariant_under_a_rigid_motion_of_the_whole_scene() {
        let vehicle = Posture::new(0.3, -0.2, 0.1);
        let pred = Posture::new(0.9, 0.15, -0.25);
        let (l, alpha) = (0.5, 0.12);
        let e0 = relative_errors(&vehicle, &target_posture(&pred, l, alpha));
        for (rot, tx, ty) in [(1.0, 5.0, -2.0), (-2.7, -100.0, 40.0), (PI, 0.0, 0.0)] {
            let v = rigid(&vehicle, rot, tx, ty);
            let p = rigid(&pred, rot, tx, ty);
            let e = relative_errors(&v, &target_posture(&p, l, alpha));
            assert!((e.e_x - e0.e_x).abs() < 1e-12);
            assert!((e.e_y - e0.e_y).abs() < 1e-12);
            assert!((e.e_theta - e0.e_theta).abs() < 1e-12);
        }
    }

    #[test]
    fn errors_from_the_sensed_pose_equal_errors_from_global_postures() {
        let vehicle = Posture::new(10.3, -4.2, 2.9);
        let pred = Posture::new(10.9, -3.65, -3.05); // heading wraps across pi
        let (l, alpha) = (0.5, -0.2);
        let global = relative_errors(&vehicle, &target_posture(&pred, l, alpha));
        let sensed = relative_errors_from_sensed(&relative_pose(&vehicle, &pred), l, alpha);
        assert!((global.e_x - sensed.e_x).abs() < 1e-12);
        assert!((global.e_y - sensed.e_y).abs() < 1e-12);
        assert!((global.e_theta - sensed.e_theta).abs() < 1e-12);
    }

    #[test]
    fn a_vehicle_exactly_on_its_target_has_zero_error_and_known_offsets_map_to_the_target_frame() {
        let pred = Posture::new(2.0, 1.0, 0.8);
        let d = target_posture(&pred, 0.5, 0.1);
        let e = relative_errors(&d, &d);
        assert_eq!((e.e_x, e.e_y, e.e_theta), (0.0, 0.0, 0.0));
        // 0.1 m ahead of the target along its heading and 0.05 m to its left
        let (c, s) = (d.theta.cos(), d.theta.sin());
        let v = Posture::new(
            d.x + 0.1 * c - 0.05 * s,
            d.y + 0.1 * s + 0.05 * c,
            d.theta + 0.02,
        );
        let e = relative_errors(&v, &d);
        assert!((e.e_x - 0.1).abs() < 1e-12 && (e.e_y - 0.05).abs() < 1e-12);
        assert!((e.e_theta - 0.02).abs() < 1e-12);
    }

    #[test]
    fn arc_angle_rate_matches_a_finite_difference() {
        let l = 0.5;
        let (k, kd, h) = (0.6, 0.8, 1e-6);
        let fd = (arc_angle(l, k + kd * h) - arc_angle(l, k - kd * h)) / (2.0 * h);
        // central difference: truncation h^2 ~ 1e-12, rounding eps / h = 2e-10; 1e-8 is 50
        // times the larger
        assert!((arc_angle_rate(l, k, kd) - fd).abs() < 1e-8);
    }

    #[test]
    fn curvature_filter_step_response_is_first_order_with_time_constant_tau() {
        let (tau, dt) = (0.1, 0.001);
        let mut f = CurvatureFilter::new(tau, dt);
        f.update(0.0);
        let mut out = (0.0, 0.0);
        for _ in 0..100 {
            out = f.update(1.0);
        }
        // after t = tau: 1 - e^-1 exactly (exact discretisation of a held input)
        assert!((out.0 - (1.0 - (-1.0f64).exp())).abs() < 1e-12);
        // the rate is (input - output) / tau
        // the rate is 3.7 1/s, a quotient by tau = 0.1 of 100 steps' rounded products: 1e-9
        // is rounding with room (an error of one step, dt / tau = 1%, is 0.037)
        assert!((out.1 - (-1.0f64).exp() / tau).abs() < 1e-9);
    }

    #[test]
    fn curvature_filter_over_n_periods_is_n_single_periods_of_the_held_input_and_the_exact_solution(
    ) {
        // a stall of n - 1 skipped samples: one update over n periods of a held input is the
        // exact solution kappa + (v0 - kappa) exp(-n dt / tau), and n updates of one period
        // compose to it since exp(-dt / tau)^n = exp(-n dt / tau). Both differ only by the
        // rounding of n (at most 101) products on values of order 1: 1e-12 is over 40 ulps of
        // room per step. The unpropagated filter (one period per sample) is off by far more.
        let (tau, dt) = (0.1, 0.001);
        let (v0, kappa) = (0.3, -0.45);
        for n in [2u64, 6, 21, 51, 101] {
            let mut once = CurvatureFilter::new(tau, dt);
            once.update(v0);
            let (value, rate) = once.update_over(kappa, n);
            let mut stepped = CurvatureFilter::new(tau, dt);
            stepped.update(v0);
            let mut last = (0.0, 0.0);
            for _ in 0..n {
                last = stepped.update(kappa);
            }
            assert!(
                (value - last.0).abs() < 1e-12,
                "n {n}: {value} vs {}",
                last.0
            );
            // the rate is the difference divided by tau = 0.1: ten times the bound
            assert!((rate - last.1).abs() < 1e-11, "n {n}: {rate} vs {}", last.1);
            let exact = kappa + (v0 - kappa) * (-(n as f64) * dt / tau).exp();
            assert!((value - exact).abs() < 1e-12, "n {n}: {value} vs {exact}");
            // one period per sample (the old behaviour) is the n = 1 value: off by
            // (v0 - kappa) (exp(-dt/tau) - exp(-n dt/tau)), 0.0074 at n = 2 and more beyond
            let mut old = CurvatureFilter::new(tau, dt);
            old.update(v0);
            let (one, _) = old.update(kappa);
            assert!((one - exact).abs() > 7e-3, "n {n}");
        }
        // one period is `update`, bit for bit (recordings are compared by their bytes)
        let mut a = CurvatureFilter::new(tau, dt);
        let mut b = CurvatureFilter::new(tau, dt);
        for k in 0..50 {
            let x = 0.2 * (0.37 * k as f64).sin();
            assert_eq!(a.update(x), b.update_over(x, 1));
        }
        // the first sample initialises at rest whatever the interval; 0 periods hold
        let mut f = CurvatureFilter::new(tau, dt);
        assert_eq!(f.update_over(0.7, 9), (0.7, 0.0));
        assert_eq!(f.update_over(-0.2, 0).0, 0.7);
    }

    #[test]
    fn bumper_gap_is_centre_distance_minus_length_and_symmetric() {
        let a = Posture::new(1.0, 2.0, 0.3);
        let b = Posture::new(1.3, 2.4, -2.0);
        assert!((bumper_gap(&a, &b, 0.3, 0.3) - 0.2).abs() < 1e-12);
        assert_eq!(bumper_gap(&a, &b, 0.3, 0.3), bumper_gap(&b, &a, 0.3, 0.3));
        assert!(bumper_gap(&a, &b, 0.6, 0.6) < 0.0);
        // of equal lengths, exactly the centre distance minus the length
        for l in [0.1, 0.3, 0.35, 1.7] {
            let d = (b.position() - a.position()).norm();
            assert_eq!(bumper_gap(&a, &b, l, l), d - l);
        }
        // of unequal lengths, half of each: a 0.2 m car 0.5 m behind a 0.6 m one
        assert!((bumper_gap(&a, &b, 0.2, 0.6) - 0.1).abs() < 1e-12);
        assert_eq!(bumper_gap(&a, &b, 0.2, 0.6), bumper_gap(&a, &b, 0.6, 0.2));
    }

    #[test]
    fn wrap_angle_maps_into_half_open_interval() {
        assert_eq!(wrap_angle(PI), PI);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-15);
        assert!((wrap_angle(3.0 * PI + 0.1) - (-PI + 0.1)).abs() < 1e-12);
        assert!((wrap_angle(-7.0) - (-7.0 + 2.0 * PI)).abs() < 1e-12);
        assert_eq!(wrap_angle(0.5), 0.5);
    }
}
