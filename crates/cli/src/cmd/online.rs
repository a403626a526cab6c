//! `cpnav online`: online conformal prediction on a real stream, the way a robot meets it.
//!
//! The samples are exactly `cpnav calibrate`'s (same options), in frame order; sample `j`'s
//! score of horizon `h` becomes known at frame `f_j + 10 h`. The first `--warmup` samples only
//! calibrate; every later sample gets a radius per horizon from what is known at its frame
//! and is scored against it (`cpnav_conformal::online::replay`).

use super::errln;
use super::source::SourceArgs;
use super::{outln, print_json};
use crate::cmd::parse_miscoverage;
use crate::error::CliError;
use cpnav_conformal::online::{
    AcpBase, AcpSettings, GateSettings, Method, PidSettings, StreamReport, replay,
};

/// The methods.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MethodName {
    /// Split-conformal quantiles of the warm-up scores.
    Split,
    /// Gibbs and Candes' adaptive conformal inference.
    Aci,
    /// The paper's calibration-free ACP (lambda times the warm-up quantile).
    Acp,
    /// Conformal PID control: quantile tracking with an integrator.
    Pid,
    /// Split until the exchangeability gate rejects, then ACP.
    Gate,
}

/// ACP's base.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum BaseName {
    /// The split quantile of the warm-up scores.
    Calibrated,
    /// The split quantile of every score known so far.
    Running,
    /// The split quantile of the latest `--acp-window` known scores.
    Window,
}

/// Arguments of `cpnav online`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    source: SourceArgs,
    /// Target miscoverage A in (0, 1), read exactly from its decimal text.
    #[arg(long, allow_hyphen_values = true)]
    miscoverage: String,
    /// The online method.
    #[arg(long, value_enum)]
    method: MethodName,
    /// Samples that only calibrate before scoring starts.
    #[arg(long, default_value_t = 50, allow_hyphen_values = true)]
    warmup: usize,
    /// Step size: ACI's gamma, ACP's kappa (default 0.05; see docs/online.md for the choice).
    #[arg(long, allow_hyphen_values = true)]
    step_size: Option<f64>,
    /// ACP: lambda_1.
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    lambda0: f64,
    /// ACP: lower clip of lambda.
    #[arg(long, default_value_t = 0.01, allow_hyphen_values = true)]
    lambda_min: f64,
    /// ACP: upper clip of lambda.
    #[arg(long, default_value_t = 100.0, allow_hyphen_values = true)]
    lambda_max: f64,
    /// ACP: what lambda multiplies.
    #[arg(long, value_enum, default_value_t = BaseName::Calibrated)]
    acp_base: BaseName,
    /// ACP with `--acp-base window`: how many of the latest known scores.
    #[arg(long, default_value_t = 100, allow_hyphen_values = true)]
    acp_window: usize,
    /// PID: quantile-tracking step, relative to the warm-up quantile.
    #[arg(long, default_value_t = PidSettings::default().lr, allow_hyphen_values = true)]
    pid_lr: f64,
    /// PID: integrator gain, relative to the warm-up quantile (0: no integrator).
    #[arg(long, default_value_t = PidSettings::default().k_i, allow_hyphen_values = true)]
    pid_ki: f64,
    /// PID: the integrator's saturation constant.
    #[arg(long, default_value_t = PidSettings::default().c_sat, allow_hyphen_values = true)]
    pid_csat: f64,
    /// Gate: the horizon whose scores are tested.
    #[arg(long, default_value_t = 1, allow_hyphen_values = true)]
    gate_horizon: usize,
    /// Gate: newly known scores per test.
    #[arg(long, default_value_t = 50, allow_hyphen_values = true)]
    gate_window: usize,
    /// Gate: level alpha_gate (spent as alpha_gate / 2^k on the k-th test).
    #[arg(long, default_value_t = 0.05, allow_hyphen_values = true)]
    gate_level: f64,
    /// Gate: block length of the permutation test (default: automatic, from the warm-up
    /// scores' dependence).
    #[arg(long, allow_hyphen_values = true)]
    block: Option<usize>,
    /// Gate: permutations per test.
    #[arg(long, default_value_t = 999, allow_hyphen_values = true)]
    permutations: usize,
    /// Gate: seed of the permutations.
    #[arg(long, default_value_t = 0, allow_hyphen_values = true)]
    seed: u64,
    /// Print one JSON object instead of a summary.
    #[arg(long)]
    json: bool,
}

impl Args {
    fn method(&self) -> Result<Method, CliError> {
        let positive = |name: &str, x: f64| {
            if x.is_finite() && x > 0.0 {
                Ok(x)
            } else {
                Err(CliError::input(format!(
                    "{name} {x}: must be finite and > 0"
                )))
            }
        };
        let acp = |step: f64| -> Result<AcpSettings, CliError> {
            let s = AcpSettings {
                step: positive("--step-size", step)?,
                lambda0: positive("--lambda0", self.lambda0)?,
                lambda_min: positive("--lambda-min", self.lambda_min)?,
                lambda_max: positive("--lambda-max", self.lambda_max)?,
                base: match self.acp_base {
                    BaseName::Calibrated => AcpBase::Calibrated,
                    BaseName::Running => AcpBase::Running,
                    BaseName::Window => AcpBase::Window(self.acp_window),
                },
            };
            if s.lambda_max < s.lambda_min {
                return Err(CliError::input(format!(
                    "--lambda-max {}: must be >= --lambda-min {}",
                    s.lambda_max, s.lambda_min
                )));
            }
            if !(s.lambda_min <= s.lambda0 && s.lambda0 <= s.lambda_max) {
                return Err(CliError::input(format!(
                    "--lambda0 {} must lie in [--lambda-min {}, --lambda-max {}]",
                    s.lambda0, s.lambda_min, s.lambda_max
                )));
            }
            Ok(s)
        };
        Ok(match self.method {
            MethodName::Split => Method::Split,
            MethodName::Aci => Method::Aci {
                step: positive("--step-size", self.step_size.unwrap_or(0.05))?,
            },
            MethodName::Acp => Method::Acp(acp(self.step_size.unwrap_or(0.05))?),
            MethodName::Pid => Method::Pid(PidSettings {
                lr: self.pid_lr,
                k_i: self.pid_ki,
                c_sat: positive("--pid-csat", self.pid_csat)?,
            }),
            MethodName::Gate => {
                if !(1..=self.source.horizon).contains(&self.gate_horizon) {
                    return Err(CliError::input(format!(
                        "--gate-horizon {} must be in 1..=--horizon {}",
                        self.gate_horizon, self.source.horizon
                    )));
                }
                if !(self.gate_level > 0.0 && self.gate_level < 1.0) {
                    return Err(CliError::input(format!(
                        "--gate-level {} must be in (0, 1)",
                        self.gate_level
                    )));
                }
                if self.gate_window < 2 || self.gate_window > 1_000_000 {
                    return Err(CliError::input("--gate-window must be in 2..=1000000"));
                }
                if self.permutations == 0 || self.permutations > 1_000_000 {
                    return Err(CliError::input("--permutations must be in 1..=1000000"));
                }
                if self.block == Some(0) {
                    return Err(CliError::input("--block must be >= 1"));
                }
                Method::Gate {
                    gate: GateSettings {
                        horizon: self.gate_horizon,
                        window: self.gate_window,
                        level: self.gate_level,
                        block: self.block,
                        permutations: self.permutations,
                        seed: self.seed,
                    },
                    acp: acp(self.step_size.unwrap_or(0.05))?,
                }
            }
        })
    }
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), CliError> {
    let miscoverage = parse_miscoverage("--miscoverage", &args.miscoverage)?;
    let method = args.method()?;
    let cal = args.source.samples()?;
    if args.warmup >= cal.rows.len() {
        return Err(CliError::input(format!(
            "--warmup {} leaves none of the {} samples of {} to score",
            args.warmup,
            cal.rows.len(),
            args.source.tracks.display()
        )));
    }
    let gate = match &method {
        Method::Gate { gate, .. } => Some(*gate),
        _ => None,
    };
    let report: StreamReport = replay(
        &cal.frames,
        &cal.rows,
        args.warmup,
        method,
        miscoverage,
        args.source.frame_step,
    )?;
    // as `cpnav gate` warns of a test that cannot reject: the gate's later batches cannot
    if let (Some(g), Some(state)) = (gate, &report.gate)
        && let Some(w) = g.exhausted_warning(state)
    {
        errln!("cpnav online: warning: {w}");
    }
    if args.json {
        return print_json(&report);
    }
    outln!(
        "{} on {}: {} samples, {} scored (warm-up {}), target miscoverage {}",
        report.method,
        args.source.tracks.display(),
        report.samples,
        report.scored,
        args.warmup,
        report.miscoverage
    );
    outln!("horizon  realized  mean radius  hindsight  infinite");
    for h in 0..report.realized.len() {
        outln!(
            "{:>7}  {:>8.4}  {:>11}  {:>9.4}  {:>8}",
            h + 1,
            report.realized[h],
            super::fmt_opt(report.mean_radius[h]),
            report.hindsight_radius[h],
            report.infinite[h]
        );
    }
    if let Some(j) = report.switched_at {
        outln!("the gate switched to ACP at sample {j}");
    }
    Ok(())
}
