//! Faults: the schedule of `[[faults]]` in a scenario and `--fault SPEC` on the command line,
//! compiled into per-step answers that every process of a run (and the fused runner) shares.
//!
//! A fault acts at a step boundary: `start` and `duration` are simulation seconds, rounded to
//! the nearest step (`round(start / dt)`), and a fault with a duration lasts at least one step.
//! Because every party asks the same [`FaultSchedule`], a faulted lockstep run stays a pure
//! function of (scenario, seed):
//! - the plant knows which agents to send a sensor sample to and wait for
//!   ([`FaultSchedule::presence`]), which process actions to ask the supervisor for
//!   ([`FaultSchedule::actions_at`]), how late a control takes effect
//!   ([`FaultSchedule::actuation_delay_steps`]) and what a sensor measures
//!   ([`FaultSchedule::sensor`]);
//! - a receiving agent knows when a neighbour's beacon arrives and whether it is lost
//!   ([`FaultSchedule::link`], [`FaultSchedule::beacon_lost`], seeded by the scenario seed).
//!
//! The command-line form is `KIND:VEHICLE@START[+DURATION][,key=value...]`:
//!
//! ```
//! use platoon_model::{FaultKind, FaultSpec};
//! let f = FaultSpec::parse("v2v:3@5+2,loss=0.3,delay_steps=20").unwrap();
//! assert_eq!(f.kind(), FaultKind::V2v);
//! assert_eq!((f.vehicle(), f.start(), f.duration()), (3, 5.0, Some(2.0)));
//! assert!(FaultSpec::parse("kill:3@8,ms=5").unwrap_err().to_string().contains("ms"));
//! ```

use crate::problem::KeyProblem;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::fmt;

/// What a fault does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum FaultKind {
    /// SIGKILL of the vehicle's agent process.
    Kill,
    /// A new agent process with fresh state joins the running platoon (the vehicle must be
    /// dead).
    Restart,
    /// SIGSTOP of the agent process for `duration`, then SIGCONT.
    Stall,
    /// The agent's control takes effect `ms` late.
    Delay,
    /// The vehicle's beacons reach its neighbours `delay_steps` late and/or are lost with
    /// probability `loss`.
    V2v,
    /// The vehicle's sensor loses the predecessor (`dropout`) or gets a noise burst.
    Sensor,
}

impl FaultKind {
    pub const ALL: [FaultKind; 6] = [
        FaultKind::Kill,
        FaultKind::Restart,
        FaultKind::Stall,
        FaultKind::Delay,
        FaultKind::V2v,
        FaultKind::Sensor,
    ];

    pub fn name(self) -> &'static str {
        match self {
            FaultKind::Kill => "kill",
            FaultKind::Restart => "restart",
            FaultKind::Stall => "stall",
            FaultKind::Delay => "delay",
            FaultKind::V2v => "v2v",
            FaultKind::Sensor => "sensor",
        }
    }

    pub fn parse(s: &str) -> Option<FaultKind> {
        Self::ALL.into_iter().find(|k| k.name() == s)
    }

    /// The `key=value` keys a fault of this kind takes.
    pub fn keys(self) -> &'static [&'static str] {
        match self {
            FaultKind::Kill | FaultKind::Restart | FaultKind::Stall => &[],
            FaultKind::Delay => &["ms"],
            FaultKind::V2v => &["loss", "delay_steps"],
            FaultKind::Sensor => &[
                "dropout",
                "position_sigma",
                "heading_sigma",
                "velocity_ratio",
            ],
        }
    }

    /// Whether a fault of this kind lasts (`+DURATION`): required, optional or not allowed.
    pub fn duration(self) -> DurationRule {
        match self {
            FaultKind::Kill | FaultKind::Restart => DurationRule::None,
            FaultKind::Stall => DurationRule::Required,
            FaultKind::Delay | FaultKind::V2v | FaultKind::Sensor => DurationRule::Optional,
        }
    }
}

impl fmt::Display for FaultKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Whether a kind of fault takes a duration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DurationRule {
    /// An instant (kill, restart).
    None,
    /// A window (stall).
    Required,
    /// A window, to the end of the run when left out.
    Optional,
}

/// One scheduled fault, as written in `[[faults]]` (times in simulation seconds).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum FaultSpec {
    /// SIGKILL of the agent of `vehicle` at `start`; the plant holds its last control, then
    /// brakes it to a stop.
    Kill { vehicle: usize, start: f64 },
    /// A new agent process for `vehicle` at `start`, with fresh state (the vehicle must have
    /// been killed before).
    Restart { vehicle: usize, start: f64 },
    /// SIGSTOP of the agent of `vehicle` at `start`, SIGCONT after `duration` [s].
    Stall {
        vehicle: usize,
        start: f64,
        duration: f64,
    },
    /// The control of `vehicle` takes effect `ms` late over `[start, start + duration)` (to
    /// the end of the run without a duration).
    Delay {
        vehicle: usize,
        start: f64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        duration: Option<f64>,
        /// [ms], rounded to whole control periods (at least one).
        ms: f64,
    },
    /// The beacons `vehicle` sends over `[start, start + duration)` reach its neighbours
    /// `delay_steps` control periods late, and each is lost with probability `loss` (per
    /// link, seeded).
    V2v {
        vehicle: usize,
        start: f64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        duration: Option<f64>,
        #[serde(default)]
        loss: f64,
        #[serde(default)]
        delay_steps: u32,
    },
    /// The sensor of `vehicle` over `[start, start + duration)`: `dropout` loses the
    /// predecessor's relative pose; the sigmas and the ratio add a noise burst (Gaussian on the
    /// relative position [m] and heading [rad], multiplicative on the odometry, clipped at
    /// 3 sigma).
    Sensor {
        vehicle: usize,
        start: f64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        duration: Option<f64>,
        #[serde(default)]
        dropout: bool,
        #[serde(default)]
        position_sigma: f64,
        #[serde(default)]
        heading_sigma: f64,
        #[serde(default)]
        velocity_ratio: f64,
    },
}

/// Why a `--fault SPEC` could not be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("--fault `{spec}`: {message}")]
pub struct FaultParseError {
    pub spec: String,
    pub message: String,
}

const GRAMMAR: &str = "KIND:VEHICLE@START[+DURATION][,key=value...]";

impl FaultSpec {
    pub fn kind(&self) -> FaultKind {
        match self {
            FaultSpec::Kill { .. } => FaultKind::Kill,
            FaultSpec::Restart { .. } => FaultKind::Restart,
            FaultSpec::Stall { .. } => FaultKind::Stall,
            FaultSpec::Delay { .. } => FaultKind::Delay,
            FaultSpec::V2v { .. } => FaultKind::V2v,
            FaultSpec::Sensor { .. } => FaultKind::Sensor,
        }
    }

    pub fn vehicle(&self) -> usize {
        match *self {
            FaultSpec::Kill { vehicle, .. }
            | FaultSpec::Restart { vehicle, .. }
            | FaultSpec::Stall { vehicle, .. }
            | FaultSpec::Delay { vehicle, .. }
            | FaultSpec::V2v { vehicle, .. }
            | FaultSpec::Sensor { vehicle, .. } => vehicle,
        }
    }

    pub fn start(&self) -> f64 {
        match *self {
            FaultSpec::Kill { start, .. }
            | FaultSpec::Restart { start, .. }
            | FaultSpec::Stall { start, .. }
            | FaultSpec::Delay { start, .. }
            | FaultSpec::V2v { start, .. }
            | FaultSpec::Sensor { start, .. } => start,
        }
    }

    /// The duration [s]; `None` for an instant or a window that lasts to the end of the run.
    pub fn duration(&self) -> Option<f64> {
        match *self {
            FaultSpec::Kill { .. } | FaultSpec::Restart { .. } => None,
            FaultSpec::Stall { duration, .. } => Some(duration),
            FaultSpec::Delay { duration, .. }
            | FaultSpec::V2v { duration, .. }
            | FaultSpec::Sensor { duration, .. } => duration,
        }
    }

    /// Reads the command-line form `KIND:VEHICLE@START[+DURATION][,key=value...]`.
    pub fn parse(spec: &str) -> Result<FaultSpec, FaultParseError> {
        let bad = |message: String| FaultParseError {
            spec: spec.to_string(),
            message,
        };
        let mut parts = spec.split(',');
        let head = parts.next().unwrap_or_default().trim();
        let (kind, rest) = head
            .split_once(':')
            .ok_or_else(|| bad(format!("expected {GRAMMAR}, e.g. `kill:3@8`")))?;
        let kind = FaultKind::parse(kind.trim()).ok_or_else(|| {
            bad(format!(
                "unknown fault kind `{kind}`: expected one of {}",
                FaultKind::ALL.map(FaultKind::name).join(", ")
            ))
        })?;
        let (vehicle, when) = rest
            .split_once('@')
            .ok_or_else(|| bad(format!("expected {GRAMMAR}: `@START` is missing")))?;
        let vehicle: usize = vehicle.trim().parse().map_err(|_| {
            bad(format!(
                "expected a vehicle id (0 = leader, 1..n followers) before `@`, got `{vehicle}`"
            ))
        })?;
        let (start, duration) = match when.split_once('+') {
            Some((s, d)) => (s, Some(d)),
            None => (when, None),
        };
        let number = |what: &str, text: &str| -> Result<f64, FaultParseError> {
            match text.trim().parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                Ok(_) => Err(bad(format!("{what}: `{text}` is not a finite number"))),
                Err(_) => Err(bad(format!(
                    "{what}: expected a number of seconds, got `{text}`"
                ))),
            }
        };
        let start = number("START", start)?;
        let duration = duration.map(|d| number("DURATION", d)).transpose()?;
        match (kind.duration(), duration) {
            (DurationRule::None, Some(_)) => {
                return Err(bad(format!(
                    "a {kind} fault is an instant: expected no `+DURATION`"
                )))
            }
            (DurationRule::Required, None) => {
                return Err(bad(format!(
                    "a {kind} fault lasts: expected `@START+DURATION`, e.g. `stall:2@9+0.5`"
                )))
            }
            _ => {}
        }
        let mut table = toml::Table::new();
        table.insert("kind".into(), toml::Value::String(kind.name().into()));
        table.insert("vehicle".into(), toml::Value::Integer(vehicle as i64));
        table.insert("start".into(), toml::Value::Float(start));
        if let Some(d) = duration {
            table.insert("duration".into(), toml::Value::Float(d));
        }
        for pair in parts {
            let (key, value) = pair
                .split_once('=')
                .ok_or_else(|| bad(format!("expected `key=value` after a comma, got `{pair}`")))?;
            let key = key.trim();
            if !kind.keys().contains(&key) {
                let expected = if kind.keys().is_empty() {
                    "it takes no keys".to_string()
                } else {
                    format!("expected one of {}", kind.keys().join(", "))
                };
                return Err(bad(format!(
                    "unknown key `{key}` for a {kind} fault: {expected}"
                )));
            }
            let value = value.trim();
            let parsed = match key {
                "dropout" => match value {
                    "true" => toml::Value::Boolean(true),
                    "false" => toml::Value::Boolean(false),
                    _ => return Err(bad(format!("{key}: expected true or false, got `{value}`"))),
                },
                "delay_steps" => match value.parse::<u32>() {
                    Ok(v) => toml::Value::Integer(i64::from(v)),
                    Err(_) => {
                        return Err(bad(format!(
                            "{key}: expected a whole number of control periods, got `{value}`"
                        )))
                    }
                },
                _ => toml::Value::Float(number(key, value)?),
            };
            if table.insert(key.to_string(), parsed).is_some() {
                return Err(bad(format!("key `{key}` is given twice")));
            }
        }
        if kind == FaultKind::Delay && !table.contains_key("ms") {
            return Err(bad(
                "a delay fault needs `ms=MILLISECONDS`, e.g. `delay:4@5+2,ms=20`".into(),
            ));
        }
        toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| bad(e.message().to_string()))
    }

    /// One line for a run summary, e.g. `stall of vehicle 2 at 9 s for 0.5 s`.
    pub fn describe(&self) -> String {
        let window = |duration: Option<f64>| match duration {
            Some(d) => format!(" for {d} s"),
            None => " to the end".to_string(),
        };
        let (v, s) = (self.vehicle(), self.start());
        match self {
            FaultSpec::Kill { .. } => format!("kill of vehicle {v} at {s} s"),
            FaultSpec::Restart { .. } => format!("restart of vehicle {v} at {s} s"),
            FaultSpec::Stall { duration, .. } => {
                format!("stall of vehicle {v} at {s} s for {duration} s")
            }
            FaultSpec::Delay { duration, ms, .. } => format!(
                "control delay of {ms} ms on vehicle {v} from {s} s{}",
                window(*duration)
            ),
            FaultSpec::V2v {
                duration,
                loss,
                delay_steps,
                ..
            } => format!(
                "V2V of vehicle {v} from {s} s{}: {delay_steps} periods late, loss {loss}",
                window(*duration)
            ),
            FaultSpec::Sensor {
                duration,
                dropout,
                position_sigma,
                heading_sigma,
                velocity_ratio,
                ..
            } => {
                let what = if *dropout {
                    "dropout".to_string()
                } else {
                    format!(
                        "noise burst (position {position_sigma} m, heading {heading_sigma} rad, odometry {velocity_ratio})"
                    )
                };
                format!(
                    "sensor {what} on vehicle {v} from {s} s{}",
                    window(*duration)
                )
            }
        }
    }
}

/// Checks a fault list against the run it is part of; an error names the key in the
/// `faults[i].field` form of scenario errors.
pub fn validate_faults(
    faults: &[FaultSpec],
    followers: usize,
    dt: f64,
    duration: f64,
) -> Result<(), KeyProblem> {
    for (i, f) in faults.iter().enumerate() {
        f.validate_window(i, followers, dt, duration)?;
        f.validate_effect(i, dt)?;
    }
    validate_lifecycles(faults, followers, dt)
}

impl FaultSpec {
    /// Fault `i`'s vehicle, start and duration against a run of `followers` and `duration` [s].
    fn validate_window(
        &self,
        i: usize,
        followers: usize,
        dt: f64,
        duration: f64,
    ) -> Result<(), KeyProblem> {
        let key = |field: &str| format!("faults[{i}].{field}");
        if self.vehicle() > followers {
            return Err(KeyProblem::new(
                key("vehicle"),
                format!(
                    "expected a vehicle id in 0..={followers} (0 = leader), got {}",
                    self.vehicle()
                ),
            ));
        }
        let start = self.start();
        if !(start.is_finite() && start >= 0.0 && start < duration) {
            return Err(KeyProblem::new(
                key("start"),
                format!("expected a time inside the run, in [0, {duration}) s, got {start}"),
            ));
        }
        if let Some(d) = self.duration() {
            if !(d.is_finite() && d > 0.0) {
                return Err(KeyProblem::new(
                    key("duration"),
                    format!("expected a duration > 0 s, got {d}"),
                ));
            }
            if start + d > duration + 0.5 * dt {
                return Err(KeyProblem::new(
                    key("duration"),
                    format!(
                        "expected the fault to end inside the run ({duration} s), got {start} + {d} s"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Fault `i`'s own parameters (a delay, a V2V degradation, a sensor fault): in range, and
    /// doing something.
    fn validate_effect(&self, i: usize, dt: f64) -> Result<(), KeyProblem> {
        let key = |field: &str| format!("faults[{i}].{field}");
        match self {
            FaultSpec::Delay { ms, .. } => {
                let steps = ms / 1000.0 / dt;
                if !(ms.is_finite() && steps.round() >= 1.0) {
                    return Err(KeyProblem::new(
                        key("ms"),
                        format!(
                            "expected a delay of at least one control period ({} ms), got {ms}",
                            dt * 1000.0
                        ),
                    ));
                }
                if steps.round() > MAX_DELAY_STEPS as f64 {
                    return Err(KeyProblem::new(
                        key("ms"),
                        format!("expected at most {MAX_DELAY_STEPS} control periods, got {ms} ms"),
                    ));
                }
            }
            FaultSpec::V2v {
                loss, delay_steps, ..
            } => {
                if !(loss.is_finite() && (0.0..=1.0).contains(loss)) {
                    return Err(KeyProblem::new(
                        key("loss"),
                        format!("expected a probability in [0, 1], got {loss}"),
                    ));
                }
                if *delay_steps > MAX_DELAY_STEPS {
                    return Err(KeyProblem::new(
                        key("delay_steps"),
                        format!("expected at most {MAX_DELAY_STEPS}, got {delay_steps}"),
                    ));
                }
                if *loss == 0.0 && *delay_steps == 0 {
                    return Err(KeyProblem::new(
                        key("loss"),
                        "expected loss > 0 or delay_steps > 0 (the fault would do nothing)",
                    ));
                }
            }
            FaultSpec::Sensor {
                dropout,
                position_sigma,
                heading_sigma,
                velocity_ratio,
                ..
            } => {
                for (name, v) in [
                    ("position_sigma", position_sigma),
                    ("heading_sigma", heading_sigma),
                ] {
                    if !(v.is_finite() && *v >= 0.0) {
                        return Err(KeyProblem::new(
                            key(name),
                            format!("expected a number >= 0, got {v}"),
                        ));
                    }
                }
                if !(velocity_ratio.is_finite() && (0.0..1.0).contains(velocity_ratio)) {
                    return Err(KeyProblem::new(
                        key("velocity_ratio"),
                        format!("expected a ratio in [0, 1), got {velocity_ratio}"),
                    ));
                }
                if !dropout
                    && *position_sigma == 0.0
                    && *heading_sigma == 0.0
                    && *velocity_ratio == 0.0
                {
                    return Err(KeyProblem::new(
                        key("dropout"),
                        "expected dropout = true or a noise level > 0 (the fault would do nothing)",
                    ));
                }
            }
            _ => {}
        }
        Ok(())
    }
}

/// Kills, restarts and stalls of one vehicle must follow its life: running -> kill -> dead ->
/// restart -> running, a stall only while running and not overlapping another.
fn validate_lifecycles(faults: &[FaultSpec], followers: usize, dt: f64) -> Result<(), KeyProblem> {
    for v in 0..=followers {
        let mut life: Vec<(u64, usize, &FaultSpec)> = faults
            .iter()
            .enumerate()
            .filter(|(_, f)| {
                f.vehicle() == v
                    && matches!(
                        f.kind(),
                        FaultKind::Kill | FaultKind::Restart | FaultKind::Stall
                    )
            })
            .map(|(i, f)| (to_step(f.start(), dt), i, f))
            .collect();
        life.sort_by_key(|(s, i, _)| (*s, *i));
        let mut dead = false;
        let mut busy_until = 0u64;
        for (step, i, f) in life {
            let key = format!("faults[{i}].start");
            if step < busy_until {
                return Err(KeyProblem::new(
                    key,
                    format!(
                        "vehicle {v} is stalled until {} s: a {} at {} s overlaps the stall",
                        busy_until as f64 * dt,
                        f.kind(),
                        f.start()
                    ),
                ));
            }
            match f {
                FaultSpec::Kill { .. } if dead => {
                    return Err(KeyProblem::new(
                        key,
                        format!(
                            "vehicle {v} is already dead at {} s (killed before)",
                            f.start()
                        ),
                    ))
                }
                FaultSpec::Kill { .. } => dead = true,
                FaultSpec::Restart { .. } if !dead => {
                    return Err(KeyProblem::new(
                        key,
                        format!(
                            "vehicle {v} is running at {} s: a restart needs a kill of it before",
                            f.start()
                        ),
                    ))
                }
                FaultSpec::Restart { .. } => dead = false,
                FaultSpec::Stall { .. } if dead => {
                    return Err(KeyProblem::new(
                        key,
                        format!(
                            "vehicle {v} is dead at {} s: it cannot be stalled",
                            f.start()
                        ),
                    ));
                }
                FaultSpec::Stall { duration, .. } => {
                    busy_until = step + window_steps(*duration, dt);
                }
                _ => {}
            }
        }
    }
    Ok(())
}

/// Largest delay in control periods (`delay` and `v2v` faults).
pub const MAX_DELAY_STEPS: u32 = 10_000;

/// The step at which a time [s] takes effect.
pub fn to_step(t: f64, dt: f64) -> u64 {
    (t / dt).round().max(0.0) as u64
}

/// Steps a window of `duration` [s] lasts: at least one.
fn window_steps(duration: f64, dt: f64) -> u64 {
    ((duration / dt).round() as u64).max(1)
}

/// Whether an agent process exists and runs at a step, by the schedule.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Presence {
    /// It runs: the plant sends it a sensor sample and waits for its control.
    Running,
    /// It is stopped (SIGSTOP): it gets nothing and answers nothing.
    Stalled,
    /// Its process is gone (killed and not restarted yet).
    Dead,
}

/// What the supervisor does to an agent process at a step boundary.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ProcessAction {
    Kill,
    Stop,
    Continue,
    Restart,
}

impl ProcessAction {
    pub const ALL: [ProcessAction; 4] = [
        ProcessAction::Kill,
        ProcessAction::Stop,
        ProcessAction::Continue,
        ProcessAction::Restart,
    ];

    pub fn code(self) -> u8 {
        self as u8
    }

    pub fn from_code(c: u8) -> Option<ProcessAction> {
        Self::ALL.into_iter().find(|a| a.code() == c)
    }

    pub fn name(self) -> &'static str {
        match self {
            ProcessAction::Kill => "kill",
            ProcessAction::Stop => "stop",
            ProcessAction::Continue => "continue",
            ProcessAction::Restart => "restart",
        }
    }
}

/// A process action due at a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ScheduledAction {
    pub step: u64,
    pub vehicle: usize,
    pub action: ProcessAction,
    /// Index of the fault in the scenario's list.
    pub fault: usize,
}

/// A fault starting or ending at a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FaultTransition {
    pub step: u64,
    pub vehicle: usize,
    pub kind: FaultKind,
    /// Index of the fault in the scenario's list.
    pub fault: usize,
    /// `true` when the fault starts, `false` when its window ends.
    pub starts: bool,
}

/// What a sensor fault does at a step (all zero/false: nothing).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorFault {
    pub dropout: bool,
    pub position_sigma: f64,
    pub heading_sigma: f64,
    pub velocity_ratio: f64,
}

impl SensorFault {
    pub fn is_none(&self) -> bool {
        *self == SensorFault::default()
    }
}

/// What a V2V fault does to a beacon sent at a step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LinkFault {
    /// Extra control periods before the beacon arrives.
    pub delay_steps: u32,
    /// Probability that it is lost on a link.
    pub loss: f64,
}

#[derive(Debug, Clone, Copy)]
struct Window {
    vehicle: usize,
    from: u64,
    /// Exclusive.
    to: u64,
    effect: WindowEffect,
}

#[derive(Debug, Clone, Copy)]
enum WindowEffect {
    Stall,
    Delay(u32),
    Link(LinkFault),
    Sensor(SensorFault),
}

/// The faults of a run, compiled to steps.
#[derive(Debug, Clone, Default)]
pub struct FaultSchedule {
    seed: u64,
    windows: Vec<Window>,
    /// (step, vehicle, dead from here on?) sorted by step: kills and restarts.
    lives: Vec<(u64, usize, bool)>,
    actions: Vec<ScheduledAction>,
    transitions: Vec<FaultTransition>,
    max_link_delay: u32,
    max_actuation_delay: u32,
    restarts: Vec<u32>,
    /// Delay and loss of every link at every step (`[v2v]` of the scenario).
    base_link: LinkFault,
}

impl FaultSchedule {
    /// Compiles validated `faults` for a run of `vehicles` (leader included) at period `dt`.
    pub fn new(faults: &[FaultSpec], vehicles: usize, dt: f64, steps: u64, seed: u64) -> Self {
        let mut s = FaultSchedule {
            seed,
            restarts: vec![0; vehicles],
            ..FaultSchedule::default()
        };
        for (index, f) in faults.iter().enumerate() {
            let vehicle = f.vehicle();
            let from = to_step(f.start(), dt);
            let to = match f.duration() {
                Some(d) => (from + window_steps(d, dt)).min(steps),
                None => steps,
            };
            let transition = |step: u64, starts: bool| FaultTransition {
                step,
                vehicle,
                kind: f.kind(),
                fault: index,
                starts,
            };
            let action = |step: u64, action: ProcessAction| ScheduledAction {
                step,
                vehicle,
                action,
                fault: index,
            };
            s.transitions.push(transition(from, true));
            let windowed = f.kind().duration() != DurationRule::None;
            if windowed && to < steps {
                s.transitions.push(transition(to, false));
            }
            let effect = match *f {
                FaultSpec::Kill { .. } => {
                    s.lives.push((from, vehicle, true));
                    s.actions.push(action(from, ProcessAction::Kill));
                    None
                }
                FaultSpec::Restart { .. } => {
                    s.lives.push((from, vehicle, false));
                    s.actions.push(action(from, ProcessAction::Restart));
                    if let Some(r) = s.restarts.get_mut(vehicle) {
                        *r += 1;
                    }
                    None
                }
                FaultSpec::Stall { .. } => {
                    s.actions.push(action(from, ProcessAction::Stop));
                    if to < steps {
                        s.actions.push(action(to, ProcessAction::Continue));
                    }
                    Some(WindowEffect::Stall)
                }
                FaultSpec::Delay { ms, .. } => {
                    let d = (ms / 1000.0 / dt).round().max(1.0) as u32;
                    s.max_actuation_delay = s.max_actuation_delay.max(d);
                    Some(WindowEffect::Delay(d))
                }
                FaultSpec::V2v {
                    loss, delay_steps, ..
                } => {
                    s.max_link_delay = s.max_link_delay.max(delay_steps);
                    Some(WindowEffect::Link(LinkFault { delay_steps, loss }))
                }
                FaultSpec::Sensor {
                    dropout,
                    position_sigma,
                    heading_sigma,
                    velocity_ratio,
                    ..
                } => Some(WindowEffect::Sensor(SensorFault {
                    dropout,
                    position_sigma,
                    heading_sigma,
                    velocity_ratio,
                })),
            };
            if let Some(effect) = effect {
                s.windows.push(Window {
                    vehicle,
                    from,
                    to,
                    effect,
                });
            }
        }
        s.lives.sort_by_key(|&(step, v, _)| (step, v));
        s.actions.sort_by_key(|a| (a.step, a.vehicle, a.fault));
        s.transitions
            .sort_by_key(|t| (t.step, !t.starts, t.vehicle, t.fault));
        s
    }

    /// Adds a delay and loss that every link has at every step (the scenario's `[v2v]`); a
    /// `v2v` fault acts on top of it (the larger delay and loss apply).
    pub fn with_base_link(mut self, base: LinkFault) -> Self {
        self.max_link_delay = self.max_link_delay.max(base.delay_steps);
        self.base_link = base;
        self
    }

    /// No faults at all.
    pub fn is_empty(&self) -> bool {
        self.transitions.is_empty()
    }

    /// Whether vehicle `v`'s agent runs at `step`.
    pub fn presence(&self, v: usize, step: u64) -> Presence {
        let dead = self
            .lives
            .iter()
            .take_while(|(s, _, _)| *s <= step)
            .filter(|(_, veh, _)| *veh == v)
            .last()
            .is_some_and(|(_, _, dead)| *dead);
        if dead {
            return Presence::Dead;
        }
        let stalled = self.windows.iter().any(|w| {
            w.vehicle == v
                && matches!(w.effect, WindowEffect::Stall)
                && (w.from..w.to).contains(&step)
        });
        if stalled {
            Presence::Stalled
        } else {
            Presence::Running
        }
    }

    /// The process actions due at the boundary of `step`, in a fixed order.
    pub fn actions_at(&self, step: u64) -> &[ScheduledAction] {
        let lo = self.actions.partition_point(|a| a.step < step);
        let hi = self.actions.partition_point(|a| a.step <= step);
        &self.actions[lo..hi]
    }

    /// Every process action of the run.
    pub fn actions(&self) -> &[ScheduledAction] {
        &self.actions
    }

    /// The faults that start or end at `step`.
    pub fn transitions_at(&self, step: u64) -> &[FaultTransition] {
        let lo = self.transitions.partition_point(|t| t.step < step);
        let hi = self.transitions.partition_point(|t| t.step <= step);
        &self.transitions[lo..hi]
    }

    /// Control periods by which vehicle `v`'s control takes effect late at `step` (0: none).
    pub fn actuation_delay_steps(&self, v: usize, step: u64) -> u32 {
        self.windows
            .iter()
            .filter(|w| w.vehicle == v && (w.from..w.to).contains(&step))
            .filter_map(|w| match w.effect {
                WindowEffect::Delay(d) => Some(d),
                _ => None,
            })
            .max()
            .unwrap_or(0)
    }

    /// The largest actuation delay of the run [control periods].
    pub fn max_actuation_delay_steps(&self) -> u32 {
        self.max_actuation_delay
    }

    /// What happens to the beacon that `sender` sends after computing `step` (the
    /// announcement is step -1).
    pub fn link(&self, sender: usize, step: i64) -> LinkFault {
        if step < 0 {
            return LinkFault::default();
        }
        let step = step as u64;
        let mut out = self.base_link;
        for w in &self.windows {
            if let WindowEffect::Link(l) = w.effect {
                if w.vehicle == sender && (w.from..w.to).contains(&step) {
                    out.delay_steps = out.delay_steps.max(l.delay_steps);
                    out.loss = out.loss.max(l.loss);
                }
            }
        }
        out
    }

    /// The largest V2V delay of the run [control periods].
    pub fn max_link_delay_steps(&self) -> u32 {
        self.max_link_delay
    }

    /// Whether the beacon `sender` sent after `step` is lost on its way to `receiver`: a pure
    /// function of (seed, sender, receiver, step), so every mode loses the same beacons.
    pub fn beacon_lost(&self, sender: usize, receiver: usize, step: i64) -> bool {
        let loss = self.link(sender, step).loss;
        if loss <= 0.0 {
            return false;
        }
        let h = mix64(
            self.seed
                ^ mix64(0x76_32_76 ^ ((sender as u64) << 40) ^ ((receiver as u64) << 20))
                ^ (step as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15),
        );
        let u = (h >> 11) as f64 / (1u64 << 53) as f64;
        u < loss
    }

    /// What vehicle `v`'s sensor suffers at `step`.
    pub fn sensor(&self, v: usize, step: u64) -> SensorFault {
        let mut out = SensorFault::default();
        for w in &self.windows {
            if let WindowEffect::Sensor(f) = w.effect {
                if w.vehicle == v && (w.from..w.to).contains(&step) {
                    out.dropout |= f.dropout;
                    out.position_sigma = out.position_sigma.max(f.position_sigma);
                    out.heading_sigma = out.heading_sigma.max(f.heading_sigma);
                    out.velocity_ratio = out.velocity_ratio.max(f.velocity_ratio);
                }
            }
        }
        out
    }

    /// How many times vehicle `v` is restarted (each restart is a new process with new ports).
    pub fn restarts(&self, v: usize) -> u32 {
        self.restarts.get(v).copied().unwrap_or(0)
    }

    /// Restarts over the whole platoon.
    pub fn total_restarts(&self) -> u32 {
        self.restarts.iter().sum()
    }
}

/// A standard normal number that depends only on its key (Box-Muller on two hashed
/// uniforms): noise that every process of a run draws alike without sharing a stream.
pub fn keyed_normal(seed: u64, stream: u64, vehicle: u64, index: u64) -> f64 {
    let h = mix64(seed ^ mix64(stream ^ mix64(vehicle ^ mix64(index))));
    let u1 = ((h >> 11) as f64 + 0.5) / (1u64 << 53) as f64;
    let u2 = ((mix64(h) >> 11) as f64) / (1u64 << 53) as f64;
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// SplitMix64's finaliser: a well-mixed 64-bit hash.
pub fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests;
