//! The `platoon` command as a user meets it: bad input exits 2 with a message that names the
//! file, the key and what was expected, and writes nothing; good input runs and reports.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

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

#[test]
fn a_short_fused_run_writes_the_metrics_json_contract() {
    let dir = TempDir::new("run");
    let out = dir.path("m.json");
    let o = platoon(&[
        "run",
        "--mode",
        "fused",
        "--duration",
        "2",
        "--followers",
        "3",
        "--seed",
        "7",
        "--metrics-json",
        out.to_str().unwrap(),
        "--no-record",
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(o.stdout.is_empty(), "--quiet printed");
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    for key in [
        "controller",
        "mode",
        "followers",
        "steps",
        "dt",
        "look_ahead",
        "e_xy_mae_cm",
        "e_theta_mae_deg",
        "e_xy_rmse_cm",
        "e_theta_rmse_deg",
        "wall_s",
        "steps_per_s",
        "deadline_misses",
        "events",
    ] {
        assert!(m.get(key).is_some(), "metrics JSON lacks `{key}`");
    }
    assert_eq!(m["controller"], "proposed");
    assert_eq!(m["mode"], "fused");
    assert_eq!(m["followers"], 3);
    assert_eq!(m["steps"], 2000);
    assert_eq!(m["seed"], 7);
    assert!(m["e_xy_mae_cm"].as_f64().unwrap() > 0.0);
}

#[test]
fn the_readable_table_shows_ours_next_to_the_paper() {
    let o = platoon(&["run", "--duration", "1", "--no-record"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(
        table.contains("e_xy [cm]") && table.contains("paper:"),
        "{table}"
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
