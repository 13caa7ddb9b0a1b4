//! `platoon export --csv|--ros2 IN.mcap OUT_DIR [--topics GLOB,...]`: a recording as one CSV
//! per topic, for MATLAB (`readtable`), R, pandas and spreadsheets, or as a rosbag2 directory
//! for ROS 2's bag tools (`platoon_recording::write_ros2_mcap` says what becomes of each
//! topic; OUT_DIR must be new, and is written as a temporary directory renamed when complete).
//!
//! # CSV
//!
//! Each message is a row: `log_time_ns` (the message's log time, the simulation time of its
//! step), then its fields flattened by their path in the message (`vehicles.3.x` is field `x`
//! of element 3 of the array `vehicles`; `gamma_hat.0` the first element of an array of
//! numbers). The columns of a topic are every field any of its messages has, in the order they
//! first appear (a message's own fields in name order); a message without one leaves it empty (the events of `/platoon/events` differ
//! by kind). CDR messages are decoded by their schema's fields, JSON ones as they are; a value
//! that is not a number in JSON (a non-finite float is `null`) is empty. The file of topic
//! `/vehicle/3/sensor` is `vehicle.3.sensor.csv`.
//!
//! Every message is decoded before anything is written (a message that does not decode is bad
//! input: exit 2, naming the topic and the message); the files are written as temporary files
//! and renamed when all are complete, so a failed export leaves none of them.

use super::look::{paths_text, warn_damaged};
use crate::error::ExportError;
use crate::outputs::{self, Kind, WriteError};
use clap::{ArgGroup, Args};
use platoon_recording::{
    decode_cdr_to_json, glob_matches, read_recording, scan, temp_path, FileInfo, Item,
    CDR_MESSAGE_ENCODING,
};
use serde_json::Value;
use std::collections::{BTreeMap, HashMap};
use std::io::Write;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

#[derive(Debug, Args)]
#[command(group(ArgGroup::new("format").required(true).args(["csv", "ros2"])))]
pub struct ExportArgs {
    /// One CSV per topic: a row per message, its fields flattened (`vehicles.3.x`).
    #[arg(long)]
    pub csv: bool,
    /// A rosbag2 directory (`metadata.yaml` and an MCAP file of profile `ros2`, every topic
    /// CDR) that ROS 2's bag tools, `rosbags` and MATLAB's `ros2bagreader` read. OUT_DIR must
    /// not exist.
    #[arg(long)]
    pub ros2: bool,
    /// The recording (a finished `.mcap`, a split one by any part's name, or what is intact of
    /// a truncated one).
    #[arg(value_name = "IN.mcap")]
    pub file: PathBuf,
    /// Directory for the files (created if missing).
    #[arg(value_name = "OUT_DIR")]
    pub out: PathBuf,
    /// Only the topics that match one of these globs (`*` any run of characters), e.g.
    /// `/plant/truth,/vehicle/*/control`; every topic by default.
    #[arg(long, value_name = "GLOB,...", value_delimiter = ',')]
    pub topics: Vec<String>,
    /// Replace existing CSV files that platoon did not write.
    #[arg(long)]
    pub force: bool,
    #[arg(long)]
    pub quiet: bool,
}

/// The name of the CSV file of `topic`: without its leading `/`, each `/` a `.`.
pub(crate) fn csv_name(topic: &str) -> String {
    format!("{}.csv", topic.trim_start_matches('/').replace('/', "."))
}

/// The columns of one topic, in the order they first appear.
#[derive(Debug, Default)]
struct Columns {
    names: Vec<String>,
    index: HashMap<String, usize>,
}

impl Columns {
    fn add(&mut self, name: &str) {
        if !self.index.contains_key(name) {
            self.index.insert(name.to_string(), self.names.len());
            self.names.push(name.to_string());
        }
    }
}

/// Appends the leaves of `v` under `path` to `out`: (path, the value as CSV text).
fn flatten(path: &mut String, v: &Value, out: &mut Vec<(String, String)>) {
    let mut nested = |path: &mut String, key: &str, v: &Value| {
        let len = path.len();
        if !path.is_empty() {
            path.push('.');
        }
        path.push_str(key);
        flatten(path, v, out);
        path.truncate(len);
    };
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                nested(path, k, x);
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                nested(path, &i.to_string(), x);
            }
        }
        Value::Null => out.push((path.clone(), String::new())),
        Value::Bool(b) => out.push((path.clone(), b.to_string())),
        Value::Number(n) => out.push((path.clone(), n.to_string())),
        Value::String(s) => out.push((path.clone(), s.clone())),
    }
}

/// `s` as a CSV field: quoted (quotes doubled) when it holds a comma, a quote or a line break.
fn csv_field(s: &str) -> std::borrow::Cow<'_, str> {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\"")).into()
    } else {
        s.into()
    }
}

/// A message of the recording, decoded: its topic and its fields flattened.
struct Decoded<'a> {
    topic: &'a str,
    log_time_ns: u64,
    fields: Vec<(String, String)>,
}

/// Every message of `parts` on a topic `keep` accepts, decoded, in file order, to `on`.
fn each_message(
    file: &Path,
    parts: &[&[u8]],
    keep: &dyn Fn(&str) -> bool,
    on: &mut dyn FnMut(Decoded<'_>) -> Result<(), ExportError>,
) -> Result<(), ExportError> {
    for bytes in parts {
        // each part has its own schemas and channels
        let mut channels: BTreeMap<u16, (String, String)> = BTreeMap::new();
        let mut counts: BTreeMap<u16, u64> = BTreeMap::new();
        let mut failed = None;
        scan(bytes, |item| {
            match item {
                Item::Channel {
                    id,
                    topic,
                    message_encoding,
                    ..
                } => {
                    channels.insert(id, (topic.to_string(), message_encoding.to_string()));
                }
                Item::Message {
                    channel,
                    log_time,
                    data,
                    ..
                } => {
                    let Some((topic, encoding)) = channels.get(&channel) else {
                        return ControlFlow::Continue(());
                    };
                    if !keep(topic) {
                        return ControlFlow::Continue(());
                    }
                    let n = counts.entry(channel).or_default();
                    *n += 1;
                    let result = decode(topic, encoding, data)
                        .map_err(|message| ExportError::Decode {
                            file: file.to_path_buf(),
                            topic: topic.clone(),
                            index: *n,
                            log_time_ns: log_time,
                            message,
                        })
                        .and_then(|value| {
                            let mut fields = Vec::new();
                            flatten(&mut String::new(), &value, &mut fields);
                            on(Decoded {
                                topic,
                                log_time_ns: log_time,
                                fields,
                            })
                        });
                    if let Err(e) = result {
                        failed = Some(e);
                        return ControlFlow::Break(());
                    }
                }
                _ => {}
            }
            ControlFlow::Continue(())
        });
        if let Some(e) = failed {
            return Err(e);
        }
    }
    Ok(())
}

/// A message as JSON: CDR by the fields of its stream's schema (the `ros2` profile's other
/// topics as the default profile records them), JSON as it is.
fn decode(topic: &str, encoding: &str, data: &[u8]) -> Result<Value, String> {
    match encoding {
        "json" => serde_json::from_slice(data).map_err(|e| format!("not JSON: {e}")),
        e if e == CDR_MESSAGE_ENCODING => {
            let stream = topic.rsplit('/').next().unwrap_or_default();
            let decoded = decode_cdr_to_json(stream, data)
                .or_else(|| platoon_recording::decode_ros2_to_default_json(topic, data));
            match decoded {
                Some(r) => r.map_err(|e| e.to_string()),
                None => Err(format!("no CDR message of platoon is recorded on {topic}")),
            }
        }
        other => Err(format!("message encoding `{other}`: expected json or cdr")),
    }
}

/// The temporary CSV files being written, removed unless [`Written::publish`] renamed them.
struct Written {
    files: Vec<(PathBuf, PathBuf, std::io::BufWriter<std::fs::File>)>,
}

impl Drop for Written {
    fn drop(&mut self) {
        for (tmp, _, _) in &self.files {
            let _ = std::fs::remove_file(tmp);
        }
    }
}

impl Written {
    /// Flushes every file and renames each over its path.
    fn publish(mut self) -> Result<Vec<PathBuf>, WriteError> {
        let mut paths = Vec::new();
        for (_, path, w) in &mut self.files {
            let fail = |source| WriteError {
                path: path.clone(),
                source,
            };
            w.flush().map_err(fail)?;
            w.get_ref().sync_all().map_err(fail)?;
        }
        for (tmp, path, _) in &self.files {
            std::fs::rename(tmp, path).map_err(|source| WriteError {
                path: path.clone(),
                source,
            })?;
            paths.push(path.clone());
        }
        self.files.clear();
        Ok(paths)
    }
}

/// `platoon export`.
pub fn run(args: &ExportArgs) -> Result<(), crate::error::CliError> {
    let recording = read_recording(&args.file).map_err(ExportError::Read)?;
    let info = FileInfo::of_recording(&recording);
    if args.ros2 {
        return run_ros2(args, &recording, &info);
    }
    let keep =
        |topic: &str| args.topics.is_empty() || args.topics.iter().any(|g| glob_matches(g, topic));
    let mut topics: Vec<String> = Vec::new();
    for c in &info.channels {
        if keep(&c.topic) && !topics.contains(&c.topic) {
            topics.push(c.topic.clone());
        }
    }
    if topics.is_empty() {
        return Err(ExportError::NoTopics {
            file: args.file.clone(),
            globs: args.topics.join(","),
        }
        .into());
    }
    // the columns: every message decoded once, before anything is written
    let parts = recording.bytes();
    let mut columns: HashMap<String, Columns> = HashMap::new();
    each_message(&args.file, &parts, &keep, &mut |m| {
        let c = columns.entry(m.topic.to_string()).or_default();
        for (name, _) in &m.fields {
            c.add(name);
        }
        Ok(())
    })?;
    let names: Vec<String> = topics.iter().map(|t| csv_name(t)).collect();
    let kinds: Vec<(&str, Kind)> = names.iter().map(|n| (n.as_str(), Kind::TopicCsv)).collect();
    let _claim = outputs::claim_in_dir(
        "OUT_DIR",
        &args.out,
        &kinds,
        &[args.file.as_path()],
        args.force,
    )
    .map_err(ExportError::Output)?;
    let mut written = Written { files: Vec::new() };
    let mut slot: HashMap<&str, usize> = HashMap::new();
    for (topic, name) in topics.iter().zip(&names) {
        let path = args.out.join(name);
        let tmp = temp_path(&path, "tmp");
        let file = std::fs::File::options()
            .write(true)
            .create_new(true)
            .open(&tmp)
            .map_err(|source| WriteError {
                path: path.clone(),
                source,
            })
            .map_err(ExportError::Write)?;
        let mut w = std::io::BufWriter::new(file);
        let mut header = String::from("log_time_ns");
        for c in columns.get(topic).map_or(&[][..], |c| &c.names) {
            header.push(',');
            header.push_str(&csv_field(c));
        }
        header.push('\n');
        let fail = |source| {
            ExportError::Write(WriteError {
                path: path.clone(),
                source,
            })
        };
        w.write_all(header.as_bytes()).map_err(fail)?;
        slot.insert(topic, written.files.len());
        written.files.push((tmp, path, w));
    }
    let mut row: Vec<String> = Vec::new();
    each_message(&args.file, &parts, &keep, &mut |m| {
        let i = slot[m.topic];
        let c = &columns[m.topic];
        row.clear();
        row.resize(c.names.len(), String::new());
        for (name, value) in m.fields {
            row[c.index[&name]] = value;
        }
        let mut line = m.log_time_ns.to_string();
        for v in &row {
            line.push(',');
            line.push_str(&csv_field(v));
        }
        line.push('\n');
        let (_, path, w) = &mut written.files[i];
        w.write_all(line.as_bytes()).map_err(|source| {
            ExportError::Write(WriteError {
                path: path.clone(),
                source,
            })
        })
    })?;
    let paths = written.publish().map_err(ExportError::Write)?;
    if info.scan.damaged() {
        warn_damaged(&args.file, &info.scan);
    }
    if !args.quiet {
        crate::console::out(&paths_text(&paths)).map_err(ExportError::Stdout)?;
    }
    Ok(())
}

/// `platoon export --ros2`: the bag directory, written as a temporary directory beside it and
/// renamed when complete.
fn run_ros2(
    args: &ExportArgs,
    recording: &platoon_recording::Recording,
    info: &FileInfo,
) -> Result<(), crate::error::CliError> {
    let keep =
        |topic: &str| args.topics.is_empty() || args.topics.iter().any(|g| glob_matches(g, topic));
    if !info.channels.iter().any(|c| keep(&c.topic)) {
        return Err(ExportError::NoTopics {
            file: args.file.clone(),
            globs: args.topics.join(","),
        }
        .into());
    }
    let out = &args.out;
    let name = out
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .filter(|n| n != "." && n != "..")
        .ok_or_else(|| ExportError::BagDirectory {
            dir: out.clone(),
            why: "expected the name of a new directory".into(),
        })?;
    if std::fs::symlink_metadata(out).is_ok() {
        return Err(ExportError::BagDirectory {
            dir: out.clone(),
            why: "it exists; a rosbag2 directory is written new (as ros2 bag record does)".into(),
        }
        .into());
    }
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if !parent.is_dir() {
        return Err(ExportError::BagDirectory {
            dir: out.clone(),
            why: format!("{} is not a directory", parent.display()),
        }
        .into());
    }
    let tmp = temp_path(out, "tmp");
    let io = |source| {
        ExportError::Write(WriteError {
            path: out.clone(),
            source,
        })
    };
    std::fs::create_dir(&tmp).map_err(io)?;
    let mcap_file = format!("{name}_0.mcap");
    let written =
        platoon_recording::write_ros2_mcap(&recording.bytes(), &keep, &tmp.join(&mcap_file))
            .map_err(|e| match e {
                platoon_recording::Ros2ExportError::Message { .. } => ExportError::Ros2Message {
                    file: args.file.clone(),
                    source: e,
                },
                e => ExportError::Ros2Write(e),
            })
            .and_then(|export| {
                let yaml = export.metadata_yaml(&mcap_file);
                std::fs::write(tmp.join("metadata.yaml"), yaml)
                    .and_then(|()| std::fs::rename(&tmp, out))
                    .map_err(io)?;
                Ok(export)
            });
    let export = match written {
        Ok(e) => e,
        Err(e) => {
            let _ = std::fs::remove_dir_all(&tmp);
            return Err(e.into());
        }
    };
    if info.scan.damaged() {
        warn_damaged(&args.file, &info.scan);
    }
    for (topic, n) in &export.left_out {
        if keep(topic) {
            crate::console::note!(
                "platoon export: left out {topic} ({n} messages): it has no ROS 2 type here"
            );
        }
    }
    if !args.quiet {
        let text = format!(
            "{}\n{}\n",
            out.join("metadata.yaml").display(),
            out.join(&mcap_file).display()
        );
        crate::console::out(&text).map_err(ExportError::Stdout)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flatten_names_each_leaf_by_its_path_and_keeps_numbers_exact() {
        let v: Value = serde_json::from_str(
            r#"{"t": 0.001, "vehicles": [{"id": 0, "x": 1.5}, {"id": 1, "x": -2e-7}],
                "gamma_hat": [0.1, 0.2], "ok": true, "none": null, "s": "a,b"}"#,
        )
        .unwrap();
        let mut out = Vec::new();
        flatten(&mut String::new(), &v, &mut out);
        let got: BTreeMap<_, _> = out.into_iter().collect();
        let want: BTreeMap<String, String> = [
            ("t", "0.001"),
            ("vehicles.0.id", "0"),
            ("vehicles.0.x", "1.5"),
            ("vehicles.1.id", "1"),
            ("vehicles.1.x", "-2e-7"),
            ("gamma_hat.0", "0.1"),
            ("gamma_hat.1", "0.2"),
            ("ok", "true"),
            ("none", ""),
            ("s", "a,b"),
        ]
        .into_iter()
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .collect();
        assert_eq!(got, want);
        // every number reads back as the same f64
        assert_eq!("-2e-7".parse::<f64>().unwrap(), -2e-7);
    }

    #[test]
    fn a_csv_field_is_quoted_only_when_it_must_be() {
        assert_eq!(csv_field("1.5"), "1.5");
        assert_eq!(csv_field("a,b"), "\"a,b\"");
        assert_eq!(csv_field("say \"hi\""), "\"say \"\"hi\"\"\"");
        assert_eq!(csv_field("two\nlines"), "\"two\nlines\"");
    }

    #[test]
    fn a_topic_file_is_named_by_its_path() {
        assert_eq!(csv_name("/vehicle/3/sensor"), "vehicle.3.sensor.csv");
        assert_eq!(csv_name("/plant/truth"), "plant.truth.csv");
    }
}
