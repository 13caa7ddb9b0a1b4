//! The tables of a parameter sweep (`platoon sweep`): one row per run, written as CSV and JSON,
//! and the runs grouped over seeds into mean and standard deviation, written as Markdown.
//!
//! A row holds the values of the varied keys (as the TOML text they were given in), the
//! controller, the seed, whether the run diverged, and [`SWEEP_METRICS`]. A diverged run is
//! counted in its group's `diverged`, and left out of the group's means: its errors only say
//! how far it got before the limit.

use serde::Serialize;
use std::fmt::Write as _;

/// One metric of a sweep row.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SweepMetric {
    /// Its name: the CSV column, the JSON key, the PNG file stem.
    pub key: &'static str,
    /// For plot axes and table headers.
    pub label: &'static str,
}

/// The metrics of every run, in row order: the four numbers of eq. (41) over the whole run,
/// the same from t = 5 s on, then the largest path departure in the curve, the worst mesh
/// ratio, the largest gamma-hat of (17) and the smallest bumper-to-bumper gap.
pub const SWEEP_METRICS: [SweepMetric; 12] = [
    SweepMetric {
        key: "e_xy_mae_cm",
        label: "e_xy MAE (41) [cm]",
    },
    SweepMetric {
        key: "e_theta_mae_deg",
        label: "e_theta MAE (41) [deg]",
    },
    SweepMetric {
        key: "e_xy_rmse_cm",
        label: "e_xy RMSE (41) [cm]",
    },
    SweepMetric {
        key: "e_theta_rmse_deg",
        label: "e_theta RMSE (41) [deg]",
    },
    SweepMetric {
        key: "e_xy_mae_cm_from_5s",
        label: "e_xy MAE from 5 s [cm]",
    },
    SweepMetric {
        key: "e_theta_mae_deg_from_5s",
        label: "e_theta MAE from 5 s [deg]",
    },
    SweepMetric {
        key: "e_xy_rmse_cm_from_5s",
        label: "e_xy RMSE from 5 s [cm]",
    },
    SweepMetric {
        key: "e_theta_rmse_deg_from_5s",
        label: "e_theta RMSE from 5 s [deg]",
    },
    SweepMetric {
        key: "max_path_departure_cm",
        label: "max path departure [cm]",
    },
    SweepMetric {
        key: "worst_mesh_ratio",
        label: "worst mesh ratio",
    },
    SweepMetric {
        key: "max_gamma_hat",
        label: "max gamma-hat",
    },
    SweepMetric {
        key: "min_gap_m",
        label: "min gap [m]",
    },
];

/// How many of [`SWEEP_METRICS`] are plotted (the errors of (41), whole run and from 5 s).
pub const PLOTTED_METRICS: usize = 8;

/// One run of a sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepRow {
    /// Its index in the grid (the order of the CSV and JSON rows).
    pub run: usize,
    pub controller: String,
    pub seed: u64,
    /// The value of each varied key, as given (TOML text), in the order of [`Sweep::keys`].
    pub params: Vec<String>,
    pub diverged: bool,
    /// Simulated time at which it diverged [s].
    pub diverged_at_s: Option<f64>,
    /// How many vehicles failed in a way nobody scheduled (runs of processes: a program that
    /// crashed, exited or timed out; the platoon went on degraded); 0 in a fused run.
    pub unscheduled: usize,
    /// [`SWEEP_METRICS`], in that order (NaN where a metric has no value, e.g. the mesh ratio
    /// of a single follower).
    pub metrics: Vec<f64>,
    /// Wall-clock time of the run [s].
    pub wall_s: f64,
}

/// What decides a sweep's grid, so that the parts of one grid run apart (`--runs`, `--shard`)
/// can be told from parts of another before they are merged.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GridIdentity {
    /// The version of platoon that ran it.
    pub version: String,
    /// The `--vary` specs, as given.
    pub vary: Vec<String>,
    /// `--controllers` as given (empty: the scenario's method).
    pub controllers: Vec<String>,
    /// `--seeds` as given, if it was.
    pub seeds: Option<String>,
    /// The base scenario of every point, resolved (file, `--set`, options, `--fault`), as TOML.
    pub scenario_toml: String,
    /// The number of runs of the whole grid.
    pub runs: usize,
    /// FNV-1a (64 bits, hexadecimal) over every point's resolved scenario in grid order.
    pub fingerprint: String,
}

/// FNV-1a, 64 bits, of `parts` in order (each followed by a 0 byte), in hexadecimal.
pub fn fingerprint<'a>(parts: impl IntoIterator<Item = &'a str>) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for part in parts {
        for b in part.bytes().chain(std::iter::once(0)) {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    format!("{h:016x}")
}

/// A whole sweep: what was varied and every run.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    pub scenario: String,
    /// The varied keys, in grid order (the first is the x axis of the plots).
    pub keys: Vec<String>,
    pub controllers: Vec<String>,
    pub seeds: Vec<u64>,
    /// The faults added to every run (`--fault`).
    pub faults: Vec<String>,
    /// The grid the rows are of (none in a sweep made by hand).
    pub grid: Option<GridIdentity>,
    /// Which part of the grid this is (`--runs 0..5`, `--shard 1/4`); none for the whole.
    pub part: Option<String>,
    pub rows: Vec<SweepRow>,
}

/// Mean and sample standard deviation of a metric over the runs of a group that did not
/// diverge (NaN values left out).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Stat {
    pub mean: f64,
    /// The sample standard deviation (n - 1 in the denominator; 0 for one value).
    pub std: f64,
    /// How many values it is over.
    pub n: usize,
}

impl Stat {
    /// The statistics of `values` (NaN for the mean and the deviation when there is none).
    pub fn of(values: impl Iterator<Item = f64>) -> Stat {
        let v: Vec<f64> = values.filter(|x| !x.is_nan()).collect();
        let n = v.len();
        if n == 0 {
            return Stat {
                mean: f64::NAN,
                std: f64::NAN,
                n,
            };
        }
        let mean = v.iter().sum::<f64>() / n as f64;
        let std = if n > 1 {
            (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        } else {
            0.0
        };
        Stat { mean, std, n }
    }
}

/// The runs of one controller at one grid point, over the seeds.
#[derive(Debug, Clone, PartialEq)]
pub struct Group {
    pub controller: String,
    pub params: Vec<String>,
    pub runs: usize,
    pub diverged: usize,
    /// Per metric of [`SWEEP_METRICS`], over the runs that did not diverge.
    pub stats: Vec<Stat>,
}

/// A CSV field: quoted when it holds a comma, a quote or a line break.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// A number for the CSV and the tables: empty for NaN.
fn number(x: f64) -> String {
    if x.is_nan() {
        String::new()
    } else {
        format!("{x}")
    }
}

impl Sweep {
    /// One line per run:
    /// `run,controller,seed,<keys...>,diverged,diverged_at_s,unscheduled,<metrics...>,wall_s`.
    pub fn csv(&self) -> String {
        let mut s = String::new();
        let mut header = vec!["run".to_string(), "controller".into(), "seed".into()];
        header.extend(self.keys.iter().map(|k| csv_field(k)));
        header.extend([
            "diverged".into(),
            "diverged_at_s".into(),
            "unscheduled".into(),
        ]);
        header.extend(SWEEP_METRICS.iter().map(|m| m.key.to_string()));
        header.push("wall_s".into());
        let _ = writeln!(s, "{}", header.join(","));
        for r in &self.rows {
            let mut f = vec![
                r.run.to_string(),
                csv_field(&r.controller),
                r.seed.to_string(),
            ];
            f.extend(r.params.iter().map(|p| csv_field(p)));
            f.push(r.diverged.to_string());
            f.push(r.diverged_at_s.map(number).unwrap_or_default());
            f.push(r.unscheduled.to_string());
            f.extend(r.metrics.iter().map(|m| number(*m)));
            f.push(format!("{:.4}", r.wall_s));
            let _ = writeln!(s, "{}", f.join(","));
        }
        s
    }

    /// `{"sweep": {scenario, keys, controllers, seeds, faults, runs}, "rows": [...]}`, each row
    /// an object with `params` keyed by the varied keys and every metric by name (null for
    /// NaN).
    pub fn json(&self) -> String {
        use serde_json::{json, Map, Value};
        let num = |x: f64| {
            serde_json::Number::from_f64(x)
                .map(Value::Number)
                .unwrap_or(Value::Null)
        };
        let rows: Vec<Value> = self
            .rows
            .iter()
            .map(|r| {
                let mut o = Map::new();
                o.insert("run".into(), json!(r.run));
                o.insert("controller".into(), json!(r.controller));
                o.insert("seed".into(), json!(r.seed));
                let params: Map<String, Value> = self
                    .keys
                    .iter()
                    .zip(&r.params)
                    .map(|(k, v)| (k.clone(), json!(v)))
                    .collect();
                o.insert("params".into(), Value::Object(params));
                o.insert("diverged".into(), json!(r.diverged));
                o.insert(
                    "diverged_at_s".into(),
                    r.diverged_at_s.map_or(Value::Null, num),
                );
                o.insert("unscheduled".into(), json!(r.unscheduled));
                for (m, v) in SWEEP_METRICS.iter().zip(&r.metrics) {
                    o.insert(m.key.into(), num(*v));
                }
                o.insert("wall_s".into(), num(r.wall_s));
                Value::Object(o)
            })
            .collect();
        let mut sweep = json!({
            "scenario": self.scenario,
            "keys": self.keys,
            "controllers": self.controllers,
            "seeds": self.seeds,
            "faults": self.faults,
            "runs": self.rows.len(),
        });
        if let Some(g) = &self.grid {
            sweep["grid"] = json!({
                "version": g.version,
                "vary": g.vary,
                "controllers": g.controllers,
                "seeds": g.seeds,
                "runs": g.runs,
                "fingerprint": g.fingerprint,
                "scenario_toml": g.scenario_toml,
            });
        }
        if let Some(part) = &self.part {
            sweep["part"] = json!(part);
        }
        let doc = json!({ "sweep": sweep, "rows": rows });
        serde_json::to_string_pretty(&doc).expect("a sweep serializes") + "\n"
    }

    /// The runs grouped by (grid point, controller) over the seeds, in grid order.
    pub fn groups(&self) -> Vec<Group> {
        let mut order: Vec<(Vec<String>, String)> = Vec::new();
        for r in &self.rows {
            let key = (r.params.clone(), r.controller.clone());
            if !order.contains(&key) {
                order.push(key);
            }
        }
        order
            .into_iter()
            .map(|(params, controller)| {
                let runs: Vec<&SweepRow> = self
                    .rows
                    .iter()
                    .filter(|r| r.params == params && r.controller == controller)
                    .collect();
                let stats = (0..SWEEP_METRICS.len())
                    .map(|m| Stat::of(runs.iter().filter(|r| !r.diverged).map(|r| r.metrics[m])))
                    .collect();
                Group {
                    diverged: runs.iter().filter(|r| r.diverged).count(),
                    runs: runs.len(),
                    controller,
                    params,
                    stats,
                }
            })
            .collect()
    }

    /// The grouped runs as a Markdown table: mean +- standard deviation over the seeds of the
    /// runs that did not diverge, and how many diverged.
    pub fn summary_markdown(&self) -> String {
        let mut s = String::new();
        let seeds = match (self.seeds.first(), self.seeds.last()) {
            (Some(a), Some(b)) if a != b => format!("seeds {a}..{b}"),
            (Some(a), _) => format!("seed {a}"),
            _ => "no seed".into(),
        };
        let _ = writeln!(
            s,
            "Sweep of `{}`: {} runs ({}; {}), fused mode{}.\n",
            self.scenario,
            self.rows.len(),
            if self.keys.is_empty() {
                "no key varied".to_string()
            } else {
                format!("varied: {}", self.keys.join(", "))
            },
            seeds,
            if self.faults.is_empty() {
                String::new()
            } else {
                format!(", faults {}", self.faults.join("; "))
            }
        );
        let _ = writeln!(
            s,
            "Mean +- standard deviation over the seeds of the runs that did not diverge; diverged: how many of the runs did.\n"
        );
        let shown = [0usize, 1, 2, 3, 4, 5];
        let mut header = vec!["method".to_string()];
        header.extend(self.keys.iter().cloned());
        header.push("diverged".into());
        header.extend(shown.iter().map(|&m| SWEEP_METRICS[m].label.to_string()));
        let _ = writeln!(s, "| {} |", header.join(" | "));
        let aligns: Vec<&str> = std::iter::once("---")
            .chain(self.keys.iter().map(|_| "---"))
            .chain(std::iter::once("---:"))
            .chain(shown.iter().map(|_| "---:"))
            .collect();
        let _ = writeln!(s, "|{}|", aligns.join("|"));
        for g in self.groups() {
            let mut cells = vec![g.controller.clone()];
            cells.extend(g.params.iter().cloned());
            cells.push(format!("{}/{}", g.diverged, g.runs));
            for &m in &shown {
                let st = g.stats[m];
                cells.push(if st.n == 0 {
                    "-".into()
                } else if g.runs - g.diverged > 1 {
                    format!("{:.4} +- {:.4}", st.mean, st.std)
                } else {
                    format!("{:.4}", st.mean)
                });
            }
            let _ = writeln!(s, "| {} |", cells.join(" | "));
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(run: usize, controller: &str, seed: u64, x: &str, e: f64, diverged: bool) -> SweepRow {
        let mut metrics = vec![e; SWEEP_METRICS.len()];
        metrics[9] = f64::NAN;
        SweepRow {
            run,
            controller: controller.into(),
            seed,
            params: vec![x.into()],
            diverged,
            diverged_at_s: diverged.then_some(4.2),
            unscheduled: 0,
            metrics,
            wall_s: 0.1,
        }
    }

    fn sweep() -> Sweep {
        Sweep {
            scenario: "paper-sim".into(),
            keys: vec!["time.dt".into()],
            controllers: vec!["proposed".into(), "c2".into()],
            seeds: vec![1, 2, 3],
            faults: vec![],
            grid: None,
            part: None,
            rows: vec![
                row(0, "proposed", 1, "0.001", 2.0, false),
                row(1, "proposed", 2, "0.001", 4.0, false),
                row(2, "proposed", 3, "0.001", 6.0, false),
                row(3, "c2", 1, "0.001", 5.0, false),
                row(4, "c2", 2, "0.001", 1e9, true),
                row(5, "c2", 3, "0.001", 7.0, false),
            ],
        }
    }

    #[test]
    fn stat_is_the_mean_and_the_sample_standard_deviation() {
        let s = Stat::of([2.0, 4.0, 6.0].into_iter());
        assert_eq!((s.mean, s.std, s.n), (4.0, 2.0, 3));
        let one = Stat::of([3.5].into_iter());
        assert_eq!((one.mean, one.std, one.n), (3.5, 0.0, 1));
        let none = Stat::of([f64::NAN].into_iter());
        assert!(none.mean.is_nan() && none.n == 0);
    }

    #[test]
    fn groups_pool_the_seeds_and_leave_diverged_runs_out_of_the_means() {
        let g = sweep().groups();
        assert_eq!(g.len(), 2);
        assert_eq!(
            (g[0].controller.as_str(), g[0].runs, g[0].diverged),
            ("proposed", 3, 0)
        );
        assert_eq!(g[0].stats[0].mean, 4.0);
        assert_eq!(g[0].stats[0].std, 2.0);
        assert_eq!((g[1].runs, g[1].diverged), (3, 1));
        assert_eq!(g[1].stats[0].mean, 6.0);
        assert_eq!(g[1].stats[0].n, 2);
        // a metric without values (NaN) has no statistics
        assert_eq!(g[0].stats[9].n, 0);
    }

    #[test]
    fn csv_has_one_line_per_run_and_json_one_object_per_run() {
        let sw = sweep();
        let csv = sw.csv();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines.len(), 7);
        assert!(lines[0].starts_with(
            "run,controller,seed,time.dt,diverged,diverged_at_s,unscheduled,e_xy_mae_cm,"
        ));
        assert_eq!(lines[0].split(',').count(), lines[5].split(',').count());
        assert!(
            lines[5].starts_with("4,c2,2,0.001,true,4.2,0,1000000000,"),
            "{}",
            lines[5]
        );
        // NaN is an empty field
        assert!(lines[1].contains(",,"), "{}", lines[1]);
        let v: serde_json::Value = serde_json::from_str(&sw.json()).unwrap();
        assert_eq!(v["sweep"]["runs"], 6);
        let rows = v["rows"].as_array().unwrap();
        assert_eq!(rows.len(), 6);
        assert_eq!(rows[4]["params"]["time.dt"], "0.001");
        assert_eq!(rows[4]["diverged"], true);
        assert_eq!(rows[4]["unscheduled"], 0);
        assert_eq!(rows[0]["e_xy_mae_cm"], 2.0);
        assert!(rows[0]["worst_mesh_ratio"].is_null());
        assert_eq!(csv_field("a,b"), "\"a,b\"");
    }

    #[test]
    fn the_summary_table_says_mean_std_and_how_many_diverged() {
        let md = sweep().summary_markdown();
        assert!(md.starts_with("Sweep of `paper-sim`: 6 runs"), "{md}");
        assert!(
            md.contains("| proposed | 0.001 | 0/3 | 4.0000 +- 2.0000 |"),
            "{md}"
        );
        assert!(
            md.contains("| c2 | 0.001 | 1/3 | 6.0000 +- 1.4142 |"),
            "{md}"
        );
    }
}
