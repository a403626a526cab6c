//! `cargo xtask repro <name>` and `cargo xtask repro all`: every figure and table of the
//! paper's Sec. 4, each under `results/<name>/` with its `metrics.json`.
//!
//! | name | what | paper |
//! |---|---|---|
//! | `cp-sipp` | CP-SIPP plan in four frames, obstacles inflated by the 95% quantile | Sec. 4.1 figure |
//! | `quantile-table` | quantile table across horizons and levels, shipped LSTM on real ETH | Sec. 4.1 |
//! | `rrt-figure` | ACP-RRT trees at t = 0, 25, 45; confidence evolution vs the baseline | Sec. 4.2 figures |
//! | `planner-table` | st-astar vs cp-sipp over seeds and MovingAI maps | Sec. 4.1 |
//!
//! The drawing code is called where it lives; this module only dispatches and records.

use crate::results::{Results, display_path, user_or_default, user_path};
use anyhow::{Context, Result};
use clap::Parser;
use cpnav_conformal::{CalibratedScores, Miscoverage, ScoreTable};
use cpnav_predict::{FrameSelection, PredictionSource, Scene, Tracks, calibration_scores};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;
use std::path::PathBuf;

/// Options of `cargo xtask repro`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    figure: Name,
}

#[derive(Debug, clap::Subcommand)]
enum Name {
    /// Every figure and table below, with a progress bar.
    All {
        /// Problems per map of the planner table.
        #[arg(long, default_value_t = 10)]
        planner_seeds: u64,
    },
    /// A CP-SIPP plan in four frames, obstacles inflated by the 95% quantile (paper Fig. 1).
    CpSipp {
        /// The grid scenario (default `datasets/scenarios/room-32-32-4.toml`).
        #[arg(long)]
        scenario: Option<PathBuf>,
        /// Output folder (default `results/cp-sipp`).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// The conformal quantile table across horizons and confidence levels (paper Sec. 4.1).
    QuantileTable {
        /// Scores CSV (rows: calibration samples, columns: horizons); default: the shipped
        /// LSTM's scores on real ETH (`biwi_eth.txt`, the model that held ETH out).
        #[arg(long)]
        scores: Option<PathBuf>,
        /// Seconds per horizon step (ETH/UCY: 0.4 s).
        #[arg(long, default_value_t = 0.4)]
        dt: f64,
        /// Miscoverage levels, comma separated.
        #[arg(long, default_value = "0.01,0.05,0.1,0.2,0.3", value_delimiter = ',')]
        miscoverage: Vec<String>,
        /// Figure title.
        #[arg(long, default_value = "Conformal quantile table (LSTM, ETH)")]
        title: String,
        /// Output figure (.png or .svg) (default `results/quantile-table/quantile-table.png`);
        /// the data goes next to it as .json.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// ACP-RRT tree frames (t = 0, 25, 45) and confidence over time vs the baseline.
    RrtFigure {
        /// Output folder (default `results/rrt-figure`).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// st-astar vs cp-sipp over seeds and MovingAI maps (`cargo xtask planner-table`).
    PlannerTable {
        /// Problems per map.
        #[arg(long, default_value_t = 10)]
        seeds: u64,
    },
}

fn cp_sipp(scenario: Option<PathBuf>, out: Option<PathBuf>) -> Result<()> {
    let scenario = user_or_default(scenario.as_deref(), "datasets/scenarios/room-32-32-4.toml");
    let mut r = Results::create("cp-sipp", out.as_deref())?;
    crate::repro_sipp::run(&scenario, r.dir())?;
    r.file("frames.png");
    r.file("run.gif");
    r.file("run.mcap");
    r.file("plan.json");
    r.finish(
        None,
        json!({"scenario": display_path(&scenario), "planner": "cp-sipp", "inflation_miscoverage": 0.05}),
        json!({"time": "steps", "distance": "cells"}),
        json!({"figure": "frames.png", "animation": "run.gif", "log": "run.mcap", "data": "plan.json"}),
    )?;
    Ok(())
}

fn quantile_table(
    scores: Option<PathBuf>,
    dt: f64,
    miscoverage: &[String],
    title: &str,
    out: Option<PathBuf>,
) -> Result<()> {
    let (dir, figure) = match out.as_deref() {
        Some(p) => {
            let p = user_path(p);
            let dir = p.parent().map(PathBuf::from).unwrap_or_else(|| ".".into());
            let name = p
                .file_name()
                .and_then(|n| n.to_str())
                .unwrap_or("quantile-table.png")
                .to_string();
            (Some(dir), name)
        }
        None => (None, "quantile-table.png".to_string()),
    };
    let mut r = Results::create("quantile-table", dir.as_deref())?;
    let (table, source) = match scores {
        Some(s) => {
            let s = user_path(&s);
            (
                ScoreTable::read_csv(&s).with_context(|| s.display().to_string())?,
                display_path(&s),
            )
        }
        None => {
            let tracks = Tracks::read(cpnav_predict::eth_ucy_dir().join("biwi_eth.txt"))?;
            let lstm = cpnav_predict::lstm::LstmPredictor::shipped(Scene::Eth);
            let cal = calibration_scores(
                &tracks,
                PredictionSource::Model {
                    predictor: &lstm,
                    observe: 8,
                },
                12,
                10,
                FrameSelection::default(),
            )?;
            let t = cal.table()?;
            t.write_csv_file(r.file("eth-lstm-scores.csv"))?;
            (
                t,
                "shipped LSTM (ETH held out) on datasets/eth-ucy/biwi_eth.txt".into(),
            )
        }
    };
    let levels = miscoverage
        .iter()
        .map(|s| s.parse::<Miscoverage>())
        .collect::<Result<Vec<_>, _>>()?;
    let quantiles = CalibratedScores::new(&table).quantile_table(&levels)?;
    let fig = r.file(&figure);
    cpnav_viz::quantile_table_figure(&quantiles, dt, &fig, title)?;
    let data =
        json!({"scores": source, "samples": table.samples(), "dt_seconds": dt, "table": quantiles});
    r.write_json(
        &PathBuf::from(&figure)
            .with_extension("json")
            .display()
            .to_string(),
        &data,
    )?;
    r.finish(
        None,
        json!({"scores": source, "dt_seconds": dt, "miscoverage": miscoverage, "title": title}),
        json!({"quantile": "m", "horizon": "steps of dt_seconds"}),
        data,
    )?;
    Ok(())
}

/// `rrt-figure`'s own options, parsed from a command line so its module stays as it is.
#[derive(Debug, Parser)]
struct RrtFigureCli {
    #[command(flatten)]
    args: crate::rrt_figure::Args,
}

fn rrt_figure(out: Option<PathBuf>) -> Result<()> {
    let mut r = Results::create("rrt-figure", out.as_deref())?;
    let dir = r.dir().display().to_string();
    let cli = RrtFigureCli::try_parse_from([
        "rrt-figure",
        "--out",
        &dir,
        "--scenario",
        &crate::results::workspace_root()
            .join("datasets/scenarios/acp-rrt-paper.toml")
            .display()
            .to_string(),
    ])?;
    crate::rrt_figure::run(cli.args)?;
    for f in [
        "acp-rrt-frames.png",
        "acp-rrt-confidence.png",
        "acp-rrt-figure.json",
    ] {
        r.file(f);
    }
    r.finish(
        Some(7),
        json!({"scenario": "datasets/scenarios/acp-rrt-paper.toml", "frames": [0, 25, 45]}),
        json!({"time": "steps", "distance": "world units", "confidence": "probability"}),
        json!({"frames": "acp-rrt-frames.png", "confidence": "acp-rrt-confidence.png"}),
    )?;
    Ok(())
}

fn planner_table(seeds: u64) -> Result<()> {
    crate::planner_table::run(crate::planner_table::Args {
        seeds,
        threads: 2,
        out: None,
        shard: None,
        no_timings: false,
    })
}

/// Runs the task.
pub fn run(args: Args) -> Result<()> {
    match args.figure {
        Name::All { planner_seeds } => all(planner_seeds),
        Name::CpSipp { scenario, out } => cp_sipp(scenario, out),
        Name::QuantileTable {
            scores,
            dt,
            miscoverage,
            title,
            out,
        } => quantile_table(scores, dt, &miscoverage, &title, out),
        Name::RrtFigure { out } => rrt_figure(out),
        Name::PlannerTable { seeds } => planner_table(seeds),
    }
}

fn all(planner_seeds: u64) -> Result<()> {
    let mut r = Results::create("repro", None)?;
    let levels: Vec<String> = ["0.01", "0.05", "0.1", "0.2", "0.3"]
        .map(String::from)
        .to_vec();
    type Step = (&'static str, Box<dyn FnOnce() -> Result<()>>);
    let steps: Vec<Step> = vec![
        ("cp-sipp", Box::new(|| cp_sipp(None, None))),
        (
            "quantile-table",
            Box::new(move || {
                quantile_table(
                    None,
                    0.4,
                    &levels,
                    "Conformal quantile table (LSTM, ETH)",
                    None,
                )
            }),
        ),
        ("rrt-figure", Box::new(|| rrt_figure(None))),
        (
            "planner-table",
            Box::new(move || planner_table(planner_seeds)),
        ),
    ];
    let bar = ProgressBar::new(steps.len() as u64);
    bar.set_style(ProgressStyle::with_template(
        "repro [{elapsed_precise}] {bar:30} {pos}/{len} {msg}",
    )?);
    let mut timings = Vec::new();
    for (name, step) in steps {
        bar.set_message(name);
        let t = std::time::Instant::now();
        bar.suspend(step).with_context(|| format!("repro {name}"))?;
        let secs = t.elapsed().as_secs_f64();
        let files = crate::results::workspace_root()
            .join("results")
            .join(name)
            .join("metrics.json");
        let listed: serde_json::Value = std::fs::read(&files)
            .ok()
            .and_then(|b| serde_json::from_slice(&b).ok())
            .map(|m: serde_json::Value| m["files"].clone())
            .unwrap_or_default();
        timings.push(json!({"task": name, "seconds": secs, "folder": format!("results/{name}"), "files": listed}));
        bar.inc(1);
    }
    bar.finish_with_message("done");
    let mut md = String::from("| task | seconds | files |\n|---|---|---|\n");
    for t in &timings {
        md.push_str(&format!(
            "| {} | {:.1} | {} |\n",
            t["task"].as_str().unwrap_or_default(),
            t["seconds"].as_f64().unwrap_or(0.0),
            t["files"]
                .as_array()
                .map(|a| a
                    .iter()
                    .filter_map(|f| f.as_str())
                    .map(|f| format!("{}/{f}", t["folder"].as_str().unwrap_or_default()))
                    .collect::<Vec<_>>()
                    .join(", "))
                .unwrap_or_default()
        ));
    }
    eprint!("{md}");
    r.write_text("summary.md", &md)?;
    r.finish(
        None,
        json!({"planner_seeds": planner_seeds}),
        json!({"seconds": "wall time"}),
        json!({"tasks": timings}),
    )?;
    Ok(())
}
