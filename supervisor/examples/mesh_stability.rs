//! Mesh stability from runs (docs/studies.md, "Long platoons"; `platoon::mesh`): for each source
//! vehicle, the response of the string to that vehicle's disturbances alone (two fused runs,
//! with and without, the same noise), its largest error ratios going away from the source
//! ahead and behind (behind: H_i of (38)); with `--forcing`, each follower's peak errors over
//! the disturbance window of one run with every follower disturbed, beside the peak of the
//! delta of (7) that drives it.
//!
//! ```text
//! cargo run --release --example mesh_stability -- --sources 1,8,16 platoon.followers=16 \
//!   controller.q=0.0 controller.observer.eta=3.0 controller.observer.eta_bar=3.0
//! cargo run --release --example mesh_stability -- --forcing platoon.followers=32
//! ```
//!
//! Every other argument is a scenario override `key.path=value` (as `platoon run --set`) on
//! the built-in paper-sim scenario, or on `--scenario FILE` (read on top of it, as `platoon
//! run FILE`: a mixed platoon's `[[vehicles]]`). `--sources` takes vehicle ids or `all` (default: 1, the
//! middle one and the tail); `--peaks` also prints each follower's peak response per source.

use platoon::mesh::{self, Direction};
use platoon_model::{Scenario, ScenarioSource};

fn main() {
    let mut sets = Vec::new();
    let mut sources: Option<String> = None;
    let mut forcing = false;
    let mut peaks = false;
    let mut source = ScenarioSource::BuiltIn;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--sources" => sources = args.next(),
            "--forcing" => forcing = true,
            "--peaks" => peaks = true,
            "--scenario" => {
                source = ScenarioSource::File(args.next().unwrap_or_default().into());
            }
            _ => sets.push(a),
        }
    }
    let s = match Scenario::resolve(source, &sets) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    };
    let n = s.platoon.followers;
    if forcing {
        let (rows, end) = mesh::forcing(&s);
        println!("{end:?}");
        println!("follower peak|e_x| peak|e_y| [cm] ratio_x ratio_y | peak|delta_x| peak|delta_y| [cm/s] ratio_x ratio_y");
        for (i, r) in rows.iter().enumerate() {
            let ratio = |p: usize, of: fn(&mesh::ForcingRow) -> [f64; 2]| {
                rows.get(i + 1)
                    .map_or(f64::NAN, |next| of(next)[p] / of(r)[p])
            };
            println!(
                "{:>3} {:>8.3} {:>8.3} {:>6.3} {:>6.3} | {:>8.3} {:>8.3} {:>6.3} {:>6.3}",
                i + 1,
                100.0 * r.error[0],
                100.0 * r.error[1],
                ratio(0, |r| r.error),
                ratio(1, |r| r.error),
                100.0 * r.delta[0],
                100.0 * r.delta[1],
                ratio(0, |r| r.delta),
                ratio(1, |r| r.delta),
            );
        }
        return;
    }
    let sources: Vec<usize> = match sources.as_deref() {
        None => vec![1, n.div_ceil(2), n],
        Some("all") => (1..=n).collect(),
        Some(list) => match list.split(',').map(str::parse).collect() {
            Ok(v) => v,
            Err(e) => {
                eprintln!("error: --sources {list}: expected vehicle ids or `all` ({e})");
                std::process::exit(2);
            }
        },
    };
    let runs = match mesh::propagations(&s, &sources) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    };
    let show = |r: Option<f64>| r.map_or("-".to_string(), |r| format!("{r:.3}"));
    println!(
        "source forced_x forced_y [cm] gain_x gain_y ahead_x ahead_y behind_x behind_y mesh_stable"
    );
    for p in &runs {
        if peaks {
            for (i, v) in p.peaks.iter().enumerate() {
                println!("  {:>3} {:>9.4} {:>9.4}", i + 1, 100.0 * v[0], 100.0 * v[1]);
            }
        }
        let f = p.forced();
        let g = p.gain();
        let a = p.worst_ratio(Direction::Ahead);
        let b = p.worst_ratio(Direction::Behind);
        println!(
            "{:>3} {:>8.3} {:>8.3} {:>6.3} {:>6.3} {:>6} {:>6} {:>6} {:>6} {}{}",
            p.source,
            100.0 * f[0],
            100.0 * f[1],
            g[0],
            g[1],
            show(a[0]),
            show(a[1]),
            show(b[0]),
            show(b[1]),
            p.mesh_stable(),
            if p.held() { "" } else { " (diverged)" },
        );
    }
}
