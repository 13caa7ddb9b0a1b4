//! `platoon bench`: steps per second per platoon size, four ways side by side (fused; the
//! messaging floor, agents answering at once without math or recording; lockstep; lockstep
//! recorded), repeated and reported as medians with the spread, and the real-time behaviour at
//! the scenario's period (deadline misses, the plant's step latency).

use crate::args::{Mode, ScenarioArgs};
use crate::console::note;
use crate::error::{BenchError, CliError, SceneGrowthError};
use crate::fused::run_fused;
use crate::live::{LiveRate, LiveServer, DEFAULT_RATE_HZ};
use crate::live_client::watch_everything;
use crate::measure::{process_run, process_run_live, rate, run_and_measure};
use crate::outputs::{self, write_atomically, Kind, Output};
use crate::runtime::Pacing;
use clap::Args;
use platoon_model::sink::Fanout;
use platoon_model::topics::mcap as topic;
use platoon_model::{ControllerKind, Scenario, ScenarioError};
use platoon_recording::{Profile, RecordingPlan};
use serde::Serialize;
use std::fmt::Write;
use std::path::{Path, PathBuf};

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
    /// Also time the scenario with a program of your own as vehicle VEHICLE's agent (as
    /// `run --agent`; repeatable), lockstep and recorded, against the all-built-in run.
    #[arg(long = "agent", value_name = "VEHICLE=COMMAND")]
    pub agent: Vec<String>,
    /// Also time the scenario with vehicle VEHICLE's agent over Zenoh on loopback TCP (as
    /// `run --remote`, the agent a `platoon agent` process), lockstep and for `--realtime`
    /// seconds in real time, against the all-local run. Needs `--features zenoh`.
    #[arg(long, value_name = "VEHICLE")]
    pub remote: Option<usize>,
}

/// `--agent`: the scenario with programs of the user's own as agents, lockstep and recorded,
/// side by side with the same run of built-in agents.
#[derive(Debug, Clone, Serialize)]
pub struct AgentBench {
    pub followers: usize,
    pub agents: Vec<platoon_model::AgentSpec>,
    pub repeats: usize,
    pub steps: u64,
    /// Steps the runs with the agents made.
    pub steps_run: u64,
    pub recorded_steps_per_s: Stat,
    /// Launch to finished recording [s].
    pub recorded_wall_s: Stat,
    pub built_in_recorded_steps_per_s: Stat,
    pub built_in_recorded_wall_s: Stat,
}

pub use crate::measure::Stat;

/// One row of `platoon bench` (the bench JSON contract: `followers`, `fused_steps_per_s`,
/// `floor_steps_per_s`, `lockstep_steps_per_s`, `lockstep_recorded_steps_per_s`, as medians),
/// with the spread of every figure and the wall times.
#[derive(Debug, Clone, Serialize)]
pub struct BenchRow {
    pub followers: usize,
    /// The method the row ran ([`bench_scenario`]: beyond [`LONGEST_PAPER_PLATOON`]
    /// followers, proposed and C1 with the long-platoon tuning).
    pub controller: String,
    /// Steps of the scenario.
    pub steps: u64,
    /// Steps the runs made: fewer than `steps` when the platoon diverged (every mode stops at
    /// the same step: lockstep equals fused). The rates are over the steps run.
    pub steps_run: u64,
    pub repeats: usize,
    pub fused_steps_per_s: f64,
    /// Same processes and messages, agents answer at once, no math, no recording.
    pub floor_steps_per_s: f64,
    pub lockstep_steps_per_s: f64,
    pub lockstep_recorded_steps_per_s: f64,
    /// Recorded over unrecorded lockstep speed, per repetition (the two run side by side).
    pub recorded_over_lockstep: Stat,
    /// Launch to finished recording, lockstep recorded [s].
    pub lockstep_recorded_wall_s: f64,
    pub lockstep_wall_s: f64,
    pub recording_bytes: u64,
    /// The same recorded run in the `ros2` profile (`run --profile ros2`, its default
    /// compression: none): steps/s, over unrecorded lockstep per repetition, bytes.
    pub lockstep_ros2_recorded_steps_per_s: f64,
    pub ros2_recorded_over_lockstep: Stat,
    pub ros2_recording_bytes: u64,
    /// Bytes of `/scene` and `/tf` in the recording.
    pub scene_bytes: u64,
    pub spread: RowSpread,
}

/// The spread of the row's figures over the repetitions.
#[derive(Debug, Clone, Serialize)]
pub struct RowSpread {
    pub fused_steps_per_s: Stat,
    pub floor_steps_per_s: Stat,
    pub lockstep_steps_per_s: Stat,
    pub lockstep_recorded_steps_per_s: Stat,
    pub lockstep_recorded_wall_s: Stat,
    pub lockstep_ros2_recorded_steps_per_s: Stat,
}

/// The real-time runs: deadline misses and the plant's step latency.
#[derive(Debug, Clone, Serialize)]
pub struct RealtimeBench {
    pub followers: usize,
    pub dt: f64,
    pub duration_s: f64,
    pub repeats: usize,
    /// Missed deadlines over control slots (steps x vehicles).
    pub miss_rate: Stat,
    /// The same with one live-view client subscribed to every channel (`--live`, the default
    /// display rate).
    pub miss_rate_one_live_client: Stat,
    /// Messages that client received per run.
    pub live_client_messages: Stat,
    pub step_latency_p50_us: Stat,
    pub step_latency_p99_us: Stat,
    pub step_latency_max_us: Stat,
}

#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    pub scenario: String,
    pub dt: f64,
    pub duration: f64,
    pub rows: Vec<BenchRow>,
    pub realtime: Option<RealtimeBench>,
    pub scene_growth: Option<SceneGrowth>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub agents: Option<AgentBench>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub remote: Option<super::bench_remote::RemoteBench>,
}

/// How `/scene` and `/tf` grow with the length of a run: two recorded runs of the scenario that
/// differ only in length (message bytes before compression).
#[derive(Debug, Clone, Serialize)]
pub struct SceneGrowth {
    pub followers: usize,
    pub short_s: f64,
    pub long_s: f64,
    pub short_bytes: u64,
    pub long_bytes: u64,
    /// `long_bytes / short_bytes`; linear growth gives `long_s / short_s`.
    pub ratio: f64,
}

/// The longest platoon the paper's proposed method and C1 hold on the paper scenario (docs/studies.md,
/// "Long platoons": 16 followers diverge at 15.9 s, 64 at 4.5 s).
pub const LONGEST_PAPER_PLATOON: usize = 14;

/// `scenarios/long-platoon.toml`, whose q of (8) and AISMDOB eta, eta-bar hold 64 followers.
const LONG_PLATOON_TOML: &str = include_str!("../../../scenarios/long-platoon.toml");

/// The scenario a bench row of `n` followers runs, and the name of its method: the
/// scenario's, except that beyond [`LONGEST_PAPER_PLATOON`] followers the paper's proposed
/// method and C1 (which diverge there) take q and the observer's eta, eta-bar of
/// `scenarios/long-platoon.toml`, which hold 64 followers for the whole run (C3 also lives
/// there, but some of its commands are refused by the plant at 64); so every row measures a
/// platoon that lives, with the same law and the same work per step.
pub fn bench_scenario(base: &Scenario, n: usize) -> (Scenario, String) {
    let mut s = base.clone();
    s.platoon.followers = n;
    let kind = base.controller.kind;
    let diverges = matches!(kind, ControllerKind::Proposed | ControllerKind::C1);
    if !(diverges && n > LONGEST_PAPER_PLATOON && base.vehicles.is_empty()) {
        return (s, kind.to_string());
    }
    let tuned = Scenario::resolve_text("scenarios/long-platoon.toml", LONG_PLATOON_TOML)
        .expect("the shipped long-platoon scenario is valid")
        .controller;
    let c = &mut s.controller;
    c.q = tuned.q;
    c.observer.eta = tuned.observer.eta;
    c.observer.eta_bar = tuned.observer.eta_bar;
    let method = format!(
        "{kind}, long-platoon tuning (q = {}, eta = {}, eta_bar = {})",
        c.q, c.observer.eta, c.observer.eta_bar
    );
    (s, method)
}

/// `base` with `n` followers and the method of [`bench_scenario`], validated.
fn sized(base: &Scenario, n: usize) -> Result<(Scenario, String), CliError> {
    let (s, method) = bench_scenario(base, n);
    s.validate()
        .map(|()| (s, method))
        .map_err(|platoon_model::KeyProblem { key, message }| {
            CliError::Scenario(ScenarioError::Invalid {
                origin: format!("--sizes {n}"),
                key,
                message,
            })
        })
}

/// `platoon bench`: runs the bench (see the module docs).
pub fn run(args: BenchArgs) -> Result<(), CliError> {
    let base = args.scenario.resolve()?;
    crate::agent_programs::refuse_agents(&base, "bench")?;
    let with_agents = match args.agent.is_empty() {
        true => None,
        false => {
            let mut s = base.clone();
            crate::agent_programs::add_agent_args(&mut s, &args.agent, Mode::Lockstep)?;
            Some(s)
        }
    };
    if let Some(v) = args.remote {
        let mut s = base.clone();
        crate::agent_programs::add_remote_args(&mut s, &[v], None, Mode::Lockstep)?;
    }
    // every size is checked before the first runs
    args.sizes
        .iter()
        .try_for_each(|&n| sized(&base, n).map(drop))?;
    let outs: Vec<Output> = args
        .json
        .iter()
        .map(|p| Output::new("--json", p, Kind::BenchJson))
        .collect();
    let claim = outputs::claim(&args.scenario.inputs(), &outs, args.force)?;
    let tmp = outputs::ScratchDir::new("bench")?;
    let report = measure(&args, &base, with_agents.as_ref(), &tmp.path)?;
    drop(tmp);
    crate::console::out(&bench_markdown(&report)).map_err(CliError::Stdout)?;
    if let Some(p) = &args.json {
        let json = serde_json::to_string_pretty(&report).expect("bench serializes");
        write_atomically(p, json + "\n")?;
        for line in claim.replaced_lines() {
            note!("platoon bench: {line}");
        }
    }
    Ok(())
}

/// Every measurement of the bench, its temporary recordings in `tmp`.
fn measure(
    args: &BenchArgs,
    base: &Scenario,
    with_agents: Option<&Scenario>,
    tmp: &Path,
) -> Result<BenchReport, CliError> {
    let repeats = args.repeat.max(1);
    let mut rows = Vec::new();
    for &n in &args.sizes {
        let (s, method) = sized(base, n)?;
        rows.push(size_row(&s, method, repeats, tmp)?);
    }
    let realtime = if args.realtime > 0.0 {
        Some(realtime_bench(base, args.realtime, repeats)?)
    } else {
        None
    };
    let scene_growth = if args.scene_growth > 0.0 {
        Some(scene_growth(base, args.scene_growth, tmp)?)
    } else {
        None
    };
    let agents = match with_agents {
        Some(s) => Some(agent_bench(base, s, repeats, tmp)?),
        None => None,
    };
    let remote = match args.remote {
        Some(v) => Some(super::bench_remote::remote_bench(
            base,
            v,
            repeats,
            args.realtime,
        )?),
        None => None,
    };
    Ok(BenchReport {
        scenario: base.name.clone(),
        dt: base.time.dt,
        duration: base.time.duration,
        rows,
        realtime,
        scene_growth,
        agents,
        remote,
    })
}

/// `with_agents` (the scenario with the `--agent` programs) and `base`, lockstep and
/// recorded, `repeats` times each, alternating.
fn agent_bench(
    base: &Scenario,
    with_agents: &Scenario,
    repeats: usize,
    tmp: &Path,
) -> Result<AgentBench, CliError> {
    let (mut rate_a, mut wall_a, mut rate_b, mut wall_b) = (vec![], vec![], vec![], vec![]);
    let mut steps_run = with_agents.time.steps();
    let file = tmp.join("bench-agents.mcap");
    for _ in 0..repeats {
        let a = process_run(with_agents, Pacing::Lockstep, Some(file.clone()), false)?;
        let b = process_run(base, Pacing::Lockstep, Some(file.clone()), false)?;
        let _ = std::fs::remove_file(&file);
        steps_run = steps_run.min(a.metrics.steps);
        rate_a.push(rate(&a));
        wall_a.push(a.wall_s);
        rate_b.push(rate(&b));
        wall_b.push(b.wall_s);
    }
    let r = AgentBench {
        followers: base.platoon.followers,
        agents: with_agents.agents.clone(),
        repeats,
        steps: with_agents.time.steps(),
        steps_run,
        recorded_steps_per_s: Stat::of(&rate_a),
        recorded_wall_s: Stat::of(&wall_a),
        built_in_recorded_steps_per_s: Stat::of(&rate_b),
        built_in_recorded_wall_s: Stat::of(&wall_b),
    };
    note!(
        "with your agents ({}): lockstep recorded {:.0} steps/s, {:.2} s end to end; all built-in {:.0} steps/s, {:.2} s (medians of {repeats})",
        agent_list(&r.agents),
        r.recorded_steps_per_s.median,
        r.recorded_wall_s.median,
        r.built_in_recorded_steps_per_s.median,
        r.built_in_recorded_wall_s.median
    );
    Ok(r)
}

/// `3: python3 examples/follow.py; 5: ...`.
fn agent_list(agents: &[platoon_model::AgentSpec]) -> String {
    agents
        .iter()
        .map(|a| format!("{}: {}", a.vehicle, a.command.join(" ")))
        .collect::<Vec<_>>()
        .join("; ")
}

/// The row of one platoon size: every way to run `s`, `repeats` times.
fn size_row(
    s: &Scenario,
    controller: String,
    repeats: usize,
    tmp: &Path,
) -> Result<BenchRow, CliError> {
    let n = s.platoon.followers;
    let (mut fused, mut floor, mut lockstep, mut recorded, mut recorded_wall) =
        (vec![], vec![], vec![], vec![], vec![]);
    let (mut ratio, mut lockstep_wall) = (vec![], vec![]);
    let (mut ros2, mut ros2_ratio, mut ros2_bytes) = (vec![], vec![], 0);
    let (mut bytes, mut scene_bytes) = (0, 0);
    let mut steps_run = s.time.steps();
    for _ in 0..repeats {
        fused.push(run_and_measure(s).steps_per_s);
        floor.push(rate(&process_run(s, Pacing::Lockstep, None, true)?));
        let plain = process_run(s, Pacing::Lockstep, None, false)?;
        let file = tmp.join(format!("bench-{n}.mcap"));
        let rec = process_run(s, Pacing::Lockstep, Some(file.clone()), false)?;
        let _ = std::fs::remove_file(&file);
        let as_ros2 = RecordingPlan {
            profile: Profile::Ros2,
            ..RecordingPlan::to_file(file.clone())
        };
        let rec_ros2 = process_run_live(s, Pacing::Lockstep, as_ros2, false, None)?;
        let _ = std::fs::remove_file(&file);
        ros2.push(rate(&rec_ros2));
        ros2_ratio.push(rate(&rec_ros2) / rate(&plain));
        ros2_bytes = rec_ros2.recording.as_ref().map_or(0, |r| r.bytes);
        lockstep.push(rate(&plain));
        lockstep_wall.push(plain.wall_s);
        recorded.push(rate(&rec));
        steps_run = steps_run.min(rec.metrics.steps).min(plain.metrics.steps);
        recorded_wall.push(rec.wall_s);
        ratio.push(rate(&rec) / rate(&plain));
        if let Some(r) = &rec.recording {
            bytes = r.bytes;
            scene_bytes = r
                .topic_bytes
                .iter()
                .filter(|(t, _)| *t == "/scene" || *t == "/tf")
                .map(|(_, n)| *n)
                .sum();
        }
    }
    let spread = RowSpread {
        fused_steps_per_s: Stat::of(&fused),
        floor_steps_per_s: Stat::of(&floor),
        lockstep_steps_per_s: Stat::of(&lockstep),
        lockstep_recorded_steps_per_s: Stat::of(&recorded),
        lockstep_recorded_wall_s: Stat::of(&recorded_wall),
        lockstep_ros2_recorded_steps_per_s: Stat::of(&ros2),
    };
    let row = BenchRow {
        followers: n,
        controller,
        steps: s.time.steps(),
        steps_run,
        repeats,
        fused_steps_per_s: spread.fused_steps_per_s.median,
        floor_steps_per_s: spread.floor_steps_per_s.median,
        lockstep_steps_per_s: spread.lockstep_steps_per_s.median,
        lockstep_recorded_steps_per_s: spread.lockstep_recorded_steps_per_s.median,
        recorded_over_lockstep: Stat::of(&ratio),
        lockstep_recorded_wall_s: spread.lockstep_recorded_wall_s.median,
        lockstep_wall_s: Stat::of(&lockstep_wall).median,
        recording_bytes: bytes,
        lockstep_ros2_recorded_steps_per_s: spread.lockstep_ros2_recorded_steps_per_s.median,
        ros2_recorded_over_lockstep: Stat::of(&ros2_ratio),
        ros2_recording_bytes: ros2_bytes,
        scene_bytes,
        spread,
    };
    note!(
        "{n:>4} followers ({}): fused {:>9.0}  floor {:>7.0}  lockstep {:>7.0}  recorded {:>7.0} steps/s ({:.0}% of lockstep, {:.2} s end to end)  ros2 profile {:>7.0} steps/s ({:.0}%), medians of {repeats}",
        row.controller,
        row.fused_steps_per_s,
        row.floor_steps_per_s,
        row.lockstep_steps_per_s,
        row.lockstep_recorded_steps_per_s,
        100.0 * row.recorded_over_lockstep.median,
        row.lockstep_recorded_wall_s,
        row.lockstep_ros2_recorded_steps_per_s,
        100.0 * row.ros2_recorded_over_lockstep.median,
    );
    if row.steps_run < row.steps {
        note!(
            "{n:>4} followers: the platoon diverged at step {} of {}: the rates are over the steps it ran",
            row.steps_run,
            row.steps
        );
    }
    Ok(row)
}

/// Real-time runs of `base` for `seconds`, unrecorded.
fn realtime_bench(
    base: &Scenario,
    seconds: f64,
    repeats: usize,
) -> Result<RealtimeBench, CliError> {
    let mut s = base.clone();
    s.time.duration = (seconds / s.time.dt).round() * s.time.dt;
    let vehicles = (s.platoon.followers + 1) as f64;
    let (mut misses, mut p50, mut p99, mut max) = (vec![], vec![], vec![], vec![]);
    let (mut misses_live, mut messages) = (vec![], vec![]);
    for _ in 0..repeats {
        // one live client subscribed to everything, at the default display rate
        let server = std::sync::Arc::new(
            LiveServer::bind("127.0.0.1:0", LiveRate::Hz(DEFAULT_RATE_HZ))
                .map_err(CliError::Live)?,
        );
        let addr = server.addr();
        let client = std::thread::spawn(move || watch_everything(addr));
        let o = process_run_live(
            &s,
            Pacing::Realtime,
            RecordingPlan::default(),
            false,
            Some(server),
        )?;
        let counts = client
            .join()
            .expect("the live client does not panic")
            .map_err(|e| CliError::Bench(BenchError::LiveClient(e)))?;
        let slots = o.metrics.steps as f64 * vehicles;
        misses_live.push(o.metrics.deadline_misses as f64 / slots.max(1.0));
        messages.push(counts.messages as f64);
        let o = process_run(&s, Pacing::Realtime, None, false)?;
        let slots = o.metrics.steps as f64 * vehicles;
        misses.push(o.metrics.deadline_misses as f64 / slots.max(1.0));
        let l = o
            .metrics
            .step_latency
            .ok_or(CliError::Bench(BenchError::NoStepLatency))?;
        p50.push(l.p50_us);
        p99.push(l.p99_us);
        max.push(l.max_us);
    }
    let r = RealtimeBench {
        followers: s.platoon.followers,
        dt: s.time.dt,
        duration_s: s.time.duration,
        repeats,
        miss_rate: Stat::of(&misses),
        miss_rate_one_live_client: Stat::of(&misses_live),
        live_client_messages: Stat::of(&messages),
        step_latency_p50_us: Stat::of(&p50),
        step_latency_p99_us: Stat::of(&p99),
        step_latency_max_us: Stat::of(&max),
    };
    note!(
        "real time, {} followers at {} s for {} s: {:.3}% deadlines missed ({:.3}% with one live client of everything, {:.0} messages), step latency p50 {:.0} us, p99 {:.0} us, max {:.0} us (medians of {repeats})",
        r.followers,
        r.dt,
        r.duration_s,
        100.0 * r.miss_rate.median,
        100.0 * r.miss_rate_one_live_client.median,
        r.live_client_messages.median,
        r.step_latency_p50_us.median,
        r.step_latency_p99_us.median,
        r.step_latency_max_us.median
    );
    Ok(r)
}

/// `/scene` + `/tf` bytes of fused recorded runs of `base` and of `base` lasting `long_s`.
fn scene_growth(base: &Scenario, long_s: f64, tmp: &Path) -> Result<SceneGrowth, CliError> {
    let bytes = |seconds: f64| {
        scene_bytes(base, seconds, tmp)
            .map_err(|source| CliError::Bench(BenchError::SceneGrowth { seconds, source }))
    };
    let short_s = base.time.duration;
    let (short_bytes, long_bytes) = (bytes(short_s)?, bytes(long_s)?);
    let g = SceneGrowth {
        followers: base.platoon.followers,
        short_s,
        long_s,
        short_bytes,
        long_bytes,
        ratio: long_bytes as f64 / short_bytes.max(1) as f64,
    };
    note!(
        "/scene + /tf: {:.2} MB in {short_s} s, {:.2} MB in {long_s} s: {:.1} times for {:.0} times the length",
        short_bytes as f64 / 1e6,
        long_bytes as f64 / 1e6,
        g.ratio,
        long_s / short_s
    );
    Ok(g)
}

/// `/scene` + `/tf` bytes of a fused recorded run of `base` lasting `seconds`.
fn scene_bytes(base: &Scenario, seconds: f64, tmp: &Path) -> Result<u64, SceneGrowthError> {
    let mut s = base.clone();
    s.time.duration = (seconds / s.time.dt).round() * s.time.dt;
    let file = tmp.join(format!("scene-{seconds}.mcap"));
    let mut recorder = RecordingPlan::to_file(&file)
        .open(&s, "", Mode::Fused.name(), None)?
        .ok_or(SceneGrowthError::NoFile)?;
    {
        let mut fanout = Fanout::new(&s, vec![&mut recorder]);
        run_fused(&s, &mut fanout, || false).map_err(SceneGrowthError::Sink)?;
    }
    let summary = recorder.finish()?;
    let _ = std::fs::remove_file(&file);
    let summary = summary.ok_or(SceneGrowthError::NoFile)?;
    Ok([topic::SCENE, topic::TF]
        .iter()
        .filter_map(|t| summary.topic_bytes.get(*t))
        .sum())
}

/// The bench table (steps/s per platoon size, medians) and the real-time figures.
fn bench_markdown(b: &BenchReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Scenario `{}`, {} s at dt = {} s per run; medians of {} repetitions (range in brackets).\n",
        b.scenario,
        b.duration,
        b.dt,
        b.rows.first().map_or(0, |r| r.repeats)
    );
    let _ = writeln!(
        s,
        "| followers | method | fused [steps/s] | floor [steps/s] | lockstep [steps/s] | lockstep recorded [steps/s] | recorded / lockstep | recorded, launch to finished MCAP [s] | MCAP [MB] | /scene + /tf [MB] | ros2 profile recorded [steps/s] | ros2 / lockstep | ros2 MCAP [MB] |"
    );
    let _ = writeln!(
        s,
        "|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    );
    for r in &b.rows {
        let range = |st: &Stat| format!("{:.0} [{:.0}-{:.0}]", st.median, st.min, st.max);
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {:.0}% [{:.0}-{:.0}] | {:.2} [{:.2}-{:.2}] | {:.1} | {:.2} | {} | {:.0}% [{:.0}-{:.0}] | {:.1} |",
            r.followers,
            r.controller,
            range(&r.spread.fused_steps_per_s),
            range(&r.spread.floor_steps_per_s),
            range(&r.spread.lockstep_steps_per_s),
            range(&r.spread.lockstep_recorded_steps_per_s),
            100.0 * r.recorded_over_lockstep.median,
            100.0 * r.recorded_over_lockstep.min,
            100.0 * r.recorded_over_lockstep.max,
            r.spread.lockstep_recorded_wall_s.median,
            r.spread.lockstep_recorded_wall_s.min,
            r.spread.lockstep_recorded_wall_s.max,
            r.recording_bytes as f64 / 1e6,
            r.scene_bytes as f64 / 1e6,
            range(&r.spread.lockstep_ros2_recorded_steps_per_s),
            100.0 * r.ros2_recorded_over_lockstep.median,
            100.0 * r.ros2_recorded_over_lockstep.min,
            100.0 * r.ros2_recorded_over_lockstep.max,
            r.ros2_recording_bytes as f64 / 1e6
        );
    }
    for r in b.rows.iter().filter(|r| r.steps_run < r.steps) {
        let _ = writeln!(
            s,
            "\nAt {} followers the platoon diverged at step {} of {} (t = {:.3} s): the rates are over the steps it ran.",
            r.followers,
            r.steps_run,
            r.steps,
            r.steps_run as f64 * b.dt
        );
    }
    if let Some(a) = &b.agents {
        let range = |st: &Stat, d: usize| {
            format!("{:.d$} [{:.d$}-{:.d$}]", st.median, st.min, st.max, d = d)
        };
        let _ = writeln!(
            s,
            "\nWith agents of your own ({}), {} followers, lockstep recorded, {} repetitions: {} steps/s, launch to finished MCAP {} s; all built-in: {} steps/s, {} s.",
            agent_list(&a.agents),
            a.followers,
            a.repeats,
            range(&a.recorded_steps_per_s, 0),
            range(&a.recorded_wall_s, 2),
            range(&a.built_in_recorded_steps_per_s, 0),
            range(&a.built_in_recorded_wall_s, 2),
        );
    }
    if let Some(r) = &b.remote {
        s += &super::bench_remote::markdown(r);
    }
    if let Some(rt) = &b.realtime {
        let _ = writeln!(
            s,
            "\nReal time, {} followers at dt = {} s for {} s, {} repetitions: deadlines missed {:.3}% [{:.3}-{:.3}], with one live-view client subscribed to every channel (default display rate, {:.0} messages) {:.3}% [{:.3}-{:.3}]; step latency p50 {:.0} us [{:.0}-{:.0}], p99 {:.0} us [{:.0}-{:.0}], max {:.0} us [{:.0}-{:.0}].",
            rt.followers,
            rt.dt,
            rt.duration_s,
            rt.repeats,
            100.0 * rt.miss_rate.median,
            100.0 * rt.miss_rate.min,
            100.0 * rt.miss_rate.max,
            rt.live_client_messages.median,
            100.0 * rt.miss_rate_one_live_client.median,
            100.0 * rt.miss_rate_one_live_client.min,
            100.0 * rt.miss_rate_one_live_client.max,
            rt.step_latency_p50_us.median,
            rt.step_latency_p50_us.min,
            rt.step_latency_p50_us.max,
            rt.step_latency_p99_us.median,
            rt.step_latency_p99_us.min,
            rt.step_latency_p99_us.max,
            rt.step_latency_max_us.median,
            rt.step_latency_max_us.min,
            rt.step_latency_max_us.max
        );
    }
    if let Some(g) = &b.scene_growth {
        let _ = writeln!(
            s,
            "\n/scene + /tf, {} followers (fused, recorded, bytes before compression): {:.2} MB in {} s, {:.2} MB in {} s: {:.1} times the bytes for {:.0} times the length.",
            g.followers,
            g.short_bytes as f64 / 1e6,
            g.short_s,
            g.long_bytes as f64 / 1e6,
            g.long_s,
            g.ratio,
            g.long_s / g.short_s
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_beyond_14_followers_of_proposed_and_c1_take_the_long_platoon_tuning_and_say_so() {
        let base = Scenario::paper_sim();
        let (s, method) = bench_scenario(&base, 6);
        assert_eq!(
            (s.controller.clone(), method.as_str()),
            (base.controller.clone(), "proposed")
        );
        for kind in [ControllerKind::Proposed, ControllerKind::C1] {
            let mut b = base.clone();
            b.controller.kind = kind;
            let (s, method) = bench_scenario(&b, 64);
            assert_eq!(s.platoon.followers, 64);
            assert_eq!(s.controller.kind, kind);
            assert_eq!(
                (
                    s.controller.q,
                    s.controller.observer.eta,
                    s.controller.observer.eta_bar
                ),
                (0.5, 3.0, 3.0)
            );
            assert_eq!(
                method,
                format!("{kind}, long-platoon tuning (q = 0.5, eta = 3, eta_bar = 3)")
            );
            // everything else is the scenario's
            let mut back = s.controller.clone();
            back.q = 1.0;
            back.observer.eta = 10.0;
            back.observer.eta_bar = 10.0;
            assert_eq!(back, b.controller);
        }
        let (_, at_14) = bench_scenario(&base, 14);
        assert_eq!(at_14, "proposed");
        let mut c3 = base.clone();
        c3.controller.kind = ControllerKind::C3;
        assert_eq!(bench_scenario(&c3, 64).1, "c3");
    }
}
