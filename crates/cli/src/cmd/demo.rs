//! `cpnav demo`: the whole method in one command, on the bundled data.
//!
//! 1. Calibration (paper Sec. 2.1): the shipped Seq2Seq LSTM (trained without ETH) predicts
//!    12 steps (4.8 s) ahead on the real ETH pedestrians (`datasets/eth-ucy/biwi_eth.txt`);
//!    each frame's score is `R(h) = max_i |pred_i(h) - true_i(h)|` and the split-conformal
//!    quantile `C_h^{(1-a)}` is read off per horizon.
//! 2. CP-SIPP (Sec. 3.1): the MovingAI map `room-32-32-4` with its moving obstacles, every
//!    obstacle inflated by the ETH quantiles (one cell read as one metre, one grid step as one
//!    prediction step; horizons past 12 use the radius of horizon 12).
//! 3. ACP-RRT (Sec. 3.2, 4.2): the paper's three-obstacle scenario in closed loop, ACP-RRT and
//!    the baseline RRT with the same seed.
//!
//! It prints a short summary on stdout, writes the figures (PNG, GIF) and two MCAP logs into
//! `--out`, and prints their paths. Progress goes to stderr.

use super::errln;
use super::outln;
use crate::error::CliError;
use cpnav_conformal::{CalibratedScores, ConfidenceForm, Miscoverage};
use cpnav_discrete::{Planner, load_scenario as load_grid, plan};
use cpnav_predict::{FrameSelection, PredictionSource, PredictorName, Tracks, calibration_scores};
use cpnav_sampling::{PlannerKind, RunOptions, load_scenario as load_rrt, run_closed_loop};
use cpnav_viz::mcap::Clock;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Arguments of `cpnav demo`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Folder for the figures and MCAP logs (created if missing).
    #[arg(long, default_value = "cpnav-demo")]
    out: PathBuf,
    /// The seed of the closed-loop runs.
    #[arg(long, default_value_t = 7)]
    seed: u64,
    /// A smaller run for tests (every 10th ETH frame, 300 RRT iterations, 40 closed-loop steps,
    /// no GIF); the same steps and outputs otherwise.
    #[arg(long)]
    quick: bool,
}

/// The confidence levels of the quantile figure.
const FIGURE_MISCOVERAGES: [&str; 4] = ["0.05", "0.1", "0.2", "0.3"];

fn progress(start: Instant, what: std::fmt::Arguments<'_>) {
    errln!("[{:6.1} s] {what}", start.elapsed().as_secs_f64());
}

fn viz(e: cpnav_viz::VizError) -> CliError {
    match e {
        cpnav_viz::VizError::Io { file, source } => {
            CliError::input(format!("--out: {file}: {source}"))
        }
        other => CliError::Other(anyhow::anyhow!("{other}")),
    }
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), CliError> {
    let start = Instant::now();
    if args.out.exists() && !args.out.is_dir() {
        return Err(CliError::input(format!(
            "--out {}: exists and is not a folder",
            args.out.display()
        )));
    }
    std::fs::create_dir_all(&args.out)
        .map_err(|e| CliError::input(format!("--out {}: {e}", args.out.display())))?;
    let data = cpnav_predict::datasets_dir();
    let data = data.canonicalize().unwrap_or(data);
    let out = |name: &str| args.out.join(name);
    let mut written: Vec<PathBuf> = Vec::new();

    // 1. calibration on real ETH errors with the shipped LSTM
    let tracks_path = data.join("eth-ucy/biwi_eth.txt");
    progress(
        start,
        format_args!("calibrating the shipped LSTM on {}", tracks_path.display()),
    );
    let tracks = Tracks::read(&tracks_path)?;
    let name: PredictorName = "lstm"
        .parse()
        .map_err(|e| CliError::from(e).context("lstm"))?;
    let model = name.build(&tracks_path)?;
    let horizon = 12;
    let selection = FrameSelection {
        start: None,
        end: None,
        stride: if args.quick { 10 } else { 1 },
    };
    let cal = calibration_scores(
        &tracks,
        PredictionSource::Model {
            predictor: model.as_ref(),
            observe: 8,
        },
        horizon,
        cpnav_predict::FRAME_STEP,
        selection,
    )?;
    let table = cal.table()?;
    let scores = CalibratedScores::new(&table);
    let levels = FIGURE_MISCOVERAGES
        .iter()
        .map(|s| s.parse::<Miscoverage>())
        .collect::<Result<Vec<_>, _>>()?;
    let quantiles = scores.quantile_table(&levels)?;
    let fig = out("eth-lstm-quantiles.png");
    cpnav_viz::quantile_table_figure(
        &quantiles,
        cpnav_predict::SAMPLE_PERIOD_S,
        &fig,
        "ETH, shipped LSTM: conformal radius per horizon",
    )
    .map_err(viz)?;
    written.push(fig);
    let q95 = levels[0];
    let radius = |h: usize| scores.quantile(h, q95).finite().unwrap_or(f64::INFINITY);
    outln!(
        "calibration: {} ETH frames, LSTM errors; 95% conformal radius {:.2} m at 0.4 s, {:.2} m at 4.8 s",
        table.samples(),
        radius(1),
        radius(horizon)
    );

    // 2. CP-SIPP on a MovingAI map, obstacles inflated by the ETH quantiles
    let grid_path = data.join("scenarios/room-32-32-4.toml");
    progress(
        start,
        format_args!("planning with CP-SIPP on {}", grid_path.display()),
    );
    let mut problem = load_grid(&grid_path, ConfidenceForm::FiniteSample)?;
    problem.scores = scores.clone();
    let planned = plan(&problem, Planner::CpSipp)?;
    match planned.report.as_ref() {
        Some(report) => {
            let k = report.steps.len() - 1;
            if let Some(w) = problem.calibration_warning(k) {
                errln!("cpnav demo: warning: {w}");
            }
            outln!(
                "cp-sipp on room-32-32-4: arrival {k} steps, every step at confidence >= {} (lowest {:.3}), union bound on any collision {:.3}, {} expansions",
                planned.min_confidence,
                report.lowest_confidence,
                report.violation_bound,
                planned.expanded
            );
            // the discs drawn are those of the confidence the plan keeps at every step
            let kept = Miscoverage::new(((1.0 - planned.min_confidence) * 1e6).round() / 1e6)?;
            let fig = out("cp-sipp-frames.png");
            cpnav_viz::grid_frames(&problem, report, kept, &[0, k / 3, 2 * k / 3, k], &fig)
                .map_err(viz)?;
            written.push(fig);
            if !args.quick {
                let gif = out("cp-sipp.gif");
                cpnav_viz::grid_animation(&problem, report, kept, 150, &gif).map_err(viz)?;
                written.push(gif);
            }
            let log = out("cp-sipp.mcap");
            cpnav_viz::mcap::write_grid_plan(&problem, report, Clock::seconds_per_step(1.0), &log)
                .map_err(viz)?;
            written.push(log);
        }
        None => outln!(
            "cp-sipp on room-32-32-4: no path at confidence >= {}",
            planned.min_confidence
        ),
    }

    // 3. ACP-RRT and the baseline among moving obstacles
    let rrt_path = data.join("scenarios/acp-rrt-paper.toml");
    let mut scenario = load_rrt(&rrt_path)?;
    if args.quick {
        scenario.planner.iterations = scenario.planner.iterations.min(300);
        scenario.max_steps = scenario.max_steps.min(40);
    }
    let options = RunOptions {
        timings: false,
        snapshots: true,
        record_predictions: false,
    };
    let mut runs = Vec::new();
    for kind in [PlannerKind::AcpRrt, PlannerKind::Rrt] {
        progress(
            start,
            format_args!(
                "closed loop with {} on {} (seed {})",
                kind.name(),
                rrt_path.display(),
                args.seed
            ),
        );
        let report = run_closed_loop(&scenario, kind, args.seed, options)?;
        outln!(
            "{}: reached {}, {} steps, {} collisions, min clearance {:.2} m, gate switched at {}",
            kind.name(),
            report.reached,
            report.steps,
            report.collisions,
            report.min_clearance,
            report
                .gate
                .switched_at
                .map_or("-".to_string(), |t| format!("t = {t}"))
        );
        runs.push(report);
    }
    let (acp, rrt) = (&runs[0], &runs[1]);
    let fig = out("acp-rrt-frames.png");
    cpnav_viz::rrt_frames(&scenario, acp, &[0, 25, 45], &fig).map_err(viz)?;
    written.push(fig);
    let fig = out("acp-rrt-confidence.png");
    cpnav_viz::confidence_curves(&[("ACP-RRT", acp), ("baseline RRT", rrt)], &fig).map_err(viz)?;
    written.push(fig);
    let log = out("acp-rrt.mcap");
    cpnav_viz::mcap::write_closed_loop(&scenario, acp, Clock::default(), &log).map_err(viz)?;
    written.push(log);

    progress(start, format_args!("done"));
    outln!("wrote (open the .mcap files in Foxglove, channels in docs/mcap.md):");
    for p in &written {
        outln!("  {}", display(p));
    }
    Ok(())
}

fn display(p: &Path) -> String {
    p.display().to_string()
}
