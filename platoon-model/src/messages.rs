//! Messages that cross a process boundary, each tagged with its step. Plain `#[repr(C)]` data
//! so they can be sent by loan over shared memory; `crate::topics` says which stream carries
//! which.

use crate::events::ModeSet;
use crate::geometry::RelativePose;
#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// Where a message stands in the run's protocol (the `phase` byte of the messages).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Phase {
    /// A control step.
    Control = 0,
    /// Before step 0: every agent announces itself (beacon only), so that step 0 has neighbour
    /// data.
    Announce = 1,
    /// The run is over: the agent exits.
    Stop = 2,
    /// An agent's ports exist (at start and after a restart): the plant may send to it.
    Join = 3,
    /// The plant's last record: no step follows.
    End = 4,
}

impl Phase {
    pub fn code(self) -> u8 {
        self as u8
    }

    pub fn from_code(c: u8) -> Option<Phase> {
        [
            Phase::Control,
            Phase::Announce,
            Phase::Stop,
            Phase::Join,
            Phase::End,
        ]
        .into_iter()
        .find(|p| p.code() == c)
    }
}

/// What vehicle `vehicle`'s onboard sensors measure at step `step`: the predecessor's pose in
/// its own body frame, and its own odometry (speed and angular velocity, with noise).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(
    feature = "ipc",
    derive(ZeroCopySend),
    type_name("platoon.SensorSample.v1")
)]
pub struct SensorSample {
    pub step: u64,
    pub vehicle: u32,
    /// 1 when `predecessor` holds a measurement (every follower), 0 for the leader or a dropout.
    pub has_predecessor: u8,
    /// [`Phase`] code.
    pub phase: u8,
    #[serde(skip)]
    pub _reserved: [u8; 2],
    pub predecessor: RelativePose,
    /// Odometry speed [m/s].
    pub v: f64,
    /// Odometry angular velocity [rad/s] (the applied angular-velocity input, with noise).
    pub omega: f64,
}

impl SensorSample {
    pub fn phase(&self) -> Option<Phase> {
        Phase::from_code(self.phase)
    }
}

/// What a vehicle broadcasts to its neighbours over V2V after computing step `step`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend), type_name("platoon.Beacon.v1"))]
pub struct Beacon {
    pub step: u64,
    pub vehicle: u32,
    /// 1 for the announcement sent before step 0 (it stands for step -1).
    #[serde(skip)]
    pub announce: u8,
    /// 1 when the sender runs the coupled law of (8) with the paper's error definition (3)
    /// (the built-in proposed method and C1, or an agent that says so): only then does a
    /// proposed predecessor couple its errors into (8); 0, what an agent that predates the
    /// field sends, is "not declared" and the predecessor acts as the tail towards it.
    #[serde(default)]
    pub coupled_law: u8,
    #[serde(skip)]
    pub _reserved: [u8; 2],
    /// Own odometry speed [m/s].
    pub v: f64,
    /// Own angular velocity [rad/s]: the commanded one, with the odometry's noise.
    pub omega: f64,
    /// Own relative posture errors (3), for the predecessor's coupling (8).
    pub e_x: f64,
    pub e_y: f64,
    pub e_theta: f64,
}

impl Beacon {
    /// The sender declares it runs the coupled law of (8) with the error definition (3)
    /// (`coupled_law`).
    pub fn declares_coupled_law(&self) -> bool {
        self.coupled_law != 0
    }

    /// The step after which it was sent: -1 for the announcement.
    pub fn sent_after(&self) -> i64 {
        if self.announce != 0 {
            -1
        } else {
            self.step as i64
        }
    }
}

/// A vehicle's control for the interval `[t_step, t_step+1)`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend), type_name("platoon.Control.v1"))]
pub struct Control {
    pub step: u64,
    pub vehicle: u32,
    #[serde(skip)]
    pub _reserved: u32,
    /// Longitudinal input u_i of (1) [m/s^2].
    pub u: f64,
    /// Angular-velocity input omega_i of (1) at the start of the interval [rad/s].
    pub omega: f64,
    /// Rate of omega over the interval [rad/s^2] (0 for followers: zero-order hold; the leader
    /// uses it to drive its piecewise-linear omega_0 exactly).
    pub omega_dot: f64,
}

/// The version of the agent protocol (`docs/AGENT-PROTOCOL.md`) this build speaks. An agent
/// says which version it speaks in its join ([`ControlMsg::protocol`]); the plant refuses a
/// join of another version. Raise it with any change of a service, a payload's layout or
/// meaning, or the order of a step; the payloads' iceoryx2 type names (`platoon.Beacon.v1`)
/// carry their own layout version.
pub const PROTOCOL_VERSION: u16 = 1;

/// What an agent sends the plant: its control for a step, or (by `phase`) that it joined or
/// announced itself.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(
    feature = "ipc",
    derive(ZeroCopySend),
    type_name("platoon.ControlMsg.v1")
)]
pub struct ControlMsg {
    /// [`Phase`] code: `Control`, `Announce` or `Join`.
    pub phase: u8,
    pub _reserved: u8,
    /// The protocol version the agent speaks ([`PROTOCOL_VERSION`]); read in the `Join`.
    pub protocol: u16,
    pub _reserved2: [u8; 4],
    pub control: Control,
}

fn serialize_modes<S: Serializer>(bits: &u32, s: S) -> Result<S::Ok, S::Error> {
    ModeSet::from_bits(*bits).serialize(s)
}

fn deserialize_modes<'de, D: Deserializer<'de>>(d: D) -> Result<u32, D::Error> {
    ModeSet::deserialize(d).map(ModeSet::bits)
}

/// Observer, controller and link internals of a follower at one step (x, y, theta channels).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(
    feature = "ipc",
    derive(ZeroCopySend),
    type_name("platoon.ObserverTelemetry.v1")
)]
pub struct ObserverTelemetry {
    pub step: u64,
    pub vehicle: u32,
    /// 1 when the rear vehicle's errors were coupled in (q > 0), 0 when acting as the tail.
    pub coupled: u32,
    /// Coupled errors e-bar of (8), (9).
    pub e_bar: [f64; 3],
    /// Known terms Gamma of (13).
    pub gamma: [f64; 3],
    /// Disturbance estimates Delta-hat of (20).
    pub delta_hat: [f64; 3],
    /// Adaptive gains gamma-hat of (17).
    pub gamma_hat: [f64; 3],
    /// Integral sliding surfaces s of (16).
    pub s: [f64; 3],
    /// Sliding surfaces s-bar of (18).
    pub s_bar: [f64; 3],
    /// Pseudo longitudinal velocity and heading of (24).
    pub v_pse: f64,
    pub theta_pse: f64,
    /// Filtered predecessor curvature, alpha and alpha-dot used in (2), (3), (7).
    pub kappa: f64,
    pub alpha: f64,
    pub alpha_dot: f64,
    /// The q of (8) in effect (0 when decoupled, ramping while re-coupling).
    pub q_coupling: f64,
    /// Age [control periods] of the predecessor's beacon in use (1 = the previous step's, the
    /// nominal V2V latency); -1 when none has arrived within the link window.
    pub pred_beacon_age: i32,
    /// The same for the rear neighbour's beacon.
    pub rear_beacon_age: i32,
    /// The agent's degraded modes ([`ModeSet`] bits), recorded as a list of names.
    #[serde(
        serialize_with = "serialize_modes",
        deserialize_with = "deserialize_modes"
    )]
    pub modes: u32,
    /// Steps the agent skipped before this one (it was stopped or starved) and re-initialised
    /// after; 0 normally.
    pub skipped_steps: u32,
}

/// True state of one vehicle at a step (`/plant/truth`).
#[derive(schemars::JsonSchema)]
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(
    feature = "ipc",
    derive(ZeroCopySend),
    type_name("platoon.VehicleTruth.v1")
)]
#[schemars(deny_unknown_fields)]
pub struct VehicleTruth {
    pub id: u32,
    pub x: f64,
    pub y: f64,
    pub theta: f64,
    pub v: f64,
    /// True yaw rate theta-dot, disturbance included [rad/s].
    pub omega: f64,
}

/// True relative posture errors (2)-(3) of follower `id` (`/plant/truth`).
#[derive(schemars::JsonSchema)]
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(
    feature = "ipc",
    derive(ZeroCopySend),
    type_name("platoon.ErrorTruth.v1")
)]
#[schemars(deny_unknown_fields)]
pub struct ErrorTruth {
    pub id: u32,
    pub e_x: f64,
    pub e_y: f64,
    pub e_theta: f64,
}

/// The true kinematic disturbances of follower `id` at one step, from the true states and the
/// injected disturbances of (1) (`crate::lumped`): what the lumped disturbance Delta of
/// (10)-(12) is made of, but for the controller's own terms (lambda, q and theta_pse of (8),
/// (9)).
#[derive(schemars::JsonSchema)]
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(
    feature = "ipc",
    derive(ZeroCopySend),
    type_name("platoon.TrueDisturbance.v1")
)]
#[schemars(deny_unknown_fields)]
pub struct TrueDisturbance {
    pub id: u32,
    /// 1 when the plant filled it in (0: unknown, e.g. a row replayed from a recording without
    /// `/plant/disturbance`); not recorded.
    #[serde(skip)]
    pub known: u32,
    /// delta_x, delta_y, delta_theta of (7) [m/s, m/s, rad/s].
    pub delta: [f64; 3],
    /// The true error rates e-dot_x, e-dot_y, e-dot_theta of (4)-(6) [m/s, m/s, rad/s].
    pub e_dot: [f64; 3],
}

/// The true kinematic disturbances of the followers at one step (`/plant/disturbance`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[schemars(deny_unknown_fields)]
pub struct DisturbanceTruth {
    pub step: u64,
    pub t: f64,
    /// Followers 1..=n.
    pub followers: Vec<TrueDisturbance>,
}

/// Ground truth at one step: the `/plant/truth` contract.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[schemars(deny_unknown_fields)]
pub struct TruthSample {
    pub step: u64,
    pub t: f64,
    pub vehicles: Vec<VehicleTruth>,
    pub errors: Vec<ErrorTruth>,
}

/// Everything a vehicle agent publishes for the recording at one step: its control (as sent
/// to the plant), its beacon (as sent over V2V) and its internals.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(
    feature = "ipc",
    derive(ZeroCopySend),
    type_name("platoon.AgentRecord.v1")
)]
pub struct AgentRecord {
    /// Counts this process's records from 1 (a restarted agent starts again at 1).
    pub seq: u64,
    pub step: u64,
    pub vehicle: u32,
    /// [`Phase`] code: `Announce` carries only the beacon.
    pub phase: u8,
    /// 1 when `telemetry` is filled (followers).
    pub has_telemetry: u8,
    pub _reserved: [u8; 2],
    pub control: Control,
    pub beacon: Beacon,
    pub telemetry: ObserverTelemetry,
}

/// What the plant did for one vehicle at one step: the truth, the sensor sample it measured,
/// whether it reached the agent, the control it applied and the plant-side modes. One slice of
/// n + 1 rows per step goes to the recorder (`platoon/plant`); row 0 is the leader and carries
/// zero errors.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(
    feature = "ipc",
    derive(ZeroCopySend),
    type_name("platoon.PlantRow.v2")
)]
pub struct PlantRow {
    pub step: u64,
    pub t: f64,
    /// [`Phase`] code: `Control` for a step, `End` for the record after the last step.
    pub phase: u8,
    /// 1 when `sensor` was sent to the vehicle's agent.
    pub delivered: u8,
    /// 1 when the agent's control for this step arrived in time.
    pub received: u8,
    /// [`EndReason`] code of the `End` record (0 in step records).
    pub end_reason: u8,
    /// Plant-side [`ModeSet`] bits of the vehicle.
    pub modes: u32,
    pub vehicle: VehicleTruth,
    pub error: ErrorTruth,
    pub sensor: SensorSample,
    /// The control applied over `[t_step, t_step+1)`.
    pub applied: Control,
    /// The follower's true kinematic disturbances at `t` (the leader's row: zeros).
    pub disturbance: TrueDisturbance,
}

impl TruthSample {
    /// Fills `self` from the rows of one step.
    pub fn from_rows(&mut self, rows: &[PlantRow]) {
        self.vehicles.clear();
        self.errors.clear();
        if let Some(r) = rows.first() {
            self.step = r.step;
            self.t = r.t;
        }
        for r in rows {
            self.vehicles.push(r.vehicle);
            if r.vehicle.id > 0 {
                self.errors.push(r.error);
            }
        }
    }

    /// The truth part of the row of vehicle index `i` (the leader's errors are zero).
    pub fn row(&self, i: usize) -> (VehicleTruth, ErrorTruth) {
        let error = if i == 0 {
            ErrorTruth::default()
        } else {
            self.errors[i - 1]
        };
        (self.vehicles[i], error)
    }
}

/// Why the plant's records end (the `End` record's `end_reason`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum EndReason {
    /// Every step ran.
    Completed = 0,
    /// The truth of the `End` record's step diverged; that step is not part of the run.
    Diverged = 1,
    /// The supervisor asked the run to end (a signal).
    Stopped = 2,
}

impl EndReason {
    pub fn from_code(c: u8) -> Option<EndReason> {
        [
            EndReason::Completed,
            EndReason::Diverged,
            EndReason::Stopped,
        ]
        .into_iter()
        .find(|r| *r as u8 == c)
    }
}

/// The plant asks the supervisor to act on an agent process (`platoon/requests`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(
    feature = "ipc",
    derive(ZeroCopySend),
    type_name("platoon.ProcessRequest.v1")
)]
pub struct ProcessRequest {
    pub step: u64,
    pub vehicle: u32,
    /// [`crate::ProcessAction`] code (`kind` [`RequestKind::Action`]); for
    /// [`RequestKind::Joined`], 1 when the agent publishes its records.
    pub action: u8,
    /// [`RequestKind`] code.
    pub kind: u8,
    pub _reserved: [u8; 2],
}

/// What a [`ProcessRequest`] of the plant is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum RequestKind {
    /// Carry out `action` on `vehicle`'s agent.
    Action = 0,
    /// `vehicle`'s agent has joined (before the first step); `action` 1: it publishes records.
    Joined = 1,
    /// Every agent that joined before the first step has been told ([`RequestKind::Joined`]).
    RosterComplete = 2,
    /// The steps are over: the plant is telling the agents to stop, and their exits are the
    /// end of the run.
    Stopping = 3,
}

impl RequestKind {
    pub fn from_code(c: u8) -> Option<RequestKind> {
        [
            RequestKind::Action,
            RequestKind::Joined,
            RequestKind::RosterComplete,
            RequestKind::Stopping,
        ]
        .into_iter()
        .find(|k| *k as u8 == c)
    }
}

/// What the supervisor tells the plant about the agent processes (`platoon/notices`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(
    feature = "ipc",
    derive(ZeroCopySend),
    type_name("platoon.SupervisorNotice.v1")
)]
pub struct SupervisorNotice {
    pub vehicle: u32,
    /// [`NoticeKind`] code.
    pub kind: u8,
    pub _reserved: [u8; 3],
    /// Exit status (`Exited`, -1 for a signal) or the signal number.
    pub status: i32,
    pub signal: i32,
}

/// What a [`SupervisorNotice`] says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum NoticeKind {
    /// An agent process ended and no fault of the schedule ended it.
    Exited = 1,
    /// An agent process was stopped by a signal nobody scheduled.
    Stopped = 2,
    /// A stopped agent process continues.
    Continued = 3,
    /// The run is to end after the current step (a signal reached the supervisor).
    EndRun = 4,
    /// The recorder is connected to the plant's rows and events and to every agent's records:
    /// the plant may send its first sample.
    RecorderReady = 5,
}

impl NoticeKind {
    pub fn from_code(c: u8) -> Option<NoticeKind> {
        [
            NoticeKind::Exited,
            NoticeKind::Stopped,
            NoticeKind::Continued,
            NoticeKind::EndRun,
            NoticeKind::RecorderReady,
        ]
        .into_iter()
        .find(|k| *k as u8 == c)
    }
}
