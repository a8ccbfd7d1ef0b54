//! The part of Foxglove's well-known `foxglove.SceneUpdate` schema that the monitor writes,
//! as serde structs serialised to the JSON the schema describes. Field names are the
//! schema's, read from the official JSON Schema (`monitor/schemas/foxglove.SceneUpdate.json`,
//! copied from the npm package `@foxglove/schemas` 2.1.0); every field the schema requires
//! is written, the primitives we do not use as empty lists. `tests/foxglove.rs` validates
//! every recorded message against that package's schema.

use serde::Serialize;

/// The official JSON Schema of `foxglove.SceneUpdate`, as shipped by `@foxglove/schemas`.
pub const SCENE_UPDATE_SCHEMA: &str = include_str!("../../schemas/foxglove.SceneUpdate.json");

/// Its schema name, as Foxglove recognises it.
pub const SCENE_UPDATE_NAME: &str = "foxglove.SceneUpdate";

/// `foxglove.SceneUpdate`: entities to add or replace (by id), none deleted.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SceneUpdate {
    /// Always empty: entities are replaced by id.
    pub deletions: Vec<serde_json::Value>,
    /// The entities of this update.
    pub entities: Vec<SceneEntity>,
}

/// `foxglove.Time` and `foxglove.Duration` (`nsec` in `[0, 1e9)`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Time {
    /// Whole seconds.
    pub sec: u32,
    /// Nanoseconds past `sec`.
    pub nsec: u32,
}

impl Time {
    /// Seconds as a time; negative or non-finite seconds give zero.
    pub fn from_secs(secs: f64) -> Self {
        if !(secs.is_finite() && secs > 0.0) {
            return Self { sec: 0, nsec: 0 };
        }
        let sec = secs.floor().min(f64::from(u32::MAX));
        let nsec = ((secs - sec) * 1e9).floor().clamp(0.0, 999_999_999.0);
        Self {
            sec: sec as u32,
            nsec: nsec as u32,
        }
    }
}

/// `foxglove.SceneEntity`, with the primitive kinds the monitor draws.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SceneEntity {
    /// The run time of the tick it shows.
    pub timestamp: Time,
    /// The frame its poses are in.
    pub frame_id: String,
    /// Replaces the entity of the same id.
    pub id: String,
    /// Zero: shown until replaced.
    pub lifetime: Time,
    /// Whether it moves with its frame.
    pub frame_locked: bool,
    /// Key/value pairs shown in the panel.
    pub metadata: Vec<KeyValuePair>,
    /// Unused (always empty).
    pub arrows: Vec<serde_json::Value>,
    /// Unused (always empty).
    pub cubes: Vec<serde_json::Value>,
    /// Spheres.
    pub spheres: Vec<SpherePrimitive>,
    /// Unused (always empty).
    pub cylinders: Vec<serde_json::Value>,
    /// Lines.
    pub lines: Vec<LinePrimitive>,
    /// Unused (always empty).
    pub triangles: Vec<serde_json::Value>,
    /// Labels.
    pub texts: Vec<TextPrimitive>,
    /// Unused (always empty).
    pub models: Vec<serde_json::Value>,
}

impl SceneEntity {
    /// An empty entity `id` in `frame_id` at `timestamp`, shown until replaced.
    pub fn new(id: String, frame_id: &str, timestamp: Time) -> Self {
        Self {
            timestamp,
            frame_id: frame_id.to_string(),
            id,
            lifetime: Time { sec: 0, nsec: 0 },
            frame_locked: false,
            metadata: Vec::new(),
            arrows: Vec::new(),
            cubes: Vec::new(),
            spheres: Vec::new(),
            cylinders: Vec::new(),
            lines: Vec::new(),
            triangles: Vec::new(),
            texts: Vec::new(),
            models: Vec::new(),
        }
    }
}

/// `foxglove.KeyValuePair`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct KeyValuePair {
    /// Key.
    pub key: String,
    /// Value.
    pub value: String,
}

/// `foxglove.Vector3` (also used for `foxglove.Point3`, which has the same fields).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

impl Vector3 {
    /// A point of the plane, at `z = 0`.
    pub fn planar(p: enclose_core::Vec2) -> Self {
        Self {
            x: p.x,
            y: p.y,
            z: 0.0,
        }
    }
}

/// `foxglove.Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

/// `foxglove.Pose`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Pose {
    /// Position.
    pub position: Vector3,
    /// Orientation.
    pub orientation: Quaternion,
}

impl Pose {
    /// The pose at `position` with no rotation.
    pub fn at(position: Vector3) -> Self {
        Self {
            position,
            orientation: Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 1.0,
            },
        }
    }

    /// The frame's origin.
    pub fn origin() -> Self {
        Self::at(Vector3 {
            x: 0.0,
            y: 0.0,
            z: 0.0,
        })
    }
}

/// `foxglove.Color`, components in `[0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Color {
    /// Red.
    pub r: f64,
    /// Green.
    pub g: f64,
    /// Blue.
    pub b: f64,
    /// Alpha (opacity).
    pub a: f64,
}

/// `foxglove.SpherePrimitive`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SpherePrimitive {
    /// Its centre.
    pub pose: Pose,
    /// Its diameters along x, y, z.
    pub size: Vector3,
    /// Its colour.
    pub color: Color,
}

/// `foxglove.LineType`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LineType {
    /// 0-1, 1-2, ..., (n-1)-n.
    LineStrip = 0,
    /// A closed polygon.
    LineLoop = 1,
    /// 0-1, 2-3, ...: separate segments.
    LineList = 2,
}

impl Serialize for LineType {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u8(*self as u8)
    }
}

/// `foxglove.LinePrimitive`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LinePrimitive {
    /// Strip, loop or list.
    #[serde(rename = "type")]
    pub line_type: LineType,
    /// The points' frame within the entity's.
    pub pose: Pose,
    pub thickness: f64,
    /// Width in pixels rather than metres.
    pub scale_invariant: bool,
    /// The points.
    pub points: Vec<Vector3>,
    /// Colour of every point.
    pub color: Color,
    /// Per-point colours (none).
    pub colors: Vec<Color>,
    /// Point indices (none: every point in order).
    pub indices: Vec<u32>,
}

/// `foxglove.TextPrimitive`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TextPrimitive {
    /// Where.
    pub pose: Pose,
    /// Always faces the camera.
    pub billboard: bool,
    /// Size (pixels, with `scale_invariant`).
    pub font_size: f64,
    /// Size in pixels.
    pub scale_invariant: bool,
    /// Colour.
    pub color: Color,
    /// The text.
    pub text: String,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_splits_seconds_and_refuses_nonsense() {
        assert_eq!(
            Time::from_secs(1.25),
            Time {
                sec: 1,
                nsec: 250_000_000
            }
        );
        assert_eq!(Time::from_secs(f64::NAN), Time { sec: 0, nsec: 0 });
        assert_eq!(Time::from_secs(-3.0), Time { sec: 0, nsec: 0 });
        assert!(Time::from_secs(1e300).nsec < 1_000_000_000);
    }

    #[test]
    fn the_embedded_schema_is_foxgloves() {
        let schema: serde_json::Value = serde_json::from_str(SCENE_UPDATE_SCHEMA).unwrap();
        assert_eq!(schema["title"], SCENE_UPDATE_NAME);
        let entity = &schema["properties"]["entities"]["items"];
        let line = SceneEntity::new("x".into(), "world", Time::from_secs(0.0));
        let written = serde_json::to_value(line).unwrap();
        // Every field the schema requires of an entity is written.
        for field in entity["required"].as_array().unwrap() {
            assert!(written.get(field.as_str().unwrap()).is_some(), "{field}");
        }
    }
}
