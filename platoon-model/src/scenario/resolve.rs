//! Resolution: the built-in scenario, the file and the overrides put together, deserialized and
//! checked, and an error blamed on the layer that set the offending key last.

use super::error::ScenarioError;
use super::io::read_scenario_file;
use super::keys::{bracket_path, file_origin, path_covers, table_has};
use super::overrides::{apply_override, merge_tables, ApplyError, Override};
use super::spec::Scenario;
use super::validate::Problem;
use crate::problem::KeyProblem;
use std::path::PathBuf;

/// The paper's simulation scenario (Section V-A, Table 1), the default of `platoon run`.
pub const PAPER_SIM_TOML: &str = include_str!("../../../scenarios/paper-sim.toml");

const BUILT_IN_LABEL: &str = "<built-in paper-sim>";

/// Where the scenario text comes from.
#[derive(Debug, Clone)]
pub enum ScenarioSource {
    /// The built-in paper-sim scenario.
    BuiltIn,
    /// A TOML file, read on top of the built-in scenario.
    File(PathBuf),
}

impl ScenarioSource {
    fn label(&self) -> String {
        match self {
            ScenarioSource::BuiltIn => BUILT_IN_LABEL.to_string(),
            ScenarioSource::File(p) => p.display().to_string(),
        }
    }
}

impl Scenario {
    /// The built-in paper-sim scenario.
    pub fn paper_sim() -> Scenario {
        Scenario::resolve(ScenarioSource::BuiltIn, &[]).expect("the built-in scenario is valid")
    }

    /// Reads `source` on top of the built-in scenario, applies `overrides` (`key.path=value`),
    /// deserializes and validates.
    pub fn resolve(
        source: ScenarioSource,
        overrides: &[String],
    ) -> Result<Scenario, ScenarioError> {
        let labeled: Vec<Override> = overrides.iter().map(|s| Override::set(s)).collect();
        Scenario::resolve_with(source, &labeled)
    }

    /// [`Scenario::resolve`] with overrides that name where they came from.
    ///
    /// The layers are, from the bottom: the built-in scenario, the file, then `overrides` in
    /// order. An error is blamed on the layer that set the offending key last (the file with its
    /// line); a problem between two keys (`time.duration` against `time.dt`) on whichever of
    /// them was set last. Type errors in the file are reported even when an override replaces
    /// the value.
    pub fn resolve_with(
        source: ScenarioSource,
        overrides: &[Override],
    ) -> Result<Scenario, ScenarioError> {
        let built_in = parse_table(BUILT_IN_LABEL, PAPER_SIM_TOML)?;
        let mut doc = built_in.clone();
        let mut layers = Layers {
            label: source.label(),
            file: None,
            overrides: Vec::new(),
        };
        if let ScenarioSource::File(path) = &source {
            let text = read_scenario_file(path)?;
            let user = parse_table(&layers.label, &text)?;
            merge_tables(&mut doc, user.clone());
            // The file on its own must have the right types; only a missing key (of an array
            // entry) may still come from an override.
            if let Err(problem) = deserialize(doc.clone()) {
                if !problem.message.starts_with("missing field") {
                    let origin = file_origin(&layers.label, &text, &problem.key);
                    return Err(ScenarioError::invalid(origin, problem));
                }
            }
            layers.file = Some((text, user));
        }
        for o in overrides {
            let key =
                apply_override(&mut doc, &built_in, &o.spec, &o.origin).map_err(|e| match e {
                    ApplyError::Bad(e) => e,
                    ApplyError::NotATable { at, found, key } => {
                        layers.not_a_table(&at, &found, &key, o)
                    }
                })?;
            layers.overrides.push((key, o.origin.clone()));
        }
        let scenario = deserialize(doc)
            .map_err(|problem| ScenarioError::invalid(layers.origin_of(&problem.key).1, problem))?;
        scenario.check().map_err(|problem| layers.blame(problem))?;
        scenario
            .check_degraded()
            .map_err(|problem| layers.blame(problem))?;
        Ok(scenario)
    }

    /// Resolves a scenario given as TOML text (e.g. handed to a child process), named `label`
    /// in errors.
    pub fn resolve_text(label: &str, text: &str) -> Result<Scenario, ScenarioError> {
        let mut doc = parse_table(BUILT_IN_LABEL, PAPER_SIM_TOML)?;
        merge_tables(&mut doc, parse_table(label, text)?);
        let scenario = deserialize(doc).map_err(|p| ScenarioError::invalid(label, p))?;
        scenario
            .validate()
            .map_err(|p| ScenarioError::invalid(label, p))?;
        Ok(scenario)
    }
}

/// The layers of a document above the built-in scenario, to blame an error on.
struct Layers {
    /// The file's name (or the built-in label when there is no file).
    label: String,
    /// The file's text and its own table.
    file: Option<(String, toml::Table)>,
    /// (dotted key, origin) of every override applied so far.
    overrides: Vec<(String, String)>,
}

impl Layers {
    /// Which layer set `key` (bracket form) last: (rank, origin); the built-in is 0, the file 1,
    /// then the overrides in order.
    fn origin_of(&self, key: &str) -> (usize, String) {
        let bracketed = |k: &str| bracket_path(k);
        if let Some((i, (_, origin))) = self
            .overrides
            .iter()
            .enumerate()
            .rev()
            .find(|(_, (k, _))| path_covers(&bracketed(k), key))
        {
            return (2 + i, origin.clone());
        }
        match &self.file {
            Some((text, user)) if table_has(user, key) => (1, file_origin(&self.label, text, key)),
            Some(_) if key.is_empty() => (1, self.label.clone()),
            _ => (0, BUILT_IN_LABEL.to_string()),
        }
    }

    /// `at` (dotted) is a table in the schema, but holds the value `found` when `by` sets `key`
    /// in it: blames whoever replaced the table by a value.
    fn not_a_table(&self, at: &str, found: &str, key: &str, by: &Override) -> ScenarioError {
        let setter = self
            .overrides
            .iter()
            .rev()
            .find(|(k, _)| path_covers(k, at))
            .map(|(_, origin)| origin.clone());
        let origin = match (setter, &self.file) {
            (Some(origin), _) => origin,
            (None, Some((text, _))) => file_origin(&self.label, text, &bracket_path(at)),
            (None, None) => self.label.clone(),
        };
        ScenarioError::Invalid {
            origin,
            key: bracket_path(at),
            message: format!(
                "expected a table, got {found} ({} sets `{key}` in it)",
                by.origin
            ),
        }
    }

    /// Blames `problem` on the key of its alternatives that was set last; on a tie, the first
    /// alternative.
    fn blame(&self, problem: Problem) -> ScenarioError {
        let mut best: Option<(usize, String, KeyProblem)> = None;
        for alternative in problem.alternatives {
            let (rank, origin) = self.origin_of(&alternative.key);
            if best.as_ref().is_none_or(|b| rank > b.0) {
                best = Some((rank, origin, alternative));
            }
        }
        let (_, origin, problem) = best.expect("a problem names at least one key");
        ScenarioError::invalid(origin, problem)
    }
}

fn parse_table(label: &str, text: &str) -> Result<toml::Table, ScenarioError> {
    text.parse::<toml::Table>()
        .map_err(|e| ScenarioError::Syntax {
            path: label.to_string(),
            message: e.to_string().trim_end().replace('\n', "\n  "),
        })
}

/// Puts each `[[vehicles]]` entry's `gains` (the keys of `[controller]` it changes) over the
/// platoon's `[controller]`, so that the entry holds the whole table, and pins the entry's
/// method: its `controller`, else a `kind` in its `gains`, else `controller.kind`. A resolved
/// scenario comes out of this unchanged.
fn resolve_vehicle_gains(doc: &mut toml::Table) {
    let Some(controller) = doc
        .get("controller")
        .and_then(toml::Value::as_table)
        .cloned()
    else {
        return;
    };
    let Some(toml::Value::Array(vehicles)) = doc.get_mut("vehicles") else {
        return;
    };
    for vehicle in vehicles.iter_mut().filter_map(toml::Value::as_table_mut) {
        let Some(toml::Value::Table(gains)) = vehicle.get("gains").cloned() else {
            continue;
        };
        let own_kind = gains.get("kind").cloned();
        let mut whole = controller.clone();
        merge_tables(&mut whole, gains);
        let kind = vehicle
            .get("controller")
            .cloned()
            .or(own_kind.clone())
            .or_else(|| controller.get("kind").cloned());
        if let Some(kind) = kind {
            if own_kind.is_none() {
                whole.insert("kind".to_string(), kind.clone());
            }
            vehicle.entry("controller").or_insert(kind);
        }
        vehicle.insert("gains".to_string(), toml::Value::Table(whole));
    }
}

/// Deserializes a merged document (with the vehicles' gains resolved); an error names the key
/// in bracket form (empty for the top level).
fn deserialize(mut doc: toml::Table) -> Result<Scenario, KeyProblem> {
    resolve_vehicle_gains(&mut doc);
    serde_path_to_error::deserialize(toml::Value::Table(doc)).map_err(|e| {
        let key = e.path().to_string();
        let key = if key == "." { String::new() } else { key };
        let message = e.into_inner().to_string();
        // the key is named already: drop the deserializer's own "in `key`" line
        let message = match message.find("\nin `") {
            Some(i) => message[..i].to_string(),
            None => message.trim_end().to_string(),
        };
        KeyProblem { key, message }
    })
}
