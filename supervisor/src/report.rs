//! Readable tables of a run and of a comparison, next to the paper's numbers.

use crate::measure::MetricsReport;
use platoon_model::{ControllerKind, Mode, Scenario};
use std::fmt::Write;

fn opt(v: Option<f64>, digits: usize) -> String {
    match v {
        Some(x) => format!("{x:.digits$}"),
        None => "-".to_string(),
    }
}

/// The summary and per-vehicle table printed after `platoon run`.
pub fn run_table(scenario: &Scenario, r: &MetricsReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{} | {} | {} | {} followers | {} steps of {} s | {:.3} s wall | {:.0} steps/s | {} deadline misses",
        r.scenario,
        r.controller,
        r.mode,
        r.followers,
        r.steps,
        r.dt,
        r.wall_s,
        r.steps_per_s,
        r.deadline_misses
    );
    let end_t = r.steps as f64 * r.dt;
    if r.end != "completed" {
        let why = match r.end {
            "diverged" => "the platoon diverged",
            "stopped" => "stopped by a signal",
            other => other,
        };
        let _ = writeln!(
            s,
            "ENDED EARLY: {why} after {} of {} steps (t = {end_t:.3} of {} s); every metric below covers [0, {end_t:.3}] s only",
            r.steps,
            scenario.time.steps(),
            scenario.time.duration
        );
    }
    eq41_table(
        &mut s,
        [r.e_xy_mae_cm, r.e_xy_rmse_cm],
        [r.e_theta_mae_deg, r.e_theta_rmse_deg],
    );
    settled_line(&mut s, &r.details, end_t);
    if let Some(p) = scenario.reference(r.controller) {
        let differences = paper_setup_differences(scenario);
        let label = if differences.is_empty() {
            "paper:     ".to_string()
        } else {
            format!(
                "paper, for its own set-up (this run has {}):\n            ",
                differences.join(", ")
            )
        };
        let _ = writeln!(
            s,
            "  {label} e_xy {:.4} / {:.4} cm, e_th {:.4} / {:.4} deg",
            p.e_xy_mae_cm, p.e_xy_rmse_cm, p.e_theta_mae_deg, p.e_theta_rmse_deg
        );
    }
    vehicle_table(&mut s, scenario, &r.details, end_t);
    if let Some(o) = &r.details.observer {
        observer_table(&mut s, scenario, r.controller, o, end_t);
    }
    faults_summary(&mut s, r);
    if let Some(d) =
        diagnosis(&r.fault_events, &r.details.vehicles).filter(|_| r.diverged || r.collisions > 0)
    {
        let _ = writeln!(s, "{d}");
    }
    for e in &r.events {
        let _ = writeln!(s, "event: {e}");
    }
    if let Some(rec) = &r.recording {
        let _ = writeln!(
            s,
            "recorded {} messages ({:.1} MB) to {}",
            rec.messages,
            rec.bytes as f64 / 1e6,
            match rec.parts.as_slice() {
                [] | [_] => rec.path.display().to_string(),
                parts => format!(
                    "{} files, {} to {}",
                    parts.len(),
                    parts[0].display(),
                    parts[parts.len() - 1].display()
                ),
            }
        );
        if !rec.thinned.is_empty() {
            let _ = writeln!(
                s,
                "left out of the recording: {}",
                thinned_line(&rec.thinned)
            );
        }
    }
    failed_blocks(&mut s, &r.failed_vehicles);
    s
}

/// Of a run that diverged or collided: the first vehicle that left the envelope, and how
/// (its first refused control, its first error past [`platoon_analysis::ENVELOPE_M`] or its
/// first collision), with the step; the earliest of these over every vehicle (an event before
/// an error at the same step); `None` when nothing says.
pub(crate) fn diagnosis(
    events: &[platoon_model::Event],
    vehicles: &[platoon_analysis::VehicleMetrics],
) -> Option<String> {
    use platoon_model::{Detection, EventDetail};
    let from_events = events
        .iter()
        .filter(|e| e.vehicle.is_some())
        .filter_map(|e| {
            let how = match &e.detail {
                EventDetail::FaultDetected {
                    detection: d @ Detection::InvalidControl { .. },
                } => format!("the plant refused its control: {d}"),
                EventDetail::Collision { gap_m } => {
                    format!("it collided with its predecessor (gap {gap_m:.3} m)")
                }
                _ => return None,
            };
            Some((e.step, e.t, e.vehicle?, how))
        });
    let from_errors = vehicles.iter().filter_map(|v| {
        let x = v.first_past_envelope?;
        let how = if x.e_xy_m.is_finite() {
            format!(
                "its position error e_xy = |e_x| + |e_y| of (41) reached {:.3} m, past the envelope of {} m",
                x.e_xy_m,
                platoon_analysis::ENVELOPE_M
            )
        } else {
            "its position error e_xy of (41) was not finite".to_string()
        };
        Some((x.step, x.t, v.id, how))
    });
    let (step, t, v, how) = from_events
        .chain(from_errors)
        .min_by_key(|(step, ..)| *step)?;
    Some(format!(
        "diagnosis: the first vehicle to leave the envelope was vehicle {v}, at step {step} (t = {t:.3} s): {how}"
    ))
}

/// One block per vehicle that failed in a way nobody scheduled: its program, where and why,
/// and the last lines of its stderr (a traceback).
fn failed_blocks(s: &mut String, failed: &[crate::measure::FailedVehicle]) {
    for f in failed {
        let _ = writeln!(
            s,
            "vehicle {} FAILED (a fault nobody scheduled):",
            f.vehicle
        );
        let own = if f.external {
            " (a program of your own)"
        } else {
            ""
        };
        let _ = writeln!(s, "  program: {}{own}", f.program);
        let _ = writeln!(s, "  at:      step {} (t = {:.3} s)", f.step, f.t);
        let more = match f.detections {
            1 => String::new(),
            n => format!(" ({} more detections after it)", n - 1),
        };
        let _ = writeln!(s, "  cause:   {}{more}", f.cause);
        if f.stderr_tail.is_empty() {
            let _ = writeln!(s, "  stderr:  nothing");
        } else {
            let _ = writeln!(s, "  stderr, its last lines:");
            for l in &f.stderr_tail {
                let _ = writeln!(s, "    {l}");
            }
        }
    }
}

/// eq. (41) from t = [`platoon_analysis::SETTLED_FROM_S`] on, or `-` and why when the run
/// has no sample there.
pub(crate) fn settled_line(s: &mut String, m: &platoon_analysis::RunMetrics, end_t: f64) {
    let from = platoon_analysis::SETTLED_FROM_S;
    if m.settled_steps == 0 {
        let _ = writeln!(
            s,
            "  from {from} s:   - (not computed: the run ended at {end_t:.3} s, before {from} s)"
        );
    } else {
        let _ = writeln!(
            s,
            "  from {from} s:   e_xy {:.4} / {:.4} cm, e_th {:.4} / {:.4} deg",
            m.e_xy_mae_cm_from_5s,
            m.e_xy_rmse_cm_from_5s,
            m.e_theta_mae_deg_from_5s,
            m.e_theta_rmse_deg_from_5s
        );
    }
}

/// How `scenario` differs from the set-up its reference results (the paper's Tables 2 and 3)
/// were published for; empty when it is that set-up. Scheduled faults, vehicles of the user's
/// own or on another host and a heterogeneous platoon always differ; the built-in paper-sim
/// scenario also differs by any key other than the seed and the method.
pub(crate) fn paper_setup_differences(scenario: &Scenario) -> Vec<String> {
    let mut d = Vec::new();
    match scenario.faults.len() {
        0 => {}
        1 => d.push("1 fault".to_string()),
        n => d.push(format!("{n} faults")),
    }
    if !scenario.agents.is_empty() {
        d.push("vehicles of your own".into());
    }
    if !scenario.remote.is_default() {
        d.push("remote vehicles".into());
    }
    if scenario.is_heterogeneous() {
        d.push("a mixed platoon".into());
    }
    let built_in = Scenario::paper_sim();
    if scenario.name == built_in.name {
        let normalised = |x: &Scenario| {
            let mut x = x.clone();
            x.seed = 0;
            x.controller.kind = built_in.controller.kind;
            x.faults.clear();
            x.agents.clear();
            x.remote = Default::default();
            serde_json::to_value(&x).expect("a scenario serializes")
        };
        let mut keys = Vec::new();
        changed_keys(&normalised(scenario), &normalised(&built_in), "", &mut keys);
        match keys.len() {
            0 => {}
            1..=3 => d.push(format!("{} changed", keys.join(", "))),
            n => d.push(format!("{}, ... changed ({n} keys)", keys[..3].join(", "))),
        }
    }
    d
}

/// The dotted keys whose values differ between `a` and `b` (objects compared key by key).
fn changed_keys(a: &serde_json::Value, b: &serde_json::Value, at: &str, out: &mut Vec<String>) {
    use serde_json::Value;
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
            for k in keys {
                let path = if at.is_empty() {
                    k.clone()
                } else {
                    format!("{at}.{k}")
                };
                match (x.get(k), y.get(k)) {
                    (Some(p), Some(q)) => changed_keys(p, q, &path, out),
                    _ => out.push(path),
                }
            }
        }
        _ if a != b => out.push(at.to_string()),
        _ => {}
    }
}

/// Modes in which a vehicle no longer drives as a member of the string: held, braked or
/// stopped by the plant (its agent silent or killed).
const STOPPED_MODES: [Mode; 3] = [Mode::Hold, Mode::Brake, Mode::Standstill];

/// What a vehicle's modes say about its row: `stopped (...)`, `decoupled (...)` or nothing.
fn vehicle_note(m: &platoon_analysis::RunMetrics, id: u32) -> (bool, String) {
    let Some(v) = m.modes.iter().find(|v| v.id == id) else {
        return (false, String::new());
    };
    let part = |modes: &[Mode]| -> Vec<String> {
        modes
            .iter()
            .filter_map(|mode| v.time_s.get(mode).map(|t| (mode, t)))
            .filter(|(_, t)| **t > 0.0)
            .map(|(mode, t)| format!("{mode} {t:.2} s"))
            .collect()
    };
    let stopped = part(&STOPPED_MODES);
    let decoupled = part(&[Mode::Decoupled]);
    let mut note = Vec::new();
    if !stopped.is_empty() {
        note.push(format!("stopped ({})", stopped.join(", ")));
    }
    if !decoupled.is_empty() {
        note.push(format!("decoupled ({})", decoupled.join(", ")));
    }
    (
        !stopped.is_empty() || !decoupled.is_empty(),
        note.join("; "),
    )
}

/// The per-follower table of `run` and `inspect`: the vehicle's own (41), its peaks over the
/// disturbance window, the mesh ratios, the path departure, gamma-hat, and a note for a
/// vehicle that was stopped or decoupled. A window the run did not reach shows `-` with the
/// reason, never a zero; a mesh ratio that involves a stopped or decoupled vehicle is marked
/// `*` (it measures the stop, not the string).
pub(crate) fn vehicle_table(
    s: &mut String,
    scenario: &Scenario,
    m: &platoon_analysis::RunMetrics,
    end_t: f64,
) {
    let w = scenario.metrics.disturbance_window;
    let pw = scenario.metrics.path_departure_window;
    let peaks = end_t >= w[0];
    let departure = end_t >= pw[0];
    let cut = |win: [f64; 2]| {
        if end_t >= win[0] && end_t < win[1] {
            format!("[{}, {end_t:.3}]", win[0])
        } else {
            format!("[{}, {}]", win[0], win[1])
        }
    };
    let _ = writeln!(
        s,
        "vehicle  MAE xy[cm] th[deg]  peak in {} s: x[cm] y[cm] th[deg]  mesh x   mesh y   path dep. {} s [cm]  gamma-hat max   note",
        cut(w),
        cut(pw)
    );
    let notes: Vec<(bool, String)> = m.vehicles.iter().map(|v| vehicle_note(m, v.id)).collect();
    let mut marked = false;
    for (i, v) in m.vehicles.iter().enumerate() {
        let g = v
            .max_gamma_hat
            .map(|g| format!("{:.3} {:.3} {:.3}", g[0], g[1], g[2]))
            .unwrap_or_else(|| "-".into());
        let num = |x: f64, digits: usize, ok: bool| {
            if ok {
                format!("{x:.digits$}")
            } else {
                "-".to_string()
            }
        };
        // the ratio of row i is vehicle i+1's peak over vehicle i's
        let involved = notes[i].0 || notes.get(i + 1).is_some_and(|n| n.0);
        let mut ratio = |r: Option<f64>| match (r, peaks) {
            (Some(r), true) if involved => {
                marked = true;
                format!("{r:.3}*")
            }
            (Some(r), true) => format!("{r:.3}"),
            _ => "-".to_string(),
        };
        let (mx, my) = (ratio(v.mesh_ratio_x), ratio(v.mesh_ratio_y));
        let _ = writeln!(
            s,
            "{:>7}  {:>10.4} {:>7.4}  {:>29} {:>5} {:>7}  {:>7} {:>7}  {:>22}  {:<14}  {}",
            v.id,
            v.e_xy_mae_cm,
            v.e_theta_mae_deg,
            num(v.peak_e_x_cm, 3, peaks),
            num(v.peak_e_y_cm, 3, peaks),
            num(v.peak_e_theta_deg, 3, peaks),
            mx,
            my,
            num(v.path_departure_cm, 2, departure),
            g,
            notes[i].1
        );
    }
    if !peaks {
        let _ = writeln!(
            s,
            "  peaks and mesh ratios not computed: the run ended at {end_t:.3} s, before the disturbance window [{}, {}] s",
            w[0], w[1]
        );
    }
    if !departure {
        let _ = writeln!(
            s,
            "  path departure not computed: the run ended at {end_t:.3} s, before its window [{}, {}] s",
            pw[0], pw[1]
        );
    }
    if marked {
        let _ = writeln!(
            s,
            "  * a ratio involving a stopped or decoupled vehicle: it measures the stop, not the string's response"
        );
    }
}

/// What a recording's selection thins (its metadata record `recording`, key `thinned`):
/// topic -> N, every N-th message kept (0: none); empty for a lossless recording.
pub(crate) fn thinned_of(
    info: &platoon_recording::FileInfo,
) -> std::collections::BTreeMap<String, u32> {
    info.metadata
        .get("recording")
        .and_then(|m| m.get("thinned"))
        .and_then(|t| serde_json::from_str(t).ok())
        .unwrap_or_default()
}

/// What a recording thins, in words: `/vehicle/1/observer (all), /plant/truth (all but every
/// 10th)`.
pub(crate) fn thinned_line(thinned: &std::collections::BTreeMap<String, u32>) -> String {
    thinned
        .iter()
        .map(|(topic, n)| match n {
            0 => format!("{topic} (all)"),
            n => format!("{topic} (all but every {})", ordinal(*n)),
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// `1st`, `2nd`, `3rd`, `4th`, ..., `11th`, ..., `21st`.
pub(crate) fn ordinal(n: u32) -> String {
    let suffix = match (n % 10, n % 100) {
        (_, 11..=13) => "th",
        (1, _) => "st",
        (2, _) => "nd",
        (3, _) => "rd",
        _ => "th",
    };
    format!("{n}{suffix}")
}

/// The whole-run errors of eq. (41): `[MAE, RMSE]` of e_xy [cm] and of e_theta [deg].
pub(crate) fn eq41_table(s: &mut String, e_xy_cm: [f64; 2], e_theta_deg: [f64; 2]) {
    let _ = writeln!(s, "eq. (41)          MAE        RMSE");
    let _ = writeln!(s, "  e_xy [cm]   {:>9.4}   {:>9.4}", e_xy_cm[0], e_xy_cm[1]);
    let _ = writeln!(
        s,
        "  e_th [deg]  {:>9.4}   {:>9.4}",
        e_theta_deg[0], e_theta_deg[1]
    );
}

/// The paper's Table 3 for the observer of `controller` (AISMDOB: the proposed method; ISMDOB:
/// C1), per channel x, y, theta: MAE, RMSE, peak, settling time [cm/s, deg/s, s].
fn paper_table3(controller: ControllerKind) -> Option<(&'static str, [[f64; 4]; 3])> {
    match controller {
        ControllerKind::Proposed => Some((
            "AISMDOB",
            [
                [0.474, 1.251, 11.003, 1.09],
                [0.365, 0.839, 4.374, 2.67],
                [0.489, 0.820, 22.061, 1.43],
            ],
        )),
        ControllerKind::C1 => Some((
            "ISMDOB",
            [
                [0.750, 1.515, 13.155, 1.68],
                [0.655, 1.257, 4.819, 3.49],
                [0.518, 0.865, 14.922, 1.47],
            ],
        )),
        _ => None,
    }
}

/// The observer's estimation errors of eq. (42), per channel: against the true lumped
/// disturbance of (10)-(12) (when the run carries it), against the residual of (14), and the
/// paper's Table 3 (for the proposed method and C1 of a scenario with the paper's reference
/// results).
pub(crate) fn observer_table(
    s: &mut String,
    scenario: &Scenario,
    controller: ControllerKind,
    o: &platoon_analysis::ObserverMetrics,
    end_t: f64,
) {
    // MAE and RMSE are taken from observer_from on: `-` when the run ended before
    let from = scenario.metrics.observer_from;
    let reached = end_t > from;
    let _ = writeln!(
        s,
        "eq. (42) from t = {} s, against        MAE    RMSE   peak [0,{}) s   settling [s]   (x, y: cm/s; theta: deg/s)",
        scenario.metrics.observer_from, scenario.metrics.observer_from
    );
    let paper = paper_table3(controller).filter(|_| scenario.reference(controller).is_some());
    let own_setup = !paper_setup_differences(scenario).is_empty();
    let paper_label = if own_setup {
        "paper*, Table 3"
    } else {
        "paper, Table 3"
    };
    let residual = [&o.x, &o.y, &o.theta];
    let truth = o.true_disturbance.as_ref().map(|t| [&t.x, &t.y, &t.theta]);
    for (p, name) in ["x", "y", "theta"].into_iter().enumerate() {
        let mut row = |against: &str, c: &platoon_analysis::ChannelEstimation| {
            let window = |x: f64| {
                if reached {
                    format!("{x:.3}")
                } else {
                    "-".to_string()
                }
            };
            let _ = writeln!(
                s,
                "  {:<5}  {:<24} {:>7} {:>7} {:>15.3} {:>14}",
                name,
                against,
                window(c.mae),
                window(c.rmse),
                c.peak,
                opt(c.settling_time_s, 2)
            );
        };
        if let Some(t) = truth {
            row("true Delta (10)-(12)", t[p]);
        }
        row("residual of (14)", residual[p]);
        if let Some((observer, table)) = paper {
            let [mae, rmse, peak, settle] = table[p];
            let _ = writeln!(
                s,
                "  {:<5}  {:<24} {:>7.3} {:>7.3} {:>15.3} {:>14.2}",
                name,
                format!("{paper_label} {observer}"),
                mae,
                rmse,
                peak,
                settle
            );
        }
    }
    if !reached {
        let _ = writeln!(
            s,
            "  MAE and RMSE not computed: the run ended at {end_t:.3} s, before t = {from} s"
        );
    }
    if own_setup && paper.is_some() {
        let _ = writeln!(
            s,
            "  * the paper's numbers for its own set-up, not this run's"
        );
    }
}

/// Faults, unscheduled faults, time in degraded modes, gaps and stream counts.
fn faults_summary(s: &mut String, r: &MetricsReport) {
    for f in &r.faults {
        let applied = if f.applied { "" } else { " (not reached)" };
        let _ = writeln!(s, "fault: {} (step {}){applied}", f.description, f.step);
    }
    for u in &r.unscheduled {
        let _ = writeln!(s, "unscheduled: {} {}", u.process, u.what);
    }
    link_lines(s, r);
    for v in &r.details.modes {
        if v.time_s.is_empty() {
            continue;
        }
        let modes: Vec<String> = v
            .time_s
            .iter()
            .map(|(m, t)| format!("{m} {t:.3} s"))
            .collect();
        let _ = writeln!(s, "vehicle {} degraded: {}", v.id, modes.join(", "));
    }
    if let Some(g) = r.min_gap_m {
        let _ = writeln!(
            s,
            "smallest bumper-to-bumper gap {:.3} m, {} collisions",
            g, r.collisions
        );
    }
    if r.recording.is_none() {
        // --no-record: nothing was recorded, so nothing is said of what the recording holds
    } else if r.streams.iter().any(|c| c.published != c.recorded) {
        for c in r.streams.iter().filter(|c| c.published != c.recorded) {
            let _ = writeln!(
                s,
                "stream {}: {} published, {} recorded",
                c.stream, c.published, c.recorded
            );
        }
    } else if !r.streams.is_empty() {
        let total: u64 = r.streams.iter().map(|c| c.recorded).sum();
        let _ = writeln!(
            s,
            "every published sample recorded ({total} on {} streams)",
            r.streams.len()
        );
    }
    // an agent may leave its records out (docs/AGENT-PROTOCOL.md, section 6)
    for c in r.streams.iter().filter(|c| c.published == 0) {
        if let Some(v) = c.stream.strip_prefix("platoon/record/") {
            let _ = writeln!(
                s,
                "vehicle {v} published no records: its /vehicle/{v}/control, /v2v and /observer streams are absent from the recording"
            );
        }
    }
}

/// The deadline misses per vehicle (when any), and each remote vehicle's Zenoh link round trip.
fn link_lines(s: &mut String, r: &MetricsReport) {
    if r.deadline_misses > 0 {
        let per: Vec<String> = r
            .details
            .deadline_misses_by_vehicle
            .iter()
            .enumerate()
            .filter(|(_, n)| **n > 0)
            .map(|(v, n)| format!("vehicle {v} {n}"))
            .collect();
        let _ = writeln!(s, "deadline misses by vehicle: {}", per.join(", "));
    }
    for l in &r.link_round_trip {
        let misses = r
            .details
            .deadline_misses_by_vehicle
            .get(l.vehicle as usize)
            .copied()
            .unwrap_or(0);
        let _ = writeln!(
            s,
            "vehicle {} over Zenoh: round trip p50 {:.0} us, p99 {:.0} us, max {:.0} us over {} steps; {} deadline misses",
            l.vehicle, l.p50_us, l.p99_us, l.max_us, l.samples, misses
        );
    }
}

/// A Markdown Table-2-style comparison, ours next to the paper's, plus Table-3-style
/// observer metrics for the methods that have an observer.
pub fn compare_markdown(scenario: &Scenario, rows: &[MetricsReport]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Scenario `{}` ({} followers, dt = {} s, {} s, seed {}), fused mode.\n",
        scenario.name,
        scenario.platoon.followers,
        scenario.time.dt,
        scenario.time.duration,
        scenario.seed
    );
    whole_run_rows(&mut s, scenario, rows);
    settled_rows(&mut s, rows);
    observer_rows(&mut s, scenario, rows);
    s
}

/// Table 2 of the paper: eq. (41) over the whole run, next to the paper's numbers.
fn whole_run_rows(s: &mut String, scenario: &Scenario, rows: &[MetricsReport]) {
    let _ = writeln!(
        s,
        "| Method | e_xy MAE [cm] | paper | e_th MAE [deg] | paper | e_xy RMSE [cm] | paper | e_th RMSE [deg] | paper | max path departure [cm] | worst mesh ratio |"
    );
    let _ = writeln!(s, "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for r in rows {
        let p = scenario.reference(r.controller);
        let pv = |f: fn(&platoon_model::ReferenceResult) -> f64| {
            p.map(|p| format!("{:.4}", f(p)))
                .unwrap_or_else(|| "-".into())
        };
        let departure = r
            .details
            .vehicles
            .iter()
            .map(|v| v.path_departure_cm)
            .fold(0.0, f64::max);
        // `-` for a run that ended before the path-departure window, not a zero
        let reached = r.steps as f64 * r.dt >= scenario.metrics.path_departure_window[0];
        let departure = if reached {
            format!("{departure:.2}")
        } else {
            "-".to_string()
        };
        let mesh = r.details.worst_mesh_ratio().unwrap_or(f64::NAN);
        let flag = if r.diverged { " (diverged)" } else { "" };
        let _ = writeln!(
            s,
            "| {}{} | {:.4} | {} | {:.4} | {} | {:.4} | {} | {:.4} | {} | {} | {} |",
            r.controller,
            flag,
            r.e_xy_mae_cm,
            pv(|p| p.e_xy_mae_cm),
            r.e_theta_mae_deg,
            pv(|p| p.e_theta_mae_deg),
            r.e_xy_rmse_cm,
            pv(|p| p.e_xy_rmse_cm),
            r.e_theta_rmse_deg,
            pv(|p| p.e_theta_rmse_deg),
            departure,
            if mesh.is_nan() {
                "-".to_string()
            } else {
                format!("{mesh:.3}")
            }
        );
    }
    let differences = paper_setup_differences(scenario);
    if !differences.is_empty()
        && rows
            .iter()
            .any(|r| scenario.reference(r.controller).is_some())
    {
        let _ = writeln!(
            s,
            "\n`paper`: the paper's numbers for its own set-up; this comparison has {}.",
            differences.join(", ")
        );
    }
}

/// eq. (41) over the samples from t = 5 s on (after the start-up transient), and how much of
/// the whole-run error came before.
fn settled_rows(s: &mut String, rows: &[MetricsReport]) {
    let _ = writeln!(
        s,
        "\nFrom t = {} s on (disturbance rejection, after the start-up transient from the initial postures), eq. (41) over those samples:\n",
        platoon_analysis::SETTLED_FROM_S
    );
    let _ = writeln!(
        s,
        "| Method | e_xy MAE [cm] | e_th MAE [deg] | e_xy RMSE [cm] | e_th RMSE [deg] | share of the whole-run e_xy MAE before {} s |",
        platoon_analysis::SETTLED_FROM_S
    );
    let _ = writeln!(s, "|---|---:|---:|---:|---:|---:|");
    for r in rows {
        let late_share = r.e_xy_mae_cm_from_5s * r.details.settled_steps as f64
            / (r.e_xy_mae_cm * r.steps as f64).max(f64::MIN_POSITIVE);
        let flag = if r.diverged { " (diverged)" } else { "" };
        if r.details.settled_steps == 0 {
            let _ = writeln!(s, "| {}{} | - | - | - | - | - |", r.controller, flag);
            continue;
        }
        let _ = writeln!(
            s,
            "| {}{} | {:.4} | {:.4} | {:.4} | {:.4} | {:.0}% |",
            r.controller,
            flag,
            r.e_xy_mae_cm_from_5s,
            r.e_theta_mae_deg_from_5s,
            r.e_xy_rmse_cm_from_5s,
            r.e_theta_rmse_deg_from_5s,
            100.0 * (1.0 - late_share)
        );
    }
}

/// Table 3 of the paper: the observer's estimation errors of eq. (42), for the methods that
/// have an observer.
fn observer_rows(s: &mut String, scenario: &Scenario, rows: &[MetricsReport]) {
    let with_observer: Vec<&MetricsReport> = rows
        .iter()
        .filter(|r| {
            r.details.observer.is_some()
                && matches!(r.controller, ControllerKind::Proposed | ControllerKind::C1)
        })
        .collect();
    if !with_observer.is_empty() {
        let _ = writeln!(
            s,
            "\nObserver estimation errors, eq. (42) from t = {} s; peak and settling time over [0, {}) s (x, y in cm/s, theta in deg/s):\n",
            scenario.metrics.observer_from, scenario.metrics.observer_from
        );
        let _ = writeln!(
            s,
            "| Method | MAE x | MAE y | MAE th | RMSE x | RMSE y | RMSE th | peak x | peak y | peak th | settle x [s] | settle y [s] | settle th [s] | max gamma-hat x, y, th |"
        );
        let _ = writeln!(
            s,
            "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|"
        );
        for r in with_observer {
            let o = r.details.observer.as_ref().expect("filtered");
            let g = r
                .details
                .vehicles
                .iter()
                .filter_map(|v| v.max_gamma_hat)
                .fold([0.0f64; 3], |a, g| {
                    [a[0].max(g[0]), a[1].max(g[1]), a[2].max(g[2])]
                });
            // against the residual of (14) (the method's row), then against the true Delta of
            // (10)-(12)
            let truth = o.true_disturbance.as_ref().map(|t| {
                (
                    format!("{}, true Delta", r.controller),
                    [&t.x, &t.y, &t.theta],
                )
            });
            let rows =
                std::iter::once((r.controller.to_string(), [&o.x, &o.y, &o.theta])).chain(truth);
            for (label, [x, y, th]) in rows {
                let _ = writeln!(
                    s,
                    "| {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {} | {} | {} | {:.3}, {:.3}, {:.3} |",
                    label,
                    x.mae,
                    y.mae,
                    th.mae,
                    x.rmse,
                    y.rmse,
                    th.rmse,
                    x.peak,
                    y.peak,
                    th.peak,
                    opt(x.settling_time_s, 2),
                    opt(y.settling_time_s, 2),
                    opt(th.settling_time_s, 2),
                    g[0],
                    g[1],
                    g[2]
                );
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use platoon_model::{ControlInput, Detection, Event, EventDetail};

    #[test]
    fn the_diagnosis_names_the_first_refused_control_error_past_the_envelope_or_collision() {
        let refused = Event::new(
            840,
            0.84,
            Some(3),
            EventDetail::FaultDetected {
                detection: Detection::InvalidControl {
                    input: ControlInput::U,
                    value: -1.5e6,
                },
            },
        );
        let collision = Event::new(900, 0.9, Some(4), EventDetail::Collision { gap_m: -0.2 });
        let mode = Event::new(10, 0.01, Some(1), EventDetail::Diverged {});
        let d = diagnosis(&[collision.clone(), mode.clone(), refused.clone()], &[]).unwrap();
        assert!(
            d.starts_with("diagnosis: the first vehicle to leave the envelope was vehicle 3, at step 840 (t = 0.840 s): the plant refused its control:"),
            "{d}"
        );
        let d = diagnosis(std::slice::from_ref(&collision), &[]).unwrap();
        assert!(
            d.contains("vehicle 4, at step 900") && d.contains("collided"),
            "{d}"
        );
        assert_eq!(diagnosis(std::slice::from_ref(&mode), &[]), None);
        // an error past the envelope before both names its vehicle, after them does not
        let past = |id: u32, step: u64, e_xy_m: f64| {
            let mut v = vehicle_metrics(id);
            v.first_past_envelope = Some(platoon_analysis::EnvelopeExit {
                step,
                t: step as f64 * 1e-3,
                e_xy_m,
            });
            v
        };
        let events = [collision, mode, refused];
        let d = diagnosis(&events, &[vehicle_metrics(1), past(5, 700, 0.61)]).unwrap();
        assert!(
            d.contains("vehicle 5, at step 700 (t = 0.700 s)")
                && d.contains("reached 0.610 m, past the envelope of 0.5 m"),
            "{d}"
        );
        let d = diagnosis(&events, &[past(5, 841, f64::NAN)]).unwrap();
        assert!(d.contains("vehicle 3, at step 840"), "{d}");
        let d = diagnosis(&[], &[past(2, 12, f64::NAN)]).unwrap();
        assert!(
            d.contains("vehicle 2, at step 12") && d.contains("not finite"),
            "{d}"
        );
        assert_eq!(diagnosis(&[], &[vehicle_metrics(1)]), None);
    }

    /// A follower's metrics with nothing past the envelope.
    fn vehicle_metrics(id: u32) -> platoon_analysis::VehicleMetrics {
        platoon_analysis::VehicleMetrics {
            id,
            e_xy_mae_cm: 1.0,
            e_theta_mae_deg: 0.1,
            peak_e_x_cm: 2.0,
            peak_e_y_cm: 2.0,
            peak_e_theta_deg: 0.2,
            mesh_ratio_x: None,
            mesh_ratio_y: None,
            path_departure_cm: 0.0,
            path_departure_all_cm: 0.0,
            final_gamma_hat: None,
            max_gamma_hat: None,
            min_gap_m: None,
            first_past_envelope: None,
        }
    }
}
