//! The continuous 2-D world: rectangular bounds and static obstacles as parry shapes.
//!
//! Static obstacles are discs, (rotated) boxes and convex polygons, stored as parry2d-f64
//! shapes with their poses. The robot footprint ([`crate::Footprint`]) moves by translation
//! only, so the region it sweeps along a straight motion is convex (a capsule for a disc, the
//! convex hull of the two end footprints for a polygon) and one parry intersection test per
//! static obstacle decides a whole motion exactly ([`World::motion_is_free`]).

use crate::error::{Result, SamplingError, finite, positive};
use crate::robot::Footprint;
use cpnav_conformal::Point2;
use parry2d_f64::math::{Pose, Vector};
use parry2d_f64::query;
use parry2d_f64::shape::{ConvexPolygon, SharedShape};

/// `[x, y]` as a parry vector.
pub(crate) fn vec2(p: Point2) -> Vector {
    Vector::new(p[0], p[1])
}

/// Euclidean distance of two points.
pub fn distance(a: Point2, b: Point2) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// `a + s (b - a)`.
pub fn lerp(a: Point2, b: Point2, s: f64) -> Point2 {
    [a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])]
}

/// Distance from `q` to the segment `[a, b]`.
pub fn point_segment_distance(q: Point2, a: Point2, b: Point2) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let s = if len2 > 0.0 {
        (((q[0] - a[0]) * dx + (q[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    distance(q, [a[0] + s * dx, a[1] + s * dy])
}

/// An axis-aligned rectangle `[min, max]`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Bounds {
    /// Lower-left corner.
    pub min: Point2,
    /// Upper-right corner.
    pub max: Point2,
}

impl Bounds {
    /// Validates `min < max` (finite) on both axes.
    ///
    /// # Errors
    /// [`SamplingError::BadParameter`] otherwise.
    pub fn new(min: Point2, max: Point2) -> Result<Self> {
        for (i, axis) in ["x", "y"].iter().enumerate() {
            finite(&format!("bounds.min.{axis}"), min[i])?;
            finite(&format!("bounds.max.{axis}"), max[i])?;
            if min[i] >= max[i] {
                return Err(SamplingError::bad(
                    format!("bounds.max.{axis}"),
                    max[i],
                    format!("must be > bounds.min.{axis} = {}", min[i]),
                ));
            }
            // finite corners can be an infinite width apart ([-1e308, 1e308]): sampling in it
            // panicked in rand's range
            if !(max[i] - min[i]).is_finite() {
                return Err(SamplingError::bad(
                    format!("bounds.max.{axis}"),
                    max[i],
                    format!(
                        "is too far from bounds.min.{axis} = {} for a finite width",
                        min[i]
                    ),
                ));
            }
        }
        Ok(Self { min, max })
    }

    /// Whether `p` lies in the closed rectangle.
    pub fn contains(&self, p: Point2) -> bool {
        p[0] >= self.min[0] && p[0] <= self.max[0] && p[1] >= self.min[1] && p[1] <= self.max[1]
    }

    /// Width and height.
    pub fn size(&self) -> [f64; 2] {
        [self.max[0] - self.min[0], self.max[1] - self.min[1]]
    }
}

/// A static obstacle as written in a scenario.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(tag = "shape", rename_all = "kebab-case")]
pub enum StaticShape {
    /// A disc.
    Disc {
        /// Centre.
        center: Point2,
        /// Radius (> 0).
        radius: f64,
    },
    /// A box, rotated by `angle` radians about its centre.
    Box {
        /// Centre.
        center: Point2,
        /// Half width and half height (> 0).
        half_extents: [f64; 2],
        /// Rotation in radians (counter-clockwise).
        angle: f64,
    },
    /// A convex polygon (vertices in any order; they must all be hull vertices).
    Polygon {
        /// The vertices.
        points: Vec<Point2>,
    },
}

impl StaticShape {
    /// The parry shape and its pose.
    ///
    /// # Errors
    /// [`SamplingError::BadParameter`] for non-finite or non-positive sizes,
    /// [`SamplingError::BadShape`] for a degenerate or non-convex polygon.
    pub fn to_parry(&self, name: &str) -> Result<(SharedShape, Pose)> {
        match self {
            StaticShape::Disc { center, radius } => {
                finite(&format!("{name}.center"), center[0] + center[1])?;
                positive(&format!("{name}.radius"), *radius)?;
                Ok((
                    SharedShape::ball(*radius),
                    Pose::translation(center[0], center[1]),
                ))
            }
            StaticShape::Box {
                center,
                half_extents,
                angle,
            } => {
                finite(&format!("{name}.center"), center[0] + center[1])?;
                positive(&format!("{name}.half_extents"), half_extents[0])?;
                positive(&format!("{name}.half_extents"), half_extents[1])?;
                finite(&format!("{name}.angle"), *angle)?;
                Ok((
                    SharedShape::cuboid(half_extents[0], half_extents[1]),
                    Pose::new(vec2(*center), *angle),
                ))
            }
            StaticShape::Polygon { points } => {
                let poly = convex_polygon(name, points)?;
                Ok((SharedShape::new(poly), Pose::identity()))
            }
        }
    }
}

/// A convex polygon from its vertices.
///
/// # Errors
/// [`SamplingError::BadShape`] when fewer than 3 finite points are given, when the points
/// have no area, or when some point is not a vertex of their convex hull (not convex).
pub fn convex_polygon(name: &str, points: &[Point2]) -> Result<ConvexPolygon> {
    if points.len() < 3
        || points
            .iter()
            .any(|p| !(p[0].is_finite() && p[1].is_finite()))
    {
        return Err(SamplingError::BadShape {
            name: name.into(),
            reason: "a polygon needs at least 3 points with finite coordinates".into(),
        });
    }
    // parry's hull asserts (panics) when every point is the same one; refuse points that
    // span no area here: the widest triangle on the point farthest from the first
    let (p0, span) = (points[0], |a: Point2, b: Point2| (b[0] - a[0], b[1] - a[1]));
    let far = points
        .iter()
        .copied()
        .max_by(|&a, &b| distance(p0, a).total_cmp(&distance(p0, b)))
        .unwrap_or(p0);
    let (fx, fy) = span(p0, far);
    let widest = points
        .iter()
        .map(|&q| {
            let (qx, qy) = span(p0, q);
            (fx * qy - fy * qx).abs()
        })
        .fold(0.0, f64::max);
    if !(widest > 0.0 && widest.is_finite()) {
        return Err(SamplingError::BadShape {
            name: name.into(),
            reason: "the points have no area".into(),
        });
    }
    let pts: Vec<Vector> = points.iter().map(|&p| vec2(p)).collect();
    let poly = ConvexPolygon::from_convex_hull(&pts).ok_or_else(|| SamplingError::BadShape {
        name: name.into(),
        reason: "the points have no area".into(),
    })?;
    if poly.points().len() != points.len() {
        return Err(SamplingError::BadShape {
            name: name.into(),
            reason: format!(
                "not convex or repeated points: {} of {} points are hull vertices",
                poly.points().len(),
                points.len()
            ),
        });
    }
    Ok(poly)
}

/// One static obstacle: what the scenario said and the parry shape built from it.
#[derive(Debug, Clone)]
pub struct StaticObstacle {
    /// The description.
    pub spec: StaticShape,
    /// The parry shape.
    pub shape: SharedShape,
    /// Its pose.
    pub pose: Pose,
}

/// Bounds and static obstacles.
#[derive(Debug, Clone)]
pub struct World {
    bounds: Bounds,
    statics: Vec<StaticObstacle>,
}

impl World {
    /// Builds the world; static obstacle `i` is named `statics[i]` in errors.
    ///
    /// # Errors
    /// Bad shapes (see [`StaticShape::to_parry`]).
    ///
    /// # Example
    /// ```
    /// use cpnav_sampling::{Bounds, Footprint, StaticShape, World};
    /// let world = World::new(
    ///     Bounds::new([0.0, 0.0], [10.0, 10.0])?,
    ///     vec![StaticShape::Disc { center: [5.0, 5.0], radius: 1.0 }],
    /// )?;
    /// let robot = Footprint::disc(0.5)?;
    /// assert!(world.motion_is_free(&robot, [1.0, 5.0], [3.4, 5.0]));
    /// assert!(!world.motion_is_free(&robot, [1.0, 5.0], [9.0, 5.0])); // through the disc
    /// assert!(!world.motion_is_free(&robot, [1.0, 5.0], [1.0, 9.8])); // leaves the bounds
    /// # Ok::<(), cpnav_sampling::SamplingError>(())
    /// ```
    pub fn new(bounds: Bounds, statics: Vec<StaticShape>) -> Result<Self> {
        // the fields are public: a literal skips `Bounds::new`'s checks, which sampling needs
        let bounds = Bounds::new(bounds.min, bounds.max)?;
        let statics = statics
            .into_iter()
            .enumerate()
            .map(|(i, spec)| {
                let (shape, pose) = spec.to_parry(&format!("statics[{i}]"))?;
                Ok(StaticObstacle { spec, shape, pose })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Self { bounds, statics })
    }

    /// The bounds.
    pub fn bounds(&self) -> &Bounds {
        &self.bounds
    }

    /// The static obstacles.
    pub fn statics(&self) -> &[StaticObstacle] {
        &self.statics
    }

    /// Whether the footprint placed at `p` lies inside the bounds.
    pub fn footprint_in_bounds(&self, robot: &Footprint, p: Point2) -> bool {
        let (lo, hi) = robot.local_extents();
        self.bounds.contains([p[0] + lo[0], p[1] + lo[1]])
            && self.bounds.contains([p[0] + hi[0], p[1] + hi[1]])
    }

    /// Whether the footprint at `p` is inside the bounds and touches no static obstacle.
    pub fn placement_is_free(&self, robot: &Footprint, p: Point2) -> bool {
        self.motion_is_free(robot, p, p)
    }

    /// Whether translating the footprint from `a` to `b` along the straight line stays inside
    /// the bounds and touches no static obstacle. Exact: the swept region is convex.
    pub fn motion_is_free(&self, robot: &Footprint, a: Point2, b: Point2) -> bool {
        // bounds and footprint are convex: both ends inside means the whole sweep is inside
        if !(self.footprint_in_bounds(robot, a) && self.footprint_in_bounds(robot, b)) {
            return false;
        }
        if self.statics.is_empty() {
            return true;
        }
        let swept = robot.swept(a, b);
        self.statics.iter().all(|s| {
            // an unsupported pair counts as a collision (never accept what we cannot check)
            !query::intersection_test(&Pose::identity(), swept.as_ref(), &s.pose, s.shape.as_ref())
                .map(|r| r.intersecting)
                .unwrap_or(true)
        })
    }

    /// Distance from the footprint at `p` to the nearest static obstacle (`+inf` with none,
    /// 0 when touching or overlapping).
    pub fn static_clearance(&self, robot: &Footprint, p: Point2) -> f64 {
        let (shape, pose) = robot.placed(p);
        self.statics
            .iter()
            .map(|s| {
                query::distance(&pose, shape.as_ref(), &s.pose, s.shape.as_ref())
                    .map(|d| d.distance)
                    .unwrap_or(0.0)
            })
            .fold(f64::INFINITY, f64::min)
    }
}
