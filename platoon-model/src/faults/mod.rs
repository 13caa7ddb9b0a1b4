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

mod effects;
mod keyed;
mod parse;
mod schedule;
mod spec;
#[cfg(test)]
mod tests;
mod validate;

pub use effects::{
    FaultTransition, LinkFault, Presence, ProcessAction, ScheduledAction, SensorFault,
};
pub use keyed::{keyed_normal, mix64};
pub use parse::FaultParseError;
pub use schedule::{to_step, FaultSchedule, MAX_DELAY_STEPS};
pub use spec::{DurationRule, FaultKind, FaultSpec};
pub use validate::validate_faults;
