//! `cargo xtask repro cp-sipp`: a CP-SIPP plan on the example scenario, drawn in four frames
//! with every obstacle disc inflated by the 95% conformal quantile of its horizon (as in the
//! paper's CP-SIPP figure). Writes `results/cp-sipp/frames.png` and `results/cp-sipp/plan.json`
//! (the data behind the figure, with the git revision and a timestamp).

use anyhow::{Context, Result, anyhow};
use cpnav_conformal::{ConfidenceForm, Miscoverage, Quantile};
use cpnav_discrete::{Planner, load_scenario, plan};
use plotters::prelude::*;
use std::path::Path;

/// Runs the task with the scenario `scenario`, writing under `out`.
pub fn run(scenario: &Path, out: &Path) -> Result<()> {
    let problem =
        load_scenario(scenario, ConfidenceForm::FiniteSample).map_err(|e| anyhow!("{e}"))?;
    let result = plan(&problem, Planner::CpSipp).map_err(|e| anyhow!("{e}"))?;
    let report = result
        .report
        .as_ref()
        .ok_or_else(|| anyhow!("{}: no plan", scenario.display()))?;
    let k = report.steps.len() - 1;
    let q95 = Miscoverage::new(0.05).map_err(|e| anyhow!("{e}"))?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let png = out.join("frames.png");
    let (w, h) = (problem.grid.width() as f64, problem.grid.height() as f64);
    {
        let root = BitMapBackend::new(&png, (1200, 1200)).into_drawing_area();
        root.fill(&WHITE)?;
        let frames = [0, k / 3, 2 * k / 3, k];
        for (area, &t) in root.split_evenly((2, 2)).iter().zip(&frames) {
            let mut chart = ChartBuilder::on(area)
                .caption(format!("CP-SIPP, t = {t} of {k}"), ("sans-serif", 22))
                .margin(8)
                .build_cartesian_2d(-0.5..w - 0.5, h - 0.5..-0.5)?;
            // static map
            chart.draw_series(
                (0..problem.grid.len())
                    .filter(|&c| !problem.grid.cell_passable(c))
                    .map(|c| {
                        let (x, y) = problem.grid.coords(c);
                        let (x, y) = (x as f64, y as f64);
                        Rectangle::new([(x - 0.5, y - 0.5), (x + 0.5, y + 0.5)], BLACK.filled())
                    }),
            )?;
            // obstacles: predicted disc, and the disc inflated by the 95% quantile at t
            let q = match problem.scores.quantile(t.max(1), q95) {
                Quantile::Finite(q) => q,
                Quantile::Infinite => 0.0,
            };
            for o in &problem.obstacles {
                let p = o.position(t);
                chart.draw_series(std::iter::once(disc(p, o.radius + q, RED.mix(0.25))))?;
                chart.draw_series(std::iter::once(disc(p, o.radius, RED.mix(0.9))))?;
            }
            // the plan so far and the robot
            let so_far: Vec<(f64, f64)> = report.steps[..=t]
                .iter()
                .map(|s| (s.x as f64, s.y as f64))
                .collect();
            chart.draw_series(std::iter::once(PathElement::new(
                so_far,
                BLUE.stroke_width(3),
            )))?;
            let s = &report.steps[t];
            chart.draw_series(std::iter::once(disc(
                [s.x as f64, s.y as f64],
                0.45,
                BLUE.mix(1.0),
            )))?;
        }
        root.present()?;
    }
    let steps: Vec<serde_json::Value> = report
        .steps
        .iter()
        .map(|s| serde_json::json!({"x": s.x, "y": s.y, "t": s.t, "confidence": s.confidence, "level": s.level}))
        .collect();
    let rev = std::process::Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output()
        .ok()
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .map(|s| s.trim().to_string());
    let meta = serde_json::json!({
        "figure": "frames.png",
        "scenario": scenario.display().to_string(),
        "planner": "cp-sipp",
        "git_revision": rev,
        "timestamp_unix_s": std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs())
            .unwrap_or(0),
        "inflation": "obstacle radius + 95% split-conformal quantile of the frame's horizon",
        "min_confidence": result.min_confidence,
        "arrival_time": k,
        "violation_bound": report.violation_bound,
        "path": steps,
    });
    std::fs::write(out.join("plan.json"), serde_json::to_string_pretty(&meta)?)?;
    eprintln!("wrote {} and plan.json (arrival {k})", png.display());
    Ok(())
}

/// A filled disc in data coordinates (a 48-gon).
fn disc(c: [f64; 2], r: f64, color: RGBAColor) -> Polygon<(f64, f64)> {
    let pts = (0..48)
        .map(|i| {
            let a = i as f64 / 48.0 * std::f64::consts::TAU;
            (c[0] + r * a.cos(), c[1] + r * a.sin())
        })
        .collect::<Vec<_>>();
    Polygon::new(pts, color.filled())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The repro task run twice gives identical bytes: the same figure, and the same data
    /// but for the two run-stamp fields (git revision and time).
    #[test]
    fn repro_cp_sipp_is_byte_identical_across_runs() {
        let root = crate::meta::workspace_root();
        let scenario = root.join("datasets/scenarios/room-32-32-4.toml");
        let base = std::env::temp_dir().join(format!("cpnav-repro-{}", std::process::id()));
        let outs = [base.join("a"), base.join("b")];
        for out in &outs {
            run(&scenario, out).expect("repro cp-sipp");
        }
        let read = |out: &Path, name: &str| std::fs::read(out.join(name)).expect("written");
        assert_eq!(read(&outs[0], "frames.png"), read(&outs[1], "frames.png"));
        let data = |out: &Path| {
            let mut v: serde_json::Value =
                serde_json::from_slice(&read(out, "plan.json")).expect("json");
            let m = v.as_object_mut().expect("an object");
            assert!(m.remove("git_revision").is_some() && m.remove("timestamp_unix_s").is_some());
            v
        };
        assert_eq!(data(&outs[0]), data(&outs[1]));
        std::fs::remove_dir_all(&base).expect("cleanup");
    }
}
