//! The Python package `python/platoon_agent` and its examples: the unit tests (`python/tests`,
//! plain unittest, checked against numbers of the Rust code), and whole runs with a Python
//! program as vehicle 3 (`platoon run --agent 3=...`) that must equal the lockstep run with the
//! built-in vehicle of the same method, step for step.

mod common;

use common::*;
use platoon_model::TruthSample;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;

const REPO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/..");

#[test]
fn the_python_unit_tests_pass() {
    let o = Command::new(python_with_agent())
        .args(["-m", "unittest", "discover", "-s", "tests", "-t", "."])
        .current_dir(Path::new(REPO).join("python"))
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(o.status.success(), "python/tests failed:\n{text}");
    assert!(text.contains("\nOK"), "{text}");
}

/// A Python with `python/requirements-dev.txt` (mypy and its dependencies, pinned): a virtual
/// environment of its own under the target directory, made once (`pinned_venv`'s stamp).
fn python_with_mypy() -> PathBuf {
    static PYTHON: OnceLock<PathBuf> = OnceLock::new();
    PYTHON
        .get_or_init(|| {
            let requirements = Path::new(REPO).join("python/requirements-dev.txt");
            pinned_venv("platoon-mypy-venv", &requirements, |_| true).0
        })
        .clone()
}

/// `mypy --strict` (no configuration file) on `paths`, from the repository, with the package
/// importable: its output and whether it passed.
fn mypy_strict(paths: &[PathBuf]) -> (bool, String) {
    let o = Command::new(python_with_mypy())
        .args(["-m", "mypy", "--strict", "--config-file=", "--cache-dir"])
        .arg(Path::new(env!("CARGO_TARGET_TMPDIR")).join("platoon-mypy-cache"))
        .args(paths)
        .current_dir(REPO)
        .env("MYPYPATH", Path::new(REPO).join("python"))
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    (o.status.success(), text)
}

#[test]
fn mypy_strict_passes_on_the_python_examples_and_the_package_and_catches_a_misspelled_field() {
    // every Python example, as a user's checker sees it, and the package
    let mut paths: Vec<PathBuf> = std::fs::read_dir(Path::new(REPO).join("examples"))
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "py"))
        .collect();
    paths.sort();
    assert!(paths.len() >= 3, "{paths:?}");
    paths.push(Path::new(REPO).join("python/platoon_agent"));
    let (passed, text) = mypy_strict(&paths);
    assert!(passed, "mypy --strict failed:\n{text}");
    assert!(text.contains("Success: no issues found"), "{text}");
    // the generated payload classes declare their constructors: a typo is a checker's error
    let dir = TempDir::new("mypy-typo");
    let typo = dir.path("typo.py");
    std::fs::write(
        &typo,
        "import platoon_agent as pa\n\nc = pa.Control(u=1.0, omga=2.0)\n",
    )
    .unwrap();
    let (passed, text) = mypy_strict(&[typo]);
    assert!(!passed, "{text}");
    assert!(
        text.contains("Unexpected keyword argument \"omga\" for \"Control\""),
        "{text}"
    );
}

/// The `--agent` argument that makes vehicle 3 the Python example `name`.
fn python_vehicle(name: &str) -> String {
    format!(
        "3='{}' '{REPO}/examples/{name}.py'",
        python_with_agent().display()
    )
}

/// `platoon run SCENARIO --duration D` in lockstep, with `agent` as an extra `--agent`;
/// returns the recorded topics.
fn lockstep_run(
    dir: &TempDir,
    name: &str,
    scenario: &Path,
    duration: &str,
    agent: Option<&str>,
) -> std::collections::BTreeMap<String, Vec<Vec<u8>>> {
    let mcap = dir.path(&format!("{name}.mcap"));
    let mut args = vec![
        "run",
        scenario.to_str().unwrap(),
        "--duration",
        duration,
        "--strict",
        "--quiet",
        "--out",
        mcap.to_str().unwrap(),
    ];
    if let Some(a) = agent {
        args.extend(["--agent", a]);
    }
    args.extend(NO_STEP_TIMEOUT);
    let o = run(&args);
    assert_eq!(o.status.code(), Some(0), "{name}: {}", stderr(&o));
    read_mcap(&mcap)
}

/// The largest difference of position [m] and heading [rad] of any vehicle at any step.
fn truth_difference(a: &[Vec<u8>], b: &[Vec<u8>]) -> (f64, f64) {
    assert_eq!(a.len(), b.len());
    let (mut dp, mut dth): (f64, f64) = (0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        let x: TruthSample = serde_json::from_slice(x).unwrap();
        let y: TruthSample = serde_json::from_slice(y).unwrap();
        assert_eq!(x.step, y.step);
        for (p, q) in x.vehicles.iter().zip(&y.vehicles) {
            dp = dp.max((p.x - q.x).hypot(p.y - q.y));
            dth = dth.max((p.theta - q.theta).abs());
        }
    }
    (dp, dth)
}

/// Vehicle 3 of the paper scenario on `controller`, built in and as `examples/<example>.py`:
/// the same truth at every step (within 1e-6 m and rad, and in fact bit for bit), and the same
/// controls and beacons of vehicle 3. `own` is more of vehicle 3's `[[vehicles]]` entry.
fn python_vehicle_equals_built_in(controller: &str, example: &str, duration: &str, own: &str) {
    // a directory of its own per call: two tests run c3.py, at once
    let own_gains = if own.is_empty() { "" } else { "-own" };
    let dir = TempDir::new(&format!("python-{example}{own_gains}"));
    let scenario = dir.path("scenario.toml");
    std::fs::write(
        &scenario,
        format!(
            "name = \"python-{example}\"\n[[vehicles]]\nid = 3\ncontroller = \"{controller}\"\n{own}"
        ),
    )
    .unwrap();
    let built_in = lockstep_run(&dir, "built-in", &scenario, duration, None);
    let agent = python_vehicle(example);
    let python = lockstep_run(&dir, "python", &scenario, duration, Some(&agent));
    let steps = (duration.parse::<f64>().unwrap() * 1000.0).round() as usize;
    let truth = &built_in["/plant/truth"];
    assert_eq!(truth.len(), steps);
    let (dp, dth) = truth_difference(truth, &python["/plant/truth"]);
    assert!(dp <= 1e-6 && dth <= 1e-6, "{dp} m, {dth} rad");
    assert!(
        truth == &python["/plant/truth"],
        "not bit for bit: {dp} m, {dth} rad"
    );
    for topic in ["/vehicle/3/control", "/vehicle/3/v2v", "/vehicle/4/control"] {
        assert!(built_in[topic] == python[topic], "{topic}");
    }
    // the Python vehicle records no telemetry
    assert_eq!(built_in["/vehicle/3/observer"].len(), steps);
    assert!(
        !python.contains_key("/vehicle/3/observer") || python["/vehicle/3/observer"].is_empty()
    );
}

#[test]
fn a_python_c3_vehicle_equals_the_built_in_c3_bit_for_bit() {
    python_vehicle_equals_built_in("c3", "c3", "4", "");
}

#[test]
fn a_python_c3_vehicle_with_its_own_gains_and_look_ahead_equals_the_built_in_one() {
    // the example takes its gains and look-ahead from `pa.env()`: the vehicle's own
    python_vehicle_equals_built_in(
        "c3",
        "c3",
        "2",
        "look_ahead = 0.6\n[vehicles.gains]\ncurvature_tau = 0.2\nvelocity_servo_gain = 40.0\n\
         [vehicles.gains.c3]\nk_x = 2.0\nk_theta = 2.5\n",
    );
}

#[test]
fn a_python_follow_vehicle_equals_the_built_in_follow_bit_for_bit() {
    // the platoon diverges at 3.3 s with vehicle 3 on follow (docs/own-vehicle.md, "Mixed
    // platoons"); vehicle 3 is in the low-speed mode from 0.7 s on, again and again
    python_vehicle_equals_built_in("follow", "follow", "3", "");
}

#[test]
fn the_minimal_example_drives_vehicle_3_of_the_paper_run_as_c3_does() {
    // examples/minimal.py is C3 without the low-speed mode, which the paper run with vehicle 3
    // on C3 never enters
    let dir = TempDir::new("python-minimal");
    let scenario = dir.path("scenario.toml");
    std::fs::write(
        &scenario,
        "name = \"python-minimal\"\n[[vehicles]]\nid = 3\ncontroller = \"c3\"\n",
    )
    .unwrap();
    let agent = python_vehicle("minimal");
    let python = lockstep_run(&dir, "minimal", &scenario, "2", Some(&agent));
    let built_in = lockstep_run(&dir, "built-in", &scenario, "2", None);
    assert_eq!(python["/plant/truth"].len(), 2000);
    let (dp, dth) = truth_difference(&built_in["/plant/truth"], &python["/plant/truth"]);
    // measured: 0 m and 0 rad, bit for bit (minimal.py does C3's operations in C3's order, on
    // the same libm); the 1e-6 check names the size of a difference before the exact one
    assert!(dp <= 1e-6 && dth <= 1e-6, "{dp} m, {dth} rad");
    assert!(
        built_in["/plant/truth"] == python["/plant/truth"],
        "not bit for bit: {dp} m, {dth} rad"
    );
    // vehicle 3 keeps its place: within 0.2 m of its target from 1 s on (measured, built-in
    // C3 fused, seeds 1-3: at most 0.117-0.118 m, the end of the start-up transient from ~1 m
    // errors; the bound is 1.7 times that)
    for row in &python["/plant/truth"][1000..] {
        let s: TruthSample = serde_json::from_slice(row).unwrap();
        let e = s.errors.iter().find(|e| e.id == 3).unwrap();
        assert!(e.e_x.hypot(e.e_y) < 0.2, "step {}: {e:?}", s.step);
    }
}

#[test]
fn a_killed_python_vehicle_is_restarted_and_drives_again() {
    // a restart is a fresh process that joins the running platoon: no announcement, no beacons
    // on its first step; it answers every step from the restart on
    let dir = TempDir::new("python-restart");
    let scenario = dir.path("scenario.toml");
    std::fs::write(
        &scenario,
        "name = \"python-restart\"\n[[vehicles]]\nid = 3\ncontroller = \"c3\"\n\
         [[faults]]\nkind = \"kill\"\nvehicle = 3\nstart = 1.0\n\
         [[faults]]\nkind = \"restart\"\nvehicle = 3\nstart = 1.5\n",
    )
    .unwrap();
    let agent = python_vehicle("c3");
    let t = lockstep_run(&dir, "restart", &scenario, "3", Some(&agent));
    assert_eq!(t["/plant/truth"].len(), 3000);
    // steps 0..1000 and 1500..3000
    assert_eq!(t["/vehicle/3/control"].len(), 2500);
    assert_eq!(t["/vehicle/3/v2v"].len(), 2500);
}

#[test]
fn a_python_vehicle_without_a_record_drives_the_same_and_is_absent_from_the_recording() {
    let dir = TempDir::new("python-no-record");
    let scenario = dir.path("scenario.toml");
    std::fs::write(
        &scenario,
        "name = \"python-no-record\"\n[[vehicles]]\nid = 3\ncontroller = \"c3\"\n",
    )
    .unwrap();
    let agent = format!(
        "3='{}' -c 'import platoon_agent as pa, runpy; \
         pa.run(runpy.run_path(\"{REPO}/examples/c3.py\")[\"C3\"], record=False)'",
        python_with_agent().display()
    );
    let python = lockstep_run(&dir, "no-record", &scenario, "2", Some(&agent));
    let built_in = lockstep_run(&dir, "built-in", &scenario, "2", None);
    assert!(built_in["/plant/truth"] == python["/plant/truth"]);
    for stream in ["control", "v2v", "observer"] {
        let topic = format!("/vehicle/3/{stream}");
        assert!(python.get(&topic).is_none_or(|m| m.is_empty()), "{topic}");
        assert_eq!(python[&format!("/vehicle/4/{stream}")].len(), 2000);
    }
}

#[test]
fn a_python_proportional_follower_among_proposed_vehicles_holds_for_20_s() {
    // examples/proportional.py as vehicle 3 of the paper scenario, the others proposed: it does
    // not declare the coupled law in its beacons, so vehicle 2 acts as the tail towards it
    // (docs/own-vehicle.md, "Mixed platoons"). When vehicle 2 coupled its errors into (8): 6
    // collisions from 1.8 s and a divergence at 4.2 s. Measured since: 0 collisions, e_xy MAE
    // 3.34 cm, smallest gap 0.126 m.
    let dir = TempDir::new("python-proportional");
    let json = dir.path("metrics.json");
    let agent = python_vehicle("proportional");
    let mut args = vec![
        "run",
        "--duration",
        "20",
        "--quiet",
        "--no-record",
        "--metrics-json",
        json.to_str().unwrap(),
        "--agent",
        &agent,
    ];
    args.extend(NO_STEP_TIMEOUT);
    let o = run(&args);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let m = metrics(&json);
    assert_eq!(m["end"], "completed", "{m}");
    assert_eq!(m["collisions"], 0);
    // the bound is the measured 3.34 cm plus a fifth
    let mae = m["e_xy_mae_cm"].as_f64().unwrap();
    assert!(mae < 4.0, "e_xy MAE {mae} cm");
}

#[test]
fn a_python_controller_that_raises_at_step_3000_exits_3_naming_vehicle_3_and_its_exception() {
    let dir = TempDir::new("python-raises");
    let agent = minimal_raising_at(&dir, 3000, "my controller broke at step 3000");
    let mcap = dir.path("raises.mcap");
    let o = run(&[
        "run",
        "--duration",
        "3.5",
        "--out",
        mcap.to_str().unwrap(),
        "--agent",
        &agent,
        NO_STEP_TIMEOUT[0],
        NO_STEP_TIMEOUT[1],
    ]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let summary = String::from_utf8_lossy(&o.stdout);
    let block = summary
        .split("vehicle 3 FAILED (a fault nobody scheduled):")
        .nth(1)
        .unwrap_or_else(|| panic!("no block for vehicle 3: {summary}"));
    assert!(
        block.contains("raises.py (a program of your own)"),
        "{block}"
    );
    assert!(
        block.contains("  at:      step 3000 (t = 3.000 s)"),
        "{block}"
    );
    assert!(
        block.contains("RuntimeError: my controller broke at step 3000"),
        "the traceback: {block}"
    );
    assert!(
        stderr(&o)
            .contains("the run completed with faults nobody scheduled: vehicle 3 at step 3000"),
        "{}",
        stderr(&o)
    );
    // the recording tells it too: which vehicle was a program of its own, what it wrote, where
    // it failed
    let o = run(&["inspect", mcap.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let story = String::from_utf8_lossy(&o.stdout);
    assert!(story.contains("own programs: 1"), "{story}");
    assert!(
        story.contains("raises.py` (agent protocol version 1)"),
        "{story}"
    );
    assert!(
        story.contains("failed at step 3000 (t = 3.000 s): its process exited with status 1"),
        "{story}"
    );
    assert!(
        story.contains("RuntimeError: my controller broke at step 3000"),
        "{story}"
    );
    let o = run(&["info", mcap.to_str().unwrap()]);
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("own programs: 1"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
}
