//! Outlines shared by the figures: discs and the static shapes of `cpnav-sampling`.

use cpnav_sampling::StaticShape;

/// Sides of the polygon that stands for a disc.
pub(crate) const DISC_SIDES: usize = 48;

/// A disc of centre `c` and radius `r` as a closed polygon of [`DISC_SIDES`] points.
pub(crate) fn disc(c: [f64; 2], r: f64) -> Vec<(f64, f64)> {
    (0..DISC_SIDES)
        .map(|i| {
            let a = std::f64::consts::TAU * i as f64 / DISC_SIDES as f64;
            (c[0] + r * a.cos(), c[1] + r * a.sin())
        })
        .collect()
}

/// The outline of a static obstacle (a disc as a polygon, a rotated box, a convex polygon).
pub(crate) fn static_outline(s: &StaticShape) -> Vec<(f64, f64)> {
    match s {
        StaticShape::Disc { center, radius } => disc(*center, *radius),
        StaticShape::Box {
            center,
            half_extents,
            angle,
        } => {
            let (sa, ca) = angle.sin_cos();
            [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                .iter()
                .map(|(sx, sy)| {
                    let (x, y) = (sx * half_extents[0], sy * half_extents[1]);
                    (center[0] + ca * x - sa * y, center[1] + sa * x + ca * y)
                })
                .collect()
        }
        StaticShape::Polygon { points } => points.iter().map(|p| (p[0], p[1])).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn disc_points_lie_on_the_circle() {
        for (x, y) in disc([1.0, -2.0], 0.5) {
            assert!(((x - 1.0).hypot(y + 2.0) - 0.5).abs() < 1e-12);
        }
    }

    #[test]
    fn box_outline_is_rotated_about_its_centre() {
        let b = StaticShape::Box {
            center: [1.0, 1.0],
            half_extents: [2.0, 1.0],
            angle: std::f64::consts::FRAC_PI_2,
        };
        let pts = static_outline(&b);
        // the corner (-2, -1) rotated by 90 degrees is (1, -2), plus the centre (2, -1)
        assert!((pts[0].0 - 2.0).abs() < 1e-12 && (pts[0].1 + 1.0).abs() < 1e-12);
    }
}
