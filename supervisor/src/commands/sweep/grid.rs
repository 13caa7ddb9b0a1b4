//! The grid of a sweep: `--vary` specs and `--seeds` parsed, and every point resolved and
//! validated, in grid order.

use crate::args::{add_fault_specs, FaultSpecError, ScenarioArgs};
use crate::error::CliError;
use platoon_model::{ControllerKind, Override, Scenario, ScenarioError};

/// The most runs one sweep may have.
pub const MAX_RUNS: usize = 100_000;
/// The most values one `--vary` range may have.
const MAX_VALUES: usize = 10_000;
/// The pseudo-key of `--vary` that varies a fault added to the run.
pub const FAULT_KEY: &str = "fault";
/// The pseudo-keys of `--vary` that switch a part of the scenario off (`off`) or leave it as
/// the scenario has it (`on`): `noise=on,off` (off: every ratio and sigma of `[noise]` 0),
/// `disturbances=on,off` (off: `disturbances = []`). With the key, what `off` overrides.
pub const SWITCH_KEYS: [(&str, &[&str]); 2] = [
    (
        "noise",
        &[
            "noise.velocity_ratio=0.0",
            "noise.omega_ratio=0.0",
            "noise.relative_position_sigma=0.0",
            "noise.relative_heading_sigma=0.0",
        ],
    ),
    ("disturbances", &["disturbances=[]"]),
];

/// What `off` of a switch key overrides; `None` for any other key.
fn switch_of(key: &str) -> Option<&'static [&'static str]> {
    SWITCH_KEYS.iter().find(|(k, _)| *k == key).map(|(_, o)| *o)
}

/// One `--vary`: a key and its values (TOML text).
#[derive(Debug, Clone, PartialEq)]
pub struct Vary {
    pub spec: String,
    pub key: String,
    pub values: Vec<String>,
}

pub(super) fn bad(spec: &str, message: String) -> CliError {
    CliError::Scenario(ScenarioError::Override {
        origin: format!("--vary `{spec}`"),
        message,
    })
}

/// A number of a range, with its text (to tell integers from floats).
fn range_number(spec: &str, part: &str, text: &str) -> Result<f64, CliError> {
    let v: f64 = text.trim().parse().map_err(|_| {
        bad(
            spec,
            format!("{part}: expected a number, got `{}`", text.trim()),
        )
    })?;
    if !v.is_finite() {
        return Err(bad(
            spec,
            format!("{part}: expected a finite number, got `{}`", text.trim()),
        ));
    }
    Ok(v)
}

/// `START + i STEP` written plainly: rounded to 12 significant digits, so that 0.1 + 2 * 0.1
/// is `0.3`.
fn range_value(start: f64, step: f64, i: usize) -> String {
    let v = start + i as f64 * step;
    if v == 0.0 {
        return "0.0".into();
    }
    let scale = 10f64.powi(11 - v.abs().max(1e-300).log10().floor() as i32);
    let r = (v * scale).round() / scale;
    let s = format!("{r:?}");
    if s == "-0.0" {
        "0.0".into()
    } else {
        s
    }
}

/// Parses `KEY=V1,V2,...`, `KEY=START:STOP:STEP` or `fault=SPEC;SPEC;...`.
pub fn parse_vary(spec: &str) -> Result<Vary, CliError> {
    let (key, rest) = spec.split_once('=').ok_or_else(|| {
        bad(
            spec,
            "expected `KEY=V1,V2,...` or `KEY=START:STOP:STEP`".into(),
        )
    })?;
    let key = key.trim();
    if key.is_empty() || key.split('.').any(str::is_empty) {
        return Err(bad(
            spec,
            format!("KEY: expected a dotted key path such as `time.dt`, got `{key}`"),
        ));
    }
    if rest.trim().is_empty() {
        return Err(bad(spec, "VALUES: expected at least one value".into()));
    }
    let values: Vec<String> = if key == FAULT_KEY {
        rest.split(';').map(|v| v.trim().to_string()).collect()
    } else if rest.contains(':') && !rest.contains(',') {
        let parts: Vec<&str> = rest.split(':').collect();
        if parts.len() != 3 {
            return Err(bad(
                spec,
                format!(
                    "expected a range START:STOP:STEP, got {} parts in `{rest}`",
                    parts.len()
                ),
            ));
        }
        let start = range_number(spec, "START", parts[0])?;
        let stop = range_number(spec, "STOP", parts[1])?;
        let step = range_number(spec, "STEP", parts[2])?;
        if step <= 0.0 {
            return Err(bad(
                spec,
                format!("STEP: expected a number > 0, got `{}`", parts[2].trim()),
            ));
        }
        if stop < start {
            return Err(bad(
                spec,
                format!(
                    "STOP: expected a number >= START ({}), got `{}`",
                    parts[0].trim(),
                    parts[1].trim()
                ),
            ));
        }
        let count = ((stop - start) / step * (1.0 + 1e-12) + 1e-9).floor() + 1.0;
        if count > MAX_VALUES as f64 {
            return Err(bad(
                spec,
                format!(
                    "STEP: the range has {count:.0} values, more than the limit of {MAX_VALUES}"
                ),
            ));
        }
        let integers = parts.iter().all(|p| p.trim().parse::<i64>().is_ok());
        (0..count as usize)
            .map(|i| {
                if integers {
                    format!("{}", start as i64 + i as i64 * step as i64)
                } else {
                    range_value(start, step, i)
                }
            })
            .collect()
    } else {
        rest.split(',').map(|v| v.trim().to_string()).collect()
    };
    if let Some(i) = values.iter().position(String::is_empty) {
        return Err(bad(spec, format!("VALUES: value {} is empty", i + 1)));
    }
    if switch_of(key).is_some() {
        if let Some(v) = values.iter().find(|v| !matches!(v.as_str(), "on" | "off")) {
            return Err(bad(
                spec,
                format!("VALUES: `{key}` is switched `on` or `off`, got `{v}`"),
            ));
        }
    }
    Ok(Vary {
        spec: spec.to_string(),
        key: key.to_string(),
        values,
    })
}

/// Parses `--seeds A..B` (both included) or `--seeds A`.
pub fn parse_seeds(spec: &str) -> Result<Vec<u64>, CliError> {
    let err = |message: String| {
        CliError::Scenario(ScenarioError::Override {
            origin: format!("--seeds `{spec}`"),
            message,
        })
    };
    let seed = |part: &str, s: &str| {
        platoon_model::parse_seed(s).ok_or_else(|| {
            err(format!(
                "{part}: expected a seed in 0..=18446744073709551615, got `{}`",
                s.trim()
            ))
        })
    };
    let (a, b) = match spec.split_once("..") {
        Some((a, b)) => (seed("A", a)?, seed("B", b.trim_start_matches('='))?),
        None => {
            let a = seed("A", spec)?;
            (a, a)
        }
    };
    if b < a {
        return Err(err(format!("B: expected a seed >= A ({a}), got {b}")));
    }
    if b - a >= MAX_RUNS as u64 {
        return Err(err(format!(
            "the range has {} seeds, more than the limit of {MAX_RUNS} runs",
            u128::from(b - a) + 1
        )));
    }
    Ok((a..=b).collect())
}

/// One run of the grid.
#[derive(Debug, Clone)]
pub struct Job {
    pub params: Vec<String>,
    pub scenario: Scenario,
}

/// Every point of the grid, resolved and validated, in grid order (varied keys outermost,
/// then the controllers, then the seeds).
pub fn build_grid(
    base: &ScenarioArgs,
    varies: &[Vary],
    controllers: &[ControllerKind],
    seeds: Option<&[u64]>,
) -> Result<Vec<Job>, CliError> {
    let points: usize = varies.iter().map(|v| v.values.len()).product();
    let per_point = controllers.len().max(1) * seeds.map_or(1, <[u64]>::len);
    let total = points.saturating_mul(per_point);
    if total > MAX_RUNS {
        return Err(CliError::Scenario(ScenarioError::Override {
            origin: "--vary".into(),
            message: format!("the grid has {total} runs, more than the limit of {MAX_RUNS}"),
        }));
    }
    let mut jobs = Vec::with_capacity(total);
    let mut index = vec![0usize; varies.len()];
    for _ in 0..points {
        let params: Vec<String> = varies
            .iter()
            .zip(&index)
            .map(|(v, &i)| v.values[i].clone())
            .collect();
        let mut overrides: Vec<Override> = Vec::new();
        for (v, value) in varies.iter().zip(&params) {
            let origin = format!("--vary `{}` (value {value})", v.spec);
            match switch_of(&v.key) {
                _ if v.key == FAULT_KEY => {}
                Some(off) if value == "off" => overrides.extend(off.iter().map(|spec| Override {
                    origin: origin.clone(),
                    spec: (*spec).to_string(),
                })),
                Some(_) => {}
                None => overrides.push(Override {
                    origin,
                    spec: format!("{}={value}", v.key),
                }),
            }
        }
        let mut scenario = base.resolve_with(&overrides)?;
        for (v, value) in varies.iter().zip(&params) {
            if v.key != FAULT_KEY || value == "none" {
                continue;
            }
            add_fault_specs(&mut scenario, &[value]).map_err(|e| {
                let message = match e {
                    FaultSpecError::Parse { message, .. } => message,
                    FaultSpecError::Invalid { field, message, .. } => format!("{field}: {message}"),
                };
                bad(&v.spec, format!("fault `{value}`: {message}"))
            })?;
        }
        let kinds: Vec<ControllerKind> = if controllers.is_empty() {
            vec![scenario.controller.kind]
        } else {
            controllers.to_vec()
        };
        let seed_list: Vec<u64> = seeds.map_or_else(|| vec![scenario.seed], <[u64]>::to_vec);
        for &kind in &kinds {
            for &seed in &seed_list {
                let mut s = scenario.clone();
                s.controller.kind = kind;
                s.seed = seed;
                jobs.push(Job {
                    params: params.clone(),
                    scenario: s,
                });
            }
        }
        // the next point: the last key fastest
        for k in (0..varies.len()).rev() {
            index[k] += 1;
            if index[k] < varies[k].values.len() {
                break;
            }
            index[k] = 0;
        }
    }
    Ok(jobs)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn values(spec: &str) -> Vec<String> {
        parse_vary(spec).unwrap().values
    }

    #[test]
    fn ranges_include_the_stop_and_print_plain_numbers() {
        assert_eq!(
            values("v2v.delay=0:0.04:0.01"),
            ["0.0", "0.01", "0.02", "0.03", "0.04"]
        );
        assert_eq!(values("x=0.1:0.3:0.1"), ["0.1", "0.2", "0.3"]);
        assert_eq!(values("platoon.followers=1:7:3"), ["1", "4", "7"]);
        assert_eq!(values("x=0:0.5:0.05").len(), 11);
        assert_eq!(
            values("time.dt=0.001,0.002, 0.005"),
            ["0.001", "0.002", "0.005"]
        );
        assert_eq!(values("controller.kind=c2"), ["c2"]);
        let f = parse_vary("fault=none;v2v:3@5+2,loss=0.3").unwrap();
        assert_eq!((f.key.as_str(), f.values.len()), ("fault", 2));
    }

    #[test]
    fn noise_and_disturbances_switched_off_zero_every_noise_and_leave_no_disturbance() {
        let base = ScenarioArgs::default();
        let varies = [
            parse_vary("noise=on,off").unwrap(),
            parse_vary("disturbances=off,on").unwrap(),
        ];
        let jobs = build_grid(&base, &varies, &[], None).unwrap();
        let paper = base.resolve_with(&[]).unwrap();
        assert!(paper.noise.velocity_ratio > 0.0 && !paper.disturbances.is_empty());
        let params: Vec<_> = jobs.iter().map(|j| j.params.join(" ")).collect();
        assert_eq!(params, ["on off", "on on", "off off", "off on"]);
        for j in &jobs {
            let n = &j.scenario.noise;
            let noise = [
                n.velocity_ratio,
                n.omega_ratio,
                n.relative_position_sigma,
                n.relative_heading_sigma,
            ];
            if j.params[0] == "on" {
                assert_eq!(*n, paper.noise);
            } else {
                assert_eq!(noise, [0.0; 4]);
            }
            if j.params[1] == "on" {
                assert_eq!(j.scenario.disturbances, paper.disturbances);
            } else {
                assert!(j.scenario.disturbances.is_empty());
            }
            // nothing else moves
            let mut same = j.scenario.clone();
            same.noise = paper.noise.clone();
            same.disturbances = paper.disturbances.clone();
            assert_eq!(same, paper);
        }
        let e = parse_vary("noise=on,0").unwrap_err().to_string();
        assert!(
            e.contains("`noise` is switched `on` or `off`, got `0`"),
            "{e}"
        );
    }

    #[test]
    fn a_bad_vary_names_the_part_that_is_wrong() {
        for (spec, part) in [
            ("time.dt", "KEY=V1,V2"),
            ("=1,2", "KEY"),
            ("time..dt=1", "KEY"),
            ("time.dt=", "VALUES"),
            ("time.dt=1,,2", "VALUES: value 2"),
            ("time.dt=a:2:1", "START"),
            ("time.dt=0:b:1", "STOP"),
            ("time.dt=0:1:0", "STEP"),
            ("time.dt=0:1:-1", "STEP"),
            ("time.dt=2:1:1", "STOP"),
            ("time.dt=0:1", "START:STOP:STEP"),
            ("time.dt=0:1e9:1", "STEP: the range has"),
        ] {
            let e = parse_vary(spec).unwrap_err();
            assert_eq!(e.exit_code(), 2);
            let msg = e.to_string();
            assert!(msg.starts_with(&format!("--vary `{spec}`")), "{msg}");
            assert!(msg.contains(part), "{spec}: {msg}");
        }
    }

    #[test]
    fn seeds_are_a_closed_range_or_one_seed() {
        assert_eq!(parse_seeds("1..3").unwrap(), [1, 2, 3]);
        assert_eq!(parse_seeds("1..=2").unwrap(), [1, 2]);
        assert_eq!(parse_seeds("7").unwrap(), [7]);
        for (spec, part) in [
            ("3..1", "B: expected a seed >= A"),
            ("x..2", "A:"),
            ("1..y", "B:"),
        ] {
            let msg = parse_seeds(spec).unwrap_err().to_string();
            assert!(
                msg.starts_with(&format!("--seeds `{spec}`")) && msg.contains(part),
                "{msg}"
            );
        }
        assert!(parse_seeds("0..18446744073709551615").is_err());
    }
}
