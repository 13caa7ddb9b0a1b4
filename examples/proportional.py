"""A first controller of one's own: proportional on the errors of the look-ahead target.

    platoon run --agent 3="python3 examples/proportional.py"

The law a controls researcher writes first: the errors (3) of the vehicle about its target (2)
(the look-ahead l behind the predecessor, on the arc of its path), the acceleration u
proportional to the longitudinal error and to the speed error against the predecessor, the
angular velocity omega the predecessor's plus terms proportional to the lateral and heading
errors. No observer, no coupling (8) of the rear neighbour's errors: it does not declare the
coupled law in its beacons (the default of `pa.run`), so a proposed vehicle ahead of it acts as
the tail towards it (q = 0 of (8)) and the platoon holds (docs/own-vehicle.md, "Mixed
platoons"). With `pa.run(step, coupled_law=True)` it would claim a law it does not run, and the
proposed vehicle ahead would be pulled by errors this law never drives to its (8).

On the errors: e_x > 0 is ahead of the target (too close), e_y > 0 left of it, e_theta > 0
headed left of it. Linearised at speed v, the longitudinal error obeys
e_x'' + K_V e_x' + K_X e_x = 0 and the lateral one e_y'' + K_THETA e_y' + v K_Y e_y = 0 (about
2 rad/s, damped, at the paper's 3 m/s).
"""

from typing import Optional

import platoon_agent as pa
from platoon_agent.geometry import Arc

ENV = pa.env()
arc = Arc(ENV.look_ahead, ENV.controller["curvature_tau"], ENV.dt)

K_X = 4.0  # [1/s^2] on e_x
K_V = 4.0  # [1/s] on the speed error
K_Y = 1.5  # [1/(m s)] on e_y
K_THETA = 4.0  # [1/s] on e_theta


def step(
    sensor: pa.SensorSample, predecessor: Optional[pa.Beacon], rear: Optional[pa.Beacon]
) -> pa.Control:
    v_r = predecessor.v if predecessor else sensor.v  # its beacon, else my own speed
    w_r = predecessor.omega if predecessor else 0.0
    alpha, _ = arc.update(v_r, w_r)  # (2), from the predecessor's path curvature
    e = pa.relative_errors(sensor.predecessor, ENV.look_ahead, alpha)  # (3)
    u = -K_X * e.e_x + K_V * (v_r - sensor.v)
    omega = w_r - K_Y * e.e_y - K_THETA * e.e_theta
    return pa.Control(u=u, omega=omega)


if __name__ == "__main__":
    pa.run(step, rear=False)  # it does not look at its rear neighbour
