//! Process-level tests: the real `platoon` binary starts 1 plant + n+1 vehicle-agent processes
//! over iceoryx2 on short scenarios. Every run has its own iceoryx2 namespace, so these tests
//! run in parallel.

mod common;

use common::*;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[test]
fn lockstep_is_deterministic_and_equals_fused_bit_for_bit() {
    let dir = TempDir::new("determinism");
    let args = [
        "--duration",
        "1",
        "--followers",
        "3",
        "--seed",
        "11",
        "--quiet",
    ];
    let mut recorded = Vec::new();
    for (name, mode) in [("a", "lockstep"), ("b", "lockstep"), ("f", "fused")] {
        let mcap = dir.path(&format!("{name}.mcap"));
        let json = dir.path(&format!("{name}.json"));
        let mut all = vec!["run", "--mode", mode, "--out", mcap.to_str().unwrap()];
        all.extend(["--metrics-json", json.to_str().unwrap()]);
        all.extend(NO_STEP_TIMEOUT);
        all.extend(args);
        let o = run(&all);
        assert_eq!(o.status.code(), Some(0), "{mode}: {}", stderr(&o));
        recorded.push((read_mcap(&mcap), metrics(&json)));
    }
    let (a, ma) = &recorded[0];
    let (b, mb) = &recorded[1];
    let (f, mf) = &recorded[2];
    assert_same_data(a, b, "two lockstep runs differ");
    assert_same_data(a, f, "lockstep differs from fused");
    assert_eq!(ma["details"], mb["details"]);
    assert_eq!(ma["details"], mf["details"]);
    assert_eq!(ma["e_xy_mae_cm"], mf["e_xy_mae_cm"]);
    assert_eq!(ma["mode"], "lockstep");
    assert_eq!(mf["mode"], "fused");
}

#[test]
fn one_truth_per_step_and_one_message_per_vehicle_per_step_on_every_topic() {
    let dir = TempDir::new("counts");
    let mcap = dir.path("run.mcap");
    let o = run(&[
        "run",
        "--duration",
        "0.5",
        "--followers",
        "4",
        "--out",
        mcap.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let topics = read_mcap(&mcap);
    let steps = 500;
    assert_eq!(topics["/plant/truth"].len(), steps);
    for i in 0..=4 {
        for t in ["sensor", "actuation", "control", "v2v"] {
            let topic = format!("/vehicle/{i}/{t}");
            assert_eq!(topics[&topic].len(), steps, "{topic}");
        }
        if i > 0 {
            assert_eq!(topics[&format!("/vehicle/{i}/observer")].len(), steps);
        }
    }
    // the /plant/truth contract (docs/recording.md, "What is recorded"), in step order
    for (k, m) in topics["/plant/truth"].iter().enumerate() {
        let v: serde_json::Value = serde_json::from_slice(m).unwrap();
        assert_eq!(v["step"], k as u64);
        assert_eq!(v["vehicles"].as_array().unwrap().len(), 5);
        assert_eq!(v["errors"].as_array().unwrap().len(), 4);
        for key in ["id", "x", "y", "theta", "v", "omega"] {
            assert!(v["vehicles"][0].get(key).is_some(), "{key}");
        }
        for key in ["id", "e_x", "e_y", "e_theta"] {
            assert!(v["errors"][0].get(key).is_some(), "{key}");
        }
    }
    // the followers' true disturbances, one message per step
    assert_eq!(topics["/plant/disturbance"].len(), steps);
    for (k, m) in topics["/plant/disturbance"].iter().enumerate() {
        let v: serde_json::Value = serde_json::from_slice(m).unwrap();
        assert_eq!(v["step"], k as u64);
        let ids: Vec<u64> = v["followers"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| f["id"].as_u64().unwrap())
            .collect();
        assert_eq!(ids, [1, 2, 3, 4]);
    }
    assert!(topics.contains_key("/scene") && topics.contains_key("/tf"));
    assert!(topics.contains_key("/log") && topics.contains_key("/platoon/events"));
}

#[test]
fn an_independent_reader_validates_every_message_against_its_embedded_schema() {
    for profile in ["default", "ros2"] {
        independent_reader_validates_every_message_in(profile);
    }
}

/// [`an_independent_reader_validates_every_message_against_its_embedded_schema`] of a
/// recording in `profile`.
fn independent_reader_validates_every_message_in(profile: &str) {
    let dir = TempDir::new(&format!("python-{profile}"));
    let mcap = dir.path("run.mcap");
    let o = run(&[
        "run",
        "--duration",
        "0.3",
        "--followers",
        "2",
        "--profile",
        profile,
        "--out",
        mcap.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/validate_mcap.py");
    let v = Command::new(python_with_reader())
        .args([
            script,
            mcap.to_str().unwrap(),
            "--expect-steps",
            "300",
            "--expect-followers",
            "2",
        ])
        .output()
        .expect("the Python of python_with_reader()");
    let report = String::from_utf8_lossy(&v.stdout);
    assert!(
        v.status.success(),
        "validator failed:\n{report}\n{}",
        String::from_utf8_lossy(&v.stderr)
    );
    // every message of the file's statistics read and validated
    let bytes = std::fs::read(&mcap).unwrap();
    let n = mcap::Summary::read(&bytes)
        .unwrap()
        .unwrap()
        .stats
        .unwrap()
        .message_count;
    // 300 steps of truth and disturbances, 3 x (sensor, actuation, control, v2v), 2
    // observers, and the rest
    assert!(n > 300 * 16, "{n}");
    assert_eq!(
        report.lines().last().unwrap(),
        format!("{n} messages, 20 topics, all valid ({n} validated)"),
        "{report}"
    );
    // and it fails a count that is not the file's
    let v = Command::new(python_with_reader())
        .args([script, mcap.to_str().unwrap(), "--expect-steps", "301"])
        .output()
        .unwrap();
    let report = String::from_utf8_lossy(&v.stdout);
    assert_eq!(v.status.code(), Some(1), "{report}");
    assert!(
        report.contains("/plant/truth: 300 messages, expected 301"),
        "{report}"
    );
}

#[test]
fn the_live_view_serves_plant_truth_valid_against_its_schema_to_a_foxglove_websocket_client() {
    use std::io::BufRead;
    let python = python_with_reader();
    let mut child = Group::spawn(
        platoon()
            .args([
                "run",
                "--mode",
                "realtime",
                "--duration",
                "6",
                "--followers",
                "2",
            ])
            .args(["--no-record", "--live", "127.0.0.1:0"])
            .stdout(Stdio::null())
            .stderr(Stdio::piped()),
    );
    // the run says where it listens
    let mut lines = std::io::BufReader::new(child.0.stderr.take().unwrap()).lines();
    let addr = loop {
        let line = lines.next().expect("a line").unwrap();
        if let Some(a) = line.strip_prefix("platoon: live view on ") {
            break a.to_string();
        }
    };
    std::thread::spawn(move || lines.for_each(drop));
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/live_client.py");
    let client = Command::new(&python)
        .args([
            script,
            &addr,
            "--topic",
            "/plant/truth",
            "--messages",
            "200",
        ])
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&client.stdout);
    assert!(
        client.status.success(),
        "{said}{}",
        String::from_utf8_lossy(&client.stderr)
    );
    assert!(
        said.contains("200 messages on /plant/truth, all valid"),
        "{said}"
    );
    let status = wait_with_timeout(&mut child.0, HANG_GUARD);
    assert_eq!(status.code(), Some(0));
}

#[test]
fn a_live_address_in_use_or_malformed_is_bad_input_before_the_run() {
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = taken.local_addr().unwrap().to_string();
    for (bad, needle) in [(addr.as_str(), "cannot listen"), ("localhost", "HOST:PORT")] {
        let o = run(&["run", "--no-record", "--quiet", "--live", bad]);
        assert_eq!(o.status.code(), Some(2), "{bad}: {}", stderr(&o));
        assert!(
            stderr(&o).contains(&format!("--live `{bad}`")),
            "{}",
            stderr(&o)
        );
        assert!(stderr(&o).contains(needle), "{}", stderr(&o));
    }
}

#[test]
fn sigint_to_the_process_group_mid_run_finishes_a_readable_recording_and_leaves_nothing_behind() {
    let dir = TempDir::new("sigint");
    let out = dir.path("run.mcap");
    let (mut child, kids) = start_long_run(&out, 3);
    let pid = child.pid();
    // like Ctrl-C in a terminal: SIGINT to the whole process group, children included
    // SAFETY: signalling the process group of this test's run.
    unsafe {
        libc::kill(-(pid as libc::pid_t), libc::SIGINT);
    }
    let status = wait_with_timeout(&mut child.0, HANG_GUARD);
    assert_eq!(status.code(), Some(130), "exit status {status:?}");
    for k in &kids {
        assert!(!alive(*k), "child {k} survived");
    }
    // finished: the summary is there, and some steps were recorded
    let bytes = std::fs::read(&out).expect("the recording exists under its final name");
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("a summary section");
    assert!(summary.stats.map(|s| s.message_count).unwrap_or(0) > 100);
    let topics = read_mcap(&out);
    assert_whole_steps(&topics);
    assert!(leftovers_of(pid).is_empty(), "{:?}", leftovers_of(pid));
}

#[test]
fn regression_sighup_of_a_lockstep_run_finishes_the_recording_and_leaves_nothing_behind() {
    // closing the terminal: SIGHUP to the whole process group
    let dir = TempDir::new("sighup");
    let out = dir.path("run.mcap");
    let (mut child, kids) = start_long_run(&out, 3);
    let pid = child.pid();
    // SAFETY: signalling the process group of this test's run.
    unsafe {
        libc::kill(-(pid as libc::pid_t), libc::SIGHUP);
    }
    let status = wait_with_timeout(&mut child.0, HANG_GUARD);
    assert_eq!(
        status.code(),
        Some(128 + libc::SIGHUP),
        "exit status {status:?}"
    );
    for k in &kids {
        assert!(!alive(*k), "child {k} survived");
    }
    let bytes = std::fs::read(&out).expect("the recording exists under its final name");
    mcap::Summary::read(&bytes)
        .unwrap()
        .expect("a summary section");
    assert_whole_steps(&read_mcap(&out));
    assert!(partials_of(&out).is_empty() && !dir.path(".run.mcap.lock").exists());
    assert!(leftovers_of(pid).is_empty(), "{:?}", leftovers_of(pid));
}

#[test]
fn regression_fused_mode_finishes_its_recording_on_sigint_sigterm_and_sighup() {
    for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
        let dir = TempDir::new(&format!("fused-signal-{sig}"));
        let out = dir.path("run.mcap");
        let mut child = Group::spawn(
            platoon()
                .args(["run", "--mode", "fused", "--duration", "3000", "--quiet"])
                .args(["--followers", "3", "--out", out.to_str().unwrap()])
                .stdout(Stdio::null())
                .stderr(Stdio::piped()),
        );
        // the run is under way once its partial recording grew past its first chunk
        let deadline = Instant::now() + HANG_GUARD;
        loop {
            let size = partials_of(&out)
                .first()
                .and_then(|p| std::fs::metadata(p).ok())
                .map_or(0, |m| m.len());
            if size > 2 << 20 {
                break;
            }
            assert!(Instant::now() < deadline, "the fused run did not start");
            std::thread::sleep(Duration::from_millis(20));
        }
        // SAFETY: signalling the process this test started.
        unsafe {
            libc::kill(child.pid() as libc::pid_t, sig);
        }
        let status = wait_with_timeout(&mut child.0, HANG_GUARD);
        assert_eq!(status.code(), Some(128 + sig), "signal {sig}: {status:?}");
        let bytes = std::fs::read(&out).expect("the recording under its final name");
        let summary = mcap::Summary::read(&bytes)
            .unwrap()
            .expect("a summary section");
        let topics = read_mcap(&out);
        assert_whole_steps(&topics);
        let messages: usize = topics.values().map(Vec::len).sum();
        assert_eq!(summary.stats.unwrap().message_count as usize, messages);
        assert!(partials_of(&out).is_empty() && !dir.path(".run.mcap.lock").exists());
    }
}

#[test]
fn sigkill_of_the_supervisor_leaves_no_orphans() {
    let dir = TempDir::new("sigkill");
    let out = dir.path("run.mcap");
    let (mut child, kids) = start_long_run(&out, 3);
    child.0.kill().unwrap();
    child.0.wait().unwrap();
    // The children learn of the death from the kernel (the parent-death signal) and exit within
    // milliseconds on an idle host; the bound is a hang guard that a loaded host cannot break,
    // not a claim about how fast (an orphan would live on forever).
    let deadline = Instant::now() + Duration::from_secs(60);
    while kids.iter().any(|k| alive(*k)) {
        assert!(
            Instant::now() < deadline,
            "children still alive 60 s after the supervisor died: {:?}",
            kids.iter().filter(|k| alive(**k)).collect::<Vec<_>>()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    // the recording keeps its closed chunks (readable up to the last flush)
    let partials = partials_of(&out);
    assert_eq!(partials.len(), 1, "{partials:?}");
    let n = readable_messages(&partials[0]);
    assert!(n > 100, "only {n} messages readable");
    validate_recording(&partials[0], Steps::Partial);
}

/// The pid of `vehicle-agent <v>` among `kids`.
fn agent_pid(kids: &[u32], v: usize) -> u32 {
    kids.iter()
        .copied()
        .find(|k| {
            std::fs::read_to_string(format!("/proc/{k}/cmdline")).is_ok_and(|c| {
                c.contains("__vehicle-agent") && c.contains(&format!("--vehicle\u{0}{v}\u{0}"))
            })
        })
        .unwrap_or_else(|| panic!("vehicle-agent {v} among {kids:?}"))
}

/// Starts `platoon ARGS` (with its stdout and stderr captured), waits until its 1 + n+1
/// children are up, does `act` to them, and waits for the end.
fn run_and_act(
    args: &[&str],
    followers: usize,
    act: impl FnOnce(&[u32]),
) -> (std::process::Output, u32, Vec<u32>) {
    let mut child = Group::spawn(
        platoon()
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped()),
    );
    let pid = child.pid();
    let deadline = Instant::now() + HANG_GUARD;
    let kids = loop {
        let kids = children_of(pid);
        if kids.len() == followers + 2 {
            break kids;
        }
        assert!(
            Instant::now() < deadline,
            "children did not start: {kids:?}"
        );
        std::thread::sleep(Duration::from_millis(10));
    };
    act(&kids);
    use std::io::Read;
    let mut out = Vec::new();
    let mut err = Vec::new();
    let mut so = child.0.stdout.take().unwrap();
    let mut se = child.0.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let _ = so.read_to_end(&mut out);
        out
    });
    let _ = se.read_to_end(&mut err);
    let status = wait_with_timeout(&mut child.0, HANG_GUARD);
    let output = std::process::Output {
        status,
        stdout: reader.join().unwrap(),
        stderr: err,
    };
    (output, pid, kids)
}

fn signal(pid: u32, sig: i32) {
    // SAFETY: signalling a process of this test.
    unsafe {
        libc::kill(pid as libc::pid_t, sig);
    }
}

/// Runs with an agent faulted by `act` (given the children and the recording's path) and checks
/// the common outcome: exit 0 (or the strict
/// failure), no child survives, nothing left in shared memory; returns the recording's events
/// and the metrics.
fn unscheduled(
    tag: &str,
    extra: &[&str],
    act: impl FnOnce(&[u32], &Path),
) -> (
    std::process::Output,
    Vec<serde_json::Value>,
    serde_json::Value,
) {
    let dir = TempDir::new(tag);
    let mcap = dir.path("run.mcap");
    let json = dir.path("m.json");
    let mut args = vec![
        "run",
        "--followers",
        "3",
        "--out",
        mcap.to_str().unwrap(),
        "--metrics-json",
        json.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let (o, pid, kids) = run_and_act(&args, 3, |kids| act(kids, &mcap));
    for k in &kids {
        assert!(!alive(*k), "child {k} survived");
    }
    assert!(leftovers_of(pid).is_empty(), "{:?}", leftovers_of(pid));
    let topics = read_mcap(&mcap);
    (o, json_of(&topics, "/platoon/events"), metrics(&json))
}

#[test]
fn an_unscheduled_sigkill_of_an_agent_is_detected_named_and_survived() {
    let (o, events, m) = unscheduled("sigkill-agent", &["--duration", "60"], |kids, out| {
        // once the run is stepping (its recording has closed chunks), not a guess of when
        wait_until_recorded(out, 100);
        signal(agent_pid(kids, 2), libc::SIGKILL);
    });
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let detected = events_of(&events, "fault_detected", Some(2));
    assert_eq!(detected.len(), 1, "{events:?}");
    let d = &detected[0]["detail"]["detection"];
    assert_eq!(d["by"], "exited");
    assert_eq!(d["cause"]["how"], "killed_from_outside");
    assert_eq!(d["cause"]["signal"], 9);
    // the platoon went on: vehicle 2 held and braked, the others in their degraded modes
    let step = detected[0]["step"].as_u64().unwrap();
    assert!(step > 0 && step < 60_000);
    assert_eq!(m["steps"], 60_000);
    assert_eq!(m["unscheduled"][0]["process"], "vehicle-agent 2");
    let summary = String::from_utf8_lossy(&o.stdout);
    assert!(
        summary.contains("vehicle-agent 2 was killed from outside by SIGKILL (9)"),
        "{summary}"
    );
    assert!(events_of(&events, "mode_entered", Some(2))
        .iter()
        .any(|e| e["detail"]["mode"] == "brake"));
}

#[test]
fn with_strict_an_unscheduled_fault_fails_the_run_after_finishing_the_recording() {
    let (o, events, _) = unscheduled(
        "strict",
        &["--duration", "60", "--strict", "--quiet"],
        |kids, out| {
            wait_until_recorded(out, 100);
            signal(agent_pid(kids, 1), libc::SIGKILL);
        },
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("--strict"), "{}", stderr(&o));
    assert_eq!(events_of(&events, "fault_detected", Some(1)).len(), 1);
}

#[test]
fn an_unscheduled_sigstop_of_an_agent_in_lockstep_is_detected_and_the_run_finishes() {
    let (o, events, m) = unscheduled(
        "sigstop-agent",
        &["--duration", "40", "--quiet"],
        |kids, out| {
            wait_until_recorded(out, 100);
            signal(agent_pid(kids, 3), libc::SIGSTOP);
        },
    );
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let detected = events_of(&events, "fault_detected", Some(3));
    assert_eq!(detected.len(), 1, "{events:?}");
    assert_eq!(detected[0]["detail"]["detection"]["by"], "stopped");
    assert_eq!(detected[0]["detail"]["detection"]["signal"], libc::SIGSTOP);
    assert_eq!(m["steps"], 40_000);
    assert!(m["unscheduled"][0]["what"]
        .as_str()
        .unwrap()
        .contains("stopped by SIGSTOP"));
}

#[test]
fn a_panic_of_an_agent_is_named_as_its_own_crash_and_its_message_is_an_error_log() {
    let dir = TempDir::new("panic");
    let mcap = dir.path("run.mcap");
    let o = platoon()
        .args(["run", "--followers", "3", "--duration", "5", "--quiet"])
        .args(["--out", mcap.to_str().unwrap()])
        .env("PLATOON_TEST_HOOK", "panic:2:3000")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let topics = read_mcap(&mcap);
    let events = json_of(&topics, "/platoon/events");
    let detected = events_of(&events, "fault_detected", Some(2));
    assert_eq!(
        detected[0]["detail"]["detection"]["cause"]["how"],
        "panicked"
    );
    assert!(detected[0]["step"].as_u64().unwrap() >= 3000);
    let logs = json_of(&topics, "/log");
    let panic_line = logs
        .iter()
        .find(|l| l["message"].as_str().unwrap().contains("panicked at"))
        .expect("the panic message is in /log");
    assert_eq!(panic_line["level"], 4, "ERROR");
    assert_eq!(panic_line["name"], "vehicle-agent 2");
}

#[test]
fn an_agent_that_stops_answering_is_declared_silent_after_the_step_timeout() {
    let dir = TempDir::new("hang");
    let json = dir.path("m.json");
    let o = platoon()
        .args([
            "run",
            "--followers",
            "3",
            "--duration",
            "5",
            "--quiet",
            "--no-record",
        ])
        .args(["--set", "degraded.step_timeout=0.3"])
        .args(["--metrics-json", json.to_str().unwrap()])
        .env("PLATOON_TEST_HOOK", "hang:1:2000")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let m = metrics(&json);
    let d = &m["details"]["detections"][0];
    assert_eq!(d["vehicle"], 1);
    assert_eq!(d["step"], 2000);
    assert_eq!(d["detection"]["by"], "timeout");
    assert!(d["detection"]["waited_ms"].as_u64().unwrap() >= 300);
}

#[test]
fn in_real_time_a_stopped_agent_misses_alone_while_the_others_keep_their_pace() {
    let (o, events, m) = unscheduled(
        "realtime-stop",
        &["--mode", "realtime", "--duration", "3", "--quiet"],
        |kids, _| {
            std::thread::sleep(Duration::from_millis(1000));
            signal(agent_pid(kids, 2), libc::SIGSTOP);
        },
    );
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert_eq!(m["steps"], 3000);
    assert_eq!(events_of(&events, "fault_detected", Some(2)).len(), 1);
    let misses = |v: i64| events_of(&events, "deadline_miss", Some(v)).len();
    // the others keep their deadlines: a stopped agent blocks nobody. Alone on this machine they
    // miss a handful; a loaded machine (the other tests, a build) makes everyone miss some, so the
    // bound is what blocking would cost: a vehicle held up by the stopped agent would miss every
    // step after the stop.
    let detected = events_of(&events, "fault_detected", Some(2))[0]["step"]
        .as_u64()
        .unwrap() as usize;
    let stopped_steps = 3000 - detected;
    assert!(stopped_steps > 1000, "stopped at step {detected}");
    for v in [0, 1, 3] {
        assert!(
            misses(v) < stopped_steps / 2,
            "vehicle {v}: {} misses in the {stopped_steps} steps after the stop",
            misses(v)
        );
    }
    // and the clock did not stop with it: a real-time run is never faster than its steps (3 s);
    // a clock held by the stopped agent would never reach step 3000 (checked above). No upper
    // bound on the wall time: a loaded host stretches the start and the end.
    let wall = m["wall_s"].as_f64().unwrap();
    assert!(wall >= 3.0, "{wall} s");
}

#[test]
fn a_recorded_paper_run_ends_with_every_process_exit_event_and_the_last_log_lines() {
    let dir = TempDir::new("exits");
    let mcap = dir.path("run.mcap");
    let o = run(&[
        "run",
        "--out",
        mcap.to_str().unwrap(),
        "--quiet",
        "--duration",
        "2",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let topics = read_mcap(&mcap);
    let events = json_of(&topics, "/platoon/events");
    let exits = events_of(&events, "process_exit", None);
    assert_eq!(exits.len(), 8, "plant + 7 agents: {exits:?}");
    for e in &exits {
        assert_eq!(e["detail"]["cause"]["how"], "success", "{e}");
    }
    let logs = json_of(&topics, "/log");
    for v in 0..=6 {
        let name = format!("vehicle-agent {v}/vehicle_agent::process");
        assert!(
            logs.iter()
                .any(|l| l["name"] == name.as_str()
                    && l["message"].as_str().unwrap().contains("done")),
            "no last log line of vehicle-agent {v}"
        );
    }
}

#[test]
fn sixty_four_followers_run_and_are_recorded_completely() {
    let dir = TempDir::new("sixty-four");
    let mcap = dir.path("run.mcap");
    let o = run(&[
        "run",
        "--followers",
        "64",
        "--duration",
        "2",
        "--out",
        mcap.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let topics = read_mcap(&mcap);
    assert_eq!(topics["/plant/truth"].len(), 2000);
    // every process's exit reached the recording: the plant and 65 agents
    let events = json_of(&topics, "/platoon/events");
    assert_eq!(events_of(&events, "process_exit", None).len(), 66);
    for i in 0..=64 {
        assert_eq!(
            topics[&format!("/vehicle/{i}/control")].len(),
            2000,
            "vehicle {i}"
        );
        assert_eq!(
            topics[&format!("/vehicle/{i}/v2v")].len(),
            2000,
            "vehicle {i}"
        );
    }
}

#[test]
fn realtime_mode_is_not_faster_than_the_wall_clock() {
    let dir = TempDir::new("realtime");
    let json = dir.path("m.json");
    let started = Instant::now();
    let o = run(&[
        "run",
        "--mode",
        "realtime",
        "--duration",
        "0.5",
        "--followers",
        "2",
        "--no-record",
        "--metrics-json",
        json.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    // 500 steps of 1 ms on the wall clock: not faster than real time
    assert!(started.elapsed() >= Duration::from_millis(500));
    let m = metrics(&json);
    assert_eq!(m["mode"], "realtime");
    assert_eq!(m["steps"], 500);
    assert!(m["wall_s"].as_f64().unwrap() >= 0.5);
    // a miss is counted per vehicle and step at most
    assert!(m["deadline_misses"].as_u64().unwrap() <= 500 * 3);
}

#[test]
fn bad_input_starts_no_process_and_leaves_nothing_behind() {
    let dir = TempDir::new("bad-input");
    let out = dir.path("never.mcap");
    let mut child = platoon()
        .args([
            "run",
            "--set",
            "time.dt=-1",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id();
    let status = wait_with_timeout(&mut child, HANG_GUARD);
    assert_eq!(status.code(), Some(2));
    assert!(children_of(pid).is_empty());
    assert!(leftovers_of(pid).is_empty());
    assert!(
        std::fs::read_dir(&dir.0).unwrap().next().is_none(),
        "a file was written"
    );
}

#[test]
fn the_default_run_is_the_paper_scenario_in_lockstep_and_its_metrics_equal_fused() {
    let dir = TempDir::new("default");
    let lockstep = dir.path("lockstep.json");
    let fused = dir.path("fused.json");
    let o = run(&[
        "run",
        "--no-record",
        "--quiet",
        "--metrics-json",
        lockstep.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let o = run(&[
        "run",
        "--mode",
        "fused",
        "--no-record",
        "--quiet",
        "--metrics-json",
        fused.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let (l, f) = (metrics(&lockstep), metrics(&fused));
    assert_eq!(l["mode"], "lockstep");
    assert_eq!(l["scenario"], "paper-sim");
    assert_eq!(l["followers"], 6);
    assert_eq!(l["steps"], 20_000);
    for key in [
        "e_xy_mae_cm",
        "e_theta_mae_deg",
        "e_xy_rmse_cm",
        "e_theta_rmse_deg",
        "details",
    ] {
        assert_eq!(l[key], f[key], "{key}");
    }
}

#[test]
fn a_diverging_platoon_stops_at_the_same_step_as_fused_and_exits_1() {
    // paper-experiment with the paper's gains diverges (docs/paper.md, "Reproducing Table 4")
    let dir = TempDir::new("diverged");
    let scenario = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenarios/paper-experiment.toml"
    );
    let mut reports = Vec::new();
    for mode in ["lockstep", "fused"] {
        let json = dir.path(&format!("{mode}.json"));
        let o = run(&[
            "run",
            scenario,
            "--mode",
            mode,
            "--no-record",
            "--quiet",
            "--metrics-json",
            json.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(1), "{mode}: {}", stderr(&o));
        assert!(stderr(&o).contains("diverged at step"), "{}", stderr(&o));
        reports.push(metrics(&json));
    }
    assert_eq!(reports[0]["events"], reports[1]["events"]);
    assert_eq!(reports[0]["steps"], reports[1]["steps"]);
    assert_eq!(reports[0]["details"], reports[1]["details"]);
}

/// The recorder used to connect to the plant's and the agents' publishers only when it first
/// looked at them, after the first rows came. On a busy host it looked after a short run had
/// ended and its processes had exited: what they sent was never seen ("the record of vehicle 2
/// for step 0 did not arrive", once in CI), or the run waited for rows forever. Now the plant
/// sends nothing before the recorder says it is connected, so a recorder that starts late only
/// delays the start.
#[test]
fn regression_a_recorder_behind_the_plant_still_gets_every_record_of_a_short_run() {
    let dir = TempDir::new("late-recorder");
    let mcap = dir.path("run.mcap");
    let late = Duration::from_millis(400);
    let started = Instant::now();
    let o = platoon()
        .args(["run", "--followers", "2", "--duration", "0.05", "--strict"])
        .args(["--quiet", "--out", mcap.to_str().unwrap()])
        .env(
            "PLATOON_TEST_HOOK",
            format!("late-recorder:{}", late.as_millis()),
        )
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        started.elapsed() >= late,
        "the hook did not delay the recorder"
    );
    assert_valid_recording(&mcap);
    let topics = read_mcap(&mcap);
    assert_eq!(topics["/plant/truth"].len(), 50);
    for i in 0..=2 {
        for t in ["sensor", "actuation", "control", "v2v"] {
            let topic = format!("/vehicle/{i}/{t}");
            assert_eq!(topics[&topic].len(), 50, "{topic}");
        }
    }
}

#[test]
fn a_heterogeneous_platoon_in_lockstep_equals_fused_bit_for_bit_and_differs_from_the_uniform_one() {
    // tests/fixtures/heterogeneous.toml: vehicle 3 on C3, vehicle 5 on C2, the rest proposed;
    // heterogeneous-gains.toml: vehicle 2 with its own gains, look-ahead and length, vehicle 4
    // on C3 with its own gains.
    let dir = TempDir::new("heterogeneous");
    let uniform = dir.path("uniform.mcap");
    let o = run(&[
        "run",
        "--mode",
        "fused",
        "--quiet",
        "--duration",
        "2",
        "--out",
        uniform.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "uniform: {}", stderr(&o));
    let uniform = data_topics(&read_mcap(&uniform));
    for fixture in ["heterogeneous", "heterogeneous-gains"] {
        let file = format!(
            "{}/../tests/fixtures/{fixture}.toml",
            env!("CARGO_MANIFEST_DIR")
        );
        let mut recorded = Vec::new();
        for mode in ["lockstep", "fused"] {
            let mcap = dir.path(&format!("{fixture}-{mode}.mcap"));
            let o = run(&[
                "run",
                &file,
                "--mode",
                mode,
                "--quiet",
                "--duration",
                "2",
                "--out",
                mcap.to_str().unwrap(),
            ]);
            assert_eq!(o.status.code(), Some(0), "{fixture} {mode}: {}", stderr(&o));
            recorded.push(data_topics(&read_mcap(&mcap)));
        }
        assert_eq!(
            recorded[0], recorded[1],
            "{fixture}: lockstep differs from fused"
        );
        assert_eq!(recorded[0]["/plant/truth"].len(), 2000);
        // the vehicles' own settings change the run
        assert_ne!(
            recorded[0]["/plant/truth"], uniform["/plant/truth"],
            "{fixture}"
        );
        // every follower's streams are whole, whatever its method
        for i in 1..=6 {
            assert_eq!(
                recorded[0][&format!("/vehicle/{i}/control")].len(),
                2000,
                "{fixture}: {i}"
            );
        }
    }
}
