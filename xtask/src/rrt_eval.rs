//! `cargo xtask rrt-eval`: the ACP-RRT experiment of the paper's Sec. 4.2 on
//! `datasets/scenarios/acp-rrt-paper.toml`, written to `results/rrt-eval.json`.
//!
//! 1. Closed loop, ACP-RRT vs the baseline RRT over seeds `0..seeds` (the same obstacle
//!    realisation for both planners at each seed): success, collision and reach rates, steps,
//!    clearance, the mean per-step average-node and next-step confidence curves.
//! 2. Coverage under the distribution shift: the prediction / scoring / update loop alone for
//!    `stream_steps` steps over `stream_seeds` seeds: the realised miscoverage at the target
//!    level of calibrated-only CP and of ACP, per horizon and pooled.

use anyhow::{Context, Result};
use cpnav_sampling::{
    PlannerKind, RunOptions, RunReport, load_scenario, run_closed_loop, run_conformal_stream,
};
use rayon::prelude::*;
use serde_json::json;
use std::path::{Path, PathBuf};

/// Options of the task.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The scenario.
    #[arg(long, default_value = "datasets/scenarios/acp-rrt-paper.toml")]
    scenario: PathBuf,
    /// Closed-loop seeds `0..seeds`.
    #[arg(long, default_value_t = 200)]
    seeds: u64,
    /// Seeds of the coverage stream experiment.
    #[arg(long, default_value_t = 20)]
    stream_seeds: u64,
    /// Steps per coverage stream.
    #[arg(long, default_value_t = 2000)]
    stream_steps: usize,
    /// Output file.
    #[arg(long, default_value = "results/rrt-eval.json")]
    out: PathBuf,
    /// Worker threads (the machine has 2 cores).
    #[arg(long, default_value_t = 2)]
    threads: usize,
}

fn mean(xs: impl Iterator<Item = f64>) -> Option<f64> {
    let v: Vec<f64> = xs.collect();
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

fn summary(reports: &[RunReport]) -> serde_json::Value {
    let n = reports.len() as f64;
    let frac = |f: &dyn Fn(&RunReport) -> bool| reports.iter().filter(|r| f(r)).count() as f64 / n;
    let longest = reports.iter().map(|r| r.steps).max().unwrap_or(0);
    let curve = |get: &dyn Fn(&RunReport, usize) -> Option<f64>| -> Vec<Option<f64>> {
        (0..longest)
            .map(|t| mean(reports.iter().filter_map(|r| get(r, t))))
            .collect()
    };
    json!({
        "runs": reports.len(),
        "success_rate": frac(&|r| r.success),
        "collision_rate": frac(&|r| r.collisions > 0),
        "reach_rate": frac(&|r| r.reached),
        "mean_collision_steps": mean(reports.iter().map(|r| r.collisions as f64)),
        "mean_steps_when_reached": mean(reports.iter().filter(|r| r.reached).map(|r| r.steps as f64)),
        "mean_min_clearance": mean(reports.iter().map(|r| r.min_clearance)),
        "gate_switch_rate": frac(&|r| r.gate.switched_at.is_some()),
        "steps_by_guarantee": {
            "full": mean(reports.iter().map(|r| r.guarantees.full as f64)),
            "wait": mean(reports.iter().map(|r| r.guarantees.wait as f64)),
            "degraded": mean(reports.iter().map(|r| r.guarantees.degraded as f64)),
            "escape": mean(reports.iter().map(|r| r.guarantees.escape as f64)),
            "stuck": mean(reports.iter().map(|r| r.guarantees.stuck as f64)),
            "posthoc_failed": mean(reports.iter().map(|r| r.guarantees.posthoc_failed as f64)),
        },
        "realized_miscoverage_used": mean(reports.iter().filter_map(|r| r.miscoverage.used.pooled)),
        "mean_replan_ms": mean(reports.iter().filter_map(|r| r.replan_time.as_ref().map(|t| t.mean_ms))),
        "avg_node_confidence_curve": curve(&|r, t| r.avg_node_confidence.get(t).copied().flatten()),
        "next_step_confidence_curve": curve(&|r, t| r.next_step_confidence.get(t).copied()),
    })
}

fn git_rev() -> String {
    std::process::Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output()
        .ok()
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .map(|s| s.trim().to_string())
        .unwrap_or_default()
}

/// Runs the task.
pub fn run(args: Args) -> Result<()> {
    let scenario = load_scenario(&args.scenario).map_err(|e| anyhow::anyhow!("{e}"))?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.max(1))
        .build()?;
    let started = std::time::Instant::now();
    let mut planners = serde_json::Map::new();
    for kind in [PlannerKind::AcpRrt, PlannerKind::Rrt] {
        eprintln!("rrt-eval: {kind:?} over {} seeds", args.seeds);
        let reports: Vec<RunReport> = pool.install(|| {
            (0..args.seeds)
                .into_par_iter()
                .map(|seed| {
                    run_closed_loop(&scenario, kind, seed, RunOptions::default())
                        .map_err(|e| anyhow::anyhow!("seed {seed}: {e}"))
                })
                .collect::<Result<Vec<_>>>()
        })?;
        let name = serde_json::to_value(kind)?
            .as_str()
            .unwrap_or("?")
            .to_string();
        planners.insert(name, summary(&reports));
    }
    eprintln!(
        "rrt-eval: coverage streams, {} seeds x {} steps",
        args.stream_seeds, args.stream_steps
    );
    let streams = pool.install(|| {
        (0..args.stream_seeds)
            .into_par_iter()
            .map(|seed| {
                run_conformal_stream(&scenario, 10_000 + seed, args.stream_steps)
                    .map_err(|e| anyhow::anyhow!("stream seed {seed}: {e}"))
            })
            .collect::<Result<Vec<_>>>()
    })?;
    let h = scenario.planner.horizon;
    let per_horizon = |pick: &dyn Fn(&cpnav_sampling::MiscoverageReport, usize) -> Option<f64>| {
        (0..h)
            .map(|k| mean(streams.iter().filter_map(|(m, _)| pick(m, k))))
            .collect::<Vec<_>>()
    };
    let acp = per_horizon(&|m, k| m.issued.realized[k]);
    let cal = per_horizon(&|m, k| m.calibrated_only.realized[k]);
    let active = per_horizon(&|m, k| m.used.realized[k]);
    let target = scenario.miscoverage.value();
    let targets = cpnav_sampling::horizon_targets(&scenario.schedule, h)
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let worst = |v: &[Option<f64>]| {
        v.iter()
            .zip(&targets)
            .filter_map(|(x, t)| x.map(|x| (x - t.value()).abs()))
            .fold(0.0_f64, f64::max)
    };
    let coverage = json!({
        "target_miscoverage": target,
        "seeds": args.stream_seeds,
        "steps": args.stream_steps,
        "horizon_targets": targets.iter().map(|t| t.value()).collect::<Vec<_>>(),
        "pooled_acp": mean(streams.iter().filter_map(|(m, _)| m.issued.pooled)),
        "pooled_calibrated_only": mean(streams.iter().filter_map(|(m, _)| m.calibrated_only.pooled)),
        "pooled_active": mean(streams.iter().filter_map(|(m, _)| m.used.pooled)),
        "max_abs_gap_acp_over_horizons": worst(&acp),
        "max_abs_gap_calibrated_over_horizons": worst(&cal),
        "gate_switch_rate": streams.iter().filter(|(_, g)| g.switched_at.is_some()).count() as f64
            / streams.len().max(1) as f64,
        "per_horizon": { "acp": acp, "calibrated_only": cal, "active": active },
    });
    let out = json!({
        "task": "rrt-eval",
        "scenario": args.scenario,
        "git_rev": git_rev(),
        "host": std::env::var("HOSTNAME").unwrap_or_default(),
        "timestamp_unix_s": std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs())
            .unwrap_or(0),
        "seeds": { "closed_loop": format!("0..{}", args.seeds), "streams": format!("10000..{}", 10_000 + args.stream_seeds) },
        "units": { "time": "steps", "distance": "world units", "replan": "ms" },
        "wall_s": started.elapsed().as_secs_f64(),
        "planners": planners,
        "coverage_under_shift": coverage,
    });
    write(&args.out, &out)?;
    let p = &out["planners"];
    eprintln!(
        "acp-rrt: success {} collision {} | rrt: success {} collision {}",
        p["acp-rrt"]["success_rate"],
        p["acp-rrt"]["collision_rate"],
        p["rrt"]["success_rate"],
        p["rrt"]["collision_rate"]
    );
    eprintln!(
        "miscoverage target {target}: ACP {} (max gap {}), calibrated-only {} -> {}",
        out["coverage_under_shift"]["pooled_acp"],
        out["coverage_under_shift"]["max_abs_gap_acp_over_horizons"],
        out["coverage_under_shift"]["pooled_calibrated_only"],
        args.out.display()
    );
    Ok(())
}

fn write(path: &Path, value: &serde_json::Value) -> Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    std::fs::write(path, serde_json::to_string_pretty(value)? + "\n")
        .with_context(|| format!("writing {}", path.display()))
}
