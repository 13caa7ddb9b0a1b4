//! The recorder's tests: every message against its schema, the scene, determinism, a killed
//! writer and a full disk.

use super::schemas::{
    event_schema, truth_schema, FRAME_TRANSFORM_SCHEMA, LOG_SCHEMA, SCENE_UPDATE_SCHEMA,
};
use super::*;
use crate::cdr::CdrMessage;
use mcap::read::{LinearReader, Options};
use mcap::records::MessageHeader;
use mcap::records::Record;
use mcap::{MessageStream, WriteOptions};
use platoon_model::{ErrorTruth, EventDetail, Mode, VehicleTruth};
use serde_json::{json, Value};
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

/// Whether `value` is valid against `schema`, for the keywords of our schemas and of Foxglove's
/// (`type`, `const`, `enum`, `minimum`, `maximum`, `properties`, `required`, `items`, `oneOf`,
/// `additionalProperties: false`, `unevaluatedProperties: false` over `oneOf`); other keywords
/// are ignored. (tests/validate_mcap.py validates with the full `jsonschema`.)
fn valid(schema: &Value, value: &Value) -> bool {
    let Some(s) = schema.as_object() else {
        return true;
    };
    let is = |ty: &str| match ty {
        "integer" => value.is_i64() || value.is_u64(),
        "number" => value.is_number(),
        "string" => value.is_string(),
        "boolean" => value.is_boolean(),
        "array" => value.is_array(),
        "object" => value.is_object(),
        "null" => value.is_null(),
        _ => true,
    };
    let typed = match s.get("type") {
        Some(Value::String(ty)) => is(ty),
        Some(Value::Array(tys)) => tys.iter().filter_map(Value::as_str).any(is),
        _ => true,
    };
    let bounded = value.as_f64().is_none_or(|v| {
        s.get("minimum")
            .and_then(Value::as_f64)
            .is_none_or(|m| v >= m)
            && s.get("maximum")
                .and_then(Value::as_f64)
                .is_none_or(|m| v <= m)
    });
    if !typed
        || !bounded
        || s.get("const").is_some_and(|c| c != value)
        || s.get("enum")
            .and_then(Value::as_array)
            .is_some_and(|e| !e.contains(value))
    {
        return false;
    }
    if let (Some(items), Some(arr)) = (s.get("items"), value.as_array()) {
        if !arr.iter().all(|v| valid(items, v)) {
            return false;
        }
    }
    let props = |s: &Value| s.get("properties").and_then(Value::as_object).cloned();
    let mut known: Vec<String> = props(schema)
        .into_iter()
        .flatten()
        .map(|(k, _)| k)
        .collect();
    if let Some(alternatives) = s.get("oneOf").and_then(Value::as_array) {
        let matching: Vec<&Value> = alternatives.iter().filter(|a| valid(a, value)).collect();
        let [one] = matching[..] else {
            return false;
        };
        known.extend(props(one).into_iter().flatten().map(|(k, _)| k));
    }
    let Some(obj) = value.as_object() else {
        return true;
    };
    let closed = |key: &str| s.get(key) == Some(&Value::Bool(false));
    let declared = |k: &String| props(schema).is_some_and(|p| p.contains_key(k));
    props(schema)
        .into_iter()
        .flatten()
        .all(|(k, sub)| obj.get(&k).is_none_or(|v| valid(&sub, v)))
        && s.get("required")
            .and_then(Value::as_array)
            .into_iter()
            .flatten()
            .filter_map(Value::as_str)
            .all(|k| obj.contains_key(k))
        && (!closed("additionalProperties") || obj.keys().all(declared))
        && (!closed("unevaluatedProperties") || obj.keys().all(|k| known.contains(k)))
}

/// One event of every kind.
fn every_event() -> Vec<Event> {
    use platoon_model::{Detection, ExitCause, FaultKind, ProcessAction};
    let process = || "agent-3".to_string();
    let details = [
        EventDetail::ProcessStart {
            process: process(),
            pid: 7,
            command: None,
        },
        EventDetail::ProcessExit {
            process: process(),
            pid: 7,
            cause: ExitCause::KilledFromOutside { signal: 9 },
            scheduled: true,
        },
        EventDetail::Announce {
            v: 3.0,
            omega: 0.0,
            e_x: 0.5,
            e_y: 0.0,
            e_theta: 0.0,
        },
        EventDetail::FaultApplied {
            fault: FaultKind::Kill,
            index: 0,
            action: Some(ProcessAction::Kill),
        },
        EventDetail::FaultEnded {
            fault: FaultKind::V2v,
            index: 1,
            action: None,
        },
        EventDetail::FaultDetected {
            detection: Detection::Exited {
                cause: ExitCause::Failed { status: 3 },
            },
        },
        EventDetail::Recovered { silent_steps: 3 },
        EventDetail::RestartFailed { waited_ms: 100 },
        EventDetail::Reinitialised { skipped_steps: 2 },
        EventDetail::ModeEntered {
            mode: Mode::DeadReckoning,
        },
        EventDetail::ModeLeft {
            mode: Mode::Hold,
            duration_s: 0.5,
        },
        EventDetail::Collision { gap_m: -0.01 },
        EventDetail::CollisionEnded {
            min_gap_m: -0.02,
            duration_s: 0.1,
        },
        EventDetail::DeadlineMiss {},
        EventDetail::StepLatency {
            steps: 10,
            p50_us: 1.0,
            p99_us: 2.0,
            max_us: 3.0,
        },
        EventDetail::LinkLatency {
            samples: 10,
            p50_us: 100.0,
            p99_us: 200.0,
            max_us: 300.0,
        },
        EventDetail::Diverged {},
        EventDetail::Stopped { signal: 15 },
    ];
    details
        .into_iter()
        .enumerate()
        .map(|(i, d)| Event::new(i as u64, i as f64 * 0.001, (i % 2 == 0).then_some(2), d))
        .collect()
}

#[test]
fn the_derived_schemas_take_every_message_and_only_those() {
    let truth = serde_json::to_value(truth_at(3, 2)).unwrap();
    let schema = truth_schema();
    assert_eq!(schema["title"], json!("platoon.TruthSample"));
    assert!(valid(&schema, &truth), "{schema:#}");
    let mut extra = truth.clone();
    extra["vehicles"][0]["z"] = json!(0.0);
    assert!(!valid(&schema, &extra), "closed objects");
    let mut missing = truth.clone();
    missing.as_object_mut().unwrap().remove("errors");
    assert!(!valid(&schema, &missing), "every field required");

    let schema = event_schema();
    assert_eq!(schema["title"], json!("platoon.Event"));
    let events = every_event();
    let kinds = schema["oneOf"].as_array().unwrap().len();
    assert_eq!(
        events.len(),
        kinds,
        "one event of each of the {kinds} kinds"
    );
    // `kind` and `detail` are declared at the top too (Foxglove's datatypes).
    let listed = schema["properties"]["kind"]["enum"].as_array().unwrap();
    let named: Vec<Value> = events.iter().map(|e| json!(e.detail.kind())).collect();
    assert_eq!(listed, &named);
    assert_eq!(schema["properties"]["detail"]["type"], json!("object"));
    for e in &events {
        let value = serde_json::to_value(e).unwrap();
        assert!(valid(&schema, &value), "{value}");
    }
    // an agent program of the user's own: its command is part of its start
    let external = Event::new(
        0,
        0.0,
        Some(2),
        EventDetail::ProcessStart {
            process: "external-agent 2".into(),
            pid: 8,
            command: Some(vec!["python3".into(), "my agent.py".into()]),
        },
    );
    let value = serde_json::to_value(&external).unwrap();
    assert!(valid(&schema, &value), "{value}");
    assert_eq!(value["detail"]["command"][1], json!("my agent.py"));
    let value = serde_json::to_value(&events[0]).unwrap();
    for (key, bad) in [
        ("vehicle", json!(-2)),
        ("kind", json!("no_such_kind")),
        ("extra", json!(1)),
        ("detail", json!({})),
    ] {
        let mut wrong = value.clone();
        wrong[key] = bad;
        assert!(!valid(&schema, &wrong), "{wrong}");
    }
    // Nothing refers elsewhere: a reader needs no `$ref` resolution.
    for s in [truth_schema(), event_schema()] {
        assert!(!s.to_string().contains("$ref"), "{s}");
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
        assert!(valid(&schema_json, &value), "{}: {value}", ch.topic);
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
    // truth, disturbance; 4 streams of every vehicle, the followers' observers; events, log,
    // scene, tf
    assert_eq!(stats.channel_count as usize, 2 + 4 * (n + 1) + n + 4);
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

/// Regression (a real-time run with a remote agent killed and started again, on a loaded host:
/// the independent reader found one `/platoon/events` message logged a step before the one
/// written ahead of it): the channel's log times never go back, and the late event keeps its
/// own step and time in its payload.
#[test]
fn regression_an_event_that_comes_after_a_later_one_is_logged_no_earlier_than_it() {
    let tmp = TempPath::new("late-event");
    let mut rec = Recorder::create(&tmp.0, &scenario(1), "", "realtime").unwrap();
    let at = |k: u64| Event::new(k, k as f64 * 0.001, Some(1), EventDetail::DeadlineMiss {});
    for k in [6713, 6714, 6713, 6715] {
        rec.event(&at(k)).unwrap();
    }
    rec.finish().unwrap();
    let buf = std::fs::read(&tmp.0).unwrap();
    let logged: Vec<(u64, u64, u64)> = MessageStream::new(&buf)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == "/platoon/events")
        .map(|m| {
            let e: Value = serde_json::from_slice(&m.data).unwrap();
            let t_ns = (e["t"].as_f64().unwrap() * 1e9).round() as u64;
            (m.log_time, e["step"].as_u64().unwrap(), t_ns)
        })
        .collect();
    let ms = 1_000_000;
    assert_eq!(
        logged,
        [
            (6713 * ms, 6713, 6713 * ms),
            (6714 * ms, 6714, 6714 * ms),
            (6714 * ms, 6713, 6713 * ms),
            (6715 * ms, 6715, 6715 * ms),
        ]
    );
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

#[test]
fn a_topic_selection_leaves_out_and_thins_topics_and_says_so_in_the_file() {
    let n = 2;
    let tmp = TempPath::new("selected");
    let sc = scenario(n);
    let mut rec = Recorder::create(&tmp.0, &sc, "", "fused").unwrap();
    let selection = TopicSelection {
        topics: vec![],
        exclude: vec!["/vehicle/*/observer".into(), "/vehicle/?/control".into()],
        every: vec![("/vehicle/1/*".into(), 2), ("/plant/truth".into(), 3)],
    };
    selection.check(&Recorder::topics(n)).unwrap();
    rec.select(&selection).unwrap();
    for k in 0..10 {
        write_step(&mut rec, k, n);
    }
    let summary = rec.finish().unwrap().expect("a file");
    let buf = std::fs::read(&tmp.0).unwrap();
    let mut counts: HashMap<String, Vec<u32>> = HashMap::new();
    let mut truth_steps = Vec::new();
    let mut sensor_1_steps = Vec::new();
    for m in MessageStream::new(&buf).unwrap() {
        let m = m.unwrap();
        counts
            .entry(m.channel.topic.clone())
            .or_default()
            .push(m.sequence);
        if m.channel.topic == "/plant/truth" {
            let v: Value = serde_json::from_slice(&m.data).unwrap();
            truth_steps.push(v["step"].as_u64().unwrap());
        }
        if m.channel.topic == "/vehicle/1/sensor" {
            sensor_1_steps.push(SensorRecord::decode(&m.data).unwrap().sample.step);
        }
    }
    // every 3rd truth, every 2nd message of vehicle 1's kept streams, numbered in the file
    // from 1 without a gap
    assert_eq!(truth_steps, [0, 3, 6, 9]);
    assert_eq!(counts["/plant/truth"], [1, 2, 3, 4]);
    assert_eq!(sensor_1_steps, [0, 2, 4, 6, 8]);
    assert_eq!(counts["/vehicle/1/sensor"], [1, 2, 3, 4, 5]);
    assert_eq!(counts["/vehicle/2/sensor"].len(), 10);
    for gone in [
        "/vehicle/1/observer",
        "/vehicle/2/observer",
        "/vehicle/0/control",
    ] {
        assert!(!counts.contains_key(gone), "{gone}");
    }
    assert_eq!(summary.topics["/plant/truth"], 4);
    assert_eq!(summary.topics["/vehicle/1/observer"], 0);
    assert_eq!(
        summary.messages,
        counts.values().map(|v| v.len() as u64).sum::<u64>()
    );
    assert_eq!(summary.thinned["/plant/truth"], 3);
    assert_eq!(summary.thinned["/vehicle/2/observer"], 0);
    assert_eq!(summary.thinned["/vehicle/1/v2v"], 2);
    assert!(!summary.thinned.contains_key("/vehicle/2/sensor"));
    // the file says what it left out
    let sum = mcap::Summary::read(&buf).unwrap().expect("a summary");
    let recording = sum
        .metadata_indexes
        .iter()
        .map(|i| mcap::read::metadata(&buf, i).unwrap())
        .find(|m| m.name == "recording")
        .expect("the metadata record `recording`");
    assert_eq!(
        recording.metadata["exclude"],
        "/vehicle/*/observer,/vehicle/?/control"
    );
    assert_eq!(recording.metadata["every"], "/vehicle/1/*=2,/plant/truth=3");
    let thinned: BTreeMap<String, u32> =
        serde_json::from_str(&recording.metadata["thinned"]).unwrap();
    assert_eq!(thinned, summary.thinned);
}

#[test]
fn the_lossless_default_writes_no_selection_record_and_the_same_bytes() {
    let write = |select: bool| {
        let tmp = TempPath::new(&format!("default-{select}"));
        let mut rec = Recorder::create(&tmp.0, &scenario(1), "", "fused").unwrap();
        if select {
            rec.select(&TopicSelection::default()).unwrap();
        }
        for k in 0..5 {
            write_step(&mut rec, k, 1);
        }
        let summary = rec.finish().unwrap().unwrap();
        assert!(summary.thinned.is_empty());
        std::fs::read(&tmp.0).unwrap()
    };
    assert!(write(true) == write(false));
}

#[test]
fn uncompressed_chunks_go_without_crcs_and_zstd_chunks_with_them() {
    // (compression of the chunks, whether every chunk has its CRC)
    let n = 1;
    for (compression, name, crc) in [
        (ChunkCompression::Zstd, "zstd", true),
        (ChunkCompression::None, "", false),
    ] {
        let tmp = TempPath::new(&format!("crc-{name}"));
        let encoding = (Profile::Ros2, compression);
        let mut rec = Recorder::create_in(encoding, &tmp.0, &scenario(n), "", "fused").unwrap();
        for step in 0..50 {
            write_step(&mut rec, step, n);
        }
        rec.finish().unwrap();
        let bytes = std::fs::read(&tmp.0).unwrap();
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        assert!(!summary.chunk_indexes.is_empty());
        let mut chunks = 0;
        for record in mcap::read::LinearReader::new(&bytes).unwrap() {
            if let mcap::records::Record::Chunk { header, .. } = record.unwrap() {
                chunks += 1;
                assert_eq!(header.compression, name);
                assert_eq!(header.uncompressed_crc != 0, crc, "{name}");
            }
        }
        assert!(chunks > 0);
        // and the messages read back either way
        let read = mcap::MessageStream::new(&bytes).unwrap().count();
        assert_eq!(read as u64, summary.stats.unwrap().message_count);
    }
}
