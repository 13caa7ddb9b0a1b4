//! `platoon inspect FILE.mcap [--json]`: a recorded run's story: its identity, its events in
//! step order, and its metrics recomputed from the recording by the sinks a run uses. A
//! truncated file is told up to its break, said so and exits 1; a file that cannot be read or
//! is no platoon recording exits 2.

use super::look::{own_program_logs, status_line, OwnProgramLog, RunIdentity};
use crate::error::{CliError, InspectError};
use crate::event_line::event_line;
use crate::report::{eq41_table, observer_table, settled_line, vehicle_table};
use clap::Args;
use platoon_analysis::{MetricsAccumulator, RunMetrics};
use platoon_model::sink::{NotableEvents, SinkError, StepSink, StepView};
use platoon_model::{Event, EventDetail, Scenario};
use platoon_recording::{
    identity, read_recording, replay_parts, Break, FileInfo, Identity, Replayed, Skip,
};
use serde::Serialize;
use std::fmt::Write;
use std::path::{Path, PathBuf};

#[derive(Debug, Args)]
pub struct InspectArgs {
    /// The recording (a finished `.mcap`, a `.partial` or a truncated copy).
    #[arg(value_name = "FILE.mcap")]
    pub file: PathBuf,
    /// Print JSON instead of text (for scripts).
    #[arg(long)]
    pub json: bool,
}

/// What `inspect` computes from a recording.
pub struct Inspection {
    pub info: FileInfo,
    pub identity: Identity,
    pub replayed: Replayed,
    pub events: Vec<Event>,
    pub notable: Vec<Event>,
    pub metrics: RunMetrics,
    /// The topics the recording thins (topic -> every N-th kept, 0 none).
    pub thinned: std::collections::BTreeMap<String, u32>,
    /// The metrics the file cannot give back, each with why (the recording left out what
    /// they need): they are not printed, and are null in `--json`.
    pub not_recomputed: Vec<String>,
    /// What each program of the user's own wrote on its stderr (the recording's `/log`).
    pub own_program_logs: Vec<OwnProgramLog>,
}

/// Keeps every event.
#[derive(Default)]
struct AllEvents(Vec<Event>);

impl StepSink for AllEvents {
    fn step(&mut self, _view: &StepView<'_>) -> Result<(), SinkError> {
        Ok(())
    }

    fn event(&mut self, e: &Event) -> Result<(), SinkError> {
        self.0.push(e.clone());
        Ok(())
    }
}

/// Plays `file` back to the metrics and event sinks a run uses, plus `extra`.
pub fn inspect_file(
    file: &Path,
    extra: Option<&mut dyn StepSink>,
) -> Result<Inspection, InspectError> {
    let recording = read_recording(file)?;
    let info = FileInfo::of_recording(&recording);
    let identity = identity(&info).map_err(|source| InspectError::NotPlatoon {
        file: file.to_path_buf(),
        source,
    })?;
    let mut metrics = MetricsAccumulator::new(&identity.scenario);
    let mut notable = NotableEvents::default();
    let mut all = AllEvents::default();
    let replayed = {
        let mut sinks: Vec<&mut dyn StepSink> = vec![&mut metrics, &mut notable, &mut all];
        if let Some(e) = extra {
            sinks.push(e);
        }
        replay_parts(&recording.bytes(), &info, &mut sinks).map_err(|source| {
            InspectError::Replay {
                file: file.to_path_buf(),
                source,
            }
        })?
    };
    let mut events = all.0;
    events.sort_by_key(|e| e.step);
    let mut notable = notable.0;
    notable.sort_by_key(|e| e.step);
    let thinned = crate::report::thinned_of(&info);
    let mut metrics = metrics.finish();
    let mut not_recomputed = Vec::new();
    let truth = platoon_model::topics::mcap::TRUTH;
    if let Some(n) = thinned.get(truth) {
        not_recomputed.push(format!(
            "eq. (41), the per-vehicle errors, mesh ratios, path departures and gaps: they need every step of {truth}, which keeps {}",
            keeps(*n)
        ));
        for x in [
            &mut metrics.e_xy_mae_cm,
            &mut metrics.e_theta_mae_deg,
            &mut metrics.e_xy_rmse_cm,
            &mut metrics.e_theta_rmse_deg,
            &mut metrics.e_xy_mae_cm_from_5s,
            &mut metrics.e_theta_mae_deg_from_5s,
            &mut metrics.e_xy_rmse_cm_from_5s,
            &mut metrics.e_theta_rmse_deg_from_5s,
        ] {
            *x = f64::NAN;
        }
        metrics.vehicles.clear();
        metrics.min_gap_m = None;
    }
    let disturbance = platoon_model::topics::mcap::DISTURBANCE;
    if let Some(n) = thinned.get(disturbance) {
        not_recomputed.push(format!(
            "eq. (42) (Table 3) against the true lumped disturbance: it needs every step of {disturbance}, which keeps {}",
            keeps(*n)
        ));
        if let Some(o) = metrics.observer.as_mut() {
            o.true_disturbance = None;
        }
    }
    let observers: Vec<String> = thinned
        .iter()
        .filter(|(t, _)| t.ends_with("/observer"))
        .map(|(t, n)| format!("{t} keeps {}", keeps(*n)))
        .collect();
    if !observers.is_empty() {
        not_recomputed.push(format!(
            "eq. (42) (Table 3) and gamma-hat: they need every observer step, and {}",
            observers.join(", ")
        ));
        metrics.observer = None;
        for v in &mut metrics.vehicles {
            v.max_gamma_hat = None;
            v.final_gamma_hat = None;
        }
    }
    let own: Vec<usize> = identity.scenario.agents.iter().map(|a| a.vehicle).collect();
    let own_program_logs = own_program_logs(&recording.bytes(), &own);
    Ok(Inspection {
        info,
        identity,
        replayed,
        events,
        notable,
        metrics,
        thinned,
        not_recomputed,
        own_program_logs,
    })
}

/// Per program of the user's own: its log lines and errors on `/log`, its last lines, and its
/// first detection (a fault nobody scheduled), if any.
fn own_programs_text(s: &mut String, r: &Inspection) {
    for log in &r.own_program_logs {
        let failed = r.events.iter().find_map(|e| match &e.detail {
            EventDetail::FaultDetected { detection } if e.vehicle == Some(log.vehicle as u32) => {
                Some(format!(
                    "failed at step {} (t = {:.3} s): {detection}",
                    e.step, e.t
                ))
            }
            _ => None,
        });
        let _ = writeln!(
            s,
            "  vehicle {}: {} lines on /log ({} errors); {}",
            log.vehicle,
            log.lines,
            log.errors,
            failed.unwrap_or_else(|| "no fault detected".to_string())
        );
        if !log.last_lines.is_empty() {
            let _ = writeln!(s, "    its last lines:");
            for l in &log.last_lines {
                let _ = writeln!(s, "      {l}");
            }
        }
    }
}

/// "none of its messages" or "every 10th message".
fn keeps(n: u32) -> String {
    match n {
        0 => "none of its messages".to_string(),
        n => format!("every {} message only", crate::report::ordinal(n)),
    }
}

/// `inspect --json`.
#[derive(Serialize)]
struct InspectJson<'a> {
    file: String,
    truncated: bool,
    corrupt: bool,
    #[serde(rename = "break")]
    broke: Option<&'a Break>,
    /// Damaged places reading went past.
    skipped: &'a [Skip],
    /// Steps those places cut, left out.
    cut_steps: &'a [platoon_recording::DroppedStep],
    /// How to get a finished copy of a truncated file.
    recover: Option<String>,
    identity: RunIdentity,
    steps: u64,
    first_step: Option<u64>,
    last_step: Option<u64>,
    dropped_step: Option<&'a platoon_recording::DroppedStep>,
    messages: u64,
    scenario: &'a str,
    controller: &'a str,
    mode: &'a str,
    followers: usize,
    seed: u64,
    dt: f64,
    e_xy_mae_cm: f64,
    e_theta_mae_deg: f64,
    e_xy_rmse_cm: f64,
    e_theta_rmse_deg: f64,
    deadline_misses: u64,
    collisions: u64,
    min_gap_m: Option<f64>,
    /// Every recorded event, in step order.
    events: &'a [Event],
    /// The notable ones, as lines.
    event_lines: Vec<String>,
    /// The metrics as the run computes them (`details` of the run's metrics JSON).
    details: &'a RunMetrics,
    /// The topics the recording thins: topic -> every N-th message kept (0: none).
    thinned: &'a std::collections::BTreeMap<String, u32>,
    /// The metrics the file cannot give back, and why (they are null above).
    not_recomputed: &'a [String],
    /// What each program of the user's own wrote on its stderr (`/log`).
    own_program_logs: &'a [OwnProgramLog],
}

/// `platoon inspect FILE.mcap [--json]`.
pub fn run(args: &InspectArgs) -> Result<(), CliError> {
    let r = inspect_file(&args.file, None)?;
    let id = RunIdentity::of(&r.identity);
    let m = &r.metrics;
    let scan = &r.info.scan;
    let broke = scan.broke.as_ref();
    if args.json {
        let j = InspectJson {
            file: args.file.display().to_string(),
            truncated: scan.truncated(),
            corrupt: scan.corrupt(),
            broke,
            skipped: &scan.skipped,
            cut_steps: &r.replayed.cut,
            recover: scan
                .damaged()
                .then(|| format!("platoon recover {}", args.file.display())),
            steps: r.replayed.steps,
            first_step: r.replayed.first_step,
            last_step: r.replayed.last_step,
            dropped_step: r.replayed.dropped.as_ref(),
            messages: r.info.messages,
            scenario: &id.scenario,
            controller: &id.controller,
            mode: &id.mode,
            followers: id.followers,
            seed: id.seed,
            dt: id.dt,
            e_xy_mae_cm: m.e_xy_mae_cm,
            e_theta_mae_deg: m.e_theta_mae_deg,
            e_xy_rmse_cm: m.e_xy_rmse_cm,
            e_theta_rmse_deg: m.e_theta_rmse_deg,
            deadline_misses: m.deadline_misses,
            collisions: m.collisions,
            min_gap_m: m.min_gap_m,
            events: &r.events,
            event_lines: r.notable.iter().map(event_line).collect(),
            details: m,
            thinned: &r.thinned,
            not_recomputed: &r.not_recomputed,
            own_program_logs: &r.own_program_logs,
            identity: id.clone(),
        };
        let text = serde_json::to_string_pretty(&j).expect("inspect serializes") + "\n";
        crate::console::out(&text).map_err(InspectError::Stdout)?;
    } else {
        crate::console::out(&inspect_text(&args.file, &r, &id)).map_err(InspectError::Stdout)?;
    }
    if scan.damaged() {
        return Err(InspectError::Damaged {
            file: args.file.clone(),
            scan: Box::new(scan.clone()),
        }
        .into());
    }
    Ok(())
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "-".to_string(), |x| format!("{x:.digits$}"))
}

fn inspect_text(file: &Path, r: &Inspection, id: &RunIdentity) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "file:         {}", file.display());
    let _ = writeln!(s, "status:       {}", status_line(&r.info));
    id.lines(&mut s);
    own_programs_text(&mut s, r);
    let p = &r.replayed;
    let _ = writeln!(
        s,
        "steps:        {} recorded{}",
        p.steps,
        match (p.first_step, p.last_step) {
            (Some(a), Some(b)) => format!(" (steps {a} to {b})"),
            _ => String::new(),
        }
    );
    if let Some(d) = &p.dropped {
        let _ = writeln!(
            s,
            "              step {} is cut by the break ({} of its messages are there) and left out",
            d.step, d.messages
        );
    }
    for d in &p.cut {
        let _ = writeln!(
            s,
            "              step {} is cut by a damaged place ({} of its messages are there) and left out",
            d.step, d.messages
        );
    }

    // The story: every event but the routine ones, in step order; those counted.
    let routine = |e: &Event| {
        matches!(
            e.detail,
            EventDetail::DeadlineMiss {}
                | EventDetail::ProcessStart { .. }
                | EventDetail::Announce { .. }
        )
    };
    let count = |f: fn(&EventDetail) -> bool| r.events.iter().filter(|e| f(&e.detail)).count();
    let told: Vec<&Event> = r.events.iter().filter(|e| !routine(e)).collect();
    let _ = writeln!(
        s,
        "events:       {} ({} process starts, {} announcements, {} deadline misses)",
        r.events.len(),
        count(|d| matches!(d, EventDetail::ProcessStart { .. })),
        count(|d| matches!(d, EventDetail::Announce { .. })),
        count(|d| matches!(d, EventDetail::DeadlineMiss {})),
    );
    const SHOWN: usize = 200;
    for e in told.iter().take(SHOWN) {
        let _ = writeln!(s, "  {}", event_line(e));
    }
    if told.len() > SHOWN {
        let _ = writeln!(
            s,
            "  ... and {} more (`--json` lists every event)",
            told.len() - SHOWN
        );
    }
    if !r.thinned.is_empty() {
        let _ = writeln!(
            s,
            "left out:     {}",
            crate::report::thinned_line(&r.thinned)
        );
    }
    for why in &r.not_recomputed {
        let _ = writeln!(s, "not recomputed: {why}");
    }
    let truth_whole = !r.thinned.contains_key(platoon_model::topics::mcap::TRUTH);
    if truth_whole {
        let _ = write!(s, "{}", metrics_text(&r.identity.scenario, &r.metrics));
    }
    s
}

/// The metrics of a run as a table.
fn metrics_text(scenario: &Scenario, m: &RunMetrics) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "metrics, recomputed from /plant/truth and the observer topics ({} steps):",
        m.steps
    );
    eq41_table(
        &mut s,
        [m.e_xy_mae_cm, m.e_xy_rmse_cm],
        [m.e_theta_mae_deg, m.e_theta_rmse_deg],
    );
    let end_t = m.steps as f64 * scenario.time.dt;
    if m.steps < scenario.time.steps() {
        let _ = writeln!(
            s,
            "ENDED EARLY: {} of {} steps recorded (t = {end_t:.3} of {} s); every metric covers [0, {end_t:.3}] s only",
            m.steps,
            scenario.time.steps(),
            scenario.time.duration
        );
    }
    settled_line(&mut s, m, end_t);
    vehicle_table(&mut s, scenario, m, end_t);
    if let Some(o) = &m.observer {
        observer_table(&mut s, scenario, scenario.controller.kind, o, end_t);
    }
    let _ = writeln!(
        s,
        "collisions {}, smallest gap {} m, deadline misses {}, detections {}",
        m.collisions,
        opt(m.min_gap_m, 3),
        m.deadline_misses,
        m.detections.len()
    );
    s
}
