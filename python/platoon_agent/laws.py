"""Pieces of the built-in followers' degraded modes (`vehicle_agent::laws`), for a Python
vehicle that wants to behave as they do."""

from __future__ import annotations

import math
from typing import Optional

from platoon_agent.geometry import clamp
from platoon_agent.layouts import RelativePose

__all__ = ["LowSpeed", "stop_and_go"]

#: Gain on the distance to the target point of the stop-and-go law [1/s^2].
STOP_AND_GO_GAP_GAIN = 25.0
#: Gain on the speed difference of the stop-and-go law [1/s].
STOP_AND_GO_SPEED_GAIN = 10.0
#: Largest path curvature the stop-and-go law steers [1/m].
STOP_AND_GO_MAX_CURVATURE = 2.0


def _fmax(a: float, b: float) -> float:
    """Rust's `f64::max` (NaN loses)."""
    if a != a:
        return b
    if b != b:
        return a
    return a if a >= b else b


def stop_and_go(
    predecessor: Optional[RelativePose],
    look_ahead: float,
    v: float,
    v_pred: float,
    h: float,
    max_accel: float,
) -> tuple[float, float]:
    """(u, omega) of the `low_speed` mode behind a stopping predecessor: keep the target point
    l straight behind it, never turn on the spot (`vehicle_agent::laws::stop_and_go`). Without
    a measurement of the predecessor it brakes."""
    no_reverse = -_fmax(v, 0.0) / h
    if predecessor is None:
        return _fmax(-max_accel, no_reverse), 0.0
    th = predecessor.theta
    tx = predecessor.x - look_ahead * math.cos(th)
    ty = predecessor.y - look_ahead * math.sin(th)
    u = STOP_AND_GO_GAP_GAIN * tx + STOP_AND_GO_SPEED_GAIN * (v_pred * math.cos(th) - v)
    u = _fmax(clamp(u, -max_accel, max_accel), no_reverse)
    d2 = tx * tx + ty * ty
    if tx > 0.0 and d2 > 0.0:
        kappa = clamp(2.0 * ty / d2, -STOP_AND_GO_MAX_CURVATURE, STOP_AND_GO_MAX_CURVATURE)
    else:
        kappa = 0.0
    return u, _fmax(v, 0.0) * kappa


class LowSpeed:
    """The hysteresis of the `low_speed` mode: on below `degraded.low_speed` times the leader's
    speed of predecessor speed, off again above twice that."""

    __slots__ = ("threshold", "active")

    def __init__(self, low_speed: float, leader_speed: float) -> None:
        self.threshold = low_speed * _fmax(leader_speed, 0.0)
        self.active = False

    def update(self, v_pred: float) -> bool:
        """Whether the stop-and-go law is in charge at this predecessor speed."""
        limit = 2.0 * self.threshold if self.active else self.threshold
        self.active = v_pred < limit
        return self.active
