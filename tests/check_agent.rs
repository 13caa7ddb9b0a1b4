//! `platoon check-agent`, the conformance kit for a vehicle program of one's own, at process
//! level: the shipped Python vehicles pass every check and exit 0; each way a user's vehicle
//! breaks (an exception, a misspelled field, one slow step, a control for another vehicle, NaN,
//! a program that never exits, a script that is not there) fails the check that names it, with
//! exit status 1, and leaves nothing behind. The runs are short (2 s, 2,000 steps), so the closed
//! loop, still in the start's transient, is judged with `--max-error-cm 40`.

mod common;

use common::*;
use std::path::Path;

/// What `platoon check-agent --duration 2 --json ARGS COMMAND` said, with `PLATOON_TEST_HOOK`
/// set to `hook`.
struct Checked {
    code: Option<i32>,
    report: serde_json::Value,
    stderr: String,
}

impl Checked {
    /// The check named `name`.
    fn check(&self, name: &str) -> &serde_json::Value {
        self.report["checks"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["check"] == name)
            .unwrap_or_else(|| panic!("no check {name:?} in {}", self.report))
    }

    fn passed(&self, name: &str) -> bool {
        self.check(name)["passed"].as_bool().unwrap()
    }

    /// The checks that failed, by name.
    fn failed(&self) -> Vec<String> {
        self.report["checks"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|c| c["passed"] == false)
            .map(|c| c["check"].as_str().unwrap().to_string())
            .collect()
    }

    /// The `why` of check `name`, which must have failed.
    fn why(&self, name: &str) -> String {
        let c = self.check(name);
        assert_eq!(c["passed"], false, "{c}");
        c["why"].as_str().unwrap().to_string()
    }
}

fn check_agent(command: &str, args: &[&str], hook: Option<&str>) -> Checked {
    let mut cmd = platoon();
    cmd.args(["check-agent", "--duration", "2", "--json"]);
    if !args.contains(&"--max-error-cm") {
        cmd.args(["--max-error-cm", "40"]);
    }
    cmd.args(args)
        .arg(command)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped());
    if let Some(h) = hook {
        cmd.env("PLATOON_TEST_HOOK", h);
    }
    let child = cmd.spawn().unwrap();
    let pid = child.id();
    let o = child.wait_with_output().unwrap();
    assert!(leftovers_of(pid).is_empty(), "{:?}", leftovers_of(pid));
    let stdout = String::from_utf8_lossy(&o.stdout).to_string();
    let report = serde_json::from_str(&stdout)
        .unwrap_or_else(|e| panic!("{e}: stdout {stdout:?}, stderr {}", stderr(&o)));
    Checked {
        code: o.status.code(),
        report,
        stderr: stderr(&o),
    }
}

/// The command line of the Python vehicle `script`.
fn python(script: &Path) -> String {
    format!("'{}' '{}'", python_with_agent().display(), script.display())
}

/// examples/minimal.py with its `step` wrapped: `body` runs first in each step (`sensor` in
/// scope), as `DIR/NAME.py`; `after_run` follows `pa.run(...)`.
fn minimal_with(dir: &TempDir, name: &str, body: &str, after_run: &str) -> String {
    let script = dir.path(&format!("{name}.py"));
    let minimal = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../examples/minimal.py"
    ))
    .unwrap();
    let wrapped = minimal.replace(
        "\npa.run(step)\n",
        &format!(
            "\n\ndef wrapped(sensor, predecessor, rear):\n{body}\n    \
             return step(sensor, predecessor, rear)\n\n\npa.run(wrapped)\n{after_run}\n"
        ),
    );
    assert_ne!(
        wrapped, minimal,
        "examples/minimal.py ends with `pa.run(step)`"
    );
    std::fs::write(&script, wrapped).unwrap();
    python(&script)
}

fn built_in() -> String {
    format!("'{}' __vehicle-agent", env!("CARGO_BIN_EXE_platoon"))
}

const PROTOCOL: [&str; 6] = [
    "joins in time",
    "answers every step",
    "ids and steps",
    "finite values",
    "beacon consistent with its sensor",
    "clean exit",
];

#[test]
fn the_shipped_python_vehicles_pass_every_check_and_exit_0() {
    for example in ["c3", "follow", "proportional", "minimal"] {
        let script = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../examples"))
            .join(format!("{example}.py"));
        let c = check_agent(&python(&script), &[], None);
        assert_eq!(c.failed(), Vec::<String>::new(), "{example}: {}", c.report);
        assert_eq!(c.code, Some(0), "{example}: {}", c.stderr);
        assert_eq!(c.report["passed"], true);
        assert_eq!(c.report["vehicle"], 3);
        // six protocol checks and five closed-loop cases, each measured
        let checks = c.report["checks"].as_array().unwrap();
        assert_eq!(checks.len(), 11, "{}", c.report);
        for name in PROTOCOL {
            assert_eq!(c.check(name)["kind"], "protocol");
        }
        assert_eq!(
            c.check("answers every step")["measured"],
            "10000 of 10000 steps answered in time"
        );
        for closed in checks.iter().filter(|c| c["kind"] == "closed_loop") {
            let m = closed["measured"].as_str().unwrap();
            assert!(
                m.starts_with("e_xy MAE ") && m.ends_with(" 0 collisions"),
                "{m}"
            );
        }
    }
}

#[test]
fn the_built_in_vehicle_passes_and_its_beacons_agree_with_3_to_rounding() {
    let c = check_agent(&built_in(), &[], None);
    assert_eq!(c.failed(), Vec::<String>::new(), "{}", c.report);
    assert_eq!(c.code, Some(0));
    // it declares the coupled law, so its errors are recomputed from its sensor samples
    let m = c.check("beacon consistent with its sensor")["measured"]
        .as_str()
        .unwrap()
        .to_string();
    assert!(
        m.contains("(3) within") && m.contains("tolerance 1e-6 m"),
        "{m}"
    );
}

#[test]
fn a_closed_loop_bound_it_misses_fails_those_checks_and_no_protocol_check() {
    let c = check_agent(&built_in(), &["--max-error-cm", "0.5"], None);
    assert_eq!(c.code, Some(1));
    let failed = c.failed();
    assert_eq!(failed.len(), 5, "{failed:?}");
    for name in PROTOCOL {
        assert!(c.passed(name), "{name}: {}", c.check(name));
    }
    assert!(
        c.why("paper's curves, proposed neighbours")
            .contains("above --max-error-cm 0.5"),
        "{}",
        c.report
    );
}

#[test]
fn a_python_exception_fails_answers_every_step_and_names_it() {
    let dir = TempDir::new("ck-raise");
    let cmd = minimal_with(
        &dir,
        "raises",
        "    if sensor.step == 100:\n        raise RuntimeError('my controller broke')",
        "",
    );
    let c = check_agent(&cmd, &[], None);
    assert_eq!(c.code, Some(1), "{}", c.stderr);
    let why = c.why("answers every step");
    assert!(why.contains("at step 100"), "{why}");
    assert!(why.contains("my controller broke"), "{why}");
    assert!(!c.passed("clean exit"), "{}", c.report);
    let tail = c.report["stderr_tail"].as_array().unwrap();
    assert!(
        tail.iter()
            .any(|l| l.as_str().unwrap().contains("RuntimeError")),
        "{tail:?}"
    );
    assert!(c.stderr.contains("answers every step"), "{}", c.stderr);
    // the traceback is in the report once, not echoed from each of the five runs
    assert!(!c.stderr.contains("[external-agent 3]"), "{}", c.stderr);
}

#[test]
fn a_misspelled_control_field_fails_with_the_field_named() {
    let dir = TempDir::new("ck-typo");
    let cmd = minimal_with(
        &dir,
        "typo",
        "    if sensor.step == 100:\n        return pa.Control(u=0.0, omga=1.0)",
        "",
    );
    let c = check_agent(&cmd, &[], None);
    assert_eq!(c.code, Some(1));
    let why = c.why("answers every step");
    assert!(why.contains("at step 100") && why.contains("omga"), "{why}");
}

#[test]
fn one_step_past_the_step_timeout_fails_answers_every_step() {
    let dir = TempDir::new("ck-slow");
    let cmd = minimal_with(
        &dir,
        "slow",
        "    if sensor.step == 100:\n        import time\n        time.sleep(1.0)",
        "",
    );
    let c = check_agent(&cmd, &["--set", "degraded.step_timeout=0.3"], None);
    assert_eq!(c.code, Some(1));
    let why = c.why("answers every step");
    assert!(
        why.contains("at step 100") && why.contains("degraded.step_timeout"),
        "{why}"
    );
}

#[test]
fn a_control_for_another_vehicle_fails_ids_and_steps() {
    let c = check_agent(&built_in(), &[], Some("wrong-vehicle:3:100"));
    assert_eq!(c.code, Some(1));
    let why = c.why("ids and steps");
    assert!(why.contains("at step 100"), "{why}");
    assert!(c.passed("finite values"), "{}", c.report);
}

#[test]
fn a_nan_control_fails_finite_values_at_its_step() {
    let c = check_agent(&built_in(), &[], Some("nan-from:3:100"));
    assert_eq!(c.code, Some(1));
    let why = c.why("finite values");
    assert!(why.contains("at step 100"), "{why}");
    assert!(c.passed("ids and steps"), "{}", c.report);
}

#[test]
fn a_program_that_does_not_exit_after_the_stop_fails_clean_exit() {
    let dir = TempDir::new("ck-linger");
    let cmd = minimal_with(&dir, "lingers", "", "import time\ntime.sleep(30)");
    let c = check_agent(&cmd, &[], None);
    assert_eq!(c.code, Some(1));
    assert_eq!(c.failed(), vec!["clean exit".to_string()], "{}", c.report);
    let why = c.why("clean exit");
    assert!(why.contains("did not exit within 2 s of the Stop"), "{why}");
    assert!(why.contains("SIGTERM") || why.contains("SIGKILL"), "{why}");
}

#[test]
fn a_script_that_is_not_there_fails_joins_in_time_and_every_other_check() {
    let dir = TempDir::new("ck-missing");
    let c = check_agent(&python(&dir.path("nope.py")), &[], None);
    assert_eq!(c.code, Some(1));
    let why = c.why("joins in time");
    assert!(why.contains("nope.py"), "{why}");
    assert_eq!(c.failed().len(), 11, "{}", c.report);
}
