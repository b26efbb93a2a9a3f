//! The JSON schemas of the channels, written here (not copied): the `foxglove.*`
//! ones describe the fields wallfollow fills of the message types of the
//! Foxglove schemas (foxglove/foxglove-sdk, `schemas/jsonschema/<Name>.json`:
//! `PoseInFrame`, `FrameTransform`, `SceneUpdate`, `SceneEntity`,
//! `SceneEntityDeletion`, `LinePrimitive`, `CubePrimitive`, `CylinderPrimitive`,
//! `ArrowPrimitive`, `TextPrimitive`), which Foxglove and Lichtblick recognise by
//! the schema *name*; the `wallfollow.*` ones are this project's own.
//!
//! Every schema is a JSON Schema object with a `title` equal to its name; MCAP
//! stores it with schema encoding `jsonschema`, the messages with encoding `json`.

use serde_json::{Value, json};

/// Schema name of a robot's pose (`foxglove.PoseInFrame`: `timestamp`, `frame_id`,
/// `pose{position, orientation}`).
pub const POSE_IN_FRAME: &str = "foxglove.PoseInFrame";
/// Schema name of a transform (`foxglove.FrameTransform`: `timestamp`,
/// `parent_frame_id`, `child_frame_id`, `translation`, `rotation`).
pub const FRAME_TRANSFORM: &str = "foxglove.FrameTransform";
/// Schema name of a 3D scene update (`foxglove.SceneUpdate`: `deletions`,
/// `entities`).
pub const SCENE_UPDATE: &str = "foxglove.SceneUpdate";
/// Schema name of a robot's controller state (mode, wheel speeds, steered sender).
pub const ROBOT_STATE: &str = "wallfollow.RobotState";
/// Schema name of one step's range & bearing detections of one robot.
pub const DETECTIONS: &str = "wallfollow.Detections";
/// Schema name of one step's IR proximity readings of one robot.
pub const IR_READINGS: &str = "wallfollow.IrReadings";

fn number(description: &str) -> Value {
    json!({ "type": "number", "description": description })
}

fn integer(description: &str) -> Value {
    json!({ "type": "integer", "description": description })
}

fn string(description: &str) -> Value {
    json!({ "type": "string", "description": description })
}

fn boolean(description: &str) -> Value {
    json!({ "type": "boolean", "description": description })
}

/// An object with the given properties, all of them required.
fn object(title: Option<&str>, description: &str, props: &[(&str, Value)]) -> Value {
    let mut properties = serde_json::Map::new();
    for (k, v) in props {
        properties.insert((*k).to_string(), v.clone());
    }
    let required: Vec<&str> = props.iter().map(|(k, _)| *k).collect();
    let mut o = json!({
        "type": "object",
        "description": description,
        "properties": properties,
        "required": required,
    });
    if let Some(t) = title {
        o["title"] = json!(t);
    }
    o
}

fn array(items: Value, description: &str) -> Value {
    json!({ "type": "array", "items": items, "description": description })
}

/// `time` as Foxglove writes it in JSON: `{sec, nsec}` (here the run's sim time).
fn time(description: &str) -> Value {
    object(
        Some("time"),
        description,
        &[
            ("sec", json!({ "type": "integer", "minimum": 0 })),
            ("nsec", json!({ "type": "integer", "minimum": 0, "maximum": 999_999_999 })),
        ],
    )
}

fn duration(description: &str) -> Value {
    object(
        Some("duration"),
        description,
        &[
            ("sec", json!({ "type": "integer" })),
            ("nsec", json!({ "type": "integer", "minimum": 0, "maximum": 999_999_999 })),
        ],
    )
}

fn vector3(description: &str) -> Value {
    object(
        Some("foxglove.Vector3"),
        description,
        &[("x", number("x, m")), ("y", number("y, m")), ("z", number("z, m"))],
    )
}

fn quaternion(description: &str) -> Value {
    object(
        Some("foxglove.Quaternion"),
        description,
        &[("x", number("x")), ("y", number("y")), ("z", number("z")), ("w", number("w"))],
    )
}

fn pose(description: &str) -> Value {
    object(
        Some("foxglove.Pose"),
        description,
        &[
            ("position", vector3("position, m")),
            ("orientation", quaternion("orientation (a rotation about z by the heading)")),
        ],
    )
}

fn color(description: &str) -> Value {
    object(
        Some("foxglove.Color"),
        description,
        &[
            ("r", number("red, 0 to 1")),
            ("g", number("green, 0 to 1")),
            ("b", number("blue, 0 to 1")),
            ("a", number("alpha, 0 to 1")),
        ],
    )
}

/// `foxglove.PoseInFrame`.
pub fn pose_in_frame() -> Value {
    object(
        Some(POSE_IN_FRAME),
        "A robot's pose in the world frame at a step of the run",
        &[
            ("timestamp", time("sim time of the step")),
            ("frame_id", string("frame of the pose: world")),
            ("pose", pose("the robot's centre and heading")),
        ],
    )
}

/// `foxglove.FrameTransform`.
pub fn frame_transform() -> Value {
    object(
        Some(FRAME_TRANSFORM),
        "The frame of a robot (its name) in the world frame",
        &[
            ("timestamp", time("sim time of the step")),
            ("parent_frame_id", string("world")),
            ("child_frame_id", string("the robot's name")),
            ("translation", vector3("the robot's centre in the world, m")),
            ("rotation", quaternion("the robot's heading as a rotation about z")),
        ],
    )
}

/// `foxglove.SceneUpdate`, with the primitives wallfollow uses (lines, cubes,
/// cylinders, arrows, texts; the other primitive lists are always empty).
pub fn scene_update() -> Value {
    let line = object(
        Some("foxglove.LinePrimitive"),
        "A detection ray or a trail",
        &[
            (
                "type",
                json!({
                    "title": "foxglove.LineType",
                    "description": "0 line strip, 1 line loop, 2 line list",
                    "oneOf": [
                        { "title": "LINE_STRIP", "const": 0 },
                        { "title": "LINE_LOOP", "const": 1 },
                        { "title": "LINE_LIST", "const": 2 }
                    ]
                }),
            ),
            ("pose", pose("origin of the points")),
            ("thickness", number("line width, m (or pixels if scale_invariant)")),
            ("scale_invariant", boolean("thickness in pixels (true) or metres (false)")),
            ("points", array(vector3("a point, m"), "the points")),
            ("color", color("colour of the whole line")),
            ("colors", array(color("per-point colour"), "per-point colours (unused: empty)")),
            ("indices", array(json!({ "type": "integer", "minimum": 0 }), "unused: empty")),
        ],
    );
    let cube = object(
        Some("foxglove.CubePrimitive"),
        "A wall segment as a thin box",
        &[
            ("pose", pose("centre of the box")),
            ("size", vector3("size along the box's axes, m")),
            ("color", color("colour")),
        ],
    );
    let cylinder = object(
        Some("foxglove.CylinderPrimitive"),
        "A robot's body",
        &[
            ("pose", pose("centre of the cylinder")),
            ("size", vector3("size of the bounding box, m")),
            ("bottom_scale", number("bottom diameter ratio, 0 to 1")),
            ("top_scale", number("top diameter ratio, 0 to 1")),
            ("color", color("colour")),
        ],
    );
    let arrow = object(
        Some("foxglove.ArrowPrimitive"),
        "A robot's heading",
        &[
            ("pose", pose("tail of the arrow; +x is its direction")),
            ("shaft_length", number("m")),
            ("shaft_diameter", number("m")),
            ("head_length", number("m")),
            ("head_diameter", number("m")),
            ("color", color("colour")),
        ],
    );
    let text = object(
        Some("foxglove.TextPrimitive"),
        "A robot's name",
        &[
            ("pose", pose("centre of the text")),
            ("billboard", boolean("always faces the camera")),
            ("font_size", number("height of the text")),
            ("scale_invariant", boolean("font_size in pixels (true) or metres (false)")),
            ("color", color("colour")),
            ("text", string("the text")),
        ],
    );
    let key_value = object(
        Some("foxglove.KeyValuePair"),
        "A key and its value",
        &[("key", string("key")), ("value", string("value"))],
    );
    let unused = |what: &str| array(json!({ "type": "object" }), &format!("{what} (unused: empty)"));
    let entity = object(
        Some("foxglove.SceneEntity"),
        "A group of primitives in one frame",
        &[
            ("timestamp", time("sim time")),
            ("frame_id", string("frame of the primitives")),
            ("id", string("replaces an earlier entity of the topic with this id")),
            ("lifetime", duration("zero: until replaced")),
            ("frame_locked", boolean("follows its frame as the frame moves")),
            ("metadata", array(key_value, "key/value pairs")),
            ("arrows", array(arrow, "arrows")),
            ("cubes", array(cube, "boxes")),
            ("spheres", unused("spheres")),
            ("cylinders", array(cylinder, "cylinders")),
            ("lines", array(line, "lines")),
            ("triangles", unused("triangle lists")),
            ("texts", array(text, "texts")),
            ("models", unused("models")),
        ],
    );
    let deletion = object(
        Some("foxglove.SceneEntityDeletion"),
        "Removes entities (unused: wallfollow replaces entities by id)",
        &[
            ("timestamp", time("sim time")),
            ("type", integer("0 matching id, 1 all")),
            ("id", string("the entity to delete")),
        ],
    );
    object(
        Some(SCENE_UPDATE),
        "Entities to add or replace in the 3D scene",
        &[("deletions", array(deletion, "deletions")), ("entities", array(entity, "entities"))],
    )
}

/// `wallfollow.RobotState`: a trajectory.csv row less the pose.
pub fn robot_state() -> Value {
    let optional = |v: Value| json!({ "anyOf": [v, { "type": "null" }] });
    object(
        Some(ROBOT_STATE),
        "A robot's controller state at a step (trajectory.csv)",
        &[
            ("timestamp", time("sim time of the step")),
            ("robot", string("the robot's name")),
            ("mode", string("controller mode: wall_follow, wall_lost, tracking, avoiding, target_lost, ...")),
            ("left_rad_s", number("left wheel speed command, rad/s")),
            ("right_rad_s", number("right wheel speed command, rad/s")),
            ("clearance_m", optional(number("distance to the nearest wall, m (null without ground truth)"))),
            ("contacts", optional(integer("contacts so far (null without ground truth)"))),
            ("ir_max", optional(number("largest IR reading, raw counts"))),
            ("steered_sender", optional(string("the R&B sender the controller steered on"))),
            (
                "steered_provenance",
                optional(string("direct, wall, corner or body: what the steered detection really was")),
            ),
        ],
    )
}

/// `wallfollow.Detections`: the detections.csv rows of one robot at one step.
pub fn detections() -> Value {
    let optional = |v: Value| json!({ "anyOf": [v, { "type": "null" }] });
    let detection = object(
        Some("wallfollow.Detection"),
        "One R&B message received",
        &[
            ("index", integer("the message's index in the step")),
            ("sender", optional(string("the sender's name (null for one the run does not know)"))),
            ("bearing_rad", number("measured bearing, rad, counterclockwise from the heading")),
            ("range_m", number("measured range, m")),
            (
                "provenance",
                optional(string("direct, wall (mirror image), corner or body (null without ground truth)")),
            ),
            ("surface", optional(string("the reflecting surface, e.g. wall0.segment3"))),
            ("true_bearing_rad", optional(number("bearing of the path's last leg, rad"))),
            ("path_m", optional(number("length of the signal's path, m"))),
            ("steered", boolean("the controller steered on it")),
        ],
    );
    object(
        Some(DETECTIONS),
        "A robot's range & bearing detections at a step (detections.csv)",
        &[
            ("timestamp", time("sim time of the step")),
            ("robot", string("the receiving robot")),
            ("detections", array(detection, "the detections (may be empty)")),
        ],
    )
}

/// `wallfollow.IrReadings`: one robot's IR proximity sensors at one step.
pub fn ir_readings() -> Value {
    object(
        Some(IR_READINGS),
        "A robot's IR proximity readings at a step",
        &[
            ("timestamp", time("sim time of the step")),
            ("robot", string("the robot's name")),
            ("values", array(integer("raw counts, 0 to 4095"), "one value per sensor, ps0 to ps7")),
            (
                "threshold",
                json!({
                    "anyOf": [integer("the controller's avoidance threshold, raw counts"), { "type": "null" }]
                }),
            ),
        ],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_schema_is_titled_by_its_name_and_requires_its_properties() {
        for (name, s) in [
            (POSE_IN_FRAME, pose_in_frame()),
            (FRAME_TRANSFORM, frame_transform()),
            (SCENE_UPDATE, scene_update()),
            (ROBOT_STATE, robot_state()),
            (DETECTIONS, detections()),
            (IR_READINGS, ir_readings()),
        ] {
            assert_eq!(s["title"], name);
            let props = s["properties"].as_object().unwrap();
            let req: Vec<&str> =
                s["required"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
            assert_eq!(props.len(), req.len(), "{name}");
            assert!(req.iter().all(|r| props.contains_key(*r)), "{name}");
            if name != SCENE_UPDATE {
                assert_eq!(props["timestamp"]["title"], "time", "{name}");
            }
        }
    }

    #[test]
    fn scene_entities_list_every_primitive_kind() {
        let s = scene_update();
        let e = &s["properties"]["entities"]["items"]["properties"];
        for k in ["arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models"] {
            assert_eq!(e[k]["type"], "array", "{k}");
        }
    }
}
