//! The collector: a thread of the supervisor that reads the plant's rows and events and every
//! agent's records in step order, and hands each complete step to the sinks (recorder,
//! metrics) through the same [`Fanout`] the fused runner uses.
//!
//! Before the first step it connects to every publisher that feeds it and says so: the
//! supervisor tells the plant ([`NoticeKind::RecorderReady`](platoon_model::NoticeKind)),
//! which sends nothing before.
//!
//! It waits only on the plant (the clock): the plant publishes a step's rows after every
//! control it received, and an agent publishes its record before its control, so by the time
//! the rows of step k are here, every record they say was received is here too. Records of
//! agents the rows do not mention (late in real time) are recorded when they come, as extras.
//! After the plant's `End` record the collector takes what is left, then the supervisor's
//! notes (process exits, last log lines) until the supervisor closes them.

use super::logs::parse_log_line;
use super::{Collected, Note, ProcessRun, RecordingError, RuntimeError, StreamCount};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use platoon_analysis::MetricsAccumulator;
use platoon_ipc::{
    create_node, ipc, open_slice_stream, open_stream, slice_subscriber, subscriber,
    yields_before_blocking, Ipc, IpcError, RunNamespace,
};
use platoon_model::sink::{Fanout, LogLine, NotableEvents, SinkError, StepSink, StepView};
use platoon_model::topics::{self, wake};
use platoon_model::{
    AgentRecord, EndReason, Event, EventWire, Phase, PlantRow, Scenario, TruthSample,
};
use platoon_recording::Recorder;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// Flush the recording (close its chunk) at least this often, so a killed supervisor leaves a
/// readable prefix.
const FLUSH_EVERY: Duration = Duration::from_millis(500);
/// How long a record the rows say was received may take to show up (it was published before
/// the control the plant received, so it is here at once unless something is broken).
const RECORD_PATIENCE: Duration = Duration::from_secs(2);

/// Why the collector stopped early.
enum Stop {
    /// The supervisor said no `End` record will come.
    Aborted,
    Ipc(IpcError),
    Recording(RecordingError),
}

impl From<IpcError> for Stop {
    fn from(e: IpcError) -> Self {
        Stop::Ipc(e)
    }
}

impl Stop {
    /// A sink's error as a stop.
    fn sink(e: SinkError) -> Stop {
        Stop::Recording(RecordingError::Sink(e))
    }

    /// A stop while the collector takes the last messages: a failure of the recording.
    fn into_recording(self) -> RecordingError {
        match self {
            Stop::Aborted => RecordingError::Aborted,
            Stop::Ipc(e) => RecordingError::Ipc(e),
            Stop::Recording(e) => e,
        }
    }
}

type Service<T> = iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, T, ()>;

struct Ports {
    rows: Subscriber<Ipc, [PlantRow], ()>,
    events: Subscriber<Ipc, EventWire, ()>,
    records: Vec<Subscriber<Ipc, AgentRecord, ()>>,
    /// The services of the subscribers, to see their publishers come.
    rows_service: Service<[PlantRow]>,
    events_service: Service<EventWire>,
    record_services: Vec<Service<AgentRecord>>,
    tick: iceoryx2::port::listener::Listener<Ipc>,
}

impl Ports {
    /// The plant's services that feed the recorder and have no publisher yet.
    fn missing_publishers(&self) -> Vec<String> {
        let mut missing = Vec::new();
        if self.rows_service.dynamic_config().number_of_publishers() == 0 {
            missing.push(topics::PLANT.service(0));
        }
        if self.events_service.dynamic_config().number_of_publishers() == 0 {
            missing.push(topics::EVENTS.service(0));
        }
        missing
    }

    /// Vehicle `v`'s agent has a record publisher.
    fn publishes_records(&self, v: usize) -> bool {
        self.record_services[v]
            .dynamic_config()
            .number_of_publishers()
            > 0
    }
}

/// One subscriber's next sample, held back until its step comes.
struct Pending<T> {
    next: Option<T>,
}

impl<T: Copy> Pending<T> {
    fn new() -> Self {
        Pending { next: None }
    }

    /// Takes the held or next sample if `ready` says it belongs to now.
    fn take_if(
        &mut self,
        receive: impl FnOnce() -> Result<Option<T>, IpcError>,
        ready: impl Fn(&T) -> bool,
    ) -> Result<Option<T>, IpcError> {
        if self.next.is_none() {
            self.next = receive()?;
        }
        match self.next {
            Some(v) if ready(&v) => {
                self.next = None;
                Ok(Some(v))
            }
            _ => Ok(None),
        }
    }
}

/// Counts of one publisher stream: records per incarnation's last sequence number.
#[derive(Default)]
struct Counted {
    recorded: u64,
    /// Sum of the last sequence numbers of finished incarnations, and the current one's.
    published_before: u64,
    last_seq: u64,
}

impl Counted {
    fn saw(&mut self, seq: u64) {
        if seq <= self.last_seq {
            // a new incarnation (a restarted agent counts from 1 again)
            self.published_before += self.last_seq;
        }
        self.last_seq = seq;
        self.recorded += 1;
    }

    fn published(&self) -> u64 {
        self.published_before + self.last_seq
    }
}

/// Files record `r`, which came on vehicle `v`'s stream, under vehicle `v`: the recorder
/// writes a record's parts to the channels their `vehicle` fields name, and an agent of the
/// user's own may fill them wrongly (the plant refuses its control then, as a detection).
/// The leader has no observer channel.
fn file_under(r: &mut AgentRecord, v: usize) {
    let v = v as u32;
    r.vehicle = v;
    r.control.vehicle = v;
    r.beacon.vehicle = v;
    r.telemetry.vehicle = v;
    if v == 0 {
        r.has_telemetry = 0;
    }
}

/// What the supervisor and its collector thread share.
#[derive(Default)]
pub(crate) struct CollectorFlags {
    /// Set by the supervisor when no `End` record will come: keep the complete steps, stop.
    pub abort: AtomicBool,
    /// Set by the collector once it is connected to every publisher that feeds it.
    pub connected: AtomicBool,
    /// Set by the supervisor when the plant has told it the whole roster.
    pub roster_told: AtomicBool,
    /// Steps collected so far.
    pub progress: AtomicU64,
    /// The vehicles whose agents joined before the first step, once the plant has said so
    /// (`None` before): the recorder connects to their publishers and waits for no other.
    pub roster: std::sync::Mutex<Option<Vec<bool>>>,
}

impl CollectorFlags {
    /// The plant said `vehicle`'s agent joined.
    pub fn joined(&self, vehicle: usize, vehicles: usize) {
        let mut r = self.roster_lock();
        r.get_or_insert_with(|| vec![false; vehicles])[vehicle.min(vehicles - 1)] = true;
    }

    /// The plant has told every agent that joined.
    pub fn roster_complete(&self, vehicles: usize) {
        self.roster_lock()
            .get_or_insert_with(|| vec![false; vehicles]);
        self.roster_told.store(true, Ordering::SeqCst);
    }

    fn roster_lock(&self) -> std::sync::MutexGuard<'_, Option<Vec<bool>>> {
        self.roster.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// Test hook: `PLATOON_TEST_HOOK=late-recorder:<ms>` makes the collector wait that long before
/// it first looks for its publishers, as a recorder thread that a busy host schedules late.
fn late_recorder_hook() -> Option<Duration> {
    let v = std::env::var(vehicle_agent::ENV_TEST_HOOK).ok()?;
    let ms = v.strip_prefix("late-recorder:")?.parse().ok()?;
    Some(Duration::from_millis(ms))
}

/// Runs the collector of a process run (see the module docs). `ready` gets a message once the
/// collector's ports and recorder are open; if they cannot be, it is dropped unsent and the
/// collector returns why.
pub(crate) fn collect(
    scenario: &Scenario,
    ns: &RunNamespace,
    run: &ProcessRun,
    flags: &CollectorFlags,
    notes: mpsc::Receiver<Note>,
    ready: mpsc::Sender<()>,
) -> Result<Collected, RuntimeError> {
    let (_node, ports) = open_ports(scenario, ns)?;
    let mut recorder = open_recorder(scenario, run)?;
    let _ = ready.send(());
    let waitset = platoon_ipc::waitset()?;
    let _guard = ipc("attach tick", waitset.attach_notification(&ports.tick))?;
    let mut metrics = MetricsAccumulator::new(scenario);
    let mut notable = NotableEvents::default();
    let mut c = Collector::new(run.echo_warnings, &ports, &waitset, flags, scenario);
    let (result, tail) = {
        let mut sinks: Vec<&mut dyn StepSink> = vec![&mut metrics, &mut notable];
        if let Some(r) = recorder.as_mut() {
            sinks.push(r);
        }
        let mut fanout = Fanout::new(scenario, sinks);
        let result = c.steps(&mut fanout, &notes, &flags.progress);
        // what is left: late records, and the notes until the supervisor closes them
        let tail = c.drain_rest(&mut fanout, &notes, result.is_ok());
        (result, tail)
    };
    let end = match result {
        Ok(end) => Some(end),
        Err(Stop::Aborted) => None,
        Err(stop) => {
            if let Some(r) = recorder {
                let _ = r.finish();
            }
            return Err(match stop {
                Stop::Ipc(e) => e.into(),
                other => other.into_recording().into(),
            });
        }
    };
    tail?;
    let recording = match recorder {
        Some(r) => r.finish()?,
        None => None,
    };
    let streams = c.stream_counts(end.map_or(0, |(steps, _)| steps), metrics.steps());
    Ok(Collected {
        cpu_s: process_cpu_s(),
        end: end.map(|(_, reason)| reason),
        metrics: metrics.finish(),
        notable: notable.0,
        recording,
        streams,
    })
}

/// The collector's node and its subscribers: the plant's rows and events, every agent's
/// records, the plant's tick.
fn open_ports(scenario: &Scenario, ns: &RunNamespace) -> Result<(Node<Ipc>, Ports), IpcError> {
    let n = scenario.platoon.followers + 1;
    let node = create_node(ns, "recorder", SignalHandlingMode::Disabled)?;
    let rows = open_slice_stream::<PlantRow>(&node, ns, &topics::PLANT)?;
    let events = open_stream::<EventWire>(&node, ns, &topics::EVENTS, 0)?;
    let mut records = Vec::with_capacity(n);
    let mut record_services = Vec::with_capacity(n);
    for i in 0..n {
        let f = open_stream::<AgentRecord>(&node, ns, &topics::RECORD, i)?;
        records.push(subscriber(&f, ns, &topics::RECORD, "recorder records")?);
        record_services.push(f);
    }
    let tick = platoon_ipc::open_wake(&node, ns, wake::TICK)?;
    let ports = Ports {
        rows: slice_subscriber(&rows, ns, &topics::PLANT, "recorder rows")?,
        events: subscriber(&events, ns, &topics::EVENTS, "recorder events")?,
        records,
        rows_service: rows,
        events_service: events,
        record_services,
        tick: ipc("recorder tick", tick.listener_builder().create())?,
    };
    Ok((node, ports))
}

/// The recorder of the run: to its file, or without one for the live view alone (which it
/// taps); none when the run neither records nor serves.
fn open_recorder(scenario: &Scenario, run: &ProcessRun) -> Result<Option<Recorder>, RuntimeError> {
    let tap = run.live.as_ref().map(|live| live.tap());
    Ok(run
        .recording
        .open(scenario, &run.scenario_text, run.pacing.name(), tap)?)
}

struct Collector<'a> {
    /// Warnings and errors on stderr ([`ProcessRun::echo_warnings`]).
    echo_warnings: bool,
    ports: &'a Ports,
    waitset: &'a WaitSet<Ipc>,
    abort: &'a AtomicBool,
    /// Set once every publisher that feeds the recorder is connected ([`Collector::connect`]).
    connected: &'a AtomicBool,
    flags: &'a CollectorFlags,
    /// The vehicles whose records are waited for: their agents joined with a record publisher
    /// (or a record of theirs came since). An agent may leave its records out.
    records_expected: Vec<bool>,
    max_yields: usize,
    rows: Vec<PlantRow>,
    truth: TruthSample,
    agents: Vec<Option<AgentRecord>>,
    pending_events: Pending<EventWire>,
    pending_records: Vec<Pending<AgentRecord>>,
    events_counted: Counted,
    records_counted: Vec<Counted>,
    t_now: f64,
    /// The step the supervisor's own notes are stamped with: the step being recorded, or the
    /// plant's latest event if that is later. A run that `--strict` ends at a detection has
    /// the detection's events at the End's step, which did not run; a note after them, such as
    /// a bridge's `link_latency`, must not go back in time. A run that ends normally keeps its
    /// notes at its last step.
    note_step: u64,
    log_buf: String,
}

impl<'a> Collector<'a> {
    fn new(
        echo_warnings: bool,
        ports: &'a Ports,
        waitset: &'a WaitSet<Ipc>,
        flags: &'a CollectorFlags,
        scenario: &Scenario,
    ) -> Self {
        let n = scenario.platoon.followers + 1;
        Collector {
            echo_warnings,
            ports,
            waitset,
            abort: &flags.abort,
            connected: &flags.connected,
            flags,
            records_expected: vec![false; n],
            max_yields: yields_before_blocking(),
            rows: Vec::with_capacity(n),
            truth: TruthSample::default(),
            agents: vec![None; n],
            pending_events: Pending::new(),
            pending_records: (0..n).map(|_| Pending::new()).collect(),
            events_counted: Counted::default(),
            records_counted: (0..n).map(|_| Counted::default()).collect(),
            t_now: 0.0,
            note_step: 0,
            log_buf: String::new(),
        }
    }

    /// Published and recorded samples per stream: the plant's rows (`steps` published, as the
    /// `End` record says; `collected` recorded), its events and every agent's records.
    fn stream_counts(&self, steps: u64, collected: u64) -> Vec<StreamCount> {
        let mut streams = vec![
            StreamCount {
                stream: topics::PLANT.service(0),
                published: steps,
                recorded: collected,
            },
            StreamCount {
                stream: topics::EVENTS.service(0),
                published: self.events_counted.published(),
                recorded: self.events_counted.recorded,
            },
        ];
        for (i, r) in self.records_counted.iter().enumerate() {
            streams.push(StreamCount {
                stream: topics::RECORD.service(i),
                published: r.published(),
                recorded: r.recorded,
            });
        }
        streams
    }

    /// Blocks (event driven) until the next rows of the plant are here; copies them.
    fn next_rows(&mut self) -> Result<(), Stop> {
        let mut yields = 0;
        loop {
            if let Some(s) = ipc("receive rows", self.ports.rows.receive())? {
                self.rows.clear();
                self.rows.extend_from_slice(s.payload());
                return Ok(());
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
                "recorder wait",
                self.waitset.wait_and_process_once_with_timeout(
                    |_| {
                        self.ports.tick.try_wait(|_| {}).ok();
                        CallbackProgression::Continue
                    },
                    Duration::from_millis(50),
                ),
            )?;
        }
    }

    /// The steps until the plant's `End`: (steps, why it ended).
    fn steps(
        &mut self,
        fanout: &mut Fanout<'_>,
        notes: &mpsc::Receiver<Note>,
        progress: &AtomicU64,
    ) -> Result<(u64, EndReason), Stop> {
        let sink = Stop::sink;
        let mut last_flush = Instant::now();
        self.connect()?;
        loop {
            self.next_rows()?;
            let first = self.rows[0];
            if first.phase == Phase::End.code() {
                let reason = EndReason::from_code(first.end_reason).unwrap_or(EndReason::Completed);
                self.take_events(fanout, u64::MAX)?;
                if reason == EndReason::Diverged {
                    let e = crate::fused::diverged_event(first.step, first.t);
                    fanout.event(&e).map_err(sink)?;
                }
                return Ok((first.step, reason));
            }
            let k = first.step;
            self.t_now = first.t;
            self.note_step = k;
            self.take_events(fanout, k)?;
            self.take_records(fanout, k)?;
            self.truth.from_rows(&self.rows);
            let view = StepView {
                step: k,
                t: self.t_now,
                truth: &self.truth,
                rows: &self.rows,
                agents: &self.agents,
            };
            fanout.step(&view).map_err(sink)?;
            self.take_notes(fanout, notes).map_err(sink)?;
            progress.store(k + 1, Ordering::Relaxed);
            if k.is_multiple_of(256) && last_flush.elapsed() > FLUSH_EVERY {
                for s in fanout.sinks.iter_mut() {
                    s.flush().map_err(sink)?;
                }
                last_flush = Instant::now();
            }
        }
    }

    /// Waits until the plant's rows and events and every agent's records have their
    /// publisher, connects the subscribers to them and says so (`connected`); the plant sends
    /// its first sample only then. A subscriber connects to a publisher when it first looks
    /// after the publisher registered: if the publisher's process ended before (a short run, a
    /// recorder behind on a busy host), what it sent was never seen (regression test
    /// `regression_a_recorder_behind_the_plant_still_gets_every_record_of_a_short_run`).
    fn connect(&mut self) -> Result<(), Stop> {
        if let Some(late) = late_recorder_hook() {
            std::thread::sleep(late);
        }
        let since = Instant::now();
        let mut told = false;
        loop {
            let mut missing = self.ports.missing_publishers();
            if !self.flags.roster_told.load(Ordering::SeqCst) {
                missing.push("the plant's roster of the agents that joined".into());
            }
            if missing.is_empty() {
                let roster = self.flags.roster_lock().clone().unwrap_or_default();
                for (v, expected) in self.records_expected.iter_mut().enumerate() {
                    // an agent creates its ports before it joins: a record publisher of a
                    // joined agent exists now, or never will
                    *expected =
                        roster.get(v).copied().unwrap_or(false) && self.ports.publishes_records(v);
                }
                let p = &self.ports;
                ipc("connect rows", p.rows.update_connections())?;
                ipc("connect events", p.events.update_connections())?;
                for r in &p.records {
                    ipc("connect records", r.update_connections())?;
                }
                self.connected.store(true, Ordering::SeqCst);
                return Ok(());
            }
            if self.abort.load(Ordering::Relaxed) {
                return Err(Stop::Aborted);
            }
            if !told && since.elapsed() > Duration::from_secs(10) {
                told = true;
                eprintln!(
                    "platoon: the recorder has waited 10 s for the publishers of {}",
                    missing.join(", ")
                );
            }
            // start-up only: the publishers come within milliseconds of each other
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    /// The plant's events up to step `k`.
    fn take_events(&mut self, fanout: &mut Fanout<'_>, k: u64) -> Result<(), Stop> {
        loop {
            let events = &self.ports.events;
            let w = self.pending_events.take_if(
                || ipc("receive event", events.receive()).map(|s| s.map(|s| *s)),
                |w| w.step <= k,
            )?;
            let Some(w) = w else { return Ok(()) };
            self.events_counted.saw(w.seq);
            if let Some(e) = Event::from_wire(&w) {
                fanout.event(&e).map_err(Stop::sink)?;
                // after the End, a plant event may lie past the last recorded step
                self.note_step = self.note_step.max(e.step);
                self.t_now = self.t_now.max(e.t);
            }
        }
    }

    /// Every agent's records up to step `k`: the one of step k into the step's view, earlier
    /// ones (announcements, late ones) as extras.
    fn take_records(&mut self, fanout: &mut Fanout<'_>, k: u64) -> Result<(), Stop> {
        for v in 0..self.agents.len() {
            self.agents[v] = None;
            let expected = self.rows[v].received != 0 && self.records_expected[v];
            let give_up = Instant::now() + RECORD_PATIENCE;
            loop {
                let sub = &self.ports.records[v];
                let r = self.pending_records[v].take_if(
                    || ipc("receive record", sub.receive()).map(|s| s.map(|s| *s)),
                    |r| r.step <= k || r.phase != Phase::Control.code(),
                )?;
                match r {
                    Some(mut r) => {
                        file_under(&mut r, v);
                        self.records_expected[v] = true;
                        self.records_counted[v].saw(r.seq);
                        if r.phase == Phase::Control.code() && r.step == k {
                            self.agents[v] = Some(r);
                        } else {
                            fanout.extra_record(self.t_now, &r).map_err(Stop::sink)?;
                        }
                    }
                    None if expected && self.agents[v].is_none() => {
                        if Instant::now() > give_up {
                            let counted = &self.records_counted[v];
                            return Err(Stop::Recording(RecordingError::MissingRecord {
                                vehicle: v,
                                step: k,
                                recorded: counted.recorded,
                                last_seq: counted.last_seq,
                                held: self.pending_records[v].next.map(|r| (r.step, r.phase)),
                            }));
                        }
                        std::thread::yield_now();
                    }
                    None => break,
                }
            }
        }
        Ok(())
    }

    fn take_notes(
        &mut self,
        fanout: &mut Fanout<'_>,
        notes: &mpsc::Receiver<Note>,
    ) -> Result<(), SinkError> {
        while let Ok(note) = notes.try_recv() {
            self.note(fanout, note)?;
        }
        Ok(())
    }

    fn note(&mut self, fanout: &mut Fanout<'_>, note: Note) -> Result<(), SinkError> {
        match note {
            Note::Log { process, line } => {
                let parsed: LogLine<'_> = parse_log_line(&process, &line, &mut self.log_buf);
                if self.echo_warnings && parsed.level >= 3 {
                    eprintln!("[{process}] {line}");
                }
                fanout.log(self.t_now, &parsed)
            }
            Note::Event(mut e) => {
                e.t = self.t_now;
                e.step = self.note_step;
                fanout.event(&e)
            }
        }
    }

    /// After the steps: the rest of the plant's events, every record still coming, then the
    /// supervisor's notes until it closes them.
    fn drain_rest(
        &mut self,
        fanout: &mut Fanout<'_>,
        notes: &mpsc::Receiver<Note>,
        complete: bool,
    ) -> Result<(), RecordingError> {
        if complete {
            self.take_events(fanout, u64::MAX)
                .map_err(Stop::into_recording)?;
            for v in 0..self.agents.len() {
                let sub = &self.ports.records[v];
                while let Some(r) = self.pending_records[v]
                    .take_if(
                        || ipc("receive record", sub.receive()).map(|s| s.map(|s| *s)),
                        |_| true,
                    )
                    .map_err(RecordingError::Ipc)?
                {
                    self.records_counted[v].saw(r.seq);
                    fanout
                        .extra_record(self.t_now, &r)
                        .map_err(RecordingError::Sink)?;
                }
            }
        }
        loop {
            match notes.recv_timeout(Duration::from_millis(100)) {
                Ok(note) => self.note(fanout, note).map_err(RecordingError::Sink)?,
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => return Ok(()),
            }
        }
    }
}

/// CPU seconds (user + system) the supervisor process has used so far, all its threads: the
/// collector, the recorder's compression worker, the supervision (not the children).
fn process_cpu_s() -> f64 {
    // SAFETY: `getrusage` only writes into the zeroed struct we own.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    if unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut usage) } != 0 {
        return f64::NAN;
    }
    let secs = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    secs(usage.ru_utime) + secs(usage.ru_stime)
}
