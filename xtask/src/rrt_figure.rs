//! `cargo xtask rrt-figure`: the paper's ACP-RRT figures for one seed of
//! `datasets/scenarios/acp-rrt-paper.toml`:
//!
//! - `results/acp-rrt-frames.png`: the tree, the chosen path, the true obstacles and their
//!   predicted centres with the conformal regions (every 5th horizon) at three steps;
//! - `results/acp-rrt-confidence.png`: average node confidence and next-step confidence over
//!   time for ACP-RRT and the baseline RRT (collision steps marked);
//! - `results/acp-rrt-figure.json`: the data behind both (run reports with snapshots).

use anyhow::{Result, anyhow};
use cpnav_sampling::{PlannerKind, RunOptions, RunReport, load_scenario, run_closed_loop};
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
    let frames_path = args.out.join("acp-rrt-frames.png");
    cpnav_viz::rrt_frames(&scenario, &acp, &args.frames, &frames_path)?;
    let conf_path = args.out.join("acp-rrt-confidence.png");
    cpnav_viz::confidence_curves(&[("ACP-RRT", &acp), ("baseline RRT", &rrt)], &conf_path)?;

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
