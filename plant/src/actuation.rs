//! What the plant applies to one vehicle at a step: the agent's control when it arrives (late
//! by a `delay` fault), else a hold of the last command for `degraded.hold`, then braking to a
//! stop at `degraded.brake_deceleration` along the held curvature; a stopped vehicle is held by
//! its brakes until its agent answers again.
//!
//! The hold keeps the last angular velocity and the speed (u = 0): the proposed method's u
//! switches from sample to sample (tens of m/s^2 are common), and one sample of it held for
//! 0.1 s would throw the vehicle into its predecessor.

use platoon_model::{Control, Mode, ModeSet};
use std::collections::VecDeque;

/// How long a vehicle has had no control to apply, and what the plant does about it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Silence {
    /// Controls arrive.
    Live,
    /// No control since step `since`: `held` is applied.
    Hold { since: u64, held: Control },
    /// Braking since the hold ended, from speed `v0` and angular velocity `omega0`.
    Brake { since: u64, v0: f64, omega0: f64 },
    /// Stopped and held by the brakes.
    Standstill { since: u64 },
}

/// What to apply to a vehicle over one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Actuation {
    pub control: Control,
    pub modes: ModeSet,
    /// The vehicle stands still, held by its brakes.
    pub park: bool,
}

/// The plant's actuation of one vehicle.
#[derive(Debug, Clone)]
pub struct Actuator {
    vehicle: u32,
    dt: f64,
    hold_steps: u64,
    brake_deceleration: f64,
    /// Controls received, oldest first, for a delayed application.
    received: VecDeque<Control>,
    capacity: usize,
    silence: Silence,
    last: Control,
}

impl Actuator {
    /// An actuator whose last control is `initial`; `max_delay` bounds the delay faults.
    pub fn new(
        vehicle: u32,
        initial: Control,
        dt: f64,
        hold: f64,
        brake_deceleration: f64,
        max_delay: u32,
    ) -> Self {
        let capacity = max_delay as usize + 1;
        Actuator {
            vehicle,
            dt,
            hold_steps: (hold / dt).round() as u64,
            brake_deceleration,
            received: VecDeque::with_capacity(capacity),
            capacity,
            silence: Silence::Live,
            last: initial,
        }
    }

    pub fn silence(&self) -> Silence {
        self.silence
    }

    /// The control for `step`: `received` is the agent's control if it arrived, `delay` the
    /// control periods by which it takes effect late, `v` the vehicle's speed at t_step.
    pub fn actuate(
        &mut self,
        step: u64,
        received: Option<&Control>,
        delay: u32,
        v: f64,
    ) -> Actuation {
        if let Some(c) = received {
            if self.received.len() == self.capacity {
                self.received.pop_front();
            }
            self.received.push_back(*c);
        }
        let effective = if delay == 0 {
            received.copied()
        } else {
            let due = step.checked_sub(u64::from(delay));
            self.received
                .iter()
                .rev()
                .find(|c| Some(c.step) == due)
                .copied()
        };
        let mut modes = ModeSet::EMPTY.with(Mode::Delayed, delay > 0);
        let at_step = |mut c: Control| {
            c.step = step;
            c
        };
        if let Some(c) = effective {
            self.silence = Silence::Live;
            self.last = c;
            return Actuation {
                control: at_step(c),
                modes,
                park: false,
            };
        }
        // No control: hold, then brake, then stand still.
        let next = match self.silence {
            Silence::Live => Silence::Hold {
                since: step,
                held: Control {
                    u: 0.0,
                    omega: self.last.omega + self.last.omega_dot * self.dt,
                    omega_dot: 0.0,
                    ..self.last
                },
            },
            s => s,
        };
        self.silence = match next {
            Silence::Hold { since, held } if step - since >= self.hold_steps => Silence::Brake {
                since: step,
                v0: v.max(0.0),
                omega0: held.omega,
            },
            s => s,
        };
        if let Silence::Brake { since, .. } = self.silence {
            if v <= self.brake_deceleration * self.dt {
                self.silence = Silence::Standstill { since };
            }
        }
        let zero = Control {
            step,
            vehicle: self.vehicle,
            ..Control::default()
        };
        let (control, mode, park) = match self.silence {
            Silence::Hold { held, .. } => (at_step(held), Mode::Hold, false),
            Silence::Brake { v0, omega0, .. } => {
                // constant curvature: omega scales with the speed
                let scale = if v0 > 0.0 {
                    (v / v0).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let c = Control {
                    u: -self.brake_deceleration,
                    omega: omega0 * scale,
                    ..zero
                };
                (c, Mode::Brake, false)
            }
            Silence::Standstill { .. } | Silence::Live => (zero, Mode::Standstill, true),
        };
        modes = modes.with(mode, true);
        Actuation {
            control,
            modes,
            park,
        }
    }
}

// Tolerances of 1e-15 to 1e-10 below are float error bounds (an ulp of 1 is 2.2e-16) of the
// few operations between the code's value and the hand-computed one, with room; where a bound
// is a statistic or copied from a run, its reason is written next to it.
#[cfg(test)]
mod tests {
    use super::*;

    fn control(step: u64, u: f64, omega: f64) -> Control {
        Control {
            step,
            vehicle: 2,
            u,
            omega,
            ..Control::default()
        }
    }

    #[test]
    fn a_live_control_is_applied_as_received() {
        let mut a = Actuator::new(2, Control::default(), 0.001, 0.1, 3.0, 0);
        let c = control(5, 0.4, -0.2);
        let out = a.actuate(5, Some(&c), 0, 3.0);
        assert_eq!(out.control, c);
        assert!(out.modes.is_empty() && !out.park);
    }

    #[test]
    fn a_delay_fault_applies_the_control_of_delay_steps_before_and_holds_until_the_first() {
        let mut a = Actuator::new(2, control(0, 0.0, 0.0), 0.001, 1.0, 3.0, 20);
        for k in 0..10 {
            a.actuate(k, Some(&control(k, k as f64, 0.0)), 0, 3.0);
        }
        // from step 10 on, 3 periods late: step 10 applies the control computed at step 7
        for k in 10..20 {
            let out = a.actuate(k, Some(&control(k, k as f64, 0.0)), 3, 3.0);
            assert_eq!(out.control.u, (k - 3) as f64, "step {k}");
            assert_eq!(out.control.step, k);
            assert!(out.modes.contains(Mode::Delayed));
        }
        // the window ends: the current control again
        let out = a.actuate(20, Some(&control(20, 20.0, 0.0)), 0, 3.0);
        assert_eq!(out.control.u, 20.0);
        assert!(out.modes.is_empty());
    }

    #[test]
    fn a_silent_vehicle_holds_then_brakes_along_its_curvature_to_a_standstill() {
        let (dt, hold, decel) = (0.001, 0.1, 3.0);
        let mut a = Actuator::new(2, Control::default(), dt, hold, decel, 0);
        let last = Control {
            omega_dot: 0.5,
            ..control(0, 0.2, 0.6)
        };
        a.actuate(0, Some(&last), 0, 3.0);
        // 100 steps of hold: the speed and the angular velocity at the end of the last
        // interval
        let v: f64 = 3.0;
        let mut step = 1;
        while step <= 100 {
            let out = a.actuate(step, None, 0, v);
            assert!(out.modes.contains(Mode::Hold), "step {step}");
            assert_eq!(out.control.u, 0.0);
            assert!((out.control.omega - (0.6 + 0.5 * dt)).abs() < 1e-15);
            assert_eq!(out.control.omega_dot, 0.0);
            step += 1;
        }
        let mut v = v;
        // then braking: u = -decel, omega / v constant (the held curvature)
        let v_brake = v;
        let kappa = (0.6 + 0.5 * dt) / v_brake;
        let mut braked = 0;
        loop {
            let out = a.actuate(step, None, 0, v);
            if out.park {
                assert!(out.modes.contains(Mode::Standstill));
                assert_eq!((out.control.u, out.control.omega), (0.0, 0.0));
                break;
            }
            assert!(out.modes.contains(Mode::Brake));
            assert_eq!(out.control.u, -decel);
            assert!((out.control.omega / v - kappa).abs() < 1e-9);
            v += out.control.u * dt;
            braked += 1;
            step += 1;
            assert!(braked < 10_000, "never stopped");
        }
        // v_brake / decel = 1 s of braking: the count of whole steps is within one step of it
        // (the last step may stop short), and 2 dt is that step with a step of room
        assert!(
            (braked as f64 * dt - v_brake / decel).abs() < 2.0 * dt,
            "{braked}"
        );
        // held while silent; released by the next control
        assert!(a.actuate(step + 1, None, 0, 0.0).park);
        let out = a.actuate(step + 2, Some(&control(step + 2, 1.0, 0.0)), 0, 0.0);
        assert!(!out.park && out.modes.is_empty() && out.control.u == 1.0);
    }
}
