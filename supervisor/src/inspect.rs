//! Looking at a recording: `platoon info`, `platoon inspect` and `platoon recover`.
//!
//! Everything here reads the file with `platoon_recording` (as far as it is intact) and
//! computes with `platoon_analysis`; nothing needs the process runtime. A truncated file is
//! read up to its break: `info` and `inspect` show what they could read, say where the file
//! breaks, point to `recover`, and exit 1. A file that is missing, a directory or not an MCAP
//! exits 2 naming it.

use crate::console::note;
use crate::outputs::{self, Kind, Output, OutputError};
use crate::report::{eq41_table, event_line, observer_table};
use clap::Args;
use platoon_analysis::{MetricsAccumulator, RunMetrics};
use platoon_model::sink::{NotableEvents, StepSink};
use platoon_model::{to_step, Event, EventDetail, FaultSpec, Scenario};
use platoon_recording::{
    default_output, identity, read_file, recover, replay, Break, FileInfo, Identity, ReadError,
    RecoverError, Recovery, ReplayError, Replayed,
};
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

#[derive(Debug, Args)]
pub struct InspectArgs {
    /// The recording (a finished `.mcap`, a `.partial` or a truncated copy).
    #[arg(value_name = "FILE.mcap")]
    pub file: PathBuf,
    /// Print JSON instead of text (for scripts).
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct RecoverArgs {
    /// The recording to recover (a `.partial` or a truncated file); it is only read.
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    /// The finished copy [default: beside FILE, `NAME.recovered.mcap`].
    #[arg(long, value_name = "FIXED.mcap")]
    pub out: Option<PathBuf>,
    /// Replace an existing output file (never the input).
    #[arg(long)]
    pub force: bool,
}

/// Why `platoon info` failed.
#[derive(Debug, thiserror::Error)]
pub enum InfoError {
    #[error(transparent)]
    Read(#[from] ReadError),
    #[error("{}: {}", .file.display(), truncation_note(.file, .broke))]
    Truncated { file: PathBuf, broke: Break },
    #[error("cannot write to standard output: {0}")]
    Stdout(#[source] std::io::Error),
}

/// Why `platoon inspect` failed.
#[derive(Debug, thiserror::Error)]
pub enum InspectError {
    #[error(transparent)]
    Read(#[from] ReadError),
    #[error("{}: expected a platoon recording: {source}", .file.display())]
    NotPlatoon { file: PathBuf, source: ReplayError },
    #[error("{}: {source}", .file.display())]
    Replay { file: PathBuf, source: ReplayError },
    #[error("{}: {}", .file.display(), truncation_note(.file, .broke))]
    Truncated { file: PathBuf, broke: Break },
    #[error("cannot write to standard output: {0}")]
    Stdout(#[source] std::io::Error),
}

/// Why `platoon recover` failed.
#[derive(Debug, thiserror::Error)]
pub enum RecoverCommandError {
    #[error(transparent)]
    Read(#[from] ReadError),
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error("--out {}: the file exists; pass --force to replace it", .0.display())]
    Exists(PathBuf),
    #[error("--out {}: it is the input {}; recover never writes over its input", .output.display(), .input.display())]
    IsInput { output: PathBuf, input: PathBuf },
    #[error(transparent)]
    Recover(#[from] RecoverError),
    #[error("cannot write to standard output: {0}")]
    Stdout(#[source] std::io::Error),
}

/// The error of any command of this module (and `plot`), with its exit status.
#[derive(Debug, thiserror::Error)]
pub enum LookError {
    #[error(transparent)]
    Info(#[from] InfoError),
    #[error(transparent)]
    Inspect(#[from] InspectError),
    #[error(transparent)]
    Recover(#[from] RecoverCommandError),
    #[error(transparent)]
    Plot(#[from] crate::plot::PlotCommandError),
}

impl LookError {
    /// 2 for bad input (the file, an output), 1 for a truncated file or a failed write.
    pub fn exit_code(&self) -> i32 {
        match self {
            LookError::Info(InfoError::Read(_))
            | LookError::Inspect(InspectError::Read(_) | InspectError::NotPlatoon { .. })
            | LookError::Recover(
                RecoverCommandError::Read(_)
                | RecoverCommandError::Output(_)
                | RecoverCommandError::Exists(_)
                | RecoverCommandError::IsInput { .. },
            ) => 2,
            LookError::Plot(e) => e.exit_code(),
            _ => 1,
        }
    }
}

fn truncation_note(file: &Path, broke: &Break) -> String {
    let what = if broke.data_complete {
        "its summary is damaged, every message is there"
    } else {
        "what could be read is shown"
    };
    format!(
        "the file is truncated {broke} ({what}); `platoon recover {}` writes a finished copy",
        file.display()
    )
}

fn out(text: &str) -> Result<(), std::io::Error> {
    crate::console::out(text)
}

/// A number of bytes for people: `71.3 MB`.
fn bytes(b: u64) -> String {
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
}

#[derive(Debug, Clone, Serialize)]
pub struct FaultLine {
    #[serde(flatten)]
    pub spec: FaultSpec,
    pub step: u64,
    pub description: String,
}

impl RunIdentity {
    fn of(id: &Identity) -> RunIdentity {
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
        }
    }

    fn lines(&self, s: &mut String) {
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
    }
}

fn status_line(info: &FileInfo) -> String {
    match &info.scan.broke {
        None => format!(
            "finished and indexed ({} chunk indexes)",
            info.scan.chunk_indexes
        ),
        Some(b) => format!(
            "TRUNCATED {b}; read up to byte {} of {}",
            info.scan.intact_bytes, info.scan.file_bytes
        ),
    }
}

/// `platoon info FILE.mcap`.
pub fn info(args: &InfoArgs) -> Result<(), LookError> {
    let data = read_file(&args.file).map_err(InfoError::from)?;
    let info = FileInfo::of(&data);
    drop(data);
    let id = identity(&info);
    let steps = info.count(platoon_model::topics::mcap::TRUTH);
    if args.json {
        #[derive(Serialize)]
        struct Json<'a> {
            file: String,
            truncated: bool,
            steps: u64,
            duration_s: f64,
            identity: Option<RunIdentity>,
            identity_error: Option<String>,
            #[serde(flatten)]
            info: &'a FileInfo,
        }
        let j = Json {
            file: args.file.display().to_string(),
            truncated: info.scan.truncated(),
            steps,
            duration_s: info.duration_s(),
            identity: id.as_ref().ok().map(RunIdentity::of),
            identity_error: id.as_ref().err().map(ToString::to_string),
            info: &info,
        };
        let text = serde_json::to_string_pretty(&j).expect("info serializes") + "\n";
        out(&text).map_err(InfoError::Stdout)?;
    } else {
        let mut s = String::new();
        let _ = writeln!(s, "file:         {}", args.file.display());
        let _ = writeln!(s, "status:       {}", status_line(&info));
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
        let _ = writeln!(s, "steps:        {steps}");
        let _ = writeln!(s, "messages:     {}", info.messages);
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
        match &id {
            Ok(id) => RunIdentity::of(id).lines(&mut s),
            Err(e) => {
                let _ = writeln!(s, "identity:     - ({e})");
            }
        }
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
        out(&s).map_err(InfoError::Stdout)?;
    }
    match info.scan.broke {
        Some(broke) => Err(InfoError::Truncated {
            file: args.file.clone(),
            broke,
        }
        .into()),
        None => Ok(()),
    }
}

/// What `inspect` computes from a recording.
pub struct Inspection {
    pub info: FileInfo,
    pub identity: Identity,
    pub replayed: Replayed,
    pub events: Vec<Event>,
    pub notable: Vec<Event>,
    pub metrics: RunMetrics,
}

/// Keeps every event.
#[derive(Default)]
struct AllEvents(Vec<Event>);

impl StepSink for AllEvents {
    fn step(
        &mut self,
        _view: &platoon_model::sink::StepView<'_>,
    ) -> Result<(), platoon_model::sink::SinkError> {
        Ok(())
    }

    fn event(&mut self, e: &Event) -> Result<(), platoon_model::sink::SinkError> {
        self.0.push(e.clone());
        Ok(())
    }
}

/// Plays `file` back to the metrics and event sinks a run uses, plus `extra`.
pub fn inspect_file(
    file: &Path,
    extra: Option<&mut dyn StepSink>,
) -> Result<Inspection, InspectError> {
    let data = read_file(file)?;
    let info = FileInfo::of(&data);
    let identity = identity(&info).map_err(|source| InspectError::NotPlatoon {
        file: file.to_path_buf(),
        source,
    })?;
    let mut metrics = MetricsAccumulator::new(&identity.scenario);
    let mut notable = NotableEvents::default();
    let mut all = AllEvents::default();
    let replayed = {
        let mut sinks: Vec<&mut dyn StepSink> = vec![&mut metrics, &mut notable, &mut all];
        if let Some(e) = extra {
            sinks.push(e);
        }
        replay(&data, &info, &mut sinks).map_err(|source| InspectError::Replay {
            file: file.to_path_buf(),
            source,
        })?
    };
    let mut events = all.0;
    events.sort_by_key(|e| e.step);
    let mut notable = notable.0;
    notable.sort_by_key(|e| e.step);
    Ok(Inspection {
        info,
        identity,
        replayed,
        events,
        notable,
        metrics: metrics.finish(),
    })
}

/// `inspect --json`.
#[derive(Serialize)]
struct InspectJson<'a> {
    file: String,
    truncated: bool,
    #[serde(rename = "break")]
    broke: Option<&'a Break>,
    /// How to get a finished copy of a truncated file.
    recover: Option<String>,
    identity: RunIdentity,
    steps: u64,
    first_step: Option<u64>,
    last_step: Option<u64>,
    dropped_step: Option<&'a platoon_recording::DroppedStep>,
    messages: u64,
    scenario: &'a str,
    controller: &'a str,
    mode: &'a str,
    followers: usize,
    seed: u64,
    dt: f64,
    e_xy_mae_cm: f64,
    e_theta_mae_deg: f64,
    e_xy_rmse_cm: f64,
    e_theta_rmse_deg: f64,
    deadline_misses: u64,
    collisions: u64,
    min_gap_m: Option<f64>,
    /// Every recorded event, in step order.
    events: &'a [Event],
    /// The notable ones, as lines.
    event_lines: Vec<String>,
    /// The metrics as the run computes them (`details` of the run's metrics JSON).
    details: &'a RunMetrics,
}

/// `platoon inspect FILE.mcap [--json]`.
pub fn inspect(args: &InspectArgs) -> Result<(), LookError> {
    let r = inspect_file(&args.file, None)?;
    let id = RunIdentity::of(&r.identity);
    let m = &r.metrics;
    let broke = r.info.scan.broke.as_ref();
    if args.json {
        let j = InspectJson {
            file: args.file.display().to_string(),
            truncated: broke.is_some(),
            broke,
            recover: broke.map(|_| format!("platoon recover {}", args.file.display())),
            steps: r.replayed.steps,
            first_step: r.replayed.first_step,
            last_step: r.replayed.last_step,
            dropped_step: r.replayed.dropped.as_ref(),
            messages: r.info.messages,
            scenario: &id.scenario,
            controller: &id.controller,
            mode: &id.mode,
            followers: id.followers,
            seed: id.seed,
            dt: id.dt,
            e_xy_mae_cm: m.e_xy_mae_cm,
            e_theta_mae_deg: m.e_theta_mae_deg,
            e_xy_rmse_cm: m.e_xy_rmse_cm,
            e_theta_rmse_deg: m.e_theta_rmse_deg,
            deadline_misses: m.deadline_misses,
            collisions: m.collisions,
            min_gap_m: m.min_gap_m,
            events: &r.events,
            event_lines: r.notable.iter().map(event_line).collect(),
            details: m,
            identity: id.clone(),
        };
        let text = serde_json::to_string_pretty(&j).expect("inspect serializes") + "\n";
        out(&text).map_err(InspectError::Stdout)?;
    } else {
        out(&inspect_text(&args.file, &r, &id)).map_err(InspectError::Stdout)?;
    }
    match broke {
        Some(b) => Err(InspectError::Truncated {
            file: args.file.clone(),
            broke: b.clone(),
        }
        .into()),
        None => Ok(()),
    }
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "-".to_string(), |x| format!("{x:.digits$}"))
}

fn inspect_text(file: &Path, r: &Inspection, id: &RunIdentity) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "file:         {}", file.display());
    let _ = writeln!(s, "status:       {}", status_line(&r.info));
    id.lines(&mut s);
    let p = &r.replayed;
    let _ = writeln!(
        s,
        "steps:        {} recorded{}",
        p.steps,
        match (p.first_step, p.last_step) {
            (Some(a), Some(b)) => format!(" (steps {a} to {b})"),
            _ => String::new(),
        }
    );
    if let Some(d) = &p.dropped {
        let _ = writeln!(
            s,
            "              step {} is cut by the break ({} of its messages are there) and left out",
            d.step, d.messages
        );
    }

    // The story: every event but the routine ones, in step order; those counted.
    let routine = |e: &Event| {
        matches!(
            e.detail,
            EventDetail::DeadlineMiss {}
                | EventDetail::ProcessStart { .. }
                | EventDetail::Announce { .. }
        )
    };
    let count = |f: fn(&EventDetail) -> bool| r.events.iter().filter(|e| f(&e.detail)).count();
    let told: Vec<&Event> = r.events.iter().filter(|e| !routine(e)).collect();
    let _ = writeln!(
        s,
        "events:       {} ({} process starts, {} announcements, {} deadline misses)",
        r.events.len(),
        count(|d| matches!(d, EventDetail::ProcessStart { .. })),
        count(|d| matches!(d, EventDetail::Announce { .. })),
        count(|d| matches!(d, EventDetail::DeadlineMiss {})),
    );
    const SHOWN: usize = 200;
    for e in told.iter().take(SHOWN) {
        let _ = writeln!(s, "  {}", event_line(e));
    }
    if told.len() > SHOWN {
        let _ = writeln!(
            s,
            "  ... and {} more (`--json` lists every event)",
            told.len() - SHOWN
        );
    }
    let _ = write!(s, "{}", metrics_text(&r.identity.scenario, &r.metrics));
    s
}

/// The metrics of a run as a table.
fn metrics_text(scenario: &Scenario, m: &RunMetrics) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "metrics, recomputed from /plant/truth and the observer topics ({} steps):",
        m.steps
    );
    eq41_table(
        &mut s,
        [m.e_xy_mae_cm, m.e_xy_rmse_cm],
        [m.e_theta_mae_deg, m.e_theta_rmse_deg],
    );
    let w = scenario.metrics.disturbance_window;
    let pw = scenario.metrics.path_departure_window;
    let _ = writeln!(
        s,
        "vehicle  MAE xy[cm] th[deg]  peak in [{}, {}] s: x[cm] y[cm] th[deg]  mesh x   mesh y   path dep. [{}, {}] s / run [cm]",
        w[0], w[1], pw[0], pw[1]
    );
    for v in &m.vehicles {
        let _ = writeln!(
            s,
            "{:>7}  {:>10.4} {:>7.4}  {:>29.3} {:>5.3} {:>7.3}  {:>7} {:>7}  {:>14.2} / {:.2}",
            v.id,
            v.e_xy_mae_cm,
            v.e_theta_mae_deg,
            v.peak_e_x_cm,
            v.peak_e_y_cm,
            v.peak_e_theta_deg,
            opt(v.mesh_ratio_x, 3),
            opt(v.mesh_ratio_y, 3),
            v.path_departure_cm,
            v.path_departure_all_cm
        );
    }
    if let Some(o) = &m.observer {
        observer_table(&mut s, scenario, o);
    }
    let _ = writeln!(
        s,
        "collisions {}, smallest gap {} m, deadline misses {}, detections {}",
        m.collisions,
        opt(m.min_gap_m, 3),
        m.deadline_misses,
        m.detections.len()
    );
    s
}

/// `platoon recover FILE [--out FIXED.mcap] [--force]`.
pub fn recover_command(args: &RecoverArgs) -> Result<(), LookError> {
    let data = read_file(&args.file).map_err(RecoverCommandError::from)?;
    let output = args
        .out
        .clone()
        .unwrap_or_else(|| default_output(&args.file));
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
    out(&recovery_text(&args.file, &r)).map_err(RecoverCommandError::Stdout)?;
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
    match &r.broke {
        Some(b) => {
            let _ = writeln!(
                s,
                "{}: breaks {b}; intact up to byte {} of {}",
                input.display(),
                r.intact_bytes,
                r.input_bytes
            );
        }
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

/// Prints a warning on stderr that `file` is truncated (for commands that go on).
pub fn warn_truncated(file: &Path, broke: &Break) {
    note!(
        "warning: {}: {}",
        file.display(),
        truncation_note(file, broke)
    );
}
