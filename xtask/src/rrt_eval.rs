//! `cargo xtask rrt-eval`: the ACP-RRT experiment of the paper's Sec. 4.2 on
//! `datasets/scenarios/acp-rrt-paper.toml`, written to `results/rrt-eval/metrics.json`.
//!
//! 1. Closed loop, ACP-RRT vs the baseline RRT over seeds `0..seeds` (the same obstacle
//!    realisation for both planners at each seed): success, collision and reach rates, steps,
//!    clearance, the mean per-step average-node and next-step confidence curves.
//! 2. Coverage under the distribution shift: the prediction / scoring / update loop alone for
//!    `stream_steps` steps over `stream_seeds` seeds: the realised miscoverage at the target
//!    level of calibrated-only CP and of ACP, per horizon and pooled.
//!
//! `--shard i/n` runs the seeds `s % n == i` and writes
//! `results/rrt-eval/shards/shard-i-of-n.jsonl` (one `cpnav_sampling::RunDigest` or
//! `StreamDigest` per line); `cargo xtask merge` joins them. The statistics are
//! `cpnav_sampling::{RunSummary, StreamSummary}`.

use crate::results::{Results, display_path, user_or_default, user_path};
use crate::sweep::{Merged, Shard, write_shard};
use anyhow::{Result, anyhow, bail};
use cpnav_sampling::{
    PlannerKind, RunDigest, RunOptions, RunSummary, StreamDigest, StreamSummary, load_scenario,
    run_closed_loop, run_conformal_stream,
};
use rayon::prelude::*;
use serde_json::{Value, json};
use std::path::{Path, PathBuf};

/// Options of the task.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The scenario (default `datasets/scenarios/acp-rrt-paper.toml`).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Closed-loop seeds `0..seeds`.
    #[arg(long, default_value_t = 200)]
    pub seeds: u64,
    /// Seeds of the coverage stream experiment.
    #[arg(long, default_value_t = 20)]
    pub stream_seeds: u64,
    /// Steps per coverage stream.
    #[arg(long, default_value_t = 2000)]
    pub stream_steps: usize,
    /// Output folder (default `results/rrt-eval`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Worker threads (the machine has 2 cores).
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// Run only the seeds `s % n == i` and write their JSON lines (`cargo xtask merge` joins).
    #[arg(long)]
    pub shard: Option<Shard>,
    /// Leave replan times out of the records (they differ between runs).
    #[arg(long)]
    pub no_timings: bool,
}

/// The stream seeds are offset so they never meet the closed-loop seeds.
const STREAM_SEED_OFFSET: u64 = 10_000;

/// Runs one shard's seeds and returns (parameters, records).
pub fn run_shard(args: &Args, shard: Shard) -> Result<(Value, Vec<Value>)> {
    // refused before any run: 0 seeds summarised nothing and exited 0; 0 stream seeds
    // failed only after the whole closed-loop sweep
    if args.seeds == 0 || args.stream_seeds == 0 {
        bail!(
            "rrt-eval: --seeds {} and --stream-seeds {} must both be >= 1",
            args.seeds,
            args.stream_seeds
        );
    }
    let path = user_or_default(
        args.scenario.as_deref(),
        "datasets/scenarios/acp-rrt-paper.toml",
    );
    let scenario = load_scenario(&path).map_err(|e| anyhow!("{e}"))?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.max(1))
        .build()?;
    let options = RunOptions {
        timings: !args.no_timings,
        ..RunOptions::default()
    };
    let mut records = Vec::new();
    for kind in [PlannerKind::AcpRrt, PlannerKind::Rrt] {
        let seeds: Vec<u64> = (0..args.seeds).filter(|&s| shard.owns(s)).collect();
        let digests: Vec<RunDigest> = pool.install(|| {
            seeds
                .par_iter()
                .map(|&seed| {
                    run_closed_loop(&scenario, kind, seed, options)
                        .map(|r| RunDigest::from(&r))
                        .map_err(|e| anyhow!("seed {seed}: {e}"))
                })
                .collect::<Result<Vec<_>>>()
        })?;
        for d in digests {
            records.push(json!({"kind": "run", "run": d}));
        }
    }
    let stream_seeds: Vec<u64> = (0..args.stream_seeds).filter(|&s| shard.owns(s)).collect();
    let streams: Vec<StreamDigest> = pool.install(|| {
        stream_seeds
            .par_iter()
            .map(|&s| {
                let seed = STREAM_SEED_OFFSET + s;
                run_conformal_stream(&scenario, seed, args.stream_steps)
                    .map(|(m, g)| StreamDigest::new(seed, &m, &g))
                    .map_err(|e| anyhow!("stream seed {seed}: {e}"))
            })
            .collect::<Result<Vec<_>>>()
    })?;
    for d in streams {
        records.push(json!({"kind": "stream", "stream": d}));
    }
    let targets = cpnav_sampling::horizon_targets(&scenario.schedule, scenario.planner.horizon)
        .map_err(|e| anyhow!("{e}"))?;
    let parameters = json!({
        "scenario": display_path(&path),
        "seeds": args.seeds,
        "stream_seeds": args.stream_seeds,
        "stream_steps": args.stream_steps,
        "stream_seed_offset": STREAM_SEED_OFFSET,
        "target_miscoverage": scenario.miscoverage.value(),
        "horizon_targets": targets.iter().map(|t| t.value()).collect::<Vec<_>>(),
        "timings": !args.no_timings,
    });
    Ok((parameters, records))
}

/// The summary of merged records (what `metrics.json`'s `results` holds).
pub fn summary(merged: &Merged) -> Result<Value> {
    let mut by_planner: std::collections::BTreeMap<String, Vec<RunDigest>> = Default::default();
    let mut streams = Vec::new();
    for r in &merged.records {
        match r["kind"].as_str() {
            Some("run") => {
                let d: RunDigest = serde_json::from_value(r["run"].clone())?;
                by_planner.entry(d.planner.clone()).or_default().push(d);
            }
            Some("stream") => {
                streams.push(serde_json::from_value::<StreamDigest>(r["stream"].clone())?)
            }
            other => anyhow::bail!("rrt-eval: unknown record kind {other:?}"),
        }
    }
    let targets: Vec<f64> = serde_json::from_value(merged.parameters["horizon_targets"].clone())?;
    let mut planners = serde_json::Map::new();
    for (name, runs) in &by_planner {
        planners.insert(name.clone(), serde_json::to_value(RunSummary::of(runs)?)?);
    }
    let mut coverage = serde_json::to_value(StreamSummary::of(&streams, &targets)?)?;
    coverage["target_miscoverage"] = merged.parameters["target_miscoverage"].clone();
    coverage["steps"] = merged.parameters["stream_steps"].clone();
    Ok(json!({"planners": planners, "coverage_under_shift": coverage}))
}

/// Writes `metrics.json` of merged shards; `started` is when the work began (the sweep's
/// start for an unsharded run, the merge's for `cargo xtask merge`).
pub fn summarise(merged: Merged, out: Option<&Path>, started: std::time::Instant) -> Result<()> {
    let mut results = summary(&merged)?;
    let p = &results["planners"];
    eprintln!(
        "acp-rrt: success {} collision {} | rrt: success {} collision {}",
        p["acp-rrt"]["success_rate"],
        p["acp-rrt"]["collision_rate"],
        p["rrt"]["success_rate"],
        p["rrt"]["collision_rate"]
    );
    eprintln!(
        "miscoverage target {}: ACP {} (max gap {}), calibrated-only {}",
        merged.parameters["target_miscoverage"],
        results["coverage_under_shift"]["pooled_acp"],
        results["coverage_under_shift"]["max_abs_gap_acp_over_horizons"],
        results["coverage_under_shift"]["pooled_calibrated_only"],
    );
    let mut w = Results::create("rrt-eval", out)?.since(started);
    results["shards"] = merged.register(&mut w);
    w.finish(
        None,
        merged.parameters.clone(),
        json!({"time": "steps", "distance": "world units", "replan": "ms", "rates": "fraction"}),
        results,
    )?;
    Ok(())
}

/// Runs the task: one shard's JSON lines with `--shard`, else the whole sweep and its summary.
pub fn run(args: Args) -> Result<()> {
    let shard = args.shard.unwrap_or(Shard::ALL);
    let started = std::time::Instant::now();
    let (parameters, records) = run_shard(&args, shard)?;
    let dir = user_or_default(
        args.out.as_deref(),
        &crate::sweep::default_dir("rrt-eval", &args.shard),
    );
    let file = dir.join(shard.file_name());
    write_shard(&file, "rrt-eval", &parameters, shard, &records)?;
    eprintln!(
        "rrt-eval: shard {}/{}: {} records in {:.1} s -> {}",
        shard.index,
        shard.count,
        records.len(),
        started.elapsed().as_secs_f64(),
        display_path(&file)
    );
    if args.shard.is_none() {
        let merged = crate::sweep::read_shards(&[file])?;
        summarise(merged, Some(&user_path(&dir)), started)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two shards merged give the summary of the unsharded sweep (timings off).
    #[test]
    fn two_shards_merged_equal_the_unsharded_run() {
        let args = Args {
            scenario: None,
            seeds: 3,
            stream_seeds: 2,
            stream_steps: 150,
            out: None,
            threads: 2,
            shard: None,
            no_timings: true,
        };
        let dir = std::env::temp_dir().join(format!("cpnav-rrt-shards-{}", std::process::id()));
        let mut files = Vec::new();
        for i in 0..2 {
            let s = Shard { index: i, count: 2 };
            let (p, r) = run_shard(&args, s).unwrap();
            let f = dir.join(s.file_name());
            write_shard(&f, "rrt-eval", &p, s, &r).unwrap();
            files.push(f);
        }
        let (p, r) = run_shard(&args, Shard::ALL).unwrap();
        let whole = dir.join("whole").join(Shard::ALL.file_name());
        write_shard(&whole, "rrt-eval", &p, Shard::ALL, &r).unwrap();
        let merged = summary(&crate::sweep::read_shards(&files).unwrap()).unwrap();
        let unsharded = summary(&crate::sweep::read_shards(&[whole]).unwrap()).unwrap();
        assert_eq!(merged, unsharded);
        assert_eq!(merged["planners"]["acp-rrt"]["runs"], 3);
        assert_eq!(merged["coverage_under_shift"]["streams"], 2);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
