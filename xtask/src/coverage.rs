//! `cargo xtask coverage [--quick]`: the coverage regression suite, one table with bands.
//!
//! Every row measures a rate and checks it against a band from `cpnav_conformal::RateBand`
//! (docs/harness.md states each band): split CP on synthetic data at sizes where `k / (n + 1)`
//! and `k / n` are told apart, split CP within and across ETH/UCY scenes, online ACI / ACP on
//! the real streams, the exchangeability gate's size and power, ACP on long shifted streams,
//! and the CP-SIPP Monte Carlo collision rate against its union bound. The task prints the
//! table, writes `results/coverage/` and fails when a rate leaves its band. Without `--quick`
//! it runs more repetitions and then the crates' `long-tests` suites (release).

use crate::results::Results;
use anyhow::{Result, anyhow, bail};
use cpnav_conformal::online::{AcpSettings, Method, replay};
use cpnav_conformal::{
    AdaptiveCp, CalibratedScores, ConfidenceForm, ConfidenceLevels, Miscoverage, RateBand,
    ScoreTable,
};
use cpnav_discrete::{Connectivity, DiscObstacle, GoalMode, Grid, MinConfidence, Planner};
use cpnav_exchangeability::BlockPermutationTest;
use cpnav_predict::{
    ConstantVelocity, FrameSelection, PredictionSource, Predictor, Scene, Tracks,
    calibration_scores, eth_ucy_dir, scene_coverage,
};
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Normal, StandardNormal};
use rayon::prelude::*;
use serde::Serialize;
use serde_json::json;
use std::fmt::Write;

/// Options of `cargo xtask coverage`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The short suite (what CI runs): fewer repetitions, no `long-tests`.
    #[arg(long)]
    pub quick: bool,
    /// Tolerance of every band in standard deviations.
    #[arg(long, default_value_t = 4.0)]
    pub z: f64,
    /// Output folder (default `results/coverage`).
    #[arg(long)]
    pub out: Option<std::path::PathBuf>,
}

/// One row of the table.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// The family (`split-synthetic`, `split-within-scene`, ...).
    pub check: &'static str,
    /// What exactly was measured.
    pub case: String,
    /// The measured rate.
    pub measured: f64,
    /// The band it must lie in.
    pub band: RateBand,
    /// Trials behind the rate.
    pub trials: usize,
    /// Whether it lies in the band.
    pub pass: bool,
    /// A remark (what the band rules out).
    pub note: String,
}

fn row(
    check: &'static str,
    case: String,
    measured: f64,
    band: RateBand,
    trials: usize,
    note: String,
) -> Row {
    Row {
        check,
        case,
        measured,
        band,
        trials,
        pass: band.contains(measured),
        note,
    }
}

struct Sizes {
    synthetic_reps: usize,
    splits: usize,
    gate_reps: usize,
    gate_permutations: usize,
    acp_steps: usize,
    mc_trials: usize,
}

fn a(text: &str) -> Result<Miscoverage> {
    text.parse().map_err(|e| anyhow!("{e}"))
}

/// Split CP on exponential scores, one test score per calibration set: the coverage indicator
/// is Bernoulli(k / (n + 1)) exactly.
fn split_synthetic(n: usize, a_text: &str, reps: usize, z: f64, seed: u64) -> Result<Row> {
    let m = a(a_text)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let exp = |rng: &mut ChaCha8Rng| -(1.0 - rng.random::<f64>()).ln();
    let mut covered = 0usize;
    for _ in 0..reps {
        let rows: Vec<[f64; 1]> = (0..n).map(|_| [exp(&mut rng)]).collect();
        let cal = CalibratedScores::new(&ScoreTable::from_rows(&rows)?);
        covered += usize::from(cal.quantiles(m)[0].covers(exp(&mut rng)));
    }
    // k from the decimal text in integers, not from the crate's rank, which the quantiles
    // measured use: a wrong rank must move the measurement away from the band, not both
    let (whole, decimals) = a_text.split_once('.').unwrap_or((a_text, ""));
    let den = 10usize.pow(decimals.len() as u32);
    let num: usize = format!("{whole}{decimals}").parse()?;
    let k_exact = ((n + 1) * (den - num)).div_ceil(den);
    if k_exact != m.rank(n) {
        bail!(
            "split-synthetic n = {n}, a = {a_text}: the crate's rank {} is not ceil((n+1)(1-a)) = {k_exact}",
            m.rank(n)
        );
    }
    let p = k_exact.min(n + 1) as f64 / (n + 1) as f64;
    let band = RateBand::binomial(p, p, reps, z)?;
    let k = k_exact as f64;
    let wrong = (k / n as f64).min(1.0);
    if !band.excludes(wrong) {
        bail!("split-synthetic n = {n}: the band {band:?} cannot tell k/(n+1) from k/n");
    }
    Ok(row(
        "split-synthetic",
        format!("n = {n}, a = {a_text}, exp(1) scores"),
        covered as f64 / reps as f64,
        band,
        reps,
        format!("k/(n+1) = {:.4}; k/n = {wrong:.4} excluded", band.expected),
    ))
}

/// Score rows of a scene (all its files) with one predictor.
fn scene_rows(scene: Scene, p: &dyn Predictor) -> Result<(Vec<i64>, Vec<Vec<f64>>)> {
    let mut frames = Vec::new();
    let mut rows = Vec::new();
    for f in scene.test_files() {
        let t = Tracks::read(eth_ucy_dir().join(f))?;
        let c = calibration_scores(
            &t,
            PredictionSource::Model {
                predictor: p,
                observe: 8,
            },
            12,
            10,
            FrameSelection::default(),
        )?;
        frames.extend(c.frames);
        rows.extend(c.rows);
    }
    Ok((frames, rows))
}

/// A scene with its LSTM and CV score rows.
type SceneRows = (Scene, Vec<Vec<f64>>, Vec<Vec<f64>>);

/// Split CP within each scene (shipped LSTM, random halves) and across scenes (CV: calibrate on
/// the other four scenes, test on the held-out one).
fn real_split(sizes: &Sizes, z: f64, levels: &[&str]) -> Result<Vec<Row>> {
    let per_scene: Vec<SceneRows> = Scene::ALL
        .par_iter()
        .map(|&scene| -> Result<_> {
            let lstm = cpnav_predict::lstm::LstmPredictor::shipped(scene);
            let (_, rows) = scene_rows(scene, &lstm)?;
            let (_, cv) = scene_rows(scene, &ConstantVelocity)?;
            Ok((scene, rows, cv))
        })
        .collect::<Result<_>>()?;
    let mut out = Vec::new();
    for &lv in levels {
        let m = a(lv)?;
        for (i, (scene, rows, _)) in per_scene.iter().enumerate() {
            let c = scene_coverage(rows, m, sizes.splits, 17 + i as u64)?;
            let band = RateBand::split_coverage_random_splits(
                c.n_calibration,
                m,
                sizes.splits,
                c.n_test,
                z,
            )?;
            out.push(row(
                "split-within-scene",
                format!(
                    "{scene}, LSTM, a = {lv}, {} random halves of {} frames",
                    sizes.splits,
                    rows.len()
                ),
                c.random_mean_over_horizons(),
                band,
                sizes.splits * c.n_test,
                format!(
                    "[1-a, k/(n+1)] = [{:.4}, {:.4}]; time split {:.3} (not exchangeable, not gated)",
                    m.confidence(),
                    band.expected,
                    c.first_half_vs_second_half.iter().sum::<f64>()
                        / c.first_half_vs_second_half.len() as f64
                ),
            ));
        }
        for (i, (scene, _, test)) in per_scene.iter().enumerate() {
            let cal: Vec<&Vec<f64>> = per_scene
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .flat_map(|(_, (_, _, cv))| cv.iter())
                .collect();
            let c = cpnav_predict::coverage(
                &ScoreTable::from_rows(&cal)?,
                &ScoreTable::from_rows(test)?,
                m,
            )?;
            let measured = c.coverage.iter().sum::<f64>() / c.coverage.len() as f64;
            let reference = across_reference(*scene, lv)
                .ok_or_else(|| anyhow!("no across-scene reference for {scene} at {lv}"))?;
            let band = RateBand::deterministic(reference, RECORDED_TOLERANCE)?;
            out.push(row(
                "split-across-scenes",
                format!(
                    "calibrate on the other 4 scenes ({} frames), test {scene} ({} frames), CV, a = {lv}",
                    c.n_calibration, c.n_test
                ),
                measured,
                band,
                c.n_test,
                format!(
                    "no exchangeability; deterministic: the recorded {reference:.4} (1-a = {:.2})",
                    m.confidence()
                ),
            ));
        }
    }
    Ok(out)
}

/// The half-width of the band around a recorded value of a deterministic check: the
/// rounding of its 4 decimals. Such a rate comes from fixed data through a fixed predictor, so
/// it changes only when the code does: a binomial band (+- z sd, up to +- 0.1 here) would let
/// any change of that size through.
const RECORDED_TOLERANCE: f64 = 5e-5;

/// The recorded across-scene coverages (mean over the 12 horizons), measured when this suite
/// was added (deterministic: fixed data, the CV predictor); the band is this value to its 4
/// decimals. Split CP across scenes has no guarantee: UNIV, calibrated on the sparser scenes,
/// covers only half its frames at a = 0.1.
fn across_reference(scene: Scene, level: &str) -> Option<f64> {
    recorded(&ACROSS_REFERENCE, scene.name(), level)
}

/// The recorded value of the row `(a, b)` of a table of deterministic checks.
fn recorded(table: &[(&str, &str, f64)], a: &str, b: &str) -> Option<f64> {
    table
        .iter()
        .find(|(x, y, _)| *x == a && *y == b)
        .map(|t| t.2)
}

/// (scene, miscoverage, coverage) of `split-across-scenes`.
const ACROSS_REFERENCE: [(&str, &str, f64); 10] = [
    ("eth", "0.1", 0.8136),
    ("hotel", "0.1", 0.985),
    ("univ", "0.1", 0.5013),
    ("zara1", "0.1", 0.9827),
    ("zara2", "0.1", 0.9678),
    ("eth", "0.05", 0.8686),
    ("hotel", "0.05", 0.9944),
    ("univ", "0.05", 0.7493),
    ("zara1", "0.05", 0.9955),
    ("zara2", "0.05", 0.9883),
];

/// (stream, method, realised miscoverage) of `online`, recorded (deterministic: fixed data,
/// the CV predictor, no randomness).
const ONLINE_REFERENCE: [(&str, &str, f64); 12] = [
    ("biwi_eth.txt", "aci", 0.0873),
    ("biwi_eth.txt", "acp", 0.0971),
    ("biwi_hotel.txt", "aci", 0.0972),
    ("biwi_hotel.txt", "acp", 0.1263),
    ("students001.txt", "aci", 0.0919),
    ("students001.txt", "acp", 0.0912),
    ("students003.txt", "aci", 0.1197),
    ("students003.txt", "acp", 0.1111),
    ("crowds_zara01.txt", "aci", 0.1017),
    ("crowds_zara01.txt", "acp", 0.0907),
    ("crowds_zara02.txt", "aci", 0.0962),
    ("crowds_zara02.txt", "acp", 0.0975),
];

/// Online ACI and ACP (delayed feedback) on every ETH/UCY stream with CV, the first half as
/// warm-up: the realised miscoverage (mean over horizons) against its recorded value (the
/// check is deterministic); the note says whether it is within the binomial tolerance of an
/// exactly calibrated method over the scored samples.
fn online(z: f64) -> Result<Vec<Row>> {
    let files = [
        "biwi_eth.txt",
        "biwi_hotel.txt",
        "students001.txt",
        "students003.txt",
        "crowds_zara01.txt",
        "crowds_zara02.txt",
    ];
    let target = a("0.1")?;
    let rows: Vec<Vec<Row>> = files
        .par_iter()
        .map(|file| -> Result<Vec<Row>> {
            let tracks = Tracks::read(eth_ucy_dir().join(file))?;
            let cal = calibration_scores(
                &tracks,
                PredictionSource::Model {
                    predictor: &ConstantVelocity,
                    observe: 8,
                },
                12,
                10,
                FrameSelection::default(),
            )?;
            let warmup = cal.rows.len() / 2;
            let mut out = Vec::new();
            for method in [
                Method::Aci { step: 0.05 },
                Method::Acp(AcpSettings {
                    step: 0.05,
                    ..AcpSettings::default()
                }),
            ] {
                let r = replay(&cal.frames, &cal.rows, warmup, method, target, 10)?;
                let measured = r.realized.iter().sum::<f64>() / r.realized.len() as f64;
                let tolerance = RateBand::binomial(target.value(), target.value(), r.scored, z)?;
                let reference = recorded(&ONLINE_REFERENCE, file, r.method)
                    .ok_or_else(|| anyhow!("no online reference for {} on {file}", r.method))?;
                out.push(row(
                    "online",
                    format!("{} on {file} (CV), a = 0.1, {} scored", r.method, r.scored),
                    measured,
                    RateBand::deterministic(reference, RECORDED_TOLERANCE)?,
                    r.scored,
                    format!(
                        "deterministic: the recorded {reference:.4}; within a +- z sd = [{:.4}, {:.4}]: {}; worst horizon {:.3}",
                        tolerance.lower,
                        tolerance.upper,
                        if tolerance.contains(measured) { "yes" } else { "no" },
                        r.realized.iter().cloned().fold(0.0, f64::max)
                    ),
                ));
            }
            Ok(out)
        })
        .collect::<Result<_>>()?;
    Ok(rows.into_iter().flatten().collect())
}

fn normals(rng: &mut ChaCha8Rng, len: usize, mean: f64) -> Vec<f64> {
    (0..len)
        .map(|_| mean + rng.sample::<f64, _>(StandardNormal))
        .collect()
}

/// The gate's block-permutation test: size under an i.i.d. null, power against a 0.5 sd shift.
fn gate(sizes: &Sizes, z: f64) -> Result<Vec<Row>> {
    let reps = sizes.gate_reps;
    let rate = |level: f64, block: usize, base: u64, shift: f64, n: usize, m: usize| {
        (0..reps as u64)
            .into_par_iter()
            .map(|rep| -> Result<bool> {
                let mut r = ChaCha8Rng::seed_from_u64(base.wrapping_mul(1_000_003) + rep);
                let cal = normals(&mut r, n, 0.0);
                let new = normals(&mut r, m, shift);
                let t = BlockPermutationTest::new(block, sizes.gate_permutations, rep)?;
                Ok(t.run(&cal, &new)?.reject(level))
            })
            .collect::<Result<Vec<bool>>>()
            .map(|v| v.iter().filter(|&&b| b).count() as f64 / reps as f64)
    };
    let mut out = Vec::new();
    for block in [1, 10] {
        let level = 0.1;
        out.push(row(
            "gate-size",
            format!(
                "i.i.d. N(0,1), n = 150, m = 101, L = {block}, N = {} permutations, level {level}",
                sizes.gate_permutations
            ),
            rate(level, block, 1 + block as u64, 0.0, 150, 101)?,
            RateBand::binomial(level, level, reps, z)?,
            reps,
            "exact p-value: size <= level (a little below: the KS statistic is discrete)".into(),
        ));
    }
    let level = 0.05;
    out.push(row(
        "gate-power",
        format!(
            "0.5 sd mean shift, n = m = 200, L = 1, N = {}, level {level}",
            sizes.gate_permutations
        ),
        rate(level, 1, 4, 0.5, 200, 200)?,
        RateBand::binomial(0.9, 1.0, reps, z)?,
        reps,
        "power >= 0.9, as the crate's statistical test asserts".into(),
    ));
    Ok(out)
}

/// ACP (the paper's calibration-free update) on a long stream whose scale triples halfway:
/// `mean(e) - a = ln(lambda_{T+1} / lambda_1) / (kappa T)` exactly for every sequence that
/// never reaches the clip, so `|mean(e) - a| <= max(ln(lambda_max / lambda_1), ln(lambda_1 /
/// lambda_min)) / (kappa T)`. The task also checks the identity itself (a wrong step size
/// breaks it) and recounts the misses against the thresholds issued (a wrong miss rule).
fn acp_long(sizes: &Sizes) -> Result<Vec<Row>> {
    let mut out = Vec::new();
    for (lv, kappa) in [("0.1", 0.1), ("0.05", 0.05)] {
        let m = a(lv)?;
        let mut acp = AdaptiveCp::new(m, kappa)?;
        let lambda_1 = acp.lambda();
        let mut rng = ChaCha8Rng::seed_from_u64(99);
        let t = sizes.acp_steps;
        let (lo, hi) = AdaptiveCp::DEFAULT_BOUNDS;
        let (mut clipped, mut misses) = (false, 0usize);
        for step in 0..t {
            let scale = if step < t / 2 { 1.0 } else { 3.0 };
            let score = -scale * (1.0 - rng.random::<f64>()).ln();
            misses += usize::from(score > acp.threshold(1.0));
            acp.update(score, 1.0)?;
            clipped |= acp.lambda() <= lo || acp.lambda() >= hi;
        }
        if clipped {
            bail!("acp-long: lambda reached its clip, the identity bound does not apply");
        }
        let measured = acp.realized_miscoverage();
        if misses as f64 / t as f64 != measured {
            bail!("acp-long a = {lv}: {misses} misses recounted, ACP counted {measured} x {t}");
        }
        let identity = (acp.lambda() / lambda_1).ln() / (kappa * t as f64);
        if ((measured - m.value()) - identity).abs() > 1e-9 {
            bail!(
                "acp-long a = {lv}: mean(e) - a = {} but ln(lambda_T+1 / lambda_1) / (kappa T) = {identity}",
                measured - m.value()
            );
        }
        let bound = (hi / lambda_1).ln().max((lambda_1 / lo).ln()) / (kappa * t as f64);
        out.push(row(
            "acp-long-stream",
            format!("T = {t}, exp scores, scale x3 at T/2, kappa = {kappa}, a = {lv}"),
            measured,
            RateBand::deterministic(m.value(), bound)?,
            t,
            format!(
                "deterministic: max ln(l_max/l_1), ln(l_1/l_min) over kappa T; the identity holds to 1e-9 ({identity:.6}) and the misses recount"
            ),
        ));
    }
    Ok(out)
}

const MC_HORIZON: usize = 40;

fn error_trajectories(rng: &mut ChaCha8Rng, obstacles: usize) -> Vec<Vec<[f64; 2]>> {
    let step = Normal::new(0.0, 0.12).expect("sd > 0");
    (0..obstacles)
        .map(|_| {
            let mut e = [0.0, 0.0];
            (0..MC_HORIZON)
                .map(|_| {
                    e[0] += step.sample(rng);
                    e[1] += step.sample(rng);
                    e
                })
                .collect()
        })
        .collect()
}

/// CP-SIPP and space-time A* plans in a corridor crossed by three obstacles whose true motion
/// is the prediction plus a random-walk error drawn like the calibration errors: the
/// collision rate of each plan over `trials` error draws is at most its union bound (Thm. 1).
fn monte_carlo(sizes: &Sizes, z: f64) -> Result<Vec<Row>> {
    let mut rng = ChaCha8Rng::seed_from_u64(20260);
    let obstacles: Vec<DiscObstacle> = [
        (6.0, -1.0, 0.0, 0.35),
        (10.0, 11.0, 0.0, -0.3),
        (14.0, 5.0, -0.15, 0.0),
    ]
    .iter()
    .map(|&(x, y, vx, vy)| DiscObstacle {
        radius: 0.5,
        path: (0..=MC_HORIZON)
            .map(|t| [x + vx * t as f64, y + vy * t as f64])
            .collect(),
    })
    .collect();
    let rows: Vec<Vec<f64>> = (0..400)
        .map(|_| {
            let e = error_trajectories(&mut rng, obstacles.len());
            (0..30)
                .map(|t| {
                    e.iter()
                        .map(|ei| ei[t][0].hypot(ei[t][1]))
                        .fold(0.0, f64::max)
                })
                .collect()
        })
        .collect();
    let table = ScoreTable::from_rows(&rows)?;
    let mut grid = Grid::open(20, 11)?;
    for y in (0..3).chain(8..11) {
        for x in 0..20 {
            grid.set_passable(x, y, false);
        }
    }
    let robot = 0.2;
    let mut out = Vec::new();
    for (planner, c_min, gamma) in [
        (Planner::CpSipp, MinConfidence::Value(0.8), 0.0),
        (Planner::CpSipp, MinConfidence::Auto, 0.0),
        (Planner::SpaceTimeAStar, MinConfidence::Value(0.8), 0.0),
        (Planner::SpaceTimeAStar, MinConfidence::Value(0.8), 0.6),
    ] {
        let problem = cpnav_discrete::Problem {
            grid: grid.clone(),
            connectivity: Connectivity::Eight,
            start: (1, 5),
            goal: (18, 5),
            robot_radius: robot,
            horizon: MC_HORIZON,
            scores: CalibratedScores::new(&table),
            levels: ConfidenceLevels::new(&[0.99, 0.95, 0.9, 0.8])?,
            min_confidence: c_min,
            gamma,
            goal_mode: GoalMode::Arrive,
            obstacles: obstacles.clone(),
            form: ConfidenceForm::FiniteSample,
        };
        let result = cpnav_discrete::plan(&problem, planner)?;
        let (path, report) = match (result.path, result.report) {
            (Some(p), Some(r)) => (p, r),
            _ => bail!(
                "monte-carlo: {} found no plan in the corridor",
                planner.name()
            ),
        };
        let bound = report.violation_bound;
        let trials = sizes.mc_trials;
        let mut hits = 0usize;
        for _ in 0..trials {
            let e = error_trajectories(&mut rng, obstacles.len());
            hits += usize::from(path.iter().enumerate().skip(1).any(|(t, &(x, y))| {
                obstacles.iter().zip(&e).any(|(o, ei)| {
                    let p = o.position(t);
                    let truth = [p[0] + ei[t - 1][0], p[1] + ei[t - 1][1]];
                    (x as f64 - truth[0]).hypot(y as f64 - truth[1]) < o.radius + robot
                })
            }));
        }
        out.push(row(
            "cp-sipp-monte-carlo",
            format!(
                "{} c_min {c_min:?} gamma {gamma}: {} steps, lowest c {:.3}",
                planner.name(),
                path.len() - 1,
                report.lowest_confidence
            ),
            hits as f64 / trials as f64,
            RateBand::at_most(bound, trials, z)?,
            trials,
            format!("union bound {bound:.4} (Thm. 1)"),
        ));
    }
    Ok(out)
}

/// The table as Markdown.
pub fn markdown(rows: &[Row]) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "| check | case | measured | band | trials | pass | note |\n|---|---|---|---|---|---|---|"
    );
    for r in rows {
        let _ = writeln!(
            md,
            "| {} | {} | {:.4} | [{:.4}, {:.4}] | {} | {} | {} |",
            r.check,
            r.case,
            r.measured,
            r.band.lower,
            r.band.upper,
            r.trials,
            if r.pass { "yes" } else { "**NO**" },
            r.note
        );
    }
    md
}

/// The packages that have a `long-tests` feature.
const LONG_TEST_PACKAGES: &[&str] = &[
    "cpnav-conformal",
    "cpnav-exchangeability",
    "cpnav-discrete",
    "cpnav-sampling",
    "cpnav-predict",
];

/// Runs the suite.
pub fn run(args: Args) -> Result<()> {
    let mut results = Results::create("coverage", args.out.as_deref())?;
    let sizes = if args.quick {
        Sizes {
            synthetic_reps: 40_000,
            splits: 50,
            gate_reps: 1_000,
            gate_permutations: 199,
            acp_steps: 20_000,
            mc_trials: 20_000,
        }
    } else {
        Sizes {
            synthetic_reps: 400_000,
            splits: 500,
            gate_reps: 10_000,
            gate_permutations: 999,
            acp_steps: 400_000,
            mc_trials: 200_000,
        }
    };
    let z = args.z;
    let mut rows = Vec::new();
    let synthetic: &[(usize, &str)] = if args.quick {
        &[
            (9, "0.2"),
            (10, "0.2"),
            (19, "0.05"),
            (20, "0.1"),
            (49, "0.1"),
            (99, "0.05"),
        ]
    } else {
        &[
            (9, "0.2"),
            (10, "0.2"),
            (19, "0.05"),
            (20, "0.1"),
            (49, "0.1"),
            (49, "0.02"),
            (99, "0.05"),
            (199, "0.05"),
            (999, "0.01"),
        ]
    };
    let t0 = std::time::Instant::now();
    let synth: Vec<Row> = synthetic
        .par_iter()
        .enumerate()
        .map(|(i, &(n, lv))| split_synthetic(n, lv, sizes.synthetic_reps, z, 1 + i as u64))
        .collect::<Result<_>>()?;
    rows.extend(synth);
    eprintln!(
        "coverage: synthetic split CP ({:.1} s)",
        t0.elapsed().as_secs_f64()
    );
    let levels: &[&str] = &["0.1", "0.05"];
    rows.extend(real_split(&sizes, z, levels)?);
    eprintln!(
        "coverage: ETH/UCY split CP ({:.1} s)",
        t0.elapsed().as_secs_f64()
    );
    rows.extend(online(z)?);
    eprintln!(
        "coverage: online ACI/ACP ({:.1} s)",
        t0.elapsed().as_secs_f64()
    );
    rows.extend(gate(&sizes, z)?);
    eprintln!("coverage: gate ({:.1} s)", t0.elapsed().as_secs_f64());
    rows.extend(acp_long(&sizes)?);
    rows.extend(monte_carlo(&sizes, z)?);
    eprintln!(
        "coverage: Monte Carlo ({:.1} s)",
        t0.elapsed().as_secs_f64()
    );
    let md = markdown(&rows);
    println!("{md}");
    results.write_text("table.md", &md)?;
    let mut long = Vec::new();
    if !args.quick {
        for p in LONG_TEST_PACKAGES {
            let t = std::time::Instant::now();
            let ok = crate::cargo(&[
                "test",
                "--release",
                "-p",
                p,
                "--features",
                "long-tests",
                "--",
                "--nocapture",
            ])
            .is_ok();
            long.push(json!({"package": p, "pass": ok, "seconds": t.elapsed().as_secs_f64()}));
        }
    }
    let failed: Vec<&Row> = rows.iter().filter(|r| !r.pass).collect();
    let long_failed: Vec<&serde_json::Value> =
        long.iter().filter(|l| l["pass"] != json!(true)).collect();
    // every check has its own fixed seed (null, as the harness writes several)
    results.finish(
        None,
        json!({"quick": args.quick, "z": z, "seeds": "one fixed seed per check",
               "synthetic_reps": sizes.synthetic_reps,
               "random_splits": sizes.splits, "gate_reps": sizes.gate_reps,
               "gate_permutations": sizes.gate_permutations, "acp_steps": sizes.acp_steps,
               "monte_carlo_trials": sizes.mc_trials}),
        json!({"rates": "fraction", "scores": "m"}),
        json!({"rows": rows, "failed": failed.len(), "long_tests": long}),
    )?;
    if !failed.is_empty() || !long_failed.is_empty() {
        for r in &failed {
            eprintln!(
                "coverage: {} / {}: {:.4} outside [{:.4}, {:.4}]",
                r.check, r.case, r.measured, r.band.lower, r.band.upper
            );
        }
        bail!(
            "{} of {} rates left their band, {} long-test packages failed",
            failed.len(),
            rows.len(),
            long_failed.len()
        );
    }
    eprintln!("coverage: all {} rates in their bands", rows.len());
    Ok(())
}
