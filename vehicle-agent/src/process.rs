//! A vehicle agent as an OS process: waits for its sensor sample, takes its neighbours'
//! beacons of the previous step from V2V, runs its controller, and publishes one
//! [`AgentStep`] (control for the plant, beacon for the neighbours, internals for the record).

use crate::VehicleAgent;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use platoon_model::services::{
    create_node, install_child_signal_handling, ipc, open_agent, open_done, open_sensor, open_tick,
    publisher, subscriber, termination_requested, yields_before_blocking, Ipc, IpcError,
    RunNamespace, PORT_BUFFER,
};
use platoon_model::{phase, AgentStep, Beacon, ObserverTelemetry, Scenario, SensorSample};
use std::time::Duration;

/// Why an agent process stopped early.
#[derive(Debug, thiserror::Error)]
pub enum AgentProcessError {
    #[error(transparent)]
    Ipc(#[from] IpcError),
    #[error("vehicle {vehicle} does not exist in a platoon of {followers} followers")]
    NoSuchVehicle { vehicle: usize, followers: usize },
    #[error("terminated by a signal or by the end of the supervisor")]
    Terminated,
}

const WAIT_SLICE: Duration = Duration::from_millis(200);
/// How long a lockstep agent waits for a neighbour beacon that is on its way.
const BEACON_PATIENCE: Duration = Duration::from_secs(2);

/// A neighbour's beacons as they arrive over V2V, kept until the step that needs them.
struct NeighbourInbox {
    subscriber: Subscriber<Ipc, AgentStep, ()>,
    /// (phase, step, beacon) received but not yet used, oldest first.
    pending: [(u8, u64, Beacon); 4],
    len: usize,
}

impl NeighbourInbox {
    fn new(subscriber: Subscriber<Ipc, AgentStep, ()>) -> Self {
        NeighbourInbox {
            subscriber,
            pending: [(0, 0, Beacon::default()); 4],
            len: 0,
        }
    }

    /// The beacon that step `k` uses: the announcement for k = 0, else the beacon of k - 1.
    /// With `wait` (lockstep), a beacon not there yet is waited for: the plant has the
    /// neighbour's control of k - 1, so the neighbour is alive and its beacon is being delivered
    /// (a send reaches the subscribers one after another).
    fn beacon_for(&mut self, k: u64, wait: bool) -> Result<Option<Beacon>, IpcError> {
        let found = self.take(k)?;
        if found.is_some() || !wait {
            return Ok(found);
        }
        let give_up = std::time::Instant::now() + BEACON_PATIENCE;
        while std::time::Instant::now() < give_up && !termination_requested() {
            std::thread::yield_now();
            if let Some(b) = self.take(k)? {
                return Ok(Some(b));
            }
        }
        tracing::warn!(
            step = k,
            "no beacon of the previous step from a neighbour: falling back"
        );
        Ok(None)
    }

    fn take(&mut self, k: u64) -> Result<Option<Beacon>, IpcError> {
        while let Some(s) = ipc("receive beacon", self.subscriber.receive())? {
            if self.len == self.pending.len() {
                self.pending.rotate_left(1);
                self.len -= 1;
            }
            self.pending[self.len] = (s.phase, s.step, s.beacon);
            self.len += 1;
        }
        let wanted = |p: u8, s: u64| {
            if k == 0 {
                p == phase::ANNOUNCE
            } else {
                p == phase::CONTROL && s + 1 == k
            }
        };
        let mut found = None;
        let mut keep = 0;
        for j in 0..self.len {
            let (p, s, b) = self.pending[j];
            if wanted(p, s) {
                found = Some(b);
            } else if p == phase::CONTROL && s + 1 > k {
                // newer than needed (the neighbour ran ahead): keep for the next step
                self.pending[keep] = self.pending[j];
                keep += 1;
            }
        }
        self.len = keep;
        Ok(found)
    }
}

/// Runs vehicle `vehicle` of `scenario` in namespace `ns` until the plant says stop. In
/// `lockstep` the agent waits for its neighbours' beacons of the previous step; otherwise it
/// uses what has arrived. With `floor`, the agent answers every step at once with a zero
/// control and no math (the benchmark floor of the messaging itself).
pub fn run_agent_process(
    scenario: &Scenario,
    ns: &RunNamespace,
    vehicle: usize,
    lockstep: bool,
    floor: bool,
) -> Result<u64, AgentProcessError> {
    let followers = scenario.platoon.followers;
    if vehicle > followers {
        return Err(AgentProcessError::NoSuchVehicle { vehicle, followers });
    }
    install_child_signal_handling();
    let max_yields = yields_before_blocking(followers + 1);
    // SAFETY: getppid has no preconditions.
    let ppid = unsafe { libc::getppid() };
    let node = create_node(
        ns,
        &format!("vehicle-agent-{vehicle}"),
        SignalHandlingMode::Disabled,
    )?;
    // only the services this vehicle uses: its own, its neighbours', and the two events
    let sensor_service = open_sensor(&node, followers, vehicle)?;
    let own_service = open_agent(&node, followers, vehicle)?;
    let sensor = subscriber(&sensor_service, PORT_BUFFER, "own sensor")?;
    let out = publisher(&own_service, "own agent step")?;
    let mut predecessor = match vehicle {
        0 => None,
        i => Some(NeighbourInbox::new(subscriber(
            &open_agent(&node, followers, i - 1)?,
            PORT_BUFFER,
            "predecessor",
        )?)),
    };
    let mut rear = if vehicle < followers {
        Some(NeighbourInbox::new(subscriber(
            &open_agent(&node, followers, vehicle + 1)?,
            PORT_BUFFER,
            "rear vehicle",
        )?))
    } else {
        None
    };
    let tick_service = open_tick(&node, followers)?;
    let done_service = open_done(&node, followers)?;
    let tick = ipc("listener tick", tick_service.listener_builder().create())?;
    let done = ipc("notifier done", done_service.notifier_builder().create())?;
    let waitset = platoon_model::services::waitset()?;
    let _guard = ipc("waitset attach", waitset.attach_notification(&tick))?;
    tracing::info!(vehicle, "vehicle-agent: connected");

    let mut agent = VehicleAgent::new(scenario, vehicle as u32);
    let mut steps = 0;
    loop {
        let s = next_sensor_sample(&sensor, &tick, &waitset, ppid, max_yields)?;
        let mut step = AgentStep {
            step: s.step,
            vehicle: vehicle as u32,
            phase: s.phase,
            ..AgentStep::default()
        };
        match s.phase {
            phase::STOP => break,
            phase::ANNOUNCE => {
                step.beacon = agent.announce(&s);
            }
            _ if floor => {
                // the same messages as a real step: take the neighbours' beacons, skip the math
                for inbox in [predecessor.as_mut(), rear.as_mut()].into_iter().flatten() {
                    inbox.beacon_for(s.step, false)?;
                }
                step.control.step = s.step;
                step.control.vehicle = vehicle as u32;
                step.beacon.step = s.step;
                step.beacon.vehicle = vehicle as u32;
                steps += 1;
            }
            _ => {
                let k = s.step;
                let pred = match predecessor.as_mut() {
                    Some(inbox) => inbox.beacon_for(k, lockstep)?,
                    None => None,
                };
                let behind = match rear.as_mut() {
                    Some(inbox) => inbox.beacon_for(k, lockstep)?,
                    None => None,
                };
                let o = agent.step(&s, pred.as_ref(), behind.as_ref());
                step.control = o.control;
                step.beacon = o.beacon;
                if let Some(t) = o.telemetry {
                    step.telemetry = t;
                    step.has_telemetry = 1;
                } else {
                    step.telemetry = ObserverTelemetry::default();
                }
                steps += 1;
            }
        }
        let sample = ipc("loan agent step", out.loan_uninit())?;
        ipc("send agent step", sample.write_payload(step).send())?;
        ipc("notify done", done.notify())?;
    }
    tracing::info!(vehicle, steps, "vehicle-agent: done");
    Ok(steps)
}

fn next_sensor_sample(
    sensor: &Subscriber<Ipc, SensorSample, ()>,
    tick: &iceoryx2::port::listener::Listener<Ipc>,
    waitset: &WaitSet<Ipc>,
    ppid: libc::pid_t,
    max_yields: usize,
) -> Result<SensorSample, AgentProcessError> {
    let mut yields = 0;
    loop {
        if let Some(s) = ipc("receive sensor", sensor.receive())? {
            return Ok(*s);
        }
        if yields < max_yields {
            yields += 1;
            std::thread::yield_now();
            continue;
        }
        let result = ipc(
            "wait",
            waitset.wait_and_process_once_with_timeout(
                |_| {
                    tick.try_wait(|_| {}).ok();
                    CallbackProgression::Continue
                },
                WAIT_SLICE,
            ),
        )?;
        // SAFETY: getppid has no preconditions.
        let orphaned = unsafe { libc::getppid() } != ppid;
        if orphaned
            || termination_requested()
            || matches!(result, WaitSetRunResult::TerminationRequest)
        {
            return Err(AgentProcessError::Terminated);
        }
    }
}
