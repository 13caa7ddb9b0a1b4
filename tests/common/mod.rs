//! Helpers of the process-level tests: temporary directories, running the real binary in a
//! process group of its own, reading recordings, and looking for processes and shared-memory
//! files a run left behind.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

pub fn platoon() -> Command {
    Command::new(env!("CARGO_BIN_EXE_platoon"))
}

pub struct TempDir(pub PathBuf);

impl TempDir {
    pub fn new(tag: &str) -> Self {
        let p = std::env::temp_dir().join(format!("platoon-proc-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        TempDir(p)
    }
    pub fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Runs `platoon ARGS` to completion, in a process group of its own that is killed if the run
/// hangs past two minutes. The recording it wrote (`--out`), if any, must pass the independent
/// reader ([`assert_valid_recording`]): that of every `run` (a failed one too: it keeps what it
/// recorded) and of any other command that succeeded (a refused `recover` wrote nothing there).
/// A `run` that succeeded must hold every step of its scenario ([`Steps::OfTheScenario`]).
pub fn run(args: &[&str]) -> Output {
    let output = run_unchecked(args);
    check_recording_of(args, &output.status);
    output
}

/// The recording of `platoon ARGS ... --out FILE` goes through the independent reader.
fn check_recording_of(args: &[&str], status: &std::process::ExitStatus) {
    let is_run = args.first() == Some(&"run");
    if !(status.success() || is_run) {
        return;
    }
    let out = args.windows(2).find(|w| w[0] == "--out").map(|w| w[1]);
    if let Some(out) = out.map(Path::new).filter(|p| p.is_file()) {
        let steps = match is_run && status.success() {
            true => Steps::OfTheScenario,
            false => Steps::Whole,
        };
        validate_recording(out, steps);
    }
}

/// How many steps the independent reader expects in a recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Steps {
    /// Whole steps 0..N-1, N = the `/plant/truth` messages: every plant stream once per step,
    /// every agent stream at most once (a run that ended early).
    Whole,
    /// `time.duration / time.dt` of the recorded scenario (metadata `resolved_toml`): a run
    /// that finished, every agent stream once per step too unless it had faults or ran in real
    /// time.
    OfTheScenario,
    /// A `.partial` file (a killed writer), read up to its first incomplete record.
    Partial,
}

/// The independent reader on a finished recording, with the counts of [`Steps::Whole`].
pub fn assert_valid_recording(path: &Path) {
    validate_recording(path, Steps::Whole);
}

/// A copy of a rejected recording in `target/tmp/rejected/` (the test's own directory goes with
/// the test), named after its process and file, so that a failure seen once on a loaded host
/// can be read afterwards.
fn keep_rejected(path: &Path) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("rejected");
    let name = format!(
        "{}-{}",
        std::process::id(),
        path.file_name()
            .map_or("recording".into(), |n| n.to_string_lossy())
    );
    let kept = dir.join(name);
    match std::fs::create_dir_all(&dir).and_then(|_| std::fs::copy(path, &kept)) {
        Ok(_) => kept,
        Err(e) => PathBuf::from(format!("(not kept: {e})")),
    }
}

/// Runs the independent reader (`tests/validate_mcap.py`: the PyPI `mcap` package, every message
/// decoded and validated from the schema in the file) on a recording, once per file, content
/// and `steps`; panics with its report when it fails. The reader must have validated every
/// message, as many as the file's statistics count (for a `.partial` file, which has none, as
/// many as the Rust reader streams up to the first incomplete record).
pub fn validate_recording(path: &Path, steps: Steps) {
    use std::collections::BTreeSet;
    use std::sync::Mutex;
    type Key = (PathBuf, u64, std::time::SystemTime, Steps);
    static SEEN: Mutex<BTreeSet<Key>> = Mutex::new(BTreeSet::new());
    let meta = std::fs::metadata(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let key = (
        path.to_path_buf(),
        meta.len(),
        meta.modified().expect("a modification time"),
        steps,
    );
    if !SEEN.lock().unwrap().insert(key) {
        return;
    }
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/validate_mcap.py");
    let mut cmd = Command::new(python_with_reader());
    cmd.arg(script).arg(path);
    let expected = match steps {
        Steps::Partial => {
            cmd.arg("--partial");
            streamed_messages(&bytes)
        }
        Steps::Whole | Steps::OfTheScenario => {
            let summary = mcap::Summary::read(&bytes)
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
                .unwrap_or_else(|| panic!("{}: no summary", path.display()));
            if steps == Steps::OfTheScenario {
                cmd.args([
                    "--expect-steps",
                    &scenario_steps(&bytes, &summary).to_string(),
                ]);
            }
            summary
                .stats
                .unwrap_or_else(|| panic!("{}: no statistics", path.display()))
                .message_count
        }
    };
    let o = cmd.output().expect("the Python of python_with_reader()");
    let report = String::from_utf8_lossy(&o.stdout);
    if !o.status.success() {
        let kept = keep_rejected(path);
        panic!(
            "the independent reader rejects {} ({steps:?}), kept as {}:\n{report}{}",
            path.display(),
            kept.display(),
            String::from_utf8_lossy(&o.stderr)
        );
    }
    // "N messages, M topics, all valid (K validated)"
    let last = report.lines().last().unwrap_or_default();
    let number = |s: &str| s.trim().parse::<u64>().ok();
    let read = last.split(" messages,").next().and_then(number);
    let validated = last
        .rsplit_once('(')
        .and_then(|(_, r)| r.strip_suffix(" validated)"))
        .and_then(number);
    assert_eq!(
        (read, validated),
        (Some(expected), Some(expected)),
        "{}: the reader read and validated other than the file's {expected} messages: {last}",
        path.display()
    );
}

/// The steps of the scenario recorded in the metadata `scenario` of a finished file.
fn scenario_steps(bytes: &[u8], summary: &mcap::Summary) -> u64 {
    let index = summary
        .metadata_indexes
        .iter()
        .find(|m| m.name == "scenario")
        .expect("a metadata record `scenario`");
    let md = mcap::read::metadata(bytes, index).expect("the metadata `scenario`");
    let toml = &md.metadata["resolved_toml"];
    let scenario = platoon_model::Scenario::resolve_text("the recorded scenario", toml)
        .expect("the recorded scenario resolves");
    scenario.time.steps()
}

/// The messages the Rust reader streams from a `.partial` file up to its first incomplete
/// record.
fn streamed_messages(bytes: &[u8]) -> u64 {
    let stream =
        mcap::MessageStream::new_with_options(bytes, mcap::read::Options::IgnoreEndMagic.into())
            .expect("an MCAP file");
    stream.take_while(|m| m.is_ok()).count() as u64
}

fn run_unchecked(args: &[&str]) -> Output {
    let mut child = Group::spawn(
        platoon()
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped()),
    );
    let status = wait_with_timeout(&mut child.0, HANG_GUARD);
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
pub struct Group(pub Child);

impl Group {
    pub fn spawn(cmd: &mut Command) -> Group {
        use std::os::unix::process::CommandExt;
        Group(cmd.process_group(0).spawn().expect("spawn platoon"))
    }
    pub fn pid(&self) -> u32 {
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

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Messages per topic, each a list of payloads in file order. The file must pass the independent
/// reader too.
pub fn read_mcap(path: &Path) -> BTreeMap<String, Vec<Vec<u8>>> {
    assert_valid_recording(path);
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
pub fn data_topics(t: &BTreeMap<String, Vec<Vec<u8>>>) -> BTreeMap<String, Vec<Vec<u8>>> {
    t.iter()
        .filter(|(k, _)| k.as_str() == "/plant/truth" || k.starts_with("/vehicle/"))
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect()
}

/// Added to a run whose recording a test compares with another's, bit for bit: a lockstep run
/// is a pure function of (scenario, seed) only while no agent is declared silent by the wall
/// clock (`degraded.step_timeout`, 2 s). On a host loaded beyond its cores (two busy loops and
/// a build beside the suite, `scripts/loaded-suite.sh`) an agent once took longer than that for
/// one step, and the two runs of `a_stall_is_recorded_alike_twice...` parted at step 18,262.
/// Detection by the timeout has its own test
/// (`an_agent_that_stops_answering_is_declared_silent_after_the_step_timeout`).
pub const NO_STEP_TIMEOUT: [&str; 2] = ["--set", "degraded.step_timeout=600"];

/// The `fault_detected` events of a recording: what a run noticed that nobody scheduled.
pub fn detections(topics: &BTreeMap<String, Vec<Vec<u8>>>) -> Vec<serde_json::Value> {
    json_of(topics, "/platoon/events")
        .into_iter()
        .filter(|e| e["kind"] == "fault_detected")
        .collect()
}

/// Asserts that two recordings' data topics (`/plant/truth`, `/vehicle/*`) are equal; when not,
/// says which topic and message part first, and what each run detected (a step timeout on an
/// overloaded host shows there), instead of printing both recordings.
pub fn assert_same_data(
    a: &BTreeMap<String, Vec<Vec<u8>>>,
    b: &BTreeMap<String, Vec<Vec<u8>>>,
    what: &str,
) {
    let (da, db) = (data_topics(a), data_topics(b));
    if da == db {
        return;
    }
    let topics: Vec<&String> = da.keys().chain(db.keys()).collect();
    let first = topics.iter().find_map(|t| {
        let (x, y) = (da.get(*t), db.get(*t));
        match (x, y) {
            (Some(x), Some(y)) => x
                .iter()
                .zip(y)
                .position(|(m, n)| m != n)
                .or((x.len() != y.len()).then_some(x.len().min(y.len())))
                .map(|i| format!("{t}: message {i} differs (of {} and {})", x.len(), y.len())),
            _ => Some(format!("{t} is in only one of them")),
        }
    });
    panic!(
        "{what}: {}; detected in the first: {:?}; in the second: {:?}",
        first.unwrap_or_default(),
        detections(a),
        detections(b)
    );
}

pub fn metrics(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Processes whose parent is `pid`.
pub fn children_of(pid: u32) -> Vec<u32> {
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

pub fn alive(pid: u32) -> bool {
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
pub fn leftovers_of(pid: u32) -> Vec<PathBuf> {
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
pub fn start_long_run(out: &Path, followers: usize) -> (Group, Vec<u32>) {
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
    let deadline = Instant::now() + HANG_GUARD;
    loop {
        let kids = children_of(pid);
        // under way once every process is up and the recording has closed chunks that hold
        // more than 100 messages (how long that takes is the host's business: no sleep)
        if kids.len() == followers + 2 && recorded_more_than(out, 100) {
            return (child, kids);
        }
        assert!(
            Instant::now() < deadline,
            "the run did not get under way: children {kids:?}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// How long a test waits for a run (or its start) before it calls it a hang. A hang guard, not
/// a speed claim: on an idle host the longest of these runs takes a few seconds, but beside two
/// busy loops and a build (`scripts/loaded-suite.sh`) a recorded 20 s lockstep run took over
/// 180 s, every step a chain of wake-ups that each wait for a core. Speed is `platoon bench`'s.
pub const HANG_GUARD: Duration = Duration::from_secs(900);

pub fn wait_with_timeout(child: &mut Child, timeout: Duration) -> std::process::ExitStatus {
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
/// exactly those versions ([`pinned_venv`]).
pub fn python_with_reader() -> PathBuf {
    static PYTHON: OnceLock<PathBuf> = OnceLock::new();
    PYTHON
        .get_or_init(|| {
            let imports = |python: &Path| {
                Command::new(python)
                    .args([
                        "-c",
                        "import mcap, mcap_ros2, jsonschema, jsonschema_rs, websockets",
                    ])
                    .stderr(Stdio::null())
                    .status()
                    .is_ok_and(|s| s.success())
            };
            if imports(Path::new("python3")) {
                return PathBuf::from("python3");
            }
            let requirements = Path::new(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../tests/validate_mcap.requirements.txt"
            ));
            let (python, _lock) = pinned_venv("validate-mcap-venv", requirements, imports);
            assert!(
                imports(&python),
                "{} lacks the packages of {}",
                python.display(),
                requirements.display()
            );
            python
        })
        .clone()
}

/// The Python of the virtual environment `name` under the target directory, with exactly the
/// PyPI packages of `requirements`: made once and reused while a stamp holding the
/// requirements says it is finished and `ready` accepts it. A `flock` keeps parallel test
/// processes from making it twice; it is held until the returned file drops, so the caller may
/// install more into the environment first.
pub fn pinned_venv(
    name: &str,
    requirements: &Path,
    ready: impl Fn(&Path) -> bool,
) -> (PathBuf, std::fs::File) {
    let pins = std::fs::read_to_string(requirements).unwrap();
    let tmp = Path::new(env!("CARGO_TARGET_TMPDIR"));
    std::fs::create_dir_all(tmp).unwrap();
    let venv = tmp.join(name);
    let python = venv.join("bin").join("python");
    let stamp = venv.join("platoon-requirements.txt");
    let lock = std::fs::File::create(tmp.join(format!("{name}.lock"))).unwrap();
    use std::os::fd::AsRawFd;
    // SAFETY: flock on a descriptor owned here; released when `lock` drops.
    assert_eq!(unsafe { libc::flock(lock.as_raw_fd(), libc::LOCK_EX) }, 0);
    let finished = std::fs::read_to_string(&stamp).is_ok_and(|s| s == pins);
    if !(finished && ready(&python)) {
        let _ = std::fs::remove_dir_all(&venv);
        run_checked(Command::new("python3").args(["-m", "venv"]).arg(&venv));
        run_checked(pip_install(&python).arg("-r").arg(requirements));
        std::fs::write(&stamp, &pins).unwrap();
    }
    (python, lock)
}

/// `python -m pip install`, quietly and without questions; the caller adds what to install.
pub fn pip_install(python: &Path) -> Command {
    let mut cmd = Command::new(python);
    cmd.args([
        "-m",
        "pip",
        "install",
        "--quiet",
        "--disable-pip-version-check",
    ])
    .arg("--no-input");
    cmd
}

/// Runs `cmd`, which must succeed (its output is in the panic otherwise).
pub fn run_checked(cmd: &mut Command) {
    let o = cmd
        .output()
        .unwrap_or_else(|e| panic!("{cmd:?}: {e} (python3 is needed)"));
    assert!(
        o.status.success(),
        "{cmd:?} failed:\n{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// A finished recording holds whole steps only: every per-step topic has as many messages as
/// `/plant/truth` (a run stopped within a step drops that step).
pub fn assert_whole_steps(topics: &BTreeMap<String, Vec<Vec<u8>>>) {
    let steps = topics["/plant/truth"].len();
    assert!(steps > 0);
    for (topic, messages) in topics {
        let per_step = topic.starts_with("/vehicle/");
        if per_step {
            assert_eq!(messages.len(), steps, "{topic} against {steps} steps");
        }
    }
}

/// How many messages of a recording that is still being written (or was cut) can be read, in
/// order, before the first record that cannot: its closed chunks.
pub fn readable_messages(path: &Path) -> usize {
    let Ok(bytes) = std::fs::read(path) else {
        return 0;
    };
    let Ok(stream) =
        mcap::MessageStream::new_with_options(&bytes, mcap::read::Options::IgnoreEndMagic.into())
    else {
        return 0;
    };
    stream.take_while(Result::is_ok).count()
}

/// Whether the recording being written to `out` already holds more than `n` readable
/// messages in its closed chunks.
pub fn recorded_more_than(out: &Path, n: usize) -> bool {
    partials_of(out)
        .first()
        .is_some_and(|p| readable_messages(p) > n)
}

/// Waits (up to [`HANG_GUARD`]) until the recording being written to `out` holds more than
/// `n` readable messages: the run is stepping, however loaded the host.
pub fn wait_until_recorded(out: &Path, n: usize) {
    let deadline = Instant::now() + HANG_GUARD;
    while !recorded_more_than(out, n) {
        assert!(
            Instant::now() < deadline,
            "{} did not record {n} messages",
            out.display()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The `.partial` files a recording to `out` left.
pub fn partials_of(out: &Path) -> Vec<PathBuf> {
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

/// Runs `platoon ARGS` to completion like [`run`], and also gives the supervisor's pid (to
/// look for what it left behind).
pub fn run_with_pid(args: &[&str]) -> (Output, u32) {
    let mut child = Group::spawn(
        platoon()
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped()),
    );
    let pid = child.pid();
    // drain the pipes while waiting, so a chatty run cannot block on them
    use std::io::Read;
    let mut out_pipe = child.0.stdout.take().unwrap();
    let mut err_pipe = child.0.stderr.take().unwrap();
    let out_reader = std::thread::spawn(move || {
        let mut b = Vec::new();
        let _ = out_pipe.read_to_end(&mut b);
        b
    });
    let err_reader = std::thread::spawn(move || {
        let mut b = Vec::new();
        let _ = err_pipe.read_to_end(&mut b);
        b
    });
    let status = wait_with_timeout(&mut child.0, HANG_GUARD);
    let output = Output {
        status,
        stdout: out_reader.join().unwrap(),
        stderr: err_reader.join().unwrap(),
    };
    check_recording_of(args, &output.status);
    (output, pid)
}

/// The messages of `topic` as JSON.
pub fn json_of(topics: &BTreeMap<String, Vec<Vec<u8>>>, topic: &str) -> Vec<serde_json::Value> {
    topics
        .get(topic)
        .map(|m| {
            m.iter()
                .map(|b| {
                    // The per-vehicle streams are CDR; the others JSON.
                    let stream = topic.rsplit('/').next().unwrap_or_default();
                    match topic.starts_with("/vehicle/") {
                        true => platoon_recording::decode_cdr_to_json(stream, b)
                            .expect("a per-vehicle stream")
                            .unwrap_or_else(|e| panic!("{topic}: {e}")),
                        false => serde_json::from_slice(b).expect("JSON"),
                    }
                })
                .collect()
        })
        .unwrap_or_default()
}

/// The largest |e_x| and |e_y| of follower `id` from `t` s on [m].
pub fn worst_error_after(truth: &[serde_json::Value], id: u64, t: f64) -> f64 {
    truth
        .iter()
        .filter(|m| m["t"].as_f64().unwrap() >= t - 1e-9)
        .flat_map(|m| m["errors"].as_array().unwrap().iter())
        .filter(|e| e["id"] == id)
        .map(|e| {
            e["e_x"]
                .as_f64()
                .unwrap()
                .abs()
                .max(e["e_y"].as_f64().unwrap().abs())
        })
        .fold(0.0, f64::max)
}

/// The smallest distance between the centres of vehicle `id` and its predecessor [m].
pub fn closest_to_predecessor(truth: &[serde_json::Value], id: usize) -> f64 {
    truth
        .iter()
        .map(|m| {
            let v = m["vehicles"].as_array().unwrap();
            let (a, b) = (&v[id], &v[id - 1]);
            let d = |k: &str| a[k].as_f64().unwrap() - b[k].as_f64().unwrap();
            d("x").hypot(d("y"))
        })
        .fold(f64::INFINITY, f64::min)
}

/// The events of kind `kind` (on vehicle `vehicle`, if given).
pub fn events_of<'a>(
    events: &'a [serde_json::Value],
    kind: &str,
    vehicle: Option<i64>,
) -> Vec<&'a serde_json::Value> {
    events
        .iter()
        .filter(|e| e["kind"] == kind && vehicle.is_none_or(|v| e["vehicle"] == v))
        .collect()
}

/// The scenario file of `scenarios/`.
pub fn scenario_file(name: &str) -> String {
    format!("{}/../scenarios/{name}", env!("CARGO_MANIFEST_DIR"))
}

/// A Python with `python/requirements.txt` (PyPI iceoryx2 0.10.0, pinned) and the package
/// installed as `pip install ./python` does: a virtual environment under the target directory,
/// made once and reused. A stamp holding the requirements tells a finished environment, and one
/// holding the package's sources an up-to-date install (a copy of `python/` is installed, so the
/// source tree gets no build files); a `flock` keeps parallel test processes from racing.
pub fn python_with_agent() -> PathBuf {
    static PYTHON: OnceLock<PathBuf> = OnceLock::new();
    PYTHON
        .get_or_init(|| {
            let python_dir =
                Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../python")).to_path_buf();
            let requirements = python_dir.join("requirements.txt");
            let mut sources = std::fs::read_to_string(python_dir.join("pyproject.toml")).unwrap();
            let package = python_dir.join("platoon_agent");
            let mut files: Vec<PathBuf> = std::fs::read_dir(&package)
                .unwrap()
                .flatten()
                .map(|e| e.path())
                .filter(|p| p.is_file() && p.extension().is_none_or(|x| x != "pyc"))
                .collect();
            files.sort();
            for f in &files {
                sources.push_str(&format!("\n# {}\n", f.display()));
                sources.push_str(&std::fs::read_to_string(f).unwrap());
            }
            let tmp = Path::new(env!("CARGO_TARGET_TMPDIR"));
            let (python, _lock) = pinned_venv("platoon-agent-venv", &requirements, |_| true);
            let venv = python
                .parent()
                .and_then(Path::parent)
                .unwrap()
                .to_path_buf();
            let package_stamp = venv.join("platoon-agent-sources.txt");
            if !std::fs::read_to_string(&package_stamp).is_ok_and(|s| s == sources) {
                let copy = tmp.join("platoon-agent-src");
                let _ = std::fs::remove_dir_all(&copy);
                std::fs::create_dir_all(copy.join("platoon_agent")).unwrap();
                std::fs::copy(
                    python_dir.join("pyproject.toml"),
                    copy.join("pyproject.toml"),
                )
                .unwrap();
                for f in &files {
                    let to = copy.join("platoon_agent").join(f.file_name().unwrap());
                    std::fs::copy(f, to).unwrap();
                }
                run_checked(
                    pip_install(&python)
                        .args(["--no-deps", "--force-reinstall"])
                        .arg(&copy),
                );
                std::fs::write(&package_stamp, &sources).unwrap();
            }
            python
        })
        .clone()
}

/// `3='PYTHON' 'DIR/raises.py'`: examples/minimal.py (which holds the platoon) as vehicle 3,
/// raising `RuntimeError(MESSAGE)` at step `at`, for `--agent`.
pub fn minimal_raising_at(dir: &TempDir, at: u64, message: &str) -> String {
    let script = dir.path("raises.py");
    let minimal = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../examples/minimal.py"
    ))
    .unwrap();
    let raising = minimal.replace(
        "\npa.run(step)\n",
        &format!(
            "\n\ndef raising(sensor, predecessor, rear):\n    \
             if sensor.step == {at}:\n        \
             raise RuntimeError('{message}')\n    \
             return step(sensor, predecessor, rear)\n\n\npa.run(raising)\n"
        ),
    );
    assert_ne!(
        raising, minimal,
        "examples/minimal.py ends with `pa.run(step)`"
    );
    std::fs::write(&script, raising).unwrap();
    format!(
        "3='{}' '{}'",
        python_with_agent().display(),
        script.display()
    )
}
