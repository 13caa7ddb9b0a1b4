//! Vehicle agents: the virtual leader driving the reference profile (40)/(44), and the
//! followers running one of the paper's platoon control methods.
//!
//! An agent sees only its own sensor sample and its neighbours' beacons of the previous step
//! (one-sample V2V latency in every mode); never the ground truth. The same code runs in the
//! in-process (`fused`) runner and in a vehicle-agent process.
//!
//! ```
//! use platoon_model::{Scenario, SensorSample};
//! use vehicle_agent::VehicleAgent;
//! let scenario = Scenario::paper_sim();
//! let mut leader = VehicleAgent::new(&scenario, 0);
//! let sensor = SensorSample { v: 3.0, ..SensorSample::default() };
//! let out = leader.step(&sensor, None, None);
//! assert_eq!(out.control.omega, 0.0); // omega_0(0) = 0 in eq. (40)
//! ```

mod laws;
mod observer;
mod process;

pub use laws::{
    coupled_error, coupling_matrix, phi, pseudo_variables, robust_decay, robust_term,
    velocity_input, Command, FollowerStep, LookAheadLaw, Phi, PlatoonController, ProposedLaw,
    SmcLaw,
};
pub use observer::{Aismdob, ObserverState};
pub use process::{run_agent_process, AgentProcessError};

use platoon_model::geometry::{
    arc_angle, arc_angle_rate, path_curvature, relative_errors_from_sensed, CurvatureFilter,
    RelativeErrors,
};
use platoon_model::{Beacon, Control, ControllerKind, ObserverTelemetry, Scenario, SensorSample};

/// The virtual leader's reference: speed and yaw rate integrated from piecewise-constant
/// accelerations, eq. (40) / (44), evaluated in closed form.
#[derive(Debug, Clone)]
pub struct LeaderReference {
    v0: f64,
    omega0: f64,
    /// (start, end, yaw acceleration [rad/s^2])
    yaw: Vec<(f64, f64, f64)>,
    /// (start, end, acceleration [m/s^2])
    accel: Vec<(f64, f64, f64)>,
}

fn integral(segments: &[(f64, f64, f64)], t: f64) -> f64 {
    segments
        .iter()
        .map(|&(a, b, r)| r * (t.min(b) - a).max(0.0))
        .sum()
}

impl LeaderReference {
    pub fn new(scenario: &Scenario) -> Self {
        LeaderReference {
            v0: scenario.leader.speed,
            omega0: scenario.initial.omega_deg.to_radians(),
            yaw: scenario
                .leader
                .yaw_acceleration
                .iter()
                .map(|s| (s.start, s.end, s.deg_per_s2.to_radians()))
                .collect(),
            accel: scenario
                .leader
                .acceleration
                .iter()
                .map(|s| (s.start, s.end, s.m_per_s2))
                .collect(),
        }
    }

    /// omega_0(t) = omega_0(0) + integral of the yaw acceleration.
    pub fn omega(&self, t: f64) -> f64 {
        self.omega0 + integral(&self.yaw, t)
    }

    /// v_0(t).
    pub fn speed(&self, t: f64) -> f64 {
        self.v0 + integral(&self.accel, t)
    }
}

/// Inputs of the leader over [t, t + h): u and a linear omega that meets the reference at both
/// ends of the interval (exact for the piecewise-linear omega_0 of (40)).
fn leader_control(r: &LeaderReference, step: u64, h: f64) -> Control {
    let t = step as f64 * h;
    Control {
        step,
        vehicle: 0,
        _reserved: 0,
        u: (r.speed(t + h) - r.speed(t)) / h,
        omega: r.omega(t),
        omega_dot: (r.omega(t + h) - r.omega(t)) / h,
    }
}

/// What an agent produces at one step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AgentOutput {
    pub control: Control,
    pub beacon: Beacon,
    /// Observer / law internals (followers only).
    pub telemetry: Option<ObserverTelemetry>,
}

/// A follower: the common pipeline of Algorithm 1 (curvature, alpha, (3), (8), (7)) and a law.
#[derive(Debug, Clone)]
pub struct FollowerAgent {
    id: u32,
    h: f64,
    look_ahead: f64,
    lambda: f64,
    q: f64,
    is_tail: bool,
    /// alpha = 0 in (2) for the previous-vehicle following method.
    use_arc: bool,
    curvature: CurvatureFilter,
    law: Law,
    /// Last predecessor information received (fallback when a beacon is missing).
    last_pred: Option<(f64, f64)>,
    last_errors: RelativeErrors,
}

/// The method a follower runs; each variant implements [`PlatoonController`].
// One law per agent, stepped in place: no boxing, no indirection on the per-step path.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum Law {
    /// Proposed (adaptive) or C1 (frozen adaptive gain).
    Proposed(ProposedLaw),
    /// C2, or follow with alpha = 0 and q = 0.
    Smc(SmcLaw),
    /// C3.
    LookAhead(LookAheadLaw),
}

impl PlatoonController for Law {
    fn control(&mut self, step: &FollowerStep, telemetry: &mut ObserverTelemetry) -> Command {
        match self {
            Law::Proposed(l) => l.control(step, telemetry),
            Law::Smc(l) => l.control(step, telemetry),
            Law::LookAhead(l) => l.control(step, telemetry),
        }
    }
}

impl FollowerAgent {
    pub fn new(scenario: &Scenario, id: u32) -> Self {
        let c = &scenario.controller;
        let h = scenario.time.dt;
        let law = match c.kind {
            ControllerKind::Proposed => Law::Proposed(ProposedLaw::new(c, true, h)),
            ControllerKind::C1 => Law::Proposed(ProposedLaw::new(c, false, h)),
            ControllerKind::C2 | ControllerKind::Follow => Law::Smc(SmcLaw::new(c)),
            ControllerKind::C3 => Law::LookAhead(LookAheadLaw::new(c)),
        };
        let uncoupled = matches!(c.kind, ControllerKind::C3 | ControllerKind::Follow);
        FollowerAgent {
            id,
            h,
            look_ahead: scenario.platoon.look_ahead,
            lambda: if uncoupled { 1.0 } else { c.lambda },
            q: if uncoupled { 0.0 } else { c.q },
            is_tail: id as usize == scenario.platoon.followers,
            use_arc: c.kind != ControllerKind::Follow,
            curvature: CurvatureFilter::new(c.curvature_tau, h),
            law,
            last_pred: None,
            last_errors: RelativeErrors::default(),
        }
    }

    /// The beacon sent before step 0, so that step 0 already has neighbour information: own
    /// odometry and the errors (3) with alpha = 0 (the predecessor's curvature is not known yet).
    pub fn announce(&mut self, sensor: &SensorSample) -> Beacon {
        let e = relative_errors_from_sensed(&sensor.predecessor, self.look_ahead, 0.0);
        Beacon {
            step: 0,
            vehicle: self.id,
            _reserved: 0,
            v: sensor.v,
            omega: sensor.omega,
            e_x: e.e_x,
            e_y: e.e_y,
            e_theta: e.e_theta,
        }
    }

    /// One step of Algorithm 1 with the neighbours' beacons of the previous step.
    pub fn step(
        &mut self,
        sensor: &SensorSample,
        pred: Option<&Beacon>,
        rear: Option<&Beacon>,
    ) -> AgentOutput {
        let t = sensor.step as f64 * self.h;
        // Predecessor's v, omega: its beacon, else the last one, else our own odometry.
        let (v_pred, omega_pred) = match pred {
            Some(b) => (b.v, b.omega),
            None => self.last_pred.unwrap_or((sensor.v, 0.0)),
        };
        self.last_pred = Some((v_pred, omega_pred));
        let (kappa, kappa_dot) = self.curvature.update(path_curvature(v_pred, omega_pred));
        let (alpha, alpha_dot) = if self.use_arc {
            (
                arc_angle(self.look_ahead, kappa),
                arc_angle_rate(self.look_ahead, kappa, kappa_dot),
            )
        } else {
            (0.0, 0.0)
        };
        // (3) from the sensed relative pose (held through a sensor dropout)
        let e = if sensor.has_predecessor != 0 {
            relative_errors_from_sensed(&sensor.predecessor, self.look_ahead, alpha)
        } else {
            self.last_errors
        };
        self.last_errors = e;
        // (8): decoupled at the tail, or when the rear vehicle is silent
        let (q, rear_e) = match rear {
            Some(b) if !self.is_tail => (self.q, (b.e_x, b.e_y)),
            _ => (0.0, (0.0, 0.0)),
        };
        let step = FollowerStep {
            t,
            v: sensor.v,
            e,
            e_bar_x: coupled_error(self.lambda, q, e.e_x, rear_e.0),
            e_bar_y: coupled_error(self.lambda, q, e.e_y, rear_e.1),
            phi: phi(v_pred, omega_pred, alpha, alpha_dot, self.look_ahead, &e),
            v_pred,
            omega_pred,
            alpha_dot,
        };
        let mut tm = ObserverTelemetry {
            step: sensor.step,
            vehicle: self.id,
            coupled: u32::from(q > 0.0),
            kappa,
            alpha,
            alpha_dot,
            ..ObserverTelemetry::default()
        };
        let cmd = self.law.control(&step, &mut tm);
        AgentOutput {
            control: Control {
                step: sensor.step,
                vehicle: self.id,
                _reserved: 0,
                u: cmd.u,
                omega: cmd.omega,
                omega_dot: 0.0,
            },
            beacon: Beacon {
                step: sensor.step,
                vehicle: self.id,
                _reserved: 0,
                v: sensor.v,
                omega: cmd.omega,
                e_x: e.e_x,
                e_y: e.e_y,
                e_theta: e.e_theta,
            },
            telemetry: Some(tm),
        }
    }
}

/// The leader (vehicle 0) drives the reference; followers run the scenario's method.
#[allow(clippy::large_enum_variant)] // one agent per process, held by value
#[derive(Debug, Clone)]
pub enum VehicleAgent {
    Leader { reference: LeaderReference, h: f64 },
    Follower(FollowerAgent),
}

impl VehicleAgent {
    pub fn new(scenario: &Scenario, id: u32) -> Self {
        if id == 0 {
            VehicleAgent::Leader {
                reference: LeaderReference::new(scenario),
                h: scenario.time.dt,
            }
        } else {
            VehicleAgent::Follower(FollowerAgent::new(scenario, id))
        }
    }

    /// The beacon sent before step 0.
    pub fn announce(&mut self, sensor: &SensorSample) -> Beacon {
        match self {
            VehicleAgent::Leader { reference, .. } => Beacon {
                step: 0,
                vehicle: 0,
                v: sensor.v,
                omega: reference.omega(0.0),
                ..Beacon::default()
            },
            VehicleAgent::Follower(f) => f.announce(sensor),
        }
    }

    /// One control step: `pred` and `rear` are the neighbours' beacons of the previous step
    /// (or the announcements at step 0), `None` when missing.
    pub fn step(
        &mut self,
        sensor: &SensorSample,
        pred: Option<&Beacon>,
        rear: Option<&Beacon>,
    ) -> AgentOutput {
        match self {
            VehicleAgent::Leader { reference, h } => {
                let control = leader_control(reference, sensor.step, *h);
                AgentOutput {
                    control,
                    beacon: Beacon {
                        step: sensor.step,
                        vehicle: 0,
                        v: sensor.v,
                        omega: control.omega,
                        ..Beacon::default()
                    },
                    telemetry: None,
                }
            }
            VehicleAgent::Follower(f) => f.step(sensor, pred, rear),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn leader_reference_integrates_eq_40() {
        let s = Scenario::paper_sim();
        let r = LeaderReference::new(&s);
        let deg = |x: f64| x.to_radians();
        assert_eq!(r.omega(2.0), 0.0);
        assert!((r.omega(3.5) - deg(20.0)).abs() < 1e-12);
        assert!((r.omega(4.0) - deg(40.0)).abs() < 1e-12);
        assert!((r.omega(8.0) - deg(40.0)).abs() < 1e-12);
        assert!((r.omega(10.0) - 0.0).abs() < 1e-12);
        assert!((r.omega(11.0) - deg(-40.0)).abs() < 1e-12);
        assert!((r.omega(16.5) - deg(-20.0)).abs() < 1e-12);
        assert!(r.omega(17.0).abs() < 1e-12 && r.omega(20.0).abs() < 1e-12);
        assert_eq!(r.speed(12.0), 3.0);
    }

    #[test]
    fn leader_control_meets_the_reference_at_both_ends_of_every_interval() {
        let s = Scenario::paper_sim();
        let r = LeaderReference::new(&s);
        let h = 0.003; // 4.0 is not a multiple of h: a breakpoint inside an interval
        for step in [0u64, 1000, 1333, 3000] {
            let c = leader_control(&r, step, h);
            let t = step as f64 * h;
            assert!((c.omega - r.omega(t)).abs() < 1e-12);
            assert!((c.omega + c.omega_dot * h - r.omega(t + h)).abs() < 1e-12);
        }
    }

    #[test]
    fn a_follower_on_its_target_behind_a_straight_leader_commands_nothing() {
        let mut s = Scenario::paper_sim();
        s.platoon.followers = 1;
        s.noise.velocity_ratio = 0.0;
        for kind in [
            ControllerKind::Proposed,
            ControllerKind::C1,
            ControllerKind::C2,
            ControllerKind::C3,
            ControllerKind::Follow,
        ] {
            s.controller.kind = kind;
            let mut f = FollowerAgent::new(&s, 1);
            let sensor = SensorSample {
                step: 0,
                vehicle: 1,
                has_predecessor: 1,
                predecessor: platoon_model::geometry::RelativePose {
                    x: 0.5,
                    y: 0.0,
                    theta: 0.0,
                },
                v: 3.0,
                omega: 0.0,
                ..SensorSample::default()
            };
            let pred = Beacon {
                v: 3.0,
                ..Beacon::default()
            };
            for k in 0..50 {
                let out = f.step(&SensorSample { step: k, ..sensor }, Some(&pred), None);
                assert!(out.control.u.abs() < 1e-9, "{kind}: u {}", out.control.u);
                assert!(
                    out.control.omega.abs() < 1e-9,
                    "{kind}: omega {}",
                    out.control.omega
                );
            }
        }
    }
}
