//! `platoon sweep`: the grid, its outputs (CSV, JSON, summary, plots), bad specs, and that a
//! sweep's rows are the runs `platoon run --mode fused` makes of the same points.

use std::path::Path;

mod common;
use common::{run as platoon, stderr, TempDir};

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
