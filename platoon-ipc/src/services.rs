//! The run's nodes, services and ports: the services of [`platoon_model::topics`] opened with
//! the run's capacities and each stream's delivery, their publishers and subscribers, and a
//! WaitSet.

use crate::error::{ipc, ipc_err, IpcError};
use crate::namespace::RunNamespace;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::event::PortFactory as EventFactory;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;
use platoon_model::topics::{Delivery, Stream};
use std::fmt;

pub type Ipc = ipc::Service;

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

/// Opens (or creates) the wake-up event `name` of [`topics::wake`](platoon_model::topics::wake).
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

/// A WaitSet that leaves signals to the process (see [`install_child_signal_handling`](crate::process::install_child_signal_handling)).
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
