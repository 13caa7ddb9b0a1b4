//! The paper's claims, checked on the built-in scenarios in fused mode (Section V, Table 2).

use platoon::{run_and_measure, run_fused_with, FusedEnd, MetricsReport};
use platoon_model::{ControllerKind, Scenario, ScenarioSource, TruthSample};

fn paper_sim(kind: ControllerKind) -> Scenario {
    let mut s = Scenario::paper_sim();
    s.controller.kind = kind;
    s
}

fn measure(kind: ControllerKind) -> MetricsReport {
    run_and_measure(&paper_sim(kind))
}

#[test]
fn proposed_reproduces_table_2_within_5_percent_and_beats_c2_and_c3() {
    let proposed = measure(ControllerKind::Proposed);
    let paper = 2.7423;
    // measured 2.8629 (seed 1), +4.40% over the paper's; +4.27% to +4.45% over seeds 1-8 (the
    // offset is the model's, the noise moves it by 0.2 points). The band (was 15%) is 5%: the
    // largest measured offset plus three times the spread over the seeds.
    assert!(
        (proposed.e_xy_mae_cm - paper).abs() <= 0.05 * paper,
        "e_xy MAE {} cm vs the paper's {paper}",
        proposed.e_xy_mae_cm
    );
    assert!(!proposed.diverged && proposed.details.finite);
    // measured: proposed / C2 = 0.613, proposed / C3 = 0.872 (seeds 1-8 within 0.002)
    for other in [ControllerKind::C2, ControllerKind::C3] {
        let r = measure(other);
        assert!(
            proposed.e_xy_mae_cm < r.e_xy_mae_cm,
            "proposed {} cm vs {other} {} cm",
            proposed.e_xy_mae_cm,
            r.e_xy_mae_cm
        );
    }
}

#[test]
fn table_2_measured_the_papers_way_is_within_5_percent_of_the_paper_for_the_proposed_method() {
    // alpha of the truth errors from the predecessor's angular velocity (2), noise on every
    // measured v and omega: e_xy MAE 2.7423 cm and e_theta MAE 0.4849 deg in the paper
    let s = paper_sim(ControllerKind::Proposed);
    assert_eq!(
        s.plant.truth_alpha,
        platoon_model::TruthAlpha::AngularVelocity
    );
    let r = run_and_measure(&s);
    // measured over seeds 1-8: e_xy +4.27% to +4.45% (2.8629 cm on seed 1), e_theta +0.77% to
    // +0.91% (0.4889 deg) over the paper's. e_xy's band is 5% (the largest offset plus three
    // times the seeds' spread); e_theta's (was 5%) is 2%, twice its largest offset.
    for (name, ours, paper, band) in [
        ("e_xy MAE", r.e_xy_mae_cm, 2.7423, 0.05),
        ("e_theta MAE", r.e_theta_mae_deg, 0.4849, 0.02),
    ] {
        assert!(
            (ours - paper).abs() <= band * paper,
            "{name}: {ours} vs the paper's {paper}"
        );
    }
    // the yaw-rate definition (the disturbance delta_omega in alpha) measures a smaller e_theta
    let mut yaw = s.clone();
    yaw.plant.truth_alpha = platoon_model::TruthAlpha::YawRate;
    let y = run_and_measure(&yaw);
    // measured over seeds 1-8: e_theta 0.7362-0.7372 times, e_xy 0.045%-0.061% apart. The
    // e_xy bound (was 1%) is 0.2%, three times the largest measured.
    assert!(y.e_theta_mae_deg < 0.8 * r.e_theta_mae_deg);
    assert!((y.e_xy_mae_cm - r.e_xy_mae_cm).abs() < 0.002 * r.e_xy_mae_cm);
    // most of (41) is the start-up transient: from 5 s on the error is a fraction of it
    // (measured 0.147-0.148 of it over seeds 1-8; the bound is 1.7 times that)
    assert!(r.e_xy_mae_cm_from_5s < 0.25 * r.e_xy_mae_cm);
}

#[test]
fn every_noise_channel_changes_the_result() {
    let mut base = paper_sim(ControllerKind::Proposed);
    base.time.duration = 12.0;
    let reference = run_and_measure(&base).details;
    type Change = fn(&mut Scenario);
    let channels: [(&str, Change); 4] = [
        ("noise.velocity_ratio = 0", |s| s.noise.velocity_ratio = 0.0),
        ("noise.omega_ratio = 0", |s| s.noise.omega_ratio = 0.0),
        ("noise.relative_position_sigma = 1 mm", |s| {
            s.noise.relative_position_sigma = 0.001
        }),
        ("noise.relative_heading_sigma = 1 mrad", |s| {
            s.noise.relative_heading_sigma = 0.001
        }),
    ];
    for (name, change) in channels {
        let mut s = base.clone();
        change(&mut s);
        let m = run_and_measure(&s).details;
        // measured relative changes of e_xy / e_theta MAE: velocity 6.0e-3 / 4.9e-3, omega
        // 9.1e-5 / 4.6e-5, position 1.9e-2 / 1.9e-2, heading 1.5e-2 / 2.5e-2. The check was
        // `assert_ne` (a change in the last bit passed); it is now 1e-5, a quarter of the
        // smallest measured change and ten orders above rounding.
        let change = |a: f64, b: f64| (a / b - 1.0).abs();
        let (dxy, dth) = (
            change(m.e_xy_mae_cm, reference.e_xy_mae_cm),
            change(m.e_theta_mae_deg, reference.e_theta_mae_deg),
        );
        assert!(dxy > 1e-5 && dth > 1e-5, "{name}: {dxy}, {dth}");
    }
}

#[test]
fn the_latency_compensated_variant_holds_20_ms_of_v2v_delay_where_the_papers_method_diverges() {
    // every beacon 20 ms late, the latency-safe mode off (stale_after above the delay)
    let mut s = paper_sim(ControllerKind::Proposed);
    s.v2v.delay = 0.02;
    s.degraded.stale_after = 1.0;
    assert!(
        run_and_measure(&s).diverged,
        "the paper's method held 20 ms"
    );
    s.controller.neighbours = platoon_model::NeighbourInfo::Predicted;
    let r = run_and_measure(&s);
    assert!(!r.diverged);
    // measured 2.760-2.767 cm over seeds 1-8; 3.0 cm is the nominal 2.86 cm plus 5%
    assert!(r.e_xy_mae_cm < 3.0, "{} cm", r.e_xy_mae_cm);
    // it stays coupled: no follower decoupled from its rear neighbour
    assert!(r
        .details
        .modes
        .iter()
        .all(|m| !m.time_s.contains_key(&platoon_model::Mode::Decoupled)));
    // and without delay it is the paper's method to within 0.5% (measured 0.254%-0.263% over
    // seeds 1-8; the bound, was 1%, is twice that rounded)
    let mut nominal = paper_sim(ControllerKind::Proposed);
    let base = run_and_measure(&nominal).e_xy_mae_cm;
    nominal.controller.neighbours = platoon_model::NeighbourInfo::Predicted;
    let predicted = run_and_measure(&nominal).e_xy_mae_cm;
    assert!(
        (predicted - base).abs() < 0.005 * base,
        "{predicted} vs {base}"
    );
}

#[test]
fn proposed_errors_converge_after_the_disturbance() {
    let s = paper_sim(ControllerKind::Proposed);
    let mut last = TruthSample::default();
    let mut peak_late: f64 = 0.0;
    let end = run_fused_with(&s, |view| {
        let truth = view.truth;
        if truth.t >= 18.0 {
            for e in &truth.errors {
                peak_late = peak_late.max(e.e_x.hypot(e.e_y));
            }
        }
        last = truth.clone();
    });
    assert!(matches!(end, FusedEnd::Completed { steps: 20_000 }));
    // starting errors are ~1 m; after the curves and the disturbance all are below 3 mm:
    // measured 0.75 mm (seed 1), 0.75-1.46 mm over seeds 1-8; the bound (was 5 mm) is twice
    // the largest, rounded up
    assert!(
        peak_late < 0.003,
        "largest |e| over the last 2 s: {peak_late} m"
    );
    assert_eq!(last.errors.len(), 6);
}

#[test]
fn mesh_ratio_is_at_most_one_for_every_vehicle_in_the_disturbance_window() {
    let r = measure(ControllerKind::Proposed);
    let vehicles = &r.details.vehicles;
    assert_eq!(vehicles.len(), 6);
    // the ratio of vehicle i is vehicle i+1's peak over its own: every follower but the tail has
    // one, in x and in y
    // 1 is the paper's criterion (a disturbance is not amplified down the platoon); measured
    // largest ratio 0.771-0.799 over seeds 1-8
    let (tail, rest) = vehicles.split_last().unwrap();
    assert_eq!((tail.mesh_ratio_x, tail.mesh_ratio_y), (None, None));
    for v in rest {
        for ratio in [v.mesh_ratio_x, v.mesh_ratio_y] {
            let ratio = ratio.unwrap_or_else(|| panic!("vehicle {}: no mesh ratio", v.id));
            assert!(ratio <= 1.0, "vehicle {}: mesh ratio {ratio}", v.id);
        }
    }
}

#[test]
fn previous_vehicle_following_departs_from_the_path_in_curves_where_proposed_does_not() {
    let proposed = measure(ControllerKind::Proposed);
    let follow = measure(ControllerKind::Follow);
    let worst = |r: &MetricsReport| {
        r.details
            .vehicles
            .iter()
            .map(|v| v.path_departure_cm)
            .fold(0.0, f64::max)
    };
    // measured over seeds 1-8: proposed 1.514-1.524 cm, follow 18.41-18.43 cm, and follow's
    // tail departs 6.25-6.27 times as far as its first follower. The bounds sit between the
    // two methods, 1.3x above proposed and 1.8x below follow; the growth 3x is half the measured
    assert!(
        worst(&proposed) < 2.0,
        "proposed departs {} cm",
        worst(&proposed)
    );
    assert!(
        worst(&follow) > 10.0,
        "follow departs {} cm",
        worst(&follow)
    );
    // and the departure grows down the platoon for follow (cutting corners accumulates)
    let f = &follow.details.vehicles;
    assert!(f[5].path_departure_cm > 3.0 * f[0].path_departure_cm);
}

#[test]
fn proposed_stays_bounded_at_1_2_and_5_ms() {
    let mut base = None;
    for dt in [0.001, 0.002, 0.005] {
        let mut s = paper_sim(ControllerKind::Proposed);
        s.time.dt = dt;
        let r = run_and_measure(&s);
        assert!(!r.diverged && r.details.finite, "dt {dt}: diverged");
        let mae = r.e_xy_mae_cm;
        let base = *base.get_or_insert(mae);
        // measured over seeds 1-8: 1.0095-1.0114 times the 1 ms error at 2 ms, 1.0491-1.0522 at
        // 5 ms (docs/paper.md, "Sampling period"). The bound (was 1.5x) is twice the largest
        // measured excess, 1 + 2 * 0.052, rounded to 1.1x: a discretisation that loses accuracy at
        // 5 ms (as the explicit observer does) fails it.
        assert!(
            mae <= 1.1 * base,
            "dt {dt}: e_xy MAE {mae} cm vs {base} cm at 1 ms"
        );
        // the largest gamma-hat of any vehicle, seeds 1-8, at 1, 2 and 5 ms: 0.0491-0.0515. The
        // bound (was 1.0, 19 times that) is twice the largest measured, 0.1.
        for v in &r.details.vehicles {
            let g = v.max_gamma_hat.expect("telemetry");
            assert!(g.iter().all(|g| *g < 0.1), "dt {dt}: gamma-hat {g:?}");
        }
    }
}

#[test]
fn regression_explicit_observer_discretisation_degrades_where_the_implicit_one_holds() {
    // The literal forward-Euler port of (15)-(20) at 5 ms: gamma-hat keeps growing.
    let mut s = paper_sim(ControllerKind::Proposed);
    s.time.dt = 0.005;
    s.controller.observer.discretisation = platoon_model::Discretisation::Explicit;
    let explicit = run_and_measure(&s);
    s.controller.observer.discretisation = platoon_model::Discretisation::Implicit;
    let implicit = run_and_measure(&s);
    let max_gamma = |r: &MetricsReport| {
        r.details
            .vehicles
            .iter()
            .filter_map(|v| v.max_gamma_hat)
            .flatten()
            .fold(0.0, f64::max)
    };
    // measured over seeds 1-8: the explicit port diverges every time (gamma-hat 197-1323 when
    // it does), the implicit one holds at 0.050-0.051: 3900-26000 times less. The check was
    // "diverges, or 10 times the gamma-hat"; it is now both: diverges, and 1000 times (a
    // quarter of the smallest measured ratio, for other seeds)
    assert!(!implicit.diverged, "the implicit observer diverged at 5 ms");
    assert!(
        explicit.diverged && max_gamma(&explicit) > 1000.0 * max_gamma(&implicit),
        "explicit (diverged {}) gamma-hat {} vs implicit {}",
        explicit.diverged,
        max_gamma(&explicit),
        max_gamma(&implicit)
    );
}

#[test]
fn same_seed_same_run_other_seed_other_noise() {
    let a = measure(ControllerKind::Proposed);
    let b = measure(ControllerKind::Proposed);
    assert_eq!(a.details, b.details);
    let mut s = paper_sim(ControllerKind::Proposed);
    s.seed = 2;
    let c = run_and_measure(&s);
    assert_ne!(a.details, c.details);
}

#[test]
fn paper_experiment_runs_for_every_method_and_the_papers_gains_destabilise_the_coupled_observer_loop(
) {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenarios/paper-experiment.toml"
    );
    let base = Scenario::resolve(ScenarioSource::File(path.into()), &[]).unwrap();
    for kind in ControllerKind::ALL {
        let mut s = base.clone();
        s.controller.kind = kind;
        let r = run_and_measure(&s);
        match kind {
            // Documented in docs/paper.md, "Reproducing Table 4": with the experiment's gains
            // (eta = 3, l = 0.2 m, v = 0.15 m/s) the observer is fast against (lambda + q) v / l =
            // 1.5 1/s and the coupled loop is unstable; C1 is far off. Measured, seeds 1-4:
            // proposed diverges at 4.1-5.9 s; C1 at 71.3 s with the file's seed 1 (34.5 and 50.7 s
            // with seeds 4 and 3; seed 2 holds the 80 s), e_xy MAE 4339-9355 cm either way: the
            // bound 100 cm is 20 times what a controller that holds measures, and 40 times below
            // C1's.
            ControllerKind::Proposed => assert!(r.diverged, "proposed: {}", r.e_xy_mae_cm),
            ControllerKind::C1 => assert!(r.e_xy_mae_cm > 100.0, "c1: {}", r.e_xy_mae_cm),
            _ => {
                // measured, seeds 1-4: c2 4.651-4.680, c3 2.854-2.860, follow 2.1406-2.1411 cm;
                // the bound is twice the largest (c2's 4.68), rounded up to 10 cm
                assert!(!r.diverged, "{kind} diverged");
                assert!(r.e_xy_mae_cm < 10.0, "{kind}: {} cm", r.e_xy_mae_cm);
            }
        }
    }
}

/// The largest |(e_x, e_y)| of any follower from `from` s on, or where the run diverged.
fn late_peak_error(s: &Scenario, from: f64) -> (FusedEnd, f64) {
    let mut peak: f64 = 0.0;
    let end = run_fused_with(s, |view| {
        let truth = view.truth;
        if truth.t >= from {
            for e in &truth.errors {
                peak = peak.max(e.e_x.hypot(e.e_y));
            }
        }
    });
    (end, peak)
}

#[test]
fn every_method_stays_bounded_and_converged_over_a_600_s_run() {
    // Long runs (docs/studies.md, "Long runs"): with the default floor on exp(-varsigma t) the
    // gains of (22) and (28) stop growing at t = 23 s and the platoon stays converged, noise on.
    for kind in ControllerKind::ALL {
        let mut s = paper_sim(kind);
        s.time.duration = 600.0;
        assert!(s.noise.velocity_ratio > 0.0);
        let (end, peak) = late_peak_error(&s, 590.0);
        assert!(
            matches!(end, FusedEnd::Completed { steps: 600_000 }),
            "{kind}: {end:?}"
        );
        // measured, seeds 1 and 2: proposed 1.12/1.15, c1 1.12/1.15, c2 1.38/1.24, c3 2.46/1.70,
        // follow 1.71/1.21 mm (docs/studies.md, "Long runs"). The bound (was 10 mm) is twice the
        // largest, c3's 2.46 mm, rounded to 5 mm.
        assert!(
            peak < 0.005,
            "{kind}: largest |e| over the last 10 s: {peak} m"
        );
    }
}

#[test]
fn the_decay_floor_leaves_the_papers_20_s_runs_unchanged_bit_for_bit() {
    // The floor acts from t = 23 s on (docs/studies.md, "Long runs"), after the 20 s: measured, the
    // four numbers are equal to the last bit for proposed and C1 on seeds 1-8. The check was
    // "within 0.1%"; it is now equality (any change before 23 s is a regression of the floor).
    for kind in [ControllerKind::Proposed, ControllerKind::C1] {
        let floored = paper_sim(kind);
        assert!(floored.controller.proposed.decay_floor > 0.0);
        let mut literal = floored.clone();
        literal.controller.proposed.decay_floor = 0.0;
        let (a, b) = (run_and_measure(&floored), run_and_measure(&literal));
        for (name, x, y) in [
            ("e_xy MAE", a.e_xy_mae_cm, b.e_xy_mae_cm),
            ("e_theta MAE", a.e_theta_mae_deg, b.e_theta_mae_deg),
            ("e_xy RMSE", a.e_xy_rmse_cm, b.e_xy_rmse_cm),
            ("e_theta RMSE", a.e_theta_rmse_deg, b.e_theta_rmse_deg),
        ] {
            assert_eq!(x, y, "{kind} {name}: {x} with the floor, {y} as printed");
        }
        // and Table 2's proposed e_xy MAE stays within 5% of the paper's 2.7423 cm (measured
        // 2.8629, +4.4%: see `table_2_measured_the_papers_way_...`)
        if kind == ControllerKind::Proposed {
            assert!((a.e_xy_mae_cm - 2.7423).abs() <= 0.05 * 2.7423);
        }
    }
}

#[test]
fn regression_as_printed_the_growing_gain_of_eq_22_and_28_destabilises_the_platoon() {
    // decay_floor = 0: the paper's exp(-varsigma t). The coupled loop loses stability once
    // kbar^2 exp(varsigma t) passes ~11-18 1/s (varsigma t ~ 4, t ~ 40 s); the proposed method
    // diverges near t = 50 s at 1 ms and at 0.5 ms alike (a continuous-time effect).
    let mut at = Vec::new();
    for dt in [0.001, 0.0005] {
        let mut s = paper_sim(ControllerKind::Proposed);
        s.controller.proposed.decay_floor = 0.0;
        s.time.dt = dt;
        s.time.duration = 70.0;
        let FusedEnd::Diverged { t, .. } = run_fused_with(&s, |_| {}) else {
            panic!("dt {dt}: the literal law ran 70 s");
        };
        // measured over seeds 1-4: 48.6-49.8 s at 1 ms, 48.6-50.1 s at 0.5 ms (seed 1: 48.67
        // and 49.96 s). The range (was 38-60 s) is 45-55 s: the measured ones with 3.5 s of
        // room, the spread over the seeds twice over.
        assert!((45.0..55.0).contains(&t), "dt {dt}: diverged at {t} s");
        at.push(t);
    }
    // measured: the two steps diverge 0.9-1.5 s apart (seeds 1-4); the bound (was 5 s) is 3 s
    assert!((at[0] - at[1]).abs() < 3.0, "diverged at {at:?} s");
    // C1 (gamma-hat frozen) is destabilised too, later: with the noise on the beacons' angular
    // velocity it diverges after 60 s; without it, it is left oscillating at the centimetre level.
    // Both are seed 1's (measured: diverges at 93.79 s; without the noise the last 10 s peak at
    // 0.239 m, 24 times the bound). They depend on the seed: seeds 2-4 hold the 100 s with the
    // noise, and seed 3 diverges at 96.3 s without it.
    let mut s = paper_sim(ControllerKind::C1);
    s.controller.proposed.decay_floor = 0.0;
    s.time.duration = 100.0;
    let (end, _) = late_peak_error(&s, 90.0);
    assert!(
        matches!(end, FusedEnd::Diverged { t, .. } if t > 60.0),
        "c1: {end:?}"
    );
    s.noise.omega_ratio = 0.0;
    let (end, peak) = late_peak_error(&s, 90.0);
    assert!(matches!(end, FusedEnd::Completed { .. }), "c1: {end:?}");
    assert!(peak > 0.01, "c1: largest |e| over the last 10 s: {peak} m");
}

#[test]
fn long_platoons_of_the_proposed_method_diverge_where_c3_and_follow_hold() {
    // The open finding of docs/studies.md, "Long platoons": pinned, so that a change that removes
    // it (or moves it) is seen. 24 followers of the paper scenario: proposed diverges at 6.151 s
    // (measured, seed 1; the table there still says 5.71 s, from an earlier build). Over seeds
    // 1-4 it diverges at steps 5339-6624: the range (was 5000..6500, which seed 3 fails) is
    // that, widened by 5% either side, so that a change acting like another draw of the noise
    // passes and one that removes the divergence, or moves it by more than the noise does, fails.
    let mut s = paper_sim(ControllerKind::Proposed);
    s.platoon.followers = 24;
    let r = run_and_measure(&s);
    assert!(r.diverged, "24 followers of proposed held the 20 s");
    assert!(
        (5000..7000).contains(&r.steps),
        "diverged at step {} (6151 when pinned)",
        r.steps
    );
    // 14 followers hold, and so do C3 and previous-vehicle following at 24
    s.platoon.followers = 14;
    assert!(!run_and_measure(&s).diverged, "14 followers diverged");
    for kind in [ControllerKind::C3, ControllerKind::Follow] {
        let mut s = paper_sim(kind);
        s.platoon.followers = 24;
        let r = run_and_measure(&s);
        assert!(!r.diverged && r.details.finite, "{kind} diverged at 24");
    }
}

#[test]
fn the_leader_speed_variant_holds_64_followers_at_q_0_5_but_is_not_mesh_stable() {
    // docs/studies.md, "Long platoons", the candidates' table: `controller.variant =
    // "leader_speed"` with q = 0.5 holds 64 followers for the 20 s where the paper's method
    // diverges at 4.5 s, but its errors settle to e-bar = 0, e_i+1 = (lambda / q) e_i: the worst
    // mesh ratio is lambda / q = 1.98 (2.01 measured), not <= 1; over 60 s it diverges at 21.9 s.
    // With the paper's q = 1 it diverges at 6 followers.
    let mut s = paper_sim(ControllerKind::Proposed);
    s.controller.variant = platoon_model::ControllerVariant::LeaderSpeed;
    s.controller.q = 0.5;
    s.platoon.followers = 64;
    let r = run_and_measure(&s);
    assert!(
        !r.diverged && r.details.finite,
        "diverged at step {}",
        r.steps
    );
    let worst = r.details.worst_mesh_ratio().unwrap_or(0.0);
    assert!((1.9..2.1).contains(&worst), "worst mesh ratio {worst}");
    let mut s = paper_sim(ControllerKind::Proposed);
    s.controller.variant = platoon_model::ControllerVariant::LeaderSpeed;
    let r = run_and_measure(&s);
    assert!(r.diverged, "6 followers at q = 1 held");
    assert!(
        (3500..4500).contains(&r.steps),
        "diverged at step {}",
        r.steps
    );
}

#[test]
fn table_3_against_the_true_disturbance_settles_on_one_constant_disturbance_without_noise() {
    // One constant disturbance, delta_v = 5 cm/s on vehicle 3, no noise, the paper's path and
    // gains. The true lumped disturbance of (10)-(12) then holds lambda delta_x = 4.95 cm/s on
    // vehicle 3 and lambda delta_x,4 = -4.95 cm/s on vehicle 4 (delta_x,4 = -delta_v,3 cos alpha)
    // for the whole run: an observer that had not found it would leave 2 x 4.95 / 6 = 1.65
    // cm/s on the mean error Delta-tilde_x of Table 3.
    let mut s = paper_sim(ControllerKind::Proposed);
    s.noise.velocity_ratio = 0.0;
    s.noise.omega_ratio = 0.0;
    s.disturbances = vec![toml::from_str(
        r#"channel = "delta_v"
vehicles = [3]
profile = { kind = "constant", value = 0.05 }"#,
    )
    .unwrap()];
    let r = run_and_measure(&s);
    let o = r
        .details
        .observer
        .as_ref()
        .expect("the proposed method has an observer");
    let t = o
        .true_disturbance
        .as_ref()
        .expect("a fused run carries the true disturbances");
    assert_eq!(
        (o.form, t.form),
        ("residual_of_14", "true_delta_of_10_to_12")
    );
    // From t = 5 s the observer has found it: measured MAE 0.006 cm/s (x), 0.019 cm/s (y),
    // 0.073 deg/s (theta). The bound on x, 0.05 cm/s, is 8 times the measured and 1/33 of the
    // 1.65 cm/s of an observer that had not found the disturbance (1% of it); y and theta, which
    // the disturbance hardly moves, within 0.1 cm/s and 0.5 deg/s (the paper's own Table 3 is
    // 0.365 and 0.489 with its disturbances and noise).
    assert!(t.x.mae < 0.05, "x {:?}", t.x);
    assert!(t.y.mae < 0.1, "y {:?}", t.y);
    assert!(t.theta.mae < 0.5, "theta {:?}", t.theta);
    // Without noise the residual of (14) is the true Delta up to a sample: the two agree on x
    // and theta to 0.01 (measured 0.0003 cm/s and 0.001 deg/s apart).
    assert!(
        (t.x.mae - o.x.mae).abs() < 0.01,
        "{} vs {}",
        t.x.mae,
        o.x.mae
    );
    assert!(
        (t.theta.mae - o.theta.mae).abs() < 0.01,
        "{} vs {}",
        t.theta.mae,
        o.theta.mae
    );
    // and the transient is there: the peak over [0, 5) s is far above the settled error
    assert!(t.x.peak > 10.0 * t.x.mae, "{:?}", t.x);
}
