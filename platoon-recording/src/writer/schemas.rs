//! The JSON Schemas of a recording's JSON topics: our own (`platoon.TruthSample`,
//! `platoon.Event`), derived from the types with `schemars`, and Foxglove's, vendored from npm
//! `@foxglove/schemas`.

use platoon_model::{Event, TruthSample};
use schemars::generate::{Contract, SchemaSettings};
use schemars::JsonSchema;
use serde_json::Value;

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

/// `platoon.Event`, of [`Event`]: `step`, `t`, `vehicle` (-1 for none), and one of the kinds,
/// each with the fields of its `detail`.
pub(super) fn event_schema() -> Value {
    schema_of::<Event>("platoon.Event")
}
