//! Messages that cross a process boundary, one per vehicle per step, each tagged with its
//! step. Plain `#[repr(C)]` data so they can be sent by loan over shared memory.

use crate::geometry::RelativePose;
use iceoryx2::prelude::ZeroCopySend;
use serde::Serialize;

/// What a sensor sample asks of an agent.
pub mod phase {
    /// Compute this step's control and beacon.
    pub const CONTROL: u8 = 0;
    /// Before step 0: announce yourself (beacon only), so that step 0 has neighbour data.
    pub const ANNOUNCE: u8 = 1;
    /// The run is over: exit.
    pub const STOP: u8 = 2;
}

/// What vehicle `vehicle`'s onboard sensors measure at step `step`: the predecessor's pose in
/// its own body frame, and its own odometry (speed and angular velocity, with noise).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, ZeroCopySend)]
pub struct SensorSample {
    pub step: u64,
    pub vehicle: u32,
    /// 1 when `predecessor` holds a measurement (every follower), 0 for the leader or a dropout.
    pub has_predecessor: u8,
    /// One of [`phase`].
    pub phase: u8,
    #[serde(skip)]
    pub _reserved: [u8; 2],
    pub predecessor: RelativePose,
    /// Odometry speed [m/s].
    pub v: f64,
    /// Odometry angular velocity [rad/s] (the applied angular-velocity input).
    pub omega: f64,
}

/// What a vehicle broadcasts to its neighbours over V2V after computing step `step`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, ZeroCopySend)]
pub struct Beacon {
    pub step: u64,
    pub vehicle: u32,
    #[serde(skip)]
    pub _reserved: u32,
    /// Own odometry speed [m/s].
    pub v: f64,
    /// Own commanded angular velocity [rad/s].
    pub omega: f64,
    /// Own relative posture errors (3), for the predecessor's coupling (8).
    pub e_x: f64,
    pub e_y: f64,
    pub e_theta: f64,
}

/// A vehicle's control for the interval `[t_step, t_step+1)`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, ZeroCopySend)]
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

/// Observer and controller internals of a follower at one step (x, y, theta channels).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, ZeroCopySend)]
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
}

/// True state of one vehicle at a step (`/plant/truth`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, ZeroCopySend)]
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
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, ZeroCopySend)]
pub struct ErrorTruth {
    pub id: u32,
    pub e_x: f64,
    pub e_y: f64,
    pub e_theta: f64,
}

/// Ground truth at one step: the `/plant/truth` contract of DESIGN.md.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct TruthSample {
    pub step: u64,
    pub t: f64,
    pub vehicles: Vec<VehicleTruth>,
    pub errors: Vec<ErrorTruth>,
}

/// Everything a vehicle agent publishes at one step, in one zero-copy sample: its control (for
/// the plant), its beacon (for its neighbours) and its internals (for the recording).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
pub struct AgentStep {
    pub step: u64,
    pub vehicle: u32,
    /// One of [`phase`]: `ANNOUNCE` carries only the beacon.
    pub phase: u8,
    /// 1 when `telemetry` is filled (followers).
    pub has_telemetry: u8,
    pub _reserved: [u8; 2],
    pub control: Control,
    pub beacon: Beacon,
    pub telemetry: ObserverTelemetry,
}

/// One row of `/plant/truth` as sent over shared memory (a slice of n + 1 rows per step; row 0
/// is the leader and carries zero errors).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
pub struct TruthRow {
    pub step: u64,
    pub t: f64,
    pub vehicle: VehicleTruth,
    pub error: ErrorTruth,
}

impl TruthSample {
    /// Fills `self` from the rows of one step.
    pub fn from_rows(&mut self, rows: &[TruthRow]) {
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

    /// The row of vehicle index `i` (the leader's errors are zero).
    pub fn row(&self, i: usize) -> TruthRow {
        TruthRow {
            step: self.step,
            t: self.t,
            vehicle: self.vehicles[i],
            error: if i == 0 {
                ErrorTruth::default()
            } else {
                self.errors[i - 1]
            },
        }
    }
}

/// Something the plant reports besides data (`/platoon/events`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
pub struct PlantEvent {
    pub step: u64,
    pub t: f64,
    /// One of [`plant_event`].
    pub kind: u32,
    pub vehicle: u32,
}

/// Kinds of [`PlantEvent`].
pub mod plant_event {
    /// A vehicle's control did not arrive by its deadline; its last control is held.
    pub const DEADLINE_MISS: u32 = 1;
}
