//! The iceoryx2 set-up every process of a run shares: one configuration (a run-unique prefix,
//! capacities from the platoon size and its fault schedule) and the services of
//! [`platoon_model::topics`] with their delivery. The supervisor creates every service before it starts
//! the plant and the agents, so its settings are the ones in force; the others open them.
//!
//! Streams read by agents ([`Delivery::Latest`]) are rings of the newest samples: a stopped or
//! dead agent never makes a publisher wait. Streams read by the plant and the recorder are
//! lossless: safe overflow off and publishers retry until delivered, so a slow recorder slows
//! the platoon instead of losing samples.
//!
//! ```
//! use platoon_ipc::{collector_buffer, Capacities, RunNamespace};
//! use platoon_model::Scenario;
//! // 64 followers: 65 agents and the recorder listen on `platoon/tick`
//! let mut s = Scenario::paper_sim();
//! s.platoon.followers = 64;
//! let ns = RunNamespace::fresh(&s);
//! assert!(ns.prefix.starts_with(&format!("plt{}x", std::process::id())));
//! assert!(ns.capacities.tick_listeners() >= 65 + 1);
//! // the recorder's buffer shrinks with the platoon, within [512, 4096]
//! assert_eq!(collector_buffer(7), 4096);
//! assert_eq!(collector_buffer(65), 1008);
//! ```

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::event::PortFactory as EventFactory;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;
use platoon_model::topics::{self, Delivery, Stream};
use platoon_model::{Scenario, MAX_LINK_RESTARTS};
use std::fmt;

pub mod environment;
#[cfg(feature = "zenoh")]
pub mod remote;

pub use environment::{RunEnvironment, RunEnvironmentError};

pub type Ipc = ipc::Service;

/// Where iceoryx2 keeps its node and service files: tmpfs, not the default `/tmp/iceoryx2`.
/// iceoryx2 fsyncs every such file it writes (13 per process start); on tmpfs that is free, so
/// a process (a restarted agent) starts in ~8 ms instead of 45-116 ms on a busy disk.
pub const IOX_ROOT: &str = "/dev/shm/platoon-iceoryx2/";

/// Samples an agent's sensor ring holds (it takes the newest).
pub const SENSOR_RING: usize = 4;
/// Samples the plant buffers per agent on its control stream: it consumes one per step.
pub const CONTROL_BUFFER: usize = 8;
/// Samples of the supervisor's request and notice streams.
const SUPERVISION_BUFFER: usize = 64;
/// Samples the recorder buffers per publisher before a lagging recorder slows the platoon:
/// 4096 for small platoons, less for large ones (every publisher's shared-memory segment is
/// sized for it), at least 512.
pub fn collector_buffer(vehicles: usize) -> usize {
    (65_536 / vehicles.max(1)).clamp(512, 4096)
}

/// How many ports and nodes the services of a run must hold. A restarted agent is a new
/// process with new ports, and a killed agent's ports stay registered until the run ends, so
/// every restart adds to the counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Capacities {
    /// Vehicles, leader included (n + 1).
    pub vehicles: usize,
    /// Agent processes started after the first ones: scheduled restarts, and the bridges a
    /// remote vehicle's lost links may start again
    /// ([`MAX_LINK_RESTARTS`] each).
    pub restarts: usize,
    /// Bridge processes that may run (a remote vehicle's first and its restarts): each has a
    /// second node (its thread towards Zenoh).
    pub bridges: usize,
    /// Beacons an agent's V2V ring holds per neighbour.
    pub v2v_ring: usize,
}

impl Capacities {
    pub fn for_scenario(s: &Scenario) -> Capacities {
        Capacities {
            vehicles: s.platoon.followers + 1,
            restarts: s.fault_schedule().total_restarts() as usize
                + s.remote.vehicles.len() * MAX_LINK_RESTARTS,
            bridges: s.remote.vehicles.len() * (1 + MAX_LINK_RESTARTS),
            v2v_ring: s.link_window_steps() as usize + 2,
        }
    }

    /// Processes that can be alive or registered at once: supervisor, plant, agents.
    fn nodes(&self) -> usize {
        self.vehicles + self.restarts + self.bridges + 8
    }

    /// Incarnations of one agent's ports.
    fn incarnations(&self) -> usize {
        1 + self.restarts
    }

    pub fn tick_listeners(&self) -> usize {
        self.vehicles + self.restarts + 4
    }

    fn done_notifiers(&self) -> usize {
        self.vehicles + self.restarts + 4
    }

    /// (publishers, subscribers, subscriber buffer, delivery) of `stream`.
    fn ports(&self, stream: &Stream) -> (usize, usize, usize) {
        let record = collector_buffer(self.vehicles);
        match stream.pattern {
            p if p == topics::SENSOR.pattern => (1, self.incarnations() + 1, SENSOR_RING),
            p if p == topics::V2V.pattern => (
                self.incarnations(),
                2 * self.incarnations() + 1,
                self.v2v_ring,
            ),
            p if p == topics::CONTROL.pattern => (self.incarnations(), 2, CONTROL_BUFFER),
            p if p == topics::RECORD.pattern => (self.incarnations(), 2, record),
            p if p == topics::PLANT.pattern || p == topics::EVENTS.pattern => (1, 2, record),
            _ => (1, 2, SUPERVISION_BUFFER),
        }
    }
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
    pub capacities: Capacities,
}

impl RunNamespace {
    /// A fresh namespace for a run of `scenario` started by this process.
    pub fn fresh(scenario: &Scenario) -> Self {
        use std::time::{SystemTime, UNIX_EPOCH};
        let nanos = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map(|d| d.subsec_nanos() ^ (d.as_secs() as u32))
            .unwrap_or(0);
        RunNamespace {
            prefix: format!("plt{}x{:08x}_", std::process::id(), nanos),
            capacities: Capacities::for_scenario(scenario),
        }
    }

    /// The namespace `prefix` of a run of `scenario` (in a child process).
    pub fn existing(prefix: String, scenario: &Scenario) -> Self {
        RunNamespace {
            prefix,
            capacities: Capacities::for_scenario(scenario),
        }
    }

    /// The configuration every process of the run uses.
    pub fn config(&self) -> Result<Config, IpcError> {
        let mut c = Config::default();
        c.global.prefix = FileName::new(self.prefix.as_bytes())
            .map_err(|e| ipc_err(format!("prefix `{}`", self.prefix))(&e))?;
        let root = Path::new(IOX_ROOT.as_bytes())
            .map_err(|e| ipc_err(format!("root path `{IOX_ROOT}`"))(&e))?;
        c.global.set_root_path(&root);
        let cap = &self.capacities;
        c.defaults.publish_subscribe.max_nodes = cap.nodes();
        c.defaults.event.max_nodes = cap.nodes();
        c.defaults.event.max_listeners = cap.tick_listeners();
        c.defaults.event.max_notifiers = cap.done_notifiers();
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
        for d in roots() {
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

/// The directories a run's files can be in: shared memory (which holds [`IOX_ROOT`]) and
/// iceoryx2's default root (runs of earlier versions).
fn roots() -> [String; 2] {
    [
        "/dev/shm".to_string(),
        Config::default().global.root_path().to_string(),
    ]
}

fn remove_prefixed(prefix: &str) -> usize {
    roots()
        .iter()
        .map(|d| remove_prefixed_in(std::path::Path::new(d), prefix, 0))
        .sum()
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

/// Quiets iceoryx2's own logger (it would print a warning about its missing config file);
/// errors still show. `PLATOON_IOX_LOG` (`trace`, `debug`, `info`, `warn`, `error`, `fatal`)
/// sets another level, to see what iceoryx2 says about its connections.
pub fn quiet_iceoryx2() {
    let level = match std::env::var("PLATOON_IOX_LOG").as_deref() {
        Ok("trace") => LogLevel::Trace,
        Ok("debug") => LogLevel::Debug,
        Ok("info") => LogLevel::Info,
        Ok("warn") => LogLevel::Warn,
        Ok("fatal") => LogLevel::Fatal,
        _ => LogLevel::Error,
    };
    set_log_level(level);
}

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

/// The builder of `stream`'s service for vehicle `i`, with the run's capacities and the
/// stream's delivery.
fn stream_builder<T: fmt::Debug + IceoryxSend + ?Sized>(
    node: &Node<Ipc>,
    ns: &RunNamespace,
    stream: &Stream,
    name: &ServiceName,
) -> iceoryx2::service::builder::publish_subscribe::Builder<T, (), Ipc> {
    let (publishers, subscribers, buffer) = ns.capacities.ports(stream);
    node.service_builder(name)
        .publish_subscribe::<T>()
        .max_publishers(publishers)
        .max_subscribers(subscribers)
        .max_nodes(ns.capacities.nodes())
        .history_size(0)
        .subscriber_max_buffer_size(buffer)
        .enable_safe_overflow(stream.delivery == Delivery::Latest)
}

/// Opens (or creates) the service of `stream` for vehicle `i` (ignored for platoon-wide
/// streams).
pub fn open_stream<T: fmt::Debug + ZeroCopySend + 'static>(
    node: &Node<Ipc>,
    ns: &RunNamespace,
    stream: &Stream,
    i: usize,
) -> Result<PubSubFactory<Ipc, T, ()>, IpcError> {
    let name = stream.service(i);
    stream_builder::<T>(node, ns, stream, &service_name(&name)?)
        .open_or_create()
        .map_err(|e| ipc_err(name)(&e))
}

/// Opens (or creates) the service of a stream whose samples are slices (`platoon/plant`).
pub fn open_slice_stream<T: fmt::Debug + ZeroCopySend + 'static>(
    node: &Node<Ipc>,
    ns: &RunNamespace,
    stream: &Stream,
) -> Result<PubSubFactory<Ipc, [T], ()>, IpcError> {
    let name = stream.service(0);
    stream_builder::<[T]>(node, ns, stream, &service_name(&name)?)
        .open_or_create()
        .map_err(|e| ipc_err(name)(&e))
}

/// Opens (or creates) the wake-up event `name` of [`topics::wake`].
pub fn open_wake(
    node: &Node<Ipc>,
    ns: &RunNamespace,
    name: &str,
) -> Result<EventFactory<Ipc>, IpcError> {
    node.service_builder(&service_name(name)?)
        .event()
        .max_listeners(ns.capacities.tick_listeners())
        .max_notifiers(ns.capacities.done_notifiers())
        .max_nodes(ns.capacities.nodes())
        .open_or_create()
        .map_err(|e| ipc_err(name)(&e))
}

/// The buffer a subscriber of `stream` asks for.
pub fn stream_buffer(ns: &RunNamespace, stream: &Stream) -> usize {
    ns.capacities.ports(stream).2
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

/// A publisher for `stream`: on lossless streams it retries until every subscriber has
/// room; on [`Delivery::Latest`] streams the ring never makes it wait.
pub fn publisher<T: fmt::Debug + ZeroCopySend + 'static>(
    f: &PubSubFactory<Ipc, T, ()>,
    what: &str,
) -> Result<Publisher<Ipc, T, ()>, IpcError> {
    f.publisher_builder()
        .backpressure_strategy(BackpressureStrategy::RetryUntilDelivered)
        .create()
        .map_err(|e| ipc_err(format!("publisher {what}"))(&e))
}

/// A subscriber of `stream` with the buffer the stream is sized for.
pub fn subscriber<T: fmt::Debug + ZeroCopySend + 'static>(
    f: &PubSubFactory<Ipc, T, ()>,
    ns: &RunNamespace,
    stream: &Stream,
    what: &str,
) -> Result<Subscriber<Ipc, T, ()>, IpcError> {
    f.subscriber_builder()
        .buffer_size(stream_buffer(ns, stream))
        .create()
        .map_err(|e| ipc_err(format!("subscriber {what}"))(&e))
}

/// The recorder's subscriber of a slice stream.
pub fn slice_subscriber<T: fmt::Debug + ZeroCopySend + 'static>(
    f: &PubSubFactory<Ipc, [T], ()>,
    ns: &RunNamespace,
    stream: &Stream,
    what: &str,
) -> Result<Subscriber<Ipc, [T], ()>, IpcError> {
    f.subscriber_builder()
        .buffer_size(stream_buffer(ns, stream))
        .create()
        .map_err(|e| ipc_err(format!("subscriber {what}"))(&e))
}

/// The lossless publisher of the plant's per-step rows (`rows` per step).
pub fn slice_publisher<T: fmt::Debug + ZeroCopySend + Default + Copy + 'static>(
    f: &PubSubFactory<Ipc, [T], ()>,
    rows: usize,
    what: &str,
) -> Result<Publisher<Ipc, [T], ()>, IpcError> {
    f.publisher_builder()
        .initial_max_slice_len(rows)
        .backpressure_strategy(BackpressureStrategy::RetryUntilDelivered)
        .create()
        .map_err(|e| ipc_err(format!("publisher {what}"))(&e))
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
pub fn yields_before_blocking() -> usize {
    std::env::var("PLATOON_YIELDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20)
}

#[cfg(test)]
mod tests {
    use iceoryx2::prelude::ZeroCopySend;
    use platoon_model::geometry::RelativePose;
    use platoon_model::layout::agent_layouts;
    use platoon_model::{
        AgentRecord, Beacon, Control, ControlMsg, ObserverTelemetry, SensorSample,
    };

    #[test]
    fn the_iceoryx2_type_names_are_those_of_the_layout_tables() {
        // SAFETY: type_name only returns the derive's constant.
        let names = unsafe {
            [
                ("RelativePose", RelativePose::type_name()),
                ("SensorSample", SensorSample::type_name()),
                ("Beacon", Beacon::type_name()),
                ("Control", Control::type_name()),
                ("ControlMsg", ControlMsg::type_name()),
                ("ObserverTelemetry", ObserverTelemetry::type_name()),
                ("AgentRecord", AgentRecord::type_name()),
            ]
        };
        let layouts = agent_layouts();
        assert_eq!(layouts.len(), names.len());
        for (name, type_name) in names {
            let l = layouts.iter().find(|l| l.name == name).unwrap();
            assert_eq!(l.type_name, type_name, "{name}");
        }
    }
}
