//! `platoon bench --remote VEHICLE`: the scenario with one vehicle's agent over Zenoh on
//! loopback TCP (a bridge in the run, `platoon agent` as a separate process), lockstep and in
//! real time, side by side with the all-local run.

use crate::error::CliError;
use crate::measure::{process_run, rate, Stat};
use crate::runtime::{Pacing, ProcessOutcome};
use platoon_model::Scenario;
use serde::Serialize;

/// The remote row of the bench.
#[derive(Debug, Clone, Serialize)]
pub struct RemoteBench {
    pub followers: usize,
    /// The vehicle whose agent is remote.
    pub vehicle: usize,
    pub repeats: usize,
    pub steps: u64,
    /// Lockstep, unrecorded, vehicle `vehicle` over Zenoh.
    pub lockstep_steps_per_s: Stat,
    /// The same run with every agent local, alternating with the remote one.
    pub local_lockstep_steps_per_s: Stat,
    /// The link's round trip in the lockstep runs (a step's sample out of the bridge to its
    /// control back), p50 and p99 per run [us].
    pub lockstep_round_trip_p50_us: Stat,
    pub lockstep_round_trip_p99_us: Stat,
    /// Real time (the bench's `--realtime` seconds), unrecorded.
    pub realtime: Option<RemoteRealtime>,
}

/// Real-time runs with the vehicle remote and all local.
#[derive(Debug, Clone, Serialize)]
pub struct RemoteRealtime {
    pub duration_s: f64,
    /// Missed deadlines over control slots (steps x vehicles).
    pub miss_rate: Stat,
    /// Missed deadlines per run.
    pub misses: Stat,
    pub local_miss_rate: Stat,
    pub local_misses: Stat,
    /// Missed deadlines of the remote vehicle alone per run, and of the same vehicle all local.
    pub vehicle_misses: Stat,
    pub local_vehicle_misses: Stat,
    /// The link's round trip in the real-time runs, p50 and p99 per run [us].
    pub round_trip_p50_us: Stat,
    pub round_trip_p99_us: Stat,
}

/// The round trip of `vehicle`'s link in `o` (its first link; p50, p99) [us].
fn round_trip(o: &ProcessOutcome, vehicle: usize) -> (f64, f64) {
    o.metrics
        .link_round_trip
        .iter()
        .find(|l| l.vehicle as usize == vehicle)
        .map_or((f64::NAN, f64::NAN), |l| (l.p50_us, l.p99_us))
}

/// The missed deadlines of `vehicle` in `o`.
fn misses_of(o: &ProcessOutcome, vehicle: usize) -> f64 {
    o.metrics
        .deadline_misses_by_vehicle
        .get(vehicle)
        .copied()
        .unwrap_or(0) as f64
}

/// A loopback port nobody listens on now.
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map_or(7447, |a| a.port())
}

/// `s` with `vehicle` remote on a free loopback port, and its `platoon agent` process.
fn with_remote_agent(
    s: &Scenario,
    vehicle: usize,
    pacing: Pacing,
) -> Result<ProcessOutcome, CliError> {
    let mut remote = s.clone();
    remote.remote.vehicles = vec![vehicle];
    remote.remote.listen = format!("tcp/127.0.0.1:{}", free_port());
    let exe = std::env::current_exe().map_err(|source| {
        CliError::Runtime(crate::runtime::RuntimeError::Spawn {
            what: "platoon agent".into(),
            source,
        })
    })?;
    let mut cmd = std::process::Command::new(exe);
    cmd.args([
        "agent",
        "--vehicle",
        &vehicle.to_string(),
        "--zenoh-connect",
        &remote.remote.listen,
    ])
    .stdin(std::process::Stdio::null())
    .stdout(std::process::Stdio::null())
    .stderr(std::process::Stdio::null());
    // SAFETY: prctl is async-signal-safe; the agent dies with the bench.
    unsafe {
        std::os::unix::process::CommandExt::pre_exec(&mut cmd, || {
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL);
            Ok(())
        });
    }
    let mut agent = cmd.spawn().map_err(|source| {
        CliError::Runtime(crate::runtime::RuntimeError::Spawn {
            what: "platoon agent".into(),
            source,
        })
    })?;
    let out = process_run(&remote, pacing, None, false);
    let _ = agent.kill();
    let _ = agent.wait();
    out
}

/// The remote row: `base` with `vehicle` remote and all local, `repeats` times each,
/// alternating; real time for `realtime_s` seconds (0: not).
pub fn remote_bench(
    base: &Scenario,
    vehicle: usize,
    repeats: usize,
    realtime_s: f64,
) -> Result<RemoteBench, CliError> {
    let (mut remote, mut local, mut trips) = (vec![], vec![], vec![]);
    for _ in 0..repeats {
        let o = with_remote_agent(base, vehicle, Pacing::Lockstep)?;
        remote.push(rate(&o));
        trips.push(round_trip(&o, vehicle));
        local.push(rate(&process_run(base, Pacing::Lockstep, None, false)?));
    }
    let p50s = |t: &[(f64, f64)]| Stat::of(&t.iter().map(|t| t.0).collect::<Vec<_>>());
    let p99s = |t: &[(f64, f64)]| Stat::of(&t.iter().map(|t| t.1).collect::<Vec<_>>());
    let realtime = if realtime_s > 0.0 {
        let mut s = base.clone();
        s.time.duration = (realtime_s / s.time.dt).round() * s.time.dt;
        let slots = (s.time.steps() * (s.platoon.followers as u64 + 1)) as f64;
        let (mut r, mut l, mut rv, mut lv, mut rt_trips) = (vec![], vec![], vec![], vec![], vec![]);
        for _ in 0..repeats {
            let o = with_remote_agent(&s, vehicle, Pacing::Realtime)?;
            r.push(o.metrics.deadline_misses as f64);
            rv.push(misses_of(&o, vehicle));
            rt_trips.push(round_trip(&o, vehicle));
            let o = process_run(&s, Pacing::Realtime, None, false)?;
            l.push(o.metrics.deadline_misses as f64);
            lv.push(misses_of(&o, vehicle));
        }
        let rate_of = |v: &[f64]| Stat::of(&v.iter().map(|m| m / slots).collect::<Vec<_>>());
        Some(RemoteRealtime {
            duration_s: s.time.duration,
            miss_rate: rate_of(&r),
            misses: Stat::of(&r),
            local_miss_rate: rate_of(&l),
            local_misses: Stat::of(&l),
            vehicle_misses: Stat::of(&rv),
            local_vehicle_misses: Stat::of(&lv),
            round_trip_p50_us: p50s(&rt_trips),
            round_trip_p99_us: p99s(&rt_trips),
        })
    } else {
        None
    };
    let b = RemoteBench {
        followers: base.platoon.followers,
        vehicle,
        repeats,
        steps: base.time.steps(),
        lockstep_steps_per_s: Stat::of(&remote),
        local_lockstep_steps_per_s: Stat::of(&local),
        lockstep_round_trip_p50_us: p50s(&trips),
        lockstep_round_trip_p99_us: p99s(&trips),
        realtime,
    };
    crate::console::note!("{}", markdown(&b).trim());
    Ok(b)
}

/// The remote row as a sentence of the bench's report.
pub fn markdown(b: &RemoteBench) -> String {
    let range =
        |st: &Stat, d: usize| format!("{:.d$} [{:.d$}-{:.d$}]", st.median, st.min, st.max, d = d);
    let mut s = format!(
        "\nVehicle {} over Zenoh (loopback TCP, `platoon agent` as its own process), {} followers, lockstep unrecorded, {} repetitions: {} steps/s; all local: {} steps/s; the link's round trip (sample out to control back) p50 {} us, p99 {} us.",
        b.vehicle,
        b.followers,
        b.repeats,
        range(&b.lockstep_steps_per_s, 0),
        range(&b.local_lockstep_steps_per_s, 0),
        range(&b.lockstep_round_trip_p50_us, 0),
        range(&b.lockstep_round_trip_p99_us, 0),
    );
    if let Some(rt) = &b.realtime {
        s += &format!(
            " Real time for {} s: deadlines missed {} per run ({:.3}% of the slots), all local {} ({:.3}%); of vehicle {} alone {} over Zenoh, {} local; the link's round trip p50 {} us, p99 {} us.",
            rt.duration_s,
            range(&rt.misses, 0),
            100.0 * rt.miss_rate.median,
            range(&rt.local_misses, 0),
            100.0 * rt.local_miss_rate.median,
            b.vehicle,
            range(&rt.vehicle_misses, 0),
            range(&rt.local_vehicle_misses, 0),
            range(&rt.round_trip_p50_us, 0),
            range(&rt.round_trip_p99_us, 0),
        );
    }
    s + "\n"
}
