//! The layers of a scenario document: the TOML merge of a file onto the built-in scenario, and
//! the `--set key.path=value` engine (key paths checked against the built-in scenario's schema,
//! values parsed as TOML or taken as bare strings).

use super::error::ScenarioError;

/// One `key.path=value` override and where it came from, for error messages.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Override {
    pub origin: String,
    pub spec: String,
}

impl Override {
    /// An override given as `--set SPEC`.
    pub fn set(spec: &str) -> Override {
        Override {
            origin: format!("--set `{spec}`"),
            spec: spec.to_string(),
        }
    }

    /// An override that a named option (`--dt 0.002`) stands for.
    pub fn option(option: &str, value: &str, spec: String) -> Override {
        Override {
            origin: format!("{option} {value}"),
            spec,
        }
    }
}

/// Merges `top` into `base`: tables key by key, everything else replaces.
pub(super) fn merge_tables(base: &mut toml::Table, top: toml::Table) {
    for (k, v) in top {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(t)) => merge_tables(b, t),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

/// Why an override could not be applied.
pub(super) enum ApplyError {
    Bad(ScenarioError),
    /// `at` (a dotted key) holds `found`, a value, where the schema has a table (with `key`
    /// in it): an earlier layer replaced the table.
    NotATable {
        at: String,
        found: String,
        key: String,
    },
}

/// Applies one `key.path=value` override; returns the key path. A key the document lacks but
/// the built-in scenario has (an earlier `--set` replaced its table) is added.
pub(super) fn apply_override(
    doc: &mut toml::Table,
    built_in: &toml::Table,
    spec: &str,
    origin: &str,
) -> Result<String, ApplyError> {
    let bad = |message: String| {
        ApplyError::Bad(ScenarioError::Override {
            origin: origin.to_string(),
            message,
        })
    };
    let (key, raw) = spec
        .split_once('=')
        .ok_or_else(|| bad("expected `key.path=value`".into()))?;
    let key = key.trim();
    if key.is_empty() || key.split('.').any(|p| p.is_empty()) {
        return Err(bad(format!(
            "expected a dotted key path such as `time.dt`, got `{key}`"
        )));
    }
    let parts: Vec<&str> = key.split('.').collect();
    let known_in_schema = |upto: usize| schema_has(built_in, &parts[..upto]);
    let unknown = |t: &toml::Table, depth: usize| {
        let mut known: Vec<&str> = t.keys().map(String::as_str).collect();
        if let Some(toml::Value::Table(b)) = schema_value(built_in, &parts[..depth]) {
            known.extend(b.keys().map(String::as_str));
        }
        known.sort_unstable();
        known.dedup();
        let here = parts[..depth].join(".");
        let under = if here.is_empty() {
            "at the top level".to_string()
        } else {
            format!("under `{here}`")
        };
        bad(format!(
            "unknown key `{key}`: expected one of {} {under}",
            known.join(", ")
        ))
    };
    let mut root = toml::Value::Table(std::mem::take(doc));
    let result = (|| {
        let mut cursor: &mut toml::Value = &mut root;
        for (depth, part) in parts.iter().enumerate() {
            let here = parts[..depth].join(".");
            cursor = match cursor {
                toml::Value::Table(t) => {
                    if !t.contains_key(*part) {
                        if depth + 1 < parts.len() || !known_in_schema(depth + 1) {
                            return Err(unknown(t, depth));
                        }
                        t.insert(part.to_string(), toml::Value::Boolean(false));
                    }
                    t.get_mut(*part).expect("checked or inserted")
                }
                toml::Value::Array(a) => {
                    let len = a.len();
                    let idx: usize = part.parse().map_err(|_| {
                        bad(format!(
                            "`{here}` is an array: expected an index in 0..{len}, got `{part}`"
                        ))
                    })?;
                    a.get_mut(idx).ok_or_else(|| {
                        bad(format!(
                            "`{here}` has {len} entries: expected an index in 0..{len}, got {idx}"
                        ))
                    })?
                }
                other => {
                    if known_in_schema(parts.len()) {
                        return Err(ApplyError::NotATable {
                            at: here,
                            found: other.to_string(),
                            key: key.to_string(),
                        });
                    }
                    return Err(bad(format!(
                        "`{here}` is a value, not a table: it has no key `{part}`"
                    )));
                }
            };
        }
        *cursor = parse_override_value(raw.trim());
        Ok(key.to_string())
    })();
    match root {
        toml::Value::Table(t) => *doc = t,
        _ => unreachable!("the root stays a table"),
    }
    result
}

/// The value at `parts` (dotted key parts) of the built-in scenario; an index past an array's
/// end stands for its last entry (array entries share one schema).
fn schema_value<'a>(built_in: &'a toml::Table, parts: &[&str]) -> Option<&'a toml::Value> {
    let (first, rest) = parts.split_first()?;
    let mut v = built_in.get(*first)?;
    for part in rest {
        v = match v {
            toml::Value::Table(t) => t.get(*part)?,
            toml::Value::Array(a) => {
                let idx: usize = part.parse().ok()?;
                a.get(idx.min(a.len().checked_sub(1)?))?
            }
            _ => return None,
        };
    }
    Some(v)
}

fn schema_has(built_in: &toml::Table, parts: &[&str]) -> bool {
    schema_value(built_in, parts).is_some()
}

/// Parses an override value as TOML (number, bool, string, array, inline table); anything
/// that is not valid TOML is taken as a bare string, so `controller.kind=c2` works.
/// `nan`, `inf`, `-Infinity` and so on, in any case, are floats (TOML spells only `nan` and
/// `inf`), so that validation can say they are not finite.
fn parse_override_value(raw: &str) -> toml::Value {
    let unsigned = raw.trim_start_matches(['+', '-']).to_ascii_lowercase();
    let sign = if raw.starts_with('-') { -1.0 } else { 1.0 };
    match unsigned.as_str() {
        "nan" => return toml::Value::Float(f64::NAN),
        "inf" | "infinity" => return toml::Value::Float(sign * f64::INFINITY),
        _ => {}
    }
    match format!("v = {raw}").parse::<toml::Table>() {
        Ok(mut t) => t.remove("v").expect("parsed key"),
        Err(_) => toml::Value::String(raw.to_string()),
    }
}
