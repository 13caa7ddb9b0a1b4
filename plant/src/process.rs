//! The plant as an OS process: the clock of a lockstep run (or the wall-clock pacer of a
//! real-time run). It drives the [`StepSchedule`] the fused runner drives too; per step it
//! asks the supervisor for the process actions due (kill, stop, continue, restart), sends the
//! sensor samples to the agents that run, waits for their controls (lockstep: every agent
//! asked, for at most `degraded.step_timeout`; real time: until the deadline), and sends the
//! step's events and rows to the recorder.
//!
//! Nothing here waits on an agent forever: an agent the supervisor reports ended or stopped,
//! or one that does not answer in time, is declared silent (a `fault_detected` event) and the
//! platoon goes on in its degraded modes.

use crate::schedule::{ActuationModel, StepSchedule};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use platoon_ipc::{
    create_node, install_child_signal_handling, ipc, open_slice_stream, open_stream, open_wake,
    publisher, slice_publisher, subscriber, termination_requested, yields_before_blocking, Ipc,
    IpcError, RunNamespace,
};
use platoon_model::latency::LatencySamples;
use platoon_model::topics::{self, wake};
use platoon_model::{
    Control, ControlMsg, Detection, EndReason, Event, EventDetail, EventWire, ExitCause,
    NoticeKind, Phase, PlantRow, ProcessAction, ProcessRequest, RequestKind, Scenario,
    ScheduledAction, SensorSample, SupervisorNotice, PROTOCOL_VERSION,
};
use std::time::{Duration, Instant};

/// How the plant paces the steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pacing {
    /// The plant is the clock: it waits for every agent the schedule lets run (deterministic).
    Lockstep,
    /// Steps on the wall clock at dt; a late control is replaced by the last one.
    Realtime,
}

/// Why the plant process stopped early.
#[derive(Debug, thiserror::Error)]
pub enum PlantProcessError {
    #[error(transparent)]
    Ipc(#[from] IpcError),
    #[error(
        "the supervisor did not say within {0:?} of the last join that the recorder is connected"
    )]
    RecorderTimeout(Duration),
    #[error("terminated by a signal or by the end of the supervisor")]
    Terminated,
}

/// Longest single block in a wait, after which the plant checks that its supervisor lives.
const WAIT_SLICE: Duration = Duration::from_millis(200);
/// The longest the plant sleeps between looks for the agents' joins. Measured (strace of a
/// 10-step run): the plant woke for only some of the joins' notifications and slept out a whole
/// `WAIT_SLICE` for the rest, 200 of the 260 ms a short run took; why is not known. Joins
/// happen once per agent, so looking every 2 ms costs nothing.
const JOIN_POLL: Duration = Duration::from_millis(2);
/// How long the plant waits, after the last join, for the recorder to be connected (its
/// publishers exist by then: this takes milliseconds).
const RECORDER_TIMEOUT: Duration = Duration::from_secs(10);

fn supervisor_alive(ppid: libc::pid_t) -> bool {
    // SAFETY: getppid has no preconditions.
    unsafe { libc::getppid() == ppid }
}

struct Ports {
    sensors: Vec<Publisher<Ipc, SensorSample, ()>>,
    controls: Vec<Subscriber<Ipc, ControlMsg, ()>>,
    rows: Publisher<Ipc, [PlantRow], ()>,
    events: Publisher<Ipc, EventWire, ()>,
    requests: Publisher<Ipc, ProcessRequest, ()>,
    notices: Subscriber<Ipc, SupervisorNotice, ()>,
    tick: Notifier<Ipc>,
    done: Listener<Ipc>,
    supervise: Notifier<Ipc>,
}

impl Ports {
    fn open(node: &Node<Ipc>, ns: &RunNamespace, n: usize) -> Result<Ports, IpcError> {
        // The listener of the agents' `done` first, so that it exists before any agent can join
        // (an agent joins as soon as it sees its control subscriber).
        let done = open_wake(node, ns, wake::DONE)?;
        let done = ipc("listener done", done.listener_builder().create())?;
        let mut sensors = Vec::with_capacity(n);
        let mut controls = Vec::with_capacity(n);
        for i in 0..n {
            let f = open_stream::<SensorSample>(node, ns, &topics::SENSOR, i)?;
            sensors.push(publisher(&f, &format!("sensor {i}"))?);
            let f = open_stream::<ControlMsg>(node, ns, &topics::CONTROL, i)?;
            controls.push(subscriber(
                &f,
                ns,
                &topics::CONTROL,
                &format!("control {i}"),
            )?);
        }
        let rows = open_slice_stream::<PlantRow>(node, ns, &topics::PLANT)?;
        let events = open_stream::<EventWire>(node, ns, &topics::EVENTS, 0)?;
        let requests = open_stream::<ProcessRequest>(node, ns, &topics::REQUESTS, 0)?;
        let notices = open_stream::<SupervisorNotice>(node, ns, &topics::NOTICES, 0)?;
        let tick = open_wake(node, ns, wake::TICK)?;
        let supervise = open_wake(node, ns, wake::SUPERVISE)?;
        Ok(Ports {
            sensors,
            controls,
            rows: slice_publisher(&rows, n, "plant rows")?,
            events: publisher(&events, "events")?,
            requests: publisher(&requests, "requests")?,
            notices: subscriber(&notices, ns, &topics::NOTICES, "notices")?,
            tick: ipc("notifier tick", tick.notifier_builder().create())?,
            done,
            supervise: ipc("notifier supervise", supervise.notifier_builder().create())?,
        })
    }

    fn send_sensor(&self, v: usize, s: &SensorSample) -> Result<(), IpcError> {
        let sample = ipc("loan sensor", self.sensors[v].loan_uninit())?;
        ipc("send sensor", sample.write_payload(*s).send())?;
        Ok(())
    }

    fn send_rows(&self, rows: &[PlantRow]) -> Result<(), IpcError> {
        let sample = ipc("loan rows", self.rows.loan_slice_uninit(rows.len()))?;
        let sample = sample.write_from_fn(|i| rows[i]);
        ipc("send rows", sample.send())?;
        ipc("notify tick", self.tick.notify())?;
        Ok(())
    }

    fn request(&self, step: u64, vehicle: usize, action: ProcessAction) -> Result<(), IpcError> {
        self.tell(step, vehicle, RequestKind::Action, action.code())
    }

    /// A request of `kind` to the supervisor.
    fn tell(
        &self,
        step: u64,
        vehicle: usize,
        kind: RequestKind,
        action: u8,
    ) -> Result<(), IpcError> {
        let r = ProcessRequest {
            step,
            vehicle: vehicle as u32,
            action,
            kind: kind as u8,
            _reserved: [0; 2],
        };
        let sample = ipc("loan request", self.requests.loan_uninit())?;
        ipc("send request", sample.write_payload(r).send())?;
        ipc("notify supervise", self.supervise.notify())?;
        Ok(())
    }
}

/// The plant process's state between steps.
struct PlantLoop<'a> {
    ports: &'a Ports,
    waitset: &'a WaitSet<Ipc>,
    ppid: libc::pid_t,
    max_yields: usize,
    /// Controls of the current step (`None`: not (yet) arrived).
    received: Vec<Option<Control>>,
    /// The supervisor asked the run to end after the current step.
    end_requested: bool,
    /// The supervisor said the recorder is connected ([`NoticeKind::RecorderReady`]).
    recorder_ready: bool,
    /// Agents whose join was refused (another protocol version).
    refused: Vec<bool>,
    /// The last step each agent answered (its control accepted).
    answered: Vec<Option<u64>>,
    /// The last step whose control of each agent was refused ([`PlantLoop::take_answer`]).
    refused_at: Vec<Option<u64>>,
    /// Each agent's refused controls over the run: one log line at the first, one at the end.
    refusals: Vec<RefusalTally>,
}

/// A vehicle's refused controls over a run: how many, the step of the first and the worst
/// (the largest magnitude of an invalid value; a non-finite one is the worst of all), so that
/// a broken agent makes two log lines, not one per step.
#[derive(Debug, Clone, Copy, Default)]
struct RefusalTally {
    count: u64,
    first_step: u64,
    worst: Option<Detection>,
}

impl RefusalTally {
    /// How bad a refusal is: the magnitude of its value (infinite for a non-finite one), 0
    /// for a wrong step or vehicle.
    fn badness(d: &Detection) -> f64 {
        match d {
            Detection::InvalidControl { value, .. } if value.is_finite() => value.abs(),
            Detection::InvalidControl { .. } => f64::INFINITY,
            _ => 0.0,
        }
    }

    /// Counts a refusal; true for the vehicle's first.
    fn add(&mut self, step: u64, d: Detection) -> bool {
        self.count += 1;
        if self
            .worst
            .is_none_or(|w| Self::badness(&d) > Self::badness(&w))
        {
            self.worst = Some(d);
        }
        if self.count == 1 {
            self.first_step = step;
        }
        self.count == 1
    }
}

impl PlantLoop<'_> {
    /// One wait for a wake-up (a control, a notice): yields first, then blocks up to
    /// `until` (at most a slice). Errors when the run is over for the plant.
    fn wait(&self, yields: &mut usize, until: Instant) -> Result<(), PlantProcessError> {
        if *yields < self.max_yields {
            *yields += 1;
            std::thread::yield_now();
            return Ok(());
        }
        let slice = until
            .saturating_duration_since(Instant::now())
            .min(WAIT_SLICE);
        let result = ipc(
            "wait",
            self.waitset.wait_and_process_once_with_timeout(
                |_| {
                    self.ports.done.try_wait(|_| {}).ok();
                    CallbackProgression::Continue
                },
                slice,
            ),
        )?;
        if termination_requested()
            || !supervisor_alive(self.ppid)
            || matches!(result, WaitSetRunResult::TerminationRequest)
        {
            return Err(PlantProcessError::Terminated);
        }
        Ok(())
    }

    /// Takes the supervisor's notices: unscheduled exits and stops become detections.
    fn take_notices(&mut self, sched: &mut StepSchedule) -> Result<(), IpcError> {
        while let Some(n) = ipc("receive notice", self.ports.notices.receive())? {
            let v = n.vehicle as usize;
            match NoticeKind::from_code(n.kind) {
                Some(NoticeKind::EndRun) => self.end_requested = true,
                Some(NoticeKind::RecorderReady) => self.recorder_ready = true,
                Some(NoticeKind::Exited) if v < sched.vehicles() => {
                    let code = (n.status >= 0).then_some(n.status);
                    let signal = (n.signal > 0).then_some(n.signal);
                    let cause = ExitCause::from_status(code, signal);
                    sched.detected(v, Detection::Exited { cause });
                }
                Some(NoticeKind::Stopped) if v < sched.vehicles() => {
                    sched.detected(v, Detection::Stopped { signal: n.signal });
                }
                // a continued agent is recovered when it answers again
                _ => {}
            }
        }
        Ok(())
    }

    /// Takes the controls that arrived for `step` (phase `Control`), and the joins and
    /// announcements. Controls of agents found silent before mean they are back; so does the
    /// join of a new agent after its vehicle's process was found gone
    /// ([`StepSchedule::rejoined`]). A control
    /// that breaks the protocol (another vehicle, a step not asked or answered before, values
    /// beyond the actuator limits) is not applied, and silences its agent as a detection.
    fn take_controls(
        &mut self,
        sched: &mut StepSchedule,
        step: u64,
        joined: &mut [bool],
        phase: Phase,
        late: bool,
    ) -> Result<(), PlantProcessError> {
        for (v, joined) in joined.iter_mut().enumerate() {
            while let Some(m) = ipc("receive control", self.ports.controls[v].receive())? {
                let m = *m;
                match Phase::from_code(m.phase) {
                    Some(Phase::Join) if m.protocol != PROTOCOL_VERSION && !self.refused[v] => {
                        self.refused[v] = true;
                        tracing::error!(
                            vehicle = v,
                            agent = m.protocol,
                            plant = PROTOCOL_VERSION,
                            "plant: refused the join of an agent speaking another protocol version (docs/AGENT-PROTOCOL.md)"
                        );
                        sched.detected(
                            v,
                            Detection::ProtocolMismatch {
                                agent: m.protocol,
                                plant: PROTOCOL_VERSION,
                            },
                        );
                    }
                    Some(Phase::Join) if m.protocol != PROTOCOL_VERSION => {}
                    Some(Phase::Join) => {
                        // during the steps, the join of a new agent whose predecessor's
                        // process was found gone (a remote vehicle's link that came back)
                        if phase != Phase::Join && sched.is_detected(v) == Some(true) {
                            tracing::info!(vehicle = v, step, "plant: a new agent joined");
                            sched.rejoined(v);
                        }
                        *joined = true;
                    }
                    Some(Phase::Announce) if phase == Phase::Announce => {
                        self.received[v] = Some(m.control);
                    }
                    Some(Phase::Control) if phase == Phase::Control => {
                        self.take_answer(sched, v, step, &m.control, late);
                    }
                    _ => {}
                }
            }
        }
        Ok(())
    }

    /// Agent `v`'s control `c` while the plant collects `step`. A control that breaks the
    /// protocol is refused: the vehicle is held for the step as with no control, and the agent
    /// is asked again at the next step (so a lockstep run stays a pure function of the
    /// scenario and the agents' programs). The first refusal of a spell is a `fault_detected`
    /// event, the next accepted control a `recovered` one.
    fn take_answer(
        &mut self,
        sched: &mut StepSchedule,
        v: usize,
        step: u64,
        c: &Control,
        late: bool,
    ) {
        let fault = if c.vehicle as usize != v {
            Some(Detection::WrongVehicle { got: c.vehicle })
        } else if c.step > step || self.answered[v].is_some_and(|a| c.step <= a) {
            Some(Detection::WrongStep { got: c.step })
        } else {
            sched.invalid_input(c)
        };
        if let Some(d) = fault {
            if self.refused_at[v] != Some(step) {
                self.refused_at[v] = Some(step);
                if self.refusals[v].add(step, d) {
                    tracing::warn!(
                        vehicle = v,
                        step,
                        "plant: refused a control: {d} (the vehicle's next refusals are counted, and summed up at the end)"
                    );
                }
                sched.refuse(v, d);
            }
            return;
        }
        if c.step == step {
            sched.accept(v);
            if sched.is_detected(v) == Some(false) {
                sched.recovered(v);
            }
            self.answered[v] = Some(step);
            self.received[v] = Some(*c);
        } else if late && self.received[v].is_none_or(|r| r.step < c.step) {
            // real time: a control that missed its deadline takes effect now
            self.answered[v] = Some(c.step);
            self.received[v] = Some(*c);
        }
    }

    /// Agent `v` has answered `step`, or had its control of it refused.
    fn has_answered(&self, v: usize, step: u64) -> bool {
        self.received[v].is_some_and(|c| c.step == step) || self.refused_at[v] == Some(step)
    }
}

/// Runs the plant of `scenario` in namespace `ns` until the last step (or a stop), in five
/// phases: the agents join, the recorder connects, the announcement round, the steps, the end.
pub fn run_plant_process(
    scenario: &Scenario,
    ns: &RunNamespace,
    pacing: Pacing,
) -> Result<u64, PlantProcessError> {
    install_child_signal_handling();
    // SAFETY: getppid has no preconditions.
    let ppid = unsafe { libc::getppid() };
    let n = scenario.platoon.followers + 1;
    let node = create_node(ns, "plant", SignalHandlingMode::Disabled)?;
    let ports = Ports::open(&node, ns, n)?;
    let waitset = platoon_ipc::waitset()?;
    let _guard = ipc("waitset attach", waitset.attach_notification(&ports.done))?;
    let model = match pacing {
        Pacing::Lockstep => ActuationModel::Plant,
        Pacing::Realtime => ActuationModel::Agent,
    };
    let sched = StepSchedule::new(scenario, model);
    let latency = LatencySamples::with_capacity(sched.steps() as usize);
    let mut run = PlantRun {
        sched,
        plant: PlantLoop {
            ports: &ports,
            waitset: &waitset,
            ppid,
            max_yields: yields_before_blocking(),
            received: vec![None; n],
            end_requested: false,
            recorder_ready: false,
            refused: vec![false; n],
            answered: vec![None; n],
            refused_at: vec![None; n],
            refusals: vec![RefusalTally::default(); n],
        },
        joined: vec![false; n],
        pacing,
        dt: scenario.time.dt,
        step_timeout: Duration::from_secs_f64(scenario.degraded.step_timeout),
        restart_timeout: Duration::from_secs_f64(scenario.degraded.restart_timeout),
        wire: Vec::with_capacity(16),
        events_sent: 0,
        latency,
    };
    run.await_joins()?;
    run.tell_roster()?;
    run.await_recorder()?;
    run.announce()?;
    let end = run.steps()?;
    run.finish(end)
}

/// The plant process's run: the schedule, the ports' loop and what the steps keep.
struct PlantRun<'a> {
    sched: StepSchedule,
    plant: PlantLoop<'a>,
    /// Which agents have joined (their ports exist): only those are sent samples.
    joined: Vec<bool>,
    pacing: Pacing,
    dt: f64,
    step_timeout: Duration,
    restart_timeout: Duration,
    /// The events of the step being sent.
    wire: Vec<EventWire>,
    events_sent: u64,
    /// The step latencies (sending the samples to having the controls) [us].
    latency: LatencySamples,
}

impl PlantRun<'_> {
    /// Every agent says it is connected (its ports exist) before the first sample: samples
    /// sent earlier would not reach it (no history). An agent refused (another protocol
    /// version), one whose process ended, and one that has not joined within
    /// `degraded.restart_timeout` are not waited for: they are detections, and their vehicles
    /// start silent (a late join is taken, as a restart's is).
    fn await_joins(&mut self) -> Result<(), PlantProcessError> {
        let started = Instant::now();
        let give_up = started + self.restart_timeout;
        let mut yields = 0;
        loop {
            self.plant
                .take_controls(&mut self.sched, 0, &mut self.joined, Phase::Join, false)?;
            self.plant.take_notices(&mut self.sched)?;
            let waiting = |v: usize| {
                !self.joined[v] && !self.plant.refused[v] && self.sched.is_detected(v).is_none()
            };
            let pending: Vec<usize> = (0..self.joined.len()).filter(|&v| waiting(v)).collect();
            if pending.is_empty() || self.plant.end_requested {
                break;
            }
            if Instant::now() > give_up {
                let waited_ms = started.elapsed().as_millis().min(u32::MAX as u128) as u32;
                for v in pending {
                    tracing::error!(vehicle = v, waited_ms, "plant: the agent did not join");
                    self.sched.detected(v, Detection::NeverJoined { waited_ms });
                }
                break;
            }
            self.plant
                .wait(&mut yields, (Instant::now() + JOIN_POLL).min(give_up))?;
        }
        let joined = self.joined.iter().filter(|j| **j).count();
        tracing::info!(joined, vehicles = self.joined.len(), pacing = ?self.pacing, "plant: agents connected");
        Ok(())
    }

    /// Tells the supervisor which agents joined, so that its recorder connects to their
    /// publishers and does not wait for the others'.
    fn tell_roster(&self) -> Result<(), PlantProcessError> {
        let ports = self.plant.ports;
        for (v, _) in self.joined.iter().enumerate().filter(|(_, j)| **j) {
            ports.tell(0, v, RequestKind::Joined, 0)?;
        }
        ports.tell(0, 0, RequestKind::RosterComplete, 0)?;
        Ok(())
    }

    /// The recorder is connected to every publisher that feeds it: a subscriber that first
    /// looks for a publisher after that publisher's process ended never sees what it sent.
    fn await_recorder(&mut self) -> Result<(), PlantProcessError> {
        let give_up = Instant::now() + RECORDER_TIMEOUT;
        let mut yields = 0;
        loop {
            self.plant.take_notices(&mut self.sched)?;
            if self.plant.recorder_ready || self.plant.end_requested {
                return Ok(());
            }
            if Instant::now() > give_up {
                return Err(PlantProcessError::RecorderTimeout(RECORDER_TIMEOUT));
            }
            self.plant
                .wait(&mut yields, (Instant::now() + JOIN_POLL).min(give_up))?;
        }
    }

    /// The announcement round: the sensor samples of step 0, answered by beacons only.
    fn announce(&mut self) -> Result<(), PlantProcessError> {
        let ports = self.plant.ports;
        let samples = self.sched.announce().to_vec();
        for (v, s) in samples.iter().enumerate() {
            ports.send_sensor(v, s)?;
        }
        ipc("notify tick", ports.tick.notify())?;
        let asked: Vec<bool> = (0..self.joined.len())
            .map(|v| self.joined[v] && self.sched.is_detected(v).is_none())
            .collect();
        let waited_since = Instant::now();
        collect(
            &mut self.plant,
            &mut self.sched,
            0,
            Phase::Announce,
            &asked,
            Some(waited_since + self.step_timeout),
            false,
            &mut self.joined,
        )?;
        for v in (0..asked.len()).filter(|&v| asked[v]) {
            if self.plant.received[v].is_none() && self.sched.is_detected(v).is_none() {
                let waited_ms = waited_since.elapsed().as_millis().min(u32::MAX as u128) as u32;
                tracing::warn!(vehicle = v, waited_ms, "plant: agent did not announce");
                self.sched.detected(v, Detection::Timeout { waited_ms });
            }
        }
        self.plant.received.iter_mut().for_each(|r| *r = None);
        Ok(())
    }

    /// Every step of the run, until the last, a divergence or a stop.
    fn steps(&mut self) -> Result<EndReason, PlantProcessError> {
        let steps = self.sched.steps();
        let t0 = Instant::now();
        for k in 0..steps {
            self.plant.take_notices(&mut self.sched)?;
            if self.plant.end_requested {
                return Ok(EndReason::Stopped);
            }
            if self.pacing == Pacing::Realtime {
                let start = t0 + Duration::from_secs_f64(k as f64 * self.dt);
                let now = Instant::now();
                if start > now {
                    std::thread::sleep(start - now);
                }
            }
            let start = self.sched.begin();
            if start.diverged {
                return Ok(EndReason::Diverged);
            }
            let actions = start.actions.to_vec();
            self.act(k, &actions)?;
            self.step(k, t0)?;
        }
        Ok(EndReason::Completed)
    }

    /// Asks the supervisor for the process actions due at step `k`. Lockstep: a restarted
    /// agent joins before its first sample, so the run does not depend on how long its start
    /// took.
    fn act(&mut self, k: u64, actions: &[ScheduledAction]) -> Result<(), PlantProcessError> {
        for a in actions {
            self.plant.ports.request(k, a.vehicle, a.action)?;
            if a.action == ProcessAction::Restart {
                self.joined[a.vehicle] = false;
            }
        }
        if self.pacing != Pacing::Lockstep {
            return Ok(());
        }
        for a in actions
            .iter()
            .filter(|a| a.action == ProcessAction::Restart)
        {
            let give_up = Instant::now() + self.restart_timeout;
            let mut yields = 0;
            while !self.joined[a.vehicle] && Instant::now() < give_up {
                self.plant.take_controls(
                    &mut self.sched,
                    k,
                    &mut self.joined,
                    Phase::Join,
                    false,
                )?;
                if !self.joined[a.vehicle] {
                    self.plant
                        .wait(&mut yields, (Instant::now() + JOIN_POLL).min(give_up))?;
                }
            }
            if !self.joined[a.vehicle] {
                let waited = self.restart_timeout.as_millis().min(u32::MAX as u128) as u32;
                tracing::error!(
                    vehicle = a.vehicle,
                    "plant: the restarted agent did not join"
                );
                self.sched.restart_failed(a.vehicle, waited);
            }
        }
        Ok(())
    }

    /// Step `k` once its actions are done: the samples out, the controls in (or their
    /// absence detected), the events and rows to the recorder.
    fn step(&mut self, k: u64, t0: Instant) -> Result<(), PlantProcessError> {
        let ports = self.plant.ports;
        let start = self.sched.current();
        for (v, sample) in start.sensors.iter().enumerate() {
            if start.deliver[v] && self.joined[v] {
                ports.send_sensor(v, sample)?;
            }
        }
        ipc("notify tick", ports.tick.notify())?;
        let ask = start.ask.to_vec();
        let waited_since = Instant::now();
        let deadline = match self.pacing {
            // the agents get at least half a period from the moment their samples went out,
            // so a plant overrun is not blamed on them
            Pacing::Realtime => (t0 + Duration::from_secs_f64((k + 1) as f64 * self.dt))
                .max(waited_since + Duration::from_secs_f64(self.dt) / 2),
            Pacing::Lockstep => waited_since + self.step_timeout,
        };
        collect(
            &mut self.plant,
            &mut self.sched,
            k,
            Phase::Control,
            &ask,
            Some(deadline),
            self.pacing == Pacing::Realtime,
            &mut self.joined,
        )?;
        self.latency.push(waited_since.elapsed());
        self.detect_missing(k, &ask, waited_since);
        self.publish_end_of_step(k)
    }

    /// An agent asked for step `k` that did not answer: a deadline miss (real time) or, in
    /// lockstep, a silent agent.
    fn detect_missing(&mut self, k: u64, ask: &[bool], waited_since: Instant) {
        for (v, asked) in ask.iter().enumerate() {
            let on_time = self.plant.has_answered(v, k);
            if !asked || on_time || self.sched.is_detected(v).is_some() {
                continue;
            }
            match self.pacing {
                Pacing::Realtime => {
                    self.sched
                        .push_event(EventDetail::DeadlineMiss {}, Some(v as u32));
                }
                Pacing::Lockstep => {
                    let waited_ms = waited_since.elapsed().as_millis().min(u32::MAX as u128);
                    tracing::warn!(vehicle = v, waited_ms, "plant: agent timed out");
                    self.sched.detected(
                        v,
                        Detection::Timeout {
                            waited_ms: waited_ms as u32,
                        },
                    );
                }
            }
        }
    }

    /// Applies the controls of step `k`, sends its events and rows, and forgets the controls
    /// (real time keeps a late control until a newer one arrives).
    fn publish_end_of_step(&mut self, k: u64) -> Result<(), PlantProcessError> {
        let ports = self.plant.ports;
        let end_of_step = self.sched.end(&self.plant.received);
        self.wire.clear();
        self.wire
            .extend(end_of_step.events.iter().filter_map(|e| e.to_wire()));
        for w in self.wire.iter_mut() {
            self.events_sent += 1;
            w.seq = self.events_sent;
            let s = ipc("loan event", ports.events.loan_uninit())?;
            ipc("send event", s.write_payload(*w).send())?;
        }
        ports.send_rows(end_of_step.rows)?;
        for r in self.plant.received.iter_mut() {
            if self.pacing == Pacing::Lockstep {
                *r = None;
            } else if let Some(c) = r {
                if c.step < k {
                    *r = None;
                }
            }
        }
        Ok(())
    }

    /// The end: the step latencies as an event, the `End` record, and the stop to every agent.
    fn finish(mut self, end: EndReason) -> Result<u64, PlantProcessError> {
        let ports = self.plant.ports;
        for (v, r) in self.plant.refusals.iter().enumerate() {
            if let Some(worst) = r.worst.filter(|_| r.count > 1) {
                tracing::warn!(
                    vehicle = v,
                    "plant: vehicle {v}: {} controls refused in all, the first at step {}; the worst: {worst}",
                    r.count,
                    r.first_step
                );
            }
        }
        if let Some(p) = self.latency.percentiles() {
            let detail = EventDetail::StepLatency {
                steps: p.samples,
                p50_us: p.p50_us,
                p99_us: p.p99_us,
                max_us: p.max_us,
            };
            // Stamped at the last step that ran, so that no event of the run lies after it.
            let last = self.sched.step().saturating_sub(1);
            let e = Event::new(last, last as f64 * self.sched.dt(), None, detail);
            if let Some(w) = e.to_wire() {
                let s = ipc("loan event", ports.events.loan_uninit())?;
                let w = EventWire {
                    seq: self.events_sent + 1,
                    ..w
                };
                ipc("send event", s.write_payload(w).send())?;
            }
        }
        ports.send_rows(&[self.sched.end_marker(end)])?;
        // before the stop, so that the supervisor takes the agents' exits as the end
        ports.tell(self.sched.step(), 0, RequestKind::Stopping, 0)?;
        let stop = SensorSample {
            step: self.sched.step(),
            phase: Phase::Stop.code(),
            ..SensorSample::default()
        };
        for v in 0..self.joined.len() {
            ports.send_sensor(
                v,
                &SensorSample {
                    vehicle: v as u32,
                    ..stop
                },
            )?;
        }
        ipc("notify tick", ports.tick.notify())?;
        tracing::info!(steps = self.sched.step(), ?end, "plant: done");
        Ok(self.sched.step())
    }
}

/// Collects the answers (`phase`) of every agent in `ask` for `step` into `plant.received`,
/// until all arrived or `deadline` passes; notices that silence an agent end the wait for it.
/// With `late` (real time), a control of an earlier step that arrives is kept too.
#[allow(clippy::too_many_arguments)]
fn collect(
    plant: &mut PlantLoop<'_>,
    sched: &mut StepSchedule,
    step: u64,
    phase: Phase,
    ask: &[bool],
    deadline: Option<Instant>,
    late: bool,
    joined: &mut [bool],
) -> Result<(), PlantProcessError> {
    let mut yields = 0;
    loop {
        plant.take_controls(sched, step, joined, phase, late)?;
        plant.take_notices(sched)?;
        let missing = (0..ask.len())
            .any(|v| ask[v] && sched.is_detected(v).is_none() && !plant.has_answered(v, step));
        if !missing {
            return Ok(());
        }
        let until = deadline.unwrap_or_else(|| Instant::now() + WAIT_SLICE);
        if Instant::now() >= until {
            return Ok(());
        }
        plant.wait(&mut yields, until)?;
    }
}
