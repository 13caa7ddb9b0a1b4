//! Measurement noise of the onboard sensors, from one seeded stream per run.
//!
//! The paper's "zero-mean Gaussian noise with a maximum of 2% of the corresponding values" on
//! the velocity information is read as multiplicative noise on every measured speed
//! (`noise.velocity_ratio`) and angular velocity (`noise.omega_ratio`): `x (1 + n)`,
//! `n ~ N(0, (ratio/3)^2)` clipped to `[-ratio, ratio]`. Each vehicle uses its own measured
//! speed and sends it in its beacon, with the angular velocity it drives at as measured (the
//! agent adds that noise, `vehicle_agent::ReportedOmega`), so the neighbours' values are
//! noisy as received.
//! The sensed relative pose gets additive Gaussian noise (none in the paper).
//!
//! Every step draws the same count of numbers per vehicle, whatever the noise levels, so the
//! stream stays aligned when a level is changed.

use platoon_model::geometry::{wrap_angle, RelativePose};
use platoon_model::NoiseSpec;
use rand_chacha::ChaCha8Rng;
use rand_core::{Rng, SeedableRng};

/// Stream id of the sensor noise (other random streams of a run use other ids).
const SENSOR_STREAM: u64 = 1;
/// Stream ids of the noise bursts of sensor faults: keyed by (seed, vehicle, step, channel),
/// so a burst does not shift the run's main noise stream.
const BURST_STREAM: u64 = 0xB0_0057;

#[derive(Debug, Clone)]
pub struct SensorNoise {
    spec: NoiseSpec,
    rng: ChaCha8Rng,
    spare: Option<f64>,
}

impl SensorNoise {
    pub fn new(spec: &NoiseSpec, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(SENSOR_STREAM);
        SensorNoise {
            spec: spec.clone(),
            rng,
            spare: None,
        }
    }

    /// A standard normal number (Box-Muller, both outputs used).
    pub fn standard_normal(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        let u1 = ((self.rng.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64;
        let u2 = (self.rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }

    /// `1 + n`, `n ~ N(0, (r/3)^2)` clipped to `[-r, r]`; one number drawn whatever `r`.
    fn factor(&mut self, r: f64) -> f64 {
        1.0 + (self.standard_normal() * r / 3.0).clamp(-r, r)
    }

    /// Measured (speed, angular velocity): `velocity_ratio` on v, `omega_ratio` on omega.
    pub fn odometry(&mut self, v: f64, omega: f64) -> (f64, f64) {
        let fv = self.factor(self.spec.velocity_ratio);
        let fw = self.factor(self.spec.omega_ratio);
        (v * fv, omega * fw)
    }

    /// Measured relative pose.
    pub fn relative_pose(&mut self, p: RelativePose) -> RelativePose {
        let (sp, sh) = (
            self.spec.relative_position_sigma,
            self.spec.relative_heading_sigma,
        );
        let nx = self.standard_normal();
        let ny = self.standard_normal();
        let nt = self.standard_normal();
        RelativePose {
            x: p.x + sp * nx,
            y: p.y + sp * ny,
            theta: wrap_angle(p.theta + sh * nt),
        }
    }
}

/// One clipped standard normal number of a sensor-fault noise burst (channel 0, 1: relative
/// position x, y; 2: relative heading; 3, 4: odometry v, omega), within +-3.
pub fn burst_normal(seed: u64, vehicle: usize, step: u64, channel: u64) -> f64 {
    crate::disturbance::knot_normal(seed, vehicle as u64, BURST_STREAM + channel, step as i64)
        .clamp(-3.0, 3.0)
}

/// Applies the noise burst of `fault` to a sensor sample of `vehicle` at `step`.
pub fn apply_burst(
    sample: &mut platoon_model::SensorSample,
    fault: &platoon_model::SensorFault,
    seed: u64,
    vehicle: usize,
    step: u64,
) {
    let n = |c| burst_normal(seed, vehicle, step, c);
    if fault.position_sigma > 0.0 && sample.has_predecessor != 0 {
        sample.predecessor.x += fault.position_sigma * n(0);
        sample.predecessor.y += fault.position_sigma * n(1);
    }
    if fault.heading_sigma > 0.0 && sample.has_predecessor != 0 {
        sample.predecessor.theta =
            wrap_angle(sample.predecessor.theta + fault.heading_sigma * n(2));
    }
    if fault.velocity_ratio > 0.0 {
        sample.v *= 1.0 + fault.velocity_ratio / 3.0 * n(3);
        sample.omega *= 1.0 + fault.velocity_ratio / 3.0 * n(4);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn standard_normal_has_unit_variance_and_zero_mean() {
        let spec = NoiseSpec {
            velocity_ratio: 0.02,
            omega_ratio: 0.02,
            relative_position_sigma: 0.0,
            relative_heading_sigma: 0.0,
        };
        let mut n = SensorNoise::new(&spec, 42);
        let k = 200_000;
        let xs: Vec<f64> = (0..k).map(|_| n.standard_normal()).collect();
        let mean = xs.iter().sum::<f64>() / k as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / k as f64;
        // seed 42 measures mean 0.00086 and variance 0.99831. Over 200 000 draws the standard
        // error of the mean is 1/sqrt(k) = 0.0022 and of the variance sqrt(2/k) = 0.0032: the
        // bounds are 4.5 and 3.2 standard errors, so another seed passes too, while a draw off
        // by 1% in scale (variance 0.98) fails.
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.01, "var {var}");
    }

    #[test]
    fn velocity_noise_is_clipped_at_the_ratio_and_has_sigma_ratio_over_three() {
        let spec = NoiseSpec {
            velocity_ratio: 0.02,
            omega_ratio: 0.02,
            relative_position_sigma: 0.0,
            relative_heading_sigma: 0.0,
        };
        let mut n = SensorNoise::new(&spec, 3);
        let k = 100_000;
        let mut sum2 = 0.0;
        for _ in 0..k {
            let (v, _) = n.odometry(1.0, 1.0);
            assert!((v - 1.0).abs() <= 0.02 + 1e-15);
            sum2 += (v - 1.0) * (v - 1.0);
        }
        let sd = (sum2 / k as f64).sqrt();
        // clipping at 3 sigma removes 0.27% of the mass: sd just below 0.02/3. Clamped (not
        // resampled) at 3 sigma, sd = 0.02/3 sqrt(E[min(|Z|, 3)^2]) = 0.02/3 * 0.99750 =
        // 0.0066500; seed 3 measures 0.0066367 (3.0e-5 below 0.02/3). The standard error of sd
        // over 100 000 draws is sd / sqrt(2k) = 1.5e-5: the bound (was 2e-4, 13 of them) is the
        // clamp's 1.7e-5 plus 5 standard errors, rounded up; clipping at 2 sigma (sd 0.0059) or
        // sigma = ratio / 2.9 fail it.
        assert!((sd - 0.02 / 3.0).abs() < 1e-4, "sd {sd}");
    }

    #[test]
    fn speed_and_angular_velocity_noise_are_separate_channels_of_one_aligned_stream() {
        let spec = |v: f64, w: f64| NoiseSpec {
            velocity_ratio: v,
            omega_ratio: w,
            relative_position_sigma: 0.0,
            relative_heading_sigma: 0.0,
        };
        let (mut both, mut speed_only, mut omega_only) = (
            SensorNoise::new(&spec(0.02, 0.02), 9),
            SensorNoise::new(&spec(0.02, 0.0), 9),
            SensorNoise::new(&spec(0.0, 0.05), 9),
        );
        let mut worst_w: f64 = 0.0;
        for _ in 0..20_000 {
            let (v, w) = both.odometry(3.0, 0.5);
            let (v1, w1) = speed_only.odometry(3.0, 0.5);
            let (v2, w2) = omega_only.odometry(3.0, 0.5);
            // the speed is the same number whatever the angular level, and vice versa
            assert_eq!(v, v1);
            assert_eq!(w1, 0.5);
            assert_eq!(v2, 3.0);
            // the clamp is exact; 1e-15 is the rounding of w / 0.5 - 1 (a few ulps of 1)
            assert!((w / 0.5 - 1.0).abs() <= 0.02 + 1e-15);
            // omega_ratio = 0.05 scales the same draw as 0.02 by 2.5 (when neither clips)
            let (n, n2) = (w / 0.5 - 1.0, w2 / 0.5 - 1.0);
            // (below 0.019 neither clips: 2.5 * 0.019 < 0.05). n and n2 are each z r / 3
            // rounded through 1 + x and back (an ulp of 1, 2.2e-16, each): 1e-12 is far
            // above that and far below the smallest n that matters.
            if n.abs() < 0.019 {
                assert!((n2 - 2.5 * n).abs() < 1e-12, "{n} {n2}");
            }
            worst_w = worst_w.max(n2.abs());
        }
        // seed 9 measures 0.05 + 4e-17 (clipped: some |z| > 3 among 20 000 draws). The lower
        // bound 0.04 needs one |z| > 2.4 (probability 0.016 per draw): it fails only if the
        // scale or the clamp is wrong.
        assert!(worst_w <= 0.05 + 1e-15 && worst_w > 0.04, "{worst_w}");
    }

    #[test]
    fn a_noise_burst_has_its_sigma_is_keyed_and_bounded() {
        let fault = platoon_model::SensorFault {
            position_sigma: 0.05,
            velocity_ratio: 0.09,
            ..Default::default()
        };
        let mut sum2 = 0.0;
        let mut worst: f64 = 0.0;
        let k = 20_000;
        for step in 0..k {
            let mut s = platoon_model::SensorSample {
                has_predecessor: 1,
                v: 2.0,
                ..Default::default()
            };
            apply_burst(&mut s, &fault, 7, 3, step);
            sum2 += s.predecessor.x * s.predecessor.x;
            worst = worst.max((s.v / 2.0 - 1.0).abs());
            // keyed: the same key gives the same noise
            let mut again = platoon_model::SensorSample {
                has_predecessor: 1,
                v: 2.0,
                ..Default::default()
            };
            apply_burst(&mut again, &fault, 7, 3, step);
            assert_eq!(s, again);
        }
        let sd = (sum2 / k as f64).sqrt();
        // measured: sd 0.049646, worst 0.09 + 8e-17 (clipped at 3 sigma). The clamp puts sd at
        // 0.05 * 0.9975 = 0.049875; its standard error over 20 000 draws is 0.05 / sqrt(2k) =
        // 2.5e-4, and 0.002 is 8 of them (a sigma off by 4% fails). worst > 0.06 needs one
        // |n| > 2 among 20 000 (probability 0.046 each).
        assert!((sd - 0.05).abs() < 0.002, "sd {sd}");
        assert!(worst <= 0.09 + 1e-12 && worst > 0.06, "{worst}");
    }

    #[test]
    fn zero_levels_give_exact_measurements() {
        let spec = NoiseSpec {
            velocity_ratio: 0.0,
            omega_ratio: 0.0,
            relative_position_sigma: 0.0,
            relative_heading_sigma: 0.0,
        };
        let mut n = SensorNoise::new(&spec, 3);
        assert_eq!(n.odometry(3.0, -0.25), (3.0, -0.25));
        let p = RelativePose {
            x: 0.5,
            y: -0.1,
            theta: 0.2,
        };
        assert_eq!(n.relative_pose(p), p);
    }
}
