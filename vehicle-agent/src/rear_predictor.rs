//! The rear neighbour's errors (3) carried from its newest beacon to the current step
//! ([`RearPredictor`], the `predicted` neighbour information).

use platoon_model::geometry::{arc_angle, arc_angle_rate, path_curvature, CurvatureFilter};
use platoon_model::Beacon;

/// The rear neighbour's errors (3) carried from its newest beacon to the current step with the
/// kinematics (4)-(6) (no disturbance), integrated over the beacon's age: a vehicle knows its
/// own motion since then (its speed, its commands, and the alpha of (2) its rear neighbour
/// takes from them), and the rear neighbour's speed and angular velocity from the beacon.
/// With i the own vehicle and r = i + 1:
/// `e_x' = v_r cos e_theta + (omega_i - alpha') e_y - v_i cos alpha - l (omega_i - alpha'/2) sin(alpha/2)`,
/// `e_y' = v_r sin e_theta + (alpha' - omega_i) e_x - v_i sin alpha + l (omega_i - alpha'/2) cos(alpha/2)`,
/// `e_theta' = omega_r - omega_i + alpha'` (forward Euler over each control period).
#[derive(Debug, Clone)]
pub struct RearPredictor {
    h: f64,
    look_ahead: f64,
    /// The own motion per step: (step, v, omega, alpha, alpha-dot), oldest first.
    history: std::collections::VecDeque<(u64, f64, f64, f64, f64)>,
    capacity: usize,
    /// The curvature filter the rear neighbour runs on this vehicle's (v, omega).
    curvature: CurvatureFilter,
    curvature_tau: f64,
}

impl RearPredictor {
    pub fn new(h: f64, look_ahead: f64, curvature_tau: f64, window: u32) -> Self {
        let capacity = window as usize + 2;
        RearPredictor {
            h,
            look_ahead,
            history: std::collections::VecDeque::with_capacity(capacity),
            capacity,
            curvature: CurvatureFilter::new(curvature_tau, h),
            curvature_tau,
        }
    }

    /// Records the own motion over the period that starts at `step`.
    pub fn record(&mut self, step: u64, v: f64, omega: f64) {
        let (kappa, kappa_dot) = self.curvature.update(path_curvature(v, omega));
        let l = self.look_ahead;
        let entry = (
            step,
            v,
            omega,
            arc_angle(l, kappa),
            arc_angle_rate(l, kappa, kappa_dot),
        );
        if self.history.len() == self.capacity {
            self.history.pop_front();
        }
        self.history.push_back(entry);
    }

    /// The errors of the rear neighbour's beacon `b` carried to step `k`.
    pub fn predict(&self, b: &Beacon, k: u64) -> (f64, f64) {
        let from = b.sent_after().max(0) as u64;
        let (mut ex, mut ey, mut et) = (b.e_x, b.e_y, b.e_theta);
        let l = self.look_ahead;
        for &(step, v, w, a, ad) in &self.history {
            if step < from || step >= k {
                continue;
            }
            let m = w - 0.5 * ad;
            let dx = b.v * et.cos() + (w - ad) * ey - v * a.cos() - l * m * (0.5 * a).sin();
            let dy = b.v * et.sin() + (ad - w) * ex - v * a.sin() + l * m * (0.5 * a).cos();
            let dt = b.omega - w + ad;
            ex += self.h * dx;
            ey += self.h * dy;
            et += self.h * dt;
        }
        (ex, ey)
    }

    pub fn reset(&mut self) {
        self.history.clear();
        self.curvature = CurvatureFilter::new(self.curvature_tau, self.h);
    }
}
