//! `platoon sweep`: a grid of runs over scenario keys, controllers, seeds and faults, run in
//! parallel on every core: fused, or, with programs of the user's own (`--agent`,
//! `[[agents]]`), as lockstep runs of processes.
//!
//! The grid is the product of every `--vary` key's values (the first key outermost), the
//! controllers and the seeds. Each point is the base scenario (file, `--set`, named options,
//! `--fault`) with the varied values applied last, as `--set` would apply them; the pseudo-key
//! `fault` varies a fault added to the run (`none` for no fault). Every point is resolved and
//! validated before the first run, so a bad value exits 2 without running anything. The runs
//! are fused (which equals lockstep bit for bit, faults included), spread over worker threads
//! that take the next run from a shared counter; each result goes to its grid index, so the
//! output does not depend on the thread count. With agent programs of the user's own, every
//! run is a lockstep run of processes (the program as its vehicle, the built-in agents the
//! others; each run in an iceoryx2 namespace of its own), `--jobs` at a time: its row is the
//! `platoon run` of its point. `--keep-recordings` keeps each run's MCAP as
//! `OUT/recordings/run-N.mcap`. The tables and plots are [`platoon_analysis::sweep_table`] and
//! [`platoon_analysis::sweep_plot`].
//!
//! A grid too big for one machine runs in parts (`shard`): `--list` numbers its runs,
//! `--runs A..B` or `--shard I/N` runs a part (on a cluster's scheduler: one job per part), and
//! `platoon sweep merge` joins the parts into the files the whole sweep writes.

mod grid;
mod shard;

pub use grid::{build_grid, parse_seeds, parse_vary, Job, Vary, FAULT_KEY, MAX_RUNS};
pub use shard::Selection;

use crate::agent_programs::{add_agent_args, AgentSpecError};
use crate::args::{parse_controller, Mode, ScenarioArgs};
use crate::console::note;
use crate::error::CliError;
use crate::measure::{process_report, run_fused_recorded, MetricsReport};
use crate::outputs::{self, write_atomically, Kind};
use crate::runtime::{run_processes, ProcessRun, RuntimeError};
use clap::{Args, Subcommand};
use grid::bad;
use platoon_analysis::sweep_plot::{plot_files, sweep_plots};
use platoon_analysis::sweep_table::{Sweep, SweepRow};
use platoon_model::{ControllerKind, EventDetail, Scenario, ScenarioError};
use platoon_recording::RecordingPlan;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct SweepArgs {
    #[command(subcommand)]
    pub command: Option<SweepCommand>,
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// A key and its values: `KEY=V1,V2,...` (TOML values, as `--set` takes them) or
    /// `KEY=START:STOP:STEP` (STOP included). Repeatable: the grid is the product, the first
    /// key is the x axis of the plots. `fault=SPEC;SPEC;...` varies a fault (`none`: no fault);
    /// `noise=on,off` and `disturbances=on,off` switch every noise / disturbance off or leave it.
    #[arg(long = "vary", value_name = "KEY=VALUES")]
    pub vary: Vec<String>,
    /// Run a program of your own as vehicle VEHICLE's agent in every run: `VEHICLE=COMMAND`,
    /// e.g. `--agent '3=python3 examples/follow.py'` (repeatable; added to the scenario's
    /// `[[agents]]`, as `platoon run --agent`). The runs are then lockstep runs of processes,
    /// `--jobs` at a time; each row is the `platoon run` of its point.
    #[arg(long = "agent", value_name = "VEHICLE=COMMAND")]
    pub agent: Vec<String>,
    /// Keep each run's MCAP recording, as OUT/recordings/run-N.mcap (N: the run's number).
    #[arg(long)]
    pub keep_recordings: bool,
    /// Comma-separated methods, of `proposed`, `c1`, `c2`, `c3` and `follow` [default: the
    /// scenario's].
    #[arg(long, value_name = "METHOD,...", value_delimiter = ',', value_parser = parse_controller,
          conflicts_with = "controller")]
    pub controllers: Vec<ControllerKind>,
    /// Seeds `A..B` (both included) or one seed [default: the scenario's].
    #[arg(long, value_name = "A..B", conflicts_with = "seed")]
    pub seeds: Option<String>,
    /// Directory for sweep.csv, sweep.json, summary.md and the plots (created if missing).
    #[arg(long, value_name = "DIR", required_unless_present = "list")]
    pub out: Option<PathBuf>,
    /// Print the grid, one line per run with its number (run, controller, seed, the varied
    /// keys; tab-separated), and run nothing.
    #[arg(long, conflicts_with_all = ["runs", "shard"])]
    pub list: bool,
    /// Run only runs A to B of the grid (both included; `--list` numbers them): a part for
    /// `platoon sweep merge`.
    #[arg(long, value_name = "A..B", conflicts_with = "shard")]
    pub runs: Option<String>,
    /// Run only every N-th run of the grid from run I (I from 0 to N - 1): part I of N, e.g.
    /// `--shard $SLURM_ARRAY_TASK_ID/8`.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// Worker threads, or runs of processes at a time (with agent programs) [default: one per
    /// core].
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Replace existing outputs that platoon did not write.
    #[arg(long)]
    pub force: bool,
    #[arg(long)]
    pub quiet: bool,
}

#[derive(Debug, Subcommand)]
pub enum SweepCommand {
    /// Join the parts of one grid (`--runs`, `--shard`) into the files one whole sweep writes
    Merge(MergeArgs),
}

#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The parts' output directories (each with its sweep.json).
    #[arg(required = true, value_name = "DIR")]
    pub parts: Vec<PathBuf>,
    /// Directory for the whole sweep's sweep.csv, sweep.json, summary.md and plots.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Replace existing outputs that platoon did not write.
    #[arg(long)]
    pub force: bool,
    #[arg(long)]
    pub quiet: bool,
}

/// The sweep row of a run's metrics.
pub fn row_of(run: usize, params: Vec<String>, r: &MetricsReport) -> SweepRow {
    let v = &r.details.vehicles;
    let max = |f: &dyn Fn(&platoon_analysis::VehicleMetrics) -> Option<f64>| {
        v.iter().filter_map(f).fold(f64::NAN, f64::max)
    };
    let diverged_at_s = r
        .fault_events
        .iter()
        .find(|e| matches!(e.detail, EventDetail::Diverged {}))
        .map(|e| e.t);
    SweepRow {
        run,
        controller: r.controller.name().to_string(),
        seed: r.seed,
        params,
        diverged: r.diverged,
        diverged_at_s,
        unscheduled: r.failed_vehicles.len(),
        metrics: vec![
            r.e_xy_mae_cm,
            r.e_theta_mae_deg,
            r.e_xy_rmse_cm,
            r.e_theta_rmse_deg,
            r.e_xy_mae_cm_from_5s,
            r.e_theta_mae_deg_from_5s,
            r.e_xy_rmse_cm_from_5s,
            r.e_theta_rmse_deg_from_5s,
            max(&|m| Some(m.path_departure_cm)),
            max(&|m| {
                m.mesh_ratio_x
                    .into_iter()
                    .chain(m.mesh_ratio_y)
                    .reduce(f64::max)
            }),
            max(&|m| m.max_gamma_hat.map(|g| g[0].max(g[1]).max(g[2]))),
            r.min_gap_m.unwrap_or(f64::NAN),
        ],
        wall_s: r.wall_s,
    }
}

/// How the runs of a sweep run: fused, or as lockstep runs of processes (with agent programs
/// of the user's own); recorded into `recordings` (`run-N.mcap`) or not at all.
#[derive(Debug, Clone, Copy, Default)]
pub struct RunPlan<'a> {
    pub processes: bool,
    pub recordings: Option<&'a Path>,
}

impl RunPlan<'_> {
    /// The recording of run `run`.
    fn recording(&self, run: usize) -> RecordingPlan {
        self.recordings
            .map(|d| RecordingPlan::to_file(d.join(recording_name(run))))
            .unwrap_or_default()
    }
}

/// The file name of run `run`'s recording under `OUT/recordings`.
fn recording_name(run: usize) -> String {
    format!("run-{run}.mcap")
}

/// What a run of the grid is, for messages: its number, controller, seed and varied values.
fn describe_run(run: usize, job: &Job, keys: &[String]) -> String {
    let mut s = format!(
        "run {run} ({}, seed {}",
        job.scenario.controller.kind.name(),
        job.scenario.seed
    );
    for (k, v) in keys.iter().zip(&job.params) {
        s.push_str(&format!(", {k}={v}"));
    }
    s.push(')');
    s
}

/// Runs `job` (run `run` of the grid) as `plan` says; `stop` is asked between steps (fused).
fn run_job(
    run: usize,
    job: &Job,
    plan: &RunPlan,
    stop: impl FnMut() -> bool,
) -> Result<MetricsReport, CliError> {
    let s: &Scenario = &job.scenario;
    let recording = plan.recording(run);
    if !plan.processes {
        let recorder = recording.open(s, &s.to_toml(), Mode::Fused.name(), None)?;
        return run_fused_recorded(s, recorder, stop);
    }
    let spec = ProcessRun::quiet_lockstep(s, recording);
    let out = run_processes(s, &spec)?;
    Ok(process_report(s, Mode::Lockstep, out))
}

/// A run's failure as the sweep reports it: a program of the user's own that did not join
/// its run is bad input (exit 2), named with the run.
fn run_failed(what: String, e: CliError) -> CliError {
    match e {
        CliError::Runtime(e @ RuntimeError::AgentsFailedBeforeStart(_)) => {
            CliError::Scenario(ScenarioError::Override {
                origin: format!("platoon sweep: {what}"),
                message: e.to_string(),
            })
        }
        e => e,
    }
}

/// A run of a grid: its row, and its vehicles that failed in a way nobody scheduled (one line
/// each).
type Done = (SweepRow, Vec<String>);

/// Runs every job on `threads` worker threads (or `threads` process runs at a time), as
/// `plan` says; the rows in the order of `jobs`, and per run the vehicles that failed in a way
/// nobody scheduled. The first run that fails ends the sweep with its error (naming the run,
/// `keys` the varied keys); a stop signal ends it with [`CliError::Interrupted`].
pub fn run_grid(
    jobs: &[(usize, &Job)],
    keys: &[String],
    threads: usize,
    plan: &RunPlan,
    progress: bool,
) -> Result<Vec<Done>, CliError> {
    let next = AtomicUsize::new(0);
    let rows: Mutex<Vec<Option<Done>>> = Mutex::new(vec![None; jobs.len()]);
    let failure: Mutex<Option<CliError>> = Mutex::new(None);
    let failed = std::sync::atomic::AtomicBool::new(false);
    let bar = progress.then(|| {
        let b = indicatif::ProgressBar::new(jobs.len() as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {wide_bar} {pos}/{len} runs ({per_sec}, {eta} left)",
            )
            .expect("valid template"),
        );
        b
    });
    let stop = || crate::signals::stop_signal().is_some() || failed.load(Ordering::Relaxed);
    std::thread::scope(|scope| {
        for _ in 0..threads.clamp(1, jobs.len().max(1)) {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= jobs.len() || stop() {
                    break;
                }
                let (run, job) = jobs[i];
                let report = match run_job(run, job, plan, stop) {
                    Ok(r) => r,
                    Err(e) => {
                        let e = run_failed(describe_run(run, job, keys), e);
                        let mut first = failure.lock().expect("no worker panics holding it");
                        if first.is_none() && crate::signals::stop_signal().is_none() {
                            if !matches!(e, CliError::Scenario(_)) {
                                note!("platoon sweep: {} failed", describe_run(run, job, keys));
                            }
                            *first = Some(e);
                        }
                        failed.store(true, Ordering::Relaxed);
                        break;
                    }
                };
                if report.end == "stopped" {
                    break;
                }
                let unscheduled = report
                    .failed_vehicles
                    .iter()
                    .map(|f| {
                        format!(
                            "vehicle {} at step {} ({}): {}",
                            f.vehicle, f.step, f.program, f.cause
                        )
                    })
                    .collect();
                let row = row_of(run, job.params.clone(), &report);
                rows.lock().expect("no worker panics holding the lock")[i] =
                    Some((row, unscheduled));
                if let Some(b) = &bar {
                    b.inc(1);
                }
            });
        }
    });
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    if let Some(sig) = crate::signals::stop_signal() {
        return Err(CliError::Interrupted(sig));
    }
    if let Some(e) = failure.into_inner().expect("no worker panicked") {
        return Err(e);
    }
    Ok(rows
        .into_inner()
        .expect("no worker panicked")
        .into_iter()
        .map(|r| r.expect("every run finished"))
        .collect())
}

/// The files a sweep writes into `--out DIR`.
fn sweep_files() -> Vec<(String, Kind)> {
    let mut files = vec![
        ("sweep.csv".to_string(), Kind::SweepCsv),
        ("sweep.json".to_string(), Kind::SweepJson),
        ("summary.md".to_string(), Kind::SweepMarkdown),
    ];
    files.extend(plot_files().into_iter().map(|f| (f, Kind::Figure)));
    files
}

/// The sweep of `rows`, as one sweep run writes it: the controllers in the order the rows
/// have them, the seeds sorted.
fn assemble(
    scenario: String,
    keys: Vec<String>,
    faults: Vec<String>,
    grid: Option<platoon_analysis::sweep_table::GridIdentity>,
    part: Option<String>,
    rows: Vec<SweepRow>,
) -> Sweep {
    let mut controllers: Vec<String> = Vec::new();
    for r in &rows {
        if !controllers.contains(&r.controller) {
            controllers.push(r.controller.clone());
        }
    }
    let mut seeds: Vec<u64> = rows.iter().map(|r| r.seed).collect();
    seeds.sort_unstable();
    seeds.dedup();
    Sweep {
        scenario,
        keys,
        controllers,
        seeds,
        faults,
        grid,
        part,
        rows,
    }
}

/// Claims `dir` for a sweep's files.
fn claim_out(
    option: &str,
    dir: &std::path::Path,
    inputs: &[&std::path::Path],
    force: bool,
) -> Result<outputs::Claim, CliError> {
    let files = sweep_files();
    let named: Vec<(&str, Kind)> = files.iter().map(|(f, k)| (f.as_str(), *k)).collect();
    Ok(outputs::claim_in_dir(option, dir, &named, inputs, force)?)
}

/// Writes the sweep's CSV, JSON, summary and plots into `dir`; returns the summary.
fn write_sweep(dir: &std::path::Path, sweep: &Sweep) -> Result<String, CliError> {
    write_atomically(&dir.join("sweep.csv"), sweep.csv())?;
    write_atomically(&dir.join("sweep.json"), sweep.json())?;
    let summary = sweep.summary_markdown();
    write_atomically(&dir.join("summary.md"), &summary)?;
    let plots = sweep_plots(sweep).map_err(CliError::SweepPlots)?;
    for (name, png) in plots {
        write_atomically(&dir.join(name), png)?;
    }
    Ok(summary)
}

/// Every point gets the programs of `--agent`, checked against its platoon (a varied
/// `platoon.followers` may leave a vehicle out).
fn add_agents_to_every_point(jobs: &mut [Job], agent: &[String]) -> Result<(), CliError> {
    for (r, job) in jobs.iter_mut().enumerate() {
        add_agent_args(&mut job.scenario, agent, Mode::Lockstep).map_err(|e| {
            CliError::Scenario(ScenarioError::Override {
                origin: format!("platoon sweep: run {r}"),
                message: e.to_string(),
            })
        })?;
    }
    Ok(())
}

/// With `--keep-recordings`, the recordings of the `selected` runs in `recordings`, claimed.
fn claim_recordings(
    args: &SweepArgs,
    recordings: &std::path::Path,
    selected: &[(usize, &Job)],
) -> Result<Option<outputs::Claim>, CliError> {
    if !args.keep_recordings {
        return Ok(None);
    }
    let names: Vec<String> = selected.iter().map(|(r, _)| recording_name(*r)).collect();
    let named: Vec<(&str, Kind)> = names
        .iter()
        .map(|n| (n.as_str(), Kind::Recording))
        .collect();
    Ok(Some(outputs::claim_in_dir(
        "--keep-recordings",
        recordings,
        &named,
        &args.scenario.inputs(),
        args.force,
    )?))
}

/// `platoon sweep`.
pub fn run(args: SweepArgs) -> Result<(), CliError> {
    if let Some(SweepCommand::Merge(merge)) = args.command {
        return run_merge(merge);
    }
    let started = Instant::now();
    let varies = args
        .vary
        .iter()
        .map(|v| parse_vary(v))
        .collect::<Result<Vec<_>, _>>()?;
    for (i, v) in varies.iter().enumerate() {
        if varies[..i].iter().any(|w| w.key == v.key) {
            return Err(bad(&v.spec, format!("KEY: `{}` is varied twice", v.key)));
        }
    }
    let seeds = args.seeds.as_deref().map(parse_seeds).transpose()?;
    if args.jobs == Some(0) {
        return Err(CliError::Scenario(ScenarioError::Override {
            origin: "--jobs 0".into(),
            message: "expected at least one worker thread".into(),
        }));
    }
    let mut base = args.scenario.resolve()?;
    refuse_remote(&base)?;
    add_agent_args(&mut base, &args.agent, Mode::Lockstep)?;
    let mut jobs = build_grid(&args.scenario, &varies, &args.controllers, seeds.as_deref())?;
    add_agents_to_every_point(&mut jobs, &args.agent)?;
    let processes = !base.agents.is_empty();
    let keys: Vec<String> = varies.iter().map(|v| v.key.clone()).collect();
    if args.list {
        return shard::list(&jobs, &keys);
    }
    let selection = Selection::parse(args.runs.as_deref(), args.shard.as_deref(), jobs.len())?;
    let out_dir = args
        .out
        .as_deref()
        .expect("clap requires --out without --list");
    let claim = claim_out("--out", out_dir, &args.scenario.inputs(), args.force)?;
    let selected: Vec<(usize, &Job)> = jobs
        .iter()
        .enumerate()
        .filter(|(r, _)| selection.has(*r))
        .collect();
    let recordings = out_dir.join("recordings");
    let recordings_claim = claim_recordings(&args, &recordings, &selected)?;
    let plan = RunPlan {
        processes,
        recordings: args.keep_recordings.then_some(recordings.as_path()),
    };
    crate::signals::install_stop_handlers();
    let threads = args.jobs.unwrap_or_else(|| {
        std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
    });
    if !args.quiet {
        let part = selection
            .describe()
            .map_or_else(String::new, |p| format!(" ({p} of {})", jobs.len()));
        let how = match processes {
            true => "lockstep runs of processes at a time (agent programs of your own)",
            false => "threads",
        };
        note!(
            "platoon sweep: {} runs{part} of {} on {} {how}",
            selected.len(),
            base.name,
            threads.min(selected.len().max(1))
        );
    }
    let progress = !args.quiet && std::io::IsTerminal::is_terminal(&std::io::stderr());
    let done = run_grid(&selected, &keys, threads, &plan, progress)?;
    let mut rows = Vec::with_capacity(done.len());
    let mut unscheduled = Vec::new();
    for (row, failed) in done {
        unscheduled.extend(failed.into_iter().map(|f| format!("run {}: {f}", row.run)));
        rows.push(row);
    }
    let grid = shard::grid_identity(
        base.to_toml(),
        &args.vary,
        args.controllers
            .iter()
            .map(|c| c.name().to_string())
            .collect(),
        args.seeds.clone(),
        &jobs,
    );
    let sweep = assemble(
        base.name.clone(),
        keys,
        args.scenario.fault.clone(),
        Some(grid),
        selection.describe(),
        rows,
    );
    let summary = write_sweep(out_dir, &sweep)?;
    if !args.quiet {
        say_done(
            &sweep,
            started,
            out_dir,
            &summary,
            &claim,
            recordings_claim.as_ref().map(|c| (c, recordings.as_path())),
            &unscheduled,
        )?;
    }
    Ok(())
}

/// What a sweep says at its end: how many runs, what it wrote, the table, the files it
/// replaced, the recordings it kept, and its runs with faults nobody scheduled.
fn say_done(
    sweep: &Sweep,
    started: Instant,
    out_dir: &std::path::Path,
    summary: &str,
    claim: &outputs::Claim,
    recordings: Option<(&outputs::Claim, &std::path::Path)>,
    unscheduled: &[String],
) -> Result<(), CliError> {
    {
        let diverged = sweep.rows.iter().filter(|r| r.diverged).count();
        note!(
            "platoon sweep: {} runs ({} diverged) in {:.1} s; wrote sweep.csv, sweep.json, summary.md and {} plots to {}",
            sweep.rows.len(),
            diverged,
            started.elapsed().as_secs_f64(),
            plot_files().len(),
            out_dir.display()
        );
        crate::console::out(summary).map_err(CliError::Stdout)?;
        for line in claim.replaced_lines() {
            note!("platoon sweep: {line}");
        }
        if let Some((c, dir)) = recordings {
            note!(
                "platoon sweep: kept {} recordings in {}",
                sweep.rows.len(),
                dir.display()
            );
            for line in c.replaced_lines() {
                note!("platoon sweep: {line}");
            }
        }
    }
    // their rows are in the tables, as runs that survived degraded
    for line in unscheduled {
        note!("platoon sweep: a fault nobody scheduled: {line}");
    }
    Ok(())
}

/// Refuses remote vehicles (`remote.vehicles`): a sweep runs its points on this host.
fn refuse_remote(scenario: &Scenario) -> Result<(), AgentSpecError> {
    match scenario.remote.vehicles.first() {
        Some(&v) => Err(AgentSpecError::Invalid {
            origin: "platoon sweep: scenario".into(),
            key: "remote.vehicles".into(),
            message: format!("vehicle {v} is remote (over Zenoh); a sweep runs every vehicle on this host (`--agent VEHICLE=COMMAND` runs a program of your own as a vehicle)"),
        }),
        None => Ok(()),
    }
}

/// `platoon sweep merge`.
fn run_merge(args: MergeArgs) -> Result<(), CliError> {
    let sweep = shard::merge(&args.parts, |first, rows| {
        assemble(
            first.scenario.clone(),
            first.keys.clone(),
            first.faults.clone(),
            first.grid.clone(),
            None,
            rows,
        )
    })?;
    // claimed once the parts are known to make one grid: a refused merge writes nothing
    let inputs: Vec<PathBuf> = args.parts.iter().map(|d| d.join("sweep.json")).collect();
    let input_refs: Vec<&std::path::Path> = inputs.iter().map(PathBuf::as_path).collect();
    let _claim = claim_out("--out", &args.out, &input_refs, args.force)?;
    let summary = write_sweep(&args.out, &sweep)?;
    if !args.quiet {
        note!(
            "platoon sweep merge: {} parts, {} runs; wrote sweep.csv, sweep.json, summary.md and {} plots to {}",
            args.parts.len(),
            sweep.rows.len(),
            plot_files().len(),
            args.out.display()
        );
        crate::console::out(&summary).map_err(CliError::Stdout)?;
    }
    Ok(())
}
