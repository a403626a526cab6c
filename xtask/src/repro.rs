//! `cargo xtask repro <figure>`: reproduces the paper's figures under `results/`.

use crate::meta::{Meta, workspace_root};
use anyhow::{Context, Result};
use cpnav_conformal::{CalibratedScores, Miscoverage, ScoreTable};
use std::path::PathBuf;

/// Options of `cargo xtask repro`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    figure: Figure,
}

#[derive(Debug, clap::Subcommand)]
enum Figure {
    /// A CP-SIPP plan in four frames, obstacles inflated by the 95% quantile (paper Fig. 1).
    CpSipp {
        /// The grid scenario.
        #[arg(long, default_value = "datasets/scenarios/room-32-32-4.toml")]
        scenario: PathBuf,
        /// Output folder.
        #[arg(long, default_value = "results/cp-sipp")]
        out: PathBuf,
    },
    /// The conformal quantile table across horizons and confidence levels (paper Sec. 4.1).
    QuantileTable {
        /// Scores CSV (rows: calibration samples, columns: horizons).
        #[arg(long)]
        scores: PathBuf,
        /// Seconds per horizon step (ETH/UCY: 0.4 s).
        #[arg(long, default_value_t = 0.4)]
        dt: f64,
        /// Miscoverage levels, comma separated.
        #[arg(long, default_value = "0.01,0.05,0.1,0.2,0.3", value_delimiter = ',')]
        miscoverage: Vec<String>,
        /// Figure title.
        #[arg(long, default_value = "Conformal quantile table")]
        title: String,
        /// Output figure (.png or .svg); the data goes next to it as .json.
        #[arg(long, default_value = "results/quantile-table.png")]
        out: PathBuf,
    },
}

/// Runs the task.
pub fn run(args: Args) -> Result<()> {
    match args.figure {
        Figure::CpSipp { scenario, out } => {
            let root = workspace_root();
            crate::repro_sipp::run(&root.join(scenario), &root.join(out))
        }
        Figure::QuantileTable {
            scores,
            dt,
            miscoverage,
            title,
            out,
        } => {
            let root = workspace_root();
            let scores = if scores.is_relative() {
                root.join(scores)
            } else {
                scores
            };
            let out = if out.is_relative() {
                root.join(out)
            } else {
                out
            };
            let table = ScoreTable::read_csv(&scores)?;
            let levels = miscoverage
                .iter()
                .map(|s| s.parse::<Miscoverage>())
                .collect::<Result<Vec<_>, _>>()?;
            let quantiles = CalibratedScores::new(&table).quantile_table(&levels)?;
            if let Some(dir) = out.parent() {
                std::fs::create_dir_all(dir).with_context(|| dir.display().to_string())?;
            }
            cpnav_viz::quantile_table_figure(&quantiles, dt, &out, &title)?;
            let data = serde_json::json!({
                "figure": "quantile-table",
                "scores": scores.strip_prefix(&root).unwrap_or(&scores),
                "dt_seconds": dt,
                "units": "metres",
                "table": quantiles,
                "meta": Meta::now(),
            });
            let json = out.with_extension("json");
            std::fs::write(&json, serde_json::to_string_pretty(&data)?)?;
            eprintln!("wrote {} and {}", out.display(), json.display());
            Ok(())
        }
    }
}
