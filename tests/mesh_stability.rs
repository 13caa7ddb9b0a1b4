//! Long platoons (docs/studies.md, "Long platoons"): `scenarios/long-platoon.toml` and
//! `scenarios/mesh-stable.toml` hold 16, 32 and 64 followers for 60 s and keep Table 2 at 6
//! followers; mesh-stable.toml is mesh stable from one disturbed vehicle at a time
//! (`platoon::mesh`), long-platoon.toml lets a small error grow on its way to the tail of 64;
//! and the run's own mesh ratio beyond 6 followers follows the disturbance schedule.

use platoon::mesh::{self, Direction};
use platoon::run_and_measure;
use platoon_model::{Scenario, ScenarioSource};

/// A shipped scenario file with `n` followers.
fn shipped(file: &str, n: usize) -> Scenario {
    let path = format!("{}/../scenarios/{file}", env!("CARGO_MANIFEST_DIR"));
    let mut s = Scenario::resolve(ScenarioSource::File(path.into()), &[]).unwrap();
    s.platoon.followers = n;
    s
}

/// Runs a shipped tuning at 16, 32 and 64 followers for 60 s: it holds, its e_xy MAE stays
/// under 1 cm, and the run's worst mesh ratio lies in the band given per length.
fn holds_60_s(file: &str, bands: [(usize, std::ops::Range<f64>); 3]) {
    for (n, band) in bands {
        let mut s = shipped(file, n);
        s.time.duration = 60.0;
        let r = run_and_measure(&s);
        assert!(
            !r.diverged && r.details.finite,
            "{file}, {n}: diverged at step {}",
            r.steps
        );
        assert_eq!(r.steps, 60_000);
        assert!(
            r.e_xy_mae_cm < 1.0,
            "{file}, {n}: e_xy MAE {} cm",
            r.e_xy_mae_cm
        );
        let worst = r.details.worst_mesh_ratio().unwrap_or(0.0);
        assert!(
            band.contains(&worst),
            "{file}, {n}: worst mesh ratio {worst}"
        );
    }
}

/// The 6-follower paper scenario with a shipped tuning keeps Table 2's e_xy MAE within 10%
/// of the paper's method and a worst mesh ratio <= 1; returns the scenario.
fn keeps_table_2(file: &str) -> Scenario {
    let paper = run_and_measure(&Scenario::resolve(ScenarioSource::BuiltIn, &[]).unwrap());
    let s = shipped(file, 6);
    let r = run_and_measure(&s);
    assert!(!r.diverged);
    let rel = r.e_xy_mae_cm / paper.e_xy_mae_cm - 1.0;
    assert!(
        rel.abs() <= 0.10,
        "{file}: e_xy MAE {} vs {}",
        r.e_xy_mae_cm,
        paper.e_xy_mae_cm
    );
    let worst = r.details.worst_mesh_ratio().unwrap_or(0.0);
    assert!(worst <= 1.0, "{file}: worst mesh ratio {worst}");
    s
}

#[test]
fn the_long_platoon_and_mesh_stable_tunings_hold_16_32_and_64_followers_for_60_s() {
    // The paper's method diverges at 15.9, 5.2 and 4.5 s here. The runs' own worst mesh
    // ratios stay above 1 (long-platoon 1.19, 1.14, 1.31; mesh-stable 1.20, 1.14, 1.23 when
    // pinned): see the forcing test below.
    holds_60_s(
        "long-platoon.toml",
        [(16, 1.0..1.3), (32, 1.0..1.3), (64, 1.0..1.45)],
    );
    holds_60_s(
        "mesh-stable.toml",
        [(16, 1.0..1.4), (32, 1.0..1.4), (64, 1.0..1.4)],
    );
}

#[test]
fn the_mesh_stable_tuning_is_mesh_stable_from_one_source_at_16_32_and_64_over_60_s() {
    // One vehicle's disturbances alone (the front, the middle, the tail): the error made at
    // the source and its follower shrinks going away from them, ahead and behind, on both
    // axes (largest ratio 0.73 ahead, 0.006 behind when pinned), and the runs hold 60 s.
    for n in [16, 32, 64] {
        let mut s = shipped("mesh-stable.toml", n);
        s.time.duration = 60.0;
        for p in mesh::propagations(&s, &[1, n / 2, n]).unwrap() {
            assert!(
                p.mesh_stable(),
                "{n} followers, source {}: held {}, ahead {:?}, behind {:?}, gain {:?}",
                p.source,
                p.held(),
                p.worst_ratio(Direction::Ahead),
                p.worst_ratio(Direction::Behind),
                p.gain()
            );
            assert!(p.gain().iter().all(|&g| g < 0.8), "{:?}", p.gain());
        }
    }
}

#[test]
fn the_long_platoon_tuning_lets_a_small_error_grow_towards_the_tail_of_64() {
    // The same measurement on long-platoon.toml (k_theta = 5, k_y = 1.5): the disturbance of
    // follower 1 leaves the tail of 64 with a difference of 8.8 cm on y after 60 s, growing
    // by up to 1.9 per vehicle (its front-to-rear transfer on the turn is 6.0, against 0.77
    // for mesh-stable.toml).
    let mut s = shipped("long-platoon.toml", 64);
    s.time.duration = 60.0;
    let p = mesh::propagation(&s, 1).unwrap();
    assert!(p.held());
    let behind = p.worst_ratio(Direction::Behind)[1].expect("the error reaches the tail");
    assert!(behind > 1.3, "behind on y: {behind}");
    assert!(p.gain()[1] > 2.0, "{:?}", p.gain());
    assert!(!p.mesh_stable());
}

#[test]
fn both_tunings_keep_table_2_at_6_followers_and_mesh_stable_is_mesh_stable_from_every_source() {
    // e_xy MAE 2.816 (long-platoon, -1.6%) and 2.858 cm (mesh-stable, -0.2%) against 2.863;
    // worst mesh ratios 0.95 and 0.92 when pinned
    keeps_table_2("long-platoon.toml");
    let s = keeps_table_2("mesh-stable.toml");
    for p in mesh::propagations(&s, &[1, 2, 3, 4, 5, 6]).unwrap() {
        assert!(p.mesh_stable(), "source {}: {:?}", p.source, p.peaks);
    }
}

#[test]
fn a_runs_mesh_ratio_beyond_6_followers_follows_the_disturbance_schedule() {
    // paper-sim gives follower i the windowed sine 0.5 sin(t) exp(-(t - 10 + 0.1 i)^2): the
    // same window, centred 0.1 s earlier per vehicle, over a sine that does not move, so its
    // size changes with i. delta_y of (7) is l delta_omega,i-1 to first order: over the
    // disturbance window it grows 2.4-fold from follower 7 to 21 (7.7 to 18.5 cm/s when
    // pinned). The peak errors follow it (each 1-4% above its predecessor's), though the same
    // tuning is mesh stable from any one source: a ratio of two responses to two different
    // disturbances is not a propagation. No noise, so the peaks are the disturbances' alone.
    let mut s = shipped("mesh-stable.toml", 32);
    s.time.duration = 13.0;
    s.noise.velocity_ratio = 0.0;
    s.noise.omega_ratio = 0.0;
    let (rows, end) = mesh::forcing(&s);
    assert!(matches!(end, platoon::FusedEnd::Completed { .. }));
    let (first, last) = (&rows[7 - 1], &rows[21 - 1]);
    assert!(
        last.delta[1] > 2.0 * first.delta[1],
        "delta_y {} -> {}",
        first.delta[1],
        last.delta[1]
    );
    for i in 7..=20 {
        let (this, next) = (&rows[i - 1], &rows[i]);
        assert!(
            next.delta[1] > this.delta[1],
            "delta_y of {} over {i}",
            i + 1
        );
        assert!(
            next.error[1] > this.error[1],
            "e_y of {} ({}) over {i} ({})",
            i + 1,
            next.error[1],
            this.error[1]
        );
    }
}
