//! A vehicle on another host over Zenoh (`run --remote`, `platoon agent --zenoh-connect`), on
//! loopback TCP: the agent is a separate `platoon agent` process that reaches the run only
//! through the bridge's Zenoh endpoint. Each run has its own iceoryx2 namespace and its own
//! TCP port.

mod common;

use common::*;
use std::io::Read;
use std::net::{Shutdown, TcpListener, TcpStream};
use std::path::Path;
use std::process::{Child, Stdio};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// The platoons of this file's tests run one at a time. A real-time platoon beside a lockstep
/// one (which takes every core it can) and two busy loops missed a fifth of its deadlines, and
/// then the paper's controller can diverge: the rejoin test's run ended "the platoon diverged at
/// step 6534" in a loaded round of `scripts/loaded-suite.sh`, and 1 of 14 rejoin runs beside six
/// busy loops diverged. That is the product being honest about an overloaded host, not a fault
/// of what these tests check, so they do not load the host with each other.
fn one_platoon_at_a_time() -> std::sync::MutexGuard<'static, ()> {
    static ONE_PLATOON: Mutex<()> = Mutex::new(());
    // a failed test poisons the lock; the next one still runs alone
    ONE_PLATOON
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// A TCP port nobody listens on now.
fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

fn endpoint(port: u16) -> String {
    format!("tcp/127.0.0.1:{port}")
}

/// `platoon run ARGS` in a process group of its own, its output piped.
fn start_run(args: &[&str]) -> Group {
    Group::spawn(
        platoon()
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped()),
    )
}

/// `platoon agent --vehicle V --zenoh-connect ENDPOINT`, its stderr piped.
fn start_agent(vehicle: usize, endpoint: &str) -> Group {
    Group::spawn(
        platoon()
            .args([
                "agent",
                "--vehicle",
                &vehicle.to_string(),
                "--zenoh-connect",
                endpoint,
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::piped()),
    )
}

/// Reads the agent's stderr from now on; returns once it says it joined the run (at most
/// `timeout`), with the reader of the rest.
fn await_join(agent: &mut Group, timeout: Duration) -> std::thread::JoinHandle<String> {
    use std::io::BufRead;
    let pipe = agent.0.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    let reader = std::thread::spawn(move || {
        let mut text = String::new();
        for line in std::io::BufReader::new(pipe).lines().map_while(Result::ok) {
            if line.contains("vehicle-agent: joined") {
                let _ = tx.send(());
            }
            text += &line;
            text.push('\n');
        }
        text
    });
    rx.recv_timeout(timeout)
        .expect("the remote agent joins the run");
    reader
}

/// Waits for `child` (at most `timeout`) and gives its status and stderr.
fn finish(child: &mut Child, timeout: Duration) -> (Option<i32>, String) {
    let reader = child.stderr.take().map(|mut err_pipe| {
        std::thread::spawn(move || {
            let mut s = String::new();
            let _ = err_pipe.read_to_string(&mut s);
            s
        })
    });
    if let Some(mut out) = child.stdout.take() {
        std::thread::spawn(move || {
            let mut b = Vec::new();
            let _ = out.read_to_end(&mut b);
        });
    }
    let status = wait_with_timeout(child, timeout);
    (
        status.code(),
        reader.map(|r| r.join().unwrap()).unwrap_or_default(),
    )
}

#[test]
fn vehicle_3_over_zenoh_in_lockstep_equals_the_all_local_run_bit_for_bit() {
    let _alone = one_platoon_at_a_time();
    let dir = TempDir::new("zenoh-equal");
    let local = dir.path("local.mcap");
    let o = run(&[
        "run",
        "--duration",
        "2",
        "--quiet",
        "--out",
        local.to_str().unwrap(),
        NO_STEP_TIMEOUT[0],
        NO_STEP_TIMEOUT[1],
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));

    let remote = dir.path("remote.mcap");
    let json = dir.path("remote.json");
    let ep = endpoint(free_port());
    let mut supervisor = start_run(&[
        "run",
        "--duration",
        "2",
        "--quiet",
        NO_STEP_TIMEOUT[0],
        NO_STEP_TIMEOUT[1],
        "--remote",
        "3",
        "--zenoh-listen",
        &ep,
        "--out",
        remote.to_str().unwrap(),
        "--metrics-json",
        json.to_str().unwrap(),
    ]);
    let mut agent = start_agent(3, &ep);
    let (code, err) = finish(&mut supervisor.0, HANG_GUARD);
    assert_eq!(code, Some(0), "{err}");
    let (agent_code, agent_err) = finish(&mut agent.0, HANG_GUARD);
    assert_eq!(agent_code, Some(0), "the remote agent: {agent_err}");
    validate_recording(&remote, Steps::OfTheScenario);

    let a = read_mcap(&local);
    let b = read_mcap(&remote);
    assert_eq!(a["/plant/truth"].len(), 2000);
    assert!(
        a["/plant/truth"] == b["/plant/truth"],
        "/plant/truth differs with vehicle 3 remote"
    );
    assert_same_data(&a, &b, "a data topic differs");
    for topic in [
        "/vehicle/3/control",
        "/vehicle/3/v2v",
        "/vehicle/3/observer",
    ] {
        assert_eq!(b[topic].len(), 2000, "{topic}");
    }
    // every stream recorded as published, the remote vehicle's records included
    let m = metrics(&json);
    for s in m["streams"].as_array().unwrap() {
        assert_eq!(s["published"], s["recorded"], "{s}");
    }
    let record3 = m["streams"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["stream"] == "platoon/record/3")
        .expect("vehicle 3's records");
    assert!(record3["recorded"].as_u64().unwrap() >= 2001, "{record3}");
    // the bridge is vehicle 3's process
    let events = json_of(&b, "/platoon/events");
    let start = events_of(&events, "process_start", Some(3));
    assert_eq!(start[0]["detail"]["process"], "zenoh-bridge 3");
    assert!(events_of(&events, "fault_detected", None).is_empty());
    // the link's round trip: every step's control came back over it and was timed
    let link = &m["link_round_trip"].as_array().unwrap()[..];
    assert_eq!(link.len(), 1, "{link:?}");
    assert_eq!(link[0]["vehicle"], 3);
    assert_eq!(link[0]["samples"], 2000, "{link:?}");
    let (p50, p99, max) = (
        link[0]["p50_us"].as_f64().unwrap(),
        link[0]["p99_us"].as_f64().unwrap(),
        link[0]["max_us"].as_f64().unwrap(),
    );
    assert!(p50 > 0.0 && p50 <= p99 && p99 <= max, "{link:?}");
    let recorded = events_of(&events, "link_latency", Some(3));
    assert_eq!(recorded.len(), 1);
    assert_eq!(recorded[0]["detail"]["p99_us"], link[0]["p99_us"]);
    assert_eq!(
        m["details"]["deadline_misses_by_vehicle"],
        serde_json::json!([0, 0, 0, 0, 0, 0, 0])
    );
}

/// A lockstep run of the paper scenario (`extra` added) with vehicle 3 remote behind `ep`;
/// the agent is killed by SIGKILL `after` it joined. The run's status and stderr, its
/// events and metrics, and the supervisor's pid.
/// Starts `platoon run` of the paper scenario with `head` (mode, duration), vehicle 3 remote
/// behind `ep`, the recording in `out`, the metrics in `json`, and `extra` last.
fn start_remote_run(head: &[&str], ep: &str, out: &Path, json: &Path, extra: &[&str]) -> Group {
    let mut args = vec!["run"];
    args.extend(head);
    args.extend(["--quiet", "--remote", "3", "--zenoh-listen", ep]);
    args.extend(["--out", out.to_str().unwrap()]);
    args.extend(["--metrics-json", json.to_str().unwrap()]);
    args.extend(extra);
    start_run(&args)
}

fn run_killing_the_agent(
    dir: &TempDir,
    name: &str,
    extra: &[&str],
    after: Duration,
) -> (
    Option<i32>,
    String,
    Vec<serde_json::Value>,
    serde_json::Value,
    u32,
) {
    let out = dir.path(&format!("{name}.mcap"));
    let json = dir.path(&format!("{name}.json"));
    let ep = endpoint(free_port());
    let mut supervisor = start_remote_run(&["--duration", "20"], &ep, &out, &json, extra);
    let pid = supervisor.pid();
    let mut agent = start_agent(3, &ep);
    let _rest = await_join(&mut agent, HANG_GUARD);
    std::thread::sleep(after);
    drop(agent); // SIGKILL of the agent's process group
    let (code, err) = finish(&mut supervisor.0, HANG_GUARD);
    validate_recording(&out, Steps::Whole);
    let topics = read_mcap(&out);
    (
        code,
        err,
        json_of(&topics, "/platoon/events"),
        metrics(&json),
        pid,
    )
}

#[test]
fn a_killed_remote_agent_is_detected_the_run_goes_on_degraded_and_strict_fails() {
    let _alone = one_platoon_at_a_time();
    let dir = TempDir::new("zenoh-kill");
    let (code, err, events, m, pid) =
        run_killing_the_agent(&dir, "kill", &[], Duration::from_millis(1000));
    assert_eq!(code, Some(3), "{err}");
    let detected = events_of(&events, "fault_detected", Some(3));
    assert_eq!(detected.len(), 1, "{detected:?}");
    let step = detected[0]["step"].as_u64().unwrap();
    assert!(step > 0 && step < 20_000, "detected at step {step}");
    for mode in ["hold", "brake"] {
        let entered = events_of(&events, "mode_entered", Some(3));
        assert!(
            entered.iter().any(|e| e["detail"]["mode"] == mode),
            "vehicle 3 never entered {mode}"
        );
    }
    assert_eq!(m["end"], "completed");
    assert_eq!(m["steps"], 20_000);
    assert!(
        m["unscheduled"]
            .as_array()
            .unwrap()
            .iter()
            .any(|u| u["vehicle"] == 3),
        "{}",
        m["unscheduled"]
    );
    // nothing left behind: no process of the run, no file of its namespace
    assert!(children_of(pid).is_empty(), "{:?}", children_of(pid));
    assert!(leftovers_of(pid).is_empty(), "{:?}", leftovers_of(pid));

    let (code, err, events, _, pid) =
        run_killing_the_agent(&dir, "strict", &["--strict"], Duration::from_millis(1000));
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("--strict"), "{err}");
    assert_eq!(events_of(&events, "fault_detected", Some(3)).len(), 1);
    assert!(leftovers_of(pid).is_empty(), "{:?}", leftovers_of(pid));
}

/// A TCP relay from `listen` to `to` whose connections the test can cut.
struct Relay {
    port: u16,
    cut: Arc<Mutex<Vec<TcpStream>>>,
}

impl Relay {
    fn start(to: u16) -> Relay {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let port = listener.local_addr().unwrap().port();
        let cut = Arc::new(Mutex::new(Vec::new()));
        let streams = Arc::clone(&cut);
        std::thread::spawn(move || {
            for inbound in listener.incoming().flatten() {
                let Ok(outbound) = TcpStream::connect(("127.0.0.1", to)) else {
                    continue;
                };
                inbound.set_nodelay(true).ok();
                outbound.set_nodelay(true).ok();
                let mut s = streams.lock().unwrap();
                s.push(inbound.try_clone().unwrap());
                s.push(outbound.try_clone().unwrap());
                for (mut r, mut w) in [
                    (inbound.try_clone().unwrap(), outbound.try_clone().unwrap()),
                    (outbound, inbound),
                ] {
                    std::thread::spawn(move || {
                        let _ = std::io::copy(&mut r, &mut w);
                        let _ = w.shutdown(Shutdown::Both);
                    });
                }
            }
        });
        Relay { port, cut }
    }

    /// Drops every connection, as a network that goes away would.
    fn cut(&self) {
        for s in self.cut.lock().unwrap().drain(..) {
            let _ = s.shutdown(Shutdown::Both);
        }
    }
}

#[test]
fn a_dropped_link_in_real_time_is_detected_like_a_killed_agent_and_deadline_misses_are_reported() {
    let _alone = one_platoon_at_a_time();
    let dir = TempDir::new("zenoh-drop");
    let out = dir.path("drop.mcap");
    let json = dir.path("drop.json");
    let port = free_port();
    let relay = Relay::start(port);
    let ep = endpoint(port);
    let head = ["--mode", "realtime", "--duration", "6"];
    let mut supervisor = start_remote_run(&head, &ep, &out, &json, &[]);
    let pid = supervisor.pid();
    let mut agent = start_agent(3, &endpoint(relay.port));
    let rest = await_join(&mut agent, HANG_GUARD);
    // the real-time run paces itself: cut the link in its middle
    std::thread::sleep(Duration::from_secs(2));
    relay.cut();
    let (code, err) = finish(&mut supervisor.0, HANG_GUARD);
    assert_eq!(code, Some(3), "{err}");
    // the remote agent notices the lost link too and exits with a failure
    let (agent_code, _) = finish(&mut agent.0, HANG_GUARD);
    let agent_err = rest.join().unwrap();
    assert_eq!(agent_code, Some(1), "{agent_err}");
    assert!(agent_err.contains("link"), "{agent_err}");
    let topics = read_mcap(&out);
    let events = json_of(&topics, "/platoon/events");
    let detected = events_of(&events, "fault_detected", Some(3));
    assert_eq!(detected.len(), 1, "{detected:?}");
    assert!(
        events_of(&events, "mode_entered", Some(3))
            .iter()
            .any(|e| e["detail"]["mode"] == "hold"),
        "vehicle 3 was never held"
    );
    let m = metrics(&json);
    assert_eq!(m["end"], "completed");
    // the silent link's steps are deadline misses of vehicle 3
    let misses = events_of(&events, "deadline_miss", Some(3));
    assert!(!misses.is_empty(), "no deadline miss of vehicle 3");
    assert!(m["deadline_misses"].as_u64().unwrap() >= misses.len() as u64);
    // per vehicle in the metrics, and the link's round trip until it was cut
    let by_vehicle = m["details"]["deadline_misses_by_vehicle"]
        .as_array()
        .unwrap();
    assert_eq!(by_vehicle.len(), 7);
    assert_eq!(by_vehicle[3], misses.len() as u64);
    let all: u64 = by_vehicle.iter().map(|n| n.as_u64().unwrap()).sum();
    assert_eq!(all, m["deadline_misses"].as_u64().unwrap());
    // measured until the cut: how many round trips fit in the 2 s before it is the host's
    // business (up to one per step; 420 beside the suite, two busy loops and a build)
    let link = m["link_round_trip"].as_array().unwrap();
    assert!(
        link.iter().any(|l| l["vehicle"] == 3
            && l["samples"].as_u64().unwrap() > 0
            && l["p50_us"].as_f64().unwrap() <= l["p99_us"].as_f64().unwrap()
            && l["p99_us"].as_f64().unwrap() <= l["max_us"].as_f64().unwrap()),
        "{link:?}"
    );
    assert!(children_of(pid).is_empty(), "{:?}", children_of(pid));
    assert!(leftovers_of(pid).is_empty(), "{:?}", leftovers_of(pid));
}

/// A run's status and stderr, its recorded topics, its metrics and the supervisor's pid.
type Rejoined = (
    Option<i32>,
    String,
    std::collections::BTreeMap<String, Vec<Vec<u8>>>,
    serde_json::Value,
    u32,
);

/// A real-time run of the paper scenario (`extra` added) with vehicle 3 remote; its agent
/// is killed 1.5 s after it joined and the same `platoon agent` command started again 0.5 s
/// later, which exits 0 at the run's end.
fn run_rejoining(dir: &TempDir, name: &str, extra: &[&str]) -> Rejoined {
    let out = dir.path(&format!("{name}.mcap"));
    let json = dir.path(&format!("{name}.json"));
    let ep = endpoint(free_port());
    let head = ["--mode", "realtime", "--duration", "8"];
    let mut supervisor = start_remote_run(&head, &ep, &out, &json, extra);
    let pid = supervisor.pid();
    let mut first = start_agent(3, &ep);
    let _rest = await_join(&mut first, HANG_GUARD);
    std::thread::sleep(Duration::from_millis(1500));
    drop(first); // SIGKILL of the agent's process group
    std::thread::sleep(Duration::from_millis(500));
    // the same command on the remote host again: it finds the run's new bridge
    let mut second = start_agent(3, &ep);
    let second_rest = await_join(&mut second, HANG_GUARD);
    let (code, err) = finish(&mut supervisor.0, HANG_GUARD);
    let (agent_code, _) = finish(&mut second.0, HANG_GUARD);
    assert_eq!(agent_code, Some(0), "{}", second_rest.join().unwrap());
    validate_recording(&out, Steps::Whole);
    (code, err, read_mcap(&out), metrics(&json), pid)
}

#[test]
fn a_remote_agent_killed_and_started_again_rejoins_as_a_restart_in_real_time() {
    let _alone = one_platoon_at_a_time();
    let dir = TempDir::new("zenoh-rejoin");
    let (code, err, topics, m, pid) = run_rejoining(&dir, "rejoin", &[]);
    assert_eq!(code, Some(3), "{err}");
    let events = json_of(&topics, "/platoon/events");
    let detected = events_of(&events, "fault_detected", Some(3));
    assert_eq!(detected.len(), 1, "{detected:?}");
    let lost_at = detected[0]["step"].as_u64().unwrap();
    // the restart: a new bridge in vehicle 3's place, then the new agent answers again
    let starts = events_of(&events, "process_start", Some(3));
    assert_eq!(starts.len(), 2, "{starts:?}");
    assert_eq!(starts[1]["detail"]["process"], "zenoh-bridge 3 (restart 1)");
    let back = events_of(&events, "recovered", Some(3));
    assert_eq!(back.len(), 1, "{back:?}");
    let back_at = back[0]["step"].as_u64().unwrap();
    assert!(
        back_at > lost_at,
        "recovered at {back_at}, lost at {lost_at}"
    );
    assert_eq!(
        back[0]["detail"]["silent_steps"].as_u64().unwrap(),
        back_at - lost_at
    );
    // degraded while the link was gone, and out of it once the new agent drives
    let entered = events_of(&events, "mode_entered", Some(3));
    assert!(entered.iter().any(|e| e["detail"]["mode"] == "hold"));
    let degraded = ["hold", "brake", "standstill"];
    let left = events_of(&events, "mode_left", Some(3));
    assert!(
        left.iter().any(|e| e["step"].as_u64().unwrap() >= back_at
            && degraded.iter().any(|m| e["detail"]["mode"] == *m)),
        "{left:?}"
    );
    let control: Vec<u64> = json_of(&topics, "/vehicle/3/control")
        .iter()
        .map(|c| c["step"].as_u64().unwrap())
        .collect();
    assert!(
        control.iter().any(|&k| k < lost_at),
        "the first agent drove"
    );
    let after = control.iter().filter(|&&k| k >= back_at).count();
    assert!(after > 1000, "the new agent drove {after} steps");
    assert_eq!(m["end"], "completed");
    assert!(m["unscheduled"]
        .as_array()
        .unwrap()
        .iter()
        .any(|u| u["vehicle"] == 3));
    // one link_latency per bridge: the lost link's and the one that came back
    let links: Vec<_> = m["link_round_trip"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|l| l["vehicle"] == 3)
        .collect();
    assert_eq!(links.len(), 2, "{links:?}");
    assert_eq!(
        m["details"]["deadline_misses_by_vehicle"][3]
            .as_u64()
            .unwrap(),
        events_of(&events, "deadline_miss", Some(3)).len() as u64
    );
    assert!(children_of(pid).is_empty(), "{:?}", children_of(pid));
    assert!(leftovers_of(pid).is_empty(), "{:?}", leftovers_of(pid));

    // the link came back, but it was lost: a fault nobody scheduled, as for a local agent
    let (code, err, topics, _, pid) = run_rejoining(&dir, "strict", &["--strict"]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("--strict"), "{err}");
    let events = json_of(&topics, "/platoon/events");
    assert_eq!(events_of(&events, "fault_detected", Some(3)).len(), 1);
    assert_eq!(events_of(&events, "recovered", Some(3)).len(), 1);
    assert!(leftovers_of(pid).is_empty(), "{:?}", leftovers_of(pid));
}

#[test]
fn bad_remote_flags_exit_2_naming_the_flag() {
    for (args, says) in [
        (vec!["--remote", "9"], "--remote"),
        (vec!["--remote", "3,3"], "once"),
        (
            vec!["--remote", "3", "--zenoh-listen", "udp/1.2.3.4:5"],
            "--zenoh-listen",
        ),
        (vec!["--remote", "3", "--mode", "fused"], "--remote"),
        (vec!["--remote", "3", "--agent", "3=sh"], "--remote"),
    ] {
        let mut a = vec!["run", "--no-record", "--duration", "0.01"];
        a.extend(&args);
        let o = run(&a);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{args:?}: {}", stderr(&o));
    }
    let o = run(&["agent", "--vehicle", "3", "--zenoh-connect", "3.4.5.6:7447"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--zenoh-connect"), "{}", stderr(&o));
}
