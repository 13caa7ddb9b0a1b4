//! The linear analysis of the sampled closed loop against the platoon's length (docs/studies.md,
//! "Long platoons"; `platoon::linear`): per length, the spectral radius of the Jacobian of the
//! whole string's one-step map (finite differences of the real code), the growth rate of its power
//! iteration, the transfer of a displacement from the tail to the front and back, and where
//! the dominant mode lives (the follower with its largest share, the share behind the middle,
//! the lateral share in the followers' body frames).
//!
//! ```text
//! cargo run --release --example string_eigen -- --followers 6,16,64 --yaw-rate 40 --at 3
//! cargo run --release --example string_eigen -- --followers 6,16,64 controller.q=0.5 \
//!   controller.observer.eta=3.0 controller.observer.eta_bar=3.0
//! ```
//!
//! Options: `--followers N,N,..` (default 6,8,10,12,14,16,24,32,48,64), `--at T` the time of
//! the linearisation [s] (default 3), `--yaw-rate W` the steady turn [deg/s] (default 40, the
//! curves of (40); 0 = straight), `--eigen-max N` eigenvalues only up to N followers (default
//! 16: the QR iteration's cost grows as n^3; `-` where it does not converge), `--horizon H` [s] of the growth and transfers
//! (default 20). Every other argument is a scenario override `key.path=value` on the built-in
//! paper-sim scenario (as `platoon run --set`).

use platoon::linear::analyse;
use platoon_model::{Scenario, ScenarioSource};

fn fail(msg: &str) -> ! {
    eprintln!("error: {msg}");
    std::process::exit(2);
}

fn value<T: std::str::FromStr>(flag: &str, v: Option<String>) -> T {
    let v = v.unwrap_or_else(|| fail(&format!("{flag} needs a value")));
    v.parse()
        .unwrap_or_else(|_| fail(&format!("{flag}: `{v}` is not a number")))
}

fn main() {
    let mut followers = vec![6, 8, 10, 12, 14, 16, 24, 32, 48, 64];
    let (mut at, mut yaw, mut eigen_max, mut horizon) = (3.0, 40.0, 16usize, 20.0);
    let mut sets = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--followers" => {
                let v: String = value("--followers", args.next());
                followers = v
                    .split(',')
                    .map(|n| value("--followers", Some(n.to_string())))
                    .collect();
            }
            "--at" => at = value("--at", args.next()),
            "--yaw-rate" => yaw = value("--yaw-rate", args.next()),
            "--eigen-max" => eigen_max = value("--eigen-max", args.next()),
            "--horizon" => horizon = value("--horizon", args.next()),
            _ if a.starts_with("--") => fail(&format!("unknown option {a}")),
            _ => sets.push(a),
        }
    }
    println!("linearised at t = {at} s on the steady turn at {yaw} deg/s; growth and transfers over {horizon} s");
    println!("followers  rho(eig)  rho(growth)  growth[1/s]  transient  rear->front x,y  front->rear x,y  mode: follower rear-half lateral");
    for n in followers {
        let mut all = sets.clone();
        all.push(format!("platoon.followers={n}"));
        let s = Scenario::resolve(ScenarioSource::BuiltIn, &all)
            .unwrap_or_else(|e| fail(&e.to_string()));
        let Some(r) = analyse(&s, at, yaw, n <= eigen_max, horizon) else {
            // the clean steady state itself does not hold (from its rounding errors)
            println!("{n:>9}  the clean steady turn diverges before t = {at} s: unstable");
            continue;
        };
        let eig = r
            .spectrum
            .map_or("-".to_string(), |s| format!("{:.6}", s.radius));
        println!(
            "{n:>9}  {eig:>8}  {:>11.6}  {:>11.4}  {:>9.3e}  {:.3e},{:.3e}  {:.3e},{:.3e}  {:>3} {:.2} {:.2}",
            r.growth_radius(s.time.dt),
            r.growth.rate,
            r.growth.peak,
            r.rear_to_front.0,
            r.rear_to_front.1,
            r.front_to_rear.0,
            r.front_to_rear.1,
            r.growth.mode.follower,
            r.growth.mode.rear_half,
            r.growth.mode.lateral,
        );
    }
}
