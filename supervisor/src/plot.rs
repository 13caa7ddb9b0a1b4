//! `platoon plot FILE.mcap --out DIR`: the paper's figures of a recorded run, and the
//! overlays `platoon compare` writes next to its table.

use crate::console::note;
use crate::inspect::{warn_truncated, InspectError, LookError};
use crate::outputs::{self, Kind, OutputError};
use clap::Args;
use platoon_analysis::{
    plot_overlays, plot_run, PlotError, RunSeries, OVERLAY_FIGURES, RUN_FIGURES,
};
use platoon_recording::{identity, read_file, replay, FileInfo};
use std::path::{Path, PathBuf};

#[derive(Debug, Args)]
pub struct PlotArgs {
    /// The recording (a finished `.mcap`, or what is intact of a truncated one).
    #[arg(value_name = "FILE.mcap")]
    pub file: PathBuf,
    /// Directory for the figures (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Replace existing figure files that platoon did not write.
    #[arg(long)]
    pub force: bool,
    #[arg(long)]
    pub quiet: bool,
}

/// Why `platoon plot` failed.
#[derive(Debug, thiserror::Error)]
pub enum PlotCommandError {
    #[error(transparent)]
    Inspect(#[from] InspectError),
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error(transparent)]
    Plot(#[from] PlotError),
    #[error("cannot write to standard output: {0}")]
    Stdout(#[source] std::io::Error),
}

impl PlotCommandError {
    pub fn exit_code(&self) -> i32 {
        match self {
            PlotCommandError::Inspect(InspectError::Read(_) | InspectError::NotPlatoon { .. })
            | PlotCommandError::Output(_) => 2,
            _ => 1,
        }
    }
}

/// The figure files of `plot` in `dir`, as outputs.
pub fn run_figure_files() -> Vec<(&'static str, Kind)> {
    RUN_FIGURES.iter().map(|f| (*f, Kind::Figure)).collect()
}

/// The overlay files `compare --out DIR` writes.
pub fn overlay_files() -> Vec<(&'static str, Kind)> {
    OVERLAY_FIGURES.iter().map(|f| (*f, Kind::Figure)).collect()
}

/// `platoon plot`.
pub fn plot(args: &PlotArgs) -> Result<(), LookError> {
    // bad input first: the file, then the outputs (nothing is created for a bad file)
    let data = read_file(&args.file).map_err(|r| PlotCommandError::from(InspectError::Read(r)))?;
    let info = FileInfo::of(&data);
    let id = identity(&info).map_err(|source| {
        PlotCommandError::from(InspectError::NotPlatoon {
            file: args.file.clone(),
            source,
        })
    })?;
    let files = run_figure_files();
    let _claim = outputs::claim_in_dir(
        "--out",
        &args.out,
        &files,
        &[args.file.as_path()],
        args.force,
    )
    .map_err(PlotCommandError::from)?;
    let label = format!("{} ({})", label_of(&args.file), id.scenario.controller.kind);
    let mut series = RunSeries::new(&id.scenario, &label);
    replay(&data, &info, &mut [&mut series]).map_err(|source| {
        PlotCommandError::from(InspectError::Replay {
            file: args.file.clone(),
            source,
        })
    })?;
    let paths = plot_run(&series, &args.out).map_err(PlotCommandError::from)?;
    if let Some(b) = &info.scan.broke {
        warn_truncated(&args.file, b);
    }
    if !args.quiet {
        let mut text = String::new();
        for p in &paths {
            text.push_str(&format!("{}\n", p.display()));
        }
        crate::console::out(&text).map_err(PlotCommandError::Stdout)?;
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

/// Writes the overlays of `runs` into `dir` (the caller claimed the files).
pub fn write_overlays(
    runs: &[RunSeries],
    dir: &Path,
    quiet: bool,
) -> Result<Vec<PathBuf>, PlotError> {
    let paths = plot_overlays(runs, dir)?;
    if !quiet {
        for p in &paths {
            note!("platoon compare: wrote {}", p.display());
        }
    }
    Ok(paths)
}
