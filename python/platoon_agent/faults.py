"""The parts of a run's fault schedule that an agent carries out itself
(docs/AGENT-PROTOCOL.md, section 9), as `platoon_model::faults::FaultSchedule` computes them:
the V2V delay and loss of each beacon (`[v2v]` and `v2v` faults, at the receiver) and the
actuation delay of `delay` faults (which an agent sleeps in real time).
"""

from __future__ import annotations

import math
from typing import Any, Mapping, NamedTuple

from platoon_agent.noise import keyed_uniform, mix64

__all__ = ["LinkFault", "FaultSchedule", "rust_round", "to_step"]

_M = 0xFFFF_FFFF_FFFF_FFFF


def rust_round(x: float) -> float:
    """Rust's `f64::round`: halves away from zero (Python's `round` goes to even)."""
    f = math.floor(abs(x))
    r = f + 1.0 if abs(x) - f >= 0.5 else f
    return math.copysign(r, x)


def to_step(t: float, dt: float) -> int:
    """A time [s] as the step it falls on: `round(t / dt)`, at least 0."""
    return int(max(rust_round(t / dt), 0.0))


class LinkFault(NamedTuple):
    """What happens to one beacon: delivered `delay_steps` late, lost with probability `loss`."""

    delay_steps: int = 0
    loss: float = 0.0


class _Window(NamedTuple):
    vehicle: int
    start: int
    end: int
    value: Any


class FaultSchedule:
    """The V2V and actuation-delay faults of a resolved scenario (a `tomllib` dict)."""

    def __init__(self, scenario: Mapping[str, Any]) -> None:
        dt = float(scenario["time"]["dt"])
        steps = int(rust_round(float(scenario["time"]["duration"]) / dt))
        self.seed = int(scenario.get("seed", 0)) & _M
        v2v = scenario.get("v2v", {})
        self.base = LinkFault(
            int(rust_round(float(v2v.get("delay", 0.0)) / dt)), float(v2v.get("loss", 0.0))
        )
        self.links: list[_Window] = []
        self.delays: list[_Window] = []
        self.max_link_delay = self.base.delay_steps
        for f in scenario.get("faults", []):
            kind = f["kind"]
            if kind not in ("v2v", "delay"):
                continue
            start = to_step(float(f["start"]), dt)
            duration = f.get("duration")
            if duration is None:
                end = steps
            else:
                end = min(start + max(int(rust_round(float(duration) / dt)), 1), steps)
            vehicle = int(f["vehicle"])
            if kind == "v2v":
                link = LinkFault(int(f.get("delay_steps", 0)), float(f.get("loss", 0.0)))
                self.max_link_delay = max(self.max_link_delay, link.delay_steps)
                self.links.append(_Window(vehicle, start, end, link))
            else:
                d = int(max(rust_round(float(f["ms"]) / 1000.0 / dt), 1.0))
                self.delays.append(_Window(vehicle, start, end, d))
        #: True when no beacon is ever late or lost: every beacon arrives after one step.
        self.nominal_links = self.max_link_delay == 0 and self.base.loss <= 0.0 and not any(
            w.value.loss > 0.0 for w in self.links
        )

    def link(self, sender: int, step: int) -> LinkFault:
        """What happens to the beacon `sender` sent after `step` (the announcement is -1)."""
        if step < 0:
            return LinkFault()
        delay, loss = self.base
        for w in self.links:
            if w.vehicle == sender and w.start <= step < w.end:
                delay = max(delay, w.value.delay_steps)
                loss = max(loss, w.value.loss)
        return LinkFault(delay, loss)

    def beacon_lost(self, sender: int, receiver: int, step: int) -> bool:
        """Whether that beacon is lost on its way to `receiver`: keyed by (seed, sender,
        receiver, step)."""
        loss = self.link(sender, step).loss
        if loss <= 0.0:
            return False
        h = mix64(
            self.seed
            ^ mix64(0x76_32_76 ^ ((sender << 40) & _M) ^ ((receiver << 20) & _M))
            ^ (((step & _M) * 0x9E37_79B9_7F4A_7C15) & _M)
        )
        return keyed_uniform(h) < loss

    def actuation_delay_steps(self, vehicle: int, step: int) -> int:
        """Control periods by which the vehicle's control takes effect late at `step`."""
        d = 0
        for w in self.delays:
            if w.vehicle == vehicle and w.start <= step < w.end:
                d = max(d, w.value)
        return d
