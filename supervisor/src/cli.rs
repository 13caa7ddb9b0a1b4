//! The `platoon` command line and what each subcommand does. Its commands, flags and exit
//! statuses are a contract other tools rely on (README, "Commands").

use crate::console::note;
use crate::fused::{diverged_event, run_fused, FusedEnd};
use crate::outputs::{self, Kind, Output, OutputError};
use crate::report;
use crate::runtime::{run_processes, Pacing, ProcessOutcome, ProcessRun, StreamCount, Unscheduled};
use clap::{Args, Parser, Subcommand, ValueEnum};
use platoon_analysis::{MetricsAccumulator, RunMetrics};
use platoon_model::sink::{Fanout, NotableEvents, StepSink};
use platoon_model::{
    to_step, validate_faults, ControllerKind, EndReason, Event, EventDetail, FaultSpec, Override,
    Scenario, ScenarioError, ScenarioSource,
};
use platoon_recording::{RecordSummary, Recorder};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Debug, Parser)]
#[command(
    name = "platoon",
    version,
    about = "Multi-process simulator of a vehicle platoon under the robust bidirectional controller of Boo, Jo, Chwa"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run a scenario (default: the paper's simulation scenario, built in).
    Run(RunArgs),
    /// Run several controllers on one scenario and tabulate them next to the paper's numbers.
    Compare(CompareArgs),
    /// Print the resolved scenario (after every override) as TOML.
    Show(ScenarioArgs),
    /// Print the JSON Schema of a resolved scenario.
    Schema,
    /// Measure steps/s per platoon size: fused, the process floor, lockstep, lockstep recorded.
    Bench(BenchArgs),
    /// Run a grid of fused runs over scenario keys, controllers, seeds and faults in parallel;
    /// write one row per run (CSV, JSON), a summary over the seeds and a plot per metric.
    Sweep(crate::sweep::SweepArgs),
    /// Sum up a recording: duration, steps, channels, compression, metadata, the run's identity.
    Info(crate::inspect::InfoArgs),
    /// Tell a recorded run's story: identity, events in step order, metrics recomputed.
    Inspect(crate::inspect::InspectArgs),
    /// Write what is intact of a truncated recording as a finished, indexed copy.
    Recover(crate::inspect::RecoverArgs),
    /// Draw the paper's figures of a recorded run as PNG files.
    Plot(crate::plot::PlotArgs),
    /// (internal) Run the plant of a supervised run.
    #[command(name = "__plant", hide = true)]
    Plant(PlantRoleArgs),
    /// (internal) Run one vehicle agent of a supervised run.
    #[command(name = "__vehicle-agent", hide = true)]
    VehicleAgent(AgentRoleArgs),
}

#[derive(Debug, Args)]
pub struct BenchArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Comma-separated platoon sizes (followers).
    #[arg(long, value_delimiter = ',', default_value = "6")]
    pub sizes: Vec<usize>,
    /// Write the bench JSON here.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Replace an existing output file that platoon did not write (regular files only).
    #[arg(long)]
    pub force: bool,
    /// Repetitions of every measurement (medians are reported, with the spread).
    #[arg(long, default_value_t = 3)]
    pub repeat: usize,
    /// Seconds of each real-time run at the scenario's period and size (0: none).
    #[arg(long, value_name = "SECONDS", default_value_t = 10.0)]
    pub realtime: f64,
    /// Length of the long recorded run whose `/scene` + `/tf` bytes are compared with a run
    /// of the scenario's length (fused, the scenario's size; 0: none).
    #[arg(long, value_name = "SECONDS", default_value_t = 200.0)]
    pub scene_growth: f64,
}

/// Arguments of the plant process (the scenario and namespace come in the environment).
#[derive(Debug, Clone, Args)]
pub struct PlantRoleArgs {
    #[arg(long, value_enum, default_value_t = Mode::Lockstep)]
    pub mode: Mode,
}

/// Arguments of a vehicle-agent process.
#[derive(Debug, Clone, Args)]
pub struct AgentRoleArgs {
    /// Vehicle id (0 = leader).
    #[arg(long)]
    pub vehicle: usize,
    /// Answer every step at once with a zero control (no math): the benchmark floor.
    #[arg(long)]
    pub floor: bool,
    #[arg(long, value_enum, default_value_t = Mode::Lockstep)]
    pub mode: Mode,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// 1 plant + n+1 agent processes; the plant is the clock (deterministic).
    Lockstep,
    /// 1 plant + n+1 agent processes; steps paced on the wall clock at dt.
    Realtime,
    /// The plant and every agent in one process (the reference for process runs).
    Fused,
}

impl Mode {
    pub fn name(self) -> &'static str {
        match self {
            Mode::Lockstep => "lockstep",
            Mode::Realtime => "realtime",
            Mode::Fused => "fused",
        }
    }
}

/// Options that shape the scenario.
#[derive(Debug, Clone, Args)]
pub struct ScenarioArgs {
    /// Scenario TOML file, read on top of the built-in paper-sim scenario.
    pub scenario: Option<PathBuf>,
    /// Platoon control method.
    #[arg(long, value_parser = parse_controller)]
    pub controller: Option<ControllerKind>,
    /// Number of followers.
    #[arg(long)]
    pub followers: Option<usize>,
    /// Seed of every random stream (0 to 18446744073709551615; hexadecimal after 0x).
    #[arg(long, value_parser = parse_seed)]
    pub seed: Option<u64>,
    /// Simulated time [s].
    #[arg(long)]
    pub duration: Option<f64>,
    /// Control period [s].
    #[arg(long)]
    pub dt: Option<f64>,
    /// Override any scenario key: `key.path=value` (repeatable; array entries by index, e.g.
    /// `disturbances.0.profile.amplitude=0.2`). Applied before the named options above.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Schedule a fault: `KIND:VEHICLE@START[+DURATION][,key=value...]` (repeatable), e.g.
    /// `kill:3@8`, `restart:3@10`, `stall:2@9+0.5`, `delay:4@5+2,ms=20`,
    /// `v2v:3@5+2,loss=0.3,delay_steps=20`, `sensor:4@5+1,dropout=true`. Added to the
    /// scenario's `[[faults]]`.
    #[arg(long = "fault", value_name = "SPEC")]
    pub fault: Vec<String>,
}

#[derive(Debug, Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// How the platoon is run.
    #[arg(long, value_enum, default_value_t = Mode::Lockstep)]
    pub mode: Mode,
    /// The MCAP recording [default: <scenario name>.mcap].
    #[arg(long, value_name = "FILE.mcap")]
    pub out: Option<PathBuf>,
    /// Do not record.
    #[arg(long, conflicts_with = "out")]
    pub no_record: bool,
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
    /// Serve the running platoon to Foxglove over its WebSocket protocol at ADDR (HOST:PORT;
    /// port 0 picks a free one), on the same topics as the recording [default ADDR:
    /// 127.0.0.1:8765]. Most useful with `--mode realtime`.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = crate::live::DEFAULT_ADDR)]
    pub live: Option<String>,
}

#[derive(Debug, Args)]
pub struct CompareArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Comma-separated methods to compare.
    #[arg(long, value_delimiter = ',', value_parser = parse_controller,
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

fn parse_seed(s: &str) -> Result<u64, String> {
    platoon_model::parse_seed(s).ok_or_else(|| {
        format!("expected a seed in 0..=18446744073709551615 (decimal, or hexadecimal after 0x), got `{s}`")
    })
}

pub(crate) fn parse_controller(s: &str) -> Result<ControllerKind, String> {
    ControllerKind::parse(s).ok_or_else(|| {
        format!(
            "unknown controller `{s}`: expected one of {}",
            ControllerKind::ALL.map(|k| k.name()).join(", ")
        )
    })
}

/// How a command failed: bad input (exit 2), a run or a write that failed (exit 1), or a stop
/// signal (128 + the signal).
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error("{path}: cannot write: {source}")]
    Write {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("cannot write to standard output: {0}")]
    Stdout(#[source] std::io::Error),
    #[error("{0}")]
    RunFailed(String),
    #[error("interrupted by signal {0} ({name})", name = signal_name(*.0))]
    Interrupted(i32),
    #[error(transparent)]
    Look(#[from] crate::inspect::LookError),
    #[error(transparent)]
    Live(#[from] crate::live::LiveError),
}

impl CliError {
    pub fn exit_code(&self) -> i32 {
        match self {
            CliError::Scenario(_) | CliError::Output(_) | CliError::Live(_) => 2,
            CliError::Write { .. } | CliError::Stdout(_) | CliError::RunFailed(_) => 1,
            CliError::Interrupted(sig) => 128 + sig,
            CliError::Look(e) => e.exit_code(),
        }
    }
}

fn signal_name(sig: i32) -> &'static str {
    match sig {
        libc::SIGHUP => "SIGHUP",
        libc::SIGINT => "SIGINT",
        libc::SIGTERM => "SIGTERM",
        _ => "a signal",
    }
}

/// Writes `text` to stdout.
pub(crate) fn print_out(text: &str) -> Result<(), CliError> {
    crate::console::out(text).map_err(CliError::Stdout)
}

/// The whole `platoon` command: parses the arguments, runs the command, prints its error, and
/// returns the exit status. Nothing it prints panics: a closed or full stdout is exit 1 with the
/// cause on stderr, a closed or full stderr exit 1.
pub fn command_line() -> i32 {
    use clap::Parser;
    let code = match Cli::try_parse() {
        Ok(cli) => match execute(cli) {
            Ok(()) => 0,
            Err(e) => {
                note!("error: {e}");
                e.exit_code()
            }
        },
        // --help and --version go to stdout
        Err(e) if !e.use_stderr() => match print_out(&e.render().to_string()) {
            Ok(()) => 0,
            Err(e) => {
                note!("error: {e}");
                1
            }
        },
        Err(e) => {
            note!("{}", e.render().to_string().trim_end());
            e.exit_code()
        }
    };
    if code == 0 && crate::console::stderr_failed() {
        1
    } else {
        code
    }
}

impl ScenarioArgs {
    /// The scenario after the file, the `--set` overrides and the named options.
    pub fn resolve(&self) -> Result<Scenario, ScenarioError> {
        self.resolve_with(&[])
    }

    /// [`ScenarioArgs::resolve`] with `extra` overrides applied last (a sweep's varied keys).
    pub fn resolve_with(&self, extra: &[Override]) -> Result<Scenario, ScenarioError> {
        let source = match &self.scenario {
            Some(p) => ScenarioSource::File(p.clone()),
            None => ScenarioSource::BuiltIn,
        };
        let mut overrides: Vec<Override> = self.set.iter().map(|s| Override::set(s)).collect();
        if let Some(k) = self.controller {
            let spec = format!("controller.kind=\"{}\"", k.name());
            overrides.push(Override::option("--controller", k.name(), spec));
        }
        if let Some(n) = self.followers {
            let spec = format!("platoon.followers={n}");
            overrides.push(Override::option("--followers", &n.to_string(), spec));
        }
        if let Some(s) = self.seed {
            // TOML integers stop at i64::MAX; a larger seed goes in as a string
            let spec = if i64::try_from(s).is_ok() {
                format!("seed={s}")
            } else {
                format!("seed=\"{s}\"")
            };
            overrides.push(Override::option("--seed", &s.to_string(), spec));
        }
        // --dt before --duration: a duration that is no whole number of steps is blamed on
        // --duration when both are given
        if let Some(d) = self.dt {
            let spec = format!("time.dt={d:?}");
            overrides.push(Override::option("--dt", &seconds(d), spec));
        }
        if let Some(d) = self.duration {
            let spec = format!("time.duration={d:?}");
            overrides.push(Override::option("--duration", &seconds(d), spec));
        }
        overrides.extend(extra.iter().cloned());
        let mut scenario = Scenario::resolve_with(source, &overrides)?;
        self.add_faults(&mut scenario)?;
        Ok(scenario)
    }

    /// Adds the `--fault` specs to the scenario's faults and validates them there.
    fn add_faults(&self, scenario: &mut Scenario) -> Result<(), ScenarioError> {
        let first = scenario.faults.len();
        for spec in &self.fault {
            let f = FaultSpec::parse(spec).map_err(|e| ScenarioError::Override {
                origin: format!("--fault `{spec}`"),
                message: e.message,
            })?;
            scenario.faults.push(f);
        }
        let t = &scenario.time;
        validate_faults(
            &scenario.faults,
            scenario.platoon.followers,
            t.dt,
            t.duration,
        )
        .map_err(|platoon_model::KeyProblem { key, message }| {
            // `faults[i].field`: a `--fault` when i is past the scenario's own faults
            let index = key
                .strip_prefix("faults[")
                .and_then(|r| r.split(']').next())
                .and_then(|i| i.parse::<usize>().ok());
            match index.filter(|i| *i >= first) {
                Some(i) => ScenarioError::Override {
                    origin: format!("--fault `{}`", self.fault[i - first]),
                    message: format!(
                        "{}: {message}",
                        key.split_once('.').map_or(key.as_str(), |(_, f)| f)
                    ),
                },
                None => ScenarioError::Invalid {
                    origin: "scenario".into(),
                    key,
                    message,
                },
            }
        })
    }
}

/// A scheduled fault as the metrics JSON reports it.
#[derive(Debug, Clone, Serialize)]
pub struct FaultReport {
    #[serde(flatten)]
    pub spec: FaultSpec,
    /// The step at which it acts.
    pub step: u64,
    /// A line for people.
    pub description: String,
    /// Its `fault_applied` event was seen (false when the run ended before).
    pub applied: bool,
}

fn fault_reports(scenario: &Scenario, events: &[Event]) -> Vec<FaultReport> {
    scenario
        .faults
        .iter()
        .enumerate()
        .map(|(i, f)| FaultReport {
            spec: f.clone(),
            step: to_step(f.start(), scenario.time.dt),
            description: f.describe(),
            applied: events
                .iter()
                .any(|e| matches!(e.detail, EventDetail::FaultApplied { index, .. } if index == i)),
        })
        .collect()
}

/// A number of seconds as a user would write it: `0.002`, `20`, `1e-12`.
fn seconds(d: f64) -> String {
    let plain = d.to_string();
    if plain.len() > 12 {
        format!("{d:e}")
    } else {
        plain
    }
}

/// The metrics JSON, whose keys are a contract (README, "Metrics"), plus the details of
/// [`RunMetrics`].
#[derive(Debug, Clone, Serialize)]
pub struct MetricsReport {
    pub scenario: String,
    pub controller: ControllerKind,
    pub mode: &'static str,
    pub followers: usize,
    pub seed: u64,
    pub steps: u64,
    pub dt: f64,
    pub look_ahead: f64,
    pub e_xy_mae_cm: f64,
    pub e_theta_mae_deg: f64,
    pub e_xy_rmse_cm: f64,
    pub e_theta_rmse_deg: f64,
    /// The four numbers of (41) over the samples from t = 5 s on (after the start-up
    /// transient).
    pub e_xy_mae_cm_from_5s: f64,
    pub e_theta_mae_deg_from_5s: f64,
    pub e_xy_rmse_cm_from_5s: f64,
    pub e_theta_rmse_deg_from_5s: f64,
    pub wall_s: f64,
    pub steps_per_s: f64,
    pub deadline_misses: u64,
    /// The plant's step latency (process runs), wall clock [us].
    pub step_latency: Option<platoon_analysis::StepLatencyMetrics>,
    /// CPU time of the supervisor process of a process run: collecting, recording (with its
    /// compression worker), supervising [s].
    pub supervisor_cpu_s: Option<f64>,
    /// One line per notable event (faults, detections, mode changes, collisions, the end).
    pub events: Vec<String>,
    pub diverged: bool,
    /// How the steps ended: `completed`, `diverged` or `stopped`.
    pub end: &'static str,
    /// The scheduled faults, what they are and when they acted.
    pub faults: Vec<FaultReport>,
    /// Smallest bumper-to-bumper gap between consecutive vehicles [m].
    pub min_gap_m: Option<f64>,
    pub collisions: u64,
    /// Faults nobody scheduled (process runs), with their cause.
    pub unscheduled: Vec<Unscheduled>,
    /// The notable events as recorded (structured).
    pub fault_events: Vec<Event>,
    /// Published and recorded samples per stream (process runs).
    pub streams: Vec<StreamCount>,
    /// The finished recording, if the run recorded.
    pub recording: Option<RecordSummary>,
    pub details: RunMetrics,
}

impl MetricsReport {
    /// The report of a run of `scenario` in `mode`.
    #[allow(clippy::too_many_arguments)]
    fn new(
        scenario: &Scenario,
        mode: Mode,
        details: RunMetrics,
        end: EndReason,
        wall_s: f64,
        notable: Vec<Event>,
        recording: Option<RecordSummary>,
        unscheduled: Vec<Unscheduled>,
        streams: Vec<StreamCount>,
    ) -> MetricsReport {
        let events = notable.iter().map(report::event_line).collect();
        MetricsReport {
            scenario: scenario.name.clone(),
            controller: scenario.controller.kind,
            mode: mode.name(),
            followers: scenario.platoon.followers,
            seed: scenario.seed,
            steps: details.steps,
            dt: scenario.time.dt,
            look_ahead: scenario.platoon.look_ahead,
            e_xy_mae_cm: details.e_xy_mae_cm,
            e_theta_mae_deg: details.e_theta_mae_deg,
            e_xy_rmse_cm: details.e_xy_rmse_cm,
            e_theta_rmse_deg: details.e_theta_rmse_deg,
            e_xy_mae_cm_from_5s: details.e_xy_mae_cm_from_5s,
            e_theta_mae_deg_from_5s: details.e_theta_mae_deg_from_5s,
            e_xy_rmse_cm_from_5s: details.e_xy_rmse_cm_from_5s,
            e_theta_rmse_deg_from_5s: details.e_theta_rmse_deg_from_5s,
            wall_s,
            steps_per_s: details.steps as f64 / wall_s.max(1e-9),
            deadline_misses: details.deadline_misses,
            step_latency: details.step_latency,
            supervisor_cpu_s: None,
            events,
            diverged: end == EndReason::Diverged || !details.finite,
            end: match end {
                EndReason::Completed => "completed",
                EndReason::Diverged => "diverged",
                EndReason::Stopped => "stopped",
            },
            faults: fault_reports(scenario, &notable),
            min_gap_m: details.min_gap_m,
            collisions: details.collisions,
            unscheduled,
            fault_events: notable,
            streams,
            recording,
            details,
        }
    }
}

/// Runs `scenario` fused and gathers its metrics.
pub fn run_and_measure(scenario: &Scenario) -> MetricsReport {
    run_fused_recorded(scenario, None, || false).expect("no recorder, no recording error")
}

/// Runs `scenario` fused, recording to `recorder` if given, and gathers its metrics; `stop`
/// is asked between steps whether to end early.
pub fn run_fused_recorded(
    scenario: &Scenario,
    recorder: Option<Recorder>,
    stop: impl FnMut() -> bool,
) -> Result<MetricsReport, CliError> {
    run_fused_with(scenario, recorder, None, stop)
}

/// [`run_fused_recorded`], the steps and events also to `extra` (the curves of `compare`).
fn run_fused_with(
    scenario: &Scenario,
    mut recorder: Option<Recorder>,
    extra: Option<&mut dyn StepSink>,
    stop: impl FnMut() -> bool,
) -> Result<MetricsReport, CliError> {
    let started = Instant::now();
    let mut metrics = MetricsAccumulator::new(scenario);
    let mut notable = NotableEvents::default();
    let end = {
        let mut sinks: Vec<&mut dyn StepSink> = vec![&mut metrics, &mut notable];
        if let Some(r) = recorder.as_mut() {
            sinks.push(r);
        }
        if let Some(e) = extra {
            sinks.push(e);
        }
        let mut fanout = Fanout::new(scenario, sinks);
        let recording = |e| CliError::RunFailed(format!("recording: {e}"));
        let end = run_fused(scenario, &mut fanout, stop).map_err(recording)?;
        if let FusedEnd::Diverged { step, t } = end {
            fanout.event(&diverged_event(step, t)).map_err(recording)?;
        }
        end
    };
    let recording = match recorder {
        Some(r) => r.finish().map_err(|e| CliError::RunFailed(e.to_string()))?,
        None => None,
    };
    let wall_s = started.elapsed().as_secs_f64();
    let end = match end {
        FusedEnd::Completed { .. } => EndReason::Completed,
        FusedEnd::Diverged { .. } => EndReason::Diverged,
        FusedEnd::Stopped { .. } => EndReason::Stopped,
    };
    Ok(MetricsReport::new(
        scenario,
        Mode::Fused,
        metrics.finish(),
        end,
        wall_s,
        notable.0,
        recording,
        Vec::new(),
        Vec::new(),
    ))
}

/// Writes `text` to `path` through a temporary file of its own in the same directory, so that a
/// reader never sees half a file (the output was checked and locked by [`outputs::claim`]).
pub fn write_atomically(path: &Path, text: &str) -> Result<(), CliError> {
    use std::io::Write;
    let err = |source| CliError::Write {
        path: path.display().to_string(),
        source,
    };
    let tmp = outputs::temp_path(path, "tmp");
    let written = std::fs::File::options()
        .write(true)
        .create_new(true)
        .open(&tmp)
        .and_then(|mut f| f.write_all(text.as_bytes()).and_then(|()| f.sync_all()))
        .and_then(|()| std::fs::rename(&tmp, path));
    written.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        err(e)
    })
}

pub fn execute(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::Run(args) => run(args),
        Command::Compare(args) => compare(args),
        Command::Show(args) => print_out(&args.resolve()?.to_toml()),
        Command::Schema => print_out(&Scenario::json_schema()),
        Command::Bench(args) => crate::bench::bench(args),
        Command::Sweep(args) => crate::sweep::sweep(args),
        Command::Info(args) => Ok(crate::inspect::info(&args)?),
        Command::Inspect(args) => Ok(crate::inspect::inspect(&args)?),
        Command::Recover(args) => Ok(crate::inspect::recover_command(&args)?),
        Command::Plot(args) => Ok(crate::plot::plot(&args)?),
        Command::Plant(args) => crate::roles::plant_role(&args),
        Command::VehicleAgent(args) => crate::roles::agent_role(&args),
    }
}

fn scenario_text(args: &ScenarioArgs, resolved: &Scenario) -> String {
    args.scenario
        .as_ref()
        .and_then(|p| platoon_model::read_scenario_file(p).ok())
        .unwrap_or_else(|| resolved.to_toml())
}

impl ScenarioArgs {
    /// The files the command reads.
    pub(crate) fn inputs(&self) -> Vec<&Path> {
        self.scenario.iter().map(PathBuf::as_path).collect()
    }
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

fn run(args: RunArgs) -> Result<(), CliError> {
    let scenario = args.scenario.resolve()?;
    let outs = run_outputs(&args, &scenario)?;
    let _claim = outputs::claim(&args.scenario.inputs(), &outs, args.force)?;
    let record = outs
        .iter()
        .find(|o| o.kind == Kind::Recording)
        .map(|o| o.path.clone());
    crate::signals::install_stop_handlers();
    let live = match &args.live {
        Some(addr) => {
            let server = crate::live::LiveServer::bind(addr)?;
            note!("platoon: live view on ws://{}", server.addr());
            Some(std::sync::Arc::new(server))
        }
        None => None,
    };
    if !args.quiet {
        note!(
            "platoon: {} ({}), {} followers, {} steps of {} s, mode {}{}",
            scenario.name,
            scenario.controller.kind,
            scenario.platoon.followers,
            scenario.time.steps(),
            scenario.time.dt,
            args.mode.name(),
            record
                .as_ref()
                .map(|p| format!(", recording to {}", p.display()))
                .unwrap_or_default()
        );
    }
    let text = scenario_text(&args.scenario, &scenario);
    let (report, interrupted) = match args.mode {
        Mode::Fused => {
            let mut recorder = match &record {
                Some(p) => Some(
                    Recorder::create(p, &scenario, &text, Mode::Fused.name())
                        .map_err(|e| CliError::RunFailed(e.to_string()))?,
                ),
                None => live
                    .as_ref()
                    .map(|_| Recorder::without_file(&scenario, Mode::Fused.name())),
            };
            if let (Some(r), Some(l)) = (recorder.as_mut(), &live) {
                r.add_tap(l.tap());
            }
            crate::signals::install_stop_handlers();
            let report = run_fused_recorded(&scenario, recorder, || {
                crate::signals::stop_signal().is_some()
            })?;
            (report, crate::signals::stop_signal())
        }
        Mode::Lockstep | Mode::Realtime => {
            let pacing = if args.mode == Mode::Lockstep {
                Pacing::Lockstep
            } else {
                Pacing::Realtime
            };
            let run = ProcessRun {
                pacing,
                record: record.clone(),
                scenario_text: text,
                progress: !args.quiet && std::io::IsTerminal::is_terminal(&std::io::stderr()),
                echo_logs: false,
                floor: false,
                live: live.clone(),
            };
            let out =
                run_processes(&scenario, &run).map_err(|e| CliError::RunFailed(e.to_string()))?;
            let interrupted = out.interrupted;
            (process_report(&scenario, args.mode, out), interrupted)
        }
    };
    let json = || serde_json::to_string_pretty(&report).expect("metrics serialize") + "\n";
    match &args.metrics_json {
        Some(p) if is_stdout(p) => print_out(&json())?,
        Some(p) => write_atomically(p, &json())?,
        None => {}
    }
    if !args.quiet && !args.metrics_json.as_deref().is_some_and(is_stdout) {
        print_out(&report::run_table(&scenario, &report))?;
    }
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
            .map(|e| format!(" at step {} (t = {:.3} s)", e.step, e.t))
            .unwrap_or_default();
        return Err(CliError::RunFailed(format!(
            "the platoon diverged{at}: a state became non-finite or an error exceeded {} m",
            crate::fused::DIVERGENCE_LIMIT_M
        )));
    }
    if args.strict {
        let unscheduled: Vec<String> = report
            .fault_events
            .iter()
            .filter(|e| matches!(e.detail, EventDetail::FaultDetected { .. }))
            .map(report::event_line)
            .collect();
        if !unscheduled.is_empty() {
            return Err(CliError::RunFailed(format!(
                "--strict: faults nobody scheduled: {}",
                unscheduled.join("; ")
            )));
        }
    }
    Ok(())
}

fn process_report(scenario: &Scenario, mode: Mode, out: ProcessOutcome) -> MetricsReport {
    let end = match (out.end, out.interrupted) {
        (Some(e), _) => e,
        (None, Some(_)) => EndReason::Stopped,
        (None, None) => EndReason::Completed,
    };
    let supervisor_cpu_s = out.supervisor_cpu_s;
    let mut report = MetricsReport::new(
        scenario,
        mode,
        out.metrics,
        end,
        out.wall_s,
        out.notable,
        out.recording,
        out.unscheduled,
        out.streams,
    );
    report.supervisor_cpu_s = Some(supervisor_cpu_s);
    report
}

fn compare(args: CompareArgs) -> Result<(), CliError> {
    let base = args.scenario.resolve()?;
    let mut files = vec![
        ("compare.md", Kind::CompareMarkdown),
        ("compare.json", Kind::CompareJson),
    ];
    files.extend(crate::plot::overlay_files());
    let inputs = args.scenario.inputs();
    let _claim = match &args.out {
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
        let mut curves = platoon_analysis::RunSeries::new(&s, kind.name());
        rows.push(
            run_fused_with(&s, None, Some(&mut curves), || false)
                .expect("no recorder, no recording error"),
        );
        series.push(curves);
    }
    let md = report::compare_markdown(&base, &rows);
    if let Some(dir) = &args.out {
        write_atomically(&dir.join("compare.md"), &md)?;
        let json = serde_json::to_string_pretty(&rows).expect("metrics serialize");
        write_atomically(&dir.join("compare.json"), &(json + "\n"))?;
        crate::plot::write_overlays(&series, dir, args.quiet)
            .map_err(|e| CliError::RunFailed(e.to_string()))?;
    }
    if !args.quiet {
        print_out(&md)?;
    }
    Ok(())
}
