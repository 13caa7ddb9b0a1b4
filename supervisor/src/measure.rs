//! Running a scenario and measuring it: the metrics JSON of a run ([`MetricsReport`], whose
//! keys are a contract), gathered from a fused run ([`run_fused_recorded`]) or from the outcome
//! of a process run ([`process_report`]).

use crate::args::Mode;
use crate::error::CliError;
use crate::event_line::event_line;
use crate::fused::{diverged_event, run_fused, FusedEnd};
use crate::live::LiveServer;
use crate::runtime::{run_processes, Pacing, ProcessOutcome, ProcessRun, StreamCount, Unscheduled};
use platoon_analysis::{MetricsAccumulator, RunMetrics};
use platoon_model::sink::{Fanout, NotableEvents, StepSink};
use platoon_model::{to_step, ControllerKind, EndReason, Event, EventDetail, FaultSpec, Scenario};
use platoon_recording::{RecordSummary, Recorder};
use serde::Serialize;
use std::path::PathBuf;
use std::time::Instant;

/// A scheduled fault as the metrics JSON reports it.
#[derive(Debug, Clone, Serialize)]
pub struct FaultReport {
    #[serde(flatten)]
    pub spec: FaultSpec,
    /// The step at which it acts.
    pub step: u64,
    /// A line for people.
    pub description: String,
    /// Its `fault_applied` event was seen (false when the run ended before).
    pub applied: bool,
}

fn fault_reports(scenario: &Scenario, events: &[Event]) -> Vec<FaultReport> {
    scenario
        .faults
        .iter()
        .enumerate()
        .map(|(i, f)| FaultReport {
            spec: f.clone(),
            step: to_step(f.start(), scenario.time.dt),
            description: f.describe(),
            applied: events
                .iter()
                .any(|e| matches!(e.detail, EventDetail::FaultApplied { index, .. } if index == i)),
        })
        .collect()
}

/// The metrics JSON, whose keys are a contract (docs/paper.md, "Metrics"), plus the details of
/// [`RunMetrics`].
#[derive(Debug, Clone, Serialize)]
pub struct MetricsReport {
    pub scenario: String,
    pub controller: ControllerKind,
    pub mode: &'static str,
    pub followers: usize,
    pub seed: u64,
    pub steps: u64,
    pub dt: f64,
    pub look_ahead: f64,
    pub e_xy_mae_cm: f64,
    pub e_theta_mae_deg: f64,
    pub e_xy_rmse_cm: f64,
    pub e_theta_rmse_deg: f64,
    /// The four numbers of (41) over the samples from t = 5 s on (after the start-up
    /// transient).
    pub e_xy_mae_cm_from_5s: f64,
    pub e_theta_mae_deg_from_5s: f64,
    pub e_xy_rmse_cm_from_5s: f64,
    pub e_theta_rmse_deg_from_5s: f64,
    pub wall_s: f64,
    pub steps_per_s: f64,
    pub deadline_misses: u64,
    /// The plant's step latency (process runs), wall clock [us].
    pub step_latency: Option<platoon_analysis::StepLatencyMetrics>,
    /// The remote vehicles' Zenoh links (process runs with `--remote`), one per bridge: the
    /// round trip from a step's sample leaving the bridge to its control coming back,
    /// p50/p99/max, wall clock [us].
    pub link_round_trip: Vec<platoon_analysis::LinkRoundTrip>,
    /// CPU time of the supervisor process of a process run: collecting, recording (with its
    /// compression worker), supervising [s].
    pub supervisor_cpu_s: Option<f64>,
    /// One line per notable event (faults, detections, mode changes, collisions, the end).
    pub events: Vec<String>,
    pub diverged: bool,
    /// How the steps ended: `completed`, `diverged` or `stopped`.
    pub end: &'static str,
    /// The scheduled faults, what they are and when they acted.
    pub faults: Vec<FaultReport>,
    /// Smallest bumper-to-bumper gap between consecutive vehicles [m].
    pub min_gap_m: Option<f64>,
    pub collisions: u64,
    /// Faults nobody scheduled (process runs), with their cause.
    pub unscheduled: Vec<Unscheduled>,
    /// The notable events as recorded (structured).
    pub fault_events: Vec<Event>,
    /// Published and recorded samples per stream (process runs).
    pub streams: Vec<StreamCount>,
    /// The finished recording, if the run recorded.
    pub recording: Option<RecordSummary>,
    /// The vehicles that failed in a way nobody scheduled (process runs), one each: what the
    /// summary ends with, and why the run exits 3.
    pub failed_vehicles: Vec<FailedVehicle>,
    pub details: RunMetrics,
}

/// A vehicle whose agent failed in a way nobody scheduled (it crashed, exited, was stopped or
/// killed from outside, timed out, or sent controls the plant refused), as the run's summary
/// shows it.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct FailedVehicle {
    pub vehicle: u32,
    /// Its program: the command line of a program of the user's own, else `built-in`.
    pub program: String,
    /// A program of the user's own (`--agent`, `[[agents]]`).
    pub external: bool,
    /// Where the first detection was.
    pub step: u64,
    pub t: f64,
    /// The first detection, in words.
    pub cause: String,
    /// How many detections the vehicle had in all.
    pub detections: usize,
    /// The last lines of its agent's stderr (its traceback).
    pub stderr_tail: Vec<String>,
}

/// One [`FailedVehicle`] per vehicle that had a detection (`fault_detected` event), in the
/// order of their first detections.
fn failed_vehicles(
    scenario: &Scenario,
    events: &[Event],
    agent_stderr: &[Vec<String>],
) -> Vec<FailedVehicle> {
    let mut out: Vec<FailedVehicle> = Vec::new();
    for e in events {
        let (EventDetail::FaultDetected { detection }, Some(v)) = (&e.detail, e.vehicle) else {
            continue;
        };
        if let Some(f) = out.iter_mut().find(|f| f.vehicle == v) {
            f.detections += 1;
            continue;
        }
        let command = scenario.agent_command(v as usize);
        out.push(FailedVehicle {
            vehicle: v,
            program: command.map_or_else(
                || format!("built-in ({})", scenario.controller_of(v as usize)),
                |c| c.join(" "),
            ),
            external: command.is_some(),
            step: e.step,
            t: e.t,
            cause: detection.to_string(),
            detections: 1,
            stderr_tail: agent_stderr.get(v as usize).cloned().unwrap_or_default(),
        });
    }
    out
}

impl MetricsReport {
    /// The report of a run of `scenario` in `mode`.
    #[allow(clippy::too_many_arguments)]
    fn new(
        scenario: &Scenario,
        mode: Mode,
        details: RunMetrics,
        end: EndReason,
        wall_s: f64,
        notable: Vec<Event>,
        recording: Option<RecordSummary>,
        unscheduled: Vec<Unscheduled>,
        streams: Vec<StreamCount>,
    ) -> MetricsReport {
        let events = notable.iter().map(event_line).collect();
        MetricsReport {
            scenario: scenario.name.clone(),
            controller: scenario.controller.kind,
            mode: mode.name(),
            followers: scenario.platoon.followers,
            seed: scenario.seed,
            steps: details.steps,
            dt: scenario.time.dt,
            look_ahead: scenario.platoon.look_ahead,
            e_xy_mae_cm: details.e_xy_mae_cm,
            e_theta_mae_deg: details.e_theta_mae_deg,
            e_xy_rmse_cm: details.e_xy_rmse_cm,
            e_theta_rmse_deg: details.e_theta_rmse_deg,
            e_xy_mae_cm_from_5s: details.e_xy_mae_cm_from_5s,
            e_theta_mae_deg_from_5s: details.e_theta_mae_deg_from_5s,
            e_xy_rmse_cm_from_5s: details.e_xy_rmse_cm_from_5s,
            e_theta_rmse_deg_from_5s: details.e_theta_rmse_deg_from_5s,
            wall_s,
            steps_per_s: details.steps as f64 / wall_s.max(1e-9),
            deadline_misses: details.deadline_misses,
            step_latency: details.step_latency,
            link_round_trip: details.link_round_trip.clone(),
            supervisor_cpu_s: None,
            events,
            diverged: end == EndReason::Diverged || !details.finite,
            end: match end {
                EndReason::Completed => "completed",
                EndReason::Diverged => "diverged",
                EndReason::Stopped => "stopped",
            },
            faults: fault_reports(scenario, &notable),
            min_gap_m: details.min_gap_m,
            collisions: details.collisions,
            unscheduled,
            fault_events: notable,
            streams,
            recording,
            failed_vehicles: Vec::new(),
            details,
        }
    }
}

/// Runs `scenario` fused and gathers its metrics.
pub fn run_and_measure(scenario: &Scenario) -> MetricsReport {
    run_fused_recorded(scenario, None, || false).expect("no recorder, no recording error")
}

/// Runs `scenario` fused, recording to `recorder` if given, and gathers its metrics; `stop`
/// is asked between steps whether to end early.
pub fn run_fused_recorded(
    scenario: &Scenario,
    recorder: Option<Recorder>,
    stop: impl FnMut() -> bool,
) -> Result<MetricsReport, CliError> {
    run_fused_measured(scenario, recorder, None, stop)
}

/// [`run_fused_recorded`], the steps and events also to `extra` (the curves of `compare`).
pub(crate) fn run_fused_measured(
    scenario: &Scenario,
    mut recorder: Option<Recorder>,
    extra: Option<&mut dyn StepSink>,
    stop: impl FnMut() -> bool,
) -> Result<MetricsReport, CliError> {
    let started = Instant::now();
    let mut metrics = MetricsAccumulator::new(scenario);
    let mut notable = NotableEvents::default();
    let end = {
        let mut sinks: Vec<&mut dyn StepSink> = vec![&mut metrics, &mut notable];
        if let Some(r) = recorder.as_mut() {
            sinks.push(r);
        }
        if let Some(e) = extra {
            sinks.push(e);
        }
        let mut fanout = Fanout::new(scenario, sinks);
        let end = run_fused(scenario, &mut fanout, stop).map_err(CliError::Recording)?;
        if let FusedEnd::Diverged { step, t } = end {
            fanout
                .event(&diverged_event(step, t))
                .map_err(CliError::Recording)?;
        }
        end
    };
    let recording = match recorder {
        Some(r) => r.finish()?,
        None => None,
    };
    let wall_s = started.elapsed().as_secs_f64();
    let end = match end {
        FusedEnd::Completed { .. } => EndReason::Completed,
        FusedEnd::Diverged { .. } => EndReason::Diverged,
        FusedEnd::Stopped { .. } => EndReason::Stopped,
    };
    Ok(MetricsReport::new(
        scenario,
        Mode::Fused,
        metrics.finish(),
        end,
        wall_s,
        notable.0,
        recording,
        Vec::new(),
        Vec::new(),
    ))
}

/// The report of a process run of `scenario` in `mode`.
pub(crate) fn process_report(
    scenario: &Scenario,
    mode: Mode,
    out: ProcessOutcome,
) -> MetricsReport {
    let end = match (out.end, out.interrupted) {
        (Some(e), _) => e,
        (None, Some(_)) => EndReason::Stopped,
        (None, None) => EndReason::Completed,
    };
    let supervisor_cpu_s = out.supervisor_cpu_s;
    let mut report = MetricsReport::new(
        scenario,
        mode,
        out.metrics,
        end,
        out.wall_s,
        out.notable,
        out.recording,
        out.unscheduled,
        out.streams,
    );
    report.supervisor_cpu_s = Some(supervisor_cpu_s);
    report.failed_vehicles = failed_vehicles(scenario, &report.fault_events, &out.agent_stderr);
    // the metrics' `unscheduled` lists every failed vehicle, also one the plant detected (a
    // timeout, refused controls) whose process the supervisor saw nothing wrong with
    for f in &report.failed_vehicles {
        if !report
            .unscheduled
            .iter()
            .any(|u| u.vehicle == Some(f.vehicle as usize))
        {
            report.unscheduled.push(Unscheduled {
                process: if f.external {
                    format!("external-agent {}", f.vehicle)
                } else {
                    format!("vehicle-agent {}", f.vehicle)
                },
                vehicle: Some(f.vehicle as usize),
                what: f.cause.clone(),
            });
        }
    }
    report
}

/// The median and the spread of a measurement over the repetitions.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Stat {
    pub median: f64,
    pub min: f64,
    pub max: f64,
}

impl Stat {
    /// Of `values` (not empty).
    pub fn of(values: &[f64]) -> Stat {
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let n = v.len();
        let median = if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        };
        Stat {
            median,
            min: v[0],
            max: v[n - 1],
        }
    }
}

/// A process run of `s` for the benches: recorded to `record` (if any), the floor's agents
/// (`floor`: they answer at once), quiet; an interrupt is an error.
pub(crate) fn process_run(
    s: &Scenario,
    pacing: Pacing,
    record: Option<PathBuf>,
    floor: bool,
) -> Result<ProcessOutcome, CliError> {
    let recording = platoon_recording::RecordingPlan {
        path: record,
        ..Default::default()
    };
    process_run_live(s, pacing, recording, floor, None)
}

/// [`process_run`] recording as `recording` says, served to `live` as well.
pub(crate) fn process_run_live(
    s: &Scenario,
    pacing: Pacing,
    recording: platoon_recording::RecordingPlan,
    floor: bool,
    live: Option<std::sync::Arc<LiveServer>>,
) -> Result<ProcessOutcome, CliError> {
    let run = ProcessRun {
        pacing,
        recording,
        scenario_text: s.to_toml(),
        progress: false,
        echo_warnings: true,
        floor,
        agents_must_join: true,
        live,
    };
    let out = run_processes(s, &run)?;
    match out.interrupted {
        Some(sig) => Err(CliError::Interrupted(sig)),
        None => Ok(out),
    }
}

/// Steps per second of wall-clock time of a process run.
pub(crate) fn rate(o: &ProcessOutcome) -> f64 {
    o.metrics.steps as f64 / o.wall_s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stat_is_the_median_and_the_range() {
        assert_eq!(
            Stat::of(&[3.0, 1.0, 2.0]),
            Stat {
                median: 2.0,
                min: 1.0,
                max: 3.0
            }
        );
        assert_eq!(Stat::of(&[4.0, 1.0]).median, 2.5);
        assert_eq!(Stat::of(&[7.0]).min, 7.0);
    }
}
