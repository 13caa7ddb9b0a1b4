//! A vehicle's agent on another host: the agent loop of [`crate::client`] driven over a Zenoh
//! link to the run's bridge (`platoon agent --vehicle I --zenoh-connect tcp/HOST:PORT`). The
//! agent asks the bridge for the run (its name, pacing and resolved scenario), so it computes
//! exactly what the built-in agent on the platoon's host would: a lockstep run stays a pure
//! function of the scenario and seed, and the link's latency only slows it.

use crate::agent::VehicleAgent;
use crate::neighbours::Side;
use crate::process::AgentProcessError;
use crate::process::{run_loop_on, Agent, AgentLink};
use platoon_ipc::remote::{self, RemoteError, RemoteKeys, RunInfo};
use platoon_ipc::termination_requested;
use platoon_model::{
    AgentRecord, Beacon, ControlMsg, Phase, Scenario, ScenarioError, SensorSample,
};
use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::CongestionControl;
use zenoh::{Session, Wait};

/// Why a remote agent stopped before the plant said stop.
#[derive(Debug, thiserror::Error)]
pub enum RemoteAgentError {
    #[error(transparent)]
    Link(#[from] RemoteError),
    /// The run's scenario does not resolve here (another version of platoon?).
    #[error("the run's scenario: {0}")]
    Scenario(#[from] ScenarioError),
    #[error(transparent)]
    Agent(#[from] AgentProcessError),
}

/// How long the agent tries to reach the bridge and its run.
pub const CONNECT_TIMEOUT: Duration = Duration::from_secs(30);
const WAIT_SLICE: Duration = Duration::from_millis(200);

/// What the agent receives, in the order it was sent.
enum Down {
    Sensor(SensorSample),
    Beacon(Side, Beacon),
    Bad(RemoteError),
    Lost,
}

/// The agent's side of the link.
pub struct ZenohLink {
    session: Session,
    keys: RemoteKeys,
    vehicle: usize,
    rx: mpsc::Receiver<Down>,
    beacons: VecDeque<(Side, Beacon)>,
    v2v: Publisher<'static>,
    record: Publisher<'static>,
    control: Publisher<'static>,
    _subscribers: Vec<Subscriber<()>>,
    _link_watch: zenoh::matching::MatchingListener<()>,
    _token: zenoh::liveliness::LivelinessToken,
}

fn zerr<'a>(what: &'static str, keys: &'a RemoteKeys) -> impl Fn(zenoh::Error) -> RemoteError + 'a {
    move |e| RemoteError::Zenoh {
        what,
        endpoint: keys.run().to_string(),
        message: e.to_string(),
    }
}

/// The bridge's description of the run of `vehicle`, asked at `endpoint` until it answers or
/// [`CONNECT_TIMEOUT`] has passed.
pub fn fetch_run(
    session: &Session,
    endpoint: &str,
    vehicle: usize,
) -> Result<RunInfo, RemoteError> {
    let start = Instant::now();
    loop {
        let replies = session
            .get(remote::run_info_query(vehicle))
            .timeout(Duration::from_secs(1))
            .wait()
            .map_err(|e| RemoteError::Zenoh {
                what: "ask for the run",
                endpoint: endpoint.to_string(),
                message: e.to_string(),
            })?;
        while let Ok(reply) = replies.recv() {
            if let Ok(sample) = reply.result() {
                let text = String::from_utf8_lossy(&sample.payload().to_bytes()).into_owned();
                return RunInfo::decode(endpoint, &text);
            }
        }
        if start.elapsed() > CONNECT_TIMEOUT || termination_requested() {
            return Err(RemoteError::NoRun {
                vehicle,
                endpoint: endpoint.to_string(),
                waited_s: CONNECT_TIMEOUT.as_secs(),
            });
        }
        // nobody answered yet (the run is starting): ask again shortly
        std::thread::sleep(Duration::from_millis(100));
    }
}

impl ZenohLink {
    /// The ports of vehicle `vehicle` of the run `keys` names, over `session`.
    pub fn open(
        session: Session,
        keys: RemoteKeys,
        vehicle: usize,
        followers: usize,
    ) -> Result<ZenohLink, RemoteError> {
        let (tx, rx) = mpsc::channel();
        let mut subscribers = Vec::new();
        let mut downs: Vec<(String, Option<Side>)> = vec![(keys.sensor(vehicle), None)];
        if vehicle > 0 {
            downs.push((keys.v2v(vehicle - 1), Some(Side::Predecessor)));
        }
        if vehicle < followers {
            downs.push((keys.v2v(vehicle + 1), Some(Side::Rear)));
        }
        for (key, side) in downs {
            let tx = tx.clone();
            let k = key.clone();
            let sub = session
                .declare_subscriber(key)
                .callback(move |sample| {
                    let bytes = sample.payload().to_bytes();
                    let down = match side {
                        None => remote::decode(&k, &bytes).map(Down::Sensor),
                        Some(side) => remote::decode(&k, &bytes).map(|b| Down::Beacon(side, b)),
                    };
                    let _ = tx.send(down.unwrap_or_else(Down::Bad));
                })
                .wait()
                .map_err(zerr("subscribe", &keys))?;
            subscribers.push(sub);
        }
        let publisher = |key: String| {
            session
                .declare_publisher(key)
                .congestion_control(CongestionControl::Block)
                .express(true)
                .wait()
                .map_err(zerr("publish", &keys))
        };
        let v2v = publisher(keys.v2v(vehicle))?;
        let record = publisher(keys.record(vehicle))?;
        let control = publisher(keys.control(vehicle))?;
        // the link: the bridge's control subscriber, once seen, going away (its process
        // ended, or the connection dropped and the session gave it up)
        let seen = AtomicBool::new(false);
        let lost = tx;
        let link_watch = control
            .matching_listener()
            .callback(move |status| {
                if status.matching() {
                    seen.store(true, Ordering::Relaxed);
                } else if seen.load(Ordering::Relaxed) {
                    let _ = lost.send(Down::Lost);
                }
            })
            .wait()
            .map_err(zerr("watch the bridge", &keys))?;
        let token = session
            .liveliness()
            .declare_token(keys.agent_alive(vehicle))
            .wait()
            .map_err(zerr("declare the agent alive", &keys))?;
        Ok(ZenohLink {
            session,
            keys,
            vehicle,
            rx,
            beacons: VecDeque::new(),
            v2v,
            record,
            control,
            _subscribers: subscribers,
            _link_watch: link_watch,
            _token: token,
        })
    }

    fn put(&self, publisher: &Publisher<'static>, bytes: Vec<u8>) -> Result<(), RemoteError> {
        publisher
            .put(bytes)
            .wait()
            .map_err(zerr("send", &self.keys))
    }
}

impl AgentLink for ZenohLink {
    fn wait_for_plant(&mut self) -> Result<(), AgentProcessError> {
        // the bridge's control subscriber stands for the plant's: it passes the join on once
        // the plant listens
        let give_up = Instant::now() + CONNECT_TIMEOUT;
        loop {
            let matching = self
                .control
                .matching_status()
                .wait()
                .map_err(zerr("look for the bridge", &self.keys))?;
            if matching.matching() {
                return Ok(());
            }
            if Instant::now() > give_up {
                return Err(AgentProcessError::PlantTimeout(CONNECT_TIMEOUT));
            }
            if termination_requested() {
                return Err(AgentProcessError::Terminated);
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    fn publish(&mut self, r: &AgentRecord, protocol: u16) -> Result<(), AgentProcessError> {
        if r.phase != Phase::Join.code() {
            self.put(&self.v2v, remote::encode(&r.beacon))?;
            self.put(&self.record, remote::encode(r))?;
        }
        let msg = ControlMsg {
            phase: r.phase,
            protocol,
            control: r.control,
            ..ControlMsg::default()
        };
        self.put(&self.control, remote::encode(&msg))?;
        Ok(())
    }

    fn newest_sample(&mut self, last: Option<u64>) -> Result<SensorSample, AgentProcessError> {
        loop {
            let first = match self.rx.recv_timeout(WAIT_SLICE) {
                Ok(d) => Some(d),
                Err(mpsc::RecvTimeoutError::Timeout) => None,
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    return Err(RemoteError::LinkLost { peer: "bridge" }.into())
                }
            };
            if termination_requested() {
                return Err(AgentProcessError::Terminated);
            }
            let mut newest = None;
            let mut next = first;
            while let Some(d) = next {
                match d {
                    Down::Sensor(s) => newest = Some(s),
                    Down::Beacon(side, b) => self.beacons.push_back((side, b)),
                    Down::Bad(e) => return Err(e.into()),
                    Down::Lost => return Err(RemoteError::LinkLost { peer: "bridge" }.into()),
                }
                next = self.rx.try_recv().ok();
            }
            if let Some(s) = newest {
                let stale = s.phase() == Some(Phase::Control) && last.is_some_and(|l| s.step <= l);
                if !stale {
                    return Ok(s);
                }
            }
        }
    }

    fn drain_beacons(
        &mut self,
        take: &mut dyn FnMut(Side, &Beacon),
    ) -> Result<(), AgentProcessError> {
        while let Some((side, b)) = self.beacons.pop_front() {
            take(side, &b);
        }
        Ok(())
    }
}

impl Drop for ZenohLink {
    fn drop(&mut self) {
        tracing::debug!(vehicle = self.vehicle, "remote agent: closing the link");
        let _ = self.session.close().wait();
    }
}

/// Joins the run whose bridge for `vehicle` listens at `endpoint` and drives the built-in agent
/// of `vehicle` (`floor`: the benchmark floor, no math) until the plant says stop; the number
/// of control steps.
pub fn run_remote_agent(
    endpoint: &str,
    vehicle: usize,
    floor: bool,
) -> Result<u64, RemoteAgentError> {
    platoon_ipc::install_child_signal_handling();
    let session = remote::connect(endpoint, CONNECT_TIMEOUT)?;
    let info = fetch_run(&session, endpoint, vehicle)?;
    let scenario = Scenario::resolve_text(
        &format!("the run {} at {endpoint}", info.run),
        &info.scenario_toml,
    )?;
    tracing::info!(vehicle, run = %info.run, "remote agent: joined the run over Zenoh");
    let keys = RemoteKeys::named(&info.run);
    let mut link = ZenohLink::open(session, keys, vehicle, scenario.platoon.followers)?;
    let mut agent = VehicleAgent::new(&scenario, vehicle as u32);
    let agent: &mut dyn Agent = &mut agent;
    Ok(run_loop_on(
        &mut link,
        agent,
        &scenario,
        vehicle,
        info.realtime,
        floor,
    )?)
}
