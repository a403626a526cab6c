//! `cpnav predict-eval`: ADE/FDE (metres) of a predictor on a tracks file.

use super::{outln, print_json};
use crate::cmd::source::predictor_name;
use crate::error::{CliError, predictor_error};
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
    /// Report `predict_ms` as null, so that equal inputs give byte-identical output (the
    /// timing is the only part that varies between runs).
    #[arg(long)]
    no_timings: bool,
}

#[derive(serde::Serialize)]
struct Output {
    predictor: String,
    samples: usize,
    horizon: usize,
    ade: f64,
    fde: f64,
    per_horizon: Vec<f64>,
    /// The predictions' wall time (`None` with `--no-timings`).
    predict_ms: Option<f64>,
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), CliError> {
    let spec = SampleSpec {
        observe: args.observe,
        horizon: args.horizon,
        ..SampleSpec::default()
    };
    spec.validate()?;
    if args.observe < 2 {
        return Err(CliError::input(format!(
            "--observe {}: must be >= 2 (a velocity needs two positions)",
            args.observe
        )));
    }
    let name: PredictorName = predictor_name(&args.predictor)?;
    let tracks = Tracks::read(&args.tracks)?;
    let predictor = name
        .build(&args.tracks)
        .map_err(|e| predictor_error(e, Some(&args.predictor), &args.tracks))?;
    let s = samples(&tracks, spec)?;
    if s.is_empty() {
        return Err(CliError::input(format!(
            "{}: no pedestrian has {} observed and {} future positions",
            args.tracks.display(),
            args.observe,
            args.horizon
        )));
    }
    let t0 = Instant::now();
    let e = evaluate(&s, predictor.as_ref())
        .map_err(|e| predictor_error(e, Some(&args.predictor), &args.tracks))?;
    let out = Output {
        predictor: args.predictor,
        samples: e.samples,
        horizon: args.horizon,
        ade: e.ade,
        fde: e.fde,
        per_horizon: e.per_horizon,
        predict_ms: (!args.no_timings).then(|| t0.elapsed().as_secs_f64() * 1e3),
    };
    if args.json {
        return print_json(&out);
    }
    outln!(
        "{} on {}: {} samples, ADE {:.3} m, FDE {:.3} m",
        out.predictor,
        args.tracks.display(),
        out.samples,
        out.ade,
        out.fde
    );
    Ok(())
}
