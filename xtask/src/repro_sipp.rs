//! `cargo xtask repro cp-sipp`: a CP-SIPP plan on the example scenario, drawn by
//! `cpnav_viz::grid_frames` in four frames with every obstacle disc inflated by the 95%
//! conformal quantile of its horizon (as in the paper's CP-SIPP figure), and the whole run as
//! a GIF (`cpnav_viz::grid_animation`) and an MCAP log for Foxglove
//! (`cpnav_viz::mcap::write_grid_plan`, one second per grid step). Writes
//! `results/cp-sipp/frames.png`, `run.gif`, `run.mcap` and `plan.json` (the data behind the
//! figure, with the git revision and a timestamp).

use anyhow::{Result, anyhow};
use cpnav_conformal::{ConfidenceForm, Miscoverage};
use cpnav_discrete::{Planner, load_scenario, plan};
use std::path::Path;

/// Milliseconds per frame of the GIF.
const GIF_DELAY_MS: u32 = 150;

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
    std::fs::create_dir_all(out).map_err(|e| anyhow!("creating {}: {e}", out.display()))?;
    let png = out.join("frames.png");
    cpnav_viz::grid_frames(&problem, report, q95, &[0, k / 3, 2 * k / 3, k], &png)?;
    let gif = out.join("run.gif");
    cpnav_viz::grid_animation(&problem, report, q95, GIF_DELAY_MS, &gif)?;
    let mcap = out.join("run.mcap");
    cpnav_viz::mcap::write_grid_plan(
        &problem,
        report,
        cpnav_viz::mcap::Clock::seconds_per_step(1.0),
        &mcap,
    )?;
    let steps: Vec<serde_json::Value> = report
        .steps
        .iter()
        .map(|s| serde_json::json!({"x": s.x, "y": s.y, "t": s.t, "confidence": s.confidence, "level": s.level}))
        .collect();
    // the revision metrics.json records (with `-dirty` for uncommitted changes)
    let rev = crate::results::git_revision();
    let meta = serde_json::json!({
        "figure": "frames.png",
        "animation": "run.gif",
        "mcap": "run.mcap",
        "scenario": scenario.display().to_string(),
        "planner": "cp-sipp",
        "git_revision": rev,
        "timestamp_unix_s": std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs())
            .unwrap_or(0),
        "inflation": "obstacle radius + 95% split-conformal quantile of the frame's horizon + robot radius",
        "min_confidence": result.min_confidence,
        "arrival_time": k,
        "violation_bound": report.violation_bound,
        "path": steps,
    });
    std::fs::write(out.join("plan.json"), serde_json::to_string_pretty(&meta)?)?;
    eprintln!(
        "wrote {}, {}, {} and plan.json (arrival {k})",
        png.display(),
        gif.display(),
        mcap.display()
    );
    Ok(())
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
        assert_eq!(read(&outs[0], "run.gif"), read(&outs[1], "run.gif"));
        assert_eq!(read(&outs[0], "run.mcap"), read(&outs[1], "run.mcap"));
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
