//! Animations of a robot crossing a crowd: one GIF frame per step with the true pedestrians,
//! their forecasts, the conformal discs, the robot, its trail and its plan.
//!
//! The drawing takes plain data ([`CrowdFrame`]), so any closed loop can be drawn (the crowd
//! runs of `cpnav-crowd` are turned into frames by `cargo xtask crowd`).
//!
//! ```text
//! grey disc     a pedestrian's true position (radius 1/sqrt 2)
//! blue line     its forecast over the horizon
//! red rings     its forecast inflated by radius + conformal radius at a few horizons
//! green line    the robot's plan;  black line: its trail;  robot disc: red in a collision
//! ```

use crate::{PALETTE, VizError};
use cpnav_conformal::Point2;
use plotters::prelude::*;
use std::path::Path;

/// One pedestrian in a frame.
#[derive(Debug, Clone, PartialEq)]
pub struct CrowdPedestrian {
    /// True position now.
    pub position: Point2,
    /// Forecast at horizons `1..=H` (may be empty).
    pub forecast: Vec<Point2>,
    /// Its rings' radii are these times the frame's, `[h - 1]` (empty: 1; a first-seen
    /// pedestrian's under the crowd's normalized score).
    pub ring_scale: Vec<f64>,
}

/// One animation frame.
#[derive(Debug, Clone, PartialEq)]
pub struct CrowdFrame {
    /// The caption (step, planner, guarantee, ...).
    pub caption: String,
    /// The robot's position.
    pub robot: Point2,
    /// Its heading (rad), if it has one.
    pub heading: Option<f64>,
    /// Whether the robot is in collision now.
    pub collision: bool,
    /// The pedestrians present.
    pub pedestrians: Vec<CrowdPedestrian>,
    /// Conformal radius per horizon, `[h - 1]` (empty in the warm-up); non-finite ones are
    /// not drawn. `cargo xtask crowd` passes the radii the step planned with (`used`).
    pub radii: Vec<f64>,
    /// The plan's positions now and ahead.
    pub plan: Vec<Point2>,
    /// The robot's positions so far.
    pub trail: Vec<Point2>,
}

/// The fixed parts of an animation.
#[derive(Debug, Clone, PartialEq)]
pub struct CrowdScene {
    /// Lower-left corner of the view (m).
    pub min: Point2,
    /// Upper-right corner of the view (m).
    pub max: Point2,
    /// The robot's radius (m).
    pub robot_radius: f64,
    /// The pedestrians' radius (m).
    pub pedestrian_radius: f64,
    /// The goal.
    pub goal: Point2,
    /// The goal tolerance (m).
    pub goal_radius: f64,
    /// Horizons whose conformal discs are drawn (1-based).
    pub ring_horizons: Vec<usize>,
}

fn draw_err(file: &Path) -> impl Fn(String) -> VizError + '_ {
    move |message| VizError::Draw {
        file: file.display().to_string(),
        message,
    }
}

fn circle(c: Point2, r: f64) -> Vec<(f64, f64)> {
    (0..=40)
        .map(|i| {
            let a = std::f64::consts::TAU * i as f64 / 40.0;
            (c[0] + r * a.cos(), c[1] + r * a.sin())
        })
        .collect()
}

/// Writes an animated GIF, one frame per [`CrowdFrame`], `delay_ms` apart, about `width`
/// pixels wide (the height follows the view's aspect).
///
/// # Errors
/// [`VizError::Empty`] without frames or with an empty view; [`VizError::Draw`] for backend
/// failures.
pub fn crowd_animation(
    scene: &CrowdScene,
    frames: &[CrowdFrame],
    path: impl AsRef<Path>,
    width: u32,
    delay_ms: u32,
) -> Result<(), VizError> {
    let path = path.as_ref();
    let (w, h) = (scene.max[0] - scene.min[0], scene.max[1] - scene.min[1]);
    // an infinite view passes `w > 0` and spun plotters' tick loop forever
    if frames.is_empty() || !(w > 0.0 && h > 0.0 && w.is_finite() && h.is_finite()) {
        return Err(VizError::Empty(
            "a crowd animation needs frames and a finite view of positive size".into(),
        ));
    }
    if !(1..=crate::MAX_ANIMATION_WIDTH).contains(&width) {
        return Err(VizError::Input(format!(
            "width {width}: must be in 1..={} pixels",
            crate::MAX_ANIMATION_WIDTH
        )));
    }
    let height = ((width as f64) * h / w).round().clamp(100.0, 2000.0) as u32 + 40;
    crate::fonts(path)?;
    let root = BitMapBackend::gif(path, (width, height), delay_ms)
        .map_err(|e| draw_err(path)(e.to_string()))?
        .into_drawing_area();
    for f in frames {
        draw_frame(&root, scene, f).map_err(draw_err(path))?;
    }
    Ok(())
}

fn draw_frame<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    scene: &CrowdScene,
    f: &CrowdFrame,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    root.fill(&WHITE).map_err(e)?;
    let mut chart = ChartBuilder::on(root)
        .caption(&f.caption, ("sans-serif", 16))
        .margin(6)
        .x_label_area_size(22)
        .y_label_area_size(28)
        .build_cartesian_2d(scene.min[0]..scene.max[0], scene.min[1]..scene.max[1])
        .map_err(e)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .label_style(("sans-serif", 11))
        .draw()
        .map_err(e)?;
    let ring = RGBColor(213, 94, 0);
    let blue = PALETTE[0];
    let green = PALETTE[2];
    // goal
    chart
        .draw_series(std::iter::once(Polygon::new(
            circle(scene.goal, scene.goal_radius),
            green.mix(0.25).filled(),
        )))
        .map_err(e)?;
    for p in &f.pedestrians {
        for &k in &scene.ring_horizons {
            // horizon 0 has no ring (k - 1 underflowed)
            let Some(i) = k.checked_sub(1) else {
                continue;
            };
            let (Some(c), Some(&r)) = (p.forecast.get(i), f.radii.get(i)) else {
                continue;
            };
            let r = r * p.ring_scale.get(i).copied().unwrap_or(1.0);
            // an unbounded region has no ring; a ring wider than the view is drawn at four
            // view diagonals (1e9 m overflowed plotters' pixel arithmetic)
            if !r.is_finite() {
                continue;
            }
            let view = (scene.max[0] - scene.min[0]).hypot(scene.max[1] - scene.min[1]);
            let r = r.min(4.0 * view);
            chart
                .draw_series(std::iter::once(PathElement::new(
                    circle(*c, r + scene.pedestrian_radius),
                    ring.mix(0.35),
                )))
                .map_err(e)?;
        }
        if !p.forecast.is_empty() {
            let line: Vec<(f64, f64)> = std::iter::once(p.position)
                .chain(p.forecast.iter().copied())
                .map(|q| (q[0], q[1]))
                .collect();
            chart
                .draw_series(std::iter::once(PathElement::new(line, blue.mix(0.7))))
                .map_err(e)?;
        }
        chart
            .draw_series(std::iter::once(Polygon::new(
                circle(p.position, scene.pedestrian_radius),
                RGBColor(120, 120, 120).mix(0.6).filled(),
            )))
            .map_err(e)?;
    }
    if f.trail.len() > 1 {
        chart
            .draw_series(std::iter::once(PathElement::new(
                f.trail.iter().map(|q| (q[0], q[1])).collect::<Vec<_>>(),
                BLACK.stroke_width(1),
            )))
            .map_err(e)?;
    }
    if f.plan.len() > 1 {
        chart
            .draw_series(std::iter::once(PathElement::new(
                f.plan.iter().map(|q| (q[0], q[1])).collect::<Vec<_>>(),
                green.stroke_width(2),
            )))
            .map_err(e)?;
    }
    let body = if f.collision { RED } else { PALETTE[6] };
    chart
        .draw_series(std::iter::once(Polygon::new(
            circle(f.robot, scene.robot_radius),
            body.mix(0.8).filled(),
        )))
        .map_err(e)?;
    if let Some(th) = f.heading {
        let tip = (
            f.robot[0] + 1.5 * scene.robot_radius * th.cos(),
            f.robot[1] + 1.5 * scene.robot_radius * th.sin(),
        );
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(f.robot[0], f.robot[1]), tip],
                WHITE.stroke_width(2),
            )))
            .map_err(e)?;
    }
    root.present().map_err(e)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_an_animated_gif_and_refuses_an_empty_one() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("crowd.gif");
        let scene = CrowdScene {
            min: [0.0, 0.0],
            max: [10.0, 6.0],
            robot_radius: 0.4,
            pedestrian_radius: std::f64::consts::FRAC_1_SQRT_2,
            goal: [9.0, 3.0],
            goal_radius: 0.6,
            ring_horizons: vec![1, 6, 12],
        };
        let frames: Vec<CrowdFrame> = (0..3)
            .map(|t| CrowdFrame {
                caption: format!("t = {t}"),
                robot: [1.0 + t as f64, 3.0],
                heading: Some(0.0),
                collision: t == 2,
                pedestrians: vec![CrowdPedestrian {
                    position: [5.0, 1.0 + t as f64],
                    forecast: (1..=12)
                        .map(|h| [5.0, 1.0 + (t + h) as f64 * 0.3])
                        .collect(),
                    ring_scale: Vec::new(),
                }],
                radii: vec![0.3; 12],
                plan: vec![[1.0 + t as f64, 3.0], [2.0 + t as f64, 3.0]],
                trail: (0..=t).map(|s| [1.0 + s as f64, 3.0]).collect(),
            })
            .collect();
        crowd_animation(&scene, &frames, &path, 400, 200).expect("drawn");
        let bytes = std::fs::read(&path).expect("written");
        assert_eq!(&bytes[..3], b"GIF");
        assert!(crowd_animation(&scene, &[], &path, 400, 200).is_err());
        // an infinite view is refused, not a hang in the tick loop
        for max in [[f64::INFINITY, 6.0], [10.0, f64::INFINITY], [f64::NAN, 6.0]] {
            let wide = CrowdScene {
                max,
                ..scene.clone()
            };
            let e = crowd_animation(&wide, &frames, &path, 400, 200).expect_err("refused");
            assert!(matches!(e, VizError::Empty(_)), "{max:?}: {e}");
        }
        // a width past 16 bits was cut by the GIF writer, which then panicked
        for width in [0, 70_000] {
            let e = crowd_animation(&scene, &frames, &path, width, 200).expect_err("refused");
            assert!(matches!(e, VizError::Input(_)), "{width}: {e}");
        }
        // a ring at horizon 0 (k - 1 underflowed) and one of 1e12 m are drawn or skipped
        let odd = CrowdScene {
            ring_horizons: vec![0, 1],
            ..scene.clone()
        };
        let mut huge = frames.clone();
        huge[0].radii = vec![1e12; 12];
        crowd_animation(&odd, &huge, &path, 400, 200).expect("drawn");
        // an infinite radius draws no ring (capping it first drew one four views wide)
        let svg_of = |f: &CrowdFrame| {
            let mut svg = String::new();
            crate::fonts(std::path::Path::new("frame.svg")).expect("the embedded font");
            {
                let root = SVGBackend::with_string(&mut svg, (400, 300)).into_drawing_area();
                draw_frame(&root, &scene, f).expect("drawn");
            }
            svg
        };
        let rings = |radius: f64| {
            let mut f = frames[0].clone();
            f.radii = vec![radius; 12];
            svg_of(&f).matches("<polyline").count()
        };
        assert_eq!(rings(0.3), rings(f64::INFINITY) + 3);
        // a pedestrian's ring scale multiplies its rings' radii; a scale of 1 is no scale
        let scaled = |scale: Vec<f64>| {
            let mut f = frames[0].clone();
            f.pedestrians[0].ring_scale = scale;
            svg_of(&f)
        };
        assert_eq!(scaled(vec![1.0; 12]), scaled(Vec::new()));
        assert_ne!(scaled(vec![3.0; 12]), scaled(Vec::new()));
        let mut wide = frames[0].clone();
        wide.radii = vec![0.9; 12];
        assert_eq!(scaled(vec![3.0; 12]), svg_of(&wide));
    }
}
