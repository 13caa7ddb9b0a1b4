//! `platoon export --csv`: a recording as one CSV per topic, at process level. Every topic of
//! the file gets its file with a row per message; the truth's values read back as the very
//! floats of the recorded JSON, the CDR streams' steps in order; two exports are the same
//! bytes; bad input exits 2 and writes nothing, and a file platoon did not write is replaced
//! only with `--force`.

mod common;

use common::*;
use std::collections::BTreeMap;
use std::path::Path;

/// The fields of one CSV line (quoted fields unquoted, doubled quotes undone).
fn fields(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut field = String::new();
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                field.push('"');
                chars.next();
            }
            ('"', _) => quoted = !quoted,
            (',', false) => out.push(std::mem::take(&mut field)),
            (c, _) => field.push(c),
        }
    }
    out.push(field);
    out
}

/// The header and the rows of `path`, each row by column name.
fn table(path: &Path) -> (Vec<String>, Vec<BTreeMap<String, String>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header = fields(lines.next().expect("a header"));
    let rows = lines
        .map(|l| {
            let f = fields(l);
            assert_eq!(f.len(), header.len(), "{}: {l}", path.display());
            header.iter().cloned().zip(f).collect()
        })
        .collect();
    (header, rows)
}

/// `platoon export --csv ARGS`.
fn export_csv(args: &[&str]) -> std::process::Output {
    let mut all = vec!["export", "--csv"];
    all.extend_from_slice(args);
    run(&all)
}

fn recorded(dir: &TempDir) -> std::path::PathBuf {
    let mcap = dir.path("run.mcap");
    let o = run(&[
        "run",
        "--followers",
        "2",
        "--duration",
        "0.3",
        "--quiet",
        "--out",
        mcap.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    mcap
}

#[test]
fn every_topic_becomes_a_csv_whose_rows_are_its_messages_with_the_recorded_values() {
    let dir = TempDir::new("export-csv");
    let mcap = recorded(&dir);
    let out = dir.path("csv");
    let o = export_csv(&[mcap.to_str().unwrap(), out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let topics = read_mcap(&mcap);
    let mut files: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    let mut expected: Vec<String> = topics
        .keys()
        .map(|t| format!("{}.csv", t.trim_start_matches('/').replace('/', ".")))
        .collect();
    expected.sort();
    assert_eq!(files, expected, "one CSV per topic, nothing else");
    // stdout lists the files written
    let listed = String::from_utf8_lossy(&o.stdout).lines().count();
    assert_eq!(listed, files.len());
    for (topic, messages) in &topics {
        let name = format!("{}.csv", topic.trim_start_matches('/').replace('/', "."));
        let (header, rows) = table(&out.join(&name));
        assert_eq!(header[0], "log_time_ns", "{name}");
        assert_eq!(rows.len(), messages.len(), "{name}: a row per message");
    }
    // the truth: every value of the JSON, flattened by its path, the same f64
    let (header, rows) = table(&out.join("plant.truth.csv"));
    for col in [
        "step",
        "t",
        "vehicles.0.x",
        "vehicles.2.theta",
        "errors.1.e_y",
    ] {
        assert!(
            header.contains(&col.to_string()),
            "no column {col}: {header:?}"
        );
    }
    for (row, bytes) in rows.iter().zip(&topics["/plant/truth"]) {
        let truth: serde_json::Value = serde_json::from_slice(bytes).unwrap();
        for (i, v) in truth["vehicles"].as_array().unwrap().iter().enumerate() {
            for key in ["x", "y", "theta", "v", "omega"] {
                let cell: f64 = row[&format!("vehicles.{i}.{key}")].parse().unwrap();
                assert_eq!(cell, v[key].as_f64().unwrap(), "vehicles.{i}.{key}");
            }
        }
        assert_eq!(row["step"], truth["step"].to_string());
    }
    // a CDR stream: its fields by the schema, one row per step in order
    let (header, rows) = table(&out.join("vehicle.2.control.csv"));
    for col in ["step", "vehicle", "u", "omega"] {
        assert!(
            header.contains(&col.to_string()),
            "no column {col}: {header:?}"
        );
    }
    for (k, row) in rows.iter().enumerate() {
        assert_eq!(row["step"], k.to_string());
        assert_eq!(row["vehicle"], "2");
        assert!(row["u"].parse::<f64>().unwrap().is_finite());
    }
    // events: the union of every kind's fields, a row per event
    let (header, rows) = table(&out.join("platoon.events.csv"));
    assert!(header.contains(&"kind".to_string()), "{header:?}");
    assert!(
        rows.iter().any(|r| r["kind"] == "process_start"),
        "{header:?}"
    );

    // the same recording, the same bytes
    let again = dir.path("again");
    let o = export_csv(&["--quiet", mcap.to_str().unwrap(), again.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(o.stdout.is_empty());
    for f in &files {
        assert_eq!(
            std::fs::read(out.join(f)).unwrap(),
            std::fs::read(again.join(f)).unwrap(),
            "{f}"
        );
    }
}

#[test]
fn topics_choose_the_files_and_bad_input_exits_2_writing_nothing() {
    let dir = TempDir::new("export-bad");
    let mcap = recorded(&dir);
    let m = mcap.to_str().unwrap();
    // --topics
    let some = dir.path("some");
    let o = export_csv(&[
        m,
        some.to_str().unwrap(),
        "--topics",
        "/plant/truth,/vehicle/*/control",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mut files: Vec<String> = std::fs::read_dir(&some)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    assert_eq!(
        files,
        [
            "plant.truth.csv",
            "vehicle.0.control.csv",
            "vehicle.1.control.csv",
            "vehicle.2.control.csv"
        ]
    );
    // a glob that matches nothing
    let none = dir.path("none");
    let o = export_csv(&[m, none.to_str().unwrap(), "--topics", "/nope/*"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--topics `/nope/*` matches none"),
        "{}",
        stderr(&o)
    );
    assert!(!none.exists());
    // not an MCAP file
    let text = dir.path("notes.txt");
    std::fs::write(&text, "not a recording\n").unwrap();
    let o = export_csv(&[text.to_str().unwrap(), none.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("notes.txt"), "{}", stderr(&o));
    assert!(!none.exists());
    // no format
    let o = run(&["export", m, none.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--csv"), "{}", stderr(&o));
    // a file platoon did not write is kept, and replaced with --force
    let mine = some.join("plant.truth.csv");
    std::fs::write(&mine, "my notes\n").unwrap();
    let o = export_csv(&[m, some.to_str().unwrap(), "--topics", "/plant/truth"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("plant.truth.csv") && stderr(&o).contains("--force"),
        "{}",
        stderr(&o)
    );
    assert_eq!(std::fs::read_to_string(&mine).unwrap(), "my notes\n");
    let o = export_csv(&[
        m,
        some.to_str().unwrap(),
        "--topics",
        "/plant/truth",
        "--force",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::read_to_string(&mine)
        .unwrap()
        .starts_with("log_time_ns,"));
    // a platoon CSV is replaced without --force, and no temporary file is left
    let o = export_csv(&[m, some.to_str().unwrap(), "--topics", "/plant/truth"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read_dir(&some).unwrap().count(), 4);
}
