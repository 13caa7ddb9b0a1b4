//! A vehicle agent as an OS process: waits for its newest sensor sample, takes the beacons its
//! neighbours sent over V2V, runs its controller, and publishes, in this order, its beacon
//! (V2V, to the neighbours), its record (control, beacon and internals, to the recorder) and
//! its control (to the plant). The plant moves on once it has every control, so by then every
//! beacon and record of the step is delivered: the next step sees the same neighbour data in
//! every run, and the recorder misses nothing.
//!
//! The agent reads only streams that never make their publisher wait ([`Delivery::Latest`]
//! rings), so a stopped or dead agent blocks nobody.
//!
//! [`Delivery::Latest`]: platoon_model::topics::Delivery::Latest

use crate::agent::VehicleAgent;
use crate::follower::FollowerAgent;
use crate::neighbours::Side;
use crate::output::AgentOutput;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use platoon_ipc::{
    create_node, install_child_signal_handling, ipc, open_stream, open_wake, publisher, subscriber,
    termination_requested, yields_before_blocking, Ipc, IpcError, RunNamespace,
};
use platoon_model::topics::{self, wake};
use platoon_model::{
    AgentRecord, Beacon, Control, ControlMsg, ObserverTelemetry, Phase, Scenario, SensorSample,
    PROTOCOL_VERSION,
};
use std::time::{Duration, Instant};

/// Why an agent process stopped early.
#[derive(Debug, thiserror::Error)]
pub enum AgentProcessError {
    #[error(transparent)]
    Ipc(#[from] IpcError),
    #[error("vehicle {vehicle} does not exist in a platoon of {followers} followers")]
    NoSuchVehicle { vehicle: usize, followers: usize },
    #[error("the plant did not connect within {0:?}")]
    PlantTimeout(Duration),
    #[error("terminated by a signal or by the end of the supervisor")]
    Terminated,
    /// The Zenoh link of an agent on another host failed.
    #[cfg(feature = "zenoh")]
    #[error(transparent)]
    Remote(#[from] platoon_ipc::remote::RemoteError),
}

const WAIT_SLICE: Duration = Duration::from_millis(200);
const JOIN_TIMEOUT: Duration = Duration::from_secs(30);

/// Test hook: `PLATOON_TEST_HOOK=<panic|hang>:<vehicle>:<step>` makes that agent panic, or
/// stop answering while it stays alive, at that step, so the tests can check how a crash of an
/// agent's own and a hung agent are detected and named; `protocol:<vehicle>:<version>` makes it
/// join speaking another protocol version; `<exit|wrong-step|wrong-vehicle|nan|huge>:<vehicle>:<step>`
/// make it break the protocol at that step as a user's broken agent would: exit with status 0,
/// send its control for step + 5 or naming another vehicle, or with u = NaN or omega = 1e9.
/// (`late-recorder:<ms>` is the supervisor's: its recorder starts late.)
pub const ENV_TEST_HOOK: &str = "PLATOON_TEST_HOOK";

/// What the test hook does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum TestHook {
    Panic,
    Hang,
    /// `protocol:<vehicle>:<version>`: the agent joins speaking that protocol version.
    Protocol,
    /// Exits with status 0 before the plant's stop.
    Exit,
    WrongStep,
    WrongVehicle,
    NotFinite,
    /// `nan-from:<vehicle>:<step>`: u = NaN at that step and every one after it.
    NotFiniteFrom,
    Huge,
}

struct Ports {
    sensor: Subscriber<Ipc, SensorSample, ()>,
    neighbours: Vec<(Side, Subscriber<Ipc, Beacon, ()>)>,
    v2v: Publisher<Ipc, Beacon, ()>,
    record: Publisher<Ipc, AgentRecord, ()>,
    control: Publisher<Ipc, ControlMsg, ()>,
    tick: Listener<Ipc>,
    done: Notifier<Ipc>,
    control_service:
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, ControlMsg, ()>,
}

impl Ports {
    fn open(
        node: &Node<Ipc>,
        ns: &RunNamespace,
        vehicle: usize,
        followers: usize,
    ) -> Result<Ports, IpcError> {
        let sensor = open_stream::<SensorSample>(node, ns, &topics::SENSOR, vehicle)?;
        let v2v = open_stream::<Beacon>(node, ns, &topics::V2V, vehicle)?;
        let record = open_stream::<AgentRecord>(node, ns, &topics::RECORD, vehicle)?;
        let control = open_stream::<ControlMsg>(node, ns, &topics::CONTROL, vehicle)?;
        let mut neighbours = Vec::new();
        if vehicle > 0 {
            let f = open_stream::<Beacon>(node, ns, &topics::V2V, vehicle - 1)?;
            let s = subscriber(&f, ns, &topics::V2V, "predecessor beacons")?;
            neighbours.push((Side::Predecessor, s));
        }
        if vehicle < followers {
            let f = open_stream::<Beacon>(node, ns, &topics::V2V, vehicle + 1)?;
            let s = subscriber(&f, ns, &topics::V2V, "rear beacons")?;
            neighbours.push((Side::Rear, s));
        }
        let tick = open_wake(node, ns, wake::TICK)?;
        let done = open_wake(node, ns, wake::DONE)?;
        Ok(Ports {
            sensor: subscriber(&sensor, ns, &topics::SENSOR, "own sensor")?,
            neighbours,
            v2v: publisher(&v2v, "own beacons")?,
            record: publisher(&record, "own record")?,
            control: publisher(&control, "own control")?,
            tick: ipc("listener tick", tick.listener_builder().create())?,
            done: ipc("notifier done", done.notifier_builder().create())?,
            control_service: control,
        })
    }

    fn publish(&self, step: &AgentRecord, protocol: u16) -> Result<(), IpcError> {
        if step.phase != Phase::Join.code() {
            let b = ipc("loan beacon", self.v2v.loan_uninit())?;
            ipc("send beacon", b.write_payload(step.beacon).send())?;
            let r = ipc("loan record", self.record.loan_uninit())?;
            ipc("send record", r.write_payload(*step).send())?;
        }
        let c = ipc("loan control", self.control.loan_uninit())?;
        let msg = ControlMsg {
            phase: step.phase,
            protocol,
            control: step.control,
            ..ControlMsg::default()
        };
        ipc("send control", c.write_payload(msg).send())?;
        ipc("notify done", self.done.notify())?;
        Ok(())
    }
}

/// What the agent loop needs of its transport: the run's iceoryx2 services on the platoon's
/// host ([`IceoryxLink`]), or a Zenoh link from another host (`remote`).
pub trait AgentLink {
    /// Returns once the plant listens (a message sent before would be lost).
    fn wait_for_plant(&mut self) -> Result<(), AgentProcessError>;
    /// Publishes `r`: its beacon, then the record, then the control message (phase `r.phase`,
    /// speaking `protocol`), and wakes the plant. A join is the control message only.
    fn publish(&mut self, r: &AgentRecord, protocol: u16) -> Result<(), AgentProcessError>;
    /// The newest sensor sample that is not older than the last step computed (`last`).
    fn newest_sample(&mut self, last: Option<u64>) -> Result<SensorSample, AgentProcessError>;
    /// Hands every neighbour beacon that arrived to `take`, in the order sent.
    fn drain_beacons(
        &mut self,
        take: &mut dyn FnMut(Side, &Beacon),
    ) -> Result<(), AgentProcessError>;
}

/// The agent's link on the platoon's host: the iceoryx2 ports of docs/AGENT-PROTOCOL.md.
struct IceoryxLink<'a> {
    ports: &'a Ports,
    waitset: &'a WaitSet<Ipc>,
    ppid: libc::pid_t,
    max_yields: usize,
}

impl AgentLink for IceoryxLink<'_> {
    fn wait_for_plant(&mut self) -> Result<(), AgentProcessError> {
        join_plant(self.ports, self.ppid)
    }
    fn publish(&mut self, r: &AgentRecord, protocol: u16) -> Result<(), AgentProcessError> {
        Ok(self.ports.publish(r, protocol)?)
    }
    fn newest_sample(&mut self, last: Option<u64>) -> Result<SensorSample, AgentProcessError> {
        newest_sensor_sample(self.ports, self.waitset, self.ppid, self.max_yields, last)
    }
    fn drain_beacons(
        &mut self,
        take: &mut dyn FnMut(Side, &Beacon),
    ) -> Result<(), AgentProcessError> {
        for (side, sub) in &self.ports.neighbours {
            while let Some(b) = ipc("receive beacon", sub.receive())? {
                take(*side, &b);
            }
        }
        Ok(())
    }
}

/// A vehicle's brain, as the transport loop ([`run_loop`]; `client::run`) drives it. Per step the loop hands it
/// every neighbour beacon that arrived ([`Agent::receive`]), then asks for the step
/// ([`Agent::step`]) and publishes the beacon, the record and the control it returns.
pub trait Agent {
    /// The beacon sent before step 0 (`step` 0, `announce` 1; it stands for step -1), from the
    /// step-0 sample.
    fn announce(&mut self, sensor: &SensorSample) -> Beacon;
    /// A beacon of a neighbour arrived (in the order sent; repeats and beacons of the current
    /// step or later are the agent's to ignore, `docs/AGENT-PROTOCOL.md` section 7).
    fn receive(&mut self, side: Side, beacon: &Beacon);
    /// Step `sensor.step`: the control, the beacon and (followers) the telemetry. Every
    /// `vehicle` field must be the agent's own vehicle, and the leader has no telemetry.
    fn step(&mut self, sensor: &SensorSample) -> AgentOutput;
}

impl Agent for VehicleAgent {
    fn announce(&mut self, sensor: &SensorSample) -> Beacon {
        VehicleAgent::announce(self, sensor)
    }
    fn receive(&mut self, side: Side, beacon: &Beacon) {
        VehicleAgent::receive(self, side, beacon)
    }
    fn step(&mut self, sensor: &SensorSample) -> AgentOutput {
        VehicleAgent::step(self, sensor)
    }
}

impl Agent for FollowerAgent {
    fn announce(&mut self, sensor: &SensorSample) -> Beacon {
        FollowerAgent::announce(self, sensor)
    }
    fn receive(&mut self, side: Side, beacon: &Beacon) {
        FollowerAgent::receive(self, side, beacon)
    }
    fn step(&mut self, sensor: &SensorSample) -> AgentOutput {
        FollowerAgent::step(self, sensor)
    }
}

/// Runs vehicle `vehicle` of `scenario` in namespace `ns` until the plant says stop. In
/// `realtime`, a `delay` fault makes the agent really late (it sleeps before it publishes);
/// in lockstep the plant applies the control late. With `floor`, the agent answers every step
/// at once with a zero control and no math (the benchmark floor of the messaging itself).
pub fn run_agent_process(
    scenario: &Scenario,
    ns: &RunNamespace,
    vehicle: usize,
    realtime: bool,
    floor: bool,
) -> Result<u64, AgentProcessError> {
    check_vehicle(scenario, vehicle)?;
    let mut agent = VehicleAgent::new(scenario, vehicle as u32);
    run_loop(&mut agent, scenario, ns, vehicle, realtime, floor)
}

/// `vehicle` is one of the platoon of `scenario`.
pub(crate) fn check_vehicle(scenario: &Scenario, vehicle: usize) -> Result<(), AgentProcessError> {
    let followers = scenario.platoon.followers;
    if vehicle > followers {
        return Err(AgentProcessError::NoSuchVehicle { vehicle, followers });
    }
    Ok(())
}

/// The transport loop of an agent process (join, announcement, control steps, stop) around
/// `agent`; [`run_agent_process`] and the client library's `run`.
pub(crate) fn run_loop<A: Agent + ?Sized>(
    agent: &mut A,
    scenario: &Scenario,
    ns: &RunNamespace,
    vehicle: usize,
    realtime: bool,
    floor: bool,
) -> Result<u64, AgentProcessError> {
    check_vehicle(scenario, vehicle)?;
    let followers = scenario.platoon.followers;
    install_child_signal_handling();
    // SAFETY: getppid has no preconditions.
    let ppid = unsafe { libc::getppid() };
    let node = create_node(
        ns,
        &format!("vehicle-agent-{vehicle}"),
        SignalHandlingMode::Disabled,
    )?;
    let ports = Ports::open(&node, ns, vehicle, followers)?;
    let waitset = platoon_ipc::waitset()?;
    let _guard = ipc("waitset attach", waitset.attach_notification(&ports.tick))?;
    let mut link = IceoryxLink {
        ports: &ports,
        waitset: &waitset,
        ppid,
        max_yields: yields_before_blocking(),
    };
    run_loop_on(&mut link, agent, scenario, vehicle, realtime, floor)
}

/// The agent loop (join, announcement, control steps, stop) of `agent` over `link`: the
/// same for an agent on the platoon's host and one on another host.
pub fn run_loop_on<L: AgentLink + ?Sized, A: Agent + ?Sized>(
    link: &mut L,
    agent: &mut A,
    scenario: &Scenario,
    vehicle: usize,
    realtime: bool,
    floor: bool,
) -> Result<u64, AgentProcessError> {
    check_vehicle(scenario, vehicle)?;
    let hook = test_hook(vehicle);
    let protocol = match hook {
        Some((TestHook::Protocol, version)) => version.min(u64::from(u16::MAX)) as u16,
        _ => PROTOCOL_VERSION,
    };
    let faults = scenario.fault_schedule();

    link.wait_for_plant()?;
    let mut seq = 0;
    let mut record = |phase: Phase, step: u64| {
        seq += 1;
        AgentRecord {
            seq,
            step,
            vehicle: vehicle as u32,
            phase: phase.code(),
            ..AgentRecord::default()
        }
    };
    // the join is a control message only: it is not counted as a record
    link.publish(
        &AgentRecord {
            vehicle: vehicle as u32,
            phase: Phase::Join.code(),
            ..AgentRecord::default()
        },
        protocol,
    )?;
    tracing::info!(vehicle, "vehicle-agent: joined");

    let mut steps = 0;
    let mut last: Option<u64> = None;
    loop {
        let s = link.newest_sample(last)?;
        match s.phase() {
            Some(Phase::Stop) => break,
            Some(Phase::Announce) => {
                let mut r = record(Phase::Announce, 0);
                r.beacon = agent.announce(&s);
                r.control = Control {
                    vehicle: vehicle as u32,
                    ..Control::default()
                };
                link.publish(&r, protocol)?;
                continue;
            }
            Some(Phase::Control) => {}
            _ => continue,
        }
        let k = s.step;
        last = Some(k);
        link.drain_beacons(&mut |side, b| agent.receive(side, b))?;
        if run_test_hook(hook, vehicle, k)? {
            break;
        }
        let mut r = record(Phase::Control, k);
        compute_step(agent, &s, floor, &mut r);
        break_protocol(hook, k, &mut r);
        if realtime {
            let delay = faults.actuation_delay_steps(vehicle, k);
            if delay > 0 {
                std::thread::sleep(Duration::from_secs_f64(f64::from(delay) * scenario.time.dt));
            }
        }
        link.publish(&r, protocol)?;
        steps += 1;
    }
    tracing::info!(vehicle, steps, published = seq, "vehicle-agent: done");
    Ok(steps)
}

/// Joins once the plant listens (a message sent before its subscriber exists is lost): a
/// control message of phase `Join`, not counted as a record.
fn join_plant(ports: &Ports, ppid: libc::pid_t) -> Result<(), AgentProcessError> {
    let give_up = Instant::now() + JOIN_TIMEOUT;
    while ports
        .control_service
        .dynamic_config()
        .number_of_subscribers()
        == 0
    {
        if Instant::now() > give_up {
            return Err(AgentProcessError::PlantTimeout(JOIN_TIMEOUT));
        }
        // SAFETY: getppid has no preconditions.
        if termination_requested() || unsafe { libc::getppid() } != ppid {
            return Err(AgentProcessError::Terminated);
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    Ok(())
}

/// The test hook at step `k`: a panic, a hang until terminated, or (`true`) an exit.
fn run_test_hook(
    hook: Option<(TestHook, u64)>,
    vehicle: usize,
    k: u64,
) -> Result<bool, AgentProcessError> {
    match hook {
        Some((TestHook::Exit, at)) if at == k => Ok(true),
        Some((TestHook::Panic, at)) if at == k => {
            panic!("vehicle-agent {vehicle}: test hook {ENV_TEST_HOOK} at step {k}")
        }
        Some((TestHook::Hang, at)) if at == k => {
            tracing::warn!(vehicle, step = k, "vehicle-agent: test hook: hanging");
            while !termination_requested() {
                std::thread::sleep(Duration::from_millis(20));
            }
            Err(AgentProcessError::Terminated)
        }
        _ => Ok(false),
    }
}

/// The test hook's broken control at step `k` (`r` as it is published).
fn break_protocol(hook: Option<(TestHook, u64)>, k: u64, r: &mut AgentRecord) {
    let Some((hook, _)) =
        hook.filter(|(h, at)| *at == k || (*h == TestHook::NotFiniteFrom && k >= *at))
    else {
        return;
    };
    match hook {
        TestHook::WrongStep => r.control.step = k + 5,
        TestHook::WrongVehicle => r.control.vehicle += 100,
        TestHook::NotFinite | TestHook::NotFiniteFrom => r.control.u = f64::NAN,
        TestHook::Huge => r.control.omega = 1e9,
        _ => {}
    }
}

/// Fills the record `r` of step `s`: the agent's control, beacon and telemetry, or with
/// `floor` the same messages without the math.
fn compute_step<A: Agent + ?Sized>(
    agent: &mut A,
    s: &SensorSample,
    floor: bool,
    r: &mut AgentRecord,
) {
    if floor {
        r.control.step = s.step;
        r.control.vehicle = r.vehicle;
        r.beacon.step = s.step;
        r.beacon.vehicle = r.vehicle;
        return;
    }
    let o = agent.step(s);
    r.control = o.control;
    r.beacon = o.beacon;
    if let Some(t) = o.telemetry {
        r.telemetry = t;
        r.has_telemetry = 1;
    } else {
        r.telemetry = ObserverTelemetry::default();
    }
}

fn test_hook(vehicle: usize) -> Option<(TestHook, u64)> {
    let v = std::env::var(ENV_TEST_HOOK).ok()?;
    let mut parts = v.split(':');
    let hook = match parts.next()? {
        "panic" => TestHook::Panic,
        "hang" => TestHook::Hang,
        "protocol" => TestHook::Protocol,
        "exit" => TestHook::Exit,
        "wrong-step" => TestHook::WrongStep,
        "wrong-vehicle" => TestHook::WrongVehicle,
        "nan" => TestHook::NotFinite,
        "nan-from" => TestHook::NotFiniteFrom,
        "huge" => TestHook::Huge,
        _ => return None,
    };
    let who: usize = parts.next()?.parse().ok()?;
    let step: u64 = parts.next()?.parse().ok()?;
    (who == vehicle).then_some((hook, step))
}

/// The newest sensor sample that is not older than the last step computed (`last`): a
/// resumed agent skips what it missed.
fn newest_sensor_sample(
    ports: &Ports,
    waitset: &WaitSet<Ipc>,
    ppid: libc::pid_t,
    max_yields: usize,
    last: Option<u64>,
) -> Result<SensorSample, AgentProcessError> {
    let mut yields = 0;
    loop {
        let mut newest = None;
        while let Some(s) = ipc("receive sensor", ports.sensor.receive())? {
            newest = Some(*s);
        }
        if let Some(s) = newest {
            let stale = s.phase() == Some(Phase::Control) && last.is_some_and(|l| s.step <= l);
            if !stale {
                return Ok(s);
            }
        }
        if yields < max_yields {
            yields += 1;
            std::thread::yield_now();
            continue;
        }
        let result = ipc(
            "wait",
            waitset.wait_and_process_once_with_timeout(
                |_| {
                    ports.tick.try_wait(|_| {}).ok();
                    CallbackProgression::Continue
                },
                WAIT_SLICE,
            ),
        );
        // SAFETY: getppid has no preconditions.
        let orphaned = unsafe { libc::getppid() } != ppid;
        if orphaned || termination_requested() {
            return Err(AgentProcessError::Terminated);
        }
        match result {
            Ok(WaitSetRunResult::TerminationRequest) => return Err(AgentProcessError::Terminated),
            Ok(_) => {}
            // a wait interrupted by SIGSTOP/SIGCONT: wait again
            Err(e) => tracing::debug!("vehicle-agent: wait interrupted: {e:?}"),
        }
    }
}
