//! The channels of a recording: every schema and channel, registered up front in a fixed
//! order (the truth, the true disturbances, then per vehicle sensor, actuation, control, v2v and observer, then the
//! events, the log, the scene and the transforms).

use std::collections::BTreeMap;

use mcap::{McapError, Writer};
use platoon_model::topics::mcap as topic;
use platoon_model::{Beacon, Control, ObserverTelemetry};
use serde_json::Value;

use super::schemas::{
    disturbance_schema, event_schema, truth_schema, FRAME_TRANSFORM_SCHEMA, LOG_SCHEMA,
    SCENE_UPDATE_SCHEMA,
};
use super::sink::Chan;
use super::split::PartFile;
use crate::cdr::{
    ActuationRecord, CdrMessage, SensorRecord, MESSAGE_ENCODING as CDR_MESSAGE_ENCODING,
    SCHEMA_ENCODING as CDR_SCHEMA_ENCODING,
};
use crate::ros2_msgs::ros2_type_of;

const JSON: &str = "json";
const JSONSCHEMA: &str = "jsonschema";

/// How a recording encodes its topics (`platoon run --profile`). The per-vehicle streams are
/// CDR in both; the others differ.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Profile {
    /// The truth, the disturbances and the events in JSON with JSON Schemas derived from the
    /// types; `/scene`, `/tf` and `/log` in JSON with Foxglove's schemas. MCAP header profile "".
    #[default]
    Default,
    /// Every channel CDR with a `ros2msg` schema (`crate::ros2_msgs`), MCAP header profile
    /// `ros2`: what ROS 2's bag tools and `rosbags` read.
    Ros2,
}

impl Profile {
    /// The names `--profile` takes.
    pub const NAMES: [&'static str; 2] = ["default", "ros2"];

    /// Its name on the command line and in the recording's metadata.
    pub fn name(self) -> &'static str {
        match self {
            Profile::Default => "default",
            Profile::Ros2 => "ros2",
        }
    }

    /// The profile named `name`.
    pub fn from_name(name: &str) -> Option<Profile> {
        match name {
            "default" => Some(Profile::Default),
            "ros2" => Some(Profile::Ros2),
            _ => None,
        }
    }

    /// The MCAP header's `profile`.
    pub fn header(self) -> &'static str {
        match self {
            Profile::Default => "",
            Profile::Ros2 => "ros2",
        }
    }
}

/// One channel of a recording, as a live viewer advertises it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelSpec {
    pub topic: String,
    /// Message encoding (`json` or `cdr`).
    pub encoding: &'static str,
    pub schema_name: String,
    /// Schema encoding (`jsonschema` or `ros2msg`).
    pub schema_encoding: &'static str,
    pub schema: String,
}

pub(super) struct VehicleChans {
    pub(super) sensor: usize,
    pub(super) actuation: usize,
    pub(super) control: usize,
    pub(super) v2v: usize,
    pub(super) observer: Option<usize>,
}

/// Every schema and channel of a recording, registered up front (indices into `chans`).
pub(super) struct Layout {
    pub(super) chans: Vec<Chan>,
    pub(super) names: Vec<String>,
    pub(super) specs: Vec<ChannelSpec>,
    pub(super) truth_ch: usize,
    pub(super) disturbance_ch: usize,
    pub(super) events_ch: usize,
    pub(super) log_ch: usize,
    pub(super) scene_ch: usize,
    pub(super) tf_ch: usize,
    pub(super) vehicles: Vec<VehicleChans>,
}

/// (schema name, message encoding, schema encoding, schema) of every schema of a recording in
/// `profile`, in the order [`Layout::register`] indexes them.
fn schemas_of(profile: Profile) -> Vec<(&'static str, &'static str, &'static str, String)> {
    let own = |v: Value| serde_json::to_string(&v).expect("a JSON value serializes");
    let json = |name: &'static str, text: String| (name, JSON, JSONSCHEMA, text);
    let cdr = |name: &'static str, text: &str| {
        (
            name,
            CDR_MESSAGE_ENCODING,
            CDR_SCHEMA_ENCODING,
            text.to_string(),
        )
    };
    // the topics beyond the per-vehicle streams in the ros2 profile
    let ros2 = |topic: &str| {
        let (name, text) = ros2_type_of(topic).expect("a topic of the ros2 profile");
        cdr(name, text)
    };
    // (schema name, message encoding, schema encoding, schema)
    let mut schemas: Vec<(&'static str, &'static str, &'static str, String)> = vec![
        json("platoon.TruthSample", own(truth_schema())),
        cdr(SensorRecord::SCHEMA_NAME, SensorRecord::SCHEMA),
        cdr(ActuationRecord::SCHEMA_NAME, ActuationRecord::SCHEMA),
        cdr(Control::SCHEMA_NAME, Control::SCHEMA),
        cdr(Beacon::SCHEMA_NAME, Beacon::SCHEMA),
        cdr(ObserverTelemetry::SCHEMA_NAME, ObserverTelemetry::SCHEMA),
        json("platoon.Event", own(event_schema())),
        json("foxglove.Log", LOG_SCHEMA.to_string()),
        json("foxglove.SceneUpdate", SCENE_UPDATE_SCHEMA.to_string()),
        json(
            "foxglove.FrameTransform",
            FRAME_TRANSFORM_SCHEMA.to_string(),
        ),
        json("platoon.DisturbanceTruth", own(disturbance_schema())),
    ];
    if profile == Profile::Ros2 {
        let [truth, event, log, scene, tf, disturbance] = [
            topic::TRUTH,
            topic::EVENTS,
            topic::LOG,
            topic::SCENE,
            topic::TF,
            topic::DISTURBANCE,
        ]
        .map(ros2);
        for (i, s) in [
            (0, truth),
            (6, event),
            (7, log),
            (8, scene),
            (9, tf),
            (10, disturbance),
        ] {
            schemas[i] = s;
        }
    }
    schemas
}

impl Layout {
    /// Registers the schemas and the channels of a platoon of `n` followers (in the MCAP
    /// file, if there is one).
    pub(super) fn register(
        mut w: Option<&mut Writer<PartFile>>,
        n: usize,
        profile: Profile,
    ) -> Result<Layout, McapError> {
        let schemas = schemas_of(profile);
        let mut ids = Vec::with_capacity(schemas.len());
        for (name, _, schema_encoding, data) in &schemas {
            ids.push(match w.as_deref_mut() {
                Some(w) => w.add_schema(name, schema_encoding, data.as_bytes())?,
                None => 0,
            });
        }
        let [truth_s, sensor_s, actuation_s, control_s, beacon_s, observer_s, event_s, log_s, scene_s, tf_s, disturbance_s] =
            [0usize, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10];

        let mut chans = Vec::new();
        let mut names = Vec::new();
        let mut specs = Vec::new();
        // rosbag2's MCAP storage gives every channel its QoS profiles (none here)
        let metadata = match profile {
            Profile::Default => BTreeMap::new(),
            Profile::Ros2 => BTreeMap::from([("offered_qos_profiles".to_string(), String::new())]),
        };
        let mut channel = |schema: usize, topic: &str| -> Result<usize, McapError> {
            let (schema_name, encoding, schema_encoding, text) = &schemas[schema];
            let id = match w.as_deref_mut() {
                Some(w) => w.add_channel(ids[schema], topic, encoding, &metadata)?,
                None => 0,
            };
            let index = chans.len();
            chans.push(Chan {
                index,
                id,
                sequence: 0,
                bytes: 0,
                written: 0,
                keep_every: 1,
            });
            names.push(topic.to_string());
            specs.push(ChannelSpec {
                topic: topic.to_string(),
                encoding,
                schema_name: schema_name.to_string(),
                schema_encoding,
                schema: text.clone(),
            });
            Ok(index)
        };
        let truth_ch = channel(truth_s, topic::TRUTH)?;
        let disturbance_ch = channel(disturbance_s, topic::DISTURBANCE)?;
        let mut vehicles = Vec::with_capacity(n + 1);
        for i in 0..=n {
            let sensor = channel(sensor_s, &topic::sensor(i))?;
            let actuation = channel(actuation_s, &topic::actuation(i))?;
            let control = channel(control_s, &topic::control(i))?;
            let v2v = channel(beacon_s, &topic::v2v(i))?;
            let observer = match i {
                0 => None,
                _ => Some(channel(observer_s, &topic::observer(i))?),
            };
            vehicles.push(VehicleChans {
                sensor,
                actuation,
                control,
                v2v,
                observer,
            });
        }
        let events_ch = channel(event_s, topic::EVENTS)?;
        let log_ch = channel(log_s, topic::LOG)?;
        let scene_ch = channel(scene_s, topic::SCENE)?;
        let tf_ch = channel(tf_s, topic::TF)?;
        Ok(Layout {
            chans,
            names,
            specs,
            truth_ch,
            disturbance_ch,
            events_ch,
            log_ch,
            scene_ch,
            tf_ch,
            vehicles,
        })
    }
}
