//! The robot: a footprint that translates in the plane, and its maximum speed.
//!
//! The footprint is a disc or a convex polygon ([`Footprint`]). A polygon can be read from
//! the collision geometry of a URDF ([`footprint_from_urdf`]): starting at the root link (or
//! a named base link), every link reached through `fixed` joints contributes its
//! `<collision>` shapes, each placed by the composition
//!
//! ```text
//! T = T_joint_1 * ... * T_joint_k * T_collision     (URDF origins: xyz, then rpy = Rz Ry Rx;
//!                                                    nalgebra isometries)
//! ```
//!
//! and projected onto the ground plane `(x, y)`. Boxes project exactly (hull of the 8
//! corners); cylinders, spheres and capsules are replaced by circumscribed polygons of their
//! end circles (conservative). The footprint is the convex hull of all projected points.
//! Links behind moving joints (wheels, arms) are not part of the footprint; meshes are
//! rejected.
//!
//! Against moving obstacles the planner needs the distance from the footprint to a segment
//! travelled by an obstacle centre relative to the robot ([`Footprint::separation_to_segment`]):
//! closed form for a disc, one parry query for a polygon.

use crate::error::{Result, SamplingError, positive};
use crate::world::{convex_polygon, point_segment_distance, vec2};
use cpnav_conformal::Point2;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};
use parry2d_f64::math::{Pose, Vector};
use parry2d_f64::query::{self, PointQuery};
use parry2d_f64::shape::{ConvexPolygon, Segment, SharedShape};
use std::path::Path;

/// The robot's shape in its own frame (origin = the robot's position; no rotation).
#[derive(Debug, Clone)]
pub enum Footprint {
    /// A disc centred at the origin.
    Disc {
        /// Radius (> 0).
        radius: f64,
    },
    /// A convex polygon around the origin.
    Polygon {
        /// The polygon.
        polygon: ConvexPolygon,
        /// Largest distance from the origin to a vertex.
        bounding_radius: f64,
    },
}

impl Footprint {
    /// A disc footprint.
    ///
    /// # Errors
    /// [`SamplingError::BadParameter`] for a radius that is not finite and `> 0`.
    pub fn disc(radius: f64) -> Result<Self> {
        positive("robot.radius", radius)?;
        Ok(Footprint::Disc { radius })
    }

    /// A convex polygon footprint (vertices in the robot frame).
    ///
    /// # Errors
    /// [`SamplingError::BadShape`] for a degenerate or non-convex polygon.
    pub fn polygon(points: &[Point2]) -> Result<Self> {
        let polygon = convex_polygon("robot.footprint", points)?;
        Ok(Self::from_polygon(polygon))
    }

    fn from_polygon(polygon: ConvexPolygon) -> Self {
        let bounding_radius = polygon
            .points()
            .iter()
            .map(|p| p.length())
            .fold(0.0, f64::max);
        Footprint::Polygon {
            polygon,
            bounding_radius,
        }
    }

    /// The polygon's vertices (counter-clockwise), or `None` for a disc.
    pub fn vertices(&self) -> Option<Vec<Point2>> {
        match self {
            Footprint::Disc { .. } => None,
            Footprint::Polygon { polygon, .. } => {
                Some(polygon.points().iter().map(|p| [p.x, p.y]).collect())
            }
        }
    }

    /// Radius of the smallest origin-centred disc containing the footprint.
    pub fn bounding_radius(&self) -> f64 {
        match self {
            Footprint::Disc { radius } => *radius,
            Footprint::Polygon {
                bounding_radius, ..
            } => *bounding_radius,
        }
    }

    /// The footprint's axis-aligned extents `(min, max)` in its own frame.
    pub fn local_extents(&self) -> (Point2, Point2) {
        match self {
            Footprint::Disc { radius } => ([-radius, -radius], [*radius, *radius]),
            Footprint::Polygon { polygon, .. } => {
                let mut lo = [f64::INFINITY; 2];
                let mut hi = [f64::NEG_INFINITY; 2];
                for p in polygon.points() {
                    lo = [lo[0].min(p.x), lo[1].min(p.y)];
                    hi = [hi[0].max(p.x), hi[1].max(p.y)];
                }
                (lo, hi)
            }
        }
    }

    /// The footprint as a parry shape placed at `p`.
    pub fn placed(&self, p: Point2) -> (SharedShape, Pose) {
        let pose = Pose::translation(p[0], p[1]);
        match self {
            Footprint::Disc { radius } => (SharedShape::ball(*radius), pose),
            Footprint::Polygon { polygon, .. } => (SharedShape::new(polygon.clone()), pose),
        }
    }

    /// The region swept by translating the footprint from `a` to `b` (world frame, identity
    /// pose): a capsule for a disc, the hull of the two end polygons for a polygon.
    pub fn swept(&self, a: Point2, b: Point2) -> SharedShape {
        match self {
            Footprint::Disc { radius } => SharedShape::capsule(vec2(a), vec2(b), *radius),
            Footprint::Polygon { polygon, .. } => {
                let pts: Vec<Vector> = polygon
                    .points()
                    .iter()
                    .flat_map(|&q| [q + vec2(a), q + vec2(b)])
                    .collect();
                match ConvexPolygon::from_convex_hull(&pts) {
                    Some(hull) => SharedShape::new(hull),
                    // unreachable for a valid polygon; fall back to a conservative capsule
                    None => SharedShape::capsule(vec2(a), vec2(b), self.bounding_radius()),
                }
            }
        }
    }

    /// Signed distance from the footprint placed at `p` to the point `q`: negative inside.
    pub fn signed_distance_to_point(&self, p: Point2, q: Point2) -> f64 {
        match self {
            Footprint::Disc { radius } => crate::world::distance(p, q) - radius,
            Footprint::Polygon { polygon, .. } => {
                let proj = polygon.project_point(&Pose::translation(p[0], p[1]), vec2(q), false);
                let d = (proj.point - vec2(q)).length();
                if proj.is_inside { -d } else { d }
            }
        }
    }

    /// Separation between the footprint at the origin and the segment `[a, b]` (robot frame):
    /// the distance, or 0 when they touch or overlap.
    pub fn separation_to_segment(&self, a: Point2, b: Point2) -> f64 {
        match self {
            Footprint::Disc { radius } => {
                (point_segment_distance([0.0, 0.0], a, b) - radius).max(0.0)
            }
            Footprint::Polygon { polygon, .. } => {
                let seg = Segment::new(vec2(a), vec2(b));
                query::distance(&Pose::identity(), polygon, &Pose::identity(), &seg)
                    .map(|d| d.distance)
                    .unwrap_or(0.0)
            }
        }
    }
}

/// The robot: footprint and maximum speed (distance per time step).
#[derive(Debug, Clone)]
pub struct Robot {
    /// The footprint.
    pub footprint: Footprint,
    /// Maximum speed `v_max` (> 0), in world units per time step.
    pub v_max: f64,
}

impl Robot {
    /// Validates `v_max`.
    ///
    /// # Errors
    /// [`SamplingError::BadParameter`] for a `v_max` that is not finite and `> 0`.
    pub fn new(footprint: Footprint, v_max: f64) -> Result<Self> {
        positive("robot.v_max", v_max)?;
        Ok(Self { footprint, v_max })
    }
}

/// A URDF origin as a rigid transform: translation `xyz`, rotation `Rz(yaw) Ry(pitch) Rx(roll)`
/// (nalgebra's `from_euler_angles(roll, pitch, yaw)` is exactly that product).
fn urdf_transform(pose: &urdf_rs::Pose) -> Isometry3<f64> {
    let [roll, pitch, yaw] = pose.rpy.0;
    let [x, y, z] = pose.xyz.0;
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(roll, pitch, yaw),
    )
}

/// The ground-plane projection of a local point under a transform.
fn project(tf: &Isometry3<f64>, p: [f64; 3]) -> Vector {
    let q = tf * Point3::new(p[0], p[1], p[2]);
    Vector::new(q.x, q.y)
}

/// Number of sides of the circumscribed polygons that stand in for circles.
pub const CIRCLE_SIDES: usize = 16;

/// Points of a polygon circumscribing the circle of `radius` about the origin of the plane
/// `z = z0` of the local frame.
fn circle_points(radius: f64, z0: f64) -> impl Iterator<Item = [f64; 3]> {
    let n = CIRCLE_SIDES as f64;
    let r = radius / (std::f64::consts::PI / n).cos();
    (0..CIRCLE_SIDES).map(move |k| {
        let a = 2.0 * std::f64::consts::PI * k as f64 / n;
        [r * a.cos(), r * a.sin(), z0]
    })
}

/// The ground-plane footprint of a URDF robot's collision geometry (see the module docs).
///
/// `base_link` names the link the footprint is measured from; `None` takes the root link
/// (the one that is no joint's child).
///
/// # Errors
/// [`SamplingError::Urdf`] for no links, a link or joint name used twice, a missing base
/// link, no collision geometry, a mesh, a non-finite or negative size, or a footprint without
/// area.
pub fn footprint_from_urdf(robot: &urdf_rs::Robot, base_link: Option<&str>) -> Result<Footprint> {
    footprint_impl(robot, base_link, Path::new("<urdf>"))
}

/// [`footprint_from_urdf`] on a file.
///
/// # Errors
/// As [`footprint_from_urdf`], plus unreadable or malformed files: over the file-size cap
/// (`cpnav_conformal::input::MAX_FILE_BYTES`), not UTF-8, a root element other than
/// `<robot>` (HTML, another XML format), or XML that urdf-rs rejects.
pub fn footprint_from_urdf_file(path: &Path, base_link: Option<&str>) -> Result<Footprint> {
    let text = cpnav_conformal::input::read_text(path).map_err(|e| SamplingError::Urdf {
        file: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    footprint_from_urdf_text(&text, path, base_link)
}

/// [`footprint_from_urdf_file`] on the text of a URDF file; `label` names it in errors.
///
/// # Errors
/// As [`footprint_from_urdf_file`].
pub fn footprint_from_urdf_text(
    text: &str,
    label: &Path,
    base_link: Option<&str>,
) -> Result<Footprint> {
    let path = label;
    let err = |reason: String| SamplingError::Urdf {
        file: path.to_path_buf(),
        reason,
    };
    match root_element(text) {
        Some("robot") => {}
        Some(other) => {
            return Err(err(format!(
                "the root element is <{other}>, not <robot>: not a URDF file"
            )));
        }
        None => return Err(err("no XML element: not a URDF file".into())),
    }
    // the XML parser recurses per nesting level: a deep file would overflow the stack
    let depth = element_depth(text);
    if depth > MAX_URDF_DEPTH {
        return Err(err(format!(
            "elements nested {depth} deep: at most {MAX_URDF_DEPTH} (a URDF nests about 5)"
        )));
    }
    let robot =
        urdf_rs::read_from_string(text).map_err(|e| err(e.to_string().replace('\n', " ")))?;
    footprint_impl(&robot, base_link, path)
}

/// The deepest nesting of elements a URDF file may have (its XML parser recurses per level).
pub const MAX_URDF_DEPTH: usize = 64;

/// The deepest element nesting of an XML text, in one linear pass: comments, CDATA,
/// processing instructions and declarations are skipped, quoted attribute values may hold
/// `>`, and `<a/>` does not nest. Malformed text gives some count; the parser judges it.
fn element_depth(text: &str) -> usize {
    let b = text.as_bytes();
    let (mut i, mut depth, mut deepest) = (0usize, 0usize, 0usize);
    // the index just past the first `end` at or after `from` (the text's end if none)
    let past = |from: usize, end: &str| {
        text.get(from..)
            .and_then(|t| t.find(end))
            .map_or(b.len(), |k| from + k + end.len())
    };
    while i < b.len() {
        if b[i] != b'<' {
            i += 1;
            continue;
        }
        let rest = &b[i..];
        if rest.starts_with(b"<!--") {
            i = past(i + 4, "-->");
        } else if rest.starts_with(b"<![CDATA[") {
            i = past(i + 9, "]]>");
        } else if rest.starts_with(b"<?") {
            i = past(i + 2, "?>");
        } else if rest.starts_with(b"<!") {
            i = past(i + 2, ">");
        } else if rest.starts_with(b"</") {
            depth = depth.saturating_sub(1);
            i = past(i + 2, ">");
        } else {
            // a start tag: to its `>` outside quotes
            let mut j = i + 1;
            let mut quote = None;
            while j < b.len() {
                match (quote, b[j]) {
                    (None, q @ (b'"' | b'\'')) => quote = Some(q),
                    (Some(q), c) if c == q => quote = None,
                    (None, b'>') => break,
                    _ => {}
                }
                j += 1;
            }
            if !(j < b.len() && j > i + 1 && b[j - 1] == b'/') {
                depth += 1;
                deepest = deepest.max(depth);
            }
            i = j + 1;
        }
    }
    deepest
}

/// The name of the first element of an XML text, after the declaration, comments,
/// processing instructions and a DOCTYPE; `None` when the text has no element.
fn root_element(text: &str) -> Option<&str> {
    let mut rest = text.trim_start_matches('\u{feff}');
    loop {
        rest = rest.trim_start();
        if let Some(r) = rest.strip_prefix("<?") {
            rest = &r[r.find("?>")? + 2..];
        } else if let Some(r) = rest.strip_prefix("<!--") {
            rest = &r[r.find("-->")? + 3..];
        } else if let Some(r) = rest.strip_prefix("<!") {
            rest = &r[r.find('>')? + 1..];
        } else if let Some(r) = rest.strip_prefix('<') {
            let end = r
                .find(|c: char| c.is_whitespace() || c == '>' || c == '/')
                .unwrap_or(r.len());
            return Some(&r[..end]).filter(|n| !n.is_empty());
        } else {
            return None;
        }
    }
}

fn footprint_impl(
    robot: &urdf_rs::Robot,
    base_link: Option<&str>,
    file: &Path,
) -> Result<Footprint> {
    let err = |reason: String| SamplingError::Urdf {
        file: file.to_path_buf(),
        reason,
    };
    if robot.links.is_empty() {
        return Err(err("the robot has no <link> elements".into()));
    }
    let mut names = std::collections::HashSet::new();
    if let Some(l) = robot.links.iter().find(|l| !names.insert(l.name.as_str())) {
        return Err(err(format!("link name {:?} appears twice", l.name)));
    }
    let mut names = std::collections::HashSet::new();
    if let Some(j) = robot.joints.iter().find(|j| !names.insert(j.name.as_str())) {
        return Err(err(format!("joint name {:?} appears twice", j.name)));
    }
    let base = match base_link {
        Some(name) => name.to_string(),
        None => robot
            .links
            .iter()
            .find(|l| robot.joints.iter().all(|j| j.child.link != l.name))
            .map(|l| l.name.clone())
            .ok_or_else(|| err("no root link (every link is some joint's child)".into()))?,
    };
    if !robot.links.iter().any(|l| l.name == base) {
        return Err(err(format!("no link named {base:?}")));
    }
    // walk the fixed joints from the base link
    let mut stack = vec![(base, Isometry3::identity())];
    let mut points: Vec<Vector> = Vec::new();
    let mut visited = 0usize;
    while let Some((name, tf)) = stack.pop() {
        visited += 1;
        if visited > robot.links.len() + 1 {
            return Err(err("the fixed joints form a cycle".into()));
        }
        let Some(link) = robot.links.iter().find(|l| l.name == name) else {
            return Err(err(format!("joint child link {name:?} is not defined")));
        };
        for (c, col) in link.collision.iter().enumerate() {
            let ctf = tf * urdf_transform(&col.origin);
            let what = format!("link {name:?} collision {c}");
            let local: Vec<[f64; 3]> = match &col.geometry {
                urdf_rs::Geometry::Box { size } => {
                    let [sx, sy, sz] = size.0;
                    check_sizes(&what, &[sx, sy, sz]).map_err(err)?;
                    let mut v = Vec::with_capacity(8);
                    for i in 0..8 {
                        let sgn = |b: usize| if i & b == 0 { -0.5 } else { 0.5 };
                        v.push([sgn(1) * sx, sgn(2) * sy, sgn(4) * sz]);
                    }
                    v
                }
                urdf_rs::Geometry::Cylinder { radius, length } => {
                    check_sizes(&what, &[*radius, *length]).map_err(err)?;
                    circle_points(*radius, -length / 2.0)
                        .chain(circle_points(*radius, length / 2.0))
                        .collect()
                }
                urdf_rs::Geometry::Capsule { radius, length } => {
                    check_sizes(&what, &[*radius, *length]).map_err(err)?;
                    // a capsule lies inside the cylinder of its radius and length + 2 radius
                    let h = length / 2.0 + radius;
                    circle_points(*radius, -h)
                        .chain(circle_points(*radius, h))
                        .collect()
                }
                urdf_rs::Geometry::Sphere { radius } => {
                    check_sizes(&what, &[*radius]).map_err(err)?;
                    // the ground projection of a sphere is the disc of its radius about the
                    // projected centre, whatever the rotation
                    let c = project(&ctf, [0.0; 3]);
                    points.extend(
                        circle_points(*radius, 0.0).map(|p| Vector::new(c.x + p[0], c.y + p[1])),
                    );
                    continue;
                }
                urdf_rs::Geometry::Mesh { filename, .. } => {
                    return Err(err(format!(
                        "{what}: mesh {filename:?} is not supported (use boxes, cylinders, spheres or capsules)"
                    )));
                }
            };
            points.extend(local.into_iter().map(|p| project(&ctf, p)));
        }
        for joint in &robot.joints {
            if joint.parent.link == name && joint.joint_type == urdf_rs::JointType::Fixed {
                stack.push((joint.child.link.clone(), tf * urdf_transform(&joint.origin)));
            }
        }
    }
    if points.is_empty() {
        return Err(err(
            "no collision geometry on the base link or its fixed children".into(),
        ));
    }
    if points.iter().any(|p| !(p.x.is_finite() && p.y.is_finite())) {
        return Err(err("collision geometry with non-finite coordinates".into()));
    }
    // parry's hull panics on collinear points: refuse them first
    let polygon = has_area(&points)
        .then(|| ConvexPolygon::from_convex_hull(&points))
        .flatten()
        .ok_or_else(|| err("the collision geometry has no area in the ground plane".into()))?;
    Ok(Footprint::from_polygon(polygon))
}

/// Whether finite points span an area: not all (nearly) on one line. The tolerance is
/// relative to the points' extent, so that a hull built from them exists.
fn has_area(points: &[Vector]) -> bool {
    let Some(&p0) = points.first() else {
        return false;
    };
    let extent = points
        .iter()
        .map(|p| (p.x - p0.x).abs().max((p.y - p0.y).abs()))
        .fold(0.0, f64::max);
    if extent.is_nan() || extent <= 0.0 {
        return false;
    }
    let tol = 1e-9 * extent;
    let Some(&p1) = points
        .iter()
        .max_by(|a, b| (**a - p0).length().total_cmp(&(**b - p0).length()))
    else {
        return false;
    };
    let d = p1 - p0;
    let len = d.length();
    points
        .iter()
        .any(|&p| (d.x * (p.y - p0.y) - d.y * (p.x - p0.x)).abs() > tol * len)
}

fn check_sizes(what: &str, sizes: &[f64]) -> std::result::Result<(), String> {
    if sizes.iter().all(|s| s.is_finite() && *s >= 0.0) {
        Ok(())
    } else {
        Err(format!(
            "{what}: sizes must be finite and >= 0, got {sizes:?}"
        ))
    }
}
