//! The files a command writes: checked before anything runs, locked while it runs, written
//! through uniquely named temporary files.
//!
//! - No output is an input (the scenario file) or another output, also through a hard link.
//! - Only regular files are replaced: never a directory, a device, a FIFO, a socket or a
//!   symbolic link. Of those, only empty files and files that platoon wrote (told by their
//!   content: an MCAP for a recording, platoon's JSON or Markdown for the others) unless
//!   `--force`.
//! - The directory of every output exists and takes new files.
//! - Every output is locked (`flock` of `.NAME.lock` beside it, holding the pid) from the check
//!   to the end of the command, so a second command on the same output exits 2 and leaves the
//!   first one's file alone.
//! - A file is written as a temporary file of its own beside it ([`temp_path`]) and renamed over
//!   the output when complete ([`write_atomically`]).
//!
//! Every problem of the checks is an [`OutputError`] (exit 2) that names the option and the
//! path; a write that fails is a [`WriteError`] (exit 1).

use platoon_model::file_kind;
use std::fs::{File, OpenOptions};
use std::io::{Read, Write};
use std::os::unix::fs::{MetadataExt, OpenOptionsExt};
use std::path::{Component, Path, PathBuf};

/// Files larger than this are not read to tell whether platoon wrote them (its JSON and
/// Markdown files are far smaller).
const MAX_SNIFF_BYTES: u64 = 64 << 20;
/// A figure's text chunk is within its first bytes.
const FIGURE_SNIFF_BYTES: u64 = 4096;

/// What an output holds, to tell whether an existing file is one platoon wrote.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// An MCAP recording (`run --out`).
    Recording,
    /// The metrics JSON of `run --metrics-json`.
    Metrics,
    /// `compare.json`: an array of metrics JSON objects.
    CompareJson,
    /// `compare.md`.
    CompareMarkdown,
    /// The JSON of `bench --json`.
    BenchJson,
    /// `sweep.csv`: one line per run of `platoon sweep`.
    SweepCsv,
    /// `sweep.json`: the runs of `platoon sweep`.
    SweepJson,
    /// `summary.md` of `platoon sweep`.
    SweepMarkdown,
    /// A figure of `plot` or `compare`: a PNG with the text chunk `Software: platoon`, an
    /// SVG with the comment `<!-- Software: platoon -->` after its opening tag, or a PDF with
    /// `/Producer (platoon)`.
    Figure,
    /// The CSV beside a figure of `plot --csv` (its header row: `t_s,...`, or
    /// `vehicle,peak_abs_...` of the string-stability figure).
    FigureCsv,
    /// A topic's CSV of `export --csv` (its header row: `log_time_ns` and the fields).
    TopicCsv,
}

impl Kind {
    fn expected(self) -> &'static str {
        match self {
            Kind::Recording => "an MCAP recording",
            Kind::Metrics => "a metrics JSON",
            Kind::CompareJson => "a compare JSON",
            Kind::CompareMarkdown => "a compare table",
            Kind::BenchJson => "a bench JSON",
            Kind::SweepCsv => "a sweep CSV",
            Kind::SweepJson => "a sweep JSON",
            Kind::SweepMarkdown => "a sweep summary",
            Kind::Figure => "a figure",
            Kind::FigureCsv => "a figure CSV",
            Kind::TopicCsv => "a topic CSV",
        }
    }

    /// Whether `bytes` (the start of the file, or all of it for the text kinds) is what
    /// platoon writes for this kind.
    fn written_by_platoon(self, bytes: &[u8]) -> bool {
        let metrics = |v: &serde_json::Value| {
            ["controller", "mode", "steps", "e_xy_mae_cm", "details"]
                .iter()
                .all(|k| v.get(k).is_some())
        };
        let json = || serde_json::from_slice::<serde_json::Value>(bytes).ok();
        match self {
            Kind::Recording => bytes.starts_with(mcap::MAGIC),
            Kind::Metrics => json().is_some_and(|v| v.is_object() && metrics(&v)),
            Kind::CompareJson => json().is_some_and(|v| {
                v.as_array()
                    .is_some_and(|a| !a.is_empty() && a.iter().all(metrics))
            }),
            Kind::BenchJson => json().is_some_and(|v| {
                ["scenario", "dt", "duration"]
                    .iter()
                    .all(|k| v.get(k).is_some())
                    && v.get("rows").is_some_and(serde_json::Value::is_array)
            }),
            Kind::SweepCsv => bytes.starts_with(b"run,controller,seed,"),
            Kind::SweepJson => json().is_some_and(|v| {
                v.get("sweep").is_some_and(serde_json::Value::is_object)
                    && v.get("rows").is_some_and(serde_json::Value::is_array)
            }),
            Kind::SweepMarkdown => bytes.starts_with(b"Sweep of `"),
            Kind::Figure => {
                let has = |text: &[u8]| bytes.windows(text.len()).any(|w| w == text);
                let text = format!("Software\0{}", platoon_analysis::PNG_SOFTWARE);
                let svg = || {
                    let start = bytes.windows(4).position(|w| w == b"<svg");
                    let end = start.and_then(|i| bytes[i..].iter().position(|b| *b == b'>'));
                    match (start, end) {
                        (Some(i), Some(j)) => bytes[i + j + 1..]
                            .trim_ascii_start()
                            .starts_with(platoon_analysis::SVG_MARK.as_bytes()),
                        _ => false,
                    }
                };
                (bytes.starts_with(b"\x89PNG\r\n\x1a\n") && has(text.as_bytes()))
                    || (bytes.starts_with(b"%PDF-") && has(platoon_analysis::PDF_MARK.as_bytes()))
                    || svg()
            }
            Kind::FigureCsv => {
                let header = bytes.split(|b| *b == b'\n').next().unwrap_or_default();
                let header = header.strip_suffix(b"\r").unwrap_or(header);
                (header.starts_with(b"t_s,") || header.starts_with(b"vehicle,peak_abs_e_x_cm,"))
                    && header
                        .iter()
                        .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b"_,".contains(b))
            }
            Kind::TopicCsv => {
                let header = bytes.split(|b| *b == b'\n').next().unwrap_or_default();
                header == b"log_time_ns" || header.starts_with(b"log_time_ns,")
            }
            Kind::CompareMarkdown => std::str::from_utf8(bytes).is_ok_and(|t| {
                t.starts_with("Scenario `") && t.contains("\n| Method | e_xy MAE [cm] |")
            }),
        }
    }
}

/// One file a command is about to write.
#[derive(Debug, Clone)]
pub struct Output {
    /// How it was asked for, for messages: `--out`, `--metrics-json`, `the default --out`.
    pub option: String,
    pub path: PathBuf,
    pub kind: Kind,
}

impl Output {
    pub fn new(option: &str, path: &Path, kind: Kind) -> Output {
        Output {
            option: option.to_string(),
            path: path.to_path_buf(),
            kind,
        }
    }

    fn label(&self) -> String {
        format!("{} {}", self.option, self.path.display())
    }
}

/// Why an output cannot be written (bad input: exit 2, before anything runs).
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("{output}: it is the scenario file {input}; an output never replaces an input")]
    IsInput { output: String, input: String },
    #[error("{output}: it is also {other}; every output needs a file of its own")]
    SameAs { output: String, other: String },
    #[error("{output}: it is {what}; only regular files are replaced")]
    NotARegularFile { output: String, what: &'static str },
    #[error(
        "{output}: the file exists and is not {expected} written by platoon; pass --force to replace it"
    )]
    NotOurs {
        output: String,
        expected: &'static str,
    },
    #[error("{output}: cannot write there: {reason}")]
    Unwritable {
        output: String,
        #[source]
        reason: Unwritable,
    },
    #[error("{output}: another platoon command{holder} is writing it")]
    Busy { output: String, holder: String },
    #[error("{output}: expected a file name")]
    NoFileName { output: String },
}

/// Why the place of an output takes no file.
#[derive(Debug, thiserror::Error)]
pub enum Unwritable {
    /// The file or its directory could not be looked at.
    #[error(transparent)]
    Io(std::io::Error),
    #[error("{} is not a directory", .0.display())]
    NotADirectory(PathBuf),
    #[error("the directory {} does not exist", .0.display())]
    NoDirectory(PathBuf),
    #[error("{}: {source}", .dir.display())]
    Directory {
        dir: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("cannot create the directory: {0}")]
    CreateDirectory(#[source] std::io::Error),
    #[error("cannot create files in {}: {source}", .dir.display())]
    CreateFiles {
        dir: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("cannot lock {}: {source}", .path.display())]
    Lock {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

/// The outputs of a command, checked and locked; the locks are released (and their files
/// removed) when this drops, after the command has written everything.
#[derive(Debug)]
pub struct Claim {
    _locks: Vec<Lock>,
    replaced: Vec<String>,
}

impl Claim {
    /// One line per output that replaces an existing file, `replaced NAME (an earlier
    /// recording)`: the command says it once its outputs are written.
    pub fn replaced(&self) -> &[String] {
        &self.replaced
    }

    /// [`Claim::replaced`] as at most three lines: the first two and how many more.
    pub fn replaced_lines(&self) -> Vec<String> {
        let mut lines: Vec<String> = self.replaced.iter().take(2).cloned().collect();
        match self.replaced.len() {
            0..=2 => {}
            3 => lines.push(self.replaced[2].clone()),
            n => lines.push(format!("... and replaced {} more earlier files", n - 2)),
        }
        lines
    }
}

/// Checks `outputs` against the rules of the module docs and locks them. `inputs` are the
/// files the command reads. Nothing is written if this fails.
pub fn claim(inputs: &[&Path], outputs: &[Output], force: bool) -> Result<Claim, OutputError> {
    let inputs: Vec<(&Path, Identity)> =
        inputs.iter().map(|p| (*p, Identity::of_input(p))).collect();
    let mut seen: Vec<(&Output, Identity)> = Vec::new();
    let mut replaced = Vec::new();
    for out in outputs {
        let id = check(out)?;
        if let Some((input, _)) = inputs.iter().find(|(_, i)| i.same(&id)) {
            return Err(OutputError::IsInput {
                output: out.label(),
                input: input.display().to_string(),
            });
        }
        if let Some((other, _)) = seen.iter().find(|(_, i)| i.same(&id)) {
            return Err(OutputError::SameAs {
                output: out.label(),
                other: other.label(),
            });
        }
        if let Some(existing) = &id.existing {
            let ours = sniff(&out.path, out.kind);
            if !force && existing.len > 0 && !ours {
                return Err(OutputError::NotOurs {
                    output: out.label(),
                    expected: out.kind.expected(),
                });
            }
            if existing.len > 0 {
                let what = out.kind.expected();
                let what = what
                    .strip_prefix("an ")
                    .or_else(|| what.strip_prefix("a "))
                    .unwrap_or(what);
                replaced.push(if ours {
                    format!("replaced {} (an earlier {what})", out.path.display())
                } else {
                    format!(
                        "replaced {} (not {}; --force)",
                        out.path.display(),
                        out.kind.expected()
                    )
                });
            }
        }
        seen.push((out, id));
    }
    let mut locks = Vec::with_capacity(outputs.len());
    for out in outputs {
        locks.push(Lock::take(out)?);
    }
    Ok(Claim {
        _locks: locks,
        replaced,
    })
}

/// [`claim`] for files in the directory `dir` (`compare --out DIR`): `dir` may be missing (it is
/// created, with its parents, once every check passed) but not something other than a
/// directory.
pub fn claim_in_dir(
    option: &str,
    dir: &Path,
    files: &[(&str, Kind)],
    inputs: &[&Path],
    force: bool,
) -> Result<Claim, OutputError> {
    let label = format!("{option} {}", dir.display());
    let unwritable = |reason: Unwritable| OutputError::Unwritable {
        output: label.clone(),
        reason,
    };
    let outputs: Vec<Output> = files
        .iter()
        .map(|(name, kind)| Output::new(option, &dir.join(name), *kind))
        .collect();
    match std::fs::metadata(dir) {
        Ok(m) if m.is_dir() => return claim(inputs, &outputs, force),
        Ok(m) => {
            return Err(OutputError::NotARegularFile {
                output: label,
                what: file_kind(&m.file_type(), "a file, not a directory"),
            })
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(unwritable(Unwritable::Io(e))),
    }
    // The directory is new: nothing in it can be an input or an existing file.
    let mut ancestor = dir.parent();
    while let Some(a) = ancestor.filter(|a| !a.as_os_str().is_empty()) {
        match std::fs::metadata(a) {
            Ok(m) if m.is_dir() => break,
            Ok(_) => return Err(unwritable(Unwritable::NotADirectory(a.to_path_buf()))),
            Err(_) => ancestor = a.parent(),
        }
    }
    std::fs::create_dir_all(dir).map_err(|e| unwritable(Unwritable::CreateDirectory(e)))?;
    claim(inputs, &outputs, force).inspect_err(|_| {
        let _ = std::fs::remove_dir(dir);
    })
}

/// The default recording of a scenario named `name`, in the working directory: `NAME.mcap`, or
/// the first free of `NAME-1.mcap`, `NAME-2.mcap`, ... when that name is taken
/// ([`first_free`]): a default name never replaces an earlier recording (rosbag2, too, never
/// writes over an existing bag by default).
pub fn default_recording(name: &str) -> Result<PathBuf, OutputError> {
    let file = format!("{name}.mcap");
    let path = PathBuf::from(&file);
    let mut parts = path.components();
    let plain = matches!(parts.next(), Some(Component::Normal(_)))
        && parts.next().is_none()
        && !file.starts_with('.');
    if plain {
        Ok(first_free(Path::new(""), name, "mcap"))
    } else {
        Err(OutputError::NoFileName {
            output: format!(
                "the default --out {} (from the scenario name)",
                path.display()
            ),
        })
    }
}

/// The first of `DIR/STEM.EXT`, `DIR/STEM-1.EXT`, `DIR/STEM-2.EXT`, ... that nothing takes: no
/// entry of any kind at the name (a dangling symbolic link counts), at its first split part
/// `STEM_0.EXT` (a split recording has no file of the name itself) or at its lock `.NAME.lock`
/// (a command writing it right now).
pub fn first_free(dir: &Path, stem: &str, ext: &str) -> PathBuf {
    let taken = |p: &Path| std::fs::symlink_metadata(p).is_ok();
    let lock_of = |p: &Path| {
        let name = p.file_name().unwrap_or_default().to_string_lossy();
        dir.join(format!(".{name}.lock"))
    };
    (0u64..)
        .map(|k| match k {
            0 => dir.join(format!("{stem}.{ext}")),
            k => dir.join(format!("{stem}-{k}.{ext}")),
        })
        .find(|p| !taken(p) && !taken(&platoon_recording::part_path(p, 0)) && !taken(&lock_of(p)))
        .expect("some number is free")
}

pub use platoon_recording::temp_path;

/// A scratch directory of a command's own under the system's temporary directory
/// (`platoon-TAG-PID`), removed with everything in it when it drops: the recordings `bench`
/// and `check-agent` measure and throw away.
pub struct ScratchDir {
    pub path: PathBuf,
}

impl ScratchDir {
    pub fn new(tag: &str) -> Result<ScratchDir, WriteError> {
        let path = std::env::temp_dir().join(format!("platoon-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&path).map_err(|source| WriteError {
            path: path.clone(),
            source,
        })?;
        Ok(ScratchDir { path })
    }
}

impl Drop for ScratchDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.path);
    }
}

/// A file that could not be written.
#[derive(Debug, thiserror::Error)]
#[error("{}: cannot write: {source}", .path.display())]
pub struct WriteError {
    pub path: PathBuf,
    #[source]
    pub source: std::io::Error,
}

/// Writes `bytes` to `path` through a temporary file of its own in the same directory, so that a
/// reader never sees half a file (the output was checked and locked by [`claim`]).
pub fn write_atomically(path: &Path, bytes: impl AsRef<[u8]>) -> Result<(), WriteError> {
    let tmp = temp_path(path, "tmp");
    let written = File::options()
        .write(true)
        .create_new(true)
        .open(&tmp)
        .and_then(|mut f| f.write_all(bytes.as_ref()).and_then(|()| f.sync_all()))
        .and_then(|()| std::fs::rename(&tmp, path));
    written.map_err(|source| {
        let _ = std::fs::remove_file(&tmp);
        WriteError {
            path: path.to_path_buf(),
            source,
        }
    })
}

/// Where an output is, to tell whether two names are the same file.
#[derive(Debug)]
struct Identity {
    /// The absolute path, symbolic links of the directory resolved.
    path: PathBuf,
    existing: Option<Existing>,
}

#[derive(Debug)]
struct Existing {
    dev: u64,
    ino: u64,
    len: u64,
}

impl Identity {
    fn of_input(path: &Path) -> Identity {
        let resolved = std::fs::canonicalize(path)
            .or_else(|_| std::path::absolute(path))
            .unwrap_or_else(|_| path.to_path_buf());
        let existing = std::fs::metadata(path).ok().map(|m| Existing {
            dev: m.dev(),
            ino: m.ino(),
            len: m.len(),
        });
        Identity {
            path: resolved,
            existing,
        }
    }

    fn same(&self, other: &Identity) -> bool {
        if self.path == other.path {
            return true;
        }
        match (&self.existing, &other.existing) {
            (Some(a), Some(b)) => a.dev == b.dev && a.ino == b.ino,
            _ => false,
        }
    }
}

/// The directory of `path` (`.` for a bare file name).
fn dir_of(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// Checks one output on its own: a file name in an existing directory, and nothing there but
/// a regular file.
fn check(out: &Output) -> Result<Identity, OutputError> {
    let label = out.label();
    let name = out.path.file_name().filter(|_| {
        let s = out.path.as_os_str().as_encoded_bytes();
        !s.ends_with(b"/") && !s.ends_with(b"/.")
    });
    let Some(name) = name else {
        return Err(OutputError::NoFileName { output: label });
    };
    let dir = dir_of(&out.path);
    let unwritable = |reason: Unwritable| OutputError::Unwritable {
        output: label.clone(),
        reason,
    };
    let resolved_dir = match std::fs::metadata(dir) {
        Ok(m) if m.is_dir() => {
            std::fs::canonicalize(dir).map_err(|e| unwritable(Unwritable::Io(e)))?
        }
        Ok(_) => return Err(unwritable(Unwritable::NotADirectory(dir.to_path_buf()))),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(unwritable(Unwritable::NoDirectory(dir.to_path_buf())))
        }
        Err(source) => {
            return Err(unwritable(Unwritable::Directory {
                dir: dir.to_path_buf(),
                source,
            }))
        }
    };
    let existing = match std::fs::symlink_metadata(&out.path) {
        Ok(m) if m.file_type().is_file() => Some(Existing {
            dev: m.dev(),
            ino: m.ino(),
            len: m.len(),
        }),
        Ok(m) => {
            return Err(OutputError::NotARegularFile {
                output: label,
                what: file_kind(&m.file_type(), "not a regular file"),
            })
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
        Err(e) => return Err(unwritable(Unwritable::Io(e))),
    };
    Ok(Identity {
        path: resolved_dir.join(name),
        existing,
    })
}

/// Whether the regular file `path` holds what platoon writes as `kind`.
fn sniff(path: &Path, kind: Kind) -> bool {
    let Ok(file) = OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK | libc::O_NOFOLLOW)
        .open(path)
    else {
        return false;
    };
    let limit = match kind {
        Kind::Recording => mcap::MAGIC.len() as u64,
        // the text chunk comes before the image data, the SVG comment after the opening tag,
        // the PDF's info dictionary is its first object; a CSV's header row is its first line
        Kind::Figure | Kind::FigureCsv => FIGURE_SNIFF_BYTES,
        _ => MAX_SNIFF_BYTES,
    };
    let mut bytes = Vec::new();
    file.take(limit).read_to_end(&mut bytes).is_ok() && kind.written_by_platoon(&bytes)
}

/// An exclusive lock ([`File::try_lock`], a `flock` on Linux) of `.NAME.lock` beside an output,
/// held as long as the file is open; the file holds the holder's pid and is removed when the
/// lock is released.
#[derive(Debug)]
struct Lock {
    path: PathBuf,
    _file: File,
}

impl Lock {
    fn take(out: &Output) -> Result<Lock, OutputError> {
        let name = out
            .path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let dir = dir_of(&out.path);
        let path = dir.join(format!(".{name}.lock"));
        let unwritable = |reason: Unwritable| OutputError::Unwritable {
            output: out.label(),
            reason,
        };
        // A run that releases its lock removes the file: whoever locked that file meanwhile
        // holds a lock on nothing, sees the path gone or another file, and tries again.
        for _ in 0..16 {
            let file = OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .mode(0o644)
                .custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK)
                .open(&path)
                .map_err(|source| {
                    unwritable(Unwritable::CreateFiles {
                        dir: dir.to_path_buf(),
                        source,
                    })
                })?;
            match file.try_lock() {
                Ok(()) => {}
                Err(std::fs::TryLockError::WouldBlock) => {
                    let mut pid = String::new();
                    let _ = (&file).take(32).read_to_string(&mut pid);
                    let pid = pid.trim();
                    let holder = if pid.is_empty() {
                        String::new()
                    } else {
                        format!(" (pid {pid})")
                    };
                    return Err(OutputError::Busy {
                        output: out.label(),
                        holder,
                    });
                }
                Err(std::fs::TryLockError::Error(e)) => {
                    return Err(unwritable(Unwritable::Lock { path, source: e }));
                }
            }
            let locked = file.metadata().map_err(|e| unwritable(Unwritable::Io(e)))?;
            let current = std::fs::symlink_metadata(&path).ok();
            if current.is_some_and(|c| c.dev() == locked.dev() && c.ino() == locked.ino()) {
                let mut f = &file;
                let _ = f
                    .set_len(0)
                    .and_then(|()| writeln!(f, "{}", std::process::id()));
                return Ok(Lock { path, _file: file });
            }
        }
        Err(OutputError::Busy {
            output: out.label(),
            holder: String::new(),
        })
    }
}

impl Drop for Lock {
    fn drop(&mut self) {
        // removed while still locked; the descriptor closes (and unlocks) after this
        let _ = std::fs::remove_file(&self.path);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct TempDir(PathBuf);

    impl TempDir {
        fn new(tag: &str) -> TempDir {
            let p =
                std::env::temp_dir().join(format!("platoon-outputs-{tag}-{}", std::process::id()));
            let _ = std::fs::remove_dir_all(&p);
            std::fs::create_dir_all(&p).unwrap();
            TempDir(p)
        }
    }

    impl Drop for TempDir {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    #[test]
    fn written_by_platoon_is_told_by_content() {
        let mut mcap = mcap::MAGIC.to_vec();
        mcap.extend(b"rest");
        assert!(Kind::Recording.written_by_platoon(&mcap));
        assert!(!Kind::Recording.written_by_platoon(b"name = \"x\"\n"));
        let metrics =
            br#"{"controller":"c2","mode":"fused","steps":1,"e_xy_mae_cm":1.0,"details":{}}"#;
        assert!(Kind::Metrics.written_by_platoon(metrics));
        assert!(!Kind::Metrics.written_by_platoon(br#"{"controller":"c2"}"#));
        assert!(!Kind::Metrics.written_by_platoon(&mcap));
        let mut array = b"[".to_vec();
        array.extend(metrics);
        array.push(b']');
        assert!(Kind::CompareJson.written_by_platoon(&array));
        assert!(!Kind::CompareJson.written_by_platoon(b"[]"));
        assert!(Kind::BenchJson
            .written_by_platoon(br#"{"scenario":"s","dt":0.001,"duration":1,"rows":[]}"#));
        assert!(Kind::CompareMarkdown.written_by_platoon(
            b"Scenario `s` (1 followers), fused mode.\n\n| Method | e_xy MAE [cm] | paper |\n"
        ));
        assert!(!Kind::CompareMarkdown.written_by_platoon(b"# my notes\n"));
    }

    #[test]
    fn a_second_claim_on_the_same_output_is_busy_until_the_first_is_released() {
        let dir = TempDir::new("lock");
        let out = Output::new("--out", &dir.0.join("x.mcap"), Kind::Recording);
        let first = claim(&[], std::slice::from_ref(&out), false).unwrap();
        let lock_file = dir.0.join(".x.mcap.lock");
        assert_eq!(
            std::fs::read_to_string(&lock_file).unwrap().trim(),
            std::process::id().to_string()
        );
        // flock locks belong to the open file description: a second open in this process
        // conflicts like another process would
        let e = claim(&[], std::slice::from_ref(&out), false).unwrap_err();
        assert!(matches!(e, OutputError::Busy { .. }), "{e}");
        assert!(e.to_string().contains("x.mcap"), "{e}");
        drop(first);
        assert!(
            !lock_file.exists(),
            "the lock file is removed with the lock"
        );
        let again = claim(&[], std::slice::from_ref(&out), false).unwrap();
        drop(again);
    }

    #[test]
    fn temp_paths_are_unique_and_beside_the_output() {
        let p = Path::new("/some/dir/run.mcap");
        let (a, b) = (temp_path(p, "partial"), temp_path(p, "partial"));
        assert_ne!(a, b);
        assert_eq!(a.parent(), p.parent());
        let name = a.file_name().unwrap().to_string_lossy().into_owned();
        assert!(
            name.starts_with(&format!("run.mcap.{}-", std::process::id()))
                && name.ends_with(".partial"),
            "{name}"
        );
    }

    #[test]
    fn a_default_recording_name_is_a_plain_file_name() {
        for bad in ["../../evil", "/abs/name", "a/b", ".hidden", ""] {
            assert!(default_recording(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn a_default_name_never_takes_the_name_of_an_earlier_file_its_split_parts_or_a_lock() {
        let dir = TempDir::new("free");
        let d = dir.0.as_path();
        let free = || first_free(d, "run", "mcap");
        assert_eq!(free(), d.join("run.mcap"));
        std::fs::write(d.join("run.mcap"), b"earlier").unwrap();
        assert_eq!(free(), d.join("run-1.mcap"));
        // a split recording of run-1.mcap has no file of that name, only its parts
        std::fs::write(d.join("run-1_0.mcap"), b"part").unwrap();
        assert_eq!(free(), d.join("run-2.mcap"));
        // a command writing run-2.mcap right now
        std::fs::write(d.join(".run-2.mcap.lock"), b"").unwrap();
        assert_eq!(free(), d.join("run-3.mcap"));
        std::os::unix::fs::symlink(d.join("nowhere"), d.join("run-3.mcap")).unwrap();
        assert_eq!(free(), d.join("run-4.mcap"));
        assert_eq!(
            std::fs::read(d.join("run.mcap")).unwrap(),
            b"earlier",
            "looking for a name changes nothing"
        );
    }
}
