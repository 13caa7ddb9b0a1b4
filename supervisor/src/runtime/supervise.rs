//! The supervisor's loop: it starts the collector, the plant and the agents, carries out the
//! plant's process requests (the fault schedule's kill, stop, continue and restart), watches
//! every child (an exit, a stop or a continue nobody scheduled is told to the plant, which
//! declares the agent silent), turns SIGINT, SIGTERM and SIGHUP into an in-band end of the run,
//! and at the end stops and reaps every child before the collector finishes the recording.

use super::collect::{collect, CollectorFlags};
use super::spawn::{agent_args, bridge_args, spawn, ChildChange, ChildProc, Program, Role};
use super::stop::stop_children;
use super::{
    AgentEnd, AgentStartFailure, Collected, Note, ProcessOutcome, ProcessRun, RuntimeError,
    Unscheduled,
};
use crate::signals;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use platoon_ipc::{
    create_node, ipc, open_stream, open_wake, publisher, subscriber, Ipc, IpcError, RunEnvironment,
    RunNamespace,
};
use platoon_model::topics::{self, wake};
use platoon_model::{
    signal_name, Beacon, ControlMsg, Event, EventDetail, ExitCause, NoticeKind, ProcessAction,
    ProcessRequest, RequestKind, Scenario, SensorSample, SupervisorNotice, MAX_LINK_RESTARTS,
};
use std::sync::atomic::Ordering;
use std::sync::{mpsc, Arc};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How long the plant gets to end the run after a signal before everything is killed.
const END_PATIENCE: Duration = Duration::from_secs(5);
/// Longest wait of the supervisor's loop between looks at the children.
const LOOP_WAIT: Duration = Duration::from_millis(5);
/// How long the collector may go without a new step once the plant has ended (it sent its last
/// rows before it exited, so they are here at once unless a connection is broken), before the
/// supervisor stops it and fails the run with what was recorded.
const COLLECTOR_PATIENCE: Duration = Duration::from_secs(5);

/// Runs `scenario` as 1 plant + n+1 agent processes.
pub fn run_processes(
    scenario: &Scenario,
    run: &ProcessRun,
) -> Result<ProcessOutcome, RuntimeError> {
    let started = Instant::now();
    signals::install_stop_handlers();
    RunNamespace::sweep_stale_runs();
    let ns = RunNamespace::fresh(scenario);
    let result = supervise(scenario, run, &ns, started);
    // Whatever happened, nothing of this run stays in /dev/shm or the iceoryx2 directories.
    ns.remove_leftovers();
    result
}

struct Ports {
    requests: Subscriber<Ipc, ProcessRequest, ()>,
    notices: Publisher<Ipc, SupervisorNotice, ()>,
    notices_service:
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, SupervisorNotice, ()>,
    supervise: Listener<Ipc>,
    done: Notifier<Ipc>,
}

impl Ports {
    fn open(node: &Node<Ipc>, ns: &RunNamespace) -> Result<Ports, IpcError> {
        let requests = open_stream::<ProcessRequest>(node, ns, &topics::REQUESTS, 0)?;
        let notices = open_stream::<SupervisorNotice>(node, ns, &topics::NOTICES, 0)?;
        let supervise = open_wake(node, ns, wake::SUPERVISE)?;
        let done = open_wake(node, ns, wake::DONE)?;
        Ok(Ports {
            requests: subscriber(&requests, ns, &topics::REQUESTS, "requests")?,
            notices: publisher(&notices, "notices")?,
            notices_service: notices,
            supervise: ipc("listener supervise", supervise.listener_builder().create())?,
            done: ipc("notifier done", done.notifier_builder().create())?,
        })
    }

    /// The plant's subscriber of the notices exists: a notice sent earlier would be lost.
    fn plant_listens(&self) -> bool {
        self.notices_service
            .dynamic_config()
            .number_of_subscribers()
            > 0
    }

    /// Makes the notices publisher look at the service's subscribers again at its next send
    /// (a subscriber that comes and goes changes their list).
    fn look_again(&self) {
        drop(self.notices_service.subscriber_builder().create());
    }

    fn notice(
        &self,
        vehicle: usize,
        kind: NoticeKind,
        cause: Option<ExitCause>,
        signal: i32,
    ) -> Result<(), IpcError> {
        let (status, signal) = match cause {
            Some(ExitCause::Success) => (0, 0),
            Some(ExitCause::Panicked) => (101, 0),
            Some(ExitCause::Failed { status }) => (status, 0),
            Some(ExitCause::KilledFromOutside { signal }) | Some(ExitCause::Crashed { signal }) => {
                (-1, signal)
            }
            None => (-1, signal),
        };
        let n = SupervisorNotice {
            vehicle: vehicle as u32,
            kind: kind as u8,
            _reserved: [0; 3],
            status,
            signal,
        };
        let s = ipc("loan notice", self.notices.loan_uninit())?;
        ipc("send notice", s.write_payload(n).send())?;
        ipc("notify done", self.done.notify())?;
        Ok(())
    }
}

/// The supervisor's view of the run.
struct Supervisor<'a> {
    scenario: &'a Scenario,
    /// The resolved scenario, as a file of the run's that every child reads.
    scenario_path: std::path::PathBuf,
    ns: &'a RunNamespace,
    run: &'a ProcessRun,
    notes: mpsc::Sender<Note>,
    children: Vec<ChildProc>,
    restarts: Vec<u32>,
    /// Per vehicle: bridges started again after a lost link ([`MAX_LINK_RESTARTS`] at most).
    link_restarts: Vec<usize>,
    unscheduled: Vec<Unscheduled>,
    /// The run is ending (a signal, or the plant is done): exits are no longer faults.
    ending: bool,
    plant_exit: Option<ExitCause>,
    failure: Option<RuntimeError>,
    /// Notices for the plant, not sent yet.
    notices: Vec<(usize, NoticeKind, Option<ExitCause>, i32)>,
    /// Agents seen exiting with status 0, not judged yet ([`Supervisor::judge_clean_exits`]).
    clean_exits: Vec<(String, usize)>,
    /// Per vehicle: the plant said its agent joined.
    joined: Vec<bool>,
    /// Per vehicle: how its agent's first process ended before it joined, if it did.
    exited_before_join: Vec<Option<ExitCause>>,
    /// The vehicles whose program of the user's own did not join before the first step: the
    /// run fails before it starts ([`RuntimeError::AgentsFailedBeforeStart`]).
    failed_before_start: Vec<usize>,
}

impl Supervisor<'_> {
    fn start(
        &mut self,
        role: Role,
        name: String,
        program: Program<'_>,
    ) -> Result<(), RuntimeError> {
        let env = RunEnvironment::variables(
            self.ns,
            &self.scenario_path,
            match role {
                Role::Agent { vehicle } => Some(vehicle),
                Role::Plant => None,
            },
            self.run.pacing == super::Pacing::Realtime,
        );
        let child = spawn(role, name, program, &env, &self.notes)?;
        let _ = self.notes.send(Note::Event(Event::new(
            0,
            0.0,
            child.vehicle().map(|v| v as u32),
            EventDetail::ProcessStart {
                process: child.name.clone(),
                pid: child.pid as u32,
                command: child.command.clone(),
            },
        )));
        self.children.push(child);
        Ok(())
    }

    fn start_agent(&mut self, vehicle: usize) -> Result<(), RuntimeError> {
        let scenario = self.scenario;
        let command = scenario.agent_command(vehicle);
        let listen = scenario.remote.listen_of(vehicle);
        let what = match (&listen, command) {
            (Some(_), _) => "zenoh-bridge",
            (None, Some(_)) => "external-agent",
            (None, None) => "vehicle-agent",
        };
        let name = match self.restarts[vehicle] {
            0 => format!("{what} {vehicle}"),
            r => format!("{what} {vehicle} (restart {r})"),
        };
        let role = Role::Agent { vehicle };
        match (listen, command) {
            (Some(listen), _) => {
                let args = bridge_args(vehicle, &listen);
                self.start(role, name, Program::BuiltIn(&args))
            }
            (None, Some(command)) => self.start(role, name, Program::External(command)),
            (None, None) => {
                let args = agent_args(
                    vehicle,
                    self.run.pacing == super::Pacing::Realtime,
                    self.run.floor,
                );
                self.start(role, name, Program::BuiltIn(&args))
            }
        }
    }

    /// The running process of `vehicle`'s agent.
    fn agent(&mut self, vehicle: usize) -> Option<&mut ChildProc> {
        self.children
            .iter_mut()
            .rev()
            .find(|c| c.role == Role::Agent { vehicle } && c.exit.is_none())
    }

    /// Carries out what the plant asked for: a process action, or news of the roster and
    /// of the end.
    fn execute(&mut self, r: &ProcessRequest, flags: &CollectorFlags) -> Result<(), RuntimeError> {
        let v = r.vehicle as usize;
        let vehicles = self.restarts.len();
        match RequestKind::from_code(r.kind) {
            Some(RequestKind::Action) => {}
            Some(RequestKind::Joined) => {
                flags.joined(v, vehicles);
                if let Some(j) = self.joined.get_mut(v) {
                    *j = true;
                }
                return Ok(());
            }
            Some(RequestKind::RosterComplete) => {
                flags.roster_complete(vehicles);
                // a program of the user's own that did not join (it exited, was refused or
                // stayed silent) is a mistake to fix before a run, not a fault to survive
                self.failed_before_start = (0..vehicles)
                    .filter(|_| self.run.agents_must_join)
                    .filter(|&v| !self.joined[v] && self.scenario.agent_command(v).is_some())
                    .filter(|&v| !self.scenario.remote.is_remote(v))
                    .collect();
                if !self.failed_before_start.is_empty() {
                    // the plant ends the run before its first step; the others exit as usual
                    self.ending = true;
                    self.notices.push((0, NoticeKind::EndRun, None, 0));
                }
                return Ok(());
            }
            Some(RequestKind::Stopping) => {
                // the agents exit on the plant's stop now: their exits are the run's end
                self.ending = true;
                return Ok(());
            }
            None => return Ok(()),
        }
        let Some(action) = ProcessAction::from_code(r.action) else {
            return Ok(());
        };
        match action {
            ProcessAction::Kill => {
                if let Some(c) = self.agent(v) {
                    c.kill_scheduled = true;
                    c.signal(libc::SIGKILL);
                }
            }
            ProcessAction::Stop => {
                if let Some(c) = self.agent(v) {
                    c.stop_scheduled = true;
                    c.signal(libc::SIGSTOP);
                }
            }
            ProcessAction::Continue => {
                if let Some(c) = self.agent(v) {
                    c.stop_scheduled = false;
                    c.signal(libc::SIGCONT);
                }
            }
            ProcessAction::Restart => {
                // the old process is reaped first: its ports must be free for the new one
                let give_up = Instant::now() + Duration::from_secs(2);
                while self.agent(v).is_some() && Instant::now() < give_up {
                    self.poll_children();
                    std::thread::sleep(Duration::from_millis(1));
                }
                if let Some(old) = self.agent(v) {
                    old.kill_scheduled = true;
                    old.signal(libc::SIGKILL);
                }
                self.restarts[v] += 1;
                self.start_agent(v)?;
            }
        }
        Ok(())
    }

    /// Judges the agents that exited with status 0 since the last look, now that the requests
    /// sent before their exits are in: before the plant's stop, an exit is a fault.
    fn judge_clean_exits(&mut self) {
        for (process, vehicle) in std::mem::take(&mut self.clean_exits) {
            if !self.ending {
                self.unscheduled.push(Unscheduled {
                    process,
                    vehicle: Some(vehicle),
                    what: ExitCause::Success.to_string(),
                });
                self.notices
                    .push((vehicle, NoticeKind::Exited, Some(ExitCause::Success), 0));
            }
        }
    }

    /// Looks at every child; queues notices to the plant about faults nobody scheduled, and
    /// starts a new bridge for a remote vehicle whose link was lost.
    fn poll_children(&mut self) {
        let notices = &mut self.notices;
        let ending = self.ending;
        let mut links_lost = Vec::new();
        for c in self.children.iter_mut() {
            let Some(change) = c.poll() else { continue };
            match (change, c.role) {
                (ChildChange::Exited(cause), role) => {
                    let _ = self.notes.send(exit_note(c, cause));
                    if let Role::Agent { vehicle } = role {
                        if !self.joined[vehicle] && self.exited_before_join[vehicle].is_none() {
                            self.exited_before_join[vehicle] = Some(cause);
                        }
                    }
                    match role {
                        Role::Plant => self.plant_exit = Some(cause),
                        // an agent ends normally when the plant tells it to: judged once the
                        // plant's requests sent before the exit are in
                        Role::Agent { vehicle }
                            if cause.is_success() && !c.kill_scheduled && !ending =>
                        {
                            self.clean_exits.push((c.name.clone(), vehicle));
                        }
                        Role::Agent { vehicle } if !c.kill_scheduled && !ending => {
                            self.unscheduled.push(Unscheduled {
                                process: c.name.clone(),
                                vehicle: Some(vehicle),
                                what: cause.to_string(),
                            });
                            notices.push((vehicle, NoticeKind::Exited, Some(cause), 0));
                            let link_lost = ExitCause::Failed {
                                status: super::LINK_LOST_STATUS,
                            };
                            if cause == link_lost && self.scenario.remote.is_remote(vehicle) {
                                links_lost.push(vehicle);
                            }
                        }
                        Role::Agent { .. } => {}
                    }
                }
                (ChildChange::Stopped { signal }, Role::Agent { vehicle }) => {
                    if !c.stop_scheduled && !ending {
                        self.unscheduled.push(Unscheduled {
                            process: c.name.clone(),
                            vehicle: Some(vehicle),
                            what: format!("was stopped by {}", signal_name(signal)),
                        });
                        notices.push((vehicle, NoticeKind::Stopped, None, signal));
                    }
                }
                (ChildChange::Continued, Role::Agent { vehicle }) => {
                    if !c.stop_scheduled && !ending {
                        notices.push((vehicle, NoticeKind::Continued, None, 0));
                    }
                }
                (ChildChange::Stopped { signal }, Role::Plant) => eprintln!(
                    "platoon: the plant (pid {}) was stopped by {}: the run waits for it (SIGCONT to go on)",
                    c.pid,
                    signal_name(signal)
                ),
                (ChildChange::Continued, Role::Plant) => {
                    eprintln!("platoon: the plant (pid {}) continues", c.pid)
                }
            }
        }
        for v in links_lost {
            self.restart_bridge(v);
        }
    }

    /// A link that comes back is a restart: a new bridge for remote vehicle `v` listens on
    /// the same endpoint for a new remote agent, whose join the plant takes as a restarted
    /// agent's ([`MAX_LINK_RESTARTS`] times per vehicle).
    fn restart_bridge(&mut self, v: usize) {
        if self.link_restarts[v] >= MAX_LINK_RESTARTS {
            eprintln!(
                "platoon: vehicle {v}'s Zenoh link was lost {} times: no new bridge, the vehicle stays degraded",
                self.link_restarts[v] + 1
            );
            return;
        }
        self.link_restarts[v] += 1;
        self.restarts[v] += 1;
        if let Err(e) = self.start_agent(v) {
            self.failure = Some(e);
        }
    }
}

impl<'a> Supervisor<'a> {
    fn new(
        scenario: &'a Scenario,
        scenario_path: std::path::PathBuf,
        ns: &'a RunNamespace,
        run: &'a ProcessRun,
        notes: mpsc::Sender<Note>,
    ) -> Self {
        let n = scenario.platoon.followers + 1;
        Supervisor {
            scenario,
            scenario_path,
            ns,
            run,
            notes,
            children: Vec::with_capacity(n + 1),
            restarts: vec![0; n],
            link_restarts: vec![0; n],
            unscheduled: Vec::new(),
            ending: false,
            plant_exit: None,
            failure: None,
            notices: Vec::new(),
            clean_exits: Vec::new(),
            joined: vec![false; n],
            exited_before_join: vec![None; n],
            failed_before_start: Vec::new(),
        }
    }

    /// Starts the plant, then every agent (they join the plant once it listens); a child that
    /// cannot be started is the run's failure.
    fn start_all(&mut self) {
        let plant_args = vec![
            "__plant".into(),
            "--mode".into(),
            self.run.pacing.name().into(),
        ];
        let started = self
            .start(Role::Plant, "plant".into(), Program::BuiltIn(&plant_args))
            .and_then(|()| (0..self.restarts.len()).try_for_each(|v| self.start_agent(v)));
        if let Err(e) = started {
            self.failure = Some(e);
        }
    }

    /// The supervisor's loop, until the plant exits, the collector finishes, the run fails or
    /// the plant does not end the run within [`END_PATIENCE`] of a stop signal.
    fn watch<T>(
        &mut self,
        ports: &Ports,
        waitset: &WaitSet<Ipc>,
        flags: &CollectorFlags,
        collector: &JoinHandle<T>,
        steps: u64,
    ) -> Result<Watched, RuntimeError> {
        let bar = self.run.progress.then(|| progress_bar(steps));
        let mut watched = Watched {
            interrupted: None,
            hard_stop: false,
        };
        let mut end_asked: Option<Instant> = None;
        let mut recorder_ready = RecorderReady::default();
        let mut plant_seen = false;
        while self.failure.is_none() {
            if let Some(sig) = signals::stop_signal() {
                if end_asked.is_none() {
                    watched.interrupted = Some(sig);
                    self.ending = true;
                    end_asked = Some(Instant::now());
                    ports.notice(0, NoticeKind::EndRun, None, 0)?;
                } else if end_asked.is_some_and(|t| t.elapsed() > END_PATIENCE) {
                    watched.hard_stop = true;
                    break;
                }
            }
            while let Some(r) = ipc("receive request", ports.requests.receive())? {
                let r = *r;
                self.execute(&r, flags)?;
            }
            self.judge_clean_exits();
            self.poll_children();
            recorder_ready.send_when_due(ports, flags, &self.notes)?;
            // a notice sent before the plant's subscriber exists is lost: keep them until then
            if !plant_seen && ports.plant_listens() {
                plant_seen = true;
                ports.look_again();
            }
            if plant_seen {
                for (v, kind, cause, signal) in std::mem::take(&mut self.notices) {
                    ports.notice(v, kind, cause, signal)?;
                }
            }
            if let Some(cause) = self.plant_exit {
                self.ending = true;
                if !cause.is_success() && watched.interrupted.is_none() {
                    self.failure = Some(RuntimeError::PlantFailed(cause));
                }
                break;
            }
            if collector.is_finished() {
                break;
            }
            if let Some(b) = &bar {
                b.set_position(flags.progress.load(Ordering::Relaxed));
            }
            ipc(
                "supervisor wait",
                waitset.wait_and_process_once_with_timeout(
                    |_| {
                        ports.supervise.try_wait(|_| {}).ok();
                        CallbackProgression::Continue
                    },
                    LOOP_WAIT,
                ),
            )?;
        }
        if let Some(b) = &bar {
            b.finish_and_clear();
        }
        Ok(watched)
    }

    /// Stops and reaps every child (the agents end on the plant's STOP; a failed or hard-stopped
    /// run does not wait for them), tells the collector when no `End` record will come, and
    /// waits for the children's log readers.
    fn stop_all(&mut self, hard_stop: bool, flags: &CollectorFlags) {
        self.ending = true;
        let patience = if self.failure.is_none() && !hard_stop {
            Duration::from_secs(2)
        } else {
            Duration::ZERO
        };
        let notes = self.notes.clone();
        stop_children(&mut self.children, patience, |c| {
            let _ = notes.send(exit_note(c, c.exit.expect("reaped")));
        });
        drop(notes);
        if self.plant_exit.is_none_or(|c| !c.is_success()) || hard_stop {
            // no End record will come: the collector keeps the complete steps it has
            flags.abort.store(true, Ordering::SeqCst);
        }
        for c in self.children.iter_mut() {
            for h in c.log_readers.drain(..) {
                let _ = h.join();
            }
        }
    }
}

/// Every service an agent opens, created with the run's capacities before any child starts
/// (the recorder's `record/{i}` and the `tick` and `done` events are created before too), and
/// held for the run: an agent of the user's own only opens, and finds them all.
struct AgentServices {
    _sensors: Vec<PubSubFactory<Ipc, SensorSample, ()>>,
    _v2v: Vec<PubSubFactory<Ipc, Beacon, ()>>,
    _controls: Vec<PubSubFactory<Ipc, ControlMsg, ()>>,
}

impl AgentServices {
    fn create(node: &Node<Ipc>, ns: &RunNamespace, vehicles: usize) -> Result<Self, IpcError> {
        let mut s = AgentServices {
            _sensors: Vec::with_capacity(vehicles),
            _v2v: Vec::with_capacity(vehicles),
            _controls: Vec::with_capacity(vehicles),
        };
        for i in 0..vehicles {
            s._sensors
                .push(open_stream::<SensorSample>(node, ns, &topics::SENSOR, i)?);
            s._v2v
                .push(open_stream::<Beacon>(node, ns, &topics::V2V, i)?);
            s._controls
                .push(open_stream::<ControlMsg>(node, ns, &topics::CONTROL, i)?);
        }
        Ok(s)
    }
}

type PubSubFactory<S, T, U> =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<S, T, U>;

/// How the supervisor's loop ended.
struct Watched {
    /// The stop signal that ended the run.
    interrupted: Option<i32>,
    /// The plant did not end the run in time after the signal.
    hard_stop: bool,
}

/// The event of `c`'s exit, for the recording.
fn exit_note(c: &ChildProc, cause: ExitCause) -> Note {
    Note::Event(Event::new(
        0,
        0.0,
        c.vehicle().map(|v| v as u32),
        EventDetail::ProcessExit {
            process: c.name.clone(),
            pid: c.pid as u32,
            cause,
            scheduled: c.kill_scheduled,
        },
    ))
}

fn progress_bar(steps: u64) -> indicatif::ProgressBar {
    let b = indicatif::ProgressBar::new(steps);
    b.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {wide_bar} {pos}/{len} steps ({per_sec})",
        )
        .expect("valid template"),
    );
    b
}

type Collector = JoinHandle<Result<Collected, RuntimeError>>;

/// Starts the collector thread and waits until its ports and recorder are open (or returns
/// why they could not be).
fn start_collector(
    scenario: &Scenario,
    ns: &RunNamespace,
    run: &ProcessRun,
    flags: &Arc<CollectorFlags>,
    notes: mpsc::Receiver<Note>,
) -> Result<Collector, RuntimeError> {
    let (ready_tx, ready_rx) = mpsc::channel::<()>();
    let collector = {
        let scenario = scenario.clone();
        let ns = ns.clone();
        let flags = flags.clone();
        let run = run.clone();
        std::thread::spawn(move || collect(&scenario, &ns, &run, &flags, notes, ready_tx))
    };
    match ready_rx.recv() {
        Ok(()) => Ok(collector),
        // it ended before it was ready: its error
        Err(_) => Err(match collector.join() {
            Ok(Err(e)) => e,
            Ok(Ok(_)) | Err(_) => RuntimeError::CollectorNotReady,
        }),
    }
}

/// The run: the collector, the ports, the children, the supervisor's loop, then the end of
/// everything and the collector's results.
fn supervise(
    scenario: &Scenario,
    run: &ProcessRun,
    ns: &RunNamespace,
    started: Instant,
) -> Result<ProcessOutcome, RuntimeError> {
    let (notes_tx, notes_rx) = mpsc::channel::<Note>();
    let flags = Arc::new(CollectorFlags::default());
    let collector = start_collector(scenario, ns, run, &flags, notes_rx)?;
    let node = create_node(ns, "supervisor", SignalHandlingMode::Disabled)?;
    let ports = Ports::open(&node, ns)?;
    let _agent_services = AgentServices::create(&node, ns, scenario.platoon.followers + 1)?;
    let waitset = platoon_ipc::waitset()?;
    let _guard = ipc(
        "attach supervise",
        waitset.attach_notification(&ports.supervise),
    )?;
    let scenario_path =
        ns.write_scenario(&scenario.to_toml())
            .map_err(|source| RuntimeError::Spawn {
                what: format!("the run: cannot write {}", ns.scenario_path().display()),
                source,
            })?;
    let mut sup = Supervisor::new(scenario, scenario_path, ns, run, notes_tx);
    sup.start_all();
    let watched = sup.watch(&ports, &waitset, &flags, &collector, scenario.time.steps())?;
    sup.stop_all(watched.hard_stop, &flags);
    let Supervisor {
        notes: notes_tx,
        children,
        unscheduled,
        mut failure,
        failed_before_start,
        exited_before_join,
        ..
    } = sup;
    if !failed_before_start.is_empty() {
        let failed = failed_before_start
            .iter()
            .map(|&v| AgentStartFailure {
                vehicle: v,
                command: scenario.agent_command(v).unwrap_or_default().to_vec(),
                exited: exited_before_join[v],
                waited_s: scenario.degraded.restart_timeout,
                stderr: children
                    .iter()
                    .find(|c| c.role == Role::Agent { vehicle: v })
                    .map(|c| c.stderr_tail.lines())
                    .unwrap_or_default(),
            })
            .collect();
        failure.get_or_insert(RuntimeError::AgentsFailedBeforeStart(failed));
    }
    drop(notes_tx);
    if let Some(stalled_at) = await_collector(&collector, &flags) {
        failure.get_or_insert(RuntimeError::RecorderStalled {
            stalled_at,
            patience_s: COLLECTOR_PATIENCE.as_secs(),
        });
    }
    let collected = collector
        .join()
        .map_err(|_| RuntimeError::CollectorPanicked)?;
    let wall_s = started.elapsed().as_secs_f64();
    if let Some(f) = failure {
        if let Ok(Collected {
            recording: Some(r), ..
        }) = &collected
        {
            if matches!(f, RuntimeError::AgentsFailedBeforeStart(_)) {
                // the run never started: nothing of it is left
                for p in r.parts.iter().chain(std::iter::once(&r.path)) {
                    let _ = std::fs::remove_file(p);
                }
            } else {
                eprintln!(
                    "platoon: the recording of the failed run is in {}",
                    r.path.display()
                );
            }
        }
        return Err(f);
    }
    let c = collected?;
    let (agent_stderr, agent_ends) = agent_outcomes(&children, scenario.platoon.followers + 1);
    drop(children);
    Ok(ProcessOutcome {
        end: c.end,
        metrics: c.metrics,
        notable: c.notable,
        recording: c.recording,
        wall_s,
        interrupted: watched.interrupted,
        unscheduled,
        streams: c.streams,
        agent_stderr,
        agent_ends,
        supervisor_cpu_s: c.cpu_s,
    })
}

/// Of each of `vehicles` vehicles, from its last agent process: the last lines of its stderr,
/// and how it ended (`None`: no process of it ended, or none was started).
fn agent_outcomes(
    children: &[ChildProc],
    vehicles: usize,
) -> (Vec<Vec<String>>, Vec<Option<AgentEnd>>) {
    let last = |v: usize| {
        children
            .iter()
            .rev()
            .find(|c| c.role == Role::Agent { vehicle: v })
    };
    let stderr = (0..vehicles)
        .map(|v| last(v).map(|c| c.stderr_tail.lines()).unwrap_or_default())
        .collect();
    let ends = (0..vehicles)
        .map(|v| {
            let c = last(v)?;
            Some(AgentEnd {
                cause: c.exit?,
                signalled: c.signalled_at_stop,
            })
        })
        .collect();
    (stderr, ends)
}

/// The notice [`NoticeKind::RecorderReady`]: sent once the recorder is connected and the
/// plant listens, and sent again every [`RecorderReady::RESEND`] while the plant has not
/// started (after making the publisher look at its subscribers again): the plant waits for it,
/// and a notice is lost if the publisher missed the plant's subscriber.
#[derive(Default)]
struct RecorderReady {
    sent_at: Option<Instant>,
    first_sent: Option<Instant>,
    warned: bool,
}

impl RecorderReady {
    const RESEND: Duration = Duration::from_millis(250);

    fn send_when_due(
        &mut self,
        ports: &Ports,
        flags: &CollectorFlags,
        notes: &mpsc::Sender<Note>,
    ) -> Result<(), IpcError> {
        let started = flags.progress.load(Ordering::Relaxed) > 0;
        if started || !flags.connected.load(Ordering::SeqCst) || !ports.plant_listens() {
            return Ok(());
        }
        match self.sent_at {
            Some(t) if t.elapsed() < Self::RESEND => return Ok(()),
            Some(_) => ports.look_again(),
            None => self.first_sent = Some(Instant::now()),
        }
        let waiting = self.first_sent.map_or(Duration::ZERO, |t| t.elapsed());
        if waiting > Duration::from_secs(1) && !self.warned {
            self.warned = true;
            let _ = notes.send(Note::Log {
                process: "supervisor".into(),
                line: format!(
                    "WARN platoon::supervise: the plant has not started {:.1} s after the notice that the recorder is connected; sending it again",
                    waiting.as_secs_f64()
                ),
            });
        }
        ports.notice(0, NoticeKind::RecorderReady, None, 0)?;
        self.sent_at = Some(Instant::now());
        Ok(())
    }
}

/// Waits for the collector to finish, as long as it makes progress (or the run ended without
/// its `End` record, then it finishes on `abort`). If it makes none for [`COLLECTOR_PATIENCE`],
/// it is told to abort; returns the step it stalled at then.
fn await_collector<T>(
    collector: &std::thread::JoinHandle<T>,
    flags: &CollectorFlags,
) -> Option<u64> {
    let mut last = flags.progress.load(Ordering::Relaxed);
    let mut since = Instant::now();
    while !collector.is_finished() {
        let now = flags.progress.load(Ordering::Relaxed);
        if now != last {
            last = now;
            since = Instant::now();
        } else if since.elapsed() > COLLECTOR_PATIENCE {
            flags.abort.store(true, Ordering::SeqCst);
            return Some(last);
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    None
}
