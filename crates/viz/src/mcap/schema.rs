//! JSON schemas of the Foxglove well-known messages cpnav writes, generated from Foxglove's
//! published message definitions (`foxglove.SceneUpdate` and the types it nests), plus the
//! flat metrics messages of cpnav's plot channels.
//!
//! Foxglove knows a schema by its name; with the `jsonschema` encoding the schema text only
//! describes the JSON, so the field names and types below follow the definitions exactly:
//! times are `{sec, nsec}`, enums are integers, `bytes` are base64 strings.

use serde_json::{Map, Value, json};

fn number() -> Value {
    json!({"type": "number"})
}

fn integer() -> Value {
    json!({"type": "integer"})
}

fn boolean() -> Value {
    json!({"type": "boolean"})
}

fn string() -> Value {
    json!({"type": "string"})
}

fn array(items: Value) -> Value {
    json!({"type": "array", "items": items})
}

fn object(title: &str, description: &str, fields: &[(&str, Value)]) -> Value {
    let mut properties = Map::new();
    for (name, schema) in fields {
        properties.insert((*name).to_string(), schema.clone());
    }
    json!({
        "title": title,
        "description": description,
        "type": "object",
        "properties": properties,
    })
}

fn integer_enum(title: &str, values: &[(&str, i64)]) -> Value {
    let one_of: Vec<Value> = values
        .iter()
        .map(|(name, v)| json!({"title": name, "const": v}))
        .collect();
    json!({"title": title, "type": "integer", "oneOf": one_of})
}

fn time() -> Value {
    json!({
        "type": "object",
        "title": "time",
        "properties": {
            "sec": {"type": "integer", "minimum": 0},
            "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999},
        },
    })
}

fn duration() -> Value {
    json!({
        "type": "object",
        "title": "duration",
        "properties": {
            "sec": {"type": "integer"},
            "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999},
        },
    })
}

fn vector3() -> Value {
    object(
        "foxglove.Vector3",
        "A vector in 3D space that represents a direction only",
        &[("x", number()), ("y", number()), ("z", number())],
    )
}

fn point3() -> Value {
    object(
        "foxglove.Point3",
        "A point representing a position in 3D space",
        &[("x", number()), ("y", number()), ("z", number())],
    )
}

fn quaternion() -> Value {
    object(
        "foxglove.Quaternion",
        "A quaternion representing a rotation in 3D space",
        &[
            ("x", number()),
            ("y", number()),
            ("z", number()),
            ("w", number()),
        ],
    )
}

fn pose() -> Value {
    object(
        "foxglove.Pose",
        "A position and orientation for an object or reference frame in 3D space",
        &[("position", vector3()), ("orientation", quaternion())],
    )
}

fn color() -> Value {
    object(
        "foxglove.Color",
        "A color in RGBA format",
        &[
            ("r", number()),
            ("g", number()),
            ("b", number()),
            ("a", number()),
        ],
    )
}

fn key_value_pair() -> Value {
    object(
        "foxglove.KeyValuePair",
        "A key with its associated value",
        &[("key", string()), ("value", string())],
    )
}

fn arrow() -> Value {
    object(
        "foxglove.ArrowPrimitive",
        "A primitive representing an arrow",
        &[
            ("pose", pose()),
            ("shaft_length", number()),
            ("shaft_diameter", number()),
            ("head_length", number()),
            ("head_diameter", number()),
            ("color", color()),
        ],
    )
}

fn cube() -> Value {
    object(
        "foxglove.CubePrimitive",
        "A primitive representing a cube or rectangular prism",
        &[("pose", pose()), ("size", vector3()), ("color", color())],
    )
}

fn sphere() -> Value {
    object(
        "foxglove.SpherePrimitive",
        "A primitive representing a sphere or ellipsoid",
        &[("pose", pose()), ("size", vector3()), ("color", color())],
    )
}

fn cylinder() -> Value {
    object(
        "foxglove.CylinderPrimitive",
        "A primitive representing a cylinder, elliptic cylinder, or truncated cone",
        &[
            ("pose", pose()),
            ("size", vector3()),
            ("bottom_scale", number()),
            ("top_scale", number()),
            ("color", color()),
        ],
    )
}

fn line() -> Value {
    object(
        "foxglove.LinePrimitive",
        "A primitive representing a series of points connected by lines",
        &[
            (
                "type",
                integer_enum(
                    "foxglove.LineType",
                    &[("LINE_STRIP", 0), ("LINE_LOOP", 1), ("LINE_LIST", 2)],
                ),
            ),
            ("pose", pose()),
            ("thickness", number()),
            ("scale_invariant", boolean()),
            ("points", array(point3())),
            ("color", color()),
            ("colors", array(color())),
            ("indices", array(integer())),
        ],
    )
}

fn triangles() -> Value {
    object(
        "foxglove.TriangleListPrimitive",
        "A primitive representing a set of triangles or a surface tiled by triangles",
        &[
            ("pose", pose()),
            ("points", array(point3())),
            ("color", color()),
            ("colors", array(color())),
            ("indices", array(integer())),
        ],
    )
}

fn text() -> Value {
    object(
        "foxglove.TextPrimitive",
        "A primitive representing a text label",
        &[
            ("pose", pose()),
            ("billboard", boolean()),
            ("font_size", number()),
            ("scale_invariant", boolean()),
            ("color", color()),
            ("text", string()),
        ],
    )
}

fn model() -> Value {
    object(
        "foxglove.ModelPrimitive",
        "A primitive representing a 3D model file loaded from an external URL or embedded data",
        &[
            ("pose", pose()),
            ("scale", vector3()),
            ("color", color()),
            ("override_color", boolean()),
            ("url", string()),
            ("media_type", string()),
            (
                "data",
                json!({"type": "string", "contentEncoding": "base64"}),
            ),
        ],
    )
}

fn scene_entity() -> Value {
    object(
        "foxglove.SceneEntity",
        "A visual element in a 3D scene. An entity may be composed of multiple primitives which all share the same frame of reference.",
        &[
            ("timestamp", time()),
            ("frame_id", string()),
            ("id", string()),
            ("lifetime", duration()),
            ("frame_locked", boolean()),
            ("metadata", array(key_value_pair())),
            ("arrows", array(arrow())),
            ("cubes", array(cube())),
            ("spheres", array(sphere())),
            ("cylinders", array(cylinder())),
            ("lines", array(line())),
            ("triangles", array(triangles())),
            ("texts", array(text())),
            ("models", array(model())),
        ],
    )
}

fn scene_entity_deletion() -> Value {
    object(
        "foxglove.SceneEntityDeletion",
        "Command to remove previously published entities",
        &[
            ("timestamp", time()),
            (
                "type",
                integer_enum(
                    "foxglove.SceneEntityDeletionType",
                    &[("MATCHING_ID", 0), ("ALL", 1)],
                ),
            ),
            ("id", string()),
        ],
    )
}

/// The schema name Foxglove knows.
pub const SCENE_UPDATE: &str = "foxglove.SceneUpdate";

/// The JSON schema of `foxglove.SceneUpdate`.
pub fn scene_update() -> Value {
    let mut s = object(
        SCENE_UPDATE,
        "An update to the entities displayed in a 3D scene",
        &[
            ("deletions", array(scene_entity_deletion())),
            ("entities", array(scene_entity())),
        ],
    );
    if let Some(o) = s.as_object_mut() {
        o.insert(
            "$comment".into(),
            json!("Generated by cpnav-viz from Foxglove's message definitions"),
        );
    }
    s
}

/// The JSON schema of a flat metrics message: `timestamp` plus the named number fields (a
/// field may be null when undefined at a step), for Foxglove's Plot panel.
pub fn metrics(title: &str, description: &str, fields: &[&str]) -> Value {
    metrics_with_labels(title, description, fields, &[])
}

/// [`metrics`] with string fields `labels` after the numbers (a label may be null), shown by
/// Foxglove's Raw Messages panel, not plotted.
pub fn metrics_with_labels(
    title: &str,
    description: &str,
    fields: &[&str],
    labels: &[&str],
) -> Value {
    let mut all: Vec<(&str, Value)> = vec![("timestamp", time()), ("t", integer())];
    for f in fields {
        all.push((f, json!({"type": ["number", "null"]})));
    }
    for l in labels {
        all.push((l, json!({"type": ["string", "null"]})));
    }
    object(title, description, &all)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scene_entity_has_every_field_of_the_definition() {
        let s = scene_update();
        let entity = &s["properties"]["entities"]["items"]["properties"];
        for f in [
            "timestamp",
            "frame_id",
            "id",
            "lifetime",
            "frame_locked",
            "metadata",
            "arrows",
            "cubes",
            "spheres",
            "cylinders",
            "lines",
            "triangles",
            "texts",
            "models",
        ] {
            assert!(entity.get(f).is_some(), "SceneEntity lacks {f}");
        }
        assert_eq!(s["title"], SCENE_UPDATE);
        let line = &entity["lines"]["items"]["properties"];
        assert_eq!(line["type"]["oneOf"][2]["title"], "LINE_LIST");
    }
}
