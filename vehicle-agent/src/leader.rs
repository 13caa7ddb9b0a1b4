//! The virtual leader: the reference (40)/(44) in closed form ([`LeaderReference`]), its
//! inputs over a control period, and the leader's agent ([`LeaderAgent`]).

use crate::output::{AgentOutput, ReportedOmega};
use platoon_model::{Beacon, Control, Scenario, SensorSample};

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
pub(crate) fn leader_control(r: &LeaderReference, step: u64, h: f64) -> Control {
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

/// The leader: the reference (40)/(44) in closed form. A leader that lost its speed (its agent
/// was silent and the plant braked it, or it restarted) regains the reference speed at most at
/// `degraded.brake_deceleration`.
#[derive(Debug, Clone)]
pub struct LeaderAgent {
    reference: LeaderReference,
    reported_omega: ReportedOmega,
    h: f64,
    max_acceleration: f64,
    recovering: bool,
}

/// A leader more than this below (or above) its reference speed regains it [m/s].
const LEADER_SPEED_TOLERANCE: f64 = 0.1;
/// Gain of the leader's speed recovery [1/s].
const LEADER_RECOVERY_GAIN: f64 = 2.0;

impl LeaderAgent {
    pub fn new(scenario: &Scenario) -> Self {
        LeaderAgent {
            reference: LeaderReference::new(scenario),
            reported_omega: ReportedOmega::new(scenario, 0),
            h: scenario.time.dt,
            max_acceleration: scenario.degraded.brake_deceleration,
            recovering: false,
        }
    }

    pub fn step(&mut self, sensor: &SensorSample) -> AgentOutput {
        let mut control = leader_control(&self.reference, sensor.step, self.h);
        let t = sensor.step as f64 * self.h;
        let shortfall = self.reference.speed(t) - sensor.v;
        if shortfall.abs() > LEADER_SPEED_TOLERANCE {
            self.recovering = true;
        } else if shortfall.abs() < 0.5 * LEADER_SPEED_TOLERANCE {
            self.recovering = false;
        }
        if self.recovering {
            control.u += (LEADER_RECOVERY_GAIN * shortfall)
                .clamp(-self.max_acceleration, self.max_acceleration);
        }
        AgentOutput {
            control,
            beacon: Beacon {
                step: sensor.step,
                vehicle: 0,
                v: sensor.v,
                omega: self.reported_omega.measure(control.omega, sensor.step),
                ..Beacon::default()
            },
            telemetry: None,
        }
    }
}
