//! Mesh stability at scale (README, "Long platoons"): `scenarios/mesh-stable.toml` holds 16,
//! 32 and 64 followers for 60 s, is mesh stable from one disturbed vehicle at a time
//! (`platoon::mesh`), and keeps Table 2 at 6 followers; `scenarios/long-platoon.toml` holds
//! too but lets a small error grow on its way to the tail of 64; and the run's own mesh ratio
//! beyond 6 followers follows the disturbance schedule, not the controller.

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

fn worst_run_mesh_ratio(r: &platoon::MetricsReport) -> f64 {
    r.details
        .vehicles
        .iter()
        .filter_map(|v| Some(v.mesh_ratio_x?.max(v.mesh_ratio_y?)))
        .fold(0.0, f64::max)
}

#[test]
fn the_mesh_stable_tuning_holds_16_32_and_64_followers_for_60_s() {
    // The paper's method diverges at 15.9, 5.2 and 4.5 s here. The run's own worst mesh ratio
    // stays above 1 (1.20, 1.14, 1.23 when pinned): see the forcing test below.
    for n in [16, 32, 64] {
        let mut s = shipped("mesh-stable.toml", n);
        s.time.duration = 60.0;
        let r = run_and_measure(&s);
        assert!(
            !r.diverged && r.details.finite,
            "{n}: diverged at step {}",
            r.steps
        );
        assert_eq!(r.steps, 60_000);
        assert!(r.e_xy_mae_cm < 1.0, "{n}: e_xy MAE {} cm", r.e_xy_mae_cm);
        let worst = worst_run_mesh_ratio(&r);
        assert!((1.0..1.4).contains(&worst), "{n}: worst mesh ratio {worst}");
    }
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
fn the_mesh_stable_tuning_keeps_table_2_at_6_followers_and_is_mesh_stable_from_every_source() {
    let paper = run_and_measure(&Scenario::resolve(ScenarioSource::BuiltIn, &[]).unwrap());
    let s = shipped("mesh-stable.toml", 6);
    let r = run_and_measure(&s);
    assert!(!r.diverged);
    // 2.858 cm against 2.863 cm when pinned (-0.2%)
    let rel = r.e_xy_mae_cm / paper.e_xy_mae_cm - 1.0;
    assert!(
        rel.abs() <= 0.10,
        "e_xy MAE {} vs {}",
        r.e_xy_mae_cm,
        paper.e_xy_mae_cm
    );
    let worst = worst_run_mesh_ratio(&r);
    assert!(worst <= 1.0, "worst mesh ratio {worst} (0.92 when pinned)");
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
