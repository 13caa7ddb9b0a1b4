//! Parts of a sweep's grid run apart: `--list` prints the grid with each point's run number,
//! `--runs A..B` and `--shard I/N` run a part of it, and `platoon sweep merge` joins the parts'
//! `sweep.json` files into the files one whole sweep writes.
//!
//! A part knows the grid it belongs to ([`GridIdentity`]: the version, the `--vary` specs, the
//! controllers and seeds asked for, the resolved base scenario, the number of runs and a
//! fingerprint of every point's resolved scenario); parts of different grids are refused,
//! naming what differs, and so is a set of parts that misses a run or has one twice.

use super::grid::{Job, MAX_RUNS};
use crate::console::out;
use crate::error::{CliError, SelectionError, SweepMergeError};
use platoon_analysis::sweep_table::{fingerprint, GridIdentity, Sweep, SweepRow};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Which runs of the grid a sweep runs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Selection {
    /// Every run.
    All,
    /// Runs `first..=last`.
    Runs { first: usize, last: usize },
    /// Every run `r` with `r % count == index`.
    Shard { index: usize, count: usize },
}

impl Selection {
    /// `--runs A..B` (both included) or `--runs A`, `--shard I/N` (I from 0 to N - 1), for a
    /// grid of `runs` runs.
    pub fn parse(
        runs: Option<&str>,
        shard: Option<&str>,
        total: usize,
    ) -> Result<Selection, SelectionError> {
        let number = |option: &'static str, spec: &str, part: &str, text: &str| {
            text.trim().parse::<usize>().map_err(|_| SelectionError {
                option,
                spec: spec.to_string(),
                message: format!(
                    "{part}: expected a whole number >= 0, got `{}`",
                    text.trim()
                ),
            })
        };
        let refuse = |option: &'static str, spec: &str, message: String| SelectionError {
            option,
            spec: spec.to_string(),
            message,
        };
        match (runs, shard) {
            (Some(spec), _) => {
                let (a, b) = match spec.split_once("..") {
                    Some((a, b)) => (a, b.trim_start_matches('=')),
                    None => (spec, spec),
                };
                let first = number("--runs", spec, "A", a)?;
                let last = number("--runs", spec, "B", b)?;
                if last < first {
                    return Err(refuse(
                        "--runs",
                        spec,
                        format!("B: expected a run >= A ({first}), got {last}"),
                    ));
                }
                if last >= total {
                    return Err(refuse(
                        "--runs",
                        spec,
                        format!(
                            "B: the grid has runs 0 to {} (`--list` prints them), got {last}",
                            total.saturating_sub(1)
                        ),
                    ));
                }
                Ok(Selection::Runs { first, last })
            }
            (None, Some(spec)) => {
                let (i, n) = spec
                    .split_once('/')
                    .ok_or_else(|| refuse("--shard", spec, "expected `I/N`, e.g. `0/4`".into()))?;
                let index = number("--shard", spec, "I", i)?;
                let count = number("--shard", spec, "N", n)?;
                if count == 0 || count > MAX_RUNS {
                    return Err(refuse(
                        "--shard",
                        spec,
                        format!("N: expected 1 to {MAX_RUNS} shards, got {count}"),
                    ));
                }
                if index >= count {
                    return Err(refuse(
                        "--shard",
                        spec,
                        format!(
                            "I: expected a shard 0 to {} of {count}, got {index}",
                            count - 1
                        ),
                    ));
                }
                Ok(Selection::Shard { index, count })
            }
            (None, None) => Ok(Selection::All),
        }
    }

    /// True when run `r` is selected.
    pub fn has(&self, r: usize) -> bool {
        match *self {
            Selection::All => true,
            Selection::Runs { first, last } => (first..=last).contains(&r),
            Selection::Shard { index, count } => r % count == index,
        }
    }

    /// How a part names itself in its `sweep.json` (`part`); none for the whole grid.
    pub fn describe(&self) -> Option<String> {
        match *self {
            Selection::All => None,
            Selection::Runs { first, last } => Some(format!("--runs {first}..{last}")),
            Selection::Shard { index, count } => Some(format!("--shard {index}/{count}")),
        }
    }
}

/// The identity of the grid `jobs`, asked for with `vary`, `controllers` and `seeds`.
pub fn grid_identity(
    base_toml: String,
    vary: &[String],
    controllers: Vec<String>,
    seeds: Option<String>,
    jobs: &[Job],
) -> GridIdentity {
    let points: Vec<String> = jobs.iter().map(|j| j.scenario.to_toml()).collect();
    GridIdentity {
        version: env!("CARGO_PKG_VERSION").to_string(),
        vary: vary.to_vec(),
        controllers,
        seeds,
        scenario_toml: base_toml,
        runs: jobs.len(),
        fingerprint: fingerprint(points.iter().map(String::as_str)),
    }
}

/// `--list`: the grid, one line per run (tab-separated: run, controller, seed, the varied
/// keys), on standard output.
pub fn list(jobs: &[Job], keys: &[String]) -> Result<(), CliError> {
    let mut s = String::new();
    let mut header = vec!["run", "controller", "seed"];
    header.extend(keys.iter().map(String::as_str));
    let _ = writeln!(s, "{}", header.join("\t"));
    for (r, job) in jobs.iter().enumerate() {
        let mut cells = vec![
            r.to_string(),
            job.scenario.controller.kind.name().to_string(),
            job.scenario.seed.to_string(),
        ];
        cells.extend(job.params.iter().cloned());
        let _ = writeln!(s, "{}", cells.join("\t"));
    }
    out(&s).map_err(CliError::Stdout)
}

/// The first thing two grids differ in, in words.
fn difference(a: &GridIdentity, b: &GridIdentity) -> Option<String> {
    let differ = |what: &str, x: String, y: String| format!("{what} {x} against {y}");
    if a.version != b.version {
        return Some(differ(
            "platoon version",
            a.version.clone(),
            b.version.clone(),
        ));
    }
    let given = |v: &[String], sep: &str| {
        if v.is_empty() {
            "(none)".to_string()
        } else {
            format!("`{}`", v.join(sep))
        }
    };
    if a.vary != b.vary {
        return Some(differ("--vary", given(&a.vary, " "), given(&b.vary, " ")));
    }
    if a.controllers != b.controllers {
        return Some(differ(
            "--controllers",
            given(&a.controllers, ","),
            given(&b.controllers, ","),
        ));
    }
    if a.seeds != b.seeds {
        let seeds = |s: &Option<String>| given(s.as_slice(), "");
        return Some(differ("--seeds", seeds(&a.seeds), seeds(&b.seeds)));
    }
    if a.scenario_toml != b.scenario_toml {
        let line = a
            .scenario_toml
            .lines()
            .zip(b.scenario_toml.lines())
            .find(|(x, y)| x != y)
            .map_or_else(
                || "one has more lines".to_string(),
                |(x, y)| format!("`{x}` against `{y}`"),
            );
        return Some(format!("the scenarios differ: {line}"));
    }
    if a.runs != b.runs {
        return Some(differ(
            "the number of runs",
            a.runs.to_string(),
            b.runs.to_string(),
        ));
    }
    if a.fingerprint != b.fingerprint {
        return Some(differ(
            "the points' scenarios (fingerprint)",
            a.fingerprint.clone(),
            b.fingerprint.clone(),
        ));
    }
    None
}

/// The whole sweep from the `sweep.json` of each part in `dirs`: the same grid, every run
/// once. `assemble` makes the sweep of the rows as one whole sweep run would.
pub fn merge(
    dirs: &[PathBuf],
    assemble: impl FnOnce(&Sweep, Vec<SweepRow>) -> Sweep,
) -> Result<Sweep, SweepMergeError> {
    let mut parts: Vec<(PathBuf, Sweep, GridIdentity)> = Vec::new();
    for dir in dirs {
        let path = dir.join("sweep.json");
        let text = std::fs::read_to_string(&path).map_err(|source| SweepMergeError::Read {
            path: path.clone(),
            source,
        })?;
        let sweep = Sweep::from_json(&text).map_err(|source| SweepMergeError::Parse {
            path: path.clone(),
            source,
        })?;
        let grid = sweep
            .grid
            .clone()
            .ok_or_else(|| SweepMergeError::NoGrid { path: path.clone() })?;
        if let Some((first, _, g)) = parts.first() {
            if let Some(what) = difference(g, &grid) {
                return Err(SweepMergeError::OtherGrid {
                    first: first.clone(),
                    other: path,
                    what,
                });
            }
        }
        parts.push((path, sweep, grid));
    }
    let runs = parts.first().map_or(0, |p| p.2.runs);
    let mut rows: Vec<Option<(SweepRow, &Path)>> = vec![None; runs];
    for (path, sweep, _) in &parts {
        for row in &sweep.rows {
            let slot = rows
                .get_mut(row.run)
                .ok_or_else(|| SweepMergeError::NotInGrid {
                    path: path.clone(),
                    run: row.run,
                    runs,
                })?;
            if let Some((_, first)) = slot {
                return Err(SweepMergeError::Twice {
                    run: row.run,
                    first: first.to_path_buf(),
                    other: path.clone(),
                });
            }
            *slot = Some((row.clone(), path));
        }
    }
    let missing: Vec<usize> = (0..runs).filter(|&r| rows[r].is_none()).collect();
    if !missing.is_empty() {
        return Err(SweepMergeError::Missing { missing, runs });
    }
    let rows = rows.into_iter().flatten().map(|(r, _)| r).collect();
    Ok(assemble(&parts[0].1, rows))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_and_shards_select_a_closed_range_or_every_nth_run() {
        let s = Selection::parse(Some("2..4"), None, 10).unwrap();
        assert_eq!((0..10).filter(|&r| s.has(r)).collect::<Vec<_>>(), [2, 3, 4]);
        assert_eq!(
            Selection::parse(Some("7"), None, 10).unwrap(),
            Selection::Runs { first: 7, last: 7 }
        );
        let s = Selection::parse(None, Some("1/4"), 10).unwrap();
        assert_eq!((0..10).filter(|&r| s.has(r)).collect::<Vec<_>>(), [1, 5, 9]);
        // the shards of a grid are disjoint and cover it
        for r in 0..10 {
            let holders = (0..4)
                .filter(|&i| Selection::Shard { index: i, count: 4 }.has(r))
                .count();
            assert_eq!(holders, 1, "run {r}");
        }
        assert_eq!(Selection::parse(None, None, 10).unwrap(), Selection::All);
        for (runs, shard, expected) in [
            (
                Some("4..2"),
                None,
                "--runs `4..2`: B: expected a run >= A (4), got 2",
            ),
            (
                Some("0..10"),
                None,
                "--runs `0..10`: B: the grid has runs 0 to 9",
            ),
            (
                Some("a..2"),
                None,
                "--runs `a..2`: A: expected a whole number",
            ),
            (
                None,
                Some("4/4"),
                "--shard `4/4`: I: expected a shard 0 to 3 of 4, got 4",
            ),
            (None, Some("0/0"), "--shard `0/0`: N: expected 1 to"),
            (None, Some("3"), "--shard `3`: expected `I/N`"),
        ] {
            let e = Selection::parse(runs, shard, 10).unwrap_err().to_string();
            assert!(e.starts_with(expected), "{e}");
        }
    }

    fn identity() -> GridIdentity {
        GridIdentity {
            version: "0.1.0".into(),
            vary: vec!["time.dt=0.001,0.002".into()],
            controllers: vec![],
            seeds: Some("1..2".into()),
            scenario_toml: "name = \"a\"\nseed = 1\n".into(),
            runs: 4,
            fingerprint: "00".into(),
        }
    }

    #[test]
    fn two_grids_differ_in_the_first_thing_named() {
        let a = identity();
        assert_eq!(difference(&a, &a), None);
        let mut b = a.clone();
        b.scenario_toml = "name = \"a\"\nseed = 2\n".into();
        assert_eq!(
            difference(&a, &b).unwrap(),
            "the scenarios differ: `seed = 1` against `seed = 2`"
        );
        b.seeds = None;
        assert!(difference(&a, &b).unwrap().starts_with("--seeds"));
        b.vary.clear();
        assert!(difference(&a, &b).unwrap().starts_with("--vary"));
        let mut c = a.clone();
        c.fingerprint = "01".into();
        assert!(difference(&a, &c).unwrap().contains("fingerprint"));
    }
}
