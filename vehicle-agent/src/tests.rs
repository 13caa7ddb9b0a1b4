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

#[test]
fn the_built_in_proposed_and_c1_followers_declare_the_coupled_law_and_the_others_do_not() {
    use crate::agent::VehicleAgent;
    let sensor = SensorSample {
        vehicle: 3,
        has_predecessor: 1,
        predecessor: platoon_model::geometry::RelativePose {
            x: 0.5,
            y: 0.0,
            theta: 0.0,
        },
        v: 3.0,
        ..SensorSample::default()
    };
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
