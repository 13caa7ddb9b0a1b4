"""A CDR codec compiled from a `ros2msg` schema text alone, for tests/validate_mcap.py.

The schema (the main definition, then `MSG: pkg/Name` sections after `=====` lines) is parsed
once into a layout: runs of fixed-size fields (primitives, fixed arrays of them) become one
`struct.Struct` per starting alignment, strings and sequences are read with their length
prefix, nested messages recursively. `decode(data)` returns the fields as a dict (nested
messages as dicts, arrays as lists) and raises `CdrError` unless encoding those fields again
gives back exactly `data`: the encapsulation header is CDR little endian, every padding byte is
zero, every bool is 0 or 1, every string ends in one NUL and is UTF-8, and no byte is left over.
The check is done without building the bytes again: each fixed run is packed from its values
and compared with its slice, which is what an encoder would write there.
"""

from __future__ import annotations

import re
import struct
from typing import Any, Callable

HEADER = b"\x00\x01\x00\x00"  # CDR, little endian, no options
PRIMITIVES: dict[str, str] = {
    "bool": "?", "byte": "B", "char": "B", "uint8": "B", "int8": "b",
    "uint16": "H", "int16": "h", "uint32": "I", "int32": "i",
    "uint64": "Q", "int64": "q", "float32": "f", "float64": "d",
}
U32 = struct.Struct("<I")
FIELD = re.compile(r"^([A-Za-z_][\w/]*)(?:<=\d+)?(\[(<=)?(\d*)\])?$")


class CdrError(ValueError):
    """The bytes are not the CDR encoding of a message of the schema."""


class Reader:
    __slots__ = ("data", "pos")

    def __init__(self, data: bytes) -> None:
        self.data = data
        self.pos = 4

    def pad(self, align: int) -> None:
        pad = (-(self.pos - 4)) % align
        if pad:
            if self.data[self.pos:self.pos + pad] != b"\0" * pad:
                raise CdrError(f"non-zero padding at byte {self.pos}")
            self.pos += pad

    def u32(self) -> int:
        self.pad(4)
        if self.pos + 4 > len(self.data):
            raise CdrError(f"ends inside a length at byte {self.pos}")
        (n,) = U32.unpack_from(self.data, self.pos)
        self.pos += 4
        return n

    def string(self) -> str:
        n = self.u32()
        end = self.pos + n
        if n < 1 or end > len(self.data) or self.data[end - 1] != 0:
            raise CdrError(f"a string of length {n} at byte {self.pos} without its NUL")
        text = self.data[self.pos:end - 1]
        if 0 in text:
            raise CdrError(f"a NUL inside the string at byte {self.pos}")
        self.pos = end
        return text.decode("utf-8")


class Run:
    """Consecutive fixed-size fields: one struct per start offset modulo 8."""

    def __init__(self) -> None:
        self.fields: list[tuple[str, str, int | None]] = []  # name, struct code, array length
        self.structs: dict[int, struct.Struct] = {}  # start % 8 -> struct, leading padding in it

    def add(self, name: str, code: str, count: int | None) -> None:
        self.fields.append((name, code, count))

    def layout(self, start: int) -> struct.Struct:
        """The struct of the run at payload offset `start`, its leading padding included."""
        key = start % 8
        got = self.structs.get(key)
        if got is None:
            fmt, off = "<", key
            for _, code, count in self.fields:
                size = struct.calcsize(code)
                pad = (-off) % size
                fmt += "x" * pad + f"{count or 1}{code}"
                off += pad + size * (count or 1)
            got = self.structs[key] = struct.Struct(fmt)
        return got

    def read(self, r: Reader, out: dict[str, Any]) -> None:
        st = self.layout(r.pos - 4)
        end = r.pos + st.size
        if end > len(r.data):
            raise CdrError(f"ends inside the fields {self.fields[0][0]}.. at byte {r.pos}")
        values = st.unpack_from(r.data, r.pos)
        if st.pack(*values) != r.data[r.pos:end]:
            raise CdrError(f"non-zero padding or a bool not 0/1 in {self.fields[0][0]}.. "
                           f"at byte {r.pos}")
        k = 0
        for name, _, count in self.fields:
            if count is None:
                out[name] = values[k]
                k += 1
            else:
                out[name] = list(values[k:k + count])
                k += count
        r.pos = end


Step = Callable[[Reader, dict[str, Any]], None]


class Message:
    """The compiled layout of one message type."""

    def __init__(self) -> None:
        self.steps: list[Step] = []

    def read(self, r: Reader) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for step in self.steps:
            step(r, out)
        return out


def sections(text: str, name: str) -> dict[str, list[str]]:
    """Type name -> its field lines, the main definition under `name`."""
    out: dict[str, list[str]] = {name: []}
    current = name
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        if set(line) == {"="}:
            current = ""
            continue
        if line.startswith("MSG:"):
            current = line[4:].strip()
            out[current] = []
            continue
        out[current].append(line)
    return out


class Codec:
    """The codec of the schema named `name` with text `text`."""

    def __init__(self, name: str, text: str) -> None:
        self.sections = sections(text, name)
        self.compiled: dict[str, Message] = {}
        self.main = self.compile(name)
        fields = [line.split()[:2] for line in self.sections[name]]
        self.step_vehicle_first = fields[:2] == [["uint64", "step"], ["uint32", "vehicle"]]

    def resolve(self, type_name: str, within: str) -> str:
        package = within.split("/")[0]
        short = type_name.split("/")[-1]
        for candidate in (type_name, f"{package}/{short}", f"{package}/msg/{short}"):
            if candidate in self.sections:
                return candidate
        for key in self.sections:
            if key.split("/")[-1] == short:
                return key
        raise CdrError(f"type '{type_name}' of '{within}' is not defined in the schema")

    def compile(self, name: str) -> Message:
        if name in self.compiled:
            return self.compiled[name]
        msg = self.compiled[name] = Message()
        run: Run | None = None
        for line in self.sections[name]:
            parts = line.split()
            if len(parts) < 2 or "=" in parts[1] or (len(parts) > 2 and parts[2].startswith("=")):
                continue  # a constant
            m = FIELD.match(parts[0])
            if m is None:
                raise CdrError(f"{name}: cannot read the field '{line}'")
            base, array, bounded, length = m.group(1), m.group(2), m.group(3), m.group(4)
            fixed = int(length) if array and not bounded and length else None
            field = parts[1]
            code = PRIMITIVES.get(base)
            if code is not None and (array is None or fixed is not None):
                if run is None:
                    run = Run()
                    msg.steps.append(run.read)
                run.add(field, code, fixed)
                continue
            run = None
            msg.steps.append(self.variable(field, base, array is not None, fixed, name))
        return msg

    def variable(self, field: str, base: str, is_array: bool, fixed: int | None,
                 within: str) -> Step:
        """The step that reads a string, a sequence, an array of strings or a nested message."""
        code = PRIMITIVES.get(base)
        if base in ("string", "wstring"):
            item: Callable[[Reader], Any] = Reader.string
        elif code is None:
            nested = self.compile(self.resolve(base, within))
            item = nested.read
        else:
            item = None  # a sequence of primitives: one struct for all its elements
        size = struct.calcsize(code) if code else 0

        def read(r: Reader, out: dict[str, Any]) -> None:
            if not is_array:
                out[field] = item(r)
                return
            n = fixed if fixed is not None else r.u32()
            if item is not None:
                out[field] = [item(r) for _ in range(n)]
                return
            if n:
                r.pad(size)
            st = struct.Struct(f"<{n}{code}")
            end = r.pos + st.size
            if end > len(r.data):
                raise CdrError(f"{field}: {n} elements run past the end")
            values = st.unpack_from(r.data, r.pos)
            if code == "?" and st.pack(*values) != r.data[r.pos:end]:
                raise CdrError(f"{field}: a bool not 0/1")
            out[field] = list(values)
            r.pos = end

        return read

    def decode(self, data: bytes) -> dict[str, Any]:
        if data[:4] != HEADER:
            raise CdrError(f"encapsulation header {bytes(data[:4]).hex()}, expected "
                           f"{HEADER.hex()} (CDR little endian)")
        r = Reader(bytes(data))
        try:
            value = self.main.read(r)
        except struct.error as e:
            raise CdrError(str(e)) from e
        except UnicodeDecodeError as e:
            raise CdrError(f"a string is not UTF-8: {e}") from e
        if r.pos != len(r.data):
            raise CdrError(f"{len(r.data) - r.pos} bytes left over after the last field")
        return value
