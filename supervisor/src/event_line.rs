//! One line per event, for people: the `events` of the metrics JSON, `run --strict`'s message
//! and `inspect`'s story.

use platoon_model::{Event, EventDetail};

/// One line for an event: `t = 8.000 s (step 8000), vehicle 3: fault applied: kill`.
pub fn event_line(e: &Event) -> String {
    let who = match e.vehicle {
        Some(v) => format!(", vehicle {v}"),
        None => String::new(),
    };
    let what = match &e.detail {
        EventDetail::FaultApplied { fault, action, .. } => match action {
            Some(a) => format!("fault {fault} applied ({})", a.name()),
            None => format!("fault {fault} applied"),
        },
        EventDetail::FaultEnded { fault, action, .. } => match action {
            Some(a) => format!("fault {fault} ended ({})", a.name()),
            None => format!("fault {fault} ended"),
        },
        EventDetail::FaultDetected { detection } => {
            format!("fault nobody scheduled, detected: {detection}")
        }
        EventDetail::Recovered { silent_steps } => {
            format!("answers again after {silent_steps} silent steps")
        }
        EventDetail::RestartFailed { waited_ms } => {
            format!("restart failed: no join within {waited_ms} ms")
        }
        EventDetail::Reinitialised { skipped_steps } => {
            format!("re-initialised after skipping {skipped_steps} steps")
        }
        EventDetail::ModeEntered { mode } => format!("entered mode {mode}"),
        EventDetail::ModeLeft { mode, duration_s } => {
            format!("left mode {mode} after {duration_s:.3} s")
        }
        EventDetail::Collision { gap_m } => format!("collision (gap {gap_m:.3} m)"),
        EventDetail::CollisionEnded {
            min_gap_m,
            duration_s,
        } => format!("collision over after {duration_s:.3} s (smallest gap {min_gap_m:.3} m)"),
        EventDetail::ProcessExit { process, cause, .. } => format!("{process} {cause}"),
        EventDetail::ProcessStart {
            process,
            pid,
            command: None,
        } => format!("{process} started (pid {pid})"),
        EventDetail::ProcessStart {
            process,
            pid,
            command: Some(c),
        } => format!("{process} started (pid {pid}): {}", c.join(" ")),
        EventDetail::Announce { .. } => "announced".to_string(),
        EventDetail::DeadlineMiss {} => "deadline missed".to_string(),
        EventDetail::StepLatency {
            p50_us,
            p99_us,
            max_us,
            ..
        } => format!("step latency p50 {p50_us} us, p99 {p99_us} us, max {max_us} us"),
        EventDetail::LinkLatency {
            samples,
            p50_us,
            p99_us,
            max_us,
        } => format!(
            "Zenoh link round trip p50 {p50_us} us, p99 {p99_us} us, max {max_us} us over {samples} steps"
        ),
        EventDetail::Diverged {} => "diverged".to_string(),
        EventDetail::Stopped { signal } => format!("stopped by signal {signal}"),
    };
    format!("t = {:.3} s (step {}){who}: {what}", e.t, e.step)
}
