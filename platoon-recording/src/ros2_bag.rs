//! A recording as a rosbag2 directory (`platoon export --ros2`): `metadata.yaml` and one MCAP
//! file whose header profile is `ros2` and whose every channel is CDR with a `ros2msg` schema,
//! so that ROS 2's bag tools (and `rosbags`, `rosbags-dataframe`, MATLAB's `ros2bagreader`)
//! read it.
//!
//! The per-vehicle streams are CDR already and are copied as they are, with this version's
//! schema of their message (another CDR topic, e.g. of a `ros2`-profile recording, with the
//! schema the recording embeds). The JSON topics of a default-profile recording are converted,
//! field for field, to the types of [`crate::ros2_msgs`]: `/plant/truth` to
//! `platoon_msgs/msg/Truth`, `/plant/disturbance` to `platoon_msgs/msg/Disturbance`,
//! `/platoon/events` to `platoon_msgs/msg/Event` (its typed fields, the detail as JSON text),
//! `/log` to `rcl_interfaces/msg/Log`, `/tf` to `tf2_msgs/msg/TFMessage` and `/scene` to
//! `foxglove_msgs/msg/SceneUpdate`. A topic this module does not know is left out;
//! [`Ros2Export::left_out`] names them.

use crate::cdr::{CdrMessage, CdrWriter};
use crate::ros2_msgs::{self, field_f64, field_str, field_u64};
use crate::scan::{scan, Item};
use platoon_model::{DisturbanceTruth, TruthSample};
use serde_json::Value;
use std::collections::BTreeMap;
use std::io::BufWriter;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

use platoon_model::topics::mcap as topic;

/// What becomes of a topic in the export.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Conversion {
    /// CDR already: copied, with its schema.
    Copy,
    Truth,
    Disturbance,
    Event,
    Log,
    Tf,
    Scene,
}

impl Conversion {
    /// The conversion of `topic` recorded in `encoding`; `None`: left out.
    fn of(topic: &str, encoding: &str) -> Option<Conversion> {
        match (topic, encoding) {
            (_, "cdr") => Some(Conversion::Copy),
            ("/plant/truth", "json") => Some(Conversion::Truth),
            ("/plant/disturbance", "json") => Some(Conversion::Disturbance),
            ("/platoon/events", "json") => Some(Conversion::Event),
            ("/log", "json") => Some(Conversion::Log),
            ("/tf", "json") => Some(Conversion::Tf),
            ("/scene", "json") => Some(Conversion::Scene),
            _ => None,
        }
    }

    /// Its ROS 2 type and `ros2msg` schema (`None` for a copy: the recording's own).
    fn schema(self) -> Option<(&'static str, &'static str)> {
        match self {
            Conversion::Copy => None,
            Conversion::Truth => ros2_msgs::ros2_type_of(topic::TRUTH),
            Conversion::Disturbance => ros2_msgs::ros2_type_of(topic::DISTURBANCE),
            Conversion::Event => ros2_msgs::ros2_type_of(topic::EVENTS),
            Conversion::Log => ros2_msgs::ros2_type_of(topic::LOG),
            Conversion::Tf => ros2_msgs::ros2_type_of(topic::TF),
            Conversion::Scene => ros2_msgs::ros2_type_of(topic::SCENE),
        }
    }

    /// The message `data` in CDR, into `buf` (cleared first).
    fn convert(self, data: &[u8], buf: &mut Vec<u8>) -> Result<(), String> {
        buf.clear();
        let json = || serde_json::from_slice::<Value>(data).map_err(|e| format!("not JSON: {e}"));
        match self {
            Conversion::Copy => buf.extend_from_slice(data),
            Conversion::Truth => {
                let m: TruthSample =
                    serde_json::from_slice(data).map_err(|e| format!("not a truth sample: {e}"))?;
                m.encode(&mut CdrWriter::new(buf));
            }
            Conversion::Disturbance => {
                let m: DisturbanceTruth = serde_json::from_slice(data)
                    .map_err(|e| format!("not a disturbance sample: {e}"))?;
                m.encode(&mut CdrWriter::new(buf));
            }
            Conversion::Event => ros2_msgs::encode_event_json(&json()?, buf)?,
            Conversion::Scene => ros2_msgs::encode_scene_json(&json()?, buf)?,
            Conversion::Log => {
                let v = json()?;
                let ns = ros2_msgs::stamp_ns(&v["timestamp"])?;
                let level = field_u64(&v, "level")?.min(5) as u8;
                let message = field_str(&v, "message")?;
                let line = v["line"].as_u64().unwrap_or(0) as u32;
                let text = |k: &str| v[k].as_str().unwrap_or_default();
                let mut w = CdrWriter::new(buf);
                ros2_msgs::encode_log(&mut w, ns, level, text("name"), message, text("file"), line);
            }
            Conversion::Tf => {
                let v = json()?;
                let ns = ros2_msgs::stamp_ns(&v["timestamp"])?;
                let mut translation = [0.0; 3];
                for (x, k) in translation.iter_mut().zip(["x", "y", "z"]) {
                    *x = field_f64(&v["translation"], k)?;
                }
                let mut rotation = [0.0; 4];
                for (x, k) in rotation.iter_mut().zip(["x", "y", "z", "w"]) {
                    *x = field_f64(&v["rotation"], k)?;
                }
                let parent = field_str(&v, "parent_frame_id")?;
                let child = field_str(&v, "child_frame_id")?;
                let mut w = CdrWriter::new(buf);
                ros2_msgs::encode_tf(&mut w, ns, parent, child, translation, rotation);
            }
        }
        Ok(())
    }
}

/// Why an export failed.
#[derive(Debug, thiserror::Error)]
pub enum Ros2ExportError {
    /// A message of the recording that does not convert (bad input).
    #[error("topic {topic}, message {index} (log time {log_time_ns} ns): {message}")]
    Message {
        topic: String,
        index: u64,
        log_time_ns: u64,
        message: String,
    },
    #[error("{}: {source}", .path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: {source}", .path.display())]
    Mcap {
        path: PathBuf,
        #[source]
        source: mcap::McapError,
    },
}

/// What [`write_ros2_mcap`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct Ros2Export {
    /// Messages per topic exported, with its ROS 2 type, in the order the channels came.
    pub topics: Vec<(String, String, u64)>,
    /// Topics left out (no ROS 2 type, or not chosen) with their message counts.
    pub left_out: BTreeMap<String, u64>,
    /// The log times of the first and the last message exported [ns] (0 for none).
    pub first_ns: u64,
    pub last_ns: u64,
}

impl Ros2Export {
    /// Messages exported.
    pub fn messages(&self) -> u64 {
        self.topics.iter().map(|(_, _, n)| n).sum()
    }

    /// rosbag2's `metadata.yaml` of the export whose MCAP file is `mcap_file` (a name in the
    /// bag directory): version 8, storage `mcap`, every topic `cdr` with its type and count.
    pub fn metadata_yaml(&self, mcap_file: &str) -> String {
        let duration = self.last_ns - self.first_ns;
        let mut y = String::from(
            "# Written by platoon export --ros2 (rosbag2 metadata, version 8).\nrosbag2_bagfile_information:\n",
        );
        let mut line = |s: String| {
            y.push_str(&s);
            y.push('\n');
        };
        line("  version: 8".into());
        line("  storage_identifier: mcap".into());
        line("  duration:".into());
        line(format!("    nanoseconds: {duration}"));
        line("  starting_time:".into());
        line(format!("    nanoseconds_since_epoch: {}", self.first_ns));
        line(format!("  message_count: {}", self.messages()));
        line("  topics_with_message_count:".into());
        for (topic, ros_type, count) in &self.topics {
            line("    - topic_metadata:".into());
            line(format!("        name: {topic}"));
            line(format!("        type: {ros_type}"));
            line("        serialization_format: cdr".into());
            line("        offered_qos_profiles: \"\"".into());
            line("        type_description_hash: \"\"".into());
            line(format!("      message_count: {count}"));
        }
        line("  compression_format: \"\"".into());
        line("  compression_mode: \"\"".into());
        line("  relative_file_paths:".into());
        line(format!("    - {mcap_file}"));
        line("  files:".into());
        line(format!("    - path: {mcap_file}"));
        line("      starting_time:".into());
        line(format!(
            "        nanoseconds_since_epoch: {}",
            self.first_ns
        ));
        line("      duration:".into());
        line(format!("        nanoseconds: {duration}"));
        line(format!("      message_count: {}", self.messages()));
        line("  custom_data: ~".into());
        line("  ros_distro: \"\"".into());
        y
    }
}

/// A channel of the export.
struct Out {
    id: u16,
    topic: String,
    ros_type: String,
    conversion: Conversion,
    count: u64,
}

/// The bag's MCAP file being written, and what went into it.
struct Bag<'p> {
    path: &'p Path,
    w: mcap::Writer<BufWriter<std::fs::File>>,
    outs: Vec<Out>,
    schema_ids: BTreeMap<String, u16>,
    left_out: BTreeMap<String, u64>,
    buf: Vec<u8>,
    first_ns: u64,
    last_ns: u64,
}

/// What a channel of a part of the recording becomes: its index in [`Bag::outs`], or the
/// topic it leaves out.
type Destination = Result<usize, String>;

impl Bag<'_> {
    fn mcap_err(&self, source: mcap::McapError) -> Ros2ExportError {
        Ros2ExportError::Mcap {
            path: self.path.to_path_buf(),
            source,
        }
    }

    /// The channel `topic` of a part, recorded in `encoding` with the schema `recorded` (the
    /// part's schema record of it, if any).
    fn channel(
        &mut self,
        topic: &str,
        encoding: &str,
        recorded: Option<&(String, Vec<u8>)>,
        keep: &dyn Fn(&str) -> bool,
    ) -> Result<Destination, Ros2ExportError> {
        let mut leave_out = |topic: &str| {
            self.left_out.entry(topic.to_string()).or_default();
            Ok(Err(topic.to_string()))
        };
        let Some(conversion) = Conversion::of(topic, encoding).filter(|_| keep(topic)) else {
            return leave_out(topic);
        };
        if let Some(i) = self.outs.iter().position(|o| o.topic == topic) {
            return Ok(Ok(i));
        }
        // a per-vehicle stream takes this version's schema (an older recording's Beacon lacks
        // `coupled_law`, which it wrote as padding, 0: not declared), so that the bag's types
        // are those of ros2/platoon_msgs
        let stream = topic.rsplit('/').next().unwrap_or_default();
        let known = match conversion {
            Conversion::Copy => crate::cdr::schema_of_stream(stream),
            c => c.schema(),
        };
        let (ros_type, schema) = match (known, recorded) {
            (Some((t, s)), _) => (t.to_string(), s.as_bytes().to_vec()),
            (None, Some((t, s))) => (t.clone(), s.clone()),
            (None, None) => return leave_out(topic),
        };
        let sid = match self.schema_ids.get(&ros_type) {
            Some(&s) => s,
            None => {
                let s = self
                    .w
                    .add_schema(&ros_type, "ros2msg", &schema)
                    .map_err(|e| self.mcap_err(e))?;
                self.schema_ids.insert(ros_type.clone(), s);
                s
            }
        };
        let mut metadata = BTreeMap::new();
        metadata.insert("offered_qos_profiles".to_string(), String::new());
        let id = self
            .w
            .add_channel(sid, topic, "cdr", &metadata)
            .map_err(|e| self.mcap_err(e))?;
        self.outs.push(Out {
            id,
            topic: topic.to_string(),
            ros_type,
            conversion,
            count: 0,
        });
        Ok(Ok(self.outs.len() - 1))
    }

    /// A message of the channel that goes to `to`.
    fn message(
        &mut self,
        to: &Destination,
        log_time: u64,
        publish_time: u64,
        data: &[u8],
    ) -> Result<(), Ros2ExportError> {
        let i = match to {
            Ok(i) => *i,
            Err(topic) => {
                *self.left_out.entry(topic.clone()).or_default() += 1;
                return Ok(());
            }
        };
        let o = &mut self.outs[i];
        o.count += 1;
        self.first_ns = self.first_ns.min(log_time);
        self.last_ns = self.last_ns.max(log_time);
        o.conversion
            .convert(data, &mut self.buf)
            .map_err(|message| Ros2ExportError::Message {
                topic: o.topic.clone(),
                index: o.count,
                log_time_ns: log_time,
                message,
            })?;
        let header = mcap::records::MessageHeader {
            channel_id: o.id,
            sequence: o.count as u32,
            log_time,
            publish_time,
        };
        let written = self.w.write_to_known_channel(&header, &self.buf);
        written.map_err(|e| self.mcap_err(e))
    }

    /// One part of the recording (each has its own schema and channel ids).
    fn part(&mut self, bytes: &[u8], keep: &dyn Fn(&str) -> bool) -> Result<(), Ros2ExportError> {
        let mut schemas: BTreeMap<u16, (String, Vec<u8>)> = BTreeMap::new();
        let mut channels: BTreeMap<u16, Destination> = BTreeMap::new();
        let mut failure = None;
        scan(bytes, |item| {
            let r = match item {
                Item::Schema { id, name, data, .. } => {
                    schemas.insert(id, (name.to_string(), data.to_vec()));
                    Ok(())
                }
                Item::Channel {
                    id,
                    schema_id,
                    topic,
                    message_encoding,
                    ..
                } => self
                    .channel(topic, message_encoding, schemas.get(&schema_id), keep)
                    .map(|to| drop(channels.insert(id, to))),
                Item::Message {
                    channel,
                    log_time,
                    publish_time,
                    data,
                    ..
                } => match channels.get(&channel) {
                    Some(to) => self.message(to, log_time, publish_time, data),
                    None => Ok(()),
                },
                _ => Ok(()),
            };
            match r {
                Ok(()) => ControlFlow::Continue(()),
                Err(e) => {
                    failure = Some(e);
                    ControlFlow::Break(())
                }
            }
        });
        failure.map_or(Ok(()), Err)
    }
}

/// Writes the messages of `parts` (a recording's files, in order) on the topics `keep`
/// accepts as the rosbag2 MCAP file `mcap_path` (created: it must not exist). Returns what it
/// wrote, for `metadata.yaml`.
pub fn write_ros2_mcap(
    parts: &[&[u8]],
    keep: &dyn Fn(&str) -> bool,
    mcap_path: &Path,
) -> Result<Ros2Export, Ros2ExportError> {
    let io = |source| Ros2ExportError::Io {
        path: mcap_path.to_path_buf(),
        source,
    };
    let mcap_err = |source| Ros2ExportError::Mcap {
        path: mcap_path.to_path_buf(),
        source,
    };
    let file = std::fs::File::options()
        .write(true)
        .create_new(true)
        .open(mcap_path)
        .map_err(io)?;
    let w = mcap::WriteOptions::new()
        .profile("ros2")
        .library(concat!("platoon ", env!("CARGO_PKG_VERSION")))
        .compression(Some(mcap::Compression::Zstd))
        .chunk_size(Some(1024 * 1024))
        .compression_threads(0)
        .create(BufWriter::with_capacity(256 * 1024, file))
        .map_err(mcap_err)?;
    let mut bag = Bag {
        path: mcap_path,
        w,
        outs: Vec::new(),
        schema_ids: BTreeMap::new(),
        left_out: BTreeMap::new(),
        buf: Vec::new(),
        first_ns: u64::MAX,
        last_ns: 0,
    };
    for bytes in parts {
        bag.part(bytes, keep)?;
    }
    bag.w.finish().map_err(mcap_err)?;
    let file = bag
        .w
        .into_inner()
        .into_inner()
        .map_err(|e| io(e.into_error()))?;
    file.sync_all().map_err(io)?;
    Ok(Ros2Export {
        topics: bag
            .outs
            .into_iter()
            .map(|o| (o.topic, o.ros_type, o.count))
            .collect(),
        left_out: bag.left_out,
        first_ns: if bag.first_ns == u64::MAX {
            0
        } else {
            bag.first_ns
        },
        last_ns: bag.last_ns,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cdr::CdrReader;

    fn cdr(conversion: Conversion, json: &str) -> Vec<u8> {
        let mut buf = Vec::new();
        conversion.convert(json.as_bytes(), &mut buf).unwrap();
        buf
    }

    #[test]
    fn a_truth_sample_converts_field_for_field_in_the_order_of_its_schema() {
        let json = r#"{"step":7,"t":0.007,
            "vehicles":[{"id":0,"x":1.5,"y":-2.0,"theta":0.1,"v":3.0,"omega":0.01},
                        {"id":1,"x":0.25,"y":-2.5,"theta":0.2,"v":2.9,"omega":-0.02}],
            "errors":[{"id":1,"e_x":-0.6,"e_y":0.05,"e_theta":1e-3}]}"#;
        let buf = cdr(Conversion::Truth, json);
        let mut r = CdrReader::new(&buf).unwrap();
        assert_eq!(r.u64("step").unwrap(), 7);
        assert_eq!(r.f64("t").unwrap(), 0.007);
        assert_eq!(r.u32("vehicles").unwrap(), 2);
        let mut vehicles = Vec::new();
        for _ in 0..2 {
            let id = r.u32("id").unwrap();
            let x: Vec<f64> = (0..5).map(|_| r.f64("x").unwrap()).collect();
            vehicles.push((id, x));
        }
        assert_eq!(vehicles[0], (0, vec![1.5, -2.0, 0.1, 3.0, 0.01]));
        assert_eq!(vehicles[1], (1, vec![0.25, -2.5, 0.2, 2.9, -0.02]));
        assert_eq!(r.u32("errors").unwrap(), 1);
        assert_eq!(r.u32("id").unwrap(), 1);
        assert_eq!(
            [
                r.f64("e_x").unwrap(),
                r.f64("e_y").unwrap(),
                r.f64("e_theta").unwrap()
            ],
            [-0.6, 0.05, 1e-3]
        );
        r.finish().unwrap();
    }

    #[test]
    fn an_event_keeps_its_typed_fields_and_its_detail_as_json_text() {
        let json = r#"{"step":800,"t":0.8,"vehicle":3,"kind":"fault_detected",
            "detail":{"detection":{"by":"timeout","waited_ms":300}}}"#;
        let buf = cdr(Conversion::Event, json);
        let mut r = CdrReader::new(&buf).unwrap();
        assert_eq!(r.u64("step").unwrap(), 800);
        assert_eq!(r.f64("t").unwrap(), 0.8);
        assert_eq!(r.i32("vehicle").unwrap(), 3);
        assert_eq!(r.string("kind").unwrap(), "fault_detected");
        let detail: Value = serde_json::from_str(r.string("detail").unwrap()).unwrap();
        assert_eq!(detail["detection"]["waited_ms"], 300);
        r.finish().unwrap();
        // no vehicle (-1 in the recording) stays -1; no detail is an empty object
        let buf = cdr(
            Conversion::Event,
            r#"{"step":0,"t":0.0,"vehicle":-1,"kind":"deadline_miss"}"#,
        );
        let mut r = CdrReader::new(&buf).unwrap();
        r.u64("step").unwrap();
        r.f64("t").unwrap();
        assert_eq!(r.i32("vehicle").unwrap(), -1);
        assert_eq!(r.string("kind").unwrap(), "deadline_miss");
        assert_eq!(r.string("detail").unwrap(), "{}");
    }

    #[test]
    fn a_log_line_takes_rcl_levels_and_a_transform_is_one_stamped_transform() {
        let log = r#"{"timestamp":{"sec":2,"nsec":5000},"level":3,"message":"late","name":"plant","file":"plant.rs","line":42}"#;
        let buf = cdr(Conversion::Log, log);
        let mut r = CdrReader::new(&buf).unwrap();
        assert_eq!(
            (r.i32("sec").unwrap(), r.u32("nanosec").unwrap()),
            (2, 5000)
        );
        assert_eq!(r.u8("level").unwrap(), 30, "foxglove WARNING is rcl WARN");
        assert_eq!(r.string("name").unwrap(), "plant");
        assert_eq!(r.string("msg").unwrap(), "late");
        assert_eq!(r.string("file").unwrap(), "plant.rs");
        assert_eq!(r.string("function").unwrap(), "");
        assert_eq!(r.u32("line").unwrap(), 42);
        r.finish().unwrap();
        let tf = r#"{"timestamp":{"sec":0,"nsec":1000000},"parent_frame_id":"world","child_frame_id":"vehicle_1",
            "translation":{"x":6.6,"y":3.4,"z":0.0},"rotation":{"x":0.0,"y":0.0,"z":0.5,"w":0.75}}"#;
        let buf = cdr(Conversion::Tf, tf);
        let mut r = CdrReader::new(&buf).unwrap();
        assert_eq!(r.u32("transforms").unwrap(), 1);
        assert_eq!(
            (r.i32("sec").unwrap(), r.u32("nanosec").unwrap()),
            (0, 1_000_000)
        );
        assert_eq!(r.string("frame_id").unwrap(), "world");
        assert_eq!(r.string("child_frame_id").unwrap(), "vehicle_1");
        let v: Vec<f64> = (0..7).map(|_| r.f64("v").unwrap()).collect();
        assert_eq!(v, [6.6, 3.4, 0.0, 0.0, 0.0, 0.5, 0.75]);
        r.finish().unwrap();
    }

    #[test]
    fn a_message_that_does_not_convert_names_the_field() {
        let mut buf = Vec::new();
        let e = Conversion::Event
            .convert(br#"{"step":1,"t":"soon","vehicle":1,"kind":"x"}"#, &mut buf)
            .unwrap_err();
        assert!(e.contains("`t`: expected a number"), "{e}");
        let e = Conversion::Truth.convert(b"[1,2]", &mut buf).unwrap_err();
        assert!(e.starts_with("not a truth sample"), "{e}");
    }

    #[test]
    fn the_metadata_counts_every_topic_and_spans_the_log_times() {
        let export = Ros2Export {
            topics: vec![
                ("/plant/truth".into(), "platoon_msgs/msg/Truth".into(), 3),
                ("/log".into(), "rcl_interfaces/msg/Log".into(), 2),
            ],
            left_out: BTreeMap::new(),
            first_ns: 1_000,
            last_ns: 3_000_000,
        };
        let y = export.metadata_yaml("run_0.mcap");
        for needle in [
            "  version: 8\n",
            "  storage_identifier: mcap\n",
            "  duration:\n    nanoseconds: 2999000\n",
            "  starting_time:\n    nanoseconds_since_epoch: 1000\n",
            "  message_count: 5\n",
            "        name: /plant/truth\n        type: platoon_msgs/msg/Truth\n        serialization_format: cdr\n",
            "      message_count: 3\n",
            "  relative_file_paths:\n    - run_0.mcap\n",
        ] {
            assert!(y.contains(needle), "{needle:?} in\n{y}");
        }
    }
}
