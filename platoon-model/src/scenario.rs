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

/// A fully resolved scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name of the scenario.
    pub name: String,
    /// One line saying what the scenario is.
    pub description: String,
    /// Seed of every random stream of the run (noise, random disturbances, V2V loss).
    pub seed: u64,
    pub platoon: PlatoonSpec,
    pub time: TimeSpec,
    pub plant: PlantSpec,
    pub leader: LeaderSpec,
    pub initial: InitialSpec,
    /// Disturbances of eq. (1), each on one channel for a set of vehicles; they add up.
    pub disturbances: Vec<DisturbanceSpec>,
    pub noise: NoiseSpec,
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
    /// Time constant of the low-pass on each vehicle's true curvature theta-dot / v, from
    /// which the ground-truth alpha of `/plant/truth` is taken [s].
    pub truth_curvature_tau: f64,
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
    /// Multiplicative noise on odometry v and omega: sigma = ratio/3, clipped at ratio.
    pub velocity_ratio: f64,
    /// Gaussian noise on the sensed relative position of the predecessor [m].
    pub relative_position_sigma: f64,
    /// Gaussian noise on the sensed relative heading of the predecessor [rad].
    pub relative_heading_sigma: f64,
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
    pub observer: ObserverSpec,
    pub proposed: ProposedGains,
    pub c2: SmcGains,
    pub c3: LookAheadGains,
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
            ScenarioSource::BuiltIn => "<built-in paper-sim>".to_string(),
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
    pub fn resolve_with(
        source: ScenarioSource,
        overrides: &[Override],
    ) -> Result<Scenario, ScenarioError> {
        let mut doc = parse_table("<built-in paper-sim>", PAPER_SIM_TOML)?;
        let label = source.label();
        if let ScenarioSource::File(path) = &source {
            let text = read_text(path)?;
            let user = parse_table(&label, &text)?;
            merge_tables(&mut doc, user);
        }
        let mut override_keys = Vec::new();
        for o in overrides {
            let key = apply_override(&mut doc, &o.spec, &o.origin)?;
            override_keys.push((bracket_path(&key), o.origin.clone()));
        }
        let origin_of = |key: &str| -> String {
            override_keys
                .iter()
                .rev()
                .find(|(k, _)| key == k || key.starts_with(&format!("{k}.")))
                .map(|(_, origin)| origin.clone())
                .unwrap_or_else(|| label.clone())
        };
        let value = toml::Value::Table(doc);
        let scenario: Scenario = serde_path_to_error::deserialize(value).map_err(|e| {
            let key = e.path().to_string();
            let key = if key == "." { String::new() } else { key };
            ScenarioError::Invalid {
                origin: origin_of(&key),
                message: e.into_inner().to_string(),
                key,
            }
        })?;
        scenario
            .validate()
            .map_err(|(key, message)| ScenarioError::Invalid {
                origin: origin_of(&key),
                key,
                message,
            })?;
        Ok(scenario)
    }

    /// Resolves a scenario given as TOML text (e.g. handed to a child process), named `label`
    /// in errors.
    pub fn resolve_text(label: &str, text: &str) -> Result<Scenario, ScenarioError> {
        let mut doc = parse_table("<built-in paper-sim>", PAPER_SIM_TOML)?;
        merge_tables(&mut doc, parse_table(label, text)?);
        let scenario: Scenario = serde_path_to_error::deserialize(toml::Value::Table(doc))
            .map_err(|e| ScenarioError::Invalid {
                origin: label.to_string(),
                key: e.path().to_string(),
                message: e.into_inner().to_string(),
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

    /// The fault schedule of the run, compiled to steps.
    pub fn fault_schedule(&self) -> FaultSchedule {
        FaultSchedule::new(
            &self.faults,
            self.platoon.followers + 1,
            self.time.dt,
            self.time.steps(),
            self.seed,
        )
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
        self.validate_model()?;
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
            ("degraded.brake_deceleration", d.brake_deceleration, f64::MIN_POSITIVE),
            ("degraded.stale_after", d.stale_after, 0.0),
            ("degraded.recouple_band", d.recouple_band, 0.0),
            ("degraded.recouple_ramp", d.recouple_ramp, 0.0),
            ("degraded.estimate_tau", d.estimate_tau, f64::MIN_POSITIVE),
            ("degraded.reinit_after", d.reinit_after, 0.0),
            ("degraded.step_timeout", d.step_timeout, f64::MIN_POSITIVE),
            ("degraded.restart_timeout", d.restart_timeout, f64::MIN_POSITIVE),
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
        let l = self.platoon.vehicle_length;
        if !(l.is_finite() && l >= 0.0) {
            return Err((
                "platoon.vehicle_length".into(),
                format!("expected a length >= 0 m, got {l}"),
            ));
        }
        Ok(())
    }

    /// The model's values: platoon, time, plant, leader, initial state, disturbances, noise,
    /// controller and metrics.
    fn validate_model(&self) -> Result<(), (String, String)> {
        fn positive(key: &str, v: f64) -> Result<(), (String, String)> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err((
                    key.to_string(),
                    format!("expected a positive number, got {v}"),
                ))
            }
        }
        fn non_negative(key: &str, v: f64) -> Result<(), (String, String)> {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err((key.to_string(), format!("expected a number >= 0, got {v}")))
            }
        }
        fn finite(key: &str, v: f64) -> Result<(), (String, String)> {
            if v.is_finite() {
                Ok(())
            } else {
                Err((
                    key.to_string(),
                    format!("expected a finite number, got {v}"),
                ))
            }
        }
        if self.platoon.followers == 0 {
            return Err((
                "platoon.followers".into(),
                "expected at least 1 follower, got 0".into(),
            ));
        }
        if self.platoon.followers > 512 {
            return Err((
                "platoon.followers".into(),
                format!(
                    "expected at most 512 followers, got {}",
                    self.platoon.followers
                ),
            ));
        }
        positive("platoon.look_ahead", self.platoon.look_ahead)?;
        positive("time.dt", self.time.dt)?;
        positive("time.duration", self.time.duration)?;
        if self.time.dt > self.time.duration {
            return Err((
                "time.dt".into(),
                format!(
                    "expected a control period no longer than time.duration ({} s), got {} s",
                    self.time.duration, self.time.dt
                ),
            ));
        }
        if self.time.steps() > 100_000_000 {
            return Err((
                "time.duration".into(),
                format!("expected at most 1e8 steps, got {}", self.time.steps()),
            ));
        }
        if self.plant.substeps == 0 {
            return Err((
                "plant.substeps".into(),
                "expected at least 1 sub-step, got 0".into(),
            ));
        }
        positive("plant.truth_curvature_tau", self.plant.truth_curvature_tau)?;
        finite("leader.speed", self.leader.speed)?;
        for (i, s) in self.leader.yaw_acceleration.iter().enumerate() {
            let k = format!("leader.yaw_acceleration[{i}]");
            finite(&format!("{k}.deg_per_s2"), s.deg_per_s2)?;
            if !(s.start.is_finite() && s.end.is_finite() && s.start < s.end) {
                return Err((
                    format!("{k}.end"),
                    format!("expected start < end, got [{}, {})", s.start, s.end),
                ));
            }
        }
        for (i, s) in self.leader.acceleration.iter().enumerate() {
            let k = format!("leader.acceleration[{i}]");
            finite(&format!("{k}.m_per_s2"), s.m_per_s2)?;
            if !(s.start.is_finite() && s.end.is_finite() && s.start < s.end) {
                return Err((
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
                    return Err((
                        format!("{k}.vehicles"),
                        format!(
                            "expected vehicle ids in 0..={}, got {v}",
                            self.platoon.followers
                        ),
                    ));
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
                        return Err((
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
                        return Err((
                            format!("{k}.channel"),
                            "expected `f` or `delta_a` for a drag profile (it is an acceleration)"
                                .into(),
                        ));
                    }
                }
            }
        }
        non_negative("noise.velocity_ratio", self.noise.velocity_ratio)?;
        if self.noise.velocity_ratio >= 1.0 {
            return Err((
                "noise.velocity_ratio".into(),
                format!(
                    "expected a ratio below 1, got {}",
                    self.noise.velocity_ratio
                ),
            ));
        }
        non_negative(
            "noise.relative_position_sigma",
            self.noise.relative_position_sigma,
        )?;
        non_negative(
            "noise.relative_heading_sigma",
            self.noise.relative_heading_sigma,
        )?;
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
            return Err((
                "controller.proposed.decay_floor".into(),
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
                return Err((
                    format!("metrics.{n}"),
                    format!("expected [start, end] with start < end, got {w:?}"),
                ));
            }
        }
        non_negative("metrics.observer_from", m.observer_from)?;
        Ok(())
    }
}

fn read_text(path: &Path) -> Result<String, ScenarioError> {
    std::fs::read_to_string(path).map_err(|source| ScenarioError::Read {
        path: path.display().to_string(),
        source,
    })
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

/// Applies one `key.path=value` override; returns the key path.
fn apply_override(
    doc: &mut toml::Table,
    spec: &str,
    origin: &str,
) -> Result<String, ScenarioError> {
    let bad = |message: String| ScenarioError::Override {
        origin: origin.to_string(),
        message,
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
    let unknown = |t: &toml::Table, here: &str| {
        let mut known: Vec<&str> = t.keys().map(String::as_str).collect();
        known.sort_unstable();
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
    if !doc.contains_key(parts[0]) {
        return Err(unknown(doc, ""));
    }
    let mut cursor: &mut toml::Value = doc.get_mut(parts[0]).expect("checked");
    for (depth, part) in parts.iter().enumerate().skip(1) {
        let here = parts[..depth].join(".");
        cursor = match cursor {
            toml::Value::Table(t) => {
                if !t.contains_key(*part) {
                    return Err(unknown(t, &here));
                }
                t.get_mut(*part).expect("checked")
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
            _ => {
                return Err(bad(format!(
                    "`{here}` is a value, not a table: it has no key `{part}`"
                )))
            }
        };
    }
    *cursor = parse_override_value(raw.trim());
    Ok(key.to_string())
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
fn parse_override_value(raw: &str) -> toml::Value {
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
}
