//! A vehicle of the user's own in Rust (`vehicle_agent::client`): the example crate
//! `examples/rust-agent` (binary `platoon-example-agent`), started with `--agent`, in place of
//! built-in agents. Its law computes what the built-in proposed law computes, so a lockstep run
//! with it is the all-built-in run bit for bit.
//!
//! Compared, message bytes: `/plant/truth` and every `/vehicle/<i>/...` stream (sensor,
//! actuation, control, v2v, observer: the data topics), the 3D scene (`/tf`, `/scene`: drawn
//! from the truth every so many steps), and `/platoon/events` without the process events
//! (`process_start`, `process_exit`: pids, process names, an external agent's command) and
//! `step_latency` (wall-clock times). `/log` is not compared: its lines name the processes.

mod common;

use common::*;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// The example's binary, next to `platoon` in the same target directory. `cargo test
/// --release --workspace` builds it (for the example's own test,
/// `examples/rust-agent/tests/outside_a_run.rs`); a test of the `platoon` package alone does not.
fn example_agent() -> PathBuf {
    let platoon = PathBuf::from(env!("CARGO_BIN_EXE_platoon"));
    let path = platoon.with_file_name("platoon-example-agent");
    assert!(
        path.is_file(),
        "{} is missing: build it with `cargo build --release -p platoon-example-agent` \
         (or run the tests with `cargo test --release --workspace`, which builds it)",
        path.display()
    );
    path
}

/// `VEHICLE='PROGRAM'` for `--agent`.
fn agent_arg(vehicle: usize, program: &std::path::Path) -> String {
    format!("{vehicle}='{}'", program.display())
}

/// The topics of the paper scenario's first 3 s in lockstep with the given `--agent`
/// arguments, recorded to `name.mcap` in `dir`, and its metrics.
fn paper_run(
    dir: &TempDir,
    name: &str,
    agents: &[String],
) -> (BTreeMap<String, Vec<Vec<u8>>>, serde_json::Value) {
    let mcap = dir.path(&format!("{name}.mcap"));
    let json = dir.path(&format!("{name}.json"));
    let mut args = vec![
        "run",
        "--duration",
        "3",
        "--quiet",
        "--out",
        mcap.to_str().unwrap(),
        "--metrics-json",
        json.to_str().unwrap(),
    ];
    for a in agents {
        args.extend(["--agent", a.as_str()]);
    }
    args.extend(NO_STEP_TIMEOUT);
    let o = run(&args);
    assert_eq!(o.status.code(), Some(0), "{name}: {}", stderr(&o));
    (read_mcap(&mcap), metrics(&json))
}

/// Every topic that does not name a process or carry wall-clock times (the module docs).
fn comparable(t: &BTreeMap<String, Vec<Vec<u8>>>) -> BTreeMap<String, Vec<Vec<u8>>> {
    let mut out = data_topics(t);
    assert_eq!(out["/plant/truth"].len(), 3000, "3 s of 1 ms steps");
    assert!(out.keys().any(|k| k == "/vehicle/2/observer"));
    for topic in ["/tf", "/scene"] {
        out.insert(topic.into(), t[topic].clone());
    }
    let events: Vec<Vec<u8>> = t["/platoon/events"]
        .iter()
        .filter(|m| {
            let e: serde_json::Value = serde_json::from_slice(m).expect("a JSON event");
            !matches!(
                e["kind"].as_str(),
                Some("process_start" | "process_exit" | "step_latency")
            )
        })
        .cloned()
        .collect();
    assert!(!events.is_empty(), "the announcements are events");
    out.insert("/platoon/events".into(), events);
    out
}

/// The first topic where `a` and `b` differ, and the first message index.
fn first_difference(
    a: &BTreeMap<String, Vec<Vec<u8>>>,
    b: &BTreeMap<String, Vec<Vec<u8>>>,
) -> Option<String> {
    if a.keys().ne(b.keys()) {
        return Some(format!(
            "topics {:?} vs {:?}",
            a.keys().collect::<Vec<_>>(),
            b.keys().collect::<Vec<_>>()
        ));
    }
    a.iter().find_map(|(topic, ma)| {
        let mb = &b[topic];
        let i = ma.iter().zip(mb).position(|(x, y)| x != y);
        match (i, ma.len() == mb.len()) {
            (None, true) => None,
            (Some(i), _) => Some(format!("{topic}: message {i}")),
            (None, false) => Some(format!("{topic}: {} vs {} messages", ma.len(), mb.len())),
        }
    })
}

#[test]
fn the_example_agent_as_vehicle_2_equals_the_all_built_in_run_bit_for_bit() {
    let example = example_agent();
    let dir = TempDir::new("rust-client-equal");
    let (built_in, m_built_in) = paper_run(&dir, "built-in", &[]);
    let (ext, m_ext) = paper_run(&dir, "example-2", &[agent_arg(2, &example)]);
    // the leader and the tail too, and the built-in agent's own binary finding its vehicle in
    // PLATOON_VEHICLE (no --vehicle)
    let built_in_binary = PathBuf::from(env!("CARGO_BIN_EXE_vehicle-agent"));
    let (ends, m_ends) = paper_run(
        &dir,
        "example-0-6",
        &[
            agent_arg(0, &example),
            agent_arg(6, &example),
            agent_arg(4, &built_in_binary),
        ],
    );
    let reference = comparable(&built_in);
    for (name, topics, m) in [("2", &ext, &m_ext), ("0 and 6", &ends, &m_ends)] {
        let diff = first_difference(&reference, &comparable(topics));
        assert!(
            diff.is_none(),
            "the example as vehicle {name} differs from the built-in run: {}",
            diff.unwrap()
        );
        assert_eq!(m["details"], m_built_in["details"], "vehicle {name}");
        assert_eq!(
            m["e_xy_mae_cm"], m_built_in["e_xy_mae_cm"],
            "vehicle {name}"
        );
    }
    // the recording names the example as vehicle 2's program
    let started = json_of(&ext, "/platoon/events")
        .into_iter()
        .find(|e| e["kind"] == "process_start" && e["vehicle"] == 2)
        .expect("vehicle 2's process_start");
    assert_eq!(
        started["detail"]["command"][0],
        example.display().to_string(),
        "{started}"
    );
}

#[test]
fn two_runs_with_the_example_agent_are_identical() {
    let example = example_agent();
    let dir = TempDir::new("rust-client-determinism");
    let (a, ma) = paper_run(&dir, "a", &[agent_arg(2, &example)]);
    let (b, mb) = paper_run(&dir, "b", &[agent_arg(2, &example)]);
    let diff = first_difference(&comparable(&a), &comparable(&b));
    assert!(diff.is_none(), "two runs differ: {}", diff.unwrap());
    assert_eq!(ma["details"], mb["details"]);
}
