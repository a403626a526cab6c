//! The protocol's metrics against an independent recount: the step log's poses checked
//! against the raw tracks file (parsed here, not by `cpnav-predict`), the frame ids from the
//! benchmark's formula, the exit time from the distances to the goal, and the realised
//! miscoverage from the log's scores and radii.

use cpnav_conformal::Miscoverage;
use cpnav_crowd::protocol::COLLISION_DISTANCE;
use cpnav_crowd::{
    Crowd, CrowdPlanner, CrowdScore, CrowdSettings, FIRST_SEEN_SCALE, FirstSeenErrors,
    ForecastKind, SCENES, SceneSpec, first_seen_scale, realized_until, run_crowd,
};
use cpnav_predict::{ConstantVelocity, PredictionSource, Scene};
use cpnav_sampling::Guarantee;
use std::collections::BTreeMap;

/// `frame -> [(x, y)]` straight from the whitespace-separated `frame ped x y` file.
fn raw_tracks(spec: &SceneSpec) -> BTreeMap<i64, Vec<[f64; 2]>> {
    raw_tracks_with_ids(spec)
        .into_iter()
        .map(|(f, peds)| (f, peds.into_iter().map(|(_, p)| p).collect()))
        .collect()
}

#[test]
fn collisions_frames_and_exit_time_match_a_recount_from_the_raw_tracks() {
    let spec = SceneSpec::of(Scene::Eth);
    let crowd = Crowd::load(spec).expect("ETH");
    let raw = raw_tracks(spec);
    let a = Miscoverage::new(0.1).expect("a");
    let mut total_collisions = 0;
    let mut not_full = 0;
    for (planner, start) in [
        (CrowdPlanner::Rrt, 100),
        (CrowdPlanner::AcpRrt, 200),
        (CrowdPlanner::CpSipp, 100),
        (CrowdPlanner::AcpMpc, 300),
    ] {
        let mut settings = CrowdSettings::new(planner, a, "cv");
        settings.record_predictions = true;
        let source = PredictionSource::Model {
            predictor: &ConstantVelocity,
            observe: 8,
        };
        let report = run_crowd(&crowd, start, source, &settings).expect("run");
        assert_eq!(report.log.len(), report.steps);
        let mut collisions = 0;
        let mut first_at_goal = None;
        for (i, s) in report.log.iter().enumerate() {
            let k = i + 1;
            // step k ends at frame 10 (start + k + 78)
            assert_eq!(s.frame, 10 * (start as i64 + k as i64 + 78));
            let hit = raw.get(&s.frame).is_some_and(|peds| {
                peds.iter().any(|p| {
                    (s.pose.x - p[0]).hypot(s.pose.y - p[1]) < 0.4 + std::f64::consts::FRAC_1_SQRT_2
                })
            });
            collisions += usize::from(hit);
            // the warm-up stands still at the start
            if k <= 15 {
                assert_eq!((s.pose.x, s.pose.y), (5.0, 1.0));
            }
            let d = (s.pose.x - 3.0).hypot(s.pose.y - 10.0);
            if d <= 0.6 && first_at_goal.is_none() {
                first_at_goal = Some(k);
            }
        }
        assert_eq!(report.collision_steps, collisions, "{planner:?}");
        // as ECP-MPC's evaluation counts them: the steps after the warm-up only
        let after: usize = report
            .log
            .iter()
            .skip(15)
            .filter(|s| {
                raw.get(&s.frame).is_some_and(|peds| {
                    peds.iter().any(|p| {
                        (s.pose.x - p[0]).hypot(s.pose.y - p[1])
                            < 0.4 + std::f64::consts::FRAC_1_SQRT_2
                    })
                })
            })
            .count();
        let expected = after as f64 / (report.steps - 15) as f64;
        assert!(
            (report.collision_ratio_after_warmup - expected).abs() < 1e-12,
            "{planner:?}"
        );
        // the unicycle's path is its arcs: |v| dt per step
        let arcs: f64 = report
            .log
            .iter()
            .map(|s| s.command.linear.abs() * 0.4)
            .sum();
        assert!((report.path_length - arcs).abs() < 1e-9, "{planner:?}");
        assert!((report.collision_ratio - collisions as f64 / report.steps as f64).abs() < 1e-12);
        assert_eq!(report.reached, first_at_goal.is_some(), "{planner:?}");
        let exit = first_at_goal.unwrap_or(spec.max_steps);
        assert_eq!(report.exit_time, exit, "{planner:?}");
        // the run stops at the goal: no step after it is scored
        assert_eq!(report.steps, exit);
        // the realised miscoverage recounted from the log's scores and used radii: all of
        // them is the report's; by step k only those known by then (none in the warm-up)
        assert_eq!(
            realized_until(&report.log, usize::MAX),
            report.miscoverage.realized,
            "{planner:?}"
        );
        assert_eq!(realized_until(&report.log, 15), None, "{planner:?}");
        assert!(
            realized_until(&report.log, report.steps).is_some(),
            "{planner:?}: scores known within the run"
        );
        if matches!(planner, CrowdPlanner::CpSipp | CrowdPlanner::AcpMpc) {
            // the leading steps at the full margin: a step's certified horizon when it kept the
            // full margin (or stood still checked at it), none on a degraded, escape or stuck
            // step, whose certified horizon is measured at the radii it kept
            let planning: Vec<_> = report
                .log
                .iter()
                .filter(|s| s.guarantee.is_some())
                .collect();
            let full = |g: Option<Guarantee>| matches!(g, Some(Guarantee::Full | Guarantee::Wait));
            let kept: Vec<usize> = planning
                .iter()
                .map(|s| {
                    let h = s.certified_horizon.expect("certified horizon");
                    if full(s.guarantee) { h } else { 0 }
                })
                .collect();
            let mean = kept.iter().sum::<usize>() as f64 / planning.len() as f64;
            let below = kept.iter().filter(|&&h| h < 12).count() as f64 / planning.len() as f64;
            let got = report.mean_certified_horizon.expect("reported");
            assert!((got - mean).abs() < 1e-12, "{planner:?}: {got} {mean}");
            let got = report.full_horizon_infeasible_ratio.expect("reported");
            assert!((got - below).abs() < 1e-12, "{planner:?}: {got} {below}");
            not_full += planning.iter().filter(|s| !full(s.guarantee)).count();
        }
        if planner == CrowdPlanner::AcpMpc {
            // ACP-MPC executes the step it planned, exactly; a full-margin step's certified
            // positions keep the margin from the forecasts it was planned against
            let mut checked = 0;
            for s in report.log.iter().filter(|s| s.guarantee.is_some()) {
                assert!(
                    (s.plan[1][0] - s.pose.x).hypot(s.plan[1][1] - s.pose.y) < 1e-9,
                    "step {}",
                    s.step
                );
                if s.feasible != Some(true) {
                    continue;
                }
                let certified = s.certified_horizon.expect("certified horizon");
                assert!(certified >= 1);
                for h in 1..=certified {
                    let x = s.plan[h];
                    for f in s.predictions.as_ref().expect("recorded") {
                        let q = f.path[h - 1];
                        let margin = 0.4 + std::f64::consts::FRAC_1_SQRT_2 + s.used[h - 1];
                        assert!((x[0] - q[0]).hypot(x[1] - q[1]) >= margin - 1e-9);
                        checked += 1;
                    }
                }
            }
            assert!(checked >= 30, "{checked}");
        }
        total_collisions += collisions;
    }
    // the recount has something to count (the baseline RRT collides on ETH from 100)
    assert!(total_collisions > 0);
    // and steps off the full margin, which count 0 (5 in these runs)
    assert!(not_full > 0);
}

/// The unicycle's pose after `tau` seconds of `(v, w)` from `(x, y, heading)`, written out
/// here (the exact arc; a straight line for `w = 0`).
fn arc(x: f64, y: f64, th: f64, v: f64, w: f64, tau: f64) -> [f64; 2] {
    if w.abs() < 1e-12 {
        return [x + v * tau * th.cos(), y + v * tau * th.sin()];
    }
    let r = v / w;
    [
        x + r * ((th + w * tau).sin() - th.sin()),
        y - r * ((th + w * tau).cos() - th.cos()),
    ]
}

#[test]
fn cornered_collisions_match_a_recount_over_the_command_grid_against_the_raw_tracks() {
    // ACP-MPC with constant velocity on HOTEL from 100: two collisions after the warm-up,
    // one of which no command could have avoided
    let spec = SceneSpec::of(Scene::Hotel);
    let crowd = Crowd::load(spec).expect("HOTEL");
    let raw = raw_tracks(spec);
    let settings = CrowdSettings::new(
        CrowdPlanner::AcpMpc,
        Miscoverage::new(0.1).expect("a"),
        "cv",
    );
    let source = PredictionSource::Model {
        predictor: &ConstantVelocity,
        observe: 8,
    };
    let report = run_crowd(&crowd, 100, source, &settings).expect("run");
    let reach = 0.4 + std::f64::consts::FRAC_1_SQRT_2;
    let (mut avoidable, mut cornered) = (0, 0);
    for (i, s) in report.log.iter().enumerate() {
        let hits = |p: [f64; 2]| {
            raw[&s.frame]
                .iter()
                .any(|q| (p[0] - q[0]).hypot(p[1] - q[1]) < reach)
        };
        if s.guarantee.is_none() || !s.collision {
            assert!(!s.cornered, "step {}", s.step);
            continue;
        }
        let before = if i == 0 {
            spec.start
        } else {
            report.log[i - 1].pose
        };
        // every command of the 41 x 41 grid of [-0.8, 0.8] m/s x [-0.7, 0.7] rad/s
        let all_hit = (0..41).all(|a| {
            (0..41).all(|b| {
                let at = |i: i32| 2.0 * f64::from(i) / 40.0 - 1.0;
                let (v, w) = (0.8 * at(a), 0.7 * at(b));
                hits(arc(before.x, before.y, before.heading, v, w, 0.4))
            })
        });
        assert_eq!(s.cornered, all_hit, "step {}", s.step);
        if all_hit {
            cornered += 1;
        } else {
            avoidable += 1;
        }
    }
    assert_eq!(report.cornered_collision_steps, cornered);
    assert_eq!(
        report.collision_steps - report.warmup_collision_steps,
        cornered + avoidable
    );
    // the run has both kinds, so the recount can tell them apart
    assert!(cornered >= 1 && avoidable >= 1, "{cornered} {avoidable}");
}

#[test]
fn the_oracle_forecasts_the_truth_so_every_score_is_zero() {
    let spec = SceneSpec::of(Scene::Eth);
    let crowd = Crowd::load(spec).expect("ETH");
    let oracle = cpnav_crowd::Forecaster::oracle(&crowd);
    let settings = CrowdSettings::new(
        CrowdPlanner::AcpMpc,
        Miscoverage::new(0.1).expect("a"),
        "oracle",
    );
    let report = run_crowd(&crowd, 200, oracle.source(), &settings).expect("run");
    let scores: Vec<f64> = report
        .log
        .iter()
        .flat_map(|s| s.scores.iter().flatten().copied())
        .collect();
    assert!(scores.len() > 100, "{}", scores.len());
    assert!(scores.iter().all(|&s| s == 0.0));
    let f = &report.forecasts;
    assert!(f.external > 0);
    assert_eq!(
        (f.model, f.short_history, f.constant_velocity, f.standing),
        (0, 0, 0, 0)
    );
    assert_eq!(report.miscoverage.issued.misses, vec![0; 12]);
    assert!(report.reached);
}

/// `frame -> [(ped, (x, y))]` straight from the whitespace-separated `frame ped x y` file.
fn raw_tracks_with_ids(spec: &SceneSpec) -> BTreeMap<i64, Vec<(i64, [f64; 2])>> {
    let text = std::fs::read_to_string(spec.tracks_path()).expect("tracks");
    let mut out: BTreeMap<i64, Vec<(i64, [f64; 2])>> = BTreeMap::new();
    for line in text.lines().filter(|l| !l.trim().is_empty()) {
        let v: Vec<f64> = line
            .split_whitespace()
            .map(|x| x.parse().expect("number"))
            .collect();
        out.entry(v[0].round() as i64)
            .or_default()
            .push((v[1].round() as i64, [v[2], v[3]]));
    }
    out
}

#[test]
fn egocentric_scores_misses_and_margins_match_a_recount_from_the_raw_tracks() {
    // ECP-MPC's score inside ACP-MPC on HOTEL from 100 with constant velocity: each logged
    // score is recomputed from the raw tracks at the plan's position, the tallies from them
    let report = egocentric_recount(CrowdPlanner::AcpMpc);
    assert_eq!(report.score_window, Some(50));
    assert_eq!((report.ecp, report.candidate_miscoverage), (None, None));
}

#[test]
fn ecp_mpc_scores_margins_and_stand_stills_match_a_recount_from_the_raw_tracks() {
    // ECP-MPC itself on the same run: the same recount of its executed sequences' regions, and
    // its own rules: every safe step keeps the margin over all 12 steps, and with no safe
    // candidate the robot stands still, labelled stuck
    let report = egocentric_recount(CrowdPlanner::EcpMpc);
    assert_eq!(report.score_window, Some(15));
    assert_eq!(report.ecp, Some(cpnav_crowd::EcpSettings::default()));
    let c = report.candidate_miscoverage.expect("candidates scored");
    assert!(c > 0.0 && c < 0.5, "{c}");
    let mut stuck = 0;
    for s in report.log.iter().filter(|s| s.guarantee.is_some()) {
        if s.feasible == Some(true) {
            assert_eq!(s.certified_horizon, Some(12), "step {}", s.step);
            assert_eq!(s.used, s.radii);
        } else {
            assert_eq!(s.guarantee, Some(cpnav_sampling::Guarantee::Stuck));
            assert_eq!((s.command.linear, s.command.angular), (0.0, 0.0));
            assert_eq!(s.used, vec![0.0; 12]);
            stuck += 1;
        }
    }
    assert_eq!(stuck, report.infeasible_steps);
    assert!(stuck >= 1, "the run has stand-still steps to check");
}

/// The regions of a run recounted from the scores a test recomputed: scored, issued and used
/// misses per horizon.
#[derive(Default)]
struct Tally {
    scored: [usize; 12],
    issued_misses: [usize; 12],
    used_misses: [usize; 12],
}

impl Tally {
    /// Checks step `s`'s logged score of horizon `h` against the recomputed `expected` (none
    /// when nobody predicted is present at `t + h`) and counts it.
    fn count(&mut self, s: &cpnav_crowd::CrowdStep, h: usize, expected: Option<f64>) {
        match (expected, s.scores[h - 1]) {
            (None, None) => {}
            (Some(e), Some(got)) => {
                assert!((e - got).abs() < 1e-9, "step {} h {h}: {e} {got}", s.step);
                self.scored[h - 1] += 1;
                self.issued_misses[h - 1] += usize::from(got > s.radii[h - 1]);
                self.used_misses[h - 1] += usize::from(got > s.used[h - 1]);
            }
            other => panic!("step {} h {h}: {other:?}", s.step),
        }
    }

    /// The run's tallies are the recount's.
    fn check(&self, report: &cpnav_crowd::CrowdReport) {
        let m = &report.miscoverage;
        assert_eq!(m.issued.scored, self.scored);
        assert_eq!(m.issued.misses, self.issued_misses);
        assert_eq!(m.used.misses, self.used_misses);
        assert_eq!(realized_until(&report.log, usize::MAX), m.realized);
    }

    /// The run has regions and misses to count.
    fn has_regions_and_misses(&self) {
        assert!(self.scored.iter().sum::<usize>() > 100, "{:?}", self.scored);
        assert!(self.issued_misses.iter().sum::<usize>() > 0);
    }
}

/// Runs `planner` with the egocentric score on HOTEL from 100 (constant velocity) and recounts
/// every logged score, tally and certified margin from the raw tracks.
fn egocentric_recount(planner: CrowdPlanner) -> cpnav_crowd::CrowdReport {
    let spec = SceneSpec::of(Scene::Hotel);
    let crowd = Crowd::load(spec).expect("HOTEL");
    let raw = raw_tracks_with_ids(spec);
    let mut settings = CrowdSettings::new(planner, Miscoverage::new(0.1).expect("a"), "cv");
    settings.score = CrowdScore::Egocentric;
    settings.record_predictions = true;
    let source = PredictionSource::Model {
        predictor: &ConstantVelocity,
        observe: 8,
    };
    let report = run_crowd(&crowd, 100, source, &settings).expect("run");
    assert_eq!(report.score, CrowdScore::Egocentric);
    let d = |x: [f64; 2], s: &[[f64; 2]]| {
        s.iter()
            .map(|p| (x[0] - p[0]).hypot(x[1] - p[1]))
            .fold(f64::INFINITY, f64::min)
    };
    let mut tally = Tally::default();
    let mut margins = 0;
    for s in report.log.iter().filter(|s| s.guarantee.is_some()) {
        let forecasts = s.predictions.as_ref().expect("recorded");
        for h in 1..=12 {
            // the truth at t + h: frame 10 (100 + t + h) on HOTEL
            let frame = 10 * (100 + s.t + h as i64);
            let present = raw.get(&frame).cloned().unwrap_or_default();
            let (mut p, mut y) = (Vec::new(), Vec::new());
            for f in forecasts {
                if let Some((_, q)) = present.iter().find(|(id, _)| *id == f.ped) {
                    p.push(f.path[h - 1]);
                    y.push(*q);
                }
            }
            let x = s.plan[h];
            let expected = (!p.is_empty()).then(|| (d(x, &p) - d(x, &y)).max(0.0));
            tally.count(s, h, expected);
            // the radius at the plan's position is what it kept (or less, degraded)
            assert!(s.used[h - 1] <= s.radii[h - 1]);
        }
        if s.feasible == Some(true) {
            for h in 1..=s.certified_horizon.expect("certified") {
                let q: Vec<[f64; 2]> = forecasts.iter().map(|f| f.path[h - 1]).collect();
                let margin = 0.4 + std::f64::consts::FRAC_1_SQRT_2 + s.used[h - 1];
                assert!(d(s.plan[h], &q) >= margin - 1e-9, "step {} h {h}", s.step);
                margins += 1;
            }
        }
    }
    tally.check(&report);
    // the run has regions, misses and certified margins to count
    tally.has_regions_and_misses();
    assert!(margins >= 30, "{margins}");
    report
}

/// A change to hand-set settings.
type Setter = Box<dyn Fn(&mut CrowdSettings)>;

/// An audit of the library: the planner options are public fields that no constructor
/// checks. A NaN goal bias reached `rand` (a panic) and a NaN bonus made ACP-MPC take the
/// first sequence; each is now refused by `run_crowd`, naming the field.
#[test]
fn hand_set_planner_options_are_checked_before_the_run() {
    let spec = SceneSpec::of(Scene::Hotel);
    let crowd = Crowd::load(spec).expect("HOTEL");
    let a = Miscoverage::new(0.1).expect("a");
    let source = PredictionSource::Model {
        predictor: &ConstantVelocity,
        observe: 8,
    };
    let base = CrowdSettings::new(CrowdPlanner::AcpMpc, a, "cv");
    let cases: [(&str, Setter); 7] = [
        (
            "rrt.goal_bias",
            Box::new(|s| s.options.rrt.goal_bias = f64::NAN),
        ),
        ("rrt.step", Box::new(|s| s.options.rrt.step = 0.0)),
        (
            "mpc.certified_bonus",
            Box::new(|s| s.options.mpc.certified_bonus = f64::NAN),
        ),
        (
            "mpc.first_steps",
            Box::new(|s| s.options.mpc.first_steps = 0),
        ),
        ("certify", Box::new(|s| s.options.certify = 13)),
        (
            "mpc.clear_depth",
            Box::new(|s| s.options.mpc.clear_depth = 13),
        ),
        ("iterations", Box::new(|s| s.options.iterations = 0)),
    ];
    for (field, set) in cases {
        let mut settings = base.clone();
        set(&mut settings);
        let e = run_crowd(&crowd, 100, source, &settings)
            .expect_err("refused")
            .to_string();
        assert!(e.contains(field), "{field}: {e}");
    }
}

#[test]
fn the_first_seen_scale_table_is_the_ratio_measured_on_the_other_four_scenes() {
    let errors: Vec<FirstSeenErrors> = SCENES
        .iter()
        .map(|spec| FirstSeenErrors::measure(&Crowd::load(spec).expect("scene")).expect("errors"))
        .collect();
    let a = Miscoverage::new(0.1).expect("a");
    for (i, spec) in SCENES.iter().enumerate() {
        let mut others = FirstSeenErrors::new(12);
        for (j, e) in errors.iter().enumerate() {
            if j != i {
                others.merge(e);
            }
        }
        let rho = others.scale(a).expect("scale");
        for (h, (got, want)) in rho.iter().zip(first_seen_scale(spec.scene)).enumerate() {
            assert!(
                (got - want).abs() <= 5e-4,
                "{} h {}: measured {got:.4}, table {want}",
                spec.scene.name(),
                h + 1
            );
        }
        // its own scene's ratio is another number: the table does not use it
        let own = errors[i].scale(a).expect("own scale");
        assert!(own.iter().zip(&rho).any(|(o, r)| (o - r).abs() > 0.05));
    }
    assert_eq!(FIRST_SEEN_SCALE.len(), SCENES.len());
}

#[test]
fn normalized_scores_misses_and_per_pedestrian_margins_match_a_recount_from_the_raw_tracks() {
    // ACP-MPC on the normalized score, ZARA1 from 100 with constant velocity: every logged
    // score is recomputed from the raw tracks with a first-seen pedestrian's error divided by
    // the scene's scale, the tallies from those scores, and every certified position keeps
    // each pedestrian's own margin, the scale times the radius around a first-seen one
    let spec = SceneSpec::of(Scene::Zara1);
    let crowd = Crowd::load(spec).expect("ZARA1");
    let raw = raw_tracks_with_ids(spec);
    let mut settings = CrowdSettings::new(
        CrowdPlanner::AcpMpc,
        Miscoverage::new(0.1).expect("a"),
        "cv",
    );
    settings.score = CrowdScore::Normalized;
    settings.options.mpc.clear_depth = 12;
    settings.record_predictions = true;
    let source = PredictionSource::Model {
        predictor: &ConstantVelocity,
        observe: 8,
    };
    let report = run_crowd(&crowd, 100, source, &settings).expect("run");
    let rho = first_seen_scale(Scene::Zara1);
    assert_eq!(report.score, CrowdScore::Normalized);
    assert_eq!(report.first_seen_scale.as_deref(), Some(&rho[..]));
    let mut tally = Tally::default();
    let (mut margins, mut first_seen_margins) = (0, 0);
    for s in report.log.iter().filter(|s| s.guarantee.is_some()) {
        let forecasts = s.predictions.as_ref().expect("recorded");
        let scale = |kind: ForecastKind, h: usize| {
            if kind == ForecastKind::Standing {
                rho[h - 1]
            } else {
                1.0
            }
        };
        for h in 1..=12 {
            // the truth at t + h: frame 10 (100 + t + h) on ZARA1
            let present = raw
                .get(&(10 * (100 + s.t + h as i64)))
                .cloned()
                .unwrap_or_default();
            let expected = forecasts
                .iter()
                .filter_map(|f| {
                    let (_, q) = present.iter().find(|(id, _)| *id == f.ped)?;
                    let p = f.path[h - 1];
                    Some((p[0] - q[0]).hypot(p[1] - q[1]) / scale(f.kind, h))
                })
                .reduce(f64::max);
            tally.count(s, h, expected);
        }
        if s.feasible == Some(true) {
            for h in 1..=s.certified_horizon.expect("certified") {
                let x = s.plan[h];
                for f in forecasts {
                    let p = f.path[h - 1];
                    let margin = COLLISION_DISTANCE + scale(f.kind, h) * s.used[h - 1];
                    assert!(
                        (x[0] - p[0]).hypot(x[1] - p[1]) >= margin - 1e-9,
                        "step {} h {h} ped {}",
                        s.step,
                        f.ped
                    );
                    margins += 1;
                    first_seen_margins += usize::from(f.kind == ForecastKind::Standing);
                }
            }
        }
    }
    tally.check(&report);
    // the run has regions, misses and certified margins, first-seen ones among them
    tally.has_regions_and_misses();
    assert!(margins >= 100, "{margins}");
    assert!(first_seen_margins >= 5, "{first_seen_margins}");
}
