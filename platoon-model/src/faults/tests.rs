//! Tests of the fault grammar, validation and the compiled schedule.

use super::*;
use crate::problem::KeyProblem;

fn parse(s: &str) -> FaultSpec {
    FaultSpec::parse(s).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn keyed_normal_numbers_are_standard_normal_and_a_function_of_their_key() {
    let k = 100_000u64;
    let xs: Vec<f64> = (0..k).map(|i| keyed_normal(7, 3, 2, i)).collect();
    let mean = xs.iter().sum::<f64>() / k as f64;
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / k as f64;
    assert!(
        mean.abs() < 0.01 && (var - 1.0).abs() < 0.02,
        "{mean} {var}"
    );
    assert_eq!(keyed_normal(7, 3, 2, 5), xs[5]);
    assert_ne!(keyed_normal(8, 3, 2, 5), xs[5]);
    assert_ne!(keyed_normal(7, 4, 2, 5), xs[5]);
    assert_ne!(keyed_normal(7, 3, 1, 5), xs[5]);
}

#[test]
fn the_grammar_of_every_kind_parses_to_the_toml_form() {
    assert_eq!(
        parse("kill:3@8"),
        FaultSpec::Kill {
            vehicle: 3,
            start: 8.0
        }
    );
    assert_eq!(
        parse("stall:2@9+0.5"),
        FaultSpec::Stall {
            vehicle: 2,
            start: 9.0,
            duration: 0.5
        }
    );
    assert_eq!(
        parse("delay:4@5+2,ms=20"),
        FaultSpec::Delay {
            vehicle: 4,
            start: 5.0,
            duration: Some(2.0),
            ms: 20.0
        }
    );
    assert_eq!(
        parse("v2v:3@5+2,loss=0.3,delay_steps=20"),
        FaultSpec::V2v {
            vehicle: 3,
            start: 5.0,
            duration: Some(2.0),
            loss: 0.3,
            delay_steps: 20
        }
    );
    assert_eq!(
        parse("sensor:4@5+1,dropout=true"),
        FaultSpec::Sensor {
            vehicle: 4,
            start: 5.0,
            duration: Some(1.0),
            dropout: true,
            position_sigma: 0.0,
            heading_sigma: 0.0,
            velocity_ratio: 0.0
        }
    );
    // the same in TOML, and back
    let toml_form: FaultSpec = toml::from_str(
        "kind = \"v2v\"\nvehicle = 3\nstart = 5.0\nduration = 2.0\nloss = 0.3\ndelay_steps = 20\n",
    )
    .unwrap();
    assert_eq!(toml_form, parse("v2v:3@5+2,loss=0.3,delay_steps=20"));
    let text = toml::to_string(&toml_form).unwrap();
    assert_eq!(toml::from_str::<FaultSpec>(&text).unwrap(), toml_form);
}

#[test]
fn bad_specs_name_the_spec_and_what_was_expected() {
    for (spec, needle) in [
        ("kill", "KIND:VEHICLE@START"),
        ("explode:3@8", "unknown fault kind `explode`"),
        ("kill:x@8", "vehicle id"),
        ("kill:3", "`@START` is missing"),
        ("kill:3@soon", "number of seconds"),
        ("kill:3@nan", "not a finite number"),
        ("kill:3@8+1", "instant"),
        ("stall:2@9", "lasts"),
        (
            "kill:3@8,ms=5",
            "unknown key `ms` for a kill fault: it takes no keys",
        ),
        ("v2v:3@5,speed=2", "expected one of loss, delay_steps"),
        ("v2v:3@5,delay_steps=2.5", "whole number"),
        ("sensor:3@5,dropout=maybe", "true or false"),
        ("delay:4@5+2", "needs `ms="),
        ("v2v:3@5,loss", "key=value"),
        ("v2v:3@5,loss=0.1,loss=0.2", "twice"),
    ] {
        let e = FaultSpec::parse(spec).unwrap_err().to_string();
        assert!(e.starts_with(&format!("--fault `{spec}`")), "{e}");
        assert!(e.contains(needle), "{spec}: `{needle}` not in `{e}`");
    }
}

#[test]
fn validation_checks_vehicles_times_durations_keys_and_lifecycles() {
    let ok = |specs: &[&str]| {
        let f: Vec<FaultSpec> = specs.iter().map(|s| parse(s)).collect();
        validate_faults(&f, 6, 0.001, 20.0)
    };
    assert!(ok(&[
        "kill:3@8",
        "restart:3@10",
        "stall:2@9+0.5",
        "v2v:2@5+5,delay_steps=20"
    ])
    .is_ok());
    for (specs, key, needle) in [
        (vec!["kill:7@8"], "faults[0].vehicle", "0..=6"),
        (vec!["kill:3@20"], "faults[0].start", "inside the run"),
        (vec!["kill:3@-1"], "faults[0].start", "inside the run"),
        (
            vec!["stall:3@19+2"],
            "faults[0].duration",
            "end inside the run",
        ),
        (vec!["stall:3@9+0"], "faults[0].duration", "> 0"),
        (
            vec!["delay:3@9+1,ms=0.2"],
            "faults[0].ms",
            "at least one control period",
        ),
        (vec!["v2v:3@9+1,loss=1.5"], "faults[0].loss", "[0, 1]"),
        (vec!["sensor:3@9+1"], "faults[0].dropout", "do nothing"),
        (vec!["restart:3@10"], "faults[0].start", "needs a kill"),
        (
            vec!["kill:3@8", "kill:3@9"],
            "faults[1].start",
            "already dead",
        ),
        (vec!["kill:3@8", "stall:3@9+1"], "faults[1].start", "dead"),
        (
            vec!["stall:3@8+2", "kill:3@9"],
            "faults[1].start",
            "overlaps",
        ),
    ] {
        let KeyProblem { key: k, message: m } = ok(&specs).unwrap_err();
        assert_eq!(k, key, "{specs:?}: {m}");
        assert!(m.contains(needle), "{specs:?}: `{needle}` not in `{m}`");
    }
}

#[test]
fn the_schedule_answers_presence_actions_and_windows_at_step_boundaries() {
    let faults: Vec<FaultSpec> = [
        "kill:4@8",
        "restart:4@10",
        "stall:2@9+0.5",
        "delay:1@5+2,ms=20",
        "v2v:3@5+1,delay_steps=7",
        "sensor:5@3+1,dropout=true",
    ]
    .iter()
    .map(|s| parse(s))
    .collect();
    let s = FaultSchedule::new(&faults, 7, 0.001, 20_000, 1);
    assert_eq!(s.presence(4, 7_999), Presence::Running);
    assert_eq!(s.presence(4, 8_000), Presence::Dead);
    assert_eq!(s.presence(4, 9_999), Presence::Dead);
    assert_eq!(s.presence(4, 10_000), Presence::Running);
    assert_eq!(s.presence(2, 8_999), Presence::Running);
    assert_eq!(s.presence(2, 9_000), Presence::Stalled);
    assert_eq!(s.presence(2, 9_499), Presence::Stalled);
    assert_eq!(s.presence(2, 9_500), Presence::Running);
    let at = |k| {
        s.actions_at(k)
            .iter()
            .map(|a| (a.vehicle, a.action))
            .collect::<Vec<_>>()
    };
    assert_eq!(at(8_000), [(4, ProcessAction::Kill)]);
    assert_eq!(at(9_000), [(2, ProcessAction::Stop)]);
    assert_eq!(at(9_500), [(2, ProcessAction::Continue)]);
    assert_eq!(at(10_000), [(4, ProcessAction::Restart)]);
    assert!(at(8_001).is_empty());
    assert_eq!(s.actuation_delay_steps(1, 4_999), 0);
    assert_eq!(s.actuation_delay_steps(1, 5_000), 20);
    assert_eq!(s.actuation_delay_steps(1, 6_999), 20);
    assert_eq!(s.actuation_delay_steps(1, 7_000), 0);
    assert_eq!(s.link(3, 5_000).delay_steps, 7);
    assert_eq!(s.link(3, 6_000).delay_steps, 0);
    assert_eq!(s.link(3, -1), LinkFault::default());
    assert_eq!(s.max_link_delay_steps(), 7);
    assert!(s.sensor(5, 3_500).dropout && s.sensor(5, 4_000).is_none());
    assert_eq!(s.restarts(4), 1);
    // transitions: starts and ends, ends of windows that end inside the run only
    let t: Vec<(usize, FaultKind, bool)> = s
        .transitions_at(9_500)
        .iter()
        .map(|t| (t.vehicle, t.kind, t.starts))
        .collect();
    assert_eq!(t, [(2, FaultKind::Stall, false)]);
    // a platoon-wide latency and loss ([v2v]) on every link; a fault acts on top of it
    let b = s.clone().with_base_link(LinkFault {
        delay_steps: 3,
        loss: 0.1,
    });
    assert_eq!(
        b.link(1, 0),
        LinkFault {
            delay_steps: 3,
            loss: 0.1
        }
    );
    assert_eq!(b.link(3, 5_000).delay_steps, 7);
    assert_eq!(b.link(3, 6_000).delay_steps, 3);
    assert_eq!(b.link(3, -1), LinkFault::default());
    assert_eq!(b.max_link_delay_steps(), 7);
    let far = s.with_base_link(LinkFault {
        delay_steps: 40,
        loss: 0.0,
    });
    assert_eq!(far.max_link_delay_steps(), 40);
    let lost = (0..10_000).filter(|&k| b.beacon_lost(1, 2, k)).count();
    assert!((800..1200).contains(&lost), "{lost} of 10000 lost at 10%");
}

#[test]
fn beacon_loss_is_seeded_independent_per_link_and_has_the_given_rate() {
    let f = vec![parse("v2v:3@0+10,loss=0.3")];
    let s = FaultSchedule::new(&f, 7, 0.001, 10_000, 42);
    let lost = |receiver: usize| {
        (0..10_000)
            .filter(|&k| s.beacon_lost(3, receiver, k))
            .count()
    };
    let (to_2, to_4) = (lost(2), lost(4));
    // binomial(10000, 0.3): sd 46
    assert!((to_2 as f64 - 3000.0).abs() < 200.0, "{to_2}");
    assert!((to_4 as f64 - 3000.0).abs() < 200.0, "{to_4}");
    let same = (0..10_000)
        .filter(|&k| s.beacon_lost(3, 2, k) == s.beacon_lost(3, 4, k))
        .count();
    // independent links agree on 0.3^2 + 0.7^2 = 58% of the beacons
    assert!((same as f64 - 5800.0).abs() < 250.0, "{same}");
    // another seed loses other beacons; the same seed the same ones
    let other = FaultSchedule::new(&f, 7, 0.001, 10_000, 43);
    assert!((0..10_000).any(|k| s.beacon_lost(3, 2, k) != other.beacon_lost(3, 2, k)));
    let again = FaultSchedule::new(&f, 7, 0.001, 10_000, 42);
    assert!((0..10_000).all(|k| s.beacon_lost(3, 2, k) == again.beacon_lost(3, 2, k)));
    // other senders and times outside the window lose nothing
    assert!((0..10_000).all(|k| !s.beacon_lost(2, 3, k)));
}
