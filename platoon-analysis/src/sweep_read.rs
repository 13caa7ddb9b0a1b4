//! A sweep read back from its `sweep.json` ([`Sweep::json`]), to merge the parts of a grid that
//! ran apart (`platoon sweep merge`).

use crate::sweep_table::{GridIdentity, Sweep, SweepRow, SWEEP_METRICS};
use serde_json::Value;

/// Why a `sweep.json` could not be read back.
#[derive(Debug, thiserror::Error)]
pub enum SweepReadError {
    #[error("not JSON: {0}")]
    Json(#[from] serde_json::Error),
    #[error("key `{key}`: expected {expected}")]
    Key { key: String, expected: &'static str },
}

fn key(key: impl Into<String>, expected: &'static str) -> SweepReadError {
    SweepReadError::Key {
        key: key.into(),
        expected,
    }
}

fn string(v: &Value, at: &str) -> Result<String, SweepReadError> {
    v.as_str()
        .map(str::to_string)
        .ok_or_else(|| key(at, "a string"))
}

fn strings(v: &Value, at: &str) -> Result<Vec<String>, SweepReadError> {
    v.as_array()
        .ok_or_else(|| key(at, "an array of strings"))?
        .iter()
        .enumerate()
        .map(|(i, s)| string(s, &format!("{at}[{i}]")))
        .collect()
}

fn count(v: &Value, at: &str) -> Result<u64, SweepReadError> {
    v.as_u64().ok_or_else(|| key(at, "an integer >= 0"))
}

/// A number; `null` is NaN (JSON has no NaN: [`Sweep::json`] writes it as null).
fn number(v: &Value, at: &str) -> Result<f64, SweepReadError> {
    match v {
        Value::Null => Ok(f64::NAN),
        v => v.as_f64().ok_or_else(|| key(at, "a number or null")),
    }
}

impl GridIdentity {
    fn from_value(g: &Value) -> Result<GridIdentity, SweepReadError> {
        Ok(GridIdentity {
            version: string(&g["version"], "sweep.grid.version")?,
            vary: strings(&g["vary"], "sweep.grid.vary")?,
            controllers: strings(&g["controllers"], "sweep.grid.controllers")?,
            seeds: match &g["seeds"] {
                Value::Null => None,
                v => Some(string(v, "sweep.grid.seeds")?),
            },
            scenario_toml: string(&g["scenario_toml"], "sweep.grid.scenario_toml")?,
            runs: count(&g["runs"], "sweep.grid.runs")? as usize,
            fingerprint: string(&g["fingerprint"], "sweep.grid.fingerprint")?,
        })
    }
}

impl Sweep {
    /// The sweep that [`Sweep::json`] wrote as `text`: every value as it was, NaN from null.
    pub fn from_json(text: &str) -> Result<Sweep, SweepReadError> {
        let doc: Value = serde_json::from_str(text)?;
        let s = &doc["sweep"];
        if !s.is_object() {
            return Err(key("sweep", "an object"));
        }
        let keys = strings(&s["keys"], "sweep.keys")?;
        let seeds = s["seeds"]
            .as_array()
            .ok_or_else(|| key("sweep.seeds", "an array of seeds"))?
            .iter()
            .enumerate()
            .map(|(i, v)| count(v, &format!("sweep.seeds[{i}]")))
            .collect::<Result<_, _>>()?;
        let rows = doc["rows"]
            .as_array()
            .ok_or_else(|| key("rows", "an array of runs"))?
            .iter()
            .enumerate()
            .map(|(i, r)| row(r, &keys, &format!("rows[{i}]")))
            .collect::<Result<_, _>>()?;
        Ok(Sweep {
            scenario: string(&s["scenario"], "sweep.scenario")?,
            controllers: strings(&s["controllers"], "sweep.controllers")?,
            seeds,
            faults: strings(&s["faults"], "sweep.faults")?,
            grid: match &s["grid"] {
                Value::Null => None,
                g => Some(GridIdentity::from_value(g)?),
            },
            part: match &s["part"] {
                Value::Null => None,
                v => Some(string(v, "sweep.part")?),
            },
            keys,
            rows,
        })
    }
}

fn row(r: &Value, keys: &[String], at: &str) -> Result<SweepRow, SweepReadError> {
    let params = keys
        .iter()
        .map(|k| string(&r["params"][k], &format!("{at}.params.{k}")))
        .collect::<Result<_, _>>()?;
    let metrics = SWEEP_METRICS
        .iter()
        .map(|m| number(&r[m.key], &format!("{at}.{}", m.key)))
        .collect::<Result<_, _>>()?;
    Ok(SweepRow {
        run: count(&r["run"], &format!("{at}.run"))? as usize,
        controller: string(&r["controller"], &format!("{at}.controller"))?,
        seed: count(&r["seed"], &format!("{at}.seed"))?,
        params,
        diverged: r["diverged"]
            .as_bool()
            .ok_or_else(|| key(format!("{at}.diverged"), "true or false"))?,
        diverged_at_s: match &r["diverged_at_s"] {
            Value::Null => None,
            v => Some(number(v, &format!("{at}.diverged_at_s"))?),
        },
        // absent in the sweeps of earlier versions, which ran fused only
        unscheduled: match &r["unscheduled"] {
            Value::Null => 0,
            v => count(v, &format!("{at}.unscheduled"))? as usize,
        },
        metrics,
        wall_s: number(&r["wall_s"], &format!("{at}.wall_s"))?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sweep() -> Sweep {
        let rows = (0..4)
            .map(|i| SweepRow {
                run: i,
                controller: if i < 2 { "proposed" } else { "c3" }.into(),
                seed: 1 + (i as u64 % 2),
                params: vec![format!("0.00{i}"), "none".into()],
                diverged: i == 3,
                diverged_at_s: (i == 3).then_some(4.125),
                unscheduled: usize::from(i == 2),
                metrics: (0..SWEEP_METRICS.len())
                    .map(|m| match m {
                        9 => f64::NAN,
                        _ => 0.1 + (i * 100 + m) as f64 / 3.0,
                    })
                    .collect(),
                wall_s: 0.25 * i as f64,
            })
            .collect();
        Sweep {
            scenario: "paper-sim".into(),
            keys: vec!["v2v.delay".into(), "fault".into()],
            controllers: vec!["proposed".into(), "c3".into()],
            seeds: vec![1, 2],
            faults: vec!["kill:3@8".into()],
            grid: Some(GridIdentity {
                version: "0.1.0".into(),
                vary: vec!["v2v.delay=0:0.003:0.001".into(), "fault=none".into()],
                controllers: vec!["proposed".into(), "c3".into()],
                seeds: Some("1..2".into()),
                scenario_toml: "name = \"paper-sim\"\n".into(),
                runs: 4,
                fingerprint: crate::sweep_table::fingerprint(["a", "b"]),
            }),
            part: Some("--runs 0..3".into()),
            rows,
        }
    }

    /// NaN != NaN: compares the bits.
    fn bits(s: &Sweep) -> Vec<Vec<u64>> {
        s.rows
            .iter()
            .map(|r| r.metrics.iter().map(|m| m.to_bits()).collect())
            .collect()
    }

    #[test]
    fn a_sweep_read_back_from_its_json_is_the_sweep_every_number_exact() {
        let s = sweep();
        let back = Sweep::from_json(&s.json()).unwrap();
        assert_eq!(bits(&back), bits(&s));
        let strip = |s: &Sweep| {
            let mut s = s.clone();
            s.rows.iter_mut().for_each(|r| r.metrics.clear());
            s
        };
        assert_eq!(strip(&back), strip(&s));
        // and writes the same JSON and CSV again
        assert_eq!(back.json(), s.json());
        assert_eq!(back.csv(), s.csv());
    }

    #[test]
    fn a_bad_sweep_json_names_the_key() {
        let s = sweep().json();
        for (from, to, expected) in [
            (
                "\"seed\": 1",
                "\"seed\": -1",
                "key `rows[0].seed`: expected an integer >= 0",
            ),
            (
                "\"diverged\": true",
                "\"diverged\": 1",
                "key `rows[3].diverged`",
            ),
            (
                "\"fault\": \"none\"",
                "\"fault\": 0",
                "key `rows[0].params.fault`",
            ),
            ("\"runs\": 4,", "\"runs\": \"4\",", "key `sweep.grid.runs`"),
        ] {
            let text = s.replacen(from, to, 1);
            assert_ne!(text, s, "{from}");
            let e = Sweep::from_json(&text).unwrap_err().to_string();
            assert!(e.starts_with(expected), "{from}: {e}");
        }
        assert!(matches!(
            Sweep::from_json("{"),
            Err(SweepReadError::Json(_))
        ));
    }

    #[test]
    fn the_fingerprint_is_fnv_1a_of_the_parts_each_ended_by_a_zero_byte() {
        // FNV-1a 64 of the empty input is the offset basis; of "a\0" by hand
        assert_eq!(crate::sweep_table::fingerprint([]), "cbf29ce484222325");
        let mut h: u64 = 0xcbf29ce484222325;
        for b in [b'a', 0] {
            h = (h ^ b as u64).wrapping_mul(0x100000001b3);
        }
        assert_eq!(crate::sweep_table::fingerprint(["a"]), format!("{h:016x}"));
        // the parts' boundaries count
        assert_ne!(
            crate::sweep_table::fingerprint(["ab", "c"]),
            crate::sweep_table::fingerprint(["a", "bc"])
        );
    }
}
