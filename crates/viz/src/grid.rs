//! Grid scenes (paper Sec. 4.1, Fig. 1): the map, the predicted obstacle discs inflated by the
//! conformal radius of the frame's horizon, the plan so far and the robot.
//!
//! ```text
//! inflated radius of obstacle i at frame t = radius_i + C_max(t,1)^{(1 - a)}
//! ```
//! with `C` the split-conformal quantile of the problem's calibration scores at miscoverage
//! `a` (the figure's `inflation`); the uninflated disc is drawn on top.

use crate::shapes::disc;
use crate::{Format, VizError, draw_err};
use cpnav_conformal::{Miscoverage, Quantile};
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
    let mut chart = ChartBuilder::on(area)
        .caption(
            format!(
                "CP-SIPP, t = {t} of {k}, {:.0}% discs",
                100.0 * inflation.confidence()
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
    let q = match problem.scores.quantile(t.max(1), inflation) {
        Quantile::Finite(q) => q,
        Quantile::Infinite => 0.0,
    };
    for o in &problem.obstacles {
        let p = o.position(t);
        chart
            .draw_series(std::iter::once(Polygon::new(
                disc(p, o.radius + q + problem.robot_radius),
                RED.mix(0.25).filled(),
            )))
            .map_err(e)?;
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
