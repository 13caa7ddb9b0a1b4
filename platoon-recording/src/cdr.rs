//! The per-vehicle streams of a recording in CDR, the compact binary encoding of ROS 2.
//!
//! The five streams of every vehicle (`/vehicle/<i>/sensor`, `actuation`, `control`, `v2v`,
//! `observer`) are nine tenths of a recording. In JSON a 64-bit float takes about 19 bytes and
//! the recorder spent most of its time formatting and compressing them; in CDR it takes 8, written
//! as they are (docs/recording.md, "Performance"). The channels say message encoding `cdr` and
//! schema encoding `ros2msg`: the schema is the `.msg` text of the message with its nested types
//! appended, so any reader decodes a message from the file alone (Foxglove natively, Python
//! `mcap` with `mcap-ros2-support`, the Rust reader of this crate with [`CdrMessage::decode`]).
//! The schemas carry the units and meanings as `#` comments.
//!
//! Encoding (OMG CDR, little endian, as ROS 2 writes it): a 4-byte header `00 01 00 00`, then
//! the fields in order, each primitive aligned to its size counted from the end of the header,
//! with zero padding; `bool` is one byte, `float64[3]` three doubles with no length, `string[]`
//! a `uint32` count and then each string as a `uint32` length (with the terminating NUL), the
//! bytes and a NUL. Nested messages are written inline.
//!
//! ```
//! use platoon_model::Control;
//! use platoon_recording::{CdrMessage, CdrWriter};
//!
//! let control = Control { step: 7, vehicle: 2, u: 0.5, omega: -0.25, omega_dot: 0.0, ..Control::default() };
//! let mut buf = Vec::new();
//! control.encode(&mut CdrWriter::new(&mut buf));
//! assert_eq!(&buf[..4], &[0, 1, 0, 0]);
//! assert_eq!(buf.len(), 4 + 8 + 4 + 4 + 3 * 8); // step, vehicle, padding, u, omega, omega_dot
//! assert_eq!(Control::decode(&buf).unwrap(), control);
//! ```

use platoon_model::{Beacon, Control, Mode, ModeSet, ObserverTelemetry, SensorSample};

/// Schema encoding of the CDR channels.
pub const SCHEMA_ENCODING: &str = "ros2msg";
/// Message encoding of the CDR channels.
pub const MESSAGE_ENCODING: &str = "cdr";

/// The encapsulation header: CDR, little endian, no options.
const HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Writes one CDR message into a buffer (appending; the buffer is usually cleared first).
pub struct CdrWriter<'a> {
    buf: &'a mut Vec<u8>,
    /// Where the message body starts in `buf` (after the header): alignment counts from here.
    origin: usize,
}

impl<'a> CdrWriter<'a> {
    /// Starts a message: writes the header.
    pub fn new(buf: &'a mut Vec<u8>) -> CdrWriter<'a> {
        buf.extend_from_slice(&HEADER);
        let origin = buf.len();
        CdrWriter { buf, origin }
    }

    fn align(&mut self, size: usize) {
        let misalign = (self.buf.len() - self.origin) % size;
        if misalign != 0 {
            self.buf.resize(self.buf.len() + size - misalign, 0);
        }
    }

    pub fn bool(&mut self, v: bool) {
        self.buf.push(u8::from(v));
    }

    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }

    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn i32(&mut self, v: i32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn u64(&mut self, v: u64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// A fixed-size array `float64[N]`: the elements, no length.
    pub fn f64_array(&mut self, v: &[f64]) {
        for x in v {
            self.f64(*x);
        }
    }

    pub fn string(&mut self, s: &str) {
        self.u32(s.len() as u32 + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }

    /// The degraded modes as `string[]` of their names.
    pub fn modes(&mut self, modes: ModeSet) {
        self.u32(modes.iter().count() as u32);
        for m in modes.iter() {
            self.string(m.name());
        }
    }
}

/// Why a CDR message could not be decoded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CdrDecodeError {
    #[error("{len} bytes, shorter than the 4-byte CDR header")]
    NoHeader { len: usize },
    #[error("encapsulation {kind:#06x}, expected 0x0001 (CDR, little endian)")]
    Encapsulation { kind: u16 },
    #[error("the message ends at byte {len} inside `{field}`")]
    Truncated { field: &'static str, len: usize },
    #[error("{extra} bytes after the last field")]
    Trailing { extra: usize },
    #[error("`{field}`: {what}")]
    Invalid { field: &'static str, what: String },
}

/// Reads one CDR message, field by field, in the order it was written.
pub struct CdrReader<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> CdrReader<'a> {
    /// Checks the header.
    pub fn new(data: &'a [u8]) -> Result<CdrReader<'a>, CdrDecodeError> {
        if data.len() < HEADER.len() {
            return Err(CdrDecodeError::NoHeader { len: data.len() });
        }
        let kind = u16::from_be_bytes([data[0], data[1]]);
        if kind != 1 {
            return Err(CdrDecodeError::Encapsulation { kind });
        }
        Ok(CdrReader { data, pos: 4 })
    }

    fn take<const N: usize>(&mut self, field: &'static str) -> Result<[u8; N], CdrDecodeError> {
        if N > 1 {
            let misalign = (self.pos - 4) % N;
            if misalign != 0 {
                self.pos += N - misalign;
            }
        }
        let bytes = self
            .data
            .get(self.pos..self.pos + N)
            .ok_or(CdrDecodeError::Truncated {
                field,
                len: self.data.len(),
            })?;
        self.pos += N;
        Ok(bytes.try_into().expect("N bytes"))
    }

    pub fn bool(&mut self, field: &'static str) -> Result<bool, CdrDecodeError> {
        match self.u8(field)? {
            0 => Ok(false),
            1 => Ok(true),
            b => Err(CdrDecodeError::Invalid {
                field,
                what: format!("bool byte {b}, expected 0 or 1"),
            }),
        }
    }

    pub fn u8(&mut self, field: &'static str) -> Result<u8, CdrDecodeError> {
        Ok(self.take::<1>(field)?[0])
    }

    pub fn u32(&mut self, field: &'static str) -> Result<u32, CdrDecodeError> {
        Ok(u32::from_le_bytes(self.take(field)?))
    }

    pub fn i32(&mut self, field: &'static str) -> Result<i32, CdrDecodeError> {
        Ok(i32::from_le_bytes(self.take(field)?))
    }

    pub fn u64(&mut self, field: &'static str) -> Result<u64, CdrDecodeError> {
        Ok(u64::from_le_bytes(self.take(field)?))
    }

    pub fn f64(&mut self, field: &'static str) -> Result<f64, CdrDecodeError> {
        Ok(f64::from_le_bytes(self.take(field)?))
    }

    pub fn f64_3(&mut self, field: &'static str) -> Result<[f64; 3], CdrDecodeError> {
        Ok([self.f64(field)?, self.f64(field)?, self.f64(field)?])
    }

    pub fn string(&mut self, field: &'static str) -> Result<&'a str, CdrDecodeError> {
        let len = self.u32(field)? as usize;
        let truncated = CdrDecodeError::Truncated {
            field,
            len: self.data.len(),
        };
        let bytes = self.data.get(self.pos..self.pos + len).ok_or(truncated)?;
        self.pos += len;
        // Writers differ on whether the empty string has its NUL (length 1) or not (length 0).
        let text = match bytes.split_last() {
            None => &[][..],
            Some((0, text)) => text,
            Some(_) => {
                return Err(CdrDecodeError::Invalid {
                    field,
                    what: "a string without its terminating NUL".to_string(),
                })
            }
        };
        std::str::from_utf8(text).map_err(|e| CdrDecodeError::Invalid {
            field,
            what: format!("not UTF-8: {e}"),
        })
    }

    /// The length of a sequence whose elements take at least `min_bytes` each: refused when
    /// the rest of the message cannot hold that many, so a corrupt count allocates nothing.
    pub fn sequence(
        &mut self,
        field: &'static str,
        min_bytes: usize,
    ) -> Result<usize, CdrDecodeError> {
        let n = self.u32(field)? as usize;
        let rest = self.data.len().saturating_sub(self.pos);
        if n.saturating_mul(min_bytes.max(1)) > rest {
            return Err(CdrDecodeError::Truncated {
                field,
                len: self.data.len(),
            });
        }
        Ok(n)
    }

    /// `string[]` of mode names.
    pub fn modes(&mut self, field: &'static str) -> Result<ModeSet, CdrDecodeError> {
        let count = self.u32(field)?;
        let mut set = ModeSet::EMPTY;
        for _ in 0..count {
            let name = self.string(field)?;
            let mode = Mode::ALL
                .iter()
                .copied()
                .find(|m| m.name() == name)
                .ok_or_else(|| CdrDecodeError::Invalid {
                    field,
                    what: format!("unknown mode `{name}`"),
                })?;
            set = set.with(mode, true);
        }
        Ok(set)
    }

    /// The message must end here.
    pub fn finish(self) -> Result<(), CdrDecodeError> {
        match self.data.len() - self.pos.min(self.data.len()) {
            0 => Ok(()),
            extra => Err(CdrDecodeError::Trailing { extra }),
        }
    }
}

/// The message of a per-vehicle stream (`sensor`, `actuation`, `control`, `v2v`, `observer`)
/// decoded to a JSON value with the field names of its schema: a generic view for tools and
/// tests. `None` for another stream.
pub fn decode_to_json(
    stream: &str,
    data: &[u8],
) -> Option<Result<serde_json::Value, CdrDecodeError>> {
    fn json<T: CdrMessage + serde::Serialize>(
        data: &[u8],
    ) -> Result<serde_json::Value, CdrDecodeError> {
        T::decode(data).map(|m| serde_json::to_value(m).expect("a message serializes"))
    }
    Some(match stream {
        "sensor" => json::<SensorRecord>(data),
        "actuation" => json::<ActuationRecord>(data),
        "control" => json::<Control>(data),
        "v2v" => json::<Beacon>(data),
        "observer" => json::<ObserverTelemetry>(data),
        _ => return None,
    })
}

/// The schema name and `ros2msg` text of a per-vehicle stream's messages as this version
/// records them; `None` for another stream.
pub fn schema_of_stream(stream: &str) -> Option<(&'static str, &'static str)> {
    Some(match stream {
        "sensor" => (SensorRecord::SCHEMA_NAME, SensorRecord::SCHEMA),
        "actuation" => (ActuationRecord::SCHEMA_NAME, ActuationRecord::SCHEMA),
        "control" => (Control::SCHEMA_NAME, Control::SCHEMA),
        "v2v" => (Beacon::SCHEMA_NAME, Beacon::SCHEMA),
        "observer" => (ObserverTelemetry::SCHEMA_NAME, ObserverTelemetry::SCHEMA),
        _ => return None,
    })
}

/// A message recorded in CDR: its schema and both directions of its encoding.
pub trait CdrMessage: Sized {
    /// The schema name, `platoon_msgs/msg/<Type>`.
    const SCHEMA_NAME: &'static str;
    /// The `ros2msg` schema text, nested types appended.
    const SCHEMA: &'static str;

    /// Appends the message's fields (the writer has written the header).
    fn encode(&self, w: &mut CdrWriter<'_>);

    /// Reads the fields after the header.
    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrDecodeError>;

    /// Decodes a whole message: header, fields, nothing after them.
    fn decode(data: &[u8]) -> Result<Self, CdrDecodeError> {
        let mut r = CdrReader::new(data)?;
        let msg = Self::read(&mut r)?;
        r.finish()?;
        Ok(msg)
    }
}

/// Declares a message recorded in CDR from one list of its fields, in the order they are
/// written: the `impl CdrMessage` with its `ros2msg` schema text, its encoder and its reader.
///
/// ```text
/// cdr_message! {
///     Type = "platoon_msgs/msg/Name";
///     "# the message's comment, one literal a line";
///     codec field # "the field's comment";          // self.field
///     codec field in outer # "...";                 // self.outer.field
///     Nested field in outer => { "# its comment"; codec x # "..."; ... };
/// }
/// ```
///
/// A codec is a method of [`CdrWriter`] and of [`CdrReader`] (`u64`, `u32`, `u8`, `i32`, `f64`,
/// `bool`, `f64_3` for `float64[3]`, `modes` for a [`ModeSet`] as `string[]`, `mode_bits` for
/// the bits of one); a nested message is written inline and its definition appended to the
/// schema. The reader starts from `Type::default()`, so fields not listed keep their defaults.
macro_rules! cdr_message {
    (
        $ty:ty = $schema_name:literal;
        $($doc:literal;)+
        $(
            $codec:ident $name:ident $(in $outer:ident)? $(# $comment:literal)? $(=> $nested:tt)?;
        )+
    ) => {
        impl CdrMessage for $ty {
            const SCHEMA_NAME: &'static str = $schema_name;
            const SCHEMA: &'static str = concat!(
                $($doc, "\n",)+
                $(ros_type!($codec), " ", stringify!($name), $(" # ", $comment,)? "\n",)+
                $($(nested_definition!($codec $nested),)?)+
            );

            fn encode(&self, w: &mut CdrWriter<'_>) {
                let msg = self;
                $(cdr_field!(encode w, msg $(.$outer)?, $codec $name $(=> $nested)?);)+
            }

            #[allow(clippy::field_reassign_with_default)]
            fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrDecodeError> {
                let mut msg = <$ty>::default();
                $(cdr_field!(read r, msg $(.$outer)?, $codec $name $(=> $nested)?);)+
                Ok(msg)
            }
        }
    };
}

/// The `ros2msg` type of a codec of [`cdr_message!`] (a nested message: its name).
macro_rules! ros_type {
    (u64) => {
        "uint64"
    };
    (u32) => {
        "uint32"
    };
    (u8) => {
        "uint8"
    };
    (i32) => {
        "int32"
    };
    (f64) => {
        "float64"
    };
    (bool) => {
        "bool"
    };
    (f64_3) => {
        "float64[3]"
    };
    (modes) => {
        "string[]"
    };
    (mode_bits) => {
        "string[]"
    };
    ($nested:ident) => {
        stringify!($nested)
    };
}

/// The definition of a nested message, appended to a `ros2msg` schema after a separator.
macro_rules! nested_definition {
    ($nested:ident { $($doc:literal;)+ $($codec:ident $name:ident $(# $comment:literal)?;)+ }) => {
        concat!(
            "================================================================================\n",
            "MSG: platoon_msgs/",
            stringify!($nested),
            "\n",
            $($doc, "\n",)+
            $(ros_type!($codec), " ", stringify!($name), $(" # ", $comment,)? "\n",)+
        )
    };
}

/// Writes (`encode`) or reads (`read`) the field `name` of `base` for [`cdr_message!`]; a nested
/// message field by field, its fields named `name.field` in errors.
macro_rules! cdr_field {
    (encode $w:ident, $base:expr, $nested:ident $name:ident
        => { $($doc:literal;)+ $($codec:ident $field:ident $(# $comment:literal)?;)+ }) => {
        $(cdr_codec!(encode $w, $codec, $base.$name.$field);)+
    };
    (read $r:ident, $base:expr, $nested:ident $name:ident
        => { $($doc:literal;)+ $($codec:ident $field:ident $(# $comment:literal)?;)+ }) => {
        $(
            $base.$name.$field = cdr_codec!(
                read $r, $codec, concat!(stringify!($name), ".", stringify!($field))
            );
        )+
    };
    (encode $w:ident, $base:expr, $codec:ident $name:ident) => {
        cdr_codec!(encode $w, $codec, $base.$name)
    };
    (read $r:ident, $base:expr, $codec:ident $name:ident) => {
        $base.$name = cdr_codec!(read $r, $codec, stringify!($name))
    };
}

/// One value through a codec of [`cdr_message!`].
macro_rules! cdr_codec {
    (encode $w:ident, f64_3, $v:expr) => {
        $w.f64_array(&$v)
    };
    (encode $w:ident, mode_bits, $v:expr) => {
        $w.modes(ModeSet::from_bits($v))
    };
    (encode $w:ident, $codec:ident, $v:expr) => {
        $w.$codec($v)
    };
    (read $r:ident, mode_bits, $name:expr) => {
        $r.modes($name)?.bits()
    };
    (read $r:ident, $codec:ident, $name:expr) => {
        $r.$codec($name)?
    };
}

#[cfg(test)]
const RELATIVE_POSE_MSG: &str = "\
# The predecessor's pose in the follower's body frame (x forward, y left).
float64 x # [m]
float64 y # [m]
float64 theta # [rad]
";

/// `/vehicle/<i>/sensor`: what the plant measured for vehicle i at a step, and whether the
/// sample reached the agent.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct SensorRecord {
    #[serde(flatten)]
    pub sample: SensorSample,
    /// The sample reached the agent (a sensor fault drops it).
    pub delivered: bool,
}

cdr_message! {
    SensorRecord = "platoon_msgs/msg/SensorSample";
    "# What vehicle `vehicle`'s onboard sensors measured at step `step`, with noise.";
    u64 step in sample;
    u32 vehicle in sample;
    u8 has_predecessor in sample # "1 for a follower (the predecessor's pose is measured)";
    u8 phase in sample # "0 control, 1 announce, 2 stop, 3 join, 4 end";
    RelativePose predecessor in sample => {
        "# The predecessor's pose in the follower's body frame (x forward, y left).";
        f64 x # "[m]";
        f64 y # "[m]";
        f64 theta # "[rad]";
    };
    f64 v in sample # "measured speed [m/s]";
    f64 omega in sample # "measured angular velocity [rad/s]";
    bool delivered # "the sample reached the agent";
}

/// `/vehicle/<i>/actuation`: the control the plant applied to vehicle i over a step, and why.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct ActuationRecord {
    pub step: u64,
    pub vehicle: u32,
    pub u: f64,
    pub omega: f64,
    pub omega_dot: f64,
    /// The agent's control for this step arrived in time.
    pub received: bool,
    /// The plant's degraded modes for the vehicle (hold, brake, ...).
    pub modes: ModeSet,
}

cdr_message! {
    ActuationRecord = "platoon_msgs/msg/Actuation";
    "# The control the plant applied to vehicle `vehicle` over [t_step, t_step+1).";
    u64 step;
    u32 vehicle;
    f64 u # "acceleration input [m/s^2]";
    f64 omega # "angular velocity input [rad/s]";
    f64 omega_dot # "its rate, the leader's profile only [rad/s^2]";
    bool received # "the agent's control for this step arrived in time";
    modes modes # "the plant's degraded modes: hold, brake, standstill, ...";
}

cdr_message! {
    Control = "platoon_msgs/msg/Control";
    "# The control vehicle `vehicle`'s agent computed for [t_step, t_step+1).";
    u64 step;
    u32 vehicle;
    f64 u # "acceleration input [m/s^2]";
    f64 omega # "angular velocity input [rad/s]";
    f64 omega_dot # "its rate, the leader's profile only [rad/s^2]";
}

cdr_message! {
    Beacon = "platoon_msgs/msg/Beacon";
    "# What vehicle `vehicle` broadcast over V2V after computing step `step`.";
    u64 step;
    u32 vehicle;
    u8 coupled_law # "1: it runs the coupled law of (8) with the errors (3); 0: not declared";
    f64 v # "its speed [m/s]";
    f64 omega # "its angular velocity [rad/s]";
    f64 e_x # "its relative posture errors (3) [m]";
    f64 e_y # "[m]";
    f64 e_theta # "[rad]";
}

cdr_message! {
    ObserverTelemetry = "platoon_msgs/msg/ObserverTelemetry";
    "# Observer, controller and link internals of follower `vehicle` at step `step`;";
    "# the arrays are the x, y and theta channels.";
    u64 step;
    u32 vehicle;
    u32 coupled # "1 when the errors were coupled with the rear vehicle's (8)";
    f64_3 e_bar # "coupled errors (8) [m, m, rad]";
    f64_3 gamma # "the known part of the error dynamics (11)";
    f64_3 delta_hat # "the observer's disturbance estimate (15)-(20)";
    f64_3 gamma_hat # "the adaptive gains (17)";
    f64_3 s # "the observer's sliding variable (15)";
    f64_3 s_bar # "the integral sliding variable (16)";
    f64 v_pse # "pseudo speed (9) [m/s]";
    f64 theta_pse # "pseudo heading (9) [rad]";
    f64 kappa # "the predecessor's filtered curvature [1/m]";
    f64 alpha # "the look-ahead angle (2) [rad]";
    f64 alpha_dot # "its rate (7) [rad/s]";
    f64 q_coupling # "the weight of the rear vehicle's errors in (8)";
    i32 pred_beacon_age # "steps since the predecessor's beacon was sent (-1 none)";
    i32 rear_beacon_age # "the same for the rear neighbour's beacon";
    mode_bits modes # "the agent's degraded modes";
    u32 skipped_steps # "steps skipped before this one and re-initialised after";
}

#[cfg(test)]
mod tests {
    use super::*;
    use platoon_model::geometry::RelativePose;

    fn roundtrip<T: CdrMessage + PartialEq + std::fmt::Debug>(msg: T) -> Vec<u8> {
        let mut buf = Vec::new();
        msg.encode(&mut CdrWriter::new(&mut buf));
        assert_eq!(T::decode(&buf).unwrap(), msg);
        buf
    }

    fn observer() -> ObserverTelemetry {
        ObserverTelemetry {
            step: 12,
            vehicle: 3,
            coupled: 1,
            e_bar: [0.1, -0.2, 0.3],
            gamma: [1.0, 2.0, 3.0],
            delta_hat: [-1e-9, 1e300, f64::MIN_POSITIVE],
            gamma_hat: [0.5; 3],
            s: [0.0, -0.0, 7.0],
            s_bar: [1.5, 2.5, 3.5],
            v_pse: 3.1,
            theta_pse: 0.01,
            kappa: 0.2,
            alpha: 0.03,
            alpha_dot: -0.004,
            q_coupling: 1.0,
            pred_beacon_age: -1,
            rear_beacon_age: 2,
            modes: ModeSet::EMPTY
                .with(Mode::ALL[0], true)
                .with(Mode::ALL[Mode::ALL.len() - 1], true)
                .bits(),
            skipped_steps: 4,
        }
    }

    #[test]
    fn every_message_decodes_to_itself() {
        roundtrip(observer());
        roundtrip(ObserverTelemetry::default());
        roundtrip(Control {
            step: u64::MAX,
            vehicle: 9,
            u: -1.25,
            omega: 0.5,
            omega_dot: f64::INFINITY,
            ..Control::default()
        });
        roundtrip(Beacon {
            step: 3,
            vehicle: 1,
            coupled_law: 1,
            v: 3.0,
            omega: 0.1,
            e_x: 0.01,
            e_y: -0.02,
            e_theta: 0.003,
            ..Beacon::default()
        });
        roundtrip(ActuationRecord {
            step: 5,
            vehicle: 0,
            u: 0.0,
            omega: 0.7,
            omega_dot: -0.69,
            received: false,
            modes: ModeSet::EMPTY.with(Mode::ALL[1], true),
        });
        roundtrip(SensorRecord {
            sample: SensorSample {
                step: 8,
                vehicle: 2,
                has_predecessor: 1,
                phase: 0,
                predecessor: RelativePose {
                    x: 0.5,
                    y: -0.01,
                    theta: 0.02,
                },
                v: 2.9,
                omega: 0.4,
                ..SensorSample::default()
            },
            delivered: true,
        });
    }

    #[test]
    fn fields_sit_at_their_cdr_offsets() {
        // step u64 at 0; vehicle u32 at 8; has_predecessor, phase at 12, 13; the pose's doubles
        // aligned to 16, 24, 32; v 40; omega 48; delivered 56: 57 bytes after the header.
        let mut s = SensorRecord::default();
        s.sample.step = 0x0102030405060708;
        s.sample.vehicle = 0x0a0b0c0d;
        s.sample.has_predecessor = 1;
        s.sample.phase = 4;
        s.sample.predecessor.x = 1.0;
        s.sample.omega = -2.0;
        s.delivered = true;
        let buf = roundtrip(s);
        let body = &buf[4..];
        assert_eq!(body.len(), 57);
        assert_eq!(&body[0..8], &0x0102030405060708u64.to_le_bytes());
        assert_eq!(&body[8..12], &0x0a0b0c0du32.to_le_bytes());
        assert_eq!((body[12], body[13]), (1, 4));
        assert_eq!(&body[14..16], &[0, 0], "padding is zero");
        assert_eq!(&body[16..24], &1.0f64.to_le_bytes());
        assert_eq!(&body[48..56], &(-2.0f64).to_le_bytes());
        assert_eq!(body[56], 1);
    }

    #[test]
    fn a_beacon_recorded_before_its_coupled_law_byte_reads_as_not_declared() {
        // the byte sits in what was the padding after `vehicle` (zero in every recording
        // written before it): the message keeps its 56 bytes, and an old one decodes with
        // coupled_law 0, "not declared"
        let declared = Beacon {
            step: 9,
            vehicle: 4,
            coupled_law: 1,
            e_theta: 0.5,
            ..Beacon::default()
        };
        let buf = roundtrip(declared);
        let body = &buf[4..];
        assert_eq!(body.len(), 56);
        assert_eq!(&body[12..16], &[1, 0, 0, 0]);
        let mut old = buf.clone();
        old[4 + 12] = 0;
        assert_eq!(
            Beacon::decode(&old).unwrap(),
            Beacon {
                coupled_law: 0,
                ..declared
            }
        );
    }

    #[test]
    fn modes_are_a_count_then_nul_terminated_names() {
        let a = ActuationRecord {
            modes: ModeSet::EMPTY.with(Mode::ALL[0], true),
            ..ActuationRecord::default()
        };
        let buf = roundtrip(a);
        // step 8, vehicle 4 + pad 4, three doubles 24, received 1, pad 3, count 4, then
        // length 4, name, NUL.
        let body = &buf[4..];
        let name = Mode::ALL[0].name();
        assert_eq!(&body[41..44], &[0, 0, 0]);
        assert_eq!(&body[44..48], &1u32.to_le_bytes());
        assert_eq!(&body[48..52], &(name.len() as u32 + 1).to_le_bytes());
        assert_eq!(&body[52..52 + name.len()], name.as_bytes());
        assert_eq!(body[52 + name.len()], 0);
        assert_eq!(body.len(), 53 + name.len());
    }

    #[test]
    fn a_damaged_message_is_an_error_that_names_the_field() {
        let mut buf = Vec::new();
        observer().encode(&mut CdrWriter::new(&mut buf));
        let cut = ObserverTelemetry::decode(&buf[..40]).unwrap_err();
        assert!(
            matches!(cut, CdrDecodeError::Truncated { field: "e_bar", .. }),
            "{cut}"
        );
        let mut longer = buf.clone();
        longer.push(0);
        assert_eq!(
            ObserverTelemetry::decode(&longer).unwrap_err(),
            CdrDecodeError::Trailing { extra: 1 }
        );
        let mut big_endian = buf.clone();
        big_endian[1] = 0;
        assert!(matches!(
            ObserverTelemetry::decode(&big_endian).unwrap_err(),
            CdrDecodeError::Encapsulation { kind: 0 }
        ));
        assert_eq!(
            Control::decode(&[0, 1]).unwrap_err(),
            CdrDecodeError::NoHeader { len: 2 }
        );
    }

    #[test]
    fn schemas_list_the_fields_in_the_order_they_are_written() {
        // The names after the type on each field line, nested types expanded.
        fn fields(schema: &str) -> Vec<String> {
            let mut parts = schema.split("\nMSG: ");
            let top = parts.next().unwrap();
            let nested: Vec<(String, Vec<String>)> = parts
                .map(|p| {
                    let mut lines = p.lines();
                    let name = lines
                        .next()
                        .unwrap()
                        .rsplit('/')
                        .next()
                        .unwrap()
                        .to_string();
                    (name, lines.filter_map(field).map(|(_, n)| n).collect())
                })
                .collect();
            let mut out = Vec::new();
            for (ty, name) in top.lines().filter_map(field) {
                match nested.iter().find(|(n, _)| *n == ty) {
                    Some((_, sub)) => out.extend(sub.iter().map(|s| format!("{name}.{s}"))),
                    None => out.push(name),
                }
            }
            out
        }
        fn field(line: &str) -> Option<(String, String)> {
            let code = line.split('#').next().unwrap().trim();
            let mut words = code.split_whitespace();
            match (words.next(), words.next()) {
                (Some(ty), Some(name)) if !ty.starts_with('=') => {
                    Some((ty.to_string(), name.to_string()))
                }
                _ => None,
            }
        }
        // The decode side names each field it reads; cut the message after every field and
        // collect the names in the order the reader reports them missing.
        fn read_order<T: CdrMessage>(buf: &[u8]) -> Vec<String> {
            let mut names: Vec<String> = Vec::new();
            for len in 4..buf.len() {
                if let Err(CdrDecodeError::Truncated { field, .. }) = T::decode(&buf[..len]) {
                    if names.last().map(String::as_str) != Some(field) {
                        names.push(field.to_string());
                    }
                }
            }
            names
        }
        fn check<T: CdrMessage>(msg: T) {
            let mut buf = Vec::new();
            msg.encode(&mut CdrWriter::new(&mut buf));
            let declared = fields(T::SCHEMA);
            let read = read_order::<T>(&buf);
            assert_eq!(read, declared, "{}", T::SCHEMA_NAME);
        }
        check(observer());
        check(Control::default());
        check(Beacon::default());
        check(ActuationRecord {
            modes: ModeSet::EMPTY.with(Mode::ALL[0], true),
            ..ActuationRecord::default()
        });
        check(SensorRecord::default());
        assert!(SensorRecord::SCHEMA.contains(RELATIVE_POSE_MSG));
    }
}
