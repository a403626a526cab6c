//! Builders of `foxglove.SceneUpdate` messages in JSON: one entity per builder, its
//! primitives in the plane `z = 0` (heights along `z`), every field of the definition written.

use serde_json::{Value, json};

/// An RGBA colour, each channel in `[0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rgba(pub f64, pub f64, pub f64, pub f64);

impl Rgba {
    fn json(self) -> Value {
        json!({"r": self.0, "g": self.1, "b": self.2, "a": self.3})
    }
}

/// A Foxglove `time` of `ns` nanoseconds.
pub(crate) fn time(ns: u64) -> Value {
    json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

fn pose(x: f64, y: f64, z: f64, yaw: f64) -> Value {
    let (s, c) = (yaw / 2.0).sin_cos();
    json!({
        "position": {"x": x, "y": y, "z": z},
        "orientation": {"x": 0.0, "y": 0.0, "z": s, "w": c},
    })
}

fn point(p: [f64; 3]) -> Value {
    json!({"x": p[0], "y": p[1], "z": p[2]})
}

/// One `foxglove.SceneEntity` under construction.
#[derive(Debug, Clone)]
pub struct SceneBuilder {
    timestamp: u64,
    frame_id: String,
    id: String,
    arrows: Vec<Value>,
    cubes: Vec<Value>,
    cylinders: Vec<Value>,
    lines: Vec<Value>,
    triangles: Vec<Value>,
    texts: Vec<Value>,
}

impl SceneBuilder {
    /// An empty entity `id` in frame `frame_id` at `timestamp` (ns).
    pub fn new(timestamp: u64, frame_id: &str, id: &str) -> Self {
        Self {
            timestamp,
            frame_id: frame_id.into(),
            id: id.into(),
            arrows: Vec::new(),
            cubes: Vec::new(),
            cylinders: Vec::new(),
            lines: Vec::new(),
            triangles: Vec::new(),
            texts: Vec::new(),
        }
    }

    /// An axis-aligned box of `size` centred at `c`.
    pub fn cube(&mut self, c: [f64; 3], size: [f64; 3], color: Rgba) {
        self.rotated_cube(c, size, 0.0, color);
    }

    /// A box of `size` centred at `c`, turned by `yaw` about `z`.
    pub fn rotated_cube(&mut self, c: [f64; 3], size: [f64; 3], yaw: f64, color: Rgba) {
        self.cubes.push(json!({
            "pose": pose(c[0], c[1], c[2], yaw),
            "size": {"x": size[0], "y": size[1], "z": size[2]},
            "color": color.json(),
        }));
    }

    /// An upright cylinder (a disc of `radius` with `height`) standing on `z = 0` at `c`.
    pub fn cylinder(&mut self, c: [f64; 2], radius: f64, height: f64, color: Rgba) {
        let d = 2.0 * radius.max(0.0);
        self.cylinders.push(json!({
            "pose": pose(c[0], c[1], height / 2.0, 0.0),
            "size": {"x": d, "y": d, "z": height},
            "bottom_scale": 1.0,
            "top_scale": 1.0,
            "color": color.json(),
        }));
    }

    /// An arrow `length` long from `tail` along `yaw` (about `z`), its shaft `diameter` thick
    /// (the head is the last 30% of the length, twice as thick).
    pub fn arrow(&mut self, tail: [f64; 3], yaw: f64, length: f64, diameter: f64, color: Rgba) {
        let length = length.max(0.0);
        self.arrows.push(json!({
            "pose": pose(tail[0], tail[1], tail[2], yaw),
            "shaft_length": 0.7 * length,
            "shaft_diameter": diameter,
            "head_length": 0.3 * length,
            "head_diameter": 2.0 * diameter,
            "color": color.json(),
        }));
    }

    fn line(&mut self, kind: u8, points: Vec<Value>, thickness: f64, color: Rgba) {
        self.lines.push(json!({
            "type": kind,
            "pose": pose(0.0, 0.0, 0.0, 0.0),
            "thickness": thickness,
            "scale_invariant": false,
            "points": points,
            "color": color.json(),
            "colors": [],
            "indices": [],
        }));
    }

    /// A polyline through `points` (at `z = 0.05`).
    pub fn line_strip(&mut self, points: &[[f64; 2]], thickness: f64, color: Rgba) {
        let pts = points.iter().map(|p| point([p[0], p[1], 0.05])).collect();
        self.line(0, pts, thickness, color);
    }

    /// A closed polyline through `points`.
    pub fn line_loop(&mut self, points: &[[f64; 2]], thickness: f64, color: Rgba) {
        let pts = points.iter().map(|p| point([p[0], p[1], 0.05])).collect();
        self.line(1, pts, thickness, color);
    }

    /// Segments between consecutive pairs of `points` (3-D: a tree drawn in space-time).
    pub fn line_list(&mut self, points: &[[f64; 3]], thickness: f64, color: Rgba) {
        let pts = points.iter().map(|&p| point(p)).collect();
        self.line(2, pts, thickness, color);
    }

    /// A filled convex polygon (a triangle fan) at `z = 0.01`.
    pub fn polygon(&mut self, points: &[[f64; 2]], color: Rgba) {
        let mut pts = Vec::new();
        for w in 1..points.len().saturating_sub(1) {
            for p in [points[0], points[w], points[w + 1]] {
                pts.push(point([p[0], p[1], 0.01]));
            }
        }
        self.triangles.push(json!({
            "pose": pose(0.0, 0.0, 0.0, 0.0),
            "points": pts,
            "color": color.json(),
            "colors": [],
            "indices": [],
        }));
    }

    /// A billboard label at `p`.
    pub fn text(&mut self, p: [f64; 3], text: &str) {
        self.texts.push(json!({
            "pose": pose(p[0], p[1], p[2], 0.0),
            "billboard": true,
            "font_size": 14.0,
            "scale_invariant": true,
            "color": Rgba(0.0, 0.0, 0.0, 1.0).json(),
            "text": text,
        }));
    }

    /// The entity as a `foxglove.SceneEntity` (lifetime 0: until replaced by the same id).
    pub fn entity(&self) -> Value {
        json!({
            "timestamp": time(self.timestamp),
            "frame_id": self.frame_id,
            "id": self.id,
            "lifetime": {"sec": 0, "nsec": 0},
            "frame_locked": false,
            "metadata": [],
            "arrows": self.arrows,
            "cubes": self.cubes,
            "spheres": [],
            "cylinders": self.cylinders,
            "lines": self.lines,
            "triangles": self.triangles,
            "texts": self.texts,
            "models": [],
        })
    }

    /// A `foxglove.SceneUpdate` holding this entity alone.
    pub fn update(&self) -> Value {
        Self::merge(std::slice::from_ref(self))
    }

    /// A `foxglove.SceneUpdate` holding every entity of `builders`.
    pub fn merge(builders: &[SceneBuilder]) -> Value {
        let entities: Vec<Value> = builders.iter().map(SceneBuilder::entity).collect();
        json!({"deletions": [], "entities": entities})
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entity_writes_every_field_and_the_time_in_sec_nsec() {
        let mut b = SceneBuilder::new(2_500_000_000, "map", "robot");
        b.cylinder([1.0, 2.0], 0.5, 0.8, Rgba(0.0, 0.0, 1.0, 1.0));
        let u = b.update();
        let e = &u["entities"][0];
        assert_eq!(e["timestamp"], json!({"sec": 2, "nsec": 500_000_000}));
        assert_eq!(e["cylinders"][0]["size"]["x"], 1.0);
        assert_eq!(e["cylinders"][0]["pose"]["position"]["z"], 0.4);
        let schema = crate::mcap::schema::scene_update();
        let fields = schema["properties"]["entities"]["items"]["properties"]
            .as_object()
            .expect("object");
        for f in fields.keys() {
            assert!(e.get(f).is_some(), "entity lacks {f}");
        }
    }

    #[test]
    fn arrow_has_every_field_of_the_definition_and_turns_by_its_yaw() {
        let mut b = SceneBuilder::new(0, "map", "robot");
        b.arrow(
            [1.0, 2.0, 0.9],
            std::f64::consts::PI,
            1.0,
            0.1,
            Rgba(1.0, 1.0, 1.0, 1.0),
        );
        let e = b.entity();
        let a = &e["arrows"][0];
        let schema = crate::mcap::schema::scene_update();
        let fields = schema["properties"]["entities"]["items"]["properties"]["arrows"]["items"]
            ["properties"]
            .as_object()
            .expect("object");
        for f in fields.keys() {
            assert!(a.get(f).is_some(), "arrow lacks {f}");
        }
        assert_eq!(a["shaft_length"], 0.7);
        // yaw pi about z: the quaternion (0, 0, 1, ~0)
        assert_eq!(a["pose"]["orientation"]["z"], 1.0);
        assert!(a["pose"]["orientation"]["w"].as_f64().expect("w").abs() < 1e-12);
    }

    #[test]
    fn polygon_is_a_triangle_fan() {
        let mut b = SceneBuilder::new(0, "map", "p");
        b.polygon(
            &[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]],
            Rgba(0.0, 0.0, 0.0, 1.0),
        );
        assert_eq!(
            b.entity()["triangles"][0]["points"]
                .as_array()
                .map(Vec::len),
            Some(6)
        );
    }
}
