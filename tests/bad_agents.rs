//! Agents that break the protocol (docs/AGENT-PROTOCOL.md, section 10), at process level: a
//! program that cannot be started, one that never joins, exits at once or before the stop,
//! and controls with the wrong step or vehicle, non-finite or absurd values, or another
//! protocol version. Each is detected at the step it happens as a `fault_detected` event with
//! its cause, the vehicle goes to its degraded mode, the rest of the platoon goes on, `--strict`
//! fails the run, and nothing is left behind.

mod common;

use common::*;
use std::collections::BTreeMap;
use std::process::Command;

/// A lockstep run of 3 followers for 1 s with `args`, recorded in `dir`: the exit status, the
/// stderr and the recording's topics; nothing may be left behind.
fn short_run(
    dir: &TempDir,
    name: &str,
    args: &[&str],
    hook: Option<&str>,
) -> (Option<i32>, String, BTreeMap<String, Vec<Vec<u8>>>) {
    let mcap = dir.path(&format!("{name}.mcap"));
    let mut cmd = platoon();
    cmd.args(["run", "--followers", "3", "--duration", "1", "--quiet"])
        .args(["--out", mcap.to_str().unwrap()])
        .args(args);
    if let Some(h) = hook {
        cmd.env("PLATOON_TEST_HOOK", h);
    }
    let (o, pid) = output_with_pid(&mut cmd);
    assert!(leftovers_of(pid).is_empty(), "{:?}", leftovers_of(pid));
    let topics = if mcap.exists() {
        assert_valid_recording(&mcap);
        read_mcap(&mcap)
    } else {
        BTreeMap::new()
    };
    (o.status.code(), stderr(&o), topics)
}

/// `platoon run` of 3 followers for 1 s, unrecorded and quiet.
fn quiet_second_of_3_followers() -> Command {
    let mut cmd = platoon();
    cmd.args([
        "run",
        "--followers",
        "3",
        "--duration",
        "1",
        "--no-record",
        "--quiet",
    ]);
    cmd
}

/// Runs `cmd` to its end and returns its output and pid.
fn output_with_pid(cmd: &mut Command) -> (std::process::Output, u32) {
    let child = cmd
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id();
    (child.wait_with_output().unwrap(), pid)
}

/// Some process runs with a command line that contains `needle` (NUL-separated arguments).
fn running(needle: &str) -> bool {
    std::fs::read_dir("/proc").unwrap().flatten().any(|e| {
        std::fs::read(e.path().join("cmdline"))
            .is_ok_and(|c| String::from_utf8_lossy(&c).contains(needle))
    })
}

/// The one `fault_detected` event of `vehicle`, which must say `by`.
fn detection<'a>(events: &'a [serde_json::Value], vehicle: i64, by: &str) -> &'a serde_json::Value {
    let found = events_of(events, "fault_detected", Some(vehicle));
    assert_eq!(found.len(), 1, "{found:?}");
    assert_eq!(found[0]["detail"]["detection"]["by"], by, "{}", found[0]);
    found[0]
}

/// Vehicle `vehicle` entered `mode` at `step`.
fn entered_at(events: &[serde_json::Value], vehicle: i64, mode: &str) -> u64 {
    events_of(events, "mode_entered", Some(vehicle))
        .into_iter()
        .find(|e| e["detail"]["mode"] == mode)
        .unwrap_or_else(|| panic!("vehicle {vehicle} never entered {mode}"))["step"]
        .as_u64()
        .unwrap()
}

#[test]
fn an_agent_program_that_cannot_be_started_exits_2_before_anything_starts() {
    let dir = TempDir::new("bad-program");
    let plain = dir.path("not-executable.py");
    std::fs::write(&plain, "print('hi')\n").unwrap();
    for (agent, says) in [
        (
            "2=no-such-agent-program --x".to_string(),
            "the program `no-such-agent-program` is not found in PATH".to_string(),
        ),
        (
            format!("2={}", plain.display()),
            format!("the program `{}` is not executable", plain.display()),
        ),
        (
            "7=sh".to_string(),
            "key `agents[0].vehicle`: expected a vehicle, 0 (the leader) to 3".to_string(),
        ),
        (
            "2=python3 'unclosed".to_string(),
            "a single quote is not closed".to_string(),
        ),
    ] {
        let (code, err, topics) = short_run(&dir, "bad", &["--agent", &agent], None);
        assert_eq!(code, Some(2), "{agent}: {err}");
        assert!(
            err.contains(&says) && err.contains("--agent"),
            "{agent}: {err}"
        );
        assert!(topics.is_empty(), "{agent}: a recording was started");
    }
}

#[test]
fn an_agent_program_that_never_joins_fails_the_run_before_it_starts_and_accepted_starts_silent() {
    let dir = TempDir::new("never-joins");
    let args = [
        "--agent",
        "2=sleep 29.75",
        "--set",
        "degraded.restart_timeout=0.5",
    ];
    // a program of the user's own that does not join is a mistake to fix before a run: the
    // platoon does not start (exit 2), names the vehicle and the program, and keeps nothing
    let (code, err, topics) = short_run(&dir, "refused", &args, None);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("the platoon did not start: vehicle 2: its program `sleep 29.75` did not join the run within degraded.restart_timeout = 0.5 s"),
        "{err}"
    );
    assert!(
        topics.is_empty(),
        "the run that never started left a recording"
    );
    assert!(!dir.path("refused.mcap").exists());
    assert!(
        !running("sleep\u{0}29.75"),
        "the agent program outlived its run"
    );
    // accepted (a chaos study), its vehicle starts silent: held, then braked
    let accepted = [&args[..], &["--accept-unscheduled"]].concat();
    let (code, err, topics) = short_run(&dir, "never", &accepted, None);
    assert_eq!(code, Some(0), "{err}");
    let events = json_of(&topics, "/platoon/events");
    let d = detection(&events, 2, "never_joined");
    assert_eq!(d["step"], 0);
    assert_eq!(entered_at(&events, 2, "hold"), 0);
    assert_eq!(
        entered_at(&events, 2, "brake"),
        100,
        "degraded.hold is 0.1 s"
    );
    // the others go on: every step of the run is recorded, the others' records too
    let truth = json_of(&topics, "/plant/truth");
    assert_eq!(truth.len(), 1000);
    assert_eq!(topics["/vehicle/3/control"].len(), 1000);
    assert!(!topics.contains_key("/vehicle/2/control"));
    let start = events_of(&events, "process_start", Some(2));
    assert_eq!(
        start[0]["detail"]["command"],
        serde_json::json!(["sleep", "29.75"])
    );
    assert!(
        !running("sleep\u{0}29.75"),
        "the agent program outlived its run"
    );
    assert_eq!(start[0]["detail"]["process"], "external-agent 2");
    // --strict too: it does not start
    let (code, err, _) = short_run(&dir, "strict", &[&args[..], &["--strict"]].concat(), None);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("did not join the run"), "{err}");
    // the run's summary says which streams the recording lacks
    let mcap = dir.path("summary.mcap");
    let (o, _) = output_with_pid(
        platoon()
            .args(["run", "--followers", "3", "--duration", "0.2"])
            .args(["--out", mcap.to_str().unwrap()])
            .args(accepted),
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_valid_recording(&mcap);
    let summary = String::from_utf8_lossy(&o.stdout);
    assert!(
        summary.contains("vehicle 2 published no records: its /vehicle/2/control, /v2v and /observer streams are absent from the recording"),
        "{summary}"
    );
}

#[test]
fn agents_that_exit_at_once_or_before_the_stop_are_detected_where_they_exit() {
    let dir = TempDir::new("exits");
    let both = ["--agent", "2=true", "--agent", "3=false"];
    let (code, err, topics) = short_run(&dir, "not-started", &both, None);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("vehicle 2: its program `true` exited normally before it joined the run")
            && err.contains(
                "vehicle 3: its program `false` exited with status 1 before it joined the run"
            ),
        "{err}"
    );
    assert!(
        topics.is_empty(),
        "the run that never started left a recording"
    );
    let accepted = [&both[..], &["--accept-unscheduled"]].concat();
    let (code, err, topics) = short_run(&dir, "at-once", &accepted, None);
    assert_eq!(code, Some(0), "{err}");
    let events = json_of(&topics, "/platoon/events");
    let ok = detection(&events, 2, "exited");
    assert_eq!(ok["detail"]["detection"]["cause"]["how"], "success");
    let failed = detection(&events, 3, "exited");
    assert_eq!(failed["detail"]["detection"]["cause"]["status"], 1);
    assert_eq!(entered_at(&events, 3, "hold"), 0);
    // a built-in agent that exits with status 0 at step 300, before the plant's stop
    let (code, err, topics) = short_run(&dir, "exit0", &["--strict"], Some("exit:2:300"));
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("vehicle 2: fault nobody scheduled, detected: its process exited normally"),
        "{err}"
    );
    let events = json_of(&topics, "/platoon/events");
    let d = detection(&events, 2, "exited");
    let step = d["step"].as_u64().unwrap();
    assert!((300..310).contains(&step), "detected at {step}");
}

#[test]
fn controls_that_break_the_protocol_are_refused_at_their_step_and_the_vehicle_held_for_it() {
    let dir = TempDir::new("bad-controls");
    for (hook, by) in [
        ("wrong-step:2:300", "wrong_step"),
        ("wrong-vehicle:2:300", "wrong_vehicle"),
        ("nan:2:300", "invalid_control"),
        ("huge:2:300", "invalid_control"),
    ] {
        let (code, err, topics) = short_run(&dir, by, &[], Some(hook));
        // survived, degraded, but a fault nobody scheduled: exit 3, naming the vehicle
        assert_eq!(code, Some(3), "{hook}: {err}");
        assert!(
            err.contains("the run completed with faults nobody scheduled: vehicle 2 at step 300"),
            "{hook}: {err}"
        );
        let events = json_of(&topics, "/platoon/events");
        let d = detection(&events, 2, by);
        assert_eq!(d["step"], 300, "{hook}");
        match hook {
            "wrong-step:2:300" => assert_eq!(d["detail"]["detection"]["got"], 305),
            "wrong-vehicle:2:300" => assert_eq!(d["detail"]["detection"]["got"], 102),
            "huge:2:300" => {
                assert_eq!(d["detail"]["detection"]["input"], "omega");
                assert_eq!(d["detail"]["detection"]["value"], 1e9);
            }
            _ => assert_eq!(d["detail"]["detection"]["input"], "u"),
        }
        // held for that step, asked again at the next, which it answers
        assert_eq!(entered_at(&events, 2, "hold"), 300, "{hook}");
        let back = events_of(&events, "recovered", Some(2));
        assert_eq!(back.len(), 1, "{hook}: {back:?}");
        assert_eq!(back[0]["step"], 301);
        // the plant's row of step 300 says no control was received
        let truth = json_of(&topics, "/plant/truth");
        assert_eq!(truth.len(), 1000, "{hook}: the run went on");
        // the record was filed under the stream it came on, whatever it said
        assert_eq!(topics["/vehicle/2/control"].len(), 1000, "{hook}");
    }
    let (code, err, _) = short_run(&dir, "strict", &["--strict"], Some("nan:1:10"));
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("it sent u = NaN"), "{err}");
}

#[test]
fn regression_a_lockstep_run_with_a_refused_control_is_a_pure_function_of_its_inputs() {
    // a refused control holds the vehicle for its step only and the agent is asked again at
    // the next: the run does not depend on when the agent's next answer arrives
    let dir = TempDir::new("refused-determinism");
    let (_, _, a) = short_run(&dir, "a", &[], Some("huge:3:200"));
    let (_, _, b) = short_run(&dir, "b", &[], Some("huge:3:200"));
    assert_eq!(a["/plant/truth"], b["/plant/truth"]);
    assert_eq!(a["/vehicle/3/control"], b["/vehicle/3/control"]);
}

#[test]
fn an_agent_that_joins_with_another_protocol_version_is_refused_naming_both_versions() {
    // the join carries the agent's protocol version; the plant refuses another one: the
    // vehicle starts silent (held, then braked), the rest of the platoon runs, and the event
    // names both versions; `--strict` fails the run
    let dir = TempDir::new("protocol");
    let (code, err, topics) = short_run(&dir, "protocol", &[], Some("protocol:2:7"));
    assert_eq!(code, Some(3), "{err}");
    let events = json_of(&topics, "/platoon/events");
    let d = detection(&events, 2, "protocol_mismatch");
    assert_eq!(d["step"], 0);
    assert_eq!(d["detail"]["detection"]["agent"], 7);
    assert_eq!(d["detail"]["detection"]["plant"], 1);
    assert_eq!(entered_at(&events, 2, "hold"), 0);
    assert_eq!(json_of(&topics, "/plant/truth").len(), 1000);
    let (code, err, _) = short_run(&dir, "strict", &["--strict"], Some("protocol:2:7"));
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains(
            "its agent joined speaking agent protocol version 7, but this platoon speaks version 1"
        ),
        "{err}"
    );
}

#[test]
fn a_script_that_does_not_exist_fails_the_run_before_it_starts_naming_it_and_its_stderr() {
    // the program (python3) exists, so the check before the run passes; the script does not
    let dir = TempDir::new("nope");
    let (code, err, topics) = short_run(&dir, "nope", &["--agent", "3=python3 nope.py"], None);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("the platoon did not start: vehicle 3: its program `python3 nope.py` exited with status 2 before it joined the run; the last lines of its stderr:"),
        "{err}"
    );
    assert!(
        err.contains("nope.py': [Errno 2] No such file or directory"),
        "{err}"
    );
    assert!(
        topics.is_empty(),
        "the run that never started left a recording"
    );
}

#[test]
fn a_fault_nobody_scheduled_exits_3_with_a_block_per_failed_vehicle_and_the_flag_accepts_it() {
    let dir = TempDir::new("exit-3");
    let run = |extra: &[&str]| {
        let json = dir.path("m.json");
        let o = platoon()
            .args(["run", "--followers", "3", "--duration", "1", "--no-record"])
            .args(["--metrics-json", json.to_str().unwrap()])
            .args(extra)
            .env("PLATOON_TEST_HOOK", "nan:2:300")
            .output()
            .unwrap();
        (o, metrics(&json))
    };
    let (o, m) = run(&[]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let summary = String::from_utf8_lossy(&o.stdout);
    assert!(
        summary.contains("vehicle 2 FAILED (a fault nobody scheduled):")
            && summary.contains("  program: built-in (proposed)")
            && summary.contains("  at:      step 300 (t = 0.300 s)")
            && summary.contains("  cause:   it sent u = NaN"),
        "{summary}"
    );
    // the metrics list it, as the summary does
    assert_eq!(m["unscheduled"][0]["vehicle"], 2, "{m}");
    assert_eq!(m["failed_vehicles"][0]["vehicle"], 2, "{m}");
    assert_eq!(m["failed_vehicles"][0]["step"], 300, "{m}");
    let (o, _) = run(&["--accept-unscheduled"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let (o, _) = run(&["--strict"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    // a scheduled fault is no failure
    let o = quiet_second_of_3_followers()
        .args(["--fault", "kill:3@0.3"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

#[test]
fn regression_an_agent_that_sends_nan_at_every_step_makes_two_log_lines_not_one_per_step() {
    // a vehicle 3 sending omega_dot = NaN from step 5000 on gave 7,000 WARN lines, one a step
    let dir = TempDir::new("nan-flood");
    let o = quiet_second_of_3_followers()
        .args(["--accept-unscheduled"])
        .env("PLATOON_TEST_HOOK", "nan-from:2:300")
        .current_dir(&dir.0)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let err = stderr(&o);
    let refused: Vec<&str> = err
        .lines()
        .filter(|l| l.contains("plant: refused a control"))
        .collect();
    assert_eq!(refused.len(), 1, "{err}");
    assert!(refused[0].contains("it sent u = NaN"), "{err}");
    assert!(
        err.contains("plant: vehicle 2: 700 controls refused in all, the first at step 300; the worst: it sent u = NaN"),
        "{err}"
    );
}
