//! Validation: the values that types alone cannot check. Each spec type checks its own part
//! (ranges, finite numbers, the relations between its keys and the run's); [`Scenario::check`]
//! asks them in the order of the schema, so the first problem found is always the same one.
//!
//! A problem between two keys (`time.duration` against `time.dt`) names both, each with the
//! message that fits it, so that resolution can blame the one that was set last.

use super::spec::{
    AccelSegment, AgentSpec, Channel, ControllerSpec, DegradedSpec, DisturbanceSpec, InitialSpec,
    LeaderSpec, LookAheadGains, MetricsSpec, NoiseSpec, ObserverSpec, PlantSpec, PlatoonSpec,
    Profile, ProposedGains, ReferenceResult, Scenario, SmcGains, TimeSpec, V2vSpec, VehicleSpec,
    YawSegment,
};
use crate::faults::{validate_faults, MAX_DELAY_STEPS};
use crate::problem::KeyProblem;

/// The most followers a scenario may have.
pub const MAX_FOLLOWERS: usize = 512;
/// The most control steps (`time.duration / time.dt`) a run may have.
pub const MAX_STEPS: u64 = 100_000_000;
/// The most RK4 sub-steps per control period.
pub const MAX_SUBSTEPS: u32 = 1000;
/// The longest scenario `name` [bytes] (it names the default recording, `NAME.mcap`).
pub const MAX_NAME_BYTES: usize = 200;

/// A problem found by [`Scenario::check`], once per key it could be blamed on (a problem
/// between keys has several; the first is preferred).
#[derive(Debug)]
pub(super) struct Problem {
    pub(super) alternatives: Vec<KeyProblem>,
}

impl From<KeyProblem> for Problem {
    fn from(p: KeyProblem) -> Problem {
        Problem {
            alternatives: vec![p],
        }
    }
}

impl Problem {
    fn at(key: impl Into<String>, message: impl Into<String>) -> Problem {
        Problem {
            alternatives: vec![KeyProblem::new(key, message)],
        }
    }

    /// A problem between two keys: `first` preferred, `second` when it was set later.
    fn between(first: KeyProblem, second: KeyProblem) -> Problem {
        Problem {
            alternatives: vec![first, second],
        }
    }

    /// The same problem with every key that starts with `from` starting with `to` instead
    /// (the checks of `[controller]` applied to a vehicle's `gains`).
    fn rebased(mut self, from: &str, to: &str) -> Problem {
        for a in &mut self.alternatives {
            if let Some(rest) = a.key.strip_prefix(from) {
                a.key = format!("{to}{rest}");
            }
        }
        self
    }

    /// The preferred alternative.
    pub(super) fn first(mut self) -> KeyProblem {
        self.alternatives.swap_remove(0)
    }
}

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

/// `[start, end)` of a segment `k` (`leader.yaw_acceleration[0]`) must be finite and not empty.
fn segment(k: &str, start: f64, end: f64) -> Result<(), Problem> {
    if start.is_finite() && end.is_finite() && start < end {
        Ok(())
    } else {
        Err(Problem::at(
            format!("{k}.end"),
            format!("expected start < end, got [{start}, {end})"),
        ))
    }
}

impl Scenario {
    /// Checks the values that types alone cannot: the key, and what was expected there.
    pub fn validate(&self) -> Result<(), KeyProblem> {
        self.check().map_err(Problem::first)?;
        self.check_degraded().map_err(Problem::first)?;
        validate_faults(
            &self.faults,
            self.platoon.followers,
            self.time.dt,
            self.time.duration,
        )
    }

    /// The degraded modes and the vehicle length, checked after [`Scenario::check`] (a run
    /// checks its faults once the command line's are added).
    pub(super) fn check_degraded(&self) -> Result<(), Problem> {
        self.degraded.validate(self.time.dt)?;
        self.platoon.validate_vehicle_length()?;
        Ok(())
    }

    /// [`Scenario::validate`] of every part but the degraded modes, the vehicle length and the
    /// faults, with every key a problem between keys could be blamed on.
    pub(super) fn check(&self) -> Result<(), Problem> {
        check_name(&self.name)?;
        self.platoon.validate()?;
        self.time.validate()?;
        self.plant.validate()?;
        self.leader.validate()?;
        self.initial.validate()?;
        for (i, d) in self.disturbances.iter().enumerate() {
            d.validate(i, self.platoon.followers)?;
        }
        self.noise.validate()?;
        self.v2v.validate(self.time.dt)?;
        self.controller.validate()?;
        self.metrics.validate()?;
        for (i, r) in self.reference_results.iter().enumerate() {
            r.validate(i)?;
        }
        for (i, v) in self.vehicles.iter().enumerate() {
            v.validate(i, self.platoon.followers)?;
            if self.vehicles[..i].iter().any(|w| w.id == v.id) {
                return Err(Problem::at(
                    format!("vehicles[{i}].id"),
                    format!("expected each follower once, got {} again", v.id),
                ));
            }
        }
        validate_agents(&self.agents, self.platoon.followers)?;
        self.remote.validate(self.platoon.followers)?;
        Ok(())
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

impl PlatoonSpec {
    /// The number of followers and the look-ahead distance.
    fn validate(&self) -> Result<(), Problem> {
        if self.followers == 0 {
            return Err(Problem::at(
                "platoon.followers",
                "expected at least 1 follower, got 0",
            ));
        }
        if self.followers > MAX_FOLLOWERS {
            return Err(Problem::at(
                "platoon.followers",
                format!(
                    "expected at most {MAX_FOLLOWERS} followers, got {}",
                    self.followers
                ),
            ));
        }
        positive("platoon.look_ahead", self.look_ahead)
    }

    /// The vehicle length (checked by [`Scenario::validate`] after the degraded modes, not by
    /// [`Scenario::check`]).
    fn validate_vehicle_length(&self) -> Result<(), KeyProblem> {
        let l = self.vehicle_length;
        if !(l.is_finite() && l >= 0.0) {
            return Err(KeyProblem::new(
                "platoon.vehicle_length",
                format!("expected a length >= 0 m, got {l}"),
            ));
        }
        Ok(())
    }
}

impl TimeSpec {
    /// A positive control period that divides the duration into at most [`MAX_STEPS`] whole
    /// steps.
    fn validate(&self) -> Result<(), Problem> {
        let (dt, duration) = (self.dt, self.duration);
        positive("time.dt", dt)?;
        positive("time.duration", duration)?;
        if dt > duration {
            return Err(Problem::between(
                KeyProblem::new(
                    "time.dt",
                    format!(
                        "expected a control period no longer than time.duration ({duration} s), got {dt} s"
                    ),
                ),
                KeyProblem::new(
                    "time.duration",
                    format!("expected at least one control period (time.dt = {dt} s), got {duration} s"),
                ),
            ));
        }
        let steps = duration / dt;
        if steps.round() > MAX_STEPS as f64 {
            return Err(Problem::between(
                KeyProblem::new(
                    "time.duration",
                    format!(
                        "expected at most {MAX_STEPS} steps of time.dt = {dt} s (at most {} s), got {duration} s ({:.0} steps)",
                        MAX_STEPS as f64 * dt,
                        steps
                    ),
                ),
                KeyProblem::new(
                    "time.dt",
                    format!(
                        "expected at most {MAX_STEPS} steps in time.duration = {duration} s (dt at least {} s), got {dt} s ({:.0} steps)",
                        duration / MAX_STEPS as f64,
                        steps
                    ),
                ),
            ));
        }
        if (steps - steps.round()).abs() > 1e-6_f64.max(steps * 1e-12) {
            let (below, above) = (steps.floor() * dt, steps.ceil() * dt);
            return Err(Problem::between(
                KeyProblem::new(
                    "time.duration",
                    format!(
                        "expected a whole number of control periods of time.dt = {dt} s, got {duration} s ({steps:.4} steps; {below} s or {above} s would be whole)"
                    ),
                ),
                KeyProblem::new(
                    "time.dt",
                    format!(
                        "expected a control period that divides time.duration = {duration} s into whole steps, got {dt} s ({steps:.4} steps)"
                    ),
                ),
            ));
        }
        Ok(())
    }
}

impl PlantSpec {
    fn validate(&self) -> Result<(), Problem> {
        if self.substeps == 0 || self.substeps > MAX_SUBSTEPS {
            return Err(Problem::at(
                "plant.substeps",
                format!(
                    "expected 1 to {MAX_SUBSTEPS} RK4 sub-steps per control period, got {}",
                    self.substeps
                ),
            ));
        }
        positive("plant.truth_curvature_tau", self.truth_curvature_tau)?;
        positive("plant.max_u", self.max_u)?;
        positive("plant.max_omega", self.max_omega)
    }
}

impl LeaderSpec {
    fn validate(&self) -> Result<(), Problem> {
        finite("leader.speed", self.speed)?;
        for (i, s) in self.yaw_acceleration.iter().enumerate() {
            s.validate(&format!("leader.yaw_acceleration[{i}]"))?;
        }
        for (i, s) in self.acceleration.iter().enumerate() {
            s.validate(&format!("leader.acceleration[{i}]"))?;
        }
        Ok(())
    }
}

impl YawSegment {
    /// The segment at key `k`.
    fn validate(&self, k: &str) -> Result<(), Problem> {
        finite(&format!("{k}.deg_per_s2"), self.deg_per_s2)?;
        segment(k, self.start, self.end)
    }
}

impl AccelSegment {
    /// The segment at key `k`.
    fn validate(&self, k: &str) -> Result<(), Problem> {
        finite(&format!("{k}.m_per_s2"), self.m_per_s2)?;
        segment(k, self.start, self.end)
    }
}

impl InitialSpec {
    fn validate(&self) -> Result<(), Problem> {
        for (i, p) in self.postures.iter().enumerate() {
            for (j, v) in p.iter().enumerate() {
                finite(&format!("initial.postures[{i}][{j}]"), *v)?;
            }
        }
        positive("initial.spacing", self.spacing)?;
        finite("initial.speed", self.speed)?;
        finite("initial.omega_deg", self.omega_deg)
    }
}

impl DisturbanceSpec {
    /// Disturbance `i` of a platoon of `followers`: the vehicles it names, its profile, and the
    /// channel a drag can enter.
    fn validate(&self, i: usize, followers: usize) -> Result<(), Problem> {
        let k = format!("disturbances[{i}]");
        for &v in &self.vehicles {
            if v > followers {
                return Err(Problem::between(
                    KeyProblem::new(
                        format!("{k}.vehicles"),
                        format!(
                            "expected vehicle ids in 0..={followers} (platoon.followers), got {v}"
                        ),
                    ),
                    KeyProblem::new(
                        "platoon.followers",
                        format!(
                            "expected at least {v} followers ({k}.vehicles names vehicle {v}), got {followers}"
                        ),
                    ),
                ));
            }
        }
        self.profile.validate(&format!("{k}.profile"))?;
        if matches!(self.profile, Profile::Drag { .. })
            && matches!(self.channel, Channel::DeltaV | Channel::DeltaOmega)
        {
            return Err(Problem::at(
                format!("{k}.channel"),
                "expected `f` or `delta_a` for a drag profile (it is an acceleration)",
            ));
        }
        Ok(())
    }
}

impl Profile {
    /// The parameters of the profile at key `p`.
    fn validate(&self, p: &str) -> Result<(), Problem> {
        match self {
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
                positive(&format!("{p}.width"), *width)
            }
            Profile::Constant { value } => finite(&format!("{p}.value"), *value),
            Profile::Step { value, at } => {
                finite(&format!("{p}.value"), *value)?;
                finite(&format!("{p}.at"), *at)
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
                Ok(())
            }
            Profile::Harmonic {
                amplitude,
                frequency,
                phase,
            } => {
                finite(&format!("{p}.amplitude"), *amplitude)?;
                finite(&format!("{p}.frequency"), *frequency)?;
                finite(&format!("{p}.phase"), *phase)
            }
            Profile::Random {
                sigma,
                correlation_time,
            } => {
                non_negative(&format!("{p}.sigma"), *sigma)?;
                positive(&format!("{p}.correlation_time"), *correlation_time)
            }
            Profile::Drag { linear, quadratic } => {
                non_negative(&format!("{p}.linear"), *linear)?;
                non_negative(&format!("{p}.quadratic"), *quadratic)
            }
        }
    }
}

impl NoiseSpec {
    fn validate(&self) -> Result<(), Problem> {
        for (key, ratio) in [
            ("noise.velocity_ratio", self.velocity_ratio),
            ("noise.omega_ratio", self.omega_ratio),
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
            self.relative_position_sigma,
        )?;
        non_negative("noise.relative_heading_sigma", self.relative_heading_sigma)
    }
}

impl V2vSpec {
    /// The delay, at most [`MAX_DELAY_STEPS`] control periods of `dt`, and the loss.
    fn validate(&self, dt: f64) -> Result<(), Problem> {
        non_negative("v2v.delay", self.delay)?;
        if self.delay / dt > f64::from(MAX_DELAY_STEPS) {
            return Err(Problem::between(
                KeyProblem::new(
                    "v2v.delay",
                    format!(
                        "expected at most {} control periods of time.dt = {dt} s, got {} s",
                        MAX_DELAY_STEPS, self.delay
                    ),
                ),
                KeyProblem::new(
                    "time.dt",
                    format!(
                        "expected a control period with v2v.delay = {} s at most {} periods, got {dt} s",
                        self.delay, MAX_DELAY_STEPS
                    ),
                ),
            ));
        }
        if !(self.loss.is_finite() && (0.0..=1.0).contains(&self.loss)) {
            return Err(Problem::at(
                "v2v.loss",
                format!(
                    "expected a probability in [0, 1], got {}{}",
                    self.loss,
                    not_finite(self.loss)
                ),
            ));
        }
        Ok(())
    }
}

impl ControllerSpec {
    /// The controller's own gains, then those of the observer and of each method.
    fn validate(&self) -> Result<(), Problem> {
        positive("controller.lambda", self.lambda)?;
        non_negative("controller.q", self.q)?;
        positive("controller.curvature_tau", self.curvature_tau)?;
        positive("controller.velocity_servo_gain", self.velocity_servo_gain)?;
        self.observer.validate()?;
        self.proposed.validate()?;
        self.c2.validate()?;
        self.c3.validate()
    }
}

impl ObserverSpec {
    /// `controller.observer`.
    fn validate(&self) -> Result<(), Problem> {
        positive("controller.observer.a", self.a)?;
        non_negative("controller.observer.b", self.b)?;
        non_negative("controller.observer.gamma0", self.gamma0)?;
        non_negative("controller.observer.mu", self.mu)?;
        positive("controller.observer.eta", self.eta)?;
        positive("controller.observer.eta_bar", self.eta_bar)
    }
}

impl ProposedGains {
    /// `controller.proposed`.
    fn validate(&self) -> Result<(), Problem> {
        for (n, v) in [
            ("k_x", self.k_x),
            ("k_y", self.k_y),
            ("k_theta", self.k_theta),
            ("k_v", self.k_v),
            ("kbar_x", self.kbar_x),
            ("kbar_y", self.kbar_y),
            ("kbar_theta", self.kbar_theta),
            ("kbar_v", self.kbar_v),
        ] {
            non_negative(&format!("controller.proposed.{n}"), v)?;
        }
        non_negative("controller.proposed.varsigma", self.varsigma)?;
        non_negative("controller.proposed.decay_floor", self.decay_floor)?;
        if self.decay_floor > 1.0 {
            return Err(Problem::at(
                "controller.proposed.decay_floor",
                format!(
                    "expected a floor on exp(-varsigma t) in [0, 1], got {}",
                    self.decay_floor
                ),
            ));
        }
        Ok(())
    }
}

impl SmcGains {
    /// `controller.c2`.
    fn validate(&self) -> Result<(), Problem> {
        positive("controller.c2.a", self.a)?;
        non_negative("controller.c2.a_bar", self.a_bar)?;
        non_negative("controller.c2.b", self.b)?;
        non_negative("controller.c2.b_bar", self.b_bar)?;
        positive("controller.c2.d", self.d)
    }
}

impl LookAheadGains {
    /// `controller.c3`.
    fn validate(&self) -> Result<(), Problem> {
        non_negative("controller.c3.k_x", self.k_x)?;
        non_negative("controller.c3.k_y", self.k_y)?;
        non_negative("controller.c3.k_theta", self.k_theta)
    }
}

impl MetricsSpec {
    fn validate(&self) -> Result<(), Problem> {
        for (n, w) in [
            ("disturbance_window", self.disturbance_window),
            ("observer_steady", self.observer_steady),
            ("path_departure_window", self.path_departure_window),
        ] {
            if !(w[0].is_finite() && w[1].is_finite() && w[0] < w[1]) {
                return Err(Problem::at(
                    format!("metrics.{n}"),
                    format!("expected [start, end] with start < end, got {w:?}"),
                ));
            }
        }
        non_negative("metrics.observer_from", self.observer_from)
    }
}

impl ReferenceResult {
    /// Reference result `i`.
    fn validate(&self, i: usize) -> Result<(), Problem> {
        for (n, v) in [
            ("e_xy_mae_cm", self.e_xy_mae_cm),
            ("e_theta_mae_deg", self.e_theta_mae_deg),
            ("e_xy_rmse_cm", self.e_xy_rmse_cm),
            ("e_theta_rmse_deg", self.e_theta_rmse_deg),
        ] {
            finite(&format!("reference_results[{i}].{n}"), v)?;
        }
        Ok(())
    }
}

impl DegradedSpec {
    /// The degraded modes, with a control period of `dt`.
    fn validate(&self, dt: f64) -> Result<(), KeyProblem> {
        for (key, v, min) in [
            ("degraded.hold", self.hold, 0.0),
            (
                "degraded.brake_deceleration",
                self.brake_deceleration,
                f64::MIN_POSITIVE,
            ),
            ("degraded.stale_after", self.stale_after, 0.0),
            ("degraded.recouple_band", self.recouple_band, 0.0),
            ("degraded.recouple_ramp", self.recouple_ramp, 0.0),
            (
                "degraded.estimate_tau",
                self.estimate_tau,
                f64::MIN_POSITIVE,
            ),
            ("degraded.reinit_after", self.reinit_after, 0.0),
            (
                "degraded.step_timeout",
                self.step_timeout,
                f64::MIN_POSITIVE,
            ),
            (
                "degraded.restart_timeout",
                self.restart_timeout,
                f64::MIN_POSITIVE,
            ),
            ("degraded.low_speed", self.low_speed, 0.0),
        ] {
            if !(v.is_finite() && v >= min) {
                let what = if min > 0.0 { "> 0" } else { ">= 0" };
                return Err(KeyProblem::new(
                    key,
                    format!("expected a number {what}, got {v}"),
                ));
            }
        }
        if self.stale_after / dt > f64::from(MAX_DELAY_STEPS) {
            return Err(KeyProblem::new(
                "degraded.stale_after",
                format!(
                    "expected at most {} control periods, got {} s",
                    MAX_DELAY_STEPS, self.stale_after
                ),
            ));
        }
        if self.low_speed >= 0.5 {
            return Err(KeyProblem::new(
                "degraded.low_speed",
                format!(
                    "expected a fraction of leader.speed below 0.5, got {}",
                    self.low_speed
                ),
            ));
        }
        Ok(())
    }
}

/// The `[[agents]]` of a platoon of `followers`: vehicles of the platoon, each once, each with
/// a program (whether it can be run is the launcher's to check).
pub fn validate_agents(agents: &[AgentSpec], followers: usize) -> Result<(), KeyProblem> {
    for (i, a) in agents.iter().enumerate() {
        a.validate(i, followers).map_err(Problem::first)?;
        if agents[..i].iter().any(|b| b.vehicle == a.vehicle) {
            return Err(KeyProblem::new(
                format!("agents[{i}].vehicle"),
                format!("expected each vehicle once, got {} again", a.vehicle),
            ));
        }
    }
    Ok(())
}

impl AgentSpec {
    /// Entry `i` of `[[agents]]`: a vehicle of the platoon, and a program to run.
    fn validate(&self, i: usize, followers: usize) -> Result<(), Problem> {
        if self.vehicle > followers {
            return Err(Problem::at(
                format!("agents[{i}].vehicle"),
                format!(
                    "expected a vehicle, 0 (the leader) to {followers} (`platoon.followers`), got {}",
                    self.vehicle
                ),
            ));
        }
        match self.command.first() {
            None => Err(Problem::at(
                format!("agents[{i}].command"),
                "expected a program and its arguments, got an empty list",
            )),
            Some(p) if p.is_empty() => Err(Problem::at(
                format!("agents[{i}].command"),
                "expected a program name, got an empty string",
            )),
            Some(_) => Ok(()),
        }
    }
}

impl VehicleSpec {
    /// Entry `i` of `[[vehicles]]`: a follower of the platoon's `followers`, a positive
    /// look-ahead, a length >= 0, gains in range and of the vehicle's own method.
    fn validate(&self, i: usize, followers: usize) -> Result<(), Problem> {
        if self.id == 0 || self.id > followers {
            return Err(Problem::at(
                format!("vehicles[{i}].id"),
                format!(
                    "expected a follower, 1 to {followers} (`platoon.followers`), got {}",
                    self.id
                ),
            ));
        }
        if let Some(l) = self.look_ahead {
            positive(&format!("vehicles[{i}].look_ahead"), l)?;
        }
        if let Some(l) = self.vehicle_length {
            if !(l.is_finite() && l >= 0.0) {
                return Err(Problem::at(
                    format!("vehicles[{i}].vehicle_length"),
                    format!("expected a length >= 0 m, got {l}"),
                ));
            }
        }
        if let Some(g) = &self.gains {
            g.validate()
                .map_err(|p| p.rebased("controller.", &format!("vehicles[{i}].gains.")))?;
            if let Some(kind) = self.controller.filter(|k| *k != g.kind) {
                return Err(Problem::at(
                    format!("vehicles[{i}].gains.kind"),
                    format!(
                        "expected the vehicle's method, `vehicles[{i}].controller` = \"{kind}\" (or no `kind` in `gains`), got \"{}\"",
                        g.kind
                    ),
                ));
            }
        }
        Ok(())
    }
}
