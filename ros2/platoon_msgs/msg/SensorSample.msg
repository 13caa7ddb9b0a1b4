# What vehicle `vehicle`'s onboard sensors measured at step `step`, with noise.
uint64 step
uint32 vehicle
uint8 has_predecessor # 1 for a follower (the predecessor's pose is measured)
uint8 phase # 0 control, 1 announce, 2 stop, 3 join, 4 end
RelativePose predecessor
float64 v # measured speed [m/s]
float64 omega # measured angular velocity [rad/s]
bool delivered # the sample reached the agent
