//! The messages, as JSON: `foxglove.*` types with the field names of the Foxglove
//! schemas (foxglove/foxglove-sdk `schemas/jsonschema/`), and wallfollow's own.
//! Field order is fixed by the struct definitions, so the bytes are too.

use serde::Serialize;

/// `time`: sim time split into whole seconds and nanoseconds.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Time {
    /// Whole seconds.
    pub sec: u64,
    /// Nanoseconds, 0..1e9.
    pub nsec: u32,
}

impl Time {
    /// The time `ns` nanoseconds after the run's start.
    pub fn from_ns(ns: u64) -> Time {
        Time { sec: ns / 1_000_000_000, nsec: (ns % 1_000_000_000) as u32 }
    }
}

/// `duration` (only zero: entities live until replaced).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Duration {
    /// Seconds.
    pub sec: i64,
    /// Nanoseconds.
    pub nsec: u32,
}

/// `foxglove.Vector3` (and `foxglove.Point3`), m.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Vec3 {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// z, m.
    pub z: f64,
}

/// `foxglove.Quaternion`.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Quat {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Quat {
    /// A rotation by `yaw` rad about z (the heading in the plane).
    pub fn yaw(yaw: f64) -> Quat {
        let h = 0.5 * yaw;
        Quat { x: 0.0, y: 0.0, z: h.sin(), w: h.cos() }
    }
}

/// `foxglove.Pose`.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Pose {
    /// Position, m.
    pub position: Vec3,
    /// Orientation.
    pub orientation: Quat,
}

impl Pose {
    /// The pose at (`x`, `y`, `z`) m with heading `yaw` rad.
    pub fn planar(x: f64, y: f64, z: f64, yaw: f64) -> Pose {
        Pose { position: Vec3 { x, y, z }, orientation: Quat::yaw(yaw) }
    }
}

/// `foxglove.Color`, 0..1.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Color {
    /// Red.
    pub r: f64,
    /// Green.
    pub g: f64,
    /// Blue.
    pub b: f64,
    /// Alpha.
    pub a: f64,
}

impl Color {
    /// An sRGB colour with alpha `a`.
    pub fn rgb(c: [u8; 3], a: f64) -> Color {
        Color { r: f64::from(c[0]) / 255.0, g: f64::from(c[1]) / 255.0, b: f64::from(c[2]) / 255.0, a }
    }
}

/// `foxglove.PoseInFrame`.
#[derive(Debug, Serialize)]
pub struct PoseInFrame<'a> {
    /// Sim time.
    pub timestamp: Time,
    /// Frame of the pose.
    pub frame_id: &'a str,
    /// The pose.
    pub pose: Pose,
}

/// `foxglove.FrameTransform`.
#[derive(Debug, Serialize)]
pub struct FrameTransform<'a> {
    /// Sim time.
    pub timestamp: Time,
    /// Parent frame.
    pub parent_frame_id: &'a str,
    /// Child frame.
    pub child_frame_id: &'a str,
    /// The child's origin in the parent, m.
    pub translation: Vec3,
    /// The child's orientation in the parent.
    pub rotation: Quat,
}

/// `foxglove.LinePrimitive`.
#[derive(Debug, Serialize)]
pub struct Line {
    /// 0 line strip, 1 line loop, 2 line list.
    #[serde(rename = "type")]
    pub kind: u8,
    /// Origin of the points.
    pub pose: Pose,
    /// Width, m.
    pub thickness: f64,
    /// `thickness` in pixels rather than metres.
    pub scale_invariant: bool,
    /// The points, m.
    pub points: Vec<Vec3>,
    /// Colour of the whole line.
    pub color: Color,
    /// Per-point colours (always empty).
    pub colors: [Color; 0],
    /// Indices (always empty).
    pub indices: [u32; 0],
}

/// `foxglove.CubePrimitive`.
#[derive(Debug, Serialize)]
pub struct Cube {
    /// Centre and orientation.
    pub pose: Pose,
    /// Size along the cube's axes, m.
    pub size: Vec3,
    /// Colour.
    pub color: Color,
}

/// `foxglove.CylinderPrimitive`.
#[derive(Debug, Serialize)]
pub struct Cylinder {
    /// Centre and orientation (flat faces perpendicular to z).
    pub pose: Pose,
    /// Bounding box, m.
    pub size: Vec3,
    /// Bottom diameter ratio.
    pub bottom_scale: f64,
    /// Top diameter ratio.
    pub top_scale: f64,
    /// Colour.
    pub color: Color,
}

/// `foxglove.ArrowPrimitive`.
#[derive(Debug, Serialize)]
pub struct Arrow {
    /// Tail and direction (+x).
    pub pose: Pose,
    /// m.
    pub shaft_length: f64,
    /// m.
    pub shaft_diameter: f64,
    /// m.
    pub head_length: f64,
    /// m.
    pub head_diameter: f64,
    /// Colour.
    pub color: Color,
}

/// `foxglove.TextPrimitive`.
#[derive(Debug, Serialize)]
pub struct Text {
    /// Centre of the text.
    pub pose: Pose,
    /// Always faces the camera.
    pub billboard: bool,
    /// Height.
    pub font_size: f64,
    /// `font_size` in pixels.
    pub scale_invariant: bool,
    /// Colour.
    pub color: Color,
    /// The text.
    pub text: String,
}

/// `foxglove.KeyValuePair`.
#[derive(Debug, Serialize)]
pub struct KeyValue {
    /// Key.
    pub key: &'static str,
    /// Value.
    pub value: String,
}

/// `foxglove.SceneEntity`: every primitive list present, as the schema requires.
#[derive(Debug, Serialize)]
pub struct Entity {
    /// Sim time.
    pub timestamp: Time,
    /// Frame of the primitives.
    pub frame_id: String,
    /// Id: replaces the topic's earlier entity with this id.
    pub id: String,
    /// Zero: until replaced.
    pub lifetime: Duration,
    /// Follows its frame.
    pub frame_locked: bool,
    /// Key/value pairs.
    pub metadata: Vec<KeyValue>,
    /// Arrows.
    pub arrows: Vec<Arrow>,
    /// Boxes.
    pub cubes: Vec<Cube>,
    /// Spheres (none).
    pub spheres: [u8; 0],
    /// Cylinders.
    pub cylinders: Vec<Cylinder>,
    /// Lines.
    pub lines: Vec<Line>,
    /// Triangle lists (none).
    pub triangles: [u8; 0],
    /// Texts.
    pub texts: Vec<Text>,
    /// Models (none).
    pub models: [u8; 0],
}

impl Entity {
    /// An empty entity `id` in `frame_id` at `t`.
    pub fn new(t: Time, frame_id: &str, id: String, frame_locked: bool) -> Entity {
        Entity {
            timestamp: t,
            frame_id: frame_id.to_string(),
            id,
            lifetime: Duration { sec: 0, nsec: 0 },
            frame_locked,
            metadata: Vec::new(),
            arrows: Vec::new(),
            cubes: Vec::new(),
            spheres: [],
            cylinders: Vec::new(),
            lines: Vec::new(),
            triangles: [],
            texts: Vec::new(),
            models: [],
        }
    }
}

/// `foxglove.SceneUpdate` (no deletions: entities are replaced by id).
#[derive(Debug, Serialize)]
pub struct SceneUpdate {
    /// Deletions (none).
    pub deletions: [u8; 0],
    /// Entities to add or replace.
    pub entities: Vec<Entity>,
}

/// `wallfollow.RobotState`.
#[derive(Debug, Serialize)]
pub struct RobotState<'a> {
    /// Sim time.
    pub timestamp: Time,
    /// Robot name.
    pub robot: &'a str,
    /// Controller mode.
    pub mode: &'a str,
    /// Left wheel command, rad/s.
    pub left_rad_s: Option<f64>,
    /// Right wheel command, rad/s.
    pub right_rad_s: Option<f64>,
    /// Clearance, m.
    pub clearance_m: Option<f64>,
    /// Contacts so far.
    pub contacts: Option<u64>,
    /// Largest IR reading.
    pub ir_max: Option<u16>,
    /// Steered sender's name.
    pub steered_sender: Option<&'a str>,
    /// Steered detection's provenance.
    pub steered_provenance: Option<&'static str>,
}

/// One detection of `wallfollow.Detections`.
#[derive(Debug, Serialize)]
pub struct Detection<'a> {
    /// Index in the step.
    pub index: u32,
    /// Sender's name.
    pub sender: Option<&'a str>,
    /// Measured bearing, rad, robot frame.
    pub bearing_rad: f64,
    /// Measured range, m.
    pub range_m: f64,
    /// Provenance.
    pub provenance: Option<&'static str>,
    /// Reflecting surface.
    pub surface: Option<&'a str>,
    /// True bearing, rad.
    pub true_bearing_rad: Option<f64>,
    /// Path length, m.
    pub path_m: Option<f64>,
    /// Steered on.
    pub steered: bool,
}

/// `wallfollow.Detections`.
#[derive(Debug, Serialize)]
pub struct Detections<'a> {
    /// Sim time.
    pub timestamp: Time,
    /// Receiving robot.
    pub robot: &'a str,
    /// The step's detections.
    pub detections: Vec<Detection<'a>>,
}

/// `wallfollow.IrReadings`.
#[derive(Debug, Serialize)]
pub struct IrReadings<'a> {
    /// Sim time.
    pub timestamp: Time,
    /// Robot name.
    pub robot: &'a str,
    /// ps0..ps7, raw counts.
    pub values: [u16; 8],
    /// The controller's avoidance threshold, raw counts.
    pub threshold: Option<u16>,
}
