# What vehicle `vehicle` broadcast over V2V after computing step `step`.
uint64 step
uint32 vehicle
uint8 coupled_law # 1: it runs the coupled law of (8) with the errors (3); 0: not declared
float64 v # its speed [m/s]
float64 omega # its angular velocity [rad/s]
float64 e_x # its relative posture errors (3) [m]
float64 e_y # [m]
float64 e_theta # [rad]
