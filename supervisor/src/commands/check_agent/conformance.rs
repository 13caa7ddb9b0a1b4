//! What a recorded run says of one vehicle's agent, step by step: which steps it answered, the
//! largest controls it sent, and whether its beacons agree with the sensor sample of their
//! step (step, vehicle, the measured speed, finite values, and for a vehicle that declares the
//! coupled law of (8) the errors (3) of the pose it was sent).

use platoon_model::geometry::{relative_errors_from_sensed, wrap_angle};
use platoon_model::sink::{SinkError, StepSink, StepView};
use platoon_model::{Beacon, Event, SensorSample};

/// How far a declared beacon's errors may be from (3) of its own sensor sample [m]: the
/// rounding of a chain of a few trigonometric functions, many orders below a sensor's noise.
pub(super) const ERRORS_TOLERANCE_M: f64 = 1e-6;

/// The first beacon that disagrees with its step's sensor sample.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Disagreement {
    pub step: u64,
    pub what: String,
}

/// One vehicle's agent over a recorded run.
#[derive(Debug, Clone)]
pub(super) struct Conformance {
    vehicle: usize,
    look_ahead: f64,
    /// Steps played back.
    pub steps: u64,
    /// Steps whose control reached the plant in time.
    pub answered: u64,
    /// Steps with a record of the agent (control and beacon).
    pub recorded: u64,
    /// Largest |u|, |omega| of the finite controls sent [m/s^2, rad/s].
    pub max_abs_u: f64,
    pub max_abs_omega: f64,
    /// Largest distance of a declared beacon's (e_x, e_y) from (3) of its sensor sample [m].
    pub max_errors_deviation_m: f64,
    /// Beacons that declared the coupled law, and of those the ones checked against (3) (the
    /// sensor saw the predecessor).
    pub declared: u64,
    pub errors_checked: u64,
    /// The first beacon that disagrees with its sensor sample, and how many did.
    pub first_disagreement: Option<Disagreement>,
    pub disagreements: u64,
}

impl Conformance {
    pub fn new(vehicle: usize, look_ahead: f64) -> Conformance {
        Conformance {
            vehicle,
            look_ahead,
            steps: 0,
            answered: 0,
            recorded: 0,
            max_abs_u: 0.0,
            max_abs_omega: 0.0,
            max_errors_deviation_m: 0.0,
            declared: 0,
            errors_checked: 0,
            first_disagreement: None,
            disagreements: 0,
        }
    }

    fn disagree(&mut self, step: u64, what: String) {
        self.disagreements += 1;
        self.first_disagreement
            .get_or_insert(Disagreement { step, what });
    }

    /// Compares the beacon `b` sent after step `k` with the sensor sample `s` of that step.
    fn check_beacon(&mut self, k: u64, b: &Beacon, s: &SensorSample) {
        let i = self.vehicle;
        if b.step != k {
            return self.disagree(k, format!("the beacon names step {}", b.step));
        }
        if b.vehicle as usize != i {
            return self.disagree(k, format!("the beacon names vehicle {}", b.vehicle));
        }
        let values = [b.v, b.omega, b.e_x, b.e_y, b.e_theta];
        if let Some(bad) = values.iter().position(|v| !v.is_finite()) {
            let name = ["v", "omega", "e_x", "e_y", "e_theta"][bad];
            return self.disagree(k, format!("the beacon's {name} is {}", values[bad]));
        }
        // the own speed as measured: the sensor sample's, exactly (docs/AGENT-PROTOCOL.md, 4)
        if b.v != s.v {
            return self.disagree(
                k,
                format!(
                    "the beacon says v = {} m/s, its sensor sample v = {} m/s",
                    b.v, s.v
                ),
            );
        }
        if b.coupled_law == 0 {
            return;
        }
        self.declared += 1;
        if s.has_predecessor == 0 {
            return;
        }
        // (3) at the alpha the beacon's own e_theta implies (e_theta = alpha - theta, wrapped):
        // the errors of the target (2) behind the sensed pose, for any alpha of (2)
        self.errors_checked += 1;
        let alpha = wrap_angle(b.e_theta + s.predecessor.theta);
        let e = relative_errors_from_sensed(&s.predecessor, self.look_ahead, alpha);
        let deviation = (b.e_x - e.e_x).hypot(b.e_y - e.e_y);
        self.max_errors_deviation_m = self.max_errors_deviation_m.max(deviation);
        if deviation > ERRORS_TOLERANCE_M {
            self.disagree(
                k,
                format!(
                    "it declares the coupled law, but its beacon's (e_x, e_y) = ({:.6}, {:.6}) m are {:.3e} m from (3) of its sensor sample, ({:.6}, {:.6}) m",
                    b.e_x, b.e_y, deviation, e.e_x, e.e_y
                ),
            );
        }
    }
}

impl StepSink for Conformance {
    fn step(&mut self, view: &StepView<'_>) -> Result<(), SinkError> {
        self.steps += 1;
        let i = self.vehicle;
        let Some(row) = view.rows.get(i) else {
            return Ok(());
        };
        self.answered += u64::from(row.received == 1);
        let Some(Some(r)) = view.agents.get(i) else {
            return Ok(());
        };
        self.recorded += 1;
        let c = &r.control;
        if c.u.is_finite() {
            self.max_abs_u = self.max_abs_u.max(c.u.abs());
        }
        if c.omega.is_finite() {
            self.max_abs_omega = self.max_abs_omega.max(c.omega.abs());
        }
        if row.delivered == 1 {
            self.check_beacon(view.step, &r.beacon, &row.sensor);
        }
        Ok(())
    }

    fn event(&mut self, _event: &Event) -> Result<(), SinkError> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use platoon_model::geometry::RelativePose;

    fn sample(pose: RelativePose) -> SensorSample {
        SensorSample {
            step: 7,
            vehicle: 3,
            has_predecessor: 1,
            predecessor: pose,
            v: 2.5,
            omega: 0.1,
            ..SensorSample::default()
        }
    }

    fn beacon_of(s: &SensorSample, l: f64, alpha: f64, declared: bool) -> Beacon {
        let e = relative_errors_from_sensed(&s.predecessor, l, alpha);
        Beacon {
            step: s.step,
            vehicle: s.vehicle,
            coupled_law: u8::from(declared),
            v: s.v,
            omega: s.omega,
            e_x: e.e_x,
            e_y: e.e_y,
            e_theta: e.e_theta,
            ..Beacon::default()
        }
    }

    #[test]
    fn a_beacon_with_the_errors_3_of_its_sample_agrees_for_any_alpha_of_2() {
        let s = sample(RelativePose {
            x: 0.9,
            y: -0.2,
            theta: 0.3,
        });
        for alpha in [-0.6, -0.1, 0.0, 0.05, 0.4, 1.2] {
            let mut c = Conformance::new(3, 0.5);
            c.check_beacon(7, &beacon_of(&s, 0.5, alpha, true), &s);
            assert_eq!(c.first_disagreement, None, "alpha {alpha}");
            assert_eq!(c.errors_checked, 1);
            assert!(c.max_errors_deviation_m < 1e-12, "alpha {alpha}");
        }
    }

    #[test]
    fn errors_of_another_look_ahead_or_a_shifted_pose_disagree_when_declared_only() {
        let s = sample(RelativePose {
            x: 0.9,
            y: -0.2,
            theta: 0.3,
        });
        // a chord of 0.6 m where the scenario's is 0.5 m: (3) of another target
        let other = beacon_of(&s, 0.6, 0.2, true);
        let mut c = Conformance::new(3, 0.5);
        c.check_beacon(7, &other, &s);
        let d = c.first_disagreement.expect("disagrees");
        assert!(d.what.contains("from (3)"), "{}", d.what);
        assert!(c.max_errors_deviation_m > 0.05);
        // not declared: its errors are its own business
        let mut c = Conformance::new(3, 0.5);
        c.check_beacon(
            7,
            &Beacon {
                coupled_law: 0,
                ..other
            },
            &s,
        );
        assert_eq!(c.first_disagreement, None);
    }

    #[test]
    fn step_vehicle_speed_and_finiteness_are_checked_first() {
        let s = sample(RelativePose {
            x: 0.8,
            y: 0.0,
            theta: 0.0,
        });
        let good = beacon_of(&s, 0.5, 0.0, false);
        for (b, says) in [
            (Beacon { step: 8, ..good }, "names step 8"),
            (Beacon { vehicle: 4, ..good }, "names vehicle 4"),
            (
                Beacon {
                    e_y: f64::NAN,
                    ..good
                },
                "e_y is NaN",
            ),
            (
                Beacon { v: 2.4, ..good },
                "v = 2.4 m/s, its sensor sample v = 2.5",
            ),
        ] {
            let mut c = Conformance::new(3, 0.5);
            c.check_beacon(7, &b, &s);
            let d = c.first_disagreement.expect("disagrees");
            assert!(d.what.contains(says), "{}", d.what);
            assert_eq!(d.step, 7);
        }
    }
}
