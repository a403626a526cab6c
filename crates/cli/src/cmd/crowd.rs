//! `cpnav crowd`: one run of the crowd-navigation protocol (ECP-MPC's, on ETH/UCY) with
//! ACP-RRT, the baseline RRT or receding-horizon CP-SIPP (`cpnav_crowd::run_crowd`; the
//! protocol and the JSON: `docs/crowd.md`).

use super::errln;
use super::source::predictor_name;
use super::{outln, parse_miscoverage, print_json};
use crate::error::{CliError, predictor_error};
use cpnav_conformal::online::{Method, PidSettings};
use cpnav_crowd::{
    Crowd, CrowdError, CrowdPlanner, CrowdScore, CrowdSettings, DEFAULT_ACP_STEP, Forecaster,
    MAX_EGOCENTRIC_WINDOW, RobotModel, SceneSpec, acp_settings, gate_method, run_crowd,
};
use cpnav_predict::{ExternalPredictions, Scene};
use std::path::PathBuf;

/// The largest `--iterations` (RRT iterations per replan; the default 1000 keeps a whole
/// 100-step run under a second).
pub const MAX_ITERATIONS: usize = 100_000;

/// The scenes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SceneName {
    /// ETH (`biwi_eth.txt`).
    Eth,
    /// HOTEL (`biwi_hotel.txt`).
    Hotel,
    /// UNIV (`students003.txt`).
    Univ,
    /// ZARA1 (`crowds_zara01.txt`).
    Zara1,
    /// ZARA2 (`crowds_zara02.txt`).
    Zara2,
}

impl SceneName {
    fn scene(self) -> Scene {
        match self {
            SceneName::Eth => Scene::Eth,
            SceneName::Hotel => Scene::Hotel,
            SceneName::Univ => Scene::Univ,
            SceneName::Zara1 => Scene::Zara1,
            SceneName::Zara2 => Scene::Zara2,
        }
    }
}

/// The planners.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PlannerName {
    /// ACP-RRT: motions checked against the conformally inflated forecasts.
    AcpRrt,
    /// The baseline RRT: raw forecasts, the conformal margin checked after planning.
    Rrt,
    /// Receding-horizon CP-SIPP on the rasterised scene, confidence from the online layer.
    CpSipp,
    /// ACP-MPC: the robot's own command sequences checked against the conformally inflated forecasts.
    AcpMpc,
    /// ECP-MPC as its public evaluation runs it (egocentric score, ACI per candidate): a reference controller.
    EcpMpc,
}

/// The online conformal methods.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MethodName {
    /// The paper's calibration-free ACP (lambda times the crowd's running base).
    Acp,
    /// Split conformal on the warm-up's scores until the exchangeability gate rejects, then ACP.
    Gate,
    /// Split conformal on the warm-up's scores throughout.
    Split,
    /// Gibbs and Candes' adaptive conformal inference.
    Aci,
    /// Conformal PID control (quantile tracking with an integrator).
    Pid,
}

/// The nonconformity scores.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ScoreName {
    /// The largest prediction error over the pedestrians: one radius per horizon (the paper's).
    Max,
    /// ECP-MPC's egocentric score: how much closer the pedestrians came than predicted, one
    /// radius per position (acp-mpc with the method acp only).
    Egocentric,
    /// The max score with a first-seen pedestrian's error divided by its scale (measured on
    /// the other scenes): smaller regions around the others (acp-mpc only).
    Normalized,
}

/// Arguments of `cpnav crowd`.
#[derive(Debug, clap::Args)]
#[command(group(clap::ArgGroup::new("source").required(true).args(["predictor", "predictions"])))]
pub struct Args {
    /// The scene.
    #[arg(long, value_enum)]
    scene: SceneName,
    /// The planner.
    #[arg(long, value_enum)]
    planner: PlannerName,
    /// Predictor: `cv`, `linear`, `lstm` (the shipped model trained without the scene),
    /// `lstm:MODEL` (a safetensors file), or `oracle` (the pedestrians' true future positions:
    /// a bound on what any predictor can give, not a predictor).
    #[arg(long)]
    predictor: Option<String>,
    /// Predictions CSV `frame,ped,horizon,x,y` (e.g. the Trajectron++ predictions on ETH)
    /// instead of a predictor; a pedestrian it lacks is predicted by constant velocity.
    #[arg(long)]
    predictions: Option<PathBuf>,
    /// Sample index the run starts at (the protocol's are 100, 200, 300; UNIV: 100).
    #[arg(long, default_value_t = 100, allow_hyphen_values = true)]
    start_index: usize,
    /// Target miscoverage A in (0, 1) of every horizon's region, read exactly from its text.
    #[arg(long, default_value = "0.1", allow_hyphen_values = true)]
    miscoverage: String,
    /// Seed of the RRT's sampling and the gate's permutations.
    #[arg(long, default_value_t = 0, allow_hyphen_values = true)]
    seed: u64,
    /// Print one JSON object instead of a summary.
    #[arg(long)]
    json: bool,
    /// Also write the run as an MCAP log for Foxglove (pedestrians, forecasts and conformal
    /// discs, robot, plan and trail, per-step metrics; 0.4 log seconds per step;
    /// docs/mcap.md); stdout is unchanged.
    #[arg(long)]
    mcap: Option<PathBuf>,
    /// The labelled holonomic variant (0.8 m/s in any direction) instead of the unicycle.
    #[arg(long)]
    holonomic: bool,
    /// The online conformal method.
    #[arg(long, value_enum, default_value_t = MethodName::Acp)]
    method: MethodName,
    /// The nonconformity score of the regions (docs/crowd.md) [default: max; egocentric, the
    /// only one, for ecp-mpc].
    #[arg(long, value_enum)]
    score: Option<ScoreName>,
    /// `--score egocentric`: the latest N predictions whose truth is known make its quantile
    /// [default: 50; 15 for ecp-mpc, as its published evaluation].
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    score_window: Option<usize>,
    /// Step size: ACP's kappa (also after the gate's switch), ACI's gamma.
    #[arg(long, default_value_t = DEFAULT_ACP_STEP, allow_hyphen_values = true)]
    step_size: f64,
    /// RRT iterations per replan.
    #[arg(long, default_value_t = 1000, allow_hyphen_values = true)]
    iterations: usize,
    /// ACP-MPC: choose among the sequences clear of the raw forecasts (no conformal margin)
    /// over their first N steps, when any meets the certificate depth (at most 12) [default:
    /// 0, off].
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    clear_depth: Option<usize>,
    /// ACP-RRT: the time depth (steps) a partial branch should reach.
    #[arg(long, default_value_t = 3.0, allow_hyphen_values = true)]
    commit: f64,
    /// CP-SIPP: the grid's cell side in metres (default: a diagonal move per step is 0.8 m/s).
    #[arg(long, allow_hyphen_values = true)]
    cell: Option<f64>,
    /// A step cap below the scene's (100; UNIV 300); a larger one exits 2.
    #[arg(long, allow_hyphen_values = true)]
    max_steps: Option<usize>,
    /// Leave the per-step log out of the JSON.
    #[arg(long)]
    no_log: bool,
    /// Keep every step's forecasts in the log.
    #[arg(long)]
    log_predictions: bool,
}

/// The one mapping of a crowd run's errors (exit 2 for bad input, 1 otherwise); `predictor`
/// is the `--predictor` text (`None` with `--predictions`).
fn crowd_error(e: CrowdError, predictor: Option<&str>, tracks: &std::path::Path) -> CliError {
    match e {
        CrowdError::Predict(p) => predictor_error(p, predictor, tracks),
        CrowdError::Conformal(c) => c.into(),
        CrowdError::Sampling(s) => s.into(),
        CrowdError::Discrete(d) => d.into(),
        CrowdError::StartPastData { .. } => CliError::input(format!("--start-index: {e}")),
        CrowdError::BadParameter {
            ref name,
            ref value,
            ref reason,
        } => match crowd_flag(name, value) {
            Some(flag) => CliError::input(format!("{flag}: {reason}")),
            None => CliError::input(e),
        },
    }
}

/// The option of `cpnav crowd` that sets a crowd run's parameter `name` to `value`, as the
/// user typed it (`None` for a parameter no option sets).
fn crowd_flag(name: &str, value: &str) -> Option<String> {
    let with_value = |flag: &str| Some(format!("{flag} {value}"));
    match name {
        "max-steps" => with_value("--max-steps"),
        "start-index" => with_value("--start-index"),
        "score" => with_value("--score"),
        "score-window" => with_value("--score-window"),
        "method" => with_value("--method"),
        "planner" => with_value("--planner"),
        "cell" => with_value("--cell"),
        "iterations" => with_value("--iterations"),
        "miscoverage" => with_value("--miscoverage"),
        "rrt.commit" => with_value("--commit"),
        "mpc.clear_depth" => with_value("--clear-depth"),
        "robot" if value == "holonomic" => Some("--holonomic".into()),
        _ => None,
    }
}

impl Args {
    fn method(&self) -> Result<Method, CliError> {
        let step = self.step_size;
        if !(step.is_finite() && step > 0.0) {
            return Err(CliError::input(format!(
                "--step-size {step}: must be finite and > 0"
            )));
        }
        Ok(match self.method {
            MethodName::Acp => Method::Acp(acp_settings(step)),
            MethodName::Gate => gate_method(step, self.seed),
            MethodName::Split => Method::Split,
            MethodName::Aci => Method::Aci { step },
            MethodName::Pid => Method::Pid(PidSettings::default()),
        })
    }
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), CliError> {
    if let Some(file) = &args.mcap {
        super::mcap::check_path(file)?;
    }
    let miscoverage = parse_miscoverage("--miscoverage", &args.miscoverage)?;
    let method = args.method()?;
    if !(args.commit.is_finite() && args.commit >= 0.0) {
        return Err(CliError::input(format!(
            "--commit {}: must be finite and >= 0",
            args.commit
        )));
    }
    if args.iterations == 0 || args.iterations > MAX_ITERATIONS {
        return Err(CliError::input(format!(
            "--iterations {}: must be in 1..={MAX_ITERATIONS} (see docs/limits.md)",
            args.iterations
        )));
    }
    if args.max_steps == Some(0) {
        return Err(CliError::input("--max-steps 0: must be >= 1"));
    }
    let scene = args.scene.scene();
    let spec = SceneSpec::of(scene);
    let tracks = spec.tracks_path();
    let crowd = Crowd::load(spec).map_err(|e| crowd_error(e, None, &tracks))?;
    let (forecaster, label) = match (&args.predictor, &args.predictions) {
        (Some(name), _) if name == "oracle" => (Forecaster::oracle(&crowd), name.clone()),
        (Some(name), _) => {
            // the crowd takes the oracle too: the list names it
            let parsed = predictor_name(name).map_err(|_| {
                CliError::input(format!(
                    "--predictor: unknown predictor {name:?}: expected cv, linear, lstm, \
                     lstm:MODEL or oracle"
                ))
            })?;
            let model = parsed
                .build_for_scene(scene)
                .map_err(|e| CliError::input(format!("--predictor {name}: {e}")))?;
            (Forecaster::Model(model), name.clone())
        }
        (None, Some(file)) => {
            let ext = ExternalPredictions::read(file)
                .map_err(|e| CliError::from(e).context("--predictions"))?;
            // a file for another scene would leave every pedestrian to the constant-velocity
            // fallback without a word: refuse it
            let frames = crowd.tracks();
            if !frames.frames().any(|f| ext.has_frame(f)) {
                return Err(CliError::input(format!(
                    "--predictions: {}: no frame of {} has a prediction (predictions for another scene?)",
                    file.display(),
                    tracks.display()
                )));
            }
            if let Some(w) = ext.mismatch_warning(frames, file, &tracks) {
                errln!("cpnav: warning: {w}");
            }
            let label = format!("predictions:{}", file.display());
            (Forecaster::External(ext), label)
        }
        (None, None) => return Err(CliError::input("--predictor or --predictions is needed")),
    };
    let planner = match args.planner {
        PlannerName::AcpRrt => CrowdPlanner::AcpRrt,
        PlannerName::Rrt => CrowdPlanner::Rrt,
        PlannerName::CpSipp => CrowdPlanner::CpSipp,
        PlannerName::AcpMpc => CrowdPlanner::AcpMpc,
        PlannerName::EcpMpc => CrowdPlanner::EcpMpc,
    };
    let mut settings = CrowdSettings::new(planner, miscoverage, &label);
    settings.method = method;
    settings.seed = args.seed;
    settings.robot = if args.holonomic {
        RobotModel::Holonomic
    } else {
        RobotModel::Unicycle
    };
    settings.options.iterations = args.iterations;
    settings.options.rrt.commit = args.commit;
    if let Some(depth) = args.clear_depth {
        if planner != CrowdPlanner::AcpMpc {
            return Err(CliError::input(format!(
                "--clear-depth {depth}: needs --planner acp-mpc"
            )));
        }
        settings.options.mpc.clear_depth = depth;
    }
    if let Some(cell) = args.cell {
        if !(cell.is_finite() && cell > 0.0) {
            return Err(CliError::input(format!(
                "--cell {cell}: must be finite and > 0"
            )));
        }
        settings.options.cell = cell;
    }
    // the planner's own score and window unless given (ECP-MPC's is egocentric over 15; the
    // library refuses what ECP-MPC cannot run: another score, the holonomic robot, a method)
    if let Some(score) = args.score {
        settings.score = match score {
            ScoreName::Max => CrowdScore::Max,
            ScoreName::Egocentric => CrowdScore::Egocentric,
            ScoreName::Normalized => CrowdScore::Normalized,
        };
    }
    match (settings.score, args.score_window) {
        (CrowdScore::Max | CrowdScore::Normalized, Some(w)) => {
            return Err(CliError::input(format!(
                "--score-window {w}: needs --score egocentric"
            )));
        }
        (CrowdScore::Egocentric, Some(w)) if !(1..=MAX_EGOCENTRIC_WINDOW).contains(&w) => {
            return Err(CliError::input(format!(
                "--score-window {w}: must be in 1..={MAX_EGOCENTRIC_WINDOW}"
            )));
        }
        (CrowdScore::Egocentric, Some(w)) => settings.score_window = w,
        (_, None) => {}
    }
    if planner != CrowdPlanner::EcpMpc && settings.score == CrowdScore::Egocentric {
        if args.planner != PlannerName::AcpMpc {
            return Err(CliError::input(
                "--score egocentric: needs --planner acp-mpc (the only planner with a radius per position)",
            ));
        }
        if args.method != MethodName::Acp {
            return Err(CliError::input(
                "--score egocentric: needs --method acp (its lambda scales the egocentric quantile)",
            ));
        }
    }
    settings.max_steps = args.max_steps;
    // the log draws the forecasts: kept for it, left out of the JSON as without --mcap
    settings.record_predictions = args.log_predictions || args.mcap.is_some();
    let mut report = run_crowd(&crowd, args.start_index, forecaster.source(), &settings)
        .map_err(|e| crowd_error(e, args.predictor.as_deref(), &tracks))?;
    if let Some(file) = &args.mcap {
        cpnav_viz::mcap::write_crowd_run(
            &crowd,
            &report,
            cpnav_viz::mcap::Clock::seconds_per_step(cpnav_crowd::protocol::STEP_SECONDS),
            file,
        )
        .map_err(|e| super::mcap::write_error(file, e))?;
        if !args.log_predictions {
            for s in &mut report.log {
                s.predictions = None;
            }
        }
    }
    if args.no_log {
        report.log.clear();
    }
    if args.json {
        return print_json(&report);
    }
    let m = &report.miscoverage;
    outln!(
        "{} {}{} from sample {}: reached = {}, exit time = {} steps, collision ratio = {:.3} (along the motion {:.3}), infeasible ratio = {:.3}",
        report.scene,
        report.planner,
        // the egocentric score reports its window, the normalized one its name, and ACP-MPC
        // its clear depth when set; the max score says nothing
        [
            report
                .score_window
                .map(|w| format!("egocentric score, window {w}")),
            (report.score == CrowdScore::Normalized).then(|| "normalized score".to_string()),
            (settings.options.mpc.clear_depth > 0)
                .then(|| format!("clear depth {}", settings.options.mpc.clear_depth)),
        ]
        .into_iter()
        .flatten()
        .reduce(|a, b| format!("{a}, {b}"))
        .map_or(String::new(), |s| format!(" ({s})")),
        report.start_index,
        report.reached,
        report.exit_time,
        report.collision_ratio,
        report.motion_collision_ratio,
        report.infeasible_ratio
    );
    outln!(
        "miscoverage: target {}, realised {} over {} scored regions; degraded steps {}, warm-up collisions {}",
        m.target,
        m.realized.map_or("-".to_string(), |x| format!("{x:.3}")),
        m.issued.scored.iter().sum::<usize>(),
        report.degraded_steps,
        report.warmup_collision_steps
    );
    if let Some(c) = report.candidate_miscoverage {
        outln!(
            "ecp-mpc: miscoverage over every candidate and horizon (the rate its published figure counts, undiluted) {c:.3}"
        );
    }
    Ok(())
}
