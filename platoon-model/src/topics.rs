//! Every stream of a run, declared once: its iceoryx2 service, payload, who publishes and who
//! reads it, how it is delivered, and the MCAP topics it is recorded on. `platoon-ipc`
//! opens services from these declarations, the recorder names its channels with them, and
//! `docs/ARCHITECTURE.md` prints the same table (a test keeps them in step).
//!
//! ```
//! use platoon_model::topics::{self, Delivery};
//! assert_eq!(topics::SENSOR.service(3), "platoon/sensor/3");
//! assert_eq!(topics::SENSOR.delivery, Delivery::Latest);
//! assert_eq!(topics::mcap::sensor(3), "/vehicle/3/sensor");
//! assert!(topics::STREAMS.iter().all(|s| s.payload.len() > 0));
//! ```

/// How a stream treats a reader that falls behind.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Delivery {
    /// Lossless: the publisher waits for room (a slow reader slows it down). Only for readers
    /// that are always alive: the plant and the recorder.
    Lossless,
    /// A ring of the newest samples: the publisher never waits; a stopped or dead reader
    /// loses the oldest. For readers that may be faulted: the agents.
    Latest,
}

/// One stream of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stream {
    /// iceoryx2 service name; `{i}` stands for a vehicle id.
    pub pattern: &'static str,
    /// Payload type (in `platoon_model`).
    pub payload: &'static str,
    pub from: &'static str,
    pub to: &'static str,
    pub delivery: Delivery,
    /// MCAP topics recorded from it; `{i}` stands for a vehicle id.
    pub recorded_as: &'static [&'static str],
}

impl Stream {
    /// The service name for vehicle `i` (ignored for platoon-wide streams).
    pub fn service(&self, i: usize) -> String {
        self.pattern.replace("{i}", &i.to_string())
    }

    /// One service per vehicle.
    pub fn per_vehicle(&self) -> bool {
        self.pattern.contains("{i}")
    }
}

/// Plant -> agent i: what its sensors measure.
pub const SENSOR: Stream = Stream {
    pattern: "platoon/sensor/{i}",
    payload: "SensorSample",
    from: "plant",
    to: "agent i",
    delivery: Delivery::Latest,
    recorded_as: &[],
};

/// Agent i -> agents i-1 and i+1: its beacon (V2V).
pub const V2V: Stream = Stream {
    pattern: "platoon/v2v/{i}",
    payload: "Beacon",
    from: "agent i",
    to: "agents i-1, i+1",
    delivery: Delivery::Latest,
    recorded_as: &[],
};

/// Agent i -> plant: its control (or its join and announcement).
pub const CONTROL: Stream = Stream {
    pattern: "platoon/control/{i}",
    payload: "ControlMsg",
    from: "agent i",
    to: "plant",
    delivery: Delivery::Lossless,
    recorded_as: &[],
};

/// Agent i -> recorder: control, beacon and internals as sent.
pub const RECORD: Stream = Stream {
    pattern: "platoon/record/{i}",
    payload: "AgentRecord",
    from: "agent i",
    to: "recorder",
    delivery: Delivery::Lossless,
    recorded_as: &[
        "/vehicle/{i}/control",
        "/vehicle/{i}/v2v",
        "/vehicle/{i}/observer",
    ],
};

/// Plant -> recorder: per step, one row per vehicle (truth, sensor, applied control, modes).
pub const PLANT: Stream = Stream {
    pattern: "platoon/plant",
    payload: "[PlantRow]",
    from: "plant",
    to: "recorder",
    delivery: Delivery::Lossless,
    recorded_as: &[
        "/plant/truth",
        "/plant/disturbance",
        "/vehicle/{i}/sensor",
        "/vehicle/{i}/actuation",
    ],
};

/// Plant -> recorder: fault, detection and deadline events.
pub const EVENTS: Stream = Stream {
    pattern: "platoon/events",
    payload: "EventWire",
    from: "plant",
    to: "recorder",
    delivery: Delivery::Lossless,
    recorded_as: &["/platoon/events"],
};

/// Plant -> supervisor: kill, stop, continue or restart an agent process now.
pub const REQUESTS: Stream = Stream {
    pattern: "platoon/requests",
    payload: "ProcessRequest",
    from: "plant",
    to: "supervisor",
    delivery: Delivery::Lossless,
    recorded_as: &[],
};

/// Supervisor -> plant: agent processes that ended or stopped unscheduled, the end of a run.
pub const NOTICES: Stream = Stream {
    pattern: "platoon/notices",
    payload: "SupervisorNotice",
    from: "supervisor",
    to: "plant",
    delivery: Delivery::Lossless,
    recorded_as: &[],
};

/// Every publish-subscribe stream.
pub const STREAMS: [Stream; 8] = [
    SENSOR, V2V, CONTROL, RECORD, PLANT, EVENTS, REQUESTS, NOTICES,
];

/// Wake-up events (iceoryx2 event services).
pub mod wake {
    /// The plant published a step's sensor samples (agents wake) or its record (the recorder
    /// wakes).
    pub const TICK: &str = "platoon/tick";
    /// An agent published its control, or the supervisor a notice (the plant wakes).
    pub const DONE: &str = "platoon/done";
    /// The plant published a process request (the supervisor wakes).
    pub const SUPERVISE: &str = "platoon/supervise";
}

/// MCAP topic names.
pub mod mcap {
    /// Ground truth, one message per step (the contract).
    pub const TRUTH: &str = "/plant/truth";
    /// The followers' true kinematic disturbances, one message per step.
    pub const DISTURBANCE: &str = "/plant/disturbance";
    pub const EVENTS: &str = "/platoon/events";
    pub const LOG: &str = "/log";
    pub const SCENE: &str = "/scene";
    pub const TF: &str = "/tf";

    pub fn sensor(i: usize) -> String {
        format!("/vehicle/{i}/sensor")
    }
    pub fn actuation(i: usize) -> String {
        format!("/vehicle/{i}/actuation")
    }
    pub fn control(i: usize) -> String {
        format!("/vehicle/{i}/control")
    }
    pub fn v2v(i: usize) -> String {
        format!("/vehicle/{i}/v2v")
    }
    pub fn observer(i: usize) -> String {
        format!("/vehicle/{i}/observer")
    }
}

/// The stream table as Markdown (for `docs/ARCHITECTURE.md`).
pub fn markdown_table() -> String {
    let mut s = String::from(
        "| service | payload | from | to | delivery | recorded as |\n|---|---|---|---|---|---|\n",
    );
    for st in STREAMS {
        let delivery = match st.delivery {
            Delivery::Lossless => "lossless",
            Delivery::Latest => "newest only",
        };
        let recorded = if st.recorded_as.is_empty() {
            "-".to_string()
        } else {
            st.recorded_as
                .iter()
                .map(|t| format!("`{t}`"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        s.push_str(&format!(
            "| `{}` | `{}` | {} | {} | {} | {} |\n",
            st.pattern, st.payload, st.from, st.to, delivery, recorded
        ));
    }
    for (name, what) in [
        (wake::TICK, "event: plant -> agents, recorder"),
        (wake::DONE, "event: agents, supervisor -> plant"),
        (wake::SUPERVISE, "event: plant -> supervisor"),
    ] {
        s.push_str(&format!("| `{name}` | - | {what} | | | - |\n"));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn architecture_document_prints_the_stream_table_of_this_registry() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/ARCHITECTURE.md");
        let doc = std::fs::read_to_string(path).unwrap_or_default();
        assert!(
            doc.contains(&markdown_table()),
            "docs/ARCHITECTURE.md does not hold the current stream table; paste:\n{}",
            markdown_table()
        );
    }

    #[test]
    fn streams_read_by_agents_never_make_a_publisher_wait() {
        for s in STREAMS {
            if s.to.contains("agent") {
                assert_eq!(s.delivery, Delivery::Latest, "{}", s.pattern);
            }
        }
        let names: std::collections::BTreeSet<&str> = STREAMS.iter().map(|s| s.pattern).collect();
        assert_eq!(
            names.len(),
            STREAMS.len(),
            "a service name is declared twice"
        );
    }
}
