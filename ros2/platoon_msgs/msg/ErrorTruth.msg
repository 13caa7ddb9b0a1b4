# The true relative posture errors (2)-(3) of follower `id`.
uint32 id
float64 e_x # [m]
float64 e_y # [m]
float64 e_theta # [rad]
