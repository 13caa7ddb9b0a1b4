//! One test per equation of the AISMDOB, (15)-(20), in the documented discretisation (module
//! docs of `observer`): one sample of `estimate` and `advance` from a generic state (every
//! state variable non-zero, s, eps, nu, gamma-hat, the integral of (16) and Delta-hat all
//! non-zero; b = 0.37 and t = 1.7, so that c = a + b t differs from a by 0.63 and the -b s term
//! of (19) moves nu by about 4e-3 of its value), against the update written out term by term
//! here. Both discretisations; for the implicit one, both the case where one step reaches the
//! surface (s-bar = 0) and the one where it does not (s-bar != 0, so the |s-bar| term of (17)
//! counts). Tolerance 1e-12 relative (`close`).

use super::*;
use crate::equation_tests::close;

const A: f64 = 2.3;
const B: f64 = 0.37;
const MU: f64 = 6.5;
const ETA: f64 = 7.5;
const ETA_BAR: f64 = 4.5;
const H: f64 = 0.01;
const T: f64 = 1.7;
const E_HAT: f64 = 0.41;
const INTEGRAL: f64 = 0.031;
const NU: f64 = 0.052;
const GAMMA_HAT: f64 = 0.18;
const S_PREV: f64 = 0.013;
/// The measured coupled error: eps = E_BAR - E_HAT = 0.02, s = eps + INTEGRAL = 0.051.
const E_BAR: f64 = 0.43;
/// Gamma of (13) for `advance`.
const GAMMA: f64 = 0.77;

/// An observer in a generic state at the sample before T; `nu_smooth_next` is the implicit
/// form's carried smooth update.
fn generic(implicit: bool, nu_smooth_next: f64) -> Aismdob {
    Aismdob {
        a: A,
        b: B,
        mu: MU,
        eta: ETA,
        eta_bar: ETA_BAR,
        adaptive: true,
        implicit,
        h: H,
        initialized: true,
        e_hat: E_HAT,
        integral: INTEGRAL,
        nu: NU,
        nu_smooth_next,
        gamma_hat: GAMMA_HAT,
        c: A + B * (T - H),
        eps: 0.0,
        s: 0.0,
        s_bar: 0.0,
        delta_hat: 0.0,
        s_prev: S_PREV,
        c_prev: A + B * (T - H),
        held: Held::default(),
        pending: 0,
    }
}

fn sech2(x: f64) -> f64 {
    1.0 / (x.cosh() * x.cosh())
}

/// (20): Delta-hat = eta s - nu + gamma-hat [tanh(c eps) + tanh(c s)].
fn delta_hat_20(s: f64, nu: f64, gamma_hat: f64, c: f64, eps: f64) -> f64 {
    ETA * s - nu + gamma_hat * (c * eps).tanh() + gamma_hat * (c * s).tanh()
}

/// The smooth part of (19): -s + sech^2(c s) [c (Delta-hat - gamma-hat tanh(c eps)) - b s].
fn smooth_19(s: f64, c: f64, delta_hat: f64, gamma_hat: f64, eps: f64) -> f64 {
    -s + sech2(c * s) * c * delta_hat
        - sech2(c * s) * c * gamma_hat * (c * eps).tanh()
        - sech2(c * s) * B * s
}

#[test]
fn eq_15_to_20_explicit_observer_sample_has_each_term_of_the_printed_observer() {
    let mut obs = generic(false, 0.0);
    let c = A + B * T;
    let d = obs.estimate(E_BAR, T);
    let st = obs.state();
    // eps := e-bar - e-hat; (16) s = eps - eps(0) + integral, eps(0) = 0
    let eps = E_BAR - E_HAT;
    let s = eps + INTEGRAL;
    close(st.eps, eps, "eps");
    close(st.s, s, "s (16)");
    // (18) s-bar = nu + tanh(c s)
    let s_bar = NU + (c * s).tanh();
    close(st.s_bar, s_bar, "s-bar (18)");
    // (20)
    let dh = delta_hat_20(s, NU, GAMMA_HAT, c, eps);
    close(d, dh, "Delta-hat (20)");
    close(st.delta_hat, dh, "Delta-hat (20), state");
    obs.advance(GAMMA);
    // (15) forward Euler: e-hat+ = e-hat + h (Gamma + Delta-hat)
    close(obs.e_hat, E_HAT + H * GAMMA + H * dh, "e-hat (15)");
    // (16): the integral gains h gamma-hat tanh(c eps)
    close(
        obs.integral,
        INTEGRAL + H * GAMMA_HAT * (c * eps).tanh(),
        "integral (16)",
    );
    // (19), forward Euler, sgn(s-bar) = +1 here
    assert!(s_bar > 0.0);
    let nu = NU + H * smooth_19(s, c, dh, GAMMA_HAT, eps)
        - H * ETA_BAR
        - H * GAMMA_HAT * c * sech2(c * s);
    close(obs.nu, nu, "nu (19)");
    // (17), forward Euler: gamma-hat+ = gamma-hat + h mu [s tanh(c s) + |s-bar| c sech^2(c s)]
    let g = GAMMA_HAT + H * MU * s * (c * s).tanh() + H * MU * s_bar.abs() * c * sech2(c * s);
    close(obs.gamma_hat, g, "gamma-hat (17)");
    // the -b s term of (19) is not negligible at this point
    assert!((H * sech2(c * s) * B * s).abs() > 1e-3 * nu.abs());
}

#[test]
fn eq_17_to_20_implicit_observer_sample_off_the_surface_has_each_term() {
    // |z| > h G: sigma = sgn(z), s-bar = z - h G sgn(z) != 0
    let nu_smooth = 0.047;
    let mut obs = generic(true, nu_smooth);
    let c = A + B * T;
    let d = obs.estimate(E_BAR, T);
    let st = obs.state();
    let eps = E_BAR - E_HAT;
    let s = eps + INTEGRAL;
    close(st.eps, eps, "eps");
    close(st.s, s, "s (16)");
    // the set-valued terms of (19) by backward Euler: G = eta-bar + gamma-hat c sech^2(c s)
    let g = ETA_BAR + GAMMA_HAT * c * sech2(c * s);
    let z = nu_smooth + (c * s).tanh();
    assert!(z > H * g, "off the surface: z {z}, h G {}", H * g);
    let nu = nu_smooth - H * g;
    let s_bar = z - H * g;
    close(obs.nu, nu, "nu (19)");
    close(st.s_bar, s_bar, "s-bar (18)");
    close(
        st.s_bar,
        obs.nu + (c * s).tanh(),
        "s-bar = nu + tanh(c s) (18)",
    );
    // (17): the first term at the previous sample, the second with this sample's s-bar
    let c_prev = A + B * (T - H);
    let gamma_hat = GAMMA_HAT
        + H * MU * S_PREV * (c_prev * S_PREV).tanh()
        + H * MU * s_bar.abs() * c * sech2(c * s);
    close(st.gamma_hat, gamma_hat, "gamma-hat (17)");
    // (20) with the updated gamma-hat
    close(d, delta_hat_20(s, nu, gamma_hat, c, eps), "Delta-hat (20)");
    // advance: (15), the integral of (16), and the smooth part of (19) carried
    obs.advance(GAMMA);
    close(obs.e_hat, E_HAT + H * GAMMA + H * d, "e-hat (15)");
    close(
        obs.integral,
        INTEGRAL + H * gamma_hat * (c * eps).tanh(),
        "integral (16)",
    );
    close(
        obs.nu_smooth_next,
        nu + H * smooth_19(s, c, d, gamma_hat, eps),
        "smooth part of (19)",
    );
    close(obs.gamma_hat, gamma_hat, "gamma-hat, unchanged by advance");
    assert_eq!((obs.s_prev, obs.c_prev), (s, c));
}

#[test]
fn eq_17_to_20_implicit_observer_sample_reaching_the_surface_lands_on_s_bar_zero() {
    // |z| <= h G: sigma = z / (h G), nu = -tanh(c s), s-bar = 0 and the |s-bar| term of (17)
    // drops out
    let nu_smooth = -0.13;
    let mut obs = generic(true, nu_smooth);
    let c = A + B * T;
    let d = obs.estimate(E_BAR, T);
    let st = obs.state();
    let eps = E_BAR - E_HAT;
    let s = eps + INTEGRAL;
    let g = ETA_BAR + GAMMA_HAT * c * sech2(c * s);
    let z = nu_smooth + (c * s).tanh();
    assert!(z.abs() < H * g && z != 0.0, "on the surface: z {z}");
    close(st.s_bar, 0.0, "s-bar");
    let nu = -(c * s).tanh();
    close(obs.nu, nu, "nu (19)");
    let gamma_hat = GAMMA_HAT + H * MU * S_PREV * ((A + B * (T - H)) * S_PREV).tanh();
    close(st.gamma_hat, gamma_hat, "gamma-hat (17)");
    close(d, delta_hat_20(s, nu, gamma_hat, c, eps), "Delta-hat (20)");
}

#[test]
fn eq_17_frozen_for_c1_the_ismdob_keeps_gamma_hat() {
    // C1: (17) replaced by gamma-hat' = 0; everything else as in the adaptive observer
    let mut obs = generic(true, 0.047);
    obs.adaptive = false;
    let d = obs.estimate(E_BAR, T);
    assert_eq!(obs.state().gamma_hat, GAMMA_HAT);
    let c = A + B * T;
    let eps = E_BAR - E_HAT;
    let s = eps + INTEGRAL;
    close(
        d,
        delta_hat_20(s, obs.nu, GAMMA_HAT, c, eps),
        "Delta-hat (20)",
    );
}

#[test]
fn regression_a_stall_of_k_steps_advances_the_observer_over_k_plus_1_periods() {
    // k samples skipped (k below `degraded.reinit_after / dt`) at h = 1 ms: the plant held the
    // command, so Gamma of (13)-(14) and Delta-hat of (20) are held over the (k+1) h since the
    // last sample. (15), the integral of (16) and the smooth part of (19) (explicit form:
    // (17) too) move by (k+1) h times their derivative at that sample, and the next sample's
    // implicit steps of (19) and (17) span (k+1) h. The explicit form's sgn terms of (19)
    // act over the one period of `advance` only (observer module docs). The old agent moved
    // one h per sample: its e-hat was short by k h (Gamma + Delta-hat), 5.7e-3 to 2.3e-2 here
    // (asserted above 4e-3, 1e9 times the tolerance).
    const HS: f64 = 0.001;
    for implicit in [true, false] {
        for k in [5u64, 20] {
            let what = |x: &str| format!("{x}, implicit {implicit}, k {k}");
            let mut obs = Aismdob {
                h: HS,
                ..generic(implicit, 0.047)
            };
            let c = A + B * T;
            let d0 = obs.estimate(E_BAR, T);
            let st = obs.state();
            let (e_hat, integral, nu, gamma_hat) = (obs.e_hat, obs.integral, obs.nu, st.gamma_hat);
            let (s, eps, s_bar) = (st.s, st.eps, st.s_bar);
            obs.advance(GAMMA);
            obs.propagate(k);
            let span = (k + 1) as f64 * HS;
            // (15): e-hat_before + (k+1) h (Gamma + Delta-hat)
            let e_hat_next = E_HAT + span * (GAMMA + d0);
            close(obs.e_hat, e_hat_next, &what("e-hat (15)"));
            assert!(e_hat == E_HAT && (k as f64 * HS * (GAMMA + d0)).abs() > 4e-3);
            // (16): the integral gains (k+1) h gamma-hat tanh(c eps)
            let integral_next = integral + span * gamma_hat * (c * eps).tanh();
            close(obs.integral, integral_next, &what("integral (16)"));
            let smooth = smooth_19(s, c, d0, gamma_hat, eps);
            let nu_smooth = nu + span * smooth;
            // explicit form: (19) and (17) by forward Euler over (k+1) h, the sgn terms of
            // (19) over h; sgn(s-bar) = +1 here
            assert!(s_bar > 0.0);
            let nu_explicit = nu_smooth - HS * ETA_BAR - HS * gamma_hat * c * sech2(c * s);
            let gamma_hat_explicit = gamma_hat
                + span * MU * s * (c * s).tanh()
                + span * MU * s_bar.abs() * c * sech2(c * s);
            if implicit {
                // the smooth part of (19), carried to the next sample; (17) waits for it
                close(obs.nu_smooth_next, nu_smooth, &what("smooth part of (19)"));
            } else {
                close(obs.nu, nu_explicit, &what("nu (19)"));
                close(obs.gamma_hat, gamma_hat_explicit, &what("gamma-hat (17)"));
            }
            // the next sample, (k+1) h later, 0.3 off the prediction
            let t1 = T + span;
            let c1 = A + B * t1;
            let e_bar1 = e_hat_next + 0.3;
            let d1 = obs.estimate(e_bar1, t1);
            let st1 = obs.state();
            let eps1 = e_bar1 - e_hat_next;
            let s1 = eps1 + integral_next;
            close(st1.eps, eps1, &what("eps"));
            close(st1.s, s1, &what("s (16)"));
            if implicit {
                // backward Euler of the sgn terms of (19) over (k+1) h: off the surface here
                let g = ETA_BAR + gamma_hat * c1 * sech2(c1 * s1);
                let z = nu_smooth + (c1 * s1).tanh();
                assert!(z > span * g, "{}", what("off the surface"));
                let nu1 = nu_smooth - span * g;
                let s_bar1 = z - span * g;
                close(obs.nu, nu1, &what("nu (19)"));
                close(st1.s_bar, s_bar1, &what("s-bar (18)"));
                // (17) over (k+1) h: the first term at the last sample, the second now
                let g1 = gamma_hat
                    + span * MU * s * (c * s).tanh()
                    + span * MU * s_bar1.abs() * c1 * sech2(c1 * s1);
                close(st1.gamma_hat, g1, &what("gamma-hat (17)"));
                close(
                    d1,
                    delta_hat_20(s1, nu1, g1, c1, eps1),
                    &what("Delta-hat (20)"),
                );
            } else {
                close(
                    st1.s_bar,
                    nu_explicit + (c1 * s1).tanh(),
                    &what("s-bar (18)"),
                );
                close(
                    d1,
                    delta_hat_20(s1, nu_explicit, gamma_hat_explicit, c1, eps1),
                    &what("Delta-hat (20)"),
                );
            }
            // and the sample after is one period again
            let mut again = obs.clone();
            again.advance(GAMMA);
            let before = again.clone();
            again.propagate(0);
            assert_eq!(again.linear_state(), before.linear_state());
            assert_eq!(again.pending, 0);
        }
    }
}

#[test]
fn without_skipped_samples_propagation_changes_no_bit_and_before_the_first_sample_nothing() {
    // golden files and recordings are compared by their bytes: propagate(0) and the
    // bookkeeping of `advance` leave the one-period path as it was
    for implicit in [true, false] {
        let mut a = generic(implicit, 0.047);
        let mut b = a.clone();
        for n in 0..40 {
            let t = T + n as f64 * H;
            let e_bar = E_BAR + 0.01 * (3.0 * t).sin();
            assert_eq!(
                a.estimate(e_bar, t).to_bits(),
                b.estimate(e_bar, t).to_bits()
            );
            a.advance(GAMMA);
            b.advance(GAMMA);
            b.propagate(0);
            assert_eq!(a.linear_state(), b.linear_state());
            assert_eq!(a.state(), b.state());
        }
    }
    // before the first sample there is nothing to hold
    let spec = ObserverSpec {
        a: A,
        b: B,
        gamma0: GAMMA_HAT,
        mu: MU,
        eta: ETA,
        eta_bar: ETA_BAR,
        discretisation: Discretisation::Implicit,
    };
    let mut fresh = Aismdob::new(&spec, true, H);
    fresh.propagate(7);
    assert_eq!(fresh.pending, 0);
    assert_eq!(fresh.estimate(0.3, 0.0), 0.0);
}
