"""The keyed random numbers of `platoon_model::faults` (SplitMix64), bit for bit.

Every random draw of a run is a pure function of (seed, stream, vehicle, index), so each process
computes the same numbers without sharing a generator. A Python vehicle needs one of them: the
noise on the angular velocity it reports in its beacon ([`ReportedOmega`]).
"""

from __future__ import annotations

import math

__all__ = ["REPORTED_OMEGA_STREAM", "ReportedOmega", "keyed_normal", "keyed_uniform", "mix64"]

_M = 0xFFFF_FFFF_FFFF_FFFF
_TWO53 = float(1 << 53)
_TAU = math.tau
_log = math.log
_sqrt = math.sqrt
_cos = math.cos

#: Stream id of the noise on the angular velocity a vehicle reports in its beacon.
REPORTED_OMEGA_STREAM = 0x0BE4_C0A7


def mix64(z: int) -> int:
    """SplitMix64's finaliser on a 64-bit integer (`platoon_model::mix64`)."""
    z = (z + 0x9E37_79B9_7F4A_7C15) & _M
    z = ((z ^ (z >> 30)) * 0xBF58_476D_1CE4_E5B9) & _M
    z = ((z ^ (z >> 27)) * 0x94D0_49BB_1331_11EB) & _M
    return z ^ (z >> 31)


def keyed_uniform(h: int) -> float:
    """The top 53 bits of `h` as a float in [0, 1)."""
    return (h >> 11) / _TWO53


def keyed_normal(seed: int, stream: int, vehicle: int, index: int) -> float:
    """A standard normal number keyed by (seed, stream, vehicle, index): Box-Muller on two
    uniforms of one hash (`platoon_model::keyed_normal`)."""
    # mix64 inlined five times: this runs once per step and beacon
    z = (index + 0x9E37_79B9_7F4A_7C15) & _M
    z = ((z ^ (z >> 30)) * 0xBF58_476D_1CE4_E5B9) & _M
    z = ((z ^ (z >> 27)) * 0x94D0_49BB_1331_11EB) & _M
    z = ((vehicle ^ z ^ (z >> 31)) + 0x9E37_79B9_7F4A_7C15) & _M
    z = ((z ^ (z >> 30)) * 0xBF58_476D_1CE4_E5B9) & _M
    z = ((z ^ (z >> 27)) * 0x94D0_49BB_1331_11EB) & _M
    z = ((stream ^ z ^ (z >> 31)) + 0x9E37_79B9_7F4A_7C15) & _M
    z = ((z ^ (z >> 30)) * 0xBF58_476D_1CE4_E5B9) & _M
    z = ((z ^ (z >> 27)) * 0x94D0_49BB_1331_11EB) & _M
    z = (((seed & _M) ^ z ^ (z >> 31)) + 0x9E37_79B9_7F4A_7C15) & _M
    z = ((z ^ (z >> 30)) * 0xBF58_476D_1CE4_E5B9) & _M
    z = ((z ^ (z >> 27)) * 0x94D0_49BB_1331_11EB) & _M
    h = z ^ (z >> 31)
    z = (h + 0x9E37_79B9_7F4A_7C15) & _M
    z = ((z ^ (z >> 30)) * 0xBF58_476D_1CE4_E5B9) & _M
    z = ((z ^ (z >> 27)) * 0x94D0_49BB_1331_11EB) & _M
    u1 = (float(h >> 11) + 0.5) / _TWO53
    u2 = float((z ^ (z >> 31)) >> 11) / _TWO53
    return _sqrt(-2.0 * _log(u1)) * _cos(_TAU * u2)


class ReportedOmega:
    """The angular velocity a vehicle reports in its beacon: its command as its odometry
    measures it, `omega (1 + n)`, `n ~ N(0, (ratio/3)^2)` clipped to `[-ratio, ratio]`
    (`noise.omega_ratio`), `n` keyed by (seed, vehicle, step).

    `prepare(step)` draws a step's factor ahead of time (the agent loop does it while it waits
    for the step), so that `measure` at that step is a multiplication."""

    __slots__ = ("ratio", "seed", "vehicle", "_step", "_factor")

    def __init__(self, ratio: float, seed: int, vehicle: int) -> None:
        self.ratio = float(ratio)
        self.seed = seed & _M
        self.vehicle = vehicle
        self._step = -1
        self._factor = 1.0

    def factor(self, step: int) -> float:
        """`1 + n` at `step`."""
        r = self.ratio
        if r == 0.0:
            return 1.0
        n = keyed_normal(self.seed, REPORTED_OMEGA_STREAM, self.vehicle, step) * r / 3.0
        if n < -r:
            n = -r
        elif n > r:
            n = r
        return 1.0 + n

    def prepare(self, step: int) -> None:
        """Draws the factor of `step` now."""
        self._factor = self.factor(step)
        self._step = step

    def measure(self, omega: float, step: int) -> float:
        """`omega` as measured at `step`."""
        if self.ratio == 0.0:
            return omega
        if step != self._step:
            self.prepare(step)
        return omega * self._factor
