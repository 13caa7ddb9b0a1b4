//! Shared by every platoon process: the scenario schema, the messages, and the relative
//! posture geometry of the paper's Section III.

pub mod geometry;
mod messages;
mod scenario;
pub mod services;

pub use messages::{
    phase, plant_event, AgentStep, Beacon, Control, ErrorTruth, ObserverTelemetry, PlantEvent,
    SensorSample, TruthRow, TruthSample, VehicleTruth,
};
pub use scenario::{
    parse_seed, read_scenario_file, AccelSegment, Channel, ControllerKind, ControllerSpec,
    Discretisation, DisturbanceSpec, InitialSpec, LeaderSpec, LookAheadGains, MetricsSpec,
    NoiseSpec, ObserverSpec, Override, PlantSpec, PlatoonSpec, Profile, ProposedGains,
    ReferenceResult, Scenario, ScenarioError, ScenarioSource, SmcGains, TimeSpec, YawSegment,
    MAX_FOLLOWERS, MAX_SCENARIO_FILE_BYTES, MAX_STEPS, MAX_SUBSTEPS, PAPER_SIM_TOML,
};
