//! `cargo xtask predict-report`: ADE/FDE of CV, linear and the LSTM on the five scenes, split-CP
//! coverage within a scene and across scenes, inference time per frame. Writes
//! `results/predict-report/metrics.json`.

use anyhow::{Context, Result};
use cpnav_conformal::{Miscoverage, RateBand, ScoreTable};
use cpnav_predict::lstm::LstmPredictor;
use cpnav_predict::{
    ConstantVelocity, ExternalPredictions, FrameSelection, LinearFit, PredictionSource, Predictor,
    SampleSpec, Scene, Tracks, calibration_scores, coverage, datasets_dir, eth_ucy_dir, evaluate,
    models_dir, scene_coverage,
};
use serde_json::{Value, json};
use std::time::Instant;

/// Options of `predict-report`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Random half/half calibration/test splits per scene for the mean coverage.
    #[arg(long, default_value_t = 200)]
    splits: usize,
    /// Seed of the random splits.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

fn tracks_of(scene: Scene) -> Result<Vec<Tracks>> {
    scene
        .test_files()
        .iter()
        .map(|f| Tracks::read(eth_ucy_dir().join(f)).with_context(|| format!("reading {f}")))
        .collect()
}

/// Per-frame score rows of a scene (all its files) with one predictor.
fn scene_rows(tracks: &[Tracks], p: &dyn Predictor) -> Result<Vec<Vec<f64>>> {
    let mut rows = Vec::new();
    for t in tracks {
        let src = PredictionSource::Model {
            predictor: p,
            observe: 8,
        };
        rows.extend(calibration_scores(t, src, 12, 10, FrameSelection::default())?.rows);
    }
    Ok(rows)
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

fn cov(cal: &[Vec<f64>], test: &[Vec<f64>], a: Miscoverage) -> Result<Vec<f64>> {
    Ok(coverage(
        &ScoreTable::from_rows(cal)?,
        &ScoreTable::from_rows(test)?,
        a,
    )?
    .coverage)
}

/// Coverage checks within one scene (`cpnav_predict::scene_coverage`) at two levels, with the
/// band of `cpnav_conformal::RateBand::split_coverage_random_splits` (4 sd).
fn within_scene(rows: &[Vec<f64>], args: &Args, salt: u64) -> Result<Value> {
    let mut out = serde_json::Map::new();
    for a_text in ["0.05", "0.1"] {
        let a: Miscoverage = a_text.parse()?;
        let c = scene_coverage(rows, a, args.splits, args.seed ^ salt)?;
        let band =
            RateBand::split_coverage_random_splits(c.n_calibration, a, args.splits, c.n_test, 4.0)?;
        out.insert(
            a_text.to_string(),
            json!({
                "n_calibration_random": c.n_calibration,
                "band": [band.lower, band.upper],
                "interleaved_frames": c.interleaved_frames,
                "first_half_vs_second_half": c.first_half_vs_second_half,
                "random_halves_mean": c.random_halves_mean,
                "random_halves_mean_over_horizons": c.random_mean_over_horizons(),
                "interleaved_mean_over_horizons": mean(&c.interleaved_frames),
                "time_split_mean_over_horizons": mean(&c.first_half_vs_second_half),
            }),
        );
    }
    Ok(Value::Object(out))
}

/// Runs the task.
pub fn run(args: Args) -> Result<()> {
    let started = Instant::now();
    let spec = SampleSpec::default();
    let mut ade_table = Vec::new();
    let mut per_scene = serde_json::Map::new();
    let mut lstm_rows = Vec::new();
    let mut cv_rows = Vec::new();
    let mut models = Vec::new();
    for (si, scene) in Scene::ALL.into_iter().enumerate() {
        eprintln!("{scene} ...");
        let tracks = tracks_of(scene)?;
        let test = crate::train_predictor::samples_of(scene.test_files(), spec)?;
        let model_path = models_dir().join(scene.model_file_name());
        let lstm = LstmPredictor::load(&model_path)?;
        let predictors: [(&str, &dyn Predictor); 3] = [
            ("cv", &ConstantVelocity),
            ("linear", &LinearFit),
            ("lstm", &lstm),
        ];
        let mut row = serde_json::Map::new();
        row.insert("scene".into(), json!(scene.name()));
        row.insert("samples".into(), json!(test.len()));
        for (name, p) in predictors {
            let t0 = Instant::now();
            let e = evaluate(&test, p)?;
            row.insert(
                name.into(),
                json!({"ade": e.ade, "fde": e.fde, "per_horizon": e.per_horizon,
                       "eval_ms_per_sample": t0.elapsed().as_secs_f64() * 1e3 / test.len() as f64}),
            );
        }
        ade_table.push(Value::Object(row));
        // per-frame scores and inference time per frame
        let t0 = Instant::now();
        let rows = scene_rows(&tracks, &lstm)?;
        let lstm_ms_per_frame = t0.elapsed().as_secs_f64() * 1e3 / rows.len() as f64;
        let t0 = Instant::now();
        let crows = scene_rows(&tracks, &ConstantVelocity)?;
        let cv_ms_per_frame = t0.elapsed().as_secs_f64() * 1e3 / crows.len() as f64;
        per_scene.insert(
            scene.name().into(),
            json!({
                "frames": rows.len(),
                "lstm_ms_per_frame": lstm_ms_per_frame,
                "cv_ms_per_frame": cv_ms_per_frame,
                "coverage_lstm": within_scene(&rows, &args, si as u64)?,
                "coverage_cv": within_scene(&crows, &args, 100 + si as u64)?,
            }),
        );
        lstm_rows.push(rows);
        cv_rows.push(crows);
        models.push(lstm);
    }
    // averages
    let avg = |pred: &str, key: &str| {
        mean(
            &ade_table
                .iter()
                .map(|r| r[pred][key].as_f64().unwrap_or(f64::NAN))
                .collect::<Vec<_>>(),
        )
    };
    let average = json!({
        "cv": {"ade": avg("cv", "ade"), "fde": avg("cv", "fde")},
        "linear": {"ade": avg("linear", "ade"), "fde": avg("linear", "fde")},
        "lstm": {"ade": avg("lstm", "ade"), "fde": avg("lstm", "fde")},
    });
    // drift: calibrate on scene X, test on scene Y. CV: same predictor everywhere. LSTM: the
    // model that held out Y, calibrated on X's frames with it.
    let mut drift = Vec::new();
    for (xi, x) in Scene::ALL.into_iter().enumerate() {
        let x_tracks = tracks_of(x)?;
        for (yi, y) in Scene::ALL.into_iter().enumerate() {
            if xi == yi {
                continue;
            }
            let cal_lstm = scene_rows(&x_tracks, &models[yi])?;
            for a_text in ["0.05", "0.1"] {
                let a: Miscoverage = a_text.parse()?;
                let c_cv = cov(&cv_rows[xi], &cv_rows[yi], a)?;
                let c_lstm = cov(&cal_lstm, &lstm_rows[yi], a)?;
                drift.push(json!({
                    "miscoverage": a.value(), "calibration": x.name(), "test": y.name(),
                    "cv_coverage": c_cv, "cv_mean": mean(&c_cv),
                    "lstm_coverage": c_lstm, "lstm_mean": mean(&c_lstm),
                }));
            }
        }
    }
    // the external Trajectron++ predictions on ETH
    let eth = Tracks::read(eth_ucy_dir().join("biwi_eth.txt"))?;
    let ext = ExternalPredictions::read(datasets_dir().join("trajectron/biwi_eth.csv"))?;
    let trows = calibration_scores(
        &eth,
        PredictionSource::External(&ext),
        12,
        10,
        FrameSelection::default(),
    )?
    .rows;
    let trajectron = json!({"frames": trows.len(), "coverage": within_scene(&trows, &args, 999)?});
    crate::results::Results::create("predict-report", None)?
        .since(started)
        .finish(
            Some(args.seed),
            json!({"random_splits": args.splits, "observe": 8, "horizon": 12, "frame_step": 10}),
            json!({"error": "m", "time": "ms"}),
            json!({
                "ade_fde": ade_table,
                "average": average,
                "scenes": per_scene,
                "drift": drift,
                "trajectron_eth": trajectron,
            }),
        )?;
    eprintln!("average: {average}");
    Ok(())
}
