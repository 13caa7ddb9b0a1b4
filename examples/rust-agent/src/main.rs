//! A vehicle of your own, in Rust: `platoon run --agent 2=path/to/platoon-example-agent`
//! makes this program vehicle 2's agent. It keeps the whole built-in follower pipeline
//! (curvature, alpha, the errors (3), the coupling (8), the degraded modes) and brings its own
//! control law, [`SafeLaw`]. `vehicle_agent::client` speaks the protocol.
//!
//! Build it with `cargo build --release -p platoon-example-agent`.

use platoon_model::{ObserverTelemetry, Scenario};
use vehicle_agent::{client, Command, FollowerStep, PlatoonController, ProposedLaw, VehicleAgent};

/// The law of this vehicle: the paper's proposed law (AISMDOB, (22)-(28)) with a safety net,
/// never a non-finite command (it brakes instead, to a standstill at most). Put your own law in `control`: a
/// [`FollowerStep`] holds everything a follower knows at a step (own speed, the errors (3) and
/// coupled errors (8), Phi of (7), the predecessor's motion); the [`Command`] is the
/// acceleration `u` and the angular velocity `omega` of the model (1).
///
/// As long as the net never catches anything, this vehicle computes what the built-in one
/// computes (and declares the coupled law in its beacons as the built-in one does), and a
/// lockstep run is bit for bit the all-built-in run.
#[derive(Clone)]
struct SafeLaw {
    proposed: ProposedLaw,
    brake: f64,
    h: f64,
}

impl SafeLaw {
    fn new(scenario: &Scenario) -> Self {
        SafeLaw {
            // the gains of the scenario's `[controller]`; `true`: the adaptive observer
            proposed: ProposedLaw::new(&scenario.controller, true, scenario.time.dt),
            brake: scenario.degraded.brake_deceleration,
            h: scenario.time.dt,
        }
    }
}

impl PlatoonController for SafeLaw {
    fn control(&mut self, step: &FollowerStep, telemetry: &mut ObserverTelemetry) -> Command {
        let c = self.proposed.control(step, telemetry);
        // `Command::new` refuses a value that is not finite (`NonFiniteCommand` names it)
        Command::new(c.u, c.omega)
            .or_else(|_| Command::new(-self.brake.min(step.v.max(0.0) / self.h), 0.0))
            .unwrap_or_default()
    }
}

fn main() -> std::process::ExitCode {
    // The run (scenario, vehicle, iceoryx2 namespace, pacing) comes from the environment
    // `platoon run` gives its agents; exit status 0 when the plant says stop.
    // It runs the proposed law on the errors (3) and the coupling (8), and says so in its
    // beacons: a proposed vehicle ahead couples its errors into (8) (a law of your own does not
    // declare it unless it says so, and the vehicle ahead then acts as the tail towards it).
    client::main(|scenario, vehicle| {
        VehicleAgent::with_controller(scenario, vehicle, SafeLaw::new(scenario))
            .declaring_coupled_law(true)
    })
}
