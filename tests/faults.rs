//! Scheduled faults at process level: the real `platoon` binary, its plant and agent processes,
//! real SIGKILL, SIGSTOP/SIGCONT and restarts, on the fault studies of `scenarios/faults/`.
//! Each test checks where the fault was recorded, what the platoon did about it, that nothing
//! was lost or left behind, and (for every kind) that lockstep equals fused bit for bit.

mod common;

use common::*;
use std::collections::BTreeMap;
use std::path::Path;

/// A lockstep run of `args`, recorded to `name.mcap` in `dir` with its metrics JSON; expects
/// exit 0 and nothing left behind. Returns the topics and the metrics.
fn recorded_run(
    dir: &TempDir,
    name: &str,
    args: &[&str],
) -> (BTreeMap<String, Vec<Vec<u8>>>, serde_json::Value) {
    let mcap = dir.path(&format!("{name}.mcap"));
    let json = dir.path(&format!("{name}.json"));
    let mut all = vec![
        "run",
        "--out",
        mcap.to_str().unwrap(),
        "--metrics-json",
        json.to_str().unwrap(),
        "--quiet",
    ];
    all.extend(NO_STEP_TIMEOUT);
    all.extend_from_slice(args);
    let (o, pid) = run_with_pid(&all);
    assert_eq!(o.status.code(), Some(0), "{args:?}: {}", stderr(&o));
    assert!(leftovers_of(pid).is_empty(), "{:?}", leftovers_of(pid));
    let m = metrics(&json);
    for s in m["streams"].as_array().unwrap() {
        assert_eq!(s["published"], s["recorded"], "{args:?}: {s}");
    }
    (read_mcap(&mcap), m)
}

fn steps_of(topics: &BTreeMap<String, Vec<Vec<u8>>>, topic: &str) -> Vec<u64> {
    json_of(topics, topic)
        .iter()
        .map(|m| m["step"].as_u64().unwrap())
        .collect()
}

fn fault_event_step(events: &[serde_json::Value], kind: &str, vehicle: i64) -> u64 {
    let e = events_of(events, kind, Some(vehicle));
    assert!(!e.is_empty(), "no {kind} event of vehicle {vehicle}");
    e[0]["step"].as_u64().unwrap()
}

#[test]
fn a_middle_vehicle_killed_at_8_s_leaves_the_front_converged_and_the_rear_stopped_clear_of_it() {
    let dir = TempDir::new("kill-middle");
    let (topics, m) = recorded_run(&dir, "kill", &["--fault", "kill:3@8"]);
    let events = json_of(&topics, "/platoon/events");
    // the kill is recorded at step 8000, and vehicle-agent 3 really ended by SIGKILL
    let applied = events_of(&events, "fault_applied", Some(3));
    assert_eq!(applied[0]["step"], 8000);
    assert_eq!(applied[0]["detail"]["fault"], "kill");
    assert_eq!(applied[0]["detail"]["action"], "kill");
    let exit = events_of(&events, "process_exit", Some(3));
    assert_eq!(exit[0]["detail"]["scheduled"], true);
    assert_eq!(exit[0]["detail"]["cause"]["signal"], 9);
    // it published steps 0..7999 and nothing after
    assert_eq!(
        steps_of(&topics, "/vehicle/3/control"),
        (0..8000).collect::<Vec<_>>()
    );
    let truth = json_of(&topics, "/plant/truth");
    assert_eq!(truth.len(), 20_000);
    // measured (fused, which equals lockstep bit for bit), seeds 1-5: vehicle 1 3.55-3.64 mm,
    // vehicle 2 1.16-1.20 mm after 12 s (docs/faults.md: "within 0.4 cm"). The bound (was 5 cm) is
    // 8 mm, twice the largest rounded up.
    for v in [1, 2] {
        let worst = worst_error_after(&truth, v, 12.0);
        assert!(worst < 0.008, "vehicle {v}: {worst} m after 12 s");
    }
    // measured 0.410-0.413 m centre to centre, seeds 1-5 (docs/faults.md: 0.41 m). The bound
    // (was 0.1 m, which two 0.3 m vehicles only reach overlapping) is the vehicle length 0.3 m
    // plus 5 cm.
    let closest = closest_to_predecessor(&truth, 4);
    assert!(
        closest > 0.35,
        "vehicle 4 came within {closest} m of vehicle 3"
    );
    assert_eq!(m["collisions"], 0);
    assert!(m["min_gap_m"].as_f64().unwrap() > 0.0);
    // the degraded modes: vehicle 3 held, braked, stood; 2 decoupled; 4 from its sensor
    for (v, mode) in [
        (3, "hold"),
        (3, "brake"),
        (3, "standstill"),
        (2, "decoupled"),
        (4, "predecessor_from_sensor"),
        (4, "low_speed"),
    ] {
        let entered = events_of(&events, "mode_entered", Some(v));
        assert!(
            entered.iter().any(|e| e["detail"]["mode"] == mode),
            "vehicle {v} never entered {mode}"
        );
        let time = &m["details"]["modes"][v as usize]["time_s"][mode];
        assert!(time.as_f64().unwrap() > 0.0, "{v} {mode}: {time}");
    }
    assert_eq!(m["faults"][0]["kind"], "kill");
    assert_eq!(m["faults"][0]["step"], 8000);
    assert_eq!(m["faults"][0]["applied"], true);
}

#[test]
fn a_stall_is_recorded_alike_twice_equals_fused_and_the_platoon_closes_up_again() {
    let dir = TempDir::new("stall");
    let args = ["--fault", "stall:2@9+0.5"];
    let (a, _) = recorded_run(&dir, "a", &args);
    let (b, _) = recorded_run(&dir, "b", &args);
    let (f, _) = recorded_run(&dir, "f", &["--fault", "stall:2@9+0.5", "--mode", "fused"]);
    assert_same_data(&a, &b, "two lockstep runs differ");
    assert_same_data(&a, &f, "lockstep differs from fused");
    let events = json_of(&a, "/platoon/events");
    assert_eq!(fault_event_step(&events, "fault_applied", 2), 9000);
    assert_eq!(fault_event_step(&events, "fault_ended", 2), 9500);
    // the agent was really stopped: it skipped the 500 steps and re-initialised after them
    let reinit = events_of(&events, "reinitialised", Some(2));
    assert_eq!(reinit[0]["step"], 9500);
    assert_eq!(reinit[0]["detail"]["skipped_steps"], 500);
    let steps = steps_of(&a, "/vehicle/2/control");
    assert!(!steps.contains(&9000) && !steps.contains(&9499) && steps.contains(&9500));
    let truth = json_of(&a, "/plant/truth");
    // measured (fused), seeds 1-5: 0.55-1.23 mm after 15 s, every vehicle (the studies' table
    // in docs/faults.md: 0.07-0.09 cm). The bound (was 10 cm) is 3 mm, 2.4 times the largest.
    for v in 1..=6 {
        let worst = worst_error_after(&truth, v, 15.0);
        assert!(worst < 0.003, "vehicle {v}: {worst} m after 15 s");
    }
}

#[test]
fn a_20_ms_v2v_delay_switches_the_neighbours_to_latency_safe_modes_and_back() {
    let dir = TempDir::new("v2v-delay");
    let file = scenario_file("faults/v2v-delay-20ms.toml");
    let (topics, _) = recorded_run(&dir, "delay", &[&file]);
    let truth = json_of(&topics, "/plant/truth");
    // measured (fused), seeds 1-5: 0.62-3.54 mm after 12 s (vehicles 1 and 2 the largest, 2 s
    // after the delay ends). The bound (was 10 cm) is 8 mm, 2.3 times the largest.
    for v in 1..=6 {
        let worst = worst_error_after(&truth, v, 12.0);
        assert!(worst < 0.008, "vehicle {v}: {worst} m after 12 s");
    }
    let events = json_of(&topics, "/platoon/events");
    for (v, mode) in [(1, "decoupled"), (3, "predecessor_from_sensor")] {
        let entered: Vec<_> = events_of(&events, "mode_entered", Some(v))
            .into_iter()
            .filter(|e| e["detail"]["mode"] == mode)
            .collect();
        let left: Vec<_> = events_of(&events, "mode_left", Some(v))
            .into_iter()
            .filter(|e| e["detail"]["mode"] == mode)
            .collect();
        // the beacon of step 4999 is the last on time: stale after 5 periods
        assert_eq!(entered[0]["step"], 5005, "{v} {mode}");
        assert_eq!(left.last().unwrap()["step"], 10001, "{v} {mode}");
    }
    // vehicle 3 measured the age of its predecessor's beacons: 21 periods in the window
    let observer = json_of(&topics, "/vehicle/3/observer");
    let at = |k: usize| observer[k]["pred_beacon_age"].as_i64().unwrap();
    assert_eq!((at(4000), at(7000), at(11_000)), (1, 21, 1));
}

#[test]
fn a_killed_and_restarted_agent_rejoins_within_5_s_and_lockstep_equals_fused() {
    let dir = TempDir::new("restart");
    let file = scenario_file("faults/kill-and-restart.toml");
    let (topics, _) = recorded_run(&dir, "restart", &[&file]);
    let (fused, _) = recorded_run(&dir, "fused", &[&file, "--mode", "fused"]);
    assert_same_data(&topics, &fused, "lockstep differs from fused");
    let events = json_of(&topics, "/platoon/events");
    let starts = events_of(&events, "process_start", Some(4));
    assert_eq!(starts.len(), 2, "a new process for vehicle 4");
    assert_eq!(
        starts[1]["detail"]["process"],
        "vehicle-agent 4 (restart 1)"
    );
    let steps = steps_of(&topics, "/vehicle/4/control");
    let expected: Vec<u64> = (0..8000).chain(10_000..20_000).collect();
    assert_eq!(steps, expected);
    let truth = json_of(&topics, "/plant/truth");
    // measured (fused), seeds 1-5: 0.59-0.99 mm after 15 s, and 0.492-0.497 m centre to centre
    // at the closest. The error bound (was 10 cm) is 2 mm, twice the largest; the distance's is
    // the vehicle length 0.3 m plus 5 cm.
    let worst = worst_error_after(&truth, 4, 15.0);
    assert!(worst < 0.002, "vehicle 4: {worst} m after 15 s");
    assert!(closest_to_predecessor(&truth, 4) > 0.35);
}

#[test]
fn a_control_delay_applies_each_control_ms_late() {
    let dir = TempDir::new("delay");
    let (topics, _) = recorded_run(
        &dir,
        "delay",
        &["--duration", "4", "--fault", "delay:4@2+1,ms=20"],
    );
    let control = json_of(&topics, "/vehicle/4/control");
    let applied = json_of(&topics, "/vehicle/4/actuation");
    for k in [1999usize, 3000, 3500] {
        assert_eq!(applied[k]["u"], control[k]["u"], "step {k}: on time");
        assert_eq!(applied[k]["modes"], serde_json::json!([]));
    }
    // in the window every control takes effect 20 steps (20 ms) late
    for k in 2000usize..3000 {
        assert_eq!(applied[k]["u"], control[k - 20]["u"], "step {k}");
        assert_eq!(applied[k]["omega"], control[k - 20]["omega"], "step {k}");
        assert_eq!(applied[k]["modes"], serde_json::json!(["delayed"]));
    }
}

#[test]
fn a_sensor_dropout_is_dead_reckoned_and_a_noise_burst_is_seen_on_the_sensor_topic() {
    let dir = TempDir::new("sensor");
    let (topics, _) = recorded_run(
        &dir,
        "sensor",
        &[
            "--duration",
            "5",
            "--fault",
            "sensor:4@2+0.5,dropout=true",
            "--fault",
            "sensor:2@3+0.5,position_sigma=0.05",
        ],
    );
    let sensor4 = json_of(&topics, "/vehicle/4/sensor");
    let has = |k: usize| sensor4[k]["has_predecessor"].as_u64().unwrap();
    assert_eq!((has(1999), has(2000), has(2499), has(2500)), (1, 0, 0, 1));
    let observer = json_of(&topics, "/vehicle/4/observer");
    assert_eq!(
        observer[2200]["modes"],
        serde_json::json!(["dead_reckoning"])
    );
    // noise burst: the sensed position jumps by centimetres from step to step
    let sensor2 = json_of(&topics, "/vehicle/2/sensor");
    let jump = |k: usize| {
        (sensor2[k]["predecessor"]["x"].as_f64().unwrap()
            - sensor2[k - 1]["predecessor"]["x"].as_f64().unwrap())
        .abs()
    };
    // measured (fused), seeds 1-4: quiet 3.0e-5 to 4.2e-5 m (the relative motion in 1 ms),
    // noisy 0.211-0.250 m (the largest of 500 differences of two N(0, 0.05^2) draws). quiet's
    // bound (was 0.01) is 1 mm, 24 times the largest measured and 50 times below the burst's
    // sigma; noisy's is that sigma, 4 times below the smallest measured.
    let quiet = (2900..3000).map(jump).fold(0.0, f64::max);
    let noisy = (3001..3500).map(jump).fold(0.0, f64::max);
    assert!(
        quiet < 0.001 && noisy > 0.05,
        "quiet {quiet}, noisy {noisy}"
    );
    let truth = json_of(&topics, "/plant/truth");
    // measured (fused), seeds 1-5: 2.8-4.8 mm after 4.5 s; the bound (was 2 cm) is 1 cm, twice
    // the largest rounded up
    assert!(worst_error_after(&truth, 4, 4.5) < 0.01);
}

#[test]
fn every_fault_kind_twice_in_lockstep_and_once_fused_gives_the_same_data() {
    let dir = TempDir::new("every-fault");
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures/every-fault.toml");
    let fixture = fixture.to_str().unwrap();
    let (a, ma) = recorded_run(&dir, "a", &[fixture]);
    let (b, _) = recorded_run(&dir, "b", &[fixture]);
    let (f, mf) = recorded_run(&dir, "f", &[fixture, "--mode", "fused"]);
    assert_same_data(&a, &b, "two lockstep runs differ");
    assert_same_data(&a, &f, "lockstep differs from fused");
    assert_eq!(ma["details"], mf["details"]);
    // every fault of the fixture acted
    let kinds: Vec<&str> = ma["faults"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| {
            assert_eq!(f["applied"], true, "{f}");
            f["kind"].as_str().unwrap()
        })
        .collect();
    for k in ["kill", "restart", "stall", "delay", "v2v", "sensor"] {
        assert!(kinds.contains(&k), "{k} missing from {kinds:?}");
    }
}
