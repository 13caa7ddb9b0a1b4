//! The adaptive integral sliding mode disturbance observer (AISMDOB), eqs. (15)-(20), one
//! channel p in {x, y, theta}; with the adaptive law (17) frozen it is the ISMDOB of C1.
//!
//! Continuous time, with c(t) = a + b t and the estimation error eps = e-bar - e-hat:
//! - (15) e-hat' = Gamma + Delta-hat
//! - (16) s = eps - eps(0) + int gamma-hat tanh(c eps)
//! - (17) gamma-hat' = mu [ s tanh(c s) + |s-bar| c sech^2(c s) ]
//! - (18) s-bar = nu + tanh(c s)
//! - (19) nu' = -eta-bar sgn(s-bar) - s + sech^2(c s) [ c (Delta-hat - gamma-hat tanh(c eps)) - b s ]
//!   - gamma-hat c sech^2(c s) sgn(s-bar)
//! - (20) Delta-hat = eta s - nu + gamma-hat [ tanh(c eps) + tanh(c s) ]
//!
//! (17) and (19) print sec^2; differentiating (18) shows that the factor is the derivative of
//! tanh, sech^2 (sec^2 would be singular at |c s| = pi/2). Initial values: e-hat(0) = e-bar(0),
//! so eps(0) = 0, nu(0) = 0 and s(0) = s-bar(0) = 0.
//!
//! # Discretisation
//! [`Discretisation::Explicit`] is forward Euler of all of the above. It chatters: s-bar never
//! reaches 0 in discrete time, both terms of (17) are >= 0, so gamma-hat only grows, and with
//! the one-sample neighbour latency the loop diverges at 1-5 ms.
//!
//! [`Discretisation::Implicit`] (the default) treats the two set-valued sgn(s-bar) terms of
//! (19) by backward Euler, in the spirit of Acary and Brogliato's implicit sliding-mode
//! discretisation. With G = eta-bar + gamma-hat c sech^2(c s) and nu~ the explicit update of
//! the smooth part of (19), the inclusion
//! `nu_k+1 = nu~ - h G sigma, sigma in Sgn(s-bar_k+1), s-bar_k+1 = nu_k+1 + tanh(c s_k+1)`
//! has the unique solution `sigma = sat(z / (h G))`, `z = nu~ + tanh(c s_k+1)`: s-bar lands
//! exactly on 0 whenever one step can reach it, and (17) is driven by that s-bar. The smooth
//! parts, (15) and the integral of (16), stay explicit. This keeps gamma-hat bounded at 1, 2
//! and 5 ms (tests pin it).
//!
//! # Samples that did not come
//! Between two samples `H = (k+1) h` can pass when k samples were skipped (the agent was
//! starved or stopped for less than `degraded.reinit_after`). The plant held the last control
//! over the gap, so the agent knows what was applied: [`Aismdob::propagate`] of the k extra
//! periods holds the observer's inputs, Gamma of (13)-(14) and Delta-hat of (20), and the
//! derivatives of the explicit parts taken at the last sample (zero-order hold): (15)
//! `e-hat += k h (Gamma + Delta-hat)`, the integral of (16) `+= k h gamma-hat tanh(c eps)`, the
//! smooth part of (19) likewise (explicit form: gamma-hat by (17) too), so that after
//! [`Aismdob::advance`] they have moved over H. The next [`Aismdob::estimate`] then takes its
//! backward-Euler step of (19) and its step of (17) (implicit form) over H in place of h. With
//! no skipped samples nothing changes, bit for bit.
//!
//! The two sgn(s-bar) terms of (19) are not held in the explicit form: on the sliding surface
//! they switch every sample, and their mean is the equivalent injection, not the last sign.
//! Held, they moved nu by eta-bar k h along it (at h = 0.2 ms, k = 5: 1.2e-2 off the
//! uninterrupted observer's Delta-hat, twice the 6.2e-3 of not propagating at all); the
//! implicit form solves them over H instead.

use platoon_model::{Discretisation, ObserverSpec};

fn sech2(x: f64) -> f64 {
    let c = x.cosh();
    1.0 / (c * c)
}

fn sgn(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// One channel of the AISMDOB (15)-(20).
#[derive(Debug, Clone)]
pub struct Aismdob {
    a: f64,
    b: f64,
    mu: f64,
    eta: f64,
    eta_bar: f64,
    adaptive: bool,
    implicit: bool,
    h: f64,
    initialized: bool,
    /// e-hat of (15), predicted for the current sample.
    e_hat: f64,
    /// The integral of (16), up to the current sample.
    integral: f64,
    /// nu of (19) at the current sample.
    nu: f64,
    /// Smooth part of the nu update, carried to the next sample (implicit form).
    nu_smooth_next: f64,
    gamma_hat: f64,
    /// Values at the current sample.
    c: f64,
    eps: f64,
    s: f64,
    s_bar: f64,
    delta_hat: f64,
    /// s and c of the previous sample, for the first term of (17) (implicit form).
    s_prev: f64,
    c_prev: f64,
    /// The derivatives [`Aismdob::advance`] integrated over one period, held over the periods
    /// of [`Aismdob::propagate`].
    held: Held,
    /// Periods propagated since the last [`Aismdob::advance`]: the next
    /// [`Aismdob::estimate`] steps over `(1 + pending) h`.
    pending: u64,
}

/// The derivatives of the last [`Aismdob::advance`], held over skipped samples (zero-order
/// hold of Gamma and Delta-hat).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Held {
    /// (15): Gamma + Delta-hat.
    e_hat: f64,
    /// The integrand of (16): gamma-hat tanh(c eps).
    integral: f64,
    /// The smooth part of (19). Its two sgn(s-bar) terms are not held: they switch, and
    /// held they would move nu by eta-bar k h along the last sign (module docs).
    nu: f64,
    /// The bracket of (17), `s tanh(c s) + |s-bar| c sech^2(c s)` (explicit, adaptive form;
    /// 0 otherwise): gamma-hat' = mu times it.
    gamma_hat: f64,
}

/// The observer's state at the current sample, for telemetry.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ObserverState {
    pub delta_hat: f64,
    pub gamma_hat: f64,
    pub s: f64,
    pub s_bar: f64,
    pub eps: f64,
}

impl Aismdob {
    /// `adaptive = false` freezes gamma-hat at `gamma0` (the ISMDOB of C1).
    pub fn new(spec: &ObserverSpec, adaptive: bool, h: f64) -> Self {
        Aismdob {
            a: spec.a,
            b: spec.b,
            mu: spec.mu,
            eta: spec.eta,
            eta_bar: spec.eta_bar,
            adaptive,
            implicit: spec.discretisation == Discretisation::Implicit,
            h,
            initialized: false,
            e_hat: 0.0,
            integral: 0.0,
            nu: 0.0,
            nu_smooth_next: 0.0,
            gamma_hat: spec.gamma0,
            c: spec.a,
            eps: 0.0,
            s: 0.0,
            s_bar: 0.0,
            delta_hat: 0.0,
            s_prev: 0.0,
            c_prev: spec.a,
            held: Held::default(),
            pending: 0,
        }
    }

    /// Takes the coupled error e-bar measured at time `t` and returns Delta-hat (20).
    /// Call [`Aismdob::advance`] once the sample's Gamma is known. The implicit steps of (19)
    /// and (17) span the interval since the last sample: h, or `(1 + k) h` after
    /// [`Aismdob::propagate`] of k.
    pub fn estimate(&mut self, e_bar: f64, t: f64) -> f64 {
        let c = self.a + self.b * t;
        self.c = c;
        // the interval since the last sample (h itself without skipped samples: the same bits)
        let h = if self.pending == 0 {
            self.h
        } else {
            (1 + self.pending) as f64 * self.h
        };
        self.pending = 0;
        if !self.initialized {
            // e-hat(0) = e-bar(0): eps(0) = 0, s(0) = 0, nu(0) = 0, s-bar(0) = 0
            self.initialized = true;
            self.e_hat = e_bar;
            self.eps = 0.0;
            self.s = 0.0;
            self.nu = 0.0;
            self.s_bar = 0.0;
        } else {
            self.eps = e_bar - self.e_hat;
            self.s = self.eps + self.integral; // eps(0) = 0
            let tanh_cs = (c * self.s).tanh();
            let sech2_cs = sech2(c * self.s);
            if self.implicit {
                let g = self.eta_bar + self.gamma_hat * c * sech2_cs;
                let z = self.nu_smooth_next + tanh_cs;
                let sigma = (z / (h * g)).clamp(-1.0, 1.0);
                self.nu = self.nu_smooth_next - h * g * sigma;
                self.s_bar = z - h * g * sigma;
                if self.adaptive {
                    self.gamma_hat += h
                        * self.mu
                        * (self.s_prev * (self.c_prev * self.s_prev).tanh()
                            + self.s_bar.abs() * c * sech2_cs);
                }
            } else {
                // nu was advanced explicitly in `advance`
                self.s_bar = self.nu + tanh_cs;
            }
        }
        let c_eps = (c * self.eps).tanh();
        self.delta_hat =
            self.eta * self.s - self.nu + self.gamma_hat * (c_eps + (c * self.s).tanh());
        self.delta_hat
    }

    /// Advances the observer to the next sample with this sample's Gamma of (13)-(14), one
    /// period h ahead; [`Aismdob::propagate`] goes on over skipped samples.
    pub fn advance(&mut self, gamma: f64) {
        let (h, c, s, eps) = (self.h, self.c, self.s, self.eps);
        let tanh_c_eps = (c * eps).tanh();
        let sech2_cs = sech2(c * s);
        let smooth =
            -s + sech2_cs * (c * (self.delta_hat - self.gamma_hat * tanh_c_eps) - self.b * s);
        // (15) and the integral of (16): explicit
        let e_hat_rate = gamma + self.delta_hat;
        self.e_hat += h * e_hat_rate;
        let gamma_hat_now = self.gamma_hat;
        let gamma_hat_bracket = if self.implicit {
            self.nu_smooth_next = self.nu + h * smooth;
            0.0
        } else {
            let sg = sgn(self.s_bar);
            self.nu += h * (smooth - self.eta_bar * sg - self.gamma_hat * c * sech2_cs * sg);
            if self.adaptive {
                let bracket = s * (c * s).tanh() + self.s_bar.abs() * c * sech2_cs;
                self.gamma_hat += h * self.mu * bracket;
                bracket
            } else {
                0.0
            }
        };
        self.integral += h * gamma_hat_now * tanh_c_eps;
        self.s_prev = s;
        self.c_prev = c;
        self.held = Held {
            e_hat: e_hat_rate,
            integral: gamma_hat_now * tanh_c_eps,
            nu: smooth,
            gamma_hat: gamma_hat_bracket,
        };
        self.pending = 0;
    }

    /// Goes on over `extra_periods` more control periods after [`Aismdob::advance`], when as
    /// many samples were skipped: the plant held the last command over them, so Gamma of
    /// (13)-(14) and Delta-hat of (20) are held (zero-order hold), and the explicit parts move
    /// with the derivatives of the last sample: (15) `e-hat += k h (Gamma + Delta-hat)`, the
    /// integral of (16) `+= k h gamma-hat tanh(c eps)`, the smooth part of (19) (explicit
    /// form: gamma-hat by (17) too; the sgn terms of (19) are not held, module docs) likewise,
    /// with k = `extra_periods`. The next [`Aismdob::estimate`] takes its implicit steps of
    /// (19) and (17) over the whole interval `(1 + k) h`. Does nothing before the first sample
    /// or for k = 0.
    pub fn propagate(&mut self, extra_periods: u64) {
        if extra_periods == 0 || !self.initialized {
            return;
        }
        let dt = extra_periods as f64 * self.h;
        let held = self.held;
        self.e_hat += dt * held.e_hat;
        self.integral += dt * held.integral;
        if self.implicit {
            self.nu_smooth_next += dt * held.nu;
        } else {
            self.nu += dt * held.nu;
            self.gamma_hat += dt * self.mu * held.gamma_hat;
        }
        self.pending += extra_periods;
    }

    /// The observer's memory between two samples that the next samples depend on, for the
    /// linear analysis of the sampled loop (`platoon::linear`): e-hat of (15), the integral of
    /// (16), nu of (19) and the smooth part of its next update (implicit form). gamma-hat of
    /// (17) is left out: at a sliding equilibrium (s = s-bar = 0) its update has zero
    /// derivative, so it is a parameter of the linearisation, not a state of it.
    pub fn linear_state(&self) -> [f64; 4] {
        [self.e_hat, self.integral, self.nu, self.nu_smooth_next]
    }

    /// Sets what [`Aismdob::linear_state`] returns.
    pub fn set_linear_state(&mut self, x: [f64; 4]) {
        [self.e_hat, self.integral, self.nu, self.nu_smooth_next] = x;
    }

    pub fn state(&self) -> ObserverState {
        ObserverState {
            delta_hat: self.delta_hat,
            gamma_hat: self.gamma_hat,
            s: self.s,
            s_bar: self.s_bar,
            eps: self.eps,
        }
    }
}

#[cfg(test)]
mod equation_tests;

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(discretisation: Discretisation) -> ObserverSpec {
        ObserverSpec {
            a: 2.5,
            b: 0.001,
            gamma0: 0.01,
            mu: 8.0,
            eta: 10.0,
            eta_bar: 10.0,
            discretisation,
        }
    }

    /// Runs e-bar' = Gamma(t) + Delta(t) through the observer, with `delta_int` the integral
    /// of Delta; returns the largest |Delta-hat - Delta| after `settle` seconds (Delta as its
    /// mean over the sample) and the largest gamma-hat.
    fn track(
        d: Discretisation,
        adaptive: bool,
        h: f64,
        delta_int: impl Fn(f64) -> f64,
        settle: f64,
        duration: f64,
    ) -> (f64, f64) {
        let mut obs = Aismdob::new(&spec(d), adaptive, h);
        let gamma_int = |t: f64| 0.15 * (2.0 * t).sin(); // integral of the known part
        let mut worst: f64 = 0.0;
        let mut max_gamma_hat: f64 = 0.0;
        let steps = (duration / h).round() as usize;
        for k in 0..steps {
            let t = k as f64 * h;
            let e_bar = 0.2 + gamma_int(t) + delta_int(t);
            let est = obs.estimate(e_bar, t);
            // the observer estimates the mean of Delta over the next sample
            let target = (delta_int(t + h) - delta_int(t)) / h;
            let g = (gamma_int(t + h) - gamma_int(t)) / h;
            if t >= settle {
                worst = worst.max((est - target).abs());
            }
            max_gamma_hat = max_gamma_hat.max(obs.state().gamma_hat);
            obs.advance(g);
        }
        (worst, max_gamma_hat)
    }

    /// The coupled error of e-bar' = Gamma + Delta with the known part Gamma applied by
    /// zero-order hold (Gamma_n over each period, held through the stall as the plant holds
    /// the command) and Delta(t) of integral `delta_int`, sampled at h; the samples n in
    /// `stall` do not reach the observer. `propagated`: [`Aismdob::propagate`] over them; else
    /// one period per sample (the old agent). Returns Delta-hat at each sample that came (NaN
    /// at the skipped ones).
    fn with_a_stall(
        d: Discretisation,
        h: f64,
        delta_int: fn(f64) -> f64,
        stall: std::ops::Range<usize>,
        propagated: bool,
        steps: usize,
    ) -> Vec<f64> {
        let mut obs = Aismdob::new(&spec(d), true, h);
        let mut e_bar = 0.2;
        let mut applied = 0.0;
        let mut skipped = 0u64;
        let mut out = Vec::with_capacity(steps);
        for n in 0..steps {
            let t = n as f64 * h;
            if stall.contains(&n) {
                skipped += 1;
                out.push(f64::NAN);
            } else {
                if propagated && skipped > 0 {
                    obs.propagate(skipped);
                }
                skipped = 0;
                out.push(obs.estimate(e_bar, t));
                applied = 0.3 * (2.0 * t).cos();
                obs.advance(applied);
            }
            e_bar += h * applied + delta_int(t + h) - delta_int(t);
        }
        out
    }

    #[test]
    fn regression_after_a_stall_of_k_steps_the_propagated_observer_keeps_its_estimate() {
        // A stall of k samples (k below `degraded.reinit_after / dt`) at t = 3 s, with a
        // constant Delta = 0.4 and a slow sinusoid 0.4 + 0.1 sin(t / 2); Gamma = 0.3 cos(2 t),
        // held over the stall as the plant holds the command. Compared with the observer that
        // got every sample: the propagated one predicts e-bar over the (k+1) h with its Gamma
        // and Delta-hat held, the uninterrupted one integrated them sample by sample, and both
        // know the Gamma they applied. So at the first sample after the stall their eps of (16)
        // differ by at most (k+1) h times the drift of the uninterrupted Delta-hat over the gap
        // (its estimation error itself, 4e-3 to 6e-3 here, cancels), and nu's held smooth part
        // of (19) by as much again; (20) passes that on with the gain eta + gamma-hat c (1 +
        // sech^2) <= 12. The bound 20 (k+1) h drift covers both; measured up to 0.08 of it
        // (constant) and 5.4 (sinusoid: the drift is Delta-hat tracking Delta), 1.5e-5 at most.
        // The old agent predicted one period and met k h (Gamma + Delta) (3.4e-3 to 1.6e-2):
        // 4.4e-2 to 0.19 off in Delta-hat, over 1000 times the bound.
        type Disturbance = fn(f64) -> f64;
        let constant: Disturbance = |t| 0.4 * t;
        let sinusoid: Disturbance = |t| 0.4 * t + 0.2 * (1.0 - (0.5 * t).cos());
        let (d, h) = (Discretisation::Implicit, 0.001);
        for (name, delta_int) in [("constant", constant), ("sinusoid", sinusoid)] {
            for k in [5usize, 20] {
                let at = (3.0 / h) as usize;
                let steps = at + k + 200;
                let every = with_a_stall(d, h, delta_int, 0..0, true, steps);
                let prop = with_a_stall(d, h, delta_int, at..at + k, true, steps);
                let old = with_a_stall(d, h, delta_int, at..at + k, false, steps);
                let drift = (at..at + k + 1)
                    .map(|n| (every[n] - every[at - 1]).abs())
                    .fold(0.0, f64::max);
                let bound = 20.0 * (k + 1) as f64 * h * drift;
                let off = |x: &[f64], from: usize, to: usize| {
                    (from..to)
                        .map(|n| (x[n] - every[n]).abs())
                        .fold(0.0, f64::max)
                };
                let after = at + k;
                let few = off(&prop, after, after + 10);
                assert!(few <= bound, "{name} k {k}: {few} vs {bound}");
                let old_few = off(&old, after, after + 10);
                assert!(old_few > 1000.0 * bound, "{name} k {k}: {old_few}");
                // and it stays with the uninterrupted one
                let late = off(&prop, after + 10, steps);
                assert!(late <= bound, "{name} k {k}: later {late} vs {bound}");
            }
        }
    }

    #[test]
    fn after_a_stall_the_explicit_observer_propagated_stays_within_its_chatter_of_the_uninterrupted_one(
    ) {
        // The explicit form chatters: nu moves by eta-bar h = 2e-3 each sample at h = 0.2 ms,
        // and two explicit observers a stall apart differ by about that. Propagated (the sgn
        // terms of (19) not held, module docs), the distance over the 10 samples after a stall
        // of k = 5 and 20 stays within 3 eta-bar h (measured 2.1e-3 and 4.2e-3 over 10 samples);
        // holding the sgn terms gave eta-bar (k+1) h (1.2e-2, 4.5e-2), and not propagating
        // 1.0e-2 and 3.7e-2.
        let h = 0.0002;
        let eta_bar = spec(Discretisation::Explicit).eta_bar;
        let constant: fn(f64) -> f64 = |t| 0.4 * t;
        for k in [5usize, 20] {
            let d = Discretisation::Explicit;
            let at = (3.0 / h) as usize;
            let steps = at + k + 200;
            let every = with_a_stall(d, h, constant, 0..0, true, steps);
            let prop = with_a_stall(d, h, constant, at..at + k, true, steps);
            let old = with_a_stall(d, h, constant, at..at + k, false, steps);
            let off = |x: &[f64]| {
                (at + k..at + k + 10)
                    .map(|n| (x[n] - every[n]).abs())
                    .fold(0.0, f64::max)
            };
            assert!(off(&prop) <= 3.0 * eta_bar * h, "k {k}: {}", off(&prop));
            assert!(off(&old) > 4.0 * eta_bar * h, "k {k}: {}", off(&old));
        }
    }

    #[test]
    fn implicit_observer_converges_to_a_constant_disturbance() {
        // Lemma 1 iv): Delta-hat -> Delta. s stays off 0 while gamma-hat < |Delta| (the
        // equivalent control needs gamma-hat >= |Delta|), and gamma-hat grows toward it.
        for h in [0.001, 0.002, 0.005] {
            let (err_1s, g) = track(Discretisation::Implicit, true, h, |t| 0.4 * t, 1.0, 20.0);
            // measured at 1, 2 and 5 ms: 0.004404 after 1 s (the three agree to 1e-6),
            // 5.39e-5 after 15 s, gamma-hat 0.3870. The bounds are 1.36x and 1.85x the
            // measured errors; gamma-hat's is |Delta| = 0.4, which it approaches from below.
            assert!(err_1s < 0.006, "h {h}: error after 1 s {err_1s}");
            let (err_15s, _) = track(Discretisation::Implicit, true, h, |t| 0.4 * t, 15.0, 20.0);
            assert!(err_15s < 1e-4, "h {h}: error after 15 s {err_15s}");
            assert!(g < 0.4, "h {h}: gamma-hat {g}");
        }
    }

    #[test]
    fn implicit_observer_tracks_a_harmonic_disturbance_within_its_bandwidth_bound() {
        // Delta = 0.5 sin(t): the lag error is bounded by max|Delta'| / eta = 0.05
        let (err, g) = track(
            Discretisation::Implicit,
            true,
            0.001,
            |t| 0.5 * (1.0 - t.cos()),
            2.0,
            12.0,
        );
        // measured: error 0.0390 (under the bound 0.05 of the comment above), gamma-hat
        // 0.1993. gamma-hat's bound (was 1.0) is max |Delta| = 0.5, as much as the
        // equivalent control ever needs.
        assert!(err < 0.05, "error {err}");
        assert!(g < 0.5, "gamma-hat {g}");
    }

    #[test]
    fn ismdob_of_c1_keeps_gamma_hat_at_its_initial_value_and_still_converges() {
        // with gamma = 0.01 < |Delta| the error is small but does not vanish as fast as with
        // the adaptive law (17)
        let (err, g) = track(
            Discretisation::Implicit,
            false,
            0.001,
            |t| -0.3 * t,
            2.0,
            20.0,
        );
        let (err_adaptive, _) = track(
            Discretisation::Implicit,
            true,
            0.001,
            |t| -0.3 * t,
            15.0,
            20.0,
        );
        // measured: 5.7e-4 frozen (from 2 s), 3.1e-4 adaptive (from 15 s); the bound is 1.75x
        assert!(err < 1e-3, "error {err}");
        assert!(err_adaptive < err, "{err_adaptive} vs {err}");
        assert_eq!(g, 0.01);
    }

    #[test]
    fn explicit_observer_converges_at_small_steps() {
        let (err, _) = track(
            Discretisation::Explicit,
            true,
            0.0002,
            |t| 0.4 * t,
            2.0,
            4.0,
        );
        // measured 0.0083; the bound (was 0.05, 6x) is 0.02, twice that rounded up
        assert!(err < 0.02, "error {err}");
    }

    #[test]
    fn regression_explicit_adaptive_gain_grows_without_bound_after_the_disturbance_ends() {
        // The discretisation bug this pins: with forward Euler, s-bar chatters around 0
        // instead of reaching it, both terms of (17) are >= 0, and gamma-hat grows forever
        // (and with it the estimation error). The implicit form lands on s-bar = 0 and
        // gamma-hat stops once the disturbance (0.4 for t < 1 s) is gone.
        let run = |d| {
            let mut obs = Aismdob::new(&spec(d), true, 0.005);
            let mut gamma_hat = Vec::new();
            for k in 0..4000 {
                let t = k as f64 * 0.005;
                obs.estimate(0.4 * t.min(1.0), t);
                gamma_hat.push(obs.state().gamma_hat);
                obs.advance(0.0);
            }
            gamma_hat
        };
        // measured: explicit 10.09 at step 2000 and 45.8 at 3999 (still growing: the bounds
        // 10 and +5 leave 4.6x and 7x), implicit 0.0287 (bound 3.5x) and not changed by one
        // bit after step 1000 (the check was within 1e-9; it is now equality).
        let explicit = run(Discretisation::Explicit);
        let implicit = run(Discretisation::Implicit);
        assert!(
            explicit[3999] > 10.0,
            "explicit gamma-hat {}",
            explicit[3999]
        );
        assert!(explicit[3999] > explicit[2000] + 5.0);
        assert!(
            implicit[3999] < 0.1,
            "implicit gamma-hat {}",
            implicit[3999]
        );
        assert_eq!(implicit[3999], implicit[1000]);
    }

    #[test]
    fn implicit_projection_lands_on_the_sliding_surface_when_one_step_reaches_it() {
        let mut obs = Aismdob::new(&spec(Discretisation::Implicit), true, 0.001);
        obs.estimate(0.0, 0.0);
        obs.advance(0.0);
        // a small measured deviation: |z| <= h G, so s-bar is exactly 0
        obs.estimate(1e-4, 0.001);
        assert_eq!(obs.state().s_bar, 0.0);
        // a large one cannot be absorbed in one step: s-bar keeps its sign, shrunk by h G
        let mut obs2 = obs.clone();
        obs2.advance(0.0);
        obs2.estimate(0.5, 0.002);
        let st = obs2.state();
        assert!(st.s_bar > 0.0);
    }

    #[test]
    fn initial_sample_has_zero_sliding_surfaces() {
        let mut obs = Aismdob::new(&spec(Discretisation::Implicit), true, 0.001);
        let d = obs.estimate(0.7, 0.0);
        let st = obs.state();
        assert_eq!((st.s, st.s_bar, st.eps, d), (0.0, 0.0, 0.0, 0.0));
    }
}
