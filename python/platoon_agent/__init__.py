"""platoon's agent protocol from Python (docs/AGENT-PROTOCOL.md): a vehicle of a run.

```python
import platoon_agent as pa

def step(sensor, predecessor, rear) -> pa.Control:
    ...
    return pa.Control(u=0.0, omega=0.0)

pa.run(step)
```

- `run(step)` is the agent loop (join, announcement, steps, beacons, record, stop), `Agent`
  the same as a class, `env()` what the supervisor tells the agent (vehicle, scenario, ...).
- `platoon_agent.layouts` holds the payloads as `ctypes` structures, generated from the Rust
  types (`include/platoon_agent.h` is the C form of the same tables); importing it checks every
  size, alignment and offset against the Rust layout.
- `geometry`, `noise`, `faults` and `laws` are the built-in agent's pieces, bit for bit:
  (2), (3), (7), the curvature filter, the keyed odometry noise, the V2V faults, stop-and-go.
"""

from __future__ import annotations

from platoon_agent.agent import (
    Agent,
    AgentCore,
    BeaconLink,
    Env,
    StepFunction,
    StepResult,
    Terminated,
    env,
    load_env,
    run,
)
from platoon_agent.geometry import Errors, relative_errors, wrap_angle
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
    "Agent",
    "AgentCore",
    "AgentRecord",
    "Beacon",
    "BeaconLink",
    "Control",
    "ControlMsg",
    "Env",
    "Errors",
    "ObserverTelemetry",
    "RelativePose",
    "SensorSample",
    "StepFunction",
    "StepResult",
    "Terminated",
    "env",
    "load_env",
    "relative_errors",
    "run",
    "wrap_angle",
]
