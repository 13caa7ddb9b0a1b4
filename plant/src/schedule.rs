//! The step schedule of a run, written once: the plant process and the in-process (`fused`)
//! runner both drive the platoon through a [`StepSchedule`], so a faulted lockstep run and a
//! fused run of the same scenario are the same computation.
//!
//! Before step 0, [`StepSchedule::announce`] gives the sensor samples of step 0 for the
//! announcement round. Then per step k:
//! 1. [`StepSchedule::begin`]: the process actions due at k (kill, stop, continue, restart of an
//!    agent) and the fault windows that start or end (as events); the ground truth at t_k;
//!    every vehicle's sensor sample (sensor faults included); which agents get their sample
//!    and are waited for (those the schedule lets run and no detection silenced).
//! 2. The caller runs the agents that were asked: in process, or over iceoryx2.
//! 3. [`StepSchedule::end`] with the controls that arrived: per vehicle the control to apply
//!    (late by a delay fault; else a hold of the last one, then braking to a stop), the rows
//!    for the recorder, and the integration of (1) to t_k+1.
//!
//! Faults nobody scheduled are reported by the process runtime through
//! [`StepSchedule::detected`] and [`StepSchedule::recovered`].
//!
//! ```
//! use plant::{ActuationModel, StepSchedule};
//! use platoon_model::{Control, FaultSpec, Scenario};
//! let mut s = Scenario::paper_sim();
//! s.faults.push(FaultSpec::parse("kill:2@0.002").unwrap());
//! let mut sched = StepSchedule::new(&s, ActuationModel::Plant);
//! sched.announce();
//! let mut received = vec![None; 7];
//! for k in 0..3 {
//!     let start = sched.begin();
//!     assert_eq!(start.ask[2], k < 2); // killed at step 2: not asked from then on
//!     for (v, asked) in start.ask.iter().enumerate() {
//!         received[v] = asked.then(|| Control { step: k, vehicle: v as u32, ..Control::default() });
//!     }
//!     let end = sched.end(&received);
//!     assert_eq!(end.rows.len(), 7);
//! }
//! ```

use crate::actuation::Actuator;
use crate::plant::{truth_diverged, Plant};
use platoon_model::{
    Control, ControlInput, Detection, EndReason, Event, EventDetail, FaultSchedule, Phase,
    PlantRow, Presence, ProcessAction, Scenario, ScheduledAction, SensorSample, TrueDisturbance,
    TruthSample,
};

/// Who makes a `delay` fault late.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActuationModel {
    /// The plant applies the control `ms` late (lockstep and fused: deterministic).
    Plant,
    /// The agent really is late on the wall clock and the deadline logic holds its last
    /// control (real time).
    Agent,
}

/// An agent the runtime found silent without a fault of the schedule.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Detected {
    since: u64,
    /// Its process is gone: nothing is sent to it any more.
    gone: bool,
}

/// The start of a step: what to send and whom to wait for.
#[derive(Debug)]
pub struct StepStart<'a> {
    pub step: u64,
    pub t: f64,
    pub truth: &'a TruthSample,
    /// Every vehicle's sensor sample (phase `Control`).
    pub sensors: &'a [SensorSample],
    /// The agent gets its sensor sample and its control is waited for.
    pub ask: &'a [bool],
    /// The agent process exists and runs: a sample may be sent to it (real time sends to these;
    /// lockstep waits only for `ask`).
    pub deliver: &'a [bool],
    /// Process actions due at this step boundary.
    pub actions: &'a [ScheduledAction],
    /// The truth is non-finite or beyond the divergence limit: the run stops here.
    pub diverged: bool,
}

/// The end of a step: the recorder's rows and the step's events.
#[derive(Debug)]
pub struct StepEnd<'a> {
    pub rows: &'a [PlantRow],
    pub events: &'a [Event],
    pub truth: &'a TruthSample,
}

/// The platoon's step schedule (see the module docs).
#[derive(Debug, Clone)]
pub struct StepSchedule {
    plant: Plant,
    faults: FaultSchedule,
    actuators: Vec<Actuator>,
    detected: Vec<Option<Detected>>,
    model: ActuationModel,
    steps: u64,
    dt: f64,
    step0_sensed: bool,
    sensors: Vec<SensorSample>,
    truth: TruthSample,
    rows: Vec<PlantRow>,
    /// This step's true kinematic disturbances, per vehicle (row 0 zero).
    disturbance: Vec<TrueDisturbance>,
    events: Vec<Event>,
    /// How many of `events` the last [`StepSchedule::end`] handed out: the next `begin` drops
    /// those and keeps what came after (a detection between two steps).
    handed_out: usize,
    ask: Vec<bool>,
    deliver: Vec<bool>,
    applied: Vec<Control>,
    /// The actuator limits (`plant.max_u`, `plant.max_omega`).
    max_u: f64,
    max_omega: f64,
    /// Since when each agent's controls are refused ([`StepSchedule::refuse`]).
    refusing_since: Vec<Option<u64>>,
    /// Per vehicle: a new agent joined after its process was found gone, silent since this
    /// step; its first accepted control is a `recovered` event ([`StepSchedule::rejoined`]).
    rejoined_since: Vec<Option<u64>>,
}

impl StepSchedule {
    pub fn new(scenario: &Scenario, model: ActuationModel) -> Self {
        let plant = Plant::new(scenario);
        let n = plant.vehicles();
        let faults = scenario.fault_schedule();
        let d = &scenario.degraded;
        let omega0 = scenario.initial.omega_deg.to_radians();
        let actuators = (0..n)
            .map(|i| {
                let initial = Control {
                    vehicle: i as u32,
                    omega: omega0,
                    ..Control::default()
                };
                Actuator::new(
                    i as u32,
                    initial,
                    scenario.time.dt,
                    d.hold,
                    d.brake_deceleration,
                    faults.max_actuation_delay_steps(),
                )
            })
            .collect();
        StepSchedule {
            plant,
            faults,
            actuators,
            detected: vec![None; n],
            model,
            steps: scenario.time.steps(),
            dt: scenario.time.dt,
            max_u: scenario.plant.max_u,
            max_omega: scenario.plant.max_omega,
            refusing_since: vec![None; n],
            rejoined_since: vec![None; n],
            step0_sensed: false,
            sensors: vec![SensorSample::default(); n],
            truth: TruthSample::default(),
            rows: vec![PlantRow::default(); n],
            disturbance: vec![TrueDisturbance::default(); n],
            events: Vec::with_capacity(16),
            handed_out: 0,
            ask: vec![false; n],
            deliver: vec![false; n],
            applied: vec![Control::default(); n],
        }
    }

    pub fn vehicles(&self) -> usize {
        self.plant.vehicles()
    }

    /// The step that [`StepSchedule::begin`] starts next.
    pub fn step(&self) -> u64 {
        self.plant.step()
    }

    pub fn steps(&self) -> u64 {
        self.steps
    }

    pub fn faults(&self) -> &FaultSchedule {
        &self.faults
    }

    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// The plant, to be changed in place between two steps (the linear analysis perturbs its
    /// states).
    pub fn plant_mut(&mut self) -> &mut Plant {
        &mut self.plant
    }

    /// The sensor samples of step 0 for the announcement round before it (phase `Announce`).
    pub fn announce(&mut self) -> &[SensorSample] {
        self.sense();
        self.step0_sensed = true;
        for s in &mut self.sensors {
            s.phase = Phase::Announce.code();
        }
        &self.sensors
    }

    fn sense(&mut self) {
        self.plant.truth(&mut self.truth);
        self.plant.sense(&mut self.sensors, &self.faults);
    }

    /// Starts the next step (see the module docs).
    pub fn begin(&mut self) -> StepStart<'_> {
        let k = self.plant.step();
        if !(k == 0 && self.step0_sensed) {
            self.sense();
        }
        for s in &mut self.sensors {
            s.phase = Phase::Control.code();
        }
        // the events of the last step were handed out; a detection since (a notice taken between
        // two steps, or during the announcement round) belongs to this step
        self.events.drain(..self.handed_out);
        self.handed_out = 0;
        let t = self.plant.time();
        for tr in self.faults.transitions_at(k) {
            let action = self
                .faults
                .actions_at(k)
                .iter()
                .find(|a| a.fault == tr.fault)
                .map(|a| a.action);
            let detail = if tr.starts {
                EventDetail::FaultApplied {
                    fault: tr.kind,
                    index: tr.fault,
                    action,
                }
            } else {
                EventDetail::FaultEnded {
                    fault: tr.kind,
                    index: tr.fault,
                    action,
                }
            };
            self.events
                .push(Event::new(k, t, Some(tr.vehicle as u32), detail));
        }
        for a in self.faults.actions_at(k) {
            if a.action == ProcessAction::Restart {
                // a fresh process: whatever was detected about the old one is over
                self.detected[a.vehicle] = None;
            }
        }
        for v in 0..self.vehicles() {
            let running = self.faults.presence(v, k) == Presence::Running;
            let detected = self.detected[v];
            self.ask[v] = running && detected.is_none();
            self.deliver[v] = running && !detected.is_some_and(|d| d.gone);
        }
        self.current()
    }

    /// The step begun last, as [`StepSchedule::begin`] gave it (with the detections and failed
    /// restarts since).
    pub fn current(&self) -> StepStart<'_> {
        let k = self.plant.step();
        StepStart {
            step: k,
            t: self.plant.time(),
            truth: &self.truth,
            sensors: &self.sensors,
            ask: &self.ask,
            deliver: &self.deliver,
            actions: self.faults.actions_at(k),
            diverged: truth_diverged(&self.truth),
        }
    }

    /// The runtime found agent `v` silent (its process ended or stopped, or it timed out)
    /// without a fault of the schedule: it is no longer waited for.
    pub fn detected(&mut self, v: usize, detection: Detection) {
        let k = self.plant.step();
        let gone = matches!(detection, Detection::Exited { .. });
        match &mut self.detected[v] {
            Some(d) => d.gone |= gone,
            None => {
                self.detected[v] = Some(Detected { since: k, gone });
                self.ask[v] = false;
            }
        }
        if gone {
            self.deliver[v] = false;
        }
        self.events.push(Event::new(
            k,
            self.plant.time(),
            Some(v as u32),
            EventDetail::FaultDetected { detection },
        ));
    }

    /// Agent `v`, found silent before, answered for the current step again.
    pub fn recovered(&mut self, v: usize) {
        if let Some(d) = self.detected[v].take() {
            let k = self.plant.step();
            self.events.push(Event::new(
                k,
                self.plant.time(),
                Some(v as u32),
                EventDetail::Recovered {
                    silent_steps: k - d.since,
                },
            ));
        }
    }

    /// What is wrong with control `c`'s values, if anything: an input that is not finite or
    /// beyond the actuator limits (`plant.max_u`; `plant.max_omega` for omega and omega_dot).
    pub fn invalid_input(&self, c: &Control) -> Option<Detection> {
        [
            (ControlInput::U, c.u, self.max_u),
            (ControlInput::Omega, c.omega, self.max_omega),
            (ControlInput::OmegaDot, c.omega_dot, self.max_omega),
        ]
        .into_iter()
        .find(|(_, value, limit)| value.is_nan() || value.abs() > *limit)
        .map(|(input, value, _)| Detection::InvalidControl { input, value })
    }

    /// Agent `v`'s control of the current step breaks the protocol (`why`): it is not applied
    /// (the vehicle is held for the step), and the agent is asked again at the next step. The
    /// first refusal of a spell is a `fault_detected` event.
    pub fn refuse(&mut self, v: usize, why: Detection) {
        if self.refusing_since[v].is_none() {
            self.refusing_since[v] = Some(self.plant.step());
            self.push_event(
                EventDetail::FaultDetected { detection: why },
                Some(v as u32),
            );
        }
    }

    /// Agent `v`'s control of the current step is accepted: a spell of refusals ends with a
    /// `recovered` event.
    pub fn accept(&mut self, v: usize) {
        if let Some(since) = self.refusing_since[v].take() {
            let silent_steps = self.plant.step() - since;
            self.push_event(EventDetail::Recovered { silent_steps }, Some(v as u32));
        }
        if let Some(since) = self.rejoined_since[v].take() {
            let silent_steps = self.plant.step() - since;
            self.push_event(EventDetail::Recovered { silent_steps }, Some(v as u32));
        }
    }

    /// A new agent of vehicle `v` joined while its old process was found gone (a remote
    /// vehicle's Zenoh link that came back, with a new bridge): as after a scheduled restart,
    /// whatever was detected is over, and from the next step on it gets its samples and is
    /// waited for; its first accepted control is a `recovered` event. When that step comes
    /// depends on the wall clock (the link's loss was not scheduled), so a lockstep run with a
    /// comeback is a pure function of (scenario, seed, the step of the loss, the step of the
    /// join). Does nothing unless `v`'s process was found gone.
    pub fn rejoined(&mut self, v: usize) {
        if let Some(d) = self.detected[v].filter(|d| d.gone) {
            self.detected[v] = None;
            self.rejoined_since[v] = Some(d.since);
        }
    }

    /// Whether agent `v` is silenced by a detection (and whether its process is gone).
    pub fn is_detected(&self, v: usize) -> Option<bool> {
        self.detected[v].map(|d| d.gone)
    }

    /// A restarted agent of vehicle `v` did not join in time: it stays silent.
    pub fn restart_failed(&mut self, v: usize, waited_ms: u32) {
        let k = self.plant.step();
        self.events.push(Event::new(
            k,
            self.plant.time(),
            Some(v as u32),
            EventDetail::RestartFailed { waited_ms },
        ));
        self.detected[v] = Some(Detected {
            since: k,
            gone: true,
        });
        self.ask[v] = false;
        self.deliver[v] = false;
    }

    /// Adds an event of the runtime to the current step (a deadline miss).
    pub fn push_event(&mut self, detail: EventDetail, vehicle: Option<u32>) {
        let k = self.plant.step();
        self.events
            .push(Event::new(k, self.plant.time(), vehicle, detail));
    }

    /// Ends the current step with the controls that arrived (`None`: none in time) and
    /// integrates to the next one.
    pub fn end(&mut self, received: &[Option<Control>]) -> StepEnd<'_> {
        let k = self.plant.step();
        let t = self.plant.time();
        for (v, got) in received.iter().enumerate().take(self.vehicles()) {
            let delay = match self.model {
                ActuationModel::Plant => self.faults.actuation_delay_steps(v, k),
                ActuationModel::Agent => 0,
            };
            let speed = self.plant.states()[v].v;
            let a = self.actuators[v].actuate(k, got.as_ref(), delay, speed);
            if a.park != self.plant.is_parked(v) {
                self.plant.set_parked(v, a.park);
            }
            self.applied[v] = a.control;
            let (vehicle, error) = self.truth.row(v);
            self.rows[v] = PlantRow {
                step: k,
                t,
                phase: Phase::Control.code(),
                delivered: u8::from(self.deliver[v]),
                // a late control (real time) is applied but was not in time
                received: u8::from(got.is_some_and(|c| c.step == k)),
                end_reason: 0,
                modes: a.modes.bits(),
                vehicle,
                error,
                sensor: self.sensors[v],
                applied: a.control,
                disturbance: TrueDisturbance::default(),
            };
        }
        self.plant
            .true_disturbances(&self.truth, &self.applied, &mut self.disturbance);
        for (row, d) in self.rows.iter_mut().zip(&self.disturbance) {
            row.disturbance = *d;
        }
        self.plant.apply(&self.applied);
        self.handed_out = self.events.len();
        StepEnd {
            rows: &self.rows,
            events: &self.events,
            truth: &self.truth,
        }
    }

    /// The record that follows the last step: one row with phase `End`, the step at which the
    /// run ends and why.
    pub fn end_marker(&self, reason: EndReason) -> PlantRow {
        PlantRow {
            step: self.plant.step(),
            t: self.plant.time(),
            phase: Phase::End.code(),
            end_reason: reason as u8,
            ..PlantRow::default()
        }
    }

    /// The control period [s].
    pub fn dt(&self) -> f64 {
        self.dt
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use platoon_model::{ExitCause, FaultSpec, Mode, ModeSet};

    fn scenario(faults: &[&str]) -> Scenario {
        let mut s = Scenario::paper_sim();
        s.time.duration = 1.0;
        s.faults = faults
            .iter()
            .map(|f| FaultSpec::parse(f).unwrap())
            .collect();
        s
    }

    /// Runs `s` with every asked agent answering a zero control; returns the rows and events
    /// of every step.
    fn run(s: &Scenario) -> (Vec<Vec<PlantRow>>, Vec<Event>) {
        let mut sched = StepSchedule::new(s, ActuationModel::Plant);
        sched.announce();
        let n = sched.vehicles();
        let mut rows = Vec::new();
        let mut events = Vec::new();
        let mut received = vec![None; n];
        for _ in 0..s.time.steps() {
            let start = sched.begin();
            for (v, slot) in received.iter_mut().enumerate() {
                *slot = start.ask[v].then(|| Control {
                    step: start.step,
                    vehicle: v as u32,
                    u: 0.1,
                    ..Control::default()
                });
            }
            let end = sched.end(&received);
            rows.push(end.rows.to_vec());
            events.extend_from_slice(end.events);
        }
        (rows, events)
    }

    #[test]
    fn a_killed_vehicle_is_not_asked_held_braked_and_parked_and_the_events_name_the_fault() {
        let mut s = scenario(&["kill:3@0.2"]);
        s.time.duration = 2.0;
        let (rows, events) = run(&s);
        assert_eq!(rows[199][3].received, 1);
        assert_eq!(rows[200][3].received, 0);
        assert_eq!(rows[200][3].delivered, 0);
        let modes = |k: usize| ModeSet::from_bits(rows[k][3].modes);
        assert!(modes(200).contains(Mode::Hold));
        assert!(modes(299).contains(Mode::Hold));
        assert!(modes(300).contains(Mode::Brake));
        // from about 3 m/s at 3 m/s^2: a second of braking, then it stands still
        let stopped = (300..2000).find(|&k| modes(k).contains(Mode::Standstill));
        let stopped = stopped.expect("stands still within the run");
        assert!((1280..1330).contains(&stopped), "{stopped}");
        assert_eq!(rows[stopped][3].applied.u, 0.0);
        let parked = rows[stopped + 1][3].vehicle;
        assert_eq!(parked.v, 0.0);
        assert_eq!(
            (rows[1999][3].vehicle.x, rows[1999][3].vehicle.y),
            (parked.x, parked.y)
        );
        assert_eq!(
            events[0].detail,
            EventDetail::FaultApplied {
                fault: platoon_model::FaultKind::Kill,
                index: 0,
                action: Some(ProcessAction::Kill)
            }
        );
        assert_eq!((events[0].step, events[0].vehicle), (200, Some(3)));
    }

    #[test]
    fn a_stall_is_not_asked_in_its_window_and_a_sensor_dropout_loses_the_predecessor() {
        let s = scenario(&["stall:2@0.1+0.05", "sensor:4@0.3+0.1,dropout=true"]);
        let (rows, events) = run(&s);
        assert_eq!(rows[99][2].received, 1);
        assert!((100..150).all(|k| rows[k][2].received == 0 && rows[k][2].delivered == 0));
        assert_eq!(rows[150][2].received, 1);
        assert!((300..400).all(|k| rows[k][4].sensor.has_predecessor == 0));
        assert_eq!(rows[400][4].sensor.has_predecessor, 1);
        let kinds: Vec<(&str, u64)> = events.iter().map(|e| (e.detail.kind(), e.step)).collect();
        assert_eq!(
            kinds,
            [
                ("fault_applied", 100),
                ("fault_ended", 150),
                ("fault_applied", 300),
                ("fault_ended", 400)
            ]
        );
    }

    #[test]
    fn without_faults_every_agent_is_asked_and_every_control_applied_as_received() {
        let s = scenario(&[]);
        let (rows, events) = run(&s);
        assert!(events.is_empty());
        for r in rows.iter().flatten() {
            assert_eq!((r.received, r.delivered, r.modes), (1, 1, 0));
            assert_eq!(r.applied.u, 0.1);
        }
    }

    #[test]
    fn regression_a_detection_between_two_steps_or_before_step_0_is_an_event_of_the_next_step() {
        // `begin` cleared every event, so a detection made between `end` of one step and
        // `begin` of the next (the plant takes the supervisor's notices there, and during the
        // announcement round) silenced the agent without any `fault_detected` in the recording.
        let s = scenario(&[]);
        let mut sched = StepSchedule::new(&s, ActuationModel::Plant);
        sched.announce();
        let none = vec![None; sched.vehicles()];
        sched.detected(2, Detection::Stopped { signal: 19 });
        let start = sched.begin();
        assert!(!start.ask[2], "a detected agent is not asked");
        let kinds = |events: &[Event]| -> Vec<(&'static str, u64, Option<u32>)> {
            events
                .iter()
                .map(|e| (e.detail.kind(), e.step, e.vehicle))
                .collect()
        };
        let end = sched.end(&none);
        assert_eq!(kinds(end.events), [("fault_detected", 0, Some(2))]);
        sched.detected(4, Detection::Stopped { signal: 19 });
        sched.begin();
        let end = sched.end(&none);
        assert_eq!(kinds(end.events), [("fault_detected", 1, Some(4))]);
        // handed out once: the next step starts without them
        sched.begin();
        assert!(sched.end(&none).events.is_empty());
    }

    #[test]
    fn detections_silence_an_agent_until_it_recovers() {
        let s = scenario(&[]);
        let mut sched = StepSchedule::new(&s, ActuationModel::Plant);
        sched.announce();
        let n = sched.vehicles();
        let none = vec![None; n];
        sched.begin();
        sched.detected(
            5,
            Detection::Stopped {
                signal: libc::SIGSTOP,
            },
        );
        sched.end(&none);
        let start = sched.begin();
        assert!(!start.ask[5] && start.deliver[5] && start.ask[4]);
        sched.recovered(5);
        let end = sched.end(&none);
        assert_eq!(end.events.len(), 1);
        assert_eq!(
            end.events[0].detail,
            EventDetail::Recovered { silent_steps: 1 }
        );
        assert!(sched.begin().ask[5]);
    }

    #[test]
    fn an_agent_that_joins_after_its_process_was_found_gone_is_asked_again_and_recovers() {
        let s = scenario(&[]);
        let mut sched = StepSchedule::new(&s, ActuationModel::Plant);
        sched.announce();
        let none = vec![None; sched.vehicles()];
        sched.begin();
        // a stopped agent is not gone: a join does not change it
        sched.detected(2, Detection::Stopped { signal: 19 });
        sched.rejoined(2);
        assert_eq!(sched.is_detected(2), Some(false));
        sched.detected(
            3,
            Detection::Exited {
                cause: ExitCause::Failed { status: 3 },
            },
        );
        sched.end(&none);
        let start = sched.begin();
        assert!(!start.ask[3] && !start.deliver[3]);
        sched.rejoined(3);
        assert_eq!(sched.is_detected(3), None);
        assert!(
            sched.end(&none).events.is_empty(),
            "no event before it answers"
        );
        let start = sched.begin();
        assert!(start.ask[3] && start.deliver[3], "asked from the next step");
        sched.accept(3);
        let end = sched.end(&none);
        assert_eq!(
            end.events[0].detail,
            EventDetail::Recovered { silent_steps: 2 }
        );
        sched.begin();
        sched.accept(3);
        assert!(sched.end(&none).events.is_empty(), "recovered once");
    }

    #[test]
    fn a_control_beyond_the_actuator_limits_is_refused_once_per_spell_without_silencing_its_agent()
    {
        let s = scenario(&[]);
        let mut sched = StepSchedule::new(&s, ActuationModel::Plant);
        let ok = Control {
            u: -s.plant.max_u,
            omega: s.plant.max_omega,
            omega_dot: -s.plant.max_omega,
            ..Control::default()
        };
        assert_eq!(
            sched.invalid_input(&ok),
            None,
            "the limits themselves are allowed"
        );
        for (bad, input) in [
            (Control { u: f64::NAN, ..ok }, ControlInput::U),
            (
                Control {
                    u: s.plant.max_u * 1.000001,
                    ..ok
                },
                ControlInput::U,
            ),
            (
                Control {
                    omega: f64::NEG_INFINITY,
                    ..ok
                },
                ControlInput::Omega,
            ),
            (
                Control {
                    omega_dot: 2.0 * s.plant.max_omega,
                    ..ok
                },
                ControlInput::OmegaDot,
            ),
        ] {
            match sched.invalid_input(&bad) {
                Some(Detection::InvalidControl { input: i, .. }) => assert_eq!(i, input),
                other => panic!("{bad:?}: {other:?}"),
            }
        }
        sched.announce();
        let none = vec![None; sched.vehicles()];
        sched.begin();
        let why = sched.invalid_input(&Control { u: f64::NAN, ..ok }).unwrap();
        sched.refuse(2, why);
        assert_eq!(
            sched.end(&none).events.len(),
            1,
            "the first refusal is an event"
        );
        assert!(sched.begin().ask[2], "a refusal does not silence the agent");
        sched.refuse(2, why);
        assert!(sched.end(&none).events.is_empty(), "one event per spell");
        sched.begin();
        sched.accept(2);
        let end = sched.end(&none);
        assert_eq!(
            end.events[0].detail,
            EventDetail::Recovered { silent_steps: 2 }
        );
    }
}
