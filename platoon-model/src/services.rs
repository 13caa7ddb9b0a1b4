//! The iceoryx2 set-up every process of a run shares: one configuration (a run-unique prefix,
//! capacities from the platoon size) and the services with their quality of service. The
//! supervisor creates every service before it starts the plant and the agents, so its settings
//! are the ones in force; the others open them.
//!
//! Services of a run with n followers (vehicles 0..=n):
//! - `platoon/sensor/<i>` ([`SensorSample`]): plant -> agent i, collector
//! - `platoon/agent/<i>` ([`AgentStep`]): agent i -> plant, agents i-1 and i+1, collector
//! - `platoon/truth` (slice of [`TruthRow`]): plant -> collector
//! - `platoon/events` ([`PlantEvent`]): plant -> collector
//! - event `platoon/tick`: the plant published sensor samples (agents, collector wake)
//! - event `platoon/done`: an agent published its step (plant, collector wake)
//!
//! Every publish-subscribe service is lossless: safe overflow off and publishers retry until
//! delivered, so a slow reader slows the writer instead of losing samples.
//!
//! ```
//! use platoon_model::services::{collector_buffer, RunNamespace};
//! // 64 followers: 65 agents and the collector listen on `platoon/tick`
//! let ns = RunNamespace::fresh(64);
//! assert!(ns.prefix.starts_with(&format!("plt{}x", std::process::id())));
//! let config = ns.config().unwrap();
//! assert!(config.defaults.event.max_listeners >= 65 + 1);
//! // the collector's buffer shrinks with the platoon, within [512, 4096]
//! assert_eq!(collector_buffer(7), 4096);
//! assert_eq!(collector_buffer(65), 1008);
//! ```

use crate::messages::{AgentStep, PlantEvent, SensorSample, TruthRow};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::event::PortFactory as EventFactory;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;
use std::fmt;

pub type Ipc = ipc::Service;

/// Samples a process-facing subscriber (plant, agent) buffers: it consumes one per step.
pub const PORT_BUFFER: usize = 8;
/// Samples the collector buffers per publisher before a lagging recorder slows the platoon:
/// 4096 for small platoons, less for large ones (every publisher's shared-memory segment is
/// sized for it), at least 512.
pub fn collector_buffer(vehicles: usize) -> usize {
    (65_536 / vehicles.max(1)).clamp(512, 4096)
}

/// Why the iceoryx2 set-up failed, with the service or port it concerns.
#[derive(Debug)]
pub struct IpcError {
    pub what: String,
    pub cause: String,
}

impl fmt::Display for IpcError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "iceoryx2: {}: {}", self.what, self.cause)
    }
}

impl std::error::Error for IpcError {}

/// Attaches what was attempted to an iceoryx2 error.
pub fn ipc<T, E: fmt::Debug>(what: &str, r: Result<T, E>) -> Result<T, IpcError> {
    r.map_err(|e| IpcError {
        what: what.to_string(),
        cause: format!("{e:?}"),
    })
}

fn ipc_err(what: impl Into<String>) -> impl FnOnce(&dyn fmt::Debug) -> IpcError {
    let what = what.into();
    move |cause| IpcError {
        what,
        cause: format!("{cause:?}"),
    }
}

/// Identity of a run's shared resources: every file iceoryx2 creates starts with `prefix`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunNamespace {
    pub prefix: String,
    pub followers: usize,
}

impl RunNamespace {
    /// A fresh namespace for a run started by process `pid`.
    pub fn fresh(followers: usize) -> Self {
        use std::time::{SystemTime, UNIX_EPOCH};
        let nanos = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map(|d| d.subsec_nanos() ^ (d.as_secs() as u32))
            .unwrap_or(0);
        RunNamespace {
            prefix: format!("plt{}x{:08x}_", std::process::id(), nanos),
            followers,
        }
    }

    /// The configuration every process of the run uses.
    pub fn config(&self) -> Result<Config, IpcError> {
        let mut c = Config::default();
        c.global.prefix = FileName::new(self.prefix.as_bytes())
            .map_err(|e| ipc_err(format!("prefix `{}`", self.prefix))(&e))?;
        let n = self.followers + 1;
        c.defaults.publish_subscribe.max_nodes = n + 8;
        c.defaults.publish_subscribe.max_publishers = 2;
        c.defaults.publish_subscribe.max_subscribers = 6;
        c.defaults.event.max_nodes = n + 8;
        c.defaults.event.max_listeners = n + 4;
        c.defaults.event.max_notifiers = n + 4;
        Ok(c)
    }

    /// Environment passed to the children so that they rebuild the same namespace.
    pub const ENV_PREFIX: &'static str = "PLATOON_IOX_PREFIX";

    /// Removes every file of this run that is left (after every process exited), and the
    /// node directories (named by node id, not by prefix) that this empties.
    pub fn remove_leftovers(&self) -> usize {
        remove_prefixed(&self.prefix)
    }

    /// Removes what runs of supervisors that are no longer alive left behind (a supervisor
    /// killed by SIGKILL cannot clean up after itself).
    pub fn sweep_stale_runs() -> usize {
        let mut removed = 0;
        let mut prefixes = std::collections::BTreeSet::new();
        for d in [
            "/dev/shm".to_string(),
            Config::default().global.root_path().to_string(),
        ] {
            collect_run_prefixes(std::path::Path::new(&d), &mut prefixes);
        }
        for (pid, prefix) in prefixes {
            // SAFETY: kill with signal 0 only checks whether the process exists.
            let alive = unsafe { libc::kill(pid as libc::pid_t, 0) } == 0;
            if !alive {
                removed += remove_prefixed(&prefix);
            }
        }
        removed
    }
}

/// `(pid, prefix)` of every run namespace (`plt<pid>x<nonce>_`) with files under `dir`.
fn collect_run_prefixes(
    dir: &std::path::Path,
    out: &mut std::collections::BTreeSet<(u32, String)>,
) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if let Some(rest) = name.strip_prefix("plt") {
            if let (Some(x), Some(u)) = (rest.find('x'), rest.find('_')) {
                if let Ok(pid) = rest[..x].parse::<u32>() {
                    if x < u {
                        out.insert((pid, format!("plt{}_", &rest[..u])));
                    }
                }
            }
        } else if e.path().is_dir() {
            collect_run_prefixes(&e.path(), out);
        }
    }
}

fn remove_prefixed(prefix: &str) -> usize {
    let root = Config::default().global.root_path().to_string();
    let mut removed = 0;
    for d in ["/dev/shm".to_string(), root] {
        removed += remove_prefixed_in(std::path::Path::new(&d), prefix, 0);
    }
    removed
}

fn remove_prefixed_in(dir: &std::path::Path, prefix: &str, depth: usize) -> usize {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    let mut removed = 0;
    for e in entries.flatten() {
        let path = e.path();
        let name = e.file_name();
        if name.to_string_lossy().starts_with(prefix) {
            let ok = if path.is_dir() {
                std::fs::remove_dir_all(&path).is_ok()
            } else {
                std::fs::remove_file(&path).is_ok()
            };
            removed += usize::from(ok);
        } else if path.is_dir() {
            let inner = remove_prefixed_in(&path, prefix, depth + 1);
            removed += inner;
            // a node directory (named by node id) that held only this run's files
            if inner > 0 && depth > 0 {
                let _ = std::fs::remove_dir(&path);
            }
        }
    }
    removed
}

/// Names of a run's services.
pub fn sensor_service(i: usize) -> String {
    format!("platoon/sensor/{i}")
}
pub fn agent_service(i: usize) -> String {
    format!("platoon/agent/{i}")
}
pub const TRUTH_SERVICE: &str = "platoon/truth";
pub const EVENTS_SERVICE: &str = "platoon/events";
pub const TICK_EVENT: &str = "platoon/tick";
pub const DONE_EVENT: &str = "platoon/done";

fn service_name(name: &str) -> Result<ServiceName, IpcError> {
    ServiceName::new(name).map_err(|e| ipc_err(format!("service name `{name}`"))(&e))
}

/// A node of the run (`name` shows in iceoryx2's node list).
pub fn create_node(
    ns: &RunNamespace,
    name: &str,
    signals: SignalHandlingMode,
) -> Result<Node<Ipc>, IpcError> {
    let config = ns.config()?;
    let node_name = NodeName::new(name).map_err(|e| ipc_err(format!("node name `{name}`"))(&e))?;
    NodeBuilder::new()
        .config(&config)
        .name(&node_name)
        .signal_handling_mode(signals)
        .create::<Ipc>()
        .map_err(|e| ipc_err(format!("node `{name}`"))(&e))
}

/// The services of one run, opened (or, by the supervisor, created) with one set of settings.
pub struct Services {
    pub sensors: Vec<PubSubFactory<Ipc, SensorSample, ()>>,
    pub agents: Vec<PubSubFactory<Ipc, AgentStep, ()>>,
    pub truth: PubSubFactory<Ipc, [TruthRow], ()>,
    pub events: PubSubFactory<Ipc, PlantEvent, ()>,
    pub tick: EventFactory<Ipc>,
    pub done: EventFactory<Ipc>,
}

impl Services {
    /// Opens (or creates) every service of the run (the supervisor and the plant).
    pub fn open(node: &Node<Ipc>, followers: usize) -> Result<Services, IpcError> {
        let n = followers + 1;
        let mut sensors = Vec::with_capacity(n);
        let mut agents = Vec::with_capacity(n);
        for i in 0..n {
            sensors.push(open_sensor(node, followers, i)?);
            agents.push(open_agent(node, followers, i)?);
        }
        let truth = node
            .service_builder(&service_name(TRUTH_SERVICE)?)
            .publish_subscribe::<[TruthRow]>()
            .max_publishers(1)
            .max_subscribers(2)
            .max_nodes(n + 8)
            .history_size(0)
            .subscriber_max_buffer_size(collector_buffer(n))
            .enable_safe_overflow(false)
            .open_or_create()
            .map_err(|e| ipc_err(TRUTH_SERVICE)(&e))?;
        let events = open_pubsub::<PlantEvent>(node, EVENTS_SERVICE, 1, 2, n)?;
        Ok(Services {
            sensors,
            agents,
            truth,
            events,
            tick: open_tick(node, followers)?,
            done: open_done(node, followers)?,
        })
    }
}

/// `platoon/sensor/<i>`: plant -> agent i, collector.
pub fn open_sensor(
    node: &Node<Ipc>,
    followers: usize,
    i: usize,
) -> Result<PubSubFactory<Ipc, SensorSample, ()>, IpcError> {
    open_pubsub::<SensorSample>(node, &sensor_service(i), 1, 3, followers + 1)
}

/// `platoon/agent/<i>`: agent i -> plant, agents i-1 and i+1, collector.
pub fn open_agent(
    node: &Node<Ipc>,
    followers: usize,
    i: usize,
) -> Result<PubSubFactory<Ipc, AgentStep, ()>, IpcError> {
    open_pubsub::<AgentStep>(node, &agent_service(i), 1, 5, followers + 1)
}

/// Event `platoon/tick`.
pub fn open_tick(node: &Node<Ipc>, followers: usize) -> Result<EventFactory<Ipc>, IpcError> {
    open_event(node, TICK_EVENT, followers + 1)
}

/// Event `platoon/done`.
pub fn open_done(node: &Node<Ipc>, followers: usize) -> Result<EventFactory<Ipc>, IpcError> {
    open_event(node, DONE_EVENT, followers + 1)
}

fn open_pubsub<T: std::fmt::Debug + ZeroCopySend + 'static>(
    node: &Node<Ipc>,
    name: &str,
    publishers: usize,
    subscribers: usize,
    vehicles: usize,
) -> Result<PubSubFactory<Ipc, T, ()>, IpcError> {
    node.service_builder(&service_name(name)?)
        .publish_subscribe::<T>()
        .max_publishers(publishers)
        .max_subscribers(subscribers)
        .max_nodes(vehicles + 8)
        .history_size(0)
        .subscriber_max_buffer_size(collector_buffer(vehicles))
        .enable_safe_overflow(false)
        .open_or_create()
        .map_err(|e| ipc_err(name)(&e))
}

fn open_event(
    node: &Node<Ipc>,
    name: &str,
    vehicles: usize,
) -> Result<EventFactory<Ipc>, IpcError> {
    node.service_builder(&service_name(name)?)
        .event()
        .max_listeners(vehicles + 4)
        .max_notifiers(vehicles + 4)
        .max_nodes(vehicles + 8)
        .open_or_create()
        .map_err(|e| ipc_err(name)(&e))
}

/// A WaitSet that leaves signals to the process (see [`install_child_signal_handling`]).
pub fn waitset() -> Result<WaitSet<Ipc>, IpcError> {
    ipc(
        "waitset",
        WaitSetBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<Ipc>(),
    )
}

/// A lossless publisher (retries until every subscriber has room).
pub fn publisher<T: std::fmt::Debug + ZeroCopySend + 'static>(
    f: &PubSubFactory<Ipc, T, ()>,
    what: &str,
) -> Result<Publisher<Ipc, T, ()>, IpcError> {
    f.publisher_builder()
        .backpressure_strategy(BackpressureStrategy::RetryUntilDelivered)
        .create()
        .map_err(|e| ipc_err(format!("publisher {what}"))(&e))
}

/// A subscriber with `buffer` samples of room.
pub fn subscriber<T: std::fmt::Debug + ZeroCopySend + 'static>(
    f: &PubSubFactory<Ipc, T, ()>,
    buffer: usize,
    what: &str,
) -> Result<Subscriber<Ipc, T, ()>, IpcError> {
    f.subscriber_builder()
        .buffer_size(buffer)
        .create()
        .map_err(|e| ipc_err(format!("subscriber {what}"))(&e))
}

/// The lossless truth publisher for `rows` rows per step.
pub fn truth_publisher(
    f: &PubSubFactory<Ipc, [TruthRow], ()>,
    rows: usize,
) -> Result<Publisher<Ipc, [TruthRow], ()>, IpcError> {
    f.publisher_builder()
        .initial_max_slice_len(rows)
        .backpressure_strategy(BackpressureStrategy::RetryUntilDelivered)
        .create()
        .map_err(|e| ipc_err("publisher truth")(&e))
}

/// The collector's truth subscriber.
pub fn truth_subscriber(
    f: &PubSubFactory<Ipc, [TruthRow], ()>,
    vehicles: usize,
) -> Result<Subscriber<Ipc, [TruthRow], ()>, IpcError> {
    f.subscriber_builder()
        .buffer_size(collector_buffer(vehicles))
        .create()
        .map_err(|e| ipc_err("subscriber truth")(&e))
}

static TERMINATE: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

extern "C" fn on_terminate(_: libc::c_int) {
    TERMINATE.store(true, std::sync::atomic::Ordering::SeqCst);
}

/// Signal handling of the plant and agent processes: SIGINT is ignored (a Ctrl-C in a terminal
/// reaches the whole process group; the supervisor alone decides how the run ends) and SIGTERM
/// (sent by the supervisor, or by the kernel when the supervisor dies) asks for a clean exit,
/// seen by [`termination_requested`] at the next wake-up.
pub fn install_child_signal_handling() {
    // SAFETY: the handler only stores into an atomic; SIG_IGN needs no handler.
    unsafe {
        libc::signal(libc::SIGINT, libc::SIG_IGN);
        let mut action: libc::sigaction = std::mem::zeroed();
        action.sa_sigaction = on_terminate as *const () as usize;
        libc::sigemptyset(&mut action.sa_mask);
        libc::sigaction(libc::SIGTERM, &action, std::ptr::null_mut());
    }
}

/// True once SIGTERM arrived (see [`install_child_signal_handling`]).
pub fn termination_requested() -> bool {
    TERMINATE.load(std::sync::atomic::Ordering::SeqCst)
}

/// How many `yield_now` calls a waiting process makes before it blocks. Yielding catches an
/// answer that is microseconds away: about 2x faster end to end at 6 followers, and at 64
/// followers 1357 against 696 steps/s (recorded: 668 against 20, where blocked publishers
/// starved the recorder). `PLATOON_YIELDS` overrides.
pub fn yields_before_blocking(_vehicles: usize) -> usize {
    std::env::var("PLATOON_YIELDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20)
}
