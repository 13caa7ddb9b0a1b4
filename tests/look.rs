//! Looking at a run: `info`, `inspect`, `recover`, `plot`, `compare`'s overlays and the
//! Foxglove layout, on real recordings and on truncated ones.

mod common;

use common::{python_with_reader, run, stderr, TempDir};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

fn path(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn json(o: &Output) -> Value {
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| {
        panic!(
            "stdout is not JSON ({e}):\n{}\n{}",
            String::from_utf8_lossy(&o.stdout),
            stderr(o)
        )
    })
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// A recording and the run's metrics JSON, made once per test process.
struct Recorded {
    mcap: PathBuf,
    metrics: PathBuf,
}

/// The paper scenario, recorded in lockstep (20 s, 6 followers).
fn paper() -> &'static Recorded {
    static R: OnceLock<(TempDir, Recorded)> = OnceLock::new();
    &R.get_or_init(|| {
        let dir = TempDir::new("look-paper");
        let r = Recorded {
            mcap: dir.path("paper.mcap"),
            metrics: dir.path("paper.json"),
        };
        let o = run(&[
            "run",
            "--out",
            path(&r.mcap),
            "--metrics-json",
            path(&r.metrics),
            "--quiet",
        ]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        (dir, r)
    })
    .1
}

/// A short lockstep run with a kill and a restart, so it has faults, mode changes and
/// process exits.
fn faulted() -> &'static Recorded {
    static R: OnceLock<(TempDir, Recorded)> = OnceLock::new();
    &R.get_or_init(|| {
        let dir = TempDir::new("look-faulted");
        let r = Recorded {
            mcap: dir.path("faulted.mcap"),
            metrics: dir.path("faulted.json"),
        };
        let o = run(&[
            "run",
            "--duration",
            "3",
            "--followers",
            "3",
            "--fault",
            "kill:2@1",
            "--fault",
            "restart:2@2",
            "--out",
            path(&r.mcap),
            "--metrics-json",
            path(&r.metrics),
            "--quiet",
        ]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        (dir, r)
    })
    .1
}

fn read_json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// The first `len` bytes of `src`, as `dst`.
fn cut(src: &Path, dst: &Path, len: usize) {
    let bytes = std::fs::read(src).unwrap();
    std::fs::write(dst, &bytes[..len]).unwrap();
}

/// The middle of the first chunk record that ends after byte `pos` (walking the records from
/// the start: opcode, then a u64 length).
fn inside_a_chunk_after(bytes: &[u8], pos: usize) -> usize {
    let mut at = 8;
    while at + 9 <= bytes.len() {
        let mut len = [0u8; 8];
        len.copy_from_slice(&bytes[at + 1..at + 9]);
        let end = at + 9 + u64::from_le_bytes(len) as usize;
        if bytes[at] == 0x06 && end > pos {
            return at + (end - at) / 2;
        }
        at = end;
    }
    panic!("no chunk after byte {pos}");
}

/// Where the summary section of a finished MCAP starts (from its footer).
fn summary_start(bytes: &[u8]) -> usize {
    // footer: opcode, length (u64), summary_start (u64), summary_offset_start (u64), crc (u32);
    // then the 8 bytes of magic
    let footer = bytes.len() - 8 - (1 + 8 + 8 + 8 + 4);
    assert_eq!(bytes[footer], 0x02, "a footer record");
    let mut v = [0u8; 8];
    v.copy_from_slice(&bytes[footer + 9..footer + 17]);
    u64::from_le_bytes(v) as usize
}

#[test]
fn on_the_paper_scenario_inspect_json_metrics_equal_the_runs_metrics_json_exactly() {
    let r = paper();
    let o = run(&["inspect", "--json", path(&r.mcap)]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let inspected = json(&o);
    let ran = read_json(&r.metrics);
    assert_eq!(inspected["details"], ran["details"]);
    for k in [
        "e_xy_mae_cm",
        "e_theta_mae_deg",
        "e_xy_rmse_cm",
        "e_theta_rmse_deg",
        "steps",
        "controller",
        "seed",
        "followers",
        "mode",
        "deadline_misses",
        "collisions",
    ] {
        assert_eq!(inspected[k], ran[k], "{k}");
    }
    assert_eq!(inspected["steps"], 20000);
    assert_eq!(inspected["truncated"], false);
    // the metrics the issue names are there and not trivial
    let v = &inspected["details"]["vehicles"][2];
    assert!(v["mesh_ratio_y"].as_f64().unwrap() > 0.0);
    assert!(v["path_departure_cm"].as_f64().unwrap() > 0.0);
    assert!(
        inspected["details"]["observer"]["x"]["mae"]
            .as_f64()
            .unwrap()
            > 0.0
    );
    // and the text form tells the same run
    let o = run(&["inspect", path(&r.mcap)]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.contains("controller:   proposed"), "{text}");
    let mae = format!("{:>9.4}", ran["e_xy_mae_cm"].as_f64().unwrap());
    assert!(text.contains(&mae), "{text}");
}

#[test]
fn inspect_tells_the_faults_mode_changes_and_exits_in_step_order_and_equals_the_faulted_run() {
    let r = faulted();
    let o = run(&["inspect", "--json", path(&r.mcap)]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let inspected = json(&o);
    let ran = read_json(&r.metrics);
    assert_eq!(inspected["details"], ran["details"]);
    let events = inspected["events"].as_array().unwrap();
    let steps: Vec<u64> = events.iter().map(|e| e["step"].as_u64().unwrap()).collect();
    assert!(steps.windows(2).all(|w| w[0] <= w[1]), "{steps:?}");
    let kinds: Vec<&str> = events.iter().map(|e| e["kind"].as_str().unwrap()).collect();
    for k in ["fault_applied", "mode_entered", "mode_left", "process_exit"] {
        assert!(kinds.contains(&k), "{k} in {kinds:?}");
    }
    let kill = events
        .iter()
        .find(|e| e["kind"] == "fault_applied" && e["detail"]["fault"] == "kill")
        .unwrap();
    assert_eq!(
        (kill["step"].as_u64(), kill["vehicle"].as_i64()),
        (Some(1000), Some(2))
    );
    // the run's own notable lines are inspect's
    assert_eq!(inspected["event_lines"], ran["events"]);
    // the identity names the faults
    let faults = inspected["identity"]["faults"].as_array().unwrap();
    assert_eq!(faults.len(), 2, "{faults:?}");
    let text = stdout(&run(&["inspect", path(&r.mcap)]));
    assert!(text.contains("fault kill applied"), "{text}");
}

#[test]
fn info_sums_up_a_recording_like_mcap_info() {
    let r = paper();
    let o = run(&["info", path(&r.mcap)]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = stdout(&o);
    for want in [
        "finished and indexed",
        "steps:        20000",
        "/plant/truth",
        "platoon.TruthSample",
        "1000.0 Hz",
        "zstd",
        "scenario.toml",
        "controller:   proposed",
        "mode:         lockstep",
        "faults:       none",
    ] {
        assert!(text.contains(want), "{want} in\n{text}");
    }
    let o = run(&["info", "--json", path(&r.mcap)]);
    let info = json(&o);
    let truth = info["channels"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["topic"] == "/plant/truth")
        .unwrap();
    assert_eq!(truth["messages"], 20000);
    let total: u64 = info["channels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["messages"].as_u64().unwrap())
        .sum();
    assert_eq!(info["messages"].as_u64(), Some(total));
    assert_eq!(info["identity"]["followers"], 6);
    // steps 0 to 19 999 of 1 ms: log times are whole nanoseconds, so 19.999 s to the
    // rounding of ns to s (1e-15); 1e-9 is one nanosecond
    assert!((info["duration_s"].as_f64().unwrap() - 19.999).abs() < 1e-9);
}

#[test]
fn regression_a_truncated_file_is_read_up_to_the_last_complete_chunk() {
    // The first 60 % of a paper-run recording: readers that need the summary fail on it.
    let r = paper();
    let dir = TempDir::new("look-cut60");
    let full = std::fs::read(&r.mcap).unwrap();
    let cut60 = dir.path("cut60.mcap");
    cut(&r.mcap, &cut60, full.len() * 60 / 100);

    let o = run(&["info", path(&cut60)]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let (out, err) = (stdout(&o), stderr(&o));
    assert!(out.contains("TRUNCATED"), "{out}");
    assert!(
        err.contains("truncated") && err.contains("platoon recover"),
        "{err}"
    );

    let o = run(&["inspect", "--json", path(&cut60)]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let inspected = json(&o);
    assert_eq!(inspected["truncated"], true);
    let steps = inspected["steps"].as_u64().unwrap();
    // every complete step: each truth in the intact part but a last one the break cut
    let truths = json(&run(&["info", "--json", path(&cut60)]))["steps"]
        .as_u64()
        .unwrap();
    let cut_step = u64::from(!inspected["dropped_step"].is_null());
    assert_eq!(steps, truths - cut_step, "{inspected:?}");
    assert!(steps >= 11_800, "{steps} steps read from 60 % of 20000");
    assert!(stderr(&o).contains("platoon recover"));

    let fixed = dir.path("fixed.mcap");
    let o = run(&["recover", path(&cut60), "--out", path(&fixed)]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let said = stdout(&o);
    assert!(said.contains(&format!("kept {steps} steps")), "{said}");
    assert!(said.contains("breaks at byte"), "{said}");

    // Python's seeking reader opens it, and it holds every complete step
    let script = r#"
import sys
from mcap.reader import make_reader
with open(sys.argv[1], "rb") as f:
    r = make_reader(f)
    s = r.get_summary()
    truth = sum(1 for _ in r.iter_messages(topics=["/plant/truth"]))
    print(s.statistics.message_count, truth)
"#;
    let py = Command::new(python_with_reader())
        .args(["-c", script, path(&fixed)])
        .output()
        .unwrap();
    assert!(
        py.status.success(),
        "{}",
        String::from_utf8_lossy(&py.stderr)
    );
    let printed = String::from_utf8_lossy(&py.stdout);
    let nums: Vec<u64> = printed
        .split_whitespace()
        .map(|n| n.parse().unwrap())
        .collect();
    assert_eq!(nums[1], steps, "{printed}");

    // the recovered file is finished, and inspect on it equals inspect on the cut file
    let o = run(&["inspect", "--json", path(&fixed)]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let again = json(&o);
    assert_eq!(again["truncated"], false);
    assert_eq!(again["details"], inspected["details"]);
    assert_eq!(again["messages"].as_u64(), Some(nums[0]));
}

#[test]
fn truncated_at_several_points_info_inspect_and_recover_never_panic_and_keep_whole_steps() {
    let r = faulted();
    let dir = TempDir::new("look-cuts");
    let full = std::fs::read(&r.mcap).unwrap();
    let summary = summary_start(&full);
    let full_info = json(&run(&["info", "--json", path(&r.mcap)]));
    let all_messages = full_info["messages"].as_u64().unwrap();
    let all_steps = full_info["steps"].as_u64().unwrap();
    let chunk_a = inside_a_chunk_after(&full, full.len() / 3);
    let chunk_b = inside_a_chunk_after(&full, 2 * full.len() / 3);
    let cuts = [
        ("magic only", 8),
        ("inside the header record", 12),
        ("inside the first chunk", 200),
        ("inside a chunk, a third in", chunk_a),
        ("inside a chunk, two thirds in", chunk_b),
        ("at the start of the summary", summary),
        ("inside the summary", summary + (full.len() - summary) / 2),
        ("before the end magic", full.len() - 4),
    ];
    for (what, len) in cuts {
        let file = dir.path(&format!("cut-{len}.mcap"));
        cut(&r.mcap, &file, len);
        let o = run(&["info", path(&file)]);
        assert_eq!(o.status.code(), Some(1), "{what}: {}", stderr(&o));
        assert!(stderr(&o).contains("truncated"), "{what}: {}", stderr(&o));
        assert!(!stderr(&o).contains("panicked"), "{what}");

        let o = run(&["inspect", "--json", path(&file)]);
        let code = o.status.code();
        assert!(
            code == Some(1) || code == Some(2),
            "{what}: {code:?} {}",
            stderr(&o)
        );
        assert!(!stderr(&o).contains("panicked"), "{what}");
        if len < 1000 {
            // nothing of the run is there yet: not even its scenario
            assert_eq!(code, Some(2), "{what}: {}", stderr(&o));
            let out = dir.path(&format!("cut-{len}.fixed.mcap"));
            let o = run(&["recover", path(&file), "--out", path(&out)]);
            assert_eq!(o.status.code(), Some(1), "{what}: {}", stderr(&o));
            assert!(!out.exists(), "{what}: nothing to recover, nothing written");
            continue;
        }
        let inspected = json(&o);
        assert_eq!(inspected["truncated"], true, "{what}");
        let steps = inspected["steps"].as_u64().unwrap();
        let data_complete = len >= summary;
        if data_complete {
            assert_eq!(steps, all_steps, "{what}: the data section is whole");
            assert_eq!(inspected["break"]["data_complete"], true, "{what}");
        } else {
            assert!(steps < all_steps, "{what}");
        }
        if len == chunk_a || len == chunk_b {
            let reason = inspected["break"]["reason"].as_str().unwrap();
            assert!(reason.contains("inside a chunk record"), "{what}: {reason}");
        }

        let out = dir.path(&format!("cut-{len}.fixed.mcap"));
        let o = run(&["recover", path(&file), "--out", path(&out)]);
        assert_eq!(o.status.code(), Some(0), "{what}: {}", stderr(&o));
        let o = run(&["info", "--json", path(&out)]);
        assert_eq!(o.status.code(), Some(0), "{what}: {}", stderr(&o));
        let info = json(&o);
        assert_eq!(info["steps"].as_u64(), Some(steps), "{what}");
        if data_complete {
            assert_eq!(info["messages"].as_u64(), Some(all_messages), "{what}");
        }
        // whole steps: every per-vehicle data topic has one message per step, the faulted
        // vehicle's records aside
        for c in info["channels"].as_array().unwrap() {
            let topic = c["topic"].as_str().unwrap();
            if topic.ends_with("/sensor") || topic.ends_with("/actuation") {
                assert_eq!(c["messages"].as_u64(), Some(steps), "{what}: {topic}");
            }
        }
        let again = json(&run(&["inspect", "--json", path(&out)]));
        assert_eq!(again["details"], inspected["details"], "{what}");
    }
}

#[test]
fn a_file_that_is_missing_a_directory_or_not_an_mcap_exits_2_naming_it() {
    let dir = TempDir::new("look-bad");
    let text = dir.path("notes.txt");
    std::fs::write(&text, "not a recording\n").unwrap();
    let empty = dir.path("empty.mcap");
    std::fs::write(&empty, "").unwrap();
    let missing = dir.path("missing.mcap");
    let figures = dir.path("figures");
    for (file, why) in [
        (&text, "not an MCAP file"),
        (&empty, "empty"),
        (&missing, "no such file"),
        (&dir.0, "is a directory"),
    ] {
        for args in [
            vec!["info", path(file)],
            vec!["inspect", path(file)],
            vec!["inspect", "--json", path(file)],
            vec!["recover", path(file)],
            vec!["plot", path(file), "--out", path(&figures)],
        ] {
            let o = run(&args);
            assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
            let err = stderr(&o);
            assert!(
                err.contains(path(file)) && err.contains(why) && err.contains("expected"),
                "{args:?}: {err}"
            );
            assert!(o.stdout.is_empty(), "{args:?}");
        }
    }
    assert!(!figures.exists(), "a bad input creates no output directory");
    let left: Vec<_> = std::fs::read_dir(&dir.0).unwrap().flatten().collect();
    assert_eq!(left.len(), 2, "nothing written beside the inputs: {left:?}");
}

#[test]
fn recover_never_writes_over_its_input_and_refuses_an_existing_output_unless_forced() {
    let r = faulted();
    let dir = TempDir::new("look-recover-out");
    let full = std::fs::read(&r.mcap).unwrap();
    let partial = dir.path("run.mcap.4242-0.partial");
    std::fs::write(&partial, &full[..full.len() / 2]).unwrap();
    let before = std::fs::read(&partial).unwrap();

    for args in [
        vec!["recover", path(&partial), "--out", path(&partial)],
        vec![
            "recover",
            path(&partial),
            "--out",
            path(&partial),
            "--force",
        ],
    ] {
        let o = run(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains("input"), "{}", stderr(&o));
    }
    // also through a hard link
    let link = dir.path("link.mcap");
    std::fs::hard_link(&partial, &link).unwrap();
    let o = run(&["recover", path(&partial), "--out", path(&link), "--force"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    std::fs::remove_file(&link).unwrap();
    assert_eq!(
        std::fs::read(&partial).unwrap(),
        before,
        "the input is untouched"
    );

    // the default output drops the writer's `.partial` suffix
    let o = run(&["recover", path(&partial)]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let default = dir.path("run.recovered.mcap");
    assert!(default.exists());
    let first = std::fs::read(&default).unwrap();
    // the default name never replaces an earlier file: the next free one is written
    let o = run(&["recover", path(&partial)]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(
        std::fs::read(&default).unwrap(),
        first,
        "the first copy stays"
    );
    assert_eq!(
        std::fs::read(dir.path("run.recovered-1.mcap")).unwrap(),
        first,
        "the second copy is beside it"
    );
    // an existing explicit output is refused without --force, whatever wrote it
    let o = run(&["recover", path(&partial), "--out", path(&default)]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--force"), "{}", stderr(&o));
    let other = dir.path("other.bin");
    std::fs::write(&other, "mine").unwrap();
    let o = run(&["recover", path(&partial), "--out", path(&other)]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_eq!(std::fs::read(&other).unwrap(), b"mine");
    let o = run(&["recover", path(&partial), "--out", path(&other), "--force"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(std::fs::read(&other).unwrap(), first, "the same copy");
    assert_eq!(
        std::fs::read(&partial).unwrap(),
        before,
        "the input is untouched"
    );
    let names: Vec<String> = std::fs::read_dir(&dir.0)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        names
            .iter()
            .all(|n| !n.contains(".tmp") && !n.ends_with(".lock")),
        "no temporary or lock file is left: {names:?}"
    );
}

/// A decoded PNG: (width, height, RGB bytes).
fn decode_png(p: &Path) -> (u32, u32, Vec<u8>) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(p).unwrap()));
    let mut reader = decoder
        .read_info()
        .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let size = reader
        .output_buffer_size()
        .unwrap_or_else(|| panic!("{}: the image is too large to decode", p.display()));
    let mut buf = vec![0; size];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb, "{}", p.display());
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

/// Pixels that are not white, and pixels that differ between two images, in the central
/// region (inside the axes and margins of every panel layout).
fn inked(rgb: &[u8], w: u32, h: u32) -> usize {
    let mut n = 0;
    for y in h / 10..h * 9 / 10 {
        for x in w / 10..w * 9 / 10 {
            let i = ((y * w + x) * 3) as usize;
            if rgb[i..i + 3].iter().any(|c| *c < 200) {
                n += 1;
            }
        }
    }
    n
}

fn differing(a: &[u8], b: &[u8]) -> usize {
    a.chunks(3).zip(b.chunks(3)).filter(|(p, q)| p != q).count()
}

#[test]
fn every_figure_is_a_png_of_the_expected_size_not_blank_and_different_between_two_runs() {
    let dir = TempDir::new("look-plot");
    let mut figures = Vec::new();
    for kind in ["proposed", "c3"] {
        let mcap = dir.path(&format!("{kind}.mcap"));
        let o = run(&[
            "run",
            "--mode",
            "fused",
            "--controller",
            kind,
            "--duration",
            "12",
            "--followers",
            "4",
            "--out",
            path(&mcap),
            "--quiet",
        ]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let out = dir.path(&format!("{kind}-figures"));
        let o = run(&["plot", path(&mcap), "--out", path(&out)]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let listed: Vec<String> = stdout(&o).lines().map(String::from).collect();
        assert!(listed.len() >= 5, "{listed:?}");
        figures.push(listed);
    }
    for (a, b) in figures[0].iter().zip(&figures[1]) {
        let (wa, ha, pa) = decode_png(Path::new(a));
        let (wb, hb, pb) = decode_png(Path::new(b));
        assert_eq!((wa, ha), (1600, 1000), "{a}");
        assert_eq!((wb, hb), (1600, 1000), "{b}");
        let total = (wa * ha) as usize * 64 / 100;
        let ink = inked(&pa, wa, ha);
        assert!(
            ink > total / 100,
            "{a}: plot area almost blank ({ink} of {total})"
        );
        assert!(
            ink < total * 9 / 10,
            "{a}: plot area filled ({ink} of {total})"
        );
        let diff = differing(&pa, &pb);
        assert!(
            diff > (wa * ha) as usize / 200,
            "{a} and {b} differ in only {diff} pixels"
        );
    }
    let names: Vec<&str> = figures[0]
        .iter()
        .map(|f| f.rsplit('/').next().unwrap())
        .collect();
    for want in [
        "trajectories.png",
        "errors_x.png",
        "errors_y.png",
        "errors_theta.png",
        "velocity_control.png",
        "observer.png",
        "string_stability.png",
    ] {
        assert!(names.contains(&want), "{want} in {names:?}");
    }
    // plotting again replaces platoon's own figures; a foreign file is refused
    let mcap = dir.path("proposed.mcap");
    let out = dir.path("proposed-figures");
    let o = run(&["plot", path(&mcap), "--out", path(&out)]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    std::fs::write(out.join("errors_x.png"), "my own picture").unwrap();
    let o = run(&["plot", path(&mcap), "--out", path(&out)]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("errors_x.png"), "{}", stderr(&o));
    assert_eq!(
        std::fs::read(out.join("errors_x.png")).unwrap(),
        b"my own picture"
    );
}

#[test]
fn plot_on_a_truncated_recording_draws_what_is_there_and_says_it_is_truncated() {
    let r = faulted();
    let dir = TempDir::new("look-plot-cut");
    let full = std::fs::read(&r.mcap).unwrap();
    let file = dir.path("cut.mcap");
    cut(&r.mcap, &file, full.len() / 2);
    let out = dir.path("figures");
    let o = run(&["plot", path(&file), "--out", path(&out)]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stderr(&o).contains("truncated"), "{}", stderr(&o));
    let (w, h, rgb) = decode_png(&out.join("errors_y.png"));
    assert!(inked(&rgb, w, h) > 1000);
}

#[test]
fn compare_writes_the_table_and_overlays_and_its_json_agrees_with_single_runs() {
    let dir = TempDir::new("look-compare");
    let out = dir.path("cmp");
    let methods = ["proposed", "c1", "c2", "c3", "follow"];
    let o = run(&[
        "compare",
        "--controllers",
        &methods.join(","),
        "--duration",
        "4",
        "--out",
        path(&out),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let md = std::fs::read_to_string(out.join("compare.md")).unwrap();
    for m in methods {
        assert!(md.contains(&format!("| {m} |")), "{m} in\n{md}");
    }
    let rows = read_json(&out.join("compare.json"));
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), methods.len());
    for (m, row) in methods.iter().zip(rows) {
        assert_eq!(row["controller"], *m);
        let single = dir.path(&format!("{m}.json"));
        let o = run(&[
            "run",
            "--mode",
            "fused",
            "--controller",
            m,
            "--duration",
            "4",
            "--no-record",
            "--metrics-json",
            path(&single),
            "--quiet",
        ]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let single = read_json(&single);
        assert_eq!(row["details"], single["details"], "{m}");
        assert_eq!(row["e_xy_mae_cm"], single["e_xy_mae_cm"], "{m}");
    }
    let mut images = Vec::new();
    for f in [
        "overlay_errors.png",
        "overlay_errors_zoom.png",
        "overlay_trajectories.png",
        "overlay_vehicle3.png",
    ] {
        let (w, h, rgb) = decode_png(&out.join(f));
        assert_eq!((w, h), (1600, 1000), "{f}");
        assert!(inked(&rgb, w, h) > 5000, "{f} is almost blank");
        images.push(rgb);
    }
    // one curve per method: the legend's colours of all five are in the error overlay
    let tab10 = [
        [31u8, 119, 180],
        [255, 127, 14],
        [44, 160, 44],
        [148, 103, 189],
        [140, 86, 75],
    ];
    for (i, c) in tab10.iter().enumerate() {
        // the legend alone has 3 x 72 pixels of each colour
        let n = images[0].chunks(3).filter(|p| *p == c).count();
        assert!(n > 1000, "method {} has no curve ({n} pixels)", methods[i]);
    }
}

#[test]
fn the_foxglove_layout_shows_topics_a_recording_has() {
    let layout: Value = serde_json::from_str(
        &std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../docs/foxglove-layout.json"
        ))
        .unwrap(),
    )
    .unwrap();
    let r = paper();
    let info = json(&run(&["info", "--json", path(&r.mcap)]));
    let topics: Vec<&str> = info["channels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["topic"].as_str().unwrap())
        .collect();
    // every panel of the layout tree has a config
    fn leaves<'a>(v: &'a Value, out: &mut Vec<&'a str>) {
        match v {
            Value::String(s) => out.push(s),
            Value::Object(o) => {
                for k in ["first", "second"] {
                    if let Some(c) = o.get(k) {
                        leaves(c, out);
                    }
                }
            }
            _ => {}
        }
    }
    let mut panels = Vec::new();
    leaves(&layout["layout"], &mut panels);
    let config = layout["configById"].as_object().unwrap();
    assert!(panels.len() >= 4);
    for p in &panels {
        assert!(config.contains_key(*p), "{p} has no config");
    }
    // every topic it names is recorded
    let mut named = Vec::new();
    fn strings<'a>(v: &'a Value, out: &mut Vec<&'a str>) {
        match v {
            Value::String(s) if s.starts_with('/') => out.push(s),
            Value::Array(a) => a.iter().for_each(|x| strings(x, out)),
            Value::Object(o) => {
                for (k, x) in o {
                    if k.starts_with('/') {
                        out.push(k);
                    }
                    strings(x, out);
                }
            }
            _ => {}
        }
    }
    strings(&layout["configById"], &mut named);
    for s in &named {
        let topic = s.split('.').next().unwrap();
        assert!(topics.contains(&topic), "{s}: {topic} is not recorded");
    }
    for want in [
        "/scene",
        "/platoon/events",
        "/plant/truth",
        "/vehicle/6/observer",
    ] {
        assert!(named.iter().any(|s| s.starts_with(want)), "{want}");
    }
    let kinds: Vec<&str> = panels
        .iter()
        .map(|p| p.split('!').next().unwrap())
        .collect();
    assert!(
        kinds.contains(&"3D") && kinds.contains(&"Plot"),
        "{kinds:?}"
    );
}

/// A short fused recording for the options of `plot` (16 s, 3 followers: the disturbance
/// window 8-12.5 s lies inside 5-15 s).
fn short_fused() -> &'static Path {
    static R: OnceLock<(TempDir, PathBuf)> = OnceLock::new();
    &R.get_or_init(|| {
        let dir = TempDir::new("look-plot-options");
        let mcap = dir.path("short.mcap");
        let o = run(&[
            "run",
            "--mode",
            "fused",
            "--duration",
            "16",
            "--followers",
            "3",
            "--out",
            path(&mcap),
            "--quiet",
        ]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        (dir, mcap)
    })
    .1
}

/// The header and the rows of a CSV that `plot --csv` wrote (numbers; empty cells as NaN).
fn figure_csv(p: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap_or_else(|| panic!("{}: empty", p.display()))
        .split(',')
        .map(String::from)
        .collect();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|c| {
                    if c.is_empty() {
                        f64::NAN
                    } else {
                        c.parse()
                            .unwrap_or_else(|_| panic!("{}: `{c}` is not a number", p.display()))
                    }
                })
                .collect::<Vec<f64>>()
        })
        .collect::<Vec<_>>();
    for r in &rows {
        assert_eq!(
            r.len(),
            header.len(),
            "{}: a row of another width",
            p.display()
        );
    }
    (header, rows)
}

#[test]
fn plot_draws_the_chosen_followers_and_window_as_svg_with_csvs_of_exactly_that() {
    let mcap = short_fused();
    let dir = TempDir::new("look-plot-svg");
    let out = dir.path("figures");
    let args = [
        "plot",
        path(mcap),
        "--format",
        "svg",
        "--vehicles",
        "1,2",
        "--from",
        "5",
        "--to",
        "15",
        "--csv",
        "--out",
        path(&out),
    ];
    let o = run(&args);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let listed: Vec<String> = stdout(&o).lines().map(String::from).collect();
    for figure in [
        "trajectories",
        "errors_x",
        "errors_y",
        "errors_theta",
        "velocity_control",
        "observer",
        "string_stability",
    ] {
        let svg = out.join(format!("{figure}.svg"));
        assert!(listed.contains(&path(&svg).to_string()), "{listed:?}");
        let text = std::fs::read_to_string(&svg).unwrap();
        let open = text.find("<svg").expect("an <svg> element");
        let end = open + text[open..].find('>').unwrap() + 1;
        assert!(
            text[end..]
                .trim_start()
                .starts_with("<!-- Software: platoon -->"),
            "{figure}.svg: the mark after the opening tag"
        );
        assert!(text.trim_end().ends_with("</svg>"), "{figure}.svg");
        let csv = out.join(format!("{figure}.csv"));
        assert!(listed.contains(&path(&csv).to_string()), "{listed:?}");
        let (header, rows) = figure_csv(&csv);
        assert!(!rows.is_empty(), "{figure}.csv has no row");
        // only vehicles 1 and 2 (and the leader's path in the trajectories)
        for h in &header {
            if let Some(v) = h.rsplit_once("vehicle_").map(|(_, v)| v) {
                let allowed: &[&str] = if figure == "trajectories" {
                    &["0", "1", "2"]
                } else {
                    &["1", "2"]
                };
                assert!(allowed.contains(&v), "{figure}.csv: column {h}");
            }
        }
        if figure == "string_stability" {
            assert_eq!(header[0], "vehicle", "{figure}.csv");
            let vehicles: Vec<f64> = rows.iter().map(|r| r[0]).collect();
            assert_eq!(vehicles, [1.0, 2.0], "{figure}.csv");
            // the peaks over the disturbance window (8-12.5 s), not the initial offsets
            for r in &rows {
                assert!(r[4] >= 5.0 && r[5] <= 15.0, "{figure}.csv: {r:?}");
            }
        } else {
            assert_eq!(header[0], "t_s", "{figure}.csv");
            assert!(header.len() > 1, "{figure}.csv: {header:?}");
            for r in &rows {
                assert!((5.0..=15.0).contains(&r[0]), "{figure}.csv: t = {}", r[0]);
            }
            assert!(rows.first().unwrap()[0] < 5.1 && rows.last().unwrap()[0] > 14.9);
            if figure != "observer" {
                for v in ["1", "2"] {
                    assert!(
                        header.iter().any(|h| h.ends_with(&format!("vehicle_{v}"))),
                        "{figure}.csv: no column of vehicle {v}: {header:?}"
                    );
                }
            }
        }
    }
    let events = std::fs::read_to_string(out.join("events.csv")).unwrap();
    assert!(events.starts_with("t_s,kind,vehicle,label"), "{events}");
    let names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        names
            .iter()
            .all(|n| !n.contains(".tmp") && !n.ends_with(".lock")),
        "no temporary or lock file is left: {names:?}"
    );
    // plotting again replaces platoon's own figures and CSVs; a foreign CSV is refused
    let o = run(&args);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    std::fs::write(out.join("errors_y.csv"), "a,b\n1,2\n").unwrap();
    let o = run(&args);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("errors_y.csv"), "{}", stderr(&o));
    assert_eq!(
        std::fs::read(out.join("errors_y.csv")).unwrap(),
        b"a,b\n1,2\n"
    );
}

#[test]
fn plot_writes_pdf_figures_that_it_replaces_later() {
    let mcap = short_fused();
    let dir = TempDir::new("look-plot-pdf");
    let out = dir.path("figures");
    for _ in 0..2 {
        let o = run(&["plot", path(mcap), "--format", "pdf", "--out", path(&out)]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    }
    for figure in ["errors_x", "velocity_control", "string_stability"] {
        let bytes = std::fs::read(out.join(format!("{figure}.pdf"))).unwrap();
        assert!(bytes.starts_with(b"%PDF-"), "{figure}.pdf");
        assert!(bytes.ends_with(b"%%EOF\n"), "{figure}.pdf");
        assert!(
            bytes.windows(19).any(|w| w == b"/Producer (platoon)"),
            "{figure}.pdf"
        );
    }
}

#[test]
fn plot_refuses_followers_and_windows_the_run_does_not_have_with_exit_2_naming_the_option() {
    let mcap = short_fused();
    let dir = TempDir::new("look-plot-bad");
    let out = dir.path("figures");
    for (bad, option) in [
        (&["--vehicles", "9"][..], "--vehicles"),
        (&["--vehicles", ""][..], "--vehicles"),
        (&["--vehicles", "1,x"][..], "--vehicles"),
        (&["--from", "15", "--to", "5"][..], "--from"),
        (&["--from", "-1"][..], "--from"),
        (&["--to", "nan"][..], "--to"),
        (&["--from", "100"][..], "--from"),
        (&["--format", "gif"][..], "--format"),
    ] {
        let mut args = vec!["plot", path(mcap), "--out", path(&out)];
        args.extend(bad);
        let o = run(&args);
        assert_eq!(o.status.code(), Some(2), "{bad:?}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(e.contains(option), "{bad:?}: {e}");
        if option == "--vehicles" {
            assert!(e.contains("1-3"), "{bad:?}: the run's followers: {e}");
        }
        assert!(
            !out.exists(),
            "{bad:?}: nothing is created for a bad option"
        );
    }
}
