use super::*;
use platoon_model::ScenarioSource;

fn scenario(sets: &[&str]) -> Scenario {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Scenario::resolve(ScenarioSource::BuiltIn, &sets).expect("valid overrides")
}

fn hand_made(source: usize, x: &[f64], y: &[f64]) -> Propagation {
    Propagation {
        source,
        peaks: x.iter().zip(y).map(|(&x, &y)| [x, y]).collect(),
        disturbed: FusedEnd::Completed { steps: 1 },
        undisturbed: FusedEnd::Completed { steps: 1 },
    }
}

#[test]
fn forced_gain_and_ratios_of_a_hand_made_response() {
    // Source 3 (index 2): the pair is indices 2 and 3. x: forced = max(0.4, 1.0) = 1.0; outside
    // the pair the largest is 0.2, so the gain is 0.2. Ahead from index 2: 0.2 / 0.4 = 0.5,
    // 0.1 / 0.2 = 0.5. Behind from index 3: 0.05 / 1.0 = 0.05, 1e-4 / 0.05 = 0.002.
    // y: forced 0.5, floor 0.005: behind 0.004 / 0.5 = 0.008, then 0.004 is below the floor
    // (0.008 / 0.004 = 2 is not counted); ahead 0 / 0.5 = 0, then the 0 peak is not counted.
    let p = hand_made(
        3,
        &[0.1, 0.2, 0.4, 1.0, 0.05, 1e-4],
        &[0.0, 0.0, 0.5, 0.5, 0.004, 0.008],
    );
    assert_eq!(p.forced(), [1.0, 0.5]);
    assert_eq!(p.gain(), [0.2, 0.016]);
    assert_eq!(p.worst_ratio(Direction::Ahead), [Some(0.5), Some(0.0)]);
    let behind = p.worst_ratio(Direction::Behind);
    assert!((behind[0].unwrap() - 0.05).abs() < 1e-15, "{behind:?}");
    assert!((behind[1].unwrap() - 0.008).abs() < 1e-15, "{behind:?}");
    assert!(p.mesh_stable());

    // One ratio above 1 anywhere (here ahead on x: 0.5 / 0.4) makes it not mesh stable.
    let q = hand_made(3, &[0.1, 0.5, 0.4, 1.0, 0.05, 1e-4], &[0.0; 6]);
    assert_eq!(q.worst_ratio(Direction::Ahead)[0], Some(1.25));
    assert!(!q.mesh_stable());
}

#[test]
fn a_source_at_the_tail_forces_itself_only_and_nothing_lies_behind_it() {
    let p = hand_made(3, &[0.3, 0.6, 1.0], &[0.2, 0.1, 0.4]);
    assert_eq!(p.forced(), [1.0, 0.4]);
    assert_eq!(p.gain(), [0.6, 0.5]);
    assert_eq!(p.worst_ratio(Direction::Behind), [None, None]);
    assert_eq!(p.worst_ratio(Direction::Ahead), [Some(0.6), Some(2.0)]);
}

#[test]
fn a_diverged_run_is_not_mesh_stable_whatever_its_peaks() {
    let mut p = hand_made(1, &[1.0, 0.1], &[1.0, 0.1]);
    assert!(p.mesh_stable());
    p.disturbed = FusedEnd::Diverged { step: 5, t: 0.005 };
    assert!(!p.held());
    assert!(!p.mesh_stable());
}

#[test]
fn a_source_outside_the_platoon_or_a_scenario_without_disturbances_is_refused() {
    let s = scenario(&["platoon.followers=4", "time.duration=0.01"]);
    for source in [0, 5] {
        let e = propagation(&s, source).unwrap_err();
        assert_eq!(
            e,
            PropagationError::SourceOutOfRange {
                source,
                followers: 4
            }
        );
        assert!(e.to_string().contains("expected 1 to 4"), "{e}");
    }
    let e = propagation(&scenario(&["disturbances=[]"]), 1).unwrap_err();
    assert_eq!(e, PropagationError::NoDisturbance);
    assert!(e.to_string().contains("`disturbances`"), "{e}");
}

#[test]
fn without_rear_coupling_nothing_reaches_the_vehicles_ahead_of_the_source() {
    // q = 0: follower i reads only vehicle i - 1, so the runs with and without vehicle 5's
    // disturbance are the same, bit for bit, ahead of it; its follower is forced by it
    // directly (delta of (7) holds delta_v,i-1 and delta_omega,i-1), with an error of the
    // source's order.
    let s = scenario(&[
        "platoon.followers=8",
        "time.duration=13",
        "controller.q=0.0",
    ]);
    let p = propagation(&s, 5).unwrap();
    assert!(p.held());
    for v in &p.peaks[..4] {
        assert_eq!(*v, [0.0, 0.0]);
    }
    assert!(p.peaks[5][0] > 0.5 * p.peaks[4][0], "{:?}", p.peaks);
    assert!(
        p.peaks[4][0] > 0.01,
        "the source's own error, {:?}",
        p.peaks
    );
}

#[test]
fn the_rear_coupling_of_8_carries_an_error_forward_at_about_q_over_lambda_per_vehicle() {
    // The coupled errors (8) settle where lambda e_i = q e_i+1: an error at the tail reaches
    // the vehicle ahead multiplied by q / lambda. The peaks of the transient follow it within
    // the dynamics' margin (measured: 1.10-1.16 for q / lambda = 1.01, 0.56-0.58 for 0.505).
    for q in [0.25, 0.5, 1.0] {
        let s = scenario(&[
            "platoon.followers=6",
            "time.duration=13",
            &format!("controller.q={q}"),
        ]);
        let p = propagation(&s, 6).unwrap();
        let expected = q / s.controller.lambda;
        for (axis, r) in p.worst_ratio(Direction::Ahead).into_iter().enumerate() {
            let r = r.expect("an error reaches the front");
            assert!(
                (0.9 * expected..=1.3 * expected).contains(&r),
                "q = {q}, axis {axis}: ratio {r}, q / lambda = {expected}"
            );
        }
    }
}

#[test]
fn the_papers_tuning_keeps_theorem_2_behind_but_grows_errors_towards_the_front() {
    // Theorem 2 looks at H_i = E_i+1 / E_i, behind: that holds (source 1). With q >= lambda
    // the coupling hands every error forward at q / lambda >= 1 per vehicle, so the tail's
    // disturbance gives the front vehicles a larger error than its own (measured 2.05 on y).
    let s = scenario(&["time.duration=20"]);
    let runs = propagations(&s, &[1, 6]).unwrap();
    let behind = runs[0].worst_ratio(Direction::Behind);
    assert!(
        behind.iter().all(|r| r.is_some_and(|r| r <= 1.0)),
        "{behind:?}"
    );
    let ahead = runs[1].worst_ratio(Direction::Ahead);
    assert!(
        ahead.iter().all(|r| r.is_some_and(|r| r > 1.05)),
        "{ahead:?}"
    );
    assert!(runs[1].gain()[1] > 1.5, "{:?}", runs[1].gain());
    assert!(!runs[1].mesh_stable());
}

#[test]
fn forcing_reports_the_true_delta_of_7_that_a_constant_speed_disturbance_makes() {
    // A constant delta_v = 0.05 m/s on follower 1 only, on the straight line before the first
    // curve, noise off, every follower starting on its target: delta_x of (7) is
    // delta_v,1 cos e_theta for follower 1 and -delta_v,1 cos alpha for follower 2, both
    // 0.05 in size while e_theta and alpha stay small; delta_y is delta_v,1 sin e_theta for
    // follower 1 and -delta_v,1 sin alpha for follower 2 (its predecessor has no
    // delta_omega), both small. The errors are the fused runner's truth over the window.
    let s = scenario(&[
        "platoon.followers=2",
        "time.duration=2.5",
        "noise.velocity_ratio=0",
        "noise.omega_ratio=0",
        "disturbances=[{ channel = \"delta_v\", vehicles = [1], profile = { kind = \"constant\", value = 0.05 } }]",
        "metrics.disturbance_window=[0.5, 2.5]",
        "initial.postures=[]",
        "initial.spacing=0.5",
    ]);
    let (rows, end) = forcing(&s);
    assert_eq!(end, FusedEnd::Completed { steps: 2500 });
    for r in &rows {
        assert!((r.delta[0] - 0.05).abs() < 1e-4, "{rows:?}");
        assert!(r.delta[1] < 1e-3, "{rows:?}");
        assert!(r.error[0] > 1e-4, "the disturbance moves them: {rows:?}");
    }
    let mut peak = [[0.0f64; 2]; 2];
    run_fused_with(&s, |view| {
        if view.t >= 0.5 - 1e-9 {
            for (p, e) in peak.iter_mut().zip(&view.truth.errors) {
                p[0] = p[0].max(e.e_x.abs());
                p[1] = p[1].max(e.e_y.abs());
            }
        }
    });
    assert_eq!([rows[0].error, rows[1].error], peak);
}
