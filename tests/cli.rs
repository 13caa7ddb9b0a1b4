//! The `platoon` command as a user meets it: bad input exits 2 with a message that names the
//! file, the key and what was expected, and writes nothing; good input runs and reports.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

mod common;

fn platoon(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_platoon"))
        .args(args)
        .output()
        .expect("run platoon")
}

/// A fresh directory under the system temp dir, removed at drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> Self {
        let p = std::env::temp_dir().join(format!("platoon-cli-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        TempDir(p)
    }
    fn file(&self, name: &str, text: &str) -> PathBuf {
        let p = self.0.join(name);
        std::fs::write(&p, text).unwrap();
        p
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

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Runs `args` plus `--metrics-json OUT`; expects exit 2, every needle in stderr, and no OUT.
fn expect_bad_input(dir: &TempDir, args: &[&str], needles: &[&str]) {
    let out = dir.path("metrics.json");
    let out_s = out.to_str().unwrap();
    let mut all: Vec<&str> = args.to_vec();
    all.extend(["--metrics-json", out_s, "--duration", "0.1"]);
    let o = platoon(&all);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: `{n}` not in: {err}");
    }
    assert!(!Path::new(&out).exists(), "{args:?} wrote {out_s}");
}

#[test]
fn bad_input_exits_2_names_the_problem_and_writes_nothing() {
    let dir = TempDir::new("bad");
    let unknown = dir.file("unknown.toml", "[controller]\ngain = 3\n");
    let syntax = dir.file("syntax.toml", "[time]\ndt = 0.001\nduration = \n");
    let neg_dt = dir.file("neg.toml", "[time]\ndt = -0.001\n");
    let zero_dt = dir.file("zero.toml", "[time]\ndt = 0.0\n");
    let zero_n = dir.file("zero-n.toml", "[platoon]\nfollowers = 0\n");
    let bad_kind = dir.file("kind.toml", "[controller]\nkind = \"pid\"\n");
    let s = |p: &PathBuf| p.to_str().unwrap().to_string();
    let (unknown, syntax, neg_dt, zero_dt, zero_n, bad_kind) = (
        s(&unknown),
        s(&syntax),
        s(&neg_dt),
        s(&zero_dt),
        s(&zero_n),
        s(&bad_kind),
    );
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (
            vec!["run", &unknown],
            vec![&unknown, "controller", "gain", "unknown field"],
        ),
        (vec!["run", &syntax], vec![&syntax, "line 3"]),
        (
            vec!["run", &neg_dt],
            vec![&neg_dt, "time.dt", "expected a positive number"],
        ),
        (
            vec!["run", &zero_dt],
            vec![&zero_dt, "time.dt", "expected a positive number"],
        ),
        (
            vec!["run", &zero_n],
            vec![&zero_n, "platoon.followers", "expected at least 1"],
        ),
        (
            vec!["run", &bad_kind],
            vec![&bad_kind, "controller.kind", "pid", "expected"],
        ),
        (
            vec!["run", "--controller", "pid"],
            vec!["unknown controller `pid`", "proposed"],
        ),
        (
            vec!["run", "/no/such/scenario.toml"],
            vec!["/no/such/scenario.toml", "cannot read"],
        ),
        (
            vec!["run", "--set", "time.dt"],
            vec!["--set `time.dt`", "key.path=value"],
        ),
        (
            vec!["run", "--set", "time.step=1"],
            vec!["time.step", "unknown key", "dt, duration"],
        ),
        (
            vec!["run", "--set", "time.dt=-1"],
            vec!["time.dt", "expected a positive number"],
        ),
        (
            vec!["run", "--dt", "0"],
            vec!["time.dt", "expected a positive number"],
        ),
        (
            vec!["run", "--followers", "0"],
            vec!["platoon.followers", "expected at least 1"],
        ),
        (vec!["run", "--mode", "warp"], vec!["invalid value 'warp'"]),
    ];
    for (args, needles) in &cases {
        expect_bad_input(&dir, args, needles);
    }
}

#[test]
fn metrics_json_into_a_missing_directory_is_bad_input_and_nothing_runs() {
    let o = platoon(&["run", "--metrics-json", "/no/such/dir/m.json"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("/no/such/dir/m.json"));
    assert!(o.stdout.is_empty());
}

/// The metrics JSON contract: every key docs/paper.md lists in "Metrics", with its type, of a fused
/// run and of a process run with a fault (which fills `faults`, `fault_events`, `streams`,
/// `step_latency` and `supervisor_cpu_s`).
#[test]
fn the_metrics_json_has_every_key_the_readme_lists_with_its_type() {
    use serde_json::Value;
    let dir = TempDir::new("run");
    let metrics_of = |mode: &str, more: &[&str]| {
        let out = dir.path(&format!("{mode}.json"));
        let common = ["--duration", "2", "--followers", "3", "--seed", "7"];
        let o = platoon(
            &[
                &["run", "--mode", mode][..],
                &common,
                more,
                &[
                    "--metrics-json",
                    out.to_str().unwrap(),
                    "--no-record",
                    "--quiet",
                ],
            ]
            .concat(),
        );
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        assert!(o.stdout.is_empty(), "--quiet printed");
        serde_json::from_str::<Value>(&std::fs::read_to_string(&out).unwrap()).unwrap()
    };
    let fused = metrics_of("fused", &[]);
    let lockstep = metrics_of("lockstep", &["--fault", "stall:2@0.5+0.2"]);
    let is_str = |v: &Value| v.is_string();
    let is_u64 = |v: &Value| v.is_u64();
    let is_f64 = |v: &Value| v.is_f64();
    let is_list = |v: &Value| v.is_array();
    type Check<'a> = (&'a str, &'a dyn Fn(&Value) -> bool);
    let keys: [Check; 26] = [
        ("controller", &is_str),
        ("mode", &is_str),
        ("followers", &is_u64),
        ("seed", &is_u64),
        ("steps", &is_u64),
        ("dt", &is_f64),
        ("look_ahead", &is_f64),
        ("e_xy_mae_cm", &is_f64),
        ("e_theta_mae_deg", &is_f64),
        ("e_xy_rmse_cm", &is_f64),
        ("e_theta_rmse_deg", &is_f64),
        ("e_xy_mae_cm_from_5s", &is_f64),
        ("e_theta_mae_deg_from_5s", &is_f64),
        ("e_xy_rmse_cm_from_5s", &is_f64),
        ("e_theta_rmse_deg_from_5s", &is_f64),
        ("wall_s", &is_f64),
        ("steps_per_s", &is_f64),
        ("deadline_misses", &is_u64),
        ("events", &|v| {
            v.as_array().is_some_and(|a| a.iter().all(Value::is_string))
        }),
        ("end", &|v| {
            ["completed", "diverged", "stopped"].contains(&v.as_str().unwrap_or(""))
        }),
        ("faults", &is_list),
        ("min_gap_m", &is_f64),
        ("collisions", &is_u64),
        ("unscheduled", &is_list),
        ("fault_events", &is_list),
        ("streams", &is_list),
    ];
    for (name, m) in [("fused", &fused), ("lockstep", &lockstep)] {
        for (key, ok) in &keys {
            assert!(ok(&m[key]), "{name}: `{key}` is {:?}", m.get(key));
        }
        let details = &m["details"];
        let vehicles = details["vehicles"].as_array().expect("details.vehicles");
        assert_eq!(vehicles.len(), 3, "{name}");
        for v in vehicles {
            for key in [
                "e_xy_mae_cm",
                "e_theta_mae_deg",
                "peak_e_x_cm",
                "peak_e_y_cm",
            ] {
                assert!(v[key].is_f64(), "{name}: details.vehicles[].{key}: {v}");
            }
            for key in [
                "peak_e_theta_deg",
                "path_departure_cm",
                "path_departure_all_cm",
            ] {
                assert!(v[key].is_f64(), "{name}: details.vehicles[].{key}: {v}");
            }
            assert!(v["min_gap_m"].is_f64(), "{name}: {v}");
            for key in ["mesh_ratio_x", "mesh_ratio_y"] {
                assert!(v[key].is_f64() || v[key].is_null(), "{name}: {key}: {v}");
            }
            for key in ["final_gamma_hat", "max_gamma_hat"] {
                let g = v[key].as_array().expect(key);
                assert!(
                    g.len() == 3 && g.iter().all(Value::is_f64),
                    "{name}: {key}: {v}"
                );
            }
        }
        assert!(
            details["modes"].is_array() && details["detections"].is_array(),
            "{name}"
        );
        assert!(details["observer"].is_object(), "{name}");
        assert_eq!(m["controller"], "proposed");
        assert_eq!(m["mode"], name);
        assert_eq!(
            (&m["followers"], &m["steps"], &m["seed"]),
            (&3.into(), &2000.into(), &7.into())
        );
        assert_eq!(m["end"], "completed");
        assert!(m["e_xy_mae_cm"].as_f64().unwrap() > 0.0);
    }
    // the process run's own keys; null in a fused run
    for key in ["step_latency", "supervisor_cpu_s"] {
        assert!(fused[key].is_null(), "fused: `{key}` = {}", fused[key]);
    }
    let latency = &lockstep["step_latency"];
    assert_eq!(latency["steps"], 2000, "{latency}");
    for key in ["p50_us", "p99_us", "max_us"] {
        assert!(latency[key].is_f64(), "step_latency.{key}: {latency}");
    }
    assert!(lockstep["supervisor_cpu_s"].as_f64().unwrap() > 0.0);
    let fault = &lockstep["faults"][0];
    assert_eq!(
        (&fault["kind"], &fault["step"], &fault["applied"]),
        (&"stall".into(), &500.into(), &true.into())
    );
    assert!(fault["description"].is_string(), "{fault}");
    assert!(!lockstep["fault_events"].as_array().unwrap().is_empty());
    for s in lockstep["streams"].as_array().unwrap() {
        assert!(
            s["stream"].is_string() && s["published"].is_u64() && s["recorded"].is_u64(),
            "{s}"
        );
    }
    assert!(!lockstep["streams"].as_array().unwrap().is_empty());
}

#[test]
fn the_readable_table_shows_ours_next_to_the_paper() {
    // the paper's scenario as the paper ran it (20 s): its numbers, unlabelled
    let o = platoon(&["run", "--mode", "fused", "--no-record"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(
        table.contains("e_xy [cm]") && table.contains("  paper:"),
        "{table}"
    );
    // a shorter run is not the paper's: its numbers are labelled as the paper's own set-up
    let short = platoon(&["run", "--duration", "1", "--no-record"]);
    assert_eq!(short.status.code(), Some(0), "{}", stderr(&short));
    let short = String::from_utf8_lossy(&short.stdout);
    assert!(
        short.contains("paper, for its own set-up (this run has time.duration changed)"),
        "{short}"
    );
    assert!(
        table
            .lines()
            .filter(|l| l.trim_start().starts_with(char::is_numeric))
            .count()
            >= 6
    );
}

#[test]
fn show_prints_a_resolved_scenario_that_reads_back_identically() {
    let dir = TempDir::new("show");
    let o = platoon(&[
        "show",
        "--controller",
        "c2",
        "--set",
        "platoon.look_ahead=0.4",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(text.contains("kind = \"c2\"") && text.contains("look_ahead = 0.4"));
    let f = dir.file("resolved.toml", &text);
    let again = platoon(&["show", f.to_str().unwrap()]);
    assert_eq!(String::from_utf8(again.stdout).unwrap(), text);
}

#[test]
fn schema_command_prints_the_committed_schema() {
    let o = platoon(&["schema"]);
    assert_eq!(o.status.code(), Some(0));
    let committed = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenarios/scenario.schema.json"
    ))
    .unwrap();
    assert_eq!(String::from_utf8(o.stdout).unwrap(), committed);
}

#[test]
fn compare_writes_markdown_and_json_for_the_chosen_methods() {
    let dir = TempDir::new("compare");
    let o = platoon(&[
        "compare",
        "--controllers",
        "proposed,c2",
        "--duration",
        "1",
        "--out",
        dir.0.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let md = std::fs::read_to_string(dir.path("compare.md")).unwrap();
    assert!(md.contains("| proposed |") && md.contains("| c2 |") && md.contains("2.7423"));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path("compare.json")).unwrap()).unwrap();
    assert_eq!(json.as_array().unwrap().len(), 2);
}

// ---------------------------------------------------------------------------------------------
// Issue 9: nothing a user types destroys a file, hangs a run, or gets blamed on the wrong thing.

use std::collections::BTreeMap;
use std::process::Stdio;
use std::time::{Duration, Instant};

/// Every entry under `dir`: its kind and content (for a regular file), to show that a command
/// created, changed or removed nothing.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, (String, Vec<u8>)> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            let ft = e.file_type().unwrap();
            let content = if ft.is_file() {
                std::fs::read(&p).unwrap()
            } else {
                Vec::new()
            };
            if ft.is_dir() {
                stack.push(p.clone());
            }
            out.insert(p, (format!("{ft:?}"), content));
        }
    }
    out
}

/// Runs `platoon ARGS` in `cwd`; expects exit 2 before any run, every needle in stderr, no
/// panic, and `cwd` exactly as it was.
///
/// "Before any run" is checked by what a run prints, not by the wall clock (a loaded host makes
/// any time bound flaky): a run announces itself on stderr with `platoon: <scenario> (...)`
/// before its first step and prints its summary on stdout; a refusal prints neither. That no
/// process is started is `processes.rs`'s `bad_input_starts_no_process_and_leaves_nothing_behind`.
fn refused_in(cwd: &Path, args: &[&str], needles: &[&str]) {
    let before = snapshot(cwd);
    let mut child = Command::new(env!("CARGO_BIN_EXE_platoon"))
        .args(args)
        .current_dir(cwd)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run platoon");
    // a hang guard only: a refusal takes milliseconds, a loaded host can make it seconds
    common::wait_with_timeout(&mut child, common::HANG_GUARD);
    let o = child.wait_with_output().expect("the refusal's output");
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert!(o.stdout.is_empty(), "{args:?} printed a run's output");
    assert!(
        !err.lines()
            .any(|l| l.starts_with("platoon: ") && l.contains(", mode ")),
        "{args:?} started a run before it was refused: {err}"
    );
    for n in needles {
        assert!(err.contains(n), "{args:?}: `{n}` not in: {err}");
    }
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    assert_eq!(snapshot(cwd), before, "{args:?} changed {}", cwd.display());
}

#[test]
fn regression_metrics_json_cannot_overwrite_the_recording() {
    let dir = TempDir::new("same-output");
    refused_in(
        &dir.0,
        &["run", "--out", "x.mcap", "--metrics-json", "x.mcap"],
        &["--metrics-json x.mcap", "--out x.mcap", "a file of its own"],
    );
    // the same file under two names
    std::fs::create_dir(dir.path("sub")).unwrap();
    refused_in(
        &dir.0,
        &[
            "run",
            "--out",
            "x.mcap",
            "--metrics-json",
            "./sub/../x.mcap",
        ],
        &["--metrics-json ./sub/../x.mcap", "--out x.mcap"],
    );
}

#[test]
fn regression_the_recording_cannot_overwrite_the_scenario_file() {
    let dir = TempDir::new("input-output");
    dir.file("s.toml", "[time]\nduration = 1.0\n");
    std::fs::hard_link(dir.path("s.toml"), dir.path("link.mcap")).unwrap();
    for args in [
        vec!["run", "s.toml", "--out", "s.toml"],
        vec!["run", "s.toml", "--metrics-json", "s.toml", "--no-record"],
        vec!["run", "s.toml", "--out", "link.mcap"],
        vec!["run", "s.toml", "--out", "s.toml", "--force"],
    ] {
        refused_in(&dir.0, &args, &["it is the scenario file s.toml"]);
    }
}

#[test]
fn regression_device_nodes_fifos_and_links_are_never_replaced() {
    let dir = TempDir::new("devices");
    let fifo = dir.path("fifo");
    let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
    // SAFETY: mkfifo on a path this test owns.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0);
    dir.file("target.mcap", "");
    std::os::unix::fs::symlink(dir.path("target.mcap"), dir.path("link.mcap")).unwrap();
    for (args, what) in [
        (vec!["run", "--out", "/dev/null"], "a character device"),
        (
            vec!["run", "--metrics-json", "/dev/null"],
            "a character device",
        ),
        (
            vec!["run", "--out", "/dev/null", "--force"],
            "a character device",
        ),
        (vec!["run", "--out", "fifo"], "a FIFO"),
        (vec!["run", "--out", "link.mcap"], "a symbolic link"),
        (vec!["bench", "--json", "/dev/null"], "a character device"),
    ] {
        refused_in(&dir.0, &args, &[args[2], what, "only regular files"]);
    }
    use std::os::unix::fs::FileTypeExt;
    assert!(std::fs::metadata("/dev/null")
        .unwrap()
        .file_type()
        .is_char_device());
}

#[test]
fn regression_a_directory_or_unwritable_place_is_refused_before_the_run() {
    let dir = TempDir::new("places");
    std::fs::create_dir(dir.path("d")).unwrap();
    dir.file("plain", "x");
    for (args, needles) in [
        (vec!["run", "--out", "d"], vec!["--out d", "a directory"]),
        (
            vec!["run", "--metrics-json", "d", "--no-record"],
            vec!["--metrics-json d", "a directory"],
        ),
        (
            vec!["run", "--out", "d/"],
            vec!["--out d/", "expected a file name"],
        ),
        (
            vec!["run", "--metrics-json", "/proc/m.json", "--no-record"],
            vec!["--metrics-json /proc/m.json", "cannot write there"],
        ),
        (
            vec!["run", "--out", "no/such/x.mcap"],
            vec!["--out no/such/x.mcap", "does not exist"],
        ),
        (
            vec!["run", "--out", "plain/x.mcap"],
            vec!["--out plain/x.mcap", "not a directory"],
        ),
        (
            vec!["compare", "--out", "plain"],
            vec!["--out plain", "not a directory"],
        ),
    ] {
        refused_in(&dir.0, &args, &needles);
    }
}

#[test]
fn regression_only_files_platoon_wrote_are_replaced_unless_force() {
    let dir = TempDir::new("foreign");
    let notes = dir.file("notes.txt", "my notes\n");
    refused_in(
        &dir.0,
        &["run", "--out", "notes.txt", "--duration", "0.1"],
        &[
            "--out notes.txt",
            "not an MCAP recording written by platoon",
            "--force",
        ],
    );
    refused_in(
        &dir.0,
        &["run", "--metrics-json", "notes.txt", "--no-record"],
        &["--metrics-json notes.txt", "not a metrics JSON"],
    );
    // what platoon wrote is replaced; a recording is not replaced by a metrics JSON
    let run = |args: &[&str]| {
        let o = Command::new(env!("CARGO_BIN_EXE_platoon"))
            .args(args)
            .current_dir(&dir.0)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(0), "{args:?}: {}", stderr(&o));
        if let Some(w) = args.windows(2).find(|w| w[0] == "--out") {
            common::assert_valid_recording(&dir.0.join(w[1]));
        }
    };
    let short = ["--mode", "fused", "--duration", "0.1", "--quiet"];
    run(&[
        &["run", "--out", "r.mcap", "--metrics-json", "m.json"],
        &short[..],
    ]
    .concat());
    run(&[
        &["run", "--out", "r.mcap", "--metrics-json", "m.json"],
        &short[..],
    ]
    .concat());
    refused_in(
        &dir.0,
        &["run", "--metrics-json", "r.mcap", "--no-record"],
        &["not a metrics JSON"],
    );
    refused_in(
        &dir.0,
        &["run", "--out", "m.json"],
        &["not an MCAP recording"],
    );
    // an empty file holds nothing to lose; --force replaces any regular file
    dir.file("empty.json", "");
    run(&[
        &["run", "--metrics-json", "empty.json", "--no-record"],
        &short[..],
    ]
    .concat());
    run(&[&["run", "--out", "notes.txt", "--force"], &short[..]].concat());
    assert!(std::fs::read(&notes).unwrap().starts_with(b"\x89MCAP0\r\n"));
    // nothing else was left behind: no temporary or lock files
    let mut names: Vec<String> = std::fs::read_dir(&dir.0)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["empty.json", "m.json", "notes.txt", "r.mcap"]);
}

#[test]
fn regression_a_second_run_on_the_same_out_exits_2_and_the_first_recording_is_untouched() {
    let dir = TempDir::new("concurrent");
    let mut first = Command::new(env!("CARGO_BIN_EXE_platoon"))
        .args([
            "run",
            "--mode",
            "fused",
            "--duration",
            "3000",
            "--out",
            "x.mcap",
        ])
        .args(["--quiet"])
        .current_dir(&dir.0)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + common::HANG_GUARD;
    while !dir.path(".x.mcap.lock").exists() {
        assert!(Instant::now() < deadline, "the first run took no lock");
        std::thread::sleep(Duration::from_millis(20));
    }
    let pid = first.id().to_string();
    for args in [
        vec!["run", "--out", "x.mcap", "--duration", "0.1"],
        vec!["run", "--metrics-json", "x.mcap", "--no-record"],
        vec!["run", "--out", "x.mcap", "--force", "--mode", "fused"],
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_platoon"))
            .args(&args)
            .current_dir(&dir.0)
            .output()
            .unwrap();
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains("x.mcap") && err.contains(&pid), "{err}");
    }
    // SAFETY: signalling the child this test started.
    unsafe {
        libc::kill(first.id() as libc::pid_t, libc::SIGINT);
    }
    let status = first.wait().unwrap();
    assert_eq!(status.code(), Some(130));
    common::assert_valid_recording(&dir.path("x.mcap"));
    let bytes = std::fs::read(dir.path("x.mcap")).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary");
    let md = mcap::read::metadata(&bytes, &summary.metadata_indexes[0]).unwrap();
    assert_eq!(md.metadata["mode"], "fused", "the first run's recording");
    assert!(!dir.path(".x.mcap.lock").exists());
}

#[test]
fn regression_the_default_output_name_stays_in_the_working_directory() {
    let dir = TempDir::new("default-name");
    let cwd = dir.path("a/b");
    std::fs::create_dir_all(&cwd).unwrap();
    let before = snapshot(&dir.0);
    for name in ["../../evil", "/tmp/evil", "", ".hidden", "x/y"] {
        let set = format!("name={name:?}");
        refused_in(
            &cwd,
            &["run", "--set", &set, "--duration", "0.1"],
            &[&format!("--set `{set}`: key `name`"), "plain file name"],
        );
    }
    assert_eq!(snapshot(&dir.0), before);
}

#[test]
fn metrics_json_dash_writes_the_metrics_to_stdout_instead_of_the_table() {
    let o = platoon(&[
        "run",
        "--mode",
        "fused",
        "--duration",
        "0.2",
        "--no-record",
        "--metrics-json",
        "-",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let m: serde_json::Value = serde_json::from_slice(&o.stdout).expect("only JSON on stdout");
    assert_eq!(m["steps"], 200);
    assert_eq!(m["mode"], "fused");
}

#[test]
fn regression_compare_and_bench_outputs_follow_the_same_rules() {
    let dir = TempDir::new("compare-bench");
    std::fs::create_dir(dir.path("out")).unwrap();
    dir.file("out/compare.md", "# my own notes\n");
    refused_in(
        &dir.0,
        &[
            "compare",
            "--controllers",
            "c2",
            "--duration",
            "0.1",
            "--out",
            "out",
        ],
        &["--out out/compare.md", "not a compare table"],
    );
    // every bench size is checked before the first one runs
    refused_in(
        &dir.0,
        &["bench", "--sizes", "2,1000", "--duration", "0.1"],
        &["--sizes 1000", "platoon.followers", "at most 512"],
    );
}

#[test]
fn regression_counts_are_bounded_and_the_bound_is_in_the_message() {
    let dir = TempDir::new("bounds");
    for (args, needles) in [
        (
            vec!["run", "--set", "plant.substeps=4000000000"],
            vec!["--set `plant.substeps=4000000000`", "1 to 1000"],
        ),
        (
            vec!["run", "--followers", "513"],
            vec!["--followers 513", "at most 512"],
        ),
        (
            vec!["run", "--duration", "1000000"],
            vec!["--duration 1000000", "at most 100000000 steps"],
        ),
    ] {
        refused_in(&dir.0, &args, &needles);
    }
}

#[test]
fn regression_a_duration_that_is_not_a_whole_number_of_steps_is_refused() {
    let dir = TempDir::new("whole-steps");
    refused_in(
        &dir.0,
        &["run", "--dt", "0.7", "--duration", "1"],
        &[
            "--duration 1: key `time.duration`",
            "whole number of control periods",
            "0.7 s or 1.4 s",
        ],
    );
    refused_in(
        &dir.0,
        &["run", "--duration", "0.0015"],
        &["--duration 0.0015", "whole number"],
    );
}

#[test]
fn regression_a_type_error_in_the_file_is_reported_when_an_option_overrides_the_key() {
    let dir = TempDir::new("file-type");
    dir.file("s.toml", "name = \"mine\"\n[time]\nduration = \"one\"\n");
    refused_in(
        &dir.0,
        &["run", "s.toml", "--duration", "1"],
        &[
            "s.toml:3: key `time.duration`",
            "invalid type: string \"one\"",
        ],
    );
}

#[test]
fn regression_non_finite_numbers_say_not_a_finite_number() {
    let dir = TempDir::new("non-finite");
    for (args, origin) in [
        (vec!["run", "--dt", "nan"], "--dt NaN"),
        (vec!["run", "--duration", "inf"], "--duration inf"),
        (vec!["run", "--set", "time.dt=NaN"], "--set `time.dt=NaN`"),
        (
            vec!["run", "--set", "controller.lambda=-Infinity"],
            "--set `controller.lambda=-Infinity`",
        ),
    ] {
        refused_in(&dir.0, &args, &[origin, "not a finite number"]);
    }
}

#[test]
fn regression_seeds_take_the_full_u64_range() {
    let o = platoon(&["show", "--seed", "18446744073709551615"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(text.contains("seed = \"18446744073709551615\""), "{text}");
    let o = platoon(&[
        "run",
        "--seed",
        "9223372036854775808",
        "--mode",
        "fused",
        "--duration",
        "0.1",
        "--no-record",
        "--metrics-json",
        "-",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let m: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(m["seed"].as_u64(), Some(9_223_372_036_854_775_808));
    let dir = TempDir::new("seed");
    refused_in(
        &dir.0,
        &["run", "--seed", "18446744073709551616"],
        &["--seed", "18446744073709551615"],
    );
}

#[test]
fn regression_errors_blame_the_option_that_was_wrong() {
    let dir = TempDir::new("blame");
    refused_in(
        &dir.0,
        &["run", "--duration", "0.0004"],
        &["error: --duration 0.0004: key `time.duration`"],
    );
    refused_in(
        &dir.0,
        &["run", "--dt", "1e-12"],
        &["error: --dt 1e-12: key `time.dt`"],
    );
    // a table an earlier --set replaced: the option fills in its key, and the run goes
    let o = platoon(&[
        "run",
        "--set",
        "time={dt=0.001}",
        "--duration",
        "0.2",
        "--mode",
        "fused",
        "--no-record",
        "--metrics-json",
        "-",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let m: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(m["steps"], 200);
    // a table replaced by a value: blamed on the --set that did it
    refused_in(
        &dir.0,
        &["run", "--set", "time=3", "--duration", "1"],
        &["error: --set `time=3`: key `time`: expected a table"],
    );
}

#[test]
fn regression_a_scenario_file_must_be_a_regular_file_under_a_size_limit() {
    let dir = TempDir::new("scenario-file");
    let fifo = dir.path("fifo.toml");
    let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
    // SAFETY: mkfifo on a path this test owns.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0);
    std::fs::create_dir(dir.path("d.toml")).unwrap();
    dir.file("big.toml", &"# padding\n".repeat(200_000));
    for (args, needles) in [
        (
            vec!["run", "/dev/urandom"],
            vec!["/dev/urandom", "a character device, not a regular file"],
        ),
        (vec!["run", "fifo.toml"], vec!["fifo.toml", "a FIFO"]),
        (vec!["run", "d.toml"], vec!["d.toml", "a directory"]),
        (
            vec!["run", "big.toml"],
            vec!["big.toml", "2000000 bytes", "limit of 1048576"],
        ),
    ] {
        refused_in(&dir.0, &args, &needles);
    }
}

/// A pipe whose reading end is closed: writing to the other end fails with EPIPE.
fn closed_pipe() -> std::os::fd::OwnedFd {
    use std::os::fd::FromRawFd;
    let mut fds = [0; 2];
    // SAFETY: pipe fills two descriptors, which this function then owns.
    assert_eq!(unsafe { libc::pipe(fds.as_mut_ptr()) }, 0);
    // SAFETY: closing the reading end, owned here.
    unsafe { libc::close(fds[0]) };
    // SAFETY: the writing end is open and owned by nobody else.
    unsafe { std::os::fd::OwnedFd::from_raw_fd(fds[1]) }
}

#[test]
fn regression_a_full_or_closed_stdout_ends_with_exit_1_the_cause_and_no_panic() {
    let full = || {
        std::fs::File::options()
            .write(true)
            .open("/dev/full")
            .unwrap()
    };
    for (stdout, args, cause) in [
        (Stdio::from(full()), vec!["show"], "No space left on device"),
        (
            Stdio::from(full()),
            vec!["schema"],
            "No space left on device",
        ),
        (
            Stdio::from(full()),
            vec!["--help"],
            "No space left on device",
        ),
        (
            Stdio::from(full()),
            vec!["run", "--mode", "fused", "--duration", "0.1", "--no-record"],
            "No space left on device",
        ),
        (
            Stdio::from(full()),
            vec!["run", "--mode", "fused", "--duration", "0.1", "--no-record"]
                .into_iter()
                .chain(["--metrics-json", "-"])
                .collect(),
            "No space left on device",
        ),
        (Stdio::from(closed_pipe()), vec!["show"], "Broken pipe"),
        (
            Stdio::from(closed_pipe()),
            vec!["run", "--mode", "fused", "--duration", "0.1", "--no-record"],
            "Broken pipe",
        ),
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_platoon"))
            .args(&args)
            .stdout(stdout)
            .stderr(Stdio::piped())
            .output()
            .unwrap();
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert!(
            err.contains("standard output") && err.contains(cause),
            "{args:?}: {err}"
        );
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

#[test]
fn regression_a_closed_stderr_ends_with_exit_1_and_no_panic() {
    let dir = TempDir::new("stderr");
    let out = dir.path("r.mcap");
    for (args, code) in [
        // a run that writes its banner on stderr: it still records, then exits 1
        (
            vec!["run", "--mode", "fused", "--duration", "0.1", "--out"],
            1,
        ),
        // bad input keeps its status 2
        (vec!["run", "--dt", "0", "--out"], 2),
    ] {
        let mut all = args.clone();
        all.push(out.to_str().unwrap());
        let o = Command::new(env!("CARGO_BIN_EXE_platoon"))
            .args(&all)
            .stdout(Stdio::null())
            .stderr(Stdio::from(closed_pipe()))
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(code), "{all:?}");
    }
    assert!(std::fs::read(&out).unwrap().starts_with(b"\x89MCAP0\r\n"));
    common::assert_valid_recording(&out);
}

/// Runs `platoon ARGS` in a mount namespace of its own with a 256 KiB tmpfs at `mnt` (filled
/// up first if `fill`); panics, saying why, where this machine cannot mount one.
fn on_a_small_disk(mnt: &Path, fill: bool, args: &[&str]) -> Output {
    let script = format!(
        "mount -t tmpfs -o size=256k platoon-test '{m}' || exit 97; {fill} exec \"$0\" \"$@\"",
        m = mnt.display(),
        fill = if fill {
            format!(
                "dd if=/dev/zero of='{}/fill' bs=4k 2>/dev/null;",
                mnt.display()
            )
        } else {
            String::new()
        }
    );
    let o = Command::new("unshare")
        .args([
            "--mount",
            "sh",
            "-c",
            &script,
            env!("CARGO_BIN_EXE_platoon"),
        ])
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("this test needs `unshare` (util-linux): {e}"));
    let cannot = o.status.code() == Some(97)
        || (o.status.code() == Some(1) && o.stdout.is_empty() && stderr(&o).contains("unshare"));
    assert!(
        !cannot,
        "this test needs root, to mount a tmpfs in a mount namespace of its own: {}",
        stderr(&o)
    );
    o
}

/// Needs root (CI runs it: `.ci/run` runs the ignored tests of `cli` that need root). The
/// recorder's side is also pinned without a mount by the unit test of the same name in
/// `platoon-recording/src/writer/tests.rs` (the recording only, not the metrics JSON).
#[test]
#[ignore = "needs root: mounts a tmpfs in a mount namespace (CI runs it with --ignored)"]
fn regression_a_full_disk_is_reported_as_no_space_left_on_device_with_the_path() {
    let dir = TempDir::new("disk-full");
    let mnt = dir.path("mnt");
    std::fs::create_dir(&mnt).unwrap();
    let m = mnt.to_str().unwrap();
    let rec = format!("{m}/run.mcap");
    let json = format!("{m}/m.json");
    let cases: Vec<(bool, Vec<&str>, &str)> = vec![
        (
            false,
            vec!["run", "--mode", "fused", "--duration", "2", "--out", &rec],
            &rec,
        ),
        (
            false,
            vec!["run", "--duration", "2", "--followers", "2", "--out", &rec],
            &rec,
        ),
        (
            true,
            vec![
                "run",
                "--mode",
                "fused",
                "--duration",
                "0.1",
                "--no-record",
                "--metrics-json",
                &json,
            ],
            &json,
        ),
    ];
    for (fill, args, path) in cases {
        let o = on_a_small_disk(&mnt, fill, &args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains("No space left on device"), "{args:?}: {err}");
        assert!(err.contains(path), "{args:?}: the path is not named: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

#[test]
fn regression_bench_says_when_the_platoon_diverged_and_over_which_steps_its_rates_are() {
    // At 16 followers or more the paper scenario's proposed controller diverges (docs/recording.md,
    // "Performance"); the bench went on as if the whole run had been measured. A huge observer
    // gain makes a 2-follower platoon diverge at step 504 of 1000.
    let dir = TempDir::new("bench-steps-run");
    let json = dir.path("bench.json");
    let common = [
        "bench",
        "--sizes",
        "2",
        "--duration",
        "1",
        "--repeat",
        "1",
        "--realtime",
        "0",
        "--scene-growth",
        "0",
        "--force",
        "--json",
        json.to_str().unwrap(),
    ];
    let mut args = common.to_vec();
    // "step 504" is copied from a run of these arguments (2 followers, seed 1, dt 1 ms, mu =
    // 1e6): the first step whose truth passes plant::DIVERGENCE_LIMIT_M. Runs are deterministic
    // (lockstep equals fused bit for bit), so it is pinned exactly; it moves with the observer
    // (15)-(20) or its gains, the divergence limit, the integrator or the paper scenario.
    // the actuator bounds raised: the unstable observer's commands grow past 1e4 rad/s before
    // the platoon diverges, and the plant would refuse them (docs/AGENT-PROTOCOL.md)
    args.extend(["--set", "controller.observer.mu=1000000"]);
    args.extend(["--set", "plant.max_omega=1e12", "--set", "plant.max_u=1e12"]);
    let o = platoon(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = format!("{}{}", String::from_utf8_lossy(&o.stdout), stderr(&o));
    assert!(
        text.contains("diverged at step 504 of 1000"),
        "the bench names the step: {text}"
    );
    let b: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let row = &b["rows"][0];
    assert_eq!(row["steps"], 1000);
    assert_eq!(row["steps_run"], 504);
    assert!(row["lockstep_recorded_steps_per_s"].as_f64().unwrap() > 0.0);
    // the same run recorded in the ros2 profile, beside the default one
    assert!(row["lockstep_ros2_recorded_steps_per_s"].as_f64().unwrap() > 0.0);
    assert!(
        row["ros2_recorded_over_lockstep"]["median"]
            .as_f64()
            .unwrap()
            > 0.0
    );
    assert!(row["ros2_recording_bytes"].as_u64().unwrap() > 10_000);
    assert!(text.contains("ros2 profile"), "{text}");

    // a platoon that holds runs every step, and nothing is said of divergence
    let o = platoon(&common);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = format!("{}{}", String::from_utf8_lossy(&o.stdout), stderr(&o));
    assert!(!text.contains("diverged"), "{text}");
    let b: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(b["rows"][0]["steps_run"], 1000);
}

#[test]
fn clean_removes_what_a_dead_supervisors_run_left_and_nothing_of_a_live_one() {
    // a pid that is no longer alive: a child that has exited and been reaped
    let mut dead = std::process::Command::new("true").spawn().unwrap();
    let dead_pid = dead.id();
    dead.wait().unwrap();
    let stale = std::path::PathBuf::from(format!("/dev/shm/plt{dead_pid}x0badc0de_clean-test"));
    let live = std::path::PathBuf::from(format!(
        "/dev/shm/plt{}x0badc0de_clean-test",
        std::process::id()
    ));
    std::fs::write(&stale, b"left by a SIGKILLed supervisor").unwrap();
    std::fs::write(&live, b"a run that still runs").unwrap();
    let o = platoon(&["clean"]);
    let live_kept = live.exists();
    let _ = std::fs::remove_file(&live);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(!stale.exists(), "the dead run's file is left");
    assert!(
        live_kept,
        "the file of a run whose supervisor lives was removed"
    );
    // (a run of a test beside this one may have swept the stale file first: every run does)
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("platoon clean: removed") || out.contains("platoon clean: nothing"),
        "{out}"
    );
}
