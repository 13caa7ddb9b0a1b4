//! The ROS 2 messages of the topics that are JSON in the default profile: what the `ros2`
//! profile records (`platoon run --profile ros2`) and what `platoon export --ros2` converts to.
//!
//! | topic                | ROS 2 type                      | from                               |
//! |----------------------|---------------------------------|------------------------------------|
//! | `/plant/truth`       | `platoon_msgs/msg/Truth`        | [`TruthSample`], field for field   |
//! | `/plant/disturbance` | `platoon_msgs/msg/Disturbance`  | [`DisturbanceTruth`]               |
//! | `/platoon/events`    | `platoon_msgs/msg/Event`        | [`Event`]: typed fields, the detail as JSON text |
//! | `/log`               | `rcl_interfaces/msg/Log`        | a log line (levels 10-50)          |
//! | `/tf`                | `tf2_msgs/msg/TFMessage`        | one transform per message          |
//! | `/scene`             | `foxglove_msgs/msg/SceneUpdate` | the 3D view (`writer::scene`)      |
//!
//! The `platoon_msgs` types are declared once, here (and the per-vehicle streams in
//! [`crate::cdr`]); `ros2/platoon_msgs` (the package a ROS 2 workspace builds) is generated
//! from those declarations. `rcl_interfaces/msg/Log` and `tf2_msgs/msg/TFMessage` are ROS 2's
//! own definitions; `foxglove_msgs/msg/SceneUpdate` is the definition Foxglove publishes for
//! ROS 2 (vendored from npm `@foxglove/schemas` 2.1.0:
//! `platoon-recording/schemas/foxglove_msgs/`), with the two `builtin_interfaces` types it uses
//! appended so that a reader needs nothing but the file.
//!
//! ```
//! use platoon_model::{ErrorTruth, TruthSample, VehicleTruth};
//! use platoon_recording::{CdrMessage, CdrWriter};
//!
//! let truth = TruthSample {
//!     step: 3,
//!     t: 0.003,
//!     vehicles: vec![VehicleTruth { id: 0, x: 1.0, ..VehicleTruth::default() }],
//!     errors: vec![ErrorTruth { id: 1, e_x: -0.5, ..ErrorTruth::default() }],
//! };
//! let mut buf = Vec::new();
//! truth.encode(&mut CdrWriter::new(&mut buf));
//! assert_eq!(TruthSample::decode(&buf).unwrap(), truth);
//! ```

use crate::cdr::{CdrDecodeError, CdrMessage, CdrReader, CdrWriter};
use platoon_model::{
    DisturbanceTruth, ErrorTruth, Event, TrueDisturbance, TruthSample, VehicleTruth,
};

/// The separator before a nested type in a `ros2msg` schema.
macro_rules! nested {
    ($name:literal) => {
        concat!(
            "================================================================================\n",
            "MSG: ",
            $name,
            "\n"
        )
    };
}

/// `platoon_msgs/msg/Truth`: `/plant/truth`.
pub const TRUTH_SCHEMA: &str = concat!(
    "# Ground truth at one step (/plant/truth): the plant's true states and the true relative\n",
    "# posture errors (2)-(3) of the followers.\n",
    "uint64 step\n",
    "float64 t # simulation time [s]\n",
    "VehicleTruth[] vehicles # the leader first, in id order\n",
    "ErrorTruth[] errors # the followers 1..n\n",
    nested!("platoon_msgs/VehicleTruth"),
    "# The true state of vehicle `id`.\n",
    "uint32 id\n",
    "float64 x # [m]\n",
    "float64 y # [m]\n",
    "float64 theta # heading [rad]\n",
    "float64 v # speed [m/s]\n",
    "float64 omega # yaw rate, disturbance included [rad/s]\n",
    nested!("platoon_msgs/ErrorTruth"),
    "# The true relative posture errors (2)-(3) of follower `id`.\n",
    "uint32 id\n",
    "float64 e_x # [m]\n",
    "float64 e_y # [m]\n",
    "float64 e_theta # [rad]\n",
);

/// `platoon_msgs/msg/Disturbance`: `/plant/disturbance`.
pub const DISTURBANCE_SCHEMA: &str = concat!(
    "# The true kinematic disturbances of the followers at one step (/plant/disturbance).\n",
    "uint64 step\n",
    "float64 t # simulation time [s]\n",
    "TrueDisturbance[] followers # the followers 1..n\n",
    nested!("platoon_msgs/TrueDisturbance"),
    "# The true kinematic disturbances of follower `id`: delta of (7), the error rates (4)-(6).\n",
    "uint32 id\n",
    "float64[3] delta # delta_x, delta_y, delta_theta [m/s, m/s, rad/s]\n",
    "float64[3] e_dot # e-dot_x, e-dot_y, e-dot_theta [m/s, m/s, rad/s]\n",
);

/// `platoon_msgs/msg/Event`: `/platoon/events`.
pub const EVENT_SCHEMA: &str = concat!(
    "# One event of a run (/platoon/events): a process started or ended, a fault, a mode, ...\n",
    "uint64 step\n",
    "float64 t # simulation time [s]\n",
    "int32 vehicle # the vehicle concerned, -1 for none\n",
    "string kind # process_start, fault_detected, mode_entered, ...\n",
    "string detail # the kind's fields, as a JSON object\n",
);

/// `builtin_interfaces/Time` and `Duration`, appended to the schemas that use them.
macro_rules! builtin_time {
    () => {
        concat!(
            nested!("builtin_interfaces/Time"),
            "int32 sec\n",
            "uint32 nanosec\n",
        )
    };
}

/// `rcl_interfaces/msg/Log`, as ROS 2 defines it.
pub const LOG_SCHEMA: &str = concat!(
    "byte DEBUG=10\n",
    "byte INFO=20\n",
    "byte WARN=30\n",
    "byte ERROR=40\n",
    "byte FATAL=50\n",
    "builtin_interfaces/Time stamp\n",
    "uint8 level\n",
    "string name\n",
    "string msg\n",
    "string file\n",
    "string function\n",
    "uint32 line\n",
    builtin_time!(),
);

/// `tf2_msgs/msg/TFMessage`, as ROS 2 defines it.
pub const TF_SCHEMA: &str = concat!(
    "geometry_msgs/TransformStamped[] transforms\n",
    nested!("geometry_msgs/TransformStamped"),
    "std_msgs/Header header\n",
    "string child_frame_id\n",
    "Transform transform\n",
    nested!("std_msgs/Header"),
    "builtin_interfaces/Time stamp\n",
    "string frame_id\n",
    builtin_time!(),
    nested!("geometry_msgs/Transform"),
    "Vector3 translation\n",
    "Quaternion rotation\n",
    nested!("geometry_msgs/Vector3"),
    "float64 x\n",
    "float64 y\n",
    "float64 z\n",
    nested!("geometry_msgs/Quaternion"),
    "float64 x 0\n",
    "float64 y 0\n",
    "float64 z 0\n",
    "float64 w 1\n",
);

/// `foxglove_msgs/msg/SceneUpdate` as Foxglove defines it for ROS 2, and the two
/// `builtin_interfaces` types it uses.
pub const SCENE_UPDATE_SCHEMA: &str = concat!(
    include_str!("../schemas/foxglove_msgs/SceneUpdate.msg"),
    "\n",
    builtin_time!(),
    nested!("builtin_interfaces/Duration"),
    "int32 sec\n",
    "uint32 nanosec\n",
);

pub const TRUTH_TYPE: &str = "platoon_msgs/msg/Truth";
pub const DISTURBANCE_TYPE: &str = "platoon_msgs/msg/Disturbance";
pub const EVENT_TYPE: &str = "platoon_msgs/msg/Event";
pub const LOG_TYPE: &str = "rcl_interfaces/msg/Log";
pub const TF_TYPE: &str = "tf2_msgs/msg/TFMessage";
pub const SCENE_UPDATE_TYPE: &str = "foxglove_msgs/msg/SceneUpdate";

/// The `platoon_msgs` types of the topics beyond the per-vehicle streams, for the package:
/// (name, schema).
pub(crate) const TOPIC_PLATOON_MSGS: [(&str, &str); 3] = [
    (TRUTH_TYPE, TRUTH_SCHEMA),
    (DISTURBANCE_TYPE, DISTURBANCE_SCHEMA),
    (EVENT_TYPE, EVENT_SCHEMA),
];

/// The ROS 2 type and `ros2msg` schema of `topic` in the `ros2` profile (the per-vehicle
/// streams: [`crate::cdr::schema_of_stream`]); `None` for another topic.
pub fn ros2_type_of(topic: &str) -> Option<(&'static str, &'static str)> {
    use platoon_model::topics::mcap as t;
    Some(match topic {
        t::TRUTH => (TRUTH_TYPE, TRUTH_SCHEMA),
        t::DISTURBANCE => (DISTURBANCE_TYPE, DISTURBANCE_SCHEMA),
        t::EVENTS => (EVENT_TYPE, EVENT_SCHEMA),
        t::LOG => (LOG_TYPE, LOG_SCHEMA),
        t::TF => (TF_TYPE, TF_SCHEMA),
        t::SCENE => (SCENE_UPDATE_TYPE, SCENE_UPDATE_SCHEMA),
        _ => return None,
    })
}

/// A sequence's length as CDR writes it.
fn count(len: usize) -> u32 {
    u32::try_from(len).expect("a sequence of more than 2^32 elements")
}

impl CdrMessage for TruthSample {
    const SCHEMA_NAME: &'static str = TRUTH_TYPE;
    const SCHEMA: &'static str = TRUTH_SCHEMA;

    fn encode(&self, w: &mut CdrWriter<'_>) {
        w.u64(self.step);
        w.f64(self.t);
        w.u32(count(self.vehicles.len()));
        for v in &self.vehicles {
            w.u32(v.id);
            for x in [v.x, v.y, v.theta, v.v, v.omega] {
                w.f64(x);
            }
        }
        w.u32(count(self.errors.len()));
        for e in &self.errors {
            w.u32(e.id);
            for x in [e.e_x, e.e_y, e.e_theta] {
                w.f64(x);
            }
        }
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrDecodeError> {
        let step = r.u64("step")?;
        let t = r.f64("t")?;
        let vehicles = (0..r.sequence("vehicles", 44)?)
            .map(|_| {
                Ok(VehicleTruth {
                    id: r.u32("vehicles.id")?,
                    x: r.f64("vehicles.x")?,
                    y: r.f64("vehicles.y")?,
                    theta: r.f64("vehicles.theta")?,
                    v: r.f64("vehicles.v")?,
                    omega: r.f64("vehicles.omega")?,
                })
            })
            .collect::<Result<_, CdrDecodeError>>()?;
        let errors = (0..r.sequence("errors", 28)?)
            .map(|_| {
                Ok(ErrorTruth {
                    id: r.u32("errors.id")?,
                    e_x: r.f64("errors.e_x")?,
                    e_y: r.f64("errors.e_y")?,
                    e_theta: r.f64("errors.e_theta")?,
                })
            })
            .collect::<Result<_, CdrDecodeError>>()?;
        Ok(TruthSample {
            step,
            t,
            vehicles,
            errors,
        })
    }
}

impl CdrMessage for DisturbanceTruth {
    const SCHEMA_NAME: &'static str = DISTURBANCE_TYPE;
    const SCHEMA: &'static str = DISTURBANCE_SCHEMA;

    fn encode(&self, w: &mut CdrWriter<'_>) {
        w.u64(self.step);
        w.f64(self.t);
        w.u32(count(self.followers.len()));
        for f in &self.followers {
            w.u32(f.id);
            w.f64_array(&f.delta);
            w.f64_array(&f.e_dot);
        }
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrDecodeError> {
        let step = r.u64("step")?;
        let t = r.f64("t")?;
        let followers = (0..r.sequence("followers", 52)?)
            .map(|_| {
                Ok(TrueDisturbance {
                    id: r.u32("followers.id")?,
                    known: 1,
                    delta: r.f64_3("followers.delta")?,
                    e_dot: r.f64_3("followers.e_dot")?,
                })
            })
            .collect::<Result<_, CdrDecodeError>>()?;
        Ok(DisturbanceTruth { step, t, followers })
    }
}

/// `platoon_msgs/msg/Event` of `event`, into `buf` (appended to).
pub fn encode_event(event: &Event, buf: &mut Vec<u8>) {
    let json = serde_json::to_value(event).expect("an event serializes");
    encode_event_json(&json, buf).expect("an event serializes to its own fields");
}

/// `platoon_msgs/msg/Event` of an event as JSON (its recorded form: `step`, `t`, `vehicle`,
/// `kind` and `detail`), into `buf` (appended to); the error names the field.
pub fn encode_event_json(v: &serde_json::Value, buf: &mut Vec<u8>) -> Result<(), String> {
    let mut detail = v.get("detail").cloned().unwrap_or_default();
    if detail.is_null() {
        detail = serde_json::Value::Object(Default::default());
    }
    let vehicle = v["vehicle"].as_i64().unwrap_or(-1);
    let vehicle = i32::try_from(vehicle).map_err(|_| format!("`vehicle` {vehicle}"))?;
    let step = field_u64(v, "step")?;
    let t = field_f64(v, "t")?;
    let kind = field_str(v, "kind")?;
    let mut w = CdrWriter::new(buf);
    w.u64(step);
    w.f64(t);
    w.i32(vehicle);
    w.string(kind);
    w.string(&detail.to_string());
    Ok(())
}

/// Why a recorded `platoon_msgs/msg/Event` is not an event of this version.
#[derive(Debug, thiserror::Error)]
pub enum EventDecodeError {
    #[error(transparent)]
    Cdr(#[from] CdrDecodeError),
    #[error("`detail` is not a JSON object: {0}")]
    DetailNotJson(serde_json::Error),
    #[error("not an event of this version: {0}")]
    Event(serde_json::Error),
}

/// An [`Event`] from its `platoon_msgs/msg/Event`.
pub fn decode_event(data: &[u8]) -> Result<Event, EventDecodeError> {
    let mut r = CdrReader::new(data)?;
    let step = r.u64("step")?;
    let t = r.f64("t")?;
    let vehicle = r.i32("vehicle")?;
    let kind = r.string("kind")?;
    let detail = r.string("detail")?;
    r.finish()?;
    let detail: serde_json::Value =
        serde_json::from_str(detail).map_err(EventDecodeError::DetailNotJson)?;
    let json = serde_json::json!({
        "step": step, "t": t, "vehicle": vehicle, "kind": kind, "detail": detail,
    });
    serde_json::from_value(json).map_err(EventDecodeError::Event)
}

/// A log line as `rcl_interfaces/msg/Log`.
#[derive(Debug, Clone, PartialEq, Eq, Default, serde::Serialize)]
pub struct RclLog {
    /// The log time [ns].
    pub stamp_ns: u64,
    /// 10 DEBUG, 20 INFO, 30 WARN, 40 ERROR, 50 FATAL (0 unset).
    pub level: u8,
    pub name: String,
    pub msg: String,
    pub file: String,
    pub function: String,
    pub line: u32,
}

impl RclLog {
    /// The rcl level of a `foxglove.Log` level (1 DEBUG .. 5 FATAL; 0 unknown; above 5 is 5).
    pub fn level_of_foxglove(level: u8) -> u8 {
        level.min(5) * 10
    }

    /// The `foxglove.Log` level of an rcl level (10 .. 50 and between: 1 .. 5, rounding down).
    pub fn foxglove_level(&self) -> u8 {
        (self.level / 10).min(5)
    }
}

/// The `builtin_interfaces/Time` of `ns` (seconds saturate at `i32::MAX`, 2038).
fn write_time(w: &mut CdrWriter<'_>, ns: u64) {
    w.i32(i32::try_from(ns / 1_000_000_000).unwrap_or(i32::MAX));
    w.u32((ns % 1_000_000_000) as u32);
}

fn read_time(r: &mut CdrReader<'_>, field: &'static str) -> Result<u64, CdrDecodeError> {
    let sec = r.i32(field)?;
    let nanosec = r.u32(field)?;
    Ok(u64::try_from(sec).unwrap_or(0) * 1_000_000_000 + u64::from(nanosec))
}

/// `rcl_interfaces/msg/Log` of a line logged at `ns` with the `foxglove.Log` level `level`.
#[allow(clippy::too_many_arguments)]
pub fn encode_log(
    w: &mut CdrWriter<'_>,
    ns: u64,
    level: u8,
    name: &str,
    msg: &str,
    file: &str,
    line: u32,
) {
    write_time(w, ns);
    w.u8(RclLog::level_of_foxglove(level));
    w.string(name);
    w.string(msg);
    w.string(file);
    w.string("");
    w.u32(line);
}

/// A recorded `rcl_interfaces/msg/Log`.
pub fn decode_log(data: &[u8]) -> Result<RclLog, CdrDecodeError> {
    let mut r = CdrReader::new(data)?;
    let log = RclLog {
        stamp_ns: read_time(&mut r, "stamp")?,
        level: r.u8("level")?,
        name: r.string("name")?.to_string(),
        msg: r.string("msg")?.to_string(),
        file: r.string("file")?.to_string(),
        function: r.string("function")?.to_string(),
        line: r.u32("line")?,
    };
    r.finish()?;
    Ok(log)
}

/// One transform, `parent` -> `child` at `ns`, as a `tf2_msgs/msg/TFMessage`.
pub fn encode_tf(
    w: &mut CdrWriter<'_>,
    ns: u64,
    parent: &str,
    child: &str,
    translation: [f64; 3],
    rotation: [f64; 4],
) {
    w.u32(1);
    write_time(w, ns);
    w.string(parent);
    w.string(child);
    w.f64_array(&translation);
    w.f64_array(&rotation);
}

/// A message of the `ros2` profile's `topic` (beyond the per-vehicle streams) decoded to the
/// JSON value the default profile records for it: the truth, the disturbances and the events
/// as their types serialize, `/log` as `foxglove.Log`, `/tf` as `foxglove.FrameTransform` and
/// `/scene` as `foxglove.SceneUpdate`, so that both profiles read the same. `None` for
/// another topic.
pub fn decode_to_default_json(
    topic: &str,
    data: &[u8],
) -> Option<Result<serde_json::Value, CdrDecodeError>> {
    use platoon_model::topics::mcap as t;
    use serde_json::json;
    fn value<T: serde::Serialize>(m: T) -> serde_json::Value {
        serde_json::to_value(m).expect("a message serializes")
    }
    let time = |ns: u64| json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000});
    Some(match topic {
        t::TRUTH => TruthSample::decode(data).map(value),
        t::DISTURBANCE => DisturbanceTruth::decode(data).map(value),
        t::EVENTS => decode_event(data).map(value).map_err(|e| match e {
            EventDecodeError::Cdr(e) => e,
            other => CdrDecodeError::Invalid {
                field: "detail",
                what: other.to_string(),
            },
        }),
        t::LOG => decode_log(data).map(|l| {
            json!({
                "timestamp": time(l.stamp_ns), "level": l.foxglove_level(), "message": l.msg,
                "name": l.name, "file": l.file, "line": l.line,
            })
        }),
        t::TF => decode_tf(data).map(|(ns, parent, child, p, q)| {
            json!({
                "timestamp": time(ns), "parent_frame_id": parent, "child_frame_id": child,
                "translation": {"x": p[0], "y": p[1], "z": p[2]},
                "rotation": {"x": q[0], "y": q[1], "z": q[2], "w": q[3]},
            })
        }),
        t::SCENE => decode_scene(data),
        _ => return None,
    })
}

/// A `foxglove.SceneUpdate` in JSON (as the default profile records it) as
/// `foxglove_msgs/msg/SceneUpdate`, into `buf` (appended to): cubes, lines and texts, the
/// primitives platoon draws; a deletion or another primitive is refused, naming it.
pub fn encode_scene_json(v: &serde_json::Value, buf: &mut Vec<u8>) -> Result<(), String> {
    use serde_json::Value;
    fn items<'a>(v: &'a Value, key: &str) -> Result<&'a [Value], String> {
        v[key]
            .as_array()
            .map(Vec::as_slice)
            .ok_or_else(|| format!("`{key}`: expected an array"))
    }
    fn none(w: &mut CdrWriter<'_>, v: &Value, key: &str) -> Result<(), String> {
        match items(v, key)?.len() {
            0 => {
                w.u32(0);
                Ok(())
            }
            n => Err(format!("`{key}`: {n} of them; platoon draws none")),
        }
    }
    fn f64s(w: &mut CdrWriter<'_>, v: &Value, keys: &[&str]) -> Result<(), String> {
        keys.iter()
            .try_for_each(|k| field_f64(v, k).map(|x| w.f64(x)))
    }
    fn bool_of(v: &Value, key: &str) -> Result<bool, String> {
        v[key]
            .as_bool()
            .ok_or_else(|| format!("`{key}`: expected true or false"))
    }
    fn time(w: &mut CdrWriter<'_>, v: &Value) -> Result<(), String> {
        write_time(w, stamp_ns(v)?);
        Ok(())
    }
    fn pose(w: &mut CdrWriter<'_>, v: &Value) -> Result<(), String> {
        f64s(w, &v["position"], &["x", "y", "z"])?;
        f64s(w, &v["orientation"], &["x", "y", "z", "w"])
    }
    const XYZ: [&str; 3] = ["x", "y", "z"];
    const RGBA: [&str; 4] = ["r", "g", "b", "a"];
    let mut w = CdrWriter::new(buf);
    let w = &mut w;
    none(w, v, "deletions")?;
    let entities = items(v, "entities")?;
    w.u32(count(entities.len()));
    for e in entities {
        time(w, &e["timestamp"])?;
        w.string(field_str(e, "frame_id")?);
        w.string(field_str(e, "id")?);
        time(w, &e["lifetime"])?;
        w.bool(bool_of(e, "frame_locked")?);
        let metadata = items(e, "metadata")?;
        w.u32(count(metadata.len()));
        for kv in metadata {
            w.string(field_str(kv, "key")?);
            w.string(field_str(kv, "value")?);
        }
        none(w, e, "arrows")?;
        let cubes = items(e, "cubes")?;
        w.u32(count(cubes.len()));
        for c in cubes {
            pose(w, &c["pose"])?;
            f64s(w, &c["size"], &XYZ)?;
            f64s(w, &c["color"], &RGBA)?;
        }
        none(w, e, "spheres")?;
        none(w, e, "cylinders")?;
        let lines = items(e, "lines")?;
        w.u32(count(lines.len()));
        for l in lines {
            let kind = field_u64(l, "type")?;
            w.u8(u8::try_from(kind).map_err(|_| format!("`type` {kind}"))?);
            pose(w, &l["pose"])?;
            w.f64(field_f64(l, "thickness")?);
            w.bool(bool_of(l, "scale_invariant")?);
            let points = items(l, "points")?;
            w.u32(count(points.len()));
            for p in points {
                f64s(w, p, &XYZ)?;
            }
            f64s(w, &l["color"], &RGBA)?;
            none(w, l, "colors")?;
            none(w, l, "indices")?;
        }
        none(w, e, "triangles")?;
        let texts = items(e, "texts")?;
        w.u32(count(texts.len()));
        for t in texts {
            pose(w, &t["pose"])?;
            w.bool(bool_of(t, "billboard")?);
            w.f64(field_f64(t, "font_size")?);
            w.bool(bool_of(t, "scale_invariant")?);
            f64s(w, &t["color"], &RGBA)?;
            w.string(field_str(t, "text")?);
        }
        none(w, e, "models")?;
    }
    Ok(())
}

/// One `tf2_msgs/msg/TFMessage` of one transform: (time [ns], parent, child, translation,
/// rotation).
#[allow(clippy::type_complexity)]
fn decode_tf(data: &[u8]) -> Result<(u64, String, String, [f64; 3], [f64; 4]), CdrDecodeError> {
    let mut r = CdrReader::new(data)?;
    let n = r.u32("transforms")?;
    if n != 1 {
        return Err(CdrDecodeError::Invalid {
            field: "transforms",
            what: format!("{n} transforms, platoon records one per message"),
        });
    }
    let ns = read_time(&mut r, "header.stamp")?;
    let parent = r.string("header.frame_id")?.to_string();
    let child = r.string("child_frame_id")?.to_string();
    let p = [
        r.f64("translation")?,
        r.f64("translation")?,
        r.f64("translation")?,
    ];
    let q = [
        r.f64("rotation")?,
        r.f64("rotation")?,
        r.f64("rotation")?,
        r.f64("rotation")?,
    ];
    r.finish()?;
    Ok((ns, parent, child, p, q))
}

/// A `foxglove_msgs/msg/SceneUpdate` as platoon records it (cubes, lines and texts; no
/// deletions and none of the other primitives), as the JSON of `foxglove.SceneUpdate`.
fn decode_scene(data: &[u8]) -> Result<serde_json::Value, CdrDecodeError> {
    use serde_json::{json, Value};
    fn none(r: &mut CdrReader<'_>, field: &'static str) -> Result<Value, CdrDecodeError> {
        match r.u32(field)? {
            0 => Ok(json!([])),
            n => Err(CdrDecodeError::Invalid {
                field,
                what: format!("{n} of them; platoon records none"),
            }),
        }
    }
    fn f64s<const N: usize>(
        r: &mut CdrReader<'_>,
        field: &'static str,
    ) -> Result<[f64; N], CdrDecodeError> {
        let mut v = [0.0; N];
        for x in &mut v {
            *x = r.f64(field)?;
        }
        Ok(v)
    }
    fn vec3(r: &mut CdrReader<'_>, field: &'static str) -> Result<Value, CdrDecodeError> {
        let [x, y, z] = f64s(r, field)?;
        Ok(json!({"x": x, "y": y, "z": z}))
    }
    fn pose(r: &mut CdrReader<'_>) -> Result<Value, CdrDecodeError> {
        let position = vec3(r, "pose.position")?;
        let [x, y, z, w] = f64s(r, "pose.orientation")?;
        Ok(json!({"position": position, "orientation": {"x": x, "y": y, "z": z, "w": w}}))
    }
    fn color(r: &mut CdrReader<'_>) -> Result<Value, CdrDecodeError> {
        let [cr, g, b, a] = f64s(r, "color")?;
        Ok(json!({"r": cr, "g": g, "b": b, "a": a}))
    }
    fn time(r: &mut CdrReader<'_>, field: &'static str) -> Result<Value, CdrDecodeError> {
        let ns = read_time(r, field)?;
        Ok(json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000}))
    }
    let mut r = CdrReader::new(data)?;
    let deletions = none(&mut r, "deletions")?;
    let mut entities = Vec::new();
    for _ in 0..r.sequence("entities", 60)? {
        let r = &mut r;
        let timestamp = time(r, "timestamp")?;
        let frame_id = r.string("frame_id")?.to_string();
        let id = r.string("id")?.to_string();
        let lifetime = time(r, "lifetime")?;
        let frame_locked = r.bool("frame_locked")?;
        let mut metadata = Vec::new();
        for _ in 0..r.sequence("metadata", 8)? {
            let key = r.string("metadata.key")?.to_string();
            let value = r.string("metadata.value")?.to_string();
            metadata.push(json!({"key": key, "value": value}));
        }
        let arrows = none(r, "arrows")?;
        let mut cubes = Vec::new();
        for _ in 0..r.sequence("cubes", 112)? {
            let (p, size, c) = (pose(r)?, vec3(r, "size")?, color(r)?);
            cubes.push(json!({"pose": p, "size": size, "color": c}));
        }
        let spheres = none(r, "spheres")?;
        let cylinders = none(r, "cylinders")?;
        let mut lines = Vec::new();
        for _ in 0..r.sequence("lines", 110)? {
            let kind = r.u8("lines.type")?;
            let p = pose(r)?;
            let thickness = r.f64("lines.thickness")?;
            let scale_invariant = r.bool("lines.scale_invariant")?;
            let mut points = Vec::new();
            for _ in 0..r.sequence("lines.points", 24)? {
                points.push(vec3(r, "lines.points")?);
            }
            let c = color(r)?;
            let (colors, indices) = (none(r, "lines.colors")?, none(r, "lines.indices")?);
            lines.push(json!({
                "type": kind, "pose": p, "thickness": thickness,
                "scale_invariant": scale_invariant, "points": points, "color": c,
                "colors": colors, "indices": indices,
            }));
        }
        let triangles = none(r, "triangles")?;
        let mut texts = Vec::new();
        for _ in 0..r.sequence("texts", 100)? {
            let p = pose(r)?;
            let billboard = r.bool("texts.billboard")?;
            let font_size = r.f64("texts.font_size")?;
            let scale_invariant = r.bool("texts.scale_invariant")?;
            let c = color(r)?;
            let text = r.string("texts.text")?.to_string();
            texts.push(json!({
                "pose": p, "billboard": billboard, "font_size": font_size,
                "scale_invariant": scale_invariant, "color": c, "text": text,
            }));
        }
        let models = none(r, "models")?;
        entities.push(json!({
            "timestamp": timestamp, "frame_id": frame_id, "id": id, "lifetime": lifetime,
            "frame_locked": frame_locked, "metadata": metadata, "arrows": arrows,
            "cubes": cubes, "spheres": spheres, "cylinders": cylinders, "lines": lines,
            "triangles": triangles, "texts": texts, "models": models,
        }));
    }
    r.finish()?;
    Ok(json!({"deletions": deletions, "entities": entities}))
}

/// A `foxglove` `time` (`{"sec", "nsec"}`) in ns.
pub(crate) fn stamp_ns(v: &serde_json::Value) -> Result<u64, String> {
    Ok(field_u64(v, "sec")? * 1_000_000_000 + field_u64(v, "nsec")?)
}

pub(crate) fn field_u64(v: &serde_json::Value, key: &str) -> Result<u64, String> {
    v[key]
        .as_u64()
        .ok_or_else(|| format!("`{key}`: expected an unsigned integer"))
}

pub(crate) fn field_f64(v: &serde_json::Value, key: &str) -> Result<f64, String> {
    v[key]
        .as_f64()
        .ok_or_else(|| format!("`{key}`: expected a number"))
}

pub(crate) fn field_str<'a>(v: &'a serde_json::Value, key: &str) -> Result<&'a str, String> {
    v[key]
        .as_str()
        .ok_or_else(|| format!("`{key}`: expected a string"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use platoon_model::{EventDetail, Mode};

    #[test]
    fn a_truth_sample_encodes_in_the_order_of_its_schema_and_decodes_back() {
        let truth = TruthSample {
            step: 7,
            t: 0.007,
            vehicles: vec![
                VehicleTruth {
                    id: 0,
                    x: 1.5,
                    y: -2.0,
                    theta: 0.1,
                    v: 3.0,
                    omega: 0.01,
                },
                VehicleTruth {
                    id: 1,
                    x: 0.25,
                    y: -2.5,
                    theta: 0.2,
                    v: 2.9,
                    omega: -0.02,
                },
            ],
            errors: vec![ErrorTruth {
                id: 1,
                e_x: -0.6,
                e_y: 0.05,
                e_theta: 1e-3,
            }],
        };
        let mut buf = Vec::new();
        truth.encode(&mut CdrWriter::new(&mut buf));
        // after the 4-byte header: step 0..8, t 8..16, count 16..20; vehicle 0: id 20..24, five
        // doubles 24..64; vehicle 1: id 64..68, padding to 72, doubles 72..112; count 112..116;
        // error: id 116..120, three doubles 120..144
        assert_eq!(buf.len(), 4 + 144);
        assert_eq!(&buf[4 + 68..4 + 72], &[0; 4], "padding before a double");
        let mut r = CdrReader::new(&buf).unwrap();
        assert_eq!(r.u64("step").unwrap(), 7);
        assert_eq!(r.f64("t").unwrap(), 0.007);
        assert_eq!(r.u32("vehicles").unwrap(), 2);
        assert_eq!(r.u32("id").unwrap(), 0);
        assert_eq!(r.f64("x").unwrap(), 1.5);
        assert_eq!(TruthSample::decode(&buf).unwrap(), truth);
    }

    #[test]
    fn a_disturbance_decodes_back_known() {
        let d = DisturbanceTruth {
            step: 2,
            t: 0.002,
            followers: vec![TrueDisturbance {
                id: 1,
                known: 1,
                delta: [0.1, -0.2, 0.3],
                e_dot: [1.0, 2.0, -3.0],
            }],
        };
        let mut buf = Vec::new();
        d.encode(&mut CdrWriter::new(&mut buf));
        assert_eq!(DisturbanceTruth::decode(&buf).unwrap(), d);
        // a count beyond what the bytes can hold is refused before anything is allocated
        let mut cut = buf[..24].to_vec();
        cut[20..24].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(DisturbanceTruth::decode(&cut).is_err());
    }

    #[test]
    fn an_event_round_trips_through_its_typed_fields_and_detail_text() {
        let events = [
            Event {
                step: 800,
                t: 0.8,
                vehicle: Some(3),
                detail: EventDetail::ModeEntered { mode: Mode::ALL[0] },
            },
            Event {
                step: 0,
                t: 0.0,
                vehicle: None,
                detail: EventDetail::ModeEntered { mode: Mode::ALL[1] },
            },
        ];
        for e in events {
            let mut buf = Vec::new();
            encode_event(&e, &mut buf);
            let mut r = CdrReader::new(&buf).unwrap();
            assert_eq!(r.u64("step").unwrap(), e.step);
            assert_eq!(r.f64("t").unwrap(), e.t);
            assert_eq!(
                r.i32("vehicle").unwrap(),
                e.vehicle.map_or(-1, |v| v as i32)
            );
            assert_eq!(r.string("kind").unwrap(), "mode_entered");
            let detail: serde_json::Value =
                serde_json::from_str(r.string("detail").unwrap()).unwrap();
            assert!(detail.is_object(), "{detail}");
            assert_eq!(decode_event(&buf).unwrap(), e);
        }
    }

    #[test]
    fn a_log_line_takes_rcl_levels_and_decodes_back() {
        let mut buf = Vec::new();
        encode_log(
            &mut CdrWriter::new(&mut buf),
            2_000_005_000,
            3,
            "plant",
            "late",
            "plant.rs",
            42,
        );
        let log = decode_log(&buf).unwrap();
        assert_eq!(
            log,
            RclLog {
                stamp_ns: 2_000_005_000,
                level: 30,
                name: "plant".into(),
                msg: "late".into(),
                file: "plant.rs".into(),
                function: String::new(),
                line: 42,
            }
        );
        assert_eq!(log.foxglove_level(), 3);
        for level in 0..=5 {
            let rcl = RclLog {
                level: RclLog::level_of_foxglove(level),
                ..RclLog::default()
            };
            assert_eq!(rcl.foxglove_level(), level);
        }
        assert_eq!(RclLog::level_of_foxglove(9), 50);
    }

    #[test]
    fn every_schema_names_its_nested_types_once_and_defines_every_type_it_uses() {
        for (topic, (_, schema)) in [
            "/plant/truth",
            "/plant/disturbance",
            "/platoon/events",
            "/log",
            "/tf",
            "/scene",
        ]
        .iter()
        .map(|t| (t, ros2_type_of(t).unwrap()))
        {
            let defined: Vec<&str> = schema
                .lines()
                .filter_map(|l| l.strip_prefix("MSG: "))
                .collect();
            let mut unique = defined.clone();
            unique.sort();
            unique.dedup();
            assert_eq!(unique.len(), defined.len(), "{topic}: {defined:?}");
            for line in schema.lines() {
                let line = line.split('#').next().unwrap().trim();
                let Some((ty, _)) = line.split_once(' ') else {
                    continue;
                };
                let ty = ty.split('[').next().unwrap();
                let primitive = [
                    "bool", "byte", "char", "uint8", "int8", "uint16", "int16", "uint32", "int32",
                    "uint64", "int64", "float32", "float64", "string",
                ];
                if primitive.contains(&ty) || line.starts_with("MSG:") || line.contains('=') {
                    continue;
                }
                let name = ty.rsplit('/').next().unwrap();
                assert!(
                    defined.iter().any(|d| d.rsplit('/').next() == Some(name)),
                    "{topic}: {ty} is used but not defined"
                );
            }
        }
    }
}
