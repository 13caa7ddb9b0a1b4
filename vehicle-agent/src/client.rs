//! Your own vehicle in Rust: the transport loop of the built-in agent process as a library.
//!
//! `platoon run --agent VEHICLE=COMMAND` starts COMMAND as vehicle VEHICLE's agent, with the
//! run in its environment (`docs/AGENT-PROTOCOL.md`, section 11). A Rust program brings an
//! [`Agent`] (the vehicle's brain: what it announces, what it makes of its neighbours'
//! beacons, what it commands at each step) and calls [`main`] (or [`run_from_env`], or
//! [`run`] with a run of its own choosing); the library joins the run, speaks the protocol
//! (ports, join, announcement, the order of publication, which beacons a step may use, stop,
//! signals) and exits 0 when the plant says stop.
//!
//! The easiest brain is the built-in one with a law of your own: the whole pipeline of
//! Algorithm 1 (curvature, alpha of (2), errors (3), coupling (8), the degraded modes) around
//! a [`PlatoonController`] ([`VehicleAgent::with_controller`]). A lockstep run stays a pure
//! function of the scenario and seed: a law that computes what a built-in law computes gives a
//! recording identical to the built-in run's, bit for bit (with the same declaration in its
//! beacons: [`VehicleAgent::declaring_coupled_law`]).
//!
//! ```no_run
//! use platoon_model::ObserverTelemetry;
//! use vehicle_agent::{client, Command, FollowerStep, PlatoonController, ProposedLaw, VehicleAgent};
//!
//! /// The paper's proposed law, with its command halved (a law of your own goes here).
//! #[derive(Clone)]
//! struct Gentle(ProposedLaw);
//!
//! impl PlatoonController for Gentle {
//!     fn control(&mut self, step: &FollowerStep, telemetry: &mut ObserverTelemetry) -> Command {
//!         let c = self.0.control(step, telemetry);
//!         Command { u: 0.5 * c.u, omega: c.omega }
//!     }
//! }
//!
//! fn main() -> std::process::ExitCode {
//!     client::main(|scenario, vehicle| {
//!         let law = ProposedLaw::new(&scenario.controller, true, scenario.time.dt);
//!         // it runs the coupled law of (8) on the errors (3): a proposed vehicle ahead may
//!         // couple its errors (a law of your own does not declare it unless it says so)
//!         VehicleAgent::with_controller(scenario, vehicle, Gentle(law))
//!             .declaring_coupled_law(true)
//!     })
//! }
//! ```
//!
//! [`PlatoonController`]: crate::PlatoonController

pub use crate::process::Agent;
use crate::process::{check_vehicle, run_loop, AgentProcessError};
use platoon_ipc::{RunEnvironment, RunEnvironmentError, RunNamespace};
use platoon_model::Scenario;
use std::process::ExitCode;

/// Why a client agent stopped before the plant said stop.
#[derive(Debug, thiserror::Error)]
pub enum ClientError {
    /// The program was not started by `platoon run`, or its environment is malformed.
    #[error(transparent)]
    Environment(#[from] RunEnvironmentError),
    /// The environment names no vehicle (it is the plant's, not an agent's).
    #[error("the environment variable {} is not set: this program is started by `platoon run --agent VEHICLE=COMMAND`", platoon_ipc::environment::ENV_VEHICLE)]
    NoVehicle,
    /// The run failed: iceoryx2, the plant, a signal, or a vehicle the platoon lacks.
    #[error(transparent)]
    Agent(#[from] AgentProcessError),
}

impl ClientError {
    /// The exit status for this error: 2 for a program started outside a run or for a vehicle
    /// the platoon lacks (bad input), 1 for a run that failed.
    pub fn exit_code(&self) -> u8 {
        match self {
            ClientError::Environment(_)
            | ClientError::NoVehicle
            | ClientError::Agent(AgentProcessError::NoSuchVehicle { .. }) => 2,
            ClientError::Agent(_) => 1,
        }
    }
}

/// Runs `agent` as vehicle `vehicle` of `scenario` in namespace `ns` until the plant says
/// stop, and returns the number of control steps it computed. In `realtime`, a `delay` fault
/// of the scenario makes the agent sleep that long before it publishes (in lockstep the plant
/// applies it).
pub fn run<A: Agent + ?Sized>(
    agent: &mut A,
    scenario: &Scenario,
    ns: &RunNamespace,
    vehicle: usize,
    realtime: bool,
) -> Result<u64, AgentProcessError> {
    run_loop(agent, scenario, ns, vehicle, realtime, false)
}

/// Reads the run from the environment `platoon run` gave the program, makes the agent with
/// `make(scenario, vehicle)` and [`run`]s it.
pub fn run_from_env<A: Agent>(make: impl FnOnce(&Scenario, u32) -> A) -> Result<u64, ClientError> {
    let env = RunEnvironment::from_env()?;
    let vehicle = vehicle_of(&env)?;
    let mut agent = make(&env.scenario, vehicle as u32);
    Ok(run(
        &mut agent,
        &env.scenario,
        &env.ns,
        vehicle,
        env.realtime,
    )?)
}

/// The whole `main` of an agent program: [`run_from_env`] with iceoryx2's own logging at
/// errors only (`PLATOON_IOX_LOG` to change), the error on stderr, and the exit status: 0
/// when the plant said stop, else [`ClientError::exit_code`].
pub fn main<A: Agent>(make: impl FnOnce(&Scenario, u32) -> A) -> ExitCode {
    platoon_ipc::quiet_iceoryx2();
    match run_from_env(make) {
        Ok(_) => ExitCode::SUCCESS,
        Err(e) => {
            let program = std::env::args().next().unwrap_or_default();
            eprintln!("{program}: error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}

/// The vehicle of an agent's environment, one of the platoon's.
fn vehicle_of(env: &RunEnvironment) -> Result<usize, ClientError> {
    let vehicle = env.vehicle.ok_or(ClientError::NoVehicle)?;
    check_vehicle(&env.scenario, vehicle)?;
    Ok(vehicle)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn environment(vehicle: Option<usize>) -> RunEnvironment {
        let scenario = Scenario::paper_sim();
        RunEnvironment {
            ns: RunNamespace::existing("plt0x00000000_".into(), &scenario),
            scenario,
            scenario_path: PathBuf::from("/nowhere.toml"),
            vehicle,
            realtime: false,
        }
    }

    #[test]
    fn the_vehicle_comes_from_the_environment_and_must_be_one_of_the_platoon() {
        // paper-sim: the leader and 6 followers
        assert_eq!(vehicle_of(&environment(Some(0))).unwrap(), 0);
        assert_eq!(vehicle_of(&environment(Some(6))).unwrap(), 6);
        let e = vehicle_of(&environment(Some(7))).unwrap_err();
        assert!(
            matches!(
                e,
                ClientError::Agent(AgentProcessError::NoSuchVehicle {
                    vehicle: 7,
                    followers: 6
                })
            ),
            "{e:?}"
        );
        assert_eq!(e.exit_code(), 2);
        let e = vehicle_of(&environment(None)).unwrap_err();
        assert!(matches!(e, ClientError::NoVehicle));
        assert!(e.to_string().contains("PLATOON_VEHICLE is not set"), "{e}");
        assert_eq!(e.exit_code(), 2);
    }

    #[test]
    fn outside_a_run_the_error_names_the_missing_variable_and_a_failed_run_exits_1() {
        let e = ClientError::from(RunEnvironmentError::Missing("PLATOON_SCENARIO"));
        assert!(e.to_string().contains("PLATOON_SCENARIO is not set"), "{e}");
        assert_eq!(e.exit_code(), 2);
        assert_eq!(
            ClientError::from(AgentProcessError::Terminated).exit_code(),
            1
        );
    }

    #[test]
    fn a_custom_law_computing_the_built_in_one_gives_the_built_in_outputs_bit_for_bit() {
        use crate::agent::VehicleAgent;
        use crate::laws::{Command, FollowerStep, PlatoonController};
        use crate::method::Law;
        use crate::neighbours::Side;
        use crate::output::AgentOutput;
        use platoon_model::ObserverTelemetry;
        use platoon_model::{Beacon, SensorSample};
        // a law of the user's own that only passes through the built-in one
        #[derive(Clone)]
        struct Through(Law);
        impl PlatoonController for Through {
            fn control(&mut self, k: &FollowerStep, tm: &mut ObserverTelemetry) -> Command {
                self.0.control(k, tm)
            }
        }
        let s = Scenario::paper_sim();
        let id = 3;
        let mut built_in = VehicleAgent::new(&s, id);
        // it computes what the proposed law computes, and says so in its beacons
        let mut custom = VehicleAgent::with_controller(&s, id, Through(Law::built_in(&s, id)))
            .declaring_coupled_law(true);
        assert!(matches!(
            &custom,
            VehicleAgent::Follower(f) if format!("{f:?}").contains("Custom(CustomLaw(..))")
        ));
        let sensor = |k: u64| SensorSample {
            step: k,
            vehicle: id,
            has_predecessor: 1,
            predecessor: platoon_model::geometry::RelativePose {
                x: 0.6 - 1e-4 * k as f64,
                y: 0.05,
                theta: 0.01,
            },
            v: 2.9,
            ..SensorSample::default()
        };
        let agents: [&mut dyn Agent; 2] = [&mut built_in, &mut custom];
        let mut outputs = Vec::new();
        for a in agents {
            let announced = AgentOutput {
                beacon: a.announce(&sensor(0)),
                ..AgentOutput::default()
            };
            let mut out = vec![announced];
            // a gap of 2 s re-initialises the law (from a copy of the one constructed)
            for k in (0..300).chain(2300..2400) {
                let b = Beacon {
                    step: k.max(1) - 1,
                    announce: u8::from(k == 0),
                    vehicle: id - 1,
                    v: 3.0,
                    omega: 0.2,
                    ..Beacon::default()
                };
                a.receive(Side::Predecessor, &b);
                a.receive(
                    Side::Rear,
                    &Beacon {
                        vehicle: id + 1,
                        coupled_law: 1,
                        e_x: 0.01,
                        ..b
                    },
                );
                out.push(a.step(&sensor(k)));
            }
            outputs.push(out);
        }
        assert_eq!(outputs[0], outputs[1]);
    }
}
