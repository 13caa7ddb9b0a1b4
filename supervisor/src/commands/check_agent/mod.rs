//! `platoon check-agent COMMAND [--vehicle N] [--json]`: a conformance kit for a vehicle program
//! of the user's own, the line a user puts in their own CI. The program drives one vehicle of
//! the paper's scenario in a few lockstep process runs ([`cases`]): a straight road and the
//! paper's curves among `proposed` neighbours, the curves among `follow` neighbours, with V2V
//! loss and with beacons one step late. Each run is recorded to a scratch file and played back
//! to a [`Conformance`] sink; the protocol checks (joins, answers every step, ids and steps,
//! finite values, beacons consistent with its sensor samples, a clean exit) look at every run,
//! each closed-loop check at its own. A table (or `--json`) says per check pass or fail, the
//! value measured and why it failed; the command exits 0 only if every check passes, 1 if one
//! fails, 2 on bad input. docs/own-vehicle.md, "Check it", says what each check means.

mod cases;
mod conformance;

use self::cases::{cases, Case};
use self::conformance::{Conformance, ERRORS_TOLERANCE_M};
use crate::args::{Mode, ScenarioArgs};
use crate::console::note;
use crate::error::CliError;
use crate::event_line::event_line;
use crate::measure::{process_report, MetricsReport};
use crate::runtime::{run_processes, AgentEnd, AgentStartFailure, ProcessRun, RuntimeError};
use clap::Args;
use platoon_model::{signal_name, Detection, EventDetail, Scenario, ScenarioError};
use platoon_recording::{read_recording, replay_parts, FileInfo, RecordingPlan};
use serde::Serialize;
use std::fmt::Write;
use std::path::{Path, PathBuf};

#[derive(Debug, Args)]
pub struct CheckAgentArgs {
    /// The program to check, as `--agent` takes it (split like a shell would, run without
    /// one), e.g. `"python3 examples/c3.py"`.
    #[arg(value_name = "COMMAND")]
    pub command: String,
    /// The vehicle it drives (0 = the leader).
    #[arg(long, default_value_t = 3)]
    pub vehicle: usize,
    /// Scenario TOML file the runs start from [default: the paper's scenario, built in].
    #[arg(long, value_name = "FILE.toml")]
    pub scenario: Option<PathBuf>,
    /// Override a scenario key of every run: `key.path=value` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Simulated time of each run [s] [default: the scenario's, 20 s].
    #[arg(long)]
    pub duration: Option<f64>,
    /// The largest e_xy MAE of (41) of the vehicle [cm] that a closed-loop check accepts.
    #[arg(long, value_name = "CM", default_value_t = 10.0)]
    pub max_error_cm: f64,
    /// Print JSON instead of the table (for machines).
    #[arg(long)]
    pub json: bool,
}

/// What one run of a case gave.
enum Ran {
    /// The program did not join (it is named with its stderr).
    NotJoined(AgentStartFailure),
    /// The run failed otherwise (a recording the agent's records broke, for one).
    Failed(String),
    /// The run went to its end.
    Done {
        report: Box<MetricsReport>,
        end: Option<AgentEnd>,
        conformance: Box<Conformance>,
    },
}

struct CaseRun {
    case: Case,
    ran: Ran,
}

/// A check's outcome, as the table and the JSON show it.
#[derive(Debug, Clone, Serialize)]
pub struct CheckResult {
    pub check: String,
    /// `protocol` or `closed_loop`.
    pub kind: &'static str,
    pub passed: bool,
    /// What was measured, in words with units.
    pub measured: String,
    /// Why it failed (`None` when it passed).
    pub why: Option<String>,
}

/// `--json`.
#[derive(Debug, Serialize)]
struct Report<'a> {
    command: &'a str,
    vehicle: usize,
    scenario: &'a str,
    duration_s: f64,
    passed: bool,
    checks: &'a [CheckResult],
    /// The last lines of the program's stderr in the first run where it failed.
    stderr_tail: &'a [String],
}

/// `platoon check-agent`.
pub fn run(args: CheckAgentArgs) -> Result<(), CliError> {
    let base = base_scenario(&args)?;
    if args.max_error_cm.is_nan() || args.max_error_cm <= 0.0 {
        return Err(ScenarioError::Override {
            origin: "--max-error-cm".into(),
            message: format!(
                "expected a positive number of centimetres, got {}",
                args.max_error_cm
            ),
        }
        .into());
    }
    let mut checked = base.clone();
    crate::agent_programs::add_agent_args(
        &mut checked,
        &[format!("{}={}", args.vehicle, args.command)],
        Mode::Lockstep,
    )?;
    let cases = cases(&checked, args.vehicle)?;
    crate::signals::install_stop_handlers();
    // the runs' recordings, removed with it at the end
    let scratch = crate::outputs::ScratchDir::new("check-agent")?;
    if !args.json {
        note!(
            "platoon check-agent: `{}` as vehicle {} of {} ({} followers), {} lockstep runs of {} s",
            args.command,
            args.vehicle,
            base.name,
            base.platoon.followers,
            cases.len(),
            base.time.duration
        );
    }
    let case_names: Vec<&str> = cases.iter().map(|c| c.name).collect();
    let mut runs: Vec<CaseRun> = Vec::new();
    for (n, case) in cases.into_iter().enumerate() {
        let ran = run_case(
            &case,
            args.vehicle,
            &scratch.path.join(format!("run-{n}.mcap")),
        )?;
        let never_joined = matches!(ran, Ran::NotJoined(_));
        if !args.json {
            note!("platoon check-agent: {}: {}", case.name, ran_line(&ran));
        }
        runs.push(CaseRun { case, ran });
        if never_joined {
            // it will not join the others either
            break;
        }
    }
    let checks = evaluate(
        &runs,
        &case_names,
        args.vehicle,
        args.max_error_cm,
        base.look_ahead_of(args.vehicle),
    );
    let tail = stderr_tail(&runs, args.vehicle);
    let passed = checks.iter().all(|c| c.passed);
    if args.json {
        let report = Report {
            command: &args.command,
            vehicle: args.vehicle,
            scenario: &base.name,
            duration_s: base.time.duration,
            passed,
            checks: &checks,
            stderr_tail: &tail,
        };
        let text = serde_json::to_string_pretty(&report).expect("the report serializes") + "\n";
        crate::console::out(&text).map_err(CliError::Stdout)?;
    } else {
        crate::console::out(&table(&checks, &tail)).map_err(CliError::Stdout)?;
    }
    if passed {
        Ok(())
    } else {
        Err(CliError::ChecksFailed {
            failed: checks
                .iter()
                .filter(|c| !c.passed)
                .map(|c| c.check.clone())
                .collect(),
            total: checks.len(),
        })
    }
}

/// The scenario every case starts from: the file (or the paper's), `--set`, `--duration`.
fn base_scenario(args: &CheckAgentArgs) -> Result<Scenario, ScenarioError> {
    ScenarioArgs {
        scenario: args.scenario.clone(),
        duration: args.duration,
        set: args.set.clone(),
        ..ScenarioArgs::default()
    }
    .resolve()
}

/// Runs `case` recorded to `mcap` and plays the recording back to the conformance sink of
/// `vehicle`. A stop signal ends the command (exit 128 + signal).
fn run_case(case: &Case, vehicle: usize, mcap: &Path) -> Result<Ran, CliError> {
    let s = &case.scenario;
    let spec = ProcessRun {
        // the table names a failure with the last lines of the program's stderr
        echo_warnings: false,
        ..ProcessRun::quiet_lockstep(s, RecordingPlan::to_file(mcap.to_path_buf()))
    };
    let out = match run_processes(s, &spec) {
        Ok(out) => out,
        Err(RuntimeError::AgentsFailedBeforeStart(mut failed)) => {
            return Ok(match failed.iter().position(|f| f.vehicle == vehicle) {
                Some(i) => Ran::NotJoined(failed.swap_remove(i)),
                None => Ran::Failed(RuntimeError::AgentsFailedBeforeStart(failed).to_string()),
            })
        }
        Err(e) => return Ok(Ran::Failed(e.to_string())),
    };
    if let Some(sig) = out.interrupted {
        return Err(CliError::Interrupted(sig));
    }
    let end = out.agent_ends.get(vehicle).copied().flatten();
    let report = process_report(s, Mode::Lockstep, out);
    let mut conformance = Conformance::new(vehicle, s.look_ahead_of(vehicle));
    let replayed = read_recording(mcap)
        .map_err(|e| e.to_string())
        .and_then(|recording| {
            let info = FileInfo::of_recording(&recording);
            replay_parts(&recording.bytes(), &info, &mut [&mut conformance])
                .map_err(|e| e.to_string())
        });
    let _ = std::fs::remove_file(mcap);
    if let Err(e) = replayed {
        return Ok(Ran::Failed(format!(
            "its recording cannot be played back: {e}"
        )));
    }
    Ok(Ran::Done {
        report: Box::new(report),
        end,
        conformance: Box::new(conformance),
    })
}

/// One line of progress for a run.
fn ran_line(ran: &Ran) -> String {
    match ran {
        Ran::NotJoined(f) => format!(
            "did not join ({})",
            f.exited.map_or("silent".to_string(), |c| c.to_string())
        ),
        Ran::Failed(e) => format!("failed: {e}"),
        Ran::Done { report, .. } => format!(
            "{}, {} collisions, platoon e_xy MAE {:.2} cm, {:.0} steps/s",
            report.end, report.collisions, report.e_xy_mae_cm, report.steps_per_s
        ),
    }
}

/// The runs that went to their end, with their case.
fn done(
    runs: &[CaseRun],
) -> impl Iterator<Item = (&Case, &MetricsReport, &Option<AgentEnd>, &Conformance)> {
    runs.iter().filter_map(|r| match &r.ran {
        Ran::Done {
            report,
            end,
            conformance,
        } => Some((&r.case, report.as_ref(), end, conformance.as_ref())),
        _ => None,
    })
}

/// The detections (`fault_detected` events) of `vehicle` in `report`, with their step.
fn detections(
    report: &MetricsReport,
    vehicle: usize,
) -> impl Iterator<Item = (u64, f64, &Detection)> {
    report
        .fault_events
        .iter()
        .filter_map(move |e| match &e.detail {
            EventDetail::FaultDetected { detection } if e.vehicle == Some(vehicle as u32) => {
                Some((e.step, e.t, detection))
            }
            _ => None,
        })
}

/// The last line its program wrote on stderr in `report`'s run, for a `why`.
fn last_stderr_line(report: &MetricsReport, vehicle: usize) -> String {
    report
        .failed_vehicles
        .iter()
        .find(|f| f.vehicle as usize == vehicle)
        .and_then(|f| f.stderr_tail.last())
        .map(|l| format!("; its stderr ends: {l}"))
        .unwrap_or_default()
}

/// Every check, from the runs of `cases` (those after a run it did not join were not run).
fn evaluate(
    runs: &[CaseRun],
    cases: &[&str],
    vehicle: usize,
    max_error_cm: f64,
    look_ahead: f64,
) -> Vec<CheckResult> {
    if let Some(not_joined) = runs.iter().find_map(|r| match &r.ran {
        Ran::NotJoined(f) => Some((r.case.name, f)),
        _ => None,
    }) {
        return never_joined(not_joined, cases);
    }
    let mut out = vec![
        protocol(
            "joins in time",
            true,
            format!("joined all {} runs", done(runs).count()),
            None,
        ),
        answers_every_step(runs, vehicle),
        ids_and_steps(runs, vehicle),
        finite_values(runs, vehicle),
        beacons_consistent(runs, look_ahead),
        clean_exit(runs, vehicle),
    ];
    // the closed loop, one check per case
    for r in runs {
        out.push(closed_loop(r, vehicle, max_error_cm));
    }
    out
}

/// A protocol check's result (`why` only when it failed).
fn protocol(check: &str, passed: bool, measured: String, why: Option<String>) -> CheckResult {
    CheckResult {
        check: check.to_string(),
        kind: "protocol",
        passed,
        measured,
        why: if passed { None } else { why },
    }
}

/// The checks of a program that did not join the run of `case`: that one fails, naming the
/// failure, and every other fails as not run.
fn never_joined((case, f): (&str, &AgentStartFailure), cases: &[&str]) -> Vec<CheckResult> {
    let not_run = || Some("not run: the program never joined".to_string());
    let mut out = vec![protocol(
        "joins in time",
        false,
        "did not join".into(),
        Some(format!("{case}: {f}").replace('\n', " ")),
    )];
    for name in [
        "answers every step",
        "ids and steps",
        "finite values",
        "beacon consistent with its sensor",
        "clean exit",
    ] {
        out.push(protocol(name, false, "-".into(), not_run()));
    }
    for name in cases {
        out.push(CheckResult {
            check: name.to_string(),
            kind: "closed_loop",
            passed: false,
            measured: "-".into(),
            why: not_run(),
        });
    }
    out
}

/// Answers every step: no exit, stop or timeout detected, every step's control in time.
fn answers_every_step(runs: &[CaseRun], vehicle: usize) -> CheckResult {
    let (answered, steps) =
        done(runs).fold((0, 0), |(a, s), (_, _, _, c)| (a + c.answered, s + c.steps));
    let silent = done(runs).find_map(|(case, report, _, _)| {
        detections(report, vehicle)
            .find(|(_, _, d)| {
                matches!(
                    d,
                    Detection::Exited { .. }
                        | Detection::Stopped { .. }
                        | Detection::Timeout { .. }
                )
            })
            .map(|(k, t, d)| {
                format!(
                    "{}: at step {k} ({t:.3} s) {d}{}",
                    case.name,
                    last_stderr_line(report, vehicle)
                )
            })
    });
    protocol(
        "answers every step",
        silent.is_none() && answered == steps,
        format!("{answered} of {steps} steps answered in time"),
        silent.or_else(|| Some(format!("{} steps unanswered", steps - answered))),
    )
}

/// Ids and steps right: no control for another step or vehicle, and no run that failed
/// otherwise (its recording broken by the agent's records).
fn ids_and_steps(runs: &[CaseRun], vehicle: usize) -> CheckResult {
    let failed_runs: Vec<String> = runs
        .iter()
        .filter_map(|r| match &r.ran {
            Ran::Failed(e) => Some(format!("{}: {e}", r.case.name)),
            _ => None,
        })
        .collect();
    let wrong = done(runs).find_map(|(case, report, _, _)| {
        detections(report, vehicle)
            .find(|(_, _, d)| {
                matches!(
                    d,
                    Detection::WrongStep { .. } | Detection::WrongVehicle { .. }
                )
            })
            .map(|(k, t, d)| format!("{}: at step {k} ({t:.3} s) {d}", case.name))
    });
    protocol(
        "ids and steps",
        wrong.is_none() && failed_runs.is_empty(),
        if wrong.is_none() {
            format!("every control for its step and vehicle {vehicle}")
        } else {
            "a control for another step or vehicle".into()
        },
        wrong.or_else(|| failed_runs.first().cloned()),
    )
}

/// Finite values within the actuator limits: no control the plant refused.
fn finite_values(runs: &[CaseRun], vehicle: usize) -> CheckResult {
    let (max_u, max_omega) = done(runs).fold((0.0f64, 0.0f64), |(u, w), (_, _, _, c)| {
        (u.max(c.max_abs_u), w.max(c.max_abs_omega))
    });
    let invalid = done(runs).find_map(|(case, report, _, _)| {
        detections(report, vehicle)
            .find(|(_, _, d)| matches!(d, Detection::InvalidControl { .. }))
            .map(|(k, t, d)| format!("{}: at step {k} ({t:.3} s) {d}", case.name))
    });
    protocol(
        "finite values",
        invalid.is_none(),
        format!("largest |u| {max_u:.3} m/s^2, |omega| {max_omega:.3} rad/s"),
        invalid,
    )
}

/// Beacons consistent with the sensor samples of their steps.
fn beacons_consistent(runs: &[CaseRun], look_ahead: f64) -> CheckResult {
    let recorded: u64 = done(runs).map(|(_, _, _, c)| c.recorded).sum();
    let declared: u64 = done(runs).map(|(_, _, _, c)| c.declared).sum();
    let checked: u64 = done(runs).map(|(_, _, _, c)| c.errors_checked).sum();
    let deviation = done(runs).fold(0.0f64, |m, (_, _, _, c)| m.max(c.max_errors_deviation_m));
    let disagreement = done(runs).find_map(|(case, _, _, c)| {
        c.first_disagreement.as_ref().map(|d| {
            format!(
                "{}: at step {}, {} ({} beacons disagree)",
                case.name, d.step, d.what, c.disagreements
            )
        })
    });
    let measured = if declared == 0 {
        format!("{recorded} beacons: step, vehicle, v as sensed (coupled law not declared: (3) not checked)")
    } else {
        format!(
            "{recorded} beacons: step, vehicle, v as sensed; (3) within {deviation:.1e} m in {checked} (l = {look_ahead} m, tolerance {ERRORS_TOLERANCE_M:.0e} m)"
        )
    };
    protocol(
        "beacon consistent with its sensor",
        disagreement.is_none() && recorded > 0,
        measured,
        disagreement.or_else(|| {
            Some("it published no AgentRecord (Python run(record=False)?): its beacons cannot be checked".into())
        }),
    )
}

/// A clean exit after the Stop, in every run.
fn clean_exit(runs: &[CaseRun], vehicle: usize) -> CheckResult {
    let joined = done(runs).count();
    let unclean = done(runs).find_map(|(case, report, end, _)| {
        let early = detections(report, vehicle).find_map(|(k, t, d)| match d {
            Detection::Exited { .. } => Some((k, t)),
            _ => None,
        });
        match (early, end) {
            (Some((k, t)), _) => Some(format!(
                "{}: its process ended before the run did, at step {k} ({t:.3} s){}",
                case.name,
                end.as_ref()
                    .map_or(String::new(), |e| format!(": it {}", e.cause))
            )),
            (None, Some(e)) if e.is_clean() => None,
            (
                None,
                Some(AgentEnd {
                    signalled: Some(sig),
                    ..
                }),
            ) => Some(format!(
                "{}: it did not exit within 2 s of the Stop (docs/AGENT-PROTOCOL.md, 5.4): the supervisor ended it with {}",
                case.name,
                signal_name(*sig)
            )),
            (None, Some(e)) => Some(format!("{}: after the Stop its process {}", case.name, e.cause)),
            (None, None) => Some(format!("{}: no process of it was seen", case.name)),
        }
    });
    protocol(
        "clean exit",
        unclean.is_none(),
        if unclean.is_none() {
            format!("exit status 0 after the Stop in all {joined} runs")
        } else {
            "no clean exit".into()
        },
        unclean,
    )
}

/// The closed-loop check of one run: it completed, without a collision or a detection, with
/// the vehicle's e_xy MAE of (41) within `max_error_cm`.
fn closed_loop(r: &CaseRun, vehicle: usize, max_error_cm: f64) -> CheckResult {
    let result = |passed: bool, measured: String, why: Option<String>| CheckResult {
        check: r.case.name.to_string(),
        kind: "closed_loop",
        passed,
        measured,
        why: if passed { None } else { why },
    };
    let report = match &r.ran {
        Ran::Done { report, .. } => report,
        Ran::NotJoined(f) => return result(false, "-".into(), Some(f.to_string())),
        Ran::Failed(e) => return result(false, "-".into(), Some(e.clone())),
    };
    let mae = if vehicle == 0 {
        report.e_xy_mae_cm
    } else {
        report
            .details
            .vehicles
            .iter()
            .find(|m| m.id as usize == vehicle)
            .map_or(f64::NAN, |m| m.e_xy_mae_cm)
    };
    let gap = report
        .min_gap_m
        .map_or_else(|| "-".to_string(), |g| format!("{g:.2} m"));
    let measured = format!(
        "e_xy MAE {mae:.2} cm{}, min gap {gap}, {} collisions",
        if vehicle == 0 { " (followers)" } else { "" },
        report.collisions
    );
    let detection = report
        .fault_events
        .iter()
        .find(|e| matches!(e.detail, EventDetail::FaultDetected { .. }));
    let collision = report
        .fault_events
        .iter()
        .find(|e| matches!(e.detail, EventDetail::Collision { .. }));
    let why = if report.end != "completed" {
        let at = report
            .fault_events
            .iter()
            .find(|e| matches!(e.detail, EventDetail::Diverged {}))
            .map(|e| format!(" at step {} ({:.3} s)", e.step, e.t))
            .unwrap_or_default();
        Some(format!("the platoon {}{at}", report.end))
    } else if let Some(e) = detection {
        Some(event_line(e))
    } else if let Some(e) = collision {
        Some(format!(
            "{} collisions, the first: {}",
            report.collisions,
            event_line(e)
        ))
    } else if mae.is_nan() || mae > max_error_cm {
        Some(format!(
            "e_xy MAE {mae:.2} cm is above --max-error-cm {max_error_cm}"
        ))
    } else {
        None
    };
    result(why.is_none(), measured, why)
}

/// The last lines of the program's stderr in the first run it failed.
fn stderr_tail(runs: &[CaseRun], vehicle: usize) -> Vec<String> {
    runs.iter()
        .find_map(|r| match &r.ran {
            Ran::NotJoined(f) => Some(f.stderr.clone()),
            Ran::Done { report, .. } => report
                .failed_vehicles
                .iter()
                .find(|f| f.vehicle as usize == vehicle)
                .map(|f| f.stderr_tail.clone()),
            Ran::Failed(_) => None,
        })
        .unwrap_or_default()
}

/// The table: check, result, measured, why; the count; the stderr of a failure.
fn table(checks: &[CheckResult], tail: &[String]) -> String {
    let w = checks
        .iter()
        .map(|c| c.check.len())
        .max()
        .unwrap_or(5)
        .max(5);
    let m = checks
        .iter()
        .map(|c| c.measured.len())
        .max()
        .unwrap_or(8)
        .max(8);
    let mut s = format!(
        "{:<w$}  {:<6}  {:<m$}  why\n",
        "check", "result", "measured"
    );
    for c in checks {
        let line = format!(
            "{:<w$}  {:<6}  {:<m$}  {}",
            c.check,
            if c.passed { "pass" } else { "FAIL" },
            c.measured,
            c.why.as_deref().unwrap_or("")
        );
        let _ = writeln!(s, "{}", line.trim_end());
    }
    let passed = checks.iter().filter(|c| c.passed).count();
    let _ = writeln!(s, "{passed} of {} checks passed", checks.len());
    if !tail.is_empty() {
        let _ = writeln!(s, "the last lines of its stderr (the first run it failed):");
        for l in tail {
            let _ = writeln!(s, "    {l}");
        }
    }
    s
}
