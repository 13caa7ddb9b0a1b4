//! Tests of scenario resolution: the built-in and committed scenarios, merging and overrides,
//! and the errors (which key, blamed on which layer, with what message).

use super::*;
use std::io::Write;
use std::path::PathBuf;

fn file_with(text: &str) -> (tempdir::TempFile, PathBuf) {
    let f = tempdir::TempFile::new(text);
    let p = f.path.clone();
    (f, p)
}

/// A scenario file that removes itself.
mod tempdir {
    use super::*;
    pub struct TempFile {
        pub path: PathBuf,
    }
    impl TempFile {
        pub fn new(text: &str) -> Self {
            use std::sync::atomic::{AtomicU64, Ordering};
            static N: AtomicU64 = AtomicU64::new(0);
            let path = std::env::temp_dir().join(format!(
                "platoon-scenario-test-{}-{}.toml",
                std::process::id(),
                N.fetch_add(1, Ordering::Relaxed)
            ));
            let mut f = std::fs::File::create(&path).unwrap();
            f.write_all(text.as_bytes()).unwrap();
            TempFile { path }
        }
    }
    impl Drop for TempFile {
        fn drop(&mut self) {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

fn resolve_text(text: &str, overrides: &[&str]) -> Result<Scenario, ScenarioError> {
    let (_f, p) = file_with(text);
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    Scenario::resolve(ScenarioSource::File(p), &o)
}

#[test]
fn committed_json_schema_is_up_to_date() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenarios/scenario.schema.json"
    );
    let fresh = Scenario::json_schema();
    if std::env::var_os("PLATOON_REGENERATE").is_some() {
        std::fs::write(path, &fresh).unwrap();
    }
    let committed = std::fs::read_to_string(path).unwrap_or_default();
    assert!(
        committed == fresh,
        "scenarios/scenario.schema.json is stale: run `PLATOON_REGENERATE=1 cargo test -p platoon-model`"
    );
}

/// Every value of Section V-A and Table 1 that the built-in scenario takes from the paper (the
/// keys `scenarios/paper-sim.toml` does not mark [ours]).
#[test]
fn built_in_scenario_is_table_1() {
    use serde_json::json;
    let s = Scenario::paper_sim();
    let v = serde_json::to_value(&s).unwrap();
    assert_eq!(s.platoon.followers, 6);
    assert_eq!(s.platoon.look_ahead, 0.5);
    assert_eq!(s.time.duration, 20.0);
    assert_eq!(s.time.steps(), 20_000);
    assert_eq!(
        v["leader"],
        json!({
            "speed": 3.0,
            "yaw_acceleration": [
                { "start": 3.0, "end": 4.0, "deg_per_s2": 40.0 },
                { "start": 9.0, "end": 11.0, "deg_per_s2": -40.0 },
                { "start": 16.0, "end": 17.0, "deg_per_s2": 40.0 },
            ],
            "acceleration": [],
        })
    );
    assert_eq!(
        s.initial.postures,
        vec![
            [7.7, 4.0, 0.0],
            [6.6, 3.4, 0.0],
            [5.6, 2.9, 0.0],
            [4.7, 2.5, 0.0],
            [3.9, 2.2, 0.0],
            [3.2, 2.0, 0.0],
            [2.6, 1.9, 0.0],
        ]
    );
    assert_eq!(s.initial_postures()[6], [2.6, 1.9, 0.0]);
    assert_eq!((s.initial.speed, s.initial.omega_deg), (3.0, 0.0));
    // delta_v = delta_omega = delta_a + f = 0.5 sin(t) exp(-(t - 10 + 0.1 i)^2) on every follower
    let profile = json!({
        "kind": "windowed_sine", "amplitude": 0.5, "frequency": 1.0, "phase": 0.0,
        "center": 10.0, "center_shift_per_vehicle": -0.1, "width": 1.0,
    });
    let channels: Vec<_> = v["disturbances"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| {
            assert_eq!(d["profile"], profile, "{d}");
            assert_eq!(d["vehicles"], json!([]), "{d}");
            d["channel"].clone()
        })
        .collect();
    assert_eq!(
        channels,
        [json!("delta_v"), json!("delta_omega"), json!("delta_a")]
    );
    assert_eq!((s.noise.velocity_ratio, s.noise.omega_ratio), (0.02, 0.02));
    assert_eq!((s.controller.lambda, s.controller.q), (0.99, 1.0));
    assert_eq!(
        v["controller"]["observer"],
        json!({
            "a": 2.5, "b": 0.001, "gamma0": 0.01, "mu": 8.0, "eta": 10.0, "eta_bar": 10.0,
            "discretisation": v["controller"]["observer"]["discretisation"],
        })
    );
    let p = &s.controller.proposed;
    assert_eq!([p.k_x, p.k_y, p.k_theta, p.k_v], [1.5, 1.5, 5.0, 50.0]);
    assert_eq!(
        [p.kbar_x, p.kbar_y, p.kbar_theta, p.kbar_v],
        [0.5, 0.5, 0.5, 20.0]
    );
    assert_eq!(p.varsigma, 0.1);
    // [ours] reached at t = ln(10) / 0.1 = 23 s, after the paper's 20 s
    assert_eq!(p.decay_floor, 0.1);
}

#[test]
fn paper_experiment_file_resolves() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenarios/paper-experiment.toml"
    );
    let s = Scenario::resolve(ScenarioSource::File(path.into()), &[]).unwrap();
    assert_eq!(s.platoon.followers, 3);
    assert_eq!(s.platoon.look_ahead, 0.2);
    assert_eq!(s.controller.observer.eta, 3.0);
    assert_eq!(s.initial_postures().len(), 4);
}

#[test]
fn a_partial_file_inherits_the_rest_and_the_resolved_scenario_round_trips() {
    let s = resolve_text("[controller]\nkind = \"c2\"\n", &[]).unwrap();
    assert_eq!(s.controller.kind, ControllerKind::C2);
    assert_eq!(s.platoon.followers, 6);
    let again = resolve_text(&s.to_toml(), &[]).unwrap();
    assert_eq!(again, s);
}

#[test]
fn overrides_reach_any_key_including_array_entries() {
    let s = Scenario::resolve(
        ScenarioSource::BuiltIn,
        &[
            "controller.kind=c3".into(),
            "disturbances.1.profile.amplitude=0.2".into(),
            "time.dt=0.002".into(),
        ],
    )
    .unwrap();
    assert_eq!(s.controller.kind, ControllerKind::C3);
    assert_eq!(s.time.dt, 0.002);
    match &s.disturbances[1].profile {
        Profile::WindowedSine { amplitude, .. } => assert_eq!(*amplitude, 0.2),
        other => panic!("{other:?}"),
    }
}

#[test]
fn the_platoon_wide_v2v_latency_is_on_every_link_in_whole_control_periods() {
    let s = Scenario::resolve(
        ScenarioSource::BuiltIn,
        &["v2v.delay=0.0204".into(), "v2v.loss=0.25".into()],
    )
    .unwrap();
    let f = s.fault_schedule();
    for sender in 0..=6 {
        assert_eq!(f.link(sender, 0).delay_steps, 20);
        assert_eq!(f.link(sender, 19_999).loss, 0.25);
    }
    // beacons are looked at far enough back to see the delayed ones
    assert!(s.link_window_steps() > 21);
    assert_eq!(
        Scenario::paper_sim().fault_schedule().link(3, 10),
        Default::default()
    );
}

#[test]
fn more_followers_than_listed_are_placed_by_the_spacing_rule() {
    let s = Scenario::resolve(ScenarioSource::BuiltIn, &["platoon.followers=64".into()]).unwrap();
    let p = s.initial_postures();
    assert_eq!(p.len(), 65);
    assert!((p[7][0] - (2.6 - 0.6)).abs() < 1e-12 && (p[7][1] - 1.9).abs() < 1e-12);
}

#[test]
fn unknown_key_names_the_file_and_the_key() {
    let (_f, p) = file_with("[controller]\nkindd = \"c2\"\n");
    let e = Scenario::resolve(ScenarioSource::File(p.clone()), &[]).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains(&p.display().to_string()), "{msg}");
    assert!(msg.contains("kindd"), "{msg}");
    assert!(msg.contains("controller"), "{msg}");
}

#[test]
fn syntax_error_names_the_line() {
    let e = resolve_text("[time]\ndt = = 0.1\n", &[]).unwrap_err();
    assert!(matches!(e, ScenarioError::Syntax { .. }));
    assert!(e.to_string().contains("line 2"), "{e}");
}

#[test]
fn invalid_values_name_the_key_and_what_was_expected() {
    for (text, key) in [
        ("[time]\ndt = -0.001\n", "time.dt"),
        ("[time]\ndt = 0\n", "time.dt"),
        ("[platoon]\nfollowers = 0\n", "platoon.followers"),
        ("[controller]\nkind = \"c9\"\n", "controller.kind"),
        ("[time]\ndt = \"fast\"\n", "time.dt"),
        (
            "[controller.proposed]\ndecay_floor = 1.5\n",
            "controller.proposed.decay_floor",
        ),
        (
            "[controller.proposed]\ndecay_floor = -0.1\n",
            "controller.proposed.decay_floor",
        ),
        ("[v2v]\ndelay = -0.001\n", "v2v.delay"),
        ("[v2v]\ndelay = 100.0\n", "v2v.delay"),
        ("[v2v]\nloss = 1.5\n", "v2v.loss"),
        ("[noise]\nomega_ratio = 1.0\n", "noise.omega_ratio"),
        ("[plant]\ntruth_alpha = \"heading\"\n", "plant.truth_alpha"),
    ] {
        let e = resolve_text(text, &[]).unwrap_err();
        let msg = e.to_string();
        assert!(matches!(e, ScenarioError::Invalid { .. }), "{msg}");
        assert!(msg.contains(key), "{text}: {msg}");
        assert!(msg.contains("expected"), "{text}: {msg}");
    }
}

#[test]
fn bad_overrides_are_attributed_to_the_override() {
    for (spec, needle) in [
        ("time.dt", "key.path=value"),
        ("time.dtt=1", "unknown key"),
        ("=1", "dotted key"),
        ("disturbances.9.channel=f", "entries"),
    ] {
        let e = Scenario::resolve(ScenarioSource::BuiltIn, &[spec.into()]).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains(spec), "{msg}");
        assert!(msg.contains(needle), "{spec}: {msg}");
    }
    let e = Scenario::resolve(ScenarioSource::BuiltIn, &["time.dt=-1".into()]).unwrap_err();
    assert!(e.to_string().starts_with("--set `time.dt=-1`"), "{e}");
}

#[test]
fn missing_file_is_a_read_error_naming_it() {
    let e = Scenario::resolve(ScenarioSource::File("/nonexistent/x.toml".into()), &[]).unwrap_err();
    assert!(matches!(e, ScenarioError::Read { .. }));
    assert!(e.to_string().contains("/nonexistent/x.toml"));
}

fn option(name: &str, value: &str, spec: &str) -> Override {
    Override::option(name, value, spec.to_string())
}

#[test]
fn regression_a_type_error_in_the_file_is_reported_even_when_an_option_replaces_the_key() {
    let (_f, p) = file_with("[time]\nduration = \"one\"\n");
    let e = Scenario::resolve_with(
        ScenarioSource::File(p.clone()),
        &[option("--duration", "1", "time.duration=1.0")],
    )
    .unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.starts_with(&format!("{}:2: key `time.duration`", p.display())),
        "{msg}"
    );
    assert!(msg.contains("invalid type: string \"one\""), "{msg}");
}

#[test]
fn regression_seeds_take_the_full_u64_range() {
    for (spec, seed) in [
        ("seed=\"18446744073709551615\"", u64::MAX),
        ("seed=\"0xffffffffffffffff\"", u64::MAX),
        ("seed=9223372036854775807", i64::MAX as u64),
        ("seed=9223372036854775808", 1 << 63),
    ] {
        let s = Scenario::resolve(ScenarioSource::BuiltIn, &[spec.into()]).unwrap();
        assert_eq!(s.seed, seed, "{spec}");
        // the resolved TOML reads back to the same seed
        assert_eq!(resolve_text(&s.to_toml(), &[]).unwrap().seed, seed);
    }
    let e = Scenario::resolve(ScenarioSource::BuiltIn, &["seed=-1".into()]).unwrap_err();
    assert!(e.to_string().contains("0..=18446744073709551615"), "{e}");
    assert_eq!(parse_seed("0x10"), Some(16));
    assert_eq!(parse_seed("18446744073709551616"), None);
    assert_eq!(parse_seed("-1"), None);
}

#[test]
fn regression_non_finite_numbers_say_not_a_finite_number() {
    for spec in [
        "time.dt=NaN",
        "time.dt=nan",
        "time.duration=inf",
        "leader.speed=-Infinity",
    ] {
        let e = Scenario::resolve(ScenarioSource::BuiltIn, &[spec.into()]).unwrap_err();
        let msg = e.to_string();
        assert!(msg.starts_with(&format!("--set `{spec}`")), "{msg}");
        assert!(msg.contains("not a finite number"), "{spec}: {msg}");
    }
    let e = resolve_text("[controller]\nlambda = nan\n", &[]).unwrap_err();
    assert!(e.to_string().contains("not a finite number"), "{e}");
}

#[test]
fn regression_a_problem_between_dt_and_duration_is_blamed_on_the_key_set_last() {
    let run = |file: Option<&str>, opts: &[Override]| {
        let file = file.map(file_with);
        let source = match &file {
            Some((_, p)) => ScenarioSource::File(p.clone()),
            None => ScenarioSource::BuiltIn,
        };
        Scenario::resolve_with(source, opts)
            .unwrap_err()
            .to_string()
    };
    let msg = run(
        None,
        &[option("--duration", "0.0004", "time.duration=0.0004")],
    );
    assert!(
        msg.starts_with("--duration 0.0004: key `time.duration`"),
        "{msg}"
    );
    let msg = run(None, &[option("--dt", "1e-12", "time.dt=1e-12")]);
    assert!(msg.starts_with("--dt 1e-12: key `time.dt`"), "{msg}");
    assert!(msg.contains("at most 100000000 steps"), "{msg}");
    let msg = run(Some("name = \"x\"\n\n[time]\nduration = 0.0004\n"), &[]);
    assert!(msg.contains(":4: key `time.duration`"), "{msg}");
    let msg = run(
        None,
        &[
            option("--dt", "0.7", "time.dt=0.7"),
            option("--duration", "1", "time.duration=1.0"),
        ],
    );
    assert!(
        msg.starts_with("--duration 1: key `time.duration`"),
        "{msg}"
    );
    assert!(msg.contains("whole number of control periods"), "{msg}");
}

#[test]
fn regression_every_count_is_bounded_and_the_bound_is_in_the_message() {
    for (spec, key, bound) in [
        ("plant.substeps=4000000000", "plant.substeps", "1000"),
        ("plant.substeps=0", "plant.substeps", "1000"),
        ("platoon.followers=513", "platoon.followers", "512"),
        ("time.duration=1e6", "time.duration", "100000000"),
    ] {
        let e = Scenario::resolve(ScenarioSource::BuiltIn, &[spec.into()]).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains(key) && msg.contains(bound), "{spec}: {msg}");
    }
}

#[test]
fn regression_an_option_fills_a_key_that_an_earlier_set_left_out_of_its_table() {
    let s = Scenario::resolve_with(
        ScenarioSource::BuiltIn,
        &[
            Override::set("time={dt=0.001}"),
            option("--duration", "0.2", "time.duration=0.2"),
        ],
    )
    .unwrap();
    assert_eq!((s.time.dt, s.time.duration), (0.001, 0.2));
    // a table replaced by a value: the override that did it is blamed
    let e = Scenario::resolve_with(
        ScenarioSource::BuiltIn,
        &[
            Override::set("time=3"),
            option("--duration", "1", "time.duration=1.0"),
        ],
    )
    .unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.starts_with("--set `time=3`: key `time`: expected a table"),
        "{msg}"
    );
}

#[test]
fn regression_a_scenario_file_must_be_a_regular_file_under_the_size_limit() {
    let e = Scenario::resolve(ScenarioSource::File("/dev/urandom".into()), &[]).unwrap_err();
    assert!(matches!(e, ScenarioError::NotAFile { .. }), "{e}");
    assert!(e.to_string().contains("a character device"), "{e}");
    let e = Scenario::resolve(ScenarioSource::File(std::env::temp_dir()), &[]).unwrap_err();
    assert!(e.to_string().contains("a directory"), "{e}");
    let big = "# padding\n".repeat(MAX_SCENARIO_FILE_BYTES as usize / 10 + 1);
    let e = resolve_text(&big, &[]).unwrap_err();
    assert!(matches!(e, ScenarioError::TooLarge { .. }), "{e}");
    assert!(
        e.to_string().contains(&MAX_SCENARIO_FILE_BYTES.to_string()),
        "{e}"
    );
}

#[test]
fn regression_the_scenario_name_is_a_plain_file_name() {
    for name in ["../../evil", "/etc/x", "", ".hidden", "a/b"] {
        let spec = format!("name={name:?}");
        let e =
            Scenario::resolve(ScenarioSource::BuiltIn, std::slice::from_ref(&spec)).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.starts_with(&format!("--set `{spec}`: key `name`")),
            "{msg}"
        );
        assert!(msg.contains("plain file name"), "{msg}");
    }
    Scenario::resolve(ScenarioSource::BuiltIn, &["name=\"my run (v2)\"".into()]).unwrap();
}

#[test]
fn regression_a_bad_degraded_value_or_vehicle_length_is_refused_when_resolving_not_in_the_children()
{
    // Resolving checked every part but the degraded modes and the vehicle length, which only
    // the plant and agent processes checked: `platoon run --set degraded.step_timeout=-1`
    // started the run and failed with exit 1 instead of refusing the input with exit 2.
    let o = vec!["degraded.step_timeout=-1".to_string()];
    let e = Scenario::resolve(ScenarioSource::BuiltIn, &o).unwrap_err();
    assert_eq!(
        e.to_string(),
        "--set `degraded.step_timeout=-1`: key `degraded.step_timeout`: expected a number > 0, got -1"
    );
    let e = resolve_text("[platoon]\nvehicle_length = -1\n", &[]).unwrap_err();
    let text = e.to_string();
    assert!(
        text.contains("key `platoon.vehicle_length`: expected a length >= 0 m, got -1"),
        "{text}"
    );
}

#[test]
fn a_vehicles_entry_must_name_a_follower_once() {
    let ok = resolve_text("[[vehicles]]\nid = 6\ncontroller = \"follow\"\n", &[]).unwrap();
    assert_eq!(ok.controller_of(6), ControllerKind::Follow);
    assert_eq!(ok.controller_of(5), ControllerKind::Proposed);
    for (text, expected) in [
        (
            "[[vehicles]]\nid = 0\n",
            "key `vehicles[0].id`: expected a follower, 1 to 6 (`platoon.followers`), got 0",
        ),
        (
            "[[vehicles]]\nid = 7\n",
            "key `vehicles[0].id`: expected a follower, 1 to 6 (`platoon.followers`), got 7",
        ),
        (
            "[[vehicles]]\nid = 2\n[[vehicles]]\nid = 2\n",
            "key `vehicles[1].id`: expected each follower once, got 2 again",
        ),
    ] {
        let e = resolve_text(text, &[]).unwrap_err().to_string();
        assert!(e.contains(expected), "{text:?}: {e}");
    }
    let e = resolve_text("[[vehicles]]\nid = 2\ncontroller = \"c9\"\n", &[])
        .unwrap_err()
        .to_string();
    assert!(e.contains("vehicles[0].controller"), "{e}");
}

#[test]
fn a_vehicles_gains_are_the_platoons_controller_with_the_keys_it_changes() {
    let s = resolve_text(
        "[[vehicles]]\nid = 3\ncontroller = \"c3\"\nlook_ahead = 0.4\nvehicle_length = 0.35\n\
         [vehicles.gains]\nlambda = 0.9\n[vehicles.gains.c3]\nk_x = 2.0\n",
        &[],
    )
    .unwrap();
    let platoon = &s.controller;
    let own = s.gains_of(3);
    assert_eq!(own.kind, ControllerKind::C3);
    assert_eq!((own.lambda, own.c3.k_x), (0.9, 2.0));
    // every key it leaves out is the platoon's
    let mut expected = platoon.clone();
    expected.kind = ControllerKind::C3;
    expected.lambda = 0.9;
    expected.c3.k_x = 2.0;
    assert_eq!(own, &expected);
    assert_eq!(s.gains_of(2), platoon);
    assert_eq!((s.look_ahead_of(3), s.look_ahead_of(2)), (0.4, 0.5));
    assert_eq!(s.vehicle_lengths(), [0.3, 0.3, 0.3, 0.35, 0.3, 0.3, 0.3]);
    assert!(s.is_heterogeneous());
    // the resolved scenario holds the whole table and resolves to itself
    let again = Scenario::resolve_text("resolved", &s.to_toml()).unwrap();
    assert_eq!(again, s);
}

#[test]
fn a_vehicle_with_gains_and_no_method_of_its_own_pins_the_platoons() {
    let s = resolve_text(
        "[[vehicles]]\nid = 2\n[vehicles.gains.proposed]\nk_x = 3.0\n",
        &[],
    )
    .unwrap();
    assert_eq!(s.vehicles[0].controller, Some(ControllerKind::Proposed));
    assert_eq!(s.gains_of(2).proposed.k_x, 3.0);
    assert_eq!(s.gains_of(1).proposed.k_x, 1.5);
    // only a look-ahead of its own: the method and gains stay the platoon's
    let s = resolve_text("[[vehicles]]\nid = 2\nlook_ahead = 0.5\n", &[]).unwrap();
    assert_eq!(s.gains_of(2), &s.controller);
    assert!(
        !s.is_heterogeneous(),
        "the same look-ahead as the platoon's"
    );
}

#[test]
fn a_vehicles_bad_gains_look_ahead_or_length_is_refused_naming_its_key() {
    for (text, expected) in [
        (
            "[[vehicles]]\nid = 3\n[vehicles.gains]\nlambda = -1\n",
            "key `vehicles[0].gains.lambda`: expected a positive number, got -1",
        ),
        (
            "[[vehicles]]\nid = 3\n[vehicles.gains.observer]\na = 0\n",
            "key `vehicles[0].gains.observer.a`: expected a positive number, got 0",
        ),
        (
            "[[vehicles]]\nid = 3\n[vehicles.gains.c3]\nk_q = 1\n",
            "unknown field `k_q`",
        ),
        (
            "[[vehicles]]\nid = 3\ncontroller = \"c3\"\n[vehicles.gains]\nkind = \"c2\"\n",
            "key `vehicles[0].gains.kind`: expected the vehicle's method, `vehicles[0].controller` = \"c3\"",
        ),
        (
            "[[vehicles]]\nid = 3\nlook_ahead = 0\n",
            "key `vehicles[0].look_ahead`: expected a positive number, got 0",
        ),
        (
            "[[vehicles]]\nid = 3\nvehicle_length = -0.1\n",
            "key `vehicles[0].vehicle_length`: expected a length >= 0 m, got -0.1",
        ),
        (
            "[[vehicles]]\nid = 3\ngains = 1\n",
            "vehicles[0].gains",
        ),
    ] {
        let e = resolve_text(text, &[]).unwrap_err().to_string();
        assert!(e.contains(expected), "{text:?}: {e}");
    }
}

#[test]
fn the_controller_variant_is_the_papers_by_default_and_a_bad_one_is_refused_naming_its_key() {
    assert_eq!(
        Scenario::paper_sim().controller.variant,
        ControllerVariant::Paper
    );
    let s = Scenario::resolve(
        ScenarioSource::BuiltIn,
        &["controller.variant=leader_speed".into()],
    )
    .unwrap();
    assert_eq!(s.controller.variant, ControllerVariant::LeaderSpeed);
    let e = Scenario::resolve(ScenarioSource::BuiltIn, &["controller.variant=cth".into()])
        .unwrap_err()
        .to_string();
    assert!(e.contains("key `controller.variant`"), "{e}");
    assert!(e.contains("`paper` or `leader_speed`"), "{e}");
}
