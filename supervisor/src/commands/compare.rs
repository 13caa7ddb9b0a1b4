//! `platoon compare`: several controllers on one scenario (fused runs), tabulated next to the
//! paper's numbers; with `--out DIR`, the table, the metrics JSON and the overlay figures (one
//! curve per method).

use crate::args::{parse_controller, ScenarioArgs};
use crate::console::note;
use crate::error::CliError;
use crate::measure::run_fused_measured;
use crate::outputs::{self, write_atomically, Kind};
use clap::Args;
use platoon_analysis::{plot_overlays, PlotError, RunSeries, OVERLAY_FIGURES};
use platoon_model::ControllerKind;
use std::path::{Path, PathBuf};

#[derive(Debug, Args)]
pub struct CompareArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Comma-separated methods to compare, of `proposed`, `c1`, `c2`, `c3` and `follow`.
    #[arg(long, value_name = "METHOD,...", value_delimiter = ',', value_parser = parse_controller,
          default_value = "proposed,c1,c2,c3")]
    pub controllers: Vec<ControllerKind>,
    /// Directory for compare.md, compare.json and the overlay figures (one curve per method).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Replace an existing compare.md or compare.json that platoon did not write.
    #[arg(long)]
    pub force: bool,
    #[arg(long)]
    pub quiet: bool,
}

/// `platoon compare`.
pub fn run(args: CompareArgs) -> Result<(), CliError> {
    let base = args.scenario.resolve()?;
    crate::agent_programs::refuse_agents(&base, "compare")?;
    let mut files = vec![
        ("compare.md", Kind::CompareMarkdown),
        ("compare.json", Kind::CompareJson),
    ];
    files.extend(OVERLAY_FIGURES.iter().map(|f| (*f, Kind::Figure)));
    let inputs = args.scenario.inputs();
    let claim = match &args.out {
        Some(dir) => Some(outputs::claim_in_dir(
            "--out", dir, &files, &inputs, args.force,
        )?),
        None => None,
    };
    let mut rows = Vec::new();
    let mut series = Vec::new();
    for kind in &args.controllers {
        let mut s = base.clone();
        s.controller.kind = *kind;
        if !args.quiet {
            note!("platoon compare: running {kind} on {}", s.name);
        }
        let mut curves = RunSeries::new(&s, kind.name());
        rows.push(
            run_fused_measured(&s, None, Some(&mut curves), || false)
                .expect("no recorder, no recording error"),
        );
        series.push(curves);
    }
    let md = crate::report::compare_markdown(&base, &rows);
    if let Some(dir) = &args.out {
        write_atomically(&dir.join("compare.md"), &md)?;
        let json = serde_json::to_string_pretty(&rows).expect("metrics serialize");
        write_atomically(&dir.join("compare.json"), json + "\n")?;
        write_overlays(&series, dir, args.quiet)?;
    }
    if !args.quiet {
        crate::console::out(&md).map_err(CliError::Stdout)?;
        for line in claim.iter().flat_map(outputs::Claim::replaced_lines) {
            note!("platoon compare: {line}");
        }
    }
    Ok(())
}

/// Writes the overlays of `runs` into `dir` (the caller claimed the files).
fn write_overlays(runs: &[RunSeries], dir: &Path, quiet: bool) -> Result<Vec<PathBuf>, PlotError> {
    let paths = plot_overlays(runs, dir)?;
    if !quiet {
        for p in &paths {
            note!("platoon compare: wrote {}", p.display());
        }
    }
    Ok(paths)
}
