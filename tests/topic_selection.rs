//! `platoon run --topics / --exclude / --every`: what the recording leaves out, that `info`,
//! the run's summary and `inspect` say so, and that `inspect` does not print metrics the file
//! can no longer give.

mod common;
use common::*;

fn inspect_json(file: &std::path::Path) -> serde_json::Value {
    let o = run(&["inspect", file.to_str().unwrap(), "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn a_recording_without_the_observers_and_with_every_10th_sensor_sample_says_what_it_left_out() {
    let dir = TempDir::new("selection");
    let whole = dir.path("whole.mcap");
    let thin = dir.path("thin.mcap");
    let args = [
        "run",
        "--mode",
        "fused",
        "--duration",
        "6",
        "--followers",
        "2",
    ];
    let o = run(&[&args[..], &["--quiet", "--out", whole.to_str().unwrap()]].concat());
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let o = run(&[
        &args[..],
        &[
            "--out",
            thin.to_str().unwrap(),
            "--exclude",
            "/vehicle/*/observer",
            "--every",
            "/vehicle/*/sensor=10",
        ],
    ]
    .concat());
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(
        said.contains("left out of the recording: /vehicle/0/sensor (all but every 10th), /vehicle/1/observer (all)"),
        "{said}"
    );
    let (whole_topics, thin_topics) = (read_mcap(&whole), read_mcap(&thin));
    assert_eq!(whole_topics["/vehicle/1/sensor"].len(), 6000);
    assert_eq!(thin_topics["/vehicle/1/sensor"].len(), 600);
    // the kept sensor samples are the 1st, 11th, ... of the whole recording's, byte for byte
    let every_10th: Vec<&Vec<u8>> = whole_topics["/vehicle/1/sensor"]
        .iter()
        .step_by(10)
        .collect();
    assert!(thin_topics["/vehicle/1/sensor"].iter().eq(every_10th));
    assert!(thin_topics
        .get("/vehicle/1/observer")
        .is_none_or(Vec::is_empty));
    // the truth and every other stream are whole
    for topic in [
        "/plant/truth",
        "/vehicle/2/control",
        "/vehicle/2/actuation",
        "/platoon/events",
    ] {
        assert!(thin_topics[topic] == whole_topics[topic], "{topic}");
    }
    // info says what is left out
    let o = run(&["info", thin.to_str().unwrap()]);
    assert!(
        String::from_utf8_lossy(&o.stdout)
            .contains("left out:     /vehicle/0/sensor (all but every 10th)"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    // inspect gives (41) back exactly, and says it cannot give (42)
    let (w, t) = (inspect_json(&whole), inspect_json(&thin));
    assert_eq!(w["e_xy_mae_cm"], t["e_xy_mae_cm"]);
    // the per-vehicle errors are the whole recording's; gamma-hat (17) is gone with the observers
    let strip = |v: &serde_json::Value| {
        let mut v = v["details"]["vehicles"].clone();
        for x in v.as_array_mut().unwrap() {
            let x = x.as_object_mut().unwrap();
            assert!(x.remove("max_gamma_hat").is_some() && x.remove("final_gamma_hat").is_some());
        }
        v
    };
    assert_eq!(strip(&w), strip(&t));
    assert!(t["details"]["vehicles"][0]["max_gamma_hat"].is_null());
    assert!(w["details"]["vehicles"][0]["max_gamma_hat"].is_array());
    assert!(w["details"]["observer"].is_object());
    assert!(t["details"]["observer"].is_null());
    let why = t["not_recomputed"].as_array().unwrap();
    assert_eq!(why.len(), 1, "{why:?}");
    assert!(why[0]
        .as_str()
        .unwrap()
        .starts_with("eq. (42) (Table 3) and gamma-hat"));
    assert_eq!(t["thinned"]["/vehicle/1/observer"], 0);
    assert_eq!(t["thinned"]["/vehicle/2/sensor"], 10);
    assert!(w["not_recomputed"].as_array().unwrap().is_empty());
}

#[test]
fn a_thinned_truth_gets_no_recomputed_errors_and_a_pattern_that_takes_nothing_is_bad_input() {
    let dir = TempDir::new("thin-truth");
    let thin = dir.path("thin.mcap");
    // a wildcard does not take the truth: it is thinned only when named (`/plant/*` would take
    // `/plant/disturbance`)
    let o = run(&[
        "run",
        "--mode",
        "fused",
        "--duration",
        "0.5",
        "--every",
        "/plant/t*=10",
        "--out",
        thin.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--every `/plant/t*`: it matches no topic of this recording (/plant/truth and /platoon/events is thinned only when named exactly)"),
        "{}",
        stderr(&o)
    );
    assert!(!thin.exists());
    let o = run(&[
        "run",
        "--mode",
        "fused",
        "--duration",
        "0.5",
        "--every",
        "/plant/truth=10",
        "--quiet",
        "--out",
        thin.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(read_mcap(&thin)["/plant/truth"].len(), 50);
    let t = inspect_json(&thin);
    assert!(t["e_xy_mae_cm"].is_null(), "{}", t["e_xy_mae_cm"]);
    assert!(t["details"]["vehicles"].as_array().unwrap().is_empty());
    assert!(t["not_recomputed"][0]
        .as_str()
        .unwrap()
        .contains("which keeps every 10th message only"));
    let o = run(&["inspect", thin.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(!text.contains("eq. (41)          MAE"), "{text}");
    assert!(text.contains("not recomputed: eq. (41)"), "{text}");
    for bad in [
        ["--exclude", "/vehicle/*/observr"],
        ["--topics", "/nothing"],
    ] {
        let o = run(&[
            "run",
            "--mode",
            "fused",
            "--duration",
            "0.5",
            bad[0],
            bad[1],
            "--out",
            dir.path("bad.mcap").to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(2), "{bad:?}");
        assert!(
            stderr(&o).contains(&format!("{} `{}`: it matches no topic", bad[0], bad[1])),
            "{}",
            stderr(&o)
        );
    }
}
