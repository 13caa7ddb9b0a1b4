# The control the plant applied to vehicle `vehicle` over [t_step, t_step+1).
uint64 step
uint32 vehicle
float64 u # acceleration input [m/s^2]
float64 omega # angular velocity input [rad/s]
float64 omega_dot # its rate, the leader's profile only [rad/s^2]
bool received # the agent's control for this step arrived in time
string[] modes # the plant's degraded modes: hold, brake, standstill, ...
