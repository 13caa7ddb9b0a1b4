//! Wall-clock latencies of a run's steps (the plant's step latency, a Zenoh link's round trip),
//! kept in room reserved before the steps, so that taking one on the per-step path never
//! allocates, and summarised once at the end as p50, p99 and max.

use std::time::Duration;

/// The most samples one [`LatencySamples`] reserves room for (2^24: 64 MiB of `u32`).
const MAX_SAMPLES: usize = 1 << 24;

/// Latency samples [us, saturating at `u32::MAX`], at most the room reserved at the start;
/// samples beyond it are dropped.
#[derive(Debug, Clone, Default)]
pub struct LatencySamples(Vec<u32>);

/// The summary of [`LatencySamples`]: how many, and the nearest-rank p50, p99 and max [us].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Percentiles {
    pub samples: u64,
    pub p50_us: f64,
    pub p99_us: f64,
    pub max_us: f64,
}

impl LatencySamples {
    /// Room for `steps` samples (at most 2^24).
    pub fn with_capacity(steps: usize) -> Self {
        LatencySamples(Vec::with_capacity(steps.min(MAX_SAMPLES)))
    }

    /// Takes one sample, if there is room left for it (never allocates).
    pub fn push(&mut self, d: Duration) {
        if self.0.len() < self.0.capacity() {
            self.0.push(d.as_micros().min(u32::MAX as u128) as u32);
        }
    }

    /// p50, p99 and max by nearest rank (index `round((n - 1) q)` of the sorted samples); none
    /// without a sample.
    pub fn percentiles(&mut self) -> Option<Percentiles> {
        if self.0.is_empty() {
            return None;
        }
        self.0.sort_unstable();
        let at = |q: f64| f64::from(self.0[((self.0.len() - 1) as f64 * q).round() as usize]);
        Some(Percentiles {
            samples: self.0.len() as u64,
            p50_us: at(0.5),
            p99_us: at(0.99),
            max_us: at(1.0),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_are_the_nearest_ranks_of_the_samples_taken_within_the_room_reserved() {
        let mut s = LatencySamples::with_capacity(200);
        assert_eq!(s.percentiles(), None);
        for us in (1..=100).rev() {
            s.push(Duration::from_micros(us));
        }
        // 1..=100 us: ranks round(99 * 0.5) = 50 and round(99 * 0.99) = 98 (0-based)
        assert_eq!(
            s.percentiles(),
            Some(Percentiles {
                samples: 100,
                p50_us: 51.0,
                p99_us: 99.0,
                max_us: 100.0
            })
        );
        // no more than the room reserved: the later samples are dropped, not allocated
        let mut full = LatencySamples::with_capacity(2);
        for us in [3, 4, 500, 600, 700] {
            full.push(Duration::from_micros(us));
        }
        assert_eq!(
            full.percentiles().map(|p| (p.samples, p.max_us)),
            Some((2, 4.0))
        );
        // a latency beyond u32::MAX us saturates
        let mut long = LatencySamples::with_capacity(1);
        long.push(Duration::from_secs(1 << 40));
        assert_eq!(long.percentiles().unwrap().max_us, f64::from(u32::MAX));
    }
}
