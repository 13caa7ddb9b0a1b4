"""Previous-vehicle following as the built-in `follow` computes it, in Python.

    platoon run --agent 3="python3 examples/follow.py" ...

The SMC law (39) of C2 on the target posture straight behind the predecessor (alpha = 0 in (2))
and uncoupled (q = 0 in (8), lambda = 1 there; the law's own lambda is `controller.lambda`), a
speed loop on the pseudo velocity (24), and the stop-and-go law of the `low_speed` mode below
`degraded.low_speed` times the cruise speed (the paper scenario enters it). The beacon carries
the errors (3) and, from the package, the measured speed and the commanded angular velocity
with the scenario's odometry noise. Equal to the built-in `follow` bit for bit on a fault-free
run (`tests/python_agent.rs`).

Left out (the fault-free run never needs them): the predecessor estimate from the own sensor
when its beacon is stale or missing (this takes the last beacon's motion), dead reckoning
through a sensor dropout (this keeps the last errors), the re-initialisation after skipped
steps, and the telemetry (the recording has no `/vehicle/<i>/observer` for this vehicle).
"""

from __future__ import annotations

from math import atan2, cos, sin, tanh
from typing import Optional

import platoon_agent as pa
from platoon_agent.geometry import Errors, clamp, phi, relative_errors, wrap_angle
from platoon_agent.laws import LowSpeed, stop_and_go


def sat(x: float) -> float:
    return clamp(x, -1.0, 1.0)


class Follow(pa.Agent):
    def __init__(self, env: pa.Env) -> None:
        super().__init__(env)
        s = env.scenario
        c = env.controller  # its own gains, else the platoon's
        g = c["c2"]
        self.a, self.a_bar, self.b, self.b_bar, self.d = (
            g["a"], g["a_bar"], g["b"], g["b_bar"], g["d"]
        )
        self.lam = c["lambda"]
        self.servo = c["velocity_servo_gain"]
        self.l = env.look_ahead
        self.low = LowSpeed(s["degraded"]["low_speed"], s["leader"]["speed"])
        self.max_accel = 2.0 * s["degraded"]["brake_deceleration"]
        self.last_pred: Optional[tuple[float, float]] = None
        self.last_errors = Errors(0.0, 0.0, 0.0)

    def step(
        self, sensor: pa.SensorSample, pred: Optional[pa.Beacon], rear: Optional[pa.Beacon]
    ) -> tuple[pa.Control, Errors]:
        v = sensor.v
        pose = sensor.predecessor if sensor.has_predecessor else None
        e = relative_errors(pose, self.l, 0.0) if pose is not None else self.last_errors
        self.last_errors = e
        if pred is not None:
            v_pred, w_pred = pred.v, pred.omega
        else:
            v_pred, w_pred = self.last_pred or (v, 0.0)
        self.last_pred = (v_pred, w_pred)
        if self.low.update(v_pred):
            u, omega = stop_and_go(pose, self.l, v, v_pred, self.env.dt, self.max_accel)
            return pa.Control(u=u, omega=omega), e
        # (8) with lambda = 1, q = 0; (7) with alpha = alpha' = 0
        ebx = 1.0 * e.e_x - 0.0 * 0.0
        eby = 1.0 * e.e_y - 0.0 * 0.0
        p = phi(v_pred, w_pred, 0.0, 0.0, self.l, e)
        a, a_bar, d, lam = self.a, self.a_bar, self.d, self.lam
        # (39), first line; (24)
        x = -a * tanh(ebx / a) - a_bar * sat(ebx / d) - lam * p.x
        y = -a * tanh(eby / a) - a_bar * sat(eby / d) - lam * p.y
        v_pse = (x * cos(e.e_theta) + y * sin(e.e_theta)) / lam
        ebt = wrap_angle(e.e_theta - atan2(y, x))
        # (39), second line; the speed loop
        omega = -p.theta - self.b * sin(ebt) - self.b_bar * sat(ebt / d)
        return pa.Control(u=self.servo * (v_pse - v), omega=omega), e


if __name__ == "__main__":
    pa.run(Follow, rear=False)  # it does not couple its rear neighbour
