//! `cargo xtask crowd`: the crowd-navigation benchmark (ECP-MPC's protocol on ETH/UCY) for
//! every scene, start, planner and predictor, written to `results/crowd/`:
//!
//! - `table.md`: per scene and the mean over scenes, beside the published figures;
//! - `metrics.json`: the same with every run's summary, the parameters, units, git revision,
//!   host, seed and wall time;
//! - `gif/PREDICTOR-SCENE-PLANNER-START.gif`: one animation per run of the first seed
//!   (`--no-gifs` to skip).
//!
//! Defaults: the LSTM and constant velocity on all five scenes, the Trajectron++ predictions on
//! ETH (the only scene they exist for), ACP-RRT, the baseline RRT, CP-SIPP and ACP-MPC, the
//! unicycle, one seed. `--seeds N` runs every start with seeds `S..S+N` (the RRTs sample;
//! CP-SIPP and ACP-MPC give the same run for every seed unless `--gate` draws permutations),
//! and the table's means are then over seeds and starts. `--planner` picks planners;
//! `--starts` replaces every scene's starts (held-out starts: the protocol's 13 runs are few,
//! so a variant is checked on others too; the tables say which starts they used). `--score
//! max,egocentric` adds ACP-MPC with ECP-MPC's egocentric score, labelled `acp-mpc
//! (egocentric)` (the other planners have one radius per horizon: they run with `max` only).

use crate::results::Results;
use anyhow::{Context, Result, anyhow, bail};
use cpnav_conformal::Miscoverage;
use cpnav_crowd::protocol::{
    GOAL_TOLERANCE, HORIZON, OBSERVE, PEDESTRIAN_RADIUS, ROBOT_RADIUS, STEP_SECONDS,
};
use cpnav_crowd::summary::{RunSummary, TableRow, table};
use cpnav_crowd::{
    Crowd, CrowdPlanner, CrowdReport, CrowdScore, CrowdSettings, RobotModel, SceneSpec,
    gate_method, run_crowd,
};
use cpnav_predict::{ExternalPredictions, PredictionSource, Predictor, Scene};
use cpnav_viz::{CrowdFrame, CrowdPedestrian, CrowdScene, crowd_animation};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde_json::json;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The predictors of the benchmark.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PredictorArg {
    /// Constant velocity.
    Cv,
    /// The shipped Seq2Seq LSTM trained without the scene.
    Lstm,
    /// The Trajectron++ predictions (ETH only).
    Trajectron,
    /// The true future positions: a bound on what any predictor can give (not in the default
    /// set).
    Oracle,
}

impl PredictorArg {
    fn name(self) -> &'static str {
        match self {
            PredictorArg::Cv => "cv",
            PredictorArg::Lstm => "lstm",
            PredictorArg::Trajectron => "trajectron",
            PredictorArg::Oracle => "oracle",
        }
    }
}

/// Options of the task.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scenes (default: all five).
    #[arg(long, value_delimiter = ',')]
    scene: Vec<String>,
    /// Predictors (default: cv and lstm on every scene, trajectron on ETH; `oracle`, the true
    /// future positions, only when named).
    #[arg(long, value_enum, value_delimiter = ',')]
    predictor: Vec<PredictorArg>,
    /// Target miscoverage.
    #[arg(long, default_value = "0.1")]
    miscoverage: String,
    /// The labelled holonomic variant instead of the unicycle.
    #[arg(long)]
    holonomic: bool,
    /// The gated pipeline (split until the gate rejects, then ACP) instead of ACP.
    #[arg(long)]
    gate: bool,
    /// Planners (default: all four): `acp-rrt`, `rrt`, `cp-sipp`, `acp-mpc`; and `ecp-mpc`,
    /// ECP-MPC as its public evaluation runs it (a reference, with its own egocentric score),
    /// only when named.
    #[arg(long, value_delimiter = ',', value_parser = planner_of)]
    planner: Vec<CrowdPlanner>,
    /// Nonconformity scores (default `max`): `max`, `egocentric` (ECP-MPC's, ACP-MPC only),
    /// `normalized` (first-seen pedestrians in units of their scale, ACP-MPC only).
    #[arg(long, value_delimiter = ',', value_parser = score_of)]
    score: Vec<CrowdScore>,
    /// ACP-MPC: choose among the sequences clear of the raw forecasts over their first N
    /// steps when any meets the certificate depth (`cpnav crowd --clear-depth`; 0: off).
    #[arg(long, value_name = "N", default_value_t = 0, value_parser = clap::value_parser!(u64).range(0..=12))]
    clear_depth: u64,
    /// Start sample indices for every scene instead of the protocol's (100, 200, 300; UNIV:
    /// 100): held-out starts, to see how much a result owes to the protocol's few runs. The
    /// tables then say so.
    #[arg(long, value_delimiter = ',')]
    starts: Vec<usize>,
    /// Seed of the RRTs (and the gate).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Seeds per start: `seed, seed + 1, ...` (the means are then over seeds and starts).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=100))]
    seeds: u64,
    /// Skip the animations.
    #[arg(long)]
    no_gifs: bool,
    /// Worker threads (the machine has 2 cores).
    #[arg(long, default_value_t = 2)]
    threads: usize,
    /// Output folder (default `results/crowd/` in the workspace; a relative path is taken from
    /// the current directory).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// The published controllers on this machine class (mean over the 3 runs of a scene; ranges
/// over scenes), from the issue that introduced the benchmark.
const PUBLISHED: &str =
    "| controller (target) | collision ratio | exit time | infeasible ratio | miscoverage |
|---|---|---|---|---|
| ACI-MPC (0.2) | 0.09-0.28 | 79-91 | 0.36-0.50 | 0.207-0.216 |
| ECP-MPC (0.1) | 0.04-0.10 | 42-65 | 0.08-0.24 | 0.095-0.120 |

Their evaluation counts collisions after the warm-up only: compare them with the `after
warm-up` column. Their miscoverage is the mean over every candidate path, not the executed
plan's regions (docs/crowd.md, \"How the published figures count\"). The `ecp-mpc` rows,
when run, are ECP-MPC rebuilt in this harness on the same runs (its `candidate_miscoverage`
in the JSON is the rate the published figure counts, before that figure's dilution by
zero-padded steps: docs/crowd.md).
";

fn planner_of(s: &str) -> Result<CrowdPlanner, String> {
    CrowdPlanner::from_name(s)
        .ok_or_else(|| format!("unknown planner `{s}` (acp-rrt, rrt, cp-sipp, acp-mpc, ecp-mpc)"))
}

fn score_of(s: &str) -> Result<CrowdScore, String> {
    CrowdScore::from_name(s)
        .ok_or_else(|| format!("unknown score `{s}` (max, egocentric, normalized)"))
}

/// The planner's label in the tables and file names: `acp-mpc (egocentric)` with the
/// egocentric score, `acp-mpc (normalized)` with the normalized one.
fn planner_label(planner: &str, score: CrowdScore) -> String {
    match score {
        CrowdScore::Egocentric | CrowdScore::Normalized
            if planner != CrowdPlanner::EcpMpc.name() =>
        {
            format!("{planner} ({})", score.name())
        }
        _ => planner.to_string(),
    }
}

/// The scores `planner` runs with among `scores`: ECP-MPC its own (egocentric), ACP-MPC
/// every one, the others the max score (one radius per horizon).
fn scores_of(planner: CrowdPlanner, scores: &[CrowdScore]) -> Vec<CrowdScore> {
    match planner {
        CrowdPlanner::EcpMpc => vec![CrowdScore::Egocentric],
        CrowdPlanner::AcpMpc => scores.to_vec(),
        _ => scores
            .iter()
            .copied()
            .filter(|&s| s == CrowdScore::Max)
            .collect(),
    }
}

/// The first value that repeats an earlier one.
fn repeated<T: Ord + Clone>(values: impl IntoIterator<Item = T>) -> Option<T> {
    let mut seen = std::collections::BTreeSet::new();
    values.into_iter().find(|v| !seen.insert(v.clone()))
}

/// Every run of the benchmark: predictor x scene x planner x score x start x seed (the
/// Trajectron++ predictions on ETH only, the egocentric score with ACP-MPC only;
/// `args.starts`, when given, replaces every scene's starts).
fn jobs(
    args: &Args,
    scenes: &[Scene],
    predictors: &[PredictorArg],
    planners: &[CrowdPlanner],
    scores: &[CrowdScore],
) -> Vec<Job> {
    let mut jobs = Vec::new();
    for &p in predictors {
        for &scene in scenes {
            if p == PredictorArg::Trajectron && scene != Scene::Eth {
                continue;
            }
            let starts = if args.starts.is_empty() {
                SceneSpec::of(scene).start_indices
            } else {
                &args.starts[..]
            };
            for &planner in planners {
                for score in scores_of(planner, scores) {
                    for &start in starts {
                        for seed in args.seed..args.seed.saturating_add(args.seeds) {
                            jobs.push(Job {
                                predictor: p,
                                scene,
                                planner,
                                score,
                                start,
                                seed,
                            });
                        }
                    }
                }
            }
        }
    }
    jobs
}

#[derive(Debug, PartialEq)]
struct Job {
    predictor: PredictorArg,
    scene: Scene,
    planner: CrowdPlanner,
    score: CrowdScore,
    start: usize,
    seed: u64,
}

fn gif_frames(crowd: &Crowd, report: &CrowdReport) -> Vec<CrowdFrame> {
    let spec = crowd.spec();
    let mut pose = spec.start;
    let mut trail = vec![pose.position()];
    let mut collision = false;
    let mut frames = Vec::with_capacity(report.log.len() + 1);
    for s in &report.log {
        let frame = s.frame - cpnav_crowd::protocol::FRAMES_PER_STEP;
        let forecasts = s.predictions.as_deref().unwrap_or(&[]);
        let pedestrians = crowd
            .pedestrians(frame)
            .iter()
            .map(|&(ped, p)| {
                let f = forecasts.iter().find(|f| f.ped == ped);
                CrowdPedestrian {
                    position: p,
                    forecast: f.map(|f| f.path.clone()).unwrap_or_default(),
                    // the normalized score's first-seen pedestrians have their own scale
                    ring_scale: match (f, &report.first_seen_scale) {
                        (Some(f), Some(rho)) => {
                            (1..=rho.len()).map(|h| f.region_scale(rho, h)).collect()
                        }
                        _ => Vec::new(),
                    },
                }
            })
            .collect();
        let label = s.guarantee.map_or("warm-up", |g| g.label());
        frames.push(CrowdFrame {
            caption: format!(
                "{} {} {} start {}: t = {} ({label}){}",
                report.scene.to_uppercase(),
                planner_label(report.planner, report.score),
                report.predictor,
                report.start_index,
                s.t,
                if collision { ", COLLISION" } else { "" }
            ),
            robot: pose.position(),
            heading: Some(pose.heading),
            collision,
            pedestrians,
            radii: s.used.clone(),
            plan: s.plan.clone(),
            trail: trail.clone(),
        });
        pose = s.pose;
        collision = s.collision;
        trail.push(pose.position());
    }
    frames
}

fn render(crowd: &Crowd, report: &CrowdReport, path: &Path) -> Result<()> {
    let b = crowd.bounds();
    let spec = crowd.spec();
    let scene = CrowdScene {
        min: b.min,
        max: b.max,
        robot_radius: ROBOT_RADIUS,
        pedestrian_radius: PEDESTRIAN_RADIUS,
        goal: spec.goal,
        goal_radius: GOAL_TOLERANCE,
        ring_horizons: vec![1, 4, 8, 12],
    };
    crowd_animation(&scene, &gif_frames(crowd, report), path, 520, 40)
        .map_err(|e| anyhow!("{}: {e}", path.display()))
}

fn fmt(x: f64) -> String {
    format!("{x:.3}")
}

fn markdown(rows: &[TableRow], title: &str) -> String {
    let mut s = format!(
        "### {title}\n\n| predictor | planner | scene | runs | reached | collision ratio | after warm-up | along motion | exit time | infeasible ratio | miscoverage | cornered |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n"
    );
    for r in rows {
        let bold = |x: String| {
            if r.scene == "mean" {
                format!("**{x}**")
            } else {
                x
            }
        };
        s += &format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} / {} |\n",
            r.predictor,
            r.planner,
            bold(r.scene.clone()),
            r.runs,
            r.reached,
            bold(fmt(r.collision_ratio)),
            fmt(r.collision_ratio_after_warmup),
            fmt(r.motion_collision_ratio),
            bold(format!("{:.1}", r.exit_time)),
            bold(fmt(r.infeasible_ratio)),
            r.miscoverage.map_or("-".into(), |m| bold(fmt(m))),
            r.cornered_collision_steps,
            r.collision_steps_after_warmup,
        );
    }
    s
}

/// Runs the task.
pub fn run(args: Args) -> Result<()> {
    let clock = Instant::now();
    let mut writer = Results::create("crowd", args.out.as_deref())?;
    let out = writer.dir().to_path_buf();
    let miscoverage: Miscoverage = args
        .miscoverage
        .parse()
        .map_err(|e| anyhow!("--miscoverage: {e}"))?;
    let scenes: Vec<Scene> = if args.scene.is_empty() {
        Scene::ALL.to_vec()
    } else {
        args.scene
            .iter()
            .map(|s| Scene::from_name(s).ok_or_else(|| anyhow!("--scene {s}: unknown scene")))
            .collect::<Result<_>>()?
    };
    let predictors: Vec<PredictorArg> = if args.predictor.is_empty() {
        vec![
            PredictorArg::Lstm,
            PredictorArg::Cv,
            PredictorArg::Trajectron,
        ]
    } else {
        args.predictor.clone()
    };
    // a repeated scene or predictor ran every job twice and doubled the table's counts
    if let Some(d) = repeated(scenes.iter().map(|s| s.name())) {
        bail!("--scene: {d} is given twice");
    }
    if let Some(d) = repeated(predictors.iter().map(|p| p.name())) {
        bail!("--predictor: {d} is given twice");
    }
    let trajectron_file = cpnav_predict::datasets_dir().join("trajectron/biwi_eth.csv");
    let trajectron = if predictors.contains(&PredictorArg::Trajectron) {
        Some(ExternalPredictions::read(&trajectron_file).context("the Trajectron++ predictions")?)
    } else {
        None
    };
    let mut crowds = Vec::new();
    for &s in &scenes {
        crowds.push((
            s,
            Crowd::load(SceneSpec::of(s)).map_err(|e| anyhow!("{s}: {e}"))?,
        ));
    }
    // the oracle of each scene, built once
    let oracles: Vec<(Scene, ExternalPredictions)> = if predictors.contains(&PredictorArg::Oracle) {
        crowds.iter().map(|(s, c)| (*s, c.oracle())).collect()
    } else {
        Vec::new()
    };
    let planners: Vec<CrowdPlanner> = if args.planner.is_empty() {
        CrowdPlanner::ALL.to_vec()
    } else {
        args.planner.clone()
    };
    if let Some(d) = repeated(args.starts.iter()) {
        bail!("--starts: {d} is given twice");
    }
    if let Some(d) = repeated(planners.iter().map(|p| p.name())) {
        bail!("--planner: {d} is given twice");
    }
    let scores: Vec<CrowdScore> = if args.score.is_empty() {
        vec![CrowdScore::Max]
    } else {
        args.score.clone()
    };
    if let Some(d) = repeated(scores.iter().map(|c| c.name())) {
        bail!("--score: {d} is given twice");
    }
    if args.gate && planners.contains(&CrowdPlanner::EcpMpc) {
        bail!("--gate: ecp-mpc runs its own ACI per candidate (leave it out, or drop --gate)");
    }
    if scores.contains(&CrowdScore::Egocentric) {
        if !planners.contains(&CrowdPlanner::AcpMpc) {
            bail!(
                "--score egocentric: needs acp-mpc among the planners (the only one with a radius per position)"
            );
        }
        if args.gate {
            bail!(
                "--score egocentric: needs ACP, not --gate (its lambda scales the egocentric quantile)"
            );
        }
    }
    if scores.contains(&CrowdScore::Normalized) && !planners.contains(&CrowdPlanner::AcpMpc) {
        bail!(
            "--score normalized: needs acp-mpc among the planners (the only one with a radius per pedestrian)"
        );
    }
    if args.clear_depth > 0 && !planners.contains(&CrowdPlanner::AcpMpc) {
        bail!("--clear-depth: needs acp-mpc among the planners");
    }
    let jobs = jobs(&args, &scenes, &predictors, &planners, &scores);
    if jobs.is_empty() {
        bail!("nothing to run (the Trajectron++ predictions exist for ETH only)");
    }
    std::fs::create_dir_all(out.join("gif"))?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.max(1))
        .build()?;
    let robot = if args.holonomic {
        RobotModel::Holonomic
    } else {
        RobotModel::Unicycle
    };
    let settings_of = |j: &Job| {
        let mut s = CrowdSettings::new(j.planner, miscoverage, j.predictor.name());
        s.robot = robot;
        s.score = j.score;
        s.seed = j.seed;
        // only ACP-MPC reads it; set for every job, so metrics.json's options say it
        s.options.mpc.clear_depth = args.clear_depth as usize;
        if args.gate {
            s.method = gate_method(cpnav_crowd::DEFAULT_ACP_STEP, j.seed);
        }
        s.record_predictions = !args.no_gifs && j.seed == args.seed;
        s
    };
    let bar = ProgressBar::new(jobs.len() as u64);
    bar.set_style(ProgressStyle::with_template(
        "crowd [{elapsed_precise}] {bar:40} {pos}/{len} runs, {msg} (ETA {eta})",
    )?);
    eprintln!(
        "cargo xtask crowd: {} runs on {} threads",
        jobs.len(),
        args.threads
    );
    let results: Vec<Result<RunSummary>> = pool.install(|| {
        jobs.par_iter()
            .map(|j| {
                let crowd = &crowds
                    .iter()
                    .find(|(s, _)| *s == j.scene)
                    .ok_or_else(|| anyhow!("scene not loaded"))?
                    .1;
                let lstm;
                let source = match j.predictor {
                    PredictorArg::Cv => PredictionSource::Model {
                        predictor: &cpnav_predict::ConstantVelocity as &dyn Predictor,
                        observe: OBSERVE,
                    },
                    PredictorArg::Lstm => {
                        lstm = cpnav_predict::lstm::LstmPredictor::shipped(j.scene);
                        PredictionSource::Model {
                            predictor: &lstm,
                            observe: OBSERVE,
                        }
                    }
                    PredictorArg::Trajectron => PredictionSource::External(
                        trajectron
                            .as_ref()
                            .ok_or_else(|| anyhow!("trajectron not loaded"))?,
                    ),
                    PredictorArg::Oracle => PredictionSource::External(
                        &oracles
                            .iter()
                            .find(|(s, _)| *s == j.scene)
                            .ok_or_else(|| anyhow!("oracle not built"))?
                            .1,
                    ),
                };
                let t0 = Instant::now();
                let label = planner_label(j.planner.name(), j.score);
                let report = run_crowd(crowd, j.start, source, &settings_of(j))
                    .map_err(|e| anyhow!("{} {label} {}: {e}", j.scene, j.start))?;
                let wall = t0.elapsed().as_secs_f64();
                let mut name = format!(
                    "{}-{}-{}-{}",
                    j.predictor.name(),
                    j.scene.name(),
                    j.score.tag(j.planner),
                    j.start
                );
                let first_seed = j.seed == args.seed;
                if !first_seed {
                    name += &format!("-seed{}", j.seed);
                }
                if !args.no_gifs && first_seed {
                    render(crowd, &report, &out.join("gif").join(format!("{name}.gif")))?;
                }
                bar.suspend(|| eprintln!(
                    "  {name}: exit {} collision {:.3} infeasible {:.3} miscoverage {} ({wall:.1} s)",
                    report.exit_time,
                    report.collision_ratio,
                    report.infeasible_ratio,
                    report.miscoverage.realized.map_or("-".into(), fmt)
                ));
                bar.set_message(name);
                bar.inc(1);
                let mut summary = RunSummary::of(&report, j.predictor.name(), wall);
                summary.planner = label;
                Ok(summary)
            })
            .collect()
    });
    bar.finish_and_clear();
    let runs: Vec<RunSummary> = results.into_iter().collect::<Result<_>>()?;
    let rows = table(&runs);
    let mut variant = format!(
        "{} robot, {}",
        robot.name(),
        if args.gate { "gate then ACP" } else { "ACP" }
    );
    if args.clear_depth > 0 {
        variant += &format!(", ACP-MPC clear depth {}", args.clear_depth);
    }
    let starts = if args.starts.is_empty() {
        "3 starts; UNIV: 1, `students003.txt`".to_string()
    } else {
        format!(
            "starts {} for every scene, not the protocol's; UNIV is `students003.txt`",
            args.starts
                .iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        )
    };
    let mut md = format!(
        "## Crowd navigation on ETH/UCY ({variant}, target miscoverage {})\n\nMean over the runs of a scene ({starts}{}), then over the scenes (**mean**). Generated by `cargo xtask crowd`.\n\n",
        miscoverage.value(),
        if args.seeds > 1 {
            format!(", x {} seeds from {}", args.seeds, args.seed)
        } else {
            String::new()
        }
    );
    for p in &predictors {
        let part: Vec<TableRow> = rows
            .iter()
            .filter(|r| r.predictor == p.name())
            .cloned()
            .collect();
        if !part.is_empty() {
            md += &markdown(&part, p.name());
            md += "\n";
        }
    }
    md += "### Published (ECP-MPC's code on this machine class)\n\n";
    md += PUBLISHED;
    writer.write_text("table.md", &md)?;
    let parameters = json!({
        "miscoverage": miscoverage.value(),
        "robot": robot.name(),
        "method": settings_of(&jobs[0]).method,
        "planner_options": settings_of(&jobs[0]).options,
        "horizon_steps": HORIZON,
        "step_seconds": STEP_SECONDS,
        "threads": args.threads,
        "seed": args.seed,
        "seeds": args.seeds,
        "starts": if args.starts.is_empty() { json!("protocol") } else { json!(args.starts) },
        "planners": planners.iter().map(|p| p.name()).collect::<Vec<_>>(),
        "scores": scores.iter().map(|c| c.name()).collect::<Vec<_>>(),
        "score_window": cpnav_crowd::DEFAULT_EGOCENTRIC_WINDOW,
        "ecp": planners
            .contains(&CrowdPlanner::EcpMpc)
            .then(cpnav_crowd::EcpSettings::default),
    });
    let units = json!({
        "collision_ratio": "steps in collision / steps",
        "exit_time": "steps of 0.4 s",
        "infeasible_ratio": "planning steps without a plan at the full margin / planning steps",
        "miscoverage": "missed (step, horizon) regions / scored ones",
    });
    // one seed, or several (then null, as the harness writes it, with both in `parameters`)
    let metrics = writer.finish(
        (args.seeds <= 1).then_some(args.seed),
        parameters,
        units,
        json!({ "table": rows, "runs": runs }),
    )?;
    println!("{md}");
    eprintln!(
        "wrote {} and {} in {:.0} s",
        out.join("table.md").display(),
        metrics.display(),
        clock.elapsed().as_secs_f64()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: Args,
    }

    fn args(line: &[&str]) -> Args {
        Cli::try_parse_from(std::iter::once("crowd").chain(line.iter().copied()))
            .expect("parses")
            .args
    }

    #[test]
    fn the_protocol_starts_unless_held_out_starts_are_given() {
        let scenes = [Scene::Eth, Scene::Univ];
        let protocol = jobs(
            &args(&[]),
            &scenes,
            &[PredictorArg::Cv],
            &[CrowdPlanner::AcpMpc],
            &[CrowdScore::Max],
        );
        let starts: Vec<(Scene, usize)> = protocol.iter().map(|j| (j.scene, j.start)).collect();
        assert_eq!(
            starts,
            vec![
                (Scene::Eth, 100),
                (Scene::Eth, 200),
                (Scene::Eth, 300),
                (Scene::Univ, 100)
            ]
        );
        let held = jobs(
            &args(&["--starts", "150,250", "--seeds", "2"]),
            &scenes,
            &[PredictorArg::Cv, PredictorArg::Trajectron],
            &[CrowdPlanner::AcpMpc, CrowdPlanner::Rrt],
            &[CrowdScore::Max],
        );
        // cv: 2 scenes x 2 planners x 2 starts x 2 seeds; trajectron: ETH only
        assert_eq!(held.len(), 16 + 8);
        assert!(held.iter().all(|j| [150, 250].contains(&j.start)));
        assert!(
            held.iter()
                .filter(|j| j.predictor == PredictorArg::Trajectron)
                .all(|j| j.scene == Scene::Eth)
        );
    }

    #[test]
    fn the_normalized_score_and_the_clear_depth_need_acp_mpc_and_are_labelled() {
        let dir = std::env::temp_dir().join(format!("cpnav-crowd-norm-{}", std::process::id()));
        let out = dir.to_str().expect("utf8");
        for (line, want) in [
            (
                vec!["--planner", "rrt", "--score", "normalized"],
                "--score normalized: needs acp-mpc",
            ),
            (
                vec!["--planner", "cp-sipp", "--clear-depth", "12"],
                "--clear-depth: needs acp-mpc",
            ),
        ] {
            let line: Vec<&str> = line.into_iter().chain(["--out", out]).collect();
            let e = run(args(&line)).expect_err("refused");
            assert!(e.to_string().contains(want), "{e}");
        }
        std::fs::remove_dir_all(&dir).ok();
        assert!(Cli::try_parse_from(["crowd", "--clear-depth", "13"]).is_err());
        assert_eq!(args(&["--clear-depth", "12"]).clear_depth, 12);
        assert_eq!(
            planner_label("acp-mpc", CrowdScore::Normalized),
            "acp-mpc (normalized)"
        );
        // ACP-MPC runs every score given, the others the max score only
        let scores = [CrowdScore::Max, CrowdScore::Normalized];
        assert_eq!(scores_of(CrowdPlanner::AcpMpc, &scores), scores.to_vec());
        assert_eq!(
            scores_of(CrowdPlanner::AcpRrt, &scores),
            vec![CrowdScore::Max]
        );
    }

    #[test]
    fn a_scene_or_predictor_given_twice_is_refused_before_any_run() {
        let dir = std::env::temp_dir().join(format!("cpnav-crowd-twice-{}", std::process::id()));
        let out = dir.to_str().expect("utf8");
        for (line, want) in [
            (vec!["--scene", "eth,eth"], "--scene: eth is given twice"),
            (
                vec!["--predictor", "cv,cv"],
                "--predictor: cv is given twice",
            ),
        ] {
            let line: Vec<&str> = line.into_iter().chain(["--out", out]).collect();
            let e = run(args(&line)).expect_err("refused");
            assert!(e.to_string().contains(want), "{e}");
        }
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn planners_parse_by_their_command_line_names() {
        let a = args(&["--planner", "acp-mpc,cp-sipp"]);
        assert_eq!(a.planner, vec![CrowdPlanner::AcpMpc, CrowdPlanner::CpSipp]);
        for p in CrowdPlanner::ALL {
            assert_eq!(planner_of(p.name()), Ok(p));
        }
        let Err(e) = Cli::try_parse_from(["crowd", "--planner", "astar"]) else {
            panic!("an unknown planner parses");
        };
        assert!(e.to_string().contains("unknown planner `astar`"), "{e}");
    }

    #[test]
    fn the_egocentric_score_runs_acp_mpc_only_labelled() {
        let a = args(&["--score", "max,egocentric"]);
        assert_eq!(a.score, vec![CrowdScore::Max, CrowdScore::Egocentric]);
        let j = jobs(
            &a,
            &[Scene::Hotel],
            &[PredictorArg::Cv],
            &[CrowdPlanner::AcpMpc, CrowdPlanner::Rrt],
            &a.score,
        );
        // hotel's 3 starts: acp-mpc with both scores, rrt with max only
        assert_eq!(j.len(), 9);
        let ego: Vec<&Job> = j
            .iter()
            .filter(|j| j.score == CrowdScore::Egocentric)
            .collect();
        assert_eq!(ego.len(), 3);
        assert!(ego.iter().all(|j| j.planner == CrowdPlanner::AcpMpc));
        assert_eq!(
            planner_label(CrowdPlanner::AcpMpc.name(), CrowdScore::Egocentric),
            "acp-mpc (egocentric)"
        );
        assert_eq!(
            planner_label(CrowdPlanner::Rrt.name(), CrowdScore::Max),
            "rrt"
        );
        let Err(e) = Cli::try_parse_from(["crowd", "--score", "ego"]) else {
            panic!("an unknown score parses");
        };
        assert!(e.to_string().contains("unknown score `ego`"), "{e}");
    }
}
