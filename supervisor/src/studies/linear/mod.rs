//! The linear analysis of the sampled closed loop of a platoon (README, "Long platoons"): the
//! Jacobian of the whole string's one-step map (plant (1) and every follower's pipeline and
//! law, as the fused runner steps them), by central finite differences of the real per-step
//! code, its spectral radius, and the transfer of an error from the tail to the front and from
//! the front to the tail.
//!
//! **Where it is linearised.** [`straight_line`] makes a scenario's steady state: the leader
//! drives straight at `leader.speed`, every follower starts on its target (`spacing` = the
//! look-ahead l, at the same speed), no noise, no disturbance, no fault. It is an exact
//! equilibrium of every law (e = 0, e-bar = 0, Gamma = 0 of (13), u = omega = 0). The state is
//! every follower's plant state (x, y, theta, v of (1)) and its memory
//! ([`vehicle_agent::FOLLOWER_STATE`]: curvature filter, the observers of (15)-(20), the
//! newest beacons of both neighbours, since V2V is one sample late). The leader is an input
//! (it drives (40) open loop), so every eigenvalue is one of the string's errors.
//!
//! **The non-smooth terms.** No replacement by hand: the finite differences (step 1e-7) see
//! each term in its small-signal form, which is the code's. The robust terms of (22), (28)
//! `k e + kbar^2 e / (|e| kbar + exp(-varsigma t))` have gain `k + kbar^2 exp(varsigma t)`
//! (at the time `t` of the linearisation); the set-valued sgn(s-bar) of (19), implicit
//! (`observer.discretisation = "implicit"`, the default), is inside its linear zone
//! (|z| <= h G) and lands s-bar on 0 every sample, i.e. the sliding mode is exact; the
//! adaptive gain gamma-hat of (17) has zero derivative there and is a parameter (gamma0 on
//! the steady state). The explicit discretisation's sgn has no derivative at 0 and is not
//! analysed this way.
//!
//! **Time.** The laws are time-varying: exp(-varsigma t) of (22), (28) and c(t) = a + b t of
//! (16)-(20). [`Linearisation::at`] steps the steady state to `t` first, so the spectral
//! radius is that of the frozen-time map at t.

pub mod eigen;
#[cfg(test)]
mod tests;

use crate::fused::deliver;
use nalgebra::{DMatrix, DVector};
use plant::{ActuationModel, StepSchedule};
use platoon_model::{Beacon, Control, Scenario, SensorSample};
use vehicle_agent::{VehicleAgent, FOLLOWER_STATE};

/// The numbers of one follower in the state: x, y, theta, v of (1), then its memory.
pub const PER_FOLLOWER: usize = 4 + FOLLOWER_STATE;
/// The finite-difference step of [`StringMap::jacobian`]: the robust terms stay linear
/// (|e| kbar << exp(-varsigma t) for t up to minutes) and the implicit sgn inside its linear
/// zone (h G ~ 1e-2), while rounding (positions ~ 100 m: 1e-14 / 1e-7) stays ~1e-7 relative.
pub const FD_STEP: f64 = 1e-7;

/// `base` at its straight-line steady state (module docs): the gains, q, lambda, the
/// observer, dt, the V2V latency, the platoon size and the leader's initial posture stay; the
/// leader drives straight at `leader.speed`, the followers start on their targets (`spacing` =
/// l), no noise, disturbance or fault.
pub fn straight_line(base: &Scenario) -> Scenario {
    steady_turn(base, 0.0)
}

/// As [`straight_line`], with the leader on a circle at the constant yaw rate `omega_deg`
/// [deg/s] from t = 0 (the curves of (40) turn at 40 deg/s) and every follower placed on that
/// circle, a chord l behind its predecessor and tangent to it; the followers settle onto
/// their steady errors on the circle within a few seconds.
pub fn steady_turn(base: &Scenario, omega_deg: f64) -> Scenario {
    let mut s = base.clone();
    s.noise.velocity_ratio = 0.0;
    s.noise.omega_ratio = 0.0;
    s.noise.relative_position_sigma = 0.0;
    s.noise.relative_heading_sigma = 0.0;
    s.disturbances.clear();
    s.faults.clear();
    s.leader.yaw_acceleration.clear();
    s.leader.acceleration.clear();
    let leader = s.initial_postures()[0];
    s.initial.spacing = s.platoon.look_ahead;
    s.initial.speed = s.leader.speed;
    s.initial.omega_deg = omega_deg;
    s.initial.postures = vec![[leader[0], leader[1], leader[2].to_degrees()]];
    if omega_deg != 0.0 {
        // on the circle of radius R = v / omega: the heading turns by 2 asin(l / 2R) per chord l
        let radius = s.leader.speed / omega_deg.to_radians();
        let turn = 2.0 * (s.platoon.look_ahead / (2.0 * radius)).asin();
        let mut p = leader;
        for _ in 0..s.platoon.followers {
            // the chord to the one behind points along the mean heading of the two
            let mid = p[2] - 0.5 * turn;
            p = [
                p[0] - s.platoon.look_ahead * mid.cos(),
                p[1] - s.platoon.look_ahead * mid.sin(),
                p[2] - turn,
            ];
            s.initial.postures.push([p[0], p[1], p[2].to_degrees()]);
        }
    }
    s
}

/// The whole string stepped as the fused runner steps it (`fused::run_fused`, without the
/// records and sinks), with its state read and written as one vector.
#[derive(Debug, Clone)]
pub struct StringMap {
    sched: StepSchedule,
    agents: Vec<Option<VehicleAgent>>,
    ask: Vec<bool>,
    sensors: Vec<SensorSample>,
    beacons: Vec<Beacon>,
    sent: Vec<bool>,
    received: Vec<Option<Control>>,
}

impl StringMap {
    /// The platoon of `scenario` after the announcement round, before step 0.
    pub fn new(scenario: &Scenario) -> Self {
        let mut sched = StepSchedule::new(scenario, ActuationModel::Plant);
        let n = sched.vehicles();
        let mut agents: Vec<Option<VehicleAgent>> = (0..n)
            .map(|i| Some(VehicleAgent::new(scenario, i as u32)))
            .collect();
        let sensors = sched.announce().to_vec();
        let beacons: Vec<Beacon> = agents
            .iter_mut()
            .zip(&sensors)
            .map(|(a, s)| a.as_mut().expect("every agent").announce(s))
            .collect();
        deliver(&mut agents, &beacons, &vec![true; n]);
        StringMap {
            sched,
            agents,
            ask: vec![false; n],
            sensors,
            beacons,
            sent: vec![false; n],
            received: vec![None; n],
        }
    }

    pub fn followers(&self) -> usize {
        self.agents.len() - 1
    }

    /// The time of the next step [s].
    pub fn time(&self) -> f64 {
        self.sched.plant().time()
    }

    /// One step of the fused runner; false (and nothing done) if the truth has diverged.
    pub fn step(&mut self) -> bool {
        let start = self.sched.begin();
        if start.diverged {
            return false;
        }
        self.ask.copy_from_slice(start.ask);
        self.sensors.copy_from_slice(start.sensors);
        for v in 0..self.agents.len() {
            self.received[v] = None;
            self.sent[v] = false;
            if !self.ask[v] {
                continue;
            }
            let Some(agent) = self.agents[v].as_mut() else {
                continue;
            };
            let out = agent.step(&self.sensors[v]);
            self.beacons[v] = out.beacon;
            self.sent[v] = true;
            match self.sched.invalid_input(&out.control) {
                Some(why) => self.sched.refuse(v, why),
                None => {
                    self.sched.accept(v);
                    self.received[v] = Some(out.control);
                }
            }
        }
        let beacons = std::mem::take(&mut self.beacons);
        deliver(&mut self.agents, &beacons, &self.sent);
        self.beacons = beacons;
        self.sched.end(&self.received);
        true
    }

    /// The state (module docs): per follower i = 1..=n, [`PER_FOLLOWER`] numbers.
    pub fn state(&self) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.followers() * PER_FOLLOWER);
        let states = self.sched.plant().states();
        for (i, a) in self.agents.iter().enumerate().skip(1) {
            let s = states[i];
            out.extend_from_slice(&[s.x, s.y, s.theta, s.v]);
            a.as_ref()
                .expect("no agent is dropped")
                .linear_state(&mut out);
        }
        out
    }

    /// Sets the state ([`StringMap::state`]'s layout).
    pub fn set_state(&mut self, x: &[f64]) {
        assert_eq!(x.len(), self.followers() * PER_FOLLOWER, "state length");
        for (i, chunk) in x.chunks(PER_FOLLOWER).enumerate() {
            let s = &mut self.sched.plant_mut().states_mut()[i + 1];
            [s.x, s.y, s.theta, s.v] = [chunk[0], chunk[1], chunk[2], chunk[3]];
            self.agents[i + 1]
                .as_mut()
                .expect("no agent is dropped")
                .set_linear_state(&chunk[4..]);
        }
    }

    /// The ground-truth errors (3) of the followers at the current state, e_x, e_y, e_theta
    /// of follower 1, then 2, ...
    pub fn errors(&self) -> Vec<f64> {
        let mut m = self.clone();
        let start = m.sched.begin();
        start
            .truth
            .errors
            .iter()
            .flat_map(|e| [e.e_x, e.e_y, e.e_theta])
            .collect()
    }

    /// Central differences of `f` at the current state, one column per state number.
    fn differences(&self, rows: usize, f: impl Fn(&mut StringMap) -> Vec<f64>) -> DMatrix<f64> {
        self.differences_with(FD_STEP, rows, f)
    }

    fn differences_with(
        &self,
        step: f64,
        rows: usize,
        f: impl Fn(&mut StringMap) -> Vec<f64>,
    ) -> DMatrix<f64> {
        let x0 = self.state();
        let mut jac = DMatrix::zeros(rows, x0.len());
        let mut x = x0.clone();
        for j in 0..x0.len() {
            let mut side = |d: f64| {
                x[j] = x0[j] + d;
                let mut m = self.clone();
                m.set_state(&x);
                x[j] = x0[j];
                f(&mut m)
            };
            let (plus, minus) = (side(step), side(-step));
            for i in 0..rows {
                jac[(i, j)] = (plus[i] - minus[i]) / (2.0 * step);
            }
        }
        jac
    }

    /// The Jacobian of the one-step map at the current state, `dx_k+1 / dx_k`.
    pub fn jacobian(&self) -> DMatrix<f64> {
        self.jacobian_with_step(FD_STEP)
    }

    /// [`StringMap::jacobian`] with another finite-difference step (a check of linearity).
    pub fn jacobian_with_step(&self, step: f64) -> DMatrix<f64> {
        let rows = self.followers() * PER_FOLLOWER;
        self.differences_with(step, rows, |m| {
            assert!(m.step(), "the perturbed string diverged in one step");
            m.state()
        })
    }

    /// The Jacobian of the errors (3) with respect to the state, `de / dx`.
    pub fn error_jacobian(&self) -> DMatrix<f64> {
        self.differences(3 * self.followers(), |m| m.errors())
    }
}

/// The sampled loop of one platoon, linearised at time `t` of its straight-line steady state.
#[derive(Debug, Clone)]
pub struct Linearisation {
    pub followers: usize,
    pub t: f64,
    pub dt: f64,
    /// x_k+1 = a x_k.
    pub a: DMatrix<f64>,
    /// e_k = c x_k (the errors (3), e_x, e_y, e_theta per follower).
    pub c: DMatrix<f64>,
    /// Every follower's heading at the linearisation [rad].
    pub headings: Vec<f64>,
}

/// The response of the linearised loop to one vehicle's displacement: the peak error of each
/// follower over the horizon, relative to the displaced follower's initial error.
#[derive(Debug, Clone, PartialEq)]
pub struct Transfer {
    /// Per follower (index 0 = follower 1): peak |e_x| (longitudinal displacement).
    pub longitudinal: Vec<f64>,
    /// Per follower: peak |e_y| (lateral displacement).
    pub lateral: Vec<f64>,
}

impl Linearisation {
    /// `scenario`'s platoon at its straight-line steady state ([`straight_line`]), stepped to
    /// `t` (at least 2 steps) and linearised there.
    pub fn at(scenario: &Scenario, t: f64) -> Self {
        Self::turning(scenario, t, 0.0).expect("the straight line is an exact equilibrium")
    }

    /// As [`Linearisation::at`] on the circle of [`steady_turn`] at `omega_deg` [deg/s];
    /// `None` if the clean platoon diverges on its way to `t`.
    pub fn turning(scenario: &Scenario, t: f64, omega_deg: f64) -> Option<Self> {
        let s = steady_turn(scenario, omega_deg);
        let mut m = StringMap::new(&s);
        // at least two steps: step 0 reuses the announcement round's samples and initialises
        // the observers (e-hat(0) = e-bar(0)) and filters, step 1 is the first regular one
        let steps = ((t / s.time.dt).round() as u64).max(2);
        for _ in 0..steps {
            if !m.step() {
                return None;
            }
        }
        Some(Linearisation {
            followers: m.followers(),
            t: m.time(),
            dt: s.time.dt,
            a: m.jacobian(),
            c: m.error_jacobian(),
            headings: m.sched.plant().states()[1..]
                .iter()
                .map(|v| v.theta)
                .collect(),
        })
    }

    pub fn spectrum(&self) -> Option<eigen::Spectrum> {
        eigen::spectral_radius(&self.a)
    }

    /// The peak errors of every follower over `horizon` seconds after follower `from`
    /// (1-based) is displaced by 1 mm backwards (longitudinal) or to the left (lateral), each
    /// relative to the initial error of `from` it causes. Follower i's displacement moves
    /// e_i and e_i+1 of (3); the tail's moves only its own.
    pub fn transfer(&self, from: usize, horizon: f64) -> Transfer {
        assert!((1..=self.followers).contains(&from), "follower {from}");
        let a = eigen::Sparse::new(&self.a);
        let c = eigen::Sparse::new(&self.c);
        let steps = (horizon / self.dt).round() as usize;
        let n = self.followers;
        let run = |coord: usize, channel: usize| {
            let mut x = DVector::zeros(self.a.nrows());
            x[(from - 1) * PER_FOLLOWER + coord] = if coord == 0 { -1e-3 } else { 1e-3 };
            let mut next = DVector::zeros(x.len());
            let mut e = DVector::zeros(3 * n);
            c.mul_into(&x, &mut e);
            let scale = e[3 * (from - 1) + channel].abs();
            let mut peak = vec![0.0f64; n];
            for _ in 0..=steps {
                c.mul_into(&x, &mut e);
                if !e.iter().all(|v| v.is_finite()) {
                    // an unstable loop overflows within the horizon: its peaks are unbounded
                    return vec![f64::INFINITY; n];
                }
                for (i, p) in peak.iter_mut().enumerate() {
                    *p = p.max(e[3 * i + channel].abs());
                }
                a.mul_into(&x, &mut next);
                std::mem::swap(&mut x, &mut next);
            }
            peak.iter().map(|p| p / scale).collect()
        };
        Transfer {
            longitudinal: run(0, 0),
            lateral: run(1, 1),
        }
    }
}

/// The growth of the linearised loop from a generic initial state: the power iteration of
/// `a` over `horizon` seconds, renormalised every step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Growth {
    /// ln(||x_K|| / ||x_K/2||) / (K/2 dt) [1/s]: the growth rate of the dominant mode over the
    /// second half (ln of the spectral radius / dt once the dominant mode dominates).
    pub rate: f64,
    /// max_k ||x_k|| / ||x_0||: the largest transient amplification over the horizon.
    pub peak: f64,
    /// Where the state is at the end (the dominant mode, once it dominates), from its plant
    /// numbers (x, y, theta, v in each follower's body frame) over the last second.
    pub mode: ModeShape,
}

/// Where a mode of the string lives, from the plant numbers of its vector.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ModeShape {
    /// The follower (1-based) with the largest share.
    pub follower: usize,
    /// The share of the followers behind the middle of the platoon.
    pub rear_half: f64,
    /// The share of the across-track position and theta in each follower's body frame (the
    /// rest: along-track position and v).
    pub lateral: f64,
}

/// Adds the squares of each follower's plant numbers of `x` in its body frame (heading
/// `headings[i]`): along, across, theta, v.
fn add_body_squares(x: &DVector<f64>, headings: &[f64], sq: &mut [[f64; 4]]) {
    for (i, (q, th)) in sq.iter_mut().zip(headings).enumerate() {
        let b = i * PER_FOLLOWER;
        let (c, s) = (th.cos(), th.sin());
        let along = c * x[b] + s * x[b + 1];
        let across = -s * x[b] + c * x[b + 1];
        for (acc, v) in q.iter_mut().zip([along, across, x[b + 2], x[b + 3]]) {
            *acc += v * v;
        }
    }
}

/// [`ModeShape`] of accumulated body-frame squares ([`add_body_squares`]).
fn mode_shape(sq: &[[f64; 4]]) -> ModeShape {
    let followers = sq.len();
    let per: Vec<f64> = sq.iter().map(|q| q.iter().sum()).collect();
    let total: f64 = per.iter().sum();
    if total <= 0.0 {
        return ModeShape::default();
    }
    let lateral: f64 = sq.iter().map(|q| q[1] + q[2]).sum();
    let follower = (0..followers).fold(0, |b, i| if per[i] > per[b] { i } else { b }) + 1;
    ModeShape {
        follower,
        rear_half: per[followers / 2..].iter().sum::<f64>() / total,
        lateral: lateral / total,
    }
}

impl Linearisation {
    /// [`Growth`] over `horizon` seconds from a fixed generic initial state (every number of
    /// the state non-zero, of varying size and sign).
    pub fn growth(&self, horizon: f64) -> Growth {
        let a = eigen::Sparse::new(&self.a);
        let dim = self.a.nrows();
        let mut x = DVector::from_fn(dim, |i, _| ((i * 7919) % 1013) as f64 / 1013.0 - 0.4987);
        let mut next = DVector::zeros(dim);
        let steps = ((horizon / self.dt).round() as usize).max(2);
        let (mut log_norm, mut half, mut peak) = (0.0f64, 0.0f64, 0.0f64);
        let mut sq = vec![[0.0; 4]; self.followers];
        let last = steps.saturating_sub((1.0 / self.dt).round() as usize);
        let n0 = x.norm();
        x /= n0;
        for k in 1..=steps {
            a.mul_into(&x, &mut next);
            std::mem::swap(&mut x, &mut next);
            let nrm = x.norm();
            if nrm == 0.0 {
                return Growth {
                    rate: f64::NEG_INFINITY,
                    peak,
                    mode: ModeShape::default(),
                };
            }
            log_norm += nrm.ln();
            x /= nrm;
            peak = peak.max(log_norm);
            if k == steps / 2 {
                half = log_norm;
            }
            if k > last {
                add_body_squares(&x, &self.headings, &mut sq);
            }
        }
        Growth {
            rate: (log_norm - half) / ((steps - steps / 2) as f64 * self.dt),
            peak: peak.exp(),
            mode: mode_shape(&sq),
        }
    }
}

/// One platoon length's line of the analysis ([`analyse`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Analysis {
    pub followers: usize,
    /// The eigenvalues' spectral radius (`None`: not asked, or the QR iteration did not
    /// converge).
    pub spectrum: Option<eigen::Spectrum>,
    pub growth: Growth,
    /// Peak |e_x|, |e_y| of follower 1 after the tail is displaced ([`Linearisation::transfer`]).
    pub rear_to_front: (f64, f64),
    /// Peak |e_x|, |e_y| of the tail after follower 1 is displaced.
    pub front_to_rear: (f64, f64),
}

impl Analysis {
    /// The spectral radius the growth rate implies, exp(rate dt).
    pub fn growth_radius(&self, dt: f64) -> f64 {
        (self.growth.rate * dt).exp()
    }

    /// The linear loop grows (rate > 0 over the horizon, or a spectral radius above 1).
    pub fn unstable(&self) -> bool {
        self.growth.rate > 0.0 || self.spectrum.is_some_and(|s| s.radius > 1.0)
    }
}

/// `scenario` (its `platoon.followers`) linearised at `t` on its steady state at the yaw rate
/// `omega_deg` ([`steady_turn`]): eigenvalues if `eigen`, the growth over `horizon` seconds,
/// the transfers over `horizon` seconds (infinite if they overflow). `None` if the clean
/// platoon diverges before `t`.
pub fn analyse(
    scenario: &Scenario,
    t: f64,
    omega_deg: f64,
    eigen: bool,
    horizon: f64,
) -> Option<Analysis> {
    let lin = Linearisation::turning(scenario, t, omega_deg)?;
    let n = lin.followers;
    let back = lin.transfer(n, horizon);
    let ahead = lin.transfer(1, horizon);
    Some(Analysis {
        followers: n,
        spectrum: if eigen { lin.spectrum() } else { None },
        growth: lin.growth(horizon),
        rear_to_front: (back.longitudinal[0], back.lateral[0]),
        front_to_rear: (ahead.longitudinal[n - 1], ahead.lateral[n - 1]),
    })
}
