//! The schema of a resolved scenario: one type per table of the TOML file, with the quantities
//! derived from them (steps, initial postures, the fault schedule, beacon ages).

use super::remote::RemoteSpec;
use crate::faults::{FaultSchedule, FaultSpec};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::fmt;

/// A fully resolved scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name of the scenario.
    pub name: String,
    /// One line saying what the scenario is.
    pub description: String,
    /// Seed of every random stream of the run (noise, random disturbances, V2V loss): any u64.
    /// TOML integers stop at 9223372036854775807, so a larger seed is written as a string,
    /// decimal or hexadecimal after `0x` (`seed = "18446744073709551615"`).
    #[serde(with = "super::seed")]
    #[schemars(schema_with = "super::seed::schema")]
    pub seed: u64,
    pub platoon: PlatoonSpec,
    pub time: TimeSpec,
    pub plant: PlantSpec,
    pub leader: LeaderSpec,
    pub initial: InitialSpec,
    /// Disturbances of eq. (1), each on one channel for a set of vehicles; they add up.
    pub disturbances: Vec<DisturbanceSpec>,
    pub noise: NoiseSpec,
    /// Latency and loss of every V2V link for the whole run (faults add to them).
    pub v2v: V2vSpec,
    pub controller: ControllerSpec,
    pub metrics: MetricsSpec,
    /// What the platoon does when a vehicle, a link or a sensor fails.
    pub degraded: DegradedSpec,
    /// Faults scheduled in simulation time (`--fault SPEC` adds to them).
    #[serde(default)]
    pub faults: Vec<FaultSpec>,
    /// Published results to print next to ours (e.g. the paper's Table 2).
    #[serde(default)]
    pub reference_results: Vec<ReferenceResult>,
    /// Vehicles that differ from the platoon-wide settings (a heterogeneous platoon), at most
    /// one entry per follower.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub vehicles: Vec<VehicleSpec>,
    /// Vehicles driven by a program of the user's own in place of the built-in agent
    /// (`--agent VEHICLE=COMMAND` adds to them), at most one entry per vehicle.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub agents: Vec<AgentSpec>,
    /// Vehicles whose agent runs on another host, over Zenoh (`--remote`, `--zenoh-listen`).
    #[serde(default, skip_serializing_if = "RemoteSpec::is_default")]
    pub remote: RemoteSpec,
}

/// A program of the user's own as a vehicle's agent (`docs/AGENT-PROTOCOL.md`): started for
/// that vehicle, with the run's identity in its environment, and supervised like a built-in
/// agent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct AgentSpec {
    /// The vehicle (0 = the leader, 1..n the followers).
    pub vehicle: usize,
    /// The program and its arguments, run without a shell; a program without a `/` is looked
    /// up in `PATH`, a relative path is taken from the working directory.
    pub command: Vec<String>,
}

/// What one follower does differently from the rest of the platoon (a heterogeneous
/// platoon): its method, its gains, its look-ahead and its length. What it leaves out is the
/// platoon's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct VehicleSpec {
    /// The follower (1..n).
    pub id: usize,
    /// Its method, in place of `controller.kind`.
    pub controller: Option<ControllerKind>,
    /// Its look-ahead distance l of (2) [m]: where its target sits behind its predecessor
    /// (the ground truth of `/plant/truth` measures its errors (3) with it too).
    pub look_ahead: Option<f64>,
    /// Its bumper-to-bumper length [m]: the gap to its predecessor is the centre distance
    /// minus half of each one's length.
    pub vehicle_length: Option<f64>,
    /// Its gains: a table of the keys of `[controller]` it changes (`lambda`, `q`,
    /// `[vehicles.gains.c3] k_x = 2.0`, ...; `kind` is `controller` above), put over the
    /// platoon's `[controller]` when the scenario is resolved. The resolved scenario holds the
    /// whole table.
    pub gains: Option<ControllerSpec>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PlatoonSpec {
    /// Number of followers n (vehicles 1..n; vehicle 0 is the leader).
    pub followers: usize,
    /// Look-ahead distance l of (2) [m].
    pub look_ahead: f64,
    /// Bumper-to-bumper length of a vehicle [m]: the gap between consecutive vehicles is their
    /// centre distance minus this (a collision below zero).
    pub vehicle_length: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TimeSpec {
    /// Control (sampling) period [s].
    pub dt: f64,
    /// Simulated time [s].
    pub duration: f64,
}

impl TimeSpec {
    /// Number of control steps of the run.
    pub fn steps(&self) -> u64 {
        (self.duration / self.dt).round() as u64
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PlantSpec {
    /// RK4 sub-steps per control period.
    pub substeps: u32,
    /// Time constant of the low-pass on each vehicle's curvature, from which the ground-truth
    /// alpha of `/plant/truth` is taken [s]; the controllers filter with
    /// `controller.curvature_tau` (both 0.1 s in the paper's scenarios).
    pub truth_curvature_tau: f64,
    /// Which angular rate the ground-truth curvature kappa = rate / v of (2) is taken from.
    pub truth_alpha: TruthAlpha,
    /// The largest |u| an actuator takes [m/s^2]: a control beyond it (or not finite) is
    /// refused as a fault of the agent (`fault_detected`, `invalid_control`) and the vehicle
    /// is held as with no control. A sanity bound against broken agents, not a saturation.
    pub max_u: f64,
    /// The largest |omega| (and |omega_dot| in [rad/s^2]) an actuator takes [rad/s].
    pub max_omega: f64,
}

/// The angular rate of the predecessor from which the ground truth takes kappa of (2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum TruthAlpha {
    /// omega_i-1, the angular velocity (input) of (1), as (2) defines kappa and as the
    /// controllers use it: the truth errors are the paper's e of (3).
    AngularVelocity,
    /// theta-dot_i-1 = omega_i-1 + delta_omega_i-1, the true yaw rate (disturbance included).
    YawRate,
}

/// A piecewise-constant segment `value` on `[start, end)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct YawSegment {
    pub start: f64,
    pub end: f64,
    /// Yaw acceleration [deg/s^2].
    pub deg_per_s2: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct AccelSegment {
    pub start: f64,
    pub end: f64,
    /// Longitudinal acceleration [m/s^2].
    pub m_per_s2: f64,
}

/// The virtual leader's reference profile, eq. (40) / (44).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LeaderSpec {
    /// Initial speed v_0 [m/s].
    pub speed: f64,
    /// Piecewise-constant yaw acceleration, integrated into omega_0.
    pub yaw_acceleration: Vec<YawSegment>,
    /// Piecewise-constant longitudinal acceleration, integrated into v_0.
    #[serde(default)]
    pub acceleration: Vec<AccelSegment>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct InitialSpec {
    /// `[x, y, theta_deg]` of vehicles 0, 1, ... in (m, m, deg). Vehicles beyond the list are
    /// placed `spacing` behind the last listed one, along its heading.
    pub postures: Vec<[f64; 3]>,
    /// Spacing of vehicles placed by rule [m].
    pub spacing: f64,
    /// Initial speed of the followers [m/s] (the leader starts at `leader.speed`).
    pub speed: f64,
    /// Initial angular velocity of every vehicle [deg/s].
    pub omega_deg: f64,
}

/// The channel of eq. (1) a disturbance enters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Channel {
    /// delta_v: kinematic disturbance on the speed in the position equations [m/s].
    DeltaV,
    /// delta_omega: kinematic disturbance on the yaw rate [rad/s].
    DeltaOmega,
    /// delta_a: external dynamic disturbance on the acceleration [m/s^2].
    DeltaA,
    /// f_i(x, y, v, t): unmodelled dynamics on the acceleration [m/s^2].
    F,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DisturbanceSpec {
    pub channel: Channel,
    /// Vehicle ids it acts on; empty = every follower.
    pub vehicles: Vec<usize>,
    pub profile: Profile,
}

/// The time profile of a disturbance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Profile {
    /// `amplitude sin(frequency t + phase) exp(-((t - center - center_shift_per_vehicle i)/width)^2)`,
    /// the paper's windowed sine.
    WindowedSine {
        amplitude: f64,
        /// [rad/s]
        frequency: f64,
        phase: f64,
        center: f64,
        center_shift_per_vehicle: f64,
        width: f64,
    },
    /// A constant `value`.
    Constant { value: f64 },
    /// `value` from `at` on.
    Step { value: f64, at: f64 },
    /// `slope (t - start)` on `[start, end)`, held at its last value after `end`.
    Ramp { slope: f64, start: f64, end: f64 },
    /// `amplitude sin(frequency t + phase)`.
    Harmonic {
        amplitude: f64,
        frequency: f64,
        phase: f64,
    },
    /// Seeded random: Gaussian knots of standard deviation `sigma` every `correlation_time`
    /// seconds, linearly interpolated; a pure function of (seed, vehicle, channel, t).
    Random { sigma: f64, correlation_time: f64 },
    /// Rolling resistance and aerodynamic drag `-linear v - quadratic v |v|` (for `f`, `delta_a`).
    Drag { linear: f64, quadratic: f64 },
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct NoiseSpec {
    /// Multiplicative noise on every measured longitudinal speed v (own odometry; what the
    /// beacons carry): sigma = ratio/3, clipped at ratio.
    pub velocity_ratio: f64,
    /// Multiplicative noise on every measured angular velocity omega (own odometry; the
    /// angular velocity a vehicle reports in its beacon): sigma = ratio/3, clipped at ratio.
    pub omega_ratio: f64,
    /// Gaussian noise on the sensed relative position of the predecessor [m].
    pub relative_position_sigma: f64,
    /// Gaussian noise on the sensed relative heading of the predecessor [rad].
    pub relative_heading_sigma: f64,
}

/// The V2V links of the whole platoon, for the whole run [ours]. A beacon sent after step k
/// is nominally used at step k + 1 (one control period of latency); `delay` adds to that.
/// A `v2v` fault on a vehicle acts on top (the larger delay and loss apply).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct V2vSpec {
    /// Extra latency of every beacon [s], rounded to whole control periods.
    pub delay: f64,
    /// Probability that a beacon is lost on its way to each receiver (a pure function of
    /// seed, sender, receiver and step).
    pub loss: f64,
}

/// The platoon control method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// AISMDOB (15)-(20) with (22), (24), (28).
    Proposed,
    /// The proposed controller with the ISMDOB: adaptive law (17) off.
    C1,
    /// SMC of eq. (39) on the coupled errors.
    C2,
    /// Extended look-ahead tracking of ref. [24].
    C3,
    /// Previous-vehicle following (Fig. 4a): the SMC law of ref. [26] with alpha = 0, uncoupled.
    Follow,
}

impl ControllerKind {
    pub const ALL: [ControllerKind; 5] = [
        ControllerKind::Proposed,
        ControllerKind::C1,
        ControllerKind::C2,
        ControllerKind::C3,
        ControllerKind::Follow,
    ];

    pub fn name(self) -> &'static str {
        match self {
            ControllerKind::Proposed => "proposed",
            ControllerKind::C1 => "c1",
            ControllerKind::C2 => "c2",
            ControllerKind::C3 => "c3",
            ControllerKind::Follow => "follow",
        }
    }

    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == s)
    }
}

impl fmt::Display for ControllerKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// How a continuous-time law is turned into a per-sample update.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Discretisation {
    /// Forward Euler of the printed law.
    Explicit,
    /// Backward Euler of the discontinuous / stiff part (see the controller docs).
    Implicit,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ControllerSpec {
    pub kind: ControllerKind,
    /// lambda of (8).
    pub lambda: f64,
    /// q of (8) for vehicles 1..n-1 (the tail uses 0).
    pub q: f64,
    /// Time constant of the low-pass on the predecessor's curvature [s].
    pub curvature_tau: f64,
    /// Speed-loop gain of the velocity-command methods (C2, C3, follow) [1/s].
    pub velocity_servo_gain: f64,
    /// Where a follower takes its neighbours' information from [ours]: `beacons` (the paper's
    /// method over V2V) or `predicted` (latency-compensated; docs/studies.md, "Beyond the paper").
    pub neighbours: NeighbourInfo,
    /// A variant of the proposed method and C1 for long platoons [ours]: `paper` (the printed
    /// law) or `leader_speed` (the virtual leader's speed fed forward in place of the
    /// predecessor's; docs/studies.md, "Long platoons").
    pub variant: ControllerVariant,
    pub observer: ObserverSpec,
    pub proposed: ProposedGains,
    pub c2: SmcGains,
    pub c3: LookAheadGains,
}

/// A variant of the proposed method (and of C1, the same law) [ours; docs/studies.md, "Long
/// platoons"]. The other methods ignore it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ControllerVariant {
    /// The law as printed: the X, Y lines of (22) feed forward Phi of (7) with the
    /// predecessor's speed v_i-1.
    Paper,
    /// The X, Y lines of (22) feed forward Phi of (7) with the virtual leader's reference speed
    /// v_0(t) of (40)/(44) in place of v_i-1 (a predecessor-leader topology for the speed: every
    /// follower knows the leader's reference). The observers' Gamma of (13) keeps the
    /// predecessor's Phi, so Delta-hat estimates the same lumped disturbance as in the paper and
    /// does not cancel the difference. A follower's speed then follows v_0 plus its own
    /// correction instead of v_i-1 plus its own, and a speed change does not pass down the
    /// string undamped.
    LeaderSpeed,
}

/// Where a follower takes its neighbours' information from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum NeighbourInfo {
    /// The newest beacons as sent: the predecessor's v and omega of (2), (7), and the rear
    /// neighbour's e_x, e_y of (8), one control period old or more.
    Beacons,
    /// Latency-compensated: the rear neighbour's e_x, e_y carried from its newest beacon to
    /// the current step with the kinematics (4)-(6) and the own motion since then; and, when
    /// the predecessor's beacon is late (older than the nominal control period), its v and
    /// omega from the own sensor (the change of its relative pose and the own odometry: no V2V
    /// latency).
    Predicted,
}

/// Gains of the AISMDOB (15)-(20), the same for the x, y and theta channels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ObserverSpec {
    pub a: f64,
    pub b: f64,
    pub gamma0: f64,
    pub mu: f64,
    pub eta: f64,
    pub eta_bar: f64,
    pub discretisation: Discretisation,
}

/// Gains of (22) and (28).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ProposedGains {
    pub k_x: f64,
    pub k_y: f64,
    pub k_theta: f64,
    pub k_v: f64,
    pub kbar_x: f64,
    pub kbar_y: f64,
    pub kbar_theta: f64,
    pub kbar_v: f64,
    /// varsigma (printed also as zeta) of (22), (28).
    pub varsigma: f64,
    /// Floor on the time-varying term exp(-varsigma t) of the robust terms of (22) and (28)
    /// [ours]: the x, y, theta and u lines use `max(exp(-varsigma t), decay_floor)`, so their
    /// small-signal gains `k + kbar^2 / decay` stop growing at `k + kbar^2 / decay_floor`, from
    /// `t = ln(1 / decay_floor) / varsigma` on. 0 = the paper's law, whose gains grow without
    /// bound and which loses stability at varsigma t of about 4 (docs/studies.md, "Long runs").
    /// With a floor, the `4 exp(-varsigma t)` of (33)-(36) becomes `4 decay_floor`: ultimate
    /// boundedness instead of asymptotic convergence. In [0, 1].
    pub decay_floor: f64,
    pub u_discretisation: Discretisation,
}

/// Gains of the SMC law (39) (C2 and follow).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SmcGains {
    pub a: f64,
    pub a_bar: f64,
    pub b: f64,
    pub b_bar: f64,
    /// Boundary layer of the sat terms.
    pub d: f64,
}

/// Gains of the Kanayama-type extended look-ahead tracking law (C3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LookAheadGains {
    /// Along-track gain [1/s].
    pub k_x: f64,
    /// Cross-track gain [1/m^2].
    pub k_y: f64,
    /// Heading gain [1/m].
    pub k_theta: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MetricsSpec {
    /// `[start, end]` of the disturbance window for peak errors and the mesh ratio [s].
    pub disturbance_window: [f64; 2],
    /// `[start, end]` over which the path departure is measured [s] (a curve without
    /// disturbance, once the start-up transient is over).
    pub path_departure_window: [f64; 2],
    /// k_0 of eq. (42) [s]; peak and settling time are taken over `[0, observer_from]`.
    pub observer_from: f64,
    /// Interval whose 3-sigma band defines the observer settling time [s].
    pub observer_steady: [f64; 2],
}

/// The degraded modes of the platoon (docs/faults.md, "Studying faults").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DegradedSpec {
    /// A vehicle whose control does not arrive keeps its last control this long [s] ...
    pub hold: f64,
    /// ... then the plant brakes it to a stop at this deceleration [m/s^2].
    pub brake_deceleration: f64,
    /// A neighbour's beacon older than this [s] is not used: the vehicle decouples from a
    /// stale rear neighbour (q = 0) and takes a stale predecessor's speed and yaw rate from its
    /// own sensor (the coupled loop's delay margin is about 5-10 ms).
    pub stale_after: f64,
    /// A rear neighbour that is back is coupled again once its |e_x| and |e_y| are below this
    /// [m] ...
    pub recouple_band: f64,
    /// ... with q ramping from 0 to its value over this time [s].
    pub recouple_ramp: f64,
    /// Time constant of the low-pass on the sensor-based estimate of the predecessor's speed
    /// and yaw rate [s].
    pub estimate_tau: f64,
    /// An agent whose sensor steps jump by more than this [s] (it was stopped or starved)
    /// re-initialises its observer and filters from its sensor.
    pub reinit_after: f64,
    /// Lockstep: an agent that has not answered within this wall-clock time [s] is declared
    /// silent (a detection event; the platoon goes on without it).
    pub step_timeout: f64,
    /// Lockstep: how long the plant waits for a restarted agent to join [s, wall clock].
    pub restart_timeout: f64,
    /// A follower whose predecessor is slower than this fraction of `leader.speed` (a
    /// vehicle braking to a stop ahead) leaves the platoon law for a stop-and-go law that
    /// keeps its distance and never turns on the spot; it returns above twice the fraction.
    pub low_speed: f64,
}

/// A published result to compare with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ReferenceResult {
    pub controller: ControllerKind,
    pub e_xy_mae_cm: f64,
    pub e_theta_mae_deg: f64,
    pub e_xy_rmse_cm: f64,
    pub e_theta_rmse_deg: f64,
}

impl Scenario {
    /// The command of vehicle `id`'s own agent program, if it has one (`[[agents]]`).
    pub fn agent_command(&self, id: usize) -> Option<&[String]> {
        self.agents
            .iter()
            .find(|a| a.vehicle == id)
            .map(|a| a.command.as_slice())
    }

    /// The method follower `id` runs: its `[[vehicles]]` entry's, else `controller.kind`.
    pub fn controller_of(&self, id: usize) -> ControllerKind {
        self.vehicle(id)
            .and_then(|v| v.controller)
            .unwrap_or(self.controller.kind)
    }

    /// The gains of follower `id`: its `[[vehicles]]` entry's (resolved over `[controller]`),
    /// else `[controller]`; the leader's and a vehicle beyond the tail's are `[controller]`.
    pub fn gains_of(&self, id: usize) -> &ControllerSpec {
        self.vehicle(id)
            .and_then(|v| v.gains.as_ref())
            .unwrap_or(&self.controller)
    }

    /// The look-ahead distance l of (2) of follower `id` [m]: its own, else
    /// `platoon.look_ahead`.
    pub fn look_ahead_of(&self, id: usize) -> f64 {
        self.vehicle(id)
            .and_then(|v| v.look_ahead)
            .unwrap_or(self.platoon.look_ahead)
    }

    /// The length of vehicle `id` (0 = the leader, which has `platoon.vehicle_length`) [m].
    pub fn vehicle_length_of(&self, id: usize) -> f64 {
        self.vehicle(id)
            .and_then(|v| v.vehicle_length)
            .unwrap_or(self.platoon.vehicle_length)
    }

    /// The lengths of vehicles 0..=n [m].
    pub fn vehicle_lengths(&self) -> Vec<f64> {
        (0..=self.platoon.followers)
            .map(|i| self.vehicle_length_of(i))
            .collect()
    }

    fn vehicle(&self, id: usize) -> Option<&VehicleSpec> {
        self.vehicles.iter().find(|v| v.id == id)
    }

    /// True when some follower differs from the platoon-wide settings: another method than
    /// `controller.kind`, other gains, look-ahead or length.
    pub fn is_heterogeneous(&self) -> bool {
        (1..=self.platoon.followers).any(|i| {
            self.controller_of(i) != self.controller.kind
                || self.gains_of(i) != &self.controller
                || self.look_ahead_of(i) != self.platoon.look_ahead
                || self.vehicle_length_of(i) != self.platoon.vehicle_length
        })
    }
}

impl Scenario {
    /// The resolved scenario as TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a scenario serializes to TOML")
    }

    /// The JSON Schema of the resolved scenario.
    pub fn json_schema() -> String {
        let mut schema = schemars::schema_for!(Scenario);
        schema.insert(
            "$comment".into(),
            "@generated by `platoon schema` (platoon_model::Scenario::json_schema): do not edit; regenerate with PLATOON_REGENERATE=1 cargo test -p platoon-model".into(),
        );
        let mut s = serde_json::to_string_pretty(&schema).expect("schema serializes");
        s.push('\n');
        s
    }

    /// `[x, y, theta]` (m, m, rad) of vehicles 0..=n: the listed postures, then the placement rule.
    pub fn initial_postures(&self) -> Vec<[f64; 3]> {
        let n = self.platoon.followers;
        let mut out: Vec<[f64; 3]> = self
            .initial
            .postures
            .iter()
            .take(n + 1)
            .map(|p| [p[0], p[1], p[2].to_radians()])
            .collect();
        if out.is_empty() {
            out.push([0.0, 0.0, 0.0]);
        }
        while out.len() < n + 1 {
            let last = *out.last().expect("non-empty");
            let s = self.initial.spacing;
            out.push([
                last[0] - s * last[2].cos(),
                last[1] - s * last[2].sin(),
                last[2],
            ]);
        }
        out
    }

    /// The reference result for `kind`, if the scenario carries one; none for a mixed platoon
    /// (`[[vehicles]]` with another method), whose numbers are not the paper's method's.
    pub fn reference(&self, kind: ControllerKind) -> Option<&ReferenceResult> {
        if self.is_heterogeneous() {
            return None;
        }
        self.reference_results.iter().find(|r| r.controller == kind)
    }

    /// The fault schedule of the run, compiled to steps, with the platoon-wide V2V latency
    /// and loss of `[v2v]` on every link.
    pub fn fault_schedule(&self) -> FaultSchedule {
        FaultSchedule::new(
            &self.faults,
            self.platoon.followers + 1,
            self.time.dt,
            self.time.steps(),
            self.seed,
        )
        .with_base_link(crate::faults::LinkFault {
            delay_steps: self.v2v_delay_steps(),
            loss: self.v2v.loss,
        })
    }

    /// `v2v.delay` in control periods.
    pub fn v2v_delay_steps(&self) -> u32 {
        (self.v2v.delay / self.time.dt).round() as u32
    }

    /// `degraded.stale_after` in control periods (at least 1: the nominal beacon age).
    pub fn stale_after_steps(&self) -> u32 {
        ((self.degraded.stale_after / self.time.dt).round() as u32).max(1)
    }

    /// How old a neighbour's beacon may be and still be looked at (used, or reported as the
    /// measured age) [control periods]: beyond the staleness limit and the largest V2V delay.
    pub fn link_window_steps(&self) -> u32 {
        self.stale_after_steps()
            .max(self.fault_schedule().max_link_delay_steps() + 1)
            + 1
    }
}
