//! The in-process runner (`--mode fused`): the plant and every agent in one process, stepped
//! in the same order and with the same one-sample neighbour latency as the multi-process
//! lockstep runtime. It is the reference that process runs must equal bit for bit.

use plant::Plant;
use platoon_model::{Beacon, Control, Scenario, SensorSample, TruthSample};
use vehicle_agent::{AgentOutput, VehicleAgent};

pub use plant::{truth_diverged as diverged, DIVERGENCE_LIMIT_M};

/// How a fused run ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FusedEnd {
    /// All steps ran.
    Completed { steps: u64 },
    /// A state or error became non-finite or exceeded [`DIVERGENCE_LIMIT_M`] at `step`.
    Diverged { step: u64, t: f64 },
    /// A stop signal ([`crate::signals`]) arrived; `steps` steps ran, the last one whole.
    Stopped { steps: u64, signal: i32 },
}

/// Runs `scenario` in one process. `observe` sees, at every step k, the ground truth at t_k, the
/// sensor samples of step k and every agent's output for step k (index = vehicle id).
pub fn run_fused(
    scenario: &Scenario,
    mut observe: impl FnMut(&TruthSample, &[SensorSample], &[AgentOutput]),
) -> FusedEnd {
    let mut plant = Plant::new(scenario);
    let n = plant.vehicles();
    let mut agents: Vec<VehicleAgent> = (0..n)
        .map(|i| VehicleAgent::new(scenario, i as u32))
        .collect();
    let mut sensors = vec![SensorSample::default(); n];
    let mut truth = TruthSample::default();
    let mut outputs = vec![AgentOutput::default(); n];
    let mut controls = vec![Control::default(); n];
    let steps = scenario.time.steps();

    // Step 0 sees the neighbours' announcements in place of beacons of step -1.
    plant.truth(&mut truth);
    plant.sense(&mut sensors);
    let mut beacons: Vec<Beacon> = agents
        .iter_mut()
        .zip(&sensors)
        .map(|(a, s)| a.announce(s))
        .collect();
    for k in 0..steps {
        if let Some(signal) = crate::signals::stop_signal() {
            return FusedEnd::Stopped { steps: k, signal };
        }
        if k > 0 {
            plant.truth(&mut truth);
            plant.sense(&mut sensors);
        }
        if diverged(&truth) {
            return FusedEnd::Diverged {
                step: k,
                t: truth.t,
            };
        }
        for i in 0..n {
            let pred = if i > 0 { Some(&beacons[i - 1]) } else { None };
            let rear = beacons.get(i + 1);
            outputs[i] = agents[i].step(&sensors[i], pred, rear);
        }
        observe(&truth, &sensors, &outputs);
        for i in 0..n {
            beacons[i] = outputs[i].beacon;
            controls[i] = outputs[i].control;
        }
        plant.apply(&controls);
    }
    FusedEnd::Completed { steps }
}
