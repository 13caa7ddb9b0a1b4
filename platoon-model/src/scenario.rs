//! The scenario schema: everything a run depends on, besides the code.
//!
//! A scenario file is TOML. It is read *on top of* the built-in paper scenario
//! ([`PAPER_SIM_TOML`], `scenarios/paper-sim.toml`): tables merge key by key, arrays and scalars
//! replace. `--set key.path=value` overrides apply to the merged document, then the result is
//! deserialized with `deny_unknown_fields` everywhere and validated. Every error names the source
//! (file or override), the key and what was expected.
//!
//! ```
//! use platoon_model::{Scenario, ScenarioSource};
//! let s = Scenario::resolve(ScenarioSource::BuiltIn, &["platoon.followers=3".into()]).unwrap();
//! assert_eq!(s.platoon.followers, 3);
//! assert_eq!(s.initial_postures().len(), 4);
//! ```

use crate::faults::{validate_faults, FaultSchedule, FaultSpec};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};

/// The paper's simulation scenario (Section V-A, Table 1), the default of `platoon run`.
pub const PAPER_SIM_TOML: &str = include_str!("../../scenarios/paper-sim.toml");

/// The largest scenario file that is read [bytes] (the paper's scenarios are about 5 KB).
pub const MAX_SCENARIO_FILE_BYTES: u64 = 1 << 20;
/// The most followers a scenario may have.
pub const MAX_FOLLOWERS: usize = 512;
/// The most control steps (`time.duration / time.dt`) a run may have.
pub const MAX_STEPS: u64 = 100_000_000;
/// The most RK4 sub-steps per control period.
pub const MAX_SUBSTEPS: u32 = 1000;
/// The longest scenario `name` [bytes] (it names the default recording, `NAME.mcap`).
pub const MAX_NAME_BYTES: usize = 200;

const BUILT_IN_LABEL: &str = "<built-in paper-sim>";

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
    #[serde(with = "seed_format")]
    #[schemars(schema_with = "seed_format::schema")]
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
    /// method over V2V) or `predicted` (latency-compensated; README, "Beyond the paper").
    pub neighbours: NeighbourInfo,
    pub observer: ObserverSpec,
    pub proposed: ProposedGains,
    pub c2: SmcGains,
    pub c3: LookAheadGains,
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
    /// bound and which loses stability at varsigma t of about 4 (README, "Long runs"). With a
    /// floor, the `4 exp(-varsigma t)` of (33)-(36) becomes `4 decay_floor`: ultimate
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

/// The degraded modes of the platoon (README, "Studying faults").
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

/// One `key.path=value` override and where it came from, for error messages.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Override {
    pub origin: String,
    pub spec: String,
}

impl Override {
    /// An override given as `--set SPEC`.
    pub fn set(spec: &str) -> Override {
        Override {
            origin: format!("--set `{spec}`"),
            spec: spec.to_string(),
        }
    }

    /// An override that a named option (`--dt 0.002`) stands for.
    pub fn option(option: &str, value: &str, spec: String) -> Override {
        Override {
            origin: format!("{option} {value}"),
            spec,
        }
    }
}

/// Where the scenario text comes from.
#[derive(Debug, Clone)]
pub enum ScenarioSource {
    /// The built-in paper-sim scenario.
    BuiltIn,
    /// A TOML file, read on top of the built-in scenario.
    File(PathBuf),
}

impl ScenarioSource {
    fn label(&self) -> String {
        match self {
            ScenarioSource::BuiltIn => BUILT_IN_LABEL.to_string(),
            ScenarioSource::File(p) => p.display().to_string(),
        }
    }
}

/// Why a scenario could not be resolved. Every variant names where the problem is.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    #[error("{path}: cannot read the scenario file: {source}")]
    Read {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: cannot read the scenario file: it is {what}, not a regular file")]
    NotAFile { path: String, what: &'static str },
    #[error(
        "{path}: cannot read the scenario file: it has {bytes} bytes, more than the limit of {limit}"
    )]
    TooLarge {
        path: String,
        bytes: u64,
        limit: u64,
    },
    #[error("{path}: TOML syntax error: {message}")]
    Syntax { path: String, message: String },
    #[error("{origin}: key `{key}`: {message}")]
    Invalid {
        /// The file, or the `--set` override, that holds the bad value.
        origin: String,
        key: String,
        message: String,
    },
    #[error("{origin}: {message}")]
    Override {
        /// `--set \`spec\``, or the named option it came from (e.g. `--dt 0`).
        origin: String,
        message: String,
    },
}

impl Scenario {
    /// The built-in paper-sim scenario.
    pub fn paper_sim() -> Scenario {
        Scenario::resolve(ScenarioSource::BuiltIn, &[]).expect("the built-in scenario is valid")
    }

    /// Reads `source` on top of the built-in scenario, applies `overrides` (`key.path=value`),
    /// deserializes and validates.
    pub fn resolve(
        source: ScenarioSource,
        overrides: &[String],
    ) -> Result<Scenario, ScenarioError> {
        let labeled: Vec<Override> = overrides.iter().map(|s| Override::set(s)).collect();
        Scenario::resolve_with(source, &labeled)
    }

    /// [`Scenario::resolve`] with overrides that name where they came from.
    ///
    /// The layers are, from the bottom: the built-in scenario, the file, then `overrides` in
    /// order. An error is blamed on the layer that set the offending key last (the file with its
    /// line); a problem between two keys (`time.duration` against `time.dt`) on whichever of
    /// them was set last. Type errors in the file are reported even when an override replaces
    /// the value.
    pub fn resolve_with(
        source: ScenarioSource,
        overrides: &[Override],
    ) -> Result<Scenario, ScenarioError> {
        let built_in = parse_table(BUILT_IN_LABEL, PAPER_SIM_TOML)?;
        let mut doc = built_in.clone();
        let label = source.label();
        let mut file: Option<(String, toml::Table)> = None;
        if let ScenarioSource::File(path) = &source {
            let text = read_scenario_file(path)?;
            let user = parse_table(&label, &text)?;
            merge_tables(&mut doc, user.clone());
            // The file on its own must have the right types; only a missing key (of an array
            // entry) may still come from an override.
            if let Err((key, message)) = deserialize(doc.clone()) {
                if !message.starts_with("missing field") {
                    return Err(ScenarioError::Invalid {
                        origin: file_origin(&label, &text, &key),
                        key,
                        message,
                    });
                }
            }
            file = Some((text, user));
        }
        // (dotted key, origin) of every override applied so far
        let mut layers: Vec<(String, String)> = Vec::new();
        for o in overrides {
            let key = apply_override(&mut doc, &built_in, &o.spec, &o.origin).map_err(|e| {
                match e {
                    ApplyError::Bad(e) => e,
                    ApplyError::NotATable { at, found, key } => {
                        // `at` is a table in the schema: blame whoever replaced it by a value
                        let setter = layers
                            .iter()
                            .rev()
                            .find(|(k, _)| path_covers(k, &at))
                            .map(|(_, origin)| origin.clone());
                        let origin = match (setter, &file) {
                            (Some(origin), _) => origin,
                            (None, Some((text, _))) => {
                                file_origin(&label, text, &bracket_path(&at))
                            }
                            (None, None) => label.clone(),
                        };
                        ScenarioError::Invalid {
                            origin,
                            key: bracket_path(&at),
                            message: format!(
                                "expected a table, got {found} ({} sets `{key}` in it)",
                                o.origin
                            ),
                        }
                    }
                }
            })?;
            layers.push((key, o.origin.clone()));
        }
        // Which layer set `key` last: (rank, origin); the built-in is 0, the file 1, then the
        // overrides in order.
        let origin_of = |key: &str| -> (usize, String) {
            let bracketed = |k: &str| bracket_path(k);
            if let Some((i, (_, origin))) = layers
                .iter()
                .enumerate()
                .rev()
                .find(|(_, (k, _))| path_covers(&bracketed(k), key))
            {
                return (2 + i, origin.clone());
            }
            match &file {
                Some((text, user)) if table_has(user, key) => (1, file_origin(&label, text, key)),
                Some(_) if key.is_empty() => (1, label.clone()),
                _ => (0, BUILT_IN_LABEL.to_string()),
            }
        };
        let scenario = deserialize(doc).map_err(|(key, message)| ScenarioError::Invalid {
            origin: origin_of(&key).1,
            key,
            message,
        })?;
        scenario.check().map_err(|Problem(alternatives)| {
            // the key set last is the one to blame; on a tie, the first alternative
            let mut best: Option<(usize, String, String, String)> = None;
            for (key, message) in alternatives {
                let (rank, origin) = origin_of(&key);
                if best.as_ref().is_none_or(|b| rank > b.0) {
                    best = Some((rank, origin, key, message));
                }
            }
            let (_, origin, key, message) = best.expect("a problem names at least one key");
            ScenarioError::Invalid {
                origin,
                key,
                message,
            }
        })?;
        Ok(scenario)
    }

    /// Resolves a scenario given as TOML text (e.g. handed to a child process), named `label`
    /// in errors.
    pub fn resolve_text(label: &str, text: &str) -> Result<Scenario, ScenarioError> {
        let mut doc = parse_table(BUILT_IN_LABEL, PAPER_SIM_TOML)?;
        merge_tables(&mut doc, parse_table(label, text)?);
        let scenario = deserialize(doc).map_err(|(key, message)| ScenarioError::Invalid {
            origin: label.to_string(),
            key,
            message,
        })?;
        scenario
            .validate()
            .map_err(|(key, message)| ScenarioError::Invalid {
                origin: label.to_string(),
                key,
                message,
            })?;
        Ok(scenario)
    }

    /// The resolved scenario as TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a scenario serializes to TOML")
    }

    /// The JSON Schema of the resolved scenario.
    pub fn json_schema() -> String {
        let schema = schemars::schema_for!(Scenario);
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

    /// The reference result for `kind`, if the scenario carries one.
    pub fn reference(&self, kind: ControllerKind) -> Option<&ReferenceResult> {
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

    /// Checks the values that types alone cannot: `Err((key, what was expected))`.
    pub fn validate(&self) -> Result<(), (String, String)> {
        self.check()
            .map_err(|Problem(mut alternatives)| alternatives.swap_remove(0))?;
        self.validate_degraded()?;
        validate_faults(
            &self.faults,
            self.platoon.followers,
            self.time.dt,
            self.time.duration,
        )
    }

    fn validate_degraded(&self) -> Result<(), (String, String)> {
        let d = &self.degraded;
        for (key, v, min) in [
            ("degraded.hold", d.hold, 0.0),
            (
                "degraded.brake_deceleration",
                d.brake_deceleration,
                f64::MIN_POSITIVE,
            ),
            ("degraded.stale_after", d.stale_after, 0.0),
            ("degraded.recouple_band", d.recouple_band, 0.0),
            ("degraded.recouple_ramp", d.recouple_ramp, 0.0),
            ("degraded.estimate_tau", d.estimate_tau, f64::MIN_POSITIVE),
            ("degraded.reinit_after", d.reinit_after, 0.0),
            ("degraded.step_timeout", d.step_timeout, f64::MIN_POSITIVE),
            (
                "degraded.restart_timeout",
                d.restart_timeout,
                f64::MIN_POSITIVE,
            ),
            ("degraded.low_speed", d.low_speed, 0.0),
        ] {
            if !(v.is_finite() && v >= min) {
                let what = if min > 0.0 { "> 0" } else { ">= 0" };
                return Err((key.into(), format!("expected a number {what}, got {v}")));
            }
        }
        if self.degraded.stale_after / self.time.dt > f64::from(crate::faults::MAX_DELAY_STEPS) {
            return Err((
                "degraded.stale_after".into(),
                format!(
                    "expected at most {} control periods, got {} s",
                    crate::faults::MAX_DELAY_STEPS,
                    d.stale_after
                ),
            ));
        }
        if d.low_speed >= 0.5 {
            return Err((
                "degraded.low_speed".into(),
                format!(
                    "expected a fraction of leader.speed below 0.5, got {}",
                    d.low_speed
                ),
            ));
        }
        let l = self.platoon.vehicle_length;
        if !(l.is_finite() && l >= 0.0) {
            return Err((
                "platoon.vehicle_length".into(),
                format!("expected a length >= 0 m, got {l}"),
            ));
        }
        Ok(())
    }

    /// [`Scenario::validate`], with every key a problem between keys could be blamed on.
    fn check(&self) -> Result<(), Problem> {
        fn not_finite(v: f64) -> &'static str {
            if v.is_finite() {
                ""
            } else {
                " (not a finite number)"
            }
        }
        fn positive(key: &str, v: f64) -> Result<(), Problem> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Problem::at(
                    key,
                    format!("expected a positive number, got {v}{}", not_finite(v)),
                ))
            }
        }
        fn non_negative(key: &str, v: f64) -> Result<(), Problem> {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(Problem::at(
                    key,
                    format!("expected a number >= 0, got {v}{}", not_finite(v)),
                ))
            }
        }
        fn finite(key: &str, v: f64) -> Result<(), Problem> {
            if v.is_finite() {
                Ok(())
            } else {
                Err(Problem::at(
                    key,
                    format!("expected a finite number, got {v} (not a finite number)"),
                ))
            }
        }
        check_name(&self.name)?;
        if self.platoon.followers == 0 {
            return Err(Problem::at(
                "platoon.followers",
                "expected at least 1 follower, got 0",
            ));
        }
        if self.platoon.followers > MAX_FOLLOWERS {
            return Err(Problem::at(
                "platoon.followers",
                format!(
                    "expected at most {MAX_FOLLOWERS} followers, got {}",
                    self.platoon.followers
                ),
            ));
        }
        positive("platoon.look_ahead", self.platoon.look_ahead)?;
        let (dt, duration) = (self.time.dt, self.time.duration);
        positive("time.dt", dt)?;
        positive("time.duration", duration)?;
        if dt > duration {
            return Err(Problem(vec![
                (
                    "time.dt".into(),
                    format!(
                        "expected a control period no longer than time.duration ({duration} s), got {dt} s"
                    ),
                ),
                (
                    "time.duration".into(),
                    format!("expected at least one control period (time.dt = {dt} s), got {duration} s"),
                ),
            ]));
        }
        let steps = duration / dt;
        if steps.round() > MAX_STEPS as f64 {
            return Err(Problem(vec![
                (
                    "time.duration".into(),
                    format!(
                        "expected at most {MAX_STEPS} steps of time.dt = {dt} s (at most {} s), got {duration} s ({:.0} steps)",
                        MAX_STEPS as f64 * dt,
                        steps
                    ),
                ),
                (
                    "time.dt".into(),
                    format!(
                        "expected at most {MAX_STEPS} steps in time.duration = {duration} s (dt at least {} s), got {dt} s ({:.0} steps)",
                        duration / MAX_STEPS as f64,
                        steps
                    ),
                ),
            ]));
        }
        if (steps - steps.round()).abs() > 1e-6_f64.max(steps * 1e-12) {
            let (below, above) = (steps.floor() * dt, steps.ceil() * dt);
            return Err(Problem(vec![
                (
                    "time.duration".into(),
                    format!(
                        "expected a whole number of control periods of time.dt = {dt} s, got {duration} s ({steps:.4} steps; {below} s or {above} s would be whole)"
                    ),
                ),
                (
                    "time.dt".into(),
                    format!(
                        "expected a control period that divides time.duration = {duration} s into whole steps, got {dt} s ({steps:.4} steps)"
                    ),
                ),
            ]));
        }
        if self.plant.substeps == 0 || self.plant.substeps > MAX_SUBSTEPS {
            return Err(Problem::at(
                "plant.substeps",
                format!(
                    "expected 1 to {MAX_SUBSTEPS} RK4 sub-steps per control period, got {}",
                    self.plant.substeps
                ),
            ));
        }
        positive("plant.truth_curvature_tau", self.plant.truth_curvature_tau)?;
        finite("leader.speed", self.leader.speed)?;
        for (i, s) in self.leader.yaw_acceleration.iter().enumerate() {
            let k = format!("leader.yaw_acceleration[{i}]");
            finite(&format!("{k}.deg_per_s2"), s.deg_per_s2)?;
            if !(s.start.is_finite() && s.end.is_finite() && s.start < s.end) {
                return Err(Problem::at(
                    format!("{k}.end"),
                    format!("expected start < end, got [{}, {})", s.start, s.end),
                ));
            }
        }
        for (i, s) in self.leader.acceleration.iter().enumerate() {
            let k = format!("leader.acceleration[{i}]");
            finite(&format!("{k}.m_per_s2"), s.m_per_s2)?;
            if !(s.start.is_finite() && s.end.is_finite() && s.start < s.end) {
                return Err(Problem::at(
                    format!("{k}.end"),
                    format!("expected start < end, got [{}, {})", s.start, s.end),
                ));
            }
        }
        for (i, p) in self.initial.postures.iter().enumerate() {
            for (j, v) in p.iter().enumerate() {
                finite(&format!("initial.postures[{i}][{j}]"), *v)?;
            }
        }
        positive("initial.spacing", self.initial.spacing)?;
        finite("initial.speed", self.initial.speed)?;
        finite("initial.omega_deg", self.initial.omega_deg)?;
        for (i, d) in self.disturbances.iter().enumerate() {
            let k = format!("disturbances[{i}]");
            for &v in &d.vehicles {
                if v > self.platoon.followers {
                    return Err(Problem(vec![
                        (
                            format!("{k}.vehicles"),
                            format!(
                                "expected vehicle ids in 0..={} (platoon.followers), got {v}",
                                self.platoon.followers
                            ),
                        ),
                        (
                            "platoon.followers".into(),
                            format!(
                                "expected at least {v} followers ({k}.vehicles names vehicle {v}), got {}",
                                self.platoon.followers
                            ),
                        ),
                    ]));
                }
            }
            let p = format!("{k}.profile");
            match &d.profile {
                Profile::WindowedSine {
                    amplitude,
                    frequency,
                    phase,
                    center,
                    center_shift_per_vehicle,
                    width,
                } => {
                    for (n, v) in [
                        ("amplitude", amplitude),
                        ("frequency", frequency),
                        ("phase", phase),
                        ("center", center),
                        ("center_shift_per_vehicle", center_shift_per_vehicle),
                    ] {
                        finite(&format!("{p}.{n}"), *v)?;
                    }
                    positive(&format!("{p}.width"), *width)?;
                }
                Profile::Constant { value } => finite(&format!("{p}.value"), *value)?,
                Profile::Step { value, at } => {
                    finite(&format!("{p}.value"), *value)?;
                    finite(&format!("{p}.at"), *at)?;
                }
                Profile::Ramp { slope, start, end } => {
                    finite(&format!("{p}.slope"), *slope)?;
                    finite(&format!("{p}.start"), *start)?;
                    if !(end.is_finite() && *end > *start) {
                        return Err(Problem::at(
                            format!("{p}.end"),
                            format!("expected end > start ({start}), got {end}"),
                        ));
                    }
                }
                Profile::Harmonic {
                    amplitude,
                    frequency,
                    phase,
                } => {
                    finite(&format!("{p}.amplitude"), *amplitude)?;
                    finite(&format!("{p}.frequency"), *frequency)?;
                    finite(&format!("{p}.phase"), *phase)?;
                }
                Profile::Random {
                    sigma,
                    correlation_time,
                } => {
                    non_negative(&format!("{p}.sigma"), *sigma)?;
                    positive(&format!("{p}.correlation_time"), *correlation_time)?;
                }
                Profile::Drag { linear, quadratic } => {
                    non_negative(&format!("{p}.linear"), *linear)?;
                    non_negative(&format!("{p}.quadratic"), *quadratic)?;
                    if matches!(d.channel, Channel::DeltaV | Channel::DeltaOmega) {
                        return Err(Problem::at(
                            format!("{k}.channel"),
                            "expected `f` or `delta_a` for a drag profile (it is an acceleration)",
                        ));
                    }
                }
            }
        }
        for (key, ratio) in [
            ("noise.velocity_ratio", self.noise.velocity_ratio),
            ("noise.omega_ratio", self.noise.omega_ratio),
        ] {
            non_negative(key, ratio)?;
            if ratio >= 1.0 {
                return Err(Problem::at(
                    key,
                    format!("expected a ratio below 1, got {ratio}"),
                ));
            }
        }
        non_negative(
            "noise.relative_position_sigma",
            self.noise.relative_position_sigma,
        )?;
        non_negative(
            "noise.relative_heading_sigma",
            self.noise.relative_heading_sigma,
        )?;
        non_negative("v2v.delay", self.v2v.delay)?;
        if self.v2v.delay / dt > f64::from(crate::faults::MAX_DELAY_STEPS) {
            return Err(Problem(vec![
                (
                    "v2v.delay".into(),
                    format!(
                        "expected at most {} control periods of time.dt = {dt} s, got {} s",
                        crate::faults::MAX_DELAY_STEPS,
                        self.v2v.delay
                    ),
                ),
                (
                    "time.dt".into(),
                    format!(
                        "expected a control period with v2v.delay = {} s at most {} periods, got {dt} s",
                        self.v2v.delay,
                        crate::faults::MAX_DELAY_STEPS
                    ),
                ),
            ]));
        }
        if !(self.v2v.loss.is_finite() && (0.0..=1.0).contains(&self.v2v.loss)) {
            return Err(Problem::at(
                "v2v.loss",
                format!(
                    "expected a probability in [0, 1], got {}{}",
                    self.v2v.loss,
                    not_finite(self.v2v.loss)
                ),
            ));
        }
        let c = &self.controller;
        positive("controller.lambda", c.lambda)?;
        non_negative("controller.q", c.q)?;
        positive("controller.curvature_tau", c.curvature_tau)?;
        positive("controller.velocity_servo_gain", c.velocity_servo_gain)?;
        let o = &c.observer;
        positive("controller.observer.a", o.a)?;
        non_negative("controller.observer.b", o.b)?;
        non_negative("controller.observer.gamma0", o.gamma0)?;
        non_negative("controller.observer.mu", o.mu)?;
        positive("controller.observer.eta", o.eta)?;
        positive("controller.observer.eta_bar", o.eta_bar)?;
        let g = &c.proposed;
        for (n, v) in [
            ("k_x", g.k_x),
            ("k_y", g.k_y),
            ("k_theta", g.k_theta),
            ("k_v", g.k_v),
            ("kbar_x", g.kbar_x),
            ("kbar_y", g.kbar_y),
            ("kbar_theta", g.kbar_theta),
            ("kbar_v", g.kbar_v),
        ] {
            non_negative(&format!("controller.proposed.{n}"), v)?;
        }
        non_negative("controller.proposed.varsigma", g.varsigma)?;
        non_negative("controller.proposed.decay_floor", g.decay_floor)?;
        if g.decay_floor > 1.0 {
            return Err(Problem::at(
                "controller.proposed.decay_floor",
                format!(
                    "expected a floor on exp(-varsigma t) in [0, 1], got {}",
                    g.decay_floor
                ),
            ));
        }
        let s = &c.c2;
        positive("controller.c2.a", s.a)?;
        non_negative("controller.c2.a_bar", s.a_bar)?;
        non_negative("controller.c2.b", s.b)?;
        non_negative("controller.c2.b_bar", s.b_bar)?;
        positive("controller.c2.d", s.d)?;
        let k = &c.c3;
        non_negative("controller.c3.k_x", k.k_x)?;
        non_negative("controller.c3.k_y", k.k_y)?;
        non_negative("controller.c3.k_theta", k.k_theta)?;
        let m = &self.metrics;
        for (n, w) in [
            ("disturbance_window", m.disturbance_window),
            ("observer_steady", m.observer_steady),
            ("path_departure_window", m.path_departure_window),
        ] {
            if !(w[0].is_finite() && w[1].is_finite() && w[0] < w[1]) {
                return Err(Problem::at(
                    format!("metrics.{n}"),
                    format!("expected [start, end] with start < end, got {w:?}"),
                ));
            }
        }
        non_negative("metrics.observer_from", m.observer_from)?;
        for (i, r) in self.reference_results.iter().enumerate() {
            for (n, v) in [
                ("e_xy_mae_cm", r.e_xy_mae_cm),
                ("e_theta_mae_deg", r.e_theta_mae_deg),
                ("e_xy_rmse_cm", r.e_xy_rmse_cm),
                ("e_theta_rmse_deg", r.e_theta_rmse_deg),
            ] {
                finite(&format!("reference_results[{i}].{n}"), v)?;
            }
        }
        Ok(())
    }
}

/// A problem found by [`Scenario::check`]: `(key, what was expected)`, one per key it could be
/// blamed on (a problem between keys has several; the first is preferred).
struct Problem(Vec<(String, String)>);

impl Problem {
    fn at(key: impl Into<String>, message: impl Into<String>) -> Problem {
        Problem(vec![(key.into(), message.into())])
    }
}

/// The scenario's `name` names the default recording, `NAME.mcap`, in the working directory: it
/// must be a plain file name.
fn check_name(name: &str) -> Result<(), Problem> {
    let why = if name.is_empty() {
        Some("it is empty")
    } else if name.len() > MAX_NAME_BYTES {
        Some("it is too long")
    } else if name.contains('/') || name.contains('\\') {
        Some("it has a path separator")
    } else if name.starts_with('.') {
        Some("it starts with `.`")
    } else if name.chars().any(char::is_control) {
        Some("it has a control character")
    } else {
        None
    };
    match why {
        None => Ok(()),
        Some(why) => Err(Problem::at(
            "name",
            format!(
                "expected a plain file name of 1 to {MAX_NAME_BYTES} bytes, without `/` and not starting with `.` (the default recording is NAME.mcap in the working directory), got {name:?}: {why}"
            ),
        )),
    }
}

/// Seeds are u64; TOML integers are i64, so a seed above `i64::MAX` is a string (decimal, or
/// hexadecimal after `0x`).
mod seed_format {
    use serde::de::{Error, Visitor};
    use serde::{Deserializer, Serializer};
    use std::fmt;

    pub fn serialize<S: Serializer>(seed: &u64, s: S) -> Result<S::Ok, S::Error> {
        if i64::try_from(*seed).is_ok() {
            s.serialize_u64(*seed)
        } else {
            s.serialize_str(&seed.to_string())
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<u64, D::Error> {
        d.deserialize_any(SeedVisitor)
    }

    struct SeedVisitor;

    impl Visitor<'_> for SeedVisitor {
        type Value = u64;

        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            f.write_str(
                "a seed in 0..=18446744073709551615: an integer, or a string (decimal, or hexadecimal after 0x) above 9223372036854775807",
            )
        }

        fn visit_i64<E: Error>(self, v: i64) -> Result<u64, E> {
            u64::try_from(v).map_err(|_| {
                E::custom(format!(
                    "expected a seed in 0..=18446744073709551615, got {v}"
                ))
            })
        }

        fn visit_u64<E: Error>(self, v: u64) -> Result<u64, E> {
            Ok(v)
        }

        fn visit_str<E: Error>(self, v: &str) -> Result<u64, E> {
            super::parse_seed(v).ok_or_else(|| {
                E::custom(format!(
                    "expected a seed in 0..=18446744073709551615 (decimal, or hexadecimal after 0x), got {v:?}"
                ))
            })
        }
    }

    pub fn schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
        schemars::json_schema!({
            "anyOf": [
                { "type": "integer", "minimum": 0, "maximum": i64::MAX },
                { "type": "string", "pattern": "^([0-9]{1,20}|0[xX][0-9a-fA-F]{1,16})$" }
            ]
        })
    }
}

/// A seed as `--seed` and the scenario's string form take it: decimal, or hexadecimal after
/// `0x`, in 0..=`u64::MAX`.
pub fn parse_seed(s: &str) -> Option<u64> {
    let s = s.trim();
    match s.strip_prefix("0x").or_else(|| s.strip_prefix("0X")) {
        Some(hex) if !hex.is_empty() && !hex.starts_with('+') => u64::from_str_radix(hex, 16).ok(),
        Some(_) => None,
        None if !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit()) => s.parse().ok(),
        None => None,
    }
}

/// What a file that is not a regular file is, for messages (`otherwise` when it is none of
/// directory, symbolic link, device, FIFO or socket).
pub fn file_kind(ft: &std::fs::FileType, otherwise: &'static str) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    if ft.is_dir() {
        "a directory"
    } else if ft.is_symlink() {
        "a symbolic link"
    } else if ft.is_char_device() {
        "a character device"
    } else if ft.is_block_device() {
        "a block device"
    } else if ft.is_fifo() {
        "a FIFO"
    } else if ft.is_socket() {
        "a socket"
    } else {
        otherwise
    }
}

/// Reads a scenario file: a regular file (symbolic links followed) of at most
/// [`MAX_SCENARIO_FILE_BYTES`], in UTF-8. A FIFO or device is refused without reading from it.
pub fn read_scenario_file(path: &Path) -> Result<String, ScenarioError> {
    use std::io::Read;
    use std::os::unix::fs::OpenOptionsExt;
    let label = path.display().to_string();
    let read_err = |source| ScenarioError::Read {
        path: label.clone(),
        source,
    };
    // O_NONBLOCK: opening a FIFO must not wait for a writer
    let file = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK)
        .open(path)
        .map_err(read_err)?;
    let meta = file.metadata().map_err(read_err)?;
    let ft = meta.file_type();
    if !ft.is_file() {
        let what = file_kind(&ft, "not a file");
        return Err(ScenarioError::NotAFile { path: label, what });
    }
    let too_large = |bytes| ScenarioError::TooLarge {
        path: label.clone(),
        bytes,
        limit: MAX_SCENARIO_FILE_BYTES,
    };
    if meta.len() > MAX_SCENARIO_FILE_BYTES {
        return Err(too_large(meta.len()));
    }
    let mut text = String::new();
    // a file that grows while it is read stops at the limit too
    file.take(MAX_SCENARIO_FILE_BYTES + 1)
        .read_to_string(&mut text)
        .map_err(read_err)?;
    if text.len() as u64 > MAX_SCENARIO_FILE_BYTES {
        return Err(too_large(text.len() as u64));
    }
    Ok(text)
}

fn parse_table(label: &str, text: &str) -> Result<toml::Table, ScenarioError> {
    text.parse::<toml::Table>()
        .map_err(|e| ScenarioError::Syntax {
            path: label.to_string(),
            message: e.to_string().trim_end().replace('\n', "\n  "),
        })
}

/// Merges `top` into `base`: tables key by key, everything else replaces.
fn merge_tables(base: &mut toml::Table, top: toml::Table) {
    for (k, v) in top {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(t)) => merge_tables(b, t),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

/// Why an override could not be applied.
enum ApplyError {
    Bad(ScenarioError),
    /// `at` (a dotted key) holds `found`, a value, where the schema has a table (with `key`
    /// in it): an earlier layer replaced the table.
    NotATable {
        at: String,
        found: String,
        key: String,
    },
}

/// Applies one `key.path=value` override; returns the key path. A key the document lacks but
/// the built-in scenario has (an earlier `--set` replaced its table) is added.
fn apply_override(
    doc: &mut toml::Table,
    built_in: &toml::Table,
    spec: &str,
    origin: &str,
) -> Result<String, ApplyError> {
    let bad = |message: String| {
        ApplyError::Bad(ScenarioError::Override {
            origin: origin.to_string(),
            message,
        })
    };
    let (key, raw) = spec
        .split_once('=')
        .ok_or_else(|| bad("expected `key.path=value`".into()))?;
    let key = key.trim();
    if key.is_empty() || key.split('.').any(|p| p.is_empty()) {
        return Err(bad(format!(
            "expected a dotted key path such as `time.dt`, got `{key}`"
        )));
    }
    let parts: Vec<&str> = key.split('.').collect();
    let known_in_schema = |upto: usize| schema_has(built_in, &parts[..upto]);
    let unknown = |t: &toml::Table, depth: usize| {
        let mut known: Vec<&str> = t.keys().map(String::as_str).collect();
        if let Some(toml::Value::Table(b)) = schema_value(built_in, &parts[..depth]) {
            known.extend(b.keys().map(String::as_str));
        }
        known.sort_unstable();
        known.dedup();
        let here = parts[..depth].join(".");
        let under = if here.is_empty() {
            "at the top level".to_string()
        } else {
            format!("under `{here}`")
        };
        bad(format!(
            "unknown key `{key}`: expected one of {} {under}",
            known.join(", ")
        ))
    };
    let mut root = toml::Value::Table(std::mem::take(doc));
    let result = (|| {
        let mut cursor: &mut toml::Value = &mut root;
        for (depth, part) in parts.iter().enumerate() {
            let here = parts[..depth].join(".");
            cursor = match cursor {
                toml::Value::Table(t) => {
                    if !t.contains_key(*part) {
                        if depth + 1 < parts.len() || !known_in_schema(depth + 1) {
                            return Err(unknown(t, depth));
                        }
                        t.insert(part.to_string(), toml::Value::Boolean(false));
                    }
                    t.get_mut(*part).expect("checked or inserted")
                }
                toml::Value::Array(a) => {
                    let len = a.len();
                    let idx: usize = part.parse().map_err(|_| {
                        bad(format!(
                            "`{here}` is an array: expected an index in 0..{len}, got `{part}`"
                        ))
                    })?;
                    a.get_mut(idx).ok_or_else(|| {
                        bad(format!(
                            "`{here}` has {len} entries: expected an index in 0..{len}, got {idx}"
                        ))
                    })?
                }
                other => {
                    if known_in_schema(parts.len()) {
                        return Err(ApplyError::NotATable {
                            at: here,
                            found: other.to_string(),
                            key: key.to_string(),
                        });
                    }
                    return Err(bad(format!(
                        "`{here}` is a value, not a table: it has no key `{part}`"
                    )));
                }
            };
        }
        *cursor = parse_override_value(raw.trim());
        Ok(key.to_string())
    })();
    match root {
        toml::Value::Table(t) => *doc = t,
        _ => unreachable!("the root stays a table"),
    }
    result
}

/// The value at `parts` (dotted key parts) of the built-in scenario; an index past an array's
/// end stands for its last entry (array entries share one schema).
fn schema_value<'a>(built_in: &'a toml::Table, parts: &[&str]) -> Option<&'a toml::Value> {
    let (first, rest) = parts.split_first()?;
    let mut v = built_in.get(*first)?;
    for part in rest {
        v = match v {
            toml::Value::Table(t) => t.get(*part)?,
            toml::Value::Array(a) => {
                let idx: usize = part.parse().ok()?;
                a.get(idx.min(a.len().checked_sub(1)?))?
            }
            _ => return None,
        };
    }
    Some(v)
}

fn schema_has(built_in: &toml::Table, parts: &[&str]) -> bool {
    schema_value(built_in, parts).is_some()
}

/// Whether the path `prefix` is `key` or one of its ancestors (both dotted, or both in the
/// bracket form of [`bracket_path`]).
fn path_covers(prefix: &str, key: &str) -> bool {
    key == prefix
        || key
            .strip_prefix(prefix)
            .is_some_and(|rest| rest.starts_with('.') || rest.starts_with('['))
}

/// One step of a bracket-form key path (`disturbances[0].profile`).
enum Segment<'a> {
    Key(&'a str),
    Index(usize),
}

fn segments(key: &str) -> Vec<Segment<'_>> {
    let mut out = Vec::new();
    for piece in key.split('.').filter(|p| !p.is_empty()) {
        let mut rest = piece;
        if let Some(open) = rest.find('[') {
            if open > 0 {
                out.push(Segment::Key(&rest[..open]));
            }
            rest = &rest[open..];
            while let Some(close) = rest.find(']') {
                if let Ok(i) = rest[1..close].parse() {
                    out.push(Segment::Index(i));
                }
                rest = &rest[close + 1..];
            }
        } else {
            out.push(Segment::Key(rest));
        }
    }
    out
}

/// Whether the file's own table sets `key` (bracket form): the key itself, or an array or value
/// above it (arrays and values replace whole).
fn table_has(user: &toml::Table, key: &str) -> bool {
    let segs = segments(key);
    let Some(Segment::Key(first)) = segs.first() else {
        return false;
    };
    let Some(mut v) = user.get(*first) else {
        return false;
    };
    for seg in &segs[1..] {
        v = match (v, seg) {
            (toml::Value::Table(t), Segment::Key(k)) => match t.get(*k) {
                Some(v) => v,
                None => return false,
            },
            _ => return true,
        };
    }
    true
}

/// `FILE:LINE` of `key` (bracket form) in the scenario file `text`: the line of the deepest part
/// of the key that the file spells out; `FILE` alone if it spells out none.
fn file_origin(label: &str, text: &str, key: &str) -> String {
    match line_of(text, key) {
        Some(line) => format!("{label}:{line}"),
        None => label.to_string(),
    }
}

fn line_of(text: &str, key: &str) -> Option<usize> {
    use toml::de::{DeTable, DeValue};
    let root = DeTable::parse(text).ok()?;
    let mut table: Option<&DeTable> = Some(root.get_ref());
    let mut value: Option<&DeValue> = None;
    let mut at: Option<usize> = None;
    for seg in segments(key) {
        let (span, next) = match (seg, table, value) {
            (Segment::Key(k), Some(t), _) => {
                let Some((name, v)) = t.iter().find(|(name, _)| name.get_ref() == k) else {
                    break;
                };
                (name.span().start, v.get_ref())
            }
            (Segment::Index(i), _, Some(DeValue::Array(a))) => {
                let Some(v) = a.get(i) else { break };
                (v.span().start, v.get_ref())
            }
            _ => break,
        };
        at = Some(span);
        table = match next {
            DeValue::Table(t) => Some(t),
            _ => None,
        };
        value = Some(next);
    }
    at.map(|offset| text[..offset.min(text.len())].matches('\n').count() + 1)
}

/// Deserializes a merged document: `Err((key, message))`, the key in bracket form (empty for
/// the top level).
fn deserialize(doc: toml::Table) -> Result<Scenario, (String, String)> {
    serde_path_to_error::deserialize(toml::Value::Table(doc)).map_err(|e| {
        let key = e.path().to_string();
        let key = if key == "." { String::new() } else { key };
        let message = e.into_inner().to_string();
        // the key is named already: drop the deserializer's own "in `key`" line
        let message = match message.find("\nin `") {
            Some(i) => message[..i].to_string(),
            None => message.trim_end().to_string(),
        };
        (key, message)
    })
}

/// `disturbances.0.profile` -> `disturbances[0].profile`, the form error paths use.
fn bracket_path(key: &str) -> String {
    let mut out = String::new();
    for part in key.split('.') {
        if part.parse::<usize>().is_ok() {
            out.push_str(&format!("[{part}]"));
        } else {
            if !out.is_empty() {
                out.push('.');
            }
            out.push_str(part);
        }
    }
    out
}

/// Parses an override value as TOML (number, bool, string, array, inline table); anything
/// that is not valid TOML is taken as a bare string, so `controller.kind=c2` works.
/// `nan`, `inf`, `-Infinity` and so on, in any case, are floats (TOML spells only `nan` and
/// `inf`), so that validation can say they are not finite.
fn parse_override_value(raw: &str) -> toml::Value {
    let unsigned = raw.trim_start_matches(['+', '-']).to_ascii_lowercase();
    let sign = if raw.starts_with('-') { -1.0 } else { 1.0 };
    match unsigned.as_str() {
        "nan" => return toml::Value::Float(f64::NAN),
        "inf" | "infinity" => return toml::Value::Float(sign * f64::INFINITY),
        _ => {}
    }
    match format!("v = {raw}").parse::<toml::Table>() {
        Ok(mut t) => t.remove("v").expect("parsed key"),
        Err(_) => toml::Value::String(raw.to_string()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn file_with(text: &str) -> (tempdir::TempFile, PathBuf) {
        let f = tempdir::TempFile::new(text);
        let p = f.path.clone();
        (f, p)
    }

    /// A scenario file that removes itself.
    mod tempdir {
        use super::*;
        pub struct TempFile {
            pub path: PathBuf,
        }
        impl TempFile {
            pub fn new(text: &str) -> Self {
                use std::sync::atomic::{AtomicU64, Ordering};
                static N: AtomicU64 = AtomicU64::new(0);
                let path = std::env::temp_dir().join(format!(
                    "platoon-scenario-test-{}-{}.toml",
                    std::process::id(),
                    N.fetch_add(1, Ordering::Relaxed)
                ));
                let mut f = std::fs::File::create(&path).unwrap();
                f.write_all(text.as_bytes()).unwrap();
                TempFile { path }
            }
        }
        impl Drop for TempFile {
            fn drop(&mut self) {
                let _ = std::fs::remove_file(&self.path);
            }
        }
    }

    fn resolve_text(text: &str, overrides: &[&str]) -> Result<Scenario, ScenarioError> {
        let (_f, p) = file_with(text);
        let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
        Scenario::resolve(ScenarioSource::File(p), &o)
    }

    #[test]
    fn committed_json_schema_is_up_to_date() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../scenarios/scenario.schema.json"
        );
        let fresh = Scenario::json_schema();
        if std::env::var_os("PLATOON_UPDATE_SCHEMA").is_some() {
            std::fs::write(path, &fresh).unwrap();
        }
        let committed = std::fs::read_to_string(path).unwrap_or_default();
        assert!(
            committed == fresh,
            "scenarios/scenario.schema.json is stale: run `PLATOON_UPDATE_SCHEMA=1 cargo test -p platoon-model`"
        );
    }

    #[test]
    fn built_in_scenario_is_table_1() {
        let s = Scenario::paper_sim();
        assert_eq!(s.platoon.followers, 6);
        assert_eq!(s.platoon.look_ahead, 0.5);
        assert_eq!(s.controller.lambda, 0.99);
        assert_eq!(s.controller.observer.mu, 8.0);
        assert_eq!(s.controller.proposed.kbar_v, 20.0);
        assert_eq!(s.controller.proposed.varsigma, 0.1);
        // [ours] reached at t = ln(10) / 0.1 = 23 s, after the paper's 20 s
        assert_eq!(s.controller.proposed.decay_floor, 0.1);
        assert_eq!(s.initial_postures()[6], [2.6, 1.9, 0.0]);
        assert_eq!(s.time.steps(), 20_000);
    }

    #[test]
    fn paper_experiment_file_resolves() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../scenarios/paper-experiment.toml"
        );
        let s = Scenario::resolve(ScenarioSource::File(path.into()), &[]).unwrap();
        assert_eq!(s.platoon.followers, 3);
        assert_eq!(s.platoon.look_ahead, 0.2);
        assert_eq!(s.controller.observer.eta, 3.0);
        assert_eq!(s.initial_postures().len(), 4);
    }

    #[test]
    fn a_partial_file_inherits_the_rest_and_the_resolved_scenario_round_trips() {
        let s = resolve_text("[controller]\nkind = \"c2\"\n", &[]).unwrap();
        assert_eq!(s.controller.kind, ControllerKind::C2);
        assert_eq!(s.platoon.followers, 6);
        let again = resolve_text(&s.to_toml(), &[]).unwrap();
        assert_eq!(again, s);
    }

    #[test]
    fn overrides_reach_any_key_including_array_entries() {
        let s = Scenario::resolve(
            ScenarioSource::BuiltIn,
            &[
                "controller.kind=c3".into(),
                "disturbances.1.profile.amplitude=0.2".into(),
                "time.dt=0.002".into(),
            ],
        )
        .unwrap();
        assert_eq!(s.controller.kind, ControllerKind::C3);
        assert_eq!(s.time.dt, 0.002);
        match &s.disturbances[1].profile {
            Profile::WindowedSine { amplitude, .. } => assert_eq!(*amplitude, 0.2),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn the_platoon_wide_v2v_latency_is_on_every_link_in_whole_control_periods() {
        let s = Scenario::resolve(
            ScenarioSource::BuiltIn,
            &["v2v.delay=0.0204".into(), "v2v.loss=0.25".into()],
        )
        .unwrap();
        let f = s.fault_schedule();
        for sender in 0..=6 {
            assert_eq!(f.link(sender, 0).delay_steps, 20);
            assert_eq!(f.link(sender, 19_999).loss, 0.25);
        }
        // beacons are looked at far enough back to see the delayed ones
        assert!(s.link_window_steps() > 21);
        assert_eq!(
            Scenario::paper_sim().fault_schedule().link(3, 10),
            Default::default()
        );
    }

    #[test]
    fn more_followers_than_listed_are_placed_by_the_spacing_rule() {
        let s =
            Scenario::resolve(ScenarioSource::BuiltIn, &["platoon.followers=64".into()]).unwrap();
        let p = s.initial_postures();
        assert_eq!(p.len(), 65);
        assert!((p[7][0] - (2.6 - 0.6)).abs() < 1e-12 && (p[7][1] - 1.9).abs() < 1e-12);
    }

    #[test]
    fn unknown_key_names_the_file_and_the_key() {
        let (_f, p) = file_with("[controller]\nkindd = \"c2\"\n");
        let e = Scenario::resolve(ScenarioSource::File(p.clone()), &[]).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains(&p.display().to_string()), "{msg}");
        assert!(msg.contains("kindd"), "{msg}");
        assert!(msg.contains("controller"), "{msg}");
    }

    #[test]
    fn syntax_error_names_the_line() {
        let e = resolve_text("[time]\ndt = = 0.1\n", &[]).unwrap_err();
        assert!(matches!(e, ScenarioError::Syntax { .. }));
        assert!(e.to_string().contains("line 2"), "{e}");
    }

    #[test]
    fn invalid_values_name_the_key_and_what_was_expected() {
        for (text, key) in [
            ("[time]\ndt = -0.001\n", "time.dt"),
            ("[time]\ndt = 0\n", "time.dt"),
            ("[platoon]\nfollowers = 0\n", "platoon.followers"),
            ("[controller]\nkind = \"c9\"\n", "controller.kind"),
            ("[time]\ndt = \"fast\"\n", "time.dt"),
            (
                "[controller.proposed]\ndecay_floor = 1.5\n",
                "controller.proposed.decay_floor",
            ),
            (
                "[controller.proposed]\ndecay_floor = -0.1\n",
                "controller.proposed.decay_floor",
            ),
            ("[v2v]\ndelay = -0.001\n", "v2v.delay"),
            ("[v2v]\ndelay = 100.0\n", "v2v.delay"),
            ("[v2v]\nloss = 1.5\n", "v2v.loss"),
            ("[noise]\nomega_ratio = 1.0\n", "noise.omega_ratio"),
            ("[plant]\ntruth_alpha = \"heading\"\n", "plant.truth_alpha"),
        ] {
            let e = resolve_text(text, &[]).unwrap_err();
            let msg = e.to_string();
            assert!(matches!(e, ScenarioError::Invalid { .. }), "{msg}");
            assert!(msg.contains(key), "{text}: {msg}");
            assert!(msg.contains("expected"), "{text}: {msg}");
        }
    }

    #[test]
    fn bad_overrides_are_attributed_to_the_override() {
        for (spec, needle) in [
            ("time.dt", "key.path=value"),
            ("time.dtt=1", "unknown key"),
            ("=1", "dotted key"),
            ("disturbances.9.channel=f", "entries"),
        ] {
            let e = Scenario::resolve(ScenarioSource::BuiltIn, &[spec.into()]).unwrap_err();
            let msg = e.to_string();
            assert!(msg.contains(spec), "{msg}");
            assert!(msg.contains(needle), "{spec}: {msg}");
        }
        let e = Scenario::resolve(ScenarioSource::BuiltIn, &["time.dt=-1".into()]).unwrap_err();
        assert!(e.to_string().starts_with("--set `time.dt=-1`"), "{e}");
    }

    #[test]
    fn missing_file_is_a_read_error_naming_it() {
        let e =
            Scenario::resolve(ScenarioSource::File("/nonexistent/x.toml".into()), &[]).unwrap_err();
        assert!(matches!(e, ScenarioError::Read { .. }));
        assert!(e.to_string().contains("/nonexistent/x.toml"));
    }

    fn option(name: &str, value: &str, spec: &str) -> Override {
        Override::option(name, value, spec.to_string())
    }

    #[test]
    fn regression_a_type_error_in_the_file_is_reported_even_when_an_option_replaces_the_key() {
        let (_f, p) = file_with("[time]\nduration = \"one\"\n");
        let e = Scenario::resolve_with(
            ScenarioSource::File(p.clone()),
            &[option("--duration", "1", "time.duration=1.0")],
        )
        .unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.starts_with(&format!("{}:2: key `time.duration`", p.display())),
            "{msg}"
        );
        assert!(msg.contains("invalid type: string \"one\""), "{msg}");
    }

    #[test]
    fn regression_seeds_take_the_full_u64_range() {
        for (spec, seed) in [
            ("seed=\"18446744073709551615\"", u64::MAX),
            ("seed=\"0xffffffffffffffff\"", u64::MAX),
            ("seed=9223372036854775807", i64::MAX as u64),
            ("seed=9223372036854775808", 1 << 63),
        ] {
            let s = Scenario::resolve(ScenarioSource::BuiltIn, &[spec.into()]).unwrap();
            assert_eq!(s.seed, seed, "{spec}");
            // the resolved TOML reads back to the same seed
            assert_eq!(resolve_text(&s.to_toml(), &[]).unwrap().seed, seed);
        }
        let e = Scenario::resolve(ScenarioSource::BuiltIn, &["seed=-1".into()]).unwrap_err();
        assert!(e.to_string().contains("0..=18446744073709551615"), "{e}");
        assert_eq!(parse_seed("0x10"), Some(16));
        assert_eq!(parse_seed("18446744073709551616"), None);
        assert_eq!(parse_seed("-1"), None);
    }

    #[test]
    fn regression_non_finite_numbers_say_not_a_finite_number() {
        for spec in [
            "time.dt=NaN",
            "time.dt=nan",
            "time.duration=inf",
            "leader.speed=-Infinity",
        ] {
            let e = Scenario::resolve(ScenarioSource::BuiltIn, &[spec.into()]).unwrap_err();
            let msg = e.to_string();
            assert!(msg.starts_with(&format!("--set `{spec}`")), "{msg}");
            assert!(msg.contains("not a finite number"), "{spec}: {msg}");
        }
        let e = resolve_text("[controller]\nlambda = nan\n", &[]).unwrap_err();
        assert!(e.to_string().contains("not a finite number"), "{e}");
    }

    #[test]
    fn regression_a_problem_between_dt_and_duration_is_blamed_on_the_key_set_last() {
        let run = |file: Option<&str>, opts: &[Override]| {
            let file = file.map(file_with);
            let source = match &file {
                Some((_, p)) => ScenarioSource::File(p.clone()),
                None => ScenarioSource::BuiltIn,
            };
            Scenario::resolve_with(source, opts)
                .unwrap_err()
                .to_string()
        };
        let msg = run(
            None,
            &[option("--duration", "0.0004", "time.duration=0.0004")],
        );
        assert!(
            msg.starts_with("--duration 0.0004: key `time.duration`"),
            "{msg}"
        );
        let msg = run(None, &[option("--dt", "1e-12", "time.dt=1e-12")]);
        assert!(msg.starts_with("--dt 1e-12: key `time.dt`"), "{msg}");
        assert!(msg.contains("at most 100000000 steps"), "{msg}");
        let msg = run(Some("name = \"x\"\n\n[time]\nduration = 0.0004\n"), &[]);
        assert!(msg.contains(":4: key `time.duration`"), "{msg}");
        let msg = run(
            None,
            &[
                option("--dt", "0.7", "time.dt=0.7"),
                option("--duration", "1", "time.duration=1.0"),
            ],
        );
        assert!(
            msg.starts_with("--duration 1: key `time.duration`"),
            "{msg}"
        );
        assert!(msg.contains("whole number of control periods"), "{msg}");
    }

    #[test]
    fn regression_every_count_is_bounded_and_the_bound_is_in_the_message() {
        for (spec, key, bound) in [
            ("plant.substeps=4000000000", "plant.substeps", "1000"),
            ("plant.substeps=0", "plant.substeps", "1000"),
            ("platoon.followers=513", "platoon.followers", "512"),
            ("time.duration=1e6", "time.duration", "100000000"),
        ] {
            let e = Scenario::resolve(ScenarioSource::BuiltIn, &[spec.into()]).unwrap_err();
            let msg = e.to_string();
            assert!(msg.contains(key) && msg.contains(bound), "{spec}: {msg}");
        }
    }

    #[test]
    fn regression_an_option_fills_a_key_that_an_earlier_set_left_out_of_its_table() {
        let s = Scenario::resolve_with(
            ScenarioSource::BuiltIn,
            &[
                Override::set("time={dt=0.001}"),
                option("--duration", "0.2", "time.duration=0.2"),
            ],
        )
        .unwrap();
        assert_eq!((s.time.dt, s.time.duration), (0.001, 0.2));
        // a table replaced by a value: the override that did it is blamed
        let e = Scenario::resolve_with(
            ScenarioSource::BuiltIn,
            &[
                Override::set("time=3"),
                option("--duration", "1", "time.duration=1.0"),
            ],
        )
        .unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.starts_with("--set `time=3`: key `time`: expected a table"),
            "{msg}"
        );
    }

    #[test]
    fn regression_a_scenario_file_must_be_a_regular_file_under_the_size_limit() {
        let e = Scenario::resolve(ScenarioSource::File("/dev/urandom".into()), &[]).unwrap_err();
        assert!(matches!(e, ScenarioError::NotAFile { .. }), "{e}");
        assert!(e.to_string().contains("a character device"), "{e}");
        let e = Scenario::resolve(ScenarioSource::File(std::env::temp_dir()), &[]).unwrap_err();
        assert!(e.to_string().contains("a directory"), "{e}");
        let big = "# padding\n".repeat(MAX_SCENARIO_FILE_BYTES as usize / 10 + 1);
        let e = resolve_text(&big, &[]).unwrap_err();
        assert!(matches!(e, ScenarioError::TooLarge { .. }), "{e}");
        assert!(
            e.to_string().contains(&MAX_SCENARIO_FILE_BYTES.to_string()),
            "{e}"
        );
    }

    #[test]
    fn regression_the_scenario_name_is_a_plain_file_name() {
        for name in ["../../evil", "/etc/x", "", ".hidden", "a/b"] {
            let spec = format!("name={name:?}");
            let e = Scenario::resolve(ScenarioSource::BuiltIn, std::slice::from_ref(&spec))
                .unwrap_err();
            let msg = e.to_string();
            assert!(
                msg.starts_with(&format!("--set `{spec}`: key `name`")),
                "{msg}"
            );
            assert!(msg.contains("plain file name"), "{msg}");
        }
        Scenario::resolve(ScenarioSource::BuiltIn, &["name=\"my run (v2)\"".into()]).unwrap();
    }
}
