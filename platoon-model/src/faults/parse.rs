//! The command-line form of a fault, `KIND:VEHICLE@START[+DURATION][,key=value...]`
//! ([`FaultSpec::parse`]), and why a spec could not be read ([`FaultParseError`]).

use super::spec::{DurationRule, FaultKind, FaultSpec};

/// Why a `--fault SPEC` could not be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("--fault `{spec}`: {message}")]
pub struct FaultParseError {
    pub spec: String,
    pub message: String,
}

const GRAMMAR: &str = "KIND:VEHICLE@START[+DURATION][,key=value...]";
impl FaultSpec {
    /// Reads the command-line form `KIND:VEHICLE@START[+DURATION][,key=value...]`.
    pub fn parse(spec: &str) -> Result<FaultSpec, FaultParseError> {
        let bad = |message: String| FaultParseError {
            spec: spec.to_string(),
            message,
        };
        let mut parts = spec.split(',');
        let head = parts.next().unwrap_or_default().trim();
        let (kind, rest) = head
            .split_once(':')
            .ok_or_else(|| bad(format!("expected {GRAMMAR}, e.g. `kill:3@8`")))?;
        let kind = FaultKind::parse(kind.trim()).ok_or_else(|| {
            bad(format!(
                "unknown fault kind `{kind}`: expected one of {}",
                FaultKind::ALL.map(FaultKind::name).join(", ")
            ))
        })?;
        let (vehicle, when) = rest
            .split_once('@')
            .ok_or_else(|| bad(format!("expected {GRAMMAR}: `@START` is missing")))?;
        let vehicle: usize = vehicle.trim().parse().map_err(|_| {
            bad(format!(
                "expected a vehicle id (0 = leader, 1..n followers) before `@`, got `{vehicle}`"
            ))
        })?;
        let (start, duration) = match when.split_once('+') {
            Some((s, d)) => (s, Some(d)),
            None => (when, None),
        };
        let number = |what: &str, text: &str| -> Result<f64, FaultParseError> {
            match text.trim().parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                Ok(_) => Err(bad(format!("{what}: `{text}` is not a finite number"))),
                Err(_) => Err(bad(format!(
                    "{what}: expected a number of seconds, got `{text}`"
                ))),
            }
        };
        let start = number("START", start)?;
        let duration = duration.map(|d| number("DURATION", d)).transpose()?;
        match (kind.duration(), duration) {
            (DurationRule::None, Some(_)) => {
                return Err(bad(format!(
                    "a {kind} fault is an instant: expected no `+DURATION`"
                )))
            }
            (DurationRule::Required, None) => {
                return Err(bad(format!(
                    "a {kind} fault lasts: expected `@START+DURATION`, e.g. `stall:2@9+0.5`"
                )))
            }
            _ => {}
        }
        let mut table = toml::Table::new();
        table.insert("kind".into(), toml::Value::String(kind.name().into()));
        table.insert("vehicle".into(), toml::Value::Integer(vehicle as i64));
        table.insert("start".into(), toml::Value::Float(start));
        if let Some(d) = duration {
            table.insert("duration".into(), toml::Value::Float(d));
        }
        for pair in parts {
            let (key, value) = pair
                .split_once('=')
                .ok_or_else(|| bad(format!("expected `key=value` after a comma, got `{pair}`")))?;
            let key = key.trim();
            if !kind.keys().contains(&key) {
                let expected = if kind.keys().is_empty() {
                    "it takes no keys".to_string()
                } else {
                    format!("expected one of {}", kind.keys().join(", "))
                };
                return Err(bad(format!(
                    "unknown key `{key}` for a {kind} fault: {expected}"
                )));
            }
            let value = value.trim();
            let parsed = match key {
                "dropout" => match value {
                    "true" => toml::Value::Boolean(true),
                    "false" => toml::Value::Boolean(false),
                    _ => return Err(bad(format!("{key}: expected true or false, got `{value}`"))),
                },
                "delay_steps" => match value.parse::<u32>() {
                    Ok(v) => toml::Value::Integer(i64::from(v)),
                    Err(_) => {
                        return Err(bad(format!(
                            "{key}: expected a whole number of control periods, got `{value}`"
                        )))
                    }
                },
                _ => toml::Value::Float(number(key, value)?),
            };
            if table.insert(key.to_string(), parsed).is_some() {
                return Err(bad(format!("key `{key}` is given twice")));
            }
        }
        if kind == FaultKind::Delay && !table.contains_key("ms") {
            return Err(bad(
                "a delay fault needs `ms=MILLISECONDS`, e.g. `delay:4@5+2,ms=20`".into(),
            ));
        }
        toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| bad(e.message().to_string()))
    }
}
