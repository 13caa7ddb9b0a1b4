//! The JSON Schemas of a recording's JSON topics: our own (`platoon.TruthSample`,
//! `platoon.DisturbanceTruth`, `platoon.Event`), derived from the types with `schemars`, and
//! Foxglove's, vendored from npm `@foxglove/schemas`.

use platoon_model::{DisturbanceTruth, Event, TruthSample};
use schemars::generate::{Contract, SchemaSettings};
use schemars::JsonSchema;
use serde_json::{json, Value};

pub(super) const SCENE_UPDATE_SCHEMA: &str =
    include_str!("../../schemas/foxglove/SceneUpdate.json");
pub(super) const FRAME_TRANSFORM_SCHEMA: &str =
    include_str!("../../schemas/foxglove/FrameTransform.json");
pub(super) const LOG_SCHEMA: &str = include_str!("../../schemas/foxglove/Log.json");

/// The JSON Schema of how `T` is serialized, titled `title`, with every subschema inline (a
/// reader such as Foxglove follows no `$ref`). The descriptions are the types' doc comments.
fn schema_of<T: JsonSchema>(title: &str) -> Value {
    let generator = SchemaSettings::draft2020_12()
        .with(|s| {
            s.inline_subschemas = true;
            s.contract = Contract::Serialize;
        })
        .into_generator();
    let mut schema = generator.into_root_schema_for::<T>();
    schema.insert("title".to_string(), Value::from(title));
    schema.to_value()
}

/// `platoon.TruthSample`, of [`TruthSample`]: a closed object, every field required.
pub(super) fn truth_schema() -> Value {
    schema_of::<TruthSample>("platoon.TruthSample")
}

/// `platoon.DisturbanceTruth`, of [`DisturbanceTruth`] (`/plant/disturbance`).
pub(super) fn disturbance_schema() -> Value {
    schema_of::<DisturbanceTruth>("platoon.DisturbanceTruth")
}

/// `platoon.Event`, of [`Event`]: `step`, `t`, `vehicle` (-1 for none), and one of the kinds,
/// each with the fields of its `detail`.
pub(super) fn event_schema() -> Value {
    let mut schema = schema_of::<Event>("platoon.Event");
    lift_common_properties(&mut schema);
    schema
}

/// Declares the properties that every `oneOf` alternative of `schema` has (an event's `kind`
/// and `detail`) at the top as well, required, with what the alternatives have in common: the
/// list of their `const`s, and their common `type` (an object with an empty `properties`:
/// Foxglove's parser reads the properties of every object). The alternatives still say which
/// fields go with which kind; a reader that looks only at the top-level properties (Foxglove's
/// datatypes) sees every field.
fn lift_common_properties(schema: &mut Value) {
    let props = |a: &Value| a["properties"].as_object().cloned().unwrap_or_default();
    let alternatives: Vec<_> = schema["oneOf"]
        .as_array()
        .into_iter()
        .flatten()
        .map(props)
        .collect();
    let Some(first) = alternatives.first() else {
        return;
    };
    let mut lifted = Vec::new();
    for name in first.keys() {
        let Some(subs) = alternatives
            .iter()
            .map(|a| a.get(name))
            .collect::<Option<Vec<_>>>()
        else {
            continue;
        };
        let mut common = json!({});
        let ty = &subs[0]["type"];
        if subs.iter().all(|s| &s["type"] == ty) && !ty.is_null() {
            common["type"] = ty.clone();
            if ty == "object" {
                common["properties"] = json!({});
            }
        }
        if let Some(consts) = subs
            .iter()
            .map(|s| s.get("const").cloned())
            .collect::<Option<Vec<_>>>()
        {
            common["enum"] = Value::Array(consts);
        }
        lifted.push((name.clone(), common));
    }
    for (name, sub) in lifted {
        schema["properties"][&name] = sub;
        if let Some(required) = schema["required"].as_array_mut() {
            required.push(Value::from(name));
        }
    }
}
