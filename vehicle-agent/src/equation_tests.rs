//! One test per equation of the geometry and the coupled error dynamics, (2)-(6), (10)-(14),
//! of the follower pipeline's use of (2), (3), (7), (8), and of the leader's reference (40),
//! (44), against values written out by hand from the printed equations (not the code's
//! helpers), at generic points: alpha, alpha-dot, q, the rear errors and every disturbance of
//! (1) non-zero, asymmetric values. Tolerance 1e-12 relative (`close`), except for the
//! derivative checks, which compare a fourth-order central difference (step 1e-3, error about
//! 1e-12) against the printed right-hand sides at 1e-9; every term checked there is 1e-3 or
//! more, so a flipped sign fails by six orders of magnitude.

use crate::follower::FollowerAgent;
use crate::laws::{phi, Command, FollowerStep, PlatoonController, ProposedLaw};
use crate::leader::{leader_control, LeaderReference};
use crate::neighbours::Side;
use platoon_model::geometry::{
    arc_angle, relative_errors, relative_errors_from_sensed, relative_pose, target_posture,
    Posture, RelativeErrors, RelativePose,
};
use platoon_model::lumped;
use platoon_model::{
    Beacon, ControllerVariant, NeighbourInfo, ObserverTelemetry, Scenario, ScenarioSource,
    SensorSample,
};

/// |got - want| <= 1e-12 (1 + |want|): the tolerance of every equation test of the crate (the
/// modules `equation_tests` of `laws` and `observer` use it too).
#[track_caller]
pub(crate) fn close(got: f64, want: f64, what: &str) {
    assert!(
        (got - want).abs() <= 1e-12 * (1.0 + want.abs()),
        "{what}: got {got}, want {want} (diff {:e})",
        got - want
    );
}

#[track_caller]
fn close_fd(got: f64, want: f64, what: &str) {
    assert!(
        (got - want).abs() <= 1e-9 * (1.0 + want.abs()),
        "{what}: got {got}, want {want} (diff {:e})",
        got - want
    );
}

/// Fourth-order central difference of `f` at `t`.
fn derivative(f: &dyn Fn(f64) -> f64, t: f64) -> f64 {
    let h = 1e-3;
    (f(t - 2.0 * h) - 8.0 * f(t - h) + 8.0 * f(t + h) - f(t + 2.0 * h)) / (12.0 * h)
}

const L: f64 = 0.5;
const LAMBDA: f64 = 0.93;
const Q: f64 = 1.07;

/// A vehicle of (1) with constant inputs v, omega and constant disturbances delta_v,
/// delta_omega: it drives a circle at v + delta_v, omega + delta_omega.
#[derive(Debug, Clone, Copy)]
struct Vehicle {
    x0: f64,
    y0: f64,
    th0: f64,
    v: f64,
    dv: f64,
    w: f64,
    dw: f64,
}

impl Vehicle {
    fn at(&self, t: f64) -> Posture {
        let (sp, wp) = (self.v + self.dv, self.w + self.dw);
        let th = self.th0 + wp * t;
        Posture::new(
            self.x0 + sp / wp * (th.sin() - self.th0.sin()),
            self.y0 - sp / wp * (th.cos() - self.th0.cos()),
            th,
        )
    }
}

const PRED: Vehicle = Vehicle {
    x0: 1.0,
    y0: 2.0,
    th0: 0.3,
    v: 3.04,
    dv: 0.11,
    w: 0.21,
    dw: -0.07,
};
const OWN: Vehicle = Vehicle {
    x0: 0.62,
    y0: 1.55,
    th0: 0.24,
    v: 2.87,
    dv: -0.06,
    w: -0.13,
    dw: 0.05,
};
const REAR: Vehicle = Vehicle {
    x0: 0.2,
    y0: 1.2,
    th0: 0.18,
    v: 2.95,
    dv: 0.04,
    w: 0.09,
    dw: 0.03,
};

/// alpha of the own target (from the predecessor) and of the rear's target (from the own
/// vehicle), arbitrary smooth functions of t, and their derivatives.
fn alpha_own(t: f64) -> f64 {
    0.067 + 0.03 * (2.0 * t).sin()
}
fn alpha_own_dot(t: f64) -> f64 {
    0.06 * (2.0 * t).cos()
}
fn alpha_rear(t: f64) -> f64 {
    -0.04 + 0.02 * (3.0 * t).cos()
}

/// (2) by hand.
fn target_by_hand(p: &Posture, alpha: f64) -> Posture {
    Posture::new(
        p.x - L * (p.theta - alpha / 2.0).cos(),
        p.y - L * (p.theta - alpha / 2.0).sin(),
        p.theta - alpha,
    )
}

/// (3) by hand: the rotation by theta_{i-1} - alpha of the offset from the target (2).
fn errors_by_hand(me: &Posture, pred: &Posture, alpha: f64) -> RelativeErrors {
    let d = target_by_hand(pred, alpha);
    let r = pred.theta - alpha;
    RelativeErrors {
        e_x: r.cos() * (me.x - d.x) + r.sin() * (me.y - d.y),
        e_y: -r.sin() * (me.x - d.x) + r.cos() * (me.y - d.y),
        e_theta: me.theta - d.theta,
    }
}

fn own_errors(t: f64) -> RelativeErrors {
    errors_by_hand(&OWN.at(t), &PRED.at(t), alpha_own(t))
}
fn rear_errors(t: f64) -> RelativeErrors {
    errors_by_hand(&REAR.at(t), &OWN.at(t), alpha_rear(t))
}

#[test]
fn eq_2_target_posture_and_arc_angle_have_each_term_of_the_printed_form() {
    let p = PRED.at(0.8);
    let alpha = alpha_own(0.8);
    let got = target_posture(&p, L, alpha);
    let want = target_by_hand(&p, alpha);
    close(got.x, want.x, "x_d");
    close(got.y, want.y, "y_d");
    close(got.theta, want.theta, "theta_d");
    // alpha = 2 atan(l kappa / sqrt(4 - l^2 kappa^2)), kappa = omega / v
    for kappa in [0.21 / 3.04, -1.7, 2.9] {
        let want = 2.0 * (L * kappa / (4.0 - L * L * kappa * kappa).sqrt()).atan();
        close(arc_angle(L, kappa), want, "alpha");
    }
}

#[test]
fn eq_3_relative_errors_rotate_the_offset_from_the_target_by_theta_minus_alpha() {
    let t = 0.8;
    let (me, pred, alpha) = (OWN.at(t), PRED.at(t), alpha_own(t));
    let want = errors_by_hand(&me, &pred, alpha);
    assert!(want.e_x.abs() > 1e-2 && want.e_y.abs() > 1e-2 && want.e_theta.abs() > 1e-2);
    let global = relative_errors(&me, &target_posture(&pred, L, alpha));
    let sensed = relative_errors_from_sensed(&relative_pose(&me, &pred), L, alpha);
    for (got, how) in [(global, "global"), (sensed, "sensed")] {
        close(got.e_x, want.e_x, &format!("e_x, {how}"));
        close(got.e_y, want.e_y, &format!("e_y, {how}"));
        close(got.e_theta, want.e_theta, &format!("e_theta, {how}"));
    }
}

/// delta_x, delta_y, delta_theta of (7), by hand, for the own vehicle at t.
fn deltas_7(t: f64) -> [f64; 3] {
    let e = own_errors(t);
    let a = alpha_own(t);
    [
        PRED.dw * (e.e_y - L * (a / 2.0).sin()) + OWN.dv * e.e_theta.cos() - PRED.dv * a.cos(),
        PRED.dw * (L * (a / 2.0).cos() - e.e_x) + OWN.dv * e.e_theta.sin() - PRED.dv * a.sin(),
        OWN.dw - PRED.dw,
    ]
}

#[test]
fn eq_4_to_6_error_dynamics_with_disturbances_are_v_terms_plus_phi_plus_delta() {
    for t in [0.3, 0.8, 1.9] {
        let e = own_errors(t);
        let fd = [
            derivative(&|t| own_errors(t).e_x, t),
            derivative(&|t| own_errors(t).e_y, t),
            derivative(&|t| own_errors(t).e_theta, t),
        ];
        // the first (long) lines of (4) and (5), and (6)
        let (p, me) = (PRED.at(t), OWN.at(t));
        let (a, ad) = (alpha_own(t), alpha_own_dot(t));
        let wp = PRED.w + PRED.dw - ad;
        let m = PRED.w + PRED.dw - ad / 2.0;
        let bx = (OWN.v + OWN.dv) * me.theta.cos()
            - (PRED.v + PRED.dv) * p.theta.cos()
            - L * m * (p.theta - a / 2.0).sin();
        let by = (OWN.v + OWN.dv) * me.theta.sin() - (PRED.v + PRED.dv) * p.theta.sin()
            + L * m * (p.theta - a / 2.0).cos();
        let r = p.theta - a;
        close_fd(fd[0], wp * e.e_y + r.cos() * bx + r.sin() * by, "(4) long");
        close_fd(fd[1], -wp * e.e_x - r.sin() * bx + r.cos() * by, "(5) long");
        close_fd(
            fd[2],
            OWN.w + OWN.dw - PRED.w - PRED.dw + ad,
            "(6) first line",
        );
        // the last lines: v cos e_theta + Phi (the code's, from the commands) + delta (7)
        let phi = phi(PRED.v, PRED.w, a, ad, L, &e);
        let d = deltas_7(t);
        // the shared functions the plant's true disturbances are computed with
        let sd = |delta_v, delta_omega| lumped::SpeedDisturbance {
            delta_v,
            delta_omega,
        };
        let shared = lumped::deltas(L, a, &e, sd(OWN.dv, OWN.dw), sd(PRED.dv, PRED.dw));
        let rates = lumped::error_rates(OWN.v, OWN.w, &e, &phi, &shared);
        for p in 0..3 {
            close(shared[p], d[p], "lumped::deltas, (7)");
            close_fd(fd[p], rates[p], "lumped::error_rates, (4)-(6)");
        }
        close_fd(fd[0], OWN.v * e.e_theta.cos() + phi.x + d[0], "(4)");
        close_fd(fd[1], OWN.v * e.e_theta.sin() + phi.y + d[1], "(5)");
        close_fd(fd[2], OWN.w + phi.theta + d[2], "(6)");
        assert!(d.iter().all(|x| x.abs() > 1e-3), "disturbances {d:?}");
    }
}

#[test]
fn eq_10_to_14_coupled_error_dynamics_are_the_laws_gamma_plus_the_lumped_disturbance() {
    // e-bar = lambda e - q e_rear (8) and e-bar_theta = e_theta - theta_pse (9), with an
    // arbitrary theta_pse(t); their derivatives are Gamma + Delta (13)-(14), Gamma the law's
    // (x, y rows) and Delta_x = lambda delta_x - q e_x,rear', Delta_theta = delta_theta -
    // theta_pse'.
    let theta_pse = |t: f64| 0.02 + 0.05 * t * t;
    let theta_pse_dot = |t: f64| 0.1 * t;
    let mut spec = Scenario::paper_sim().controller;
    spec.lambda = LAMBDA;
    for t in [0.3, 0.8, 1.9] {
        let e = own_errors(t);
        let (a, ad) = (alpha_own(t), alpha_own_dot(t));
        let phi = phi(PRED.v, PRED.w, a, ad, L, &e);
        let er = rear_errors(t);
        let step = FollowerStep {
            t,
            v: OWN.v,
            e,
            e_bar_x: LAMBDA * e.e_x - Q * er.e_x,
            e_bar_y: LAMBDA * e.e_y - Q * er.e_y,
            phi,
            phi_feedforward: phi,
            v_pred: PRED.v,
            omega_pred: PRED.w,
            alpha_dot: ad,
        };
        let mut law = ProposedLaw::new(&spec, true, 0.001);
        let mut tm = ObserverTelemetry::default();
        law.control(&step, &mut tm);
        let d = deltas_7(t);
        let fd_bar_x = derivative(&|t| LAMBDA * own_errors(t).e_x - Q * rear_errors(t).e_x, t);
        let fd_bar_y = derivative(&|t| LAMBDA * own_errors(t).e_y - Q * rear_errors(t).e_y, t);
        let fd_bar_theta = derivative(&|t| own_errors(t).e_theta - theta_pse(t), t);
        let delta_x = LAMBDA * d[0] - Q * derivative(&|t| rear_errors(t).e_x, t);
        let delta_y = LAMBDA * d[1] - Q * derivative(&|t| rear_errors(t).e_y, t);
        let delta_theta = d[2] - theta_pse_dot(t);
        let rear_rates = [
            derivative(&|t| rear_errors(t).e_x, t),
            derivative(&|t| rear_errors(t).e_y, t),
        ];
        let shared = lumped::lumped_disturbance(LAMBDA, Q, &d, rear_rates, theta_pse_dot(t));
        close(shared[0], delta_x, "lumped::lumped_disturbance, Delta_x");
        close(shared[1], delta_y, "lumped::lumped_disturbance, Delta_y");
        close(
            shared[2],
            delta_theta,
            "lumped::lumped_disturbance, Delta_theta",
        );
        // (10), (11) written out, and as Gamma + Delta with the law's Gamma
        close_fd(
            fd_bar_x,
            LAMBDA * OWN.v * e.e_theta.cos() + LAMBDA * phi.x + delta_x,
            "(10)",
        );
        close_fd(fd_bar_x, tm.gamma[0] + delta_x, "(13) x row");
        close_fd(
            fd_bar_y,
            LAMBDA * OWN.v * e.e_theta.sin() + LAMBDA * phi.y + delta_y,
            "(11)",
        );
        close_fd(fd_bar_y, tm.gamma[1] + delta_y, "(13) y row");
        close_fd(fd_bar_theta, OWN.w + phi.theta + delta_theta, "(12)");
    }
}

/// A 3-follower scenario with generic lambda and q, neighbours' beacons as sent, no noise.
/// A law that keeps every step it is given.
#[derive(Clone, Default)]
struct Spy(std::sync::Arc<std::sync::Mutex<Vec<FollowerStep>>>);

impl PlatoonController for Spy {
    fn control(&mut self, step: &FollowerStep, _tm: &mut ObserverTelemetry) -> Command {
        self.0.lock().unwrap().push(*step);
        Command::default()
    }
}

#[test]
fn variant_leader_speed_the_pipeline_feeds_forward_eq_7_phi_with_the_leaders_speed_of_eq_40() {
    // the paper's variant: the feed-forward is Phi itself; `leader_speed`: Phi of (7) with
    // v_0(t) of (40) (here with an acceleration, so v_0 changes) in place of v_i-1, which
    // changes Phi_x by -(v_0 - v_i-1) cos alpha and Phi_y by -(v_0 - v_i-1) sin alpha only
    for variant in [ControllerVariant::Paper, ControllerVariant::LeaderSpeed] {
        let mut s = Scenario::paper_sim();
        s.controller.variant = variant;
        s.noise.velocity_ratio = 0.0;
        s.noise.omega_ratio = 0.0;
        s.leader.acceleration = vec![platoon_model::AccelSegment {
            start: 0.0,
            end: 1.0,
            m_per_s2: 0.8,
        }];
        let spy = Spy::default();
        let mut f = FollowerAgent::with_controller(&s, 2, spy.clone());
        let reference = LeaderReference::new(&s);
        let mut alphas = Vec::new();
        for k in 0..60u64 {
            let beacon = |vehicle: u32| Beacon {
                step: k.saturating_sub(1),
                vehicle,
                announce: u8::from(k == 0),
                coupled_law: 1, // the rear neighbour runs the coupled law: (8) couples it
                v: 3.1,
                omega: 0.35,
                e_x: 0.01,
                e_y: -0.02,
                ..Beacon::default()
            };
            f.receive(Side::Predecessor, &beacon(1));
            f.receive(Side::Rear, &beacon(3));
            let sensor = SensorSample {
                step: k,
                vehicle: 2,
                has_predecessor: 1,
                predecessor: platoon_model::geometry::RelativePose {
                    x: 0.53,
                    y: 0.04,
                    theta: 0.02,
                },
                v: 2.95,
                omega: 0.3,
                ..SensorSample::default()
            };
            alphas.push(f.step(&sensor).telemetry.expect("a follower's").alpha);
        }
        let steps = spy.0.lock().unwrap().clone();
        assert_eq!(steps.len(), 60);
        for (k, st) in steps.iter().enumerate().skip(1) {
            let (ff, phi) = (st.phi_feedforward, st.phi);
            match variant {
                ControllerVariant::Paper => assert_eq!(ff, phi, "step {k}"),
                ControllerVariant::LeaderSpeed => {
                    let dv = reference.speed(st.t) - st.v_pred;
                    assert!(dv.abs() > 0.05, "step {k}: not generic, {dv}");
                    let a = alphas[k];
                    assert!(a.abs() > 1e-3, "step {k}: alpha {a}");
                    close(ff.x - phi.x, -dv * a.cos(), "Phi_x(v_0) - Phi_x(v_i-1)");
                    close(ff.y - phi.y, -dv * a.sin(), "Phi_y(v_0) - Phi_y(v_i-1)");
                    assert_eq!(ff.theta, phi.theta);
                }
            }
        }
    }
}

fn pipeline_scenario() -> Scenario {
    let mut s = Scenario::paper_sim();
    s.platoon.followers = 3;
    s.controller.lambda = LAMBDA;
    s.controller.q = Q;
    s.controller.neighbours = NeighbourInfo::Beacons;
    s.noise.velocity_ratio = 0.0;
    s.noise.omega_ratio = 0.0;
    s
}

#[test]
fn eq_2_3_7_8_the_follower_pipeline_feeds_the_law_the_printed_alpha_errors_phi_and_coupling() {
    // Follower 1 of 3 (it has a rear neighbour): alpha from the filtered curvature of the
    // predecessor's beacon (the filter is ours: tau kappa_f' = kappa - kappa_f, exact for a
    // held input, its first sample at rest), (2)-(3) from the sensed pose, (8) with the rear
    // beacon's errors, (7), and Gamma (13) from them; step 1 has alpha-dot != 0.
    let s = pipeline_scenario();
    let (h, tau) = (s.time.dt, s.controller.curvature_tau);
    let mut f = FollowerAgent::new(&s, 1);
    let pose = RelativePose {
        x: 0.55,
        y: 0.04,
        theta: 0.08,
    };
    let (v, vp, rear) = (2.87, 3.04, (0.012, 0.026));
    let omegas = [0.21, 0.35];
    let mut kappa_f = 0.0;
    for (k, &wp) in omegas.iter().enumerate() {
        let k = k as u64;
        let announce = u8::from(k == 0);
        let step = k.saturating_sub(1);
        f.receive(
            Side::Predecessor,
            &Beacon {
                step,
                vehicle: 0,
                announce,
                v: vp,
                omega: wp,
                ..Beacon::default()
            },
        );
        f.receive(
            Side::Rear,
            &Beacon {
                step,
                vehicle: 2,
                announce,
                coupled_law: 1, // a proposed rear neighbour: (8) couples its errors
                v: 2.9,
                e_x: rear.0,
                e_y: rear.1,
                e_theta: 0.01,
                ..Beacon::default()
            },
        );
        let sensor = SensorSample {
            step: k,
            vehicle: 1,
            has_predecessor: 1,
            predecessor: pose,
            v,
            omega: 0.1,
            ..SensorSample::default()
        };
        let out = f.step(&sensor);
        let tm = out.telemetry.expect("a follower reports telemetry");
        // the curvature filter and alpha, alpha-dot of (2)
        let kappa = wp / vp;
        let kappa_dot = if k == 0 {
            kappa_f = kappa;
            0.0
        } else {
            kappa_f += (1.0 - (-h / tau).exp()) * (kappa - kappa_f);
            (kappa - kappa_f) / tau
        };
        let alpha = 2.0 * (L * kappa_f / (4.0 - L * L * kappa_f * kappa_f).sqrt()).atan();
        let alpha_dot = L * kappa_dot / (1.0 - (L * kappa_f / 2.0).powi(2)).sqrt();
        close(tm.alpha, alpha, "alpha (2)");
        close(tm.alpha_dot, alpha_dot, "alpha-dot");
        assert_eq!(k == 0, alpha_dot == 0.0);
        // (2), (3) with the follower at the origin of its own frame
        let pred = Posture::new(pose.x, pose.y, pose.theta);
        let e = errors_by_hand(&Posture::default(), &pred, alpha);
        // (8) with the rear beacon's errors, q in force
        assert_eq!(tm.q_coupling, Q);
        close(tm.e_bar[0], LAMBDA * e.e_x - Q * rear.0, "e-bar_x (8)");
        close(tm.e_bar[1], LAMBDA * e.e_y - Q * rear.1, "e-bar_y (8)");
        // (7) and (13): Gamma_x = lambda v cos e_theta + lambda Phi_x, likewise y
        let m = wp - alpha_dot / 2.0;
        let phi_x = (wp - alpha_dot) * e.e_y - vp * alpha.cos() - L * m * (alpha / 2.0).sin();
        let phi_y = (alpha_dot - wp) * e.e_x - vp * alpha.sin() + L * m * (alpha / 2.0).cos();
        close(
            tm.gamma[0],
            LAMBDA * v * e.e_theta.cos() + LAMBDA * phi_x,
            "Gamma_x",
        );
        close(
            tm.gamma[1],
            LAMBDA * v * e.e_theta.sin() + LAMBDA * phi_y,
            "Gamma_y",
        );
        // Gamma_theta = omega + Phi_theta, omega the command
        close(
            tm.gamma[2],
            out.control.omega - wp + alpha_dot,
            "Gamma_theta",
        );
    }
}

/// omega_0 of a piecewise-constant yaw acceleration, by hand: `(start, end, deg/s^2)`.
fn omega_by_hand(profile: &[(f64, f64, f64)], t: f64) -> f64 {
    let mut w = 0.0;
    for &(a, b, r) in profile {
        if t > a {
            w += r * (t.min(b) - a);
        }
    }
    w.to_radians()
}

fn check_profile(s: &Scenario, profile: &[(f64, f64, f64)], times: &[(f64, f64)]) {
    let r = LeaderReference::new(s);
    for &(t, deg_per_s) in times {
        close(r.omega(t), deg_per_s.to_radians(), &format!("omega_0({t})"));
        close(r.omega(t), omega_by_hand(profile, t), "by the profile");
        close(r.speed(t), s.leader.speed, "v_0");
    }
    // the yaw acceleration the leader applies, inside each segment and between them
    let h = s.time.dt;
    for &(a, b, rate) in profile {
        for t in [a + 0.25 * (b - a), b + 0.5] {
            let step = (t / h).round() as u64;
            let c = leader_control(&r, step, h);
            let want = if t < b { rate.to_radians() } else { 0.0 };
            assert!(
                (c.omega_dot - want).abs() < 1e-9,
                "omega_0' at {t}: {}",
                c.omega_dot
            );
        }
    }
}

#[test]
fn eq_40_the_simulation_leader_integrates_the_printed_yaw_acceleration() {
    // 40 deg/s^2 on [3, 4) and [16, 17), -40 on [9, 11)
    let profile = [(3.0, 4.0, 40.0), (9.0, 11.0, -40.0), (16.0, 17.0, 40.0)];
    let times = [
        (2.9, 0.0),
        (3.3, 12.0),
        (6.1, 40.0),
        (9.7, 12.0),
        (10.45, -18.0),
        (13.0, -40.0),
        (16.25, -30.0),
        (17.5, 0.0),
    ];
    check_profile(&Scenario::paper_sim(), &profile, &times);
}

#[test]
fn eq_44_the_experiment_leader_integrates_the_printed_yaw_acceleration() {
    // 10.31 deg/s^2 on [15, 16) and [64, 65), -10.31 on [39, 41), at 0.15 m/s
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenarios/paper-experiment.toml"
    );
    let s = Scenario::resolve(ScenarioSource::File(path.into()), &[]).expect("valid");
    assert_eq!(s.leader.speed, 0.15);
    let profile = [
        (15.0, 16.0, 10.31),
        (39.0, 41.0, -10.31),
        (64.0, 65.0, 10.31),
    ];
    let times = [
        (14.9, 0.0),
        (15.4, 4.124),
        (30.0, 10.31),
        (39.6, 4.124),
        (40.7, -7.217),
        (50.0, -10.31),
        (64.3, -7.217),
        (66.0, 0.0),
    ];
    check_profile(&s, &profile, &times);
}
