//! The multi-process runtime: the supervisor creates the run's iceoryx2 services, starts the
//! plant and one vehicle-agent process per vehicle, collects (and records) every message in
//! step order on a thread of its own, watches the children, and stops and cleans everything up
//! on success, on failure and on SIGINT/SIGTERM.

use crate::metrics::MetricsAccumulator;
use crate::recording::{RecordError, RecordSummary, Recorder};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use platoon_model::services::{
    collector_buffer, create_node, ipc, subscriber, truth_subscriber, Ipc, IpcError, RunNamespace,
    Services,
};
use platoon_model::{
    phase, plant_event, AgentStep, PlantEvent, Scenario, SensorSample, TruthSample,
};
use std::io::{BufRead, BufReader};
use std::os::unix::process::CommandExt;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Environment variable that carries the resolved scenario (TOML) to the children.
pub const ENV_SCENARIO: &str = "PLATOON_SCENARIO";

/// How the plant paces a process run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pacing {
    Lockstep,
    Realtime,
}

impl Pacing {
    pub fn name(self) -> &'static str {
        match self {
            Pacing::Lockstep => "lockstep",
            Pacing::Realtime => "realtime",
        }
    }
}

/// What a process run is asked to do.
#[derive(Debug, Clone)]
pub struct ProcessRun {
    pub pacing: Pacing,
    /// Record to this MCAP file; `None` with `--no-record`.
    pub record: Option<PathBuf>,
    /// The scenario file's text (attached to the recording), or the resolved TOML.
    pub scenario_text: String,
    pub progress: bool,
    /// Print the children's log lines on stderr (warnings and errors are always printed).
    pub echo_logs: bool,
    /// Agents answer at once with a zero control, without their controllers (bench floor).
    pub floor: bool,
}

/// What a process run produced.
#[derive(Debug)]
pub struct ProcessOutcome {
    /// The run stopped at a diverged step (as `--mode fused` does).
    pub diverged: bool,
    pub metrics: crate::metrics::RunMetrics,
    pub steps: u64,
    pub deadline_misses: u64,
    pub events: Vec<String>,
    pub recording: Option<RecordSummary>,
    pub wall_s: f64,
    pub interrupted: bool,
}

/// Why a process run failed.
#[derive(Debug, thiserror::Error)]
pub enum RuntimeError {
    #[error(transparent)]
    Ipc(#[from] IpcError),
    #[error("cannot start {what}: {source}")]
    Spawn {
        what: String,
        #[source]
        source: std::io::Error,
    },
    #[error("recording: {0}")]
    Record(String),
    #[error("{0}")]
    ChildFailed(String),
}

use crate::signals::install_stop_handlers;
pub use crate::signals::stop_signal;

/// Messages from the supervisor's main thread (and the children's log readers) to the
/// collector, recorded in the run's time base.
enum Note {
    Log {
        process: String,
        line: String,
    },
    Event {
        kind: String,
        vehicle: Option<u32>,
        detail: String,
    },
}

struct ChildProc {
    name: String,
    vehicle: Option<u32>,
    child: Child,
    exited: Option<std::process::ExitStatus>,
}

fn spawn_child(
    name: &str,
    display: &str,
    args: &[String],
    scenario_toml: &str,
    ns: &RunNamespace,
    notes: &mpsc::Sender<Note>,
) -> Result<Child, RuntimeError> {
    let exe = std::env::current_exe().map_err(|source| RuntimeError::Spawn {
        what: name.to_string(),
        source,
    })?;
    // SAFETY: getpid has no preconditions.
    let supervisor = unsafe { libc::getpid() };
    let mut cmd = Command::new(exe);
    cmd.arg0(name)
        .args(args)
        .env(ENV_SCENARIO, scenario_toml)
        .env(RunNamespace::ENV_PREFIX, &ns.prefix)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    // SAFETY: prctl and getppid are async-signal-safe; nothing else runs between fork and exec.
    unsafe {
        cmd.pre_exec(move || {
            // The child dies with the supervisor, even by SIGKILL (a child blocked in a
            // lossless send could not act on a gentler signal).
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            if libc::getppid() != supervisor {
                libc::_exit(1);
            }
            Ok(())
        });
    }
    let mut child = cmd.spawn().map_err(|source| RuntimeError::Spawn {
        what: name.to_string(),
        source,
    })?;
    if let Some(stderr) = child.stderr.take() {
        let tx = notes.clone();
        let process = display.to_string();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                if tx
                    .send(Note::Log {
                        process: process.clone(),
                        line,
                    })
                    .is_err()
                {
                    break;
                }
            }
        });
    }
    Ok(child)
}

fn agent_args(vehicle: usize, pacing: Pacing, floor: bool) -> Vec<String> {
    let mut a = vec![
        "__vehicle-agent".into(),
        "--vehicle".into(),
        vehicle.to_string(),
        "--mode".into(),
        pacing.name().into(),
    ];
    if floor {
        a.push("--floor".into());
    }
    a
}

/// Runs `scenario` as 1 plant + n+1 agent processes.
pub fn run_processes(
    scenario: &Scenario,
    run: &ProcessRun,
) -> Result<ProcessOutcome, RuntimeError> {
    let started = Instant::now();
    install_stop_handlers();
    RunNamespace::sweep_stale_runs();
    let ns = RunNamespace::fresh(scenario.platoon.followers);
    let result = supervise(scenario, run, &ns, started);
    // Whatever happened, nothing of this run stays in /dev/shm or the iceoryx2 directories.
    ns.remove_leftovers();
    result
}

fn supervise(
    scenario: &Scenario,
    run: &ProcessRun,
    ns: &RunNamespace,
    started: Instant,
) -> Result<ProcessOutcome, RuntimeError> {
    let n = scenario.platoon.followers + 1;
    let scenario_toml = scenario.to_toml();
    let (notes_tx, notes_rx) = mpsc::channel::<Note>();
    let abort = Arc::new(AtomicBool::new(false));
    let progress = Arc::new(AtomicU64::new(0));
    let (ready_tx, ready_rx) = mpsc::channel::<Result<(), RuntimeError>>();

    let collector = {
        let scenario = scenario.clone();
        let ns = ns.clone();
        let abort = abort.clone();
        let progress = progress.clone();
        let run = run.clone();
        std::thread::spawn(move || {
            collect(&scenario, &ns, &run, &abort, &progress, notes_rx, ready_tx)
        })
    };
    match ready_rx.recv() {
        Ok(Ok(())) => {}
        Ok(Err(e)) => {
            let _ = collector.join();
            return Err(e);
        }
        Err(_) => {
            return Err(RuntimeError::ChildFailed(
                "the collector thread ended before it was ready".into(),
            ))
        }
    }

    let mut children: Vec<ChildProc> = Vec::with_capacity(n + 1);
    let mut start = |display: String, vehicle: Option<u32>, args: Vec<String>| {
        let name = if vehicle.is_some() {
            "vehicle-agent"
        } else {
            "plant"
        };
        let child = spawn_child(name, &display, &args, &scenario_toml, ns, &notes_tx)?;
        let _ = notes_tx.send(Note::Event {
            kind: "process_start".into(),
            vehicle,
            detail: format!("{display} started"),
        });
        children.push(ChildProc {
            name: display,
            vehicle,
            child,
            exited: None,
        });
        Ok::<(), RuntimeError>(())
    };
    // the agents first, then the plant (which waits until every agent is connected)
    let started_all = (0..n)
        .try_for_each(|i| {
            start(
                format!("vehicle-agent {i}"),
                Some(i as u32),
                agent_args(i, run.pacing, run.floor),
            )
        })
        .and_then(|()| {
            let args = vec!["__plant".into(), "--mode".into(), run.pacing.name().into()];
            start("plant".into(), None, args)
        });
    let mut failure: Option<String> = started_all.err().map(|e| e.to_string());

    let bar = run.progress.then(|| {
        let b = indicatif::ProgressBar::new(scenario.time.steps());
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {wide_bar} {pos}/{len} steps ({per_sec})",
            )
            .expect("valid template"),
        );
        b
    });
    let mut interrupted = false;
    while failure.is_none() {
        if stop_signal().is_some() {
            interrupted = true;
            break;
        }
        for c in children.iter_mut().filter(|c| c.exited.is_none()) {
            if let Ok(Some(status)) = c.child.try_wait() {
                c.exited = Some(status);
                let _ = notes_tx.send(Note::Event {
                    kind: "process_exit".into(),
                    vehicle: c.vehicle,
                    detail: format!("{} exited: {status}", c.name),
                });
                if !status.success() {
                    failure = Some(format!(
                        "{} (pid {}) {}",
                        c.name,
                        c.child.id(),
                        describe(status)
                    ));
                }
            }
        }
        if collector.is_finished() {
            break;
        }
        if let Some(b) = &bar {
            b.set_position(progress.load(Ordering::Relaxed));
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    if stop_signal().is_some() {
        // a signal wins over the children it also reached (Ctrl-C hits the whole group)
        interrupted = true;
        failure = None;
    }
    if failure.is_some() || interrupted {
        // stop the producers first, then the collector finishes with what it has
        stop_children(&mut children, Duration::ZERO);
        abort.store(true, Ordering::SeqCst);
    }
    drop(notes_tx);
    let collected = collector.join();
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    // normal end: the children exit on the plant's STOP; give them a moment, then insist
    // (a diverged run ends before the plant's last step: no patience)
    let run_diverged = matches!(&collected, Ok(Ok(c)) if c.diverged);
    let patience = if run_diverged {
        Duration::ZERO
    } else {
        Duration::from_secs(2)
    };
    stop_children(&mut children, patience);
    if failure.is_none() && !interrupted && !run_diverged {
        if let Some(c) = children
            .iter()
            .find(|c| c.exited.is_some_and(|s| !s.success()))
        {
            failure = Some(format!(
                "{} (pid {}) {}",
                c.name,
                c.child.id(),
                describe(c.exited.expect("exited"))
            ));
        }
    }
    let collected =
        collected.map_err(|_| RuntimeError::ChildFailed("the collector thread panicked".into()))?;
    let wall_s = started.elapsed().as_secs_f64();
    if let Some(f) = failure {
        // the recording (if any) was finished by the collector; report the failure
        if let Ok(c) = &collected {
            if let Some(r) = &c.recording {
                eprintln!(
                    "platoon: the recording of the failed run is in {}",
                    r.path.display()
                );
            }
        }
        return Err(RuntimeError::ChildFailed(f));
    }
    let c = collected?;
    Ok(ProcessOutcome {
        diverged: c.diverged,
        metrics: c.metrics,
        steps: c.steps,
        deadline_misses: c.deadline_misses,
        events: c.events,
        recording: c.recording,
        wall_s,
        interrupted,
    })
}

fn describe(status: std::process::ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    match (status.code(), status.signal()) {
        (Some(code), _) => format!("exited with status {code}"),
        (None, Some(sig)) => format!("was killed by signal {sig}"),
        _ => "ended".into(),
    }
}

/// Waits up to `patience` for the children to exit by themselves, then sends SIGTERM to every
/// child still running, SIGKILL after a grace period, and reaps them all.
fn stop_children(children: &mut [ChildProc], patience: Duration) {
    let patient_until = Instant::now() + patience;
    while Instant::now() < patient_until {
        for c in children.iter_mut().filter(|c| c.exited.is_none()) {
            if let Ok(Some(s)) = c.child.try_wait() {
                c.exited = Some(s);
            }
        }
        if children.iter().all(|c| c.exited.is_some()) {
            return;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let grace = Instant::now() + Duration::from_secs(2);
    for c in children.iter_mut().filter(|c| c.exited.is_none()) {
        // SAFETY: sending a signal to our own child.
        unsafe {
            libc::kill(c.child.id() as libc::pid_t, libc::SIGTERM);
        }
    }
    loop {
        let mut running = 0;
        for c in children.iter_mut().filter(|c| c.exited.is_none()) {
            match c.child.try_wait() {
                Ok(Some(s)) => c.exited = Some(s),
                _ => running += 1,
            }
        }
        if running == 0 {
            return;
        }
        if Instant::now() > grace {
            for c in children.iter_mut().filter(|c| c.exited.is_none()) {
                let _ = c.child.kill();
                if let Ok(s) = c.child.wait() {
                    c.exited = Some(s);
                }
            }
            return;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

struct Collected {
    diverged: bool,
    metrics: crate::metrics::RunMetrics,
    steps: u64,
    deadline_misses: u64,
    events: Vec<String>,
    recording: Option<RecordSummary>,
}

/// Parses a `tracing` line (`LEVEL target: message`) into a Foxglove log level.
fn log_level(line: &str) -> u8 {
    match line.split_whitespace().next() {
        Some("TRACE") | Some("DEBUG") => 1,
        Some("INFO") => 2,
        Some("WARN") => 3,
        Some("ERROR") => 4,
        _ => 2,
    }
}

struct Collector<'a> {
    waitset: &'a WaitSet<Ipc>,
    tick: &'a iceoryx2::port::listener::Listener<Ipc>,
    done: &'a iceoryx2::port::listener::Listener<Ipc>,
    abort: &'a AtomicBool,
    max_yields: usize,
}

/// Why the collector stopped early.
enum Stop {
    Aborted,
    Ipc(IpcError),
    Record(RecordError),
}

impl From<IpcError> for Stop {
    fn from(e: IpcError) -> Self {
        Stop::Ipc(e)
    }
}

impl From<RecordError> for Stop {
    fn from(e: RecordError) -> Self {
        Stop::Record(e)
    }
}

/// Applies `write` to the recorder, if the run records.
fn record(
    recorder: &mut Option<Recorder>,
    write: impl FnOnce(&mut Recorder) -> Result<(), RecordError>,
) -> Result<(), RecordError> {
    match recorder.as_mut() {
        Some(r) => write(r),
        None => Ok(()),
    }
}

/// Takes the plant's events that have arrived: counts and records deadline misses.
fn drain_plant_events(
    events: &Subscriber<Ipc, PlantEvent, ()>,
    recorder: &mut Option<Recorder>,
    deadline_misses: &mut u64,
) -> Result<(), Stop> {
    while let Some(e) = ipc("receive event", events.receive())? {
        if e.kind == plant_event::DEADLINE_MISS {
            *deadline_misses += 1;
            record(recorder, |r| {
                r.event(
                    e.t,
                    "deadline_miss",
                    Some(e.vehicle),
                    "control late: last control held",
                )
            })?;
        }
    }
    Ok(())
}

impl Collector<'_> {
    /// Blocks (event driven) until `receive` yields a value.
    fn next<T>(&self, mut receive: impl FnMut() -> Result<Option<T>, IpcError>) -> Result<T, Stop> {
        let mut yields = 0;
        loop {
            if let Some(v) = receive()? {
                return Ok(v);
            }
            if self.abort.load(Ordering::Relaxed) {
                return Err(Stop::Aborted);
            }
            if yields < self.max_yields {
                yields += 1;
                std::thread::yield_now();
                continue;
            }
            ipc(
                "collector wait",
                self.waitset.wait_and_process_once_with_timeout(
                    |_| {
                        self.tick.try_wait(|_| {}).ok();
                        self.done.try_wait(|_| {}).ok();
                        CallbackProgression::Continue
                    },
                    Duration::from_millis(50),
                ),
            )?;
        }
    }
}

fn collect(
    scenario: &Scenario,
    ns: &RunNamespace,
    run: &ProcessRun,
    abort: &AtomicBool,
    progress: &AtomicU64,
    notes: mpsc::Receiver<Note>,
    ready: mpsc::Sender<Result<(), RuntimeError>>,
) -> Result<Collected, RuntimeError> {
    let n = scenario.platoon.followers + 1;
    let setup = || -> Result<_, RuntimeError> {
        let node = create_node(ns, "supervisor", SignalHandlingMode::Disabled)?;
        let services = Services::open(&node, scenario.platoon.followers)?;
        let mut sensors: Vec<Subscriber<Ipc, SensorSample, ()>> = Vec::with_capacity(n);
        let mut agents: Vec<Subscriber<Ipc, AgentStep, ()>> = Vec::with_capacity(n);
        for i in 0..n {
            sensors.push(subscriber(
                &services.sensors[i],
                collector_buffer(n),
                "collector sensor",
            )?);
            agents.push(subscriber(
                &services.agents[i],
                collector_buffer(n),
                "collector agent",
            )?);
        }
        let truth = truth_subscriber(&services.truth, n)?;
        let events = subscriber(&services.events, collector_buffer(n), "collector events")?;
        let tick = ipc("collector tick", services.tick.listener_builder().create())?;
        let done = ipc("collector done", services.done.listener_builder().create())?;
        let recorder = match &run.record {
            Some(path) => Some(
                Recorder::create(path, scenario, &run.scenario_text, run.pacing.name())
                    .map_err(|e| RuntimeError::Record(e.to_string()))?,
            ),
            None => None,
        };
        Ok((
            node, services, sensors, agents, truth, events, tick, done, recorder,
        ))
    };
    let (_node, _services, sensors, agents, truth_sub, events_sub, tick, done, mut recorder) =
        match setup() {
            Ok(v) => {
                let _ = ready.send(Ok(()));
                v
            }
            Err(e) => {
                let _ = ready.send(Err(RuntimeError::ChildFailed(e.to_string())));
                return Err(e);
            }
        };
    let waitset = platoon_model::services::waitset()?;
    let _g1 = ipc("attach tick", waitset.attach_notification(&tick))?;
    let _g2 = ipc("attach done", waitset.attach_notification(&done))?;
    let c = Collector {
        waitset: &waitset,
        tick: &tick,
        done: &done,
        abort,
        max_yields: platoon_model::services::yields_before_blocking(n),
    };

    let mut metrics = MetricsAccumulator::new(scenario);
    let mut truth = TruthSample::default();
    let steps = scenario.time.steps();
    let dt = scenario.time.dt;
    let scene_every = ((0.05 / dt).round() as u64).max(1);
    let mut deadline_misses = 0u64;
    let mut events: Vec<String> = Vec::new();
    let mut last_flush = Instant::now();
    let mut t_now = 0.0;
    let mut diverged: Option<(u64, f64)> = None;
    let rec_err = |e: RecordError| RuntimeError::Record(e.to_string());

    let outcome: Result<u64, Stop> = (|| {
        // The announcement round: recorded as events (it is not a step).
        for (i, sub) in agents.iter().enumerate() {
            let s = c.next(|| ipc("receive", sub.receive()).map(|o| o.map(|s| *s)))?;
            let b = s.beacon;
            let detail = format!(
                "{{\"v\":{},\"omega\":{},\"e_x\":{},\"e_y\":{},\"e_theta\":{}}}",
                b.v, b.omega, b.e_x, b.e_y, b.e_theta
            );
            record(&mut recorder, |r| {
                r.event(0.0, "announce", Some(i as u32), &detail)
            })?;
        }
        for sub in &sensors {
            // the announcement's sensor sample (the same values as step 0's)
            c.next(|| ipc("receive", sub.receive()).map(|o| o.map(|s| *s)))?;
        }
        for k in 0..steps {
            if abort.load(Ordering::Relaxed) {
                return Err(Stop::Aborted);
            }
            let rows_ok = c.next(|| {
                ipc("receive truth", truth_sub.receive()).map(|o| {
                    o.map(|s| {
                        truth.from_rows(s.payload());
                    })
                })
            });
            rows_ok?;
            t_now = truth.t;
            if plant::truth_diverged(&truth) {
                // as in fused mode: the run ends at the first diverged step, not counted
                diverged = Some((k, truth.t));
                return Ok(k);
            }
            metrics.push_truth(&truth);
            record(&mut recorder, |r| r.truth(&truth))?;
            if k.is_multiple_of(scene_every) {
                record(&mut recorder, |r| r.scene(&truth))?;
            }
            let t = k as f64 * dt;
            for sub in &sensors {
                let s = c.next(|| ipc("receive", sub.receive()).map(|o| o.map(|s| *s)))?;
                debug_assert_eq!(s.phase, phase::CONTROL);
                record(&mut recorder, |r| r.sensor(t, &s))?;
            }
            for sub in &agents {
                let s = c.next(|| ipc("receive", sub.receive()).map(|o| o.map(|s| *s)))?;
                record(&mut recorder, |r| r.control(t, &s.control))?;
                record(&mut recorder, |r| r.beacon(t, &s.beacon))?;
                if s.has_telemetry != 0 {
                    metrics.push_observer(&s.telemetry);
                    record(&mut recorder, |r| r.observer(t, &s.telemetry))?;
                }
            }
            drain_plant_events(&events_sub, &mut recorder, &mut deadline_misses)?;
            while let Ok(note) = notes.try_recv() {
                handle_note(recorder.as_mut(), t, &note, &mut events, run.echo_logs)?;
            }
            progress.store(k + 1, Ordering::Relaxed);
            if k.is_multiple_of(256) && last_flush.elapsed() > Duration::from_millis(500) {
                record(&mut recorder, |r| r.flush())?;
                last_flush = Instant::now();
            }
        }
        // The plant's STOP comes after its last event: wait for it, then take the events.
        for sub in &sensors {
            let s = c.next(|| ipc("receive", sub.receive()).map(|o| o.map(|s| *s)))?;
            debug_assert_eq!(s.phase, phase::STOP);
        }
        drain_plant_events(&events_sub, &mut recorder, &mut deadline_misses)?;
        Ok(steps)
    })();
    // Notes that arrived at the end (process exits, last logs).
    while let Ok(note) = notes.try_recv() {
        handle_note(recorder.as_mut(), t_now, &note, &mut events, run.echo_logs)
            .map_err(rec_err)?;
    }
    let done_steps = match outcome {
        Ok(s) => s,
        Err(Stop::Aborted) => progress.load(Ordering::Relaxed),
        Err(Stop::Ipc(e)) => {
            if let Some(r) = recorder {
                let _ = r.finish();
            }
            return Err(e.into());
        }
        Err(Stop::Record(e)) => {
            if let Some(r) = recorder {
                let _ = r.finish();
            }
            return Err(rec_err(e));
        }
    };
    if let Some((step, t)) = diverged {
        events.push(format!("diverged at step {step} (t = {t:.3} s)"));
        if let Some(r) = recorder.as_mut() {
            r.event(
                t,
                "diverged",
                None,
                "a state became non-finite or an error exceeded 1 km",
            )
            .map_err(rec_err)?;
        }
    }
    if abort.load(Ordering::Relaxed) {
        events.push(format!("stopped early after {done_steps} steps"));
        if let Some(r) = recorder.as_mut() {
            r.event(t_now, "stopped", None, "run stopped before its last step")
                .map_err(rec_err)?;
        }
    }
    let recording = match recorder {
        Some(r) => Some(r.finish().map_err(rec_err)?),
        None => None,
    };
    Ok(Collected {
        diverged: diverged.is_some(),
        metrics: metrics.finish(),
        steps: done_steps,
        deadline_misses,
        events,
        recording,
    })
}

/// Echoes a child's log line (warnings and errors always, the rest when `echo`), keeps the
/// run's notable events, and records both.
fn handle_note(
    recorder: Option<&mut Recorder>,
    t: f64,
    note: &Note,
    events: &mut Vec<String>,
    echo: bool,
) -> Result<(), RecordError> {
    match note {
        Note::Log { process, line } => {
            let level = log_level(line);
            if echo || level >= 3 {
                eprintln!("[{process}] {line}");
            }
            match recorder {
                Some(r) => r.log(t, level, process, line),
                None => Ok(()),
            }
        }
        Note::Event {
            kind,
            vehicle,
            detail,
        } => {
            if kind != "process_start" && kind != "process_exit" {
                events.push(format!("{kind}: {detail}"));
            }
            match recorder {
                Some(r) => r.event(t, kind, *vehicle, detail),
                None => Ok(()),
            }
        }
    }
}
