"""Helpers of the Python tests: the golden numbers of the Rust code, the examples, an Env."""

from __future__ import annotations

import importlib.util
import json
import os
from functools import lru_cache
from types import ModuleType
from typing import Any, Optional

import platoon_agent as pa

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))


@lru_cache(maxsize=None)
def golden() -> dict[str, Any]:
    """`golden.json`, written by the Rust test `vehicle_agent::golden`."""
    with open(os.path.join(HERE, "golden.json")) as f:
        return json.load(f)  # type: ignore[no-any-return]


def example(name: str) -> ModuleType:
    """`examples/<name>.py` as a module (its `run` is behind `__main__`)."""
    path = os.path.join(REPO, "examples", f"{name}.py")
    spec = importlib.util.spec_from_file_location(f"example_{name}", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def make_env(scenario_toml: str, vehicle: int, extra: Optional[dict[str, str]] = None) -> pa.Env:
    environ = {
        "PLATOON_SCENARIO": scenario_toml,
        "PLATOON_VEHICLE": str(vehicle),
        "PLATOON_IOX_PREFIX": "test_",
        "PLATOON_PROTOCOL": "1",
        "PLATOON_MODE": "lockstep",
    }
    environ.update(extra or {})
    return pa.load_env(environ)


def beacon(row: Optional[list[Any]]) -> Optional[pa.Beacon]:
    """A beacon from the golden form `[step, vehicle, announce, [v, omega, e_x, e_y, e_theta]]`."""
    if row is None:
        return None
    step, vehicle, announce, (v, omega, ex, ey, et) = row
    return pa.Beacon(
        step=step, vehicle=vehicle, announce=announce, v=v, omega=omega, e_x=ex, e_y=ey, e_theta=et
    )


def sensor(row: list[Any], vehicle: int) -> pa.SensorSample:
    step, x, y, theta, v, omega = row
    return pa.SensorSample(
        step=step,
        vehicle=vehicle,
        has_predecessor=1,
        phase=0,
        predecessor=pa.RelativePose(x, y, theta),
        v=v,
        omega=omega,
    )
