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

use crate::args::{add_fault_specs, parse_controller, FaultSpecError, ScenarioArgs};
use crate::console::note;
use crate::error::CliError;
use crate::measure::{run_fused_recorded, MetricsReport};
use crate::outputs::{self, write_atomically, Kind};
use clap::Args;
use platoon_analysis::sweep_plot::{plot_files, sweep_plots};
use platoon_analysis::sweep_table::{Sweep, SweepRow};
use platoon_model::{ControllerKind, EventDetail, Override, Scenario, ScenarioError};
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// The most runs one sweep may have.
pub const MAX_RUNS: usize = 100_000;
/// The most values one `--vary` range may have.
const MAX_VALUES: usize = 10_000;
/// The pseudo-key of `--vary` that varies a fault added to the run.
pub const FAULT_KEY: &str = "fault";

#[derive(Debug, Args)]
pub struct SweepArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// A key and its values: `KEY=V1,V2,...` (TOML values, as `--set` takes them) or
    /// `KEY=START:STOP:STEP` (STOP included). Repeatable: the grid is the product, the first
    /// key is the x axis of the plots. `fault=SPEC;SPEC;...` varies a fault (`none`: no fault).
    #[arg(long = "vary", value_name = "KEY=VALUES")]
    pub vary: Vec<String>,
    /// Comma-separated methods [default: the scenario's].
    #[arg(long, value_delimiter = ',', value_parser = parse_controller,
          conflicts_with = "controller")]
    pub controllers: Vec<ControllerKind>,
    /// Seeds `A..B` (both included) or one seed [default: the scenario's].
    #[arg(long, value_name = "A..B", conflicts_with = "seed")]
    pub seeds: Option<String>,
    /// Directory for sweep.csv, sweep.json, summary.md and the plots (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Worker threads [default: one per core].
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Replace existing outputs that platoon did not write.
    #[arg(long)]
    pub force: bool,
    #[arg(long)]
    pub quiet: bool,
}

/// One `--vary`: a key and its values (TOML text).
#[derive(Debug, Clone, PartialEq)]
pub struct Vary {
    pub spec: String,
    pub key: String,
    pub values: Vec<String>,
}

fn bad(spec: &str, message: String) -> CliError {
    CliError::Scenario(ScenarioError::Override {
        origin: format!("--vary `{spec}`"),
        message,
    })
}

/// A number of a range, with its text (to tell integers from floats).
fn range_number(spec: &str, part: &str, text: &str) -> Result<f64, CliError> {
    let v: f64 = text.trim().parse().map_err(|_| {
        bad(
            spec,
            format!("{part}: expected a number, got `{}`", text.trim()),
        )
    })?;
    if !v.is_finite() {
        return Err(bad(
            spec,
            format!("{part}: expected a finite number, got `{}`", text.trim()),
        ));
    }
    Ok(v)
}

/// `START + i STEP` written plainly: rounded to 12 significant digits, so that 0.1 + 2 * 0.1
/// is `0.3`.
fn range_value(start: f64, step: f64, i: usize) -> String {
    let v = start + i as f64 * step;
    if v == 0.0 {
        return "0.0".into();
    }
    let scale = 10f64.powi(11 - v.abs().max(1e-300).log10().floor() as i32);
    let r = (v * scale).round() / scale;
    let s = format!("{r:?}");
    if s == "-0.0" {
        "0.0".into()
    } else {
        s
    }
}

/// Parses `KEY=V1,V2,...`, `KEY=START:STOP:STEP` or `fault=SPEC;SPEC;...`.
pub fn parse_vary(spec: &str) -> Result<Vary, CliError> {
    let (key, rest) = spec.split_once('=').ok_or_else(|| {
        bad(
            spec,
            "expected `KEY=V1,V2,...` or `KEY=START:STOP:STEP`".into(),
        )
    })?;
    let key = key.trim();
    if key.is_empty() || key.split('.').any(str::is_empty) {
        return Err(bad(
            spec,
            format!("KEY: expected a dotted key path such as `time.dt`, got `{key}`"),
        ));
    }
    if rest.trim().is_empty() {
        return Err(bad(spec, "VALUES: expected at least one value".into()));
    }
    let values: Vec<String> = if key == FAULT_KEY {
        rest.split(';').map(|v| v.trim().to_string()).collect()
    } else if rest.contains(':') && !rest.contains(',') {
        let parts: Vec<&str> = rest.split(':').collect();
        if parts.len() != 3 {
            return Err(bad(
                spec,
                format!(
                    "expected a range START:STOP:STEP, got {} parts in `{rest}`",
                    parts.len()
                ),
            ));
        }
        let start = range_number(spec, "START", parts[0])?;
        let stop = range_number(spec, "STOP", parts[1])?;
        let step = range_number(spec, "STEP", parts[2])?;
        if step <= 0.0 {
            return Err(bad(
                spec,
                format!("STEP: expected a number > 0, got `{}`", parts[2].trim()),
            ));
        }
        if stop < start {
            return Err(bad(
                spec,
                format!(
                    "STOP: expected a number >= START ({}), got `{}`",
                    parts[0].trim(),
                    parts[1].trim()
                ),
            ));
        }
        let count = ((stop - start) / step * (1.0 + 1e-12) + 1e-9).floor() + 1.0;
        if count > MAX_VALUES as f64 {
            return Err(bad(
                spec,
                format!(
                    "STEP: the range has {count:.0} values, more than the limit of {MAX_VALUES}"
                ),
            ));
        }
        let integers = parts.iter().all(|p| p.trim().parse::<i64>().is_ok());
        (0..count as usize)
            .map(|i| {
                if integers {
                    format!("{}", start as i64 + i as i64 * step as i64)
                } else {
                    range_value(start, step, i)
                }
            })
            .collect()
    } else {
        rest.split(',').map(|v| v.trim().to_string()).collect()
    };
    if let Some(i) = values.iter().position(String::is_empty) {
        return Err(bad(spec, format!("VALUES: value {} is empty", i + 1)));
    }
    Ok(Vary {
        spec: spec.to_string(),
        key: key.to_string(),
        values,
    })
}

/// Parses `--seeds A..B` (both included) or `--seeds A`.
pub fn parse_seeds(spec: &str) -> Result<Vec<u64>, CliError> {
    let err = |message: String| {
        CliError::Scenario(ScenarioError::Override {
            origin: format!("--seeds `{spec}`"),
            message,
        })
    };
    let seed = |part: &str, s: &str| {
        platoon_model::parse_seed(s).ok_or_else(|| {
            err(format!(
                "{part}: expected a seed in 0..=18446744073709551615, got `{}`",
                s.trim()
            ))
        })
    };
    let (a, b) = match spec.split_once("..") {
        Some((a, b)) => (seed("A", a)?, seed("B", b.trim_start_matches('='))?),
        None => {
            let a = seed("A", spec)?;
            (a, a)
        }
    };
    if b < a {
        return Err(err(format!("B: expected a seed >= A ({a}), got {b}")));
    }
    if b - a >= MAX_RUNS as u64 {
        return Err(err(format!(
            "the range has {} seeds, more than the limit of {MAX_RUNS} runs",
            u128::from(b - a) + 1
        )));
    }
    Ok((a..=b).collect())
}

/// One run of the grid.
#[derive(Debug, Clone)]
pub struct Job {
    pub params: Vec<String>,
    pub scenario: Scenario,
}

/// Every point of the grid, resolved and validated, in grid order (varied keys outermost,
/// then the controllers, then the seeds).
pub fn build_grid(
    base: &ScenarioArgs,
    varies: &[Vary],
    controllers: &[ControllerKind],
    seeds: Option<&[u64]>,
) -> Result<Vec<Job>, CliError> {
    let points: usize = varies.iter().map(|v| v.values.len()).product();
    let per_point = controllers.len().max(1) * seeds.map_or(1, <[u64]>::len);
    let total = points.saturating_mul(per_point);
    if total > MAX_RUNS {
        return Err(CliError::Scenario(ScenarioError::Override {
            origin: "--vary".into(),
            message: format!("the grid has {total} runs, more than the limit of {MAX_RUNS}"),
        }));
    }
    let mut jobs = Vec::with_capacity(total);
    let mut index = vec![0usize; varies.len()];
    for _ in 0..points {
        let params: Vec<String> = varies
            .iter()
            .zip(&index)
            .map(|(v, &i)| v.values[i].clone())
            .collect();
        let overrides: Vec<Override> = varies
            .iter()
            .zip(&params)
            .filter(|(v, _)| v.key != FAULT_KEY)
            .map(|(v, value)| Override {
                origin: format!("--vary `{}` (value {value})", v.spec),
                spec: format!("{}={value}", v.key),
            })
            .collect();
        let mut scenario = base.resolve_with(&overrides)?;
        for (v, value) in varies.iter().zip(&params) {
            if v.key != FAULT_KEY || value == "none" {
                continue;
            }
            add_fault_specs(&mut scenario, &[value]).map_err(|e| {
                let message = match e {
                    FaultSpecError::Parse { message, .. } => message,
                    FaultSpecError::Invalid { field, message, .. } => format!("{field}: {message}"),
                };
                bad(&v.spec, format!("fault `{value}`: {message}"))
            })?;
        }
        let kinds: Vec<ControllerKind> = if controllers.is_empty() {
            vec![scenario.controller.kind]
        } else {
            controllers.to_vec()
        };
        let seed_list: Vec<u64> = seeds.map_or_else(|| vec![scenario.seed], <[u64]>::to_vec);
        for &kind in &kinds {
            for &seed in &seed_list {
                let mut s = scenario.clone();
                s.controller.kind = kind;
                s.seed = seed;
                jobs.push(Job {
                    params: params.clone(),
                    scenario: s,
                });
            }
        }
        // the next point: the last key fastest
        for k in (0..varies.len()).rev() {
            index[k] += 1;
            if index[k] < varies[k].values.len() {
                break;
            }
            index[k] = 0;
        }
    }
    Ok(jobs)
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
pub fn run_grid(jobs: &[Job], threads: usize, progress: bool) -> Result<Vec<SweepRow>, i32> {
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
                let job = &jobs[i];
                let report = run_fused_recorded(&job.scenario, None, stop)
                    .expect("no recorder, no recording error");
                if report.end == "stopped" {
                    break;
                }
                let row = row_of(i, job.params.clone(), &report);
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

/// `platoon sweep`.
pub fn run(args: SweepArgs) -> Result<(), CliError> {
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
    crate::agents::refuse_agents(&base, "sweep")?;
    let jobs = build_grid(&args.scenario, &varies, &args.controllers, seeds.as_deref())?;
    let files = sweep_files();
    let named: Vec<(&str, Kind)> = files.iter().map(|(f, k)| (f.as_str(), *k)).collect();
    let _claim = outputs::claim_in_dir(
        "--out",
        &args.out,
        &named,
        &args.scenario.inputs(),
        args.force,
    )?;
    crate::signals::install_stop_handlers();
    let threads = args.jobs.unwrap_or_else(|| {
        std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
    });
    if !args.quiet {
        note!(
            "platoon sweep: {} runs of {} on {} threads",
            jobs.len(),
            base.name,
            threads.min(jobs.len().max(1))
        );
    }
    let progress = !args.quiet && std::io::IsTerminal::is_terminal(&std::io::stderr());
    let rows = run_grid(&jobs, threads, progress).map_err(CliError::Interrupted)?;
    let mut controllers: Vec<String> = Vec::new();
    for r in &rows {
        if !controllers.contains(&r.controller) {
            controllers.push(r.controller.clone());
        }
    }
    let mut seed_list: Vec<u64> = rows.iter().map(|r| r.seed).collect();
    seed_list.sort_unstable();
    seed_list.dedup();
    let sweep = Sweep {
        scenario: base.name.clone(),
        keys: varies.iter().map(|v| v.key.clone()).collect(),
        controllers,
        seeds: seed_list,
        faults: args.scenario.fault.clone(),
        rows,
    };
    let dir = &args.out;
    write_atomically(&dir.join("sweep.csv"), sweep.csv())?;
    write_atomically(&dir.join("sweep.json"), sweep.json())?;
    let summary = sweep.summary_markdown();
    write_atomically(&dir.join("summary.md"), &summary)?;
    let plots = sweep_plots(&sweep).map_err(CliError::SweepPlots)?;
    for (name, png) in plots {
        write_atomically(&dir.join(name), png)?;
    }
    if !args.quiet {
        let diverged = sweep.rows.iter().filter(|r| r.diverged).count();
        note!(
            "platoon sweep: {} runs ({} diverged) in {:.1} s; wrote sweep.csv, sweep.json, summary.md and {} plots to {}",
            sweep.rows.len(),
            diverged,
            started.elapsed().as_secs_f64(),
            plot_files().len(),
            dir.display()
        );
        crate::console::out(&summary).map_err(CliError::Stdout)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn values(spec: &str) -> Vec<String> {
        parse_vary(spec).unwrap().values
    }

    #[test]
    fn ranges_include_the_stop_and_print_plain_numbers() {
        assert_eq!(
            values("v2v.delay=0:0.04:0.01"),
            ["0.0", "0.01", "0.02", "0.03", "0.04"]
        );
        assert_eq!(values("x=0.1:0.3:0.1"), ["0.1", "0.2", "0.3"]);
        assert_eq!(values("platoon.followers=1:7:3"), ["1", "4", "7"]);
        assert_eq!(values("x=0:0.5:0.05").len(), 11);
        assert_eq!(
            values("time.dt=0.001,0.002, 0.005"),
            ["0.001", "0.002", "0.005"]
        );
        assert_eq!(values("controller.kind=c2"), ["c2"]);
        let f = parse_vary("fault=none;v2v:3@5+2,loss=0.3").unwrap();
        assert_eq!((f.key.as_str(), f.values.len()), ("fault", 2));
    }

    #[test]
    fn a_bad_vary_names_the_part_that_is_wrong() {
        for (spec, part) in [
            ("time.dt", "KEY=V1,V2"),
            ("=1,2", "KEY"),
            ("time..dt=1", "KEY"),
            ("time.dt=", "VALUES"),
            ("time.dt=1,,2", "VALUES: value 2"),
            ("time.dt=a:2:1", "START"),
            ("time.dt=0:b:1", "STOP"),
            ("time.dt=0:1:0", "STEP"),
            ("time.dt=0:1:-1", "STEP"),
            ("time.dt=2:1:1", "STOP"),
            ("time.dt=0:1", "START:STOP:STEP"),
            ("time.dt=0:1e9:1", "STEP: the range has"),
        ] {
            let e = parse_vary(spec).unwrap_err();
            assert_eq!(e.exit_code(), 2);
            let msg = e.to_string();
            assert!(msg.starts_with(&format!("--vary `{spec}`")), "{msg}");
            assert!(msg.contains(part), "{spec}: {msg}");
        }
    }

    #[test]
    fn seeds_are_a_closed_range_or_one_seed() {
        assert_eq!(parse_seeds("1..3").unwrap(), [1, 2, 3]);
        assert_eq!(parse_seeds("1..=2").unwrap(), [1, 2]);
        assert_eq!(parse_seeds("7").unwrap(), [7]);
        for (spec, part) in [
            ("3..1", "B: expected a seed >= A"),
            ("x..2", "A:"),
            ("1..y", "B:"),
        ] {
            let msg = parse_seeds(spec).unwrap_err().to_string();
            assert!(
                msg.starts_with(&format!("--seeds `{spec}`")) && msg.contains(part),
                "{msg}"
            );
        }
        assert!(parse_seeds("0..18446744073709551615").is_err());
    }
}
