//! One test per equation of the laws, (7), (8), (9), (13), (21)-(28) and (39), at a generic
//! point: every input non-zero and asymmetric (lambda != q != 1, alpha and alpha-dot != 0, rear
//! errors != 0, Delta-hat != 0 on all three channels, gains that differ between the x, y,
//! theta and v lines), so that a flipped sign, a missing factor or two swapped terms change
//! the result by far more than the tolerance. The expected values are written out term by term
//! from the printed equations, here, without the code's helpers (`phi`, `robust_term`,
//! `pseudo_variables`, `velocity_input`, `coupled_error`); Delta-hat, an input of (22) and (28),
//! is read from the observers' state (the observer itself is checked in
//! `observer::equation_tests`). Tolerance: 1e-12 relative (`close`), unless a test says
//! otherwise.

use super::*;
use crate::equation_tests::close;
use platoon_model::Scenario;

const LAMBDA: f64 = 0.93;
const Q: f64 = 1.07;
const L: f64 = 0.5;
const H: f64 = 0.01;
/// Steps the observers are primed for before the checked step.
const PRIME: usize = 40;

/// The raw inputs of one follower step.
#[derive(Debug, Clone, Copy)]
struct Point {
    t: f64,
    v: f64,
    e: RelativeErrors,
    rear: (f64, f64),
    v_pred: f64,
    omega_pred: f64,
    alpha: f64,
    alpha_dot: f64,
}

fn point(t: f64) -> Point {
    Point {
        t,
        v: 2.87,
        e: RelativeErrors {
            e_x: 0.031,
            e_y: -0.017,
            e_theta: 0.093,
        },
        rear: (0.012, 0.026),
        v_pred: 3.04,
        omega_pred: 0.21,
        alpha: 0.067,
        alpha_dot: 0.0135,
    }
}

/// Phi of (7), by hand.
fn phi_by_hand(p: &Point) -> Phi {
    let (w, ad, a, e) = (p.omega_pred, p.alpha_dot, p.alpha, &p.e);
    Phi {
        x: (w - ad) * e.e_y - p.v_pred * a.cos() - L * (w - ad / 2.0) * (a / 2.0).sin(),
        y: (ad - w) * e.e_x - p.v_pred * a.sin() + L * (w - ad / 2.0) * (a / 2.0).cos(),
        theta: -w + ad,
    }
}

/// e-bar_x, e-bar_y of (8), by hand.
fn e_bar_by_hand(p: &Point) -> (f64, f64) {
    (
        LAMBDA * p.e.e_x - Q * p.rear.0,
        LAMBDA * p.e.e_y - Q * p.rear.1,
    )
}

fn follower_step(p: &Point) -> FollowerStep {
    let (e_bar_x, e_bar_y) = e_bar_by_hand(p);
    FollowerStep {
        t: p.t,
        v: p.v,
        e: p.e,
        e_bar_x,
        e_bar_y,
        phi: phi_by_hand(p),
        phi_feedforward: phi_by_hand(p),
        v_pred: p.v_pred,
        omega_pred: p.omega_pred,
        alpha_dot: p.alpha_dot,
    }
}

/// Generic gains: every line its own, the decay as printed (no floor).
fn spec(u: Discretisation) -> ControllerSpec {
    let mut c = Scenario::paper_sim().controller;
    c.lambda = LAMBDA;
    c.q = Q;
    c.proposed = ProposedGains {
        k_x: 1.3,
        k_y: 1.7,
        k_theta: 4.1,
        k_v: 23.0,
        kbar_x: 0.55,
        kbar_y: 0.45,
        kbar_theta: 0.65,
        kbar_v: 7.0,
        varsigma: 0.13,
        decay_floor: 0.0,
        u_discretisation: u,
    };
    c.observer.b = 0.37;
    c
}

/// A proposed law whose three observers have run `PRIME` steps on drifting errors (so their
/// Delta-hat is far from 0), and the time of the next step.
fn primed_law(u: Discretisation) -> (ProposedLaw, f64) {
    let mut law = ProposedLaw::new(&spec(u), true, H);
    let slopes = [0.35, -0.6, 0.8];
    for k in 0..PRIME {
        let t = k as f64 * H;
        for (p, obs) in law.observers.iter_mut().enumerate() {
            obs.estimate(0.01 * (p as f64 + 1.0) + slopes[p] * t, t);
            obs.advance(0.0);
        }
    }
    (law, PRIME as f64 * H)
}

/// What the law computes at the generic point, with the Delta-hats it used.
struct Run {
    law: ProposedLaw,
    cmd: Command,
    tm: ObserverTelemetry,
    p: Point,
    delta_hat: [f64; 3],
}

fn run(u: Discretisation) -> Run {
    let (mut law, t) = primed_law(u);
    let p = point(t);
    let mut tm = ObserverTelemetry::default();
    let cmd = law.control(&follower_step(&p), &mut tm);
    let delta_hat = tm.delta_hat;
    for (i, d) in delta_hat.iter().enumerate() {
        assert!(d.abs() > 0.05, "Delta-hat[{i}] = {d} is not generic");
    }
    Run {
        law,
        cmd,
        tm,
        p,
        delta_hat,
    }
}

/// X, Y of (22) by hand, with the Delta-hats the law used.
fn xy_by_hand(r: &Run) -> (f64, f64) {
    let g = spec(Discretisation::Implicit).proposed;
    let decay = (-g.varsigma * r.p.t).exp();
    let (ebx, eby) = e_bar_by_hand(&r.p);
    let ph = phi_by_hand(&r.p);
    let x = -g.k_x * ebx
        - g.kbar_x * g.kbar_x * ebx / (ebx.abs() * g.kbar_x + decay)
        - LAMBDA * ph.x
        - r.delta_hat[0];
    let y = -g.k_y * eby
        - g.kbar_y * g.kbar_y * eby / (eby.abs() * g.kbar_y + decay)
        - LAMBDA * ph.y
        - r.delta_hat[1];
    (x, y)
}

#[test]
fn eq_7_phi_has_each_term_of_the_printed_definition_at_a_generic_point() {
    let p = point(0.3);
    let got = phi(p.v_pred, p.omega_pred, p.alpha, p.alpha_dot, L, &p.e);
    let w = p.omega_pred;
    let ad = p.alpha_dot;
    // Phi_x = (omega - alpha') e_y - v cos alpha - l (omega - alpha'/2) sin(alpha/2)
    let x = w * p.e.e_y - ad * p.e.e_y - p.v_pred * p.alpha.cos() - L * w * (p.alpha / 2.0).sin()
        + L * ad / 2.0 * (p.alpha / 2.0).sin();
    // Phi_y = (alpha' - omega) e_x - v sin alpha + l (omega - alpha'/2) cos(alpha/2)
    let y = ad * p.e.e_x - w * p.e.e_x - p.v_pred * p.alpha.sin() + L * w * (p.alpha / 2.0).cos()
        - L * ad / 2.0 * (p.alpha / 2.0).cos();
    close(got.x, x, "Phi_x");
    close(got.y, y, "Phi_y");
    close(got.theta, -w + ad, "Phi_theta");
}

#[test]
fn eq_8_coupled_error_is_lambda_own_minus_q_rear_at_a_generic_point() {
    let p = point(0.0);
    close(
        coupled_error(LAMBDA, Q, p.e.e_x, p.rear.0),
        0.93 * 0.031 - 1.07 * 0.012,
        "e-bar_x",
    );
    close(
        coupled_error(LAMBDA, Q, p.e.e_y, p.rear.1),
        0.93 * -0.017 - 1.07 * 0.026,
        "e-bar_y",
    );
    // the tail (q = 0) is lambda e alone
    close(
        coupled_error(LAMBDA, 0.0, 0.031, 0.012),
        0.93 * 0.031,
        "tail",
    );
}

#[test]
fn eq_22_and_24_x_y_lines_have_each_term_of_the_printed_law_at_a_generic_point() {
    // (22) X, Y by hand with Delta-hat != 0, then (24): v_pse = (X cos e_theta + Y sin
    // e_theta) / lambda, theta_pse = atan2(Y, X), against the law's v_pse and theta_pse.
    for u in [Discretisation::Implicit, Discretisation::Explicit] {
        let r = run(u);
        let (x, y) = xy_by_hand(&r);
        let et = r.p.e.e_theta;
        close(
            r.tm.v_pse,
            (x * et.cos() + y * et.sin()) / LAMBDA,
            "v_pse (24)",
        );
        close(r.tm.theta_pse, y.atan2(x), "theta_pse (24)");
        // the coupled errors the law reports are the ones it was given, (8)
        let (ebx, eby) = e_bar_by_hand(&r.p);
        close(r.tm.e_bar[0], ebx, "e-bar_x");
        close(r.tm.e_bar[1], eby, "e-bar_y");
    }
}

#[test]
fn eq_9_e_bar_theta_is_e_theta_minus_the_pseudo_heading_of_the_estimates() {
    let r = run(Discretisation::Implicit);
    let (x, y) = xy_by_hand(&r);
    let e_bar_theta = r.p.e.e_theta - y.atan2(x);
    assert!(e_bar_theta.abs() > 0.01, "not generic: {e_bar_theta}");
    close(r.tm.e_bar[2], e_bar_theta, "e-bar_theta (9)");
}

/// e-bar_theta of (9) by hand.
fn e_bar_theta_by_hand(r: &Run) -> f64 {
    let (x, y) = xy_by_hand(r);
    r.p.e.e_theta - y.atan2(x)
}

#[test]
fn eq_28_omega_line_has_each_term_of_the_printed_law_at_a_generic_point() {
    let r = run(Discretisation::Implicit);
    let g = spec(Discretisation::Implicit).proposed;
    let decay = (-g.varsigma * r.p.t).exp();
    let se = e_bar_theta_by_hand(&r).sin();
    let omega = -g.k_theta * se
        - g.kbar_theta * g.kbar_theta * se / (se.abs() * g.kbar_theta + decay)
        - phi_by_hand(&r.p).theta
        - r.delta_hat[2];
    close(r.cmd.omega, omega, "omega (28)");
}

#[test]
fn eq_27_and_28_u_line_explicit_has_each_term_of_the_printed_law_at_a_generic_point() {
    // (27): e-bar_v = v - v_pse; (28): u = -k_v e - kbar_v^2 e / (|e| kbar_v + exp(-varsigma t))
    let r = run(Discretisation::Explicit);
    let g = spec(Discretisation::Explicit).proposed;
    let decay = (-g.varsigma * r.p.t).exp();
    let (x, y) = xy_by_hand(&r);
    let et = r.p.e.e_theta;
    let e_v = r.p.v - (x * et.cos() + y * et.sin()) / LAMBDA;
    assert!(e_v.abs() > 0.05, "not generic: {e_v}");
    let u = -g.k_v * e_v - g.kbar_v * g.kbar_v * e_v / (e_v.abs() * g.kbar_v + decay);
    close(r.cmd.u, u, "u (28), explicit");
}

#[test]
fn eq_27_and_28_u_line_implicit_solves_backward_euler_of_the_printed_law_at_a_generic_point() {
    // The documented implicit form: e+ = e + h u solves
    // e+ = e + h (-k_v e+ - kbar_v^2 e+ / (|e+| kbar_v + exp(-varsigma t))), e = v - v_pse.
    let r = run(Discretisation::Implicit);
    let g = spec(Discretisation::Implicit).proposed;
    let decay = (-g.varsigma * r.p.t).exp();
    let (x, y) = xy_by_hand(&r);
    let et = r.p.e.e_theta;
    let e_v = r.p.v - (x * et.cos() + y * et.sin()) / LAMBDA;
    assert!(e_v.abs() > 0.05, "not generic: {e_v}");
    let e_next = e_v + H * r.cmd.u;
    let rhs = e_v
        + H * (-g.k_v * e_next - g.kbar_v * g.kbar_v * e_next / (e_next.abs() * g.kbar_v + decay));
    close(e_next, rhs, "backward Euler of (28)");
    // and it is not the explicit law (h k_v = 0.23: the two differ by far more than 1e-12)
    let explicit = -g.k_v * e_v - g.kbar_v * g.kbar_v * e_v / (e_v.abs() * g.kbar_v + decay);
    assert!((r.cmd.u - explicit).abs() > 0.1 * explicit.abs());
}

/// Gamma of (13) by hand, with the law's omega (which it is computed from).
fn gamma_by_hand(r: &Run) -> [f64; 3] {
    let ph = phi_by_hand(&r.p);
    let et = r.p.e.e_theta;
    [
        LAMBDA * r.p.v * et.cos() + LAMBDA * ph.x,
        LAMBDA * r.p.v * et.sin() + LAMBDA * ph.y,
        r.cmd.omega + ph.theta,
    ]
}

#[test]
fn eq_13_gamma_has_each_term_of_the_printed_definition_and_drives_the_prediction_15() {
    let r = run(Discretisation::Implicit);
    let want = gamma_by_hand(&r);
    for (p, (&got, &want)) in r.tm.gamma.iter().zip(&want).enumerate() {
        close(got, want, &format!("Gamma[{p}] (13)"));
    }
    // (15), forward Euler: e-hat+ = e-hat + h (Gamma + Delta-hat). With eps = e-bar - e-hat,
    // the next sample's eps is e-bar+ - e-bar + eps - h (Gamma + Delta-hat).
    let mut law = r.law.clone();
    let eps: Vec<f64> = law.observers.iter().map(|o| o.state().eps).collect();
    let e_bar = r.tm.e_bar;
    let mut next = point(r.p.t + H);
    next.e.e_x += 0.002;
    next.e.e_y -= 0.001;
    next.e.e_theta += 0.003;
    let mut tm = ObserverTelemetry::default();
    law.control(&follower_step(&next), &mut tm);
    for p in 0..3 {
        let want_eps = tm.e_bar[p] - e_bar[p] + eps[p] - H * (want[p] + r.delta_hat[p]);
        close(
            law.observers[p].state().eps,
            want_eps,
            &format!("eps[{p}] after (15)"),
        );
    }
}

#[test]
fn eq_21_the_closed_loop_x_y_rows_are_gamma_plus_delta_with_x_y_of_22() {
    // (21): lambda v cos e_theta + lambda Phi_x + Delta_x = lambda v cos e_theta - X - k_x
    // e-bar_x - kbar_x^2 e-bar_x / (|e-bar_x| kbar_x + exp(-varsigma t)) + (Delta_x - Delta-hat_x)
    // for any Delta_x: with the law's Gamma (13), Gamma_x = lambda v cos e_theta - X - ... -
    // Delta-hat_x, X by hand (the y row likewise).
    let r = run(Discretisation::Implicit);
    let g = spec(Discretisation::Implicit).proposed;
    let decay = (-g.varsigma * r.p.t).exp();
    let (x, y) = xy_by_hand(&r);
    let (ebx, eby) = e_bar_by_hand(&r.p);
    let et = r.p.e.e_theta;
    let delta = [0.21, -0.34]; // an arbitrary true disturbance
    let lhs_x = r.tm.gamma[0] + delta[0];
    let rhs_x = LAMBDA * r.p.v * et.cos()
        - x
        - g.k_x * ebx
        - g.kbar_x * g.kbar_x * ebx / (ebx.abs() * g.kbar_x + decay)
        + (delta[0] - r.delta_hat[0]);
    close(lhs_x, rhs_x, "(21) x row");
    let lhs_y = r.tm.gamma[1] + delta[1];
    let rhs_y = LAMBDA * r.p.v * et.sin()
        - y
        - g.k_y * eby
        - g.kbar_y * g.kbar_y * eby / (eby.abs() * g.kbar_y + decay)
        + (delta[1] - r.delta_hat[1]);
    close(lhs_y, rhs_y, "(21) y row");
}

#[test]
fn eq_23_the_rotated_residuals_vanish_on_the_pseudo_velocity_of_the_law() {
    // xi = lambda v (cos, sin) e_theta - (X, Y); (23): xi_x cos e_theta + xi_y sin e_theta
    // = lambda v - X cos e_theta - Y sin e_theta, which is lambda (v - v_pse) with the law's
    // v_pse, and -xi_x sin + xi_y cos = X sin e_theta - Y cos e_theta.
    let r = run(Discretisation::Implicit);
    let (x, y) = xy_by_hand(&r);
    let (v, et) = (r.p.v, r.p.e.e_theta);
    let (xi_x, xi_y) = (LAMBDA * v * et.cos() - x, LAMBDA * v * et.sin() - y);
    let row1 = xi_x * et.cos() + xi_y * et.sin();
    close(row1, LAMBDA * v - x * et.cos() - y * et.sin(), "(23) row 1");
    close(
        row1,
        LAMBDA * (v - r.tm.v_pse),
        "(23) row 1 = lambda e-bar_v",
    );
    let row2 = -xi_x * et.sin() + xi_y * et.cos();
    close(row2, x * et.sin() - y * et.cos(), "(23) row 2");
    assert!(row1.abs() > 0.05 && row2.abs() > 0.05, "not generic");
}

/// Theta of (25), last line, from the law's e-bar_theta and theta_pse.
fn theta_25(r: &Run, x: f64, y: f64) -> f64 {
    let (et, tp, ebt) = (r.p.e.e_theta, r.tm.theta_pse, r.tm.e_bar[2]);
    2.0 * (ebt / 2.0).sin() * (((et + tp) / 2.0).cos() * x + ((et + tp) / 2.0).sin() * y)
}

#[test]
fn eq_25_theta_equals_its_half_angle_form_on_the_laws_pseudo_heading() {
    let r = run(Discretisation::Implicit);
    let (x, y) = xy_by_hand(&r);
    let et = r.p.e.e_theta;
    let theta = x * et.sin() - y * et.cos();
    assert!(theta.abs() > 0.05, "not generic: {theta}");
    close(theta_25(&r, x, y), theta, "(25)");
}

#[test]
fn eq_26_xi_is_the_velocity_error_and_theta_terms_on_the_laws_pseudo_variables() {
    let r = run(Discretisation::Implicit);
    let (x, y) = xy_by_hand(&r);
    let (v, et) = (r.p.v, r.p.e.e_theta);
    let (xi_x, xi_y) = (LAMBDA * v * et.cos() - x, LAMBDA * v * et.sin() - y);
    let e_v = v - r.tm.v_pse;
    let theta = theta_25(&r, x, y);
    close(
        xi_x,
        LAMBDA * e_v * et.cos() - theta * et.sin(),
        "(26) xi_x",
    );
    close(
        xi_y,
        LAMBDA * e_v * et.sin() + theta * et.cos(),
        "(26) xi_y",
    );
}

#[test]
fn eq_39_c2_law_has_each_term_of_the_printed_smc_law_at_a_generic_point() {
    // X, Y = -a tanh(e-bar / a) - a-bar sat(e-bar / d) - lambda Phi; omega = -Phi_theta -
    // b sin e-bar_theta - b-bar sat(e-bar_theta / d); e-bar_x / d inside the boundary layer,
    // e-bar_y / d outside (both branches of sat); then (24), (9), and u = k (v_pse - v).
    let mut c = spec(Discretisation::Implicit);
    c.c2 = SmcGains {
        a: 0.8,
        a_bar: 0.05,
        b: 1.3,
        b_bar: 0.07,
        d: 0.03,
    };
    c.velocity_servo_gain = 6.5;
    let g = c.c2.clone();
    let mut law = SmcLaw::new(&c);
    let p0 = point(1.2);
    let (ebx, eby) = e_bar_by_hand(&p0);
    let ph = phi_by_hand(&p0);
    assert!((ebx / g.d).abs() < 1.0 && (eby / g.d).abs() > 1.0);
    let x = -g.a * (ebx / g.a).tanh() - g.a_bar * (ebx / g.d) - LAMBDA * ph.x;
    let y = -g.a * (eby / g.a).tanh() - g.a_bar * (eby / g.d).signum() - LAMBDA * ph.y;
    // X, Y do not depend on e_theta (nor does Phi): place e-bar_theta outside the boundary
    // layer (0.047 > d) and then inside it (-0.011)
    for (offset, saturated) in [(0.047, true), (-0.011, false)] {
        let mut p = p0;
        p.e.e_theta = y.atan2(x) + offset;
        let mut tm = ObserverTelemetry::default();
        let cmd = law.control(&follower_step(&p), &mut tm);
        let et = p.e.e_theta;
        let v_pse = (x * et.cos() + y * et.sin()) / LAMBDA;
        close(tm.v_pse, v_pse, "v_pse");
        close(tm.theta_pse, y.atan2(x), "theta_pse");
        let ebt = et - y.atan2(x);
        close(tm.e_bar[2], ebt, "e-bar_theta");
        let sat_theta = if saturated {
            assert!((ebt / g.d).abs() > 1.0);
            (ebt / g.d).signum()
        } else {
            assert!((ebt / g.d).abs() < 1.0);
            ebt / g.d
        };
        let omega = -ph.theta - g.b * ebt.sin() - g.b_bar * sat_theta;
        close(cmd.omega, omega, "omega (39)");
        close(cmd.u, 6.5 * (v_pse - p.v), "u");
    }
}

/// The virtual leader's speed of the `leader_speed` variant's test, != `point().v_pred`.
const V_LEADER: f64 = 2.71;

#[test]
fn variant_leader_speed_eq_22_x_y_lines_feed_forward_eq_7_phi_of_v0_while_eq_13_gamma_keeps_v_pred()
{
    // `controller.variant = "leader_speed"`: X = -k e-bar - kbar^2 e-bar / (|e-bar| kbar +
    // decay) - lambda Phi_x(v_0) - Delta-hat_x (and Y likewise) with Phi of (7) evaluated at the
    // virtual leader's speed v_0 in place of v_i-1; Gamma of (13), which drives the observers,
    // keeps the predecessor's Phi. Then (24) on those X, Y.
    let (mut law, t) = primed_law(Discretisation::Implicit);
    let p = point(t);
    let lead = Point {
        v_pred: V_LEADER,
        ..p
    };
    let mut step = follower_step(&p);
    step.phi_feedforward = phi_by_hand(&lead);
    let mut tm = ObserverTelemetry::default();
    law.control(&step, &mut tm);
    let g = spec(Discretisation::Implicit).proposed;
    let decay = (-g.varsigma * t).exp();
    let (ebx, eby) = e_bar_by_hand(&p);
    // Phi_x(v_0) = (omega - alpha') e_y - v_0 cos alpha - l (omega - alpha'/2) sin(alpha/2)
    let (w, ad, a) = (p.omega_pred, p.alpha_dot, p.alpha);
    let ff_x = (w - ad) * p.e.e_y - V_LEADER * a.cos() - L * (w - ad / 2.0) * (a / 2.0).sin();
    let ff_y = (ad - w) * p.e.e_x - V_LEADER * a.sin() + L * (w - ad / 2.0) * (a / 2.0).cos();
    let x = -g.k_x * ebx
        - g.kbar_x * g.kbar_x * ebx / (ebx.abs() * g.kbar_x + decay)
        - LAMBDA * ff_x
        - tm.delta_hat[0];
    let y = -g.k_y * eby
        - g.kbar_y * g.kbar_y * eby / (eby.abs() * g.kbar_y + decay)
        - LAMBDA * ff_y
        - tm.delta_hat[1];
    let et = p.e.e_theta;
    close(
        tm.v_pse,
        (x * et.cos() + y * et.sin()) / LAMBDA,
        "v_pse (24) of (22) with Phi(v_0)",
    );
    close(
        tm.theta_pse,
        y.atan2(x),
        "theta_pse (24) of (22) with Phi(v_0)",
    );
    // (13): Gamma with the predecessor's speed, as in the paper
    let ph = phi_by_hand(&p);
    close(
        tm.gamma[0],
        LAMBDA * p.v * et.cos() + LAMBDA * ph.x,
        "Gamma_x (13)",
    );
    close(
        tm.gamma[1],
        LAMBDA * p.v * et.sin() + LAMBDA * ph.y,
        "Gamma_y (13)",
    );
    // and the command is not the paper's at this point
    let paper = run(Discretisation::Implicit);
    assert!((paper.tm.v_pse - tm.v_pse).abs() > 0.1, "v_pse unchanged");
}
