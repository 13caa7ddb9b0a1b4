//! What happens in a run besides data: typed events (`/platoon/events`) and the degraded modes
//! a vehicle can be in.
//!
//! An [`Event`] is recorded as `{"step", "t", "vehicle", "kind", "detail"}`, `detail` an object
//! whose fields depend on `kind`:
//!
//! ```
//! use platoon_model::{Event, EventDetail, Mode};
//! let e = Event::new(8000, 8.0, Some(2), EventDetail::ModeEntered { mode: Mode::Decoupled });
//! let json = serde_json::to_value(&e).unwrap();
//! assert_eq!(json["kind"], "mode_entered");
//! assert_eq!(json["detail"]["mode"], "decoupled");
//! assert_eq!(json["vehicle"], 2);
//! ```
//!
//! The plant sends its events to the recorder over shared memory as fixed-size [`EventWire`]
//! records; [`Event::to_wire`] and [`Event::from_wire`] convert.

use crate::faults::{FaultKind, ProcessAction};
#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::fmt;

/// A degraded mode of one vehicle. The first four belong to the plant (what it applies to a
/// vehicle), the others to the vehicle's agent (what information its controller uses).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[derive(schemars::JsonSchema)]
pub enum Mode {
    /// The plant holds the vehicle's last control: no control arrived for this step.
    Hold,
    /// The agent has been silent longer than `degraded.hold`: the plant brakes the vehicle.
    Brake,
    /// A braked vehicle has stopped; its brakes hold it.
    Standstill,
    /// A `delay` fault: the plant applies the vehicle's control late.
    Delayed,
    /// The rear neighbour is silent or its beacon older than `degraded.stale_after`: q = 0,
    /// the vehicle acts as the tail.
    Decoupled,
    /// The rear neighbour is back: q ramps from 0 to its value.
    Recoupling,
    /// The predecessor's beacon is missing or older than `degraded.stale_after`: its speed
    /// and yaw rate come from the vehicle's own sensor (latency-safe).
    PredecessorFromSensor,
    /// The sensor lost the predecessor: its relative pose is dead-reckoned.
    DeadReckoning,
    /// The predecessor is far below cruise speed (stopping): a stop-and-go law keeps the
    /// distance instead of the platoon law.
    LowSpeed,
}

impl Mode {
    pub const ALL: [Mode; 9] = [
        Mode::Hold,
        Mode::Brake,
        Mode::Standstill,
        Mode::Delayed,
        Mode::Decoupled,
        Mode::Recoupling,
        Mode::PredecessorFromSensor,
        Mode::DeadReckoning,
        Mode::LowSpeed,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Mode::Hold => "hold",
            Mode::Brake => "brake",
            Mode::Standstill => "standstill",
            Mode::Delayed => "delayed",
            Mode::Decoupled => "decoupled",
            Mode::Recoupling => "recoupling",
            Mode::PredecessorFromSensor => "predecessor_from_sensor",
            Mode::DeadReckoning => "dead_reckoning",
            Mode::LowSpeed => "low_speed",
        }
    }

    fn bit(self) -> u32 {
        1 << (self as u32)
    }

    fn from_index(i: u32) -> Option<Mode> {
        Self::ALL.get(i as usize).copied()
    }
}

impl fmt::Display for Mode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A set of [`Mode`]s, as carried in shared-memory messages (one bit per mode).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub struct ModeSet(u32);

impl ModeSet {
    pub const EMPTY: ModeSet = ModeSet(0);

    pub fn from_bits(bits: u32) -> ModeSet {
        ModeSet(bits & ((1 << Mode::ALL.len()) - 1))
    }

    pub fn bits(self) -> u32 {
        self.0
    }

    pub fn contains(self, m: Mode) -> bool {
        self.0 & m.bit() != 0
    }

    pub fn with(self, m: Mode, on: bool) -> ModeSet {
        if on {
            ModeSet(self.0 | m.bit())
        } else {
            ModeSet(self.0 & !m.bit())
        }
    }

    pub fn is_empty(self) -> bool {
        self.0 == 0
    }

    pub fn iter(self) -> impl Iterator<Item = Mode> {
        (0..Mode::ALL.len() as u32)
            .filter(move |i| self.0 & (1 << i) != 0)
            .filter_map(Mode::from_index)
    }

    pub fn union(self, other: ModeSet) -> ModeSet {
        ModeSet(self.0 | other.0)
    }
}

impl Serialize for ModeSet {
    /// As the list of mode names.
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(self.iter().map(Mode::name))
    }
}

impl<'de> Deserialize<'de> for ModeSet {
    /// From the list of mode names.
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<ModeSet, D::Error> {
        let modes = Vec::<Mode>::deserialize(d)?;
        Ok(modes
            .into_iter()
            .fold(ModeSet::EMPTY, |set, m| set.with(m, true)))
    }
}

/// How a process ended, as its parent saw it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(tag = "how", rename_all = "snake_case")]
pub enum ExitCause {
    /// Exit status 0.
    Success,
    /// A Rust panic (exit status 101).
    Panicked,
    /// Another exit status.
    Failed { status: i32 },
    /// A signal that a program sends to another (SIGKILL, SIGTERM, SIGINT, SIGHUP, ...).
    KilledFromOutside { signal: i32 },
    /// A signal of the process's own fault (SIGSEGV, SIGBUS, SIGILL, SIGFPE, SIGABRT).
    Crashed { signal: i32 },
}

impl ExitCause {
    /// From a wait status: an exit code, or the terminating signal.
    pub fn from_status(code: Option<i32>, signal: Option<i32>) -> ExitCause {
        match (code, signal) {
            (Some(0), _) => ExitCause::Success,
            (Some(101), _) => ExitCause::Panicked,
            (Some(status), _) => ExitCause::Failed { status },
            (None, Some(s))
                if [
                    libc::SIGSEGV,
                    libc::SIGBUS,
                    libc::SIGILL,
                    libc::SIGFPE,
                    libc::SIGABRT,
                ]
                .contains(&s) =>
            {
                ExitCause::Crashed { signal: s }
            }
            (None, Some(signal)) => ExitCause::KilledFromOutside { signal },
            (None, None) => ExitCause::Failed { status: -1 },
        }
    }

    pub fn is_success(self) -> bool {
        self == ExitCause::Success
    }
}

impl fmt::Display for ExitCause {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            ExitCause::Success => f.write_str("exited normally"),
            ExitCause::Panicked => f.write_str("panicked (exit status 101)"),
            ExitCause::Failed { status } => write!(f, "exited with status {status}"),
            ExitCause::KilledFromOutside { signal } => {
                write!(f, "was killed from outside by {}", signal_name(signal))
            }
            ExitCause::Crashed { signal } => write!(f, "crashed with {}", signal_name(signal)),
        }
    }
}

/// `SIGKILL (9)` and the like.
pub fn signal_name(signal: i32) -> String {
    let name = match signal {
        libc::SIGHUP => "SIGHUP",
        libc::SIGINT => "SIGINT",
        libc::SIGQUIT => "SIGQUIT",
        libc::SIGILL => "SIGILL",
        libc::SIGABRT => "SIGABRT",
        libc::SIGBUS => "SIGBUS",
        libc::SIGFPE => "SIGFPE",
        libc::SIGKILL => "SIGKILL",
        libc::SIGSEGV => "SIGSEGV",
        libc::SIGPIPE => "SIGPIPE",
        libc::SIGTERM => "SIGTERM",
        libc::SIGSTOP => "SIGSTOP",
        libc::SIGTSTP => "SIGTSTP",
        libc::SIGCONT => "SIGCONT",
        libc::SIGUSR1 => "SIGUSR1",
        libc::SIGUSR2 => "SIGUSR2",
        _ => "signal",
    };
    format!("{name} ({signal})")
}

/// How a fault nobody scheduled was noticed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(tag = "by", rename_all = "snake_case")]
pub enum Detection {
    /// The supervisor saw the agent process end.
    Exited { cause: ExitCause },
    /// The supervisor saw the agent process stopped by a signal (`kill -STOP`, Ctrl-Z).
    Stopped { signal: i32 },
    /// The agent did not answer within `degraded.step_timeout` (lockstep).
    Timeout { waited_ms: u32 },
    /// The agent did not join within `degraded.restart_timeout` of the plant's start.
    NeverJoined { waited_ms: u32 },
    /// The agent joined speaking another protocol version: it was refused.
    ProtocolMismatch { agent: u16, plant: u16 },
    /// A control message for another step than the one asked (`got`).
    WrongStep { got: u64 },
    /// A control message on this vehicle's stream that names another vehicle (`got`).
    WrongVehicle { got: u32 },
    /// A control input that is not finite, or beyond the scenario's actuator limit
    /// (`plant.max_u`, `plant.max_omega`); the control was not applied.
    InvalidControl {
        input: ControlInput,
        /// The value sent; recorded as null when it is not finite (JSON has no NaN).
        #[serde(with = "maybe_finite")]
        #[schemars(with = "Option<f64>")]
        value: f64,
    },
}

/// An `f64` that may be NaN or infinite, in JSON: null for those (read back as NaN).
mod maybe_finite {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        match v.is_finite() {
            true => s.serialize_f64(*v),
            false => s.serialize_none(),
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
    }
}

/// An input of a [`crate::Control`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ControlInput {
    /// `u`, the longitudinal input [m/s^2].
    U,
    /// `omega`, the angular velocity [rad/s].
    Omega,
    /// `omega_dot`, its rate over the period [rad/s^2].
    OmegaDot,
}

impl ControlInput {
    pub fn name(self) -> &'static str {
        match self {
            ControlInput::U => "u",
            ControlInput::Omega => "omega",
            ControlInput::OmegaDot => "omega_dot",
        }
    }
}

impl fmt::Display for Detection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Detection::Exited { cause } => write!(f, "its process {cause}"),
            Detection::Stopped { signal } => {
                write!(f, "its process was stopped by {}", signal_name(signal))
            }
            Detection::Timeout { waited_ms } => {
                write!(
                    f,
                    "it did not answer within {waited_ms} ms (degraded.step_timeout)"
                )
            }
            Detection::NeverJoined { waited_ms } => {
                write!(
                    f,
                    "its agent did not join within {waited_ms} ms (degraded.restart_timeout)"
                )
            }
            Detection::ProtocolMismatch { agent, plant } => write!(
                f,
                "its agent joined speaking agent protocol version {agent}, but this platoon speaks version {plant}: refused"
            ),
            Detection::WrongStep { got } => {
                write!(f, "it sent a control for step {got}, not for this step")
            }
            Detection::WrongVehicle { got } => {
                write!(f, "it sent a control that names vehicle {got}")
            }
            Detection::InvalidControl { input, value } => write!(
                f,
                "it sent {} = {value}, not finite or beyond the actuator limit",
                input.name()
            ),
        }
    }
}

/// What an event says; recorded as `"kind"` and `"detail"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(tag = "kind", content = "detail", rename_all = "snake_case")]
pub enum EventDetail {
    /// A process of the run started.
    ProcessStart {
        process: String,
        pid: u32,
        /// The program and its arguments, for an agent program of the user's own
        /// (`[[agents]]`, `--agent`); absent for the built-in processes.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        command: Option<Vec<String>>,
    },
    /// A process of the run ended; `scheduled` when a fault of the schedule ended it.
    ProcessExit {
        process: String,
        pid: u32,
        cause: ExitCause,
        scheduled: bool,
    },
    /// An agent's announcement before step 0 (its odometry and errors (3) with alpha = 0).
    Announce {
        v: f64,
        omega: f64,
        e_x: f64,
        e_y: f64,
        e_theta: f64,
    },
    /// A scheduled fault took effect (`fault` indexes the scenario's `faults`).
    FaultApplied {
        fault: FaultKind,
        index: usize,
        /// The process action the supervisor carried out, if any.
        action: Option<ProcessAction>,
    },
    /// The window of a scheduled fault ended.
    FaultEnded {
        fault: FaultKind,
        index: usize,
        action: Option<ProcessAction>,
    },
    /// A fault nobody scheduled was detected; the vehicle is treated as silent.
    FaultDetected { detection: Detection },
    /// A vehicle declared silent answers again.
    Recovered { silent_steps: u64 },
    /// A scheduled restart did not come up; the vehicle stays silent.
    RestartFailed { waited_ms: u32 },
    /// The agent found a gap in its sensor steps (it was stopped or starved) and
    /// re-initialised its observer and filters from its sensor.
    Reinitialised { skipped_steps: u64 },
    /// The vehicle entered a degraded mode.
    ModeEntered { mode: Mode },
    /// The vehicle left a degraded mode after `duration_s`.
    ModeLeft { mode: Mode, duration_s: f64 },
    /// The bumper-to-bumper gap to the predecessor fell below zero.
    Collision { gap_m: f64 },
    /// The gap is positive again.
    CollisionEnded { min_gap_m: f64, duration_s: f64 },
    /// Real time: the vehicle's control missed its deadline; the last one is held.
    DeadlineMiss {},
    /// The plant's wall-clock time from sending a step's sensor samples to having every
    /// control it waited for (or its deadline), over the run [us].
    StepLatency {
        steps: u64,
        p50_us: f64,
        p99_us: f64,
        max_us: f64,
    },
    /// A remote vehicle's Zenoh link over the life of one bridge (docs/remote.md, "A vehicle on
    /// another host"): the wall-clock time from the bridge putting a step's sensor sample on
    /// the link to the remote agent's control of that step arriving back at the bridge (two
    /// link hops plus the agent's own step), per step the agent answered [us]. A link that
    /// comes back is a new bridge and a new event.
    LinkLatency {
        samples: u64,
        p50_us: f64,
        p99_us: f64,
        max_us: f64,
    },
    /// A state became non-finite or an error exceeded the divergence limit: the run stops.
    Diverged {},
    /// The run stopped before its last step (a signal).
    Stopped { signal: i32 },
}

impl EventDetail {
    /// The recorded `kind`.
    pub fn kind(&self) -> &'static str {
        match self {
            EventDetail::ProcessStart { .. } => "process_start",
            EventDetail::ProcessExit { .. } => "process_exit",
            EventDetail::Announce { .. } => "announce",
            EventDetail::FaultApplied { .. } => "fault_applied",
            EventDetail::FaultEnded { .. } => "fault_ended",
            EventDetail::FaultDetected { .. } => "fault_detected",
            EventDetail::Recovered { .. } => "recovered",
            EventDetail::RestartFailed { .. } => "restart_failed",
            EventDetail::Reinitialised { .. } => "reinitialised",
            EventDetail::ModeEntered { .. } => "mode_entered",
            EventDetail::ModeLeft { .. } => "mode_left",
            EventDetail::Collision { .. } => "collision",
            EventDetail::CollisionEnded { .. } => "collision_ended",
            EventDetail::DeadlineMiss {} => "deadline_miss",
            EventDetail::LinkLatency { .. } => "link_latency",
            EventDetail::StepLatency { .. } => "step_latency",
            EventDetail::Diverged {} => "diverged",
            EventDetail::Stopped { .. } => "stopped",
        }
    }
}

/// Something that happened at a step, to a vehicle or to the run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[schemars(deny_unknown_fields)]
pub struct Event {
    pub step: u64,
    /// Simulation time [s].
    pub t: f64,
    /// The vehicle concerned (recorded as -1 for none).
    #[serde(
        serialize_with = "vehicle_or_minus_one",
        deserialize_with = "vehicle_from_minus_one"
    )]
    #[schemars(with = "i64", range(min = -1))]
    pub vehicle: Option<u32>,
    #[serde(flatten)]
    pub detail: EventDetail,
}

fn vehicle_or_minus_one<S: Serializer>(v: &Option<u32>, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_i64(v.map_or(-1, i64::from))
}

fn vehicle_from_minus_one<'de, D: Deserializer<'de>>(d: D) -> Result<Option<u32>, D::Error> {
    let v = i64::deserialize(d)?;
    if v == -1 {
        return Ok(None);
    }
    u32::try_from(v)
        .map(Some)
        .map_err(|_| serde::de::Error::custom(format!("expected a vehicle id or -1, got {v}")))
}

impl Event {
    pub fn new(step: u64, t: f64, vehicle: Option<u32>, detail: EventDetail) -> Event {
        Event {
            step,
            t,
            vehicle,
            detail,
        }
    }

    /// The fixed-size form, for the kinds the plant sends; `None` for the others (they are
    /// made by the supervisor or derived by the recorder).
    pub fn to_wire(&self) -> Option<EventWire> {
        let mut w = EventWire {
            step: self.step,
            t: self.t,
            vehicle: self.vehicle.unwrap_or(NO_VEHICLE),
            ..EventWire::default()
        };
        match self.detail {
            EventDetail::FaultApplied {
                fault,
                index,
                action,
            }
            | EventDetail::FaultEnded {
                fault,
                index,
                action,
            } => {
                w.kind = if matches!(self.detail, EventDetail::FaultApplied { .. }) {
                    WireKind::FaultApplied
                } else {
                    WireKind::FaultEnded
                } as u16;
                w.code = fault_code(fault);
                w.action = action.map_or(NO_ACTION, ProcessAction::code);
                w.index = index as u32;
            }
            EventDetail::FaultDetected { detection } => {
                w.kind = WireKind::FaultDetected as u16;
                match detection {
                    Detection::Exited { cause } => {
                        w.code = 0;
                        let (how, value) = cause_code(cause);
                        w.action = how;
                        w.index = value as u32;
                    }
                    Detection::Stopped { signal } => {
                        w.code = 1;
                        w.index = signal as u32;
                    }
                    Detection::Timeout { waited_ms } => {
                        w.code = 2;
                        w.index = waited_ms;
                    }
                    Detection::NeverJoined { waited_ms } => {
                        w.code = 3;
                        w.index = waited_ms;
                    }
                    Detection::ProtocolMismatch { agent, plant } => {
                        w.code = 4;
                        w.index = u32::from(agent);
                        w.value = f64::from(plant);
                    }
                    Detection::WrongStep { got } => {
                        w.code = 5;
                        w.value = got as f64;
                        w.extra[0] = f64::from_bits(got);
                    }
                    Detection::WrongVehicle { got } => {
                        w.code = 6;
                        w.index = got;
                    }
                    Detection::InvalidControl { input, value } => {
                        w.code = 7;
                        w.action = input as u8;
                        w.value = value;
                    }
                }
            }
            EventDetail::Recovered { silent_steps } => {
                w.kind = WireKind::Recovered as u16;
                w.value = silent_steps as f64;
            }
            EventDetail::RestartFailed { waited_ms } => {
                w.kind = WireKind::RestartFailed as u16;
                w.index = waited_ms;
            }
            EventDetail::DeadlineMiss {} => w.kind = WireKind::DeadlineMiss as u16,
            EventDetail::StepLatency {
                steps,
                p50_us,
                p99_us,
                max_us,
            } => {
                w.kind = WireKind::StepLatency as u16;
                w.value = steps as f64;
                w.extra = [p50_us, p99_us, max_us];
            }
            _ => return None,
        }
        Some(w)
    }

    /// The event a wire record stands for.
    pub fn from_wire(w: &EventWire) -> Option<Event> {
        let vehicle = (w.vehicle != NO_VEHICLE).then_some(w.vehicle);
        let action = ProcessAction::from_code(w.action);
        let detail = match w.kind {
            k if k == WireKind::FaultApplied as u16 => EventDetail::FaultApplied {
                fault: fault_from_code(w.code)?,
                index: w.index as usize,
                action,
            },
            k if k == WireKind::FaultEnded as u16 => EventDetail::FaultEnded {
                fault: fault_from_code(w.code)?,
                index: w.index as usize,
                action,
            },
            k if k == WireKind::FaultDetected as u16 => EventDetail::FaultDetected {
                detection: match w.code {
                    0 => Detection::Exited {
                        cause: cause_from_code(w.action, w.index as i32),
                    },
                    1 => Detection::Stopped {
                        signal: w.index as i32,
                    },
                    2 => Detection::Timeout { waited_ms: w.index },
                    3 => Detection::NeverJoined { waited_ms: w.index },
                    4 => Detection::ProtocolMismatch {
                        agent: w.index as u16,
                        plant: w.value as u16,
                    },
                    5 => Detection::WrongStep {
                        got: w.extra[0].to_bits(),
                    },
                    6 => Detection::WrongVehicle { got: w.index },
                    7 => Detection::InvalidControl {
                        input: match w.action {
                            0 => ControlInput::U,
                            1 => ControlInput::Omega,
                            _ => ControlInput::OmegaDot,
                        },
                        value: w.value,
                    },
                    _ => return None,
                },
            },
            k if k == WireKind::Recovered as u16 => EventDetail::Recovered {
                silent_steps: w.value as u64,
            },
            k if k == WireKind::RestartFailed as u16 => {
                EventDetail::RestartFailed { waited_ms: w.index }
            }
            k if k == WireKind::DeadlineMiss as u16 => EventDetail::DeadlineMiss {},
            k if k == WireKind::StepLatency as u16 => EventDetail::StepLatency {
                steps: w.value as u64,
                p50_us: w.extra[0],
                p99_us: w.extra[1],
                max_us: w.extra[2],
            },
            _ => return None,
        };
        Some(Event::new(w.step, w.t, vehicle, detail))
    }
}

const NO_VEHICLE: u32 = u32::MAX;
const NO_ACTION: u8 = u8::MAX;

#[repr(u16)]
enum WireKind {
    FaultApplied = 1,
    FaultEnded = 2,
    FaultDetected = 3,
    Recovered = 4,
    RestartFailed = 5,
    DeadlineMiss = 6,
    StepLatency = 7,
}

fn fault_code(k: FaultKind) -> u16 {
    FaultKind::ALL.iter().position(|x| *x == k).unwrap_or(0) as u16
}

fn fault_from_code(c: u16) -> Option<FaultKind> {
    FaultKind::ALL.get(c as usize).copied()
}

fn cause_code(c: ExitCause) -> (u8, i32) {
    match c {
        ExitCause::Success => (0, 0),
        ExitCause::Panicked => (1, 101),
        ExitCause::Failed { status } => (2, status),
        ExitCause::KilledFromOutside { signal } => (3, signal),
        ExitCause::Crashed { signal } => (4, signal),
    }
}

fn cause_from_code(how: u8, value: i32) -> ExitCause {
    match how {
        0 => ExitCause::Success,
        1 => ExitCause::Panicked,
        3 => ExitCause::KilledFromOutside { signal: value },
        4 => ExitCause::Crashed { signal: value },
        _ => ExitCause::Failed { status: value },
    }
}

/// An [`Event`] of the plant as a fixed-size shared-memory record (`platoon/events`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(
    feature = "ipc",
    derive(ZeroCopySend),
    type_name("platoon.EventWire.v1")
)]
pub struct EventWire {
    /// Counts the plant's events from 1.
    pub seq: u64,
    pub step: u64,
    pub t: f64,
    pub vehicle: u32,
    pub kind: u16,
    pub code: u16,
    pub action: u8,
    pub _reserved: [u8; 3],
    pub index: u32,
    pub value: f64,
    pub extra: [f64; 3],
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_plant_event_survives_the_wire_and_others_are_refused() {
        let events = [
            EventDetail::FaultApplied {
                fault: FaultKind::Stall,
                index: 2,
                action: Some(ProcessAction::Stop),
            },
            EventDetail::FaultEnded {
                fault: FaultKind::V2v,
                index: 0,
                action: None,
            },
            EventDetail::FaultDetected {
                detection: Detection::Exited {
                    cause: ExitCause::KilledFromOutside { signal: 9 },
                },
            },
            EventDetail::FaultDetected {
                detection: Detection::Exited {
                    cause: ExitCause::Panicked,
                },
            },
            EventDetail::FaultDetected {
                detection: Detection::Stopped { signal: 19 },
            },
            EventDetail::FaultDetected {
                detection: Detection::Timeout { waited_ms: 500 },
            },
            EventDetail::FaultDetected {
                detection: Detection::NeverJoined { waited_ms: 10_000 },
            },
            EventDetail::FaultDetected {
                detection: Detection::ProtocolMismatch { agent: 7, plant: 1 },
            },
            EventDetail::FaultDetected {
                detection: Detection::WrongStep { got: u64::MAX - 3 },
            },
            EventDetail::FaultDetected {
                detection: Detection::WrongVehicle { got: 9 },
            },
            EventDetail::FaultDetected {
                detection: Detection::InvalidControl {
                    input: ControlInput::Omega,
                    value: f64::INFINITY,
                },
            },
            EventDetail::FaultDetected {
                detection: Detection::InvalidControl {
                    input: ControlInput::OmegaDot,
                    value: -3e9,
                },
            },
            EventDetail::Recovered { silent_steps: 1234 },
            EventDetail::RestartFailed { waited_ms: 10_000 },
            EventDetail::DeadlineMiss {},
            EventDetail::StepLatency {
                steps: 20_000,
                p50_us: 41.5,
                p99_us: 210.0,
                max_us: 1900.0,
            },
        ];
        for (i, d) in events.into_iter().enumerate() {
            let e = Event::new(i as u64 * 7, i as f64 * 0.007, Some(i as u32), d);
            let w = e.to_wire().expect("a plant event");
            assert_eq!(Event::from_wire(&w), Some(e));
        }
        let e = Event::new(0, 0.0, None, EventDetail::DeadlineMiss {});
        assert_eq!(
            Event::from_wire(&e.to_wire().unwrap()).unwrap().vehicle,
            None
        );
        let derived = Event::new(
            1,
            0.001,
            Some(1),
            EventDetail::ModeEntered { mode: Mode::Hold },
        );
        assert!(derived.to_wire().is_none());
    }

    #[test]
    fn mode_sets_hold_each_mode_once_and_serialize_as_names() {
        let mut s = ModeSet::EMPTY;
        for m in Mode::ALL {
            assert!(!s.contains(m));
            s = s.with(m, true);
            assert!(s.contains(m));
        }
        assert_eq!(s.iter().collect::<Vec<_>>(), Mode::ALL);
        let s = ModeSet::EMPTY
            .with(Mode::Decoupled, true)
            .with(Mode::Hold, true)
            .with(Mode::Hold, false);
        assert_eq!(serde_json::to_string(&s).unwrap(), "[\"decoupled\"]");
        assert_eq!(ModeSet::from_bits(s.bits()), s);
        assert_eq!(ModeSet::from_bits(u32::MAX).iter().count(), Mode::ALL.len());
    }

    #[test]
    fn exit_causes_tell_a_panic_a_crash_and_a_signal_from_outside_apart() {
        assert_eq!(ExitCause::from_status(Some(0), None), ExitCause::Success);
        assert_eq!(ExitCause::from_status(Some(101), None), ExitCause::Panicked);
        assert_eq!(
            ExitCause::from_status(None, Some(libc::SIGSEGV)),
            ExitCause::Crashed { signal: 11 }
        );
        let killed = ExitCause::from_status(None, Some(libc::SIGKILL));
        assert_eq!(killed, ExitCause::KilledFromOutside { signal: 9 });
        assert_eq!(killed.to_string(), "was killed from outside by SIGKILL (9)");
        assert_eq!(
            ExitCause::from_status(Some(3), None).to_string(),
            "exited with status 3"
        );
    }

    #[test]
    fn events_and_mode_sets_read_back_as_they_were_written() {
        let events = [
            Event::new(0, 0.0, None, EventDetail::Stopped { signal: 2 }),
            Event::new(
                8000,
                8.000000000000002,
                Some(3),
                EventDetail::ModeLeft {
                    mode: Mode::PredecessorFromSensor,
                    duration_s: 0.1 + 0.2,
                },
            ),
            Event::new(
                12,
                0.012,
                Some(1),
                EventDetail::FaultDetected {
                    detection: Detection::Exited {
                        cause: ExitCause::KilledFromOutside { signal: 9 },
                    },
                },
            ),
            Event::new(
                5,
                0.005,
                Some(2),
                EventDetail::FaultApplied {
                    fault: FaultKind::Stall,
                    index: 1,
                    action: Some(ProcessAction::Stop),
                },
            ),
            Event::new(
                20000,
                20.0,
                None,
                EventDetail::ProcessExit {
                    process: "plant".into(),
                    pid: 42,
                    cause: ExitCause::Success,
                    scheduled: false,
                },
            ),
            Event::new(7, 0.007, Some(4), EventDetail::DeadlineMiss {}),
        ];
        for e in events {
            let text = serde_json::to_string(&e).unwrap();
            let back: Event = serde_json::from_str(&text).unwrap();
            assert_eq!(back, e, "{text}");
        }
        let bad = r#"{"step":1,"t":0.0,"vehicle":-2,"kind":"deadline_miss","detail":{}}"#;
        assert!(serde_json::from_str::<Event>(bad).is_err());
        let s = ModeSet::EMPTY
            .with(Mode::Brake, true)
            .with(Mode::LowSpeed, true);
        let back: ModeSet = serde_json::from_str(&serde_json::to_string(&s).unwrap()).unwrap();
        assert_eq!(back, s);
    }

    #[test]
    fn events_serialize_with_a_structured_detail_object() {
        let e = Event::new(
            9000,
            9.0,
            None,
            EventDetail::FaultApplied {
                fault: FaultKind::Stall,
                index: 0,
                action: Some(ProcessAction::Stop),
            },
        );
        let v = serde_json::to_value(&e).unwrap();
        assert_eq!(v["vehicle"], -1);
        assert_eq!(v["kind"], "fault_applied");
        assert_eq!(v["detail"]["fault"], "stall");
        assert_eq!(v["detail"]["action"], "stop");
        let v = serde_json::to_value(Event::new(1, 0.0, Some(3), EventDetail::DeadlineMiss {}))
            .unwrap();
        assert!(v["detail"].as_object().unwrap().is_empty());
        assert_eq!(v["kind"], EventDetail::DeadlineMiss {}.kind());
    }
}
