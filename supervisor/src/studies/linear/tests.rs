use super::*;
use crate::fused::run_fused_with;

fn scenario(sets: &[&str]) -> Scenario {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Scenario::resolve(platoon_model::ScenarioSource::BuiltIn, &sets).expect("valid scenario")
}

#[test]
fn the_string_map_steps_bit_for_bit_like_the_fused_runner() {
    // the paper scenario as it is (noise, disturbances, curves): the map is the runner's step
    let mut s = scenario(&[]);
    s.time.duration = 0.3;
    let mut fused = Vec::new();
    run_fused_with(&s, |view| {
        fused.push(
            view.truth
                .errors
                .iter()
                .flat_map(|e| [e.e_x, e.e_y, e.e_theta])
                .collect::<Vec<f64>>(),
        )
    });
    let mut m = StringMap::new(&s);
    for (k, want) in fused.iter().enumerate() {
        assert_eq!(&m.errors(), want, "step {k}");
        assert!(m.step());
    }
    assert_eq!(fused.len(), 300);
}

#[test]
fn the_straight_line_is_an_exact_equilibrium_and_the_state_reads_back() {
    let s = straight_line(&scenario(&["platoon.followers=4"]));
    let mut m = StringMap::new(&s);
    for _ in 0..500 {
        assert!(m.step());
    }
    // measured: every error exactly 0 (the followers' targets are exactly l behind)
    assert!(
        m.errors().iter().all(|e| e.abs() < 1e-12),
        "{:?}",
        m.errors()
    );
    let x = m.state();
    assert_eq!(x.len(), 4 * PER_FOLLOWER);
    let mut copy = m.clone();
    copy.set_state(&x);
    assert_eq!(copy.state(), x);
}

/// The closed loop of C2's longitudinal line at one follower, by hand: with the robust
/// terms of (39) in their linear zones, X = -lambda (1 + a_bar / d) e_x - lambda Phi_x, so
/// v_pse = v_0 - g e_x with g = 1 + a_bar / d, and u = k (v_pse - v). With w = v - v_0,
/// e_x' = w and w' = u, held over a sample h (RK4 is exact for it):
/// e+ = e + h w + h^2 / 2 u, w+ = w + h u.
fn c2_longitudinal_eigenvalues(s: &Scenario) -> [nalgebra::Complex<f64>; 2] {
    let c = &s.controller;
    let (h, k) = (s.time.dt, c.velocity_servo_gain);
    let g = 1.0 + c.c2.a_bar / c.c2.d;
    let m = DMatrix::from_row_slice(
        2,
        2,
        &[
            1.0 - 0.5 * h * h * k * g,
            h - 0.5 * h * h * k,
            -h * k * g,
            1.0 - h * k,
        ],
    );
    let ev = eigen::eigenvalues(&m).expect("2 x 2");
    [ev[0], ev[1]]
}

#[test]
fn one_follower_under_c2_has_the_hand_derived_longitudinal_eigenvalues() {
    let s = scenario(&["platoon.followers=1", "controller.kind=\"c2\""]);
    let lin = Linearisation::at(&s, 0.0);
    let all = eigen::eigenvalues(&eigen::without_zero_columns(&lin.a)).expect("converges");
    for want in c2_longitudinal_eigenvalues(&s) {
        let nearest = all
            .iter()
            .map(|z| (z - want).norm())
            .fold(f64::INFINITY, f64::min);
        // finite differences of step 1e-7 on positions of ~8 m: ~1e-8 per entry
        assert!(nearest < 1e-6, "{want} not among {all:?}");
    }
    // and the curvature filter's pole exp(-h / tau)
    let pole = (-s.time.dt / s.controller.curvature_tau).exp();
    assert!(all
        .iter()
        .any(|z| (z.re - pole).abs() < 1e-9 && z.im.abs() < 1e-9));
}

#[test]
fn the_spectral_radius_does_not_depend_on_where_the_platoon_drives_or_its_heading() {
    let base = Linearisation::at(&scenario(&["platoon.followers=3"]), 0.0)
        .spectrum()
        .expect("converges");
    let moved = Linearisation::at(
        &scenario(&[
            "platoon.followers=3",
            "initial.postures=[[-40.0, 25.0, 37.0]]",
        ]),
        0.0,
    )
    .spectrum()
    .expect("converges");
    assert!(
        (base.radius - moved.radius).abs() < 1e-6,
        "{} vs {}",
        base.radius,
        moved.radius
    );
}

#[test]
fn without_rear_coupling_the_jacobian_is_block_lower_triangular_and_nothing_goes_forward() {
    // q = 0: follower i reads only i - 1, so no number of a follower behind acts on one ahead
    // (the rear beacons it keeps are read by nobody), and the eigenvalues are those of the
    // followers' diagonal blocks whatever n
    let s = scenario(&["platoon.followers=4", "controller.q=0.0"]);
    let lin = Linearisation::at(&s, 0.5);
    let owner = |k: usize| k / PER_FOLLOWER;
    let rear_beacon = |k: usize| (4 + 18..4 + 23).contains(&(k % PER_FOLLOWER));
    let read = |k: usize| (0..lin.a.nrows()).any(|i| lin.a[(i, k)] != 0.0);
    let mut forward = 0;
    for i in 0..lin.a.nrows() {
        for j in 0..lin.a.ncols() {
            if lin.a[(i, j)] != 0.0 && owner(i) < owner(j) {
                // only the rear beacon a follower keeps takes a number from behind, and
                // nobody reads it
                assert!(rear_beacon(i) && !read(i), "row {i} reads column {j}");
                forward += 1;
            }
        }
    }
    assert!(forward > 0, "the rear beacons are received");
    let t = lin.transfer(4, 0.5);
    assert_eq!(t.longitudinal[0], 0.0);
    assert_eq!(t.lateral[0], 0.0);
    let r = |n: usize| {
        let s = scenario(&[&format!("platoon.followers={n}"), "controller.q=0.0"]);
        Linearisation::at(&s, 0.5)
            .spectrum()
            .expect("converges")
            .radius
    };
    // n-fold clusters: eigenvalue error up to (1e-8)^(1/n) of the differences' rounding
    assert!((r(1) - r(3)).abs() < 1e-3, "{} vs {}", r(1), r(3));
    // with q = 1 the tail's error reaches the front
    let s = scenario(&["platoon.followers=4"]);
    let t = Linearisation::at(&s, 0.5).transfer(4, 0.5);
    assert!(t.longitudinal[0] > 1e-3, "{:?}", t.longitudinal);
    assert!(
        (t.longitudinal[3] - 1.0).abs() < 1e-6,
        "its own error starts at 1"
    );
}

#[test]
fn a_turn_to_the_left_and_one_to_the_right_have_the_same_spectrum() {
    let s = scenario(&["platoon.followers=3"]);
    let left = analyse(&s, 0.5, 40.0, true, 1.0).expect("holds");
    let right = analyse(&s, 0.5, -40.0, true, 1.0).expect("holds");
    let (l, r) = (
        left.spectrum.expect("converges"),
        right.spectrum.expect("converges"),
    );
    assert!(
        (l.radius - r.radius).abs() < 1e-9,
        "{} vs {}",
        l.radius,
        r.radius
    );
}

/// Runs the clean steady turn of `s` fused for `duration` s: did it diverge?
fn fused_diverges(s: &Scenario, omega_deg: f64, duration: f64) -> bool {
    let mut clean = steady_turn(s, omega_deg);
    clean.time.duration = duration;
    matches!(
        run_fused_with(&clean, |_| {}),
        crate::fused::FusedEnd::Diverged { .. }
    )
}

#[test]
fn the_predicted_stability_on_the_turn_agrees_with_fused_runs_of_it() {
    // the paper's tuning on the 40 deg/s turn of (40), linearised at 3 s: stable at 12
    // followers (measured growth -0.12 1/s), unstable at 16 (+42 1/s, rho 1.043); the fused
    // runs of the same clean turn hold 8 s at 12 and diverge within it at 16
    for (n, unstable) in [(12, false), (16, true)] {
        let s = scenario(&[&format!("platoon.followers={n}")]);
        let a = analyse(&s, 3.0, 40.0, false, 5.0).expect("holds to 3 s");
        assert_eq!(a.unstable(), unstable, "{n}: {:?}", a.growth);
        assert_eq!(fused_diverges(&s, 40.0, 8.0), unstable, "{n} followers");
    }
}

#[test]
fn the_jacobian_does_not_depend_on_the_difference_step_the_loop_is_linear_there() {
    // the paper's tuning on the turn at 6 followers: steps 1e-8 and 1e-6 (the robust terms'
    // |e| kbar and the implicit sgn's linear zone h G ~ 1e-2 are far) give the same matrix
    // up to rounding (1e-14 / 1e-8 ~ 1e-6; measured: largest entry difference 4.6e-6,
    // spectral radii 1.5e-10 apart; the bounds are 20x and 6700x that)
    let s = steady_turn(&scenario(&["platoon.followers=6"]), 40.0);
    let mut m = StringMap::new(&s);
    for _ in 0..1000 {
        assert!(m.step());
    }
    let (a, b) = (m.jacobian_with_step(1e-8), m.jacobian_with_step(1e-6));
    let worst = (&a - &b).abs().max();
    assert!(worst < 1e-4, "largest entry difference {worst}");
    let (ra, rb) = (
        eigen::spectral_radius(&a).expect("converges").radius,
        eigen::spectral_radius(&b).expect("converges").radius,
    );
    assert!((ra - rb).abs() < 1e-6, "{ra} vs {rb}");
}

#[test]
fn the_mode_shape_is_taken_in_each_followers_body_frame() {
    // follower 3 of 4 heading north (theta = pi/2) moved along y: along-track, not lateral;
    // follower 1 heading east moved along y a little: lateral
    let mut x = DVector::zeros(4 * PER_FOLLOWER);
    x[2 * PER_FOLLOWER + 1] = 2.0;
    x[1] = 0.5;
    let headings = [0.0, 0.0, std::f64::consts::FRAC_PI_2, 0.0];
    let mut sq = vec![[0.0; 4]; 4];
    add_body_squares(&x, &headings, &mut sq);
    let m = mode_shape(&sq);
    assert_eq!(m.follower, 3);
    assert!((m.rear_half - 4.0 / 4.25).abs() < 1e-12, "{m:?}");
    assert!((m.lateral - 0.25 / 4.25).abs() < 1e-12, "{m:?}");
}

#[test]
fn one_proposed_follower_is_led_by_the_slow_integral_mode_of_the_observer() {
    // the integral of (16), gamma-hat int tanh(c eps), moves by h gamma-hat c per sample per
    // unit of eps: the one-follower loop's slowest mode is 1 - h gamma0 c(t), c = a + b t
    let s = scenario(&["platoon.followers=1"]);
    let o = &s.controller.observer;
    for t in [5.0, 20.0] {
        let lin = Linearisation::at(&s, t);
        let rho = lin.spectrum().expect("converges").radius;
        let want = 1.0 - s.time.dt * o.gamma0 * (o.a + o.b * lin.t);
        // measured 6.0e-12 (5 s) and 1.3e-12 (20 s) apart; the bound is 16x the larger
        assert!((rho - want).abs() < 1e-10, "t {t}: {rho} vs {want}");
    }
}
