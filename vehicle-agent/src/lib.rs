//! Vehicle agents: the virtual leader driving the reference profile (40)/(44), and the
//! followers running one of the paper's platoon control methods.
//!
//! An agent sees only its own sensor sample and the beacons its neighbours sent over V2V (the
//! previous step's, nominally); never the ground truth. The same code runs in the in-process
//! (`fused`) runner and in a vehicle-agent process.
//!
//! # Where each equation is
//! | paper | function |
//! |---|---|
//! | (2) target posture, alpha | [`platoon_model::geometry::target_posture`], [`platoon_model::geometry::arc_angle`] |
//! | (3) relative posture errors | [`platoon_model::geometry::relative_errors_from_sensed`] |
//! | (7) Phi | [`phi`] |
//! | (8), (37) coupled errors, Q, the norm of Q^-1 against n | [`coupled_error`], [`coupling_matrix`], [`coupling_gain`] |
//! | (9) e-bar-theta | in [`ProposedLaw`] and [`SmcLaw`] (`e_theta - theta_pse`) |
//! | (13)-(14) Gamma | in [`ProposedLaw`] |
//! | (15)-(20) AISMDOB | [`Aismdob::estimate`], [`Aismdob::advance`] |
//! | (22) X, Y | [`ProposedLaw`], with [`robust_term`] |
//! | (24) v_pse, theta_pse | [`pseudo_variables`] |
//! | (28) omega, u | [`ProposedLaw`], [`velocity_input`] |
//! | (39) C2 | [`SmcLaw`] |
//! | (40), (44) leader | [`LeaderReference`] |
//! | ref. [24] C3 | [`LookAheadLaw`] |
//!
//! # Which test checks each equation
//! One test per equation at a generic point (every input non-zero, asymmetric; Delta-hat,
//! alpha, alpha-dot, q and the rear errors non-zero), against values written out by hand from
//! the printed equation, tolerance 1e-12 relative (1e-9 for the finite-difference checks of the
//! dynamics). `scripts/mutate-laws.py` flips the sign of each term of (13), (22), (27), (28),
//! (24), (39) one at a time and checks that these tests fail (`docs/MUTATION-CHECK.md`).
//!
//! | paper | test (module `equation_tests` of the crate, of `laws` or of `observer`) |
//! |---|---|
//! | (2) | `eq_2_target_posture_and_arc_angle_have_each_term_of_the_printed_form`, `eq_2_3_7_8_the_follower_pipeline_feeds_the_law_the_printed_alpha_errors_phi_and_coupling` |
//! | (3) | `eq_3_relative_errors_rotate_the_offset_from_the_target_by_theta_minus_alpha`, the pipeline test |
//! | (4)-(6) | `eq_4_to_6_error_dynamics_with_disturbances_are_v_terms_plus_phi_plus_delta` (long and short forms, disturbances of (1) non-zero) |
//! | (7) | `laws::eq_7_phi_has_each_term_of_the_printed_definition_at_a_generic_point`; delta of (7) in the (4)-(6) test; the pipeline test |
//! | (8) | `laws::eq_8_coupled_error_is_lambda_own_minus_q_rear_at_a_generic_point`, the pipeline test |
//! | (9) | `laws::eq_9_e_bar_theta_is_e_theta_minus_the_pseudo_heading_of_the_estimates` |
//! | (10)-(12), (14) | `eq_10_to_14_coupled_error_dynamics_are_the_laws_gamma_plus_the_lumped_disturbance` |
//! | (13) | `laws::eq_13_gamma_has_each_term_of_the_printed_definition_and_drives_the_prediction_15`, the (10)-(14) and pipeline tests |
//! | (15)-(20) | `observer::eq_15_to_20_explicit_observer_sample_has_each_term_of_the_printed_observer`, `observer::eq_17_to_20_implicit_observer_sample_off_the_surface_has_each_term`, `observer::eq_17_to_20_implicit_observer_sample_reaching_the_surface_lands_on_s_bar_zero`, `observer::eq_17_frozen_for_c1_the_ismdob_keeps_gamma_hat`; (15) in the law also by the (13) test |
//! | (21) | `laws::eq_21_the_closed_loop_x_y_rows_are_gamma_plus_delta_with_x_y_of_22` |
//! | (22) | `laws::eq_22_and_24_x_y_lines_have_each_term_of_the_printed_law_at_a_generic_point`; the `leader_speed` variant (Phi of (7) with v_0): `laws::variant_leader_speed_eq_22_x_y_lines_feed_forward_eq_7_phi_of_v0_while_eq_13_gamma_keeps_v_pred`, `variant_leader_speed_the_pipeline_feeds_forward_eq_7_phi_with_the_leaders_speed_of_eq_40` |
//! | (37) Q^-1 norm | `laws::tests::coupling_gain_is_the_infinity_norm_of_q_inverse_of_eq_37_and_grows_with_n_iff_q_ge_lambda` |
//! | (23) | `laws::eq_23_the_rotated_residuals_vanish_on_the_pseudo_velocity_of_the_law` |
//! | (24) | the (22) test; `laws::tests::pseudo_variables_of_eq_24_zero_the_residuals_xi_of_eq_26` |
//! | (25) | `laws::eq_25_theta_equals_its_half_angle_form_on_the_laws_pseudo_heading` |
//! | (26) | `laws::eq_26_xi_is_the_velocity_error_and_theta_terms_on_the_laws_pseudo_variables` |
//! | (27), (28) u | `laws::eq_27_and_28_u_line_explicit_has_each_term_of_the_printed_law_at_a_generic_point`, `laws::eq_27_and_28_u_line_implicit_solves_backward_euler_of_the_printed_law_at_a_generic_point` |
//! | (28) omega | `laws::eq_28_omega_line_has_each_term_of_the_printed_law_at_a_generic_point` |
//! | (39) | `laws::eq_39_c2_law_has_each_term_of_the_printed_smc_law_at_a_generic_point` (both branches of sat) |
//! | (40) | `eq_40_the_simulation_leader_integrates_the_printed_yaw_acceleration` |
//! | (44) | `eq_44_the_experiment_leader_integrates_the_printed_yaw_acceleration` (`scenarios/paper-experiment.toml`) |
//!
//! # Degraded modes (ours)
//! A follower keeps working when its neighbours or its sensor fail (the `[degraded]` keys):
//! - the predecessor's beacon is missing or older than `stale_after`: its speed and yaw rate
//!   come from the follower's own sensor ([`PredecessorEstimator`]), mode
//!   `predecessor_from_sensor`;
//! - the rear neighbour's beacon is missing or stale: q = 0 of (8), mode `decoupled`; once it is
//!   fresh and inside `recouple_band`, q ramps back over `recouple_ramp` ([`Coupling`]);
//! - the sensor lost the predecessor: its relative pose is dead-reckoned ([`dead_reckon`]);
//! - the predecessor is far below cruise speed (it is stopping): a stop-and-go law keeps the
//!   distance and never turns on the spot ([`stop_and_go`]), mode `low_speed`; the paper's laws
//!   are tuned for cruise speed and lose stability near standstill (their pseudo heading (24)
//!   swings round as the speed vanishes);
//! - the sensor steps jump by more than `reinit_after` (the agent was stopped, or is a restart):
//!   the observer and filters start again from the sensor.
//!
//! ```
//! use platoon_model::{Scenario, SensorSample};
//! use vehicle_agent::VehicleAgent;
//! let scenario = Scenario::paper_sim();
//! let mut leader = VehicleAgent::new(&scenario, 0);
//! let sensor = SensorSample { v: 3.0, ..SensorSample::default() };
//! let out = leader.step(&sensor);
//! assert_eq!(out.control.omega, 0.0); // omega_0(0) = 0 in eq. (40)
//! ```

pub mod client;
#[cfg(test)]
mod equation_tests;
#[cfg(test)]
mod golden;
mod laws;
mod linear_state;
mod neighbours;
mod observer;
mod process;
#[cfg(feature = "zenoh")]
pub mod remote;

pub use laws::{
    coupled_error, coupling_gain, coupling_matrix, phi, pseudo_variables, robust_decay,
    robust_term, velocity_input, Command, FollowerStep, LookAheadLaw, Phi, PlatoonController,
    ProposedLaw, SmcLaw,
};
pub use linear_state::FOLLOWER_STATE;
pub use neighbours::{dead_reckon, BeaconLink, Coupling, CouplingNow, PredecessorEstimator};
pub use observer::{Aismdob, ObserverState};
pub use process::{run_agent_process, run_loop_on, AgentLink, AgentProcessError, ENV_TEST_HOOK};

use platoon_model::geometry::{
    arc_angle, arc_angle_rate, path_curvature, relative_errors_from_sensed, CurvatureFilter,
    RelativeErrors, RelativePose,
};
use platoon_model::{
    Beacon, Control, ControllerKind, ControllerVariant, FaultSchedule, Mode, ModeSet,
    NeighbourInfo, ObserverTelemetry, Scenario, SensorSample,
};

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

/// Which neighbour a beacon comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// Vehicle i - 1, ahead.
    Predecessor,
    /// Vehicle i + 1, behind.
    Rear,
}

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

/// The degraded-mode settings a follower uses, in control periods.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Limits {
    /// Beacons older than this are not used.
    stale_steps: u32,
    /// Beacons older than this are not looked at.
    window: u32,
    /// A jump of the sensor steps beyond this re-initialises the agent.
    reinit_steps: u64,
    /// The stop-and-go law takes over below this predecessor speed, and hands back above twice
    /// it [m/s].
    low_speed: f64,
    /// The stop-and-go law's largest acceleration and deceleration [m/s^2].
    max_accel: f64,
}

impl Limits {
    fn new(s: &Scenario) -> Self {
        Limits {
            stale_steps: s.stale_after_steps(),
            window: s.link_window_steps(),
            reinit_steps: (s.degraded.reinit_after / s.time.dt).round() as u64,
            low_speed: s.degraded.low_speed * s.leader.speed.max(0.0),
            max_accel: 2.0 * s.degraded.brake_deceleration,
        }
    }
}

/// A follower: the common pipeline of Algorithm 1 (curvature, alpha, (3), (8), (7)), a law,
/// and the degraded modes of the module docs.
#[derive(Debug, Clone)]
pub struct FollowerAgent {
    id: u32,
    h: f64,
    look_ahead: f64,
    lambda: f64,
    is_tail: bool,
    /// alpha = 0 in (2) for the previous-vehicle following method.
    use_arc: bool,
    curvature_tau: f64,
    curvature: CurvatureFilter,
    law: Law,
    /// The law as constructed, for a re-initialisation.
    fresh_law: Law,
    faults: FaultSchedule,
    limits: Limits,
    pred: BeaconLink,
    rear: BeaconLink,
    estimator: PredecessorEstimator,
    coupling: Coupling,
    /// The last step computed.
    last_step: Option<u64>,
    /// The last relative pose of the predecessor (sensed or dead-reckoned) and the
    /// predecessor motion used with it.
    last_pose: Option<RelativePose>,
    last_pred: Option<(f64, f64)>,
    last_errors: RelativeErrors,
    /// The stop-and-go law is in charge (the platoon law starts afresh when it hands back).
    low_speed: bool,
    /// The noise on the angular velocity of the beacons.
    reported_omega: ReportedOmega,
    /// Where the neighbours' information comes from (`controller.neighbours`).
    neighbours: NeighbourInfo,
    /// The rear neighbour's errors extrapolated over their age (`predicted`).
    rear_predictor: RearPredictor,
    /// The virtual leader's reference, whose speed the X, Y lines of (22) feed forward in
    /// the `leader_speed` variant (`controller.variant`); `None` in the paper's method.
    leader_speed: Option<LeaderReference>,
}

/// The rear neighbour's errors (3) carried from its newest beacon to the current step with the
/// kinematics (4)-(6) (no disturbance), integrated over the beacon's age: a vehicle knows its
/// own motion since then (its speed, its commands, and the alpha of (2) its rear neighbour
/// takes from them), and the rear neighbour's speed and angular velocity from the beacon.
/// With i the own vehicle and r = i + 1:
/// `e_x' = v_r cos e_theta + (omega_i - alpha') e_y - v_i cos alpha - l (omega_i - alpha'/2) sin(alpha/2)`,
/// `e_y' = v_r sin e_theta + (alpha' - omega_i) e_x - v_i sin alpha + l (omega_i - alpha'/2) cos(alpha/2)`,
/// `e_theta' = omega_r - omega_i + alpha'` (forward Euler over each control period).
#[derive(Debug, Clone)]
pub struct RearPredictor {
    h: f64,
    look_ahead: f64,
    /// The own motion per step: (step, v, omega, alpha, alpha-dot), oldest first.
    history: std::collections::VecDeque<(u64, f64, f64, f64, f64)>,
    capacity: usize,
    /// The curvature filter the rear neighbour runs on this vehicle's (v, omega).
    curvature: CurvatureFilter,
    curvature_tau: f64,
}

impl RearPredictor {
    pub fn new(h: f64, look_ahead: f64, curvature_tau: f64, window: u32) -> Self {
        let capacity = window as usize + 2;
        RearPredictor {
            h,
            look_ahead,
            history: std::collections::VecDeque::with_capacity(capacity),
            capacity,
            curvature: CurvatureFilter::new(curvature_tau, h),
            curvature_tau,
        }
    }

    /// Records the own motion over the period that starts at `step`.
    pub fn record(&mut self, step: u64, v: f64, omega: f64) {
        let (kappa, kappa_dot) = self.curvature.update(path_curvature(v, omega));
        let l = self.look_ahead;
        let entry = (
            step,
            v,
            omega,
            arc_angle(l, kappa),
            arc_angle_rate(l, kappa, kappa_dot),
        );
        if self.history.len() == self.capacity {
            self.history.pop_front();
        }
        self.history.push_back(entry);
    }

    /// The errors of the rear neighbour's beacon `b` carried to step `k`.
    pub fn predict(&self, b: &Beacon, k: u64) -> (f64, f64) {
        let from = b.sent_after().max(0) as u64;
        let (mut ex, mut ey, mut et) = (b.e_x, b.e_y, b.e_theta);
        let l = self.look_ahead;
        for &(step, v, w, a, ad) in &self.history {
            if step < from || step >= k {
                continue;
            }
            let m = w - 0.5 * ad;
            let dx = b.v * et.cos() + (w - ad) * ey - v * a.cos() - l * m * (0.5 * a).sin();
            let dy = b.v * et.sin() + (ad - w) * ex - v * a.sin() + l * m * (0.5 * a).cos();
            let dt = b.omega - w + ad;
            ex += self.h * dx;
            ey += self.h * dy;
            et += self.h * dt;
        }
        (ex, ey)
    }

    pub fn reset(&mut self) {
        self.history.clear();
        self.curvature = CurvatureFilter::new(self.curvature_tau, self.h);
    }
}

/// The method a follower runs; each variant implements [`PlatoonController`].
// One law per agent, stepped in place: no boxing, no indirection on the per-step path of the
// built-in laws (only a user's own law, `Custom`, is behind a pointer).
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum Law {
    /// Proposed (adaptive) or C1 (frozen adaptive gain).
    Proposed(ProposedLaw),
    /// C2, or follow with alpha = 0 and q = 0.
    Smc(SmcLaw),
    /// C3.
    LookAhead(LookAheadLaw),
    /// A law of the user's own ([`FollowerAgent::with_controller`]).
    Custom(CustomLaw),
}

impl Law {
    /// The built-in law of follower `id` of `scenario`: its own method (`[[vehicles]]`) or the
    /// platoon's, with the scenario's gains.
    pub fn built_in(scenario: &Scenario, id: u32) -> Law {
        let c = scenario.gains_of(id as usize);
        let h = scenario.time.dt;
        match scenario.controller_of(id as usize) {
            ControllerKind::Proposed => Law::Proposed(ProposedLaw::new(c, true, h)),
            ControllerKind::C1 => Law::Proposed(ProposedLaw::new(c, false, h)),
            ControllerKind::C2 | ControllerKind::Follow => Law::Smc(SmcLaw::new(c)),
            ControllerKind::C3 => Law::LookAhead(LookAheadLaw::new(c)),
        }
    }
}

impl PlatoonController for Law {
    fn control(&mut self, step: &FollowerStep, telemetry: &mut ObserverTelemetry) -> Command {
        match self {
            Law::Proposed(l) => l.control(step, telemetry),
            Law::Smc(l) => l.control(step, telemetry),
            Law::LookAhead(l) => l.control(step, telemetry),
            Law::Custom(l) => l.0.control(step, telemetry),
        }
    }
}

/// A user's own [`PlatoonController`], boxed. It is `Clone`: the follower keeps the law as
/// constructed and starts again from a copy of it after a re-initialisation (a gap in the
/// steps longer than `degraded.reinit_after`) and after a low-speed spell.
pub struct CustomLaw(Box<dyn DynLaw>);

impl CustomLaw {
    pub fn new<L: PlatoonController + Clone + Send + 'static>(law: L) -> Self {
        CustomLaw(Box::new(law))
    }
}

impl Clone for CustomLaw {
    fn clone(&self) -> Self {
        CustomLaw(self.0.clone_box())
    }
}

impl std::fmt::Debug for CustomLaw {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("CustomLaw(..)")
    }
}

/// A [`PlatoonController`] that can be cloned behind a pointer.
trait DynLaw: PlatoonController + Send {
    fn clone_box(&self) -> Box<dyn DynLaw>;
}

impl<L: PlatoonController + Clone + Send + 'static> DynLaw for L {
    fn clone_box(&self) -> Box<dyn DynLaw> {
        Box::new(self.clone())
    }
}

impl FollowerAgent {
    /// Follower `id` of `scenario`, running its own method (`[[vehicles]]`) or the platoon's.
    pub fn new(scenario: &Scenario, id: u32) -> Self {
        FollowerAgent::with_law(scenario, id, Law::built_in(scenario, id))
    }

    /// Follower `id` of `scenario` with a law of the user's own: the whole pipeline of the
    /// vehicle's method (curvature, alpha of (2), errors (3), coupling (8) with its lambda and
    /// q, the degraded modes and the stop-and-go law at low speed) around `law` in place of
    /// the method's law. The law sees a [`FollowerStep`] and returns a [`Command`].
    pub fn with_controller<L: PlatoonController + Clone + Send + 'static>(
        scenario: &Scenario,
        id: u32,
        law: L,
    ) -> Self {
        FollowerAgent::with_law(scenario, id, Law::Custom(CustomLaw::new(law)))
    }

    /// Follower `id` of `scenario` running `law` in the pipeline of its method.
    pub fn with_law(scenario: &Scenario, id: u32, law: Law) -> Self {
        let c = scenario.gains_of(id as usize);
        let kind = scenario.controller_of(id as usize);
        let h = scenario.time.dt;
        let uncoupled = matches!(kind, ControllerKind::C3 | ControllerKind::Follow);
        let limits = Limits::new(scenario);
        let d = &scenario.degraded;
        let i = id as usize;
        FollowerAgent {
            id,
            h,
            look_ahead: scenario.look_ahead_of(i),
            lambda: if uncoupled { 1.0 } else { c.lambda },
            is_tail: i == scenario.platoon.followers,
            use_arc: kind != ControllerKind::Follow,
            curvature_tau: c.curvature_tau,
            curvature: CurvatureFilter::new(c.curvature_tau, h),
            fresh_law: law.clone(),
            law,
            faults: scenario.fault_schedule(),
            limits,
            pred: BeaconLink::new(i - 1, i, limits.window),
            rear: BeaconLink::new(i + 1, i, limits.window),
            estimator: PredecessorEstimator::new(d.estimate_tau, h),
            coupling: Coupling::new(
                if uncoupled { 0.0 } else { c.q },
                d.recouple_band,
                (d.recouple_ramp / h).round() as u64,
            ),
            last_step: None,
            last_pose: None,
            last_pred: None,
            last_errors: RelativeErrors::default(),
            low_speed: false,
            reported_omega: ReportedOmega::new(scenario, id),
            neighbours: c.neighbours,
            // the rear neighbour's errors (3) are its own: its look-ahead, its curvature filter
            rear_predictor: RearPredictor::new(
                h,
                scenario.look_ahead_of(i + 1),
                scenario.gains_of(i + 1).curvature_tau,
                limits.window,
            ),
            leader_speed: (c.variant == ControllerVariant::LeaderSpeed)
                .then(|| LeaderReference::new(scenario)),
        }
    }

    /// A beacon of a neighbour arrived (the receiver keeps it until a step can use it).
    pub fn receive(&mut self, side: Side, b: &Beacon) {
        match side {
            Side::Predecessor => self.pred.receive(b),
            Side::Rear => self.rear.receive(b),
        }
    }

    /// The beacon sent before step 0, so that step 0 already has neighbour information: own
    /// odometry and the errors (3) with alpha = 0 (the predecessor's curvature is not known yet).
    pub fn announce(&mut self, sensor: &SensorSample) -> Beacon {
        let e = relative_errors_from_sensed(&sensor.predecessor, self.look_ahead, 0.0);
        Beacon {
            step: 0,
            vehicle: self.id,
            announce: 1,
            _reserved: [0; 3],
            v: sensor.v,
            omega: sensor.omega,
            e_x: e.e_x,
            e_y: e.e_y,
            e_theta: e.e_theta,
        }
    }

    /// Starts again from the sensor: observer, filters and the predecessor estimate.
    fn reinitialise(&mut self) {
        self.law = self.fresh_law.clone();
        self.curvature = CurvatureFilter::new(self.curvature_tau, self.h);
        self.estimator.reset();
        self.rear_predictor.reset();
        self.last_pose = None;
    }

    /// One step of Algorithm 1 with the neighbours' beacons received so far: the predecessor's
    /// pose and motion, alpha of (2), the errors (3), the coupling (8), the law, the beacon.
    pub fn step(&mut self, sensor: &SensorSample) -> AgentOutput {
        let k = sensor.step;
        let t = k as f64 * self.h;
        let skipped = match self.last_step {
            Some(last) if k > last + 1 => k - last - 1,
            _ => 0,
        };
        // the telemetry reports a jump only when it re-initialised the agent: a step or two
        // skipped under load is a deadline miss, and the observer goes on
        let reinitialised = if skipped > self.limits.reinit_steps {
            self.reinitialise();
            skipped
        } else {
            0
        };
        self.last_step = Some(k);
        let mut modes = ModeSet::EMPTY;
        let window = self.limits.window;
        let pred = self.pred.visible(k, &self.faults, window);
        let rear = self.rear.visible(k, &self.faults, window);
        let pose = self.predecessor_pose(k, sensor, &mut modes);
        let (v_pred, omega_pred) = self.predecessor_motion(pred, sensor, &mut modes);
        let (kappa, kappa_dot) = self.curvature.update(path_curvature(v_pred, omega_pred));
        let (alpha, alpha_dot) = if self.use_arc {
            (
                arc_angle(self.look_ahead, kappa),
                arc_angle_rate(self.look_ahead, kappa, kappa_dot),
            )
        } else {
            (0.0, 0.0)
        };
        // (3) from the relative pose (the last errors if there has never been one)
        let e = match pose {
            Some(p) => relative_errors_from_sensed(&p, self.look_ahead, alpha),
            None => self.last_errors,
        };
        self.last_pose = pose;
        self.last_errors = e;
        let coupling = self.coupling_now(k, rear);
        modes = modes
            .with(Mode::Decoupled, coupling.decoupled)
            .with(Mode::Recoupling, coupling.recoupling);
        let q = coupling.q;
        let phi_now = phi(v_pred, omega_pred, alpha, alpha_dot, self.look_ahead, &e);
        // the variant's feed-forward: Phi of (7) with v_0(t) in place of v_i-1
        let phi_feedforward = match &self.leader_speed {
            Some(r) => phi(
                r.speed(t),
                omega_pred,
                alpha,
                alpha_dot,
                self.look_ahead,
                &e,
            ),
            None => phi_now,
        };
        let step = FollowerStep {
            t,
            v: sensor.v,
            e,
            e_bar_x: coupled_error(self.lambda, q, e.e_x, coupling.rear_errors.0),
            e_bar_y: coupled_error(self.lambda, q, e.e_y, coupling.rear_errors.1),
            phi: phi_now,
            phi_feedforward,
            v_pred,
            omega_pred,
            alpha_dot,
        };
        let age = |seen: Option<(Beacon, u32)>| seen.map_or(-1, |(_, a)| a as i32);
        let mut tm = ObserverTelemetry {
            step: k,
            vehicle: self.id,
            coupled: u32::from(q > 0.0),
            kappa,
            alpha,
            alpha_dot,
            q_coupling: q,
            pred_beacon_age: age(pred),
            rear_beacon_age: if self.is_tail { -1 } else { age(rear) },
            modes: modes.bits(),
            skipped_steps: reinitialised.min(u64::from(u32::MAX)) as u32,
            ..ObserverTelemetry::default()
        };
        let cmd = self.command(&step, pose.as_ref(), sensor.v, &mut tm);
        if self.neighbours == NeighbourInfo::Predicted {
            self.rear_predictor.record(k, sensor.v, cmd.omega);
        }
        self.output(k, sensor, cmd, e, tm)
    }

    /// The predecessor's relative pose at step `k`: sensed, else dead-reckoned through a
    /// dropout (none before the first measurement).
    fn predecessor_pose(
        &mut self,
        k: u64,
        sensor: &SensorSample,
        modes: &mut ModeSet,
    ) -> Option<RelativePose> {
        if sensor.has_predecessor != 0 {
            self.estimator
                .update(k, &sensor.predecessor, sensor.v, sensor.omega);
            return Some(sensor.predecessor);
        }
        *modes = modes.with(Mode::DeadReckoning, true);
        self.estimator.reset();
        match (self.last_pose, self.last_pred) {
            (Some(p), Some((vp, wp))) => {
                Some(dead_reckon(&p, self.h, vp, wp, sensor.v, sensor.omega))
            }
            _ => None,
        }
    }

    /// The predecessor's v, omega: its fresh beacon, else the sensor's estimate, else the last
    /// values (or the own odometry before any).
    fn predecessor_motion(
        &mut self,
        pred: Option<(Beacon, u32)>,
        sensor: &SensorSample,
        modes: &mut ModeSet,
    ) -> (f64, f64) {
        let fresh_pred = pred.filter(|(_, age)| *age <= self.limits.stale_steps);
        let predicted = self.neighbours == NeighbourInfo::Predicted;
        let motion = match fresh_pred {
            // latency-compensated: a late beacon's motion is replaced by the own sensor's
            // estimate where there is one
            Some((b, age)) if predicted && age > 1 => {
                self.estimator.value().unwrap_or((b.v, b.omega))
            }
            Some((b, _)) => (b.v, b.omega),
            None => {
                *modes = modes.with(Mode::PredecessorFromSensor, true);
                self.estimator
                    .value()
                    .or(self.last_pred)
                    .unwrap_or((sensor.v, 0.0))
            }
        };
        self.last_pred = Some(motion);
        motion
    }

    /// The coupling of (8) at step `k`: q from the coupling state and the rear neighbour's
    /// errors (predicted to step `k` in the `predicted` variant), q = 0 at the tail.
    fn coupling_now(&mut self, k: u64, rear: Option<(Beacon, u32)>) -> CouplingNow {
        if self.is_tail {
            return CouplingNow {
                q: 0.0,
                rear_errors: (0.0, 0.0),
                decoupled: false,
                recoupling: false,
            };
        }
        let fresh_rear = rear.filter(|(_, age)| *age <= self.limits.stale_steps);
        let fresh_rear = match fresh_rear {
            Some((b, _)) if self.neighbours == NeighbourInfo::Predicted => {
                let (e_x, e_y) = self.rear_predictor.predict(&b, k);
                Some(Beacon { e_x, e_y, ..b })
            }
            other => other.map(|(b, _)| b),
        };
        self.coupling.update(k, fresh_rear.as_ref())
    }

    /// The command of the step: the law, or the stop-and-go law below cruise speed ahead (a
    /// stopping predecessor), with hysteresis; the law starts afresh after a low-speed spell.
    fn command(
        &mut self,
        step: &FollowerStep,
        pose: Option<&RelativePose>,
        v: f64,
        tm: &mut ObserverTelemetry,
    ) -> laws::Command {
        let was_low = self.low_speed;
        self.low_speed = if was_low {
            step.v_pred < 2.0 * self.limits.low_speed
        } else {
            step.v_pred < self.limits.low_speed
        };
        if self.low_speed {
            tm.modes = ModeSet::from_bits(tm.modes)
                .with(Mode::LowSpeed, true)
                .bits();
            return laws::stop_and_go(
                pose,
                self.look_ahead,
                v,
                step.v_pred,
                self.h,
                self.limits.max_accel,
            );
        }
        if was_low {
            self.law = self.fresh_law.clone();
        }
        self.law.control(step, tm)
    }

    /// The control, the beacon (the velocity information the neighbours use, as measured:
    /// noisy, `noise.velocity_ratio`, `noise.omega_ratio`; the own speed, and the angular
    /// velocity driven over the coming period) and the telemetry of step `k`.
    fn output(
        &mut self,
        k: u64,
        sensor: &SensorSample,
        cmd: laws::Command,
        e: RelativeErrors,
        tm: ObserverTelemetry,
    ) -> AgentOutput {
        AgentOutput {
            control: Control {
                step: k,
                vehicle: self.id,
                _reserved: 0,
                u: cmd.u,
                omega: cmd.omega,
                omega_dot: 0.0,
            },
            beacon: Beacon {
                step: k,
                vehicle: self.id,
                announce: 0,
                _reserved: [0; 3],
                v: sensor.v,
                omega: self.reported_omega.measure(cmd.omega, k),
                e_x: e.e_x,
                e_y: e.e_y,
                e_theta: e.e_theta,
            },
            telemetry: Some(tm),
        }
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

/// The leader (vehicle 0) drives the reference; followers run the scenario's method.
#[allow(clippy::large_enum_variant)] // one agent per process, held by value
#[derive(Debug, Clone)]
pub enum VehicleAgent {
    Leader(LeaderAgent),
    Follower(FollowerAgent),
}

impl VehicleAgent {
    pub fn new(scenario: &Scenario, id: u32) -> Self {
        if id == 0 {
            VehicleAgent::Leader(LeaderAgent::new(scenario))
        } else {
            VehicleAgent::Follower(FollowerAgent::new(scenario, id))
        }
    }

    /// Vehicle `id` of `scenario` with a law of the user's own
    /// ([`FollowerAgent::with_controller`]); the leader (id 0) drives the reference and has no
    /// use for `law`.
    pub fn with_controller<L: PlatoonController + Clone + Send + 'static>(
        scenario: &Scenario,
        id: u32,
        law: L,
    ) -> Self {
        if id == 0 {
            VehicleAgent::Leader(LeaderAgent::new(scenario))
        } else {
            VehicleAgent::Follower(FollowerAgent::with_controller(scenario, id, law))
        }
    }

    /// The beacon sent before step 0.
    pub fn announce(&mut self, sensor: &SensorSample) -> Beacon {
        match self {
            VehicleAgent::Leader(_) => Beacon {
                step: 0,
                vehicle: 0,
                announce: 1,
                v: sensor.v,
                omega: sensor.omega,
                ..Beacon::default()
            },
            VehicleAgent::Follower(f) => f.announce(sensor),
        }
    }

    /// A neighbour's beacon arrived (the leader has no use for them).
    pub fn receive(&mut self, side: Side, b: &Beacon) {
        if let VehicleAgent::Follower(f) = self {
            f.receive(side, b);
        }
    }

    /// One control step with the beacons received so far.
    pub fn step(&mut self, sensor: &SensorSample) -> AgentOutput {
        match self {
            VehicleAgent::Leader(l) => l.step(sensor),
            VehicleAgent::Follower(f) => f.step(sensor),
        }
    }
}

#[cfg(test)]
mod tests;
