//! ACP-RRT figures (paper Sec. 4.2): the tree, the plan and the conformal regions at chosen
//! steps of a closed-loop run, and the confidence along runs of ACP-RRT and the baseline.
//!
//! The conformal region of obstacle `i` at horizon `k` is the disc of radius
//! `radius_i + r_k` around its predicted centre, `r_k` the radius the step planned with
//! (`Snapshot::radii`); every 5th horizon is drawn, lightest far ahead.

use crate::shapes::{disc, static_outline};
use crate::{Format, VizError, draw_err};
use cpnav_sampling::{RunReport, Scenario};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Conformal regions wider than this are not drawn (an infinite or huge radius hides the scene).
const MAX_DRAWN_RADIUS: f64 = 20.0;

/// Draws the run `report` of `scenario` at the steps `steps` (each clamped to the run), one
/// panel per step in a row, and returns the steps shown. The run needs its snapshots
/// (`RunOptions { snapshots: true, .. }`).
///
/// # Errors
/// [`VizError::Format`] for an extension other than `.png`/`.svg`, [`VizError::Empty`] when the
/// run has no snapshot or no step is asked, [`VizError::Draw`] for backend failures.
pub fn rrt_frames(
    scenario: &Scenario,
    report: &RunReport,
    steps: &[i64],
    path: impl AsRef<Path>,
) -> Result<Vec<i64>, VizError> {
    let path = path.as_ref();
    let format = Format::of(path)?;
    if report.snapshots.is_empty() || steps.is_empty() {
        return Err(VizError::Empty(
            "an RRT run without snapshots (RunOptions::snapshots) or no step".into(),
        ));
    }
    crate::check_panels(steps.len())?;
    crate::fonts(path)?;
    let last = report.snapshots.len() as i64 - 1;
    let shown: Vec<i64> = steps.iter().map(|&t| t.clamp(0, last)).collect();
    let frames = Frames {
        scenario,
        report,
        steps: &shown,
    };
    let size = (500 * shown.len() as u32, 520);
    match format {
        Format::Png => frames.draw(BitMapBackend::new(path, size).into_drawing_area()),
        Format::Svg => frames.draw(SVGBackend::new(path, size).into_drawing_area()),
    }
    .map_err(draw_err(path))?;
    Ok(shown)
}

struct Frames<'a> {
    scenario: &'a Scenario,
    report: &'a RunReport,
    steps: &'a [i64],
}

impl Frames<'_> {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
        root.fill(&WHITE).map_err(e)?;
        let panels = root.split_evenly((1, self.steps.len()));
        for (panel, &t) in panels.iter().zip(self.steps) {
            self.panel(panel, t)?;
        }
        root.present().map_err(e)
    }

    fn panel<DB: DrawingBackend>(
        &self,
        panel: &DrawingArea<DB, Shift>,
        t: i64,
    ) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
        let (scenario, run) = (self.scenario, self.report);
        let b = *scenario.world.bounds();
        let snap = &run.snapshots[t as usize];
        let mode = run.log.get(t as usize).map(|s| s.mode);
        let mut chart = ChartBuilder::on(panel)
            .caption(
                format!(
                    "{} t = {t} ({})",
                    run.planner.name(),
                    mode.map_or("-".to_string(), |m| format!("{m:?}"))
                ),
                ("sans-serif", 20),
            )
            .margin(8)
            .x_label_area_size(25)
            .y_label_area_size(30)
            .build_cartesian_2d(b.min[0]..b.max[0], b.min[1]..b.max[1])
            .map_err(e)?;
        chart.configure_mesh().disable_mesh().draw().map_err(e)?;
        for s in scenario.world.statics() {
            chart
                .draw_series(std::iter::once(Polygon::new(
                    static_outline(&s.spec),
                    RGBColor(120, 120, 120).filled(),
                )))
                .map_err(e)?;
        }
        for (o, pred) in snap.predicted.iter().enumerate() {
            let own = snap.obstacle_radii.get(o).copied().unwrap_or(0.0);
            for k in (5..snap.radii.len() + 1).step_by(5).rev() {
                let r = own + snap.radii[k - 1];
                if r.is_finite() && r < MAX_DRAWN_RADIUS && k < pred.len() {
                    chart
                        .draw_series(std::iter::once(Polygon::new(
                            disc(pred[k], r),
                            RGBColor(240, 120, 120).mix(0.12).filled(),
                        )))
                        .map_err(e)?;
                }
            }
            chart
                .draw_series(
                    pred.iter()
                        .skip(1)
                        .map(|p| Circle::new((p[0], p[1]), 2, RGBColor(140, 0, 0).filled())),
                )
                .map_err(e)?;
            if let Some(&p0) = pred.first() {
                chart
                    .draw_series(std::iter::once(Polygon::new(
                        disc(p0, own),
                        RGBColor(140, 0, 0).filled(),
                    )))
                    .map_err(e)?;
            }
        }
        for n in &snap.nodes {
            if let Some(q) = n.parent.and_then(|p| snap.nodes.get(p)) {
                chart
                    .draw_series(LineSeries::new(
                        [(q.x[0], q.x[1]), (n.x[0], n.x[1])],
                        RGBColor(120, 160, 220).mix(0.5),
                    ))
                    .map_err(e)?;
            }
        }
        let planned: Vec<(f64, f64)> = snap
            .path
            .iter()
            .filter_map(|&i| snap.nodes.get(i))
            .map(|n| (n.x[0], n.x[1]))
            .collect();
        chart
            .draw_series(LineSeries::new(planned, GREEN.stroke_width(3)))
            .map_err(e)?;
        let done: Vec<(f64, f64)> = run
            .log
            .iter()
            .take(t as usize + 1)
            .map(|s| (s.position[0], s.position[1]))
            .collect();
        chart
            .draw_series(LineSeries::new(done, RGBColor(0, 100, 0).stroke_width(2)))
            .map_err(e)?;
        chart
            .draw_series(std::iter::once(Polygon::new(
                disc(snap.robot, scenario.robot.footprint.bounding_radius()),
                BLUE.filled(),
            )))
            .map_err(e)?;
        chart
            .draw_series(std::iter::once(PathElement::new(
                {
                    let mut g = disc(scenario.goal.center, scenario.goal.radius);
                    g.push(g[0]);
                    g
                },
                BLACK.stroke_width(2),
            )))
            .map_err(e)?;
        Ok(())
    }
}

/// Draws the confidence along each run, one panel per `(label, run)`: the average node
/// confidence of the planned path and the next-step confidence at every step, collisions as
/// red dots on the axis (paper Sec. 4.2, ACP-RRT vs the baseline RRT).
///
/// # Errors
/// [`VizError::Format`] for an extension other than `.png`/`.svg`, [`VizError::Empty`] for no
/// run, [`VizError::Draw`] for backend failures.
pub fn confidence_curves(
    runs: &[(&str, &RunReport)],
    path: impl AsRef<Path>,
) -> Result<(), VizError> {
    let path = path.as_ref();
    let format = Format::of(path)?;
    if runs.is_empty() {
        return Err(VizError::Empty("no run".into()));
    }
    crate::check_panels(runs.len())?;
    crate::fonts(path)?;
    let size = (600 * runs.len() as u32, 420);
    let curves = Curves { runs };
    match format {
        Format::Png => curves.draw(BitMapBackend::new(path, size).into_drawing_area()),
        Format::Svg => curves.draw(SVGBackend::new(path, size).into_drawing_area()),
    }
    .map_err(draw_err(path))
}

struct Curves<'a> {
    runs: &'a [(&'a str, &'a RunReport)],
}

impl Curves<'_> {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
        root.fill(&WHITE).map_err(e)?;
        let panels = root.split_evenly((1, self.runs.len()));
        for (panel, (name, report)) in panels.iter().zip(self.runs) {
            let steps = report.steps.max(1) as f64;
            let mut chart = ChartBuilder::on(panel)
                .caption(
                    format!("{name}: collisions {}", report.collisions),
                    ("sans-serif", 20),
                )
                .margin(8)
                .x_label_area_size(30)
                .y_label_area_size(40)
                .build_cartesian_2d(0.0..steps, 0.0..1.02)
                .map_err(e)?;
            chart
                .configure_mesh()
                .x_desc("t")
                .y_desc("confidence")
                .draw()
                .map_err(e)?;
            let avg: Vec<(f64, f64)> = report
                .avg_node_confidence
                .iter()
                .enumerate()
                .filter_map(|(t, c)| c.map(|c| (t as f64, c)))
                .collect();
            chart
                .draw_series(LineSeries::new(avg, BLUE.stroke_width(2)))
                .map_err(e)?
                .label("average node confidence")
                .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLUE));
            let next: Vec<(f64, f64)> = report
                .next_step_confidence
                .iter()
                .enumerate()
                .map(|(t, &c)| (t as f64, c))
                .collect();
            chart
                .draw_series(LineSeries::new(next, GREEN.stroke_width(2)))
                .map_err(e)?
                .label("next-step confidence")
                .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], GREEN));
            chart
                .draw_series(
                    report
                        .log
                        .iter()
                        .filter(|s| s.collision)
                        .map(|s| Circle::new((s.t as f64, 0.0), 5, RED.filled())),
                )
                .map_err(e)?;
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::LowerRight)
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()
                .map_err(e)?;
        }
        root.present().map_err(e)
    }
}
