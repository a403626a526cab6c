//! `cargo xtask train-predictor`: trains the five leave-one-scene-out Seq2Seq LSTMs and writes
//! `crates/predict/models/lstm-<scene>.safetensors` (the scene is the held-out one; the
//! faer predictor compiles these in) plus `results/train-predictor/metrics.json` (timings and losses).
//!
//! Training needs burn, which only the `train` feature builds (`cargo xtask` itself stays
//! lean): without it the task re-runs itself as
//! `cargo run --release -p xtask --features train -- train-predictor ...`.

use anyhow::{Context, Result};
#[cfg(feature = "train")]
use cpnav_predict::lstm::{Architecture, TrainConfig, train};
use cpnav_predict::{SampleSpec, Tracks, eth_ucy_dir, samples};
#[cfg(feature = "train")]
use cpnav_predict::{Scene, models_dir};
#[cfg(feature = "train")]
use indicatif::{ProgressBar, ProgressStyle};
#[cfg(feature = "train")]
use std::time::Instant;

/// Options of `train-predictor`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Adam steps per split.
    #[arg(long, default_value_t = 3000)]
    steps: usize,
    /// Samples per step.
    #[arg(long, default_value_t = 64)]
    batch: usize,
    /// LSTM hidden size.
    #[arg(long, default_value_t = 64)]
    hidden: usize,
    /// Embedding size.
    #[arg(long, default_value_t = 32)]
    embed: usize,
    /// Initial learning rate (cosine decay to 1e-4).
    #[arg(long, default_value_t = 3e-3)]
    learning_rate: f64,
    /// Seed (each split uses seed + its index).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Only these held-out scenes (eth, hotel, univ, zara1, zara2); all by default.
    #[arg(long, value_delimiter = ',')]
    scenes: Vec<String>,
    /// Output folder of the models.
    #[arg(long)]
    out: Option<std::path::PathBuf>,
}

/// Samples of several ETH/UCY files.
pub fn samples_of(files: &[&str], spec: SampleSpec) -> Result<Vec<cpnav_predict::Sample>> {
    let mut all = Vec::new();
    for f in files {
        let path = eth_ucy_dir().join(f);
        let tracks = Tracks::read(&path).with_context(|| format!("reading {}", path.display()))?;
        all.extend(samples(&tracks, spec)?);
    }
    Ok(all)
}

/// Runs the task: re-runs `cargo xtask` with the `train` feature unless it has it. The
/// re-run starts in the workspace root, so it gets the parsed options back, with `--out`
/// resolved against the current folder first (it was taken from the root).
#[cfg(not(feature = "train"))]
pub fn run(args: Args) -> Result<()> {
    let mut cmd: Vec<String> = [
        "run",
        "--release",
        "-p",
        "xtask",
        "--features",
        "train",
        "--",
        "train-predictor",
    ]
    .map(String::from)
    .to_vec();
    cmd.extend(args.as_arguments());
    let refs: Vec<&str> = cmd.iter().map(String::as_str).collect();
    crate::cargo(&refs)
}

impl Args {
    /// The options as command-line arguments, `--out` made absolute from the current folder.
    #[cfg_attr(
        feature = "train",
        expect(dead_code, reason = "used by the re-run only")
    )]
    fn as_arguments(&self) -> Vec<String> {
        let mut out = vec![
            format!("--steps={}", self.steps),
            format!("--batch={}", self.batch),
            format!("--hidden={}", self.hidden),
            format!("--embed={}", self.embed),
            // `{}` writes the shortest text that parses back to the same f64
            format!("--learning-rate={}", self.learning_rate),
            format!("--seed={}", self.seed),
        ];
        if !self.scenes.is_empty() {
            out.push(format!("--scenes={}", self.scenes.join(",")));
        }
        if let Some(dir) = &self.out {
            out.push(format!(
                "--out={}",
                crate::results::user_path(dir).display()
            ));
        }
        out
    }
}

/// Runs the task.
#[cfg(feature = "train")]
pub fn run(args: Args) -> Result<()> {
    let scenes: Vec<Scene> = if args.scenes.is_empty() {
        Scene::ALL.to_vec()
    } else {
        args.scenes
            .iter()
            .map(|s| Scene::from_name(s).with_context(|| format!("unknown scene {s}")))
            .collect::<Result<_>>()?
    };
    let out_dir = args
        .out
        .as_deref()
        .map_or_else(models_dir, crate::results::user_path);
    std::fs::create_dir_all(&out_dir)?;
    let spec = SampleSpec::default();
    let mut report = Vec::new();
    let total = Instant::now();
    for scene in scenes {
        let index = Scene::ALL.iter().position(|&s| s == scene).unwrap_or(0) as u64;
        let train_files = scene.training_files();
        let data = samples_of(&train_files, spec)?;
        let config = TrainConfig {
            architecture: Architecture {
                hidden: args.hidden,
                embed: args.embed,
            },
            steps: args.steps,
            batch: args.batch,
            learning_rate: args.learning_rate,
            seed: args.seed + index,
            ..TrainConfig::default()
        };
        let bar = ProgressBar::new(args.steps as u64);
        bar.set_style(ProgressStyle::with_template(
            "{prefix:>6} [{elapsed_precise}] {bar:40} {pos}/{len} steps, loss {msg} (ETA {eta})",
        )?);
        bar.set_prefix(scene.to_string());
        let t0 = Instant::now();
        let mut losses = Vec::new();
        let mut model = train(&data, &config, |step, loss| {
            if loss.is_finite() {
                losses.push((step, loss));
                bar.set_message(format!("{loss:.4} m^2"));
            }
            bar.inc(1);
        })?;
        let seconds = t0.elapsed().as_secs_f64();
        bar.finish();
        model.set_info("held_out", scene.name());
        model.set_info("training_files", train_files.join(","));
        let path = out_dir.join(scene.model_file_name());
        model.save(&path)?;
        eprintln!(
            "{scene}: {} training samples, {} parameters, {seconds:.1} s -> {}",
            data.len(),
            model.num_params(),
            path.display()
        );
        report.push(serde_json::json!({
            "held_out": scene.name(),
            "training_files": train_files,
            "training_samples": data.len(),
            "parameters": model.num_params(),
            "config": config,
            "train_seconds": seconds,
            "ms_per_step": 1e3 * seconds / args.steps as f64,
            "loss_m2": losses,
            "model": path,
        }));
    }
    crate::results::Results::create("train-predictor", None)?.finish(
        Some(args.seed),
        serde_json::json!({"steps": args.steps, "batch": args.batch, "hidden": args.hidden,
                           "embed": args.embed, "learning_rate": args.learning_rate}),
        serde_json::json!({"loss": "m^2", "time": "s"}),
        serde_json::json!({"total_seconds": total.elapsed().as_secs_f64(), "splits": report}),
    )?;
    Ok(())
}

#[cfg(all(test, not(feature = "train")))]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, clap::Parser)]
    struct Wrapper {
        #[command(flatten)]
        args: Args,
    }

    fn parse(args: &[&str]) -> Args {
        Wrapper::parse_from(std::iter::once("train-predictor").chain(args.iter().copied())).args
    }

    #[test]
    fn the_re_run_gets_the_same_options_with_out_made_absolute() {
        let args = parse(&[
            "--steps",
            "7",
            "--learning-rate",
            "0.0031",
            "--scenes",
            "eth,zara2",
            "--out",
            "models-here",
        ]);
        let again: Vec<String> = args.as_arguments();
        let back = parse(&again.iter().map(String::as_str).collect::<Vec<_>>());
        assert_eq!(
            (back.steps, back.batch, back.hidden, back.embed, back.seed),
            (7, 64, 64, 32, 1)
        );
        assert_eq!(back.learning_rate, 0.0031);
        assert_eq!(back.scenes, ["eth", "zara2"]);
        let out = back.out.expect("--out");
        assert!(out.is_absolute(), "{}", out.display());
        assert_eq!(out, std::env::current_dir().unwrap().join("models-here"));
        // without --out, none is passed: the re-run writes to the models folder
        assert!(
            parse(&[])
                .as_arguments()
                .iter()
                .all(|a| !a.starts_with("--out"))
        );
    }
}
