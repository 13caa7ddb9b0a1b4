# The predecessor's pose in the follower's body frame (x forward, y left).
float64 x # [m]
float64 y # [m]
float64 theta # [rad]
