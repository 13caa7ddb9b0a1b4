# @generated from the Rust types by platoon-model's `layout` module: do not edit.
# Regenerate with `PLATOON_REGENERATE=1 cargo test -p platoon-model layouts`.
# The agent protocol, version 1: docs/AGENT-PROTOCOL.md.
"""The agent protocol's payloads as ctypes structures (generated)."""

from __future__ import annotations

import ctypes

PROTOCOL_VERSION = 1


class RelativePose(ctypes.Structure):
    """`platoon.RelativePose.v1`, 24 bytes."""

    _fields_ = [
        ("x", ctypes.c_double),
        ("y", ctypes.c_double),
        ("theta", ctypes.c_double),
    ]

    @staticmethod
    def type_name() -> str:
        return "platoon.RelativePose.v1"


class SensorSample(ctypes.Structure):
    """`platoon.SensorSample.v1`, 56 bytes."""

    _fields_ = [
        ("step", ctypes.c_uint64),
        ("vehicle", ctypes.c_uint32),
        ("has_predecessor", ctypes.c_uint8),
        ("phase", ctypes.c_uint8),
        ("_reserved", ctypes.c_uint8 * 2),
        ("predecessor", RelativePose),
        ("v", ctypes.c_double),
        ("omega", ctypes.c_double),
    ]

    @staticmethod
    def type_name() -> str:
        return "platoon.SensorSample.v1"


class Beacon(ctypes.Structure):
    """`platoon.Beacon.v1`, 56 bytes."""

    _fields_ = [
        ("step", ctypes.c_uint64),
        ("vehicle", ctypes.c_uint32),
        ("announce", ctypes.c_uint8),
        ("_reserved", ctypes.c_uint8 * 3),
        ("v", ctypes.c_double),
        ("omega", ctypes.c_double),
        ("e_x", ctypes.c_double),
        ("e_y", ctypes.c_double),
        ("e_theta", ctypes.c_double),
    ]

    @staticmethod
    def type_name() -> str:
        return "platoon.Beacon.v1"


class Control(ctypes.Structure):
    """`platoon.Control.v1`, 40 bytes."""

    _fields_ = [
        ("step", ctypes.c_uint64),
        ("vehicle", ctypes.c_uint32),
        ("_reserved", ctypes.c_uint32),
        ("u", ctypes.c_double),
        ("omega", ctypes.c_double),
        ("omega_dot", ctypes.c_double),
    ]

    @staticmethod
    def type_name() -> str:
        return "platoon.Control.v1"


class ControlMsg(ctypes.Structure):
    """`platoon.ControlMsg.v1`, 48 bytes."""

    _fields_ = [
        ("phase", ctypes.c_uint8),
        ("_reserved", ctypes.c_uint8),
        ("protocol", ctypes.c_uint16),
        ("_reserved2", ctypes.c_uint8 * 4),
        ("control", Control),
    ]

    @staticmethod
    def type_name() -> str:
        return "platoon.ControlMsg.v1"


class ObserverTelemetry(ctypes.Structure):
    """`platoon.ObserverTelemetry.v1`, 224 bytes."""

    _fields_ = [
        ("step", ctypes.c_uint64),
        ("vehicle", ctypes.c_uint32),
        ("coupled", ctypes.c_uint32),
        ("e_bar", ctypes.c_double * 3),
        ("gamma", ctypes.c_double * 3),
        ("delta_hat", ctypes.c_double * 3),
        ("gamma_hat", ctypes.c_double * 3),
        ("s", ctypes.c_double * 3),
        ("s_bar", ctypes.c_double * 3),
        ("v_pse", ctypes.c_double),
        ("theta_pse", ctypes.c_double),
        ("kappa", ctypes.c_double),
        ("alpha", ctypes.c_double),
        ("alpha_dot", ctypes.c_double),
        ("q_coupling", ctypes.c_double),
        ("pred_beacon_age", ctypes.c_int32),
        ("rear_beacon_age", ctypes.c_int32),
        ("modes", ctypes.c_uint32),
        ("skipped_steps", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        return "platoon.ObserverTelemetry.v1"


class AgentRecord(ctypes.Structure):
    """`platoon.AgentRecord.v1`, 344 bytes."""

    _fields_ = [
        ("seq", ctypes.c_uint64),
        ("step", ctypes.c_uint64),
        ("vehicle", ctypes.c_uint32),
        ("phase", ctypes.c_uint8),
        ("has_telemetry", ctypes.c_uint8),
        ("_reserved", ctypes.c_uint8 * 2),
        ("control", Control),
        ("beacon", Beacon),
        ("telemetry", ObserverTelemetry),
    ]

    @staticmethod
    def type_name() -> str:
        return "platoon.AgentRecord.v1"


# (size, alignment, {field: offset}) of each payload, as the Rust types have them.
RUST_LAYOUTS: dict[str, tuple[int, int, dict[str, int]]] = {
    "RelativePose": (24, 8, {"x": 0, "y": 8, "theta": 16}),
    "SensorSample": (56, 8, {"step": 0, "vehicle": 8, "has_predecessor": 12, "phase": 13, "_reserved": 14, "predecessor": 16, "v": 40, "omega": 48}),
    "Beacon": (56, 8, {"step": 0, "vehicle": 8, "announce": 12, "_reserved": 13, "v": 16, "omega": 24, "e_x": 32, "e_y": 40, "e_theta": 48}),
    "Control": (40, 8, {"step": 0, "vehicle": 8, "_reserved": 12, "u": 16, "omega": 24, "omega_dot": 32}),
    "ControlMsg": (48, 8, {"phase": 0, "_reserved": 1, "protocol": 2, "_reserved2": 4, "control": 8}),
    "ObserverTelemetry": (224, 8, {"step": 0, "vehicle": 8, "coupled": 12, "e_bar": 16, "gamma": 40, "delta_hat": 64, "gamma_hat": 88, "s": 112, "s_bar": 136, "v_pse": 160, "theta_pse": 168, "kappa": 176, "alpha": 184, "alpha_dot": 192, "q_coupling": 200, "pred_beacon_age": 208, "rear_beacon_age": 212, "modes": 216, "skipped_steps": 220}),
    "AgentRecord": (344, 8, {"seq": 0, "step": 8, "vehicle": 16, "phase": 20, "has_telemetry": 21, "_reserved": 22, "control": 24, "beacon": 64, "telemetry": 120}),
}

for _cls in (RelativePose, SensorSample, Beacon, Control, ControlMsg, ObserverTelemetry, AgentRecord,):
    _size, _align, _offsets = RUST_LAYOUTS[_cls.__name__]
    assert ctypes.sizeof(_cls) == _size, _cls
    assert ctypes.alignment(_cls) == _align, _cls
    for _name, _offset in _offsets.items():
        assert getattr(_cls, _name).offset == _offset, (_cls, _name)
