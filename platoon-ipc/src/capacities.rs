//! How big a run's services are: the ports and nodes they hold ([`Capacities`], from the
//! platoon size and its fault schedule) and the buffers of each stream.

use platoon_model::topics::{self, Stream};
use platoon_model::{Scenario, MAX_LINK_RESTARTS};

/// Samples an agent's sensor ring holds (it takes the newest).
pub const SENSOR_RING: usize = 4;
/// Samples the plant buffers per agent on its control stream: it consumes one per step.
pub const CONTROL_BUFFER: usize = 8;
/// Samples of the supervisor's request and notice streams.
const SUPERVISION_BUFFER: usize = 64;
/// Samples the recorder buffers per publisher before a lagging recorder slows the platoon:
/// 4096 for small platoons, less for large ones (every publisher's shared-memory segment is
/// sized for it), at least 512.
pub fn collector_buffer(vehicles: usize) -> usize {
    (65_536 / vehicles.max(1)).clamp(512, 4096)
}

/// How many ports and nodes the services of a run must hold. A restarted agent is a new
/// process with new ports, and a killed agent's ports stay registered until the run ends, so
/// every restart adds to the counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Capacities {
    /// Vehicles, leader included (n + 1).
    pub vehicles: usize,
    /// Agent processes started after the first ones: scheduled restarts, and the bridges a
    /// remote vehicle's lost links may start again
    /// ([`MAX_LINK_RESTARTS`] each).
    pub restarts: usize,
    /// Bridge processes that may run (a remote vehicle's first and its restarts): each has a
    /// second node (its thread towards Zenoh).
    pub bridges: usize,
    /// Beacons an agent's V2V ring holds per neighbour.
    pub v2v_ring: usize,
}

impl Capacities {
    pub fn for_scenario(s: &Scenario) -> Capacities {
        Capacities {
            vehicles: s.platoon.followers + 1,
            restarts: s.fault_schedule().total_restarts() as usize
                + s.remote.vehicles.len() * MAX_LINK_RESTARTS,
            bridges: s.remote.vehicles.len() * (1 + MAX_LINK_RESTARTS),
            v2v_ring: s.link_window_steps() as usize + 2,
        }
    }

    /// Processes that can be alive or registered at once: supervisor, plant, agents.
    pub(crate) fn nodes(&self) -> usize {
        self.vehicles + self.restarts + self.bridges + 8
    }

    /// Incarnations of one agent's ports.
    pub(crate) fn incarnations(&self) -> usize {
        1 + self.restarts
    }

    pub fn tick_listeners(&self) -> usize {
        self.vehicles + self.restarts + 4
    }

    pub(crate) fn done_notifiers(&self) -> usize {
        self.vehicles + self.restarts + 4
    }

    /// (publishers, subscribers, subscriber buffer, delivery) of `stream`.
    pub(crate) fn ports(&self, stream: &Stream) -> (usize, usize, usize) {
        let record = collector_buffer(self.vehicles);
        match stream.pattern {
            p if p == topics::SENSOR.pattern => (1, self.incarnations() + 1, SENSOR_RING),
            p if p == topics::V2V.pattern => (
                self.incarnations(),
                2 * self.incarnations() + 1,
                self.v2v_ring,
            ),
            p if p == topics::CONTROL.pattern => (self.incarnations(), 2, CONTROL_BUFFER),
            p if p == topics::RECORD.pattern => (self.incarnations(), 2, record),
            p if p == topics::PLANT.pattern || p == topics::EVENTS.pattern => (1, 2, record),
            _ => (1, 2, SUPERVISION_BUFFER),
        }
    }
}
