//! Mixed platoons hold (docs/own-vehicle.md, "Mixed platoons"): a proposed vehicle couples (8)
//! only to a rear neighbour that declares the coupled law in its beacons, and acts as the tail
//! towards one of another law. The real `platoon` binary, fused, 20 s of paper-sim.

mod common;

use common::{metrics, run, stderr, TempDir};

/// The metrics JSON of `platoon run --mode fused FIXTURE` (20 s of paper-sim, no recording).
fn fused(fixture: &str, dir: &TempDir) -> serde_json::Value {
    let scenario = format!(
        "{}/../tests/fixtures/{fixture}.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let json = dir.path(&format!("{fixture}.json"));
    let o = run(&[
        "run",
        "--mode",
        "fused",
        &scenario,
        "--no-record",
        "--quiet",
        "--metrics-json",
        json.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{fixture}: {}", stderr(&o));
    metrics(&json)
}

#[test]
fn regression_mixed_platoons_one_follow_vehicle_among_proposed_ones_no_longer_wrecks_the_platoon() {
    // vehicle 4 coupled the errors of vehicle 5 on `follow` (another law, and errors about a
    // target straight behind): 7 collisions from 3.1 s and a divergence at 5.4 s. Measured
    // after: 0 collisions, smallest gap 0.189 m, e_xy MAE 2.89 cm (2.86 all proposed).
    let dir = TempDir::new("mixed-follow-5");
    let m = fused("mixed-follow-5", &dir);
    assert_eq!(m["end"], "completed", "{m}");
    assert_eq!(m["collisions"], 0);
    assert_eq!(m["steps"], 20_000);
    // the bound, 3.5 cm, is the measured 2.89 plus a fifth: a vehicle pulled by its rear
    // neighbour's errors is metres off
    let mae = m["e_xy_mae_cm"].as_f64().unwrap();
    assert!(mae < 3.5, "e_xy MAE {mae} cm");
}

#[test]
fn mixed_platoons_the_tail_on_follow_and_vehicle_3_on_c3_hold_among_proposed_ones() {
    // measured: tail on follow 0 collisions, gap 0.186 m, 3.04 cm (4 collisions and a
    // divergence at 4.5 s before); vehicle 3 on C3 0 collisions, gap 0.175 m, 2.69 cm (2.84 cm
    // before, when vehicle 2 coupled it)
    let dir = TempDir::new("mixed-others");
    for (fixture, measured) in [("mixed-follow-tail", 3.04), ("mixed-c3-3", 2.69)] {
        let m = fused(fixture, &dir);
        assert_eq!(m["end"], "completed", "{fixture}: {m}");
        assert_eq!(m["collisions"], 0, "{fixture}");
        let mae = m["e_xy_mae_cm"].as_f64().unwrap();
        assert!(mae < 1.2 * measured, "{fixture}: e_xy MAE {mae} cm");
    }
}
