//! Hostile files: seeded mutants of small recordings (bit flips, truncation, spliced and zeroed
//! ranges, record lengths and chunk contents rewritten) through every command that reads a
//! recording: `info`, `inspect`, `recover` and `plot` (the CLI has no replay command; `inspect`
//! and `plot` play the file back). Most mutants go through the commands in this process
//! (`platoon::execute`, fast), a good share through the real binary under an address-space
//! limit with a timeout. Each must end in exit status 0, 1 or 2, never an abort (a signal), a
//! panic (exit 101) or a hang, and every failure must name the file.
//!
//! Deterministic: a fixed list of seeds and a xorshift generator. `PLATOON_FUZZ_MUTANTS=N`
//! (with `--ignored`, see `scripts/fuzz-recordings.sh`) runs N more of each, from
//! `PLATOON_FUZZ_SEED`.

mod common;

use clap::Parser;
use common::TempDir;
use std::io::Read;
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::panic::AssertUnwindSafe;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};

#[path = "fuzz/mutate.rs"]
mod mutate;
use mutate::{Mutant, Rng};

/// Address space of a command under test (the binary's own needs are a few tens of MB).
const CHILD_MEMORY: u64 = 1 << 30;
/// Address space of this test process, for the commands run in it.
const TEST_MEMORY: u64 = 4 << 30;
/// A mutant that takes longer than this hangs (generous: the machine may be busy).
const HANG: Duration = Duration::from_secs(60);

/// The seed recordings: the corpus of `tests/fixtures/fuzz/` and a finished recording made
/// now (two steps, one follower: its summary is too big for the corpus).
fn seeds(dir: &TempDir) -> Vec<(String, Vec<u8>)> {
    let corpus = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures/fuzz");
    let mut seeds: Vec<(String, Vec<u8>)> = std::fs::read_dir(&corpus)
        .expect("tests/fixtures/fuzz")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "mcap"))
        .map(|p| {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            (name, std::fs::read(&p).unwrap())
        })
        .collect();
    seeds.sort();
    assert!(seeds.len() >= 2, "the corpus has {} files", seeds.len());
    let fresh = dir.path("finished.mcap");
    let o = common::platoon()
        .args([
            "run",
            "--mode",
            "fused",
            "--duration",
            "0.002",
            "--followers",
            "1",
        ])
        .args(["--quiet", "--force", "--out"])
        .arg(&fresh)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", common::stderr(&o));
    seeds.push(("finished.mcap".into(), std::fs::read(&fresh).unwrap()));
    seeds
}

/// The reading commands, as arguments after `platoon`, for the file `file`; `scratch` takes
/// their outputs.
fn commands(file: &Path, scratch: &Path, plot: bool) -> Vec<Vec<String>> {
    let f = file.display().to_string();
    let out = scratch.join("recovered.mcap").display().to_string();
    let mut c = vec![
        vec!["info".into(), f.clone()],
        vec!["info".into(), f.clone(), "--json".into()],
        vec!["inspect".into(), f.clone()],
        vec!["inspect".into(), f.clone(), "--json".into()],
        vec![
            "recover".into(),
            f.clone(),
            "--out".into(),
            out,
            "--force".into(),
        ],
    ];
    if plot {
        let dir = scratch.join("plots").display().to_string();
        c.push(vec![
            "plot".into(),
            f,
            "--out".into(),
            dir,
            "--force".into(),
            "--quiet".into(),
        ]);
    }
    c
}

/// What went wrong with one command on one mutant.
struct Finding {
    mutant: String,
    command: String,
    what: String,
}

/// Findings, with a copy of each mutant that had one under `target/tmp/fuzz-findings/`.
#[derive(Default)]
struct Findings {
    list: Vec<Finding>,
    runs: u64,
}

impl Findings {
    fn add(&mut self, m: &Mutant, bytes: &[u8], command: &[String], what: String) {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("fuzz-findings");
        let _ = std::fs::create_dir_all(&dir);
        let _ = std::fs::write(dir.join(format!("{}.mcap", m.name())), bytes);
        self.list.push(Finding {
            mutant: m.name(),
            command: command.join(" "),
            what,
        });
    }

    /// Mutants with a finding, and of those with an abort (signal) or a panic.
    fn counts(&self) -> (usize, usize, usize) {
        let mutants = |f: &dyn Fn(&Finding) -> bool| {
            let set: std::collections::BTreeSet<&str> = self
                .list
                .iter()
                .filter(|x| f(x))
                .map(|x| x.mutant.as_str())
                .collect();
            set.len()
        };
        (
            mutants(&|_| true),
            mutants(&|f| f.what.starts_with("killed by signal")),
            mutants(&|f| f.what.starts_with("panicked")),
        )
    }

    fn assert_none(&self, how: &str) {
        let (bad, aborts, panics) = self.counts();
        eprintln!(
            "{how}: {} command runs; mutants with a finding: {bad} ({aborts} aborted, {panics} panicked)",
            self.runs
        );
        let shown: Vec<String> = self
            .list
            .iter()
            .take(20)
            .map(|f| format!("  {}: platoon {}: {}", f.mutant, f.command, f.what))
            .collect();
        assert!(
            self.list.is_empty(),
            "{} of {} {how} runs went wrong (mutants kept in target/tmp/fuzz-findings/):\n{}",
            self.list.len(),
            self.runs,
            shown.join("\n")
        );
    }
}

/// Runs `platoon ARGS` as a process under [`CHILD_MEMORY`] and [`HANG`]; the exit status and
/// stderr, or what went wrong.
fn run_binary(args: &[String], stderr_file: &Path) -> Result<(i32, String), String> {
    let err = std::fs::File::create(stderr_file).unwrap();
    let mut cmd = common::platoon();
    cmd.args(args)
        .env_remove("RUST_BACKTRACE")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(err);
    // SAFETY: setrlimit is async-signal-safe; nothing else runs between fork and exec.
    unsafe {
        cmd.pre_exec(|| {
            let lim = libc::rlimit {
                rlim_cur: CHILD_MEMORY,
                rlim_max: CHILD_MEMORY,
            };
            if libc::setrlimit(libc::RLIMIT_AS, &lim) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    let mut child = cmd.spawn().expect("spawn platoon");
    let start = Instant::now();
    let mut nap = Duration::from_micros(200);
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if start.elapsed() > HANG {
            let _ = child.kill();
            let _ = child.wait();
            return Err(format!("hangs: no exit within {HANG:?}"));
        }
        std::thread::sleep(nap);
        nap = (nap * 2).min(Duration::from_millis(10));
    };
    let mut text = String::new();
    let _ = std::fs::File::open(stderr_file)
        .unwrap()
        .read_to_string(&mut text);
    match (status.code(), status.signal()) {
        (Some(code), _) => Ok((code, text)),
        (None, Some(sig)) => Err(format!("killed by signal {sig}: {}", last_lines(&text))),
        _ => Err(format!("ended as {status:?}")),
    }
}

/// The gist of stderr: a panic's or an abort's message, else the last lines.
fn last_lines(text: &str) -> String {
    let lines: Vec<&str> = text.lines().collect();
    if let Some(i) = lines
        .iter()
        .position(|l| l.contains("panicked at") || l.contains("memory allocation of"))
    {
        return lines[i..(i + 2).min(lines.len())].join(" | ");
    }
    lines[lines.len().saturating_sub(3)..].join(" | ")
}

/// Checks one command's ending: status 0, 1 or 2, and a failure that names the file.
fn judge(file: &Path, code: i32, message: &str) -> Option<String> {
    if code == 101 {
        return Some(format!("panicked: {}", last_lines(message)));
    }
    if !(0..=2).contains(&code) {
        return Some(format!("exit status {code}: {}", last_lines(message)));
    }
    let name = file.display().to_string();
    if code != 0 && !message.contains(&name) {
        return Some(format!(
            "exit {code} without naming the file: {}",
            last_lines(message)
        ));
    }
    None
}

/// Limits this process's address space to [`TEST_MEMORY`] (once): an allocation of a length
/// read from a mutant then fails (and aborts the test) instead of succeeding lazily.
fn limit_own_memory() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let lim = libc::rlimit {
            rlim_cur: TEST_MEMORY,
            rlim_max: libc::RLIM_INFINITY,
        };
        // SAFETY: plain system call on a valid struct.
        assert_eq!(unsafe { libc::setrlimit(libc::RLIMIT_AS, &lim) }, 0);
    });
}

/// Runs `platoon ARGS` in this process, stdout to /dev/null; the exit status and message.
fn run_in_process(args: &[String]) -> Result<(i32, String), String> {
    let cli = platoon::Cli::try_parse_from(
        std::iter::once("platoon".to_string()).chain(args.iter().cloned()),
    )
    .map_err(|e| format!("arguments: {e}"))?;
    let null = std::fs::File::options()
        .write(true)
        .open("/dev/null")
        .unwrap();
    use std::os::fd::AsRawFd;
    // SAFETY: dup/dup2 of open descriptors; stdout is restored below.
    let saved = unsafe { libc::dup(1) };
    unsafe { libc::dup2(null.as_raw_fd(), 1) };
    let r = std::panic::catch_unwind(AssertUnwindSafe(|| platoon::execute(cli)));
    unsafe {
        libc::dup2(saved, 1);
        libc::close(saved);
    }
    match r {
        Ok(Ok(())) => Ok((0, String::new())),
        Ok(Err(e)) => Ok((e.exit_code(), e.to_string())),
        Err(p) => {
            let msg = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            Ok((101, msg))
        }
    }
}

/// Makes `count` mutants from `rng` over `seeds` and runs every reading command on each,
/// through the binary or in this process; plot on every `plot_every`-th.
fn fuzz(
    seeds: &[(String, Vec<u8>)],
    rng: &mut Rng,
    count: u64,
    binary: bool,
    plot_every: u64,
) -> Findings {
    let dir = TempDir::new(if binary { "fuzz-bin" } else { "fuzz-lib" });
    let scratch = dir.path("out");
    std::fs::create_dir_all(&scratch).unwrap();
    let file = dir.path("mutant.mcap");
    let stderr = dir.path("stderr.txt");
    let mut findings = Findings::default();
    for i in 0..count {
        let (seed_name, seed) = &seeds[(i % seeds.len() as u64) as usize];
        let m = Mutant::make(seed_name, seed, rng);
        std::fs::write(&file, &m.bytes).unwrap();
        for args in commands(&file, &scratch, i % plot_every == 0) {
            findings.runs += 1;
            let ran = if binary {
                run_binary(&args, &stderr)
            } else {
                run_in_process(&args)
            };
            let verdict = match ran {
                Ok((code, message)) => judge(&file, code, &message),
                Err(what) => Some(what),
            };
            if let Some(what) = verdict {
                findings.add(&m, &m.bytes, &args, what);
            }
        }
    }
    findings
}

fn seed_from_env(default: u64) -> u64 {
    std::env::var("PLATOON_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

#[test]
fn mutated_recordings_never_abort_panic_or_hang_in_the_reading_commands() {
    limit_own_memory();
    let dir = TempDir::new("fuzz-seeds");
    let seeds = seeds(&dir);
    // 1,200 mutants in this process (plot on every 40th) ...
    let mut rng = Rng::new(0x5eed_0001);
    let f = fuzz(&seeds, &mut rng, 1200, false, 40);
    f.assert_none("in-process");
    // ... and 240 through the binary under a memory limit (plot on every 12th).
    let mut rng = Rng::new(0x5eed_0002);
    let f = fuzz(&seeds, &mut rng, 240, true, 12);
    f.assert_none("binary");
}

/// The long form: `PLATOON_FUZZ_MUTANTS=N` mutants through the binary, and as many in this
/// process (`PLATOON_FUZZ_IN_PROCESS=M` for another number, 0 for none).
#[test]
#[ignore = "long: scripts/fuzz-recordings.sh N"]
fn many_mutated_recordings_never_abort_panic_or_hang() {
    limit_own_memory();
    let var = |name: &str| std::env::var(name).ok().and_then(|s| s.parse::<u64>().ok());
    let count = var("PLATOON_FUZZ_MUTANTS").unwrap_or(10_000);
    let in_process = var("PLATOON_FUZZ_IN_PROCESS").unwrap_or(count);
    let dir = TempDir::new("fuzz-long-seeds");
    let seeds = seeds(&dir);
    let mut rng = Rng::new(seed_from_env(0x1234_5678));
    let started = Instant::now();
    let lib = fuzz(&seeds, &mut rng, in_process, false, 50);
    let bin = fuzz(&seeds, &mut rng, count, true, 25);
    eprintln!(
        "{} mutants, {} in-process and {} binary command runs, {:.0} s",
        in_process + count,
        lib.runs,
        bin.runs,
        started.elapsed().as_secs_f64()
    );
    lib.assert_none("in-process");
    bin.assert_none("binary");
}

#[test]
fn the_mutator_is_deterministic_and_makes_every_kind() {
    let seed: Vec<u8> = common_seed();
    let mut a = Rng::new(7);
    let mut b = Rng::new(7);
    let mut kinds = std::collections::BTreeSet::new();
    for _ in 0..200 {
        let x = Mutant::make("s", &seed, &mut a);
        let y = Mutant::make("s", &seed, &mut b);
        assert_eq!((x.name(), &x.bytes), (y.name(), &y.bytes));
        kinds.insert(x.kind);
    }
    assert_eq!(kinds.len(), mutate::KINDS, "{kinds:?}");
}

/// The smallest corpus file.
fn common_seed() -> Vec<u8> {
    let corpus = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures/fuzz");
    let mut files: Vec<PathBuf> = std::fs::read_dir(corpus)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    std::fs::read(&files[0]).unwrap()
}
