//! The in-process runner (`--mode fused`): the plant and every agent in one process, driven
//! through the same [`StepSchedule`] as the plant process, with the same V2V delivery (a beacon
//! reaches the neighbours' links after its step, and a link holds what a V2V ring would). It
//! is the reference that lockstep runs must equal bit for bit, faults included: a killed agent
//! is dropped, a stalled one is not stepped, a restarted one is a fresh agent with empty links.

use plant::{ActuationModel, StepSchedule};
use platoon_model::sink::{Fanout, SinkError, StepSink, StepView};
use platoon_model::{
    AgentRecord, Control, Event, EventDetail, Phase, ProcessAction, Scenario, TruthSample,
};
use vehicle_agent::{AgentOutput, Side, VehicleAgent};

pub use plant::{truth_diverged as diverged, DIVERGENCE_LIMIT_M};

/// How a fused run ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FusedEnd {
    /// All steps ran.
    Completed { steps: u64 },
    /// A state or error became non-finite or exceeded [`DIVERGENCE_LIMIT_M`] at `step`.
    Diverged { step: u64, t: f64 },
    /// `stop` asked for the end after `steps` steps.
    Stopped { steps: u64 },
}

/// The records of one agent, numbered like the agent process numbers them.
fn record_of(out: &AgentOutput, phase: Phase, seq: &mut u64) -> AgentRecord {
    *seq += 1;
    AgentRecord {
        seq: *seq,
        step: out.control.step,
        vehicle: out.control.vehicle,
        phase: phase.code(),
        has_telemetry: u8::from(out.telemetry.is_some()),
        _reserved: [0; 2],
        control: out.control,
        beacon: out.beacon,
        telemetry: out.telemetry.unwrap_or_default(),
    }
}

/// Runs `scenario` in one process, every step and event to `sinks`; `stop` is asked between
/// steps whether to end early (a signal).
pub fn run_fused(
    scenario: &Scenario,
    sinks: &mut Fanout<'_>,
    mut stop: impl FnMut() -> bool,
) -> Result<FusedEnd, SinkError> {
    let mut sched = StepSchedule::new(scenario, ActuationModel::Plant);
    let n = sched.vehicles();
    let mut agents: Vec<Option<VehicleAgent>> = (0..n)
        .map(|i| Some(VehicleAgent::new(scenario, i as u32)))
        .collect();
    let mut seq = vec![0u64; n];
    let mut records: Vec<Option<AgentRecord>> = vec![None; n];
    let mut received: Vec<Option<Control>> = vec![None; n];
    let mut ask = vec![false; n];

    // The announcement round: every agent's beacon reaches its neighbours before step 0.
    let sensors = sched.announce().to_vec();
    let mut beacons = Vec::with_capacity(n);
    for (i, agent) in agents.iter_mut().enumerate() {
        let agent = agent.as_mut().expect("every agent exists before step 0");
        let b = agent.announce(&sensors[i]);
        let out = AgentOutput {
            control: Control {
                vehicle: i as u32,
                ..Control::default()
            },
            beacon: b,
            telemetry: None,
        };
        sinks.extra_record(0.0, &record_of(&out, Phase::Announce, &mut seq[i]))?;
        beacons.push(b);
    }
    deliver(&mut agents, &beacons, &vec![true; n]);

    let steps = sched.steps();
    let mut truth = TruthSample::default();
    for k in 0..steps {
        if stop() {
            return Ok(FusedEnd::Stopped { steps: k });
        }
        let start = sched.begin();
        if start.diverged {
            return Ok(FusedEnd::Diverged {
                step: k,
                t: start.t,
            });
        }
        for a in start.actions {
            match a.action {
                ProcessAction::Kill => agents[a.vehicle] = None,
                ProcessAction::Restart => {
                    agents[a.vehicle] = Some(VehicleAgent::new(scenario, a.vehicle as u32));
                    seq[a.vehicle] = 0;
                }
                // a stalled agent exists but is not asked (`ask`)
                ProcessAction::Stop | ProcessAction::Continue => {}
            }
        }
        ask.copy_from_slice(start.ask);
        let sensors = start.sensors.to_vec();
        for v in 0..n {
            records[v] = None;
            received[v] = None;
            if !ask[v] {
                continue;
            }
            let Some(agent) = agents[v].as_mut() else {
                continue;
            };
            let out = agent.step(&sensors[v]);
            records[v] = Some(record_of(&out, Phase::Control, &mut seq[v]));
            // as the plant process does: a control beyond the actuator limits is refused
            match sched.invalid_input(&out.control) {
                Some(why) => sched.refuse(v, why),
                None => {
                    sched.accept(v);
                    received[v] = Some(out.control);
                }
            }
        }
        let sent: Vec<bool> = records.iter().map(Option::is_some).collect();
        let beacons: Vec<_> = records
            .iter()
            .map(|r| r.map(|r| r.beacon).unwrap_or_default())
            .collect();
        deliver(&mut agents, &beacons, &sent);
        let end = sched.end(&received);
        for e in end.events {
            sinks.event(e)?;
        }
        truth.clone_from(end.truth);
        let view = StepView {
            step: k,
            t: truth.t,
            truth: &truth,
            rows: end.rows,
            agents: &records,
        };
        sinks.step(&view)?;
    }
    Ok(FusedEnd::Completed { steps })
}

/// Runs `scenario` in one process and shows every step to `observe` (no recording, no
/// metrics): the simplest way to look at a run from code.
///
/// ```
/// use platoon::{run_fused_with, FusedEnd};
/// let mut s = platoon_model::Scenario::paper_sim();
/// s.time.duration = 0.01;
/// let mut steps = 0;
/// let end = run_fused_with(&s, |view| {
///     assert_eq!(view.truth.errors.len(), 6);
///     steps += 1;
/// });
/// assert_eq!((end, steps), (FusedEnd::Completed { steps: 10 }, 10));
/// ```
pub fn run_fused_with(scenario: &Scenario, observe: impl FnMut(&StepView<'_>)) -> FusedEnd {
    let mut sink = Observe(observe);
    let mut fanout = Fanout::new(scenario, vec![&mut sink]);
    run_fused(scenario, &mut fanout, || false).expect("an observer does not fail")
}

/// A sink that shows each step to a closure.
struct Observe<F>(F);

impl<F: FnMut(&StepView<'_>)> StepSink for Observe<F> {
    fn step(&mut self, view: &StepView<'_>) -> Result<(), SinkError> {
        (self.0)(view);
        Ok(())
    }

    fn event(&mut self, _event: &Event) -> Result<(), SinkError> {
        Ok(())
    }
}

/// Every beacon that was `sent` reaches the agents of the neighbours (a dead agent receives
/// nothing; a stalled one holds them, like its V2V ring).
pub(crate) fn deliver(
    agents: &mut [Option<VehicleAgent>],
    beacons: &[platoon_model::Beacon],
    sent: &[bool],
) {
    let n = agents.len();
    for v in 0..n {
        if !sent[v] {
            continue;
        }
        if v > 0 {
            if let Some(a) = agents[v - 1].as_mut() {
                a.receive(Side::Rear, &beacons[v]);
            }
        }
        if v + 1 < n {
            if let Some(a) = agents[v + 1].as_mut() {
                a.receive(Side::Predecessor, &beacons[v]);
            }
        }
    }
}

/// The event that ends a diverged run.
pub fn diverged_event(step: u64, t: f64) -> Event {
    Event::new(step, t, None, EventDetail::Diverged {})
}
