//! `platoon run`: one run of a scenario, fused or as processes (lockstep, real time), recorded
//! to MCAP unless `--no-record`, optionally served live; the metrics as a table or JSON.

use crate::args::{Mode, ScenarioArgs};
use crate::console::note;
use crate::error::CliError;
use crate::event_line::event_line;
use crate::live::{LiveRate, LiveServer, DEFAULT_RATE_HZ};
use crate::measure::{process_report, run_fused_recorded, MetricsReport};
use crate::outputs::{self, Kind, Output};
use crate::runtime::{run_processes, Pacing, ProcessRun};
use clap::Args;
use platoon_model::{EventDetail, Scenario};
use platoon_recording::{
    ChunkCompression, Profile, Recorder, RecordingPlan, Split, TopicSelection,
};
use std::path::{Path, PathBuf};
use std::sync::Arc;

#[derive(Debug, Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Run a program of your own as vehicle VEHICLE's agent (0 = the leader) in place of the
    /// built-in one: `VEHICLE=COMMAND`, e.g. `--agent '3=python3 examples/follow.py'`
    /// (repeatable; COMMAND is split like a shell would, and run without one). Added to the
    /// scenario's `[[agents]]`. See docs/AGENT-PROTOCOL.md.
    #[arg(long = "agent", value_name = "VEHICLE=COMMAND")]
    pub agent: Vec<String>,
    /// Put these vehicles' agents on another host, over Zenoh (comma-separated; 0 = the
    /// leader): a bridge listens for each (`--zenoh-listen`) and the agent joins with
    /// `platoon agent --vehicle I --zenoh-connect tcp/HOST:PORT`. Replaces the scenario's
    /// `remote.vehicles`. Needs a platoon built with `--features zenoh`.
    #[arg(long, value_name = "VEHICLE,...", value_delimiter = ',')]
    pub remote: Vec<usize>,
    /// Where the first remote vehicle's bridge listens, `tcp/HOST:PORT` (the n-th: PORT + n)
    /// [default: tcp/127.0.0.1:7447, loopback only; `remote.listen`].
    #[arg(long, value_name = "tcp/HOST:PORT")]
    pub zenoh_listen: Option<String>,
    /// How the platoon is run.
    #[arg(long, value_enum, default_value_t = Mode::Lockstep)]
    pub mode: Mode,
    /// The MCAP recording [default: <scenario name>.mcap].
    #[arg(long, value_name = "FILE.mcap")]
    pub out: Option<PathBuf>,
    /// Do not record.
    #[arg(long, conflicts_with = "out")]
    pub no_record: bool,
    /// Record only the topics that match one of these patterns (comma-separated; `*` any
    /// characters, `?` one): `/plant/truth` and `/platoon/events` stay unless named exactly
    /// in `--exclude` or `--every`. Lossless (every topic, every message) is the default.
    #[arg(
        long,
        value_name = "GLOB,...",
        value_delimiter = ',',
        conflicts_with = "no_record"
    )]
    pub topics: Vec<String>,
    /// Leave the topics that match one of these patterns out of the recording (e.g.
    /// `--exclude '/vehicle/*/observer'`).
    #[arg(
        long,
        value_name = "GLOB,...",
        value_delimiter = ',',
        conflicts_with = "no_record"
    )]
    pub exclude: Vec<String>,
    /// Record only every N-th message of the topics that match GLOB (repeatable; the last
    /// that matches wins), e.g. `--every '/vehicle/*/sensor=10'`.
    #[arg(long, value_name = "GLOB=N", value_parser = platoon_recording::parse_every,
          conflicts_with = "no_record")]
    pub every: Vec<(String, u32)>,
    /// Split the recording into files of about this size [MB]: `NAME_0.mcap`, `NAME_1.mcap`,
    /// ..., each a complete recording that ends at a step boundary (as rosbag2's
    /// `--max-bag-size`). `info`, `inspect` and `plot` read them as one run.
    #[arg(long, value_name = "MB", value_parser = parse_split_size, conflicts_with = "no_record")]
    pub split_size: Option<u64>,
    /// Split the recording into files of this much simulation time each [s] (as rosbag2's
    /// `--max-bag-duration`): a 200 s run with `--split-duration 50` writes 4 files.
    #[arg(long, value_name = "S", value_parser = parse_split_duration, conflicts_with = "no_record")]
    pub split_duration: Option<f64>,
    /// How the recording encodes its topics: `default` (the truth, the events, the log and
    /// the 3D scene in JSON; the per-vehicle streams in CDR) or `ros2` (every channel CDR with a
    /// `ros2msg` schema, MCAP profile `ros2`, as ROS 2's bag tools and `rosbags` read it; the
    /// truth as `platoon_msgs/msg/Truth`, the scene as `foxglove_msgs/msg/SceneUpdate`). Every
    /// reading command reads both.
    #[arg(long, value_name = "default|ros2", value_parser = parse_profile,
          default_value = "default")]
    pub profile: Profile,
    /// How the recording's chunks are compressed: `zstd` (about half the bytes) or `none` (the
    /// least CPU: the fastest recorded run) [default: zstd in the default profile, none in the
    /// ros2 profile].
    #[arg(long, value_name = "zstd|none", value_parser = parse_compression,
          conflicts_with = "no_record")]
    pub compression: Option<ChunkCompression>,
    /// Write the metrics JSON here (`-`: to stdout, instead of the table).
    #[arg(long, value_name = "FILE")]
    pub metrics_json: Option<PathBuf>,
    /// Replace an existing output file that platoon did not write (regular files only).
    #[arg(long)]
    pub force: bool,
    /// Print nothing but errors.
    #[arg(long)]
    pub quiet: bool,
    /// Fail the run (exit 1) when a fault nobody scheduled happens (an agent killed, stopped
    /// or crashed from outside the schedule, or timed out), instead of going on degraded.
    #[arg(long)]
    pub strict: bool,
    /// Exit 0 after faults nobody scheduled that the platoon survived degraded (for chaos
    /// studies); without it such a run exits 3 ("completed with unscheduled faults"). A program
    /// of your own that does not join then starts silent instead of failing the run (exit 2).
    #[arg(long, conflicts_with = "strict")]
    pub accept_unscheduled: bool,
    /// Serve the running platoon to Foxglove over its WebSocket protocol at ADDR (HOST:PORT;
    /// port 0 picks a free one), on the same topics as the recording [default ADDR:
    /// 127.0.0.1:8765]. Most useful with `--mode realtime`.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = crate::live::DEFAULT_ADDR)]
    pub live: Option<String>,
    /// How often each per-step channel goes to the live view's clients: HZ of wall-clock time
    /// (the newest message once its period has passed; the events and the log go out whole),
    /// or `full` for every message [default: 50].
    #[arg(long, value_name = "HZ|full", value_parser = LiveRate::parse, requires = "live")]
    pub live_rate: Option<LiveRate>,
}

/// `--profile default|ros2`.
pub(crate) fn parse_profile(v: &str) -> Result<Profile, String> {
    Profile::from_name(v.trim())
        .ok_or_else(|| format!("expected one of {}, got `{v}`", Profile::NAMES.join(", ")))
}

/// `--compression zstd|none`.
pub(crate) fn parse_compression(v: &str) -> Result<ChunkCompression, String> {
    ChunkCompression::from_name(v.trim()).ok_or_else(|| {
        format!(
            "expected one of {}, got `{v}`",
            ChunkCompression::NAMES.join(", ")
        )
    })
}

/// `--split-size MB`: a whole number of megabytes (10^6 bytes), at least 1.
fn parse_split_size(v: &str) -> Result<u64, String> {
    match v.trim().parse::<u64>() {
        Ok(mb) if (1..=u64::MAX / 1_000_000).contains(&mb) => Ok(mb * 1_000_000),
        _ => Err(format!(
            "expected a whole number of megabytes, at least 1 (e.g. 500), got `{v}`"
        )),
    }
}

/// `--split-duration S`: a positive, finite number of seconds.
fn parse_split_duration(v: &str) -> Result<f64, String> {
    match v.trim().parse::<f64>() {
        Ok(s) if s.is_finite() && s > 0.0 => Ok(s),
        _ => Err(format!(
            "expected a positive number of seconds of simulation time (e.g. 50), got `{v}`"
        )),
    }
}

/// `platoon run`.
pub fn run(args: RunArgs) -> Result<(), CliError> {
    let mut scenario = args.scenario.resolve()?;
    crate::agent_programs::add_agent_args(&mut scenario, &args.agent, args.mode)?;
    crate::agent_programs::add_remote_args(
        &mut scenario,
        &args.remote,
        args.zenoh_listen.as_deref(),
        args.mode,
    )?;
    let selection = TopicSelection {
        topics: args.topics.clone(),
        exclude: args.exclude.clone(),
        every: args.every.clone(),
    };
    selection.check(&Recorder::topics(scenario.platoon.followers))?;
    let split = Split {
        max_bytes: args.split_size,
        max_duration_s: args.split_duration,
    };
    let outs = run_outputs(&args, &scenario)?;
    let claim = outputs::claim(&args.scenario.inputs(), &outs, args.force)?;
    let recording = RecordingPlan {
        path: outs
            .iter()
            .find(|o| o.kind == Kind::Recording)
            .map(|o| o.path.clone()),
        selection,
        split,
        profile: args.profile,
        compression: args.compression,
    };
    crate::signals::install_stop_handlers();
    let rate = args.live_rate.unwrap_or(LiveRate::Hz(DEFAULT_RATE_HZ));
    let live = start_live(args.live.as_deref(), rate)?;
    if !args.quiet {
        announce(&args, &scenario, recording.path.as_deref());
    }
    let text = scenario_text(&args.scenario, &scenario);
    let (report, interrupted) = match args.mode {
        Mode::Fused => run_fused_mode(&scenario, &recording, &text, live.as_ref())?,
        Mode::Lockstep | Mode::Realtime => {
            let run = ProcessRun {
                pacing: if args.mode == Mode::Lockstep {
                    Pacing::Lockstep
                } else {
                    Pacing::Realtime
                },
                recording,
                scenario_text: text,
                progress: !args.quiet && std::io::IsTerminal::is_terminal(&std::io::stderr()),
                echo_warnings: true,
                floor: false,
                agents_must_join: !args.accept_unscheduled,
                live,
            };
            let out = run_processes(&scenario, &run)?;
            let interrupted = out.interrupted;
            (process_report(&scenario, args.mode, out), interrupted)
        }
    };
    print_report(&args, &scenario, &report)?;
    if !args.quiet {
        for line in claim.replaced_lines() {
            note!("platoon: {line}");
        }
    }
    check_outcome(&args, &report, interrupted)
}

/// `--metrics-json -`: the metrics go to stdout.
fn is_stdout(p: &Path) -> bool {
    p.as_os_str() == "-"
}

/// The outputs of `run`: the recording (`--out`, or `NAME.mcap`) and the metrics JSON.
fn run_outputs(args: &RunArgs, scenario: &Scenario) -> Result<Vec<Output>, CliError> {
    let mut outs = Vec::new();
    match (&args.out, args.no_record) {
        (_, true) => {}
        (Some(p), false) => outs.push(Output::new("--out", p, Kind::Recording)),
        (None, false) => {
            let p = outputs::default_recording(&scenario.name)?;
            outs.push(Output::new("the default --out", &p, Kind::Recording));
        }
    }
    if let Some(p) = args.metrics_json.as_deref().filter(|p| !is_stdout(p)) {
        outs.push(Output::new("--metrics-json", p, Kind::Metrics));
    }
    Ok(outs)
}

/// The live view of `--live ADDR`, bound before the run starts.
fn start_live(addr: Option<&str>, rate: LiveRate) -> Result<Option<Arc<LiveServer>>, CliError> {
    let Some(addr) = addr else { return Ok(None) };
    let server = LiveServer::bind(addr, rate)?;
    note!("platoon: live view on ws://{}", server.addr());
    Ok(Some(Arc::new(server)))
}

/// The line that says what is about to run.
fn announce(args: &RunArgs, scenario: &Scenario, record: Option<&Path>) {
    note!(
        "platoon: {} ({}), {} followers, {} steps of {} s, mode {}{}",
        scenario.name,
        scenario.controller.kind,
        scenario.platoon.followers,
        scenario.time.steps(),
        scenario.time.dt,
        args.mode.name(),
        record
            .map(|p| format!(", recording to {}", p.display()))
            .unwrap_or_default()
    );
}

/// The scenario file's text for the recording, or the resolved TOML without a file.
fn scenario_text(args: &ScenarioArgs, resolved: &Scenario) -> String {
    args.scenario
        .as_ref()
        .and_then(|p| platoon_model::read_scenario_file(p).ok())
        .unwrap_or_else(|| resolved.to_toml())
}

/// `--mode fused`: the run in this process, recorded as `recording` plans and served to
/// `live`; the report and the stop signal that cut it short.
fn run_fused_mode(
    scenario: &Scenario,
    recording: &RecordingPlan,
    text: &str,
    live: Option<&Arc<LiveServer>>,
) -> Result<(MetricsReport, Option<i32>), CliError> {
    let tap = live.map(|l| l.tap());
    let recorder = recording.open(scenario, text, Mode::Fused.name(), tap)?;
    let report = run_fused_recorded(scenario, recorder, || {
        crate::signals::stop_signal().is_some()
    })?;
    Ok((report, crate::signals::stop_signal()))
}

/// The metrics JSON (to its file or stdout) and the table.
fn print_report(
    args: &RunArgs,
    scenario: &Scenario,
    report: &MetricsReport,
) -> Result<(), CliError> {
    let json = || serde_json::to_string_pretty(report).expect("metrics serialize") + "\n";
    match &args.metrics_json {
        Some(p) if is_stdout(p) => crate::console::out(&json()).map_err(CliError::Stdout)?,
        Some(p) => outputs::write_atomically(p, json())?,
        None => {}
    }
    if !args.quiet && !args.metrics_json.as_deref().is_some_and(is_stdout) {
        crate::console::out(&crate::report::run_table(scenario, report))
            .map_err(CliError::Stdout)?;
    }
    Ok(())
}

/// How the run ends for the command: interrupted (128 + the signal), diverged, or with
/// faults nobody scheduled under `--strict` (exit 1), completed after faults nobody scheduled
/// (exit 3, unless `--accept-unscheduled`), else fine.
fn check_outcome(
    args: &RunArgs,
    report: &MetricsReport,
    interrupted: Option<i32>,
) -> Result<(), CliError> {
    if let Some(sig) = interrupted {
        if let Some(r) = &report.recording {
            eprintln!(
                "platoon: interrupted; recording finished in {}",
                r.path.display()
            );
        }
        return Err(CliError::Interrupted(sig));
    }
    if report.diverged {
        let at = report
            .fault_events
            .iter()
            .find(|e| matches!(e.detail, EventDetail::Diverged {}))
            .map(|e| (e.step, e.t));
        return Err(CliError::Diverged { at });
    }
    if args.strict {
        let unscheduled: Vec<String> = report
            .fault_events
            .iter()
            .filter(|e| matches!(e.detail, EventDetail::FaultDetected { .. }))
            .map(event_line)
            .collect();
        if !unscheduled.is_empty() {
            return Err(CliError::Unscheduled(unscheduled));
        }
    }
    if !args.accept_unscheduled && !report.failed_vehicles.is_empty() {
        return Err(CliError::CompletedWithUnscheduled(
            report
                .failed_vehicles
                .iter()
                .map(|f| format!("vehicle {} at step {} ({})", f.vehicle, f.step, f.cause))
                .collect(),
        ));
    }
    Ok(())
}
