//! The seed's two TOML forms, the serde format (`with`) of `Scenario::seed`:
//! seeds are u64; TOML integers are i64, so a seed above `i64::MAX` is a string (decimal, or
//! hexadecimal after `0x`).

use serde::de::{Error, Visitor};
use serde::{Deserializer, Serializer};
use std::fmt;

/// An integer up to `i64::MAX`, a decimal string above.
pub fn serialize<S: Serializer>(seed: &u64, s: S) -> Result<S::Ok, S::Error> {
    if i64::try_from(*seed).is_ok() {
        s.serialize_u64(*seed)
    } else {
        s.serialize_str(&seed.to_string())
    }
}

/// An integer in 0..=`i64::MAX`, or a string that [`parse_seed`] takes.
pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<u64, D::Error> {
    d.deserialize_any(SeedVisitor)
}

struct SeedVisitor;

impl Visitor<'_> for SeedVisitor {
    type Value = u64;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str(
            "a seed in 0..=18446744073709551615: an integer, or a string (decimal, or hexadecimal after 0x) above 9223372036854775807",
        )
    }

    fn visit_i64<E: Error>(self, v: i64) -> Result<u64, E> {
        u64::try_from(v).map_err(|_| {
            E::custom(format!(
                "expected a seed in 0..=18446744073709551615, got {v}"
            ))
        })
    }

    fn visit_u64<E: Error>(self, v: u64) -> Result<u64, E> {
        Ok(v)
    }

    fn visit_str<E: Error>(self, v: &str) -> Result<u64, E> {
        parse_seed(v).ok_or_else(|| {
            E::custom(format!(
                "expected a seed in 0..=18446744073709551615 (decimal, or hexadecimal after 0x), got {v:?}"
            ))
        })
    }
}

/// The JSON Schema of the two forms.
pub fn schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
    schemars::json_schema!({
        "anyOf": [
            { "type": "integer", "minimum": 0, "maximum": i64::MAX },
            { "type": "string", "pattern": "^([0-9]{1,20}|0[xX][0-9a-fA-F]{1,16})$" }
        ]
    })
}

/// A seed as `--seed` and the scenario's string form take it: decimal, or hexadecimal after
/// `0x`, in 0..=`u64::MAX`.
pub fn parse_seed(s: &str) -> Option<u64> {
    let s = s.trim();
    match s.strip_prefix("0x").or_else(|| s.strip_prefix("0X")) {
        Some(hex) if !hex.is_empty() && !hex.starts_with('+') => u64::from_str_radix(hex, 16).ok(),
        Some(_) => None,
        None if !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit()) => s.parse().ok(),
        None => None,
    }
}
