"""C3, extended look-ahead tracking (ref. [24]), as the built-in `c3` computes it, in Python.

    platoon run --agent 3="python3 examples/c3.py" ...

Kanayama's kinematic law on the target posture (2) behind the predecessor, alpha from its
low-passed path curvature (`controller.curvature_tau`), uncoupled and without observer, a speed
loop on the commanded velocity, and the stop-and-go law of the `low_speed` mode (below
`degraded.low_speed` times the cruise speed). The beacon carries the errors (3) with that alpha.
Equal to the built-in `c3` bit for bit on a fault-free run (`tests/python_agent.rs`).

Left out (the fault-free run never needs them): the predecessor estimate from the own sensor
when its beacon is stale or missing (this takes the last beacon's motion), dead reckoning
through a sensor dropout (this keeps the last errors), the re-initialisation after skipped
steps, and the telemetry (the recording has no `/vehicle/<i>/observer` for this vehicle).
"""

from __future__ import annotations

from math import cos, sin
from typing import Optional

import platoon_agent as pa
from platoon_agent.geometry import (
    CurvatureFilter,
    Errors,
    arc_angle,
    arc_angle_rate,
    path_curvature,
    relative_errors,
)
from platoon_agent.laws import LowSpeed, stop_and_go


class C3(pa.Agent):
    def __init__(self, env: pa.Env) -> None:
        super().__init__(env)
        s = env.scenario
        c = env.controller  # its own gains, else the platoon's
        self.k_x, self.k_y, self.k_theta = c["c3"]["k_x"], c["c3"]["k_y"], c["c3"]["k_theta"]
        self.servo = c["velocity_servo_gain"]
        self.l = env.look_ahead
        self.curvature = CurvatureFilter(c["curvature_tau"], env.dt)
        self.low = LowSpeed(s["degraded"]["low_speed"], s["leader"]["speed"])
        self.max_accel = 2.0 * s["degraded"]["brake_deceleration"]
        self.last_pred: Optional[tuple[float, float]] = None
        self.last_errors = Errors(0.0, 0.0, 0.0)

    def step(
        self, sensor: pa.SensorSample, pred: Optional[pa.Beacon], rear: Optional[pa.Beacon]
    ) -> tuple[pa.Control, Errors]:
        v, l = sensor.v, self.l
        if pred is not None:
            v_pred, w_pred = pred.v, pred.omega
        else:
            v_pred, w_pred = self.last_pred or (v, 0.0)
        self.last_pred = (v_pred, w_pred)
        # alpha of (2) from the predecessor's filtered curvature; (3)
        kappa, kappa_dot = self.curvature.update(path_curvature(v_pred, w_pred))
        alpha = arc_angle(l, kappa)
        alpha_dot = arc_angle_rate(l, kappa, kappa_dot)
        pose = sensor.predecessor if sensor.has_predecessor else None
        e = relative_errors(pose, l, alpha) if pose is not None else self.last_errors
        self.last_errors = e
        if self.low.update(v_pred):
            u, omega = stop_and_go(pose, l, v, v_pred, self.env.dt, self.max_accel)
            return pa.Control(u=u, omega=omega), e
        # Kanayama on the target's error in the own frame; the target moves at v_pred with
        # heading rate omega_pred - alpha'
        c, s = cos(e.e_theta), sin(e.e_theta)
        x_e = -(e.e_x * c + e.e_y * s)
        y_e = e.e_x * s - e.e_y * c
        theta_e = -e.e_theta
        omega_r = w_pred - alpha_dot
        v_cmd = v_pred * cos(theta_e) + self.k_x * x_e
        omega = omega_r + v_pred * (self.k_y * y_e + self.k_theta * sin(theta_e))
        return pa.Control(u=self.servo * (v_cmd - v), omega=omega), e


if __name__ == "__main__":
    pa.run(C3, rear=False)  # it does not couple its rear neighbour
