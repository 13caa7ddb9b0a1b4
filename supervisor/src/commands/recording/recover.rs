//! `platoon recover FILE [--out FIXED.mcap] [--force]`: what is intact of a truncated
//! recording, written as a finished, indexed copy; the input is only read, never an output.

use super::look::bytes;
use crate::error::{CliError, RecoverCommandError};
use crate::outputs::{self, Kind, Output};
use clap::Args;
use platoon_recording::{default_output, read_file, recover, Recovery};
use std::fmt::Write;
use std::path::{Path, PathBuf};

#[derive(Debug, Args)]
pub struct RecoverArgs {
    /// The recording to recover (a `.partial` or a truncated file); it is only read.
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    /// The finished copy [default: beside FILE, `NAME.recovered.mcap`, or the first free
    /// `NAME.recovered-1.mcap`, `-2`, ... when that is taken].
    #[arg(long, value_name = "FIXED.mcap")]
    pub out: Option<PathBuf>,
    /// Replace an existing output file (never the input).
    #[arg(long)]
    pub force: bool,
}

/// `platoon recover FILE [--out FIXED.mcap] [--force]`.
pub fn run(args: &RecoverArgs) -> Result<(), CliError> {
    let data = read_file(&args.file).map_err(RecoverCommandError::from)?;
    // the default name never replaces an earlier file: `NAME.recovered-1.mcap` and on
    let output = args.out.clone().unwrap_or_else(|| {
        let d = default_output(&args.file);
        let stem = d
            .file_stem()
            .unwrap_or_default()
            .to_string_lossy()
            .into_owned();
        outputs::first_free(d.parent().unwrap_or(Path::new("")), &stem, "mcap")
    });
    let option = if args.out.is_some() {
        "--out"
    } else {
        "the default --out"
    };
    if same_file(&args.file, &output) {
        return Err(RecoverCommandError::IsInput {
            output,
            input: args.file.clone(),
        }
        .into());
    }
    let outs = [Output::new(option, &output, Kind::Recording)];
    // the input is never an output, with or without --force
    let _claim =
        outputs::claim(&[args.file.as_path()], &outs, true).map_err(RecoverCommandError::from)?;
    if !args.force && std::fs::symlink_metadata(&output).is_ok() {
        return Err(RecoverCommandError::Exists(output).into());
    }
    let r = recover(&data, &args.file, &output).map_err(RecoverCommandError::from)?;
    crate::console::out(&recovery_text(&args.file, &r)).map_err(RecoverCommandError::Stdout)?;
    Ok(())
}

/// Whether `a` and `b` name the same existing file (also through a link or another spelling).
fn same_file(a: &Path, b: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
        _ => false,
    }
}

fn recovery_text(input: &Path, r: &Recovery) -> String {
    let mut s = String::new();
    for k in &r.skipped {
        let _ = writeln!(
            s,
            "{}: corrupt {k}; reading went on at byte {} ({} chunks, {} messages lost)",
            input.display(),
            k.resumed_at,
            k.chunks,
            k.messages
        );
    }
    match &r.broke {
        Some(b) => {
            let _ = writeln!(
                s,
                "{}: breaks {b}{}; intact up to byte {} of {}",
                input.display(),
                if b.corrupt {
                    " (corrupt)"
                } else {
                    " (truncated)"
                },
                r.intact_bytes,
                r.input_bytes
            );
        }
        None if !r.skipped.is_empty() => {}
        None => {
            let _ = writeln!(
                s,
                "{}: the file is finished; the copy holds all of it",
                input.display()
            );
        }
    }
    let steps = match (r.first_step, r.last_step) {
        (Some(a), Some(b)) => format!(" (steps {a} to {b})"),
        _ => String::new(),
    };
    let _ = writeln!(
        s,
        "kept {} steps{steps} and {} of {} readable messages",
        r.steps_kept, r.messages_kept, r.messages_read
    );
    for d in &r.cut {
        let _ = writeln!(
            s,
            "left out step {}: a damaged place cuts it ({} of its messages were there)",
            d.step, d.messages
        );
    }
    if let Some(d) = &r.dropped {
        let _ = writeln!(
            s,
            "left out step {}: the break cuts it ({} of its messages were there)",
            d.step, d.messages
        );
    }
    let _ = writeln!(
        s,
        "wrote {} ({}), finished and indexed",
        r.output.display(),
        bytes(r.output_bytes)
    );
    s
}
