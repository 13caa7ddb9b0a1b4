//! A vehicle's agent ([`VehicleAgent`]): the leader (vehicle 0) or a follower.

use crate::follower::FollowerAgent;
use crate::laws::PlatoonController;
use crate::leader::LeaderAgent;
use crate::neighbours::Side;
use crate::output::AgentOutput;
use platoon_model::{Beacon, Scenario, SensorSample};

/// The leader (vehicle 0) drives the reference; followers run the scenario's method.
#[allow(clippy::large_enum_variant)] // one agent per process, held by value
#[derive(Debug, Clone)]
pub enum VehicleAgent {
    Leader(LeaderAgent),
    Follower(FollowerAgent),
}

impl VehicleAgent {
    pub fn new(scenario: &Scenario, id: u32) -> Self {
        if id == 0 {
            VehicleAgent::Leader(LeaderAgent::new(scenario))
        } else {
            VehicleAgent::Follower(FollowerAgent::new(scenario, id))
        }
    }

    /// Vehicle `id` of `scenario` with a law of the user's own
    /// ([`FollowerAgent::with_controller`]); the leader (id 0) drives the reference and has no
    /// use for `law`.
    pub fn with_controller<L: PlatoonController + Clone + Send + 'static>(
        scenario: &Scenario,
        id: u32,
        law: L,
    ) -> Self {
        if id == 0 {
            VehicleAgent::Leader(LeaderAgent::new(scenario))
        } else {
            VehicleAgent::Follower(FollowerAgent::with_controller(scenario, id, law))
        }
    }

    /// Declares in the follower's beacons that it runs the coupled law of (8) with the
    /// error definition (3), or not ([`FollowerAgent::declaring_coupled_law`]): a law of the
    /// user's own does not unless it says so here. The leader has nothing to declare.
    pub fn declaring_coupled_law(self, declares: bool) -> Self {
        match self {
            VehicleAgent::Follower(f) => VehicleAgent::Follower(f.declaring_coupled_law(declares)),
            leader => leader,
        }
    }

    /// The beacon sent before step 0.
    pub fn announce(&mut self, sensor: &SensorSample) -> Beacon {
        match self {
            VehicleAgent::Leader(_) => Beacon {
                step: 0,
                vehicle: 0,
                announce: 1,
                v: sensor.v,
                omega: sensor.omega,
                ..Beacon::default()
            },
            VehicleAgent::Follower(f) => f.announce(sensor),
        }
    }

    /// A neighbour's beacon arrived (the leader has no use for them).
    pub fn receive(&mut self, side: Side, b: &Beacon) {
        if let VehicleAgent::Follower(f) = self {
            f.receive(side, b);
        }
    }

    /// One control step with the beacons received so far.
    pub fn step(&mut self, sensor: &SensorSample) -> AgentOutput {
        match self {
            VehicleAgent::Leader(l) => l.step(sensor),
            VehicleAgent::Follower(f) => f.step(sensor),
        }
    }
}
