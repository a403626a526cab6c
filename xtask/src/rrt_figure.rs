//! `cargo xtask rrt-figure`: the paper's ACP-RRT figures for one seed of
//! `datasets/scenarios/acp-rrt-paper.toml`:
//!
//! - `acp-rrt-frames.png`: the tree, the chosen path, the true obstacles and their
//!   predicted centres with the conformal regions (every 5th horizon) at three steps;
//! - `acp-rrt-confidence.png`: average node confidence and next-step confidence over
//!   time for ACP-RRT and the baseline RRT (collision steps marked);
//! - `acp-rrt-figure.json`: the run reports behind both, without the (large) tree snapshots,
//!   and `frames`, the steps drawn (each asked step clamped to the run), beside
//!   `requested_frames`.
//!
//! in `--out` (default `results/rrt-figure/` of the workspace, as `cargo xtask repro
//! rrt-figure`, which also writes its `metrics.json`).

use anyhow::{Result, anyhow};
use cpnav_sampling::{PlannerKind, RunOptions, RunReport, load_scenario, run_closed_loop};
use std::path::PathBuf;

/// Options of the task.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The scenario (default: the workspace's `datasets/scenarios/acp-rrt-paper.toml`).
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// The seed (7: the baseline collides, ACP-RRT does not).
    #[arg(long, default_value_t = 7)]
    seed: u64,
    /// Steps shown in the frames (clamped to the run).
    #[arg(long, value_delimiter = ',', default_value = "0,25,45")]
    frames: Vec<i64>,
    /// Output folder (default: the workspace's `results/rrt-figure`).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// Runs the task.
pub fn run(args: Args) -> Result<()> {
    // the defaults are the workspace's, whatever the current folder; a path typed is the user's
    let root = crate::results::workspace_root();
    let scenario_path = args.scenario.as_deref().map_or_else(
        || root.join("datasets/scenarios/acp-rrt-paper.toml"),
        crate::results::user_path,
    );
    let out = args.out.as_deref().map_or_else(
        || root.join("results/rrt-figure"),
        crate::results::user_path,
    );
    let scenario = load_scenario(&scenario_path).map_err(|e| anyhow!("{e}"))?;
    let options = RunOptions {
        timings: false,
        snapshots: true,
        record_predictions: false,
    };
    let acp = run_closed_loop(&scenario, PlannerKind::AcpRrt, args.seed, options)
        .map_err(|e| anyhow!("{e}"))?;
    let rrt = run_closed_loop(&scenario, PlannerKind::Rrt, args.seed, options)
        .map_err(|e| anyhow!("{e}"))?;
    std::fs::create_dir_all(&out)?;
    let frames_path = out.join("acp-rrt-frames.png");
    let shown = cpnav_viz::rrt_frames(&scenario, &acp, &args.frames, &frames_path)?;
    let conf_path = out.join("acp-rrt-confidence.png");
    cpnav_viz::confidence_curves(&[("ACP-RRT", &acp), ("baseline RRT", &rrt)], &conf_path)?;

    let data = serde_json::json!({
        "task": "rrt-figure",
        "scenario": scenario_path,
        "seed": args.seed,
        // the steps drawn (each asked one clamped to the run), then the ones asked
        "frames": shown,
        "requested_frames": args.frames,
        "acp_rrt": strip(&acp),
        "rrt": strip(&rrt),
    });
    let json_path = out.join("acp-rrt-figure.json");
    std::fs::write(&json_path, serde_json::to_string(&data)? + "\n")?;
    eprintln!(
        "rrt-figure: {} {} {}",
        frames_path.display(),
        conf_path.display(),
        json_path.display()
    );
    Ok(())
}

/// The report without its (large) snapshots: the trees of the shown frames are in the figure.
fn strip(r: &RunReport) -> serde_json::Value {
    let mut r = r.clone();
    r.snapshots.clear();
    serde_json::to_value(r).unwrap_or_default()
}
