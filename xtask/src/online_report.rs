//! `cargo xtask online-report`: `cpnav online`'s experiment on every ETH/UCY scene: the
//! realised miscoverage per horizon and the mean radius of split, ACI, ACP, PID and the gate at
//! two targets, the first half of each stream as warm-up, for CV and the LSTM (and the
//! Trajectron++ predictions on ETH). Writes `results/online-report/metrics.json` and
//! `results/online-report/table.md`.

use anyhow::{Result, anyhow};
use cpnav_conformal::Miscoverage;
use cpnav_conformal::online::{
    AcpSettings, GateSettings, Method, PidSettings, StreamReport, replay,
};
use cpnav_predict::{
    ExternalPredictions, FrameSelection, PredictionSource, PredictorName, Scene, Tracks,
    calibration_scores, datasets_dir, eth_ucy_dir,
};
use rayon::prelude::*;
use serde_json::json;
use std::fmt::Write;
use std::path::PathBuf;

/// Options of the task.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// ACI's step.
    #[arg(long, default_value_t = 0.05)]
    aci_step: f64,
    /// ACP's step (kappa).
    #[arg(long, default_value_t = 0.05)]
    acp_step: f64,
    /// Output folder (default `results/online-report`).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// The streams: (label, tracks file, predictor label).
fn streams() -> Vec<(&'static str, &'static str, &'static str)> {
    let files = [
        ("eth", "biwi_eth.txt"),
        ("hotel", "biwi_hotel.txt"),
        ("univ (students001)", "students001.txt"),
        ("univ (students003)", "students003.txt"),
        ("zara1", "crowds_zara01.txt"),
        ("zara2", "crowds_zara02.txt"),
    ];
    let mut out = Vec::new();
    for (scene, file) in files {
        for p in ["cv", "lstm"] {
            out.push((scene, file, p));
        }
    }
    out.push(("eth", "biwi_eth.txt", "trajectron"));
    out
}

fn methods(args: &Args) -> Vec<Method> {
    let acp = AcpSettings {
        step: args.acp_step,
        ..AcpSettings::default()
    };
    vec![
        Method::Split,
        Method::Aci {
            step: args.aci_step,
        },
        Method::Acp(acp),
        Method::Pid(PidSettings::default()),
        Method::Gate {
            gate: GateSettings::default(),
            acp,
        },
    ]
}

/// Runs the task.
pub fn run(args: Args) -> Result<()> {
    let started = std::time::Instant::now();
    let targets = ["0.1", "0.05"];
    let jobs = streams();
    let results: Vec<(String, String, usize, Vec<StreamReport>)> = jobs
        .par_iter()
        .map(|&(scene, file, p)| -> Result<_> {
            let path = eth_ucy_dir().join(file);
            let tracks = Tracks::read(&path)?;
            let external;
            let model;
            let source = if p == "trajectron" {
                external =
                    ExternalPredictions::read(datasets_dir().join("trajectron/biwi_eth.csv"))?;
                PredictionSource::External(&external)
            } else {
                let name: PredictorName = p.parse()?;
                model = match Scene::of_tracks_file(&path) {
                    Some(s) => name.build_for_scene(s)?,
                    None => name.build(&path)?,
                };
                PredictionSource::Model {
                    predictor: model.as_ref(),
                    observe: 8,
                }
            };
            let cal = calibration_scores(&tracks, source, 12, 10, FrameSelection::default())?;
            let warmup = cal.rows.len() / 2;
            let mut reports = Vec::new();
            for a in targets {
                let a: Miscoverage = a.parse().map_err(|e| anyhow!("{e}"))?;
                for m in methods(&args) {
                    reports.push(replay(&cal.frames, &cal.rows, warmup, m, a, 10)?);
                }
            }
            eprintln!("online-report: {scene} {p}: {} samples", cal.rows.len());
            Ok((scene.to_string(), p.to_string(), cal.rows.len(), reports))
        })
        .collect::<Result<Vec<_>>>()?;
    // the table: per stream and target, per method: max |realized - a| over horizons, the
    // horizon-12 mean radius over the hindsight radius, infinite radii
    let mut md = String::new();
    let _ = writeln!(
        md,
        "| scene | predictor | a | method | realized min..max over h | max abs(realized - a) | mean radius h12 / hindsight h12 | infinite radii |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|");
    let mut rows = Vec::new();
    for (scene, p, n, reports) in &results {
        for r in reports {
            let (lo, hi) = r
                .realized
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                    (a.min(x), b.max(x))
                });
            let dev = r
                .realized
                .iter()
                .map(|x| (x - r.miscoverage).abs())
                .fold(0.0, f64::max);
            let k = r.realized.len() - 1;
            let ratio = r.mean_radius[k].map(|m| m / r.hindsight_radius[k]);
            let inf: usize = r.infinite.iter().sum();
            let _ = writeln!(
                md,
                "| {scene} | {p} | {} | {} | {lo:.3}..{hi:.3} | {dev:.3} | {} | {inf} |",
                r.miscoverage,
                r.method,
                ratio.map_or("-".into(), |x| format!("{x:.2}")),
            );
            rows.push(json!({
                "scene": scene, "predictor": p, "samples": n, "report": r,
                "max_abs_deviation": dev, "radius_ratio_h12": ratio,
            }));
        }
    }
    let mut w =
        crate::results::Results::create("online-report", args.out.as_deref())?.since(started);
    w.write_text("table.md", &md)?;
    w.finish(
        None,
        json!({"warmup": "first half of each stream", "aci_step": args.aci_step,
               "acp_step": args.acp_step, "pid": PidSettings::default(),
               "gate": GateSettings::default(), "targets": targets}),
        json!({"radius": "m", "delay": "10 frames per horizon"}),
        json!({"wall_s": started.elapsed().as_secs_f64(), "rows": rows}),
    )?;
    Ok(())
}
