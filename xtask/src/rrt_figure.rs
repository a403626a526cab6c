//! `cargo xtask rrt-figure`: the paper's ACP-RRT figures for one seed of
//! `datasets/scenarios/acp-rrt-paper.toml`:
//!
//! - `results/acp-rrt-frames.png`: the tree, the chosen path, the true obstacles and their
//!   predicted centres with the conformal regions (every 5th horizon) at three steps;
//! - `results/acp-rrt-confidence.png`: average node confidence and next-step confidence over
//!   time for ACP-RRT and the baseline RRT (collision steps marked);
//! - `results/acp-rrt-figure.json`: the data behind both (run reports with snapshots).

use anyhow::{Result, anyhow};
use cpnav_sampling::{
    PlannerKind, RunOptions, RunReport, StaticShape, load_scenario, run_closed_loop,
};
use plotters::prelude::*;
use std::path::PathBuf;

/// Options of the task.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The scenario.
    #[arg(long, default_value = "datasets/scenarios/acp-rrt-paper.toml")]
    scenario: PathBuf,
    /// The seed (7: the baseline collides, ACP-RRT does not).
    #[arg(long, default_value_t = 7)]
    seed: u64,
    /// Steps shown in the frames (clamped to the run).
    #[arg(long, value_delimiter = ',', default_value = "0,25,45")]
    frames: Vec<i64>,
    /// Output folder.
    #[arg(long, default_value = "results")]
    out: PathBuf,
}

fn disc(c: [f64; 2], r: f64) -> Vec<(f64, f64)> {
    (0..48)
        .map(|i| {
            let a = std::f64::consts::TAU * i as f64 / 48.0;
            (c[0] + r * a.cos(), c[1] + r * a.sin())
        })
        .collect()
}

fn static_outline(s: &StaticShape) -> Vec<(f64, f64)> {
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

fn plot_err<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow!("plotting: {e:?}")
}

/// Runs the task.
pub fn run(args: Args) -> Result<()> {
    let scenario = load_scenario(&args.scenario).map_err(|e| anyhow!("{e}"))?;
    let options = RunOptions {
        timings: false,
        snapshots: true,
        record_predictions: false,
    };
    let acp = run_closed_loop(&scenario, PlannerKind::AcpRrt, args.seed, options)
        .map_err(|e| anyhow!("{e}"))?;
    let rrt = run_closed_loop(&scenario, PlannerKind::Rrt, args.seed, options)
        .map_err(|e| anyhow!("{e}"))?;
    std::fs::create_dir_all(&args.out)?;
    let b = *scenario.world.bounds();

    // frames
    let frames_path = args.out.join("acp-rrt-frames.png");
    let root = BitMapBackend::new(&frames_path, (1500, 520)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let panels = root.split_evenly((1, args.frames.len().max(1)));
    for (panel, &want) in panels.iter().zip(&args.frames) {
        let t = want.clamp(0, acp.snapshots.len() as i64 - 1);
        let snap = &acp.snapshots[t as usize];
        let mode = acp.log[t as usize].mode;
        let mut chart = ChartBuilder::on(panel)
            .caption(format!("ACP-RRT t = {t} ({mode:?})"), ("sans-serif", 20))
            .margin(8)
            .x_label_area_size(25)
            .y_label_area_size(30)
            .build_cartesian_2d(b.min[0]..b.max[0], b.min[1]..b.max[1])
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .draw()
            .map_err(plot_err)?;
        for s in scenario.world.statics() {
            chart
                .draw_series(std::iter::once(Polygon::new(
                    static_outline(&s.spec),
                    RGBColor(120, 120, 120).filled(),
                )))
                .map_err(plot_err)?;
        }
        // conformal regions every 5th horizon, lightest far ahead
        for (o, pred) in snap.predicted.iter().enumerate() {
            for k in (5..snap.radii.len() + 1).step_by(5).rev() {
                let r = snap.obstacle_radii[o] + snap.radii[k - 1];
                if r.is_finite() && r < 20.0 {
                    chart
                        .draw_series(std::iter::once(Polygon::new(
                            disc(pred[k], r),
                            RGBColor(240, 120, 120).mix(0.12).filled(),
                        )))
                        .map_err(plot_err)?;
                }
            }
            chart
                .draw_series(
                    pred.iter()
                        .skip(1)
                        .map(|p| Circle::new((p[0], p[1]), 2, RGBColor(140, 0, 0).filled())),
                )
                .map_err(plot_err)?;
            chart
                .draw_series(std::iter::once(Polygon::new(
                    disc(pred[0], snap.obstacle_radii[o]),
                    RGBColor(140, 0, 0).filled(),
                )))
                .map_err(plot_err)?;
        }
        for n in &snap.nodes {
            if let Some(p) = n.parent {
                let q = snap.nodes[p].x;
                chart
                    .draw_series(LineSeries::new(
                        [(q[0], q[1]), (n.x[0], n.x[1])],
                        RGBColor(120, 160, 220).mix(0.5),
                    ))
                    .map_err(plot_err)?;
            }
        }
        let path: Vec<(f64, f64)> = snap
            .path
            .iter()
            .map(|&i| (snap.nodes[i].x[0], snap.nodes[i].x[1]))
            .collect();
        chart
            .draw_series(LineSeries::new(path, GREEN.stroke_width(3)))
            .map_err(plot_err)?;
        let done: Vec<(f64, f64)> = acp
            .log
            .iter()
            .take(t as usize + 1)
            .map(|s| (s.position[0], s.position[1]))
            .collect();
        chart
            .draw_series(LineSeries::new(done, RGBColor(0, 100, 0).stroke_width(2)))
            .map_err(plot_err)?;
        chart
            .draw_series(std::iter::once(Polygon::new(
                disc(snap.robot, scenario.robot.footprint.bounding_radius()),
                BLUE.filled(),
            )))
            .map_err(plot_err)?;
        chart
            .draw_series(std::iter::once(PathElement::new(
                {
                    let mut g = disc(scenario.goal.center, scenario.goal.radius);
                    g.push(g[0]);
                    g
                },
                BLACK.stroke_width(2),
            )))
            .map_err(plot_err)?;
    }
    root.present().map_err(plot_err)?;

    // confidence curves
    let conf_path = args.out.join("acp-rrt-confidence.png");
    let root = BitMapBackend::new(&conf_path, (1200, 420)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let panels = root.split_evenly((1, 2));
    for (panel, (name, report)) in panels
        .iter()
        .zip([("ACP-RRT", &acp), ("baseline RRT", &rrt)])
    {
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
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc("t")
            .y_desc("confidence")
            .draw()
            .map_err(plot_err)?;
        let avg: Vec<(f64, f64)> = report
            .avg_node_confidence
            .iter()
            .enumerate()
            .filter_map(|(t, c)| c.map(|c| (t as f64, c)))
            .collect();
        chart
            .draw_series(LineSeries::new(avg, BLUE.stroke_width(2)))
            .map_err(plot_err)?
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
            .map_err(plot_err)?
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
            .map_err(plot_err)?;
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(plot_err)?;
    }
    root.present().map_err(plot_err)?;

    let data = serde_json::json!({
        "task": "rrt-figure",
        "scenario": args.scenario,
        "seed": args.seed,
        "frames": args.frames,
        "acp_rrt": strip(&acp),
        "rrt": strip(&rrt),
    });
    let json_path = args.out.join("acp-rrt-figure.json");
    std::fs::write(&json_path, serde_json::to_string(&data)? + "\n")?;
    eprintln!(
        "rrt-figure: {} {} {}",
        frames_path.display(),
        conf_path.display(),
        json_path.display()
    );
    Ok(())
}

/// The report without the (large) snapshots, plus the snapshots of the shown frames.
fn strip(r: &RunReport) -> serde_json::Value {
    let mut r = r.clone();
    r.snapshots.clear();
    serde_json::to_value(r).unwrap_or_default()
}
