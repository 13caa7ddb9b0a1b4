//! The plant as an OS process: the clock of a lockstep run (or the wall-clock pacer of a
//! real-time run). Per step k it publishes the ground truth and every vehicle's sensor sample,
//! wakes the agents, waits for every control of step k, and integrates to k+1.

use crate::Plant;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use platoon_model::services::{
    create_node, install_child_signal_handling, ipc, publisher, subscriber, termination_requested,
    truth_publisher, yields_before_blocking, Ipc, IpcError, RunNamespace, Services, PORT_BUFFER,
};
use platoon_model::{
    phase, plant_event, AgentStep, Control, PlantEvent, Scenario, SensorSample, TruthRow,
    TruthSample,
};
use std::time::{Duration, Instant};

/// How the plant paces the steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pacing {
    /// The plant is the clock: it waits for every live agent's control (deterministic).
    Lockstep,
    /// Steps on the wall clock at dt; a late control is replaced by the last one.
    Realtime,
}

/// Why the plant process stopped early.
#[derive(Debug, thiserror::Error)]
pub enum PlantProcessError {
    #[error(transparent)]
    Ipc(#[from] IpcError),
    #[error("the agents did not connect within {0:?}")]
    StartupTimeout(Duration),
    #[error("terminated by a signal or by the end of the supervisor")]
    Terminated,
}

/// Longest single block in a wait, after which the plant checks that its supervisor lives.
const WAIT_SLICE: Duration = Duration::from_millis(200);
const STARTUP_TIMEOUT: Duration = Duration::from_secs(30);

fn supervisor_alive(ppid: libc::pid_t) -> bool {
    // SAFETY: getppid has no preconditions.
    unsafe { libc::getppid() == ppid }
}

struct Ports {
    sensors: Vec<Publisher<Ipc, SensorSample, ()>>,
    agents: Vec<Subscriber<Ipc, AgentStep, ()>>,
    truth: Publisher<Ipc, [TruthRow], ()>,
    events: Publisher<Ipc, PlantEvent, ()>,
    tick: iceoryx2::port::notifier::Notifier<Ipc>,
    done: iceoryx2::port::listener::Listener<Ipc>,
}

/// Runs the plant of `scenario` in namespace `ns` until the last step (or a stop).
pub fn run_plant_process(
    scenario: &Scenario,
    ns: &RunNamespace,
    pacing: Pacing,
) -> Result<u64, PlantProcessError> {
    install_child_signal_handling();
    // SAFETY: getppid has no preconditions.
    let ppid = unsafe { libc::getppid() };
    let n = scenario.platoon.followers + 1;
    let node = create_node(ns, "plant", SignalHandlingMode::Disabled)?;
    let services = Services::open(&node, scenario.platoon.followers)?;
    let mut sensors = Vec::with_capacity(n);
    let mut agents = Vec::with_capacity(n);
    for i in 0..n {
        sensors.push(publisher(&services.sensors[i], &format!("sensor {i}"))?);
        agents.push(subscriber(
            &services.agents[i],
            PORT_BUFFER,
            &format!("agent {i}"),
        )?);
    }
    let ports = Ports {
        sensors,
        agents,
        truth: truth_publisher(&services.truth, n)?,
        events: publisher(&services.events, "events")?,
        tick: ipc("notifier tick", services.tick.notifier_builder().create())?,
        done: ipc("listener done", services.done.listener_builder().create())?,
    };
    let waitset = platoon_model::services::waitset()?;
    let _guard = ipc("waitset attach", waitset.attach_notification(&ports.done))?;

    // Every agent and the collector must be connected before the first sample: samples sent
    // earlier would not reach them (no history).
    let started = Instant::now();
    loop {
        let sensors_ready = services
            .sensors
            .iter()
            .all(|s| s.dynamic_config().number_of_subscribers() >= 2);
        let agents_ready = services
            .agents
            .iter()
            .all(|s| s.dynamic_config().number_of_publishers() >= 1);
        let tick_ready = services.tick.dynamic_config().number_of_listeners() > n;
        if sensors_ready && agents_ready && tick_ready {
            break;
        }
        if started.elapsed() > STARTUP_TIMEOUT {
            return Err(PlantProcessError::StartupTimeout(STARTUP_TIMEOUT));
        }
        if termination_requested() || !supervisor_alive(ppid) {
            return Err(PlantProcessError::Terminated);
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    tracing::info!(vehicles = n, ?pacing, "plant: all agents connected");

    let mut plant = Plant::new(scenario);
    let mut samples = vec![SensorSample::default(); n];
    let mut truth = TruthSample::default();
    let mut controls = vec![Control::default(); n];
    let mut received = vec![false; n];
    let steps = scenario.time.steps();
    let dt = Duration::from_secs_f64(scenario.time.dt);

    // The announcement round: the sensor samples of step 0, answered by beacons only.
    plant.truth(&mut truth);
    plant.sense(&mut samples);
    publish_sensors(&ports, &mut samples, phase::ANNOUNCE)?;
    wait_for_agents(
        &ports,
        &waitset,
        ppid,
        0,
        phase::ANNOUNCE,
        &mut controls,
        &mut received,
        None,
    )?;

    let t0 = Instant::now();
    for k in 0..steps {
        if k > 0 {
            plant.truth(&mut truth);
            plant.sense(&mut samples);
        }
        let deadline = match pacing {
            Pacing::Lockstep => None,
            Pacing::Realtime => {
                let start = t0 + Duration::from_secs_f64(k as f64 * scenario.time.dt);
                let now = Instant::now();
                if start > now {
                    std::thread::sleep(start - now);
                }
                Some(start + dt)
            }
        };
        publish_truth(&ports, &truth)?;
        publish_sensors(&ports, &mut samples, phase::CONTROL)?;
        // When the plant itself ran late, the agents still get half a period from the moment
        // their samples went out, so a plant overrun is not blamed on them.
        let deadline = deadline.map(|d| d.max(Instant::now() + dt / 2));
        let missed = wait_for_agents(
            &ports,
            &waitset,
            ppid,
            k,
            phase::CONTROL,
            &mut controls,
            &mut received,
            deadline,
        )?;
        if missed > 0 {
            for (i, got) in received.iter().enumerate() {
                if !got {
                    // zero-order hold: the last control of vehicle i stays in `controls`
                    let e = PlantEvent {
                        step: k,
                        t: truth.t,
                        kind: plant_event::DEADLINE_MISS,
                        vehicle: i as u32,
                    };
                    let s = ipc("loan event", ports.events.loan_uninit())?;
                    ipc("send event", s.write_payload(e).send())?;
                }
            }
        }
        plant.apply(&controls);
    }
    for s in samples.iter_mut() {
        s.step = steps;
    }
    publish_sensors(&ports, &mut samples, phase::STOP)?;
    tracing::info!(steps, "plant: done");
    Ok(steps)
}

fn publish_truth(ports: &Ports, truth: &TruthSample) -> Result<(), IpcError> {
    let rows = truth.vehicles.len();
    let sample = ipc("loan truth", ports.truth.loan_slice_uninit(rows))?;
    let sample = sample.write_from_fn(|i| truth.row(i));
    ipc("send truth", sample.send())?;
    Ok(())
}

fn publish_sensors(ports: &Ports, samples: &mut [SensorSample], phase: u8) -> Result<(), IpcError> {
    for (p, s) in ports.sensors.iter().zip(samples.iter_mut()) {
        s.phase = phase;
        let sample = ipc("loan sensor", p.loan_uninit())?;
        ipc("send sensor", sample.write_payload(*s).send())?;
    }
    ipc("notify tick", ports.tick.notify())?;
    Ok(())
}

/// Collects every agent's answer for (`step`, `phase`) into `controls`; returns how many are
/// missing when `deadline` passes (always 0 without a deadline).
#[allow(clippy::too_many_arguments)]
fn wait_for_agents(
    ports: &Ports,
    waitset: &WaitSet<Ipc>,
    ppid: libc::pid_t,
    step: u64,
    phase: u8,
    controls: &mut [Control],
    received: &mut [bool],
    deadline: Option<Instant>,
) -> Result<usize, PlantProcessError> {
    let max_yields = yields_before_blocking(received.len());
    received.iter_mut().for_each(|r| *r = false);
    let mut missing = received.len();
    let mut yields = 0;
    loop {
        for (i, sub) in ports.agents.iter().enumerate() {
            if received[i] {
                continue;
            }
            while let Some(s) = ipc("receive agent step", sub.receive())? {
                if s.step == step && s.phase == phase {
                    controls[i] = s.control;
                    received[i] = true;
                    missing -= 1;
                    break;
                }
            }
        }
        if missing == 0 {
            return Ok(0);
        }
        let now = Instant::now();
        if let Some(d) = deadline {
            if now >= d {
                return Ok(missing);
            }
        }
        if yields < max_yields {
            yields += 1;
            std::thread::yield_now();
            continue;
        }
        let slice = deadline.map_or(WAIT_SLICE, |d| (d - now).min(WAIT_SLICE));
        let result = ipc(
            "wait",
            waitset.wait_and_process_once_with_timeout(
                |_| {
                    ports.done.try_wait(|_| {}).ok();
                    CallbackProgression::Continue
                },
                slice,
            ),
        )?;
        if termination_requested()
            || !supervisor_alive(ppid)
            || matches!(result, WaitSetRunResult::TerminationRequest)
        {
            return Err(PlantProcessError::Terminated);
        }
    }
}
