"""The relative posture geometry of the paper (Section III), as `platoon_model::geometry` has it.

Every function does the same floating-point operations in the same order as the Rust code, so
a Python vehicle computes the built-in vehicle's numbers bit for bit (Python's `math` functions
are the C library's, as Rust's are).
"""

from __future__ import annotations

import math
from typing import NamedTuple

from platoon_agent.layouts import RelativePose

__all__ = [
    "Arc",
    "MAX_HALF_CHORD_CURVATURE",
    "CurvatureFilter",
    "Errors",
    "Phi",
    "arc_angle",
    "arc_angle_rate",
    "clamp",
    "path_curvature",
    "phi",
    "relative_errors",
    "wrap_angle",
]

_PI = math.pi
_TAU = math.tau
_cos = math.cos
_sin = math.sin


class Errors(NamedTuple):
    """Relative posture errors (e_x, e_y, e_theta) of (3) [m, m, rad]."""

    e_x: float
    e_y: float
    e_theta: float


class Phi(NamedTuple):
    """The known terms Phi_x, Phi_y, Phi_theta of (7)."""

    x: float
    y: float
    theta: float


def clamp(x: float, lo: float, hi: float) -> float:
    """Rust's `f64::clamp`: NaN stays NaN."""
    if x < lo:
        return lo
    if x > hi:
        return hi
    return x


def wrap_angle(a: float) -> float:
    """Wraps an angle to (-pi, pi]."""
    if -_PI < a <= _PI:
        return a
    r = math.fmod(a + _PI, _TAU)
    if r < 0.0:  # Rust's rem_euclid
        r += _TAU
    r -= _PI
    return _PI if r == -_PI else r


#: Largest |l kappa / 2| used in alpha: keeps l <= 2/|kappa| of (2) with a margin.
MAX_HALF_CHORD_CURVATURE = 0.95


def _half_chord(l: float, kappa: float) -> float:
    return clamp(0.5 * l * kappa, -MAX_HALF_CHORD_CURVATURE, MAX_HALF_CHORD_CURVATURE)


def arc_angle(l: float, kappa: float) -> float:
    """Circular arc angle alpha of (2): `2 asin(l kappa / 2)`, |l kappa / 2| clamped."""
    return 2.0 * math.asin(_half_chord(l, kappa))


def arc_angle_rate(l: float, kappa: float, kappa_dot: float) -> float:
    """alpha' = l kappa' / sqrt(1 - (l kappa / 2)^2); 0 where alpha is clamped."""
    h = _half_chord(l, kappa)
    if abs(0.5 * l * kappa) > MAX_HALF_CHORD_CURVATURE:
        return 0.0
    return l * kappa_dot / math.sqrt(1.0 - h * h)


def path_curvature(v: float, omega: float) -> float:
    """Curvature omega / v of the path driven; 0 when (almost) standing still."""
    if abs(v) < 1e-3:
        return 0.0
    return omega / v


def relative_errors(pred: RelativePose, l: float, alpha: float) -> Errors:
    """The errors (3) of the own vehicle (the origin of its body frame) with respect to the
    target posture (2) behind the predecessor seen at `pred`, chord `l`, arc angle `alpha`."""
    theta = pred.theta
    direction = theta - 0.5 * alpha
    tx = pred.x - l * _cos(direction)
    ty = pred.y - l * _sin(direction)
    tt = theta - alpha
    # Rotation2::new(-tt) * (own - target), own = the origin
    c = _cos(-tt)
    s = _sin(-tt)
    dx = 0.0 - tx
    dy = 0.0 - ty
    return Errors(c * dx + -s * dy, s * dx + c * dy, wrap_angle(0.0 - tt))


def phi(
    v_pred: float, omega_pred: float, alpha: float, alpha_dot: float, l: float, e: Errors
) -> Phi:
    """Phi of (7) from the predecessor's speed and angular velocity, alpha, alpha' and (3)."""
    w = omega_pred - 0.5 * alpha_dot
    return Phi(
        (omega_pred - alpha_dot) * e[1] - v_pred * _cos(alpha) - l * w * _sin(0.5 * alpha),
        (alpha_dot - omega_pred) * e[0] - v_pred * _sin(alpha) + l * w * _cos(0.5 * alpha),
        -omega_pred + alpha_dot,
    )


class CurvatureFilter:
    """First-order low-pass `tau kappa_f' = kappa - kappa_f`, exact for a held input; alpha and
    alpha' of (2), (3), (7) come from its output. The first sample initialises it at rest."""

    __slots__ = ("tau", "gain", "value", "initialized")

    def __init__(self, tau: float, dt: float) -> None:
        self.tau = tau
        self.gain = 1.0 - math.exp(-dt / tau)
        self.value = 0.0
        self.initialized = False

    def update(self, kappa: float) -> tuple[float, float]:
        """Feeds this sample's raw curvature; returns the filtered curvature and its rate."""
        if not self.initialized:
            self.value = kappa
            self.initialized = True
            return kappa, 0.0
        self.value += self.gain * (kappa - self.value)
        return self.value, (kappa - self.value) / self.tau


class Arc:
    """The arc angle alpha of (2) and its rate from the predecessor's motion, as the built-in
    followers (but `follow`) take them: the path curvature omega / v, low-passed
    (`controller.curvature_tau`), through `arc_angle` and `arc_angle_rate`."""

    __slots__ = ("look_ahead", "curvature", "alpha", "alpha_dot")

    def __init__(self, look_ahead: float, curvature_tau: float, dt: float) -> None:
        self.look_ahead = look_ahead
        self.curvature = CurvatureFilter(curvature_tau, dt)
        self.alpha = 0.0
        self.alpha_dot = 0.0

    def update(self, v_pred: float, omega_pred: float) -> tuple[float, float]:
        """Feeds this step's predecessor speed and angular velocity; returns (alpha, alpha')."""
        l = self.look_ahead
        kappa, kappa_dot = self.curvature.update(path_curvature(v_pred, omega_pred))
        self.alpha = arc_angle(l, kappa)
        self.alpha_dot = arc_angle_rate(l, kappa, kappa_dot)
        return self.alpha, self.alpha_dot
