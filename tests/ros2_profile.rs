//! `platoon run --profile ros2` at process level: every channel CDR with a `ros2msg` schema and
//! the MCAP profile `ros2`, read by every reading command as the default profile is. Fused runs
//! are a pure function of (scenario, seed), so the same run in both profiles must give the same
//! metrics, the same CSV export byte for byte, and its `export --ros2` must be the ros2-profile
//! recording's messages byte for byte. Every recording passes the independent reader
//! (`tests/validate_mcap.py`, through `common::run`).

mod common;

use common::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

const FIXTURE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../tests/fixtures/every-fault.toml"
);

fn path(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A recorded run of the every-fault fixture (5 s) in `mode` and `profile`, with `extra`.
fn recorded(dir: &TempDir, name: &str, mode: &str, profile: &str, extra: &[&str]) -> PathBuf {
    let mcap = dir.path(name);
    let mut args = vec!["run", FIXTURE, "--mode", mode];
    args.extend(["--profile", profile, "--quiet", "--out", path(&mcap)]);
    args.extend(NO_STEP_TIMEOUT);
    args.extend(extra);
    let o = run(&args);
    assert_eq!(o.status.code(), Some(0), "{mode} {profile}: {}", stderr(&o));
    mcap
}

fn inspect(mcap: &Path) -> serde_json::Value {
    let o = run(&["inspect", "--json", path(mcap)]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    serde_json::from_slice(&o.stdout).unwrap()
}

/// The channels of a recording: topic -> (message encoding, schema name, schema encoding),
/// and its header's profile.
fn channels(mcap: &Path) -> (String, BTreeMap<String, (String, String, String)>) {
    let bytes = std::fs::read(mcap).unwrap();
    let mut profile = None;
    for record in mcap::read::LinearReader::new(&bytes).unwrap() {
        if let mcap::records::Record::Header(h) = record.unwrap() {
            profile = Some(h.profile);
            break;
        }
    }
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let chans = summary
        .channels
        .values()
        .map(|c| {
            let s = c.schema.as_ref().expect("every channel has a schema");
            let v = (
                c.message_encoding.clone(),
                s.name.clone(),
                s.encoding.clone(),
            );
            (c.topic.clone(), v)
        })
        .collect();
    (profile.expect("a header"), chans)
}

/// The messages of an MCAP file that is no platoon recording (a bag's): topic -> data.
fn messages_of(mcap: &Path) -> BTreeMap<String, Vec<Vec<u8>>> {
    let bytes = std::fs::read(mcap).unwrap();
    let mut topics: BTreeMap<String, Vec<Vec<u8>>> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let data = m.data.into_owned();
        topics
            .entry(m.channel.topic.clone())
            .or_default()
            .push(data);
    }
    topics
}

/// The files of a directory, name -> bytes.
fn files_of(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            let name = e.file_name().to_string_lossy().into_owned();
            (name, std::fs::read(e.path()).unwrap())
        })
        .collect()
}

#[test]
fn the_ros2_profile_is_all_cdr_and_reads_back_as_the_same_run_in_the_default_profile() {
    let dir = TempDir::new("ros2-profile");
    let default = recorded(&dir, "default.mcap", "fused", "default", &[]);
    let ros2 = recorded(&dir, "ros2.mcap", "fused", "ros2", &[]);

    // the header says ros2 and every channel is CDR with a ros2msg schema
    let (profile, chans) = channels(&ros2);
    assert_eq!(profile, "ros2");
    let (default_profile, default_chans) = channels(&default);
    assert_eq!(default_profile, "");
    assert_eq!(
        chans.keys().collect::<Vec<_>>(),
        default_chans.keys().collect::<Vec<_>>()
    );
    for (topic, (encoding, _, schema_encoding)) in &chans {
        assert_eq!(
            (encoding.as_str(), schema_encoding.as_str()),
            ("cdr", "ros2msg"),
            "{topic}"
        );
    }
    for (topic, ty) in [
        ("/plant/truth", "platoon_msgs/msg/Truth"),
        ("/plant/disturbance", "platoon_msgs/msg/Disturbance"),
        ("/platoon/events", "platoon_msgs/msg/Event"),
        ("/log", "rcl_interfaces/msg/Log"),
        ("/tf", "tf2_msgs/msg/TFMessage"),
        ("/scene", "foxglove_msgs/msg/SceneUpdate"),
    ] {
        assert_eq!(chans[topic].1, ty, "{topic}");
        assert_eq!(
            default_chans[topic].0, "json",
            "{topic} in the default profile"
        );
    }

    // the same metrics, the same step count, the same events
    let (mut a, mut b) = (inspect(&default), inspect(&ros2));
    for v in [&mut a, &mut b] {
        v.as_object_mut().unwrap().remove("file");
    }
    assert_eq!(a["details"], b["details"]);
    assert_eq!(a["steps"], b["steps"]);
    assert!(
        a["details"].as_object().is_some_and(|d| !d.is_empty()),
        "{a}"
    );
    let info = |m: &Path| -> serde_json::Value {
        let o = run(&["info", "--json", path(m)]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        serde_json::from_slice(&o.stdout).unwrap()
    };
    let (ia, ib) = (info(&default), info(&ros2));
    assert_eq!(
        (ia["profile"].as_str(), ib["profile"].as_str()),
        (Some(""), Some("ros2"))
    );
    let o = run(&["info", path(&ros2)]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("profile:      ros2"));
    assert_eq!(ia["messages"], ib["messages"]);
    assert_eq!(ia["steps"], ib["steps"]);

    // the CSV export of both: the same files, byte for byte
    let (csv_a, csv_b) = (dir.path("csv-default"), dir.path("csv-ros2"));
    for (m, out) in [(&default, &csv_a), (&ros2, &csv_b)] {
        let o = run(&["export", "--csv", path(m), path(out), "--quiet"]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    }
    let (fa, fb) = (files_of(&csv_a), files_of(&csv_b));
    assert_eq!(fa.keys().collect::<Vec<_>>(), fb.keys().collect::<Vec<_>>());
    assert!(fa.len() >= 20, "{:?}", fa.keys());
    for (name, bytes) in &fa {
        assert!(bytes == &fb[name], "{name} differs between the profiles");
    }

    // the export of the default recording converts to what the ros2 profile records
    let bag = dir.path("bag");
    let o = run(&["export", "--ros2", path(&default), path(&bag)]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let exported = messages_of(&bag.join("bag_0.mcap"));
    let recorded_ros2 = read_mcap(&ros2);
    assert_eq!(exported.len(), recorded_ros2.len());
    for (topic, messages) in &recorded_ros2 {
        assert!(
            &exported[topic] == messages,
            "{topic}: the export's CDR differs"
        );
    }

    // the same run in the ros2 profile, the same bytes
    let again = recorded(&dir, "again.mcap", "fused", "ros2", &[]);
    assert!(std::fs::read(&ros2).unwrap() == std::fs::read(&again).unwrap());
}

#[test]
fn lockstep_in_the_ros2_profile_has_the_metrics_of_fused_in_the_default_profile() {
    let dir = TempDir::new("ros2-profile-lockstep");
    let fused = recorded(&dir, "fused.mcap", "fused", "default", &[]);
    let lockstep = recorded(&dir, "lockstep.mcap", "lockstep", "ros2", &[]);
    let (a, b) = (inspect(&fused), inspect(&lockstep));
    assert_eq!(a["details"], b["details"]);
    // every fault of the fixture acted, and the ros2 events say so
    let applied: Vec<&str> = b["events"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e["kind"] == "fault_applied")
        .filter_map(|e| e["detail"]["fault"].as_str())
        .collect();
    for kind in ["kill", "restart", "stall"] {
        assert!(applied.contains(&kind), "{kind} in {applied:?}");
    }
    // an agent's log lines (rcl_interfaces/msg/Log) are in the recording
    let (_, chans) = channels(&lockstep);
    assert_eq!(chans["/log"].1, "rcl_interfaces/msg/Log");
    assert!(read_mcap(&lockstep)["/log"].len() > 3);
}

#[test]
fn a_split_and_a_truncated_ros2_recording_read_as_one_run_and_recover() {
    let dir = TempDir::new("ros2-profile-split");
    let whole = recorded(&dir, "whole.mcap", "fused", "ros2", &[]);
    let split = dir.path("split.mcap");
    let mut args = vec!["run", FIXTURE, "--mode", "fused"];
    args.extend(["--profile", "ros2", "--quiet", "--split-duration", "2"]);
    args.extend(["--out", path(&split)]);
    let o = run(&args);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let parts: Vec<PathBuf> = (0..3)
        .map(|i| dir.path(&format!("split_{i}.mcap")))
        .collect();
    for p in &parts {
        assert_valid_recording(p);
        assert_eq!(channels(p).0, "ros2", "{}", p.display());
    }
    let whole_metrics = inspect(&whole);
    assert_eq!(inspect(&parts[0])["details"], whole_metrics["details"]);

    // cut in the middle: recover keeps whole steps, and plot draws them
    let bytes = std::fs::read(&whole).unwrap();
    let cut = dir.path("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let fixed = dir.path("fixed.mcap");
    let o = run(&["recover", path(&cut), "--out", path(&fixed)]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(channels(&fixed).0, "ros2");
    let steps = inspect(&fixed)["steps"].as_u64().unwrap();
    assert!(steps > 1000 && steps < 4000, "{steps}");
    let plots = dir.path("plots");
    let o = run(&["plot", path(&fixed), "--out", path(&plots)]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(std::fs::read_dir(&plots).unwrap().count() >= 3);
}

#[test]
fn a_profile_or_compression_that_does_not_exist_is_bad_input() {
    for args in [
        ["run", "--profile", "ros1", "--no-record"],
        ["run", "--compression", "lz4", "--quiet"],
    ] {
        let o = run(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let e = stderr(&o);
        assert!(e.contains("expected one of"), "{args:?}: {e}");
    }
}
