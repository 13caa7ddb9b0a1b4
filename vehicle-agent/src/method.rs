//! The method a follower runs ([`Law`]): one of the built-in laws, or a law of the user's own
//! ([`CustomLaw`]).

use crate::laws::{
    Command, FollowerStep, LookAheadLaw, NonFiniteCommand, PlatoonController, ProposedLaw, SmcLaw,
};
use platoon_model::{ControllerKind, ObserverTelemetry, Scenario};

/// The method a follower runs; each variant implements [`PlatoonController`].
// One law per agent, stepped in place: no boxing, no indirection on the per-step path of the
// built-in laws (only a user's own law, `Custom`, is behind a pointer).
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum Law {
    /// Proposed (adaptive) or C1 (frozen adaptive gain).
    Proposed(ProposedLaw),
    /// C2, or follow with alpha = 0 and q = 0.
    Smc(SmcLaw),
    /// C3.
    LookAhead(LookAheadLaw),
    /// A law of the user's own ([`FollowerAgent::with_controller`](crate::follower::FollowerAgent::with_controller)).
    Custom(CustomLaw),
}

impl Law {
    /// The built-in law of follower `id` of `scenario`: its own method (`[[vehicles]]`) or the
    /// platoon's, with the scenario's gains.
    pub fn built_in(scenario: &Scenario, id: u32) -> Law {
        let c = scenario.gains_of(id as usize);
        let h = scenario.time.dt;
        match scenario.controller_of(id as usize) {
            ControllerKind::Proposed => Law::Proposed(ProposedLaw::new(c, true, h)),
            ControllerKind::C1 => Law::Proposed(ProposedLaw::new(c, false, h)),
            ControllerKind::C2 | ControllerKind::Follow => Law::Smc(SmcLaw::new(c)),
            ControllerKind::C3 => Law::LookAhead(LookAheadLaw::new(c)),
        }
    }
}

impl PlatoonController for Law {
    fn control(&mut self, step: &FollowerStep, telemetry: &mut ObserverTelemetry) -> Command {
        match self {
            Law::Proposed(l) => l.control(step, telemetry),
            Law::Smc(l) => l.control(step, telemetry),
            Law::LookAhead(l) => l.control(step, telemetry),
            Law::Custom(l) => {
                let c = l.0.control(step, telemetry);
                if let Err(e) = c.checked() {
                    tell_non_finite(step.t, e);
                }
                c
            }
        }
    }

    /// The proposed law and C1 propagate their observers (15)-(20); C2 and C3 have no memory
    /// across periods; a user's law gets its own [`PlatoonController::propagate`].
    fn propagate(&mut self, extra_periods: u64) {
        match self {
            Law::Proposed(l) => l.propagate(extra_periods),
            Law::Smc(l) => l.propagate(extra_periods),
            Law::LookAhead(l) => l.propagate(extra_periods),
            Law::Custom(l) => l.0.propagate(extra_periods),
        }
    }
}

/// Says on stderr, once per process, that a user's law returned a command that is not finite
/// (it is applied as it is: the run goes on as the law asked).
fn tell_non_finite(t: f64, e: NonFiniteCommand) {
    use std::sync::atomic::{AtomicBool, Ordering};
    static TOLD: AtomicBool = AtomicBool::new(false);
    if !TOLD.swap(true, Ordering::Relaxed) {
        eprintln!(
            "vehicle_agent: the law's command at t = {t} s: {e} (applied as it is; \
             `Command::new` refuses it where it is made)"
        );
    }
}

/// A user's own [`PlatoonController`], boxed. It is `Clone`: the follower keeps the law as
/// constructed and starts again from a copy of it after a re-initialisation (a gap in the
/// steps longer than `degraded.reinit_after`) and after a low-speed spell.
pub struct CustomLaw(Box<dyn DynLaw>);

impl CustomLaw {
    pub fn new<L: PlatoonController + Clone + Send + 'static>(law: L) -> Self {
        CustomLaw(Box::new(law))
    }
}

impl Clone for CustomLaw {
    fn clone(&self) -> Self {
        CustomLaw(self.0.clone_box())
    }
}

impl std::fmt::Debug for CustomLaw {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("CustomLaw(..)")
    }
}

/// A [`PlatoonController`] that can be cloned behind a pointer.
trait DynLaw: PlatoonController + Send {
    fn clone_box(&self) -> Box<dyn DynLaw>;
}

impl<L: PlatoonController + Clone + Send + 'static> DynLaw for L {
    fn clone_box(&self) -> Box<dyn DynLaw> {
        Box::new(self.clone())
    }
}
