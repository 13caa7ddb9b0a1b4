//! A vehicle agent as an OS process: waits for its sensor sample, takes its neighbours'
//! beacons of the previous step from V2V, runs its controller, and publishes one
//! [`AgentStep`] (control for the plant, beacon for the neighbours, internals for the record).

use crate::VehicleAgent;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use platoon_model::services::{
    create_node, publisher, subscriber, Ipc, IpcError, RunNamespace, Services, PORT_BUFFER,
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

const YIELDS_BEFORE_BLOCKING: usize = 20;
const WAIT_SLICE: Duration = Duration::from_millis(200);

fn ipc<T, E: std::fmt::Debug>(what: &str, r: Result<T, E>) -> Result<T, IpcError> {
    r.map_err(|e| IpcError {
        what: what.to_string(),
        cause: format!("{e:?}"),
    })
}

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
    fn beacon_for(&mut self, k: u64) -> Result<Option<Beacon>, IpcError> {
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

/// Runs vehicle `vehicle` of `scenario` in namespace `ns` until the plant says stop.
pub fn run_agent_process(
    scenario: &Scenario,
    ns: &RunNamespace,
    vehicle: usize,
) -> Result<u64, AgentProcessError> {
    let followers = scenario.platoon.followers;
    if vehicle > followers {
        return Err(AgentProcessError::NoSuchVehicle { vehicle, followers });
    }
    // SAFETY: getppid has no preconditions.
    let ppid = unsafe { libc::getppid() };
    let node = create_node(
        ns,
        &format!("vehicle-agent-{vehicle}"),
        SignalHandlingMode::HandleTerminationRequests,
    )?;
    let services = Services::open(&node, followers)?;
    let sensor = subscriber(&services.sensors[vehicle], PORT_BUFFER, "own sensor")?;
    let out = publisher(&services.agents[vehicle], "own agent step")?;
    let mut predecessor = match vehicle {
        0 => None,
        i => Some(NeighbourInbox::new(subscriber(
            &services.agents[i - 1],
            PORT_BUFFER,
            "predecessor",
        )?)),
    };
    let mut rear = if vehicle < followers {
        Some(NeighbourInbox::new(subscriber(
            &services.agents[vehicle + 1],
            PORT_BUFFER,
            "rear vehicle",
        )?))
    } else {
        None
    };
    let tick = ipc("listener tick", services.tick.listener_builder().create())?;
    let done = ipc("notifier done", services.done.notifier_builder().create())?;
    let waitset = ipc("waitset", WaitSetBuilder::new().create::<Ipc>())?;
    let _guard = ipc("waitset attach", waitset.attach_notification(&tick))?;
    tracing::info!(vehicle, "vehicle-agent: connected");

    let mut agent = VehicleAgent::new(scenario, vehicle as u32);
    let mut steps = 0;
    loop {
        let s = next_sensor_sample(&sensor, &tick, &waitset, ppid)?;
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
            _ => {
                let k = s.step;
                let pred = match predecessor.as_mut() {
                    Some(inbox) => inbox.beacon_for(k)?,
                    None => None,
                };
                let behind = match rear.as_mut() {
                    Some(inbox) => inbox.beacon_for(k)?,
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
) -> Result<SensorSample, AgentProcessError> {
    let mut yields = 0;
    loop {
        if let Some(s) = ipc("receive sensor", sensor.receive())? {
            return Ok(*s);
        }
        if yields < YIELDS_BEFORE_BLOCKING {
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
            || matches!(
                result,
                WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt
            )
        {
            return Err(AgentProcessError::Terminated);
        }
    }
}
