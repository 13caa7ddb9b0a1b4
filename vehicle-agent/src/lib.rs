//! Vehicle agents: the virtual leader driving the reference profile (40)/(44), and the
//! followers running one of the paper's platoon control methods.
//!
//! An agent sees only its own sensor sample and the beacons its neighbours sent over V2V (the
//! previous step's, nominally); never the ground truth. The same code runs in the in-process
//! (`fused`) runner and in a vehicle-agent process.
//!
//! # Where each equation is
//! | paper | function |
//! |---|---|
//! | (2) target posture, alpha | [`platoon_model::geometry::target_posture`], [`platoon_model::geometry::arc_angle`] |
//! | (3) relative posture errors | [`platoon_model::geometry::relative_errors_from_sensed`] |
//! | (7) Phi | [`phi`] |
//! | (8), (37) coupled errors, Q, the norm of Q^-1 against n | [`coupled_error`], [`coupling_matrix`], [`coupling_gain`] |
//! | (9) e-bar-theta | in [`ProposedLaw`] and [`SmcLaw`] (`e_theta - theta_pse`) |
//! | (13)-(14) Gamma | in [`ProposedLaw`] |
//! | (15)-(20) AISMDOB | [`Aismdob::estimate`], [`Aismdob::advance`]; over skipped samples [`Aismdob::propagate`] |
//! | (22) X, Y | [`ProposedLaw`], with [`robust_term`] |
//! | (24) v_pse, theta_pse | [`pseudo_variables`] |
//! | (28) omega, u | [`ProposedLaw`], [`velocity_input`] |
//! | (39) C2 | [`SmcLaw`] |
//! | (40), (44) leader | [`LeaderReference`] |
//! | ref. [24] C3 | [`LookAheadLaw`] |
//!
//! # Which test checks each equation
//! One test per equation at a generic point (every input non-zero, asymmetric; Delta-hat,
//! alpha, alpha-dot, q and the rear errors non-zero), against values written out by hand from
//! the printed equation, tolerance 1e-12 relative (1e-9 for the finite-difference checks of the
//! dynamics). `scripts/mutate-laws.py` flips the sign of each term of (13), (22), (27), (28),
//! (24), (39) one at a time and checks that these tests fail (`docs/MUTATION-CHECK.md`).
//!
//! | paper | test (module `equation_tests` of the crate, of `laws` or of `observer`) |
//! |---|---|
//! | (2) | `eq_2_target_posture_and_arc_angle_have_each_term_of_the_printed_form`, `eq_2_3_7_8_the_follower_pipeline_feeds_the_law_the_printed_alpha_errors_phi_and_coupling` |
//! | (3) | `eq_3_relative_errors_rotate_the_offset_from_the_target_by_theta_minus_alpha`, the pipeline test |
//! | (4)-(6) | `eq_4_to_6_error_dynamics_with_disturbances_are_v_terms_plus_phi_plus_delta` (long and short forms, disturbances of (1) non-zero) |
//! | (7) | `laws::eq_7_phi_has_each_term_of_the_printed_definition_at_a_generic_point`; delta of (7) in the (4)-(6) test; the pipeline test |
//! | (8) | `laws::eq_8_coupled_error_is_lambda_own_minus_q_rear_at_a_generic_point`, the pipeline test |
//! | (9) | `laws::eq_9_e_bar_theta_is_e_theta_minus_the_pseudo_heading_of_the_estimates` |
//! | (10)-(12), (14) | `eq_10_to_14_coupled_error_dynamics_are_the_laws_gamma_plus_the_lumped_disturbance` |
//! | (13) | `laws::eq_13_gamma_has_each_term_of_the_printed_definition_and_drives_the_prediction_15`, the (10)-(14) and pipeline tests |
//! | (15)-(20) | `observer::eq_15_to_20_explicit_observer_sample_has_each_term_of_the_printed_observer`, `observer::eq_17_to_20_implicit_observer_sample_off_the_surface_has_each_term`, `observer::eq_17_to_20_implicit_observer_sample_reaching_the_surface_lands_on_s_bar_zero`, `observer::eq_17_frozen_for_c1_the_ismdob_keeps_gamma_hat`; (15) in the law also by the (13) test; over skipped samples `observer::regression_a_stall_of_k_steps_advances_the_observer_over_k_plus_1_periods` |
//! | (21) | `laws::eq_21_the_closed_loop_x_y_rows_are_gamma_plus_delta_with_x_y_of_22` |
//! | (22) | `laws::eq_22_and_24_x_y_lines_have_each_term_of_the_printed_law_at_a_generic_point`; the `leader_speed` variant (Phi of (7) with v_0): `laws::variant_leader_speed_eq_22_x_y_lines_feed_forward_eq_7_phi_of_v0_while_eq_13_gamma_keeps_v_pred`, `variant_leader_speed_the_pipeline_feeds_forward_eq_7_phi_with_the_leaders_speed_of_eq_40` |
//! | (37) Q^-1 norm | `laws::tests::coupling_gain_is_the_infinity_norm_of_q_inverse_of_eq_37_and_grows_with_n_iff_q_ge_lambda` |
//! | (23) | `laws::eq_23_the_rotated_residuals_vanish_on_the_pseudo_velocity_of_the_law` |
//! | (24) | the (22) test; `laws::tests::pseudo_variables_of_eq_24_zero_the_residuals_xi_of_eq_26` |
//! | (25) | `laws::eq_25_theta_equals_its_half_angle_form_on_the_laws_pseudo_heading` |
//! | (26) | `laws::eq_26_xi_is_the_velocity_error_and_theta_terms_on_the_laws_pseudo_variables` |
//! | (27), (28) u | `laws::eq_27_and_28_u_line_explicit_has_each_term_of_the_printed_law_at_a_generic_point`, `laws::eq_27_and_28_u_line_implicit_solves_backward_euler_of_the_printed_law_at_a_generic_point` |
//! | (28) omega | `laws::eq_28_omega_line_has_each_term_of_the_printed_law_at_a_generic_point` |
//! | (39) | `laws::eq_39_c2_law_has_each_term_of_the_printed_smc_law_at_a_generic_point` (both branches of sat) |
//! | (40) | `eq_40_the_simulation_leader_integrates_the_printed_yaw_acceleration` |
//! | (44) | `eq_44_the_experiment_leader_integrates_the_printed_yaw_acceleration` (`scenarios/paper-experiment.toml`) |
//!
//! # Degraded modes (ours)
//! A follower keeps working when its neighbours or its sensor fail (the `[degraded]` keys):
//! - the predecessor's beacon is missing or older than `stale_after`: its speed and yaw rate
//!   come from the follower's own sensor ([`PredecessorEstimator`]), mode
//!   `predecessor_from_sensor`;
//! - the rear neighbour's beacon is missing or stale: q = 0 of (8), mode `decoupled`; once it is
//!   fresh and inside `recouple_band`, q ramps back over `recouple_ramp` ([`Coupling`]);
//! - the sensor lost the predecessor: its relative pose is dead-reckoned ([`dead_reckon`]);
//! - the predecessor is far below cruise speed (it is stopping): a stop-and-go law keeps the
//!   distance and never turns on the spot ([`stop_and_go`]), mode `low_speed`; the paper's laws
//!   are tuned for cruise speed and lose stability near standstill (their pseudo heading (24)
//!   swings round as the speed vanishes);
//! - the sensor steps jump by k + 1 with k skipped steps, k at most `reinit_after / dt` (a
//!   deadline miss, an agent starved for a while): not reported, and the agent goes on over the
//!   (k+1) h that passed, not one period. The plant held the last command over the gap, so the
//!   observers (15)-(20) propagate with Gamma of (13)-(14) and Delta-hat held
//!   ([`Aismdob::propagate`], through [`PlatoonController::propagate`], which a law of the
//!   user's own may implement too), and the curvature filter behind alpha of (2) steps over
//!   the k+1 periods with its input held
//!   ([`platoon_model::geometry::CurvatureFilter::update_over`]);
//! - the sensor steps jump by more than `reinit_after` (the agent was stopped, or is a restart):
//!   the observer and filters start again from the sensor.
//!
//! ```
//! use platoon_model::{Scenario, SensorSample};
//! use vehicle_agent::VehicleAgent;
//! let scenario = Scenario::paper_sim();
//! let mut leader = VehicleAgent::new(&scenario, 0);
//! let sensor = SensorSample { v: 3.0, ..SensorSample::default() };
//! let out = leader.step(&sensor);
//! assert_eq!(out.control.omega, 0.0); // omega_0(0) = 0 in eq. (40)
//! ```

mod agent;
pub mod client;
#[cfg(test)]
mod equation_tests;
mod follower;
#[cfg(test)]
mod golden;
mod laws;
mod leader;
mod linear_state;
mod method;
mod neighbours;
mod observer;
mod output;
mod process;
mod rear_predictor;
#[cfg(feature = "zenoh")]
pub mod remote;
#[cfg(test)]
mod tests;

pub use agent::VehicleAgent;
pub use follower::FollowerAgent;
pub use laws::{
    coupled_error, coupling_gain, coupling_matrix, phi, pseudo_variables, robust_decay,
    robust_term, velocity_input, Command, FollowerStep, LookAheadLaw, NonFiniteCommand, Phi,
    PlatoonController, ProposedLaw, SmcLaw,
};
pub use leader::{LeaderAgent, LeaderReference};
pub use linear_state::FOLLOWER_STATE;
pub use method::{CustomLaw, Law};
pub use neighbours::{dead_reckon, BeaconLink, Coupling, CouplingNow, PredecessorEstimator, Side};
pub use observer::{Aismdob, ObserverState};
pub use output::{AgentOutput, ReportedOmega};
pub use process::{run_agent_process, run_loop_on, AgentLink, AgentProcessError, ENV_TEST_HOOK};
pub use rear_predictor::RearPredictor;
