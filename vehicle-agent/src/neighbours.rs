//! A follower's view of its neighbours when things go wrong: the beacons that reached it (late,
//! lost or missing), what its own sensor says about the predecessor, and how strongly it
//! couples to its rear neighbour.
//!
//! - [`BeaconLink`]: the beacons received from one neighbour, and which of them counts as
//!   arrived at a step under the V2V faults of the schedule (delay, seeded loss), with its age.
//! - [`PredecessorEstimator`]: the predecessor's speed and yaw rate from the follower's own
//!   sensor (the change of the predecessor's relative pose plus its own odometry), low-passed;
//!   the latency-safe replacement of a stale or missing beacon.
//! - [`dead_reckon`]: the predecessor's relative pose carried forward through a sensor dropout.
//! - [`Coupling`]: q of (8) in effect: 0 while the rear neighbour is silent or stale, ramped
//!   back once it is fresh and inside a band.
//! - [`Side`]: which neighbour a beacon comes from.

use platoon_model::geometry::{wrap_angle, RelativePose};
use platoon_model::{Beacon, FaultSchedule};
use std::collections::VecDeque;

/// Which neighbour a beacon comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// Vehicle i - 1, ahead.
    Predecessor,
    /// Vehicle i + 1, behind.
    Rear,
}

/// The beacons of one neighbour, newest last, as a receiver holds them.
#[derive(Debug, Clone)]
pub struct BeaconLink {
    sender: usize,
    receiver: usize,
    capacity: usize,
    history: VecDeque<Beacon>,
}

impl BeaconLink {
    /// A link from `sender` to `receiver` that looks `window` control periods back.
    pub fn new(sender: usize, receiver: usize, window: u32) -> Self {
        let capacity = window as usize + 2;
        BeaconLink {
            sender,
            receiver,
            capacity,
            history: VecDeque::with_capacity(capacity),
        }
    }

    /// A beacon came in (in sending order; a repeat is ignored).
    pub fn receive(&mut self, b: &Beacon) {
        if self
            .history
            .back()
            .is_some_and(|last| last.sent_after() >= b.sent_after())
        {
            return;
        }
        if self.history.len() == self.capacity {
            self.history.pop_front();
        }
        self.history.push_back(*b);
    }

    /// The newest beacon received.
    pub fn newest(&self) -> Option<&Beacon> {
        self.history.back()
    }

    /// The newest beacon received, to be changed in place (the linear analysis perturbs it).
    pub fn newest_mut(&mut self) -> Option<&mut Beacon> {
        self.history.back_mut()
    }

    /// Forgets everything (a restarted or re-initialised receiver).
    pub fn clear(&mut self) {
        self.history.clear();
    }

    /// The newest beacon that has arrived by step `k` and was not lost, with its age in
    /// control periods (1 = sent after step k-1, the nominal latency), among those at most
    /// `window` old. A beacon sent after step s arrives at s + 1 + the V2V delay of the
    /// schedule.
    pub fn visible(&self, k: u64, faults: &FaultSchedule, window: u32) -> Option<(Beacon, u32)> {
        let k = k as i64;
        self.history.iter().rev().find_map(|b| {
            let s = b.sent_after();
            let age = k - s;
            if age < 1 || age > i64::from(window) {
                return None;
            }
            let link = faults.link(self.sender, s);
            if s + 1 + i64::from(link.delay_steps) > k {
                return None;
            }
            if faults.beacon_lost(self.sender, self.receiver, s) {
                return None;
            }
            Some((*b, age as u32))
        })
    }
}

/// The predecessor's speed and yaw rate from the follower's own measurements.
///
/// With p the predecessor's position and theta_r its heading in the follower's body frame,
/// and the follower moving at v with yaw rate omega, the predecessor's velocity in that frame
/// is `p' + omega (-p_y, p_x) + (v, 0)`; its speed is that velocity along its heading
/// `(cos theta_r, sin theta_r)`, and its yaw rate is `omega + theta_r'`. The rates are taken
/// over one sample (midpoint values) and low-passed with time constant `tau`.
#[derive(Debug, Clone)]
pub struct PredecessorEstimator {
    h: f64,
    gain: f64,
    last: Option<(u64, RelativePose, f64, f64)>,
    value: Option<(f64, f64)>,
}

impl PredecessorEstimator {
    pub fn new(tau: f64, h: f64) -> Self {
        PredecessorEstimator {
            h,
            gain: 1.0 - (-h / tau).exp(),
            last: None,
            value: None,
        }
    }

    pub fn reset(&mut self) {
        self.last = None;
        self.value = None;
    }

    /// Feeds the measurement of `step`: the predecessor's relative pose and the own odometry.
    pub fn update(&mut self, step: u64, p: &RelativePose, v: f64, omega: f64) {
        if let Some((s0, p0, v0, w0)) = self.last {
            if step == s0 + 1 {
                let h = self.h;
                let (px, py) = (0.5 * (p.x + p0.x), 0.5 * (p.y + p0.y));
                let theta = p0.theta + 0.5 * wrap_angle(p.theta - p0.theta);
                let (vm, wm) = (0.5 * (v + v0), 0.5 * (omega + w0));
                let wx = (p.x - p0.x) / h - wm * py + vm;
                let wy = (p.y - p0.y) / h + wm * px;
                let v_raw = wx * theta.cos() + wy * theta.sin();
                let w_raw = wm + wrap_angle(p.theta - p0.theta) / h;
                self.value = Some(match self.value {
                    None => (v_raw, w_raw),
                    Some((ve, we)) => {
                        (ve + self.gain * (v_raw - ve), we + self.gain * (w_raw - we))
                    }
                });
            } else {
                self.value = None;
            }
        }
        self.last = Some((step, *p, v, omega));
    }

    /// The estimate (speed [m/s], yaw rate [rad/s]) once two consecutive samples came in.
    pub fn value(&self) -> Option<(f64, f64)> {
        self.value
    }
}

/// The predecessor's relative pose `p` one sample of `h` later, from its speed and yaw rate
/// (`v_pred`, `omega_pred`) and the follower's own (`v`, `omega`): the kinematics
/// `p' = -omega J p + v_pred (cos theta_r, sin theta_r) - (v, 0)`, `theta_r' = omega_pred - omega`,
/// J the rotation by +90 degrees, integrated with the midpoint rule.
pub fn dead_reckon(
    p: &RelativePose,
    h: f64,
    v_pred: f64,
    omega_pred: f64,
    v: f64,
    omega: f64,
) -> RelativePose {
    let rate = |q: &RelativePose| {
        (
            omega * q.y + v_pred * q.theta.cos() - v,
            -omega * q.x + v_pred * q.theta.sin(),
            omega_pred - omega,
        )
    };
    let k1 = rate(p);
    let mid = RelativePose {
        x: p.x + 0.5 * h * k1.0,
        y: p.y + 0.5 * h * k1.1,
        theta: p.theta + 0.5 * h * k1.2,
    };
    let k2 = rate(&mid);
    RelativePose {
        x: p.x + h * k2.0,
        y: p.y + h * k2.1,
        theta: wrap_angle(p.theta + h * k2.2),
    }
}

/// Whether the rear neighbour's errors enter (8).
#[derive(Debug, Clone, Copy, PartialEq)]
enum CouplingState {
    Coupled,
    Decoupled,
    /// q ramps up since the step given.
    Ramping(u64),
}

/// The q of (8) in effect for a vehicle with a rear neighbour.
#[derive(Debug, Clone)]
pub struct Coupling {
    q: f64,
    band: f64,
    ramp_steps: u64,
    state: CouplingState,
}

/// What the coupling gives at a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CouplingNow {
    /// The q of (8) in effect.
    pub q: f64,
    /// The rear neighbour's (e_x, e_y) used in (8) (zero when decoupled).
    pub rear_errors: (f64, f64),
    pub decoupled: bool,
    pub recoupling: bool,
}

impl Coupling {
    pub fn new(q: f64, band: f64, ramp_steps: u64) -> Self {
        Coupling {
            q,
            band,
            ramp_steps,
            state: CouplingState::Coupled,
        }
    }

    /// Lets the rear neighbour go without the degraded mode (it does not run the coupled law,
    /// and the vehicle acts as the tail towards it): a coupling that starts again later comes
    /// in through the band and the ramp, as after a silence.
    pub fn release(&mut self) {
        self.state = CouplingState::Decoupled;
    }

    /// With the rear neighbour's fresh beacon at step `k`, or `None` when it is silent or
    /// stale.
    pub fn update(&mut self, k: u64, rear: Option<&Beacon>) -> CouplingNow {
        let decoupled = CouplingNow {
            q: 0.0,
            rear_errors: (0.0, 0.0),
            decoupled: true,
            recoupling: false,
        };
        let Some(b) = rear else {
            self.state = CouplingState::Decoupled;
            return decoupled;
        };
        if self.state == CouplingState::Decoupled {
            if b.e_x.abs() < self.band && b.e_y.abs() < self.band {
                self.state = CouplingState::Ramping(k);
            } else {
                return decoupled;
            }
        }
        let fraction = match self.state {
            CouplingState::Ramping(since) => {
                let f = if self.ramp_steps == 0 {
                    1.0
                } else {
                    (k - since) as f64 / self.ramp_steps as f64
                };
                if f >= 1.0 {
                    self.state = CouplingState::Coupled;
                }
                f.min(1.0)
            }
            _ => 1.0,
        };
        CouplingNow {
            q: self.q * fraction,
            rear_errors: (b.e_x, b.e_y),
            decoupled: false,
            recoupling: fraction < 1.0,
        }
    }
}

// Tolerances of 1e-15 to 1e-10 below are float error bounds (an ulp of 1 is 2.2e-16) of the
// few operations between the code's value and the hand-computed one, with room; where a bound
// is a statistic or copied from a run, its reason is written next to it.
#[cfg(test)]
mod tests {
    use super::*;
    use platoon_model::geometry::{relative_pose, Posture};
    use platoon_model::FaultSpec;

    fn beacon(step: i64) -> Beacon {
        Beacon {
            step: step.max(0) as u64,
            announce: u8::from(step < 0),
            vehicle: 2,
            v: step as f64,
            ..Beacon::default()
        }
    }

    fn schedule(specs: &[&str]) -> FaultSchedule {
        let f: Vec<FaultSpec> = specs.iter().map(|s| FaultSpec::parse(s).unwrap()).collect();
        FaultSchedule::new(&f, 7, 0.001, 100_000, 5)
    }

    #[test]
    fn the_nominal_beacon_is_the_previous_steps_and_the_announcement_stands_for_step_minus_one() {
        let faults = schedule(&[]);
        let mut link = BeaconLink::new(2, 3, 5);
        link.receive(&beacon(-1));
        assert_eq!(link.visible(0, &faults, 5).unwrap().1, 1);
        for k in 0..20 {
            link.receive(&beacon(k));
            // a beacon of the current step is not there yet
            let (b, age) = link.visible(k as u64, &faults, 5).unwrap();
            assert_eq!((b.sent_after(), age), (k - 1, 1));
        }
        // a silent sender: the beacons age, and drop out of the window
        assert_eq!(link.visible(24, &faults, 5).unwrap().1, 5);
        assert!(link.visible(25, &faults, 5).is_none());
    }

    #[test]
    fn a_v2v_delay_makes_beacons_arrive_late_and_loss_drops_them_per_link() {
        let faults = schedule(&["v2v:2@0.01+0.05,delay_steps=20", "v2v:2@0.07+0.02,loss=0.5"]);
        let mut to_3 = BeaconLink::new(2, 3, 30);
        let mut to_1 = BeaconLink::new(2, 1, 30);
        let mut ages = Vec::new();
        let mut lost_3 = 0;
        let mut differ = 0;
        for k in 0..100u64 {
            let seen_3 = to_3
                .visible(k, &faults, 30)
                .map(|(b, a)| (b.sent_after(), a));
            let seen_1 = to_1
                .visible(k, &faults, 30)
                .map(|(b, a)| (b.sent_after(), a));
            ages.push(seen_3.map_or(0, |s| s.1));
            if (71..90).contains(&k) {
                lost_3 += usize::from(seen_3.is_some_and(|s| s.1 > 1));
                differ += usize::from(seen_3 != seen_1);
            }
            to_3.receive(&beacon(k as i64));
            to_1.receive(&beacon(k as i64));
        }
        // sent in [10, 60) arrive 20 steps late: up to step 30 the newest arrived is the one
        // sent at 9, which ages; from 31 on, each step brings the one sent 21 steps before;
        // the one sent at 60 is on time again and overtakes the late ones
        assert_eq!(ages[10], 1);
        assert_eq!(ages[15], 6);
        assert_eq!(ages[30], 21);
        assert!(
            ages[31..=60].iter().all(|a| *a == 21),
            "{:?}",
            &ages[31..=60]
        );
        assert_eq!(ages[61], 1);
        // half the beacons are lost on each link, independently
        assert!(lost_3 > 3, "{lost_3}");
        assert!(differ > 3, "{differ}");
    }

    /// Poses of a pair driving circles: predecessor (v_p, w_p), follower (v_f, w_f).
    fn pair(t: f64) -> (Posture, Posture) {
        let (vp, wp, vf, wf) = (3.0, 0.5, 2.8, -0.3);
        let pred = Posture::new(
            1.0 + vp / wp * (wp * t).sin(),
            vp / wp * (1.0 - (wp * t).cos()),
            wp * t,
        );
        let me = Posture::new(
            vf / wf * (0.2 + wf * t).sin() - vf / wf * 0.2f64.sin(),
            -vf / wf * ((0.2 + wf * t).cos() - 0.2f64.cos()),
            0.2 + wf * t,
        );
        (pred, me)
    }

    #[test]
    fn the_sensor_estimate_recovers_the_predecessors_speed_and_yaw_rate() {
        let h = 0.001;
        let mut est = PredecessorEstimator::new(0.05, h);
        assert!(est.value().is_none());
        for k in 0..1000 {
            let t = k as f64 * h;
            let (pred, me) = pair(t);
            est.update(k, &relative_pose(&me, &pred), 2.8, -0.3);
        }
        let (v, w) = est.value().unwrap();
        // measured: v off by 1.5e-8, omega by 1e-15 (the low-pass of tau 0.05 s has had 20
        // time constants, e^-20 = 2e-9 of the start). The bounds (were 1e-4) are 1e-6: 60 times
        // the measured v error; an estimate that lags one period (v h / tau = 0.06) fails.
        assert!((v - 3.0).abs() < 1e-6, "v {v}");
        assert!((w - 0.5).abs() < 1e-6, "omega {w}");
        // a gap in the samples restarts the estimate
        est.update(5000, &RelativePose::default(), 0.0, 0.0);
        assert!(est.value().is_none());
    }

    #[test]
    fn dead_reckoning_follows_the_true_relative_pose_through_a_dropout() {
        let h = 0.001;
        let (pred, me) = pair(0.0);
        let mut p = relative_pose(&me, &pred);
        for _ in 0..1000 {
            p = dead_reckon(&p, h, 3.0, 0.5, 2.8, -0.3);
        }
        let (pred, me) = pair(1.0);
        let truth = relative_pose(&me, &pred);
        // measured after 1000 steps: x 1.9e-7, y 8.2e-8, theta 8e-15 off. The position bounds
        // (were 1e-5) are 2e-6, 10 times the measured x error (a first-order update would be
        // off by about v omega h t / 2 = 7e-4); theta integrates constant rates, so only the
        // rounding of 1000 additions (1e-13) is left: 1e-12 (was 1e-9).
        assert!((p.x - truth.x).abs() < 2e-6, "{} vs {}", p.x, truth.x);
        assert!((p.y - truth.y).abs() < 2e-6, "{} vs {}", p.y, truth.y);
        assert!((p.theta - truth.theta).abs() < 1e-12);
    }

    #[test]
    fn coupling_drops_at_once_and_comes_back_through_the_band_and_the_ramp() {
        let mut c = Coupling::new(1.0, 0.1, 100);
        let near = Beacon {
            e_x: 0.05,
            e_y: -0.02,
            ..Beacon::default()
        };
        let far = Beacon { e_x: 2.0, ..near };
        assert_eq!(c.update(0, Some(&near)).q, 1.0);
        let d = c.update(1, None);
        assert!(d.decoupled && d.q == 0.0 && d.rear_errors == (0.0, 0.0));
        // back, but far outside the band: still decoupled
        assert!(c.update(2, Some(&far)).decoupled);
        // inside the band: ramp over 100 steps
        let r = c.update(10, Some(&near));
        assert!(r.recoupling && r.q == 0.0);
        // 50 of 100 steps: 0.5 up to the rounding of one division (1e-16)
        assert!((c.update(60, Some(&near)).q - 0.5).abs() < 1e-12);
        let done = c.update(110, Some(&near));
        assert!(!done.recoupling && !done.decoupled && done.q == 1.0);
        assert_eq!(done.rear_errors, (0.05, -0.02));
        assert_eq!(c.update(111, Some(&far)).q, 1.0, "coupled stays coupled");
    }
}
