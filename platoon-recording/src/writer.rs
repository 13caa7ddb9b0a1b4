//! The MCAP recording of a run (docs/ARCHITECTURE.md, "Recording").
//!
//! Every message is decodable from the schema in the file alone. The per-vehicle streams, nine
//! tenths of the data, are CDR with `ros2msg` schemas ([`crate::cdr`]); the truth contract, the
//! events and Foxglove's well-known topics are JSON with JSON Schemas:
//!
//! | topic                   | schema                                  | encoding | one message per            |
//! |-------------------------|-----------------------------------------|----------|----------------------------|
//! | `/plant/truth`          | `platoon.TruthSample`                   | json     | step (the truth contract)  |
//! | `/vehicle/<i>/sensor`   | `platoon_msgs/msg/SensorSample`         | cdr      | step, vehicles 0..=n       |
//! | `/vehicle/<i>/actuation`| `platoon_msgs/msg/Actuation`            | cdr      | step, vehicles 0..=n       |
//! | `/vehicle/<i>/control`  | `platoon_msgs/msg/Control`              | cdr      | step the agent computed    |
//! | `/vehicle/<i>/v2v`      | `platoon_msgs/msg/Beacon`               | cdr      | step the agent computed    |
//! | `/vehicle/<i>/observer` | `platoon_msgs/msg/ObserverTelemetry`    | cdr      | step the follower computed |
//! | `/platoon/events`       | `platoon.Event`                         | json     | event                      |
//! | `/log`                  | `foxglove.Log`                          | json     | log line                   |
//! | `/scene`                | `foxglove.SceneUpdate`                  | json     | `scene()` call             |
//! | `/tf`                   | `foxglove.FrameTransform`               | json     | vehicle per `scene()` call |
//!
//! `log_time` = `publish_time` = simulation time in ns, `sequence` counts per channel from 1.
//! A JSON body is `serde_json` of the whole struct and a CDR body is written field by field, so
//! the same message always gives the same bytes; the JSON Schemas of our own topics are written
//! by hand below and a unit test keeps them in sync with the structs (the CDR schemas: the same in
//! [`crate::cdr`]). The Foxglove schemas are vendored from npm `@foxglove/schemas`
//! (`../schemas/foxglove/`).
//!
//! A step reaches the recorder whole ([`StepSink::step`]), so a run stopped in the middle of a
//! step never records half of it.
//!
//! The file is written as `FILE.<pid>-<n>.partial` (a name of its own,
//! [`temp_path`]) and renamed to `FILE` by [`Recorder::finish`]. Chunks
//! are assembled in memory and written whole (zstd, ~1 MiB uncompressed), so no placeholder
//! chunk header sits in the file while a chunk is open: a killed writer leaves its `.partial`
//! with every chunk written out by [`Recorder::flush`] readable by a linear reader that ignores
//! the missing end magic (Rust `MessageStream` with `Options::IgnoreEndMagic`, Python
//! `NonSeekingReader`); of what followed the last flush, chunks closed by size may be there too,
//! and readers stop at the first incomplete record.
//! A `Recorder` dropped without `finish()` (an error path, a panic) still completes the MCAP
//! summary (the crate's `Drop`), but leaves the file under its `.partial` name.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Metadata};
use mcap::{Attachment, Compression, McapError, WriteOptions, Writer};
use platoon_model::sink::{LogLine, SinkError, StepSink, StepView};
use platoon_model::topics::mcap as topic;
use platoon_model::{
    AgentRecord, Beacon, Control, Event, ModeSet, ObserverTelemetry, PlantRow, Scenario,
    SensorSample, TruthSample,
};
use serde::ser::{SerializeSeq, Serializer};
use serde::Serialize;
use serde_json::{json, Value};

use crate::cdr::{
    ActuationRecord, CdrMessage, CdrWriter, SensorRecord, MESSAGE_ENCODING as CDR_MESSAGE_ENCODING,
    SCHEMA_ENCODING as CDR_SCHEMA_ENCODING,
};

const JSON: &str = "json";
const JSONSCHEMA: &str = "jsonschema";

const SCENE_UPDATE_SCHEMA: &str = include_str!("../schemas/foxglove/SceneUpdate.json");
const FRAME_TRANSFORM_SCHEMA: &str = include_str!("../schemas/foxglove/FrameTransform.json");
const LOG_SCHEMA: &str = include_str!("../schemas/foxglove/Log.json");

/// Target uncompressed chunk size.
const CHUNK_SIZE: u64 = 1024 * 1024;
/// zstd level of the chunks. Measured on the recorded paper run (README, "Performance"): level
/// 1 took 20% less recorder CPU than the crate's default (3) for a file 0.6% larger (57.7 against
/// 58.0 MB; with JSON everywhere level 1 was even 9% smaller); lz4 took about 10% less CPU again
/// but wrote 71.7 MB.
const ZSTD_LEVEL: u32 = 1;
/// zstd worker threads. One worker compresses a chunk while the collector goes on reading and
/// encoding the next: measured on the paper run (farm-bench, 7 pairs), 10% less wall time and
/// 10% less CPU than compressing on the collector thread, and 15% faster than two workers (which
/// compete with the platoon for the 2 cores).
const COMPRESSION_THREADS: u32 = 1;
/// The leader path of `/scene` gets a new point once the leader is this far from the last one [m].
const PATH_STEP: f64 = 0.05;
/// Vehicle box of `/scene` (length, width, height) [m].
const VEHICLE_SIZE: (f64, f64, f64) = (0.3, 0.2, 0.1);
/// The vehicle entities of `/scene` are sent again this often [s].
pub const SCENE_KEYFRAME: f64 = 1.0;

/// Writes one run to an MCAP file.
pub struct Recorder {
    sink: Sink,
    /// The final path (the file is written at `sink.path` until `finish()`).
    path: PathBuf,
    chans: Vec<Chan>,
    /// The topic of each channel.
    topic_names: Vec<String>,
    specs: Vec<ChannelSpec>,
    truth_ch: usize,
    events_ch: usize,
    log_ch: usize,
    scene_ch: usize,
    tf_ch: usize,
    /// Per vehicle 0..=n: its channels.
    vehicles: Vec<VehicleChans>,
    /// `vehicle_<i>`, the frame and entity names of `/scene` and `/tf`, for i = 0..=n.
    frames: Vec<String>,
    /// `<i>`, the text label of each vehicle in `/scene`.
    labels: Vec<String>,
    /// The leader's path points (x, y) not sent yet, after the last one sent.
    path_tail: Vec<[f64; 2]>,
    /// Path segments sent so far (their entity ids count up).
    path_segments: u64,
    /// When the vehicle entities were last sent [s].
    vehicles_sent: Option<f64>,
    /// `/scene` and `/tf` every this many steps (about 50 ms).
    scene_every: u64,
}

/// The MCAP writer (if the run records to a file), the taps, and what every message write
/// shares.
struct Sink {
    writer: Option<Writer<BufWriter<File>>>,
    /// The file being written (`FILE.partial`).
    path: PathBuf,
    /// Reused JSON buffer.
    buf: Vec<u8>,
    messages: u64,
    taps: Vec<Box<dyn Tap>>,
}

struct Chan {
    /// Its index in the recorder's channel list ([`Recorder::channels`]).
    index: usize,
    /// Its MCAP channel id.
    id: u16,
    sequence: u32,
    /// Message bytes written to the file, before compression.
    bytes: u64,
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

/// Somewhere else the messages of a recording go as they are made: the live view. A tap must
/// never block the run (it queues or drops).
pub trait Tap: Send {
    /// The recording's channels, once, before any message.
    fn attach(&mut self, channels: &[ChannelSpec]);
    /// Whether anyone wants the messages of channel `chan` now (they are encoded only then).
    fn wants(&self, chan: usize) -> bool;
    /// A message of channel `chan` at `log_time_ns`, in the channel's encoding.
    fn message(&mut self, chan: usize, log_time_ns: u64, data: &[u8]);
}

struct VehicleChans {
    sensor: usize,
    actuation: usize,
    control: usize,
    v2v: usize,
    observer: Option<usize>,
}

/// Every schema and channel of a recording, registered up front (indices into `chans`).
struct Layout {
    chans: Vec<Chan>,
    names: Vec<String>,
    specs: Vec<ChannelSpec>,
    truth_ch: usize,
    events_ch: usize,
    log_ch: usize,
    scene_ch: usize,
    tf_ch: usize,
    vehicles: Vec<VehicleChans>,
}

impl Layout {
    /// Registers the schemas and the channels of a platoon of `n` followers (in the MCAP
    /// file, if there is one).
    fn register(
        mut w: Option<&mut Writer<BufWriter<File>>>,
        n: usize,
    ) -> Result<Layout, McapError> {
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
        // (schema name, message encoding, schema encoding, schema)
        let schemas: Vec<(&str, &'static str, &'static str, String)> = vec![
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
        ];
        let mut ids = Vec::with_capacity(schemas.len());
        for (name, _, schema_encoding, data) in &schemas {
            ids.push(match w.as_deref_mut() {
                Some(w) => w.add_schema(name, schema_encoding, data.as_bytes())?,
                None => 0,
            });
        }
        let [truth_s, sensor_s, actuation_s, control_s, beacon_s, observer_s, event_s, log_s, scene_s, tf_s] =
            [0usize, 1, 2, 3, 4, 5, 6, 7, 8, 9];

        let mut chans = Vec::new();
        let mut names = Vec::new();
        let mut specs = Vec::new();
        let no_metadata = BTreeMap::new();
        let mut channel = |schema: usize, topic: &str| -> Result<usize, McapError> {
            let (schema_name, encoding, schema_encoding, text) = &schemas[schema];
            let id = match w.as_deref_mut() {
                Some(w) => w.add_channel(ids[schema], topic, encoding, &no_metadata)?,
                None => 0,
            };
            let index = chans.len();
            chans.push(Chan {
                index,
                id,
                sequence: 0,
                bytes: 0,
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
            events_ch,
            log_ch,
            scene_ch,
            tf_ch,
            vehicles,
        })
    }
}

/// What a finished recording holds.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct RecordSummary {
    pub path: PathBuf,
    pub messages: u64,
    pub bytes: u64,
    /// Messages per topic.
    pub topics: BTreeMap<String, u64>,
    /// Message bytes per topic, before compression.
    pub topic_bytes: BTreeMap<String, u64>,
}

#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("cannot create recording {}: {source}", .path.display())]
    Create {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("recording {}: {source}", .path.display())]
    Mcap { path: PathBuf, source: McapError },
    #[error("cannot write {}: {source}", .path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("recording {}: cannot encode a {what} message as JSON: {source}", .path.display())]
    Json {
        path: PathBuf,
        what: &'static str,
        source: serde_json::Error,
    },
    #[error(
        "recording {}: no {topic} channel for vehicle {vehicle} (channels exist for vehicles {first}..={last})",
        .path.display()
    )]
    UnknownVehicle {
        path: PathBuf,
        topic: &'static str,
        vehicle: u32,
        first: u32,
        last: u32,
    },
    #[error("recording {}: cannot rename {} to it: {source}", .to.display(), .from.display())]
    Rename {
        from: PathBuf,
        to: PathBuf,
        source: std::io::Error,
    },
}

/// A path beside `path` that no other writer uses: `NAME.<pid>-<n>.<suffix>`.
pub fn temp_path(path: &Path, suffix: &str) -> PathBuf {
    use std::sync::atomic::{AtomicU64, Ordering};
    static NEXT: AtomicU64 = AtomicU64::new(0);
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!("{name}.{}-{n}.{suffix}", std::process::id()))
}

/// Simulation time [s] -> MCAP time [ns] (0 for negative or non-finite times).
fn time_ns(t: f64) -> u64 {
    if t.is_finite() && t > 0.0 {
        // `as` saturates beyond u64::MAX ns (585 years).
        (t * 1e9).round() as u64
    } else {
        0
    }
}

/// An MCAP error; an I/O error inside it (a full disk) is reported as itself.
fn mcap_error(path: &Path, source: McapError) -> RecordError {
    match source {
        McapError::Io(source) => RecordError::Io {
            path: path.to_path_buf(),
            source,
        },
        source => RecordError::Mcap {
            path: path.to_path_buf(),
            source,
        },
    }
}

impl Sink {
    /// Serializes `msg` into the reused buffer and writes it on `chan` at `ns`, to the file and
    /// to every tap that wants it (not serialized at all when neither does).
    fn write<T: Serialize + ?Sized>(
        &mut self,
        chan: &mut Chan,
        ns: u64,
        what: &'static str,
        msg: &T,
    ) -> Result<(), RecordError> {
        let sequence = chan.sequence.wrapping_add(1);
        chan.sequence = sequence;
        self.messages += 1;
        let tapped = self.taps.iter().any(|t| t.wants(chan.index));
        if self.writer.is_none() && !tapped {
            return Ok(());
        }
        self.buf.clear();
        if let Err(source) = serde_json::to_writer(&mut self.buf, msg) {
            return Err(RecordError::Json {
                path: self.path.clone(),
                what,
                source,
            });
        }
        self.emit(chan, sequence, ns, tapped)
    }

    /// Encodes `msg` as CDR into the reused buffer and writes it like [`Sink::write`].
    fn write_cdr<T: CdrMessage>(
        &mut self,
        chan: &mut Chan,
        ns: u64,
        msg: &T,
    ) -> Result<(), RecordError> {
        let sequence = chan.sequence.wrapping_add(1);
        chan.sequence = sequence;
        self.messages += 1;
        let tapped = self.taps.iter().any(|t| t.wants(chan.index));
        if self.writer.is_none() && !tapped {
            return Ok(());
        }
        self.buf.clear();
        msg.encode(&mut CdrWriter::new(&mut self.buf));
        self.emit(chan, sequence, ns, tapped)
    }

    /// Writes the message in the buffer to the file and to the taps that want it.
    fn emit(
        &mut self,
        chan: &mut Chan,
        sequence: u32,
        ns: u64,
        tapped: bool,
    ) -> Result<(), RecordError> {
        if let Some(w) = self.writer.as_mut() {
            chan.bytes += self.buf.len() as u64;
            let header = MessageHeader {
                channel_id: chan.id,
                sequence,
                log_time: ns,
                publish_time: ns,
            };
            if let Err(e) = w.write_to_known_channel(&header, &self.buf) {
                return Err(mcap_error(&self.path, e));
            }
        }
        if tapped {
            for t in self.taps.iter_mut().filter(|t| t.wants(chan.index)) {
                t.message(chan.index, ns, &self.buf);
            }
        }
        Ok(())
    }
}

impl Recorder {
    /// Creates the recording `path`: the file is written as `path.<pid>-<n>.partial` (a new file)
    /// and renamed to `path` by [`Recorder::finish`]. Registers every schema and channel (per
    /// vehicle 0..=n, observer for followers 1..=n), writes the metadata record `scenario` (keys
    /// `name`, `seed`, `followers`, `look_ahead`, `mode`, `resolved_toml`) and the attachment
    /// `scenario.toml` (`application/toml`, `scenario_text`), then flushes, so even a writer killed
    /// before its first message leaves a readable file.
    pub fn create(
        path: &Path,
        scenario: &Scenario,
        scenario_text: &str,
        mode: &str,
    ) -> Result<Recorder, RecordError> {
        Recorder::open(Some(path), scenario, scenario_text, mode)
    }

    /// A recorder that writes no file, only to its taps (the live view of `--no-record`).
    pub fn without_file(scenario: &Scenario, mode: &str) -> Recorder {
        Recorder::open(None, scenario, "", mode).expect("no file, nothing to fail")
    }

    fn open(
        path: Option<&Path>,
        scenario: &Scenario,
        scenario_text: &str,
        mode: &str,
    ) -> Result<Recorder, RecordError> {
        let n = scenario.platoon.followers;
        let recorder = |sink: Sink, layout: Layout| {
            let Layout {
                chans,
                names,
                specs,
                truth_ch,
                events_ch,
                log_ch,
                scene_ch,
                tf_ch,
                vehicles,
            } = layout;
            Recorder {
                sink,
                path: path.map(Path::to_path_buf).unwrap_or_default(),
                chans,
                topic_names: names,
                specs,
                truth_ch,
                events_ch,
                log_ch,
                scene_ch,
                tf_ch,
                vehicles,
                frames: (0..=n).map(|i| format!("vehicle_{i}")).collect(),
                labels: (0..=n).map(|i| i.to_string()).collect(),
                path_tail: Vec::new(),
                path_segments: 0,
                vehicles_sent: None,
                scene_every: ((0.05 / scenario.time.dt).round() as u64).max(1),
            }
        };
        let Some(path) = path else {
            let sink = Sink {
                writer: None,
                path: PathBuf::new(),
                buf: Vec::with_capacity(16 * 1024),
                messages: 0,
                taps: Vec::new(),
            };
            let layout = Layout::register(None, n).expect("no file, nothing to fail");
            return Ok(recorder(sink, layout));
        };
        let partial = temp_path(path, "partial");
        let file = File::options()
            .write(true)
            .create_new(true)
            .open(&partial)
            .map_err(|source| RecordError::Create {
                path: partial.clone(),
                source,
            })?;
        let mk_err = |source| mcap_error(&partial, source);
        let writer = WriteOptions::new()
            .compression(Some(Compression::Zstd))
            .chunk_size(Some(CHUNK_SIZE))
            .compression_level(ZSTD_LEVEL)
            .compression_threads(COMPRESSION_THREADS)
            // Assemble each chunk in memory and write it whole, instead of streaming it behind a
            // placeholder header: an open chunk never sits half-written in the file (module docs).
            .disable_seeking(true)
            .create(BufWriter::with_capacity(256 * 1024, file))
            .map_err(mk_err)?;
        let mut writer = writer;
        let layout = Layout::register(Some(&mut writer), n).map_err(mk_err)?;

        let metadata = Metadata {
            name: "scenario".into(),
            metadata: BTreeMap::from([
                ("name".to_string(), scenario.name.clone()),
                ("seed".to_string(), scenario.seed.to_string()),
                ("followers".to_string(), n.to_string()),
                (
                    "look_ahead".to_string(),
                    scenario.platoon.look_ahead.to_string(),
                ),
                ("mode".to_string(), mode.to_string()),
                ("resolved_toml".to_string(), scenario.to_toml()),
            ]),
        };
        // Writing the metadata closes the chunk that holds the schemas and channels.
        writer.write_metadata(&metadata).map_err(mk_err)?;
        writer
            .attach(&Attachment {
                // Fixed times keep the file reproducible: same run, same bytes.
                log_time: 0,
                create_time: 0,
                name: "scenario.toml".into(),
                media_type: "application/toml".into(),
                data: Cow::Borrowed(scenario_text.as_bytes()),
            })
            .map_err(mk_err)?;
        writer.flush().map_err(mk_err)?;
        let sink = Sink {
            writer: Some(writer),
            path: partial.clone(),
            buf: Vec::with_capacity(16 * 1024),
            messages: 0,
            taps: Vec::new(),
        };
        Ok(recorder(sink, layout))
    }

    /// The channels of the recording, in the order taps see them.
    pub fn channels(&self) -> &[ChannelSpec] {
        &self.specs
    }

    /// Sends every message from now on to `tap` as well.
    pub fn add_tap(&mut self, mut tap: Box<dyn Tap>) {
        tap.attach(&self.specs);
        self.sink.taps.push(tap);
    }

    /// The file being written until [`Recorder::finish`] renames it.
    pub fn partial_path(&self) -> &Path {
        &self.sink.path
    }

    fn vehicle(&self, topic: &'static str, vehicle: u32) -> Result<&VehicleChans, RecordError> {
        let found = self
            .vehicles
            .get(vehicle as usize)
            .filter(|v| topic != "observer" || v.observer.is_some());
        found.ok_or_else(|| RecordError::UnknownVehicle {
            path: self.sink.path.clone(),
            topic,
            vehicle,
            first: if topic == "observer" { 1 } else { 0 },
            last: self.vehicles.len() as u32 - 1,
        })
    }

    /// `/plant/truth`, at `truth.t`.
    pub fn truth(&mut self, truth: &TruthSample) -> Result<(), RecordError> {
        let chan = &mut self.chans[self.truth_ch];
        self.sink.write(chan, time_ns(truth.t), "truth", truth)
    }

    /// `/vehicle/<s.vehicle>/sensor`; `delivered` when the sample reached the agent.
    pub fn sensor(&mut self, t: f64, s: &SensorSample, delivered: bool) -> Result<(), RecordError> {
        let i = self.vehicle("sensor", s.vehicle)?.sensor;
        let msg = SensorRecord {
            sample: *s,
            delivered,
        };
        self.sink.write_cdr(&mut self.chans[i], time_ns(t), &msg)
    }

    /// `/vehicle/<i>/actuation`: what the plant applied to vehicle i and why.
    pub fn actuation(&mut self, row: &PlantRow) -> Result<(), RecordError> {
        let i = self.vehicle("actuation", row.vehicle.id)?.actuation;
        let a = &row.applied;
        let msg = ActuationRecord {
            step: row.step,
            vehicle: row.vehicle.id,
            u: a.u,
            omega: a.omega,
            omega_dot: a.omega_dot,
            received: row.received != 0,
            modes: ModeSet::from_bits(row.modes),
        };
        self.sink
            .write_cdr(&mut self.chans[i], time_ns(row.t), &msg)
    }

    /// `/vehicle/<c.vehicle>/control`.
    pub fn control(&mut self, t: f64, c: &Control) -> Result<(), RecordError> {
        let i = self.vehicle("control", c.vehicle)?.control;
        self.sink.write_cdr(&mut self.chans[i], time_ns(t), c)
    }

    /// `/vehicle/<b.vehicle>/v2v`.
    pub fn beacon(&mut self, t: f64, b: &Beacon) -> Result<(), RecordError> {
        let i = self.vehicle("v2v", b.vehicle)?.v2v;
        self.sink.write_cdr(&mut self.chans[i], time_ns(t), b)
    }

    /// `/vehicle/<o.vehicle>/observer` (followers only).
    pub fn observer(&mut self, t: f64, o: &ObserverTelemetry) -> Result<(), RecordError> {
        let i = self
            .vehicle("observer", o.vehicle)?
            .observer
            .expect("vehicle() checked the observer channel");
        self.sink.write_cdr(&mut self.chans[i], time_ns(t), o)
    }

    /// `/platoon/events`: `{"step", "t", "vehicle", "kind", "detail"}`, `vehicle` -1 when the
    /// event concerns no single vehicle.
    pub fn event(&mut self, e: &Event) -> Result<(), RecordError> {
        let chan = &mut self.chans[self.events_ch];
        self.sink.write(chan, time_ns(e.t), "event", e)
    }

    /// `/log` as `foxglove.Log`; `level` 1 DEBUG, 2 INFO, 3 WARNING, 4 ERROR, 5 FATAL (0 UNKNOWN;
    /// above 5 is written as 5).
    pub fn log(&mut self, t: f64, line: &LogLine<'_>) -> Result<(), RecordError> {
        let ns = time_ns(t);
        let msg = LogMsg {
            timestamp: Time::from_ns(ns),
            level: line.level.min(5),
            message: line.message,
            name: line.name,
            file: line.file,
            line: line.line,
        };
        let chan = &mut self.chans[self.log_ch];
        self.sink.write(chan, ns, "log", &msg)
    }

    /// An agent's record: `/vehicle/<i>/control`, `/v2v` and (followers) `/observer`.
    pub fn agent_record(&mut self, t: f64, r: &AgentRecord) -> Result<(), RecordError> {
        self.control(t, &r.control)?;
        self.beacon(t, &r.beacon)?;
        if r.has_telemetry != 0 {
            self.observer(t, &r.telemetry)?;
        }
        Ok(())
    }

    /// `/scene` (`foxglove.SceneUpdate`) and `/tf` (`foxglove.FrameTransform` `world` ->
    /// `vehicle_<i>` per vehicle), at `truth.t`; the caller decides how often (~every 50 ms).
    ///
    /// What does not change is not sent again, so the scene grows linearly with the run: the
    /// vehicles are boxes frame-locked to their `vehicle_<i>` frames (only `/tf` moves them),
    /// sent with the first update and again every [`SCENE_KEYFRAME`] seconds (for a viewer that
    /// starts in the middle); the leader's path goes out as segments of the new points only,
    /// each its own entity (`leader_path/<n>`, kept forever), so the whole path stays drawn.
    pub fn scene(&mut self, truth: &TruthSample) -> Result<(), RecordError> {
        if let Some(leader) = truth.vehicles.iter().find(|v| v.id == 0) {
            let last = self.path_tail.last();
            let moved = last.is_none_or(|p| (leader.x - p[0]).hypot(leader.y - p[1]) > PATH_STEP);
            if moved && leader.x.is_finite() && leader.y.is_finite() {
                self.path_tail.push([leader.x, leader.y]);
            }
        }
        let ns = time_ns(truth.t);
        let timestamp = Time::from_ns(ns);
        let vehicles = self
            .vehicles_sent
            .is_none_or(|sent| truth.t - sent >= SCENE_KEYFRAME - 1e-9);
        let segment = self.path_tail.len() >= 2;
        if vehicles || segment {
            let segment_id = format!("leader_path/{}", self.path_segments);
            let update = SceneUpdate {
                deletions: [],
                entities: Entities {
                    timestamp,
                    vehicles: if vehicles { &truth.vehicles } else { &[] },
                    frames: &self.frames,
                    labels: &self.labels,
                    segment: segment.then_some((segment_id.as_str(), self.path_tail.as_slice())),
                },
            };
            let chan = &mut self.chans[self.scene_ch];
            self.sink.write(chan, ns, "scene", &update)?;
            if vehicles {
                self.vehicles_sent = Some(truth.t);
            }
            if segment {
                self.path_segments += 1;
                let last = *self.path_tail.last().expect("two points");
                self.path_tail.clear();
                self.path_tail.push(last);
            }
        }
        for v in &truth.vehicles {
            let child = name_of(&self.frames, v.id, "vehicle_");
            let tf = FrameTransform {
                timestamp,
                parent_frame_id: "world",
                child_frame_id: &child,
                translation: Vec3 {
                    x: v.x,
                    y: v.y,
                    z: 0.0,
                },
                rotation: Quat::yaw(v.theta),
            };
            let chan = &mut self.chans[self.tf_ch];
            self.sink.write(chan, ns, "tf", &tf)?;
        }
        Ok(())
    }

    /// Closes the current chunk and flushes the file: everything written so far survives a kill.
    pub fn flush(&mut self) -> Result<(), RecordError> {
        match self.sink.writer.as_mut() {
            Some(w) => w.flush().map_err(|e| mcap_error(&self.sink.path, e)),
            None => Ok(()),
        }
    }

    /// Writes the summary and index, syncs the file and renames `FILE.partial` to `FILE`.
    /// (A recorder without a file has nothing to finish: `None`.)
    pub fn finish(self) -> Result<Option<RecordSummary>, RecordError> {
        let topics = self.topic_counts();
        let topic_bytes = self
            .topic_names
            .iter()
            .zip(&self.chans)
            .map(|(name, c)| (name.clone(), c.bytes))
            .collect();
        let Recorder { sink, path, .. } = self;
        let Sink {
            writer,
            path: partial,
            messages,
            ..
        } = sink;
        let Some(mut writer) = writer else {
            return Ok(None);
        };
        writer.finish().map_err(|e| mcap_error(&partial, e))?;
        let io_err = |source| RecordError::Io {
            path: partial.clone(),
            source,
        };
        let file = writer
            .into_inner()
            .into_inner()
            .map_err(|e| io_err(e.into_error()))?;
        file.sync_all().map_err(io_err)?;
        let bytes = file.metadata().map_err(io_err)?.len();
        drop(file);
        std::fs::rename(&partial, &path).map_err(|source| RecordError::Rename {
            from: partial.clone(),
            to: path.clone(),
            source,
        })?;
        Ok(Some(RecordSummary {
            path,
            messages,
            bytes,
            topics,
            topic_bytes,
        }))
    }

    /// Messages per topic so far (the channels' sequence counters).
    fn topic_counts(&self) -> BTreeMap<String, u64> {
        self.topic_names
            .iter()
            .zip(&self.chans)
            .map(|(name, c)| (name.clone(), u64::from(c.sequence)))
            .collect()
    }

    /// Messages written so far, on every topic.
    pub fn messages_written(&self) -> u64 {
        self.sink.messages
    }
}

impl StepSink for Recorder {
    fn step(&mut self, view: &StepView<'_>) -> Result<(), SinkError> {
        let t = view.t;
        self.truth(view.truth)?;
        if view.step.is_multiple_of(self.scene_every) {
            self.scene(view.truth)?;
        }
        for row in view.rows {
            self.sensor(t, &row.sensor, row.delivered != 0)?;
            self.actuation(row)?;
        }
        for r in view.agents.iter().flatten() {
            self.agent_record(t, r)?;
        }
        Ok(())
    }

    fn event(&mut self, e: &Event) -> Result<(), SinkError> {
        Ok(Recorder::event(self, e)?)
    }

    /// A late record is written when it is taken (its `step` says which step it is of), so
    /// every channel's times go forward.
    fn extra_record(&mut self, t: f64, r: &AgentRecord) -> Result<(), SinkError> {
        Ok(self.agent_record(t, r)?)
    }

    fn log(&mut self, t: f64, line: &LogLine<'_>) -> Result<(), SinkError> {
        Ok(Recorder::log(self, t, line)?)
    }

    fn flush(&mut self) -> Result<(), SinkError> {
        Ok(Recorder::flush(self)?)
    }
}

// ---------------------------------------------------------------------------------------------
// Foxglove messages (field names and nesting of the vendored JSON schemas).

/// `time` of the Foxglove schemas; also their `duration` (then 0 = forever).
#[derive(Serialize, Clone, Copy, Default)]
struct Time {
    sec: u64,
    nsec: u32,
}

impl Time {
    fn from_ns(ns: u64) -> Time {
        Time {
            sec: ns / 1_000_000_000,
            nsec: (ns % 1_000_000_000) as u32,
        }
    }
}

#[derive(Serialize)]
struct LogMsg<'a> {
    timestamp: Time,
    level: u8,
    message: &'a str,
    name: &'a str,
    file: &'a str,
    line: u32,
}

#[derive(Serialize, Clone, Copy)]
struct Vec3 {
    x: f64,
    y: f64,
    z: f64,
}

#[derive(Serialize, Clone, Copy)]
struct Quat {
    x: f64,
    y: f64,
    z: f64,
    w: f64,
}

impl Quat {
    const IDENTITY: Quat = Quat {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 1.0,
    };

    /// Rotation by `theta` about z.
    fn yaw(theta: f64) -> Quat {
        let (s, c) = (0.5 * theta).sin_cos();
        Quat {
            x: 0.0,
            y: 0.0,
            z: s,
            w: c,
        }
    }
}

#[derive(Serialize, Clone, Copy)]
struct Pose {
    position: Vec3,
    orientation: Quat,
}

#[derive(Serialize, Clone, Copy)]
struct Color {
    r: f64,
    g: f64,
    b: f64,
    a: f64,
}

const LEADER_COLOR: Color = Color {
    r: 0.90,
    g: 0.25,
    b: 0.20,
    a: 1.0,
};
const FOLLOWER_COLOR: Color = Color {
    r: 0.20,
    g: 0.50,
    b: 0.90,
    a: 1.0,
};
const PATH_COLOR: Color = Color {
    r: 0.90,
    g: 0.25,
    b: 0.20,
    a: 0.6,
};
const LABEL_COLOR: Color = Color {
    r: 1.0,
    g: 1.0,
    b: 1.0,
    a: 1.0,
};

#[derive(Serialize)]
struct FrameTransform<'a> {
    timestamp: Time,
    parent_frame_id: &'a str,
    child_frame_id: &'a str,
    translation: Vec3,
    rotation: Quat,
}

#[derive(Serialize)]
struct SceneUpdate<'a> {
    deletions: [(); 0],
    entities: Entities<'a>,
}

/// The entities of one `/scene` message: the vehicles (if any) and a new path segment (if any).
struct Entities<'a> {
    timestamp: Time,
    vehicles: &'a [platoon_model::VehicleTruth],
    frames: &'a [String],
    labels: &'a [String],
    /// (entity id, points).
    segment: Option<(&'a str, &'a [[f64; 2]])>,
}

/// A primitive array of a `SceneEntity` holding zero or one element.
struct Prims<T>(Option<T>);

impl<T: Serialize> Serialize for Prims<T> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(self.0.iter())
    }
}

#[derive(Serialize)]
struct KeyValue<'a> {
    key: &'a str,
    value: &'a str,
}

#[derive(Serialize)]
struct Cube {
    pose: Pose,
    size: Vec3,
    color: Color,
}

#[derive(Serialize)]
struct Text<'a> {
    pose: Pose,
    billboard: bool,
    font_size: f64,
    scale_invariant: bool,
    color: Color,
    text: &'a str,
}

#[derive(Serialize)]
struct Line<'a> {
    /// 0 = LINE_STRIP.
    #[serde(rename = "type")]
    kind: u8,
    pose: Pose,
    thickness: f64,
    scale_invariant: bool,
    points: Points<'a>,
    color: Color,
    colors: [(); 0],
    indices: [(); 0],
}

struct Points<'a>(&'a [[f64; 2]]);

impl Serialize for Points<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(self.0.iter().map(|p| Vec3 {
            x: p[0],
            y: p[1],
            z: 0.0,
        }))
    }
}

/// A `foxglove.SceneEntity`: every array field present, unused ones empty.
#[derive(Serialize)]
struct Entity<'a> {
    timestamp: Time,
    frame_id: &'a str,
    id: &'a str,
    lifetime: Time,
    frame_locked: bool,
    metadata: [KeyValue<'a>; 1],
    arrows: [(); 0],
    cubes: Prims<Cube>,
    spheres: [(); 0],
    cylinders: [(); 0],
    lines: Prims<Line<'a>>,
    triangles: [(); 0],
    texts: Prims<Text<'a>>,
    models: [(); 0],
}

/// `names[id]`, or `<prefix><id>` for an id beyond the platoon.
fn name_of<'a>(names: &'a [String], id: u32, prefix: &str) -> Cow<'a, str> {
    match names.get(id as usize) {
        Some(n) => Cow::Borrowed(n.as_str()),
        None => Cow::Owned(format!("{prefix}{id}")),
    }
}

impl Serialize for Entities<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let count = self.vehicles.len() + usize::from(self.segment.is_some());
        let mut seq = s.serialize_seq(Some(count))?;
        let origin = Pose {
            position: Vec3 {
                x: 0.0,
                y: 0.0,
                z: 0.0,
            },
            orientation: Quat::IDENTITY,
        };
        let lifted = |z: f64| Pose {
            position: Vec3 { x: 0.0, y: 0.0, z },
            orientation: Quat::IDENTITY,
        };
        for v in self.vehicles {
            let id = name_of(self.frames, v.id, "vehicle_");
            let label = name_of(self.labels, v.id, "");
            let leader = v.id == 0;
            let (l, w, h) = VEHICLE_SIZE;
            // in its own frame, which `/tf` moves: sent once, drawn forever
            seq.serialize_element(&Entity {
                timestamp: self.timestamp,
                frame_id: &id,
                id: &id,
                lifetime: Time::default(),
                frame_locked: true,
                metadata: [KeyValue {
                    key: "role",
                    value: if leader { "leader" } else { "follower" },
                }],
                arrows: [],
                cubes: Prims(Some(Cube {
                    pose: lifted(0.5 * h),
                    size: Vec3 { x: l, y: w, z: h },
                    color: if leader { LEADER_COLOR } else { FOLLOWER_COLOR },
                })),
                spheres: [],
                cylinders: [],
                lines: Prims(None),
                triangles: [],
                texts: Prims(Some(Text {
                    pose: lifted(h + 0.1),
                    billboard: true,
                    font_size: 14.0,
                    scale_invariant: true,
                    color: LABEL_COLOR,
                    text: &label,
                })),
                models: [],
            })?;
        }
        if let Some((id, points)) = self.segment {
            seq.serialize_element(&Entity {
                timestamp: self.timestamp,
                frame_id: "world",
                id,
                lifetime: Time::default(),
                frame_locked: false,
                metadata: [KeyValue {
                    key: "role",
                    value: "path",
                }],
                arrows: [],
                cubes: Prims(None),
                spheres: [],
                cylinders: [],
                lines: Prims(Some(Line {
                    kind: 0,
                    pose: origin,
                    thickness: 0.02,
                    scale_invariant: false,
                    points: Points(points),
                    color: PATH_COLOR,
                    colors: [],
                    indices: [],
                })),
                triangles: [],
                texts: Prims(None),
                models: [],
            })?;
        }
        seq.end()
    }
}

// ---------------------------------------------------------------------------------------------
// JSON Schemas of our own topics, by hand; `tests::schemas_match_the_structs` keeps them in sync.

fn uint() -> Value {
    json!({ "type": "integer", "minimum": 0 })
}

fn num() -> Value {
    json!({ "type": "number" })
}

fn string() -> Value {
    json!({ "type": "string" })
}

fn array(items: Value) -> Value {
    json!({ "type": "array", "items": items })
}

/// A closed object: every listed key required, no other key allowed.
fn object(title: &str, description: &str, props: Vec<(&str, Value)>) -> Value {
    let required: Vec<&str> = props.iter().map(|(k, _)| *k).collect();
    let properties: serde_json::Map<String, Value> =
        props.into_iter().map(|(k, v)| (k.to_string(), v)).collect();
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": title,
        "description": description,
        "type": "object",
        "properties": properties,
        "additionalProperties": false,
        "required": required,
    })
}

/// A nested object: like [`object`] without `$schema`.
fn sub_object(title: &str, description: &str, props: Vec<(&str, Value)>) -> Value {
    let mut v = object(title, description, props);
    v.as_object_mut().expect("an object").remove("$schema");
    v
}

fn truth_schema() -> Value {
    object(
        "platoon.TruthSample",
        "Ground truth at one step (SI units: m, rad, s); errors (2)-(3) for followers 1..n",
        vec![
            ("step", uint()),
            ("t", num()),
            (
                "vehicles",
                array(sub_object(
                    "platoon.VehicleTruth",
                    "True state of one vehicle; omega is the true yaw rate",
                    vec![
                        ("id", uint()),
                        ("x", num()),
                        ("y", num()),
                        ("theta", num()),
                        ("v", num()),
                        ("omega", num()),
                    ],
                )),
            ),
            (
                "errors",
                array(sub_object(
                    "platoon.ErrorTruth",
                    "True relative posture errors of follower id",
                    vec![
                        ("id", uint()),
                        ("e_x", num()),
                        ("e_y", num()),
                        ("e_theta", num()),
                    ],
                )),
            ),
        ],
    )
}

fn event_schema() -> Value {
    object(
        "platoon.Event",
        "Something that happened in the run: a fault, a detection, a mode change, a collision, a process start or exit; vehicle is -1 when no single vehicle is concerned; detail holds the kind's fields",
        vec![
            ("step", uint()),
            ("t", num()),
            ("vehicle", json!({ "type": "integer", "minimum": -1 })),
            ("kind", string()),
            ("detail", json!({ "type": "object" })),
        ],
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use mcap::read::{LinearReader, Options};
    use mcap::records::Record;
    use mcap::MessageStream;
    use platoon_model::{ErrorTruth, EventDetail, Mode, VehicleTruth};
    use std::collections::HashMap;

    /// A unique path in the temp dir, removed (with its `.partial`) on drop.
    struct TempPath(PathBuf);

    impl TempPath {
        fn new(tag: &str) -> TempPath {
            let nanos = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_nanos())
                .unwrap_or(0);
            TempPath(std::env::temp_dir().join(format!(
                "platoon-recording-{tag}-{}-{nanos}.mcap",
                std::process::id()
            )))
        }
    }

    impl Drop for TempPath {
        fn drop(&mut self) {
            let _ = std::fs::remove_file(&self.0);
            // and its `.partial` files
            let name = self.0.file_name().unwrap().to_string_lossy().into_owned();
            for e in std::fs::read_dir(self.0.parent().unwrap())
                .into_iter()
                .flatten()
            {
                let Ok(e) = e else { continue };
                let other = e.file_name().to_string_lossy().into_owned();
                if other.starts_with(&format!("{name}.")) && other.ends_with(".partial") {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
    }

    fn scenario(followers: usize) -> Scenario {
        let mut s = Scenario::paper_sim();
        s.platoon.followers = followers;
        s
    }

    fn truth_at(step: u64, n: usize) -> TruthSample {
        let t = step as f64 * 0.001;
        TruthSample {
            step,
            t,
            vehicles: (0..=n as u32)
                .map(|id| VehicleTruth {
                    id,
                    x: 3.0 * t - 0.6 * id as f64,
                    y: 0.1 * id as f64,
                    theta: 0.01 * step as f64,
                    v: 3.0,
                    omega: 0.0,
                })
                .collect(),
            errors: (1..=n as u32)
                .map(|id| ErrorTruth {
                    id,
                    e_x: 0.01,
                    e_y: -0.02,
                    e_theta: 0.001,
                })
                .collect(),
        }
    }

    /// One step on every per-step topic; returns the number of messages written.
    fn write_step(rec: &mut Recorder, step: u64, n: usize) -> u64 {
        let truth = truth_at(step, n);
        let t = truth.t;
        let before = rec.messages_written();
        rec.truth(&truth).unwrap();
        for i in 0..=n as u32 {
            rec.sensor(
                t,
                &SensorSample {
                    step,
                    vehicle: i,
                    has_predecessor: (i > 0).into(),
                    v: 3.0,
                    ..Default::default()
                },
                true,
            )
            .unwrap();
            rec.actuation(&PlantRow {
                step,
                t,
                vehicle: VehicleTruth {
                    id: i,
                    ..Default::default()
                },
                modes: ModeSet::EMPTY.with(Mode::Hold, i == 1).bits(),
                ..Default::default()
            })
            .unwrap();
            rec.control(
                t,
                &Control {
                    step,
                    vehicle: i,
                    u: 0.5,
                    ..Default::default()
                },
            )
            .unwrap();
            rec.beacon(
                t,
                &Beacon {
                    step,
                    vehicle: i,
                    v: 3.0,
                    ..Default::default()
                },
            )
            .unwrap();
            if i > 0 {
                rec.observer(
                    t,
                    &ObserverTelemetry {
                        step,
                        vehicle: i,
                        e_bar: [1.0, 2.0, 3.0],
                        ..Default::default()
                    },
                )
                .unwrap();
            }
        }
        rec.messages_written() - before
    }

    /// Keys and types of `value` against `schema`: every key declared, every required key
    /// present, `integer`/`number`/`string`/`boolean`/`array`/`object` as declared, recursively.
    fn check(schema: &Value, value: &Value, at: &str) {
        if let Some(ty) = schema.get("type").and_then(Value::as_str) {
            let ok = match ty {
                "integer" => value.is_i64() || value.is_u64(),
                "number" => value.is_number(),
                "string" => value.is_string(),
                "boolean" => value.is_boolean(),
                "array" => value.is_array(),
                "object" => value.is_object(),
                _ => true,
            };
            assert!(ok, "{at}: {value} is not of type {ty}");
        }
        if let (Some(props), Some(obj)) = (
            schema.get("properties").and_then(Value::as_object),
            value.as_object(),
        ) {
            for (k, v) in obj {
                let sub = props
                    .get(k)
                    .unwrap_or_else(|| panic!("{at}: key `{k}` is not declared in the schema"));
                check(sub, v, &format!("{at}.{k}"));
            }
            for k in schema["required"].as_array().into_iter().flatten() {
                let k = k.as_str().unwrap();
                assert!(obj.contains_key(k), "{at}: required key `{k}` is missing");
            }
        }
        if let (Some(items), Some(arr)) = (schema.get("items"), value.as_array()) {
            for (i, v) in arr.iter().enumerate() {
                check(items, v, &format!("{at}[{i}]"));
            }
        }
    }

    /// Our own schemas: closed objects, required = all properties, recursively, and the `Default`
    /// value of each message has exactly the declared keys, with the declared types (`number`
    /// for f64, `integer` for the integer fields).
    fn check_exact(schema: &Value, value: &Value, at: &str) {
        match schema["type"].as_str() {
            // an open object (an event's detail): any fields
            Some("object") if schema.get("properties").is_none() => {
                assert!(value.is_object(), "{at}: not an object")
            }
            Some("object") => {
                let props = schema["properties"].as_object().unwrap();
                let obj = value
                    .as_object()
                    .unwrap_or_else(|| panic!("{at}: not an object"));
                assert_eq!(schema["additionalProperties"], json!(false), "{at}");
                let sorted = |mut v: Vec<String>| {
                    v.sort_unstable();
                    v
                };
                let declared = sorted(props.keys().cloned().collect());
                let required = sorted(
                    schema["required"]
                        .as_array()
                        .unwrap()
                        .iter()
                        .map(|k| k.as_str().unwrap().to_string())
                        .collect(),
                );
                assert_eq!(
                    declared, required,
                    "{at}: required must list every property"
                );
                let present = sorted(obj.keys().cloned().collect());
                assert_eq!(
                    declared, present,
                    "{at}: schema properties vs serialized keys"
                );
                for (k, sub) in props {
                    check_exact(sub, &obj[k], &format!("{at}.{k}"));
                }
            }
            Some("array") => {
                let arr = value
                    .as_array()
                    .unwrap_or_else(|| panic!("{at}: not an array"));
                assert!(!arr.is_empty(), "{at}: give the test a non-empty array");
                for (i, v) in arr.iter().enumerate() {
                    check_exact(&schema["items"], v, &format!("{at}[{i}]"));
                }
            }
            Some("integer") => assert!(value.is_u64() || value.is_i64(), "{at}: {value}"),
            Some("number") => assert!(value.is_f64(), "{at}: {value} should be an f64 field"),
            Some("string") => assert!(value.is_string(), "{at}: {value}"),
            Some("boolean") => assert!(value.is_boolean(), "{at}: {value}"),
            other => panic!("{at}: unexpected type {other:?}"),
        }
    }

    #[test]
    fn schemas_match_the_structs() {
        let truth = TruthSample {
            vehicles: vec![VehicleTruth::default()],
            errors: vec![ErrorTruth::default()],
            ..Default::default()
        };
        let event = Event::new(0, 0.0, None, EventDetail::Recovered { silent_steps: 3 });
        let cases = [
            (truth_schema(), serde_json::to_value(&truth).unwrap()),
            (event_schema(), serde_json::to_value(&event).unwrap()),
        ];
        for (schema, value) in &cases {
            let title = schema["title"].as_str().unwrap();
            check_exact(schema, value, title);
        }
    }

    #[test]
    fn vendored_foxglove_schemas_parse() {
        for (text, title) in [
            (SCENE_UPDATE_SCHEMA, "foxglove.SceneUpdate"),
            (FRAME_TRANSFORM_SCHEMA, "foxglove.FrameTransform"),
            (LOG_SCHEMA, "foxglove.Log"),
        ] {
            let v: Value = serde_json::from_str(text).unwrap();
            assert_eq!(v["title"], json!(title));
        }
    }

    #[test]
    fn time_conversion() {
        assert_eq!(time_ns(0.0), 0);
        assert_eq!(time_ns(-1.0), 0);
        assert_eq!(time_ns(f64::NAN), 0);
        assert_eq!(time_ns(0.001), 1_000_000);
        let t = Time::from_ns(time_ns(3.999_999_999_9));
        assert_eq!((t.sec, t.nsec), (4, 0));
        let t = Time::from_ns(12_999_999_999);
        assert_eq!((t.sec, t.nsec), (12, 999_999_999));
    }

    #[test]
    fn records_reads_back() {
        let n = 2;
        let tmp = TempPath::new("full");
        let sc = scenario(n);
        let text = "# my scenario\n[platoon]\nfollowers = 2\n";
        let mut rec = Recorder::create(&tmp.0, &sc, text, "fused").unwrap();
        let partial = rec.partial_path().to_path_buf();
        assert!(partial.exists());
        assert!(!tmp.0.exists());
        let steps = 5u64;
        let mut expected = 0;
        for k in 0..steps {
            expected += write_step(&mut rec, k, n);
            if k % 2 == 0 {
                // the first scene has the vehicles; the leader moves less than a path step
                // in between, so later ones have no new path point and only /tf goes out
                rec.scene(&truth_at(k, n)).unwrap();
                expected += u64::from(k == 0) + (n as u64 + 1);
            }
            if k == 3 {
                rec.flush().unwrap();
            }
        }
        rec.event(&Event::new(
            2,
            0.002,
            Some(1),
            EventDetail::ModeEntered {
                mode: Mode::DeadReckoning,
            },
        ))
        .unwrap();
        rec.event(&Event::new(3, 0.003, None, EventDetail::Diverged {}))
            .unwrap();
        let line = |level, message| LogLine {
            level,
            name: "supervisor",
            file: "supervisor/src/cli.rs",
            line: 7,
            message,
        };
        rec.log(0.004, &line(2, "hello")).unwrap();
        rec.log(0.004, &line(9, "clamped")).unwrap();
        expected += 4;
        assert_eq!(rec.messages_written(), expected);
        // Unknown vehicles are errors, not silent drops.
        let bad = SensorSample {
            vehicle: 7,
            ..Default::default()
        };
        let err = rec.sensor(0.0, &bad, true).unwrap_err().to_string();
        assert!(
            err.contains("vehicle 7") && err.contains(".partial"),
            "{err}"
        );
        let bad = ObserverTelemetry::default(); // vehicle 0 has no observer
        assert!(rec.observer(0.0, &bad).is_err());

        let summary = rec.finish().unwrap().expect("a file");
        assert_eq!(summary.path, tmp.0);
        assert_eq!(summary.messages, expected);
        assert!(!partial.exists());
        let buf = std::fs::read(&tmp.0).unwrap();
        assert_eq!(summary.bytes, buf.len() as u64);

        // Every message: encodings, schema, sequence, time, JSON against its schema.
        let mut counts: HashMap<String, u64> = HashMap::new();
        let mut last_seq: HashMap<u16, u32> = HashMap::new();
        let mut truth_steps = Vec::new();
        let mut schemas: HashMap<String, String> = HashMap::new();
        for m in MessageStream::new(&buf).unwrap() {
            let m = m.unwrap();
            let ch = &m.channel;
            let schema = ch.schema.as_ref().expect("every channel has a schema");
            schemas.insert(ch.topic.clone(), schema.name.clone());
            let seq = last_seq.entry(ch.id).or_insert(0);
            assert_eq!(m.sequence, *seq + 1, "{}", ch.topic);
            *seq = m.sequence;
            assert_eq!(m.log_time, m.publish_time);
            *counts.entry(ch.topic.clone()).or_insert(0) += 1;
            if ch.topic.starts_with("/vehicle/") {
                // The per-vehicle streams are CDR: each decodes whole with its schema's type.
                assert_eq!(ch.message_encoding, "cdr", "{}", ch.topic);
                assert_eq!(schema.encoding, "ros2msg", "{}", ch.topic);
                let stream = ch.topic.rsplit('/').next().unwrap();
                let decoded = match stream {
                    "sensor" => SensorRecord::decode(&m.data).map(|r| r.sample.vehicle),
                    "actuation" => ActuationRecord::decode(&m.data).map(|r| r.vehicle),
                    "control" => Control::decode(&m.data).map(|r| r.vehicle),
                    "v2v" => Beacon::decode(&m.data).map(|r| r.vehicle),
                    "observer" => ObserverTelemetry::decode(&m.data).map(|r| r.vehicle),
                    other => panic!("unexpected stream {other}"),
                };
                let vehicle = decoded.unwrap_or_else(|e| panic!("{}: {e}", ch.topic));
                assert_eq!(ch.topic, format!("/vehicle/{vehicle}/{stream}"));
                continue;
            }
            assert_eq!(ch.message_encoding, "json");
            assert_eq!(schema.encoding, "jsonschema");
            let value: Value = serde_json::from_slice(&m.data).unwrap();
            let schema_json: Value = serde_json::from_slice(&schema.data).unwrap();
            check(&schema_json, &value, &ch.topic);
            if ch.topic == "/plant/truth" {
                truth_steps.push(value["step"].as_u64().unwrap());
                assert_eq!(m.log_time, time_ns(value["t"].as_f64().unwrap()));
            }
            if ch.topic == "/scene" {
                let entities = value["entities"].as_array().unwrap();
                assert_eq!(entities.len(), n + 1);
                assert_eq!(entities[1]["frame_id"], json!("vehicle_1"));
                assert_eq!(entities[1]["frame_locked"], json!(true));
                let ts = &entities[0]["timestamp"];
                let ns = ts["sec"].as_u64().unwrap() * 1_000_000_000 + ts["nsec"].as_u64().unwrap();
                assert_eq!(ns, m.log_time);
            }
            if ch.topic == "/log" {
                assert!(value["level"].as_u64().unwrap() <= 5);
            }
        }
        assert_eq!(truth_steps, (0..steps).collect::<Vec<_>>());
        for i in 0..=n {
            for s in ["sensor", "actuation", "control", "v2v"] {
                assert_eq!(counts[&format!("/vehicle/{i}/{s}")], steps, "{i} {s}");
            }
            let observer = counts.get(&format!("/vehicle/{i}/observer")).copied();
            assert_eq!(observer, if i == 0 { None } else { Some(steps) });
        }
        assert_eq!(counts["/scene"], 1);
        assert_eq!(counts["/tf"], 3 * (n as u64 + 1));
        assert_eq!(counts["/platoon/events"], 2);
        assert_eq!(counts["/log"], 2);
        assert_eq!(schemas["/scene"], "foxglove.SceneUpdate");
        assert_eq!(schemas["/tf"], "foxglove.FrameTransform");
        assert_eq!(schemas["/log"], "foxglove.Log");
        assert_eq!(
            schemas["/vehicle/1/observer"],
            "platoon_msgs/msg/ObserverTelemetry"
        );

        // The summary: every channel up front (also the ones without messages), stats.
        let sum = mcap::Summary::read(&buf).unwrap().expect("a summary");
        let stats = sum.stats.as_ref().unwrap();
        assert_eq!(stats.message_count, expected);
        assert_eq!(stats.channel_count as usize, 1 + 4 * (n + 1) + n + 4);
        assert_eq!(stats.attachment_count, 1);
        assert_eq!(stats.metadata_count, 1);
        let md = mcap::read::metadata(&buf, &sum.metadata_indexes[0]).unwrap();
        assert_eq!(md.name, "scenario");
        assert_eq!(md.metadata["name"], sc.name);
        assert_eq!(md.metadata["seed"], sc.seed.to_string());
        assert_eq!(md.metadata["followers"], "2");
        assert_eq!(md.metadata["mode"], "fused");
        assert_eq!(md.metadata["resolved_toml"], sc.to_toml());
        let att = mcap::read::attachment(&buf, &sum.attachment_indexes[0]).unwrap();
        assert_eq!(att.name, "scenario.toml");
        assert_eq!(att.media_type, "application/toml");
        assert_eq!(&att.data[..], text.as_bytes());
    }

    /// Bytes of `/scene` and `/tf` for a leader driving a circle for `seconds`, a scene every
    /// 50 ms.
    fn scene_bytes(seconds: f64) -> u64 {
        let tmp = TempPath::new(&format!("scene{seconds}"));
        let n = 3;
        let mut rec = Recorder::create(&tmp.0, &scenario(n), "", "fused").unwrap();
        let mut truth = truth_at(0, n);
        for k in 0..(seconds * 20.0) as u64 {
            let t = k as f64 * 0.05;
            truth.t = t;
            truth.step = k * 50;
            for (i, v) in truth.vehicles.iter_mut().enumerate() {
                let a = 0.5 * t - 0.1 * i as f64;
                (v.x, v.y, v.theta) = (6.0 * a.sin(), 6.0 * (1.0 - a.cos()), a);
            }
            rec.scene(&truth).unwrap();
        }
        rec.finish().unwrap().expect("a file").bytes
    }

    #[test]
    fn scene_and_tf_grow_linearly_with_the_run() {
        // the whole file is mostly /scene and /tf here; the fixed part (schemas, metadata) is
        // the same for both lengths
        let base = scene_bytes(0.05);
        let short = scene_bytes(20.0) - base;
        let long = scene_bytes(200.0) - base;
        let ratio = long as f64 / short as f64;
        assert!((9.0..12.0).contains(&ratio), "200 s / 20 s = {ratio}");
    }

    #[test]
    fn the_path_goes_out_as_segments_that_join_up_and_the_vehicles_as_frame_locked_boxes() {
        let tmp = TempPath::new("segments");
        let n = 1;
        let mut rec = Recorder::create(&tmp.0, &scenario(n), "", "fused").unwrap();
        let mut truth = truth_at(0, n);
        for k in 0..60u64 {
            truth.t = k as f64 * 0.05;
            truth.step = k * 50;
            truth.vehicles[0].x = 0.15 * k as f64; // 3 m/s: 3 path points per update
            rec.scene(&truth).unwrap();
        }
        rec.finish().unwrap();
        let buf = std::fs::read(&tmp.0).unwrap();
        let mut path: Vec<[f64; 2]> = Vec::new();
        let mut vehicle_updates = 0;
        let mut ids = std::collections::BTreeSet::new();
        for m in MessageStream::new(&buf).unwrap() {
            let m = m.unwrap();
            if m.channel.topic != "/scene" {
                continue;
            }
            let v: Value = serde_json::from_slice(&m.data).unwrap();
            for e in v["entities"].as_array().unwrap() {
                if e["metadata"][0]["value"] == "path" {
                    assert!(
                        ids.insert(e["id"].as_str().unwrap().to_string()),
                        "id reused"
                    );
                    let pts = e["lines"][0]["points"].as_array().unwrap();
                    let first = [pts[0]["x"].as_f64().unwrap(), pts[0]["y"].as_f64().unwrap()];
                    if let Some(last) = path.last() {
                        assert_eq!(*last, first, "segments join up");
                    }
                    path.extend(
                        pts.iter()
                            .skip(usize::from(!path.is_empty()))
                            .map(|p| [p["x"].as_f64().unwrap(), p["y"].as_f64().unwrap()]),
                    );
                } else {
                    assert_eq!(e["frame_locked"], json!(true));
                    vehicle_updates += 1;
                }
            }
        }
        // every 5 cm of the leader's 8.85 m, each point once
        assert_eq!(path.len(), 60);
        assert!(path.windows(2).all(|w| w[1][0] > w[0][0]));
        // the vehicles at the start and every second: t = 0, 1, 2
        assert_eq!(vehicle_updates, 3 * (n + 1));
    }

    #[test]
    fn same_messages_same_bytes() {
        let n = 1;
        let files: Vec<Vec<u8>> = (0..2)
            .map(|k| {
                let tmp = TempPath::new(&format!("det{k}"));
                let sc = scenario(n);
                let mut rec = Recorder::create(&tmp.0, &sc, "x = 1\n", "fused").unwrap();
                for step in 0..20 {
                    write_step(&mut rec, step, n);
                    rec.scene(&truth_at(step, n)).unwrap();
                }
                rec.finish().unwrap();
                std::fs::read(&tmp.0).unwrap()
            })
            .collect();
        assert!(
            files[0] == files[1],
            "two identical runs give different files"
        );
    }

    #[test]
    fn killed_writer_leaves_the_flushed_prefix() {
        let n = 2;
        let tmp = TempPath::new("killed");
        let mut rec = Recorder::create(&tmp.0, &scenario(n), "a = 1\n", "fused").unwrap();
        let mut flushed = 0;
        for k in 0..10 {
            flushed += write_step(&mut rec, k, n);
        }
        rec.flush().unwrap();
        // Plenty more that never gets flushed: part of it reaches the file.
        for k in 10..3000 {
            write_step(&mut rec, k, n);
        }
        // A kill: no finish(), no Drop (which would complete the file).
        let partial = rec.partial_path().to_path_buf();
        std::mem::forget(rec);

        assert!(!tmp.0.exists(), "only finish() gives the final name");
        let buf = std::fs::read(&partial).unwrap();
        assert!(
            !buf.ends_with(mcap::MAGIC),
            "the file must not look finished"
        );
        let mut read = 0;
        let mut topics = std::collections::BTreeSet::new();
        for m in MessageStream::new_with_options(&buf, Options::IgnoreEndMagic.into()).unwrap() {
            let Ok(m) = m else { break };
            topics.insert(m.channel.topic.clone());
            read += 1;
        }
        assert!(read >= flushed, "read {read} of {flushed} flushed messages");
        assert!(topics.contains("/plant/truth") && topics.contains("/vehicle/2/observer"));
        // The metadata and the attachment are in the prefix too.
        let mut names = Vec::new();
        for r in LinearReader::new_with_options(&buf, Options::IgnoreEndMagic.into()).unwrap() {
            match r {
                Ok(Record::Metadata(m)) => names.push(m.name),
                Ok(Record::Attachment { header, .. }) => names.push(header.name),
                Ok(_) => {}
                Err(_) => break,
            }
        }
        assert_eq!(names, ["scenario", "scenario.toml"]);
    }

    #[test]
    fn regression_a_full_disk_is_reported_as_no_space_left_on_device_with_the_path() {
        use std::io::{Seek, SeekFrom, Write};
        /// A device that is full after 4 KiB.
        struct Full(u64);
        impl Write for Full {
            fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
                if self.0 + b.len() as u64 > 4096 {
                    return Err(std::io::Error::from_raw_os_error(libc::ENOSPC));
                }
                self.0 += b.len() as u64;
                Ok(b.len())
            }
            fn flush(&mut self) -> std::io::Result<()> {
                Ok(())
            }
        }
        impl Seek for Full {
            fn seek(&mut self, _: SeekFrom) -> std::io::Result<u64> {
                Ok(self.0)
            }
        }
        let mut w = WriteOptions::new()
            .compression(None)
            .chunk_size(Some(512))
            .disable_seeking(true)
            .create(Full(0))
            .unwrap();
        let ch = w.add_channel(0, "/t", "json", &BTreeMap::new()).unwrap();
        let header = |sequence| MessageHeader {
            channel_id: ch,
            sequence,
            log_time: 0,
            publish_time: 0,
        };
        let err = (0..10_000)
            .find_map(|i| w.write_to_known_channel(&header(i), &[7; 100]).err())
            .expect("the device fills up");
        let path = Path::new("/data/run.mcap.1-0.partial");
        let msg = mcap_error(path, err).to_string();
        assert!(msg.contains("No space left on device"), "{msg}");
        assert!(msg.contains("/data/run.mcap.1-0.partial"), "{msg}");
        std::mem::forget(w); // its Drop would write again
    }
}
