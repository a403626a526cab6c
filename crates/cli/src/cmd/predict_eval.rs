//! `cpnav predict-eval`: ADE/FDE (metres) of a predictor on a tracks file.

use super::print_json;
use crate::cmd::source::{predict_error, predictor_name};
use crate::error::CliError;
use cpnav_predict::{PredictorName, SampleSpec, Tracks, evaluate, samples};
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `cpnav predict-eval`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// ETH/UCY tracks file.
    #[arg(long)]
    tracks: PathBuf,
    /// Predictor: `cv`, `linear`, `lstm` or `lstm:MODEL`.
    #[arg(long)]
    predictor: String,
    /// Observed positions per sample.
    #[arg(long, default_value_t = 8)]
    observe: usize,
    /// Predicted positions per sample.
    #[arg(long, default_value_t = 12)]
    horizon: usize,
    /// Print one JSON object instead of a summary.
    #[arg(long)]
    json: bool,
}

#[derive(serde::Serialize)]
struct Output {
    predictor: String,
    samples: usize,
    horizon: usize,
    ade: f64,
    fde: f64,
    per_horizon: Vec<f64>,
    predict_ms: f64,
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), CliError> {
    if args.observe < 2 || args.horizon == 0 {
        return Err(CliError::input("--observe must be >= 2 and --horizon >= 1"));
    }
    let name: PredictorName = predictor_name(&args.predictor)?;
    let tracks = Tracks::read(&args.tracks).map_err(predict_error)?;
    let predictor = name.build(&args.tracks).map_err(predict_error)?;
    let spec = SampleSpec {
        observe: args.observe,
        horizon: args.horizon,
        ..SampleSpec::default()
    };
    let s = samples(&tracks, spec);
    if s.is_empty() {
        return Err(CliError::input(format!(
            "{}: no pedestrian has {} observed and {} future positions",
            args.tracks.display(),
            args.observe,
            args.horizon
        )));
    }
    let t0 = Instant::now();
    let e = evaluate(&s, predictor.as_ref()).map_err(predict_error)?;
    let out = Output {
        predictor: args.predictor,
        samples: e.samples,
        horizon: args.horizon,
        ade: e.ade,
        fde: e.fde,
        per_horizon: e.per_horizon,
        predict_ms: t0.elapsed().as_secs_f64() * 1e3,
    };
    if args.json {
        return print_json(&out);
    }
    println!(
        "{} on {}: {} samples, ADE {:.3} m, FDE {:.3} m",
        out.predictor,
        args.tracks.display(),
        out.samples,
        out.ade,
        out.fde
    );
    Ok(())
}
