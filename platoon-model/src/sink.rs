//! One step's data goes to every consumer (recorder, metrics, progress) through one interface,
//! [`StepSink`], fed by the fused runner and by the collector of a process run alike.
//!
//! [`Fanout`] also derives the events that follow from the data itself, the same way in every
//! mode: mode changes (from the plant's and the agents' mode sets), collisions (from the
//! bumper-to-bumper gaps of the truth), agent re-initialisations and announcements.

use crate::geometry::{bumper_gap, Posture};
use crate::{
    AgentRecord, Event, EventDetail, Mode, ModeSet, Phase, PlantRow, Scenario, TruthSample,
};

/// What happened at one step, as every consumer sees it.
#[derive(Debug, Clone, Copy)]
pub struct StepView<'a> {
    pub step: u64,
    pub t: f64,
    pub truth: &'a TruthSample,
    /// Per vehicle: what the plant measured, sent, received and applied.
    pub rows: &'a [PlantRow],
    /// Per vehicle: what its agent published for this step (`None`: nothing).
    pub agents: &'a [Option<AgentRecord>],
}

/// Why a sink could not take a step (a recording that cannot be written).
pub type SinkError = Box<dyn std::error::Error + Send + Sync>;

/// A consumer of a run's steps and events.
pub trait StepSink {
    /// A step, complete: truth, plant rows and agent records.
    fn step(&mut self, view: &StepView<'_>) -> Result<(), SinkError>;

    /// An event (of the plant, the supervisor, or derived from the data).
    fn event(&mut self, event: &Event) -> Result<(), SinkError>;

    /// An agent's record that arrived after its step was closed (real time), taken at
    /// simulation time `t`.
    fn extra_record(&mut self, _t: f64, _record: &AgentRecord) -> Result<(), SinkError> {
        Ok(())
    }

    /// A log line of a process of the run, at simulation time `t`.
    fn log(&mut self, _t: f64, _line: &LogLine<'_>) -> Result<(), SinkError> {
        Ok(())
    }

    /// Makes what was taken so far durable (a recording closes its chunk).
    fn flush(&mut self) -> Result<(), SinkError> {
        Ok(())
    }
}

/// Events worth a line in a run's summary: faults, detections, mode changes, collisions,
/// unexpected exits; not deadline misses (counted), process starts or announcements.
pub fn notable(e: &Event) -> bool {
    match &e.detail {
        EventDetail::DeadlineMiss {}
        | EventDetail::StepLatency { .. }
        | EventDetail::LinkLatency { .. }
        | EventDetail::ProcessStart { .. }
        | EventDetail::Announce { .. } => false,
        EventDetail::ProcessExit {
            cause, scheduled, ..
        } => !scheduled && !cause.is_success(),
        _ => true,
    }
}

/// Keeps the [`notable`] events.
#[derive(Debug, Default)]
pub struct NotableEvents(pub Vec<Event>);

impl StepSink for NotableEvents {
    fn step(&mut self, _view: &StepView<'_>) -> Result<(), SinkError> {
        Ok(())
    }

    fn event(&mut self, e: &Event) -> Result<(), SinkError> {
        if notable(e) {
            self.0.push(e.clone());
        }
        Ok(())
    }
}

/// One log record of a process, as parsed from its stderr.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LogLine<'a> {
    /// Foxglove level: 1 DEBUG, 2 INFO, 3 WARNING, 4 ERROR, 5 FATAL.
    pub level: u8,
    /// `process` or `process/target`.
    pub name: &'a str,
    pub file: &'a str,
    pub line: u32,
    pub message: &'a str,
}

/// Derives the events that follow from the data (module docs).
#[derive(Debug, Clone)]
pub struct EventDeriver {
    /// Of vehicles 0..=n [m].
    lengths: Vec<f64>,
    dt: f64,
    /// Per vehicle: the modes in force and since when each was entered.
    modes: Vec<(ModeSet, [u64; Mode::ALL.len()])>,
    /// Per follower: a collision in progress (since, smallest gap).
    collisions: Vec<Option<(u64, f64)>>,
    out: Vec<Event>,
}

impl EventDeriver {
    pub fn new(scenario: &Scenario) -> Self {
        let n = scenario.platoon.followers + 1;
        EventDeriver {
            lengths: scenario.vehicle_lengths(),
            dt: scenario.time.dt,
            modes: vec![(ModeSet::EMPTY, [0; Mode::ALL.len()]); n],
            collisions: vec![None; n],
            out: Vec::new(),
        }
    }

    /// The modes of a vehicle at a step: the plant's, and its agent's if it published (a
    /// silent agent has none).
    pub fn modes_of(row: &PlantRow, record: Option<&AgentRecord>) -> ModeSet {
        let agent = record
            .filter(|r| r.has_telemetry != 0)
            .map_or(ModeSet::EMPTY, |r| ModeSet::from_bits(r.telemetry.modes));
        ModeSet::from_bits(row.modes).union(agent)
    }

    /// The events of `view`, in a fixed order: per vehicle, modes left, modes entered,
    /// re-initialisation, collision.
    pub fn derive(&mut self, view: &StepView<'_>) -> &[Event] {
        self.out.clear();
        let (k, t) = (view.step, view.t);
        for (v, row) in view.rows.iter().enumerate() {
            let record = view.agents.get(v).and_then(Option::as_ref);
            let now = Self::modes_of(row, record);
            let (before, since) = &mut self.modes[v];
            for m in Mode::ALL {
                let (was, is) = (before.contains(m), now.contains(m));
                if was && !is {
                    let duration_s = (k - since[m as usize]) as f64 * self.dt;
                    self.out.push(Event::new(
                        k,
                        t,
                        Some(v as u32),
                        EventDetail::ModeLeft {
                            mode: m,
                            duration_s,
                        },
                    ));
                }
            }
            for m in Mode::ALL {
                if !before.contains(m) && now.contains(m) {
                    since[m as usize] = k;
                    self.out.push(Event::new(
                        k,
                        t,
                        Some(v as u32),
                        EventDetail::ModeEntered { mode: m },
                    ));
                }
            }
            *before = now;
            if let Some(r) = record {
                if r.has_telemetry != 0 && r.telemetry.skipped_steps > 0 {
                    self.out.push(Event::new(
                        k,
                        t,
                        Some(v as u32),
                        EventDetail::Reinitialised {
                            skipped_steps: u64::from(r.telemetry.skipped_steps),
                        },
                    ));
                }
            }
            if v > 0 && v < view.truth.vehicles.len() {
                let gap = gap_of(view.truth, v, &self.lengths);
                match (&mut self.collisions[v], gap < 0.0) {
                    (None, true) => {
                        self.collisions[v] = Some((k, gap));
                        self.out.push(Event::new(
                            k,
                            t,
                            Some(v as u32),
                            EventDetail::Collision { gap_m: gap },
                        ));
                    }
                    (Some((_, min)), true) => *min = min.min(gap),
                    (Some((since, min)), false) => {
                        let e = EventDetail::CollisionEnded {
                            min_gap_m: *min,
                            duration_s: (k - *since) as f64 * self.dt,
                        };
                        self.collisions[v] = None;
                        self.out.push(Event::new(k, t, Some(v as u32), e));
                    }
                    (None, false) => {}
                }
            }
        }
        &self.out
    }
}

/// The bumper-to-bumper gap of follower `v` to its predecessor in `truth` [m], `lengths`
/// those of vehicles 0..=n.
pub fn gap_of(truth: &TruthSample, v: usize, lengths: &[f64]) -> f64 {
    let p = |i: usize| {
        let s = &truth.vehicles[i];
        Posture::new(s.x, s.y, s.theta)
    };
    bumper_gap(&p(v), &p(v - 1), lengths[v], lengths[v - 1])
}

/// The announcement of an agent as an event.
pub fn announce_event(r: &AgentRecord) -> Option<Event> {
    (r.phase == Phase::Announce.code()).then(|| {
        let b = &r.beacon;
        Event::new(
            0,
            0.0,
            Some(r.vehicle),
            EventDetail::Announce {
                v: b.v,
                omega: b.omega,
                e_x: b.e_x,
                e_y: b.e_y,
                e_theta: b.e_theta,
            },
        )
    })
}

/// Sends every step and event to a list of sinks, with the derived events.
pub struct Fanout<'a> {
    pub sinks: Vec<&'a mut dyn StepSink>,
    deriver: EventDeriver,
}

impl<'a> Fanout<'a> {
    pub fn new(scenario: &Scenario, sinks: Vec<&'a mut dyn StepSink>) -> Self {
        Fanout {
            sinks,
            deriver: EventDeriver::new(scenario),
        }
    }

    pub fn event(&mut self, e: &Event) -> Result<(), SinkError> {
        for s in self.sinks.iter_mut() {
            s.event(e)?;
        }
        Ok(())
    }

    /// The step, then the events derived from it.
    pub fn step(&mut self, view: &StepView<'_>) -> Result<(), SinkError> {
        for s in self.sinks.iter_mut() {
            s.step(view)?;
        }
        let derived = self.deriver.derive(view);
        for e in derived {
            for s in self.sinks.iter_mut() {
                s.event(e)?;
            }
        }
        Ok(())
    }

    /// A record outside a step, taken at time `t`: an announcement (an event), or a late
    /// record.
    pub fn extra_record(&mut self, t: f64, r: &AgentRecord) -> Result<(), SinkError> {
        if let Some(e) = announce_event(r) {
            return self.event(&e);
        }
        for s in self.sinks.iter_mut() {
            s.extra_record(t, r)?;
        }
        Ok(())
    }

    pub fn log(&mut self, t: f64, line: &LogLine<'_>) -> Result<(), SinkError> {
        for s in self.sinks.iter_mut() {
            s.log(t, line)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ErrorTruth, VehicleTruth};

    fn truth(step: u64, xs: &[f64]) -> TruthSample {
        TruthSample {
            step,
            t: step as f64 * 0.001,
            vehicles: xs
                .iter()
                .enumerate()
                .map(|(i, &x)| VehicleTruth {
                    id: i as u32,
                    x,
                    ..VehicleTruth::default()
                })
                .collect(),
            errors: (1..xs.len())
                .map(|i| ErrorTruth {
                    id: i as u32,
                    ..ErrorTruth::default()
                })
                .collect(),
        }
    }

    #[test]
    fn modes_and_collisions_become_entered_left_events_with_durations() {
        let mut s = Scenario::paper_sim();
        s.platoon.followers = 2;
        let mut d = EventDeriver::new(&s);
        let rows = |hold: bool| {
            let mut r = vec![PlantRow::default(); 3];
            r[2].modes = ModeSet::EMPTY.with(Mode::Hold, hold).bits();
            r
        };
        let agents = vec![None; 3];
        let mut kinds = Vec::new();
        for k in 0..10u64 {
            // vehicle 2 holds over steps 3..6; it touches vehicle 1 (gap < 0) over 5..8
            let t = truth(k, &[2.0, 1.0, if (5..8).contains(&k) { 0.8 } else { 0.5 }]);
            let r = rows((3..6).contains(&k));
            let view = StepView {
                step: k,
                t: t.t,
                truth: &t,
                rows: &r,
                agents: &agents,
            };
            for e in d.derive(&view) {
                kinds.push((e.step, e.vehicle, e.detail.clone()));
            }
        }
        // a gap of -0.1 m from differences of positions of order 1 m, and 3 steps of 1 ms:
        // rounding of a few operations (1e-16), far below a step's 1e-3
        let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
        assert_eq!(kinds.len(), 4, "{kinds:?}");
        assert_eq!(
            kinds[0],
            (3, Some(2), EventDetail::ModeEntered { mode: Mode::Hold })
        );
        assert!(
            matches!(kinds[1], (5, Some(2), EventDetail::Collision { gap_m }) if close(gap_m, -0.1))
        );
        assert!(matches!(
            kinds[2],
            (6, Some(2), EventDetail::ModeLeft { mode: Mode::Hold, duration_s }) if close(duration_s, 0.003)
        ));
        assert!(matches!(
            kinds[3],
            (8, Some(2), EventDetail::CollisionEnded { min_gap_m, duration_s })
                if close(min_gap_m, -0.1) && close(duration_s, 0.003)
        ));
    }
}
