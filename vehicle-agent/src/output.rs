//! What an agent produces at one step ([`AgentOutput`]: its control, its beacon and its
//! internals), and the angular velocity its beacon reports ([`ReportedOmega`]).

use platoon_model::{Beacon, Control, ObserverTelemetry, Scenario};

/// Stream id of the noise on the angular velocity a vehicle reports in its beacon.
const REPORTED_OMEGA_STREAM: u64 = 0x0BE4_C0A7;

/// The angular velocity a vehicle reports in its beacon: the angular velocity it drives at over
/// the coming period (its command) as its odometry measures it, `omega (1 + n)`,
/// `n ~ N(0, (ratio/3)^2)` clipped to `[-ratio, ratio]` (`noise.omega_ratio`), with `n` a pure
/// function of (seed, vehicle, step), so every mode sends the same beacons.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReportedOmega {
    ratio: f64,
    seed: u64,
    vehicle: u64,
}

impl ReportedOmega {
    pub fn new(scenario: &Scenario, vehicle: u32) -> Self {
        ReportedOmega {
            ratio: scenario.noise.omega_ratio,
            seed: scenario.seed,
            vehicle: u64::from(vehicle),
        }
    }

    /// `omega` as measured at `step`.
    pub fn measure(&self, omega: f64, step: u64) -> f64 {
        let r = self.ratio;
        if r == 0.0 {
            return omega;
        }
        let n = platoon_model::keyed_normal(self.seed, REPORTED_OMEGA_STREAM, self.vehicle, step);
        omega * (1.0 + (n * r / 3.0).clamp(-r, r))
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
