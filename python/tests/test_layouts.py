"""The payload classes take their fields by name only, with values in range: a typo, a reserved
field, a non-finite float, an integer out of range raise at once, naming the field; a valid
payload is built as before."""

from __future__ import annotations

import copy
import ctypes
import math
import pickle
import struct
import unittest
from typing import Any

import platoon_agent as pa
from platoon_agent import layouts

PAYLOADS: list[type[Any]] = [
    layouts.RelativePose,
    layouts.SensorSample,
    layouts.Beacon,
    layouts.Control,
    layouts.ControlMsg,
    layouts.ObserverTelemetry,
    layouts.AgentRecord,
]
NOT_FINITE = (math.nan, math.inf, -math.inf)


def fields_of(cls: type[Any], of: Any) -> list[str]:
    """The public fields of `cls` whose ctypes type is `of` (a type, or `Array` for arrays)."""
    names = []
    for name, ty in cls._fields_:
        if name.startswith("_"):
            continue
        if of is ctypes.Array and issubclass(ty, ctypes.Array) or ty is of:
            names.append(name)
    return names


class Names(unittest.TestCase):
    def test_a_misspelled_field_raises_a_type_error_naming_it_and_listing_the_fields(
        self,
    ) -> None:
        with self.assertRaises(TypeError) as caught:
            pa.Control(u=1.0, omga=2.0)  # type: ignore[call-arg]
        self.assertEqual(
            str(caught.exception),
            "Control has no field 'omga' (fields: step, vehicle, u, omega, omega_dot); "
            "did you mean 'omega'?",
        )

    def test_every_payload_rejects_an_unknown_keyword_and_an_unknown_attribute(self) -> None:
        for cls in PAYLOADS:
            with self.subTest(cls.__name__):
                public = [n for n, _ in cls._fields_ if not n.startswith("_")]
                with self.assertRaisesRegex(TypeError, f"^{cls.__name__} has no field 'nosuch'"):
                    cls(nosuch=1)
                p = cls()
                with self.assertRaisesRegex(
                    AttributeError, f"^{cls.__name__} has no field 'nosuch'"
                ) as caught:
                    p.nosuch = 1
                # the fields a user sets, no reserved one
                self.assertIn(f"(fields: {', '.join(public)})", str(caught.exception))
                self.assertNotIn("_reserved", str(caught.exception))
                self.assertFalse(hasattr(p, "nosuch"))

    def test_an_attribute_typo_raises(self) -> None:
        c = pa.Control(u=1.0)
        with self.assertRaisesRegex(AttributeError, "Control has no field 'omga'.*'omega'"):
            c.omga = 2.0
        self.assertEqual((c.u, c.omega), (1.0, 0.0))
        # a payload inside another is checked too
        r = pa.AgentRecord()
        with self.assertRaisesRegex(AttributeError, "Beacon has no field 'e_z'"):
            r.beacon.e_z = 1.0

    def test_the_reserved_fields_are_not_settable(self) -> None:
        for cls in PAYLOADS:
            for name in [n for n, _ in cls._fields_ if n.startswith("_")]:
                with self.subTest(f"{cls.__name__}.{name}"):
                    with self.assertRaisesRegex(TypeError, f"{cls.__name__}.{name} is reserved"):
                        cls(**{name: 1})
                    with self.assertRaisesRegex(
                        AttributeError, f"{cls.__name__}.{name} is reserved"
                    ):
                        setattr(cls(), name, 1)

    def test_positional_values_are_the_public_fields_in_order(self) -> None:
        p = pa.RelativePose(1.0, 2.0, 0.5)
        self.assertEqual((p.x, p.y, p.theta), (1.0, 2.0, 0.5))
        c = pa.Control(7, 3, 1.5)  # step, vehicle, u: the reserved field is skipped
        self.assertEqual((c.step, c.vehicle, c.u), (7, 3, 1.5))
        with self.assertRaisesRegex(TypeError, "Control takes at most 5 positional values"):
            pa.Control(1, 2, 3.0, 4.0, 5.0, 6.0)  # type: ignore[call-arg]
        with self.assertRaisesRegex(TypeError, "RelativePose got field 'x' twice"):
            pa.RelativePose(1.0, x=2.0)  # type: ignore[misc]


class Values(unittest.TestCase):
    def test_every_float_field_rejects_a_value_that_is_not_finite_naming_it(self) -> None:
        for cls in PAYLOADS:
            for name in fields_of(cls, ctypes.c_double):
                for bad in NOT_FINITE:
                    with self.subTest(f"{cls.__name__}.{name} = {bad}"):
                        message = f"^{cls.__name__}.{name} is not finite: {bad}$"
                        with self.assertRaisesRegex(ValueError, message):
                            cls(**{name: bad})
                        p = cls()
                        with self.assertRaisesRegex(ValueError, message):
                            setattr(p, name, bad)
                        self.assertEqual(getattr(p, name), 0.0)

    def test_every_float_array_rejects_a_value_that_is_not_finite_or_a_wrong_length(
        self,
    ) -> None:
        arrays = fields_of(layouts.ObserverTelemetry, ctypes.Array)
        self.assertEqual(len(arrays), 6)
        for name in arrays:
            with self.subTest(name):
                with self.assertRaisesRegex(
                    ValueError, f"ObserverTelemetry.{name}\\[1\\] is not finite: nan"
                ):
                    bad: dict[str, Any] = {name: (0.0, math.nan, 0.0)}
                    pa.ObserverTelemetry(**bad)
                t = pa.ObserverTelemetry()
                with self.assertRaisesRegex(ValueError, f"ObserverTelemetry.{name} takes 3"):
                    setattr(t, name, (1.0, 2.0))
                with self.assertRaisesRegex(
                    ValueError, f"ObserverTelemetry.{name}\\[2\\] is not finite: inf"
                ):
                    setattr(t, name, [0.0, 0.0, math.inf])
                self.assertEqual(list(getattr(t, name)), [0.0, 0.0, 0.0])

    def test_an_integer_out_of_its_fields_range_or_a_value_of_another_type_raises(
        self,
    ) -> None:
        with self.assertRaisesRegex(ValueError, r"Control.step is out of range 0..=\d+: -1"):
            pa.Control(step=-1)
        with self.assertRaisesRegex(ValueError, r"SensorSample.phase is out of range 0..=255"):
            pa.SensorSample(phase=256)
        with self.assertRaisesRegex(ValueError, "ObserverTelemetry.pred_beacon_age"):
            pa.ObserverTelemetry(pred_beacon_age=1 << 31)
        self.assertEqual(pa.ObserverTelemetry(pred_beacon_age=-1).pred_beacon_age, -1)
        with self.assertRaisesRegex(TypeError, "Control.u must be a number, not str"):
            pa.Control(u="1.0")  # type: ignore[arg-type]
        with self.assertRaisesRegex(TypeError, "^Control.step: "):
            pa.Control(step=1.5)  # type: ignore[arg-type]
        with self.assertRaisesRegex(TypeError, "^SensorSample.predecessor: "):
            pa.SensorSample(predecessor=pa.Control())  # type: ignore[arg-type]


class Valid(unittest.TestCase):
    def test_a_valid_payload_has_the_bytes_it_had(self) -> None:
        c = pa.Control(step=4, vehicle=5, u=1.0, omega=-2.0, omega_dot=0.25)
        self.assertEqual(bytes(c), struct.pack("=QII3d", 4, 5, 0, 1.0, -2.0, 0.25))
        self.assertEqual(bytes(pa.Control()), bytes(40))
        c.u = 3
        c.omega = 1e308
        self.assertEqual((c.u, c.omega), (3.0, 1e308))
        b = pa.Beacon(step=1, vehicle=2, announce=1, v=1.5, e_x=-0.5)
        self.assertEqual((b.step, b.vehicle, b.announce, b.v, b.e_x), (1, 2, 1, 1.5, -0.5))

    def test_nested_payloads_and_arrays_are_set_and_written_through(self) -> None:
        s = pa.SensorSample(step=3, predecessor=pa.RelativePose(x=-0.5, y=0.1), v=1.0)
        self.assertEqual((s.predecessor.x, s.predecessor.y, s.v), (-0.5, 0.1, 1.0))
        s.predecessor.theta = 0.2  # a view into `s`
        self.assertEqual(s.predecessor.theta, 0.2)
        r = pa.AgentRecord(control=pa.Control(u=2.0))
        r.control.omega = 0.5
        r.beacon = pa.Beacon(v=4.0)
        self.assertEqual((r.control.u, r.control.omega, r.beacon.v), (2.0, 0.5, 4.0))
        m = pa.ControlMsg(phase=1, protocol=pa.PROTOCOL_VERSION, control=r.control)
        self.assertEqual((m.phase, m.protocol, m.control.omega), (1, 1, 0.5))
        t = pa.ObserverTelemetry(e_bar=[1.0, 2.0, 3.0], kappa=0.5)
        t.gamma = t.e_bar
        t.s[1] = 7.0
        self.assertEqual((list(t.gamma), list(t.s), t.kappa), ([1.0, 2.0, 3.0], [0, 7.0, 0], 0.5))

    def test_payloads_read_from_memory_copied_and_pickled_are_as_before(self) -> None:
        c = pa.Control(step=9, vehicle=3, u=1.0, omega=2.0)
        self.assertEqual(bytes(pa.Control.from_buffer_copy(bytes(c))), bytes(c))
        buffer = bytearray(40)
        view = pa.Control.from_buffer(buffer)
        view.omega = 4.0
        self.assertEqual(buffer[24:32], struct.pack("=d", 4.0))
        at = pa.Control.from_address(ctypes.addressof(c))
        self.assertEqual(at.omega, 2.0)
        # memory is not checked: a non-finite value read from a sample stays what it is
        raw = pa.Control.from_buffer_copy(struct.pack("=QII3d", 0, 0, 0, math.nan, 0, 0))
        self.assertTrue(math.isnan(raw.u))
        for again in (copy.copy(c), copy.deepcopy(c), pickle.loads(pickle.dumps(c))):
            self.assertEqual(bytes(again), bytes(c))
            with self.assertRaises(AttributeError):
                again.omga = 1.0


if __name__ == "__main__":
    unittest.main()
