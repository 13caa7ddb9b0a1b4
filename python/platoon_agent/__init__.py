"""platoon's agent protocol from Python (docs/AGENT-PROTOCOL.md).

`platoon_agent.layouts` holds the payloads as `ctypes` structures, generated from the Rust types
(`include/platoon_agent.h` is the C form of the same tables); importing it checks every size,
alignment and offset against the Rust layout.
"""

from __future__ import annotations

from platoon_agent.layouts import (
    PROTOCOL_VERSION,
    AgentRecord,
    Beacon,
    Control,
    ControlMsg,
    ObserverTelemetry,
    RelativePose,
    SensorSample,
)

__all__ = [
    "PROTOCOL_VERSION",
    "AgentRecord",
    "Beacon",
    "Control",
    "ControlMsg",
    "ObserverTelemetry",
    "RelativePose",
    "SensorSample",
]
