//! The scenario schema: everything a run depends on, besides the code.
//!
//! A scenario file is TOML. It is read *on top of* the built-in paper scenario
//! ([`PAPER_SIM_TOML`], `scenarios/paper-sim.toml`): tables merge key by key, arrays and scalars
//! replace. `--set key.path=value` overrides apply to the merged document, then the result is
//! deserialized with `deny_unknown_fields` everywhere and validated. Every error names the source
//! (file or override), the key and what was expected.
//!
//! ```
//! use platoon_model::{Scenario, ScenarioSource};
//! let s = Scenario::resolve(ScenarioSource::BuiltIn, &["platoon.followers=3".into()]).unwrap();
//! assert_eq!(s.platoon.followers, 3);
//! assert_eq!(s.initial_postures().len(), 4);
//! ```
//!
//! The parts: `spec` the schema types, `seed` the seed's two TOML forms, `io` reading a scenario
//! file, `overrides` the TOML merge and the `--set` engine, `keys` key paths and where a file
//! sets them, `resolve` the layers put together and the blame for an error, `validate` the range
//! checks of each spec type, `error` the user-facing [`ScenarioError`].

mod error;
mod io;
mod keys;
mod overrides;
mod remote;
mod resolve;
mod seed;
mod spec;
mod validate;

#[cfg(test)]
mod tests;

pub use error::ScenarioError;
pub use io::{file_kind, read_scenario_file, MAX_SCENARIO_FILE_BYTES};
pub use overrides::Override;
pub use remote::{split_endpoint, RemoteSpec, DEFAULT_ZENOH_LISTEN, MAX_LINK_RESTARTS};
pub use resolve::{ScenarioSource, PAPER_SIM_TOML};
pub use seed::parse_seed;
pub use spec::{
    AccelSegment, AgentSpec, Channel, ControllerKind, ControllerSpec, ControllerVariant,
    DegradedSpec, Discretisation, DisturbanceSpec, InitialSpec, LeaderSpec, LookAheadGains,
    MetricsSpec, NeighbourInfo, NoiseSpec, ObserverSpec, PlantSpec, PlatoonSpec, Profile,
    ProposedGains, ReferenceResult, Scenario, SmcGains, TimeSpec, TruthAlpha, V2vSpec, VehicleSpec,
    YawSegment,
};
pub use validate::{validate_agents, MAX_FOLLOWERS, MAX_STEPS, MAX_SUBSTEPS};
