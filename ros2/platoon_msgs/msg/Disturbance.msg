# The true kinematic disturbances of the followers at one step (/plant/disturbance).
uint64 step
float64 t # simulation time [s]
TrueDisturbance[] followers # the followers 1..n
