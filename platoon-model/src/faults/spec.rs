//! What a fault is: its kind ([`FaultKind`], with the keys and the duration each kind takes)
//! and one scheduled fault as written in `[[faults]]` ([`FaultSpec`]), with its one-line
//! description.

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
