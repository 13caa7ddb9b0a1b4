//! The disturbances of eq. (1): delta_v, delta_omega, delta_a and f_i, as pure functions of
//! time (and speed, for drag), so that every RK4 stage and every mode sees the same values.

use platoon_model::mix64 as splitmix64;
use platoon_model::{Channel, Profile, Scenario};

/// The disturbances acting on one vehicle, summed per channel.
#[derive(Debug, Clone, Default)]
pub struct VehicleDisturbances {
    vehicle: usize,
    seed: u64,
    terms: Vec<(Channel, Profile, u64)>,
}

/// The four channels of (1) at one instant.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DisturbanceValues {
    pub delta_v: f64,
    pub delta_omega: f64,
    /// delta_a + f: everything that enters v-dot besides u.
    pub accel: f64,
}

impl VehicleDisturbances {
    /// The terms of `scenario` that act on `vehicle` (an empty `vehicles` list = every follower).
    pub fn for_vehicle(scenario: &Scenario, vehicle: usize) -> Self {
        let terms = scenario
            .disturbances
            .iter()
            .enumerate()
            .filter(|(_, d)| {
                if d.vehicles.is_empty() {
                    vehicle >= 1
                } else {
                    d.vehicles.contains(&vehicle)
                }
            })
            .map(|(idx, d)| (d.channel, d.profile.clone(), idx as u64))
            .collect();
        VehicleDisturbances {
            vehicle,
            seed: scenario.seed,
            terms,
        }
    }

    pub fn is_empty(&self) -> bool {
        self.terms.is_empty()
    }

    /// Values at time `t` for a vehicle moving at speed `v`.
    pub fn at(&self, t: f64, v: f64) -> DisturbanceValues {
        let mut out = DisturbanceValues::default();
        for (channel, profile, idx) in &self.terms {
            let value = evaluate(profile, t, v, self.vehicle, self.seed, *idx);
            match channel {
                Channel::DeltaV => out.delta_v += value,
                Channel::DeltaOmega => out.delta_omega += value,
                Channel::DeltaA | Channel::F => out.accel += value,
            }
        }
        out
    }
}

/// One profile at time `t` for vehicle `i` moving at speed `v`; `stream` tells random terms
/// apart.
pub fn evaluate(profile: &Profile, t: f64, v: f64, i: usize, seed: u64, stream: u64) -> f64 {
    match *profile {
        Profile::WindowedSine {
            amplitude,
            frequency,
            phase,
            center,
            center_shift_per_vehicle,
            width,
        } => {
            let c = center + center_shift_per_vehicle * i as f64;
            let z = (t - c) / width;
            amplitude * (frequency * t + phase).sin() * (-z * z).exp()
        }
        Profile::Constant { value } => value,
        Profile::Step { value, at } => {
            if t >= at {
                value
            } else {
                0.0
            }
        }
        Profile::Ramp { slope, start, end } => {
            if t < start {
                0.0
            } else {
                slope * (t.min(end) - start)
            }
        }
        Profile::Harmonic {
            amplitude,
            frequency,
            phase,
        } => amplitude * (frequency * t + phase).sin(),
        Profile::Random {
            sigma,
            correlation_time,
        } => {
            let u = t / correlation_time;
            let j = u.floor();
            let frac = u - j;
            let key = |k: f64| knot_normal(seed, i as u64, stream, k as i64);
            sigma * ((1.0 - frac) * key(j) + frac * key(j + 1.0))
        }
        Profile::Drag { linear, quadratic } => -linear * v - quadratic * v * v.abs(),
    }
}

/// A standard normal value that depends only on its key (Box-Muller on two hashed uniforms).
pub(crate) fn knot_normal(seed: u64, vehicle: u64, stream: u64, knot: i64) -> f64 {
    let h = splitmix64(seed ^ splitmix64(vehicle ^ splitmix64(stream ^ splitmix64(knot as u64))));
    let u1 = ((h >> 11) as f64 + 0.5) / (1u64 << 53) as f64;
    let u2 = ((splitmix64(h) >> 11) as f64) / (1u64 << 53) as f64;
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

// Tolerances of 1e-15 to 1e-10 below are float error bounds (an ulp of 1 is 2.2e-16) of the
// few operations between the code's value and the hand-computed one, with room; where a bound
// is a statistic or copied from a run, its reason is written next to it.
#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windowed_sine_is_the_papers_formula() {
        // 0.5 sin(t) exp(-(t - 10 + 0.1 i)^2) for i = 3
        let p = Profile::WindowedSine {
            amplitude: 0.5,
            frequency: 1.0,
            phase: 0.0,
            center: 10.0,
            center_shift_per_vehicle: -0.1,
            width: 1.0,
        };
        for t in [0.0, 5.0, 9.7, 10.3, 14.0] {
            let expected = 0.5 * f64::sin(t) * (-(t - 10.0 + 0.3) * (t - 10.0 + 0.3)).exp();
            assert!((evaluate(&p, t, 0.0, 3, 1, 0) - expected).abs() < 1e-15);
        }
        // the experiment's 0.05 sin(t) exp(-(0.3 t - 12 + 0.3 i)^2) = width 1/0.3, center 40 - i
        let e = Profile::WindowedSine {
            amplitude: 0.05,
            frequency: 1.0,
            phase: 0.0,
            center: 40.0,
            center_shift_per_vehicle: -1.0,
            width: 1.0 / 0.3,
        };
        for t in [20.0, 37.5, 41.0] {
            let z: f64 = 0.3 * t - 12.0 + 0.3 * 2.0;
            let expected = 0.05 * f64::sin(t) * (-z * z).exp();
            assert!((evaluate(&e, t, 0.0, 2, 1, 0) - expected).abs() < 1e-14);
        }
    }

    #[test]
    fn step_ramp_constant_and_drag() {
        let step = Profile::Step {
            value: 2.0,
            at: 1.0,
        };
        assert_eq!(evaluate(&step, 0.99, 0.0, 1, 0, 0), 0.0);
        assert_eq!(evaluate(&step, 1.0, 0.0, 1, 0, 0), 2.0);
        let ramp = Profile::Ramp {
            slope: 0.5,
            start: 2.0,
            end: 4.0,
        };
        assert_eq!(evaluate(&ramp, 1.0, 0.0, 1, 0, 0), 0.0);
        assert_eq!(evaluate(&ramp, 3.0, 0.0, 1, 0, 0), 0.5);
        assert_eq!(evaluate(&ramp, 9.0, 0.0, 1, 0, 0), 1.0);
        let drag = Profile::Drag {
            linear: 0.1,
            quadratic: 0.02,
        };
        assert!((evaluate(&drag, 0.0, -3.0, 1, 0, 0) - (0.3 + 0.18)).abs() < 1e-15);
        assert_eq!(
            evaluate(&Profile::Constant { value: -0.4 }, 7.0, 1.0, 1, 0, 0),
            -0.4
        );
    }

    #[test]
    fn random_profile_is_seeded_continuous_and_has_the_requested_spread() {
        let p = Profile::Random {
            sigma: 0.3,
            correlation_time: 0.5,
        };
        // same key, same value; another seed or vehicle, another value
        assert_eq!(
            evaluate(&p, 3.21, 0.0, 2, 7, 0),
            evaluate(&p, 3.21, 0.0, 2, 7, 0)
        );
        assert_ne!(
            evaluate(&p, 3.21, 0.0, 2, 7, 0),
            evaluate(&p, 3.21, 0.0, 2, 8, 0)
        );
        assert_ne!(
            evaluate(&p, 3.21, 0.0, 2, 7, 0),
            evaluate(&p, 3.21, 0.0, 3, 7, 0)
        );
        // continuous across a knot: the linear interpolation's slope is at most
        // sigma |n_j+1 - n_j| / 0.5 s (about 3.6 1/s for 3-sigma knots), so 2e-9 s apart the two
        // differ by at most ~7e-9 (measured 1.1e-9); a jump would be of the order of sigma = 0.3.
        // The bound (was 1e-6) is that slope bound, rounded up.
        let a = evaluate(&p, 1.0 - 1e-9, 0.0, 1, 7, 0);
        let b = evaluate(&p, 1.0 + 1e-9, 0.0, 1, 7, 0);
        assert!((a - b).abs() < 1e-8);
        // knots are N(0, sigma^2): sample standard deviation within 2.5% over 20000 knots.
        // Measured (seed 7): mean 0.00165, sd 0.30053. Standard errors over 20 000 knots: of the
        // mean sigma / sqrt(n) = 0.0021 (the bound 0.01 is 4.7 of them), of sd sigma /
        // sqrt(2n) = 0.0015 (the bound, was 0.015 = 10 of them, is now 5: 0.0075)
        let n = 20_000;
        let vals: Vec<f64> = (0..n)
            .map(|k| evaluate(&p, k as f64 * 0.5, 0.0, 1, 7, 0))
            .collect();
        let mean = vals.iter().sum::<f64>() / n as f64;
        let sd = (vals.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((sd - 0.3).abs() < 0.0075, "sd {sd}");
    }

    #[test]
    fn an_empty_vehicle_list_means_every_follower_but_not_the_leader() {
        let s = Scenario::paper_sim();
        assert!(VehicleDisturbances::for_vehicle(&s, 0).is_empty());
        let d = VehicleDisturbances::for_vehicle(&s, 1);
        let v = d.at(9.9, 3.0);
        let expected = 0.5 * f64::sin(9.9) * (-(9.9f64 - 10.0 + 0.1).powi(2)).exp();
        assert!((v.delta_v - expected).abs() < 1e-15);
        assert!((v.delta_omega - expected).abs() < 1e-15);
        assert!((v.accel - expected).abs() < 1e-15);
    }
}
