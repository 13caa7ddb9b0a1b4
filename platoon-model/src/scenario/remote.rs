//! `[remote]`: vehicles whose agent runs on another host, behind a Zenoh link (docs/remote.md, "A
//! vehicle on another host"). On the platoon's host a bridge process stands in for each such
//! agent and listens on `listen` (the n-th remote vehicle, in increasing order, on its port +
//! n); the agent joins with `platoon agent --vehicle I --zenoh-connect tcp/HOST:PORT`.

use crate::problem::KeyProblem;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Where the Zenoh bridges listen unless told otherwise: loopback only.
pub const DEFAULT_ZENOH_LISTEN: &str = "tcp/127.0.0.1:7447";

/// How many times a remote vehicle's bridge is started again after its link was lost (a
/// link that comes back is a restart; every bridge holds ports until the run ends).
pub const MAX_LINK_RESTARTS: usize = 8;

/// Vehicles whose agent is remote, over Zenoh.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RemoteSpec {
    /// The vehicles (0 = the leader) whose agent joins over Zenoh (`--remote`).
    #[serde(default)]
    pub vehicles: Vec<usize>,
    /// The Zenoh endpoint the first remote vehicle's bridge listens on, `tcp/HOST:PORT`
    /// (`--zenoh-listen`); the n-th (from 0, in increasing vehicle order) on PORT + n.
    #[serde(default = "default_listen")]
    pub listen: String,
}

fn default_listen() -> String {
    DEFAULT_ZENOH_LISTEN.to_string()
}

impl Default for RemoteSpec {
    fn default() -> RemoteSpec {
        RemoteSpec {
            vehicles: Vec::new(),
            listen: default_listen(),
        }
    }
}

impl RemoteSpec {
    /// No vehicle is remote and the endpoint is the default (left out of the resolved TOML).
    pub fn is_default(&self) -> bool {
        *self == RemoteSpec::default()
    }

    /// Whether `vehicle`'s agent is remote.
    pub fn is_remote(&self, vehicle: usize) -> bool {
        self.vehicles.contains(&vehicle)
    }

    /// The endpoint `vehicle`'s bridge listens on (`None`: the vehicle is not remote): the
    /// port of `listen` plus the vehicle's place among the remote vehicles.
    pub fn listen_of(&self, vehicle: usize) -> Option<String> {
        let mut sorted = self.vehicles.clone();
        sorted.sort_unstable();
        let n = sorted.iter().position(|&v| v == vehicle)?;
        let (host, port) = split_endpoint(&self.listen).ok()?;
        Some(format!("tcp/{host}:{}", u32::from(port) + n as u32))
    }

    /// Vehicles of the platoon of `followers`, each once, and a TCP endpoint with room for
    /// every remote vehicle's port.
    pub fn validate(&self, followers: usize) -> Result<(), KeyProblem> {
        for (i, &v) in self.vehicles.iter().enumerate() {
            if v > followers {
                return Err(KeyProblem::new(
                    "remote.vehicles",
                    format!("expected vehicles 0 (the leader) to {followers} (`platoon.followers`), got {v}"),
                ));
            }
            if self.vehicles[..i].contains(&v) {
                return Err(KeyProblem::new(
                    "remote.vehicles",
                    format!("expected each vehicle once, got {v} again"),
                ));
            }
        }
        let (_, port) =
            split_endpoint(&self.listen).map_err(|m| KeyProblem::new("remote.listen", m))?;
        if u32::from(port) + self.vehicles.len().saturating_sub(1) as u32 > u32::from(u16::MAX) {
            return Err(KeyProblem::new(
                "remote.listen",
                format!(
                    "expected a port with room for {} remote vehicles below 65536, got {port}",
                    self.vehicles.len()
                ),
            ));
        }
        Ok(())
    }
}

/// `tcp/HOST:PORT` as (HOST, PORT); why not, otherwise. HOST is a name, an IPv4 address or an
/// IPv6 address in brackets; PORT is 1 to 65535.
pub fn split_endpoint(endpoint: &str) -> Result<(&str, u16), String> {
    let expected = |why: &str| {
        format!("expected a Zenoh TCP endpoint `tcp/HOST:PORT` (e.g. `{DEFAULT_ZENOH_LISTEN}`), got `{endpoint}`: {why}")
    };
    let rest = endpoint
        .strip_prefix("tcp/")
        .ok_or_else(|| expected("only the `tcp/` transport is built in"))?;
    let (host, port) = rest
        .rsplit_once(':')
        .ok_or_else(|| expected("no `:PORT`"))?;
    let host_ok = !host.is_empty()
        && (host.starts_with('[') && host.ends_with(']')
            || host
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '.' || c == '-'));
    if !host_ok {
        return Err(expected("the host is not a name or an address"));
    }
    match port.parse::<u16>() {
        Ok(p) if p > 0 => Ok((host, p)),
        _ => Err(expected("the port is not 1 to 65535")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endpoints_are_tcp_host_port_and_each_remote_vehicle_gets_its_own_port() {
        assert_eq!(
            split_endpoint("tcp/127.0.0.1:7447"),
            Ok(("127.0.0.1", 7447))
        );
        assert_eq!(split_endpoint("tcp/[::1]:7"), Ok(("[::1]", 7)));
        for bad in [
            "udp/1.2.3.4:5",
            "tcp/1.2.3.4",
            "tcp/:5",
            "tcp/a b:5",
            "tcp/h:0",
            "tcp/h:x",
        ] {
            assert!(split_endpoint(bad).is_err(), "{bad}");
        }
        let r = RemoteSpec {
            vehicles: vec![5, 3],
            listen: "tcp/0.0.0.0:9000".into(),
        };
        assert_eq!(r.listen_of(3).as_deref(), Some("tcp/0.0.0.0:9000"));
        assert_eq!(r.listen_of(5).as_deref(), Some("tcp/0.0.0.0:9001"));
        assert_eq!(r.listen_of(4), None);
        assert!(r.validate(6).is_ok());
        assert!(r.validate(4).unwrap_err().message.contains("got 5"));
        let twice = RemoteSpec {
            vehicles: vec![3, 3],
            ..RemoteSpec::default()
        };
        assert!(twice.validate(6).unwrap_err().message.contains("once"));
    }
}
