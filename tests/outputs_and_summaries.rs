//! What a run leaves and says, as a user trusts it: a default output name never replaces an
//! earlier file, an explicit one says when it did, and a summary never shows a number it could
//! not compute, nor the paper's numbers as if they were for a run the paper did not make.

mod common;

use common::*;
use std::path::Path;
use std::process::Output;

fn platoon_in(dir: &Path, args: &[&str]) -> Output {
    platoon()
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run platoon")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn two_runs_with_the_default_name_keep_both_recordings_and_an_explicit_out_says_what_it_replaced() {
    let dir = TempDir::new("default-names");
    let short = [
        "run",
        "--mode",
        "fused",
        "--duration",
        "0.2",
        "--followers",
        "2",
    ];
    let first = platoon_in(&dir.0, &short);
    assert_eq!(first.status.code(), Some(0), "{}", stderr(&first));
    let earlier = std::fs::read(dir.path("paper-sim.mcap")).unwrap();
    let second = platoon_in(&dir.0, &[&short[..], &["--seed", "2"]].concat());
    assert_eq!(second.status.code(), Some(0), "{}", stderr(&second));
    assert!(
        stderr(&second).contains("recording to paper-sim-1.mcap"),
        "the second run names its file: {}",
        stderr(&second)
    );
    assert_eq!(
        std::fs::read(dir.path("paper-sim.mcap")).unwrap(),
        earlier,
        "the first recording is untouched"
    );
    assert_valid_recording(&dir.path("paper-sim-1.mcap"));
    assert_ne!(
        std::fs::read(dir.path("paper-sim-1.mcap")).unwrap(),
        earlier
    );
    // an explicit --out replaces a recording platoon wrote, and says so
    let again = platoon_in(&dir.0, &[&short[..], &["--out", "paper-sim.mcap"]].concat());
    assert_eq!(again.status.code(), Some(0), "{}", stderr(&again));
    assert!(
        stderr(&again).contains("replaced paper-sim.mcap (an earlier MCAP recording)"),
        "{}",
        stderr(&again)
    );
    // --quiet is quiet about it
    let quiet = platoon_in(
        &dir.0,
        &[&short[..], &["--out", "paper-sim.mcap", "--quiet"]].concat(),
    );
    assert_eq!(quiet.status.code(), Some(0), "{}", stderr(&quiet));
    assert!(stderr(&quiet).is_empty(), "{}", stderr(&quiet));
}

/// The tokens of a summary that are a zero written with decimals (`0.000`, `-0.00`): what a
/// metric that was not computed used to print.
fn decimal_zeros(text: &str) -> Vec<String> {
    text.split(|c: char| c.is_whitespace() || c == ',' || c == '/' || c == '(' || c == ')')
        .filter(|t| {
            let t = t.trim_start_matches('-');
            t.starts_with("0.") && t.len() > 2 && t[2..].chars().all(|c| c == '0')
        })
        .map(str::to_string)
        .collect()
}

#[test]
fn a_diverged_runs_summary_says_it_ended_early_and_shows_no_zero_for_what_it_could_not_compute() {
    // A huge observer gain makes a 2-follower platoon diverge at step 504 of 1000 (pinned in
    // tests/cli.rs, regression_bench_says_when_the_platoon_diverged...): before the settled
    // window (5 s), the path-departure window (3-7 s) and the disturbance window (8-12.5 s).
    let o = platoon()
        .args([
            "run",
            "--mode",
            "fused",
            "--followers",
            "2",
            "--duration",
            "1",
            "--no-record",
            "--set",
            "controller.observer.mu=1000000",
            "--set",
            "plant.max_omega=1e12",
            "--set",
            "plant.max_u=1e12",
        ])
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(1),
        "a diverged run fails: {}",
        stderr(&o)
    );
    let text = stdout(&o);
    assert!(
        text.contains("ENDED EARLY: the platoon diverged after 504 of 1000 steps"),
        "{text}"
    );
    assert!(
        text.contains("from 5 s:   - (not computed: the run ended at 0.504 s, before 5 s)"),
        "{text}"
    );
    assert!(
        text.contains("peaks and mesh ratios not computed: the run ended at 0.504 s"),
        "{text}"
    );
    assert!(text.contains("path departure not computed"), "{text}");
    assert_eq!(decimal_zeros(&text), Vec::<String>::new(), "{text}");
    // the paper's numbers are not this run's set-up (2 followers, 1 s, other gains)
    assert!(!text.contains("  paper:"), "{text}");
    assert!(
        text.contains("paper, for its own set-up (this run has"),
        "{text}"
    );
}

#[test]
fn the_decimal_zero_finder_finds_zeros_and_nothing_else() {
    assert_eq!(
        decimal_zeros("e_xy 0.0000 / -0.00 cm, 0 collisions, 0.5, 10.000, (0.000)"),
        ["0.0000", "-0.00", "0.000"]
    );
}

#[test]
fn a_process_run_without_a_recording_says_nothing_of_what_was_recorded_and_a_faulted_one_labels_the_papers_numbers(
) {
    let o = platoon()
        .args([
            "run",
            "--duration",
            "0.3",
            "--followers",
            "2",
            "--no-record",
            "--fault",
            "kill:2@0.1",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(
        !text.contains("recorded"),
        "--no-record records nothing: {text}"
    );
    assert!(text.contains("1 fault"), "{text}");
    assert!(!text.contains("  paper:"), "{text}");
}

#[test]
fn the_help_of_run_lists_the_methods() {
    let o = platoon().args(["run", "--help"]).output().unwrap();
    let help = stdout(&o);
    assert!(
        help.contains("--controller <proposed|c1|c2|c3|follow>"),
        "{help}"
    );
    assert!(
        help.contains("- lockstep:") && help.contains("- realtime:") && help.contains("- fused:"),
        "{help}"
    );
}
