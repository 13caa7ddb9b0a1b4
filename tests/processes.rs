//! Process-level tests: the real `platoon` binary starts 1 plant + n+1 vehicle-agent processes
//! over iceoryx2 on short scenarios. Every run has its own iceoryx2 namespace, so these tests
//! run in parallel.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

fn platoon() -> Command {
    Command::new(env!("CARGO_BIN_EXE_platoon"))
}

struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> Self {
        let p = std::env::temp_dir().join(format!("platoon-proc-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        TempDir(p)
    }
    fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Runs `platoon ARGS` to completion, in a process group of its own that is killed if the run
/// hangs past two minutes.
fn run(args: &[&str]) -> Output {
    let mut child = Group::spawn(
        platoon()
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped()),
    );
    let status = wait_with_timeout(&mut child.0, Duration::from_secs(120));
    let mut out = Vec::new();
    let mut err = Vec::new();
    use std::io::Read;
    child
        .0
        .stdout
        .take()
        .unwrap()
        .read_to_end(&mut out)
        .unwrap();
    child
        .0
        .stderr
        .take()
        .unwrap()
        .read_to_end(&mut err)
        .unwrap();
    Output {
        status,
        stdout: out,
        stderr: err,
    }
}

/// A `platoon` process in a new process group; the whole group is killed when this drops, so
/// a failing test leaves no platoon behind.
struct Group(Child);

impl Group {
    fn spawn(cmd: &mut Command) -> Group {
        use std::os::unix::process::CommandExt;
        Group(cmd.process_group(0).spawn().expect("spawn platoon"))
    }
    fn pid(&self) -> u32 {
        self.0.id()
    }
}

impl Drop for Group {
    fn drop(&mut self) {
        // SAFETY: signalling the process group this test created.
        unsafe {
            libc::kill(-(self.0.id() as libc::pid_t), libc::SIGKILL);
        }
        let _ = self.0.wait();
    }
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Messages per topic, each a list of payloads in file order.
fn read_mcap(path: &Path) -> BTreeMap<String, Vec<Vec<u8>>> {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut topics: BTreeMap<String, Vec<Vec<u8>>> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).expect("an MCAP file") {
        let m = m.expect("a readable message");
        topics
            .entry(m.channel.topic.clone())
            .or_default()
            .push(m.data.into_owned());
    }
    topics
}

/// The data topics: everything but logs, events and the 3D scene (which carry process ids,
/// wall-clock text or decimated drawing state).
fn data_topics(t: &BTreeMap<String, Vec<Vec<u8>>>) -> BTreeMap<String, Vec<Vec<u8>>> {
    t.iter()
        .filter(|(k, _)| k.as_str() == "/plant/truth" || k.starts_with("/vehicle/"))
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect()
}

fn metrics(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Processes whose parent is `pid`.
fn children_of(pid: u32) -> Vec<u32> {
    let mut out = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(p) = e.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(stat) = std::fs::read_to_string(format!("/proc/{p}/stat")) else {
            continue;
        };
        // pid (comm) state ppid ...
        let Some(after) = stat.rfind(')') else {
            continue;
        };
        let fields: Vec<&str> = stat[after + 1..].split_whitespace().collect();
        if fields.get(1).and_then(|f| f.parse::<u32>().ok()) == Some(pid) {
            out.push(p);
        }
    }
    out
}

fn alive(pid: u32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Ok(stat) => {
            let after = stat.rfind(')').unwrap_or(0);
            // a zombie has exited; it only waits for its parent to reap it
            !stat[after + 1..].trim_start().starts_with('Z')
        }
        Err(_) => false,
    }
}

/// Files a run of supervisor `pid` left in shared memory or the iceoryx2 directories.
fn leftovers_of(pid: u32) -> Vec<PathBuf> {
    let prefix = format!("plt{pid}x");
    let mut out = Vec::new();
    let mut stack = vec![PathBuf::from("/dev/shm"), PathBuf::from("/tmp/iceoryx2")];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            if e.file_name().to_string_lossy().starts_with(&prefix) {
                out.push(p);
            } else if p.is_dir() {
                stack.push(p);
            }
        }
    }
    out
}

/// Starts a long lockstep run and waits until its 1 + n+1 children are up.
fn start_long_run(out: &Path, followers: usize) -> (Group, Vec<u32>) {
    let child = Group::spawn(
        platoon()
            .args([
                "run",
                "--duration",
                "3000",
                "--followers",
                &followers.to_string(),
                "--out",
                out.to_str().unwrap(),
                "--quiet",
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::piped()),
    );
    let pid = child.pid();
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        let kids = children_of(pid);
        if kids.len() == followers + 2 {
            // let it run a little: the recording has closed chunks
            std::thread::sleep(Duration::from_millis(1500));
            return (child, kids);
        }
        assert!(
            Instant::now() < deadline,
            "children did not start: {kids:?}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn wait_with_timeout(child: &mut Child, timeout: Duration) -> std::process::ExitStatus {
    let deadline = Instant::now() + timeout;
    loop {
        if let Some(s) = child.try_wait().unwrap() {
            return s;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("platoon did not exit within {timeout:?}");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// A Python that has the PyPI packages of `tests/validate_mcap.requirements.txt`: the system
/// `python3` if it imports them, else a virtual environment under the target directory with
/// exactly those versions, made once and reused (a `flock` keeps parallel test processes from
/// making it twice; a stamp holding the requirements tells a finished one).
fn python_with_reader() -> PathBuf {
    static PYTHON: OnceLock<PathBuf> = OnceLock::new();
    PYTHON
        .get_or_init(|| {
            let imports = |python: &Path| {
                Command::new(python)
                    .args(["-c", "import mcap, jsonschema"])
                    .stderr(Stdio::null())
                    .status()
                    .is_ok_and(|s| s.success())
            };
            if imports(Path::new("python3")) {
                return PathBuf::from("python3");
            }
            let requirements = concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../tests/validate_mcap.requirements.txt"
            );
            let pins = std::fs::read_to_string(requirements).unwrap();
            let tmp = Path::new(env!("CARGO_TARGET_TMPDIR"));
            std::fs::create_dir_all(tmp).unwrap();
            let venv = tmp.join("validate-mcap-venv");
            let python = venv.join("bin").join("python");
            let stamp = venv.join("platoon-requirements.txt");
            let lock = std::fs::File::create(tmp.join("validate-mcap-venv.lock")).unwrap();
            use std::os::fd::AsRawFd;
            // SAFETY: flock on a descriptor owned here; released when `lock` drops.
            assert_eq!(unsafe { libc::flock(lock.as_raw_fd(), libc::LOCK_EX) }, 0);
            let ready = std::fs::read_to_string(&stamp).is_ok_and(|s| s == pins);
            if ready && imports(&python) {
                return python;
            }
            let _ = std::fs::remove_dir_all(&venv);
            let run = |cmd: &mut Command| {
                let o = cmd
                    .output()
                    .unwrap_or_else(|e| panic!("{cmd:?}: {e} (python3 is needed)"));
                assert!(
                    o.status.success(),
                    "{cmd:?} failed:\n{}{}",
                    String::from_utf8_lossy(&o.stdout),
                    String::from_utf8_lossy(&o.stderr)
                );
            };
            run(Command::new("python3").args(["-m", "venv"]).arg(&venv));
            run(Command::new(&python)
                .args([
                    "-m",
                    "pip",
                    "install",
                    "--quiet",
                    "--disable-pip-version-check",
                ])
                .args(["--no-input", "-r", requirements]));
            std::fs::write(&stamp, &pins).unwrap();
            assert!(
                imports(&python),
                "{} lacks mcap or jsonschema",
                python.display()
            );
            python
        })
        .clone()
}

/// A finished recording holds whole steps only: every per-step topic has as many messages as
/// `/plant/truth` (a run stopped within a step drops that step).
fn assert_whole_steps(topics: &BTreeMap<String, Vec<Vec<u8>>>) {
    let steps = topics["/plant/truth"].len();
    assert!(steps > 0);
    for (topic, messages) in topics {
        let per_step = topic.starts_with("/vehicle/");
        if per_step {
            assert_eq!(messages.len(), steps, "{topic} against {steps} steps");
        }
    }
}

/// The `.partial` files a recording to `out` left.
fn partials_of(out: &Path) -> Vec<PathBuf> {
    let name = out.file_name().unwrap().to_string_lossy().into_owned();
    std::fs::read_dir(out.parent().unwrap())
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            let n = p.file_name().unwrap().to_string_lossy();
            n.starts_with(&format!("{name}.")) && n.ends_with(".partial")
        })
        .collect()
}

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
        all.extend(args);
        let o = run(&all);
        assert_eq!(o.status.code(), Some(0), "{mode}: {}", stderr(&o));
        recorded.push((read_mcap(&mcap), metrics(&json)));
    }
    let (a, ma) = &recorded[0];
    let (b, mb) = &recorded[1];
    let (f, mf) = &recorded[2];
    assert_eq!(data_topics(a), data_topics(b), "two lockstep runs differ");
    assert_eq!(
        data_topics(a),
        data_topics(f),
        "lockstep differs from fused"
    );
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
        for t in ["sensor", "control", "v2v"] {
            let topic = format!("/vehicle/{i}/{t}");
            assert_eq!(topics[&topic].len(), steps, "{topic}");
        }
        if i > 0 {
            assert_eq!(topics[&format!("/vehicle/{i}/observer")].len(), steps);
        }
    }
    // the truth contract of DESIGN.md, in step order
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
    assert!(topics.contains_key("/scene") && topics.contains_key("/tf"));
    assert!(topics.contains_key("/log") && topics.contains_key("/platoon/events"));
}

#[test]
fn an_independent_reader_validates_every_message_against_its_embedded_schema() {
    let dir = TempDir::new("python");
    let mcap = dir.path("run.mcap");
    let o = run(&[
        "run",
        "--duration",
        "0.3",
        "--followers",
        "2",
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
    assert!(
        v.status.success(),
        "validator failed:\n{}\n{}",
        String::from_utf8_lossy(&v.stdout),
        String::from_utf8_lossy(&v.stderr)
    );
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
    let status = wait_with_timeout(&mut child.0, Duration::from_secs(15));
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
    let status = wait_with_timeout(&mut child.0, Duration::from_secs(15));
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
        let deadline = Instant::now() + Duration::from_secs(20);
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
        let status = wait_with_timeout(&mut child.0, Duration::from_secs(15));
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
    let deadline = Instant::now() + Duration::from_millis(1500);
    while kids.iter().any(|k| alive(*k)) {
        assert!(
            Instant::now() < deadline,
            "children still alive 1.5 s after the supervisor died: {:?}",
            kids.iter().filter(|k| alive(**k)).collect::<Vec<_>>()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    // the recording keeps its closed chunks (readable up to the last flush)
    let partials = partials_of(&out);
    assert_eq!(partials.len(), 1, "{partials:?}");
    let bytes = std::fs::read(&partials[0]).expect("the partial recording");
    let mut n = 0;
    let stream =
        mcap::MessageStream::new_with_options(&bytes, mcap::read::Options::IgnoreEndMagic.into())
            .unwrap();
    for m in stream {
        if m.is_err() {
            break;
        }
        n += 1;
    }
    assert!(n > 100, "only {n} messages readable");
}

#[test]
fn a_killed_agent_fails_the_run_with_status_1_naming_it_and_leaves_nothing_behind() {
    let dir = TempDir::new("killed-agent");
    let out = dir.path("run.mcap");
    let (mut child, kids) = start_long_run(&out, 3);
    let pid = child.pid();
    // the first child started is vehicle-agent 0; kill the last agent started before the plant
    let victim = kids
        .iter()
        .copied()
        .find(|k| {
            std::fs::read_to_string(format!("/proc/{k}/cmdline"))
                .map(|c| c.contains("__vehicle-agent") && c.contains("\u{0}2"))
                .unwrap_or(false)
        })
        .expect("vehicle-agent 2");
    // SAFETY: signalling a process of this test.
    unsafe {
        libc::kill(victim as libc::pid_t, libc::SIGKILL);
    }
    let status = wait_with_timeout(&mut child.0, Duration::from_secs(15));
    let mut err = String::new();
    use std::io::Read;
    child
        .0
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    assert_eq!(status.code(), Some(1), "{err}");
    assert!(
        err.contains("vehicle-agent 2") && err.contains("signal 9"),
        "{err}"
    );
    for k in &kids {
        assert!(!alive(*k), "child {k} survived");
    }
    assert!(leftovers_of(pid).is_empty(), "{:?}", leftovers_of(pid));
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
fn realtime_mode_paces_on_the_wall_clock() {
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
    let status = wait_with_timeout(&mut child, Duration::from_secs(10));
    assert_eq!(status.code(), Some(2));
    assert!(children_of(pid).is_empty());
    assert!(leftovers_of(pid).is_empty());
    assert!(
        std::fs::read_dir(&dir.0).unwrap().next().is_none(),
        "a file was written"
    );
}

#[test]
fn the_default_run_is_the_paper_scenario_in_lockstep_and_equals_fused_exactly() {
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
    // paper-experiment with the paper's gains diverges (README, "Reproducing Table 4")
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
