//! What the commands that look at a recording share: the run's identity as they report it,
//! the status line of a file, byte counts for people, the warning about a truncated file.

use crate::console::note;
use crate::error::damage_note;
use platoon_model::{to_step, FaultSpec};
use platoon_recording::{FileInfo, Identity, Scan};
use serde::Serialize;
use std::fmt::Write;
use std::path::Path;

/// A number of bytes for people: `71.3 MB`.
pub(crate) fn bytes(b: u64) -> String {
    if b >= 1_000_000 {
        format!("{:.1} MB", b as f64 / 1e6)
    } else if b >= 1000 {
        format!("{:.1} kB", b as f64 / 1e3)
    } else {
        format!("{b} B")
    }
}

/// The run's identity as `info` and `inspect` report it.
#[derive(Debug, Clone, Serialize)]
pub struct RunIdentity {
    pub scenario: String,
    pub controller: String,
    pub seed: u64,
    pub followers: usize,
    pub mode: String,
    pub dt: f64,
    pub duration: f64,
    pub look_ahead: f64,
    pub faults: Vec<FaultLine>,
    /// The vehicles driven by a program of the user's own (`--agent`, `[[agents]]`).
    pub own_programs: Vec<OwnProgram>,
}

/// A vehicle of the run driven by a program of the user's own.
#[derive(Debug, Clone, Serialize)]
pub struct OwnProgram {
    pub vehicle: usize,
    pub command: Vec<String>,
    /// The agent protocol version the run spoke (a program of another one is refused at its
    /// join: a `protocol_mismatch` detection).
    pub protocol: u16,
}

/// A scheduled fault of the run's identity.
#[derive(Debug, Clone, Serialize)]
pub struct FaultLine {
    #[serde(flatten)]
    pub spec: FaultSpec,
    pub step: u64,
    pub description: String,
}

impl RunIdentity {
    pub(crate) fn of(id: &Identity) -> RunIdentity {
        let s = &id.scenario;
        RunIdentity {
            scenario: s.name.clone(),
            controller: s.controller.kind.name().to_string(),
            seed: s.seed,
            followers: s.platoon.followers,
            mode: id.mode.clone(),
            dt: s.time.dt,
            duration: s.time.duration,
            look_ahead: s.platoon.look_ahead,
            faults: s
                .faults
                .iter()
                .map(|f| FaultLine {
                    spec: f.clone(),
                    step: to_step(f.start(), s.time.dt),
                    description: f.describe(),
                })
                .collect(),
            own_programs: s
                .agents
                .iter()
                .map(|a| OwnProgram {
                    vehicle: a.vehicle,
                    command: a.command.clone(),
                    protocol: platoon_model::PROTOCOL_VERSION,
                })
                .collect(),
        }
    }

    /// The identity as aligned `key:   value` lines.
    pub(crate) fn lines(&self, s: &mut String) {
        let _ = writeln!(s, "scenario:     {}", self.scenario);
        let _ = writeln!(s, "controller:   {}", self.controller);
        let _ = writeln!(s, "seed:         {}", self.seed);
        let _ = writeln!(s, "followers:    {}", self.followers);
        let _ = writeln!(s, "mode:         {}", self.mode);
        let _ = writeln!(
            s,
            "time:         {} s of {} s steps ({} steps)",
            self.duration,
            self.dt,
            to_step(self.duration, self.dt)
        );
        if self.faults.is_empty() {
            let _ = writeln!(s, "faults:       none");
        } else {
            let _ = writeln!(s, "faults:       {}", self.faults.len());
            for f in &self.faults {
                let _ = writeln!(s, "  {} (step {})", f.description, f.step);
            }
        }
        if !self.own_programs.is_empty() {
            let _ = writeln!(s, "own programs: {}", self.own_programs.len());
            for p in &self.own_programs {
                let _ = writeln!(
                    s,
                    "  vehicle {}: `{}` (agent protocol version {})",
                    p.vehicle,
                    p.command.join(" "),
                    p.protocol
                );
            }
        }
    }
}

/// What the programs of the user's own wrote on their stderr, as the recording's `/log` holds
/// it: per vehicle, the lines, the error lines, and the last [`LAST_LOG_LINES`].
#[derive(Debug, Clone, Default, Serialize)]
pub struct OwnProgramLog {
    pub vehicle: usize,
    pub lines: usize,
    pub errors: usize,
    pub last_lines: Vec<String>,
}

/// How many of an own program's last log lines `inspect` shows.
pub(crate) const LAST_LOG_LINES: usize = 12;

/// The `/log` lines of each vehicle in `vehicles` whose program is the user's own (the log's
/// `name` is `external-agent V`, or `external-agent V (restart R)`), read from the recording's
/// files as far as they are intact.
pub(crate) fn own_program_logs(parts: &[&[u8]], vehicles: &[usize]) -> Vec<OwnProgramLog> {
    let mut logs: Vec<OwnProgramLog> = vehicles
        .iter()
        .map(|&vehicle| OwnProgramLog {
            vehicle,
            ..OwnProgramLog::default()
        })
        .collect();
    if logs.is_empty() {
        return logs;
    }
    let of = |name: &str| -> Option<usize> {
        let rest = name.strip_prefix("external-agent ")?;
        rest.split(' ').next()?.parse().ok()
    };
    for bytes in parts {
        let Ok(stream) = mcap::MessageStream::new(bytes) else {
            continue;
        };
        for m in stream.map_while(Result::ok) {
            if m.channel.topic != platoon_model::topics::mcap::LOG {
                continue;
            }
            // (name, foxglove.Log level, message) of either profile's log line
            let line = if m.channel.message_encoding == platoon_recording::CDR_MESSAGE_ENCODING {
                let Ok(l) = platoon_recording::decode_log(&m.data) else {
                    continue;
                };
                (l.name.clone(), l.foxglove_level(), l.msg)
            } else {
                let Ok(v) = serde_json::from_slice::<serde_json::Value>(&m.data) else {
                    continue;
                };
                let text = |k: &str| v[k].as_str().unwrap_or_default().to_string();
                (
                    text("name"),
                    v["level"].as_u64().unwrap_or(0) as u8,
                    text("message"),
                )
            };
            let (name, level, message) = line;
            let Some(vehicle) = of(&name) else {
                continue;
            };
            let Some(log) = logs.iter_mut().find(|l| l.vehicle == vehicle) else {
                continue;
            };
            log.lines += 1;
            // foxglove.Log levels: 4 ERROR, 5 FATAL
            if level >= 4 {
                log.errors += 1;
            }
            if log.last_lines.len() == LAST_LOG_LINES {
                log.last_lines.remove(0);
            }
            log.last_lines.push(message);
        }
    }
    logs
}

/// Finished and indexed, or truncated or corrupt and where.
pub(crate) fn status_line(info: &FileInfo) -> String {
    let s = &info.scan;
    let mut line = match &s.broke {
        None if s.skipped.is_empty() => {
            return format!("finished and indexed ({} chunk indexes)", s.chunk_indexes)
        }
        None => "finished".to_string(),
        Some(b) => format!(
            "{} {b}; read up to byte {} of {}",
            if b.corrupt { "CORRUPT" } else { "TRUNCATED" },
            s.intact_bytes,
            s.file_bytes
        ),
    };
    if let Some(first) = s.skipped.first() {
        let (chunks, messages) = s.lost();
        let _ = write!(
            line,
            "; CORRUPT in {} places, first {first}: {chunks} chunks and {messages} messages lost",
            s.skipped.len()
        );
    }
    line
}

/// The files a command wrote, one a line, for stdout.
pub fn paths_text(paths: &[std::path::PathBuf]) -> String {
    paths.iter().map(|p| format!("{}\n", p.display())).collect()
}

/// Prints a warning on stderr that `file` is truncated or corrupt (for commands that go on).
pub fn warn_damaged(file: &Path, scan: &Scan) {
    note!("warning: {}: {}", file.display(), damage_note(file, scan));
}
