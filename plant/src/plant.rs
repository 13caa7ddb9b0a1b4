//! The platoon's physics ([`Plant`]): the true states of the leader and the n followers under
//! eq. (1), integrated with RK4 ([`rk4_step`]) while each vehicle's control is held over the
//! sample; what the onboard sensors measure; the ground truth, and when it has diverged
//! ([`truth_diverged`]).

use crate::disturbance::VehicleDisturbances;
use crate::noise::{self, SensorNoise};
use platoon_model::geometry::{
    arc_angle, arc_angle_rate, path_curvature, relative_errors, relative_pose, target_posture,
    CurvatureFilter, Posture, RelativeErrors,
};
use platoon_model::lumped::{deltas, error_rates, phi, SpeedDisturbance};
use platoon_model::{
    Control, ErrorTruth, FaultSchedule, Scenario, SensorSample, TrueDisturbance, TruthAlpha,
    TruthSample, VehicleTruth,
};

/// Largest |error| [m] before a run is declared diverged.
pub const DIVERGENCE_LIMIT_M: f64 = 1.0e3;

/// True when the ground truth holds a non-finite state, or an error beyond
/// [`DIVERGENCE_LIMIT_M`]: the run has diverged (every mode stops there).
pub fn truth_diverged(truth: &TruthSample) -> bool {
    truth
        .vehicles
        .iter()
        .any(|v| !(v.x.is_finite() && v.y.is_finite() && v.theta.is_finite() && v.v.is_finite()))
        || truth.errors.iter().any(|e| {
            !(e.e_x.abs() <= DIVERGENCE_LIMIT_M
                && e.e_y.abs() <= DIVERGENCE_LIMIT_M
                && e.e_theta.is_finite())
        })
}

/// State of one vehicle in (1): position, heading and speed.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VehicleState {
    pub x: f64,
    pub y: f64,
    pub theta: f64,
    pub v: f64,
}

impl VehicleState {
    pub fn posture(&self) -> Posture {
        Posture::new(self.x, self.y, self.theta)
    }
}

/// Right-hand side of (1) for one vehicle with its control held: `omega + omega_dot (t - t0)`
/// is the angular-velocity input.
fn vehicle_rate(
    s: &VehicleState,
    t: f64,
    t0: f64,
    c: &Control,
    d: &VehicleDisturbances,
) -> VehicleState {
    let w = d.at(t, s.v);
    let speed = s.v + w.delta_v;
    VehicleState {
        x: speed * s.theta.cos(),
        y: speed * s.theta.sin(),
        theta: c.omega + c.omega_dot * (t - t0) + w.delta_omega,
        v: c.u + w.accel,
    }
}

fn axpy(s: &VehicleState, h: f64, k: &VehicleState) -> VehicleState {
    VehicleState {
        x: s.x + h * k.x,
        y: s.y + h * k.y,
        theta: s.theta + h * k.theta,
        v: s.v + h * k.v,
    }
}

/// One classical RK4 step of (1) from `t` over `h`, control held from `t0`.
pub fn rk4_step(
    s: &VehicleState,
    t: f64,
    h: f64,
    t0: f64,
    c: &Control,
    d: &VehicleDisturbances,
) -> VehicleState {
    let k1 = vehicle_rate(s, t, t0, c, d);
    let k2 = vehicle_rate(&axpy(s, 0.5 * h, &k1), t + 0.5 * h, t0, c, d);
    let k3 = vehicle_rate(&axpy(s, 0.5 * h, &k2), t + 0.5 * h, t0, c, d);
    let k4 = vehicle_rate(&axpy(s, h, &k3), t + h, t0, c, d);
    VehicleState {
        x: s.x + h / 6.0 * (k1.x + 2.0 * k2.x + 2.0 * k3.x + k4.x),
        y: s.y + h / 6.0 * (k1.y + 2.0 * k2.y + 2.0 * k3.y + k4.y),
        theta: s.theta + h / 6.0 * (k1.theta + 2.0 * k2.theta + 2.0 * k3.theta + k4.theta),
        v: s.v + h / 6.0 * (k1.v + 2.0 * k2.v + 2.0 * k3.v + k4.v),
    }
}

/// The platoon's physics, its sensors and its ground truth.
#[derive(Debug, Clone)]
pub struct Plant {
    dt: f64,
    substeps: u32,
    /// The look-ahead l of (2) of vehicles 0..=n (the leader's is not used) [m].
    look_ahead: Vec<f64>,
    step: u64,
    states: Vec<VehicleState>,
    /// Control applied over the last interval (initially: omega(0), no acceleration).
    held: Vec<Control>,
    disturbances: Vec<VehicleDisturbances>,
    noise: SensorNoise,
    /// Low-pass on each vehicle's curvature, for the ground-truth alpha of its follower.
    truth_curvature: Vec<CurvatureFilter>,
    /// The rate of each low-passed curvature at t_k (for alpha-dot), as of the last `truth`.
    truth_curvature_rate: Vec<f64>,
    /// Which rate that curvature is taken from.
    truth_alpha: TruthAlpha,
    /// Vehicles at a standstill held by their brakes: (1) is not integrated for them.
    parked: Vec<bool>,
    seed: u64,
}

impl Plant {
    pub fn new(scenario: &Scenario) -> Plant {
        let postures = scenario.initial_postures();
        let omega0 = scenario.initial.omega_deg.to_radians();
        let states: Vec<VehicleState> = postures
            .iter()
            .enumerate()
            .map(|(i, p)| VehicleState {
                x: p[0],
                y: p[1],
                theta: p[2],
                v: if i == 0 {
                    scenario.leader.speed
                } else {
                    scenario.initial.speed
                },
            })
            .collect();
        let n = states.len();
        let held = (0..n)
            .map(|i| Control {
                step: 0,
                vehicle: i as u32,
                omega: omega0,
                ..Control::default()
            })
            .collect();
        Plant {
            dt: scenario.time.dt,
            substeps: scenario.plant.substeps,
            look_ahead: (0..n).map(|i| scenario.look_ahead_of(i)).collect(),
            step: 0,
            states,
            held,
            disturbances: (0..n)
                .map(|i| VehicleDisturbances::for_vehicle(scenario, i))
                .collect(),
            noise: SensorNoise::new(&scenario.noise, scenario.seed),
            truth_curvature: (0..n)
                .map(|_| CurvatureFilter::new(scenario.plant.truth_curvature_tau, scenario.time.dt))
                .collect(),
            truth_curvature_rate: vec![0.0; n],
            truth_alpha: scenario.plant.truth_alpha,
            parked: vec![false; n],
            seed: scenario.seed,
        }
    }

    /// Holds vehicle `i` at a standstill (its brakes hold it: speed 0, no motion, disturbances
    /// included) or releases it.
    pub fn set_parked(&mut self, i: usize, parked: bool) {
        self.parked[i] = parked;
        if parked {
            self.states[i].v = 0.0;
            self.held[i] = Control {
                step: self.held[i].step,
                vehicle: i as u32,
                ..Control::default()
            };
        }
    }

    pub fn is_parked(&self, i: usize) -> bool {
        self.parked[i]
    }

    /// Number of vehicles, leader included (n + 1).
    pub fn vehicles(&self) -> usize {
        self.states.len()
    }

    /// The current step k (the state is at t_k).
    pub fn step(&self) -> u64 {
        self.step
    }

    pub fn time(&self) -> f64 {
        self.step as f64 * self.dt
    }

    pub fn states(&self) -> &[VehicleState] {
        &self.states
    }

    /// The states of (1), to be changed in place (the linear analysis perturbs them).
    pub fn states_mut(&mut self) -> &mut [VehicleState] {
        &mut self.states
    }

    /// The angular velocity omega_i of (1) of vehicle `i` at t_k: the input of the last
    /// interval at the interval's end (omega(0) before the first), without the disturbance
    /// delta_omega; 0 for a vehicle held at a standstill.
    pub fn angular_velocity(&self, i: usize) -> f64 {
        if self.parked[i] {
            return 0.0;
        }
        let c = &self.held[i];
        if self.step == 0 {
            c.omega
        } else {
            c.omega + c.omega_dot * self.dt
        }
    }

    /// True yaw rate theta-dot = omega + delta_omega of (1) of vehicle `i` at t_k.
    pub fn yaw_rate(&self, i: usize) -> f64 {
        if self.parked[i] {
            return 0.0;
        }
        self.angular_velocity(i)
            + self.disturbances[i]
                .at(self.time(), self.states[i].v)
                .delta_omega
    }

    /// Fills `out[i]` with what vehicle i's sensors measure at t_k (draws this step's noise),
    /// with the sensor faults of `faults` (a dropout loses the predecessor; a noise burst adds
    /// to the measurement).
    pub fn sense(&mut self, out: &mut [SensorSample], faults: &FaultSchedule) {
        for (i, sample) in out.iter_mut().enumerate().take(self.states.len()) {
            let omega_input = self.angular_velocity(i);
            let me = self.states[i];
            let (v, omega) = self.noise.odometry(me.v, omega_input);
            sample.step = self.step;
            sample.vehicle = i as u32;
            sample.v = v;
            sample.omega = omega;
            if i == 0 {
                sample.has_predecessor = 0;
                sample.predecessor = Default::default();
            } else {
                let rel = relative_pose(&me.posture(), &self.states[i - 1].posture());
                sample.has_predecessor = 1;
                sample.predecessor = self.noise.relative_pose(rel);
            }
            let fault = faults.sensor(i, self.step);
            if !fault.is_none() {
                noise::apply_burst(sample, &fault, self.seed, i, self.step);
                if fault.dropout {
                    sample.has_predecessor = 0;
                    sample.predecessor = Default::default();
                }
            }
        }
    }

    /// Ground truth at t_k: states, true yaw rates, and the true errors (2)-(3) of every
    /// follower. alpha of (2) comes from the predecessor's curvature kappa = omega / v (true
    /// speed; `plant.truth_alpha`: the angular velocity omega of (1), as (2) defines it, or the
    /// true yaw rate theta-dot), low-passed like the controllers low-pass theirs.
    pub fn truth(&mut self, out: &mut TruthSample) {
        let n = self.states.len();
        out.step = self.step;
        out.t = self.time();
        out.vehicles.clear();
        out.errors.clear();
        for i in 0..n {
            let s = self.states[i];
            let omega = self.yaw_rate(i);
            out.vehicles.push(VehicleTruth {
                id: i as u32,
                x: s.x,
                y: s.y,
                theta: s.theta,
                v: s.v,
                omega,
            });
            let rate = match self.truth_alpha {
                TruthAlpha::AngularVelocity => self.angular_velocity(i),
                TruthAlpha::YawRate => omega,
            };
            self.truth_curvature_rate[i] =
                self.truth_curvature[i].update(path_curvature(s.v, rate)).1;
        }
        for i in 1..n {
            let pred = self.states[i - 1].posture();
            let l = self.look_ahead[i];
            let alpha = arc_angle(l, self.truth_curvature[i - 1].value());
            let e = relative_errors(&self.states[i].posture(), &target_posture(&pred, l, alpha));
            out.errors.push(ErrorTruth {
                id: i as u32,
                e_x: e.e_x,
                e_y: e.e_y,
                e_theta: e.e_theta,
            });
        }
    }

    /// The true kinematic disturbances of every follower at t_k into `out[i]` (row 0, the
    /// leader's, is zeroed): delta of (7) from the injected delta_v, delta_omega of (1) and the
    /// true errors of `truth` (this step's [`Plant::truth`]), and the error rates (4)-(6) with
    /// the angular velocities of `controls` (this step's, as applied from t_k on: the rates over
    /// the coming sample). alpha and alpha-dot are the ground truth's: the arc of (2) from the
    /// low-passed curvature and the low-pass's rate. A vehicle held at a standstill moves at
    /// speed 0 with no disturbance.
    pub fn true_disturbances(
        &self,
        truth: &TruthSample,
        controls: &[Control],
        out: &mut [TrueDisturbance],
    ) {
        let t = self.time();
        let speed_disturbance = |i: usize| {
            if self.parked[i] {
                return SpeedDisturbance::default();
            }
            let w = self.disturbances[i].at(t, self.states[i].v);
            SpeedDisturbance {
                delta_v: w.delta_v,
                delta_omega: w.delta_omega,
            }
        };
        let omega = |i: usize| {
            if self.parked[i] {
                0.0
            } else {
                controls.get(i).map_or(0.0, |c| c.omega)
            }
        };
        if let Some(leader) = out.first_mut() {
            *leader = TrueDisturbance::default();
        }
        for i in 1..self.states.len().min(out.len()) {
            let Some(e) = truth.errors.get(i - 1) else {
                continue;
            };
            let e = RelativeErrors {
                e_x: e.e_x,
                e_y: e.e_y,
                e_theta: e.e_theta,
            };
            let l = self.look_ahead[i];
            let kappa = self.truth_curvature[i - 1].value();
            let alpha = arc_angle(l, kappa);
            let alpha_dot = arc_angle_rate(l, kappa, self.truth_curvature_rate[i - 1]);
            let pred = self.states[i - 1];
            let phi = phi(pred.v, omega(i - 1), alpha, alpha_dot, l, &e);
            let delta = deltas(l, alpha, &e, speed_disturbance(i), speed_disturbance(i - 1));
            out[i] = TrueDisturbance {
                id: i as u32,
                known: 1,
                delta,
                e_dot: error_rates(self.states[i].v, omega(i), &e, &phi, &delta),
            };
        }
    }

    /// Integrates (1) over [t_k, t_k+1) with `controls[i]` held for vehicle i.
    pub fn apply(&mut self, controls: &[Control]) {
        let t0 = self.time();
        let h = self.dt / self.substeps as f64;
        for (i, state) in self.states.iter_mut().enumerate() {
            let c = &controls[i];
            let d = &self.disturbances[i];
            if self.parked[i] {
                self.held[i].step = c.step;
                continue;
            }
            let mut s = *state;
            for j in 0..self.substeps {
                s = rk4_step(&s, t0 + j as f64 * h, h, t0, c, d);
            }
            *state = s;
            self.held[i] = *c;
        }
        self.step += 1;
    }
}

// Tolerances of 1e-15 to 1e-10 below are float error bounds (an ulp of 1 is 2.2e-16) of the
// few operations between the code's value and the hand-computed one, with room; where a bound
// is a statistic or copied from a run, its reason is written next to it.
#[cfg(test)]
mod tests {
    use super::*;

    fn no_disturbance() -> VehicleDisturbances {
        VehicleDisturbances::default()
    }

    #[test]
    fn rk4_drives_an_exact_circle_with_constant_inputs() {
        // v = 3, omega = 0.6: circle of radius 5; after a quarter turn the pose is known.
        let c = Control {
            omega: 0.6,
            ..Control::default()
        };
        let mut s = VehicleState {
            x: 0.0,
            y: 0.0,
            theta: 0.0,
            v: 3.0,
        };
        let t_quarter = std::f64::consts::FRAC_PI_2 / 0.6;
        let steps = 2000;
        let h = t_quarter / steps as f64;
        for k in 0..steps {
            s = rk4_step(&s, k as f64 * h, h, k as f64 * h, &c, &no_disturbance());
        }
        assert!((s.x - 5.0).abs() < 1e-10, "x {}", s.x);
        assert!((s.y - 5.0).abs() < 1e-10, "y {}", s.y);
        assert!((s.theta - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert_eq!(s.v, 3.0);
    }

    #[test]
    fn rk4_is_fourth_order() {
        // linearly growing yaw rate: error ratio of h and h/2 about 16
        let c = Control {
            u: 0.5,
            omega: 0.2,
            omega_dot: 0.7,
            ..Control::default()
        };
        let s0 = VehicleState {
            x: 0.0,
            y: 0.0,
            theta: 0.0,
            v: 2.0,
        };
        let run = |n: usize| {
            let h = 1.0 / n as f64;
            let mut s = s0;
            for k in 0..n {
                s = rk4_step(&s, k as f64 * h, h, 0.0, &c, &no_disturbance());
            }
            s
        };
        let exact = run(4096);
        let e1 = (run(8).x - exact.x).abs();
        let e2 = (run(16).x - exact.x).abs();
        let ratio = e1 / e2;
        // fourth order: halving h divides the error by 2^4 = 16 (measured 16.011). The band
        // 12..20 is +-25% of 16, and excludes the neighbouring orders (8 for third order, 32 for
        // fifth).
        assert!(ratio > 12.0 && ratio < 20.0, "ratio {ratio}");
        // the heading is a quadratic in t: exact
        assert!((run(8).theta - (0.2 + 0.35)).abs() < 1e-14);
    }

    #[test]
    fn kinematic_disturbances_enter_as_in_eq_1() {
        // delta_v = 0.5 constant, delta_omega = 0.1 constant, delta_a = -0.2
        let mut s = Scenario::paper_sim();
        s.platoon.followers = 1;
        s.disturbances = toml::from_str::<DistList>(
            r#"d = [
            { channel = "delta_v", vehicles = [1], profile = { kind = "constant", value = 0.5 } },
            { channel = "delta_omega", vehicles = [1], profile = { kind = "constant", value = 0.1 } },
            { channel = "delta_a", vehicles = [1], profile = { kind = "constant", value = -0.2 } },
        ]"#,
        )
        .unwrap()
        .d;
        let d = VehicleDisturbances::for_vehicle(&s, 1);
        let st = VehicleState {
            x: 0.0,
            y: 0.0,
            theta: 0.3,
            v: 2.0,
        };
        let c = Control {
            u: 1.0,
            omega: 0.4,
            ..Control::default()
        };
        let r = vehicle_rate(&st, 0.0, 0.0, &c, &d);
        assert!((r.x - 2.5 * 0.3f64.cos()).abs() < 1e-15);
        assert!((r.y - 2.5 * 0.3f64.sin()).abs() < 1e-15);
        assert!((r.theta - 0.5).abs() < 1e-15);
        assert!((r.v - 0.8).abs() < 1e-15);
    }

    #[derive(serde::Deserialize)]
    struct DistList {
        d: Vec<platoon_model::DisturbanceSpec>,
    }

    #[test]
    fn truth_errors_are_zero_for_a_platoon_placed_on_its_targets() {
        let mut s = Scenario::paper_sim();
        s.noise.velocity_ratio = 0.0;
        s.noise.omega_ratio = 0.0;
        s.disturbances.clear();
        s.platoon.followers = 3;
        // straight line along x at spacing l: every follower sits on its target
        s.initial.postures = (0..4).map(|i| [10.0 - 0.5 * i as f64, 2.0, 0.0]).collect();
        let mut plant = Plant::new(&s);
        let mut truth = TruthSample::default();
        plant.truth(&mut truth);
        assert_eq!(truth.vehicles.len(), 4);
        assert_eq!(truth.errors.len(), 3);
        for e in &truth.errors {
            assert!(e.e_x.abs() < 1e-12 && e.e_y.abs() < 1e-12 && e.e_theta.abs() < 1e-12);
        }
        // driving straight at equal speeds keeps them there
        let controls: Vec<Control> = (0..4)
            .map(|i| Control {
                vehicle: i,
                ..Control::default()
            })
            .collect();
        for _ in 0..100 {
            plant.apply(&controls);
        }
        plant.truth(&mut truth);
        for e in &truth.errors {
            assert!(e.e_x.abs() < 1e-12 && e.e_y.abs() < 1e-12);
        }
        assert!((truth.vehicles[0].x - (10.0 + 3.0 * 0.1)).abs() < 1e-12);
    }

    #[test]
    fn truth_errors_of_a_heterogeneous_platoon_use_each_followers_own_look_ahead() {
        let mut s = Scenario::resolve_text(
            "test",
            "[platoon]\nfollowers = 3\n[[vehicles]]\nid = 2\nlook_ahead = 0.8\n",
        )
        .unwrap();
        s.noise.velocity_ratio = 0.0;
        s.noise.omega_ratio = 0.0;
        // on a straight line, vehicle 2 sits 0.8 m behind vehicle 1, the others 0.5 m
        let x = [10.0, 9.5, 8.7, 8.2];
        s.initial.postures = x.iter().map(|&x| [x, 2.0, 0.0]).collect();
        let mut truth = TruthSample::default();
        Plant::new(&s).truth(&mut truth);
        for e in &truth.errors {
            assert!(e.e_x.abs() < 1e-12 && e.e_y.abs() < 1e-12, "{e:?}");
        }
        // with the platoon's look-ahead, vehicle 2 would be 0.3 m behind its target
        s.vehicles.clear();
        Plant::new(&s).truth(&mut truth);
        assert!(
            (truth.errors[1].e_x.abs() - 0.3).abs() < 1e-12,
            "{:?}",
            truth.errors[1]
        );
        assert!(truth.errors[0].e_x.abs() < 1e-12 && truth.errors[2].e_x.abs() < 1e-12);
    }

    #[test]
    fn truth_alpha_of_eq_2_comes_from_the_angular_velocity_or_from_the_yaw_rate() {
        // The leader turns with omega = 0.3 rad/s and a yaw disturbance delta_omega = 0.2 rad/s
        // at 3 m/s. (2) defines kappa = omega / v: 0.1 1/m; the yaw rate gives 0.5 / 3.
        let run = |choice: TruthAlpha| {
            let mut s = Scenario::paper_sim();
            s.platoon.followers = 1;
            s.noise.velocity_ratio = 0.0;
            s.noise.omega_ratio = 0.0;
            s.plant.truth_alpha = choice;
            s.disturbances = toml::from_str::<DistList>(
                r#"d = [{ channel = "delta_omega", vehicles = [0], profile = { kind = "constant", value = 0.2 } }]"#,
            )
            .unwrap()
            .d;
            let mut plant = Plant::new(&s);
            let controls = [
                Control {
                    omega: 0.3,
                    ..Control::default()
                },
                Control {
                    vehicle: 1,
                    omega: 0.5,
                    ..Control::default()
                },
            ];
            let mut truth = TruthSample::default();
            // 3 s = 30 filter time constants: the low-passed kappa has converged
            for _ in 0..3000 {
                plant.truth(&mut truth);
                plant.apply(&controls);
            }
            plant.truth(&mut truth);
            let st = plant.states();
            (
                truth.errors[0],
                st[0].posture(),
                st[1].posture(),
                truth.vehicles[0].omega,
            )
        };
        for (choice, kappa) in [
            (TruthAlpha::AngularVelocity, 0.3 / 3.0),
            (TruthAlpha::YawRate, 0.5 / 3.0),
        ] {
            let (e, pred, me, yaw) = run(choice);
            // the recorded omega of the truth is the yaw rate either way
            assert!((yaw - 0.5).abs() < 1e-12, "{yaw}");
            let alpha = arc_angle(0.5, kappa);
            let want = relative_errors(&me, &target_posture(&pred, 0.5, alpha));
            for (a, b) in [
                (e.e_x, want.e_x),
                (e.e_y, want.e_y),
                (e.e_theta, want.e_theta),
            ] {
                // measured up to 6.4e-15: what is left of the low-pass after 30 time constants
                // (e^-30 = 9e-14 of a curvature step of 0.17 1/m, times l = 0.5 m) and rounding.
                // The bound (was 1e-9) is 1e-12: 150 times that, far below the 0.3 - 0.5
                // 1/m difference of the two definitions it tells apart.
                assert!((a - b).abs() < 1e-12, "{choice:?}: {a} vs {b}");
            }
        }
        // and the two definitions differ by the disturbance's share of alpha
        let (a, _, _, _) = run(TruthAlpha::AngularVelocity);
        let (b, _, _, _) = run(TruthAlpha::YawRate);
        let d_alpha = arc_angle(0.5, 0.5 / 3.0) - arc_angle(0.5, 0.1);
        // measured 1e-16; the bound (was 1e-9) as above
        assert!(((b.e_theta - a.e_theta) - d_alpha).abs() < 1e-12);
    }

    #[test]
    fn sensors_see_the_predecessor_in_the_body_frame_and_noise_is_bounded() {
        let s = Scenario::paper_sim();
        let mut plant = Plant::new(&s);
        let mut out = vec![SensorSample::default(); plant.vehicles()];
        let mut max_ratio: f64 = 0.0;
        for _ in 0..500 {
            plant.sense(&mut out, &s.fault_schedule());
            for o in &out {
                max_ratio = max_ratio.max((o.v / 3.0 - 1.0).abs());
            }
        }
        // measured 0.02 + 2e-17 (the clamp reached: 3500 draws, some beyond 3 sigma); 1e-12 is
        // the rounding of v / 3 - 1; 0.005 (0.75 sigma) is passed by a quarter of all draws
        assert!(
            max_ratio <= 0.02 + 1e-12 && max_ratio > 0.005,
            "{max_ratio}"
        );
        // vehicle 1 at (6.6, 3.4) heading 0 sees the leader at (7.7, 4.0): (1.1, 0.6)
        assert!((out[1].predecessor.x - 1.1).abs() < 1e-12);
        assert!((out[1].predecessor.y - 0.6).abs() < 1e-12);
        assert_eq!(out[0].has_predecessor, 0);
    }

    #[test]
    fn same_seed_same_noise_other_seed_other_noise() {
        let s = Scenario::paper_sim();
        let sample = |seed: u64| {
            let mut s = s.clone();
            s.seed = seed;
            let mut p = Plant::new(&s);
            let mut out = vec![SensorSample::default(); p.vehicles()];
            p.sense(&mut out, &s.fault_schedule());
            out
        };
        assert_eq!(sample(1), sample(1));
        assert_ne!(sample(1), sample(2));
    }
}
