//! The string-stability picture of one fused run, as text: per follower, the peak |e_x|,
//! |e_y| [cm], |e_theta| [deg] of (3) over the whole run and the peak |v_i - v_0(0)| [m/s],
//! printed for every follower (docs/studies.md, "Long platoons").
//!
//! ```text
//! cargo run --release --example string_peaks -- platoon.followers=64 controller.q=0.0
//! ```
//!
//! Every argument is a scenario override `key.path=value` (as `platoon run --set`) on the
//! built-in paper-sim scenario.

use platoon_model::{Scenario, ScenarioSource};

fn main() {
    let sets: Vec<String> = std::env::args().skip(1).collect();
    let s = match Scenario::resolve(ScenarioSource::BuiltIn, &sets) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    };
    let v0 = s.leader.speed;
    let mut peak = vec![[0.0f64; 4]; s.platoon.followers];
    let end = platoon::run_fused_with(&s, |view| {
        for (i, e) in view.truth.errors.iter().enumerate() {
            let p = &mut peak[i];
            p[0] = p[0].max(e.e_x.abs());
            p[1] = p[1].max(e.e_y.abs());
            p[2] = p[2].max(e.e_theta.abs());
            p[3] = p[3].max((view.truth.vehicles[i + 1].v - v0).abs());
        }
    });
    println!("{end:?}");
    println!("follower peak|e_x|[cm] peak|e_y|[cm] peak|e_theta|[deg] peak|v-v0|[m/s]");
    for (i, p) in peak.iter().enumerate() {
        println!(
            "{:>3} {:>10.3} {:>10.3} {:>10.3} {:>8.3}",
            i + 1,
            100.0 * p[0],
            100.0 * p[1],
            p[2].to_degrees(),
            p[3]
        );
    }
}
