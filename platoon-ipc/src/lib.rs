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
//!
//! [`Delivery::Latest`]: platoon_model::topics::Delivery::Latest

mod capacities;
pub mod environment;
mod error;
mod namespace;
mod process;
#[cfg(feature = "zenoh")]
pub mod remote;
mod services;

pub use capacities::{collector_buffer, Capacities, CONTROL_BUFFER, SENSOR_RING};
pub use environment::{RunEnvironment, RunEnvironmentError};
pub use error::{ipc, IpcError};
pub use namespace::{RunNamespace, IOX_ROOT};
pub use process::{
    install_child_signal_handling, quiet_iceoryx2, termination_requested, yields_before_blocking,
};
pub use services::{
    create_node, open_slice_stream, open_stream, open_wake, publisher, slice_publisher,
    slice_subscriber, stream_buffer, subscriber, waitset, Ipc,
};
