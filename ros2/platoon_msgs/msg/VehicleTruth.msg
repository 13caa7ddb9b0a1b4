# The true state of vehicle `id`.
uint32 id
float64 x # [m]
float64 y # [m]
float64 theta # heading [rad]
float64 v # speed [m/s]
float64 omega # yaw rate, disturbance included [rad/s]
