//! Grid scenes (paper Sec. 4.1, Fig. 1): the map, the predicted obstacle discs inflated by the
//! conformal radius of the frame's horizon, the plan so far and the robot.
//!
//! ```text
//! inflated radius of obstacle i at frame t = radius_i + C_max(t,1)^{(1 - a)} + robot radius
//! ```
//! with `C` the split-conformal quantile of the problem's calibration scores at miscoverage
//! `a` (the figure's `inflation`); the uninflated disc is drawn on top. Where the quantile is
//! infinite (too few calibration scores for the level), the region is the whole plane: the
//! panel is shaded and its caption says "unbounded".

use crate::shapes::disc;
use crate::{Format, VizError, draw_err};
use cpnav_conformal::Miscoverage;
use cpnav_discrete::{PathReport, Problem};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Draws the plan at the steps `frames` (each clamped to the plan), one panel per frame, in a
/// grid of two columns, to PNG or SVG by the extension of `path`.
///
/// # Arguments
/// - `problem`, `report`: the problem and the plan's exact evaluation (`PlanOutput::report`).
/// - `inflation`: the miscoverage whose quantile inflates each obstacle (0.05: the 95% disc).
/// - `frames`: the steps shown.
///
/// # Errors
/// [`VizError::Format`] for another extension, [`VizError::Empty`] for an empty plan or no
/// frame, [`VizError::Draw`] for backend failures.
pub fn grid_frames(
    problem: &Problem,
    report: &PathReport,
    inflation: Miscoverage,
    frames: &[usize],
    path: impl AsRef<Path>,
) -> Result<(), VizError> {
    let path = path.as_ref();
    let format = Format::of(path)?;
    if report.steps.is_empty() || frames.is_empty() {
        return Err(VizError::Empty(
            "a grid plan with no step or no frame".into(),
        ));
    }
    crate::check_panels(frames.len())?;
    crate::fonts(path)?;
    let cols = frames.len().min(2);
    let rows = frames.len().div_ceil(cols);
    let size = (600 * cols as u32, 600 * rows as u32);
    let panels = Panels {
        problem,
        report,
        inflation,
        frames,
        rows,
        cols,
    };
    match format {
        Format::Png => panels.draw(BitMapBackend::new(path, size).into_drawing_area()),
        Format::Svg => panels.draw(SVGBackend::new(path, size).into_drawing_area()),
    }
    .map_err(draw_err(path))
}

/// The frames of [`grid_frames`], laid out `rows x cols`.
struct Panels<'a> {
    problem: &'a Problem,
    report: &'a PathReport,
    inflation: Miscoverage,
    frames: &'a [usize],
    rows: usize,
    cols: usize,
}

impl Panels<'_> {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        for (area, &t) in root
            .split_evenly((self.rows, self.cols))
            .iter()
            .zip(self.frames)
        {
            draw_scene(area, self.problem, self.report, self.inflation, t)?;
        }
        root.present().map_err(|e| e.to_string())
    }
}

/// Writes the whole plan as an animated GIF, one frame per step `t = 0..=k` (`delay_ms` per
/// frame), and returns the number of frames.
///
/// # Errors
/// [`VizError::Empty`] for an empty plan, [`VizError::Draw`] for backend failures.
pub fn grid_animation(
    problem: &Problem,
    report: &PathReport,
    inflation: Miscoverage,
    delay_ms: u32,
    path: impl AsRef<Path>,
) -> Result<usize, VizError> {
    let path = path.as_ref();
    if report.steps.is_empty() {
        return Err(VizError::Empty("a grid plan with no step".into()));
    }
    crate::fonts(path)?;
    let run = || -> Result<usize, String> {
        let root = BitMapBackend::gif(path, (480, 480), delay_ms)
            .map_err(|e| e.to_string())?
            .into_drawing_area();
        for t in 0..report.steps.len() {
            root.fill(&WHITE).map_err(|e| e.to_string())?;
            draw_scene(&root, problem, report, inflation, t)?;
            root.present().map_err(|e| e.to_string())?;
        }
        Ok(report.steps.len())
    };
    run().map_err(draw_err(path))
}

/// One panel: the map, the inflated obstacles at `t`, the plan up to `t`, the robot.
fn draw_scene<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    problem: &Problem,
    report: &PathReport,
    inflation: Miscoverage,
    t: usize,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    let k = report.steps.len() - 1;
    let t = t.min(k);
    let (w, h) = (problem.grid.width() as f64, problem.grid.height() as f64);
    // An unbounded quantile (too few calibration scores for the level) covers the whole
    // plane: the panel is shaded and says so, instead of drawing a disc of no inflation.
    let q = problem.scores.quantile(t.max(1), inflation).finite();
    let mut chart = ChartBuilder::on(area)
        .caption(
            format!(
                "CP-SIPP, t = {t} of {k}, {:.0}% discs{}",
                100.0 * inflation.confidence(),
                if q.is_some() { "" } else { " unbounded" }
            ),
            ("sans-serif", 20),
        )
        .margin(8)
        .build_cartesian_2d(-0.5..w - 0.5, h - 0.5..-0.5)
        .map_err(e)?;
    chart
        .draw_series(
            (0..problem.grid.len())
                .filter(|&c| !problem.grid.cell_passable(c))
                .map(|c| {
                    let (x, y) = problem.grid.coords(c);
                    let (x, y) = (x as f64, y as f64);
                    Rectangle::new([(x - 0.5, y - 0.5), (x + 0.5, y + 0.5)], BLACK.filled())
                }),
        )
        .map_err(e)?;
    if q.is_none() {
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(-0.5, -0.5), (w - 0.5, h - 0.5)],
                RED.mix(0.25).filled(),
            )))
            .map_err(e)?;
    }
    for o in &problem.obstacles {
        let p = o.position(t);
        if let Some(q) = q {
            // a disc reaching past the map's farthest corner covers the map as one that just
            // reaches it does; the backend fills a polygon's whole pixel span, which for
            // scores of 1e9 cells took seconds a frame (and overflowed its i32 pixels at 1e8)
            let reach = [
                (-0.5, -0.5),
                (w - 0.5, -0.5),
                (-0.5, h - 0.5),
                (w - 0.5, h - 0.5),
            ]
            .iter()
            .map(|&(x, y)| (x - p[0]).hypot(y - p[1]))
            .fold(0.0, f64::max);
            let r = (o.radius + q + problem.robot_radius).min(reach + 1.0);
            chart
                .draw_series(std::iter::once(Polygon::new(
                    disc(p, r),
                    RED.mix(0.25).filled(),
                )))
                .map_err(e)?;
        }
        chart
            .draw_series(std::iter::once(Polygon::new(
                disc(p, o.radius),
                RED.mix(0.9).filled(),
            )))
            .map_err(e)?;
    }
    let so_far: Vec<(f64, f64)> = report.steps[..=t]
        .iter()
        .map(|s| (s.x as f64, s.y as f64))
        .collect();
    chart
        .draw_series(std::iter::once(PathElement::new(
            so_far,
            BLUE.stroke_width(3),
        )))
        .map_err(e)?;
    let goal = [problem.goal.0 as f64, problem.goal.1 as f64];
    chart
        .draw_series(std::iter::once(PathElement::new(
            {
                let mut g = disc(goal, 0.6);
                g.push(g[0]);
                g
            },
            GREEN.stroke_width(2),
        )))
        .map_err(e)?;
    let s = &report.steps[t];
    chart
        .draw_series(std::iter::once(Polygon::new(
            disc([s.x as f64, s.y as f64], 0.45),
            BLUE.filled(),
        )))
        .map_err(e)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use cpnav_conformal::ConfidenceForm;
    use cpnav_discrete::{Planner, parse_scenario, plan};

    const SCENE: &str = r#"
[map]
rows = ["........", "........", "........", "........"]
connectivity = 8
[robot]
start = [0, 0]
goal = [7, 3]
[time]
horizon = 30
[conformal]
scores = [[0.1], [0.2], [0.3], [0.4], [0.5], [0.6], [0.7], [0.8], [0.9]]
confidence_levels = [0.8]
min_confidence = 0.8
[[obstacles]]
radius = 0.3
path = [[4.0, 3.0], [4.0, 2.0], [4.0, 1.0], [4.0, 0.0]]
"#;

    /// The SVG of one panel at `t = 0`, its obstacle inflated at miscoverage `a`.
    fn panel(a: f64) -> String {
        panel_of(SCENE, a)
    }

    /// The panel of `scene`, with the plan of [`SCENE`] (a scene whose discs cover the map
    /// has none).
    fn panel_of(scene: &str, a: f64) -> String {
        let parse =
            |s| parse_scenario(s, "t.toml", ".", ConfidenceForm::FiniteSample).expect("valid");
        let problem = parse(scene);
        let report = plan(&parse(SCENE), Planner::CpSipp)
            .expect("plans")
            .report
            .expect("a plan");
        let mut svg = String::new();
        crate::fonts(std::path::Path::new("panel.svg")).expect("the embedded font");
        {
            let root = SVGBackend::with_string(&mut svg, (300, 300)).into_drawing_area();
            root.fill(&WHITE).expect("fill");
            let a = Miscoverage::new(a).expect("valid");
            draw_scene(&root, &problem, &report, a, 0).expect("drawn");
            root.present().expect("present");
        }
        svg
    }

    #[test]
    fn an_unbounded_quantile_shades_the_panel_and_says_so() {
        // 9 scores: the 0.8 quantile is the 8th (finite), the 0.95 one would be the 10th
        let finite = panel(0.2);
        let unbounded = panel(0.05);
        assert!(!finite.contains("unbounded"), "{finite}");
        assert!(unbounded.contains("95% discs unbounded"));
        // the shaded panel is one more filled rectangle; the inflated disc is one fewer polygon
        let count = |s: &str, what: &str| s.matches(what).count();
        assert_eq!(count(&unbounded, "<rect"), count(&finite, "<rect") + 1);
        assert_eq!(
            count(&unbounded, "<polygon"),
            count(&finite, "<polygon") - 1
        );
    }

    #[test]
    fn a_figure_of_more_panels_than_the_cap_is_refused_before_its_file() {
        // the image is allocated whole: 20,000 frames overflowed its size
        let parse =
            |s| parse_scenario(s, "t.toml", ".", ConfidenceForm::FiniteSample).expect("valid");
        let problem = parse(SCENE);
        let report = plan(&problem, Planner::CpSipp)
            .expect("plans")
            .report
            .expect("a plan");
        let dir = tempfile::tempdir().expect("temp dir");
        let file = dir.path().join("f.svg");
        let a = Miscoverage::new(0.2).expect("valid");
        let frames = vec![0; crate::MAX_PANELS + 1];
        let e = grid_frames(&problem, &report, a, &frames, &file).expect_err("refused");
        assert!(matches!(e, VizError::Input(_)), "{e}");
        assert!(!file.exists());
        grid_frames(&problem, &report, a, &frames[..2], &file).expect("drawn");
    }

    #[test]
    fn a_disc_far_wider_than_the_map_is_drawn_to_its_farthest_corner() {
        // scores of 1e9 cells: the disc covers the map; drawn at full size it took seconds
        // a frame in PNG (and overflowed plotters' i32 pixels at about 1e8)
        let huge = SCENE.replace(
            "[[0.1], [0.2], [0.3], [0.4], [0.5], [0.6], [0.7], [0.8], [0.9]]",
            "[[1e9], [1e9], [1e9], [1e9], [1e9], [1e9], [1e9], [1e9], [1e9]]",
        );
        assert_ne!(huge, SCENE);
        let svg = panel_of(&huge, 0.2);
        let polygon = svg.split("<polygon").nth(1).expect("the inflated disc");
        let points = polygon.split("points=\"").nth(1).expect("points");
        let points = points.split('"').next().expect("points");
        for xy in points.split_whitespace() {
            let (x, y) = xy.split_once(',').expect("x,y");
            let (x, y): (f64, f64) = (x.parse().expect("x"), y.parse().expect("y"));
            // a 300-pixel panel: the disc's outline within a few panel widths, not 1e9 cells
            assert!(x.abs() < 3000.0 && y.abs() < 3000.0, "{x}, {y}");
        }
    }
}
