# @generated from the Rust types by platoon-model's `layout` module: do not edit.
# Regenerate with `PLATOON_REGENERATE=1 cargo test -p platoon-model layouts`.
# The agent protocol, version 1: docs/AGENT-PROTOCOL.md.
"""The agent protocol's payloads as ctypes structures (generated).

A payload is built and changed by its field names only: a name that is not one of its
fields (a typo, a reserved `_` field), a float that is not finite, an integer out of its
field's range or an array of another length raises at once, naming the field
(`Control(omga=1.0)`: `TypeError: Control has no field 'omga' ...`).
"""

from __future__ import annotations

import ctypes
from typing import TYPE_CHECKING, Any, ClassVar, Iterable

PROTOCOL_VERSION = 1

#: The values a scalar field takes: (lower, upper), both excluded (a float must be finite).
_F64 = (-float("inf"), float("inf"))
_U8 = (-1, 1 << 8)
_U16 = (-1, 1 << 16)
_U32 = (-1, 1 << 32)
_I32 = (-(1 << 31) - 1, 1 << 31)
_U64 = (-1, 1 << 64)
_set = ctypes.Structure.__setattr__


class _Payload(ctypes.Structure):
    """The base of the payloads: a field is set by its name only, in the constructor (by
    keyword, or by position in the order of `_public_`) or by an assignment, to a value in its
    range. A name that is not a field (a typo, a reserved `_` field) raises `TypeError` in the
    constructor and `AttributeError` in an assignment; a float that is not finite, an integer
    out of its field's range or an array of another length raises `ValueError`; each names the
    field. A payload read from memory (`from_buffer_copy`, a sample) is not checked."""

    #: The fields a user sets, in order (no reserved `_` field).
    _public_: ClassVar[tuple[str, ...]] = ()
    #: The bounds of each scalar field (both excluded).
    _ranges_: ClassVar[dict[str, tuple[float, float]]] = {}
    #: The bounds of the elements and the length of each array field.
    _arrays_: ClassVar[dict[str, tuple[float, float, int]]] = {}
    #: The fields that hold another payload (ctypes checks its type).
    _structs_: ClassVar[frozenset[str]] = frozenset()

    if not TYPE_CHECKING:  # each payload declares its constructor's signature for a checker

        def __init__(self, *values, **fields):
            if values:
                public = self._public_
                if len(values) > len(public) or not fields.keys().isdisjoint(public[: len(values)]):
                    _positional(self, values, fields)  # raises
                fields = dict(zip(public, values), **fields) if fields else dict(zip(public, values))
            ranges = self._ranges_
            for name, value in fields.items():
                r = ranges.get(name)
                if r is not None:
                    try:
                        ok = r[0] < value < r[1]
                    except TypeError:
                        ok = False
                    if not ok:
                        raise _bad_value(f"{type(self).__name__}.{name}", r, value)
                elif name in self._arrays_:
                    value = _array(self, name, value)
                elif name not in self._structs_:
                    raise TypeError(_no_field(self, name))
                try:
                    _set(self, name, value)
                except TypeError as err:
                    raise TypeError(f"{type(self).__name__}.{name}: {err}") from None

    def __setattr__(self, name: str, value: Any) -> None:
        r = self._ranges_.get(name)
        if r is not None:
            try:
                ok = r[0] < value < r[1]
            except TypeError:
                ok = False
            if not ok:
                raise _bad_value(f"{type(self).__name__}.{name}", r, value)
        elif name in self._arrays_:
            value = _array(self, name, value)
        elif name not in self._structs_:
            raise AttributeError(_no_field(self, name))
        try:
            _set(self, name, value)
        except TypeError as err:
            raise TypeError(f"{type(self).__name__}.{name}: {err}") from None


def _positional(p: _Payload, values: tuple[Any, ...], fields: dict[str, Any]) -> None:
    """Why a constructor's positional values (the fields of `_public_` in order) are wrong."""
    name, public = type(p).__name__, p._public_
    if len(values) > len(public):
        raise TypeError(
            f"{name} takes at most {len(public)} positional values ({', '.join(public)}), "
            f"got {len(values)}"
        )
    for field in public[: len(values)]:
        if field in fields:
            raise TypeError(f"{name} got field {field!r} twice")


def _no_field(p: _Payload, name: str) -> str:
    """What is wrong with setting `name`, which is not a field a user sets."""
    cls = type(p)
    fields = ", ".join(cls._public_)
    if any(f[0] == name for f in cls._fields_):
        return f"{cls.__name__}.{name} is reserved (fields: {fields})"
    import difflib

    text = f"{cls.__name__} has no field {name!r} (fields: {fields})"
    close = difflib.get_close_matches(name, cls._public_, n=1)
    return f"{text}; did you mean {close[0]!r}?" if close else text


def _bad_value(field: str, bounds: tuple[float, float], value: Any) -> Exception:
    """The error of a value out of `bounds` (or not a number) for `field`."""
    try:
        bounds[0] < value
    except TypeError:
        return TypeError(f"{field} must be a number, not {type(value).__name__}")
    if bounds == _F64:
        return ValueError(f"{field} is not finite: {value!r}")
    low, high = int(bounds[0]) + 1, int(bounds[1]) - 1
    return ValueError(f"{field} is out of range {low}..={high}: {value!r}")


def _array(p: _Payload, name: str, value: Any) -> tuple[Any, ...]:
    """The values of array field `name`, checked: as many as it holds, each in its range."""
    low, high, n = p._arrays_[name]
    field = f"{type(p).__name__}.{name}"
    try:
        values = tuple(value)
    except TypeError:
        raise TypeError(f"{field} takes {n} numbers, not {type(value).__name__}") from None
    if len(values) != n:
        raise ValueError(f"{field} takes {n} values, got {len(values)}")
    for i, x in enumerate(values):
        try:
            ok = low < x < high
        except TypeError:
            ok = False
        if not ok:
            raise _bad_value(f"{field}[{i}]", (low, high), x)
    return values


class RelativePose(_Payload):
    """`platoon.RelativePose.v1`, 24 bytes."""

    _fields_ = [
        ("x", ctypes.c_double),
        ("y", ctypes.c_double),
        ("theta", ctypes.c_double),
    ]
    _public_ = ("x", "y", "theta")
    _ranges_ = {"x": _F64, "y": _F64, "theta": _F64}

    x: float
    y: float
    theta: float

    if TYPE_CHECKING:

        def __init__(
            self,
            x: float = ...,
            y: float = ...,
            theta: float = ...,
        ) -> None: ...

    @staticmethod
    def type_name() -> str:
        return "platoon.RelativePose.v1"


class SensorSample(_Payload):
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
    _public_ = ("step", "vehicle", "has_predecessor", "phase", "predecessor", "v", "omega")
    _ranges_ = {"step": _U64, "vehicle": _U32, "has_predecessor": _U8, "phase": _U8, "v": _F64, "omega": _F64}
    _structs_ = frozenset({"predecessor"})

    step: int
    vehicle: int
    has_predecessor: int
    phase: int
    predecessor: RelativePose
    v: float
    omega: float

    if TYPE_CHECKING:

        def __init__(
            self,
            step: int = ...,
            vehicle: int = ...,
            has_predecessor: int = ...,
            phase: int = ...,
            predecessor: RelativePose = ...,
            v: float = ...,
            omega: float = ...,
        ) -> None: ...

    @staticmethod
    def type_name() -> str:
        return "platoon.SensorSample.v1"


class Beacon(_Payload):
    """`platoon.Beacon.v1`, 56 bytes."""

    _fields_ = [
        ("step", ctypes.c_uint64),
        ("vehicle", ctypes.c_uint32),
        ("announce", ctypes.c_uint8),
        ("coupled_law", ctypes.c_uint8),
        ("_reserved", ctypes.c_uint8 * 2),
        ("v", ctypes.c_double),
        ("omega", ctypes.c_double),
        ("e_x", ctypes.c_double),
        ("e_y", ctypes.c_double),
        ("e_theta", ctypes.c_double),
    ]
    _public_ = ("step", "vehicle", "announce", "coupled_law", "v", "omega", "e_x", "e_y", "e_theta")
    _ranges_ = {"step": _U64, "vehicle": _U32, "announce": _U8, "coupled_law": _U8, "v": _F64, "omega": _F64, "e_x": _F64, "e_y": _F64, "e_theta": _F64}

    step: int
    vehicle: int
    announce: int
    coupled_law: int
    v: float
    omega: float
    e_x: float
    e_y: float
    e_theta: float

    if TYPE_CHECKING:

        def __init__(
            self,
            step: int = ...,
            vehicle: int = ...,
            announce: int = ...,
            coupled_law: int = ...,
            v: float = ...,
            omega: float = ...,
            e_x: float = ...,
            e_y: float = ...,
            e_theta: float = ...,
        ) -> None: ...

    @staticmethod
    def type_name() -> str:
        return "platoon.Beacon.v1"


class Control(_Payload):
    """`platoon.Control.v1`, 40 bytes."""

    _fields_ = [
        ("step", ctypes.c_uint64),
        ("vehicle", ctypes.c_uint32),
        ("_reserved", ctypes.c_uint32),
        ("u", ctypes.c_double),
        ("omega", ctypes.c_double),
        ("omega_dot", ctypes.c_double),
    ]
    _public_ = ("step", "vehicle", "u", "omega", "omega_dot")
    _ranges_ = {"step": _U64, "vehicle": _U32, "u": _F64, "omega": _F64, "omega_dot": _F64}

    step: int
    vehicle: int
    u: float
    omega: float
    omega_dot: float

    if TYPE_CHECKING:

        def __init__(
            self,
            step: int = ...,
            vehicle: int = ...,
            u: float = ...,
            omega: float = ...,
            omega_dot: float = ...,
        ) -> None: ...

    @staticmethod
    def type_name() -> str:
        return "platoon.Control.v1"


class ControlMsg(_Payload):
    """`platoon.ControlMsg.v1`, 48 bytes."""

    _fields_ = [
        ("phase", ctypes.c_uint8),
        ("_reserved", ctypes.c_uint8),
        ("protocol", ctypes.c_uint16),
        ("_reserved2", ctypes.c_uint8 * 4),
        ("control", Control),
    ]
    _public_ = ("phase", "protocol", "control")
    _ranges_ = {"phase": _U8, "protocol": _U16}
    _structs_ = frozenset({"control"})

    phase: int
    protocol: int
    control: Control

    if TYPE_CHECKING:

        def __init__(
            self,
            phase: int = ...,
            protocol: int = ...,
            control: Control = ...,
        ) -> None: ...

    @staticmethod
    def type_name() -> str:
        return "platoon.ControlMsg.v1"


class ObserverTelemetry(_Payload):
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
    _public_ = ("step", "vehicle", "coupled", "e_bar", "gamma", "delta_hat", "gamma_hat", "s", "s_bar", "v_pse", "theta_pse", "kappa", "alpha", "alpha_dot", "q_coupling", "pred_beacon_age", "rear_beacon_age", "modes", "skipped_steps")
    _ranges_ = {"step": _U64, "vehicle": _U32, "coupled": _U32, "v_pse": _F64, "theta_pse": _F64, "kappa": _F64, "alpha": _F64, "alpha_dot": _F64, "q_coupling": _F64, "pred_beacon_age": _I32, "rear_beacon_age": _I32, "modes": _U32, "skipped_steps": _U32}
    _arrays_ = {"e_bar": (*_F64, 3), "gamma": (*_F64, 3), "delta_hat": (*_F64, 3), "gamma_hat": (*_F64, 3), "s": (*_F64, 3), "s_bar": (*_F64, 3)}

    step: int
    vehicle: int
    coupled: int
    e_bar: ctypes.Array[ctypes.c_double]
    gamma: ctypes.Array[ctypes.c_double]
    delta_hat: ctypes.Array[ctypes.c_double]
    gamma_hat: ctypes.Array[ctypes.c_double]
    s: ctypes.Array[ctypes.c_double]
    s_bar: ctypes.Array[ctypes.c_double]
    v_pse: float
    theta_pse: float
    kappa: float
    alpha: float
    alpha_dot: float
    q_coupling: float
    pred_beacon_age: int
    rear_beacon_age: int
    modes: int
    skipped_steps: int

    if TYPE_CHECKING:

        def __init__(
            self,
            step: int = ...,
            vehicle: int = ...,
            coupled: int = ...,
            e_bar: Iterable[float] = ...,
            gamma: Iterable[float] = ...,
            delta_hat: Iterable[float] = ...,
            gamma_hat: Iterable[float] = ...,
            s: Iterable[float] = ...,
            s_bar: Iterable[float] = ...,
            v_pse: float = ...,
            theta_pse: float = ...,
            kappa: float = ...,
            alpha: float = ...,
            alpha_dot: float = ...,
            q_coupling: float = ...,
            pred_beacon_age: int = ...,
            rear_beacon_age: int = ...,
            modes: int = ...,
            skipped_steps: int = ...,
        ) -> None: ...

    @staticmethod
    def type_name() -> str:
        return "platoon.ObserverTelemetry.v1"


class AgentRecord(_Payload):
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
    _public_ = ("seq", "step", "vehicle", "phase", "has_telemetry", "control", "beacon", "telemetry")
    _ranges_ = {"seq": _U64, "step": _U64, "vehicle": _U32, "phase": _U8, "has_telemetry": _U8}
    _structs_ = frozenset({"control", "beacon", "telemetry"})

    seq: int
    step: int
    vehicle: int
    phase: int
    has_telemetry: int
    control: Control
    beacon: Beacon
    telemetry: ObserverTelemetry

    if TYPE_CHECKING:

        def __init__(
            self,
            seq: int = ...,
            step: int = ...,
            vehicle: int = ...,
            phase: int = ...,
            has_telemetry: int = ...,
            control: Control = ...,
            beacon: Beacon = ...,
            telemetry: ObserverTelemetry = ...,
        ) -> None: ...

    @staticmethod
    def type_name() -> str:
        return "platoon.AgentRecord.v1"


# (size, alignment, {field: offset}) of each payload, as the Rust types have them.
RUST_LAYOUTS: dict[str, tuple[int, int, dict[str, int]]] = {
    "RelativePose": (24, 8, {"x": 0, "y": 8, "theta": 16}),
    "SensorSample": (56, 8, {"step": 0, "vehicle": 8, "has_predecessor": 12, "phase": 13, "_reserved": 14, "predecessor": 16, "v": 40, "omega": 48}),
    "Beacon": (56, 8, {"step": 0, "vehicle": 8, "announce": 12, "coupled_law": 13, "_reserved": 14, "v": 16, "omega": 24, "e_x": 32, "e_y": 40, "e_theta": 48}),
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
