//! The faults of a run compiled to steps ([`FaultSchedule`]): the per-step answers every
//! process of a run shares.

use super::effects::{
    FaultTransition, LinkFault, Presence, ProcessAction, ScheduledAction, SensorFault,
};
use super::keyed::mix64;
use super::spec::{DurationRule, FaultSpec};

/// Largest delay in control periods (`delay` and `v2v` faults).
pub const MAX_DELAY_STEPS: u32 = 10_000;

/// The step at which a time [s] takes effect.
pub fn to_step(t: f64, dt: f64) -> u64 {
    (t / dt).round().max(0.0) as u64
}

/// Steps a window of `duration` [s] lasts: at least one.
pub(super) fn window_steps(duration: f64, dt: f64) -> u64 {
    ((duration / dt).round() as u64).max(1)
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
