//! `cpnav crowd --mcap`: one run of the crowd-navigation protocol as MCAP, from the same
//! per-step data the crowd GIFs are drawn from (the report's step log and the crowd's tracks).

use super::{
    Clock, FRAME, McapLog, Rgba, SceneBuilder, border, drawn_horizons, finite, goal_disc, scene,
    schema,
};
use crate::VizError;
use cpnav_conformal::Point2;
use cpnav_crowd::protocol::{COLLISION_DISTANCE, GOAL_TOLERANCE, PEDESTRIAN_RADIUS, ROBOT_RADIUS};
use cpnav_crowd::{Crowd, CrowdReport, CrowdStep, is_degraded, realized_until};
use serde_json::{Value, json};
use std::path::Path;

/// Horizons whose conformal discs the crowd log draws: 1, every 5th and the last.
fn crowd_horizons(h: usize) -> Vec<usize> {
    let mut ks = drawn_horizons(h);
    if h > 0 && ks.first() != Some(&1) {
        ks.insert(0, 1);
    }
    ks
}

const BLUE: Rgba = Rgba(0.0, 0.45, 0.7, 1.0);
const RED: Rgba = Rgba(0.84, 0.0, 0.0, 1.0);

/// The names of the number fields of `/metrics`, in the order they are written.
const FIELDS: [&str; 13] = [
    "step",
    "collision",
    "motion_collision",
    "clearance",
    "infeasible",
    "degraded",
    "radius_h1",
    "radius_last",
    "issued_radius_h1",
    "issued_radius_last",
    "realized_miscoverage",
    "target_miscoverage",
    "distance_to_goal",
];

/// One `/metrics` message: the outcome of step `s` (`null` where undefined: the warm-up's plan
/// fields, an infinite radius or clearance, no score known yet).
fn metrics(report: &CrowdReport, s: &CrowdStep, goal: Point2, time: u64) -> Value {
    let first = |v: &[f64]| v.first().copied().and_then(finite);
    let last = |v: &[f64]| v.last().copied().and_then(finite);
    json!({
        "timestamp": scene::time(time),
        "t": s.t,
        "step": s.step,
        "collision": u8::from(s.collision),
        "motion_collision": u8::from(s.motion_collision),
        "clearance": finite(s.clearance),
        "infeasible": s.feasible.map(|f| u8::from(!f)),
        "degraded": s.guarantee.map(|g| u8::from(is_degraded(g))),
        "radius_h1": first(&s.used),
        "radius_last": last(&s.used),
        "issued_radius_h1": first(&s.radii),
        "issued_radius_last": last(&s.radii),
        "realized_miscoverage": realized_until(&report.log, s.step),
        "target_miscoverage": report.miscoverage.target,
        "distance_to_goal": (s.pose.x - goal[0]).hypot(s.pose.y - goal[1]),
        "guarantee": s.guarantee.map_or("warm-up", |g| g.label()),
    })
}

/// Writes a crowd run (`cpnav crowd --mcap`) of `report`, run on `crowd`. Message `i` is step
/// `k = t + 1` of the log, at log time `clock.at(t)`: the scene channels show the state when
/// the step was planned (as the crowd GIFs do), `/metrics` the step's outcome.
///
/// - `/map` (one message): the navigable area's border, the start (a robot-sized disc) and the
///   goal disc of radius 0.6 m;
/// - `/pedestrians`: the true pedestrians at frame `f_t`, discs of radius `1/sqrt 2` (red
///   those the robot is in collision with);
/// - `/predictions` (when the log kept the forecasts): each forecast made at `t`, a line
///   through the observed position and the predicted centres at horizons `1..=H`, and its
///   conformal discs `1/sqrt 2 + u_t(h)` at horizons 1, every 5th and the last, with `u_t(h)`
///   the radius the step's plan used (none in the warm-up);
/// - `/robot`: the robot at `x_t`, a disc of 0.4 m (red in a collision) with an arrow along
///   its heading;
/// - `/path`: the plan made at `t` (none in the warm-up) and the trail `x_0, ..., x_t`;
/// - `/metrics` (`cpnav.CrowdMetrics`): `step` `k`, `collision` and `motion_collision` (0/1),
///   `clearance` at the step's end, `infeasible` and `degraded` (0/1, null in the warm-up),
///   the radii planned with at horizons 1 and `H` (`radius_h1`, `radius_last`) and the issued
///   ones (`issued_radius_h1`, `issued_radius_last`), `realized_miscoverage` of the used
///   regions whose truth is known by step `k` ([`cpnav_crowd::realized_until`]),
///   `target_miscoverage`, `distance_to_goal` from `x_k`, and the label `guarantee`
///   (`warm-up` before the first plan).
///
/// # Errors
/// [`VizError::Empty`] for a report with no step in its log (run without a log, or cleared),
/// [`VizError::Io`] or [`VizError::Mcap`] on writing.
pub fn write_crowd_run(
    crowd: &Crowd,
    report: &CrowdReport,
    clock: Clock,
    path: impl AsRef<Path>,
) -> Result<(), VizError> {
    if report.log.is_empty() {
        return Err(VizError::Empty(
            "a crowd run with no step in its log".into(),
        ));
    }
    let spec = crowd.spec();
    let with_predictions = report.log.iter().any(|s| s.predictions.is_some());
    let mut log = McapLog::create(path)?;
    let map = log.scene_channel("/map")?;
    let pedestrians = log.scene_channel("/pedestrians")?;
    let predictions = if with_predictions {
        Some(log.scene_channel("/predictions")?)
    } else {
        None
    };
    let robot = log.scene_channel("/robot")?;
    let trail = log.scene_channel("/path")?;
    let metrics_channel = log.channel(
        "/metrics",
        "cpnav.CrowdMetrics",
        &schema::metrics_with_labels(
            "cpnav.CrowdMetrics",
            "One step k of a crowd run: whether it collided (at its end, along its motion), the clearance at its end, whether its plan was infeasible or degraded, the conformal radii planned with and issued at horizons 1 and H, the realised miscoverage of the used regions known by k, the target, the distance to the goal and the guarantee's label",
            &FIELDS,
            &["guarantee"],
        ),
    )?;
    // the map
    let b = crowd.bounds();
    let mut scene = SceneBuilder::new(0, FRAME, "map");
    border(&mut scene, b.min, b.max);
    let start = spec.start.position();
    scene.cylinder(start, ROBOT_RADIUS, 0.02, Rgba(0.0, 0.45, 0.7, 0.4));
    scene.text([start[0], start[1], 1.0], "start");
    goal_disc(&mut scene, spec.goal, GOAL_TOLERANCE, 0.6);
    log.write(map, 0, &scene.update())?;

    // x_t: the robot when step t + 1 was planned
    let poses: Vec<_> = std::iter::once(spec.start)
        .chain(report.log.iter().map(|s| s.pose))
        .collect();
    let positions: Vec<Point2> = poses.iter().map(|p| p.position()).collect();
    for (i, s) in report.log.iter().enumerate() {
        let time = clock.at(s.t);
        let x = positions[i];
        let in_collision = i > 0 && report.log[i - 1].collision;
        let mut peds = SceneBuilder::new(time, FRAME, "pedestrians");
        for &(_, p) in crowd.pedestrians(spec.frame_at(report.start_index, s.t)) {
            let hit = (x[0] - p[0]).hypot(x[1] - p[1]) < COLLISION_DISTANCE;
            let colour = if hit {
                RED
            } else {
                Rgba(0.47, 0.47, 0.47, 0.9)
            };
            peds.cylinder(p, PEDESTRIAN_RADIUS, 1.7, colour);
        }
        log.write(pedestrians, time, &peds.update())?;
        if let Some(channel) = predictions {
            let mut pred = SceneBuilder::new(time, FRAME, "predictions");
            for f in s.predictions.as_deref().unwrap_or(&[]) {
                let centres: Vec<Point2> = std::iter::once(f.observed)
                    .chain(f.path.iter().copied())
                    .collect();
                pred.line_strip(&centres, 0.03, Rgba(0.0, 0.45, 0.7, 0.7));
                // the normalized score's first-seen pedestrians have their own scale
                let rho = report.first_seen_scale.as_deref().unwrap_or_default();
                for k in crowd_horizons(f.path.len()) {
                    if let (Some(&c), Some(&u)) = (f.path.get(k - 1), s.used.get(k - 1))
                        && u.is_finite()
                    {
                        let r = PEDESTRIAN_RADIUS + u * f.region_scale(rho, k);
                        pred.cylinder(c, r, 0.02, Rgba(0.84, 0.37, 0.0, 0.15));
                    }
                }
            }
            log.write(channel, time, &pred.update())?;
        }
        let mut r = SceneBuilder::new(time, FRAME, "robot");
        r.cylinder(x, ROBOT_RADIUS, 0.8, if in_collision { RED } else { BLUE });
        r.arrow(
            [x[0], x[1], 0.9],
            poses[i].heading,
            2.0 * ROBOT_RADIUS,
            0.06,
            Rgba(1.0, 1.0, 1.0, 1.0),
        );
        log.write(robot, time, &r.update())?;
        let mut p = SceneBuilder::new(time, FRAME, "path");
        if !s.plan.is_empty() {
            p.line_strip(&s.plan, 0.08, Rgba(0.0, 0.62, 0.45, 1.0));
        }
        p.line_strip(&positions[..=i], 0.05, Rgba(0.0, 0.0, 0.0, 1.0));
        log.write(trail, time, &p.update())?;
        log.write(metrics_channel, time, &metrics(report, s, spec.goal, time))?;
    }
    log.finish()
}

#[cfg(test)]
mod tests {
    use super::*;
    use cpnav_conformal::Miscoverage;
    use cpnav_crowd::{CrowdPlanner, CrowdScore, CrowdSettings, SceneSpec, run_crowd};
    use cpnav_predict::{ConstantVelocity, PredictionSource, Scene};

    /// The diameters of every cylinder on `topic`, sorted.
    fn diameters(file: &Path, topic: &str) -> Vec<f64> {
        let bytes = std::fs::read(file).expect("log");
        let mut out = Vec::new();
        for m in mcap::MessageStream::new(&bytes).expect("mcap") {
            let m = m.expect("message");
            if m.channel.topic != topic {
                continue;
            }
            let v: Value = serde_json::from_slice(&m.data).expect("json");
            for e in v["entities"].as_array().expect("entities") {
                for c in e["cylinders"].as_array().expect("cylinders") {
                    out.push(c["size"]["x"].as_f64().expect("size"));
                }
            }
        }
        out.sort_by(f64::total_cmp);
        out
    }

    #[test]
    fn the_normalized_scores_discs_are_its_scale_times_the_radius_around_first_seen_pedestrians() {
        let spec = SceneSpec::of(Scene::Zara1);
        let crowd = Crowd::load(spec).expect("ZARA1");
        let mut settings = CrowdSettings::new(
            CrowdPlanner::AcpMpc,
            Miscoverage::new(0.1).expect("a"),
            "cv",
        );
        settings.score = CrowdScore::Normalized;
        settings.record_predictions = true;
        settings.max_steps = Some(60);
        let source = PredictionSource::Model {
            predictor: &ConstantVelocity,
            observe: 8,
        };
        let report = run_crowd(&crowd, 100, source, &settings).expect("run");
        let rho = report.first_seen_scale.clone().expect("a scale");
        let dir = tempfile::tempdir().expect("tmp");
        let file = dir.path().join("crowd.mcap");
        write_crowd_run(&crowd, &report, Clock::seconds_per_step(0.4), &file).expect("written");
        // every disc of every step, recomputed from the report: the pedestrian's radius plus
        // the used radius, times the scale around a pedestrian forecast standing
        let discs = |scale: &[f64]| {
            let mut out = Vec::new();
            for s in &report.log {
                for f in s.predictions.as_deref().unwrap_or(&[]) {
                    for k in crowd_horizons(f.path.len()) {
                        if let (Some(_), Some(&u)) = (f.path.get(k - 1), s.used.get(k - 1))
                            && u.is_finite()
                        {
                            out.push(2.0 * (PEDESTRIAN_RADIUS + u * f.region_scale(scale, k)));
                        }
                    }
                }
            }
            out.sort_by(f64::total_cmp);
            out
        };
        let logged = diameters(&file, "/predictions");
        assert_eq!(logged, discs(&rho));
        // the run has first-seen pedestrians with discs, drawn larger than without the scale
        assert_ne!(logged, discs(&[]));
    }
}
