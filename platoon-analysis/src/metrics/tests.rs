//! Tests of the metrics of a run, on constructed steps.

use super::*;
use platoon_model::{ErrorTruth, VehicleTruth};

fn scenario(followers: usize, dt: f64) -> Scenario {
    let mut s = Scenario::paper_sim();
    s.platoon.followers = followers;
    s.time.dt = dt;
    s
}

/// A truth sample; `vehicles[j]` is vehicle j as (x, y, theta), `errors[j]` follower j+1
/// as (e_x, e_y, e_theta).
fn truth(
    step: u64,
    dt: f64,
    vehicles: &[(f64, f64, f64)],
    errors: &[(f64, f64, f64)],
) -> TruthSample {
    TruthSample {
        step,
        t: step as f64 * dt,
        vehicles: vehicles
            .iter()
            .enumerate()
            .map(|(j, &(x, y, theta))| VehicleTruth {
                id: j as u32,
                x,
                y,
                theta,
                v: 1.0,
                omega: 0.0,
            })
            .collect(),
        errors: errors
            .iter()
            .enumerate()
            .map(|(j, &(e_x, e_y, e_theta))| ErrorTruth {
                id: j as u32 + 1,
                e_x,
                e_y,
                e_theta,
            })
            .collect(),
    }
}

/// The tolerances below are float error bounds, not copied from runs: the metrics of these
/// hand-built truths are sums of at most a few hundred values of at most 100 cm (rounding at
/// most a few hundred ulps of 100, 3e-12), so 1e-9 leaves 300 times that; a single ratio or
/// division gets 1e-12; exact zeros get 0. The circular path's 0.02 cm is the chords' sag
/// (written there).
#[track_caller]
fn assert_close(actual: f64, expected: f64, tolerance: f64) {
    assert!(
        (actual - expected).abs() <= tolerance,
        "expected {expected}, got {actual} (tolerance {tolerance})"
    );
}

#[test]
fn constant_errors_give_the_hand_computed_averages_of_41() {
    let dt = 0.1;
    let mut acc = MetricsAccumulator::new(&scenario(2, dt));
    for k in 0..4 {
        acc.push_truth(&truth(
            k,
            dt,
            &[],
            &[(0.01, -0.02, 0.1), (0.03, 0.04, -0.3)],
        ));
    }
    let m = acc.finish();
    assert_eq!(m.steps, 4);
    assert!(m.finite);
    assert_eq!(m.observer, None);
    // (0.03 + 0.07) / 2 m
    assert_close(m.e_xy_mae_cm, 5.0, 1e-9);
    assert_close(
        m.e_xy_rmse_cm,
        (0.0005_f64.sqrt() + 0.0025_f64.sqrt()) / 2.0 * 100.0,
        1e-9,
    );
    assert_close(m.e_theta_mae_deg, 0.2_f64.to_degrees(), 1e-9);
    assert_close(m.e_theta_rmse_deg, 0.2_f64.to_degrees(), 1e-9);
    assert_eq!(m.vehicles.len(), 2);
    assert_eq!(m.vehicles[0].id, 1);
    assert_eq!(m.vehicles[1].id, 2);
    assert_close(m.vehicles[0].e_xy_mae_cm, 3.0, 1e-9);
    assert_close(m.vehicles[1].e_xy_mae_cm, 7.0, 1e-9);
    assert_close(m.vehicles[0].e_theta_mae_deg, 0.1_f64.to_degrees(), 1e-9);
    assert_close(m.vehicles[1].e_theta_mae_deg, 0.3_f64.to_degrees(), 1e-9);
    assert_eq!(m.vehicles[0].final_gamma_hat, None);
    assert_eq!(m.vehicles[0].max_gamma_hat, None);
    assert!(serde_json::to_string(&m).is_ok());
}

#[test]
fn the_from_5s_averages_of_41_take_the_samples_from_t_5_s_on_only() {
    // dt = 1 s: samples at t = 0..=9; large errors before 5 s, small from 5 s on
    let dt = 1.0;
    let mut s = scenario(2, dt);
    s.time.duration = 10.0;
    let mut acc = MetricsAccumulator::new(&s);
    for k in 0..10 {
        let errors = if k < 5 {
            [(1.0, 1.0, 1.0), (2.0, -2.0, 0.5)]
        } else if k % 2 == 0 {
            [(0.01, 0.0, 0.02), (0.0, 0.03, -0.04)]
        } else {
            [(0.03, 0.0, 0.0), (0.0, -0.01, 0.0)]
        };
        acc.push_truth(&truth(k, dt, &[], &errors));
    }
    let m = acc.finish();
    // 5 samples from t = 5 s (k = 5..=9: three odd, two even)
    // MAE: vehicle 1 (3 * 0.03 + 2 * 0.01) / 5, vehicle 2 (3 * 0.01 + 2 * 0.03) / 5
    assert_close(m.e_xy_mae_cm_from_5s, (0.11 + 0.09) / 10.0 * 100.0, 1e-9);
    assert_close(
        m.e_theta_mae_deg_from_5s,
        (2.0 * 0.02 + 2.0 * 0.04) / 10.0 * 180.0 / std::f64::consts::PI,
        1e-9,
    );
    // RMSE as printed: sum over vehicles of sqrt(sum_k e^2 / (n^2 N))
    let r1 = ((3.0 * 0.0009 + 2.0 * 0.0001) / 20.0_f64).sqrt();
    let r2 = ((3.0 * 0.0001 + 2.0 * 0.0009) / 20.0_f64).sqrt();
    assert_close(m.e_xy_rmse_cm_from_5s, (r1 + r2) * 100.0, 1e-9);
    let t1 = (2.0 * 0.0004 / 20.0_f64).sqrt();
    let t2 = (2.0 * 0.0016 / 20.0_f64).sqrt();
    assert_close(m.e_theta_rmse_deg_from_5s, (t1 + t2).to_degrees(), 1e-9);
    // the whole-run numbers include the start: (5 (2 + 4) + 0.2) / (2 10) m
    assert_close(m.e_xy_mae_cm, 30.2 / 20.0 * 100.0, 1e-9);
    assert_eq!(m.settled_steps, 5);
    // a run shorter than 5 s has no such samples: zeros
    let mut short = MetricsAccumulator::new(&s);
    short.push_truth(&truth(0, dt, &[], &[(1.0, 1.0, 1.0), (1.0, 1.0, 1.0)]));
    let m = short.finish();
    assert_eq!(m.e_xy_mae_cm_from_5s, 0.0);
    assert_eq!(m.e_theta_rmse_deg_from_5s, 0.0);
}

#[test]
fn rmse_of_41_sums_over_vehicles_outside_the_root() {
    let dt = 0.1;
    let mut acc = MetricsAccumulator::new(&scenario(2, dt));
    for k in 0..4 {
        let first = if k == 0 {
            (0.03, 0.0, 0.2)
        } else {
            (0.0, 0.0, 0.0)
        };
        acc.push_truth(&truth(k, dt, &[], &[first, (0.04, 0.0, 0.05)]));
    }
    let m = acc.finish();
    // Per-vehicle RMS: sqrt(0.0009 / 4) = 0.015 m and 0.04 m; mean 0.0275 m.
    assert_close(m.e_xy_rmse_cm, 2.75, 1e-9);
    let pooled_cm = ((0.0009_f64 + 4.0 * 0.0016) / 8.0).sqrt() * 100.0;
    assert!((m.e_xy_rmse_cm - pooled_cm).abs() > 0.2, "pooled form used");
    // Per-vehicle RMS: 0.1 rad and 0.05 rad; mean 0.075 rad.
    assert_close(m.e_theta_rmse_deg, 0.075_f64.to_degrees(), 1e-9);
    let pooled_deg = ((0.04_f64 + 4.0 * 0.0025) / 8.0).sqrt().to_degrees();
    assert!(
        (m.e_theta_rmse_deg - pooled_deg).abs() > 0.1,
        "pooled form used"
    );
    // MAE: (0.03 + 0.16) / 8 m.
    assert_close(m.e_xy_mae_cm, 0.19 / 8.0 * 100.0, 1e-9);
}

#[test]
fn the_first_step_past_the_envelope_is_the_first_e_xy_above_it_after_a_step_within_it() {
    let dt = 0.01;
    let mut acc = MetricsAccumulator::new(&scenario(3, dt));
    for k in 0..8 {
        let mut errors = [(0.0, 0.0, 0.0); 3];
        match k {
            // vehicle 3 starts outside it (the paper's initial errors): that is not leaving it
            0 => errors[2] = (1.2, 0.0, 0.0),
            // vehicle 1 exactly on the envelope (|e_x| + |e_y| = 0.5 m): not past it
            1 => errors[0] = (0.25, -0.25, 0.0),
            // vehicle 2 past it by the sum, though neither component is
            3 => errors[1] = (-0.3, 0.25, 0.0),
            // later and larger: the first crossing stays
            4 => errors[1] = (2.0, 0.0, 0.0),
            // vehicle 1 not finite
            5 => errors[0] = (f64::NAN, 0.0, 0.0),
            // a large heading error alone is not a position error
            6 => errors[2] = (0.0, 0.0, 3.0),
            _ => {}
        }
        acc.push_truth(&truth(k, dt, &[], &errors));
    }
    let v = acc.finish().vehicles;
    let v1 = v[0].first_past_envelope.unwrap();
    assert_eq!(v1.step, 5);
    assert!(v1.e_xy_m.is_nan());
    let v2 = v[1].first_past_envelope.unwrap();
    assert_eq!((v2.step, v2.t), (3, 3.0 * dt));
    assert_close(v2.e_xy_m, 0.55, 1e-15);
    assert_eq!(v[2].first_past_envelope, None);
}

#[test]
fn peaks_over_the_inclusive_disturbance_window_and_mesh_ratio() {
    let dt = 0.5;
    let mut s = scenario(3, dt);
    s.metrics.disturbance_window = [1.0, 2.0];
    let mut acc = MetricsAccumulator::new(&s);
    for k in 0..=6 {
        let mut errors = [(0.0, 0.0, 0.0); 3];
        match k {
            // t = 0.5 and 2.5: outside the window.
            1 => errors = [(10.0, 10.0, 10.0); 3],
            5 => errors[2] = (5.0, -5.0, 5.0),
            // t = 1.0: the window's start.
            2 => {
                errors[0] = (-0.02, 0.0, 0.1);
                errors[1] = (0.0, 0.05, 0.0);
            }
            3 => {
                errors[1] = (0.01, 0.0, 0.0);
                errors[2] = (0.0, -0.02, 0.0);
            }
            // t = 2.0: the window's end.
            4 => errors[2] = (0.03, 0.0, 0.0),
            _ => {}
        }
        acc.push_truth(&truth(k, dt, &[], &errors));
    }
    let m = acc.finish();
    let v = &m.vehicles;
    assert_close(v[0].peak_e_x_cm, 2.0, 1e-9);
    assert_close(v[0].peak_e_y_cm, 0.0, 0.0);
    assert_close(v[0].peak_e_theta_deg, 0.1_f64.to_degrees(), 1e-9);
    assert_close(v[1].peak_e_x_cm, 1.0, 1e-9);
    assert_close(v[1].peak_e_y_cm, 5.0, 1e-9);
    assert_close(v[2].peak_e_x_cm, 3.0, 1e-9);
    assert_close(v[2].peak_e_y_cm, 2.0, 1e-9);
    assert_close(v[0].mesh_ratio_x.unwrap(), 0.5, 1e-12);
    assert_eq!(v[0].mesh_ratio_y, None, "peak of vehicle 1 is 0");
    assert_close(v[1].mesh_ratio_x.unwrap(), 3.0, 1e-12);
    assert_close(v[1].mesh_ratio_y.unwrap(), 0.4, 1e-12);
    assert_eq!(v[2].mesh_ratio_x, None, "tail vehicle");
    assert_eq!(v[2].mesh_ratio_y, None, "tail vehicle");
    // the run's worst over every follower and both axes: vehicle 2's x
    assert_close(m.worst_mesh_ratio().unwrap(), 3.0, 1e-12);
}

#[test]
fn path_departure_from_a_straight_path_and_its_backward_ray() {
    let dt = 0.1;
    let mut s = scenario(2, dt);
    s.metrics.path_departure_window = [0.5, 1.0e9];
    let mut acc = MetricsAccumulator::new(&s);
    for k in 0..=30_u64 {
        // Moves along +x at 1 m/s, stands still over steps 5..=8.
        let leader_x = match k {
            0..=5 => k as f64 * 0.1,
            6..=8 => 0.5,
            _ => 0.5 + (k - 8) as f64 * 0.1,
        };
        // 1 m behind, 0.3 m to the left (1 m at the start, before path_departure_from).
        let follower_y = if k == 0 { 1.0 } else { 0.3 };
        let vehicles = [
            (leader_x, 0.0, 0.0),
            (leader_x - 1.0, follower_y, 0.0),
            // Behind the path's start: 0.5 m from the backward ray, 2.06 m from its start.
            (-2.0, -0.5, 0.0),
        ];
        acc.push_truth(&truth(k, dt, &vehicles, &[(0.0, 0.0, 0.0); 2]));
    }
    let m = acc.finish();
    assert_close(m.vehicles[0].path_departure_cm, 30.0, 1e-9);
    assert_close(m.vehicles[0].path_departure_all_cm, 100.0, 1e-9);
    assert_close(m.vehicles[1].path_departure_cm, 50.0, 1e-9);
    assert_close(m.vehicles[1].path_departure_all_cm, 50.0, 1e-9);
}

#[test]
fn backward_ray_follows_the_leaders_initial_heading() {
    let dt = 0.1;
    let mut s = scenario(1, dt);
    s.metrics.path_departure_window = [0.0, 1.0e9];
    let mut acc = MetricsAccumulator::new(&s);
    let heading = std::f64::consts::FRAC_PI_2;
    for k in 0..10 {
        let vehicles = [(0.0, k as f64 * 0.1, heading), (0.2, -1.0, heading)];
        acc.push_truth(&truth(k, dt, &vehicles, &[(0.0, 0.0, 0.0)]));
    }
    let m = acc.finish();
    assert_close(m.vehicles[0].path_departure_cm, 20.0, 1e-9);
}

#[test]
fn path_departure_from_a_circular_path() {
    let dt = 0.1;
    let radius = 10.0;
    let mut s = scenario(2, dt);
    s.metrics.path_departure_window = [5.0, 1.0e9];
    let mut acc = MetricsAccumulator::new(&s);
    // Centre (0, R): the leader starts at the origin heading along +x and turns left.
    let on_circle = |r: f64, angle: f64| (r * angle.sin(), radius - r * angle.cos(), angle);
    for k in 0..=200 {
        let phi = k as f64 * 0.01;
        let vehicles = [
            on_circle(radius, phi),
            on_circle(radius + 0.5, phi - 0.2),
            on_circle(radius - 0.5, phi - 0.4),
        ];
        acc.push_truth(&truth(k, dt, &vehicles, &[(0.0, 0.0, 0.0); 2]));
    }
    let m = acc.finish();
    // 0.5 m from the arc; the chords of 0.01 rad sag by R (1 - cos 0.005) = 0.0125 cm.
    assert_close(m.vehicles[0].path_departure_cm, 50.0, 0.02);
    assert_close(m.vehicles[1].path_departure_cm, 50.0, 0.02);
    assert!(m.vehicles[0].path_departure_all_cm < 50.02);
}

#[test]
fn estimation_error_is_the_residual_of_14_minus_the_estimate() {
    let dt = 0.1;
    let mut s = scenario(2, dt);
    s.metrics.observer_from = 0.5;
    s.metrics.observer_steady = [0.5, 0.9];
    let mut acc = MetricsAccumulator::new(&s);
    // e-bar(k) = c k dt, so Delta = c - Gamma.
    let c = [0.5, -0.2, 0.1];
    // Vehicle 1: Delta = (0.3, -0.3, 0.1), Delta-tilde = (0.05, 0, 0.05).
    // Vehicle 2: Delta = (0.4, -0.1, -0.1), Delta-tilde = (-0.05, -0.1, 0).
    let gamma = [[0.2, 0.1, 0.0], [0.1, -0.1, 0.2]];
    let delta_hat = [[0.25, -0.3, 0.05], [0.45, 0.0, -0.1]];
    for k in 0..=10_u64 {
        for vehicle in [2_u32, 1] {
            let i = vehicle as usize - 1;
            let g = 0.1 * k.min(10 - k) as f64;
            acc.push_observer(&ObserverTelemetry {
                step: k,
                vehicle,
                e_bar: c.map(|c| c * k as f64 * dt),
                gamma: gamma[i],
                delta_hat: delta_hat[i],
                gamma_hat: if vehicle == 1 {
                    [g, 2.0 * g, 3.0 * g]
                } else {
                    [1.0; 3]
                },
                ..Default::default()
            });
        }
    }
    let m = acc.finish();
    assert_eq!(m.steps, 0);
    assert!(m.finite);
    let o = m.observer.expect("telemetry was pushed");
    // sum_i |Delta-tilde_pi| / n: 0.05 m/s, 0.05 m/s, 0.025 rad/s.
    for (channel, expected) in [(&o.x, 5.0), (&o.y, 5.0), (&o.theta, 0.025_f64.to_degrees())] {
        assert_close(channel.mae, expected, 1e-9);
        assert_close(channel.rmse, expected, 1e-9);
        assert_close(channel.peak, expected, 1e-9);
    }
    let v = &m.vehicles;
    let final_1 = v[0].final_gamma_hat.unwrap();
    let max_1 = v[0].max_gamma_hat.unwrap();
    for actual in final_1 {
        assert_close(actual, 0.0, 1e-12);
    }
    for (actual, expected) in max_1.into_iter().zip([0.5, 1.0, 1.5]) {
        assert_close(actual, expected, 1e-12);
    }
    assert_eq!(v[1].final_gamma_hat, Some([1.0; 3]));
    assert_eq!(v[1].max_gamma_hat, Some([1.0; 3]));
}

#[test]
fn estimation_error_takes_gamma_and_delta_hat_of_the_earlier_sample() {
    let dt = 0.1;
    let mut s = scenario(1, dt);
    s.metrics.observer_from = 0.5;
    let mut acc = MetricsAccumulator::new(&s);
    for k in 0..=10_u64 {
        // e-bar_x(k) = 0.5 k dt, Gamma_x(k) = 0.1 k, Delta-hat = 0:
        // Delta-tilde_x(k) = 0.5 - 0.1 k.
        acc.push_observer(&ObserverTelemetry {
            step: k,
            vehicle: 1,
            e_bar: [0.5 * k as f64 * dt, 0.0, 0.0],
            gamma: [0.1 * k as f64, 0.0, 0.0],
            ..Default::default()
        });
    }
    let x = acc.finish().observer.unwrap().x;
    // Steps 5..=9: |Delta-tilde_x| = 0, 0.1, 0.2, 0.3, 0.4 m/s.
    assert_close(x.mae, 20.0, 1e-9);
    assert_close(x.rmse, 0.06_f64.sqrt() * 100.0, 1e-9);
    // Steps 0..=4: 0.5 down to 0.1 m/s.
    assert_close(x.peak, 50.0, 1e-9);
}

#[test]
fn settling_time_into_the_steady_noise_band() {
    let dt = 0.1;
    let mut s = scenario(1, dt);
    s.metrics.observer_from = 2.0;
    s.metrics.observer_steady = [2.0, 2.95];
    let mut acc = MetricsAccumulator::new(&s);
    // Steady interval (steps 20..=29): 0.01, 0.03 alternating, mean 0.02, sigma 0.01,
    // band 0.03; then 0.02 up to step 39.
    let steady = |k: u64| match k {
        20..=29 => [0.01, 0.03][k as usize % 2],
        _ => 0.02,
    };
    // x: decays, leaves the band for the last time at step 7 (t = 0.7), then noise.
    let x = |k: u64| match k {
        0..=5 => 0.5_f64.powi(k as i32),
        6 => 0.02,
        7 => 0.035,
        8..=19 => [0.015, 0.025][k as usize % 2],
        _ => steady(k),
    };
    // y: still outside the band at the last transient sample.
    let y = |k: u64| if k < 20 { 0.5 } else { steady(k) };
    // theta: always inside the band.
    let theta = |k: u64| if k < 20 { 0.02 } else { steady(k) };
    for k in 0..=40 {
        // e-bar = Gamma = 0, so Delta-tilde = -Delta-hat.
        acc.push_observer(&ObserverTelemetry {
            step: k,
            vehicle: 1,
            delta_hat: [-x(k), -y(k), -theta(k)],
            ..Default::default()
        });
    }
    let o = acc.finish().observer.unwrap();
    // Over steps 20..=39: mean 0.02; mean square (5e-4 + 45e-4 + 40e-4) / 20.
    let rmse = (0.009_f64 / 20.0).sqrt();
    assert_close(o.x.mae, 2.0, 1e-9);
    assert_close(o.x.rmse, rmse * 100.0, 1e-9);
    assert_close(o.x.peak, 100.0, 1e-9);
    assert_close(o.x.settling_time_s.unwrap(), 0.8, 1e-9);
    assert_close(o.y.peak, 50.0, 1e-9);
    assert_eq!(o.y.settling_time_s, None);
    assert_close(o.theta.mae, 0.02_f64.to_degrees(), 1e-9);
    assert_close(o.theta.rmse, rmse.to_degrees(), 1e-9);
    assert_close(o.theta.peak, 0.02_f64.to_degrees(), 1e-9);
    assert_close(o.theta.settling_time_s.unwrap(), 0.0, 1e-12);
}

#[test]
fn non_finite_values_are_flagged_without_panicking() {
    let dt = 0.1;
    let mut acc = MetricsAccumulator::new(&scenario(1, dt));
    acc.push_truth(&truth(
        0,
        dt,
        &[(0.0, 0.0, 0.0), (-1.0, 0.0, 0.0)],
        &[(0.0, 0.0, 0.0)],
    ));
    acc.push_truth(&truth(
        1,
        dt,
        &[(f64::NAN, 0.0, 0.0), (f64::INFINITY, 0.0, 0.0)],
        &[(f64::NAN, 0.0, 0.0)],
    ));
    acc.push_observer(&ObserverTelemetry {
        step: 0,
        vehicle: 1,
        ..Default::default()
    });
    let m = acc.finish();
    assert!(!m.finite);
    assert_eq!(m.steps, 2);
    assert!(m.observer.is_some());
}

#[test]
fn an_empty_run_gives_zeros() {
    let m = MetricsAccumulator::new(&scenario(3, 0.1)).finish();
    assert_eq!(m.steps, 0);
    assert!(m.finite);
    assert_close(m.e_xy_mae_cm, 0.0, 0.0);
    assert_close(m.e_xy_rmse_cm, 0.0, 0.0);
    assert_close(m.vehicles[0].path_departure_all_cm, 0.0, 0.0);
    assert_eq!(m.vehicles.len(), 3);
    assert_eq!(m.observer, None);
}

#[test]
fn deadline_misses_are_counted_per_vehicle_and_each_link_keeps_its_round_trip() {
    let mut acc = MetricsAccumulator::new(&scenario(3, 0.1));
    let miss = |v| Event::new(1, 0.1, v, EventDetail::DeadlineMiss {});
    for v in [Some(3), Some(3), Some(1), None, Some(9)] {
        acc.event(&miss(v)).unwrap();
    }
    let link = |p50_us| EventDetail::LinkLatency {
        samples: 7,
        p50_us,
        p99_us: 2.0 * p50_us,
        max_us: 3.0 * p50_us,
    };
    acc.event(&Event::new(5, 0.5, Some(3), link(100.0)))
        .unwrap();
    acc.event(&Event::new(9, 0.9, Some(3), link(150.0)))
        .unwrap();
    let m = acc.finish();
    // a miss without a vehicle, or of one beyond the platoon, counts in the total only
    assert_eq!(m.deadline_misses, 5);
    assert_eq!(m.deadline_misses_by_vehicle, vec![0, 1, 0, 2]);
    assert_eq!(
        m.link_round_trip.len(),
        2,
        "a link that came back is its own entry"
    );
    assert_eq!(m.link_round_trip[1].vehicle, 3);
    assert_close(m.link_round_trip[1].p99_us, 300.0, 0.0);
    assert_eq!(m.link_round_trip[0].samples, 7);
}

/// The plant rows of one step with the true disturbances of followers 1 and 2 (`known`).
fn disturbance_rows(step: u64, known: bool) -> Vec<PlantRow> {
    let d = |id: u32, delta: [f64; 3], e_dot: [f64; 3]| platoon_model::TrueDisturbance {
        id,
        known: u32::from(known),
        delta,
        e_dot,
    };
    let row = |disturbance| PlantRow {
        step,
        disturbance,
        ..PlantRow::default()
    };
    vec![
        row(Default::default()),
        row(d(1, [0.1, 0.2, 0.3], [9.0, 9.0, 9.0])),
        row(d(2, [0.2, 0.0, 0.1], [0.05, -0.1, 7.0])),
    ]
}

#[test]
fn true_estimation_error_is_delta_of_10_to_12_from_the_plant_minus_the_estimate() {
    // lambda = 0.9. Vehicle 1 (q in effect 1, theta_pse = 0.02 k, so theta_pse-dot = 0.2):
    // Delta = (0.9 * 0.1 - 0.05, 0.9 * 0.2 + 0.1, 0.3 - 0.2) = (0.04, 0.28, 0.1) with the rear's
    // e-dot (0.05, -0.1); its own e-dot (9.0) does not enter. Delta-hat = (0.1, 0.25, 0.05):
    // Delta-tilde = (0.06, 0.03, 0.05).
    // Vehicle 2, the tail (q = 0, theta_pse = 3.1 + 0.02 k wrapped to (-pi, pi], rate 0.2):
    // Delta = (0.18, 0, -0.1), Delta-hat = (0.18, 0.02, 0): Delta-tilde = (0, 0.02, 0.1).
    // The mean over the two: 3 cm/s, 2.5 cm/s, 0.075 rad/s.
    let dt = 0.1;
    let mut s = scenario(2, dt);
    s.controller.lambda = 0.9;
    s.metrics.observer_from = 0.5;
    s.metrics.observer_steady = [0.5, 0.9];
    let run = |known: bool, rows: bool| {
        let mut acc = MetricsAccumulator::new(&s);
        for k in 0..=10_u64 {
            for (vehicle, q, theta_pse, delta_hat) in [
                (1_u32, 1.0, 0.02 * k as f64, [0.1, 0.25, 0.05]),
                (2, 0.0, wrap_pi(3.1 + 0.02 * k as f64), [0.18, 0.02, 0.0]),
            ] {
                acc.push_observer(&ObserverTelemetry {
                    step: k,
                    vehicle,
                    q_coupling: q,
                    theta_pse,
                    delta_hat,
                    ..Default::default()
                });
            }
            if rows {
                acc.push_disturbance(&disturbance_rows(k, known));
            }
        }
        acc.finish().observer.expect("telemetry was pushed")
    };
    let o = run(true, true);
    assert_eq!(o.form, RESIDUAL_FORM);
    let t = o
        .true_disturbance
        .expect("the rows carry the true disturbances");
    assert_eq!(t.form, TRUE_FORM);
    for (channel, expected) in [(&t.x, 3.0), (&t.y, 2.5), (&t.theta, 0.075_f64.to_degrees())] {
        assert_close(channel.mae, expected, 1e-9);
        assert_close(channel.rmse, expected, 1e-9);
        assert_close(channel.peak, expected, 1e-9);
    }
    // rows without the true disturbances (an older recording), or none: no true form
    assert_eq!(run(false, true).true_disturbance, None);
    assert_eq!(run(true, false).true_disturbance, None);
}

fn wrap_pi(a: f64) -> f64 {
    platoon_model::geometry::wrap_angle(a)
}
