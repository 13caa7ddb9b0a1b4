//! A follower's agent ([`FollowerAgent`]): the common pipeline of Algorithm 1 around its law,
//! and the degraded modes of the crate docs.

use crate::laws::{self, coupled_error, phi, FollowerStep, PlatoonController};
use crate::leader::LeaderReference;
use crate::method::{CustomLaw, Law};
use crate::neighbours::{
    dead_reckon, BeaconLink, Coupling, CouplingNow, PredecessorEstimator, Side,
};
use crate::output::{AgentOutput, ReportedOmega};
use crate::rear_predictor::RearPredictor;
use platoon_model::geometry::{
    arc_angle, arc_angle_rate, path_curvature, relative_errors_from_sensed, CurvatureFilter,
    RelativeErrors, RelativePose,
};
use platoon_model::{
    Beacon, Control, ControllerKind, ControllerVariant, FaultSchedule, Mode, ModeSet,
    NeighbourInfo, ObserverTelemetry, Scenario, SensorSample,
};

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
/// and the degraded modes of the crate docs.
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
    pub(crate) curvature: CurvatureFilter,
    pub(crate) law: Law,
    /// The law as constructed, for a re-initialisation.
    fresh_law: Law,
    faults: FaultSchedule,
    limits: Limits,
    pub(crate) pred: BeaconLink,
    pub(crate) rear: BeaconLink,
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
    /// The beacons say this vehicle runs the coupled law of (8) with the error definition (3)
    /// (`Beacon::coupled_law`): the built-in proposed law and C1, or a law whose author says
    /// so ([`FollowerAgent::declaring_coupled_law`]).
    declares_coupled_law: bool,
    /// The vehicle's method is the proposed one or C1: it couples (8) only to a rear neighbour
    /// that declares the coupled law, and acts as the tail (q = 0) towards one that does not.
    /// (C2 couples whatever its rear neighbour runs, as in the paper's Table 2.)
    couples_declaring_rear_only: bool,
    /// What the rear neighbour's newest beacon in the link window declared (`None` before
    /// any).
    rear_declares: Option<bool>,
}

impl FollowerAgent {
    /// Follower `id` of `scenario`, running its own method (`[[vehicles]]`) or the platoon's.
    pub fn new(scenario: &Scenario, id: u32) -> Self {
        FollowerAgent::with_law(scenario, id, Law::built_in(scenario, id))
    }

    /// Follower `id` of `scenario` with a law of the user's own: the whole pipeline of the
    /// vehicle's method (curvature, alpha of (2), errors (3), coupling (8) with its lambda and
    /// q, the degraded modes and the stop-and-go law at low speed) around `law` in place of
    /// the method's law. The law sees a [`FollowerStep`] and returns a [`Command`](laws::Command).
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
        let declares_coupled_law = matches!(law, Law::Proposed(_));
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
            declares_coupled_law,
            couples_declaring_rear_only: matches!(
                kind,
                ControllerKind::Proposed | ControllerKind::C1
            ),
            rear_declares: None,
        }
    }

    /// Declares in its beacons (`Beacon::coupled_law`) that this vehicle runs the coupled law
    /// of (8) with the paper's error definition (3), or not: a proposed predecessor couples
    /// this vehicle's errors into its own (8) only when it declares. The built-in proposed
    /// law and C1 declare; `follow`, C2, C3 and a law of the user's own
    /// ([`FollowerAgent::with_controller`]) do not unless they say so here.
    pub fn declaring_coupled_law(mut self, declares: bool) -> Self {
        self.declares_coupled_law = declares;
        self
    }

    /// Whether the beacons declare the coupled law of (8)
    /// ([`FollowerAgent::declaring_coupled_law`]).
    pub fn declares_coupled_law(&self) -> bool {
        self.declares_coupled_law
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
            coupled_law: u8::from(self.declares_coupled_law),
            _reserved: [0; 2],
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
        // skipped under load is a deadline miss, and the observer goes on over the periods
        // that passed: the plant held the last control, so the law's observers (15)-(20)
        // propagate with Gamma of (13)-(14) and Delta-hat held, and the curvature filter
        // behind alpha of (2) steps over all of them with its input held
        let (reinitialised, periods) = if skipped > self.limits.reinit_steps {
            self.reinitialise();
            (skipped, 1)
        } else if skipped > 0 {
            // (not when the stop-and-go law had the command: the law starts afresh after it)
            if !self.low_speed {
                self.law.propagate(skipped);
            }
            (0, skipped + 1)
        } else {
            (0, 1)
        };
        self.last_step = Some(k);
        let mut modes = ModeSet::EMPTY;
        let window = self.limits.window;
        let pred = self.pred.visible(k, &self.faults, window);
        let rear = self.rear.visible(k, &self.faults, window);
        let pose = self.predecessor_pose(k, sensor, &mut modes);
        let (v_pred, omega_pred) = self.predecessor_motion(pred, sensor, &mut modes);
        let (kappa, kappa_dot) = self
            .curvature
            .update_over(path_curvature(v_pred, omega_pred), periods);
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
    /// errors (predicted to step `k` in the `predicted` variant), q = 0 at the tail. A
    /// proposed or C1 vehicle whose rear neighbour does not declare the coupled law (its
    /// newest beacon in the link window, fresh or not) acts as the tail towards it: q = 0,
    /// without the `decoupled` mode (that is for a silent or stale neighbour that couples).
    fn coupling_now(&mut self, k: u64, rear: Option<(Beacon, u32)>) -> CouplingNow {
        let tail = CouplingNow {
            q: 0.0,
            rear_errors: (0.0, 0.0),
            decoupled: false,
            recoupling: false,
        };
        if self.is_tail {
            return tail;
        }
        if let Some((b, _)) = &rear {
            self.rear_declares = Some(b.declares_coupled_law());
        }
        if self.couples_declaring_rear_only && self.rear_declares == Some(false) {
            // a rear neighbour that later declares comes in through the band and the ramp
            self.coupling.release();
            return tail;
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
                coupled_law: u8::from(self.declares_coupled_law),
                _reserved: [0; 2],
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
