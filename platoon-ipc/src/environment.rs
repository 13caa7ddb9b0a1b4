//! What `platoon run` puts in the environment of every process it starts (the plant, the
//! built-in agents and a user's own agent programs): the run's iceoryx2 namespace, the vehicle,
//! the protocol version, the pacing and the resolved scenario file. `docs/AGENT-PROTOCOL.md`
//! (section 11) lists the same variables for the authors of agents in other languages.
//!
//! ```
//! use platoon_ipc::environment::{RunEnvironment, ENV_SCENARIO};
//! // outside a run, the variables are missing, and the error names the first one
//! std::env::remove_var(ENV_SCENARIO);
//! let e = RunEnvironment::from_env().unwrap_err();
//! assert!(e.to_string().contains("PLATOON_SCENARIO is not set"));
//! ```

use crate::namespace::{RunNamespace, IOX_ROOT};
use platoon_model::{Scenario, ScenarioError, PROTOCOL_VERSION};
use std::path::{Path, PathBuf};

/// The path of the resolved scenario (TOML) of the run.
pub const ENV_SCENARIO: &str = "PLATOON_SCENARIO";
/// The iceoryx2 `global.prefix` of the run ([`RunNamespace::ENV_PREFIX`]).
pub const ENV_PREFIX: &str = RunNamespace::ENV_PREFIX;
/// The iceoryx2 `global.root_path` ([`IOX_ROOT`]).
pub const ENV_IOX_ROOT: &str = "PLATOON_IOX_ROOT";
/// The vehicle an agent drives (0 = the leader); absent for the plant.
pub const ENV_VEHICLE: &str = "PLATOON_VEHICLE";
/// The agent protocol version the plant speaks ([`PROTOCOL_VERSION`]).
pub const ENV_PROTOCOL: &str = "PLATOON_PROTOCOL";
/// How the plant paces the run: `lockstep` or `realtime`.
pub const ENV_MODE: &str = "PLATOON_MODE";

/// The run's identity, as a child process of `platoon run` finds it in its environment.
#[derive(Debug, Clone)]
pub struct RunEnvironment {
    pub scenario: Scenario,
    /// Where the resolved scenario is.
    pub scenario_path: PathBuf,
    pub ns: RunNamespace,
    /// The vehicle of an agent; `None` in the plant's environment.
    pub vehicle: Option<usize>,
    /// `PLATOON_MODE` is `realtime`.
    pub realtime: bool,
}

/// Why a process could not find its run in its environment.
#[derive(Debug, thiserror::Error)]
pub enum RunEnvironmentError {
    #[error("the environment variable {0} is not set: this program is started by `platoon run` (see docs/AGENT-PROTOCOL.md, section 11)")]
    Missing(&'static str),
    #[error("the environment variable {var} is `{value}`: expected {expected}")]
    Invalid {
        var: &'static str,
        value: String,
        expected: &'static str,
    },
    #[error("cannot read the scenario {path} (from {ENV_SCENARIO}): {source}")]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
}

impl RunEnvironment {
    /// Reads the variables `platoon run` set: a missing or malformed one is an error naming it.
    pub fn from_env() -> Result<RunEnvironment, RunEnvironmentError> {
        let var = |name: &'static str| std::env::var(name).ok();
        let path =
            PathBuf::from(var(ENV_SCENARIO).ok_or(RunEnvironmentError::Missing(ENV_SCENARIO))?);
        let prefix = var(ENV_PREFIX).ok_or(RunEnvironmentError::Missing(ENV_PREFIX))?;
        let vehicle = match var(ENV_VEHICLE) {
            None => None,
            Some(v) => Some(v.parse().map_err(|_| RunEnvironmentError::Invalid {
                var: ENV_VEHICLE,
                value: v.clone(),
                expected: "a vehicle id (0 = the leader)",
            })?),
        };
        let realtime = match var(ENV_MODE).as_deref() {
            None | Some("lockstep") => false,
            Some("realtime") => true,
            Some(other) => {
                return Err(RunEnvironmentError::Invalid {
                    var: ENV_MODE,
                    value: other.to_string(),
                    expected: "`lockstep` or `realtime`",
                })
            }
        };
        let scenario = read_scenario(&path)?;
        let ns = RunNamespace::existing(prefix, &scenario);
        Ok(RunEnvironment {
            scenario,
            scenario_path: path,
            ns,
            vehicle,
            realtime,
        })
    }

    /// The variables of the environment of a process of the run in `ns`, with the scenario at
    /// `scenario_path`; `vehicle` for an agent.
    pub fn variables(
        ns: &RunNamespace,
        scenario_path: &Path,
        vehicle: Option<usize>,
        realtime: bool,
    ) -> Vec<(&'static str, String)> {
        let mut v = vec![
            (ENV_SCENARIO, scenario_path.display().to_string()),
            (ENV_PREFIX, ns.prefix.clone()),
            (ENV_IOX_ROOT, IOX_ROOT.to_string()),
            (ENV_PROTOCOL, PROTOCOL_VERSION.to_string()),
            (
                ENV_MODE,
                if realtime { "realtime" } else { "lockstep" }.to_string(),
            ),
        ];
        if let Some(i) = vehicle {
            v.push((ENV_VEHICLE, i.to_string()));
        }
        v
    }
}

/// The resolved scenario file at `path`.
fn read_scenario(path: &Path) -> Result<Scenario, RunEnvironmentError> {
    let text = std::fs::read_to_string(path).map_err(|source| RunEnvironmentError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(Scenario::resolve_text(&path.display().to_string(), &text)?)
}

impl RunNamespace {
    /// Where the run keeps its resolved scenario for its children: a file of the run's own in
    /// [`IOX_ROOT`], so that [`RunNamespace::remove_leftovers`] and
    /// [`RunNamespace::sweep_stale_runs`] remove it with the rest of the run.
    pub fn scenario_path(&self) -> PathBuf {
        Path::new(IOX_ROOT).join(format!("{}scenario.toml", self.prefix))
    }

    /// Writes the resolved scenario `toml` to [`RunNamespace::scenario_path`].
    pub fn write_scenario(&self, toml: &str) -> std::io::Result<PathBuf> {
        let path = self.scenario_path();
        std::fs::create_dir_all(IOX_ROOT)?;
        std::fs::write(&path, toml)?;
        Ok(path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scenario_file_is_removed_with_the_run() {
        let s = Scenario::paper_sim();
        let ns = RunNamespace::fresh(&s);
        let path = ns.write_scenario(&s.to_toml()).unwrap();
        assert!(path.starts_with(IOX_ROOT));
        let back = read_scenario(&path).unwrap();
        assert_eq!(back.to_toml(), s.to_toml());
        assert!(ns.remove_leftovers() >= 1);
        assert!(!path.exists());
    }

    #[test]
    fn the_variables_name_the_run() {
        let s = Scenario::paper_sim();
        let ns = RunNamespace::fresh(&s);
        let vars = RunEnvironment::variables(&ns, Path::new("/x.toml"), Some(3), true);
        let get = |k: &str| vars.iter().find(|(n, _)| *n == k).map(|(_, v)| v.clone());
        assert_eq!(get(ENV_VEHICLE).as_deref(), Some("3"));
        assert_eq!(get(ENV_MODE).as_deref(), Some("realtime"));
        assert_eq!(get(ENV_PROTOCOL), Some(PROTOCOL_VERSION.to_string()));
        assert_eq!(get(ENV_PREFIX), Some(ns.prefix.clone()));
        assert_eq!(get(ENV_IOX_ROOT).as_deref(), Some(IOX_ROOT));
        let plant = RunEnvironment::variables(&ns, Path::new("/x.toml"), None, false);
        assert!(plant.iter().all(|(n, _)| *n != ENV_VEHICLE));
    }
}
