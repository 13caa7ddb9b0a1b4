//! `platoon plot FILE.mcap --out DIR`: the paper's figures of a recorded run, as PNG files.

use crate::error::{CliError, InspectError, PlotCommandError};
use crate::look::warn_damaged;
use crate::outputs::{self, Kind};
use clap::Args;
use platoon_analysis::{plot_run, RunSeries, RUN_FIGURES};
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
    /// Replace existing figure files that platoon did not write.
    #[arg(long)]
    pub force: bool,
    #[arg(long)]
    pub quiet: bool,
}

/// The figure files of `plot` in `dir`, as outputs.
fn run_figure_files() -> Vec<(&'static str, Kind)> {
    RUN_FIGURES.iter().map(|f| (*f, Kind::Figure)).collect()
}

/// `platoon plot`.
pub fn run(args: &PlotArgs) -> Result<(), CliError> {
    // bad input first: the file, then the outputs (nothing is created for a bad file)
    let recording =
        read_recording(&args.file).map_err(|r| PlotCommandError::from(InspectError::Read(r)))?;
    let info = FileInfo::of_recording(&recording);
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
    replay_parts(&recording.bytes(), &info, &mut [&mut series]).map_err(|source| {
        PlotCommandError::from(InspectError::Replay {
            file: args.file.clone(),
            source,
        })
    })?;
    let paths = plot_run(&series, &args.out).map_err(|source| PlotCommandError::Plot {
        file: args.file.clone(),
        source,
    })?;
    if info.scan.damaged() {
        warn_damaged(&args.file, &info.scan);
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
