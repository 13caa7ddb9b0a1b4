//! `platoon sweep`: a grid of fused runs over scenario keys, controllers, seeds and faults, run
//! in parallel on every core.
//!
//! The grid is the product of every `--vary` key's values (the first key outermost), the
//! controllers and the seeds. Each point is the base scenario (file, `--set`, named options,
//! `--fault`) with the varied values applied last, as `--set` would apply them; the pseudo-key
//! `fault` varies a fault added to the run (`none` for no fault). Every point is resolved and
//! validated before the first run, so a bad value exits 2 without running anything. The runs
//! are fused (which equals lockstep bit for bit, faults included), spread over worker threads
//! that take the next run from a shared counter; each result goes to its grid index, so the
//! output does not depend on the thread count. The tables and plots are
//! [`platoon_analysis::sweep_table`] and [`platoon_analysis::sweep_plot`].
//!
//! A grid too big for one machine runs in parts (`shard`): `--list` numbers its runs,
//! `--runs A..B` or `--shard I/N` runs a part (on a cluster's scheduler: one job per part), and
//! `platoon sweep merge` joins the parts into the files the whole sweep writes.

mod grid;
mod shard;

pub use grid::{build_grid, parse_seeds, parse_vary, Job, Vary, FAULT_KEY, MAX_RUNS};
pub use shard::Selection;

use crate::args::{parse_controller, ScenarioArgs};
use crate::console::note;
use crate::error::CliError;
use crate::measure::{run_fused_recorded, MetricsReport};
use crate::outputs::{self, write_atomically, Kind};
use clap::{Args, Subcommand};
use grid::bad;
use platoon_analysis::sweep_plot::{plot_files, sweep_plots};
use platoon_analysis::sweep_table::{Sweep, SweepRow};
use platoon_model::{ControllerKind, EventDetail, ScenarioError};
use std::path::PathBuf;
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
    /// Worker threads [default: one per core].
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

/// Runs every job on `threads` worker threads; `Err(signal)` if a stop signal came.
pub fn run_grid(
    jobs: &[(usize, &Job)],
    threads: usize,
    progress: bool,
) -> Result<Vec<SweepRow>, i32> {
    let next = AtomicUsize::new(0);
    let rows: Mutex<Vec<Option<SweepRow>>> = Mutex::new(vec![None; jobs.len()]);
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
    let stop = || crate::signals::stop_signal().is_some();
    std::thread::scope(|scope| {
        for _ in 0..threads.clamp(1, jobs.len().max(1)) {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= jobs.len() || stop() {
                    break;
                }
                let (run, job) = jobs[i];
                let report = run_fused_recorded(&job.scenario, None, stop)
                    .expect("no recorder, no recording error");
                if report.end == "stopped" {
                    break;
                }
                let row = row_of(run, job.params.clone(), &report);
                rows.lock().expect("no worker panics holding the lock")[i] = Some(row);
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
        return Err(sig);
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
    let base = args.scenario.resolve()?;
    crate::agent_programs::refuse_agents(&base, "sweep")?;
    let jobs = build_grid(&args.scenario, &varies, &args.controllers, seeds.as_deref())?;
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
    crate::signals::install_stop_handlers();
    let selected: Vec<(usize, &Job)> = jobs
        .iter()
        .enumerate()
        .filter(|(r, _)| selection.has(*r))
        .collect();
    let threads = args.jobs.unwrap_or_else(|| {
        std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
    });
    if !args.quiet {
        let part = selection
            .describe()
            .map_or_else(String::new, |p| format!(" ({p} of {})", jobs.len()));
        note!(
            "platoon sweep: {} runs{part} of {} on {} threads",
            selected.len(),
            base.name,
            threads.min(selected.len().max(1))
        );
    }
    let progress = !args.quiet && std::io::IsTerminal::is_terminal(&std::io::stderr());
    let rows = run_grid(&selected, threads, progress).map_err(CliError::Interrupted)?;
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
        let diverged = sweep.rows.iter().filter(|r| r.diverged).count();
        note!(
            "platoon sweep: {} runs ({} diverged) in {:.1} s; wrote sweep.csv, sweep.json, summary.md and {} plots to {}",
            sweep.rows.len(),
            diverged,
            started.elapsed().as_secs_f64(),
            plot_files().len(),
            out_dir.display()
        );
        crate::console::out(&summary).map_err(CliError::Stdout)?;
        for line in claim.replaced_lines() {
            note!("platoon sweep: {line}");
        }
    }
    Ok(())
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
