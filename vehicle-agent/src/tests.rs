//! The unit tests of the crate root: the reported angular velocity, the rear predictor of
//! (3)-(6), the leader's reference of (40) and its control, and the follower agent (at rest on
//! its target, heterogeneous platoons, its own gains and look-ahead).
// Tolerances of 1e-15 to 1e-10 below are float error bounds (an ulp of 1 is 2.2e-16) of the
// few operations between the code's value and the hand-computed one, with room; where a bound
// is a statistic or copied from a run, its reason is written next to it.
use crate::follower::FollowerAgent;
use crate::leader::{leader_control, LeaderReference};
use crate::neighbours::Side;
use crate::output::{AgentOutput, ReportedOmega};
use crate::rear_predictor::RearPredictor;
use platoon_model::geometry::arc_angle;
use platoon_model::{Beacon, ControllerKind, Scenario, SensorSample};

#[test]
fn the_reported_angular_velocity_is_the_command_with_bounded_keyed_noise() {
    let mut s = Scenario::paper_sim();
    s.noise.omega_ratio = 0.02;
    let r = ReportedOmega::new(&s, 3);
    let mut sum2 = 0.0;
    let k = 50_000u64;
    for step in 0..k {
        let w = r.measure(0.5, step);
        assert!((w / 0.5 - 1.0).abs() <= 0.02 + 1e-15);
        assert_eq!(w, r.measure(0.5, step));
        sum2 += (w / 0.5 - 1.0).powi(2);
    }
    let sd = (sum2 / k as f64).sqrt();
    // measured 0.0066752. Clamped at 3 sigma, sd = 0.02/3 * 0.99750 = 0.0066500; its
    // standard error over 50 000 draws is sd / sqrt(2k) = 2.1e-5. The bound (was 3e-4, 14
    // of them) is the clamp's 1.7e-5 plus 4 standard errors, rounded up: 1e-4.
    assert!((sd - 0.02 / 3.0).abs() < 1e-4, "sd {sd}");
    // another vehicle draws other numbers; no noise without the ratio
    assert_ne!(ReportedOmega::new(&s, 4).measure(0.5, 7), r.measure(0.5, 7));
    s.noise.omega_ratio = 0.0;
    assert_eq!(ReportedOmega::new(&s, 3).measure(0.5, 7), 0.5);
    // a follower's beacon carries it
    let mut f = FollowerAgent::new(&Scenario::paper_sim(), 3);
    let sensor = SensorSample {
        step: 0,
        vehicle: 3,
        has_predecessor: 1,
        predecessor: platoon_model::geometry::RelativePose {
            x: 0.6,
            y: 0.1,
            theta: 0.0,
        },
        v: 3.0,
        ..SensorSample::default()
    };
    let out = f.step(&sensor);
    let want = ReportedOmega::new(&Scenario::paper_sim(), 3).measure(out.control.omega, 0);
    assert_eq!(out.beacon.omega, want);
    assert_ne!(out.beacon.omega, out.control.omega);
}

#[test]
fn the_rear_predictor_carries_the_errors_of_eq_3_with_the_kinematics_of_eq_4_to_6() {
    use platoon_model::geometry::{relative_errors, target_posture, Posture};
    // vehicle i drives a circle (v = 3, omega = 0.4), its rear neighbour r another one
    // (v = 2.8, omega = 0.3); alpha of (2) from i's steady curvature, as r's filter has it
    let (h, l) = (0.001, 0.5);
    let (vi, wi, vr, wr) = (3.0, 0.4, 2.8, 0.3);
    let pose = |v: f64, w: f64, x0: f64, y0: f64, th0: f64, t: f64| {
        let th = th0 + w * t;
        Posture::new(
            x0 + v / w * (th.sin() - th0.sin()),
            y0 - v / w * (th.cos() - th0.cos()),
            th,
        )
    };
    let alpha = arc_angle(l, wi / vi);
    let errors = |t: f64| {
        let me = pose(vi, wi, 1.0, 2.0, 0.2, t);
        let rear = pose(vr, wr, 0.45, 1.85, 0.15, t);
        relative_errors(&rear, &target_posture(&me, l, alpha))
    };
    let mut p = RearPredictor::new(h, l, 0.1, 100);
    // 3 s of history: the curvature filter has converged (30 time constants)
    for step in 0..3000u64 {
        p.record(step, vi, wi);
    }
    let sent = 2980u64;
    let e0 = errors(sent as f64 * h);
    let b = Beacon {
        step: sent,
        v: vr,
        omega: wr,
        e_x: e0.e_x,
        e_y: e0.e_y,
        e_theta: e0.e_theta,
        ..Beacon::default()
    };
    // 20 periods later the prediction is the true error to within Euler's O(h) error
    let now = sent + 20;
    let (px, py) = p.predict(&b, now);
    let truth = errors(now as f64 * h);
    // measured: 2.3e-6 (x) and 4.6e-7 (y) off; the bound is 9 times the x error, and the
    // motion it must tell from holding is 0.018 m (below)
    assert!((px - truth.e_x).abs() < 2e-5, "{px} vs {}", truth.e_x);
    assert!((py - truth.e_y).abs() < 2e-5, "{py} vs {}", truth.e_y);
    // and it moved: holding the beacon would be off by the 20 ms of motion
    assert!((e0.e_x - truth.e_x).abs() + (e0.e_y - truth.e_y).abs() > 1e-3);
    // a beacon of the current period is not carried
    assert_eq!(p.predict(&Beacon { step: now, ..b }, now), (b.e_x, b.e_y));
}

#[test]
fn leader_reference_integrates_eq_40() {
    let s = Scenario::paper_sim();
    let r = LeaderReference::new(&s);
    let deg = |x: f64| x.to_radians();
    assert_eq!(r.omega(2.0), 0.0);
    assert!((r.omega(3.5) - deg(20.0)).abs() < 1e-12);
    assert!((r.omega(4.0) - deg(40.0)).abs() < 1e-12);
    assert!((r.omega(8.0) - deg(40.0)).abs() < 1e-12);
    assert!((r.omega(10.0) - 0.0).abs() < 1e-12);
    assert!((r.omega(11.0) - deg(-40.0)).abs() < 1e-12);
    assert!((r.omega(16.5) - deg(-20.0)).abs() < 1e-12);
    assert!(r.omega(17.0).abs() < 1e-12 && r.omega(20.0).abs() < 1e-12);
    assert_eq!(r.speed(12.0), 3.0);
}

#[test]
fn leader_control_meets_the_reference_at_both_ends_of_every_interval() {
    let s = Scenario::paper_sim();
    let r = LeaderReference::new(&s);
    let h = 0.003; // 4.0 is not a multiple of h: a breakpoint inside an interval
    for step in [0u64, 1000, 1333, 3000] {
        let c = leader_control(&r, step, h);
        let t = step as f64 * h;
        assert!((c.omega - r.omega(t)).abs() < 1e-12);
        assert!((c.omega + c.omega_dot * h - r.omega(t + h)).abs() < 1e-12);
    }
}

#[test]
fn a_follower_on_its_target_behind_a_straight_leader_commands_nothing() {
    let mut s = Scenario::paper_sim();
    s.platoon.followers = 1;
    s.noise.velocity_ratio = 0.0;
    for kind in [
        ControllerKind::Proposed,
        ControllerKind::C1,
        ControllerKind::C2,
        ControllerKind::C3,
        ControllerKind::Follow,
    ] {
        s.controller.kind = kind;
        let mut f = FollowerAgent::new(&s, 1);
        let sensor = SensorSample {
            step: 0,
            vehicle: 1,
            has_predecessor: 1,
            predecessor: platoon_model::geometry::RelativePose {
                x: 0.5,
                y: 0.0,
                theta: 0.0,
            },
            v: 3.0,
            omega: 0.0,
            ..SensorSample::default()
        };
        for k in 0..50u64 {
            let pred = Beacon {
                step: k.saturating_sub(1),
                announce: u8::from(k == 0),
                v: 3.0,
                ..Beacon::default()
            };
            f.receive(Side::Predecessor, &pred);
            let out = f.step(&SensorSample { step: k, ..sensor });
            // measured: |u| up to 1.4e-13 (rounding of errors of a platoon at rest on its
            // targets), omega 0. The bounds (were 1e-9) are 1e-11, 70 times that.
            assert!(out.control.u.abs() < 1e-11, "{kind}: u {}", out.control.u);
            assert!(
                out.control.omega.abs() < 1e-11,
                "{kind}: omega {}",
                out.control.omega
            );
        }
    }
}

/// The outputs of follower `id` of `s` over 200 steps of a curve, fed the same sensor
/// samples and neighbour beacons whatever its method.
fn outputs_of(s: &Scenario, id: u32) -> Vec<AgentOutput> {
    let mut f = FollowerAgent::new(s, id);
    (0..200u64)
        .map(|k| {
            let t = k as f64 * s.time.dt;
            let beacon = |vehicle: u32, e: f64| Beacon {
                step: k.saturating_sub(1),
                vehicle,
                announce: u8::from(k == 0),
                // neighbours of the proposed method: a proposed follower couples the rear one
                coupled_law: 1,
                v: 3.0,
                omega: 0.4 * (2.0 * t).sin(),
                e_x: e,
                e_y: -e,
                ..Beacon::default()
            };
            f.receive(Side::Predecessor, &beacon(id - 1, 0.01));
            f.receive(Side::Rear, &beacon(id + 1, 0.02 * (3.0 * t).cos()));
            f.step(&SensorSample {
                step: k,
                vehicle: id,
                has_predecessor: 1,
                predecessor: platoon_model::geometry::RelativePose {
                    x: 0.55 + 0.01 * t,
                    y: 0.02 * t.sin(),
                    theta: 0.05 * t,
                },
                v: 3.0 - 0.1 * t,
                omega: 0.3 * t,
                ..SensorSample::default()
            })
        })
        .collect()
}

#[test]
fn a_follower_of_a_heterogeneous_platoon_runs_its_own_method_and_the_others_the_platoons() {
    let mut mixed = Scenario::paper_sim();
    mixed.vehicles = vec![platoon_model::VehicleSpec {
        id: 3,
        controller: Some(ControllerKind::C3),
        look_ahead: None,
        vehicle_length: None,
        gains: None,
    }];
    let mut all_c3 = Scenario::paper_sim();
    all_c3.controller.kind = ControllerKind::C3;
    let proposed = Scenario::paper_sim();
    assert!(mixed.is_heterogeneous() && !proposed.is_heterogeneous());
    // the paper's Table 2 is not printed next to a mixed platoon's numbers
    assert!(mixed.reference(ControllerKind::Proposed).is_none());
    assert!(proposed.reference(ControllerKind::Proposed).is_some());
    assert_eq!(mixed.controller_of(3), ControllerKind::C3);
    assert_eq!(mixed.controller_of(2), ControllerKind::Proposed);
    // vehicle 3 of the mixed platoon is the C3 of an all-C3 platoon, bit for bit (C3 does
    // not couple the rear errors: lambda = 1, q = 0) ...
    assert_eq!(outputs_of(&mixed, 3), outputs_of(&all_c3, 3));
    // ... and not the proposed method of the platoon-wide setting
    assert_ne!(
        outputs_of(&mixed, 3).last().unwrap().control,
        outputs_of(&proposed, 3).last().unwrap().control
    );
    // its neighbours keep the platoon's method
    for id in [2, 4] {
        assert_eq!(
            outputs_of(&mixed, id),
            outputs_of(&proposed, id),
            "vehicle {id}"
        );
    }
}

#[test]
fn a_follower_with_its_own_gains_and_look_ahead_computes_what_a_platoon_of_them_would() {
    let resolve = |text: &str| Scenario::resolve_text("test", text).unwrap();
    let own = "[platoon]\nlook_ahead = 0.4\n[controller]\nlambda = 0.9\nq = 0.5\n\
               [controller.proposed]\nk_x = 2.5\nk_theta = 4.0\n\
               [controller.observer]\nmu = 5.0\n";
    let mixed = resolve(
        "[[vehicles]]\nid = 3\nlook_ahead = 0.4\n[vehicles.gains]\nlambda = 0.9\nq = 0.5\n\
         [vehicles.gains.proposed]\nk_x = 2.5\nk_theta = 4.0\n\
         [vehicles.gains.observer]\nmu = 5.0\n",
    );
    let uniform_own = resolve(own);
    let proposed = Scenario::paper_sim();
    assert!(mixed.is_heterogeneous());
    // vehicle 3 is the vehicle 3 of a platoon that has its gains and look-ahead throughout,
    // bit for bit: the coupling (8) with its lambda and q, the observer (15)-(20) and the
    // law (22), (28) with its gains, its errors (3) about its own target (2) ...
    assert_eq!(outputs_of(&mixed, 3), outputs_of(&uniform_own, 3));
    assert_ne!(
        outputs_of(&mixed, 3).last().unwrap().control,
        outputs_of(&proposed, 3).last().unwrap().control
    );
    // ... and the others keep the platoon's (their rear neighbour's beacons carry its
    // errors as it computed them)
    for id in [2, 4] {
        assert_eq!(
            outputs_of(&mixed, id),
            outputs_of(&proposed, id),
            "vehicle {id}"
        );
    }
    // each part on its own changes vehicle 3's control
    for part in [
        "look_ahead = 0.4\n",
        "[vehicles.gains]\nq = 0.5\n",
        "[vehicles.gains.proposed]\nk_x = 2.5\n",
        "[vehicles.gains.observer]\nmu = 5.0\n",
    ] {
        let one = resolve(&format!("[[vehicles]]\nid = 3\n{part}"));
        assert_ne!(
            outputs_of(&one, 3).last().unwrap().control,
            outputs_of(&proposed, 3).last().unwrap().control,
            "{part:?}"
        );
    }
}

#[test]
fn regression_a_step_skipped_under_load_is_not_reported_as_a_re_initialisation() {
    // a real-time run beside busy loops recorded "re-initialised after skipping 1 steps" for
    // every missed step, though the agent re-initialises only after `degraded.reinit_after`
    // (50 steps of the paper scenario)
    let s = Scenario::paper_sim();
    let limit = (s.degraded.reinit_after / s.time.dt).round() as u64;
    let mut f = FollowerAgent::new(&s, 3);
    let skipped_at = |f: &mut FollowerAgent, k: u64| {
        let sensor = SensorSample {
            step: k,
            vehicle: 3,
            has_predecessor: 1,
            predecessor: platoon_model::geometry::RelativePose {
                x: 0.6,
                y: 0.01,
                theta: 0.0,
            },
            v: 3.0,
            ..SensorSample::default()
        };
        f.step(&sensor).telemetry.unwrap().skipped_steps
    };
    for k in 0..10 {
        assert_eq!(skipped_at(&mut f, k), 0);
    }
    // one step, and then as many as the limit, skipped: the observer goes on
    assert_eq!(skipped_at(&mut f, 11), 0);
    assert_eq!(skipped_at(&mut f, 12 + limit), 0);
    // one more than the limit: re-initialised, and reported
    let k = 13 + limit + limit + 1;
    assert_eq!(skipped_at(&mut f, k), limit as u32 + 1);
    assert_eq!(skipped_at(&mut f, k + 1), 0);
}

/// Follower `id` of `s` (its own method `kind`) over `steps` steps behind a predecessor at
/// cruise, its rear neighbour declaring the coupled law or not by step (`declares`): the
/// telemetry of each step.
fn with_rear_declaring(
    kind: ControllerKind,
    declares: impl Fn(u64) -> bool,
    steps: u64,
) -> Vec<platoon_model::ObserverTelemetry> {
    let mut s = Scenario::paper_sim();
    s.controller.kind = kind;
    let mut f = FollowerAgent::new(&s, 3);
    (0..steps)
        .map(|k| {
            let sent = |vehicle: u32, coupled_law: u8| Beacon {
                step: k.saturating_sub(1),
                vehicle,
                announce: u8::from(k == 0),
                coupled_law,
                v: 3.0,
                e_x: 0.01,
                e_y: -0.02,
                ..Beacon::default()
            };
            f.receive(Side::Predecessor, &sent(2, 1));
            f.receive(Side::Rear, &sent(4, u8::from(declares(k))));
            let out = f.step(&SensorSample {
                step: k,
                vehicle: 3,
                has_predecessor: 1,
                predecessor: platoon_model::geometry::RelativePose {
                    x: 0.52,
                    y: 0.01,
                    theta: 0.0,
                },
                v: 3.0,
                ..SensorSample::default()
            });
            out.telemetry.unwrap()
        })
        .collect()
}

#[test]
fn regression_mixed_platoons_a_proposed_follower_is_the_tail_to_a_rear_neighbour_of_another_law() {
    // paper-sim with vehicle 5 on `follow` among proposed ones: vehicle 4 coupled (8) the
    // errors of a vehicle that defines (alpha = 0) and drives them differently, was pulled by
    // them for ever, and the platoon collided (7 collisions in 20 s) and diverged at 5.4 s
    use platoon_model::{Mode, ModeSet};
    let decoupled = |t: &platoon_model::ObserverTelemetry| {
        ModeSet::from_bits(t.modes).contains(Mode::Decoupled)
    };
    for kind in [ControllerKind::Proposed, ControllerKind::C1] {
        // a rear neighbour that declares the coupled law: q = 1 of (8), the paper's
        let coupled = with_rear_declaring(kind, |_| true, 20);
        assert!(coupled
            .iter()
            .all(|t| t.q_coupling == 1.0 && t.coupled == 1));
        // one that does not (`follow`, C2, C3, a program that does not say so): the tail's
        // q = 0, without the degraded `decoupled` mode (that is for a silent rear neighbour)
        let tail = with_rear_declaring(kind, |_| false, 20);
        assert!(
            tail.iter()
                .all(|t| t.q_coupling == 0.0 && t.coupled == 0 && !decoupled(t)),
            "{kind}"
        );
        // the rear errors are in the coupled errors (8) only when coupled
        assert_ne!(coupled[10].e_bar[0], tail[10].e_bar[0]);
        // one that stops declaring is let go at once; when it declares again the coupling
        // comes back through the band and the ramp, as after a silence
        let switching = with_rear_declaring(kind, |k| !(5..10).contains(&k), 20);
        assert_eq!(switching[4].q_coupling, 1.0);
        assert!(switching[5..10]
            .iter()
            .all(|t| t.q_coupling == 0.0 && !decoupled(t)));
        assert!(switching[10].q_coupling < 1.0);
        assert!(ModeSet::from_bits(switching[11].modes).contains(Mode::Recoupling));
    }
    // C2 couples its rear neighbour whatever it runs, as in the paper's Table 2; follow and
    // C3 never couple
    let c2 = with_rear_declaring(ControllerKind::C2, |_| false, 20);
    assert!(c2.iter().all(|t| t.q_coupling == 1.0));
    for kind in [ControllerKind::Follow, ControllerKind::C3] {
        assert!(with_rear_declaring(kind, |_| true, 20)
            .iter()
            .all(|t| t.q_coupling == 0.0));
    }
}

/// A sample of follower `vehicle` at 3 m/s with its predecessor a look-ahead (0.5 m) straight
/// ahead: on its target.
fn on_its_target(vehicle: u32) -> SensorSample {
    SensorSample {
        vehicle,
        has_predecessor: 1,
        predecessor: platoon_model::geometry::RelativePose {
            x: 0.5,
            y: 0.0,
            theta: 0.0,
        },
        v: 3.0,
        ..SensorSample::default()
    }
}

#[test]
fn the_built_in_proposed_and_c1_followers_declare_the_coupled_law_and_the_others_do_not() {
    use crate::agent::VehicleAgent;
    let sensor = on_its_target(3);
    let declared = |mut a: VehicleAgent| {
        let announced = a.announce(&sensor).coupled_law;
        (announced, a.step(&sensor).beacon.coupled_law)
    };
    for (kind, declares) in [
        (ControllerKind::Proposed, 1),
        (ControllerKind::C1, 1),
        (ControllerKind::C2, 0),
        (ControllerKind::C3, 0),
        (ControllerKind::Follow, 0),
    ] {
        let mut s = Scenario::paper_sim();
        s.controller.kind = kind;
        assert_eq!(
            declared(VehicleAgent::new(&s, 3)),
            (declares, declares),
            "{kind}"
        );
    }
    // a law of the user's own does not, unless it says so
    #[derive(Clone)]
    struct Still;
    impl crate::laws::PlatoonController for Still {
        fn control(
            &mut self,
            _: &crate::laws::FollowerStep,
            _: &mut platoon_model::ObserverTelemetry,
        ) -> crate::laws::Command {
            crate::laws::Command { u: 0.0, omega: 0.0 }
        }
    }
    let s = Scenario::paper_sim();
    assert_eq!(
        declared(VehicleAgent::with_controller(&s, 3, Still)),
        (0, 0)
    );
    assert_eq!(
        declared(VehicleAgent::with_controller(&s, 3, Still).declaring_coupled_law(true)),
        (1, 1)
    );
    assert_eq!(
        declared(VehicleAgent::new(&s, 3).declaring_coupled_law(false)),
        (0, 0)
    );
}

/// Follower 3 of the paper scenario over `steps` steps of a drive whose coupled errors (8)
/// move (the predecessor drifts away and sideways, the rear neighbour's errors oscillate),
/// the predecessor's beacons saying omega = 0.2 up to step `turn - 1` and 0.5 from step `turn`
/// on (v = 3); the sensor samples of the steps in `stall` do not reach the agent (the beacons
/// do). Returns the agent after each step it computed (`None` at the skipped ones) and its
/// telemetry.
fn stalled_follower(
    s: &Scenario,
    stall: std::ops::Range<u64>,
    turn: u64,
    steps: u64,
) -> Vec<Option<(FollowerAgent, platoon_model::ObserverTelemetry)>> {
    let mut f = FollowerAgent::new(s, 3);
    (0..steps)
        .map(|k| {
            let t = k as f64 * s.time.dt;
            let sent = |vehicle: u32, omega: f64, e: f64| Beacon {
                step: k.saturating_sub(1),
                vehicle,
                announce: u8::from(k == 0),
                coupled_law: 1,
                v: 3.0,
                omega,
                e_x: e,
                e_y: -0.5 * e,
                ..Beacon::default()
            };
            let omega_pred = if k.saturating_sub(1) >= turn {
                0.5
            } else {
                0.2
            };
            f.receive(Side::Predecessor, &sent(2, omega_pred, 0.01));
            f.receive(Side::Rear, &sent(4, 0.3, 0.02 * (3.0 * t).cos()));
            if stall.contains(&k) {
                return None;
            }
            let out = f.step(&SensorSample {
                step: k,
                vehicle: 3,
                has_predecessor: 1,
                predecessor: platoon_model::geometry::RelativePose {
                    x: 0.55 + 0.05 * t,
                    y: 0.02 * (2.0 * t).sin(),
                    theta: 0.05 * t,
                },
                v: 3.0,
                omega: 0.3,
                ..SensorSample::default()
            });
            Some((f.clone(), out.telemetry.unwrap()))
        })
        .collect()
}

fn observers_of(f: &FollowerAgent) -> &[crate::observer::Aismdob; 3] {
    match &f.law {
        crate::method::Law::Proposed(l) => l.observers(),
        _ => panic!("not the proposed law"),
    }
}

#[test]
fn regression_a_stall_of_k_steps_advances_the_followers_observer_and_curvature_filter_over_k_plus_1_periods(
) {
    // A follower starved for k steps (below `degraded.reinit_after / dt`, 50 here) went on
    // with its AISMDOB (15)-(20) and the curvature filter behind alpha of (2) moved one
    // period per sample, though (k+1) h passed. The plant held its command over the gap, so
    // the agent now carries both over (k+1) h with the inputs held.
    let s = Scenario::paper_sim();
    let h = s.time.dt;
    let limit = (s.degraded.reinit_after / s.time.dt).round() as u64;
    let tau = s.gains_of(3).curvature_tau;
    let obs_spec = &s.gains_of(3).observer;
    for k in [5u64, 20] {
        assert!(k <= limit);
        // the stall starts at step 1501; the predecessor's curvature steps there
        let last = 1500u64;
        let next = last + k + 1;
        let every = stalled_follower(&s, 0..0, last, next + 1);
        let stalled = stalled_follower(&s, last + 1..next, last, next + 1);
        let (before, tm0) = stalled[last as usize].clone().unwrap();
        let (after, tm1) = stalled[next as usize].clone().unwrap();
        let (_, tm_every) = every[next as usize].clone().unwrap();
        assert_eq!(tm1.skipped_steps, 0, "not a re-initialisation");

        // The curvature filter: the raw curvature 0.5 / 3 held over (k+1) h, the exact
        // solution kappa + (kappa_0 - kappa) exp(-(k+1) h / tau); and the uninterrupted
        // follower's k+1 updates with the same input, exp(-h / tau)^(k+1): both to rounding
        // (1e-12 is thousands of ulps of a curvature of 0.17 1/m)
        let raw = 0.5 / 3.0;
        let exact = raw + (tm0.kappa - raw) * (-((k + 1) as f64) * h / tau).exp();
        assert!(
            (tm1.kappa - exact).abs() < 1e-12,
            "k {k}: {} vs {exact}",
            tm1.kappa
        );
        assert!(
            (tm1.kappa - tm_every.kappa).abs() < 1e-12,
            "k {k}: {} vs {}",
            tm1.kappa,
            tm_every.kappa
        );
        // one period (the old agent) would be off by (kappa - kappa_0)(exp(-h/tau) -
        // exp(-(k+1) h/tau)) = 0.1 (0.990 - 0.942) = 4.8e-3 at k = 5 (tau = 0.1 s)
        let one_period = tm0.kappa + (1.0 - (-h / tau).exp()) * (raw - tm0.kappa);
        assert!((one_period - exact).abs() > 4e-3, "k {k}");

        // The observers (15)-(20), each channel: e-hat and the integral of (16) held over the
        // k more periods from the state `advance` left after step 1500. The next sample's
        // eps = e-bar - e-hat and s of (16) show them; the bound is the 1e-12 (1 + |x|) of the
        // equation tests (a few roundings of values of order 1).
        let t0 = last as f64 * h;
        let c0 = obs_spec.a + obs_spec.b * t0;
        let kh = k as f64 * h;
        for p in 0..3 {
            let obs0 = &observers_of(&before)[p];
            let [e_hat, integral, _, _] = obs0.linear_state();
            let st0 = obs0.state();
            let e_hat_held = e_hat + kh * (tm0.gamma[p] + tm0.delta_hat[p]);
            let integral_held = integral + kh * tm0.gamma_hat[p] * (c0 * st0.eps).tanh();
            let st1 = observers_of(&after)[p].state();
            let eps = tm1.e_bar[p] - e_hat_held;
            crate::equation_tests::close(st1.eps, eps, &format!("k {k} channel {p}: eps"));
            crate::equation_tests::close(
                st1.s,
                eps + integral_held,
                &format!("k {k} channel {p}: s (16)"),
            );
            // Delta-hat of the telemetry is that of the observers propagated over k (the law
            // passes the k on to each channel once, before its estimates): bit for bit
            let mut propagated = obs0.clone();
            propagated.propagate(k);
            let t1 = next as f64 * h;
            assert_eq!(
                propagated.estimate(tm1.e_bar[p], t1),
                tm1.delta_hat[p],
                "k {k} channel {p}"
            );
            assert_eq!(propagated.state(), st1, "k {k} channel {p}");
            // one period per sample (the old agent) predicted e-hat short by k h (Gamma +
            // Delta-hat), 4.3e-4 to 4.0e-3 on this drive: 1e8 times the tolerance above
            let shortfall = kh * (tm0.gamma[p] + tm0.delta_hat[p]);
            assert!(shortfall.abs() > 1e-4, "k {k} channel {p}: {shortfall}");
            // Against the follower that got every sample: this drive's samples do not answer
            // the commands, so over the gap they are not those of the held command, and the
            // propagated Delta-hat is off the uninterrupted one by what Gamma of (13) moved
            // (measured 7e-5 to 2.4e-3); the old agent's observer, fed the same e-bar, was off
            // 5e-3 to 5.6e-2, 16 to 75 times more. The bound asks for 5 times less.
            let mut old = obs0.clone();
            let old_delta_hat = old.estimate(tm1.e_bar[p], t1);
            let prop_off = (tm1.delta_hat[p] - tm_every.delta_hat[p]).abs();
            let old_off = (old_delta_hat - tm_every.delta_hat[p]).abs();
            assert!(
                prop_off < old_off / 5.0,
                "k {k} channel {p}: {prop_off} vs {old_off}"
            );
        }
    }
}

#[test]
fn a_law_of_the_users_own_is_told_of_the_periods_that_passed_and_only_within_the_re_initialisation_limit(
) {
    use std::sync::{Arc, Mutex};
    // the plant held the command over the skipped steps: a law with memory hears of them
    // before its next `control`; a gap beyond the limit re-initialises it instead
    #[derive(Clone)]
    struct Told(Arc<Mutex<Vec<u64>>>);
    impl crate::laws::PlatoonController for Told {
        fn control(
            &mut self,
            _: &crate::laws::FollowerStep,
            _: &mut platoon_model::ObserverTelemetry,
        ) -> crate::laws::Command {
            self.0.lock().unwrap().push(0);
            crate::laws::Command { u: 0.0, omega: 0.0 }
        }
        fn propagate(&mut self, extra_periods: u64) {
            self.0.lock().unwrap().push(extra_periods);
        }
    }
    let s = Scenario::paper_sim();
    let limit = (s.degraded.reinit_after / s.time.dt).round() as u64;
    let told = Arc::new(Mutex::new(Vec::new()));
    let mut f = FollowerAgent::with_controller(&s, 3, Told(told.clone()));
    let sensor = on_its_target(3);
    let mut k = 0;
    for gap in [0, 0, 3, 0, limit, limit + 1, 0] {
        k += gap + 1;
        f.receive(
            Side::Predecessor,
            &Beacon {
                step: k - 1,
                vehicle: 2,
                v: 3.0,
                ..Beacon::default()
            },
        );
        f.step(&SensorSample { step: k, ..sensor });
    }
    // 0 is a `control`; the gap of limit + 1 starts the law afresh (a copy made before any
    // step) and is not propagated
    assert_eq!(*told.lock().unwrap(), vec![0, 0, 3, 0, 0, limit, 0, 0, 0]);
}
