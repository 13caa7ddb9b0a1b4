//! The Zenoh bridge of a remote vehicle (`[remote]`, `--remote`): on the platoon's host it
//! stands in for vehicle i's agent, a child of the supervisor like any agent, and relays that
//! vehicle's streams between the run's iceoryx2 services and Zenoh key expressions named after
//! the run (`platoon_ipc::remote`):
//!
//! - down (a thread of its own, with a node of its own): at every `tick`, the neighbours'
//!   beacons (`v2v/{i-1}`, `v2v/{i+1}`) first, then the vehicle's sensor samples, so the remote
//!   agent has every beacon of step k-1 when it computes step k, as on iceoryx2;
//! - up (the main thread): the remote agent's beacon, record and control, published on
//!   iceoryx2 in the order they came (beacon, record, control), then `done`; its join only once
//!   the plant listens and the agent's subscribers are connected.
//!
//! The remote agent's liveliness token is the link: when its session ends (the process killed,
//! the connection dropped, keep-alives missing for [`platoon_ipc::remote::LEASE`]) the bridge
//! exits with [`crate::runtime::LINK_LOST_STATUS`], and the supervisor and the plant handle the vehicle as one
//! whose agent was killed (a `fault_detected` event, held and braked, the run goes on); the
//! supervisor then starts a new bridge on the same endpoint, so that a new remote agent's join
//! is a restart.
//!
//! The link's round trip: the down thread notes when each step's sample goes out
//! ([`SentAt`]), the main thread, when the agent's control of that step arrived; at its end the
//! bridge writes their p50/p99/max on its stdout ([`LINK_LINE`]), which the supervisor records as
//! a `link_latency` event of the vehicle. Nothing per step is allocated or locked for it.

use crate::runtime::LINK_LINE;
use iceoryx2::prelude::*;
use platoon_ipc::remote::{self, RemoteError, RemoteKeys, RunInfo};
use platoon_ipc::{
    create_node, install_child_signal_handling, ipc, open_stream, open_wake, publisher, subscriber,
    termination_requested, yields_before_blocking, Ipc, IpcError, RunEnvironment, RunNamespace,
};
use platoon_model::latency::LatencySamples;
use platoon_model::topics::{self, wake};
use platoon_model::EventDetail;
use platoon_model::{AgentRecord, Beacon, ControlMsg, Phase, SensorSample};
use std::sync::atomic::{fence, AtomicU64, Ordering};
use std::sync::{mpsc, Arc};
use std::time::{Duration, Instant};
use zenoh::pubsub::Publisher;
use zenoh::qos::CongestionControl;
use zenoh::sample::SampleKind;
use zenoh::{Session, Wait};

/// Why a bridge stopped before the plant said stop.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    #[error(transparent)]
    Ipc(#[from] IpcError),
    #[error(transparent)]
    Remote(#[from] RemoteError),
    /// The remote agent's session ended before the plant's stop.
    #[error("vehicle {vehicle}: the remote agent's Zenoh link is lost (its session ended or the connection dropped)")]
    LinkLost { vehicle: usize },
    #[error("vehicle {vehicle}: the plant did not connect within {waited:?}")]
    PlantTimeout { vehicle: usize, waited: Duration },
    #[error("terminated by a signal or by the end of the supervisor")]
    Terminated,
}

const WAIT_SLICE: Duration = Duration::from_millis(200);
const JOIN_TIMEOUT: Duration = Duration::from_secs(30);

/// What the main thread hears, in the order it happened.
enum Up {
    Beacon(Beacon),
    Record(Box<AgentRecord>),
    /// The control and when it arrived.
    Control(ControlMsg, Instant),
    Bad(RemoteError),
    /// The remote agent's session appeared.
    Arrived,
    Lost,
    /// The down thread passed the plant's Stop on.
    Stopped,
    DownFailed(BridgeError),
}

fn zerr<'a>(what: &'static str, endpoint: &'a str) -> impl Fn(zenoh::Error) -> RemoteError + 'a {
    move |e| RemoteError::Zenoh {
        what,
        endpoint: endpoint.to_string(),
        message: e.to_string(),
    }
}

fn publisher_on(
    session: &Session,
    key: String,
    endpoint: &str,
) -> Result<Publisher<'static>, RemoteError> {
    session
        .declare_publisher(key)
        .congestion_control(CongestionControl::Block)
        .express(true)
        .wait()
        .map_err(zerr("publish", endpoint))
}

/// The bridge's iceoryx2 ports towards the plant and the recorder: what the remote agent
/// sends goes out on them.
struct UpPorts {
    v2v: IoxPublisher<Beacon>,
    record: IoxPublisher<AgentRecord>,
    control: IoxPublisher<ControlMsg>,
    control_service: ControlService,
    done: iceoryx2::port::notifier::Notifier<Ipc>,
}

type IoxPublisher<T> = iceoryx2::port::publisher::Publisher<Ipc, T, ()>;
type ControlService =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, ControlMsg, ()>;

impl UpPorts {
    fn open(node: &Node<Ipc>, ns: &RunNamespace, vehicle: usize) -> Result<UpPorts, IpcError> {
        let v2v = open_stream::<Beacon>(node, ns, &topics::V2V, vehicle)?;
        let record = open_stream::<AgentRecord>(node, ns, &topics::RECORD, vehicle)?;
        let control_service = open_stream::<ControlMsg>(node, ns, &topics::CONTROL, vehicle)?;
        let done = open_wake(node, ns, wake::DONE)?;
        Ok(UpPorts {
            v2v: publisher(&v2v, "own beacons")?,
            record: publisher(&record, "own record")?,
            control: publisher(&control_service, "own control")?,
            control_service,
            done: ipc("notifier done", done.notifier_builder().create())?,
        })
    }

    fn send<T: std::fmt::Debug + iceoryx2::prelude::ZeroCopySend>(
        p: &IoxPublisher<T>,
        value: T,
        what: &str,
    ) -> Result<(), IpcError> {
        let sample = ipc(what, p.loan_uninit())?;
        ipc(what, sample.write_payload(value).send()).map(|_| ())
    }
}

/// The subscribers of what the remote agent sends, and the watch on its liveliness, all
/// into `tx` in the order they came.
fn declare_uplink(
    session: &Session,
    keys: &RemoteKeys,
    vehicle: usize,
    endpoint: &str,
    tx: &mpsc::Sender<Up>,
) -> Result<Vec<zenoh::pubsub::Subscriber<()>>, RemoteError> {
    let mut keep = Vec::new();
    for key in [
        keys.v2v(vehicle),
        keys.record(vehicle),
        keys.control(vehicle),
    ] {
        let tx = tx.clone();
        let k = key.clone();
        let sub = session
            .declare_subscriber(key)
            .callback(move |sample| {
                let arrived = Instant::now();
                let bytes = sample.payload().to_bytes();
                let up = if k.contains("/v2v/") {
                    remote::decode(&k, &bytes).map(Up::Beacon)
                } else if k.contains("/record/") {
                    remote::decode(&k, &bytes).map(|r| Up::Record(Box::new(r)))
                } else {
                    remote::decode(&k, &bytes).map(|c| Up::Control(c, arrived))
                };
                let _ = tx.send(up.unwrap_or_else(Up::Bad));
            })
            .wait()
            .map_err(zerr("subscribe", endpoint))?;
        keep.push(sub);
    }
    let watch_tx = tx.clone();
    let watch = session
        .liveliness()
        .declare_subscriber(keys.agent_alive(vehicle))
        .callback(move |sample| {
            let _ = watch_tx.send(match sample.kind() {
                SampleKind::Put => Up::Arrived,
                SampleKind::Delete => Up::Lost,
            });
        })
        .wait()
        .map_err(zerr("watch the agent", endpoint))?;
    keep.push(watch);
    Ok(keep)
}

/// The bridge's liveliness token and the queryable that tells a remote agent its run.
fn offer_run(
    session: &Session,
    keys: &RemoteKeys,
    env: &RunEnvironment,
    vehicle: usize,
    endpoint: &str,
) -> Result<
    (
        zenoh::liveliness::LivelinessToken,
        zenoh::query::Queryable<()>,
    ),
    RemoteError,
> {
    let token = session
        .liveliness()
        .declare_token(keys.bridge_alive(vehicle))
        .wait()
        .map_err(zerr("declare the bridge alive", endpoint))?;
    let info = RunInfo {
        run: keys.run().to_string(),
        vehicle,
        realtime: env.realtime,
        scenario_toml: std::fs::read_to_string(&env.scenario_path)
            .unwrap_or_else(|_| env.scenario.to_toml()),
    }
    .encode();
    let info_key = keys.run_info(vehicle);
    let queryable = session
        .declare_queryable(info_key.clone())
        .callback(move |query| {
            let _ = query.reply(info_key.clone(), info.clone()).wait();
        })
        .wait()
        .map_err(zerr("offer the run", endpoint))?;
    Ok((token, queryable))
}

/// Runs the bridge of `vehicle` in the run of `env`, listening on `endpoint`, until the plant's
/// stop (Ok) or the link's loss.
pub fn run_bridge(env: &RunEnvironment, vehicle: usize, endpoint: &str) -> Result<(), BridgeError> {
    install_child_signal_handling();
    // SAFETY: getppid has no preconditions.
    let ppid = unsafe { libc::getppid() };
    let ns = &env.ns;
    let followers = env.scenario.platoon.followers;
    let keys = RemoteKeys::for_prefix(&ns.prefix);
    let node = create_node(
        ns,
        &format!("zenoh-bridge-{vehicle}"),
        SignalHandlingMode::Disabled,
    )?;
    let up = UpPorts::open(&node, ns, vehicle)?;
    let session = remote::listen(endpoint)?;
    tracing::info!(
        vehicle,
        endpoint,
        run = keys.run(),
        "zenoh-bridge: listening"
    );
    let (tx, rx) = mpsc::channel::<Up>();
    let uplink = declare_uplink(&session, &keys, vehicle, endpoint, &tx)?;
    let offer = offer_run(&session, &keys, env, vehicle, endpoint)?;
    let sensor_pub = Arc::new(publisher_on(&session, keys.sensor(vehicle), endpoint)?);
    let mut neighbour_pubs = Vec::new();
    let neighbours = [
        vehicle.checked_sub(1),
        (vehicle < followers).then_some(vehicle + 1),
    ];
    for j in neighbours.into_iter().flatten() {
        neighbour_pubs.push((j, publisher_on(&session, keys.v2v(j), endpoint)?));
    }
    let sent_at = Arc::new(SentAt::new());
    let down = {
        let env = env.clone();
        let sensor_pub = Arc::clone(&sensor_pub);
        let tx = tx.clone();
        let sent_at = Arc::clone(&sent_at);
        std::thread::spawn(move || {
            let pubs = (&*sensor_pub, &neighbour_pubs[..]);
            if let Err(e) = run_down(&env, vehicle, ppid, pubs, &sent_at, &tx) {
                let _ = tx.send(Up::DownFailed(e));
            }
        })
    };
    drop(tx);
    let mut trips = RoundTrips::with_capacity(env.scenario.time.steps() as usize + 1);
    let link = Link {
        sent_at: &sent_at,
        trips: &mut trips,
    };
    let result = relay_up(&rx, &up, vehicle, ppid, &sensor_pub, link);
    if let Some(detail) = trips.summary() {
        // the supervisor records it as an event of the vehicle (runtime::spawn)
        if let Ok(json) = serde_json::to_string(&detail) {
            println!("{LINK_LINE}{json}");
        }
    }
    drop(uplink);
    drop(offer);
    let _ = session.close().wait();
    drop(down);
    result
}

/// When the last [`SENT_SLOTS`] steps' samples went out on the link: written by the down
/// thread, read by the main thread, lock-free (a sequence lock per slot).
struct SentAt {
    base: Instant,
    /// Per slot: the step + 1 whose time it holds (0: being written), and that time [ns since
    /// `base`].
    slots: Vec<(AtomicU64, AtomicU64)>,
}

/// Steps a control may come back late and still be timed.
const SENT_SLOTS: usize = 1024;

impl SentAt {
    fn new() -> SentAt {
        SentAt {
            base: Instant::now(),
            slots: (0..SENT_SLOTS)
                .map(|_| (AtomicU64::new(0), AtomicU64::new(0)))
                .collect(),
        }
    }

    fn slot(&self, step: u64) -> &(AtomicU64, AtomicU64) {
        &self.slots[(step % SENT_SLOTS as u64) as usize]
    }

    /// Step `step`'s sample goes out now.
    fn mark(&self, step: u64, at: Instant) {
        let (tag, ns) = self.slot(step);
        tag.store(0, Ordering::Relaxed);
        fence(Ordering::Release);
        let t = at.saturating_duration_since(self.base).as_nanos() as u64;
        ns.store(t, Ordering::Relaxed);
        tag.store(step + 1, Ordering::Release);
    }

    /// When step `step`'s sample went out, unless its slot was taken by a later step.
    fn when(&self, step: u64) -> Option<Instant> {
        let (tag, ns) = self.slot(step);
        if tag.load(Ordering::Acquire) != step + 1 {
            return None;
        }
        let t = ns.load(Ordering::Relaxed);
        fence(Ordering::Acquire);
        (tag.load(Ordering::Relaxed) == step + 1).then(|| self.base + Duration::from_nanos(t))
    }
}

/// The link's round trips of one bridge's life [us], in room reserved before the steps.
struct RoundTrips(LatencySamples);

impl RoundTrips {
    fn with_capacity(steps: usize) -> RoundTrips {
        RoundTrips(LatencySamples::with_capacity(steps))
    }

    fn push(&mut self, d: Duration) {
        self.0.push(d);
    }

    /// p50, p99 and max, as the vehicle's `link_latency` event (none without a sample).
    fn summary(&mut self) -> Option<EventDetail> {
        self.0.percentiles().map(|p| EventDetail::LinkLatency {
            samples: p.samples,
            p50_us: p.p50_us,
            p99_us: p.p99_us,
            max_us: p.max_us,
        })
    }
}

/// What the main thread needs to time the link.
struct Link<'a> {
    sent_at: &'a SentAt,
    trips: &'a mut RoundTrips,
}

/// The main thread: what the remote agent sends, to iceoryx2 in the order it came, until the
/// plant's stop or the link's loss.
fn relay_up(
    rx: &mpsc::Receiver<Up>,
    up: &UpPorts,
    vehicle: usize,
    ppid: libc::pid_t,
    sensor_pub: &Publisher<'static>,
    link: Link<'_>,
) -> Result<(), BridgeError> {
    // a remote agent is connected (a bridge started again after a lost link may have none)
    let mut present = false;
    loop {
        let next = match rx.recv_timeout(WAIT_SLICE) {
            Ok(next) => next,
            Err(mpsc::RecvTimeoutError::Timeout) => {
                // SAFETY: getppid has no preconditions.
                if termination_requested() || unsafe { libc::getppid() } != ppid {
                    return Err(BridgeError::Terminated);
                }
                continue;
            }
            Err(mpsc::RecvTimeoutError::Disconnected) => return Err(BridgeError::Terminated),
        };
        match next {
            Up::Arrived => {
                present = true;
                tracing::info!(vehicle, "zenoh-bridge: the remote agent connected")
            }
            Up::Lost => return Err(BridgeError::LinkLost { vehicle }),
            Up::Stopped if !present => return Ok(()),
            Up::Stopped => {
                // let the agent take the Stop and end its session first
                let give_up = Instant::now() + Duration::from_secs(2);
                while let Some(left) = give_up.checked_duration_since(Instant::now()) {
                    if let Ok(Up::Lost) | Err(mpsc::RecvTimeoutError::Disconnected) =
                        rx.recv_timeout(left)
                    {
                        break;
                    }
                }
                return Ok(());
            }
            Up::DownFailed(e) => return Err(e),
            Up::Bad(e) => return Err(e.into()),
            Up::Beacon(b) => UpPorts::send(&up.v2v, b, "send beacon")?,
            Up::Record(r) => UpPorts::send(&up.record, *r, "send record")?,
            Up::Control(c, arrived) => {
                if c.phase == Phase::Control.code() {
                    if let Some(sent) = link.sent_at.when(c.control.step) {
                        link.trips.push(arrived.saturating_duration_since(sent));
                    }
                }
                if c.phase == Phase::Join.code() {
                    wait_for_join(vehicle, ppid, &up.control_service, sensor_pub)?;
                    tracing::info!(vehicle, "zenoh-bridge: the remote agent joined");
                }
                UpPorts::send(&up.control, c, "send control")?;
                ipc("notify done", up.done.notify())?;
            }
        }
    }
}

/// Before the join goes on: the plant listens on `control/{i}` and the remote agent's
/// subscribers are connected (a sample sent before would be lost).
fn wait_for_join(
    vehicle: usize,
    ppid: libc::pid_t,
    control: &ControlService,
    sensor: &Publisher<'static>,
) -> Result<(), BridgeError> {
    let give_up = Instant::now() + JOIN_TIMEOUT;
    loop {
        let plant = control.dynamic_config().number_of_subscribers() > 0;
        let agent = sensor.matching_status().wait().is_ok_and(|m| m.matching());
        if plant && agent {
            return Ok(());
        }
        if Instant::now() > give_up {
            return Err(BridgeError::PlantTimeout {
                vehicle,
                waited: JOIN_TIMEOUT,
            });
        }
        // SAFETY: getppid has no preconditions.
        if termination_requested() || unsafe { libc::getppid() } != ppid {
            return Err(BridgeError::Terminated);
        }
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// The down thread: at every tick, the neighbours' beacons, then the vehicle's samples, to
/// Zenoh; ends after passing the Stop on.
fn run_down(
    env: &RunEnvironment,
    vehicle: usize,
    ppid: libc::pid_t,
    (sensor_pub, neighbour_pubs): (&Publisher<'static>, &[(usize, Publisher<'static>)]),
    sent_at: &SentAt,
    tx: &mpsc::Sender<Up>,
) -> Result<(), BridgeError> {
    let ns = &env.ns;
    let node = create_node(
        ns,
        &format!("zenoh-bridge-{vehicle}-down"),
        SignalHandlingMode::Disabled,
    )?;
    let sensor = open_stream::<SensorSample>(&node, ns, &topics::SENSOR, vehicle)?;
    let sensor = subscriber(&sensor, ns, &topics::SENSOR, "own sensor")?;
    let mut neighbours = Vec::new();
    for (j, p) in neighbour_pubs {
        let f = open_stream::<Beacon>(&node, ns, &topics::V2V, *j)?;
        neighbours.push((subscriber(&f, ns, &topics::V2V, "neighbour beacons")?, p));
    }
    let tick = ipc(
        "listener tick",
        open_wake(&node, ns, wake::TICK)?
            .listener_builder()
            .create(),
    )?;
    let waitset = platoon_ipc::waitset()?;
    let _guard = ipc("waitset attach", waitset.attach_notification(&tick))?;
    let max_yields = yields_before_blocking();
    let put = |p: &Publisher<'static>, bytes: Vec<u8>| {
        p.put(bytes).wait().map_err(|e| RemoteError::Zenoh {
            what: "send",
            endpoint: p.key_expr().to_string(),
            message: e.to_string(),
        })
    };
    let mut yields = 0;
    let mut samples = Vec::with_capacity(platoon_ipc::SENSOR_RING);
    loop {
        // the samples first, then the beacons: every beacon of the steps before a sample is in
        // the rings by the time the sample is (the plant sends it after every control)
        samples.clear();
        while let Some(s) = ipc("receive sensor", sensor.receive())? {
            samples.push(*s);
        }
        for (sub, p) in &neighbours {
            while let Some(b) = ipc("receive beacon", sub.receive())? {
                put(p, remote::encode(&*b))?;
            }
        }
        let any = !samples.is_empty();
        for s in &samples {
            if s.phase() == Some(Phase::Control) {
                sent_at.mark(s.step, Instant::now());
            }
            put(sensor_pub, remote::encode(s))?;
            if s.phase() == Some(Phase::Stop) {
                let _ = tx.send(Up::Stopped);
                return Ok(());
            }
        }
        if any {
            yields = 0;
            continue;
        }
        if yields < max_yields {
            yields += 1;
            std::thread::yield_now();
            continue;
        }
        let r = waitset.wait_and_process_once_with_timeout(
            |_| {
                tick.try_wait(|_| {}).ok();
                CallbackProgression::Continue
            },
            WAIT_SLICE,
        );
        // SAFETY: getppid has no preconditions.
        if termination_requested() || unsafe { libc::getppid() } != ppid {
            return Err(BridgeError::Terminated);
        }
        if let Ok(iceoryx2::waitset::WaitSetRunResult::TerminationRequest) = r {
            return Err(BridgeError::Terminated);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_is_timed_from_its_sample_out_to_its_control_back_and_a_reused_slot_is_not() {
        let sent = SentAt::new();
        let t0 = Instant::now();
        sent.mark(7, t0);
        assert_eq!(sent.when(7), Some(t0));
        assert_eq!(sent.when(8), None, "never sent");
        // the slot of step 7 taken by a step SENT_SLOTS later: step 7 is not timed any more
        sent.mark(7 + SENT_SLOTS as u64, t0 + Duration::from_millis(1));
        assert_eq!(sent.when(7), None);

        let mut trips = RoundTrips::with_capacity(200);
        assert!(trips.summary().is_none());
        for us in (1..=100).rev() {
            trips.push(Duration::from_micros(us));
        }
        let Some(EventDetail::LinkLatency {
            samples,
            p50_us,
            p99_us,
            max_us,
        }) = trips.summary()
        else {
            panic!("a link_latency event");
        };
        // 1..=100 us: the nearest ranks of 0.5 and 0.99 over 100 samples
        assert_eq!((samples, p50_us, p99_us, max_us), (100, 51.0, 99.0, 100.0));
        // no more than the room reserved
        let mut full = RoundTrips::with_capacity(2);
        for _ in 0..5 {
            full.push(Duration::from_micros(3));
        }
        assert!(matches!(
            full.summary(),
            Some(EventDetail::LinkLatency { samples: 2, .. })
        ));
    }
}
