//! The memory layouts of the agent protocol's payloads (`docs/AGENT-PROTOCOL.md`), read off
//! the Rust types: every field's name, offset, size and type, each struct's size, alignment and
//! iceoryx2 type name. The C header `include/platoon_agent.h` and the Python `ctypes`
//! definitions `python/platoon_agent/layouts.py` are generated from these tables
//! ([`c_header`], [`python_ctypes`]); a test keeps the committed files in step, and another
//! compiles the header and imports the Python module and compares every size and offset.
//!
//! Offsets and sizes come from `offset_of!` and `size_of` of the real fields, so they follow any
//! change of the types. What this module declares by hand is the list of fields and their wire
//! types; [`Layout::check`] holds them to the types: the fields must tile the struct from byte 0
//! to its size without a gap or an overlap (the payloads spell their padding out as `_reserved`
//! fields), and each declared wire type must have its field's size. A field added, removed,
//! retyped or moved without this table fails that check.
//!
//! ```
//! use platoon_model::layout::{agent_layouts, Layout};
//! let layouts = agent_layouts();
//! let beacon = layouts.iter().find(|l| l.name == "Beacon").unwrap();
//! assert_eq!(beacon.type_name, "platoon.Beacon.v1");
//! assert_eq!((beacon.size, beacon.align), (56, 8));
//! assert!(layouts.iter().all(|l| l.check(&layouts).is_ok()));
//! ```

use crate::geometry::RelativePose;
use crate::messages::{
    AgentRecord, Beacon, Control, ControlMsg, ObserverTelemetry, SensorSample, PROTOCOL_VERSION,
};
use std::fmt::Write as _;
use std::mem::{align_of, offset_of, size_of};

/// A scalar of the wire format (little-endian, as the host).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scalar {
    U8,
    U16,
    U32,
    I32,
    U64,
    F64,
}

impl Scalar {
    pub fn size(self) -> usize {
        match self {
            Scalar::U8 => 1,
            Scalar::U16 => 2,
            Scalar::U32 | Scalar::I32 => 4,
            Scalar::U64 | Scalar::F64 => 8,
        }
    }

    fn c(self) -> &'static str {
        match self {
            Scalar::U8 => "uint8_t",
            Scalar::U16 => "uint16_t",
            Scalar::U32 => "uint32_t",
            Scalar::I32 => "int32_t",
            Scalar::U64 => "uint64_t",
            Scalar::F64 => "double",
        }
    }

    fn ctypes(self) -> &'static str {
        match self {
            Scalar::U8 => "ctypes.c_uint8",
            Scalar::U16 => "ctypes.c_uint16",
            Scalar::U32 => "ctypes.c_uint32",
            Scalar::I32 => "ctypes.c_int32",
            Scalar::U64 => "ctypes.c_uint64",
            Scalar::F64 => "ctypes.c_double",
        }
    }

    /// The generated Python's name of its bounds (`_U8`, ..., `_F64`: the values a field of it
    /// takes, both bounds excluded) and the Python type of its values.
    fn python(self) -> (&'static str, &'static str) {
        match self {
            Scalar::U8 => ("_U8", "int"),
            Scalar::U16 => ("_U16", "int"),
            Scalar::U32 => ("_U32", "int"),
            Scalar::I32 => ("_I32", "int"),
            Scalar::U64 => ("_U64", "int"),
            Scalar::F64 => ("_F64", "float"),
        }
    }
}

/// The wire type of a field.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WireType {
    Scalar(Scalar),
    /// `[scalar; n]`.
    Array(Scalar, usize),
    /// Another payload of the table, by its Rust name.
    Struct(&'static str),
}

/// One field of a payload.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Field {
    pub name: &'static str,
    pub offset: usize,
    /// `size_of` the Rust field.
    pub size: usize,
    pub wire: WireType,
}

/// One payload: its Rust name, iceoryx2 type name, size, alignment and fields in order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Layout {
    pub name: &'static str,
    pub type_name: &'static str,
    pub size: usize,
    pub align: usize,
    pub fields: Vec<Field>,
}

/// Why a [`Layout`] does not describe its Rust type.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LayoutError {
    #[error("{layout}: field `{field}` starts at byte {offset}, expected {expected} (a field is missing from the table, or padding is implicit)")]
    Gap {
        layout: &'static str,
        field: &'static str,
        offset: usize,
        expected: usize,
    },
    #[error("{layout}: the fields end at byte {end}, the struct has {size} bytes")]
    Tail {
        layout: &'static str,
        end: usize,
        size: usize,
    },
    #[error("{layout}: field `{field}` has {size} bytes, its wire type {wire:?} has {wire_size}")]
    Size {
        layout: &'static str,
        field: &'static str,
        size: usize,
        wire: WireType,
        wire_size: usize,
    },
    #[error("{layout}: field `{field}` is a struct `{target}` that the table does not hold (or holds only after it)")]
    UnknownStruct {
        layout: &'static str,
        field: &'static str,
        target: &'static str,
    },
}

impl Layout {
    /// The size of `wire` as `layouts` (the structs before this one) define it.
    fn wire_size(wire: WireType, layouts: &[Layout]) -> Option<usize> {
        match wire {
            WireType::Scalar(s) => Some(s.size()),
            WireType::Array(s, n) => Some(s.size() * n),
            WireType::Struct(name) => layouts.iter().find(|l| l.name == name).map(|l| l.size),
        }
    }

    /// Checks that the fields tile the struct and that each wire type has its field's size.
    pub fn check(&self, layouts: &[Layout]) -> Result<(), LayoutError> {
        let mut end = 0;
        for f in &self.fields {
            if f.offset != end {
                return Err(LayoutError::Gap {
                    layout: self.name,
                    field: f.name,
                    offset: f.offset,
                    expected: end,
                });
            }
            let wire_size = Self::wire_size(f.wire, layouts).ok_or(LayoutError::UnknownStruct {
                layout: self.name,
                field: f.name,
                target: match f.wire {
                    WireType::Struct(t) => t,
                    _ => "",
                },
            })?;
            if wire_size != f.size {
                return Err(LayoutError::Size {
                    layout: self.name,
                    field: f.name,
                    size: f.size,
                    wire: f.wire,
                    wire_size,
                });
            }
            end = f.offset + f.size;
        }
        if end != self.size {
            return Err(LayoutError::Tail {
                layout: self.name,
                end,
                size: self.size,
            });
        }
        Ok(())
    }
}

/// The size of a field, through a projection (`|s: &T| &s.field`).
fn size_of_field<T, F>(_: fn(&T) -> &F) -> usize {
    size_of::<F>()
}

/// The layout of `$t` with the fields listed (name: wire type), offsets and sizes read off it.
macro_rules! layout {
    ($t:ident, [$($field:ident: $wire:expr),* $(,)?]) => {
        Layout {
            name: stringify!($t),
            type_name: concat!("platoon.", stringify!($t), ".v1"),
            size: size_of::<$t>(),
            align: align_of::<$t>(),
            fields: vec![$(Field {
                name: stringify!($field),
                offset: offset_of!($t, $field),
                size: size_of_field(|s: &$t| &s.$field),
                wire: $wire,
            }),*],
        }
    };
}

/// Every payload an agent reads or writes, each after the structs it holds.
pub fn agent_layouts() -> Vec<Layout> {
    use Scalar::*;
    use WireType::{Array as A, Scalar as S, Struct as St};
    vec![
        layout!(RelativePose, [x: S(F64), y: S(F64), theta: S(F64)]),
        layout!(SensorSample, [
            step: S(U64), vehicle: S(U32), has_predecessor: S(U8), phase: S(U8),
            _reserved: A(U8, 2), predecessor: St("RelativePose"), v: S(F64), omega: S(F64),
        ]),
        layout!(Beacon, [
            step: S(U64), vehicle: S(U32), announce: S(U8), coupled_law: S(U8),
            _reserved: A(U8, 2), v: S(F64), omega: S(F64),
            e_x: S(F64), e_y: S(F64), e_theta: S(F64),
        ]),
        layout!(Control, [
            step: S(U64), vehicle: S(U32), _reserved: S(U32),
            u: S(F64), omega: S(F64), omega_dot: S(F64),
        ]),
        layout!(ControlMsg, [
            phase: S(U8), _reserved: S(U8), protocol: S(U16), _reserved2: A(U8, 4),
            control: St("Control"),
        ]),
        layout!(ObserverTelemetry, [
            step: S(U64), vehicle: S(U32), coupled: S(U32),
            e_bar: A(F64, 3), gamma: A(F64, 3), delta_hat: A(F64, 3), gamma_hat: A(F64, 3),
            s: A(F64, 3), s_bar: A(F64, 3), v_pse: S(F64), theta_pse: S(F64),
            kappa: S(F64), alpha: S(F64), alpha_dot: S(F64), q_coupling: S(F64),
            pred_beacon_age: S(I32), rear_beacon_age: S(I32), modes: S(U32), skipped_steps: S(U32),
        ]),
        layout!(AgentRecord, [
            seq: S(U64), step: S(U64), vehicle: S(U32), phase: S(U8), has_telemetry: S(U8),
            _reserved: A(U8, 2), control: St("Control"), beacon: St("Beacon"),
            telemetry: St("ObserverTelemetry"),
        ]),
    ]
}

fn banner(comment: &str) -> String {
    format!(
        "{comment} @generated from the Rust types by platoon-model's `layout` module: do not edit.\n\
         {comment} Regenerate with `PLATOON_REGENERATE=1 cargo test -p platoon-model layouts`.\n\
         {comment} The agent protocol, version {PROTOCOL_VERSION}: docs/AGENT-PROTOCOL.md.\n"
    )
}

/// The C header of the payloads: one `typedef struct` each, with the sizes and offsets checked
/// by `_Static_assert` when it is compiled, and the type names and protocol version as macros.
pub fn c_header() -> String {
    let mut h = banner("//");
    h.push_str(
        "// A vehicle's step with it: examples/c/step.c (cc -std=c11 -Wall -Wextra -Werror).\n",
    );
    h.push_str("#ifndef PLATOON_AGENT_H\n#define PLATOON_AGENT_H\n\n#include <stddef.h>\n#include <stdint.h>\n\n");
    let _ = writeln!(h, "#define PLATOON_PROTOCOL_VERSION {PROTOCOL_VERSION}\n");
    for l in agent_layouts() {
        let _ = writeln!(h, "/* iceoryx2 type name of platoon_{}: */", l.name);
        let _ = writeln!(
            h,
            "#define PLATOON_{}_TYPE_NAME \"{}\"",
            l.name.to_uppercase(),
            l.type_name
        );
        let _ = writeln!(h, "typedef struct platoon_{} {{", l.name);
        for f in &l.fields {
            let decl = match f.wire {
                WireType::Scalar(s) => format!("{} {}", s.c(), f.name),
                WireType::Array(s, n) => format!("{} {}[{n}]", s.c(), f.name),
                WireType::Struct(t) => format!("platoon_{t} {}", f.name),
            };
            let _ = writeln!(h, "    {decl}; /* offset {} */", f.offset);
        }
        let _ = writeln!(h, "}} platoon_{};", l.name);
        let _ = writeln!(
            h,
            "_Static_assert(sizeof(platoon_{0}) == {1}, \"platoon_{0}: {1} bytes\");",
            l.name, l.size
        );
        let _ = writeln!(
            h,
            "_Static_assert(_Alignof(platoon_{0}) == {1}, \"platoon_{0}: aligned to {1}\");",
            l.name, l.align
        );
        for f in &l.fields {
            let _ = writeln!(
                h,
                "_Static_assert(offsetof(platoon_{0}, {1}) == {2}, \"platoon_{0}.{1} at {2}\");",
                l.name, f.name, f.offset
            );
        }
        h.push('\n');
    }
    h.push_str("#endif /* PLATOON_AGENT_H */\n");
    h
}

/// The Python base class of the payloads (`_Payload`) and what it needs: a field is set by its
/// name only (a constructor's keyword, an assignment), to a value in its range (a float must be
/// finite); anything else raises at once, naming the field.
const PYTHON_PAYLOAD_BASE: &str = r#"#: The values a scalar field takes: (lower, upper), both excluded (a float must be finite).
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
"#;

/// The Python `ctypes` definitions of the payloads, for PyPI `iceoryx2` (a payload class with a
/// static `type_name()`), with the sizes and offsets the module checks when it is imported.
/// Each is a `_Payload` ([`PYTHON_PAYLOAD_BASE`]: set by field names only, to values in range)
/// and declares its fields and constructor for a type checker (`mypy --strict`).
pub fn python_ctypes() -> String {
    let mut p = banner("#");
    p.push_str(
        "\"\"\"The agent protocol's payloads as ctypes structures (generated).\n\n\
         A payload is built and changed by its field names only: a name that is not one of its\n\
         fields (a typo, a reserved `_` field), a float that is not finite, an integer out of its\n\
         field's range or an array of another length raises at once, naming the field\n\
         (`Control(omga=1.0)`: `TypeError: Control has no field 'omga' ...`).\n\"\"\"\n\n\
         from __future__ import annotations\n\nimport ctypes\n\
         from typing import TYPE_CHECKING, Any, ClassVar, Iterable\n\n",
    );
    let _ = writeln!(p, "PROTOCOL_VERSION = {PROTOCOL_VERSION}\n");
    p.push_str(PYTHON_PAYLOAD_BASE);
    let mut names = Vec::new();
    for l in agent_layouts() {
        names.push(l.name);
        let _ = writeln!(p, "\n\nclass {}(_Payload):", l.name);
        let _ = writeln!(p, "    \"\"\"`{}`, {} bytes.\"\"\"\n", l.type_name, l.size);
        p.push_str("    _fields_ = [\n");
        for f in &l.fields {
            let ty = match f.wire {
                WireType::Scalar(s) => s.ctypes().to_string(),
                WireType::Array(s, n) => format!("{} * {n}", s.ctypes()),
                WireType::Struct(t) => t.to_string(),
            };
            let _ = writeln!(p, "        (\"{}\", {ty}),", f.name);
        }
        p.push_str("    ]\n");
        // the fields a user sets, with their bounds, their types and the constructor's
        // parameters (the reserved `_` fields are none of them)
        let public: Vec<&Field> = l
            .fields
            .iter()
            .filter(|f| !f.name.starts_with('_'))
            .collect();
        let (mut ranges, mut arrays, mut structs) = (Vec::new(), Vec::new(), Vec::new());
        let (mut annotations, mut params) = (String::new(), String::new());
        for f in &public {
            let (ty, param) = match f.wire {
                WireType::Scalar(s) => {
                    ranges.push(format!("\"{}\": {}", f.name, s.python().0));
                    (s.python().1.to_string(), s.python().1.to_string())
                }
                WireType::Array(s, n) => {
                    let (bounds, py) = s.python();
                    arrays.push(format!("\"{}\": (*{bounds}, {n})", f.name));
                    (
                        format!("ctypes.Array[{}]", s.ctypes()),
                        format!("Iterable[{py}]"),
                    )
                }
                WireType::Struct(t) => {
                    structs.push(format!("\"{}\"", f.name));
                    (t.to_string(), t.to_string())
                }
            };
            let _ = writeln!(annotations, "    {}: {ty}", f.name);
            let _ = writeln!(params, "            {}: {param} = ...,", f.name);
        }
        let quoted: Vec<String> = public.iter().map(|f| format!("\"{}\"", f.name)).collect();
        let comma = if quoted.len() == 1 { "," } else { "" };
        let _ = writeln!(p, "    _public_ = ({}{comma})", quoted.join(", "));
        if !ranges.is_empty() {
            let _ = writeln!(p, "    _ranges_ = {{{}}}", ranges.join(", "));
        }
        if !arrays.is_empty() {
            let _ = writeln!(p, "    _arrays_ = {{{}}}", arrays.join(", "));
        }
        if !structs.is_empty() {
            let _ = writeln!(p, "    _structs_ = frozenset({{{}}})", structs.join(", "));
        }
        let _ = write!(
            p,
            "\n{annotations}\n    if TYPE_CHECKING:\n\n        def __init__(\n            self,\n{params}        ) -> None: ...\n"
        );
        p.push_str("\n    @staticmethod\n    def type_name() -> str:\n");
        let _ = writeln!(p, "        return \"{}\"", l.type_name);
    }
    p.push('\n');
    p.push_str(
        "\n# (size, alignment, {field: offset}) of each payload, as the Rust types have them.\n",
    );
    p.push_str("RUST_LAYOUTS: dict[str, tuple[int, int, dict[str, int]]] = {\n");
    for l in agent_layouts() {
        let fields: Vec<String> = l
            .fields
            .iter()
            .map(|f| format!("\"{}\": {}", f.name, f.offset))
            .collect();
        let _ = writeln!(
            p,
            "    \"{}\": ({}, {}, {{{}}}),",
            l.name,
            l.size,
            l.align,
            fields.join(", ")
        );
    }
    p.push_str("}\n\n");
    let _ = writeln!(
        p,
        "for _cls in ({},):\n    _size, _align, _offsets = RUST_LAYOUTS[_cls.__name__]\n    assert ctypes.sizeof(_cls) == _size, _cls\n    assert ctypes.alignment(_cls) == _align, _cls\n    for _name, _offset in _offsets.items():\n        assert getattr(_cls, _name).offset == _offset, (_cls, _name)",
        names.join(", ")
    );
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_layout_tiles_its_struct_and_declares_each_field_with_its_size() {
        let layouts = agent_layouts();
        for (i, l) in layouts.iter().enumerate() {
            l.check(&layouts[..i]).unwrap();
        }
        assert_eq!(layouts.len(), 7);
    }

    #[test]
    fn a_table_that_misses_a_field_or_gives_it_the_wrong_type_fails_the_check() {
        let layouts = agent_layouts();
        let beacon = layouts.iter().find(|l| l.name == "Beacon").unwrap();
        let mut missing = beacon.clone();
        missing.fields.remove(2); // `announce`
        assert!(matches!(
            missing.check(&layouts),
            Err(LayoutError::Gap {
                field: "coupled_law",
                ..
            })
        ));
        let mut retyped = beacon.clone();
        retyped.fields[1].wire = WireType::Scalar(Scalar::U64);
        assert!(matches!(
            retyped.check(&layouts),
            Err(LayoutError::Size {
                field: "vehicle",
                ..
            })
        ));
        let mut cut = beacon.clone();
        cut.fields.pop();
        assert!(matches!(cut.check(&layouts), Err(LayoutError::Tail { .. })));
    }

    #[test]
    fn the_sizes_are_those_of_the_protocol_document() {
        let size = |name: &str| {
            agent_layouts()
                .into_iter()
                .find(|l| l.name == name)
                .unwrap()
                .size
        };
        // docs/AGENT-PROTOCOL.md: RelativePose 24, SensorSample 56, Beacon 56, Control 40,
        // ControlMsg 48, ObserverTelemetry 224, AgentRecord 344
        assert_eq!(size("RelativePose"), 24);
        assert_eq!(size("SensorSample"), 56);
        assert_eq!(size("Beacon"), 56);
        assert_eq!(size("Control"), 40);
        assert_eq!(size("ControlMsg"), 48);
        assert_eq!(size("ObserverTelemetry"), 224);
        assert_eq!(size("AgentRecord"), 344);
    }

    fn committed(rel: &str, fresh: &str) {
        let path = format!("{}/../{rel}", env!("CARGO_MANIFEST_DIR"));
        if std::env::var_os("PLATOON_REGENERATE").is_some() {
            if let Some(dir) = std::path::Path::new(&path).parent() {
                std::fs::create_dir_all(dir).unwrap();
            }
            std::fs::write(&path, fresh).unwrap();
        }
        let text = std::fs::read_to_string(&path).unwrap_or_default();
        assert!(
            text == fresh,
            "{rel} is stale: run `PLATOON_REGENERATE=1 cargo test -p platoon-model layouts`"
        );
    }

    #[test]
    fn committed_layouts_are_up_to_date() {
        committed("include/platoon_agent.h", &c_header());
        committed("python/platoon_agent/layouts.py", &python_ctypes());
    }

    /// The table as the C and Python checks print it: `NAME SIZE ALIGN [TYPE_NAME]`, then
    /// `NAME.FIELD OFFSET` for each field.
    fn listing(with_type_name: bool) -> String {
        let mut out = String::new();
        for l in agent_layouts() {
            let _ = write!(out, "{} {} {}", l.name, l.size, l.align);
            if with_type_name {
                let _ = write!(out, " {}", l.type_name);
            }
            out.push('\n');
            for f in &l.fields {
                let _ = writeln!(out, "{}.{} {}", l.name, f.name, f.offset);
            }
        }
        out
    }

    fn scratch(name: &str) -> std::path::PathBuf {
        let dir =
            std::env::temp_dir().join(format!("platoon-layouts-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn the_generated_c_header_compiles_and_its_sizes_and_offsets_are_the_rust_ones() {
        // The header's _Static_asserts hold the Rust sizes, alignments and offsets; the program
        // prints what the C compiler laid out, compared here with the table.
        let dir = scratch("c");
        std::fs::write(dir.join("platoon_agent.h"), c_header()).unwrap();
        let mut prog =
            String::from("#include <stdio.h>\n#include \"platoon_agent.h\"\nint main(void) {\n");
        for l in agent_layouts() {
            let _ = writeln!(
                prog,
                "    printf(\"{0} %zu %zu\\n\", sizeof(platoon_{0}), _Alignof(platoon_{0}));",
                l.name
            );
            for f in &l.fields {
                let _ = writeln!(
                    prog,
                    "    printf(\"{0}.{1} %zu\\n\", offsetof(platoon_{0}, {1}));",
                    l.name, f.name
                );
            }
        }
        prog.push_str("    return 0;\n}\n");
        std::fs::write(dir.join("check.c"), prog).unwrap();
        let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
        let out = std::process::Command::new(&cc)
            .args(["-std=c11", "-Wall", "-Werror", "-o"])
            .arg(dir.join("check"))
            .arg(dir.join("check.c"))
            .output()
            .unwrap_or_else(|e| panic!("cannot run the C compiler `{cc}` (set CC): {e}"));
        assert!(
            out.status.success(),
            "{cc} refused the header: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let run = std::process::Command::new(dir.join("check"))
            .output()
            .unwrap();
        assert_eq!(String::from_utf8_lossy(&run.stdout), listing(false));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn the_c_usage_example_compiles_with_every_warning_an_error_and_a_misspelled_field_does_not() {
        // examples/c/step.c with the generated header: a step's Control and Beacon from its
        // SensorSample, and a non-finite command caught where it is made
        let dir = scratch("c-example");
        std::fs::write(dir.join("platoon_agent.h"), c_header()).unwrap();
        let example = std::path::PathBuf::from(format!(
            "{}/../examples/c/step.c",
            env!("CARGO_MANIFEST_DIR")
        ));
        let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
        let compile = |source: &std::path::Path, program: &str| {
            std::process::Command::new(&cc)
                .args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-I"])
                .arg(&dir)
                .arg(source)
                .arg("-o")
                .arg(dir.join(program))
                .arg("-lm")
                .output()
                .unwrap_or_else(|e| panic!("cannot run the C compiler `{cc}` (set CC): {e}"))
        };
        let out = compile(&example, "step");
        assert!(
            out.status.success(),
            "{cc} refused examples/c/step.c: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let run = std::process::Command::new(dir.join("step"))
            .output()
            .unwrap();
        assert!(run.status.success(), "{run:?}");
        assert_eq!(
            String::from_utf8_lossy(&run.stdout),
            "platoon.Control.v1 step 7 vehicle 3 u 1.000 omega 0.050\n\
             platoon.Beacon.v1 step 7 vehicle 3 v 1.000 e_x 0.500\n"
        );
        assert_eq!(
            String::from_utf8_lossy(&run.stderr),
            "vehicle 3, step 8: Control.u is not finite\n"
        );
        // a misspelled field is a compile error that names it
        let text = std::fs::read_to_string(&example).unwrap();
        let typo = text.replacen(".omega = 1.5", ".omga = 1.5", 1);
        assert_ne!(typo, text);
        std::fs::write(dir.join("typo.c"), typo).unwrap();
        let out = compile(&dir.join("typo.c"), "typo");
        assert!(!out.status.success());
        assert!(String::from_utf8_lossy(&out.stderr).contains("omga"));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn the_generated_python_ctypes_import_and_their_sizes_and_offsets_are_the_rust_ones() {
        let dir = scratch("py");
        std::fs::write(dir.join("layouts.py"), python_ctypes()).unwrap();
        let mut script = String::from("import ctypes, layouts\n");
        for l in agent_layouts() {
            let _ = writeln!(
                script,
                "print('{0}', ctypes.sizeof(layouts.{0}), ctypes.alignment(layouts.{0}), layouts.{0}.type_name())",
                l.name
            );
            for f in &l.fields {
                let _ = writeln!(
                    script,
                    "print('{0}.{1}', layouts.{0}.{1}.offset)",
                    l.name, f.name
                );
            }
        }
        let out = std::process::Command::new("python3")
            .arg("-c")
            .arg(&script)
            .current_dir(&dir)
            .output()
            .unwrap_or_else(|e| panic!("cannot run python3: {e}"));
        assert!(
            out.status.success(),
            "python3: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert_eq!(String::from_utf8_lossy(&out.stdout), listing(true));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn the_python_package_of_the_repository_imports_with_the_protocol_version_and_type_names() {
        let python = format!("{}/../python", env!("CARGO_MANIFEST_DIR"));
        let out = std::process::Command::new("python3")
            .args([
                "-c",
                "import platoon_agent as p; print(p.PROTOCOL_VERSION, p.Beacon.type_name(), p.AgentRecord.type_name())",
            ])
            .env("PYTHONPATH", &python)
            .env("PYTHONDONTWRITEBYTECODE", "1")
            .output()
            .unwrap_or_else(|e| panic!("cannot run python3: {e}"));
        assert!(
            out.status.success(),
            "python3: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert_eq!(
            String::from_utf8_lossy(&out.stdout),
            format!("{PROTOCOL_VERSION} platoon.Beacon.v1 platoon.AgentRecord.v1\n")
        );
    }
}
