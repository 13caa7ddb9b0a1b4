//! [`Plant::true_disturbances`]: delta of (7) and the error rates (4)-(6) from the true states
//! and the injected disturbances.

use crate::plant::Plant;
use platoon_model::lumped::lumped_disturbance;
use platoon_model::{Control, Scenario, TrueDisturbance, TruthAlpha, TruthSample};

#[derive(serde::Deserialize)]
struct DistList {
    d: Vec<platoon_model::DisturbanceSpec>,
}

fn with_disturbances(followers: usize, toml_list: &str) -> Scenario {
    let mut s = Scenario::paper_sim();
    s.platoon.followers = followers;
    s.noise.velocity_ratio = 0.0;
    s.noise.omega_ratio = 0.0;
    s.plant.truth_alpha = TruthAlpha::AngularVelocity;
    s.disturbances = toml::from_str::<DistList>(toml_list).unwrap().d;
    s
}

fn controls(omegas: &[f64]) -> Vec<Control> {
    omegas
        .iter()
        .enumerate()
        .map(|(i, &omega)| Control {
            vehicle: i as u32,
            omega,
            ..Control::default()
        })
        .collect()
}

#[test]
fn constant_disturbances_on_a_straight_line_give_the_hand_computed_delta_of_eq_14() {
    // Two followers on their targets on a straight line, all at 3 m/s, no turning (alpha = 0,
    // e = 0); vehicle 1 alone is disturbed: delta_v = 0.05 m/s, delta_omega = 0.1 rad/s.
    // (7): vehicle 1: delta = (0.05, 0, 0.1); vehicle 2 (behind the disturbed one):
    // delta_x = -delta_v,1 = -0.05, delta_y = l delta_omega,1 = 0.05, delta_theta = -0.1.
    // (4)-(6) with Phi = (-v_pred, l omega_pred, -omega_pred) = (-3, 0, 0):
    // e-dot_1 = (3 - 3 + 0.05, 0, 0.1), e-dot_2 = (-0.05, 0.05, -0.1).
    // (10)-(12), lambda = 0.99, q = 1, theta_pse-dot = 0:
    // Delta_x,1 = 0.99 * 0.05 - (-0.05) = 0.0995, Delta_y,1 = 0 - 0.05 = -0.05,
    // Delta_theta,1 = 0.1.
    let mut s = with_disturbances(
        2,
        r#"d = [
            { channel = "delta_v", vehicles = [1], profile = { kind = "constant", value = 0.05 } },
            { channel = "delta_omega", vehicles = [1], profile = { kind = "constant", value = 0.1 } },
        ]"#,
    );
    s.initial.postures = (0..3).map(|i| [10.0 - 0.5 * i as f64, 2.0, 0.0]).collect();
    let mut plant = Plant::new(&s);
    let mut truth = TruthSample::default();
    plant.truth(&mut truth);
    let mut out = vec![TrueDisturbance::default(); 3];
    plant.true_disturbances(&truth, &controls(&[0.0, 0.0, 0.0]), &mut out);
    let close = |a: f64, b: f64, what: &str| assert!((a - b).abs() < 1e-12, "{what}: {a} vs {b}");
    assert_eq!(out[0], TrueDisturbance::default());
    assert_eq!((out[1].id, out[1].known, out[2].id), (1, 1, 2));
    for (p, want) in [0.05, 0.0, 0.1].into_iter().enumerate() {
        close(out[1].delta[p], want, "delta of vehicle 1");
        close(out[1].e_dot[p], want, "e-dot of vehicle 1");
    }
    for (p, want) in [-0.05, 0.05, -0.1].into_iter().enumerate() {
        close(out[2].delta[p], want, "delta of vehicle 2");
        close(out[2].e_dot[p], want, "e-dot of vehicle 2");
    }
    let rear = [out[2].e_dot[0], out[2].e_dot[1]];
    let delta = lumped_disturbance(0.99, 1.0, &out[1].delta, rear, 0.0);
    close(delta[0], 0.0995, "Delta_x,1");
    close(delta[1], -0.05, "Delta_y,1");
    close(delta[2], 0.1, "Delta_theta,1");
}

#[test]
fn the_error_rates_are_the_derivative_of_the_true_errors_on_a_curve_under_disturbances() {
    // Every vehicle turns (at its own rate) and is disturbed on both channels; over each 1 ms
    // sample the true errors move by e-dot dt to first order. The forward difference differs
    // from e-dot(t_k) by dt/2 |e-ddot| plus the sample-wise low-pass of alpha: measured up to
    // 2.5e-4 m/s here; the bound 2e-3 m/s is 8 times that, and 25 times below the smallest
    // disturbance term it would miss (delta_v = 0.05 m/s).
    let s = with_disturbances(
        3,
        r#"d = [
            { channel = "delta_v", vehicles = [], profile = { kind = "constant", value = 0.05 } },
            { channel = "delta_v", vehicles = [2], profile = { kind = "harmonic", amplitude = 0.2, frequency = 2.0, phase = 0.0 } },
            { channel = "delta_omega", vehicles = [0, 1], profile = { kind = "constant", value = 0.15 } },
            { channel = "delta_omega", vehicles = [3], profile = { kind = "constant", value = -0.1 } },
        ]"#,
    );
    let mut plant = Plant::new(&s);
    let u = controls(&[0.3, 0.2, 0.35, 0.25]);
    let mut truth = TruthSample::default();
    let mut out = vec![TrueDisturbance::default(); 4];
    plant.truth(&mut truth);
    let dt = s.time.dt;
    for k in 0..2000 {
        plant.true_disturbances(&truth, &u, &mut out);
        let before = truth.errors.clone();
        plant.apply(&u);
        plant.truth(&mut truth);
        if k < 500 {
            continue; // the curvature low-pass starts at rest: 0.5 s = 5 of its time constants
        }
        for (i, (a, b)) in before.iter().zip(&truth.errors).enumerate() {
            let fd = [
                (b.e_x - a.e_x) / dt,
                (b.e_y - a.e_y) / dt,
                (b.e_theta - a.e_theta) / dt,
            ];
            for (p, (fd, rate)) in fd.iter().zip(out[i + 1].e_dot).enumerate() {
                assert!(
                    (fd - rate).abs() < 2e-3,
                    "step {k} vehicle {} channel {p}: {fd} vs {rate}",
                    i + 1
                );
            }
        }
    }
    // the rates are not trivially zero: the disturbances move every error
    assert!(out[1..]
        .iter()
        .all(|d| d.e_dot.iter().any(|r| r.abs() > 0.01)));
}
