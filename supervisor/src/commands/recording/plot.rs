//! `platoon plot FILE.mcap --out DIR [--vehicles 1,3] [--from S] [--to S]
//! [--format png|svg|pdf] [--csv]`: the paper's figures of a recorded run, and beside each
//! figure (with `--csv`) a CSV of exactly what it draws.

use super::look::{paths_text, warn_damaged};
use crate::error::{CliError, InspectError, PlotCommandError};
use crate::outputs::{self, Kind};
use clap::Args;
use platoon_analysis::{plot_run_with, run_outputs, Format, PlotOptions, RunSeries};
use platoon_model::ScenarioError;
use platoon_recording::{identity, read_recording, replay_parts, FileInfo};
use std::path::{Path, PathBuf};

#[derive(Debug, Args)]
pub struct PlotArgs {
    /// The recording (a finished `.mcap`, or what is intact of a truncated one).
    #[arg(value_name = "FILE.mcap")]
    pub file: PathBuf,
    /// Directory for the figures (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// The followers drawn, comma-separated (`1,3`); every follower by default. The
    /// leader's path is always drawn in the trajectories.
    #[arg(long, value_name = "LIST")]
    pub vehicles: Option<String>,
    /// Start of every time axis [s of simulation time]; the start of the run by default.
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub from: Option<f64>,
    /// End of every time axis [s]; the end of the run by default.
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub to: Option<f64>,
    /// The figures' format: png, svg or pdf.
    #[arg(long, value_name = "FORMAT", default_value = "png", value_parser = parse_format)]
    pub format: Format,
    /// Beside each figure NAME.csv with exactly what it draws, and events.csv (the event
    /// lines).
    #[arg(long)]
    pub csv: bool,
    /// Replace existing figure files that platoon did not write.
    #[arg(long)]
    pub force: bool,
    #[arg(long)]
    pub quiet: bool,
}

fn parse_format(s: &str) -> Result<Format, String> {
    Format::parse(s).ok_or_else(|| format!("expected png, svg or pdf, got `{s}`"))
}

/// A bad option of `plot` (exit 2), naming it and its value.
fn bad(origin: String, message: String) -> CliError {
    CliError::Scenario(ScenarioError::Override { origin, message })
}

/// The followers of a run, for messages: `1-6`, `1`.
fn followers_text(n: usize) -> String {
    match n {
        0 => "none".into(),
        1 => "1".into(),
        n => format!("1-{n}"),
    }
}

/// `--vehicles LIST` of a run with `n` followers.
fn parse_vehicles(list: &str, n: usize) -> Result<Vec<usize>, CliError> {
    let origin = format!("--vehicles `{list}`");
    let followers = followers_text(n);
    if list.trim().is_empty() {
        return Err(bad(
            origin,
            format!("expected one follower or more (the run's followers are {followers})"),
        ));
    }
    let mut out = Vec::new();
    for part in list.split(',') {
        let part = part.trim();
        let v: usize = part.parse().map_err(|_| {
            bad(
                origin.clone(),
                format!("`{part}` is not a follower (the run's followers are {followers})"),
            )
        })?;
        if !(1..=n).contains(&v) {
            return Err(bad(
                origin.clone(),
                format!("the run has no follower {v} (its followers are {followers})"),
            ));
        }
        if !out.contains(&v) {
            out.push(v);
        }
    }
    Ok(out)
}

/// `--from`/`--to` against a run of `end` seconds: `[from, to]`, either end open.
fn check_window(from: Option<f64>, to: Option<f64>, end: f64) -> Result<(), CliError> {
    for (option, v) in [("--from", from), ("--to", to)] {
        if let Some(v) = v {
            if !v.is_finite() || v < 0.0 {
                return Err(bad(
                    format!("{option} {v}"),
                    "expected a time of the run: a finite number of seconds, 0 or more".into(),
                ));
            }
        }
    }
    if let (Some(a), Some(b)) = (from, to) {
        if a >= b {
            return Err(bad(
                format!("--from {a} --to {b}"),
                "expected --from before --to".into(),
            ));
        }
    }
    if let Some(a) = from {
        if a >= end {
            return Err(bad(
                format!("--from {a}"),
                format!("the window misses the run: its last step is at {end} s"),
            ));
        }
    }
    Ok(())
}

/// `platoon plot`.
pub fn run(args: &PlotArgs) -> Result<(), CliError> {
    // bad input first: the file, the options, then the outputs (nothing is created for a bad
    // file or option)
    let recording =
        read_recording(&args.file).map_err(|r| PlotCommandError::from(InspectError::Read(r)))?;
    let info = FileInfo::of_recording(&recording);
    let id = identity(&info).map_err(|source| {
        PlotCommandError::from(InspectError::NotPlatoon {
            file: args.file.clone(),
            source,
        })
    })?;
    let followers = id.scenario.platoon.followers;
    let vehicles = args
        .vehicles
        .as_deref()
        .map(|l| parse_vehicles(l, followers))
        .transpose()?;
    check_window(args.from, args.to, id.scenario.time.duration)?;
    let names = run_outputs(args.format, args.csv);
    let kinds: Vec<(&str, Kind)> = names
        .iter()
        .map(|n| {
            let kind = if n.ends_with(".csv") {
                Kind::FigureCsv
            } else {
                Kind::Figure
            };
            (n.as_str(), kind)
        })
        .collect();
    let _claim = outputs::claim_in_dir(
        "--out",
        &args.out,
        &kinds,
        &[args.file.as_path()],
        args.force,
    )
    .map_err(PlotCommandError::from)?;
    let label = format!("{} ({})", label_of(&args.file), id.scenario.controller.kind);
    let mut series = RunSeries::new(&id.scenario, &label);
    replay_parts(&recording.bytes(), &info, &mut [&mut series]).map_err(|source| {
        PlotCommandError::from(InspectError::Replay {
            file: args.file.clone(),
            source,
        })
    })?;
    // a run that ended early (diverged, truncated): the window against its last step
    if let (Some(from), Some(last)) = (args.from, series.t.last()) {
        if from >= *last {
            return Err(bad(
                format!("--from {from}"),
                format!("the window misses the run: its last step is at {last} s"),
            ));
        }
    }
    let options = PlotOptions {
        vehicles,
        window: (args.from.is_some() || args.to.is_some()).then(|| {
            [
                args.from.unwrap_or(f64::NEG_INFINITY),
                args.to.unwrap_or(f64::INFINITY),
            ]
        }),
        format: args.format,
        csv: args.csv,
    };
    let paths =
        plot_run_with(&series, &args.out, &options).map_err(|source| PlotCommandError::Plot {
            file: args.file.clone(),
            source,
        })?;
    if info.scan.damaged() {
        warn_damaged(&args.file, &info.scan);
    }
    if !args.quiet {
        crate::console::out(&paths_text(&paths)).map_err(PlotCommandError::Stdout)?;
    }
    Ok(())
}

/// A short name of a recording for titles: its file name without `.mcap`.
fn label_of(file: &Path) -> String {
    let name = file
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    name.strip_suffix(".mcap").unwrap_or(&name).to_string()
}
