//! `platoon run --split-duration S / --split-size MB`: a recording in parts, each a complete
//! MCAP file that the independent reader accepts on its own, read by `info`, `inspect` and
//! `plot` as the one run it is; a truncated last part is recovered like any file.

mod common;
use common::*;
use std::path::{Path, PathBuf};

/// The parts `NAME_0.mcap`, `NAME_1.mcap`, ... of `base` (`NAME.mcap`) that exist.
fn parts_of(base: &Path) -> Vec<PathBuf> {
    let stem = base.file_stem().unwrap().to_str().unwrap().to_string();
    (0..)
        .map(|k| base.with_file_name(format!("{stem}_{k}.mcap")))
        .take_while(|p| p.is_file())
        .collect()
}

/// Every message of the parts in order, per topic (each part through the independent reader).
fn read_parts(parts: &[PathBuf]) -> std::collections::BTreeMap<String, Vec<Vec<u8>>> {
    let mut all: std::collections::BTreeMap<String, Vec<Vec<u8>>> = Default::default();
    for p in parts {
        for (topic, mut messages) in read_mcap(p) {
            all.entry(topic).or_default().append(&mut messages);
        }
    }
    all
}

fn inspect_json(file: &Path) -> serde_json::Value {
    let o = run(&["inspect", file.to_str().unwrap(), "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    serde_json::from_slice(&o.stdout).unwrap()
}

/// 200 s of the paper scenario at 10 ms with 2 followers: 20,000 steps, quick to record.
const RUN: [&str; 10] = [
    "run",
    "--mode",
    "fused",
    "--duration",
    "200",
    "--dt",
    "0.01",
    "--followers",
    "2",
    "--quiet",
];

#[test]
fn a_200_s_run_split_every_50_s_writes_4_complete_files_that_read_back_as_the_unsplit_run() {
    let dir = TempDir::new("split-duration");
    let whole = dir.path("whole.mcap");
    let split = dir.path("split.mcap");
    let o = run(&[&RUN[..], &["--out", whole.to_str().unwrap()]].concat());
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let o = run(&[
        &RUN[..],
        &["--out", split.to_str().unwrap(), "--split-duration", "50"],
    ]
    .concat());
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        !split.exists(),
        "a split recording has no file of its own name"
    );
    let parts = parts_of(&split);
    assert_eq!(parts.len(), 4, "{parts:?}");
    // each part is a complete, indexed recording on its own, of 5,000 steps
    for (k, p) in parts.iter().enumerate() {
        let o = run(&["info", p.to_str().unwrap(), "--json"]);
        assert_eq!(o.status.code(), Some(0), "{}: {}", p.display(), stderr(&o));
        let one: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(one["scan"]["finished"], true, "{}", p.display());
        assert_eq!(one["parts"].as_array().map(Vec::len), Some(4));
        let part = read_mcap(p);
        let truth = json_of(&part, "/plant/truth");
        assert_eq!(truth.len(), 5000, "{}", p.display());
        assert_eq!(truth[0]["step"], 5000 * k as u64, "{}", p.display());
    }
    // together they hold the unsplit recording's messages, byte for byte
    let (w, s) = (read_mcap(&whole), read_parts(&parts));
    assert_eq!(data_topics(&w), data_topics(&s));
    assert_eq!(w["/platoon/events"], s["/platoon/events"]);
    // info sums them up as one run; inspect and plot read them as one run
    let o = run(&["info", split.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("steps:        20000"), "{text}");
    assert!(text.contains("parts:        4 files"), "{text}");
    let (a, b) = (inspect_json(&whole), inspect_json(&parts[2]));
    for key in [
        "e_xy_mae_cm",
        "e_theta_mae_deg",
        "e_xy_rmse_cm",
        "min_gap_m",
        "details",
        "steps",
    ] {
        assert_eq!(a[key], b[key], "{key}");
    }
    let figures = dir.path("figures");
    let o = run(&[
        "plot",
        split.to_str().unwrap(),
        "--out",
        figures.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

#[test]
fn a_lockstep_run_split_by_size_ends_each_part_past_the_size_and_loses_no_step() {
    let dir = TempDir::new("split-size");
    let out = dir.path("run.mcap");
    let o = run(&[
        "run",
        "--duration",
        "3",
        "--followers",
        "2",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
        "--split-size",
        "1",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let parts = parts_of(&out);
    assert!(parts.len() >= 2, "{parts:?}");
    for p in &parts[..parts.len() - 1] {
        let bytes = std::fs::metadata(p).unwrap().len();
        // a part ends at the first step after its file reached 1 MB: past it by less than a
        // compressed chunk (about 1 MiB before compression) and the summary
        assert!(
            (1_000_000..2_500_000).contains(&bytes),
            "{}: {bytes}",
            p.display()
        );
    }
    let all = read_parts(&parts);
    let steps: Vec<u64> = json_of(&all, "/plant/truth")
        .iter()
        .map(|t| t["step"].as_u64().unwrap())
        .collect();
    assert_eq!(steps, (0..3000).collect::<Vec<_>>());
    assert_eq!(inspect_json(&out)["steps"], 3000);
}

#[test]
fn a_truncated_last_part_is_recovered_and_the_parts_before_it_stay_whole() {
    let dir = TempDir::new("split-recover");
    let out = dir.path("run.mcap");
    let o = run(&[
        &RUN[..],
        &["--out", out.to_str().unwrap(), "--split-duration", "100"],
    ]
    .concat());
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let parts = parts_of(&out);
    assert_eq!(parts.len(), 2);
    // the last part cut in the middle, as a killed writer's disk would leave it
    let last = &parts[1];
    let bytes = std::fs::read(last).unwrap();
    std::fs::write(last, &bytes[..bytes.len() / 2]).unwrap();
    let o = run(&["info", out.to_str().unwrap()]);
    assert_eq!(
        o.status.code(),
        Some(1),
        "a truncated part is said: {}",
        stderr(&o)
    );
    let fixed = dir.path("fixed_1.mcap");
    let o = run(&[
        "recover",
        last.to_str().unwrap(),
        "--out",
        fixed.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let o = run(&["info", fixed.to_str().unwrap(), "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let info: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(info["scan"]["finished"], true);
    let truth = json_of(&read_mcap(&fixed), "/plant/truth");
    assert!(!truth.is_empty());
    assert_eq!(
        truth[0]["step"], 10_000,
        "the part starts where the first ended"
    );
    // the first part is untouched and whole
    assert_eq!(json_of(&read_mcap(&parts[0]), "/plant/truth").len(), 10_000);
}

#[test]
fn split_values_that_mean_nothing_exit_2_naming_the_flag() {
    let dir = TempDir::new("split-bad");
    let out = dir.path("run.mcap");
    for (flag, value) in [
        ("--split-size", "0"),
        ("--split-size", "-3"),
        ("--split-size", "1.5"),
        ("--split-duration", "0"),
        ("--split-duration", "-1"),
        ("--split-duration", "inf"),
        ("--split-duration", "soon"),
    ] {
        let arg = format!("{flag}={value}");
        let o = run(&["run", "--out", out.to_str().unwrap(), &arg]);
        assert_eq!(o.status.code(), Some(2), "{flag} {value}");
        let e = stderr(&o);
        assert!(e.contains(flag) && e.contains(value), "{flag} {value}: {e}");
        assert!(
            parts_of(&out).is_empty() && !out.exists(),
            "nothing written"
        );
    }
    let o = run(&["run", "--no-record", "--split-duration", "5"]);
    assert_eq!(o.status.code(), Some(2), "--split-* without a recording");
}
