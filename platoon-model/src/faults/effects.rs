//! What the schedule answers at a step, per kind of fault: whether an agent runs
//! ([`Presence`]), the process actions due ([`ProcessAction`], [`ScheduledAction`]), the faults
//! starting or ending ([`FaultTransition`]), and what a sensor or a V2V link suffers
//! ([`SensorFault`], [`LinkFault`]).

use super::spec::FaultKind;
use serde::{Deserialize, Serialize};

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
