//! The arguments several commands share: the options that shape the scenario
//! ([`ScenarioArgs`]: the file, `--set`, the named options, `--fault`), the run [`Mode`], and
//! the one place that parses fault specs and validates them in their scenario
//! ([`add_fault_specs`], for `--fault` and for `sweep --vary fault=...`).

use clap::{Args, ValueEnum};
use platoon_model::{
    validate_faults, ControllerKind, FaultSpec, Override, Scenario, ScenarioError, ScenarioSource,
};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// How the platoon is run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// 1 plant + n+1 agent processes; the plant is the clock (deterministic).
    Lockstep,
    /// 1 plant + n+1 agent processes; steps paced on the wall clock at dt.
    Realtime,
    /// The plant and every agent in one process (the reference for process runs).
    Fused,
}

impl Mode {
    pub fn name(self) -> &'static str {
        match self {
            Mode::Lockstep => "lockstep",
            Mode::Realtime => "realtime",
            Mode::Fused => "fused",
        }
    }
}

/// Options that shape the scenario.
#[derive(Debug, Clone, Default, Args)]
pub struct ScenarioArgs {
    /// Scenario TOML file, read on top of the built-in paper-sim scenario.
    pub scenario: Option<PathBuf>,
    /// Platoon control method: `proposed` (the paper's), `c1`, `c2`, `c3` (its comparison
    /// methods) or `follow` (previous-vehicle following).
    #[arg(long, value_name = "proposed|c1|c2|c3|follow", value_parser = parse_controller)]
    pub controller: Option<ControllerKind>,
    /// Number of followers.
    #[arg(long)]
    pub followers: Option<usize>,
    /// Seed of every random stream (0 to 18446744073709551615; hexadecimal after 0x).
    #[arg(long, value_parser = parse_seed)]
    pub seed: Option<u64>,
    /// Simulated time [s].
    #[arg(long)]
    pub duration: Option<f64>,
    /// Control period [s].
    #[arg(long)]
    pub dt: Option<f64>,
    /// Override any scenario key: `key.path=value` (repeatable; array entries by index, e.g.
    /// `disturbances.0.profile.amplitude=0.2`). Applied before the named options above.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Schedule a fault: `KIND:VEHICLE@START[+DURATION][,key=value...]` (repeatable), e.g.
    /// `kill:3@8`, `restart:3@10`, `stall:2@9+0.5`, `delay:4@5+2,ms=20`,
    /// `v2v:3@5+2,loss=0.3,delay_steps=20`, `sensor:4@5+1,dropout=true`. Added to the
    /// scenario's `[[faults]]`.
    #[arg(long = "fault", value_name = "SPEC")]
    pub fault: Vec<String>,
}

/// clap's parser of `--seed`.
fn parse_seed(s: &str) -> Result<u64, String> {
    platoon_model::parse_seed(s).ok_or_else(|| {
        format!("expected a seed in 0..=18446744073709551615 (decimal, or hexadecimal after 0x), got `{s}`")
    })
}

/// A controller name that names none (`--controller`, `--controllers`).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "unknown controller `{name}`: expected one of {}",
    ControllerKind::ALL.map(|k| k.name()).join(", ")
)]
pub(crate) struct UnknownController {
    name: String,
}

/// clap's parser of a controller name (`--controller`, `--controllers`).
pub(crate) fn parse_controller(s: &str) -> Result<ControllerKind, UnknownController> {
    ControllerKind::parse(s).ok_or_else(|| UnknownController {
        name: s.to_string(),
    })
}

impl ScenarioArgs {
    /// The scenario after the file, the `--set` overrides and the named options.
    pub fn resolve(&self) -> Result<Scenario, ScenarioError> {
        self.resolve_with(&[])
    }

    /// [`ScenarioArgs::resolve`] with `extra` overrides applied last (a sweep's varied keys).
    pub fn resolve_with(&self, extra: &[Override]) -> Result<Scenario, ScenarioError> {
        let source = match &self.scenario {
            Some(p) => ScenarioSource::File(p.clone()),
            None => ScenarioSource::BuiltIn,
        };
        let mut overrides: Vec<Override> = self.set.iter().map(|s| Override::set(s)).collect();
        overrides.extend(self.named_options());
        overrides.extend(extra.iter().cloned());
        let mut scenario = Scenario::resolve_with(source, &overrides)?;
        self.add_faults(&mut scenario)?;
        Ok(scenario)
    }

    /// The named options as overrides, in the order they apply.
    fn named_options(&self) -> Vec<Override> {
        let mut overrides = Vec::new();
        if let Some(k) = self.controller {
            let spec = format!("controller.kind=\"{}\"", k.name());
            overrides.push(Override::option("--controller", k.name(), spec));
        }
        if let Some(n) = self.followers {
            let spec = format!("platoon.followers={n}");
            overrides.push(Override::option("--followers", &n.to_string(), spec));
        }
        if let Some(s) = self.seed {
            // TOML integers stop at i64::MAX; a larger seed goes in as a string
            let spec = if i64::try_from(s).is_ok() {
                format!("seed={s}")
            } else {
                format!("seed=\"{s}\"")
            };
            overrides.push(Override::option("--seed", &s.to_string(), spec));
        }
        // --dt before --duration: a duration that is no whole number of steps is blamed on
        // --duration when both are given
        if let Some(d) = self.dt {
            let spec = format!("time.dt={d:?}");
            overrides.push(Override::option("--dt", &seconds(d), spec));
        }
        if let Some(d) = self.duration {
            let spec = format!("time.duration={d:?}");
            overrides.push(Override::option("--duration", &seconds(d), spec));
        }
        overrides
    }

    /// Adds the `--fault` specs to the scenario's faults and validates them there.
    fn add_faults(&self, scenario: &mut Scenario) -> Result<(), ScenarioError> {
        add_fault_specs(scenario, &self.fault).map_err(|e| match e {
            FaultSpecError::Parse { spec, message } => ScenarioError::Override {
                origin: format!("--fault `{}`", self.fault[spec]),
                message,
            },
            FaultSpecError::Invalid {
                spec: Some(spec),
                field,
                message,
                ..
            } => ScenarioError::Override {
                origin: format!("--fault `{}`", self.fault[spec]),
                message: format!("{field}: {message}"),
            },
            FaultSpecError::Invalid {
                spec: None,
                key,
                message,
                ..
            } => ScenarioError::Invalid {
                origin: "scenario".into(),
                key,
                message,
            },
        })
    }

    /// The files the command reads.
    pub(crate) fn inputs(&self) -> Vec<&Path> {
        self.scenario.iter().map(PathBuf::as_path).collect()
    }
}

/// Why fault specs could not be added to a scenario ([`add_fault_specs`]).
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum FaultSpecError {
    /// `specs[spec]` is not a fault spec.
    Parse { spec: usize, message: String },
    /// A fault of the scenario is invalid there: `key` (`faults[i].field`) is `specs[spec]`'s
    /// when the fault is one of those added, else one of the scenario's own faults'.
    Invalid {
        spec: Option<usize>,
        key: String,
        /// `key` without its `faults[i].`.
        field: String,
        message: String,
    },
}

/// Parses `specs` (`KIND:VEHICLE@START[+DURATION][,key=value...]`), adds them to the
/// scenario's faults and validates every fault there (vehicle ids, times within the run).
pub(crate) fn add_fault_specs(
    scenario: &mut Scenario,
    specs: &[impl AsRef<str>],
) -> Result<(), FaultSpecError> {
    let first = scenario.faults.len();
    for (i, spec) in specs.iter().enumerate() {
        let f = FaultSpec::parse(spec.as_ref()).map_err(|e| FaultSpecError::Parse {
            spec: i,
            message: e.message,
        })?;
        scenario.faults.push(f);
    }
    let t = &scenario.time;
    validate_faults(
        &scenario.faults,
        scenario.platoon.followers,
        t.dt,
        t.duration,
    )
    .map_err(|platoon_model::KeyProblem { key, message }| {
        // `faults[i].field`: one of `specs` when i is past the scenario's own faults
        let index = key
            .strip_prefix("faults[")
            .and_then(|r| r.split(']').next())
            .and_then(|i| i.parse::<usize>().ok());
        FaultSpecError::Invalid {
            spec: index.filter(|i| *i >= first).map(|i| i - first),
            field: key
                .split_once('.')
                .map_or(key.as_str(), |(_, f)| f)
                .to_string(),
            key,
            message,
        }
    })
}

/// A number of seconds as a user would write it: `0.002`, `20`, `1e-12`.
fn seconds(d: f64) -> String {
    let plain = d.to_string();
    if plain.len() > 12 {
        format!("{d:e}")
    } else {
        plain
    }
}
