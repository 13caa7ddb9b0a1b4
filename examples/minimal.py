"""The smallest follower: steer onto the point l straight behind the predecessor (Kanayama).

    platoon run --agent 3="python3 examples/minimal.py"
"""

import math

import platoon_agent as pa

L = pa.env().look_ahead


def step(sensor, predecessor, rear):
    if not sensor.has_predecessor:  # a sensor dropout: keep going
        return pa.Control()
    e = pa.relative_errors(sensor.predecessor, L, 0.0)  # (3), alpha = 0
    v_r = predecessor.v if predecessor else sensor.v  # its beacon, else my own speed
    w_r = predecessor.omega if predecessor else 0.0
    c, s = math.cos(e.e_theta), math.sin(e.e_theta)
    x_e, y_e = -(e.e_x * c + e.e_y * s), e.e_x * s - e.e_y * c
    v_cmd = v_r * math.cos(e.e_theta) + 1.5 * x_e
    omega = w_r + v_r * (1.0 * y_e - 2.0 * math.sin(e.e_theta))
    return pa.Control(u=50.0 * (v_cmd - sensor.v), omega=omega), e


pa.run(step)
