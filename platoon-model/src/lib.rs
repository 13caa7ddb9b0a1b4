//! Shared by every platoon process: the scenario schema, the fault schedule, the messages and
//! events, the stream registry, and the relative posture geometry of the paper's Section III.

mod events;
mod faults;
pub mod geometry;
pub mod latency;
pub mod layout;
pub mod lumped;
mod messages;
mod problem;
mod scenario;
pub mod sink;
pub mod topics;

pub use events::{
    signal_name, ControlInput, Detection, Event, EventDetail, EventWire, ExitCause, Mode, ModeSet,
};
pub use faults::{
    keyed_normal, mix64, to_step, validate_faults, DurationRule, FaultKind, FaultParseError,
    FaultSchedule, FaultSpec, FaultTransition, LinkFault, Presence, ProcessAction, ScheduledAction,
    SensorFault, MAX_DELAY_STEPS,
};
pub use messages::{
    AgentRecord, Beacon, Control, ControlMsg, DisturbanceTruth, EndReason, ErrorTruth, NoticeKind,
    ObserverTelemetry, Phase, PlantRow, ProcessRequest, RequestKind, SensorSample,
    SupervisorNotice, TrueDisturbance, TruthSample, VehicleTruth, PROTOCOL_VERSION,
};
pub use problem::KeyProblem;
pub use scenario::{
    file_kind, parse_seed, read_scenario_file, split_endpoint, validate_agents, AccelSegment,
    AgentSpec, Channel, ControllerKind, ControllerSpec, ControllerVariant, DegradedSpec,
    Discretisation, DisturbanceSpec, InitialSpec, LeaderSpec, LookAheadGains, MetricsSpec,
    NeighbourInfo, NoiseSpec, ObserverSpec, Override, PlantSpec, PlatoonSpec, Profile,
    ProposedGains, ReferenceResult, RemoteSpec, Scenario, ScenarioError, ScenarioSource, SmcGains,
    TimeSpec, TruthAlpha, V2vSpec, VehicleSpec, YawSegment, DEFAULT_ZENOH_LISTEN, MAX_FOLLOWERS,
    MAX_LINK_RESTARTS, MAX_SCENARIO_FILE_BYTES, MAX_STEPS, MAX_SUBSTEPS, PAPER_SIM_TOML,
};
