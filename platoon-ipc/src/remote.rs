//! The Zenoh side of a remote vehicle (`[remote]`, docs/remote.md, "A vehicle on another host"):
//! the sessions, the key expressions named after the run, the payloads on the wire and the run's
//! description a remote agent asks for when it joins.
//!
//! A remote vehicle's streams keep their iceoryx2 names under `platoon/<run>/`, where `<run>`
//! is the run's iceoryx2 prefix without its trailing `_`:
//!
//! | key | from | to | payload |
//! |---|---|---|---|
//! | `platoon/<run>/sensor/<i>` | bridge (the plant's sample; it is also the tick) | agent | `SensorSample` |
//! | `platoon/<run>/v2v/<i-1>`, `.../v2v/<i+1>` | bridge (the neighbours' beacons) | agent | `Beacon` |
//! | `platoon/<run>/v2v/<i>` | agent | bridge | `Beacon` |
//! | `platoon/<run>/record/<i>` | agent | bridge | `AgentRecord` |
//! | `platoon/<run>/control/<i>` | agent (it is also the done) | bridge | `ControlMsg` |
//! | `platoon/<run>/bridge/<i>/run` | bridge (queryable) | agent | [`RunInfo`] |
//! | `platoon/<run>/bridge/<i>/alive`, `.../agent/<i>/alive` | liveliness tokens | | |
//!
//! Payloads are the `#[repr(C)]` structs of the agent protocol, byte for byte (both hosts must
//! have the same byte order; the run's description says which). Every key is published
//! reliably, blocking on congestion, without batching (`express`), and all go over one TCP
//! link, in order: the bridge sends a step's neighbour beacons before its sample, and the agent
//! its beacon and record before its control, as on iceoryx2.

use platoon_model::{AgentRecord, Beacon, ControlMsg, SensorSample};
use std::time::Duration;
use zenoh::{Config, Session, Wait};

/// Why a Zenoh link could not be set up or went away.
#[derive(Debug, thiserror::Error)]
pub enum RemoteError {
    /// Zenoh refused an operation.
    #[error("zenoh: cannot {what} on {endpoint}: {message}")]
    Zenoh {
        what: &'static str,
        endpoint: String,
        message: String,
    },
    /// Nobody answered for the vehicle at the endpoint.
    #[error("no platoon run offers vehicle {vehicle} at {endpoint} (waited {waited_s} s)")]
    NoRun {
        vehicle: usize,
        endpoint: String,
        waited_s: u64,
    },
    /// The run's description is not one this program reads.
    #[error("the run's description from {endpoint} is malformed: {message}")]
    BadRunInfo { endpoint: String, message: String },
    /// The other side's session went away (its process ended, or the connection dropped).
    #[error("the Zenoh link to the {peer} was lost")]
    LinkLost { peer: &'static str },
    /// A message of the wrong size.
    #[error("a message on `{key}` has {got} bytes, expected {expected}")]
    BadPayload {
        key: String,
        got: usize,
        expected: usize,
    },
}

/// How long a silent link lives: keep-alives every lease / 4, the link closed after a lease
/// without any.
pub const LEASE: Duration = Duration::from_secs(2);

fn config(mode: &str, endpoint: &str) -> Result<Config, RemoteError> {
    let mut c = Config::default();
    let mut set = |key: &str, value: String| {
        c.insert_json5(key, &value).map_err(|e| RemoteError::Zenoh {
            what: "configure",
            endpoint: endpoint.to_string(),
            message: format!("{key}: {e}"),
        })
    };
    set("mode", format!("\"{mode}\""))?;
    // nothing but the one endpoint: no multicast scouting
    set("scouting/multicast/enabled", "false".into())?;
    set("transport/link/tx/lease", LEASE.as_millis().to_string())?;
    set("transport/link/tx/keep_alive", "4".into())?;
    let endpoints = format!("[\"{endpoint}\"]");
    if mode == "client" {
        set("connect/endpoints", endpoints)?;
        set("listen/endpoints", "[]".into())?;
    } else {
        set("listen/endpoints", endpoints)?;
        set("connect/endpoints", "[]".into())?;
    }
    Ok(c)
}

/// A session that listens on `endpoint` (`tcp/HOST:PORT`) and nowhere else: the bridge's.
pub fn listen(endpoint: &str) -> Result<Session, RemoteError> {
    let c = config("peer", endpoint)?;
    zenoh::open(c).wait().map_err(|e| RemoteError::Zenoh {
        what: "listen",
        endpoint: endpoint.to_string(),
        message: e.to_string(),
    })
}

/// A session connected to `endpoint`, trying for up to `timeout`: the remote agent's.
pub fn connect(endpoint: &str, timeout: Duration) -> Result<Session, RemoteError> {
    let mut c = config("client", endpoint)?;
    let zerr = |e: zenoh::Error| RemoteError::Zenoh {
        what: "connect",
        endpoint: endpoint.to_string(),
        message: e.to_string(),
    };
    c.insert_json5("connect/timeout_ms", &timeout.as_millis().to_string())
        .map_err(zerr)?;
    c.insert_json5(
        "connect/retry",
        r#"{"period_init_ms": 50, "period_max_ms": 500, "period_increase_factor": 2}"#,
    )
    .map_err(zerr)?;
    zenoh::open(c).wait().map_err(zerr)
}

/// The key expressions of one run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RemoteKeys {
    prefix: String,
}

impl RemoteKeys {
    /// The keys of the run whose iceoryx2 prefix is `iox_prefix` (`plt<pid>x<nonce>_`).
    pub fn for_prefix(iox_prefix: &str) -> RemoteKeys {
        RemoteKeys::named(iox_prefix.trim_end_matches('_'))
    }

    /// The keys of the run named `run`.
    pub fn named(run: &str) -> RemoteKeys {
        RemoteKeys {
            prefix: format!("platoon/{run}"),
        }
    }

    /// The run's name in the keys.
    pub fn run(&self) -> &str {
        &self.prefix["platoon/".len()..]
    }

    pub fn sensor(&self, i: usize) -> String {
        format!("{}/sensor/{i}", self.prefix)
    }
    pub fn v2v(&self, i: usize) -> String {
        format!("{}/v2v/{i}", self.prefix)
    }
    pub fn record(&self, i: usize) -> String {
        format!("{}/record/{i}", self.prefix)
    }
    pub fn control(&self, i: usize) -> String {
        format!("{}/control/{i}", self.prefix)
    }
    pub fn run_info(&self, i: usize) -> String {
        format!("{}/bridge/{i}/run", self.prefix)
    }
    pub fn bridge_alive(&self, i: usize) -> String {
        format!("{}/bridge/{i}/alive", self.prefix)
    }
    pub fn agent_alive(&self, i: usize) -> String {
        format!("{}/agent/{i}/alive", self.prefix)
    }
}

/// The query a remote agent of vehicle `i` sends to find its run (any run's bridge of `i`).
pub fn run_info_query(i: usize) -> String {
    format!("platoon/*/bridge/{i}/run")
}

/// A payload of the agent protocol that goes over Zenoh as its bytes.
///
/// # Safety
/// Implemented only for `#[repr(C)]` structs without implicit padding (the agent protocol's
/// explicit `_reserved` fields; `platoon_model::layout` checks it) whose fields take any bit
/// pattern (integers and floats).
pub unsafe trait Wire: Copy + 'static {}
// SAFETY: repr(C) plain-old-data without padding, see docs/AGENT-PROTOCOL.md section 4.
unsafe impl Wire for SensorSample {}
// SAFETY: as above.
unsafe impl Wire for Beacon {}
// SAFETY: as above.
unsafe impl Wire for AgentRecord {}
// SAFETY: as above.
unsafe impl Wire for ControlMsg {}

/// The bytes of `value`.
pub fn encode<T: Wire>(value: &T) -> Vec<u8> {
    // SAFETY: T is plain data without padding (Wire), so all its bytes are initialised.
    unsafe {
        std::slice::from_raw_parts((value as *const T).cast::<u8>(), std::mem::size_of::<T>())
    }
    .to_vec()
}

/// The value of `bytes`, received on `key`.
pub fn decode<T: Wire>(key: &str, bytes: &[u8]) -> Result<T, RemoteError> {
    let expected = std::mem::size_of::<T>();
    if bytes.len() != expected {
        return Err(RemoteError::BadPayload {
            key: key.to_string(),
            got: bytes.len(),
            expected,
        });
    }
    // SAFETY: the length is T's, and any bit pattern is a T (Wire); read_unaligned copies.
    Ok(unsafe { std::ptr::read_unaligned(bytes.as_ptr().cast::<T>()) })
}

/// What a remote agent learns from the bridge: the run, its pacing and its resolved scenario.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunInfo {
    pub run: String,
    pub vehicle: usize,
    pub realtime: bool,
    /// The resolved scenario, TOML (every key present).
    pub scenario_toml: String,
}

const RUN_INFO_MAGIC: &str = "platoon-remote 1";

fn byte_order() -> &'static str {
    if cfg!(target_endian = "little") {
        "little"
    } else {
        "big"
    }
}

impl RunInfo {
    pub fn encode(&self) -> String {
        format!(
            "{RUN_INFO_MAGIC}\nrun {}\nvehicle {}\nmode {}\nendian {}\n\n{}",
            self.run,
            self.vehicle,
            if self.realtime {
                "realtime"
            } else {
                "lockstep"
            },
            byte_order(),
            self.scenario_toml
        )
    }

    /// Reads a description from `endpoint`; refuses one of another byte order.
    pub fn decode(endpoint: &str, text: &str) -> Result<RunInfo, RemoteError> {
        let bad = |message: String| RemoteError::BadRunInfo {
            endpoint: endpoint.to_string(),
            message,
        };
        let (head, scenario) = text
            .split_once("\n\n")
            .ok_or_else(|| bad("no blank line before the scenario".into()))?;
        let mut lines = head.lines();
        if lines.next() != Some(RUN_INFO_MAGIC) {
            return Err(bad(format!("it does not start with `{RUN_INFO_MAGIC}`")));
        }
        let mut field = |name: &str| {
            lines
                .next()
                .and_then(|l| l.strip_prefix(name))
                .and_then(|l| l.strip_prefix(' '))
                .map(str::to_string)
                .ok_or_else(|| bad(format!("no `{name}` line")))
        };
        let run = field("run")?;
        let vehicle = field("vehicle")?
            .parse()
            .map_err(|_| bad("the vehicle is not a number".into()))?;
        let realtime = match field("mode")?.as_str() {
            "lockstep" => false,
            "realtime" => true,
            m => return Err(bad(format!("unknown mode `{m}`"))),
        };
        let endian = field("endian")?;
        if endian != byte_order() {
            return Err(bad(format!(
                "the platoon's host is {endian}-endian, this one {}-endian",
                byte_order()
            )));
        }
        Ok(RunInfo {
            run,
            vehicle,
            realtime,
            scenario_toml: scenario.to_string(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn payloads_and_the_run_description_go_over_the_wire_unchanged() {
        let b = Beacon {
            step: 7,
            vehicle: 3,
            v: 2.5,
            e_theta: -1e-9,
            ..Beacon::default()
        };
        let bytes = encode(&b);
        assert_eq!(bytes.len(), 56);
        let back: Beacon = decode("k", &bytes).unwrap();
        assert_eq!(back.step, 7);
        assert_eq!(back.e_theta.to_bits(), b.e_theta.to_bits());
        assert!(matches!(
            decode::<Beacon>("k", &bytes[1..]),
            Err(RemoteError::BadPayload { got: 55, .. })
        ));
        let info = RunInfo {
            run: "plt1x2".into(),
            vehicle: 3,
            realtime: true,
            scenario_toml: "name = \"x\"\n\n[time]\n".into(),
        };
        assert_eq!(RunInfo::decode("e", &info.encode()).unwrap(), info);
        assert!(RunInfo::decode("e", "hello\n\n").is_err());
        let k = RemoteKeys::for_prefix("plt12x00ff_");
        assert_eq!(k.run(), "plt12x00ff");
        assert_eq!(k.sensor(3), "platoon/plt12x00ff/sensor/3");
        assert_eq!(run_info_query(3), "platoon/*/bridge/3/run");
    }
}
