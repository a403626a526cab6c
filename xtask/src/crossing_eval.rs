//! `cargo xtask crossing-eval`: ACP-RRT (with and without the gate) against the baseline RRT
//! on the seeded crossing family (`cpnav_sampling::crossing_scenario`), written to
//! `results/crossing-eval/metrics.json`; `--write DIR` also saves every problem as a scenario file.

use anyhow::{Result, anyhow};
use cpnav_sampling::{
    PlannerKind, RunOptions, RunReport, crossing_scenario, crossing_scenario_text, run_closed_loop,
};
use rayon::prelude::*;
use serde_json::json;
use std::path::PathBuf;

/// Options of the task.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Problems `0..seeds`.
    #[arg(long, default_value_t = 200)]
    seeds: u64,
    /// Save every problem's scenario file here (with and without the gate).
    #[arg(long)]
    write: Option<PathBuf>,
    /// Output folder (default `results/crossing-eval`).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads.
    #[arg(long, default_value_t = 2)]
    threads: usize,
}

/// Runs the task.
pub fn run(args: Args) -> Result<()> {
    if let Some(dir) = &args.write {
        let dir = &crate::results::user_path(dir);
        std::fs::create_dir_all(dir)?;
        for seed in 0..args.seeds {
            for gate in [false, true] {
                let name = format!("crossing-{seed}{}.toml", if gate { "-gate" } else { "" });
                std::fs::write(dir.join(name), crossing_scenario_text(seed, gate))?;
            }
        }
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.max(1))
        .build()?;
    let variants = [
        ("acp-rrt", PlannerKind::AcpRrt, false),
        ("acp-rrt+gate", PlannerKind::AcpRrt, true),
        ("rrt", PlannerKind::Rrt, false),
    ];
    let started = std::time::Instant::now();
    let mut table = serde_json::Map::new();
    for (name, kind, gate) in variants {
        let runs: Vec<RunReport> = pool.install(|| {
            (0..args.seeds)
                .into_par_iter()
                .map(|seed| {
                    let s = crossing_scenario(seed, gate).map_err(|e| anyhow!("{e}"))?;
                    run_closed_loop(&s, kind, seed, RunOptions::default())
                        .map_err(|e| anyhow!("crossing {seed}: {e}"))
                })
                .collect::<Result<Vec<_>>>()
        })?;
        let n = runs.len() as f64;
        let mut ms: Vec<f64> = runs
            .iter()
            .filter_map(|r| r.replan_time.as_ref().map(|t| t.median_ms))
            .collect();
        ms.sort_by(f64::total_cmp);
        let failed: Vec<u64> = runs.iter().filter(|r| !r.success).map(|r| r.seed).collect();
        let row = json!({
            "success_rate": runs.iter().filter(|r| r.success).count() as f64 / n,
            "collision_rate": runs.iter().filter(|r| r.collisions > 0).count() as f64 / n,
            "reach_rate": runs.iter().filter(|r| r.reached).count() as f64 / n,
            // of an even count, the mean of the two middle runs
            "median_replan_ms": match ms.len() {
                0 => None,
                n if n % 2 == 1 => Some(ms[n / 2]),
                n => Some(0.5 * (ms[n / 2 - 1] + ms[n / 2])),
            },
            "failed_seeds": failed,
        });
        eprintln!("{name}: {row}");
        table.insert(name.to_string(), row);
    }
    crate::results::Results::create("crossing-eval", args.out.as_deref())?
        .since(started)
        .finish(
            None,
            json!({"problems": args.seeds, "threads": args.threads,
               "variants": ["acp-rrt", "acp-rrt+gate", "rrt"]}),
            json!({"rates": "fraction", "replan": "ms"}),
            json!({"wall_s": started.elapsed().as_secs_f64(), "planners": table}),
        )?;
    Ok(())
}
