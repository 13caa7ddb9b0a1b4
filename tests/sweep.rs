//! `platoon sweep`: the grid, its outputs (CSV, JSON, summary, plots), bad specs, that a
//! sweep's rows are the runs `platoon run --mode fused` makes of the same points, and sweeps of
//! a program of one's own (`--agent`: lockstep runs of processes) that equal the sweep of the
//! built-in vehicle.

use std::path::Path;

mod common;
use common::{
    assert_valid_recording, minimal_raising_at, python_with_agent, run as platoon, stderr, TempDir,
};

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

#[test]
fn a_sweep_writes_one_row_per_run_a_summary_and_a_plot_per_metric() {
    let dir = TempDir::new("grid");
    let out = dir.0.join("out");
    let o = platoon(&[
        "sweep",
        "--duration",
        "1",
        "--vary",
        "v2v.delay=0:0.004:0.002",
        "--vary",
        "fault=none;v2v:3@0.5+0.2,loss=0.5",
        "--controllers",
        "proposed,c3",
        "--seeds",
        "1..2",
        "--jobs",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // 3 delays x 2 faults x 2 controllers x 2 seeds
    let v = json(&out.join("sweep.json"));
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 24);
    assert_eq!(
        v["sweep"]["keys"],
        serde_json::json!(["v2v.delay", "fault"])
    );
    // grid order: varied keys outermost, then the controllers, then the seeds
    assert_eq!(rows[0]["params"]["v2v.delay"], "0.0");
    assert_eq!(rows[0]["params"]["fault"], "none");
    assert_eq!(rows[1]["seed"], 2);
    assert_eq!(rows[2]["controller"], "c3");
    assert_eq!(rows[4]["params"]["fault"], "v2v:3@0.5+0.2,loss=0.5");
    assert_eq!(rows[8]["params"]["v2v.delay"], "0.002");
    for r in rows {
        assert_eq!(r["diverged"], false, "{r}");
        assert!(r["e_xy_mae_cm"].as_f64().unwrap() > 0.0);
        assert!(r["e_xy_mae_cm_from_5s"].is_number());
    }
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    assert_eq!(csv.lines().count(), 25);
    assert!(csv.starts_with("run,controller,seed,v2v.delay,fault,diverged,"));
    let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(md.starts_with("Sweep of `paper-sim`: 24 runs"), "{md}");
    for f in [
        "e_xy_mae_cm",
        "e_theta_mae_deg",
        "e_xy_rmse_cm",
        "e_theta_rmse_deg",
        "e_xy_mae_cm_from_5s",
        "diverged",
    ] {
        let png = std::fs::read(out.join(format!("{f}.png"))).unwrap();
        assert!(png.starts_with(b"\x89PNG\r\n\x1a\n"), "{f}");
    }

    // a row is the fused run of its point: proposed, seed 2, delay 2 ms, with the fault
    let m = dir.0.join("m.json");
    let o = platoon(&[
        "run",
        "--mode",
        "fused",
        "--no-record",
        "--duration",
        "1",
        "--seed",
        "2",
        "--set",
        "v2v.delay=0.002",
        "--fault",
        "v2v:3@0.5+0.2,loss=0.5",
        "--metrics-json",
        m.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let run = json(&m);
    let row = &rows[13];
    assert_eq!(
        (
            &row["controller"],
            &row["seed"],
            &row["params"]["v2v.delay"]
        ),
        (
            &serde_json::json!("proposed"),
            &serde_json::json!(2),
            &serde_json::json!("0.002")
        )
    );
    for k in [
        "e_xy_mae_cm",
        "e_theta_mae_deg",
        "e_xy_rmse_cm",
        "e_theta_rmse_deg",
    ] {
        assert_eq!(row[k], run[k], "{k}");
    }

    // a second sweep into the same directory replaces what platoon wrote
    let o = platoon(&[
        "sweep",
        "--duration",
        "0.1",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        json(&out.join("sweep.json"))["rows"]
            .as_array()
            .unwrap()
            .len(),
        1
    );
}

#[test]
fn a_bad_sweep_spec_exits_2_names_the_part_and_runs_nothing() {
    let dir = TempDir::new("bad");
    let out = dir.0.join("out");
    let o_s = out.to_str().unwrap();
    for (args, needle) in [
        (
            vec!["--vary", "time.dt"],
            "--vary `time.dt`: expected `KEY=V1,V2,...`",
        ),
        (
            vec!["--vary", "time.dt=0:0.01:0"],
            "STEP: expected a number > 0",
        ),
        (
            vec!["--vary", "time.dt=0.01:0.001:0.001"],
            "STOP: expected a number >= START",
        ),
        (vec!["--vary", "time.dtt=0.001"], "unknown key `time.dtt`"),
        (
            vec!["--vary", "time.dt=0.003"],
            "key `time.dt`: expected a control period that divides",
        ),
        (
            vec!["--vary", "fault=kill:9@1"],
            "fault `kill:9@1`: vehicle",
        ),
        (vec!["--vary", "fault=boom:1@1"], "fault `boom:1@1`"),
        (vec!["--vary", "x.y=1", "--vary", "x.y=2"], "varied twice"),
        (
            vec!["--seeds", "5..2"],
            "--seeds `5..2`: B: expected a seed >= A (5)",
        ),
        (vec!["--controllers", "pid"], "unknown controller `pid`"),
        (vec!["--jobs", "0"], "--jobs 0"),
    ] {
        let mut all = vec!["sweep", "--duration", "0.1", "--out", o_s];
        all.extend(args.iter());
        let o = platoon(&all);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: `{needle}` not in {err}");
        assert!(!out.join("sweep.csv").exists(), "{args:?} wrote");
    }
}

/// `sweep.csv` without its last column, `wall_s`.
fn without_wall_times(csv: &str) -> String {
    csv.lines()
        .map(|l| &l[..l.rfind(',').unwrap()])
        .collect::<Vec<_>>()
        .join("\n")
}

/// `sweep.json` with every row's `wall_s` set to 0.
fn json_without_wall_times(p: &Path) -> serde_json::Value {
    let mut v = json(p);
    for r in v["rows"].as_array_mut().unwrap() {
        r["wall_s"] = serde_json::json!(0.0);
    }
    v
}

#[test]
fn a_sweep_run_as_four_parts_and_merged_equals_the_whole_sweep_but_for_wall_times() {
    let dir = TempDir::new("shards");
    let out = |name: &str| dir.0.join(name).to_str().unwrap().to_string();
    let grid = [
        "sweep",
        "--duration",
        "0.5",
        "--controllers",
        "proposed,c2,c3",
        "--seeds",
        "1..8",
        "--jobs",
        "2",
        "--quiet",
    ];
    let sweep = |extra: &[&str]| {
        let mut args = grid.to_vec();
        args.extend(extra);
        platoon(&args)
    };
    // --list numbers the 24 runs in grid order: the controllers, then the seeds
    let o = sweep(&["--list"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let list = String::from_utf8(o.stdout).unwrap();
    let lines: Vec<&str> = list.lines().collect();
    assert_eq!(lines.len(), 25, "{list}");
    assert_eq!(lines[0], "run\tcontroller\tseed");
    assert_eq!(lines[1], "0\tproposed\t1");
    assert_eq!(lines[10], "9\tc2\t2");
    assert_eq!(lines[24], "23\tc3\t8");
    let o = sweep(&["--out", &out("whole")]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mut parts = Vec::new();
    for (i, runs) in ["0..5", "6..11", "12..17", "18..23"].iter().enumerate() {
        let part = out(&format!("part{i}"));
        let o = sweep(&["--runs", runs, "--out", &part]);
        assert!(o.status.success(), "{runs}: {}", stderr(&o));
        assert_eq!(
            json(&dir.0.join(format!("part{i}/sweep.json")))["rows"]
                .as_array()
                .unwrap()
                .len(),
            6
        );
        parts.push(part);
    }
    let mut merge = vec!["sweep", "merge"];
    merge.extend(parts.iter().map(String::as_str).rev()); // in any order
    let merged = out("merged");
    merge.extend(["--out", &merged, "--quiet"]);
    let o = platoon(&merge);
    assert!(o.status.success(), "{}", stderr(&o));
    let file = |d: &str, f: &str| dir.0.join(d).join(f);
    let whole_csv = std::fs::read_to_string(file("whole", "sweep.csv")).unwrap();
    let merged_csv = std::fs::read_to_string(file("merged", "sweep.csv")).unwrap();
    assert!(whole_csv.lines().next().unwrap().ends_with(",wall_s"));
    assert_eq!(
        without_wall_times(&merged_csv),
        without_wall_times(&whole_csv)
    );
    assert_eq!(
        json_without_wall_times(&file("merged", "sweep.json")),
        json_without_wall_times(&file("whole", "sweep.json"))
    );
    // the summary and the plots have no wall time: the same bytes
    for f in ["summary.md", "e_xy_mae_cm.png", "diverged.png"] {
        assert!(
            std::fs::read(file("merged", f)).unwrap() == std::fs::read(file("whole", f)).unwrap(),
            "{f}"
        );
    }
    // --shard I/N takes every N-th run: the 4 shards merge to the same sweep
    let mut shards = Vec::new();
    for i in 0..4 {
        let shard = out(&format!("shard{i}"));
        let o = sweep(&["--shard", &format!("{i}/4"), "--out", &shard]);
        assert!(o.status.success(), "{}", stderr(&o));
        shards.push(shard);
    }
    let mut merge = vec!["sweep", "merge"];
    merge.extend(shards.iter().map(String::as_str));
    let from_shards = out("from-shards");
    merge.extend(["--out", &from_shards, "--quiet"]);
    let o = platoon(&merge);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        json_without_wall_times(&file("from-shards", "sweep.json")),
        json_without_wall_times(&file("whole", "sweep.json"))
    );

    // parts of another grid, a missing part and a part given twice are refused, naming why,
    // and write nothing
    let o = platoon(&[
        "sweep",
        "--duration",
        "0.5",
        "--controllers",
        "proposed,c2,c3",
        "--seeds",
        "1..9",
        "--runs",
        "6..11",
        "--quiet",
        "--out",
        &out("other"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let other = out("other");
    for (given, expected) in [
        (
            vec![
                parts[0].as_str(),
                other.as_str(),
                parts[2].as_str(),
                parts[3].as_str(),
            ],
            "are parts of different grids: --seeds `1..8` against `1..9`",
        ),
        (
            vec![parts[0].as_str(), parts[1].as_str(), parts[2].as_str()],
            "the parts miss 6 of the grid's 24 runs: 18, 19, 20, 21, 22, 23",
        ),
        (
            vec![
                parts[0].as_str(),
                parts[1].as_str(),
                parts[1].as_str(),
                parts[2].as_str(),
            ],
            "run 6 is in",
        ),
    ] {
        let refused = out("refused");
        let mut merge = vec!["sweep", "merge"];
        merge.extend(&given);
        merge.extend(["--out", &refused]);
        let o = platoon(&merge);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains(expected), "{}", stderr(&o));
        assert!(!dir.0.join("refused").exists());
    }
    // a part beyond the grid exits 2 before running anything
    let o = sweep(&["--runs", "20..24", "--out", &out("beyond")]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--runs `20..24`: B: the grid has runs 0 to 23"),
        "{}",
        stderr(&o)
    );
    assert!(!dir.0.join("beyond").exists());
}

/// `--agent 3=...` with the Python package's `examples/follow.py` as `PY` would run it.
fn python_follower() -> String {
    format!(
        "3='{}' '{}/../examples/follow.py'",
        python_with_agent().display(),
        env!("CARGO_MANIFEST_DIR")
    )
}

/// The rows of `sweep.csv` as (header, cells) per row.
fn csv_rows(p: &Path) -> Vec<Vec<(String, String)>> {
    let text = std::fs::read_to_string(p).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines
        .map(|l| {
            header
                .iter()
                .cloned()
                .zip(l.split(',').map(String::from))
                .collect()
        })
        .collect()
}

#[test]
fn a_sweep_of_your_own_vehicle_equals_the_sweep_of_the_built_in_one_but_for_wall_times() {
    let dir = TempDir::new("own-vehicle");
    let own = dir.path("own");
    let agent = python_follower();
    let o = platoon(&[
        "sweep",
        "--agent",
        &agent,
        "--seeds",
        "1..2",
        "--set",
        "time.duration=2",
        "--jobs",
        "2",
        "--out",
        own.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("lockstep runs of processes"),
        "{}",
        stderr(&o)
    );
    let file = dir.path("follow-3.toml");
    std::fs::write(&file, "[[vehicles]]\nid = 3\ncontroller = \"follow\"\n").unwrap();
    let built_in = dir.path("built-in");
    let o = platoon(&[
        "sweep",
        file.to_str().unwrap(),
        "--seeds",
        "1..2",
        "--set",
        "time.duration=2",
        "--out",
        built_in.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (a, b) = (
        csv_rows(&own.join("sweep.csv")),
        csv_rows(&built_in.join("sweep.csv")),
    );
    assert_eq!(a.len(), 2);
    assert_eq!(a.len(), b.len());
    for (ra, rb) in a.iter().zip(&b) {
        assert_eq!(ra.len(), rb.len());
        for ((k, x), (kb, y)) in ra.iter().zip(rb) {
            assert_eq!(k, kb);
            if k.starts_with("wall") {
                continue;
            }
            match (x.parse::<f64>(), y.parse::<f64>()) {
                (Ok(x), Ok(y)) => assert!(
                    (x - y).abs() <= 1e-6 * (1.0 + y.abs()),
                    "{k}: {x} (own) vs {y} (built-in)"
                ),
                _ => assert_eq!(x, y, "{k}"),
            }
        }
    }
    // the row of seed 2 is the single `platoon run` of its point
    let m = dir.path("m.json");
    let o = platoon(&[
        "run",
        "--no-record",
        "--agent",
        &agent,
        "--seed",
        "2",
        "--set",
        "time.duration=2",
        "--metrics-json",
        m.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (run, rows) = (json(&m), json(&own.join("sweep.json")));
    let row = &rows["rows"][1];
    assert_eq!(row["seed"], 2);
    for k in [
        "e_xy_mae_cm",
        "e_theta_mae_deg",
        "e_xy_rmse_cm",
        "e_theta_rmse_deg",
        "min_gap_m",
    ] {
        assert_eq!(row[k], run[k], "{k}");
    }
}

#[test]
fn a_sweep_that_keeps_its_recordings_leaves_one_readable_mcap_per_run() {
    let dir = TempDir::new("keep-recordings");
    let out = dir.path("out");
    let agent = python_follower();
    let o = platoon(&[
        "sweep",
        "--agent",
        &agent,
        "--seeds",
        "1..2",
        "--duration",
        "2",
        "--keep-recordings",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mut kept: Vec<String> = std::fs::read_dir(out.join("recordings"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    kept.sort();
    assert_eq!(kept, ["run-0.mcap", "run-1.mcap"]);
    for k in &kept {
        assert_valid_recording(&out.join("recordings").join(k));
    }
}

#[test]
fn a_sweep_with_an_agent_of_a_vehicle_the_platoon_lacks_or_that_never_joins_exits_2_naming_it() {
    let dir = TempDir::new("bad-agent");
    let out = dir.path("out");
    let o = platoon(&[
        "sweep",
        "--agent",
        "9=sh",
        "--seeds",
        "1..2",
        "--duration",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--agent `9=sh`: key `agents[0].vehicle`")
            && stderr(&o).contains("got 9"),
        "{}",
        stderr(&o)
    );
    assert!(!out.join("sweep.csv").exists());
    // a program that exits before it joins: the run and the vehicle are named
    let o = platoon(&[
        "sweep",
        "--agent",
        "3=sh -c 'echo no such controller >&2; exit 4'",
        "--seeds",
        "1..2",
        "--duration",
        "2",
        "--jobs",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains(
            "platoon sweep: run 0 (proposed, seed 1): the platoon did not start: vehicle 3"
        ) && err.contains("no such controller"),
        "{err}"
    );
    assert!(!out.join("sweep.csv").exists());
}

#[test]
fn a_run_whose_program_fails_midway_is_a_row_that_counts_it_and_is_named_on_stderr() {
    let dir = TempDir::new("agent-fails");
    let agent = minimal_raising_at(&dir, 1000, "broke at step 1000");
    let out = dir.path("out");
    let o = platoon(&[
        "sweep",
        "--agent",
        &agent,
        "--seeds",
        "1..2",
        "--duration",
        "2",
        common::NO_STEP_TIMEOUT[0],
        common::NO_STEP_TIMEOUT[1],
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows = csv_rows(&out.join("sweep.csv"));
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r[5], ("unscheduled".into(), "1".into()), "{r:?}");
        assert!(
            stderr(&o).contains(&format!(
                "platoon sweep: a fault nobody scheduled: run {i}: vehicle 3 at step 1000"
            )),
            "{}",
            stderr(&o)
        );
    }
    assert_eq!(json(&out.join("sweep.json"))["rows"][1]["unscheduled"], 1);
}
