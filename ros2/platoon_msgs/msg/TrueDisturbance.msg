# The true kinematic disturbances of follower `id`: delta of (7), the error rates (4)-(6).
uint32 id
float64[3] delta # delta_x, delta_y, delta_theta [m/s, m/s, rad/s]
float64[3] e_dot # e-dot_x, e-dot_y, e-dot_theta [m/s, m/s, rad/s]
