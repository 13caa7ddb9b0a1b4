//! A fault list checked against the run it is part of ([`validate_faults`]): each fault's
//! window and parameters, and the life of each vehicle (kill, restart, stall).

use super::schedule::{to_step, window_steps, MAX_DELAY_STEPS};
use super::spec::{FaultKind, FaultSpec};
use crate::problem::KeyProblem;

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
