//! The MCAP recording of a run (docs/ARCHITECTURE.md, "Recording").
//!
//! Every message is decodable from the schema in the file alone. The per-vehicle streams, nine
//! tenths of the data, are CDR with `ros2msg` schemas ([`crate::cdr`]); the truth contract, the
//! events and Foxglove's well-known topics are JSON with JSON Schemas:
//!
//! | topic                   | schema                                  | encoding | one message per            |
//! |-------------------------|-----------------------------------------|----------|----------------------------|
//! | `/plant/truth`          | `platoon.TruthSample`                   | json     | step (the truth contract)  |
//! | `/plant/disturbance`    | `platoon.DisturbanceTruth`              | json     | step, followers 1..=n      |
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
//! That is the default [`Profile`]. In the `ros2` profile every channel is CDR with a `ros2msg`
//! schema and the header's profile is `ros2`: the topics above that are JSON take the ROS 2 types
//! of [`crate::ros2_msgs`] (`platoon_msgs/msg/Truth`, `Disturbance`, `Event`,
//! `rcl_interfaces/msg/Log`, `tf2_msgs/msg/TFMessage`, `foxglove_msgs/msg/SceneUpdate`), with
//! the same messages at the same times. The chunks are compressed as [`ChunkCompression`] says.
//!
//! `log_time` = `publish_time` = simulation time in ns, `sequence` counts per channel from 1.
//! A JSON body is `serde_json` of the whole struct and a CDR body is written field by field, so
//! the same message always gives the same bytes; the JSON Schemas of our own topics are derived
//! from the types with `schemars` ([`schemas`]; the CDR schemas are declared with their fields in
//! [`crate::cdr`]). The Foxglove schemas are vendored from npm `@foxglove/schemas`
//! (`platoon-recording/schemas/foxglove/`).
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
//!
//! A recording may be split into parts, each a complete file ([`split`]: `run --split-size`,
//! `--split-duration`).
//!
//! The modules: [`file`] creates, opens and finishes a file (or part), [`layout`] registers
//! every schema and channel, [`sink`] writes a message to the file and the taps, [`scene`] makes the Foxglove messages (`/scene`, `/tf`, `/log`) and
//! [`schemas`] the JSON Schemas.

mod file;
mod layout;
mod plan;
mod scene;
mod schemas;
mod selection;
mod sink;
mod split;
#[cfg(test)]
mod tests;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use mcap::records::Metadata;
use mcap::McapError;
use platoon_model::sink::{LogLine, SinkError, StepSink, StepView};
use platoon_model::{
    AgentRecord, Beacon, Control, DisturbanceTruth, Event, ModeSet, ObserverTelemetry, PlantRow,
    Scenario, SensorSample, TruthSample,
};

use crate::cdr::{ActuationRecord, CdrWriter, SensorRecord};
use crate::parts::part_path;
pub use file::ChunkCompression;
use file::{create_file, finish_file, scenario_metadata, write_identity, PartIdentity};
use layout::{Layout, VehicleChans};
use scene::{LogMsg, Time};
use sink::{mcap_error, Chan, Sink};

pub use layout::{ChannelSpec, Profile};
pub use plan::RecordingPlan;
pub use scene::SCENE_KEYFRAME;
pub use selection::{glob_matches, parse_every, SelectionError, TopicSelection, PROTECTED_TOPICS};
pub use sink::Tap;
pub use split::Split;

/// Target uncompressed chunk size.
const CHUNK_SIZE: u64 = 1024 * 1024;
/// Target chunk size of uncompressed chunks ([`ChunkCompression::None`]): a chunk assembled in
/// a buffer that stays in cache. Measured on the paper run in the ros2 profile (farm-bench -n
/// 11, paired, lockstep): 0.93 of the wall time with 1 MiB chunks, for a file 0.3% larger; 64
/// KiB chunks were no faster (1.04 of 256 KiB).
const UNCOMPRESSED_CHUNK_SIZE: u64 = 256 * 1024;
/// zstd level of the chunks. Measured on the recorded paper run (docs/recording.md, "Performance"): level
/// 1 took 20% less recorder CPU than the crate's default (3) for a file 0.6% larger (57.7 against
/// 58.0 MB; with JSON everywhere level 1 was even 9% smaller); lz4 took about 10% less CPU again
/// but wrote 71.7 MB.
const ZSTD_LEVEL: u32 = 1;
/// zstd worker threads. One worker compresses a chunk while the collector goes on reading and
/// encoding the next: measured on the paper run (farm-bench, 7 pairs), 10% less wall time and
/// 10% less CPU than compressing on the collector thread, and 15% faster than two workers (which
/// compete with the platoon for the 2 cores).
const COMPRESSION_THREADS: u32 = 1;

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
    disturbance_ch: usize,
    /// The message of `/plant/disturbance`, refilled every step (its buffer kept).
    disturbance: DisturbanceTruth,
    events_ch: usize,
    /// The log time of the last event written [ns]: `/platoon/events` never goes back in time.
    last_event_ns: u64,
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
    /// The topics the selection thins: topic -> N (0: left out).
    thinned: BTreeMap<String, u32>,
    /// What every part of the file repeats: the run's metadata and scenario, the selection.
    identity: PartIdentity,
    /// When a new part starts ([`Recorder::split`]); none by default.
    split: Split,
    /// The part being written (0 for a recording in one file), and its first step.
    part: usize,
    part_first_step: Option<u64>,
    /// Steps per part of a duration split.
    steps_per_part: Option<u64>,
    /// The size of the part's file so far (bytes handed to it).
    position: Arc<AtomicU64>,
    /// The parts finished so far: (path, bytes).
    finished_parts: Vec<(PathBuf, u64)>,
    followers: usize,
    dt: f64,
    /// How the topics beyond the per-vehicle streams are encoded.
    profile: Profile,
    /// How the chunks of its file (and of every part) are compressed.
    compression: ChunkCompression,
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
    /// The topics the recording thins (`--topics`, `--exclude`, `--every`): topic -> N, the
    /// file keeps every N-th message (0: none); the others are whole.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub thinned: BTreeMap<String, u32>,
    /// The files of a split recording (`--split-size`, `--split-duration`), in order (`path` is
    /// the first); empty for a recording in one file. `bytes` is their sum.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub parts: Vec<PathBuf>,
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
        let default = (Profile::Default, ChunkCompression::Zstd);
        Recorder::open(Some(path), scenario, scenario_text, mode, default)
    }

    /// [`Recorder::create`] in `profile`, its chunks compressed with `compression` (the `ros2`
    /// profile also writes the key `profile` into the metadata record `scenario`).
    pub fn create_in(
        (profile, compression): (Profile, ChunkCompression),
        path: &Path,
        scenario: &Scenario,
        scenario_text: &str,
        mode: &str,
    ) -> Result<Recorder, RecordError> {
        Recorder::open(
            Some(path),
            scenario,
            scenario_text,
            mode,
            (profile, compression),
        )
    }

    /// A recorder that writes no file, only to its taps (the live view of `--no-record`).
    pub fn without_file(scenario: &Scenario, mode: &str, profile: Profile) -> Recorder {
        let encoding = (profile, ChunkCompression::default_for(profile));
        Recorder::open(None, scenario, "", mode, encoding).expect("no file, nothing to fail")
    }

    fn open(
        path: Option<&Path>,
        scenario: &Scenario,
        scenario_text: &str,
        mode: &str,
        (profile, compression): (Profile, ChunkCompression),
    ) -> Result<Recorder, RecordError> {
        let n = scenario.platoon.followers;
        let Some(path) = path else {
            let layout = Layout::register(None, n, profile).expect("no file, nothing to fail");
            return Ok(Recorder::new(
                Sink::new(None, PathBuf::new()),
                layout,
                PathBuf::new(),
                scenario,
                (profile, compression),
            ));
        };
        let partial = temp_path(path, "partial");
        let (mut writer, layout, position) = create_file(&partial, n, profile, compression)?;
        let identity = PartIdentity {
            scenario: scenario_metadata(scenario, mode, profile),
            scenario_text: scenario_text.to_string(),
            selection: None,
        };
        let mk_err = |source| mcap_error(&partial, source);
        write_identity(&mut writer, &identity).map_err(mk_err)?;
        writer.flush().map_err(mk_err)?;
        let sink = Sink::new(Some(writer), partial.clone());
        let mut r = Recorder::new(
            sink,
            layout,
            path.to_path_buf(),
            scenario,
            (profile, compression),
        );
        r.identity = identity;
        r.position = position;
        Ok(r)
    }

    /// A recorder of `scenario` writing to `sink` the channels of `layout`; `path` is the final
    /// path of its file.
    fn new(
        sink: Sink,
        layout: Layout,
        path: PathBuf,
        scenario: &Scenario,
        (profile, compression): (Profile, ChunkCompression),
    ) -> Recorder {
        let n = scenario.platoon.followers;
        let Layout {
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
        } = layout;
        Recorder {
            sink,
            path,
            chans,
            topic_names: names,
            specs,
            truth_ch,
            disturbance_ch,
            disturbance: DisturbanceTruth {
                followers: Vec::with_capacity(n),
                ..DisturbanceTruth::default()
            },
            events_ch,
            last_event_ns: 0,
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
            thinned: BTreeMap::new(),
            identity: PartIdentity {
                scenario: scenario_metadata(scenario, "", profile),
                scenario_text: String::new(),
                selection: None,
            },
            split: Split::default(),
            part: 0,
            part_first_step: None,
            steps_per_part: None,
            position: Arc::new(AtomicU64::new(0)),
            finished_parts: Vec::new(),
            followers: n,
            dt: scenario.time.dt,
            profile,
            compression,
        }
    }

    /// The topics of a recording of a platoon of `followers` followers, in channel order.
    pub fn topics(followers: usize) -> Vec<String> {
        Layout::register(None, followers, Profile::Default)
            .expect("no file, nothing to fail")
            .names
    }

    /// Keeps only what `selection` keeps (checked against [`Recorder::topics`] beforehand),
    /// and writes what it leaves out into the file: the metadata record `recording` (keys
    /// `topics`, `exclude`, `every` as given, `thinned`: a JSON object topic -> N, every N-th
    /// message kept, 0 none). Call it before the first message. Nothing is written for the
    /// lossless default, so its bytes do not change.
    pub fn select(&mut self, selection: &TopicSelection) -> Result<(), RecordError> {
        for (chan, name) in self.chans.iter_mut().zip(&self.topic_names) {
            chan.keep_every = selection.keep_every(name);
        }
        self.thinned = selection.thinned(&self.topic_names);
        if selection.is_everything() {
            return Ok(());
        }
        let Some(writer) = self.sink.writer.as_mut() else {
            return Ok(());
        };
        let every: Vec<String> = selection
            .every
            .iter()
            .map(|(p, n)| format!("{p}={n}"))
            .collect();
        let metadata = Metadata {
            name: "recording".into(),
            metadata: BTreeMap::from([
                ("topics".to_string(), selection.topics.join(",")),
                ("exclude".to_string(), selection.exclude.join(",")),
                ("every".to_string(), every.join(",")),
                (
                    "thinned".to_string(),
                    serde_json::to_string(&self.thinned).expect("a map of numbers serializes"),
                ),
            ]),
        };
        writer
            .write_metadata(&metadata)
            .map_err(|e| mcap_error(&self.sink.path, e))?;
        self.identity.selection = Some(metadata);
        Ok(())
    }

    /// Splits the recording into parts as `split` says ([`split`](self::split) module docs):
    /// `NAME_0.mcap`, `NAME_1.mcap`, ... instead of `NAME.mcap`. Call it before the first
    /// message, after [`Recorder::select`]. Nothing changes for `Split::default()`.
    pub fn split(&mut self, split: Split) -> Result<(), RecordError> {
        if split.is_none() || self.sink.writer.is_none() {
            return Ok(());
        }
        self.split = split;
        self.steps_per_part = split
            .max_duration_s
            .map(|d| ((d / self.dt).round() as u64).max(1));
        // the part being written is part 0: its file is named after it from now on
        let partial = temp_path(&part_path(&self.path, 0), "partial");
        std::fs::rename(&self.sink.path, &partial).map_err(|source| RecordError::Rename {
            from: self.sink.path.clone(),
            to: partial.clone(),
            source,
        })?;
        self.sink.path = partial;
        self.write_split_record(0)
    }

    /// The metadata record `split` of the part being written, which starts at step `first`.
    fn write_split_record(&mut self, first: u64) -> Result<(), RecordError> {
        let text = |v: Option<String>| v.unwrap_or_default();
        let metadata = Metadata {
            name: "split".into(),
            metadata: BTreeMap::from([
                ("part".to_string(), self.part.to_string()),
                ("first_step".to_string(), first.to_string()),
                (
                    "max_bytes".to_string(),
                    text(self.split.max_bytes.map(|b| b.to_string())),
                ),
                (
                    "max_duration_s".to_string(),
                    text(self.split.max_duration_s.map(|d| d.to_string())),
                ),
            ]),
        };
        let path = &self.sink.path;
        let writer = self.sink.writer.as_mut().expect("split() checked the file");
        writer
            .write_metadata(&metadata)
            .map_err(|e| mcap_error(path, e))
    }

    /// Whether step `step` starts a new part.
    fn part_ends_before(&mut self, step: u64) -> bool {
        let first = *self.part_first_step.get_or_insert(step);
        let by_time = self
            .steps_per_part
            .is_some_and(|n| step.saturating_sub(first) >= n);
        let by_size = self
            .split
            .max_bytes
            .is_some_and(|b| self.position.load(Ordering::Relaxed) >= b);
        by_time || by_size
    }

    /// Finishes the part being written and starts the next one at step `step`: every schema
    /// and channel, the run's identity and the record `split` again, so each part is a
    /// complete recording.
    fn next_part(&mut self, step: u64) -> Result<(), RecordError> {
        let writer = self.sink.writer.take().expect("only a file is split");
        let done = part_path(&self.path, self.part);
        let bytes = finish_file(writer, &self.sink.path, &done)?;
        self.finished_parts.push((done, bytes));
        self.part += 1;
        let partial = temp_path(&part_path(&self.path, self.part), "partial");
        let (mut writer, layout, position) =
            create_file(&partial, self.followers, self.profile, self.compression)?;
        for (chan, fresh) in self.chans.iter_mut().zip(&layout.chans) {
            chan.id = fresh.id;
        }
        write_identity(&mut writer, &self.identity).map_err(|e| mcap_error(&partial, e))?;
        self.sink.writer = Some(writer);
        self.sink.path = partial;
        self.position = position;
        self.part_first_step = Some(step);
        // the next `/scene` sends the vehicles again, so a part shows them on its own
        self.vehicles_sent = None;
        self.write_split_record(step)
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
        match self.profile {
            Profile::Default => self.sink.write(chan, time_ns(truth.t), "truth", truth),
            Profile::Ros2 => self.sink.write_cdr(chan, time_ns(truth.t), truth),
        }
    }

    /// `/plant/disturbance`: the followers' true kinematic disturbances of the step of `rows`
    /// (the rows the plant filled in).
    pub fn disturbance(&mut self, step: u64, t: f64, rows: &[PlantRow]) -> Result<(), RecordError> {
        self.disturbance.step = step;
        self.disturbance.t = t;
        self.disturbance.followers.clear();
        self.disturbance.followers.extend(
            rows.iter()
                .skip(1)
                .map(|r| r.disturbance)
                .filter(|d| d.known != 0),
        );
        let chan = &mut self.chans[self.disturbance_ch];
        match self.profile {
            Profile::Default => self
                .sink
                .write(chan, time_ns(t), "disturbance", &self.disturbance),
            Profile::Ros2 => self.sink.write_cdr(chan, time_ns(t), &self.disturbance),
        }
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
    /// event concerns no single vehicle. Logged at its `t`, or at the last event's log time if
    /// that is later: the channel's log times never go back, and an event that reaches the
    /// recorder after a later one keeps its own `step` and `t` in its payload.
    pub fn event(&mut self, e: &Event) -> Result<(), RecordError> {
        let ns = time_ns(e.t).max(self.last_event_ns);
        self.last_event_ns = ns;
        let chan = &mut self.chans[self.events_ch];
        match self.profile {
            Profile::Default => self.sink.write(chan, ns, "event", e),
            Profile::Ros2 => self
                .sink
                .write_with(chan, ns, |buf| crate::ros2_msgs::encode_event(e, buf)),
        }
    }

    /// `/log` as `foxglove.Log`; `level` 1 DEBUG, 2 INFO, 3 WARNING, 4 ERROR, 5 FATAL (0 UNKNOWN;
    /// above 5 is written as 5).
    pub fn log(&mut self, t: f64, line: &LogLine<'_>) -> Result<(), RecordError> {
        let ns = time_ns(t);
        if self.profile == Profile::Ros2 {
            let chan = &mut self.chans[self.log_ch];
            return self.sink.write_with(chan, ns, |buf| {
                let w = &mut CdrWriter::new(buf);
                let (name, file) = (line.name, line.file);
                crate::ros2_msgs::encode_log(
                    w,
                    ns,
                    line.level,
                    name,
                    line.message,
                    file,
                    line.line,
                );
            });
        }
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
        let Recorder {
            sink,
            path,
            thinned,
            split,
            part,
            mut finished_parts,
            ..
        } = self;
        let Sink {
            writer,
            path: partial,
            messages,
            ..
        } = sink;
        let Some(writer) = writer else {
            return Ok(None);
        };
        let target = if split.is_none() {
            path.clone()
        } else {
            part_path(&path, part)
        };
        let bytes = finish_file(writer, &partial, &target)?;
        if split.is_none() {
            return Ok(Some(RecordSummary {
                path,
                messages,
                bytes,
                topics,
                topic_bytes,
                thinned,
                parts: Vec::new(),
            }));
        }
        finished_parts.push((target, bytes));
        Ok(Some(RecordSummary {
            path: finished_parts[0].0.clone(),
            messages,
            bytes: finished_parts.iter().map(|(_, b)| b).sum(),
            topics,
            topic_bytes,
            thinned,
            parts: finished_parts.into_iter().map(|(p, _)| p).collect(),
        }))
    }

    /// Messages per topic written to the file so far.
    fn topic_counts(&self) -> BTreeMap<String, u64> {
        self.topic_names
            .iter()
            .zip(&self.chans)
            .map(|(name, c)| (name.clone(), c.written))
            .collect()
    }

    /// Messages written so far, on every topic.
    pub fn messages_written(&self) -> u64 {
        self.sink.messages
    }
}

impl StepSink for Recorder {
    fn step(&mut self, view: &StepView<'_>) -> Result<(), SinkError> {
        if !self.split.is_none() && self.part_ends_before(view.step) {
            self.next_part(view.step)?;
        }
        let t = view.t;
        self.truth(view.truth)?;
        self.disturbance(view.step, t, view.rows)?;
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
