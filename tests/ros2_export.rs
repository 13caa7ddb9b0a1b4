//! `platoon export --ros2` at process level: the rosbag2 directory of a short run (with a
//! scheduled kill, so that the events and logs hold faults and modes) is read by the PyPI
//! `rosbags` package with the types of `ros2/platoon_msgs` (`tests/ros2_reader.py`, in a
//! virtual environment of `tests/ros2_reader.requirements.txt`): every message deserializes,
//! and the values equal the recording's. A `run --profile ros2` recording reads the same way, as
//! a bare file and exported, with the values of the same run in the default profile. Two
//! exports are the same bytes; a directory that exists or a file that is no recording exits 2
//! and writes nothing.

mod common;

use common::*;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;

/// A Python with the packages of `tests/ros2_reader.requirements.txt` ([`pinned_venv`]).
fn python_with_rosbags() -> PathBuf {
    static PYTHON: OnceLock<PathBuf> = OnceLock::new();
    PYTHON
        .get_or_init(|| {
            let imports = |python: &Path| {
                Command::new(python)
                    .args(["-c", "import rosbags, rosbags.dataframe, mcap, pandas"])
                    .stderr(Stdio::null())
                    .status()
                    .is_ok_and(|s| s.success())
            };
            let requirements = Path::new(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../tests/ros2_reader.requirements.txt"
            ));
            let (python, _lock) = pinned_venv("ros2-reader-venv", requirements, imports);
            assert!(imports(&python), "{} lacks rosbags", python.display());
            python
        })
        .clone()
}

fn export(mcap: &Path, out: &Path) -> std::process::Output {
    run(&[
        "export",
        "--ros2",
        mcap.to_str().unwrap(),
        out.to_str().unwrap(),
    ])
}

#[test]
fn rosbags_reads_the_export_whole_with_the_package_types_and_the_recorded_values() {
    let dir = TempDir::new("ros2-export");
    let mcap = dir.path("run.mcap");
    let o = run(&[
        "run",
        "--followers",
        "3",
        "--duration",
        "0.5",
        "--fault",
        "kill:2@0.2",
        "--quiet",
        "--out",
        mcap.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let bag = dir.path("bag");
    let o = export(&mcap, &bag);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        !stderr(&o).contains("left out"),
        "every topic has a ROS 2 type, /scene too: {}",
        stderr(&o)
    );
    let mut files: Vec<String> = std::fs::read_dir(&bag)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    assert_eq!(files, ["bag_0.mcap", "metadata.yaml"]);

    let summary = read_with_rosbags(&bag, &mcap);
    assert_eq!(summary["ok"], true);
    let topics = read_mcap(&mcap);
    let exported: usize = topics.values().map(|m| m.len()).sum();
    assert_eq!(summary["messages"], exported, "{summary}");
    for topic in [
        "/plant/truth",
        "/platoon/events",
        "/log",
        "/tf",
        "/scene",
        "/vehicle/3/sensor",
    ] {
        assert_eq!(
            summary["topics"][topic],
            topics[topic].len(),
            "{topic}: {summary}"
        );
    }

    // the same recording, the same bytes
    let again = dir.path("again");
    let o = export(&mcap, &again);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::read(bag.join("bag_0.mcap")).unwrap(),
        std::fs::read(again.join("again_0.mcap")).unwrap()
    );
    let yaml = |d: &Path| std::fs::read_to_string(d.join("metadata.yaml")).unwrap();
    assert_eq!(yaml(&bag).replace("bag_0", "again_0"), yaml(&again));
}

/// Runs tests/ros2_reader.py on the export `bag` of `original`; its JSON summary.
fn read_with_rosbags(bag: &Path, original: &Path) -> serde_json::Value {
    let msg_dir = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../ros2/platoon_msgs/msg"
    ));
    let o = Command::new(python_with_rosbags())
        .arg(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../tests/ros2_reader.py"
        ))
        .arg(bag)
        .arg(msg_dir)
        .arg(original)
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "tests/ros2_reader.py failed:\n{out}\n{}",
        stderr(&o)
    );
    serde_json::from_str(out.lines().last().unwrap()).unwrap()
}

#[test]
fn rosbags_reads_a_ros2_profile_run_whole_with_the_package_types_and_the_default_runs_values() {
    // fused runs are a pure function of (scenario, seed): the same run in both profiles
    let dir = TempDir::new("ros2-profile-rosbags");
    let fixture = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../tests/fixtures/every-fault.toml"
    );
    let recorded = |name: &str, profile: &str| {
        let mcap = dir.path(name);
        let o = run(&[
            "run",
            fixture,
            "--mode",
            "fused",
            "--profile",
            profile,
            "--quiet",
            "--out",
            mcap.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        mcap
    };
    let default = recorded("default.mcap", "default");
    let ros2 = recorded("ros2.mcap", "ros2");
    // the bare file, as AnyReader opens it, against the default profile's recording
    let summary = read_with_rosbags(&ros2, &default);
    assert_eq!(summary["ok"], true, "{summary}");
    let topics = read_mcap(&default);
    let all: usize = topics.values().map(|m| m.len()).sum();
    assert_eq!(summary["messages"], all, "{summary}");
    for topic in ["/plant/truth", "/platoon/events", "/scene", "/tf"] {
        assert_eq!(summary["topics"][topic], topics[topic].len(), "{topic}");
    }
    // and its export, a rosbag2 directory
    let bag = dir.path("bag");
    let o = export(&ros2, &bag);
    assert!(o.status.success(), "{}", stderr(&o));
    let summary = read_with_rosbags(&bag, &default);
    assert_eq!(summary["ok"], true, "{summary}");
    assert_eq!(summary["messages"], all, "{summary}");
}

#[test]
fn regression_an_older_recordings_beacons_export_with_this_versions_schema() {
    // a recording of an earlier version (its Beacon schema has no `coupled_law`, written as
    // padding): the bag embeds this version's Beacon, so its types are ros2/platoon_msgs's,
    // and its (truncated) messages read whole
    let dir = TempDir::new("ros2-export-old");
    let old = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../tests/fixtures/fuzz/partial-lockstep-2-followers-kill.mcap"
    ));
    let bag = dir.path("old");
    let o = export(old, &bag);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("truncated"), "{}", stderr(&o));
    let summary = read_with_rosbags(&bag, old);
    assert_eq!(summary["ok"], true);
    assert_eq!(summary["topics"]["/vehicle/1/v2v"], 20, "{summary}");
}

#[test]
fn an_existing_directory_or_a_file_that_is_no_recording_exits_2_and_writes_nothing() {
    let dir = TempDir::new("ros2-export-bad");
    let mcap = dir.path("run.mcap");
    let o = run(&[
        "run",
        "--followers",
        "1",
        "--duration",
        "0.05",
        "--quiet",
        "--out",
        mcap.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // a directory that exists is kept as it is
    let existing = dir.path("existing");
    std::fs::create_dir(&existing).unwrap();
    std::fs::write(existing.join("notes.txt"), "mine").unwrap();
    let o = export(&mcap, &existing);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("it exists"), "{}", stderr(&o));
    assert_eq!(std::fs::read_dir(&existing).unwrap().count(), 1);
    // not a recording: nothing is created
    let text = dir.path("notes.mcap");
    std::fs::write(&text, "not a recording").unwrap();
    let new = dir.path("new");
    let o = export(&text, &new);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("notes.mcap"), "{}", stderr(&o));
    assert!(!new.exists());
    // nothing of a temporary directory is left beside them
    let names: Vec<String> = std::fs::read_dir(&dir.0)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(!names.iter().any(|n| n.contains(".tmp")), "{names:?}");
}
