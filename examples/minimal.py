"""A follower: Kanayama's law on the target (2). `platoon run --agent 3="python3 minimal.py"`

The package sends the beacon: own speed, this omega with odometry noise, and the errors (3).
(With alpha = 0, a target straight behind, the proposed vehicles around it lose the platoon.)
"""

import math
from typing import Optional

import platoon_agent as pa
from platoon_agent.geometry import Arc

ENV = pa.env()
arc = Arc(ENV.look_ahead, ENV.controller["curvature_tau"], ENV.dt)


def step(
    sensor: pa.SensorSample, predecessor: Optional[pa.Beacon], rear: Optional[pa.Beacon]
) -> pa.Control:
    v_r = predecessor.v if predecessor else sensor.v  # its beacon, else my own speed
    w_r = predecessor.omega if predecessor else 0.0
    alpha, alpha_dot = arc.update(v_r, w_r)  # (2), from the predecessor's path curvature
    e = pa.relative_errors(sensor.predecessor, ENV.look_ahead, alpha)  # (3)
    c, s = math.cos(e.e_theta), math.sin(e.e_theta)
    x_e, y_e = -(e.e_x * c + e.e_y * s), e.e_x * s - e.e_y * c
    v_cmd = v_r * c + 1.5 * x_e
    omega = w_r - alpha_dot + v_r * (1.0 * y_e - 2.0 * s)
    return pa.Control(u=50.0 * (v_cmd - sensor.v), omega=omega)


pa.run(step)
