//! The plant: true states of the leader and the n followers under eq. (1), integrated with
//! RK4 while each vehicle's control is held over the sample; what the onboard sensors measure;
//! and the ground truth (`/plant/truth`).
//!
//! Per step k the plant is used in this order: [`Plant::truth`] and [`Plant::sense`] describe
//! the state at t_k, then [`Plant::apply`] integrates to t_k+1 with the controls of step k.
//!
//! ```
//! use plant::Plant;
//! use platoon_model::{Control, Scenario, SensorSample};
//! let scenario = Scenario::paper_sim();
//! let mut plant = Plant::new(&scenario);
//! let mut sensors = vec![SensorSample::default(); plant.vehicles()];
//! plant.sense(&mut sensors, &scenario.fault_schedule());
//! assert_eq!(sensors[1].has_predecessor, 1);
//! let controls = vec![Control::default(); plant.vehicles()];
//! plant.apply(&controls);
//! assert_eq!(plant.step(), 1);
//! ```

mod actuation;
mod disturbance;
#[cfg(test)]
mod disturbance_truth_tests;
mod noise;
mod plant;
mod process;
mod schedule;

pub use actuation::{Actuator, Silence};
pub use disturbance::{evaluate as evaluate_profile, DisturbanceValues, VehicleDisturbances};
pub use noise::{apply_burst, burst_normal, SensorNoise};
pub use plant::{rk4_step, truth_diverged, Plant, VehicleState, DIVERGENCE_LIMIT_M};
pub use process::{run_plant_process, Pacing, PlantProcessError};
pub use schedule::{ActuationModel, StepEnd, StepSchedule, StepStart};
