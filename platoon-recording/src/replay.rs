//! A recorded run played back to the sinks a run feeds.
//!
//! [`replay`] reads a recording with [`scan`](crate::reader::scan) and rebuilds, for every step,
//! the [`StepView`] the run handed its sinks: the truth from `/plant/truth`, each vehicle's
//! row from `/vehicle/<i>/sensor` (with `delivered`), `/vehicle/<i>/actuation` (the applied
//! control, `received`, the plant-side modes) and `/plant/disturbance` (the true disturbances;
//! a recording without it leaves them unknown), and each agent's record from
//! `/vehicle/<i>/control`, `/vehicle/<i>/v2v` and `/vehicle/<i>/observer` (the agent-side
//! modes), each in the encoding its channel names: CDR (the per-vehicle streams of current
//! recordings, and every topic of the `ros2` profile's) or JSON (`/plant/truth`,
//! `/platoon/events` of the default profile, and every topic of older recordings). The events of `/platoon/events` go to the sinks as recorded, derived ones
//! included, so nothing is derived twice. A metrics sink fed this way computes what the run
//! computed, bit for bit: CDR carries the f64 bits, and JSON the shortest round-trip form of
//! every number, parsed back to the same `f64`.
//!
//! The recorder writes a step's messages together, all at the step's time: truth, true
//! disturbances, scene, then per vehicle its sensor and actuation, then the agents' records. Anything else (an
//! event, a log line, a record that came late) closes the step. A step still open where a
//! truncated file breaks is played only if it is whole (every row, and the record of every
//! agent whose control the plant received); otherwise it is dropped and [`Replayed`] says so.

use std::collections::BTreeMap;
use std::ops::ControlFlow;

use platoon_model::sink::{SinkError, StepSink, StepView};
use platoon_model::topics::mcap as topic;
use platoon_model::{
    AgentRecord, Beacon, Control, DisturbanceTruth, ErrorTruth, Event, ModeSet, ObserverTelemetry,
    Phase, PlantRow, Scenario, SensorSample, TrueDisturbance, TruthSample,
};
use serde::Deserialize;

use crate::cdr::{
    ActuationRecord, CdrDecodeError, CdrMessage, SensorRecord, MESSAGE_ENCODING as CDR,
};
use crate::reader::{scan, FileInfo, Item};

/// Why a recording cannot be played back.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    #[error("not a platoon recording: {0}")]
    NotPlatoon(String),
    #[error("the recorded scenario cannot be read: {0}")]
    Scenario(#[source] platoon_model::ScenarioError),
    #[error("message {index} on {topic} cannot be decoded: {source}")]
    Decode {
        topic: String,
        index: u64,
        source: DecodeError,
    },
    #[error("{0}")]
    Sink(#[source] SinkError),
}

/// The run's identity, from the metadata record `scenario`.
#[derive(Debug, Clone)]
pub struct Identity {
    pub scenario: Scenario,
    /// `lockstep`, `realtime` or `fused`.
    pub mode: String,
}

/// The metadata record `scenario` of a platoon recording, as a scenario.
pub fn identity(info: &FileInfo) -> Result<Identity, ReplayError> {
    let meta = info.metadata.get("scenario").ok_or_else(|| {
        ReplayError::NotPlatoon("it has no metadata record `scenario`".to_string())
    })?;
    let toml = meta.get("resolved_toml").ok_or_else(|| {
        ReplayError::NotPlatoon("its metadata `scenario` has no `resolved_toml`".to_string())
    })?;
    let scenario =
        Scenario::resolve_text("the recorded scenario", toml).map_err(ReplayError::Scenario)?;
    Ok(Identity {
        scenario,
        mode: meta.get("mode").cloned().unwrap_or_default(),
    })
}

/// An open step that the break of a truncated file, or a damaged place skipped, left
/// incomplete.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct DroppedStep {
    pub step: u64,
    /// Its messages that were there.
    pub messages: u64,
    /// The index (in file order) of its first message.
    pub first_message: u64,
}

/// What a playback found.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Replayed {
    /// Steps handed to the sinks.
    pub steps: u64,
    pub first_step: Option<u64>,
    pub last_step: Option<u64>,
    /// Events handed to the sinks.
    pub events: u64,
    /// Agent records recorded outside their step (late in real time).
    pub late_records: u64,
    /// Messages read, and of those the messages up to the end of the last step played (every
    /// message but those of a dropped step).
    pub messages: u64,
    pub complete_messages: u64,
    pub dropped: Option<DroppedStep>,
    /// Steps left out because a damaged place the reader skipped cut them.
    pub cut: Vec<DroppedStep>,
}

/// Where a channel's messages go.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Route {
    Truth,
    Disturbance,
    Sensor(usize),
    Actuation(usize),
    Control(usize),
    V2v(usize),
    Observer(usize),
    Events,
    Scene,
    Other,
}

fn route(t: &str, vehicles: usize) -> Route {
    match t {
        topic::TRUTH => return Route::Truth,
        topic::DISTURBANCE => return Route::Disturbance,
        topic::EVENTS => return Route::Events,
        topic::SCENE | topic::TF => return Route::Scene,
        _ => {}
    }
    let Some(rest) = t.strip_prefix("/vehicle/") else {
        return Route::Other;
    };
    let Some((i, kind)) = rest.split_once('/') else {
        return Route::Other;
    };
    let Some(i) = i.parse::<usize>().ok().filter(|i| *i < vehicles) else {
        return Route::Other;
    };
    match kind {
        "sensor" => Route::Sensor(i),
        "actuation" => Route::Actuation(i),
        "control" => Route::Control(i),
        "v2v" => Route::V2v(i),
        "observer" if i > 0 => Route::Observer(i),
        _ => Route::Other,
    }
}

/// `/vehicle/<i>/sensor` as recorded in JSON.
#[derive(Deserialize)]
struct SensorIn {
    step: u64,
    vehicle: u32,
    has_predecessor: u8,
    phase: u8,
    predecessor: platoon_model::geometry::RelativePose,
    v: f64,
    omega: f64,
    delivered: bool,
}

impl SensorIn {
    fn record(self) -> SensorRecord {
        SensorRecord {
            sample: SensorSample {
                step: self.step,
                vehicle: self.vehicle,
                has_predecessor: self.has_predecessor,
                phase: self.phase,
                _reserved: [0; 2],
                predecessor: self.predecessor,
                v: self.v,
                omega: self.omega,
            },
            delivered: self.delivered,
        }
    }
}

/// Why a recorded message cannot be decoded.
#[derive(Debug, thiserror::Error)]
pub enum DecodeError {
    #[error(transparent)]
    Cdr(#[from] CdrDecodeError),
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    #[error(transparent)]
    Event(#[from] crate::ros2_msgs::EventDecodeError),
}

/// A per-vehicle message in its channel's encoding: CDR, or JSON read as `J` and converted.
fn per_vehicle<T: CdrMessage, J: serde::de::DeserializeOwned>(
    cdr: bool,
    data: &[u8],
    from_json: impl FnOnce(J) -> T,
) -> Result<T, DecodeError> {
    if cdr {
        Ok(T::decode(data)?)
    } else {
        Ok(serde_json::from_slice(data).map(from_json)?)
    }
}

/// `/vehicle/<i>/actuation` as recorded in JSON.
#[derive(Deserialize)]
struct ActuationIn {
    step: u64,
    vehicle: u32,
    u: f64,
    omega: f64,
    omega_dot: f64,
    received: bool,
    modes: ModeSet,
}

impl ActuationIn {
    fn record(self) -> ActuationRecord {
        ActuationRecord {
            step: self.step,
            vehicle: self.vehicle,
            u: self.u,
            omega: self.omega,
            omega_dot: self.omega_dot,
            received: self.received,
            modes: self.modes,
        }
    }
}

/// A message, decoded by its route.
enum Decoded {
    Disturbance(DisturbanceTruth),
    Sensor(usize, SensorRecord),
    Actuation(usize, ActuationRecord),
    Control(usize, Control),
    Beacon(usize, Beacon),
    Telemetry(usize, ObserverTelemetry),
    Event(Event),
    Scene,
    Other,
}

struct OpenStep {
    step: u64,
    log_time: u64,
    truth: TruthSample,
    /// Index (in file order) of its first message.
    first_index: u64,
    messages: u64,
    rows: Vec<Option<PlantRow>>,
    sensor_seen: Vec<bool>,
    disturbance_seen: bool,
    control: Vec<Option<Control>>,
    beacon: Vec<Option<Beacon>>,
    telemetry: Vec<Option<ObserverTelemetry>>,
}

impl OpenStep {
    fn new(truth: TruthSample, log_time: u64, first_index: u64, n: usize) -> OpenStep {
        let mut rows = vec![None; n];
        for (i, row) in rows.iter_mut().enumerate() {
            let mut r = PlantRow {
                step: truth.step,
                t: truth.t,
                phase: Phase::Control.code(),
                ..PlantRow::default()
            };
            if let Some(v) = truth.vehicles.get(i) {
                r.vehicle = *v;
            }
            if i > 0 {
                r.error = truth.errors.get(i - 1).copied().unwrap_or(ErrorTruth {
                    id: i as u32,
                    ..ErrorTruth::default()
                });
            }
            *row = Some(r);
        }
        OpenStep {
            step: truth.step,
            log_time,
            truth,
            first_index,
            messages: 1,
            rows,
            sensor_seen: vec![false; n],
            disturbance_seen: false,
            control: vec![None; n],
            beacon: vec![None; n],
            telemetry: vec![None; n],
        }
    }

    /// The followers' true disturbances into their rows (known from now on).
    fn take_disturbance(&mut self, d: DisturbanceTruth) {
        for f in d.followers {
            let row = usize::try_from(f.id)
                .ok()
                .filter(|&i| i > 0)
                .and_then(|i| self.rows.get_mut(i))
                .and_then(Option::as_mut);
            if let Some(row) = row {
                row.disturbance = TrueDisturbance { known: 1, ..f };
            }
        }
        self.disturbance_seen = true;
    }

    /// Every row is there, and every record the rows say the plant received.
    fn whole(&self, actuation_seen: &[bool]) -> bool {
        let rows = self.sensor_seen.iter().all(|s| *s) && actuation_seen.iter().all(|s| *s);
        let records = self.rows.iter().enumerate().all(|(v, r)| {
            let received = r.is_some_and(|r| r.received != 0);
            !received
                || (self.control[v].is_some()
                    && self.beacon[v].is_some()
                    && (v == 0 || self.telemetry[v].is_some()))
        });
        rows && records
    }
}

struct Player<'a, 's> {
    sinks: &'a mut [&'s mut dyn StepSink],
    n: usize,
    open: Option<OpenStep>,
    actuation_seen: Vec<bool>,
    out: Replayed,
    rows: Vec<PlantRow>,
    agents: Vec<Option<AgentRecord>>,
}

impl Player<'_, '_> {
    fn emit(&mut self) -> Result<(), ReplayError> {
        let Some(open) = self.open.take() else {
            return Ok(());
        };
        self.rows.clear();
        self.rows
            .extend(open.rows.iter().map(|r| r.unwrap_or_default()));
        self.agents.clear();
        for v in 0..self.n {
            let record = open.control[v].map(|control| {
                let telemetry = open.telemetry[v];
                AgentRecord {
                    step: open.step,
                    vehicle: v as u32,
                    phase: Phase::Control.code(),
                    has_telemetry: u8::from(telemetry.is_some()),
                    control,
                    beacon: open.beacon[v].unwrap_or_default(),
                    telemetry: telemetry.unwrap_or_default(),
                    ..AgentRecord::default()
                }
            });
            self.agents.push(record);
        }
        let view = StepView {
            step: open.step,
            t: open.truth.t,
            truth: &open.truth,
            rows: &self.rows,
            agents: &self.agents,
        };
        for s in self.sinks.iter_mut() {
            s.step(&view).map_err(ReplayError::Sink)?;
        }
        self.out.steps += 1;
        self.out.first_step.get_or_insert(open.step);
        self.out.last_step = Some(open.step);
        Ok(())
    }

    #[allow(clippy::too_many_arguments)]
    fn message(
        &mut self,
        route: Route,
        topic: &str,
        cdr: bool,
        index: u64,
        log_time: u64,
        data: &[u8],
    ) -> Result<(), ReplayError> {
        let failed = |source: DecodeError| ReplayError::Decode {
            topic: topic.to_string(),
            index,
            source,
        };
        let decode_err = |e: serde_json::Error| failed(DecodeError::Json(e));
        self.out.messages += 1;
        let decoded = match route {
            Route::Truth => {
                self.emit()?;
                let truth: TruthSample = match cdr {
                    true => TruthSample::decode(data).map_err(|e| failed(e.into()))?,
                    false => serde_json::from_slice(data).map_err(decode_err)?,
                };
                self.actuation_seen.iter_mut().for_each(|s| *s = false);
                self.open = Some(OpenStep::new(truth, log_time, index, self.n));
                return Ok(());
            }
            Route::Disturbance => Decoded::Disturbance(match cdr {
                true => DisturbanceTruth::decode(data).map_err(|e| failed(e.into()))?,
                false => serde_json::from_slice(data).map_err(decode_err)?,
            }),
            Route::Sensor(v) => {
                Decoded::Sensor(v, per_vehicle(cdr, data, SensorIn::record).map_err(failed)?)
            }
            Route::Actuation(v) => Decoded::Actuation(
                v,
                per_vehicle(cdr, data, ActuationIn::record).map_err(failed)?,
            ),
            Route::Control(v) => {
                Decoded::Control(v, per_vehicle(cdr, data, |c: Control| c).map_err(failed)?)
            }
            Route::V2v(v) => {
                Decoded::Beacon(v, per_vehicle(cdr, data, |b: Beacon| b).map_err(failed)?)
            }
            Route::Observer(v) => Decoded::Telemetry(
                v,
                per_vehicle(cdr, data, |t: ObserverTelemetry| t).map_err(failed)?,
            ),
            Route::Events => Decoded::Event(match cdr {
                true => crate::ros2_msgs::decode_event(data).map_err(|e| failed(e.into()))?,
                false => serde_json::from_slice(data).map_err(decode_err)?,
            }),
            Route::Scene => Decoded::Scene,
            Route::Other => Decoded::Other,
        };
        // A message of the open step: at its time, of its step, and not seen before.
        let in_step = self.open.as_ref().is_some_and(|open| {
            open.log_time == log_time
                && match &decoded {
                    Decoded::Scene => true,
                    Decoded::Disturbance(d) => d.step == open.step && !open.disturbance_seen,
                    Decoded::Sensor(v, s) => s.sample.step == open.step && !open.sensor_seen[*v],
                    Decoded::Actuation(v, a) => a.step == open.step && !self.actuation_seen[*v],
                    Decoded::Control(v, c) => c.step == open.step && open.control[*v].is_none(),
                    Decoded::Beacon(v, b) => b.step == open.step && open.beacon[*v].is_none(),
                    Decoded::Telemetry(v, t) => t.step == open.step && open.telemetry[*v].is_none(),
                    Decoded::Event(_) | Decoded::Other => false,
                }
        });
        if !in_step {
            self.emit()?;
            match decoded {
                Decoded::Event(e) => {
                    for s in self.sinks.iter_mut() {
                        s.event(&e).map_err(ReplayError::Sink)?;
                    }
                    self.out.events += 1;
                }
                Decoded::Control(..) => self.out.late_records += 1,
                _ => {}
            }
            return Ok(());
        }
        let open = self.open.as_mut().expect("in_step checked it");
        open.messages += 1;
        match decoded {
            Decoded::Disturbance(d) => open.take_disturbance(d),
            Decoded::Sensor(v, s) => {
                if let Some(row) = open.rows[v].as_mut() {
                    row.delivered = u8::from(s.delivered);
                    row.sensor = s.sample;
                }
                open.sensor_seen[v] = true;
            }
            Decoded::Actuation(v, a) => {
                if let Some(row) = open.rows[v].as_mut() {
                    row.received = u8::from(a.received);
                    row.modes = a.modes.bits();
                    row.applied = Control {
                        step: a.step,
                        vehicle: a.vehicle,
                        u: a.u,
                        omega: a.omega,
                        omega_dot: a.omega_dot,
                        ..Control::default()
                    };
                }
                self.actuation_seen[v] = true;
            }
            Decoded::Control(v, c) => open.control[v] = Some(c),
            Decoded::Beacon(v, b) => open.beacon[v] = Some(b),
            Decoded::Telemetry(v, t) => open.telemetry[v] = Some(t),
            Decoded::Scene | Decoded::Event(_) | Decoded::Other => {}
        }
        Ok(())
    }

    /// A damaged place was skipped: the open step is played if it is whole, else left out.
    fn gap(&mut self) -> Result<(), ReplayError> {
        match self.open.take_if(|o| !o.whole(&self.actuation_seen)) {
            Some(open) => {
                self.out.cut.push(DroppedStep {
                    step: open.step,
                    messages: open.messages,
                    first_message: open.first_index,
                });
                Ok(())
            }
            None => self.emit(),
        }
    }

    /// At the end of the readable data: the open step is played if the file is finished or
    /// the step is whole.
    fn end(&mut self, finished: bool) -> Result<(), ReplayError> {
        self.out.complete_messages = self.out.messages;
        let whole = self
            .open
            .as_ref()
            .is_none_or(|o| finished || o.whole(&self.actuation_seen));
        if whole {
            return self.emit();
        }
        let open = self.open.take().expect("checked above");
        self.out.complete_messages = open.first_index;
        self.out.dropped = Some(DroppedStep {
            step: open.step,
            messages: open.messages,
            first_message: open.first_index,
        });
        Ok(())
    }
}

/// Plays the recording `bytes` back to `sinks` (module docs). `info` is [`FileInfo::of`] the
/// same bytes (it names the channels and holds the scenario).
pub fn replay(
    bytes: &[u8],
    info: &FileInfo,
    sinks: &mut [&mut dyn StepSink],
) -> Result<Replayed, ReplayError> {
    replay_parts(&[bytes], info, sinks)
}

/// Plays a recording in parts (a split recording's files, in order) back to `sinks` as one
/// run: a part ends at a step boundary, so the steps go on from one to the next. `info` is
/// [`FileInfo::of_recording`] of the parts.
pub fn replay_parts(
    parts: &[&[u8]],
    info: &FileInfo,
    sinks: &mut [&mut dyn StepSink],
) -> Result<Replayed, ReplayError> {
    let id = identity(info)?;
    let n = id.scenario.platoon.followers + 1;
    let routes: BTreeMap<u16, (Route, &str, bool)> = info
        .channels
        .iter()
        .map(|c| {
            let cdr = c.message_encoding == CDR;
            (c.id, (route(&c.topic, n), c.topic.as_str(), cdr))
        })
        .collect();
    let mut player = Player {
        sinks,
        n,
        open: None,
        actuation_seen: vec![false; n],
        out: Replayed {
            steps: 0,
            first_step: None,
            last_step: None,
            events: 0,
            late_records: 0,
            messages: 0,
            complete_messages: 0,
            dropped: None,
            cut: Vec::new(),
        },
        rows: Vec::with_capacity(n),
        agents: Vec::with_capacity(n),
    };
    let mut failure = None;
    let mut index = 0u64;
    let mut ends_whole = true;
    for bytes in parts {
        let scanned = scan(bytes, |item| {
            let (channel, log_time, data) = match item {
                Item::Message {
                    channel,
                    log_time,
                    data,
                    ..
                } => (channel, log_time, data),
                Item::Damaged { .. } => {
                    return match player.gap() {
                        Ok(()) => ControlFlow::Continue(()),
                        Err(e) => {
                            failure = Some(e);
                            ControlFlow::Break(())
                        }
                    };
                }
                _ => return ControlFlow::Continue(()),
            };
            let (route, topic, cdr) =
                routes
                    .get(&channel)
                    .copied()
                    .unwrap_or((Route::Other, "", false));
            let r = player.message(route, topic, cdr, index, log_time, data);
            index += 1;
            match r {
                Ok(()) => ControlFlow::Continue(()),
                Err(e) => {
                    failure = Some(e);
                    ControlFlow::Break(())
                }
            }
        });
        if let Some(e) = failure {
            return Err(e);
        }
        ends_whole = scanned.finished || scanned.broke.as_ref().is_some_and(|b| b.data_complete);
    }
    player.end(ends_whole)?;
    Ok(player.out)
}
