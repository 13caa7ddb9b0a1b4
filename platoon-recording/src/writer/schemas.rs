//! The JSON Schemas of a recording's JSON topics: our own (`platoon.TruthSample`,
//! `platoon.Event`) and Foxglove's, vendored from npm `@foxglove/schemas`.

use serde_json::{json, Value};

pub(super) const SCENE_UPDATE_SCHEMA: &str =
    include_str!("../../schemas/foxglove/SceneUpdate.json");
pub(super) const FRAME_TRANSFORM_SCHEMA: &str =
    include_str!("../../schemas/foxglove/FrameTransform.json");
pub(super) const LOG_SCHEMA: &str = include_str!("../../schemas/foxglove/Log.json");

fn uint() -> Value {
    json!({ "type": "integer", "minimum": 0 })
}

fn num() -> Value {
    json!({ "type": "number" })
}

fn string() -> Value {
    json!({ "type": "string" })
}

fn array(items: Value) -> Value {
    json!({ "type": "array", "items": items })
}

/// A closed object: every listed key required, no other key allowed.
fn object(title: &str, description: &str, props: Vec<(&str, Value)>) -> Value {
    let required: Vec<&str> = props.iter().map(|(k, _)| *k).collect();
    let properties: serde_json::Map<String, Value> =
        props.into_iter().map(|(k, v)| (k.to_string(), v)).collect();
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": title,
        "description": description,
        "type": "object",
        "properties": properties,
        "additionalProperties": false,
        "required": required,
    })
}

/// A nested object: like [`object`] without `$schema`.
fn sub_object(title: &str, description: &str, props: Vec<(&str, Value)>) -> Value {
    let mut v = object(title, description, props);
    v.as_object_mut().expect("an object").remove("$schema");
    v
}

pub(super) fn truth_schema() -> Value {
    object(
        "platoon.TruthSample",
        "Ground truth at one step (SI units: m, rad, s); errors (2)-(3) for followers 1..n",
        vec![
            ("step", uint()),
            ("t", num()),
            (
                "vehicles",
                array(sub_object(
                    "platoon.VehicleTruth",
                    "True state of one vehicle; omega is the true yaw rate",
                    vec![
                        ("id", uint()),
                        ("x", num()),
                        ("y", num()),
                        ("theta", num()),
                        ("v", num()),
                        ("omega", num()),
                    ],
                )),
            ),
            (
                "errors",
                array(sub_object(
                    "platoon.ErrorTruth",
                    "True relative posture errors of follower id",
                    vec![
                        ("id", uint()),
                        ("e_x", num()),
                        ("e_y", num()),
                        ("e_theta", num()),
                    ],
                )),
            ),
        ],
    )
}

pub(super) fn event_schema() -> Value {
    object(
        "platoon.Event",
        "Something that happened in the run: a fault, a detection, a mode change, a collision, a process start or exit; vehicle is -1 when no single vehicle is concerned; detail holds the kind's fields",
        vec![
            ("step", uint()),
            ("t", num()),
            ("vehicle", json!({ "type": "integer", "minimum": -1 })),
            ("kind", string()),
            ("detail", json!({ "type": "object" })),
        ],
    )
}
