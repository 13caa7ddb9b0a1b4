//! `platoon info FILE.mcap [--json]`: a recording summed up (duration, steps, channels,
//! compression, metadata, the run's identity), as far as the file is intact. A truncated file
//! is summed up to its break, said so and exits 1; a file that cannot be read exits 2.

use super::look::{bytes, status_line, RunIdentity};
use crate::error::{CliError, InfoError};
use clap::Args;
use platoon_recording::{identity, read_recording, FileInfo, Identity, ReplayError};
use serde::Serialize;
use std::fmt::Write;
use std::path::{Path, PathBuf};

#[derive(Debug, Args)]
pub struct InfoArgs {
    /// The recording (a finished `.mcap`, a `.partial` or a truncated copy).
    #[arg(value_name = "FILE.mcap")]
    pub file: PathBuf,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// `platoon info FILE.mcap`.
pub fn run(args: &InfoArgs) -> Result<(), CliError> {
    let recording = read_recording(&args.file).map_err(InfoError::from)?;
    let info = FileInfo::of_recording(&recording);
    let parts = if recording.is_split() {
        recording.parts.clone()
    } else {
        Vec::new()
    };
    drop(recording);
    let id = identity(&info);
    let text = if args.json {
        info_json(&args.file, &parts, &info, &id)
    } else {
        info_text(&args.file, &parts, &info, &id)
    };
    crate::console::out(&text).map_err(InfoError::Stdout)?;
    if info.scan.damaged() {
        return Err(InfoError::Damaged {
            file: args.file.clone(),
            scan: Box::new(info.scan),
        }
        .into());
    }
    Ok(())
}

/// Steps in the file: its `/plant/truth` messages.
fn steps(info: &FileInfo) -> u64 {
    info.count(platoon_model::topics::mcap::TRUTH)
}

/// `info --json`.
fn info_json(
    file: &Path,
    parts: &[PathBuf],
    info: &FileInfo,
    id: &Result<Identity, ReplayError>,
) -> String {
    #[derive(Serialize)]
    struct Json<'a> {
        file: String,
        /// The files of a split recording, in order (absent for one file).
        #[serde(skip_serializing_if = "Vec::is_empty")]
        parts: Vec<String>,
        truncated: bool,
        corrupt: bool,
        steps: u64,
        duration_s: f64,
        identity: Option<RunIdentity>,
        identity_error: Option<String>,
        #[serde(flatten)]
        info: &'a FileInfo,
    }
    let j = Json {
        file: file.display().to_string(),
        parts: parts.iter().map(|p| p.display().to_string()).collect(),
        truncated: info.scan.truncated(),
        corrupt: info.scan.corrupt(),
        steps: steps(info),
        duration_s: info.duration_s(),
        identity: id.as_ref().ok().map(RunIdentity::of),
        identity_error: id.as_ref().err().map(ToString::to_string),
        info,
    };
    serde_json::to_string_pretty(&j).expect("info serializes") + "\n"
}

/// `info` as text: the file, the run's identity, the channels, metadata and attachments.
fn info_text(
    file: &Path,
    parts: &[PathBuf],
    info: &FileInfo,
    id: &Result<Identity, ReplayError>,
) -> String {
    let mut s = String::new();
    file_lines(&mut s, file, info);
    if !parts.is_empty() {
        let names: Vec<String> = parts.iter().map(|p| p.display().to_string()).collect();
        let _ = writeln!(
            s,
            "parts:        {} files: {}",
            parts.len(),
            names.join(", ")
        );
    }
    match id {
        Ok(id) => RunIdentity::of(id).lines(&mut s),
        Err(e) => {
            let _ = writeln!(s, "identity:     - ({e})");
        }
    }
    channel_lines(&mut s, info);
    let thinned = crate::report::thinned_of(info);
    if !thinned.is_empty() {
        let _ = writeln!(s, "left out:     {}", crate::report::thinned_line(&thinned));
    }
    metadata_lines(&mut s, info);
    s
}

/// The file: status, size, duration, steps, messages, chunks and their compression.
fn file_lines(s: &mut String, file: &Path, info: &FileInfo) {
    let _ = writeln!(s, "file:         {}", file.display());
    let _ = writeln!(s, "status:       {}", status_line(info));
    let _ = writeln!(
        s,
        "size:         {} ({} intact)",
        bytes(info.scan.file_bytes),
        bytes(info.scan.intact_bytes)
    );
    match (info.first_ns, info.last_ns) {
        (Some(a), Some(b)) => {
            let _ = writeln!(
                s,
                "duration:     {:.3} s (simulation time {:.3} to {:.3} s)",
                info.duration_s(),
                a as f64 * 1e-9,
                b as f64 * 1e-9
            );
        }
        _ => {
            let _ = writeln!(s, "duration:     - (no message)");
        }
    }
    let _ = writeln!(s, "steps:        {}", steps(info));
    let _ = writeln!(s, "messages:     {}", info.messages);
    let profile = match info.profile.as_str() {
        "" => "default (JSON and CDR)",
        "ros2" => "ros2 (every channel CDR)",
        other => other,
    };
    let _ = writeln!(s, "profile:      {profile}");
    let compression: Vec<String> = info
        .scan
        .compression
        .iter()
        .map(|(c, n)| {
            let c = if c.is_empty() { "none" } else { c.as_str() };
            format!("{c}: {n}")
        })
        .collect();
    let ratio = if info.scan.chunk_bytes > 0 {
        format!(
            ", {} compressed from {} ({:.1}x)",
            bytes(info.scan.chunk_bytes),
            bytes(info.scan.chunk_uncompressed_bytes),
            info.scan.chunk_uncompressed_bytes as f64 / info.scan.chunk_bytes as f64
        )
    } else {
        String::new()
    };
    let _ = writeln!(
        s,
        "chunks:       {} ({}){ratio}",
        info.scan.chunks,
        if compression.is_empty() {
            "-".to_string()
        } else {
            compression.join(", ")
        }
    );
}

/// The channels as a table: id, topic, schema, messages, rate.
fn channel_lines(s: &mut String, info: &FileInfo) {
    let _ = writeln!(s, "channels:     {}", info.channels.len());
    let width = info
        .channels
        .iter()
        .map(|c| c.topic.len())
        .max()
        .unwrap_or(5)
        .max(5);
    let swidth = info
        .channels
        .iter()
        .map(|c| c.schema.len())
        .max()
        .unwrap_or(6)
        .max(6);
    let _ = writeln!(
        s,
        "  {:>3}  {:<width$}  {:<swidth$}  {:>9}  {:>10}",
        "id", "topic", "schema", "messages", "rate"
    );
    for c in &info.channels {
        let rate = c
            .rate_hz()
            .map_or_else(|| "-".to_string(), |r| format!("{r:.1} Hz"));
        let _ = writeln!(
            s,
            "  {:>3}  {:<width$}  {:<swidth$}  {:>9}  {:>10}",
            c.id, c.topic, c.schema, c.messages, rate
        );
    }
}

/// The metadata records (long values by their line count) and the attachments.
fn metadata_lines(s: &mut String, info: &FileInfo) {
    let _ = writeln!(s, "metadata:     {}", info.metadata.len());
    for (name, m) in &info.metadata {
        let fields: Vec<String> = m
            .iter()
            .map(|(k, v)| {
                if v.contains('\n') || v.len() > 60 {
                    format!("{k} ({} lines)", v.lines().count())
                } else {
                    format!("{k}={v}")
                }
            })
            .collect();
        let _ = writeln!(s, "  {name}: {}", fields.join(", "));
    }
    let _ = writeln!(s, "attachments:  {}", info.attachments.len());
    for a in &info.attachments {
        let _ = writeln!(s, "  {}  {}  {}", a.name, a.media_type, bytes(a.bytes));
    }
}
