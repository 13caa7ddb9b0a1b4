# Observer, controller and link internals of follower `vehicle` at step `step`;
# the arrays are the x, y and theta channels.
uint64 step
uint32 vehicle
uint32 coupled # 1 when the errors were coupled with the rear vehicle's (8)
float64[3] e_bar # coupled errors (8) [m, m, rad]
float64[3] gamma # the known part of the error dynamics (11)
float64[3] delta_hat # the observer's disturbance estimate (15)-(20)
float64[3] gamma_hat # the adaptive gains (17)
float64[3] s # the observer's sliding variable (15)
float64[3] s_bar # the integral sliding variable (16)
float64 v_pse # pseudo speed (9) [m/s]
float64 theta_pse # pseudo heading (9) [rad]
float64 kappa # the predecessor's filtered curvature [1/m]
float64 alpha # the look-ahead angle (2) [rad]
float64 alpha_dot # its rate (7) [rad/s]
float64 q_coupling # the weight of the rear vehicle's errors in (8)
int32 pred_beacon_age # steps since the predecessor's beacon was sent (-1 none)
int32 rear_beacon_age # the same for the rear neighbour's beacon
string[] modes # the agent's degraded modes
uint32 skipped_steps # steps skipped before this one and re-initialised after
