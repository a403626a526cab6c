//! `cargo xtask planner-table`: space-time A* against CP-SIPP (paper Sec. 4.1) over seeds and
//! MovingAI maps, at several `gamma` and minimum confidence levels.
//!
//! Problem `(map, seed)`: the start and goal of `.scen` entry `seed * 37 mod len` (bucket >=
//! 2), ten disc obstacles (radius 0.5) starting within 3 cells of the straight line from start
//! to goal (more than 2 cells from both) and moving at a random constant velocity (at most 0.4 cells per step per axis), the scores of `datasets/scenarios/
//! room-32-32-4-scores.csv`, levels 0.95 / 0.9 / 0.8, horizon `2 L + 40` for the static optimal
//! length `L`. Per (map, planner, gamma, c_min): success rate, mean arrival time and union bound
//! of the successes, mean expansions and planning time. `--shard i/n` writes JSON lines;
//! `cargo xtask merge` joins them.

use crate::results::{Results, user_or_default};
use crate::sweep::{Merged, Shard, write_shard};
use anyhow::{Result, anyhow};
use cpnav_conformal::{CalibratedScores, ConfidenceForm, ConfidenceLevels, ScoreTable};
use cpnav_discrete::{
    Connectivity, DiscObstacle, GoalMode, Grid, MinConfidence, Planner, Problem, read_scen,
};
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use rayon::prelude::*;
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// Options of the task.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Problems per map: seeds `0..seeds`.
    #[arg(long, default_value_t = 20)]
    pub seeds: u64,
    /// Worker threads.
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// Output folder (default `results/planner-table`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Run only the seeds `s % n == i` and write their JSON lines.
    #[arg(long)]
    pub shard: Option<Shard>,
    /// Leave planning times out (they differ between runs).
    #[arg(long)]
    pub no_timings: bool,
}

/// The maps (name, map file, scen file) under `datasets/movingai/`.
const MAPS: [(&str, &str, &str); 2] = [
    (
        "room-32-32-4",
        "room-32-32-4.map",
        "room-32-32-4-even-1.scen",
    ),
    ("arena", "arena.map", "arena.map.scen"),
];
const GAMMAS: [f64; 2] = [0.0, 0.5];
const OBSTACLES: usize = 10;
const MIN_CONFIDENCE: [f64; 2] = [0.95, 0.8];

fn problems(
    seed: u64,
    grid: &Grid,
    scen: &[cpnav_discrete::ScenEntry],
    scores: &ScoreTable,
) -> Result<Problem> {
    let usable: Vec<&cpnav_discrete::ScenEntry> = scen.iter().filter(|e| e.bucket >= 2).collect();
    let e = usable
        .get((seed as usize * 37) % usable.len().max(1))
        .ok_or_else(|| anyhow!("no scen entry of bucket >= 2"))?;
    let horizon = 2 * e.optimal_length.ceil() as usize + 40;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // obstacles start near the straight line from start to goal (so they meet the plan)
    let (sx, sy) = (e.start.0 as f64, e.start.1 as f64);
    let (gx, gy) = (e.goal.0 as f64, e.goal.1 as f64);
    let obstacles = (0..OBSTACLES)
        .map(|_| {
            // never on the start or the goal at t = 0 (that problem would be invalid)
            let (x, y) = loop {
                let u: f64 = rng.random_range(0.15..0.85);
                let (x, y) = (
                    sx + u * (gx - sx) + rng.random_range(-3.0..3.0),
                    sy + u * (gy - sy) + rng.random_range(-3.0..3.0),
                );
                if (x - sx).hypot(y - sy) > 2.0 && (x - gx).hypot(y - gy) > 2.0 {
                    break (x, y);
                }
            };
            let v = [rng.random_range(-0.4..0.4), rng.random_range(-0.4..0.4)];
            DiscObstacle {
                radius: 0.5,
                path: (0..=horizon)
                    .map(|t| [x + v[0] * t as f64, y + v[1] * t as f64])
                    .collect(),
            }
        })
        .collect();
    Ok(Problem {
        grid: grid.clone(),
        connectivity: Connectivity::Eight,
        start: e.start,
        goal: e.goal,
        robot_radius: 0.0,
        horizon,
        scores: CalibratedScores::new(scores),
        levels: ConfidenceLevels::new(&[0.95, 0.9, 0.8]).map_err(|e| anyhow!("{e}"))?,
        min_confidence: MinConfidence::Value(0.8),
        gamma: 0.0,
        goal_mode: GoalMode::Arrive,
        obstacles,
        form: ConfidenceForm::FiniteSample,
    })
}

/// Runs one shard: (parameters, records).
pub fn run_shard(args: &Args, shard: Shard) -> Result<(Value, Vec<Value>)> {
    if args.seeds == 0 {
        anyhow::bail!("planner-table: --seeds 0: must be >= 1");
    }
    let root = crate::results::workspace_root();
    let scores = ScoreTable::read_csv(root.join("datasets/scenarios/room-32-32-4-scores.csv"))?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.max(1))
        .build()?;
    let mut records = Vec::new();
    for (name, map, scen) in MAPS {
        let dir = root.join("datasets/movingai");
        let grid = Grid::read_movingai(dir.join(map))?;
        let scen = read_scen(dir.join(scen))?;
        let seeds: Vec<u64> = (0..args.seeds).filter(|&s| shard.owns(s)).collect();
        let rows: Vec<Vec<Value>> = pool.install(|| {
            seeds
                .par_iter()
                .map(|&seed| -> Result<Vec<Value>> {
                    let base = problems(seed, &grid, &scen, &scores)?;
                    let mut out = Vec::new();
                    for planner in [Planner::SpaceTimeAStar, Planner::CpSipp] {
                        for gamma in GAMMAS {
                            for c_min in MIN_CONFIDENCE {
                                let p = Problem {
                                    gamma,
                                    min_confidence: MinConfidence::Value(c_min),
                                    ..base.clone()
                                };
                                let t0 = std::time::Instant::now();
                                let r = cpnav_discrete::plan(&p, planner);
                                let ms = t0.elapsed().as_secs_f64() * 1e3;
                                let (success, arrival, bound, expanded, error) = match r {
                                    Ok(o) => (
                                        o.path.is_some(),
                                        o.path.as_ref().map(|p| p.len() - 1),
                                        o.report.as_ref().map(|r| r.violation_bound),
                                        Some(o.expanded),
                                        None,
                                    ),
                                    Err(e) => (false, None, None, None, Some(e.to_string())),
                                };
                                out.push(json!({
                                    "kind": "plan", "map": name, "seed": seed,
                                    "planner": planner.name(), "gamma": gamma, "c_min": c_min,
                                    "success": success, "arrival": arrival,
                                    "union_bound": bound, "expanded": expanded,
                                    "ms": if args.no_timings { None } else { Some(ms) },
                                    "error": error,
                                }));
                            }
                        }
                    }
                    Ok(out)
                })
                .collect::<Result<_>>()
        })?;
        records.extend(rows.into_iter().flatten());
    }
    let parameters = json!({
        "maps": MAPS.iter().map(|m| m.0).collect::<Vec<_>>(), "seeds": args.seeds,
        "gammas": GAMMAS, "min_confidence": MIN_CONFIDENCE, "obstacles": OBSTACLES,
        "scores": "datasets/scenarios/room-32-32-4-scores.csv", "levels": [0.95, 0.9, 0.8],
        "timings": !args.no_timings,
    });
    Ok((parameters, records))
}

fn mean(v: impl Iterator<Item = f64>) -> Option<f64> {
    let (mut s, mut n) = (0.0, 0usize);
    for x in v {
        s += x;
        n += 1;
    }
    (n > 0).then(|| s / n as f64)
}

/// The table of merged records: one row per (map, planner, gamma, c_min), seeds in order.
pub fn summary(merged: &Merged) -> Result<Vec<Value>> {
    let mut groups: BTreeMap<(String, String, String, String), Vec<&Value>> = BTreeMap::new();
    for r in &merged.records {
        let key = (
            r["map"].as_str().unwrap_or_default().to_string(),
            r["planner"].as_str().unwrap_or_default().to_string(),
            format!("{}", r["gamma"]),
            format!("{}", r["c_min"]),
        );
        groups.entry(key).or_default().push(r);
    }
    let mut rows = Vec::new();
    for ((map, planner, _, _), mut rs) in groups {
        rs.sort_by_key(|r| r["seed"].as_u64());
        if rs.windows(2).any(|w| w[0]["seed"] == w[1]["seed"]) {
            anyhow::bail!("planner-table: a seed appears twice for {map} {planner}");
        }
        let ok: Vec<&&Value> = rs.iter().filter(|r| r["success"] == true).collect();
        rows.push(json!({
            "map": map, "planner": planner, "gamma": rs[0]["gamma"], "c_min": rs[0]["c_min"],
            "problems": rs.len(),
            "success_rate": ok.len() as f64 / rs.len() as f64,
            "mean_arrival": mean(ok.iter().filter_map(|r| r["arrival"].as_f64())),
            "mean_union_bound": mean(ok.iter().filter_map(|r| r["union_bound"].as_f64())),
            "mean_expanded": mean(rs.iter().filter_map(|r| r["expanded"].as_f64())),
            "mean_ms": mean(rs.iter().filter_map(|r| r["ms"].as_f64())),
            "errors": rs.iter().filter(|r| !r["error"].is_null()).count(),
        }));
    }
    Ok(rows)
}

/// The table as Markdown.
pub fn markdown(rows: &[Value]) -> String {
    let mut md = String::from(
        "| map | planner | gamma | c_min | problems | success | mean arrival | mean union bound | mean expansions | mean ms |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let f = |v: &Value, d: usize| v.as_f64().map_or("-".into(), |x| format!("{x:.d$}"));
    for r in rows {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r["map"].as_str().unwrap_or_default(),
            r["planner"].as_str().unwrap_or_default(),
            r["gamma"],
            r["c_min"],
            r["problems"],
            f(&r["success_rate"], 2),
            f(&r["mean_arrival"], 1),
            f(&r["mean_union_bound"], 4),
            f(&r["mean_expanded"], 0),
            f(&r["mean_ms"], 2),
        );
    }
    md
}

/// Writes the table and `metrics.json` of merged shards.
pub fn summarise(merged: Merged, out: Option<&Path>, started: std::time::Instant) -> Result<()> {
    let rows = summary(&merged)?;
    let md = markdown(&rows);
    eprint!("{md}");
    let mut w = Results::create("planner-table", out)?.since(started);
    w.write_text("table.md", &md)?;
    let shards = merged.register(&mut w);
    w.finish(
        None,
        merged.parameters.clone(),
        json!({"arrival": "time steps", "time": "ms", "union_bound": "probability"}),
        json!({"rows": rows, "shards": shards}),
    )?;
    Ok(())
}

/// Runs the task.
pub fn run(args: Args) -> Result<()> {
    let started = std::time::Instant::now();
    let shard = args.shard.unwrap_or(Shard::ALL);
    let (parameters, records) = run_shard(&args, shard)?;
    let dir = user_or_default(
        args.out.as_deref(),
        &crate::sweep::default_dir("planner-table", &args.shard),
    );
    let file = dir.join(shard.file_name());
    write_shard(&file, "planner-table", &parameters, shard, &records)?;
    if args.shard.is_none() {
        let merged = crate::sweep::read_shards(&[file])?;
        summarise(merged, Some(&dir), started)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The acceptance test of the sweeps: three shards merged give the same table as the
    /// unsharded run (timings off: everything else is deterministic).
    #[test]
    fn three_shards_merged_equal_the_unsharded_run() {
        let args = Args {
            seeds: 4,
            threads: 2,
            out: None,
            shard: None,
            no_timings: true,
        };
        let dir = std::env::temp_dir().join(format!("cpnav-planner-shards-{}", std::process::id()));
        let mut files = Vec::new();
        for i in 0..3 {
            let s = Shard { index: i, count: 3 };
            let (p, r) = run_shard(&args, s).unwrap();
            let f = dir.join(s.file_name());
            write_shard(&f, "planner-table", &p, s, &r).unwrap();
            files.push(f);
        }
        let (p, r) = run_shard(&args, Shard::ALL).unwrap();
        let whole = dir.join("whole").join(Shard::ALL.file_name());
        write_shard(&whole, "planner-table", &p, Shard::ALL, &r).unwrap();
        let merged = summary(&crate::sweep::read_shards(&files).unwrap()).unwrap();
        let unsharded = summary(&crate::sweep::read_shards(&[whole]).unwrap()).unwrap();
        assert_eq!(merged, unsharded);
        assert_eq!(merged.len(), 2 * 2 * GAMMAS.len() * MIN_CONFIDENCE.len());
        assert!(merged.iter().all(|r| r["problems"] == 4));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
