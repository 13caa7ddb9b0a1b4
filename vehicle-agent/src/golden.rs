//! The numbers the Python package (`python/platoon_agent`, `examples/follow.py`,
//! `examples/c3.py`) must reproduce bit for bit, computed here by the Rust code and committed as
//! `python/tests/golden.json`; `python/tests` checks the Python against them. Regenerate with
//! `PLATOON_REGENERATE=1 cargo test --release -p vehicle-agent golden`.

use crate::follower::FollowerAgent;
use crate::laws::stop_and_go;
use crate::neighbours::{BeaconLink, Side};
use crate::output::ReportedOmega;
use platoon_model::geometry::{
    arc_angle, arc_angle_rate, relative_errors_from_sensed, wrap_angle, CurvatureFilter,
    RelativeErrors, RelativePose,
};
use platoon_model::{
    keyed_normal, mix64, Beacon, ControllerKind, FaultSpec, Scenario, SensorSample, VehicleSpec,
};
use std::fmt::Write;

/// A JSON number: Rust's shortest round-trip form, which Python's `json` reads back exactly.
fn num(x: f64) -> String {
    assert!(x.is_finite());
    format!("{x:?}")
}

fn list(items: impl IntoIterator<Item = String>) -> String {
    format!("[{}]", items.into_iter().collect::<Vec<_>>().join(", "))
}

fn nums(xs: &[f64]) -> String {
    list(xs.iter().map(|x| num(*x)))
}

fn text(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

fn beacon(b: &Beacon) -> String {
    format!(
        "[{}, {}, {}, {}]",
        b.step,
        b.vehicle,
        b.announce,
        nums(&[b.v, b.omega, b.e_x, b.e_y, b.e_theta])
    )
}

/// The inputs of follower `id` at step `k` of the synthetic drive: its sensor sample, the
/// predecessor's beacon (none at some steps, so the one in use is 2 old) and the rear one. The
/// predecessor slows below the low-speed threshold and speeds up again.
fn drive(id: u32, k: u64, dt: f64) -> (SensorSample, Option<Beacon>, Beacon) {
    let t = k as f64 * dt;
    let v_pred = if (200..400).contains(&k) {
        3.0 - 2.6 * (std::f64::consts::PI * (k - 200) as f64 / 200.0).sin()
    } else {
        3.0
    };
    let sent = |vehicle: u32, v: f64, omega: f64, e: [f64; 3]| Beacon {
        step: k.saturating_sub(1),
        vehicle,
        announce: u8::from(k == 0),
        v,
        omega,
        e_x: e[0],
        e_y: e[1],
        e_theta: e[2],
        ..Beacon::default()
    };
    let pred = (k % 37 != 5).then(|| sent(id - 1, v_pred, 0.4 * (2.0 * t).sin(), [0.01; 3]));
    let rear = sent(id + 1, 2.9, 0.1, [0.02 * (3.0 * t).cos(), -0.01, 0.003 * t]);
    let sensor = SensorSample {
        step: k,
        vehicle: id,
        has_predecessor: 1,
        predecessor: RelativePose {
            x: 0.55 + 0.05 * (1.3 * t).sin(),
            y: 0.02 * t.sin(),
            theta: 0.05 * (2.0 * t).sin(),
        },
        v: 3.0 - 0.1 * t,
        omega: 0.3 * t.sin(),
        ..SensorSample::default()
    };
    (sensor, pred, rear)
}

/// Steps of the synthetic drive.
const DRIVE_STEPS: u64 = 450;

/// The drive's inputs, one `[sensor, predecessor beacon or null, rear beacon]` per step.
fn drive_inputs(id: u32, dt: f64) -> String {
    let rows = (0..DRIVE_STEPS).map(|k| {
        let (sensor, pred, rear) = drive(id, k, dt);
        let p = sensor.predecessor;
        format!(
            "[{}, {}, {}]",
            list([
                sensor.step.to_string(),
                num(p.x),
                num(p.y),
                num(p.theta),
                num(sensor.v),
                num(sensor.omega)
            ]),
            pred.map_or("null".into(), |b| beacon(&b)),
            beacon(&rear),
        )
    });
    format!("[\n{}]", rows.collect::<Vec<_>>().join(",\n"))
}

/// Follower `id` of `kind` on the drive: its announcement, then per step its control
/// `[u, omega, omega_dot]` and beacon `[v, omega, e_x, e_y, e_theta]`.
fn follower(s: &Scenario, id: u32, kind: ControllerKind) -> String {
    let mut s = s.clone();
    s.vehicles = vec![VehicleSpec {
        id: id as usize,
        controller: Some(kind),
        look_ahead: None,
        vehicle_length: None,
        gains: None,
    }];
    let mut f = FollowerAgent::new(&s, id);
    let (first, _, _) = drive(id, 0, s.time.dt);
    let announce = f.announce(&first);
    let mut steps = Vec::new();
    let mut low_speed = 0;
    for k in 0..DRIVE_STEPS {
        let (sensor, pred, rear) = drive(id, k, s.time.dt);
        if let Some(b) = pred {
            f.receive(Side::Predecessor, &b);
            if k % 50 == 7 {
                f.receive(Side::Predecessor, &b); // a repeat is ignored
            }
        }
        f.receive(Side::Rear, &rear);
        let out = f.step(&sensor);
        let t = out.telemetry.expect("a follower's telemetry");
        low_speed += usize::from(t.modes & (1 << 8) != 0);
        let (c, b) = (out.control, out.beacon);
        steps.push(nums(&[
            c.u,
            c.omega,
            c.omega_dot,
            b.v,
            b.omega,
            b.e_x,
            b.e_y,
            b.e_theta,
        ]));
    }
    // the drive goes through the low-speed mode and out of it again
    assert!(
        (10..250).contains(&low_speed),
        "{low_speed} low-speed steps"
    );
    format!(
        "{{\"kind\": \"{kind}\", \"vehicles\": [[{id}, \"{kind}\"]], \"announce\": {}, \"steps\": [\n{}]}}",
        beacon(&announce),
        steps.join(",\n")
    )
}

fn links() -> String {
    let mut s = Scenario::paper_sim();
    s.seed = 5;
    s.time.duration = 100.0;
    s.faults = ["v2v:2@0.01+0.05,delay_steps=20", "v2v:2@0.07+0.02,loss=0.5"]
        .iter()
        .map(|f| FaultSpec::parse(f).unwrap())
        .collect();
    let faults = s.fault_schedule();
    let window = 30;
    let mut to_3 = BeaconLink::new(2, 3, window);
    let mut to_1 = BeaconLink::new(2, 1, window);
    let seen = |l: &BeaconLink, k: u64| {
        l.visible(k, &faults, window)
            .map_or("null".into(), |(b, a)| format!("[{}, {a}]", b.sent_after()))
    };
    let (mut ages_3, mut ages_1) = (Vec::new(), Vec::new());
    for k in 0..100u64 {
        ages_3.push(seen(&to_3, k));
        ages_1.push(seen(&to_1, k));
        let b = Beacon {
            step: k,
            vehicle: 2,
            v: k as f64,
            ..Beacon::default()
        };
        to_3.receive(&b);
        to_1.receive(&b);
    }
    let lost = (60..100i64).flat_map(|step| {
        [(2, 3), (2, 1), (1, 2)].map(|(from, to)| {
            format!(
                "[{from}, {to}, {step}, {}]",
                u8::from(faults.beacon_lost(from, to, step))
            )
        })
    });
    format!(
        "{{\"scenario\": {}, \"window\": {window}, \"link_window\": {}, \"stale\": {}, \"ages_3\": {}, \"ages_1\": {}, \"lost\": {}}}",
        text(&s.to_toml()),
        s.link_window_steps(),
        s.stale_after_steps(),
        list(ages_3),
        list(ages_1),
        list(lost)
    )
}

/// mix64, keyed_normal and the reported angular velocity.
fn keyed(g: &mut String) {
    let zs = [0u64, 1, 42, 0x0BE4_C0A7, u64::MAX, 1 << 63];
    let _ = writeln!(
        g,
        "\"mix64\": {},",
        list(zs.map(|z| format!("[{z}, {}]", mix64(z))))
    );
    let keys = [
        (1u64, 0x0BE4_C0A7u64, 3u64, 0u64),
        (1, 0x0BE4_C0A7, 3, 1),
        (1, 0x0BE4_C0A7, 3, 19_999),
        (0, 0, 0, 0),
        (u64::MAX, 7, 6, 123_456_789),
        (0xDEAD_BEEF, 0x1234, 1, u64::MAX),
    ];
    let _ = writeln!(
        g,
        "\"keyed_normal\": {},",
        list(keys.map(|(s, st, v, i)| format!(
            "[{s}, {st}, {v}, {i}, {}]",
            num(keyed_normal(s, st, v, i))
        )))
    );
    let mut s = Scenario::paper_sim();
    s.noise.omega_ratio = 0.02;
    let r = ReportedOmega::new(&s, 3);
    let cases = (0..40u64).map(|step| {
        let w = 0.5 - 0.03 * step as f64;
        format!("[{}, {step}, {}]", num(w), num(r.measure(w, step)))
    });
    let _ = writeln!(
        g,
        "\"reported_omega\": {{\"ratio\": 0.02, \"seed\": {}, \"vehicle\": 3, \"cases\": {}}},",
        s.seed,
        list(cases)
    );
}

/// (2), (3), (7), the curvature filter and stop-and-go.
fn geometry(g: &mut String) {
    let angles = [
        0.0,
        3.0,
        -3.2,
        7.0,
        -7.0,
        100.0,
        std::f64::consts::PI,
        -1e-3,
    ];
    let _ = writeln!(
        g,
        "\"wrap_angle\": {},",
        list(angles.map(|a| format!("[{}, {}]", num(a), num(wrap_angle(a)))))
    );
    let arcs = [
        (0.5, 0.0, 0.0),
        (0.5, 0.4, 1.3),
        (0.5, -1.1, -0.2),
        (0.5, 3.9, 0.5),
        (1.2, 0.7, 0.01),
    ];
    let _ = writeln!(
        g,
        "\"arc_angle\": {},",
        list(arcs.map(|(l, k, kd)| nums(&[l, k, kd, arc_angle(l, k), arc_angle_rate(l, k, kd)])))
    );
    let poses = [
        (0.6, 0.1, 0.02, 0.5, 0.0),
        (0.55, -0.03, -0.1, 0.5, 0.12),
        (1.9, 0.7, 3.1, 0.5, -0.3),
        (0.4, 0.0, -3.1, 0.8, 0.05),
    ];
    let _ = writeln!(
        g,
        "\"relative_errors\": {},",
        list(poses.map(|(x, y, th, l, a)| {
            let e = relative_errors_from_sensed(&RelativePose { x, y, theta: th }, l, a);
            nums(&[x, y, th, l, a, e.e_x, e.e_y, e.e_theta])
        }))
    );
    let phis = [
        (3.0, 0.2, 0.05, 0.01, 0.5, [0.01, -0.02, 0.003]),
        (2.5, -0.4, 0.0, 0.0, 0.5, [-0.1, 0.05, -0.2]),
    ];
    let _ = writeln!(
        g,
        "\"phi\": {},",
        list(phis.map(|(v, w, a, ad, l, e)| {
            let err = RelativeErrors {
                e_x: e[0],
                e_y: e[1],
                e_theta: e[2],
            };
            let p = crate::laws::phi(v, w, a, ad, l, &err);
            nums(&[v, w, a, ad, l, e[0], e[1], e[2], p.x, p.y, p.theta])
        }))
    );
    let mut f = CurvatureFilter::new(0.1, 0.001);
    let inputs: Vec<f64> = (0..30).map(|k| 0.1 * (k as f64 * 0.3).sin()).collect();
    let outputs = inputs.iter().map(|&x| {
        let (k, kd) = f.update(x);
        nums(&[k, kd])
    });
    let _ = writeln!(
        g,
        "\"curvature_filter\": {{\"tau\": 0.1, \"dt\": 0.001, \"inputs\": {}, \"outputs\": {}}},",
        nums(&inputs),
        list(outputs)
    );
    let sg = [
        (Some((0.7, 0.05, 0.1)), 0.5, 1.0, 0.5, 0.001, 6.0),
        (Some((0.3, -0.2, 0.0)), 0.5, 0.2, 0.0, 0.001, 6.0),
        (Some((0.9, 0.01, -0.05)), 0.5, 0.8, 0.9, 0.001, 6.0),
        (None, 0.5, 0.004, 0.0, 0.001, 6.0),
        (None, 0.5, 2.0, 0.0, 0.001, 6.0),
    ];
    let _ = writeln!(
        g,
        "\"stop_and_go\": {},",
        list(sg.map(|(p, l, v, vp, h, a)| {
            let pose = p.map(|(x, y, theta)| RelativePose { x, y, theta });
            let c = stop_and_go(pose.as_ref(), l, v, vp, h, a);
            let (x, y, th) = p.unwrap_or((0.0, 0.0, 0.0));
            format!(
                "[{}, {}]",
                u8::from(p.is_some()),
                nums(&[x, y, th, l, v, vp, h, a, c.u, c.omega])
            )
        }))
    );
}

fn golden() -> String {
    let mut g = String::from(
        "{\n\"$comment\": \"@generated by vehicle_agent::golden: do not edit; regenerate with PLATOON_REGENERATE=1 cargo test --release -p vehicle-agent golden\",\n",
    );
    keyed(&mut g);
    geometry(&mut g);
    let _ = writeln!(g, "\"links\": {},", links());
    let paper = Scenario::paper_sim();
    let _ = writeln!(g, "\"scenario\": {},", text(&paper.to_toml()));
    let _ = writeln!(g, "\"drive\": {},", drive_inputs(3, paper.time.dt));
    let _ = writeln!(
        g,
        "\"followers\": [\n{},\n{}]",
        follower(&paper, 3, ControllerKind::Follow),
        follower(&paper, 3, ControllerKind::C3)
    );
    g.push_str("}\n");
    g
}

#[test]
fn python_golden_values_are_up_to_date() {
    let fresh = golden();
    let rel = "python/tests/golden.json";
    let path = format!("{}/../{rel}", env!("CARGO_MANIFEST_DIR"));
    if std::env::var_os("PLATOON_REGENERATE").is_some() {
        std::fs::write(&path, &fresh).unwrap();
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        committed == fresh,
        "{rel} is stale: run `PLATOON_REGENERATE=1 cargo test --release -p vehicle-agent golden`"
    );
}
